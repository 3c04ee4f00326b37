//! Every kind of bad input gives a clear message, its documented exit code, no panic and no
//! output file; and a short run of the fuzz harness's mutator over the readers.

#[path = "../../fuzz/mutate.rs"]
mod mutate;

use std::path::{Path, PathBuf};

use crate::common::{Scratch, pwm_plan, robot_variant};
use proptest::prelude::*;

const PAPER: &str = include_str!("../../examples/paper-specimen.svg");

fn bad(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/bad")
        .join(name)
}

/// Files in the scratch folder that the test did not put there.
fn new_files(s: &Scratch, inputs: &[&str]) -> Vec<String> {
    std::fs::read_dir(s.dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| !inputs.contains(&n.as_str()))
        .collect()
}

/// Runs `pwm-plan ARGS` in `s`; asserts the exit code, that stderr has every `needle`, that
/// nothing panicked and that no file appeared besides `inputs`.
fn refuses(s: &Scratch, args: &[&str], code: i32, needles: &[&str], inputs: &[&str]) -> String {
    let out = pwm_plan(s.dir.path()).args(args).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(code), "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    assert!(
        err.starts_with("pwm-plan: error: ") || code == 2,
        "{args:?}: {err}"
    );
    for n in needles {
        assert!(err.contains(n), "{args:?}: `{n}` not in: {err}");
    }
    assert_eq!(
        new_files(s, inputs),
        Vec::<String>::new(),
        "{args:?}: partial output"
    );
    err
}

#[test]
fn unreadable_specimens_are_exit_3_with_the_reason() {
    let cases: &[(&str, &[&str])] = &[
        ("empty.svg", &["empty.svg", "not a readable SVG drawing"]),
        (
            "not-xml.svg",
            &["not a readable SVG drawing", "unknown token"],
        ),
        ("binary.svg", &["not a readable SVG drawing", "UTF-8"]),
        ("gzip-garbage.svgz", &["not a readable SVG drawing", "GZip"]),
        ("truncated.svg", &["not a readable SVG drawing"]),
        (
            "text-only.svg",
            &["no drawable path", "only text", "convert the text to paths"],
        ),
        (
            "zero-size.svg",
            &["no drawable path", "zero or negative size"],
        ),
        ("degenerate.svg", &["degenerate", "area"]),
        ("enormous.svg", &["element id \"far\"", "beyond ±10000 m"]),
        (
            "microscopic.svg",
            &["element id \"speck\"", "degenerate", "zero length"],
        ),
        ("nan.svg", &["<path id=\"p\">", "attribute d=", "invalid"]),
        (
            "infinity.svg",
            &["<rect id=\"r\">", "x=\"1e400\"", "invalid"],
        ),
        (
            "unknown-units.svg",
            &["<svg>", "width=\"10furlong\"", "invalid"],
        ),
        // G-code under a name that is neither SVG's nor G-code's: it says how it was read.
        (
            "gcode-named.txt",
            &[
                "not a readable SVG drawing",
                "read as SVG, the name's extension",
            ],
        ),
        // The speed is the file's: its feed rate is what to fix, not an option.
        (
            "feed-rate-crawl.gcode",
            &[
                "feed-rate-crawl.gcode",
                "feed rate",
                "10^9 samples",
                "F words",
            ],
        ),
    ];
    let s = Scratch::new();
    for (file, needles) in cases {
        let path = bad(file);
        let p = path.to_str().unwrap();
        refuses(&s, &[p], 3, needles, &[]);
        refuses(&s, &["check", p], 3, needles, &[]);
    }
    refuses(
        &s,
        &["missing.svg"],
        3,
        &["missing.svg", "cannot read"],
        &[],
    );
    // A folder is not a specimen.
    let dir = bad("robot");
    refuses(&s, &[dir.to_str().unwrap()], 3, &["cannot read"], &[]);
}

