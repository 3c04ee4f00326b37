//! The whole command as a user runs it: the release binary on the paper specimen, 10 layers,
//! with the speed search, every check and the CSV and report written to disk, at the default
//! rate (100 Hz) and at 1 kHz. Prints the wall time and the real-time factor (the print's
//! duration, from the report, over the wall time). Target (issue 23): a factor of 1,000.
//!
//! `cargo bench --bench command` runs the binary cargo built for the bench. To compare builds
//! side by side on a shared machine, give others in `PWM_PLAN_BINS` (paths separated by `:`):
//! the runs are interleaved, one of each binary in turn, so that load falls on all alike.
//! `PWM_BENCH_RUNS` sets the runs per binary and case (default 5); the minimum and the median
//! are printed, of the wall time and of the child's user CPU time (what the others' load
//! changes least; on 2 cores the wall time is at least half of it).
//!
//! Beside the 1 kHz runs, in the same process and interleaved with them, rs-opw-kinematics'
//! `inverse_continuing` (an independent closed-form OPW solver) solves the flange pose of every
//! sample of that plan, each continuing from the solution before: the whole command's time per
//! sample against that IK call alone. Target (issue 23): the whole command 5× faster per
//! sample. The poses are rs-opw's own forward kinematics of the plan's joints, and its first
//! solution must give those joints back, so both solve the same poses.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use pwm_plan::io::trajectory::read_trajectory;
use pwm_plan::robot::Robot;
use rs_opw_kinematics::kinematic_traits::{Kinematics, Pose};
use rs_opw_kinematics::kinematics_impl::OPWKinematics;
use rs_opw_kinematics::parameters::opw_kinematics::Parameters;

/// One way of running the command.
struct Case {
    name: &'static str,
    args: &'static [&'static str],
    /// Time rs-opw-kinematics on the plan's poses beside it.
    rs_opw: bool,
}

const CASES: [Case; 2] = [
    Case {
        name: "default, 100 Hz",
        args: &[],
        rs_opw: false,
    },
    Case {
        name: "default, 1 kHz",
        args: &["--rate", "1000"],
        rs_opw: true,
    },
];

