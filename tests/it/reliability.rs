//! Bad inputs found by a reliability pass (issue 19, part 5): each is fed to the binary and
//! must give its documented exit code and a message that says what is wrong and where, with
//! no panic, no abort and no file left behind. The inputs that fit are in the fuzz harness's
//! regression corpus, `fuzz/regressions/`.

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::common::{Scratch, pwm_plan};

fn corpus(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fuzz/regressions")
        .join(name)
}

fn repo(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(name)
}

/// Runs `pwm-plan ARGS` in `s`: the exit code and stderr.
fn run(s: &Scratch, args: &[&str]) -> (Option<i32>, String) {
    let out = pwm_plan(s.dir.path()).args(args).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    (out.status.code(), err)
}

/// Asserts that `pwm-plan ARGS` exits with `code`, that stderr holds every needle, and that
/// nothing but `keep` is left in the scratch folder.
fn refuses(s: &Scratch, args: &[&str], code: i32, needles: &[&str], keep: &[&str]) {
    let (got, err) = run(s, args);
    assert_eq!(got, Some(code), "{args:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: `{n}` not in: {err}");
    }
    assert_eq!(files(s.dir.path(), keep), Vec::<String>::new(), "{args:?}");
}

/// The files in `dir` other than `keep`.
fn files(dir: &Path, keep: &[&str]) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| !keep.contains(&n.as_str()))
        .collect();
    v.sort();
    v
}

