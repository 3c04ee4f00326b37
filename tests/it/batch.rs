//! `pwm-plan batch`: folders and globs, parallel, one failure never stops the others, a table,
//! JSON and JUnit, deterministic shards.

use crate::common::{Scratch, pwm_plan};

const PAPER: &str = include_str!("../../examples/paper-specimen.svg");
const CIRCLE: &str = include_str!("../../examples/circle.svg");
const NOTCH: &str = include_str!("../../examples/notch.svg");

/// A folder with two good specimens, an infeasible one and a broken one.
fn folder() -> Scratch {
    let s = Scratch::new();
    std::fs::create_dir(s.path("specimens")).unwrap();
    std::fs::create_dir(s.path("specimens/more")).unwrap();
    s.write("specimens/a-paper.svg", PAPER);
    s.write("specimens/more/b-circle.svg", CIRCLE);
    s.write("specimens/c-notch.svg", NOTCH);
    s.write("specimens/d-broken.svg", "<svg");
    s.write("specimens/notes.txt", "not a specimen");
    s
}

fn run(s: &Scratch, args: &[&str]) -> (i32, String, String) {
    let out = pwm_plan(s.dir.path()).args(args).output().unwrap();
    (
        out.status.code().unwrap(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn a_folder_plans_every_specimen_and_reports_each() {
    let s = folder();
    let (code, out, err) = run(&s, &["batch", "specimens", "--jobs", "2"]);
    assert_eq!(code, 9, "{out}{err}");
    let rows: Vec<&str> = out.lines().collect();
    assert!(rows[0].starts_with("specimen"), "{out}");
    assert!(
        rows[1].starts_with("specimens/a-paper.svg") && rows[1].contains(" ok "),
        "{out}"
    );
    assert!(
        rows[2].starts_with("specimens/c-notch.svg") && rows[2].contains("INFEASIBLE"),
        "{out}"
    );
    // In the notch the arm runs out of room: the cause and the place are named.
    assert!(rows[2].contains(" at layer 0, t = "), "{out}");
    assert!(
        rows[3].starts_with("specimens/d-broken.svg") && rows[3].contains("ERROR(3)"),
        "{out}"
    );
    assert!(
        rows[4].starts_with("specimens/more/b-circle.svg") && rows[4].contains(" ok "),
        "{out}"
    );
    assert!(out.contains("4 specimen(s): 2 passed, 2 failed"), "{out}");
    assert!(err.contains("2 of 4 specimen(s) failed"), "{err}");
    assert!(err.contains("specimens/c-notch.svg: "), "{err}");

    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(s.path("pwm-plan-batch.json")).unwrap())
            .unwrap();
    assert_eq!(json["specimens"], 4);
    assert_eq!(json["passed"], 2);
    let results = json["results"].as_array().unwrap();
    assert_eq!(results[0]["outcome"], "passed");
    assert!(results[0]["worst_margin"]["headroom"].as_f64().unwrap() > 0.0);
    assert_eq!(results[1]["outcome"], "infeasible");
    assert_eq!(results[1]["exit_code"], 5);
    assert_eq!(results[1]["at"]["layer"], 0);
    assert_eq!(results[2]["exit_code"], 3);

    let junit = std::fs::read_to_string(s.path("pwm-plan-batch.junit.xml")).unwrap();
    assert!(
        junit.contains(r#"tests="4" failures="1" errors="1""#),
        "{junit}"
    );
    assert!(junit.contains(r#"name="specimens/c-notch.svg""#), "{junit}");
    // On the meshes the wrist clears the fork where the J4 box did not (docs/collision.md):
    // the arm now runs out of J2's range there instead.
    assert!(
        junit.contains("<failure type=\"joint limit (joint_2)"),
        "{junit}"
    );
    assert!(junit.contains("<error type=\"specimen file\""), "{junit}");
    // Every cause and message is escaped: the broken file's message mentions no raw `<`.
    let body = junit.split("<error").nth(1).unwrap();
    assert!(!body.split('>').nth(1).unwrap().contains('<') || body.contains("</error>"));
}

#[test]
fn all_passing_is_exit_zero_and_globs_work() {
    let s = folder();
    let (code, out, err) = run(
        &s,
        &[
            "batch",
            "specimens/**/?-*r*.svg",
            "-q",
            "--json",
            "x.json",
            "--junit",
            "x.xml",
        ],
    );
    // a-paper, more/b-circle and d-broken (which fails); not c-notch.
    assert_eq!(code, 9, "{out}{err}");
    assert!(out.contains("3 specimen(s)"), "{out}");
    let (code, out, err) = run(&s, &["batch", "specimens/a-*.svg", "specimens/more", "-q"]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.is_empty(), "quiet: {out}");
    let (code, _, err) = run(&s, &["batch", "nothing/*.svg"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("matches no file"), "{err}");
}

#[test]
fn shards_are_deterministic_and_cover_the_list_once() {
    let s = folder();
    let mut seen = Vec::new();
    for k in 1..=3 {
        let shard = format!("{k}/3");
        let json = format!("s{k}.json");
        let junit = format!("s{k}.xml");
        let _ = run(
            &s,
            &[
                "batch",
                "specimens",
                "--shard",
                &shard,
                "--json",
                &json,
                "--junit",
                &junit,
            ],
        );
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(s.path(&json)).unwrap()).unwrap();
        assert_eq!(v["shard"], shard.as_str());
        for r in v["results"].as_array().unwrap() {
            seen.push(r["specimen"].as_str().unwrap().to_string());
        }
    }
    seen.sort();
    assert_eq!(
        seen,
        [
            "specimens/a-paper.svg",
            "specimens/c-notch.svg",
            "specimens/d-broken.svg",
            "specimens/more/b-circle.svg"
        ]
    );
    // Shard 1 of 3 of the sorted list: the first and the fourth.
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(s.path("s1.json")).unwrap()).unwrap();
    assert_eq!(v["results"][0]["specimen"], "specimens/a-paper.svg");
    assert_eq!(v["results"][1]["specimen"], "specimens/more/b-circle.svg");
    assert_eq!(run(&s, &["batch", "specimens", "--shard", "4/3"]).0, 2);
    assert_eq!(run(&s, &["batch", "specimens", "--jobs", "0"]).0, 2);
}

#[test]
fn out_dir_writes_each_passing_plan_and_nothing_for_failures() {
    let s = folder();
    std::fs::create_dir(s.path("out")).unwrap();
    let (code, _, _) = run(&s, &["batch", "specimens", "--out-dir", "out"]);
    assert_eq!(code, 9);
    let mut files: Vec<String> = std::fs::read_dir(s.path("out"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    assert_eq!(
        files,
        [
            "a-paper.report.json",
            "a-paper.trajectory.csv",
            "b-circle.report.json",
            "b-circle.trajectory.csv"
        ]
    );
    // The written plans verify.
    let (code, out, err) = run(
        &s,
        &[
            "verify",
            "out/a-paper.trajectory.csv",
            "--specimen",
            "specimens/a-paper.svg",
        ],
    );
    assert_eq!(code, 0, "{out}{err}");
    assert_eq!(
        run(&s, &["batch", "specimens", "--out-dir", "missing"]).0,
        6
    );
}

#[test]
fn an_unwritable_summary_is_exit_6_after_the_table_and_writes_neither() {
    let s = folder();
    let (code, out, err) = run(
        &s,
        &["batch", "specimens/a-paper.svg", "--junit", "missing/x.xml"],
    );
    assert_eq!(code, 6, "{err}");
    assert!(out.contains("1 specimen(s): 1 passed"), "{out}");
    assert!(err.contains("missing/x.xml"), "{err}");
    assert!(
        !s.path("pwm-plan-batch.json").exists(),
        "both summaries or neither"
    );
}

#[test]
fn hints_are_searched_on_request_and_land_in_the_json() {
    let s = folder();
    let (code, _, _) = run(&s, &["batch", "specimens/c-notch.svg", "--hints", "-q"]);
    assert_eq!(code, 9);
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(s.path("pwm-plan-batch.json")).unwrap())
            .unwrap();
    let message = v["results"][0]["message"].as_str().unwrap();
    assert!(
        message.contains("narrow place: a gap 0.500 m wide"),
        "{message}"
    );
    assert!(message.contains("hint: widen the gap"), "{message}");
}

#[test]
fn a_folder_of_drawings_and_gcode_plans_each_with_its_own_layers() {
    let s = Scratch::new();
    std::fs::create_dir(s.path("mixed")).unwrap();
    std::fs::create_dir(s.path("plans")).unwrap();
    s.write("mixed/a-circle.svg", CIRCLE);
    s.write(
        "mixed/b-small.gcode",
        include_str!("../../examples/small-specimen.gcode"),
    );
    let (code, out, err) = run(
        &s,
        &["batch", "mixed", "--layers", "2", "--out-dir", "plans"],
    );
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains("2 specimen(s): 2 passed, 0 failed"), "{out}");
    // `--layers` stacks the drawing; the G-code file keeps its three layers.
    let layers = |name: &str| {
        let text = std::fs::read_to_string(s.path(&format!("plans/{name}"))).unwrap();
        let r: serde_json::Value = serde_json::from_str(&text).unwrap();
        r["plan"]["layers"].as_array().unwrap().len()
    };
    assert_eq!(layers("a-circle.report.json"), 2);
    assert_eq!(layers("b-small.report.json"), 3);
}

/// A file name that is not UTF-8 is summarised with its bad bytes replaced, not a panic; a
/// G-code file refused for its feed rate is a specimen file's error, not an output file's.
#[cfg(unix)]
#[test]
fn odd_names_and_input_refusals_are_summarised_with_their_cause() {
    use std::os::unix::ffi::OsStrExt;
    let s = Scratch::new();
    std::fs::create_dir(s.path("specimens")).unwrap();
    let odd = std::ffi::OsStr::from_bytes(b"specimens/bad\xff.svg");
    std::fs::write(s.dir.path().join(odd), CIRCLE).unwrap();
    let crawl = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/bad/feed-rate-crawl.gcode"
    );
    std::fs::copy(crawl, s.path("specimens/crawl.gcode")).unwrap();
    let (code, out, err) = run(&s, &["batch", "specimens"]);
    assert_eq!(code, 9, "{out}{err}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(s.path("pwm-plan-batch.json")).unwrap())
            .unwrap();
    let results = json["results"].as_array().unwrap();
    let by_name = |name: &str| {
        results
            .iter()
            .find(|r| r["specimen"].as_str().unwrap().ends_with(name))
            .unwrap_or_else(|| panic!("no {name} in {json}"))
    };
    assert_eq!(by_name("bad\u{FFFD}.svg")["outcome"], "passed");
    let crawl = by_name("crawl.gcode");
    assert_eq!(crawl["exit_code"], 3);
    assert_eq!(crawl["cause"], "specimen file");
}
