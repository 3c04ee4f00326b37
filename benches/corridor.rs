//! The searched base path (`--base-path search`) on the specimens the ring cannot serve: the
//! whole plan (reach map, lattice, shortest path, smoothing, then the candidate through every
//! check) of one layer at 20 Hz, so that the search's share dominates.
//!
//! `cargo bench --bench corridor -- --warm-up-time 1 --measurement-time 3`

use criterion::{Criterion, criterion_group, criterion_main};
use pwm_plan::io::specimen::read_svg_file;
use pwm_plan::plan::plan;
use pwm_plan::robot::Robot;
use pwm_plan::types::{BasePathChoice, PlanOptions, Specimen};

fn bench(c: &mut Criterion) {
    let robot = Robot::builtin().unwrap();
    let mut g = c.benchmark_group("searched base path, 1 layer at 20 Hz");
    g.sample_size(10);
    for name in ["s-wall", "l-room", "two-columns"] {
        let path = format!(
            "{}/tests/data/slicers/inkscape/{name}.plain.svg",
            env!("CARGO_MANIFEST_DIR")
        );
        let drawing = Specimen::from(read_svg_file(std::path::Path::new(&path)).unwrap());
        let opts = PlanOptions {
            rate: 20.0,
            base_path: BasePathChoice::Search,
            ..PlanOptions::defaults(&robot, 1)
        };
        g.bench_function(name, |b| {
            b.iter(|| plan(&drawing, &robot, &opts, &mut ()).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