fn path(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn deeply_nested_groups_are_refused_and_do_not_kill_a_batch() {
    let s = Scratch::new();
    let deep = corpus("deep-groups.svg");
    let needles = [
        "deep-groups.svg: line 1, column ",
        "elements nest more than 256 levels deep",
        "overflow",
    ];
    refuses(&s, &[path(&deep)], 3, &needles, &[]);
    refuses(&s, &["check", path(&deep)], 3, &needles, &[]);
    // Entity expansions nest too, and usvg's own cap through <use> chains says what it is.
    let entity = corpus("entity-depth.svg");
    refuses(
        &s,
        &["check", path(&entity)],
        3,
        &["more than 256 levels deep"],
        &[],
    );
    let chain = corpus("use-chain.svg");
    refuses(
        &s,
        &["check", path(&chain)],
        3,
        &["<use> references nest more than 1024"],
        &[],
    );
    // In a batch, the other specimens still plan.
    let dir = s.path("batch");
    std::fs::create_dir(&dir).unwrap();
    std::fs::copy(&deep, dir.join("deep.svg")).unwrap();
    std::fs::copy(repo("examples/circle.svg"), dir.join("circle.svg")).unwrap();
    let (code, err) = run(&s, &["batch", "batch", "--rate", "10", "--json", "b.json"]);
    assert_eq!(code, Some(9), "{err}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(s.path("b.json")).unwrap()).unwrap();
    let text = summary.to_string();
    assert!(text.contains("\"exit_code\":3"), "{text}");
    assert!(text.contains("\"exit_code\":0"), "{text}");
}

#[test]
fn a_link_defined_twice_names_both_lines() {
    let s = Scratch::new();
    std::fs::copy(repo("examples/circle.svg"), s.path("circle.svg")).unwrap();
    let toml = std::fs::read_to_string(repo("robots/ridgeback_vs087.toml")).unwrap();
    s.write(
        "robot.toml",
        &toml.replace("ridgeback_vs087.urdf", "dup.urdf"),
    );
    std::fs::copy(
        repo("robots/ridgeback_vs087.collision.toml"),
        s.path("ridgeback_vs087.collision.toml"),
    )
    .unwrap();
    std::fs::copy(corpus("duplicate-link.urdf"), s.path("dup.urdf")).unwrap();
    // Lines of the two definitions, found independently of the reader.
    let text = std::fs::read_to_string(s.path("dup.urdf")).unwrap();
    let lines: Vec<usize> = text
        .lines()
        .enumerate()
        .filter(|(_, l)| l.trim_start().starts_with("<link name=\"J3\""))
        .map(|(i, _)| i + 1)
        .collect();
    assert_eq!(lines.len(), 2);
    let needle = format!(
        "link `J3` is defined twice, at lines {} and {}",
        lines[0], lines[1]
    );
    let keep = [
        "circle.svg",
        "robot.toml",
        "dup.urdf",
        "ridgeback_vs087.collision.toml",
    ];
    let args = ["circle.svg", "--robot", "robot.toml"];
    refuses(&s, &args, 4, &["dup.urdf", &needle], &keep);
    // Not XML at all.
    std::fs::copy(corpus("not-xml.urdf"), s.path("dup.urdf")).unwrap();
    refuses(&s, &args, 4, &["URDF", "dup.urdf", "not XML"], &keep);
    // A root that is not <robot>.
    s.write("dup.urdf", "<?xml version=\"1.0\"?>\n<svg/>\n");
    refuses(
        &s,
        &args,
        4,
        &["the root element is <svg> (line 2), not <robot>"],
        &keep,
    );
}

#[test]
fn robot_file_defaults_out_of_range_are_exit_4_with_the_field() {
    let s = Scratch::new();
    std::fs::copy(repo("examples/circle.svg"), s.path("circle.svg")).unwrap();
    let toml = std::fs::read_to_string(repo("robots/ridgeback_vs087.toml")).unwrap();
    let toml = toml
        .replace(
            "ridgeback_vs087.urdf",
            &path(&repo("robots/ridgeback_vs087.urdf")).replace('\\', "/"),
        )
        .replace(
            "ridgeback_vs087.collision.toml",
            &path(&repo("robots/ridgeback_vs087.collision.toml")).replace('\\', "/"),
        );
    assert!(toml.contains("\nspeed = 0.10 "));
    s.write(
        "fast.toml",
        &toml.replace("\nspeed = 0.10 ", "\nspeed = 5.0 "),
    );
    let keep = ["circle.svg", "fast.toml"];
    let needles = ["robot file `fast.toml`", "process.speed", "5", "(0, 2] m/s"];
    refuses(
        &s,
        &["circle.svg", "--robot", "fast.toml"],
        4,
        &needles,
        &keep,
    );
    refuses(
        &s,
        &["check", "circle.svg", "--robot", "fast.toml"],
        4,
        &needles,
        &keep,
    );
    // The same value on the command line is the command line's error.
    let (code, err) = run(&s, &["check", "circle.svg", "--speed", "5"]);
    assert_eq!(code, Some(2), "{err}");
    // And a good --speed overrides the bad default.
    let (code, err) = run(
        &s,
        &[
            "check",
            "circle.svg",
            "--robot",
            "fast.toml",
            "--speed",
            "0.1",
            "--rate",
            "10",
            "--no-hints",
            "-q",
        ],
    );
    assert_eq!(code, Some(0), "{err}");
}

#[test]
fn values_a_gcode_file_brings_are_exit_3_with_the_file() {
    let s = Scratch::new();
    // A feed rate of 3 m/s (180,000 mm/min) for every extruding move.
    s.write(
        "fast.gcode",
        "G21\nG90\nM82\nG1 X0 Y0 Z10 F180000\nG1 X1000 Y0 E10\nG1 X1000 Y400 E20\n",
    );
    let needles = [
        "fast.gcode",
        "extrusion feed rate (F)",
        // The F word is on line 4; the first move that extrudes at it on line 5.
        "its first extrusion at line 5",
        "3 from the file",
        "(0, 2] m/s",
    ];
    refuses(&s, &["check", "fast.gcode"], 3, &needles, &["fast.gcode"]);
    // --speed takes the file's feed rate out of it.
    let (code, err) = run(
        &s,
        &[
            "check",
            "fast.gcode",
            "--speed",
            "0.1",
            "--rate",
            "10",
            "--no-hints",
            "-q",
        ],
    );
    assert_ne!(code, Some(3), "{err}");
    // Layers rising 0.3 m at once.
    s.write(
        "tall.gcode",
        "G21\nG90\nM82\nG1 X0 Y0 Z300 F6000\nG1 X1000 Y0 E10\nG1 X1000 Y400 E20\n",
    );
    let needles = [
        "tall.gcode",
        "tallest layer",
        "0.3 from the file, at layer 0 (line 5)",
        "(0, 0.2] m",
    ];
    refuses(
        &s,
        &["check", "tall.gcode"],
        3,
        &needles,
        &["fast.gcode", "tall.gcode"],
    );
    // A rise of 0.3 − 0.02 m prints as the file's numbers make it, not 0.27999999999999997.
    s.write(
        "taller.gcode",
        "G21\nG90\nM82\nG1 X0 Y0 Z20 F6000\nG1 X1000 Y0 E10\nG1 Z300\nG1 X0 Y0 E20\n",
    );
    refuses(
        &s,
        &["check", "taller.gcode"],
        3,
        &["tallest layer", "m 0.28 from the file"],
        &["fast.gcode", "tall.gcode", "taller.gcode"],
    );
    std::fs::remove_file(s.path("taller.gcode")).unwrap();
    // A 10 mm layer, then one 2 mm above it: under the nozzle–layer clearance.
    s.write(
        "thin.gcode",
        "G21\nG90\nM83\nG1 Z10 F720\nG1 X0 Y0\nG1 X1000 Y0 E10\nG1 X1000 Y400 E10\n\
         G1 Z12\nG1 X0 Y0\nG1 X1000 Y0 E10\nG1 X1000 Y400 E10\n",
    );
    let needles = [
        "thin.gcode",
        "layer's rise of Z above the layer under it",
        "0.002 from the file, at layer 1 (line 10)",
        "collision.nozzle_layer_clearance",
    ];
    refuses(
        &s,
        &["check", "thin.gcode"],
        3,
        &needles,
        &["fast.gcode", "tall.gcode", "thin.gcode"],
    );
    // More than 100,000 layers.
    let mut many = String::from("G21\nG90\nM83\nG1 X0 Y0 F6000\n");
    for k in 1..=100_001 {
        let x = if k % 2 == 0 { 0 } else { 200 };
        many.push_str(&format!("G1 Z{:.3}\nG1 X{x} E1\n", k as f64 * 0.002));
    }
    s.write("many.gcode", &many);
    let needles = [
        "many.gcode",
        "layer count 100001 from the file, at layer 100000 (line 200006)",
        "more than 100000 layers",
    ];
    let keep = ["fast.gcode", "tall.gcode", "thin.gcode", "many.gcode"];
    refuses(&s, &["check", "many.gcode"], 3, &needles, &keep);
    // --layers given with G-code is still the command line's error.
    let (code, err) = run(&s, &["check", "tall.gcode", "--layers", "3"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("brings its own layers"), "{err}");
}

#[test]
fn a_gcode_file_with_a_byte_order_mark_reads_like_one_without() {
    let s = Scratch::new();
    std::fs::create_dir(s.path("bom")).unwrap();
    std::fs::copy(corpus("bom.gcode"), s.path("bom/specimen.gcode")).unwrap();
    std::fs::copy(
        repo("examples/small-specimen.gcode"),
        s.path("specimen.gcode"),
    )
    .unwrap();
    assert!(
        std::fs::read(s.path("bom/specimen.gcode"))
            .unwrap()
            .starts_with(b"\xef\xbb\xbf")
    );
    let check = |dir: &Path| {
        let out = pwm_plan(dir)
            .args(["check", "specimen.gcode", "--rate", "10", "--no-hints"])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        (out.stdout, out.stderr)
    };
    assert_eq!(check(&s.path("bom")), check(s.dir.path()));
}

#[test]
fn nan_in_gcode_is_named_as_not_a_number() {
    let s = Scratch::new();
    let nan = corpus("nan.gcode");
    let needles = [
        "nan.gcode: line 4",
        "X NaN: NaN and infinity are not numbers",
    ];
    refuses(&s, &["check", path(&nan)], 3, &needles, &[]);
    s.write("inf.gcode", "G21\nG1 X0 Y0 Z10 F6000\nG1 X10 Y-inf E1\n");
    let needles = [
        "inf.gcode: line 3",
        "Y-inf: NaN and infinity are not numbers",
    ];
    refuses(&s, &["check", "inf.gcode"], 3, &needles, &["inf.gcode"]);
}

#[test]
fn size_limits_refuse_before_memory_grows() {
    let s = Scratch::new();
    // 300,000 points in 7 MB: refused while reading, not after planning for minutes (a
    // million reached 12 GB).
    let mut svg = String::from(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"300cm\" height=\"300cm\" \
         viewBox=\"0 0 3000 3000\"><polygon id=\"dense\" points=\"",
    );
    for k in 0..300_000 {
        let a = k as f64 * std::f64::consts::TAU / 3e5;
        svg.push_str(&format!(
            "{:.4},{:.4} ",
            1500.0 + 1000.0 * a.cos(),
            1500.0 + 1000.0 * a.sin()
        ));
    }
    svg.push_str("\"/></svg>");
    s.write("dense.svg", &svg);
    let needles = [
        "dense.svg",
        "element id \"dense\"",
        "more than 200000 points",
    ];
    refuses(&s, &["check", "dense.svg"], 3, &needles, &["dense.svg"]);
    // Path data over 8 MiB in one attribute: refused before usvg parses it.
    let long = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"100cm\" height=\"100cm\"><path id=\"p\" \
         d=\"M 0 0 L 1 1{}\"/></svg>",
        " ".repeat(9 << 20)
    );
    s.write("long.svg", &long);
    let needles = [
        "long.svg",
        "<path id=\"p\">",
        "attribute d is longer than 8 MiB",
    ];
    refuses(
        &s,
        &["check", "long.svg"],
        3,
        &needles,
        &["dense.svg", "long.svg"],
    );
    // A file over 64 MiB, and an endless device, are refused after reading the cap.
    let big = std::fs::File::create(s.path("big.svg")).unwrap();
    big.set_len(65 << 20).unwrap();
    let keep = ["dense.svg", "long.svg", "big.svg"];
    refuses(
        &s,
        &["check", "big.svg"],
        3,
        &["big.svg", "the file is larger than 64 MiB"],
        &keep,
    );
    if Path::new("/dev/zero").exists() {
        let needles = ["/dev/zero", "the file is larger than 64 MiB"];
        refuses(&s, &["check", "/dev/zero"], 3, &needles, &keep);
    }
    // G-code: too many lines, and a line too long.
    s.write("lines.gcode", &"\n".repeat(10_000_001));
    let needles = ["lines.gcode", "line 10000001", "more than 10000000 lines"];
    let keep = ["dense.svg", "long.svg", "big.svg", "lines.gcode"];
    refuses(&s, &["check", "lines.gcode"], 3, &needles, &keep);
    s.write("wide.gcode", &format!("G21\n;{}\n", "x".repeat(70_000)));
    let needles = ["wide.gcode", "line 2", "longer than 64 KiB"];
    let keep = [
        "dense.svg",
        "long.svg",
        "big.svg",
        "lines.gcode",
        "wide.gcode",
    ];
    refuses(&s, &["check", "wide.gcode"], 3, &needles, &keep);
}

#[test]
fn wrong_units_are_refused_or_warned_and_the_extent_is_reported() {
    let s = Scratch::new();
    let km = corpus("kilometre.svg");
    let needles = [
        "kilometre.svg",
        "spans 1000.000 m × 0.000 m",
        "more than 200 m",
        "check the units",
    ];
    refuses(&s, &[path(&km)], 3, &needles, &[]);
    // A 1.9 mm × 0.7 mm rectangle (a drawing in metres read as millimetres) is under one
    // bead width.
    s.write(
        "tiny.svg",
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"2.1mm\" height=\"1mm\" \
         viewBox=\"0 0 2.1 1\"><rect x=\"0.1\" y=\"0.1\" width=\"1.9\" height=\"0.7\"/></svg>",
    );
    let needles = [
        "tiny.svg",
        "less than one bead width (30 mm)",
        "check the units",
    ];
    refuses(&s, &["check", "tiny.svg"], 3, &needles, &["tiny.svg"]);
    // 60 m: planned (or refused by the planner), with the warning on stderr.
    s.write(
        "long.svg",
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"6100cm\" height=\"100cm\" \
         viewBox=\"0 0 61 1\"><path d=\"M 0.5 0.5 H 60.5\"/></svg>",
    );
    let (_, err) = run(&s, &["check", "long.svg", "--rate", "1", "--no-hints"]);
    assert!(
        err.contains("warning: long.svg: the specimen spans 60.000 m × 0.000 m, more than 50 m")
            && err.contains("check the units"),
        "{err}"
    );
    // The extent is in the summary and in the report.
    std::fs::copy(repo("examples/circle.svg"), s.path("circle.svg")).unwrap();
    let out = pwm_plan(s.dir.path())
        .args(["circle.svg", "--rate", "10", "--no-speed-search"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("  extent 0.600 m × 0.600 m (x 0.100 to 0.700 m"),
        "{stdout}"
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(s.path("circle.report.json")).unwrap())
            .unwrap();
    let size = &report["inputs"]["extent"]["size"];
    // The drawing: a 30 cm radius circle.
    for axis in 0..2 {
        assert!((size[axis].as_f64().unwrap() - 0.6).abs() < 1e-6, "{size}");
    }
}

#[test]
fn invisible_shapes_are_skipped_alike_and_named() {
    let s = Scratch::new();
    let svg = corpus("invisible.svg");
    let out = pwm_plan(s.dir.path())
        .args(["check", path(&svg), "--rate", "10", "--no-hints"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    for needle in [
        "3 invisible shape(s) not printed",
        "id \"guide\" (neither fill nor stroke)",
        "id \"hidden\" (visibility hidden)",
        "<g id=\"layer2\"> (display none, 1 shape(s))",
    ] {
        assert!(err.contains(needle), "`{needle}` not in {err}");
    }
    // Only the visible 30 cm circle was planned.
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("extent 0.600 m × 0.600 m"), "{stdout}");
    // All invisible: nothing to print.
    s.write(
        "none.svg",
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"100cm\" height=\"100cm\" viewBox=\"0 0 1 1\">\
         <circle id=\"c\" cx=\"0.5\" cy=\"0.5\" r=\"0.3\" fill=\"none\"/></svg>",
    );
    let needles = [
        "no drawable path",
        "every shape is invisible",
        "id \"c\" (neither fill nor stroke)",
    ];
    refuses(&s, &["check", "none.svg"], 3, &needles, &["none.svg"]);
}

/// Starts a long plan (the paper specimen, 30 layers at 10 kHz: 15 million rows) in `s`,
/// waits until its temporary trajectory has data, sends `signal`, and returns the exit code.
fn interrupt(s: &Scratch, signal: &str) -> Option<i32> {
    let bin = assert_cmd::cargo::cargo_bin("pwm-plan");
    let mut child = Command::new(bin)
        .current_dir(s.dir.path())
        .args([
            "paper.svg",
            "--layers",
            "30",
            "--rate",
            "10000",
            "--no-speed-search",
            "-q",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    loop {
        let temp = std::fs::read_dir(s.dir.path()).unwrap().any(|e| {
            let e = e.unwrap();
            let name = e.file_name().to_string_lossy().into_owned();
            name.starts_with(".paper.trajectory.csv.") && e.metadata().unwrap().len() > 0
        });
        if temp {
            break;
        }
        if let Some(status) = child.try_wait().unwrap() {
            let mut err = String::new();
            std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut err).unwrap();
            panic!("the plan ended before it was interrupted: {status}: {err}");
        }
        assert!(
            start.elapsed() < Duration::from_secs(600),
            "no temporary file appeared"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let sent = Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status()
        .unwrap();
    assert!(sent.success());
    let status = child.wait().unwrap();
    status.code()
}

#[test]
#[cfg(unix)]
fn ctrl_c_and_sigterm_leave_no_temporary_file() {
    let s = Scratch::new();
    let mut f = std::fs::File::create(s.path("paper.svg")).unwrap();
    f.write_all(&std::fs::read(repo("examples/paper-specimen.svg")).unwrap())
        .unwrap();
    for (signal, code) in [("-INT", 130), ("-TERM", 143)] {
        assert_eq!(interrupt(&s, signal), Some(code), "{signal}");
        assert_eq!(
            files(s.dir.path(), &["paper.svg"]),
            Vec::<String>::new(),
            "{signal}"
        );
    }
}
