//! Kinematics hot paths: FK + Jacobian (target ≲ 0.5 µs) and all-branch OPW IK.
//!
//! Measured once on the shared 2-core machine (release, load ≈ 3.5), with a small standalone
//! harness that compiles `src/kinematics` against nalgebra alone (building this bench needs
//! the whole release dependency tree): tip_pose_and_jacobian about 0.2–0.3 µs, tip_pose +
//! inverse (8 branches) about 0.85–1.1 µs.

use criterion::{Criterion, criterion_group, criterion_main};
use pwm_plan::kinematics::Joints;
use pwm_plan::robot::Robot;
use std::hint::black_box;

fn kinematics(c: &mut Criterion) {
    let robot = Robot::builtin().expect("built-in robot");
    let arm = &robot.arm;
    let q = Joints::new(0.3, 0.5, 0.9, -1.2, 0.8, 2.0);
    let tip = arm.tip_pose(&q);
    c.bench_function("tip_pose", |b| b.iter(|| arm.tip_pose(black_box(&q))));
    c.bench_function("tip_pose_and_jacobian", |b| {
        b.iter(|| arm.tip_pose_and_jacobian(black_box(&q)))
    });
    c.bench_function("inverse (8 branches)", |b| {
        b.iter(|| arm.inverse(black_box(&tip)))
    });
    c.bench_function("class_of + singularity_margins", |b| {
        b.iter(|| {
            (
                arm.class_of(black_box(&q)),
                arm.singularity_margins(black_box(&q)),
            )
        })
    });
}

criterion_group!(benches, kinematics);
criterion_main!(benches);
