//! The whole command as a user runs it: the release binary on the paper specimen, 10 layers,
//! with the speed search, every check and the CSV and report written to disk, at the default
//! rate (100 Hz) and at 1 kHz. Prints the wall time and the real-time factor (the print's
//! duration, from the report, over the wall time). Target (issue 23): a factor of 1,000.
//!
//! `cargo bench --bench command` runs the binary cargo built for the bench. To compare builds
//! side by side on a shared machine, give others in `PWM_PLAN_BINS` (paths separated by `:`):
//! the runs are interleaved, one of each binary in turn, so that load falls on all alike.
//! `PWM_BENCH_RUNS` sets the runs per binary and case (default 5); the minimum and the median
//! are printed.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

/// One way of running the command.
struct Case {
    name: &'static str,
    args: &'static [&'static str],
}

const CASES: [Case; 2] = [
    Case {
        name: "default, 100 Hz",
        args: &[],
    },
    Case {
        name: "default, 1 kHz",
        args: &["--rate", "1000"],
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
        let mut duration = vec![0.0; bins.len()];
        for _ in 0..runs {
            for (k, bin) in bins.iter().enumerate() {
                let (csv, report) = (dir.path().join("t.csv"), dir.path().join("r.json"));
                let start = Instant::now();
                let status = Command::new(bin)
                    .arg(&specimen)
                    .args(["--layers", "10", "-q", "-o"])
                    .arg(&csv)
                    .arg("--report")
                    .arg(&report)
                    .args(case.args)
                    .status()
                    .expect("the binary runs");
                walls[k].push(start.elapsed().as_secs_f64());
                assert!(status.success(), "{} failed: {status}", bin.display());
                duration[k] = print_duration(&report);
            }
        }
        for (k, bin) in bins.iter().enumerate() {
            let w = &mut walls[k];
            w.sort_by(f64::total_cmp);
            let (min, median) = (w[0], w[w.len() / 2]);
            println!(
                "  {}: wall min {min:.3} s, median {median:.3} s over {runs} runs; print \
                 {:.1} s; real-time factor {:.0} (min), {:.0} (median)",
                bin.display(),
                duration[k],
                duration[k] / min,
                duration[k] / median
            );
        }
    }
}

/// The plan's duration, s, from its report.
fn print_duration(report: &Path) -> f64 {
    let text = std::fs::read_to_string(report).expect("the report was written");
    let json: serde_json::Value = serde_json::from_str(&text).expect("the report is JSON");
    json["plan"]["duration"]
        .as_f64()
        .expect("the report has the plan's duration")
}
