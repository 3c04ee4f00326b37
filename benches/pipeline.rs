//! The whole pipeline on the paper specimen (10 layers of the 2.10 × 0.45 m wall) at 1 kHz:
//! about 510,000 samples. Target: under 0.5 s on one core, about 1 µs per sample.
//!
//! `cargo bench --bench pipeline` — one plans into no sink (planning and checks only), one
//! is the speed search's dry run (the same plan, its collisions looked at for violations
//! only), the last also formats every row as CSV into memory.

use criterion::{Criterion, criterion_group, criterion_main};
use pwm_plan::io::specimen::read_svg_file;
use pwm_plan::io::trajectory::CsvSink;
use pwm_plan::plan::{feasible, plan};
use pwm_plan::robot::Robot;
use pwm_plan::types::PlanOptions;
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
    let opts = PlanOptions {
        rate: 1000.0,
        ..PlanOptions::defaults(&robot, 10)
    };
    let mut g = c.benchmark_group("paper specimen, 10 layers, 1 kHz");
    g.sample_size(10);
    g.bench_function("plan and check", |b| {
        b.iter(|| plan(&drawing, &robot, &opts, &mut ()).unwrap())
    });
    g.bench_function("dry run (a speed search's)", |b| {
        b.iter(|| feasible(&drawing, &robot, &opts).unwrap())
    });
    g.bench_function("plan, check and write CSV", |b| {
        b.iter(|| {
            let mut sink = CsvSink::new(
                Vec::with_capacity(200 << 20),
                &robot.joint_names,
                std::path::Path::new("memory"),
            )
            .unwrap();
            let s = plan(&drawing, &robot, &opts, &mut sink).unwrap();
            (s, sink.finish().unwrap().len())
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