#[test]
fn bad_options_are_exit_2_and_name_the_option() {
    let s = Scratch::new();
    s.write("paper.svg", PAPER);
    let cases: &[(&[&str], &str)] = &[
        (&["--layers", "0"], "invalid layers 0"),
        (&["--layers", "-1"], "invalid value '-1' for '--layers"),
        (&["--layers", "1000000"], "more than 100000 layers"),
        (&["--speed", "-0.1"], "invalid speed -0.1"),
        (&["--speed", "0"], "invalid speed 0"),
        (&["--speed", "1e9"], "invalid speed 1000000000"),
        (&["--speed", "NaN"], "invalid speed NaN"),
        (&["--speed", "inf"], "invalid speed inf"),
        (&["--speed", "fast"], "--speed"),
        (&["--layer-height", "0"], "invalid layer height 0"),
        (&["--layer-height", "-0.01"], "invalid layer height"),
        (&["--layer-height", "5"], "invalid layer height 5"),
        // Under the nozzle–layer clearance (3 mm), once layers stack.
        (
            &["--layer-height", "0.002", "--layers", "2"],
            "invalid layer height 0.002: must be at least the robot's \
             collision.nozzle_layer_clearance",
        ),
        (&["--rate", "0"], "invalid rate 0"),
        (&["--base-offset", "-1"], "invalid base offset"),
        // The searched path has no offset to take: not planned without it, silently.
        (
            &["--base-path", "search", "--base-offset", "0.6"],
            "invalid base offset 0.6: the searched base path chooses its own",
        ),
        (&["--frobnicate"], "--frobnicate"),
        // Each value in range, together 5·10¹⁰ samples: refused before planning.
        (
            &["--layers", "100000", "--rate", "10000"],
            "more than 10^9 samples",
        ),
    ];
    for (args, needle) in cases {
        let mut all = vec!["paper.svg"];
        all.extend_from_slice(args);
        refuses(&s, &all, 2, &[needle], &["paper.svg"]);
        let mut all = vec!["check", "paper.svg"];
        all.extend_from_slice(args);
        refuses(&s, &all, 2, &[needle], &["paper.svg"]);
    }
}

#[test]
fn bad_robot_files_are_exit_4_and_name_the_file() {
    let s = Scratch::new();
    s.write("paper.svg", PAPER);
    let builtin_urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/ridgeback_vs087.urdf");
    let cases: &[(PathBuf, &[&str])] = &[
        (
            s.path("missing.toml"),
            &["cannot read robot file", "missing.toml"],
        ),
        (
            bad("robot/bad-syntax.toml"),
            &["robot file", "bad-syntax.toml", "line 2"],
        ),
        (
            robot_variant(
                &s,
                "bad-urdf.toml",
                &[(builtin_urdf, bad("robot/bad.urdf").to_str().unwrap())],
            ),
            &["URDF", "bad.urdf"],
        ),
        (
            robot_variant(&s, "missing-urdf.toml", &[(builtin_urdf, "missing.urdf")]),
            &["cannot read URDF", "missing.urdf"],
        ),
        (
            robot_variant(
                &s,
                "negative-velocity.toml",
                &[(
                    "max_velocity = [1.1, 1.1, 2.0]",
                    "max_velocity = [1.1, -1.1, 2.0]",
                )],
            ),
            &["base.max_velocity[1]", "-1.1", "must be finite and > 0"],
        ),
    ];
    let inputs = [
        "paper.svg",
        "bad-urdf.toml",
        "missing-urdf.toml",
        "negative-velocity.toml",
    ];
    for (robot, needles) in cases {
        let r = robot.to_str().unwrap();
        refuses(&s, &["paper.svg", "--robot", r], 4, needles, &inputs);
        refuses(
            &s,
            &["check", "paper.svg", "--robot", r],
            4,
            needles,
            &inputs,
        );
    }
}

#[test]
fn bad_output_paths_are_exit_6_and_leave_nothing() {
    let s = Scratch::new();
    s.write("paper.svg", PAPER);
    std::fs::create_dir(s.path("folder")).unwrap();
    s.write("afile", "");
    let inputs = ["paper.svg", "folder", "afile"];
    let cases: &[(&[&str], &str)] = &[
        (
            &["-o", "paper.svg"],
            "the output path is the same file as an input",
        ),
        (
            &["-o", "./paper.svg"],
            "the output path is the same file as an input",
        ),
        (
            &["--report", "paper.svg"],
            "the output path is the same file as an input",
        ),
        (&["-o", "missing/plan.csv"], "missing/plan.csv"),
        (&["-o", "afile/plan.csv"], "afile/plan.csv"),
        (&["-o", "folder"], "is a folder, not a file"),
        // The trajectory could be written but the report cannot: neither appears.
        (
            &["-o", "plan.csv", "--report", "missing/plan.json"],
            "missing/plan.json",
        ),
    ];
    for (args, needle) in cases {
        let mut all = vec!["paper.svg", "--layers", "1"];
        all.extend_from_slice(args);
        refuses(&s, &all, 6, &[needle], &inputs);
    }
    assert!(
        std::fs::read_dir(s.path("folder"))
            .unwrap()
            .next()
            .is_none()
    );
    refuses(
        &s,
        &["paper.svg", "-o", "same", "--report", "same"],
        2,
        &["both be written to same"],
        &inputs,
    );
}

#[test]
fn infeasible_plans_are_exit_5_with_cause_place_and_a_pointer_to_check() {
    let s = Scratch::new();
    s.write("paper.svg", PAPER);
    refuses(
        &s,
        &["paper.svg", "--speed", "1.5"],
        5,
        &[
            "error: paper.svg: base acceleration limit",
            "layer 0, t = ",
            "nozzle at (",
            "pwm-plan check",
        ],
        &["paper.svg"],
    );
}