fn main() {
    // `cargo bench` passes `--bench` (and any filter); there is nothing to filter here.
    let mut bins = vec![PathBuf::from(env!("CARGO_BIN_EXE_pwm-plan"))];
    if let Some(more) = std::env::var_os("PWM_PLAN_BINS") {
        bins.extend(std::env::split_paths(&more));
    }
    let runs: usize = std::env::var("PWM_BENCH_RUNS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(5);
    let specimen = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/paper-specimen.svg");
    let dir = tempfile::tempdir().expect("a temporary folder for the outputs");
    for case in &CASES {
        println!("paper specimen, 10 layers, {}:", case.name);
        let mut walls: Vec<Vec<f64>> = vec![Vec::new(); bins.len()];
        let mut users: Vec<Vec<f64>> = vec![Vec::new(); bins.len()];
        let mut duration = vec![0.0; bins.len()];
        let mut samples = vec![0; bins.len()];
        // The poses of the first binary's plan, and rs-opw's time over all of them, s.
        let mut poses: Option<RsOpw> = None;
        let mut rs_opw: Vec<f64> = Vec::new();
        for _ in 0..runs {
            if let Some(p) = &poses {
                rs_opw.push(p.time());
            }
            for (k, bin) in bins.iter().enumerate() {
                let (csv, report) = (dir.path().join("t.csv"), dir.path().join("r.json"));
                let start = Instant::now();
                let child = Command::new(bin)
                    .arg(&specimen)
                    .args(["--layers", "10", "-q", "-o"])
                    .arg(&csv)
                    .arg("--report")
                    .arg(&report)
                    .args(case.args)
                    .spawn()
                    .expect("the binary runs");
                let (ok, user) = wait_with_user_time(child);
                walls[k].push(start.elapsed().as_secs_f64());
                users[k].push(user);
                assert!(ok, "{} failed", bin.display());
                (duration[k], samples[k]) = print_duration(&report);
                if case.rs_opw && k == 0 && poses.is_none() {
                    poses = Some(RsOpw::new(&csv));
                }
            }
        }
        if let Some(p) = &poses {
            rs_opw.push(p.time());
        }
        for (k, bin) in bins.iter().enumerate() {
            let w = &mut walls[k];
            w.sort_by(f64::total_cmp);
            let (min, median) = (w[0], w[w.len() / 2]);
            let u = &mut users[k];
            u.sort_by(f64::total_cmp);
            println!(
                "  {}: wall min {min:.3} s, median {median:.3} s, user CPU min {:.3} s, median \
                 {:.3} s over {runs} runs; print {:.1} s; real-time factor {:.0} (min), {:.0} \
                 (median)",
                bin.display(),
                u[0],
                u[u.len() / 2],
                duration[k],
                duration[k] / min,
                duration[k] / median
            );
            if let Some(p) = &poses {
                rs_opw.sort_by(f64::total_cmp);
                let whole = min / samples[k] as f64;
                let ik = rs_opw[0] / p.poses.len() as f64;
                println!(
                    "    per sample: the whole command {:.2} µs ({} samples, min wall); \
                     rs-opw-kinematics inverse_continuing alone {:.2} µs (min of {} runs over \
                     {} poses): the command is {:.1}× faster",
                    whole * 1e6,
                    samples[k],
                    ik * 1e6,
                    rs_opw.len(),
                    p.poses.len(),
                    ik / whole
                );
            }
        }
    }
}

/// Waits for `child`: whether it succeeded, and its user CPU time, s (from `wait4`, this
/// child's alone).
#[cfg(unix)]
fn wait_with_user_time(child: std::process::Child) -> (bool, f64) {
    let pid = child.id() as libc::pid_t;
    let mut status = 0;
    // SAFETY: wait4 writes one status word and one plain struct that it is given; the child
    // is ours and waited for once (its `Child` is dropped unwaited, which does not wait).
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let waited = unsafe { libc::wait4(pid, &mut status, 0, &mut usage) };
    assert_eq!(waited, pid, "wait4 on the child");
    drop(child);
    let user = usage.ru_utime.tv_sec as f64 + usage.ru_utime.tv_usec as f64 * 1e-6;
    (
        libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0,
        user,
    )
}

/// Waits for `child`: whether it succeeded; its CPU time is not measured here (NaN).
#[cfg(not(unix))]
fn wait_with_user_time(mut child: std::process::Child) -> (bool, f64) {
    let ok = child.wait().is_ok_and(|s| s.success());
    (ok, f64::NAN)
}

/// rs-opw-kinematics on the flange poses of a plan.
struct RsOpw {
    solver: OPWKinematics,
    poses: Vec<Pose>,
    /// The first sample's joints, where the first solve continues from.
    start: [f64; 6],
}

impl RsOpw {
    /// The poses of every sample in the trajectory file `csv`, checked to solve back to the
    /// plan's joints.
    fn new(csv: &Path) -> RsOpw {
        let robot = Robot::builtin().expect("the built-in robot");
        let opw = robot.arm.opw();
        // The VS-087 has no joint offsets and no sign corrections (checked when a robot loads).
        let solver = OPWKinematics::new(Parameters {
            a1: opw.a1,
            a2: opw.a2,
            b: opw.b,
            c1: opw.c1,
            c2: opw.c2,
            c3: opw.c3,
            c4: opw.c4,
            offsets: [0.0; 6],
            sign_corrections: [1; 6],
            dof: 6,
        });
        let trajectory = read_trajectory(csv).expect("the plan's trajectory reads back");
        let joints: Vec<[f64; 6]> = trajectory
            .samples
            .iter()
            .map(|s| std::array::from_fn(|i| s.arm[i]))
            .collect();
        let poses: Vec<Pose> = joints.iter().map(|q| solver.forward(q)).collect();
        let start = joints[0];
        let worst = poses
            .iter()
            .zip(&joints)
            .scan(start, |previous, (pose, q)| {
                let best = solver.inverse_continuing(pose, previous);
                let found = best.first().copied().unwrap_or([f64::NAN; 6]);
                *previous = found;
                Some(angle_error(&found, q))
            })
            .fold(0.0, f64::max);
        assert!(
            worst < 1e-6,
            "rs-opw-kinematics does not solve the plan's poses back to its joints: {worst} rad"
        );
        RsOpw {
            solver,
            poses,
            start,
        }
    }

    /// Seconds to solve every pose, each continuing from the solution before.
    fn time(&self) -> f64 {
        let start = Instant::now();
        let mut previous = self.start;
        for pose in &self.poses {
            let solutions = self
                .solver
                .inverse_continuing(std::hint::black_box(pose), &previous);
            if let Some(best) = solutions.first() {
                previous = *best;
            }
        }
        std::hint::black_box(previous);
        start.elapsed().as_secs_f64()
    }
}

/// The largest joint difference, rad, up to whole turns.
fn angle_error(a: &[f64; 6], b: &[f64; 6]) -> f64 {
    let tau = std::f64::consts::TAU;
    a.iter()
        .zip(b)
        .map(|(x, y)| {
            let d = (x - y).rem_euclid(tau);
            d.min(tau - d)
        })
        .fold(0.0, f64::max)
}

/// The plan's duration, s, and its number of samples, from its report.
fn print_duration(report: &Path) -> (f64, usize) {
    let text = std::fs::read_to_string(report).expect("the report was written");
    let json: serde_json::Value = serde_json::from_str(&text).expect("the report is JSON");
    let duration = json["plan"]["duration"].as_f64();
    let samples = json["plan"]["samples"].as_u64();
    (
        duration.expect("the report has the plan's duration"),
        samples.expect("the report has the plan's samples") as usize,
    )
}
