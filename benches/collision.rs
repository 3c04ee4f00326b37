//! Collision checking alone on the paper specimen (10 layers of the 2.10 × 0.45 m wall) at the
//! default rate (100 Hz, about 51,000 samples), on the built-in robot's two geometries: its
//! meshes (convex pieces) and its boxes. Target: the meshes at most 1.5× the boxes per sample
//! (issue 22).
//!
//! `cargo bench --bench collision` — the samples are planned once (on the default robot), then every
//! iteration runs a fresh [`CollisionChecker`] over all of them (the growing specimen
//! included), with the thresholds lowered to zero so that both geometries run to the end.

use std::time::Instant;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use pwm_plan::check::collision::CollisionChecker;
use pwm_plan::io::specimen::read_svg_file;
use pwm_plan::plan::plan;
use pwm_plan::robot::{Robot, Shapes};
use pwm_plan::types::PlanOptions;
use pwm_plan::types::Sample;
use pwm_plan::types::Specimen;

fn bench(c: &mut Criterion) {
    let robot = Robot::builtin().unwrap();
    let drawing = Specimen::from(
        read_svg_file(std::path::Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/examples/paper-specimen.svg"
        )))
        .unwrap(),
    );
    let opts = PlanOptions::defaults(&robot, 10);
    let mut samples: Vec<Sample> = Vec::new();
    plan(&drawing, &robot, &opts, &mut samples).unwrap();
    let mut g = c.benchmark_group("paper specimen, 10 layers, 100 Hz");
    g.sample_size(10);
    g.throughput(Throughput::Elements(samples.len() as u64));
    for (label, shapes) in [("meshes", Shapes::Meshes), ("boxes", Shapes::Boxes)] {
        let mut robot = match Robot::builtin_with(shapes) {
            Ok(r) => r,
            // Until every mesh's pieces are embedded (docs/collision.md, Meshes).
            Err(e) => {
                eprintln!("no built-in robot on its {label}: {e}");
                continue;
            }
        };
        // The boxes' self clearance on this plan is below the meshes' threshold.
        robot.collision.params.self_clearance = 0.0;
        let run = || {
            let mut checker = CollisionChecker::new(
                &robot.collision,
                &robot.arm,
                robot.base.link_height,
                robot.process.bead_width,
                opts.layer_height,
            );
            for (i, s) in samples.iter().enumerate() {
                checker.check(s, i, 0.0).unwrap();
            }
            checker.finish().unwrap();
            checker.into_clearances()
        };
        // One timed pass, printed per sample, beside criterion's own figures.
        let t0 = Instant::now();
        let cl = run();
        let per = t0.elapsed().as_secs_f64() / samples.len() as f64;
        eprintln!(
            "collision checks on the {label}: {} samples, {:.2} µs per sample, {} exact queries \
             ({:.2} per sample), {} intervals subdivided",
            samples.len(),
            per * 1e6,
            cl.exact_queries,
            cl.exact_queries as f64 / samples.len() as f64,
            cl.subdivided_intervals
        );
        g.bench_function(format!("collision checks, {label}"), |b| b.iter(run));
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