/// The readers, on one input: they may refuse it, never panic.
fn read_all(data: &[u8]) {
    let _ = pwm_plan::io::specimen::read_svg(data, "prop.svg");
    let text = String::from_utf8_lossy(data);
    let _ = pwm_plan::io::specimen::read_gcode(&text, "prop.gcode");
    let _ = pwm_plan::robot::Robot::from_strs(&text, mutate::URDF, "prop.toml");
    let _ = pwm_plan::robot::Robot::from_strs(mutate::TOML, &text, "prop");
    let _ = pwm_plan::io::trajectory::read_trajectory_from(data, Path::new("prop.csv"));
}

#[test]
fn the_regression_corpus_panics_no_reader() {
    let corpus = mutate::regressions();
    assert!(corpus.len() >= 9, "{}", corpus.len());
    for (name, data) in &corpus {
        read_all(data);
        // Each is a bad input to the reader of its kind.
        let text = String::from_utf8_lossy(data);
        let refused = match name.rsplit('.').next().unwrap_or("") {
            "svg" => pwm_plan::io::specimen::read_svg(data, name).is_err(),
            "urdf" => pwm_plan::robot::Robot::from_strs(mutate::TOML, &text, name).is_err(),
            // The byte-order mark is skipped: the file reads.
            "gcode" if name.starts_with("bom") => {
                pwm_plan::io::specimen::read_gcode(&text, name).is_ok()
            }
            "gcode" => pwm_plan::io::specimen::read_gcode(&text, name).is_err(),
            _ => true,
        };
        // invisible.svg reads (its visible circle), with a warning.
        let warned = name == "invisible.svg"
            && pwm_plan::io::specimen::read_svg(data, name)
                .is_ok_and(|d| d.contours.len() == 1 && d.warnings.len() == 1);
        // kilometre.svg reads; the extent check at the command line refuses it.
        assert!(refused || warned || name == "kilometre.svg", "{name}");
    }
}

#[test]
fn the_fuzz_mutator_finds_no_panic_in_a_short_run() {
    // The full run is `cargo run --example fuzz_readers -- 1000000`; this is its first 300
    // inputs of each kind, with the same mutator.
    let mut rng = mutate::Rng::new(2024);
    let toml: &[&[u8]] = &[mutate::TOML.as_bytes()];
    let urdf: &[&[u8]] = &[mutate::URDF.as_bytes()];
    for _ in 0..300 {
        let svg = mutate::input(&mut rng, mutate::SVG_SEEDS);
        let _ = pwm_plan::io::specimen::read_svg(&svg, "fuzz.svg");
        let t = mutate::input(&mut rng, toml);
        let _ = pwm_plan::robot::Robot::from_strs(&String::from_utf8_lossy(&t), mutate::URDF, "f");
        let u = mutate::input(&mut rng, urdf);
        let _ = pwm_plan::robot::Robot::from_strs(mutate::TOML, &String::from_utf8_lossy(&u), "f");
    }
    // The G-code reader from its own generator, as in the harness; what it accepts is sound.
    let mut rng = mutate::Rng::new(2024 ^ 0x6c0d_e000);
    let mut accepted = 0;
    for _ in 0..300 {
        let g = mutate::input_with(&mut rng, mutate::GCODE_SEEDS, mutate::GCODE_TOKENS);
        if let Ok(s) =
            pwm_plan::io::specimen::read_gcode(&String::from_utf8_lossy(&g), "fuzz.gcode")
        {
            check_sliced(&s);
            accepted += 1;
        }
    }
    assert!(
        accepted > 30,
        "the mutator should keep many inputs readable: {accepted}"
    );
    // The floor reader, as in the harness: its seed reads, and what it accepts of the
    // mutations is a grid that answers.
    assert!(pwm_plan::floor::parse_floor(mutate::FLOOR, "seed.csv").is_ok());
    let mut rng = mutate::Rng::new(2024 ^ 0xf100_0000);
    for _ in 0..300 {
        let f = mutate::input(&mut rng, &[mutate::FLOOR.as_bytes()]);
        if let Ok(floor) = pwm_plan::floor::parse_floor(&String::from_utf8_lossy(&f), "f.csv") {
            let ([nx, ny], [dx, dy]) = floor.shape();
            assert!(nx >= 2 && ny >= 2 && dx > 0.0 && dy > 0.0);
            assert!(floor.max_slope().is_finite());
        }
    }
}

