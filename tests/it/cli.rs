//! `pwm-plan check`: plans and checks, writes nothing, and on failure names the cause, the
//! place and a hint.

use crate::common::{SMALL_COLUMN, Scratch, pwm_plan};

const PAPER: &str = include_str!("../../examples/paper-specimen.svg");
const NOTCH: &str = include_str!("../../examples/notch.svg");

fn run(s: &Scratch, args: &[&str]) -> (i32, String, String) {
    let out = pwm_plan(s.dir.path()).args(args).output().unwrap();
    (
        out.status.code().unwrap(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Files in the scratch folder other than `keep`.
fn left(s: &Scratch, keep: &[&str]) -> Vec<String> {
    std::fs::read_dir(s.dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| !keep.contains(&n.as_str()))
        .collect()
}

#[test]
fn check_passes_with_the_worst_margin_and_writes_nothing() {
    let s = Scratch::new();
    s.write("paper.svg", PAPER);
    let (code, out, err) = run(&s, &["check", "paper.svg", "--layers", "2"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.starts_with("ok paper.svg"), "{out}");
    assert!(
        out.contains("worst margin: ") && out.contains("headroom"),
        "{out}"
    );
    assert!(left(&s, &["paper.svg"]).is_empty());
}

#[test]
fn a_notch_narrower_than_the_base_is_refused_with_its_place() {
    let s = Scratch::new();
    s.write("notch.svg", NOTCH);
    let (code, _, err) = run(&s, &["check", "notch.svg"]);
    assert_eq!(code, 5, "{err}");
    // The notch is 0.5 m wide, x = 1.05 … 1.55 m, its mouth at y = -0.1 m.
    assert!(err.contains("narrow place: a gap 0.500 m wide"), "{err}");
    assert!(
        err.contains("(1.550, -0.105)") && err.contains("(1.050, -0.105)"),
        "{err}"
    );
    assert!(err.contains("where the base needs 0.923 m"), "{err}");
    assert!(
        err.contains("hint: widen the gap at (1.300, -0.105) m"),
        "{err}"
    );
    // And the planner's own place of failure: on the notch's wall.
    assert!(err.contains("nozzle at (1.550,"), "{err}");
    assert!(left(&s, &["notch.svg"]).is_empty());
}

#[test]
fn a_speed_limit_gets_the_highest_speed_that_plans() {
    let s = Scratch::new();
    s.write("paper.svg", PAPER);
    let (code, _, err) = run(&s, &["check", "paper.svg", "--speed", "1.5"]);
    assert_eq!(code, 5, "{err}");
    // At 1.5 m/s the base cannot take the corners: its acceleration limit binds first.
    assert!(err.contains("cause: base acceleration limit"), "{err}");
    let hint = err
        .lines()
        .find(|l| l.contains("hint: the highest nozzle speed that plans"))
        .unwrap_or_else(|| panic!("{err}"));
    let speed: f64 = hint
        .split("--speed ")
        .nth(1)
        .unwrap()
        .trim_end_matches(')')
        .parse()
        .unwrap();
    assert!(speed > 0.1 && speed < 1.5, "{speed}");
    // The hint is true: that speed plans, and a little more does not.
    let v = format!("{speed}");
    let (code, _, err) = run(&s, &["check", "paper.svg", "--speed", &v]);
    assert_eq!(code, 0, "{err}");
    // The search resolves 1/128 of the failing speed: two steps more does not plan.
    let v = format!("{}", speed + 2.0 * 1.5 / 128.0);
    let (code, _, _) = run(&s, &["check", "paper.svg", "--speed", &v, "--no-hints"]);
    assert_eq!(code, 5);
}

#[test]
fn a_given_base_offset_that_hits_the_wall_gets_one_that_works() {
    let s = Scratch::new();
    s.write("paper.svg", PAPER);
    let (code, _, err) = run(&s, &["check", "paper.svg", "--base-offset", "0.3"]);
    assert_eq!(code, 5, "{err}");
    assert!(err.contains("cause: base does not fit"), "{err}");
    let hint = err
        .lines()
        .find(|l| l.contains("hint: base offset"))
        .unwrap_or_else(|| panic!("{err}"));
    let d = hint.split("--base-offset ").nth(1).unwrap();
    let d = d.split(',').next().unwrap();
    let (code, _, err) = run(&s, &["check", "paper.svg", "--base-offset", d]);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn a_given_base_offset_that_only_the_ring_refuses_gets_a_hint_to_leave_it_out() {
    // A 12 cm column: with an offset `auto` is the ring alone, and circling the column the
    // base passes its acceleration limit; without one the base stands still beside it.
    let column = SMALL_COLUMN;
    let s = Scratch::new();
    let given = ["check", column, "--rate", "20", "--base-offset", "0.55"];
    let (code, _, err) = run(&s, &given);
    assert_eq!(code, 5, "{err}");
    assert!(
        err.contains("hint: without --base-offset it plans"),
        "{err}"
    );
    // The hint is true; and where the offset is not what fails, it is not given.
    let (code, _, err) = run(&s, &given[..4]);
    assert_eq!(code, 0, "{err}");
    let too_fast = [&given[..], &["--speed", "1.5"]].concat();
    let (code, _, err) = run(&s, &too_fast);
    assert_eq!(code, 5, "{err}");
    assert!(!err.contains("--base-offset it plans"), "{err}");
}

#[test]
fn a_rate_too_low_to_track_gets_a_rate_that_plans() {
    let s = Scratch::new();
    s.write("paper.svg", PAPER);
    // At 5 Hz the nozzle moves 20 mm a sample: one IK step a sample falls behind by more
    // than the 0.1 mm tolerance.
    let (code, _, err) = run(&s, &["check", "paper.svg", "--rate", "5"]);
    assert_eq!(code, 5, "{err}");
    assert!(err.contains("IK tracking error"), "{err}");
    let hint = err
        .lines()
        .find(|l| l.contains("hint: at --rate "))
        .unwrap_or_else(|| panic!("{err}"));
    assert!(
        hint.contains("at 5 Hz the nozzle moves 20.0 mm a step"),
        "{hint}"
    );
    let r = hint
        .split("--rate ")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap();
    assert_eq!(r, "10", "{hint}");
    // The hint is true: that rate plans.
    let (code, _, err) = run(&s, &["check", "paper.svg", "--rate", r]);
    assert_eq!(code, 0, "{err}");
    // Where the nozzle moves little between samples, the rate is not what fails: a base
    // offset beyond the reach gets no rate hint.
    let (code, _, err) = run(&s, &["check", "paper.svg", "--base-offset", "0.9"]);
    assert_eq!(code, 5, "{err}");
    assert!(!err.contains("hint: at --rate"), "{err}");
}

#[test]
fn check_uses_the_same_exit_codes_as_plan() {
    let s = Scratch::new();
    s.write("paper.svg", PAPER);
    assert_eq!(run(&s, &["check", "missing.svg"]).0, 3);
    assert_eq!(run(&s, &["check", "paper.svg", "--layers", "0"]).0, 2);
    assert_eq!(
        run(&s, &["check", "paper.svg", "--robot", "none.toml"]).0,
        4
    );
    assert_eq!(run(&s, &["check"]).0, 2);
}

/// A summary that cannot be printed is an output error, not a panic; a reader that went away
/// is nothing (the files are written by then).
#[test]
fn a_stdout_that_cannot_be_written_is_exit_6_and_a_closed_pipe_is_not_an_error() {
    let s = Scratch::new();
    s.write("paper.svg", PAPER);
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .unwrap();
    let bin = || {
        let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_pwm-plan"));
        c.current_dir(s.dir.path());
        c
    };
    let out = bin()
        .args(["check", "paper.svg"])
        .stdout(full)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(6), "{err}");
    assert!(err.contains("standard output: No space left"), "{err}");
    assert!(!err.contains("panicked"), "{err}");

    // The reading end closed before the summary is printed.
    let mut child = bin()
        .args(["paper.svg", "--no-speed-search", "-o", "p.csv"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(s.path("p.csv").exists());
}

/// No output replaces a file the run read, whichever option named it (the robot's URDF and
/// pieces beside its TOML, a floor, a marker layout); two outputs of one path are refused.
#[test]
fn no_output_replaces_any_input_file() {
    let s = Scratch::new();
    s.write("paper.svg", PAPER);
    let robots = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("robots");
    let rob = s.path("rob");
    std::fs::create_dir_all(rob.join("meshes")).unwrap();
    for entry in [
        "ridgeback_vs087.toml",
        "ridgeback_vs087.urdf",
        "ridgeback_vs087.collision.toml",
    ] {
        std::fs::copy(robots.join(entry), rob.join(entry)).unwrap();
    }
    for e in std::fs::read_dir(robots.join("meshes")).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), rob.join("meshes").join(e.file_name())).unwrap();
    }
    s.write("flat.csv", "x,y,z\n-5,-5,0\n5,-5,0\n-5,5,0\n5,5,0\n");
    let toml = "rob/ridgeback_vs087.toml";
    let cases: [&[&str]; 4] = [
        &[
            "paper.svg",
            "--robot",
            toml,
            "--report",
            "rob/ridgeback_vs087.urdf",
        ],
        &[
            "paper.svg",
            "--robot",
            toml,
            "-o",
            "rob/meshes/J2.pieces.obj",
        ],
        &["paper.svg", "--floor", "flat.csv", "-o", "flat.csv"],
        &["paper.svg", "--floor", "flat.csv", "--report", "flat.csv"],
    ];
    for args in cases {
        let target = args.last().unwrap();
        let before = std::fs::read(s.path(target)).unwrap();
        let (code, _, err) = run(&s, &[args, &["--no-speed-search", "-q"]].concat());
        assert_eq!(code, 6, "{args:?}: {err}");
        assert!(err.contains("the same file as an input"), "{err}");
        assert_eq!(std::fs::read(s.path(target)).unwrap(), before, "{args:?}");
    }

    let (code, _, err) = run(&s, &["paper.svg", "--no-speed-search", "-q", "-o", "t.csv"]);
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = run(&s, &["markers", "t.csv", "-q", "-o", "m.csv"]);
    assert_eq!(code, 0, "{err}");
    let before = std::fs::read(s.path("m.csv")).unwrap();
    let (code, _, err) = run(
        &s,
        &[
            "simulate",
            "t.csv",
            "--markers",
            "m.csv",
            "--metrics",
            "m.csv",
            "-q",
        ],
    );
    assert_eq!(code, 6, "{err}");
    assert_eq!(std::fs::read(s.path("m.csv")).unwrap(), before);
    let (code, _, err) = run(
        &s,
        &["simulate", "t.csv", "-o", "x", "--metrics", "x", "-q"],
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("would both be written to x"), "{err}");
    assert!(!s.path("x").exists());
    let (code, _, err) = run(&s, &["simulate", "t.csv", "--laps", "1001", "-q"]);
    assert_eq!(code, 2, "{err}");
    // A negative delay is read as a number, and refused as one.
    let (code, _, err) = run(&s, &["simulate", "t.csv", "--delay", "-1", "-q"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("delay") && !err.contains("unexpected argument"),
        "{err}"
    );
}

/// A run that fails on one of its outputs writes none: a folder for the figures that cannot
/// be one is refused before planning, and a report that cannot be copied into its device
/// leaves the trajectory's old file as it was.
#[test]
fn a_run_failing_on_one_output_writes_none() {
    let s = Scratch::new();
    s.write("paper.svg", PAPER);
    s.write("old.csv", "old\n");
    let base = ["paper.svg", "--no-speed-search", "-q", "--layers", "1"];
    for plot in ["/dev/null/plots", "old.csv", "t.csv"] {
        let args = [
            &base[..],
            &["-o", "t.csv", "--report", "t.json", "--plot", plot],
        ]
        .concat();
        let (code, _, err) = run(&s, &args);
        assert_eq!(code, 6, "{plot}: {err}");
        assert!(
            !s.path("t.csv").exists() && !s.path("t.json").exists(),
            "{plot}"
        );
    }
    let (code, _, err) = run(
        &s,
        &[&base[..], &["-o", "old.csv", "--report", "/dev/full"]].concat(),
    );
    assert_eq!(code, 6, "{err}");
    assert_eq!(std::fs::read_to_string(s.path("old.csv")).unwrap(), "old\n");
    assert!(
        left(&s, &["paper.svg", "old.csv"]).is_empty(),
        "{:?}",
        left(&s, &[])
    );

    // The same for plot's folder, before the trajectory is read; batch's must exist.
    let (code, _, err) = run(&s, &["plot", "old.csv", "-q", "-o", "old.csv"]);
    assert_eq!(code, 6, "{err}");
    assert!(err.contains("old.csv: not a folder"), "{err}");
    let (code, _, err) = run(&s, &["batch", "paper.svg", "-q", "--out-dir", "missing"]);
    assert_eq!(code, 6, "{err}");
    assert!(err.contains("--out-dir does not exist"), "{err}");
}
