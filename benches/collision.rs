//! Collision checking alone on the paper specimen (10 layers of the 2.10 × 0.45 m wall) at the
//! default rate (100 Hz, about 51,000 samples), on the built-in robot's two geometries: its
//! meshes (convex pieces) and its boxes. Target: the meshes at most 1.5× the boxes per sample
//! (issue 22).
//!
//! `cargo bench --bench collision` — the samples are planned once (on the default robot); five
//! timed passes of each geometry, taking turns, are printed in CPU time per sample (and their
//! ratio); then criterion times both. Each pass and iteration runs a fresh
//! [`CollisionChecker`] over all the samples (the growing specimen included), with the
//! thresholds lowered to zero so that both geometries run to the end.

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
    let geometries: Vec<(&str, Robot)> = [("meshes", Shapes::Meshes), ("boxes", Shapes::Boxes)]
        .into_iter()
        .filter_map(|(label, shapes)| match Robot::builtin_with(shapes) {
            Ok(mut robot) => {
                // The boxes' self clearance on this plan is below the meshes' threshold.
                robot.collision.params.self_clearance = 0.0;
                Some((label, robot))
            }
            Err(e) => {
                eprintln!("no built-in robot on its {label}: {e}");
                None
            }
        })
        .collect();
    let run = |robot: &Robot| {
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
    // Timed passes, the geometries taking turns, on this thread's CPU time (the machine is
    // shared: wall time counts the others' work), printed per sample beside criterion's own.
    let mut cpu = vec![Vec::new(); geometries.len()];
    for _ in 0..ROUNDS {
        for (k, (label, robot)) in geometries.iter().enumerate() {
            let t0 = thread_cpu();
            let cl = run(robot);
            let per = (thread_cpu() - t0) / samples.len() as f64;
            cpu[k].push(per);
            eprintln!(
                "collision checks on the {label}: {} samples, {:.2} µs CPU per sample, {} exact \
                 queries ({:.2} per sample), {} intervals subdivided",
                samples.len(),
                per * 1e6,
                cl.exact_queries,
                cl.exact_queries as f64 / samples.len() as f64,
                cl.subdivided_intervals
            );
        }
    }
    for ((label, _), t) in geometries.iter().zip(&mut cpu) {
        t.sort_by(f64::total_cmp);
        eprintln!(
            "{label}: median {:.2} µs CPU per sample over {ROUNDS} passes",
            t[ROUNDS / 2] * 1e6
        );
    }
    if cpu.len() == 2 {
        eprintln!(
            "meshes / boxes: {:.2} (medians)",
            cpu[0][ROUNDS / 2] / cpu[1][ROUNDS / 2]
        );
    }
    let mut g = c.benchmark_group("paper specimen, 10 layers, 100 Hz");
    g.sample_size(10);
    g.throughput(Throughput::Elements(samples.len() as u64));
    for (label, robot) in &geometries {
        g.bench_function(format!("collision checks, {label}"), |b| {
            b.iter(|| run(robot))
        });
    }
    g.finish();
}

/// Timed passes of each geometry before criterion's.
const ROUNDS: usize = 5;

/// This thread's CPU time (user and system), s.
fn thread_cpu() -> f64 {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `t` is a valid timespec for the call to fill.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
    t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9
}

criterion_group!(benches, bench);
criterion_main!(benches);
