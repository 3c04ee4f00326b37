//! How long a refusal takes (issue 19, part 3): every example, every fixture of
//! `tests/data/slicers` and every drawing of `tests/data/svg` is run as `pwm-plan check FILE`
//! (`--layers 10` for a drawing), the command that names the cause and searches for hints,
//! and each refusal's wall and CPU time is printed with its first line. Acceptance: every
//! refusal within 5 s.
//!
//! `cargo bench --bench refusals` runs them all, one at a time (planned files are listed too,
//! as not refusals); arguments that do not start with `-` keep only the files whose path
//! contains one of them (`cargo bench --bench refusals -- notch s-wall`). `PWM_BENCH_TIMEOUT`
//! (seconds, default 60) stops a run that takes longer; it is reported as such. The machine
//! is shared: the CPU time (the child's user + system) is the figure to compare, the wall
//! time includes waiting for a core.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The acceptance bound on a refusal, s.
const TARGET: f64 = 5.0;

fn main() {
    let filters: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .collect();
    let timeout = std::env::var("PWM_BENCH_TIMEOUT")
        .ok()
        .and_then(|s| s.parse::<f64>().ok())
        .unwrap_or(60.0);
    let bin = PathBuf::from(env!("CARGO_BIN_EXE_pwm-plan"));
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let files: Vec<PathBuf> = specimens(root)
        .into_iter()
        .filter(|f| {
            let name = f.to_string_lossy();
            filters.is_empty() || filters.iter().any(|k| name.contains(k.as_str()))
        })
        .collect();
    let (mut refusals, mut over) = (0, 0);
    println!("file | outcome | wall s | CPU s | first line");
    for f in &files {
        let r = run(&bin, f, timeout);
        let name = f.strip_prefix(root).unwrap_or(f).display();
        let outcome = match r.code {
            Some(0) => "planned (not a refusal)".to_string(),
            Some(c) => {
                refusals += 1;
                let slow = r.wall > TARGET;
                over += usize::from(slow);
                format!("refused, exit {c}{}", if slow { ", OVER 5 s" } else { "" })
            }
            None => {
                refusals += 1;
                over += 1;
                format!("no answer within {timeout} s")
            }
        };
        println!(
            "{name} | {outcome} | {:.2} | {:.2} | {}",
            r.wall, r.cpu, r.first_line
        );
    }
    println!("{refusals} refusal(s), {over} over {TARGET} s wall (or without an answer)");
}

/// The examples, then the fixtures in the order of `tests/data/slicers/run_baseline.py`.
fn specimens(root: &Path) -> Vec<PathBuf> {
    let listed = |dir: &str, ext: &[&str]| -> Vec<PathBuf> {
        let mut v: Vec<PathBuf> = std::fs::read_dir(root.join(dir))
            .map(|d| d.flatten().map(|e| e.path()).collect())
            .unwrap_or_default();
        v.retain(|p| {
            p.extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| ext.contains(&e))
        });
        v.sort();
        v
    };
    let mut files = listed("examples", &["svg", "gcode"]);
    for d in ["prusaslicer", "slic3r", "cura"] {
        files.extend(listed(&format!("tests/data/slicers/{d}"), &["gcode"]));
    }
    files.extend(listed("tests/data/slicers/inkscape", &["svg"]));
    files.extend(listed("tests/data/slicers/inkscape/src", &["svg"]));
    files.extend(listed("tests/data/svg", &["svg"]));
    files
}

struct Timed {
    /// The exit code; `None` when stopped at the timeout.
    code: Option<i32>,
    wall: f64,
    cpu: f64,
    first_line: String,
}

/// Runs `pwm-plan check FILE` with a timeout.
fn run(bin: &Path, file: &Path, timeout: f64) -> Timed {
    let mut cmd = Command::new(bin);
    cmd.arg("check").arg(file).arg("-q");
    if file.extension().is_some_and(|e| e == "svg") {
        cmd.args(["--layers", "10"]);
    }
    let before = children_cpu();
    let start = Instant::now();
    let mut child = cmd
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary runs");
    // Read on the side, so that many warnings cannot fill the pipe and stall the child.
    let mut stderr = child.stderr.take().expect("stderr is piped");
    let reader = std::thread::spawn(move || {
        let mut err = String::new();
        std::io::Read::read_to_string(&mut stderr, &mut err).ok();
        err
    });
    let code = loop {
        if let Some(status) = child.try_wait().expect("the child can be waited for") {
            break status.code();
        }
        if start.elapsed().as_secs_f64() > timeout {
            child.kill().ok();
            child.wait().ok();
            break None;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let wall = start.elapsed().as_secs_f64();
    let err = reader.join().unwrap_or_default();
    let first_line = err
        .lines()
        .find(|l| !l.starts_with("warning:") && !l.trim().is_empty())
        .unwrap_or("")
        .chars()
        .take(160)
        .collect();
    Timed {
        code,
        wall,
        cpu: children_cpu() - before,
        first_line,
    }
}

/// User + system time of the children waited for so far, s.
fn children_cpu() -> f64 {
    // SAFETY: getrusage writes one plain struct that it is given.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, &mut u) };
    let t = |v: libc::timeval| v.tv_sec as f64 + v.tv_usec as f64 * 1e-6;
    t(u.ru_utime) + t(u.ru_stime)
}
