//! `pwm-plan verify` on a tall print: a Slic3r column of ten layers (19,447 rows at 100 Hz),
//! planned once by the binary, then its file verified by the library with the specimen (every
//! check, the base clearance, the walls printed and each row's place along its contour
//! included) and without it. The column's walls stack in the plane, so each row's base and nozzle have ten
//! near-equal copies of their nearest wall to measure: the case that made verify quadratic in
//! the layers. The whole command on this file took 3.3 CPU s with the specimen at ecbac8f
//! (0.18 s without); measured on a shared 2-core machine, this bench gave 0.27 s with it and
//! 0.16 s without, and 0.26 s and 0.15 s once the walls printed were checked too.
//!
//! `cargo bench --bench verify -- --warm-up-time 1 --measurement-time 3`

use std::path::Path;
use std::process::Command;

use criterion::{Criterion, criterion_group, criterion_main};
use pwm_plan::io::specimen::read_file;
use pwm_plan::io::trajectory::read_trajectory;
use pwm_plan::robot::Robot;
use pwm_plan::verify::{Against, verify};

fn bench(c: &mut Criterion) {
    let gcode = Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/slicers/slic3r/column.gcode"
    ));
    let dir = std::env::temp_dir().join(format!("pwm-verify-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("column.csv");
    let planned = Command::new(env!("CARGO_BIN_EXE_pwm-plan"))
        .arg(gcode)
        .args(["--no-speed-search", "-q", "-o"])
        .arg(&csv)
        .current_dir(&dir)
        .status()
        .unwrap();
    assert!(planned.success(), "the column plans");
    let trajectory = read_trajectory(&csv).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    let robot = Robot::builtin().unwrap();
    let against = Against::new(&read_file(gcode).unwrap(), &robot).unwrap();
    let mut g = c.benchmark_group("verify, 10-layer sliced column");
    g.sample_size(10);
    g.bench_function("with the specimen", |b| {
        b.iter(|| {
            let v = verify(&trajectory, &robot, Some(&against), None).unwrap();
            assert!(v.passed());
        })
    });
    g.bench_function("without it", |b| {
        b.iter(|| verify(&trajectory, &robot, None, None).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