/// What every accepted G-code file satisfies: layers rise, each has contours and their lines,
/// coordinates are finite and in range, no two consecutive points are the same.
fn check_sliced(s: &pwm_plan::types::Sliced) {
    use pwm_plan::io::specimen::{MAX_COORDINATE, SAME_POINT};
    assert!(!s.layers.is_empty());
    for w in s.layers.windows(2) {
        assert!(w[1].z > w[0].z + SAME_POINT, "{} then {}", w[0].z, w[1].z);
    }
    for layer in &s.layers {
        assert!(layer.z > 0.0 && layer.z <= MAX_COORDINATE);
        assert!(!layer.contours.is_empty());
        assert_eq!(layer.contours.len(), layer.lines.len());
        for c in &layer.contours {
            assert!(c.points.len() >= if c.closed { 3 } else { 2 });
            for p in &c.points {
                assert!(
                    p.x.abs() <= MAX_COORDINATE && p.y.abs() <= MAX_COORDINATE,
                    "{p}"
                );
            }
            for w in c.points.windows(2) {
                assert!((w[1] - w[0]).norm() > SAME_POINT);
            }
            if c.closed {
                assert!((c.points[c.points.len() - 1] - c.points[0]).norm() > SAME_POINT);
            }
        }
    }
    if let Some(f) = s.feed_rate {
        assert!(f.is_finite() && f > 0.0);
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: std::env::var("PWM_PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(64),
        ..ProptestConfig::default()
    })]

    #[test]
    fn arbitrary_bytes_never_panic_a_reader(data in proptest::collection::vec(any::<u8>(), 0..512)) {
        read_all(&data);
    }

    #[test]
    fn gcode_shaped_text_never_panics_the_gcode_reader(
        lines in proptest::collection::vec(
            (
                prop_oneof![
                    Just("G0"), Just("G1"), Just("G2"), Just("G3"), Just("G91"), Just("G90"),
                    Just("G20"), Just("G28"), Just("G92"), Just("M3"), Just("M5"), Just("M83"),
                    Just("M104"), Just(""),
                ],
                proptest::collection::vec(
                    (
                        prop_oneof![
                            Just('X'), Just('Y'), Just('Z'), Just('E'), Just('F'), Just('I'),
                            Just('J'), Just('R'),
                        ],
                        prop_oneof![
                            any::<f64>().prop_map(|v| v.to_string()),
                            (-1e3f64..1e3).prop_map(|v| format!("{v:.3}")),
                            (0i32..20).prop_map(|v| v.to_string()),
                        ],
                    ),
                    0..5,
                ),
            ),
            1..40,
        ),
    ) {
        let text: String = lines
            .iter()
            .map(|(cmd, words)| {
                let words: Vec<String> = words.iter().map(|(l, v)| format!("{l}{v}")).collect();
                format!("{cmd} {}\n", words.join(" "))
            })
            .collect();
        if let Ok(s) = pwm_plan::io::specimen::read_gcode(&text, "prop.gcode") {
            check_sliced(&s);
        }
    }

    #[test]
    fn svg_shaped_text_never_panics_the_specimen_reader(
        shape in prop_oneof![
            Just("rect"), Just("circle"), Just("ellipse"), Just("line"), Just("polygon"), Just("path")
        ],
        numbers in proptest::collection::vec(
            prop_oneof![any::<f64>().prop_map(|v| v.to_string()), (-1e4f64..1e4).prop_map(|v| v.to_string())],
            8,
        ),
        unit in prop_oneof![Just(""), Just("mm"), Just("cm"), Just("in"), Just("px"), Just("%"), Just("q")],
    ) {
        let n = |i: usize| format!("{}{unit}", numbers[i]);
        let body = match shape {
            "rect" => format!(r#"<rect x="{}" y="{}" width="{}" height="{}"/>"#, n(0), n(1), n(2), n(3)),
            "circle" => format!(r#"<circle cx="{}" cy="{}" r="{}"/>"#, n(0), n(1), n(2)),
            "ellipse" => format!(r#"<ellipse cx="{}" cy="{}" rx="{}" ry="{}"/>"#, n(0), n(1), n(2), n(3)),
            "line" => format!(r#"<line x1="{}" y1="{}" x2="{}" y2="{}"/>"#, n(0), n(1), n(2), n(3)),
            "polygon" => format!(r#"<polygon points="{} {} {} {} {} {}"/>"#, numbers[0], numbers[1], numbers[2], numbers[3], numbers[4], numbers[5]),
            _ => format!(r#"<path d="M {} {} C {} {} {} {} {} {} Z"/>"#, numbers[0], numbers[1], numbers[2], numbers[3], numbers[4], numbers[5], numbers[6], numbers[7]),
        };
        let svg = format!(
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{}" height="{}" viewBox="0 0 {} {}"><g transform="scale({})">{body}</g></svg>"#,
            n(4), n(5), numbers[6], numbers[7], numbers[0]
        );
        let _ = pwm_plan::io::specimen::read_svg(svg.as_bytes(), "prop.svg");
    }
}
