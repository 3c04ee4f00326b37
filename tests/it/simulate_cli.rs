//! `pwm-plan simulate` on a planned trajectory: files, determinism under `--seed`, errors.

use crate::common::*;

fn planned(s: &Scratch) -> std::path::PathBuf {
    let svg = s.write(
        "box.svg",
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="1600mm" height="900mm" viewBox="0 0 1600 900">
             <rect x="100" y="100" width="1400" height="700" fill="none" stroke="black"/></svg>"#,
    );
    let out = s.path("box.trajectory.csv");
    pwm_plan(s.dir.path())
        .arg(&svg)
        .args(["-q", "-o"])
        .arg(&out)
        .assert()
        .success();
    out
}

#[test]
fn simulation_is_deterministic_under_its_seed() {
    let s = Scratch::new();
    let traj = planned(&s);
    let run = |seed: &str, name: &str| {
        pwm_plan(s.dir.path())
            .args(["simulate", "-q", "--seed", seed, "-o"])
            .arg(s.path(&format!("{name}.csv")))
            .arg("--metrics")
            .arg(s.path(&format!("{name}.json")))
            .arg(&traj)
            .assert()
            .success();
        (
            std::fs::read(s.path(&format!("{name}.csv"))).unwrap(),
            std::fs::read(s.path(&format!("{name}.json"))).unwrap(),
        )
    };
    let (a, b, c) = (run("7", "a"), run("7", "b"), run("8", "c"));
    assert!(a == b, "same seed, different bytes");
    assert!(a.0 != c.0, "the seed changes nothing");
    let m: serde_json::Value = serde_json::from_slice(&a.1).unwrap();
    for key in ["e_max", "e_rms", "accuracy"] {
        let v = m["precision"][key].as_f64().unwrap();
        assert!((0.0..0.05).contains(&v), "{key} = {v}");
    }
    assert!(m["nozzle"]["layer_offset_max"].as_f64().unwrap() < 0.01);
}

/// A figure that cannot be put in place fails the simulation with nothing written: not its
/// CSV and metrics, nor the other figures, nor the folder they were drawn in.
#[test]
fn a_simulation_figure_that_cannot_be_written_leaves_nothing() {
    let s = Scratch::new();
    let traj = planned(&s);
    std::fs::create_dir_all(s.path("sim/sim-deposition.png")).unwrap();
    let out = pwm_plan(s.dir.path())
        .args([
            "simulate",
            "-q",
            "--plot",
            "sim",
            "-o",
            "run.csv",
            "--metrics",
            "run.json",
        ])
        .arg(&traj)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(6), "{err}");
    // The plan's own outputs, and the folder that was there.
    let planned = ["box.report.json", "box.svg", "box.trajectory.csv", "sim"];
    assert_eq!(file_names(s.dir.path()), planned);
    assert_eq!(file_names(&s.path("sim")), ["sim-deposition.png"]);
}

/// `csv` with `f(column name, old value)` applied to every field of data rows `rows`.
fn edited(csv: &str, rows: std::ops::Range<usize>, f: impl Fn(&str, &str) -> String) -> String {
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let mut out = String::new();
    for (i, line) in csv.lines().enumerate() {
        if i > 0 && rows.contains(&(i - 1)) {
            let fields: Vec<String> = line
                .split(',')
                .zip(&header)
                .map(|(v, name)| f(name, v))
                .collect();
            out += &fields.join(",");
        } else {
            out += line;
        }
        out.push('\n');
    }
    out
}

#[test]
fn what_the_file_does_not_let_the_simulation_measure_is_not_measured() {
    let s = Scratch::new();
    let traj = planned(&s);
    let csv = std::fs::read_to_string(&traj).unwrap();
    let rows = csv.lines().count() - 1;
    let dry = s.write(
        "dry.csv",
        &edited(&csv, 0..rows, |name, v| match name {
            "extruding" => "0".into(),
            _ => v.into(),
        }),
    );
    let out = pwm_plan(s.dir.path())
        .args(["simulate", "--metrics", "dry.json", "-o", "dry.sim.csv"])
        .arg(&dry)
        .assert()
        .success();
    let text = String::from_utf8_lossy(&out.get_output().stdout).into_owned();
    assert!(
        text.contains("nozzle deposition error: not measured (no row of the file extrudes)")
            && text.contains("compensation: not measured"),
        "{text}"
    );
    assert!(!text.contains("max 0.0 mm"), "{text}");
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(s.path("dry.json")).unwrap()).unwrap();
    assert_eq!(m["nozzle"]["error"]["samples"], 0, "{m}");
    // A circle has no straight stretch: its precision is null, not a zero error.
    let circle = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/circle.svg");
    pwm_plan(s.dir.path())
        .arg(circle)
        .args(["-q", "--no-speed-search", "-o", "circle.csv"])
        .assert()
        .success();
    let out = pwm_plan(s.dir.path())
        .args([
            "simulate",
            "--metrics",
            "circle.json",
            "-o",
            "circle.sim.csv",
            "circle.csv",
        ])
        .assert()
        .success();
    let text = String::from_utf8_lossy(&out.get_output().stdout).into_owned();
    assert!(text.contains("precision, accuracy: not measured"), "{text}");
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(s.path("circle.json")).unwrap()).unwrap();
    for key in ["e_max", "e_rms", "accuracy"] {
        assert!(m["precision"][key].is_null(), "{key}: {m}");
    }
    assert!(
        m["nozzle"]["error"]["samples"].as_u64().unwrap() > 1000,
        "{m}"
    );
}

#[test]
fn a_trajectory_over_a_limit_is_simulated_with_a_warning() {
    let s = Scratch::new();
    let traj = planned(&s);
    let csv = std::fs::read_to_string(&traj).unwrap();
    let over = s.write(
        "over.csv",
        &edited(&csv, 1000..1010, |name, v| match name {
            "joint_2" => "-3.5".into(),
            _ => v.into(),
        }),
    );
    let run = |quiet: bool| {
        let mut cmd = pwm_plan(s.dir.path());
        cmd.args(["simulate", "-o", "over.sim.csv"]).arg(&over);
        if quiet {
            cmd.arg("-q");
        }
        let out = cmd.assert().success();
        String::from_utf8_lossy(&out.get_output().stderr).into_owned()
    };
    let err = run(false);
    assert!(
        err.contains("over.csv: joint position limits broken, simulated as written")
            && err.contains("-3.5000 rad is outside")
            && err.contains("joint_2, layer 0, t = 10.000 s")
            && err.contains("10 row(s)"),
        "{err}"
    );
    assert!(run(true).is_empty());
    // The plan itself breaks nothing.
    let out = pwm_plan(s.dir.path())
        .args(["simulate", "-o", "ok.sim.csv"])
        .arg(&traj)
        .assert()
        .success();
    assert!(out.get_output().stderr.is_empty());
    // Cut short while the flow is on: simulated, with a warning that says so.
    let rows: Vec<&str> = csv.lines().collect();
    // The last extruding row (the header is row 0), and the file up to it.
    let last = 1 + rows[1..]
        .iter()
        .rposition(|r| r.split(',').nth(2) == Some("1"))
        .unwrap();
    let cut = s.write("cut.csv", &(rows[..=last].join("\n") + "\n"));
    let out = pwm_plan(s.dir.path())
        .args(["simulate", "-o", "cut.sim.csv"])
        .arg(&cut)
        .assert()
        .success();
    let err = String::from_utf8_lossy(&out.get_output().stderr);
    assert!(
        err.contains("cut.csv: the file ends with the flow on (layer 0, t = ")
            && err.contains("it looks cut short"),
        "{err}"
    );
}

#[test]
fn a_broken_trajectory_is_refused() {
    let s = Scratch::new();
    let bad = s.write("bad.csv", "t,layer\n0,0\n");
    let out = pwm_plan(s.dir.path())
        .args(["simulate"])
        .arg(&bad)
        .assert()
        .code(8);
    let err = String::from_utf8_lossy(&out.get_output().stderr).into_owned();
    assert!(err.contains("bad.csv") && err.contains("columns"), "{err}");
}

#[test]
fn check_fails_when_the_marker_layout_leaves_the_camera_blind() {
    use pwm_plan::plan::plan;
    use pwm_plan::robot::Robot;
    use pwm_plan::simulate::{PlannedSample, auto_markers};
    use pwm_plan::types::PlanOptions;
    let s = Scratch::new();
    let svg = s.write(
        "box.svg",
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="1600mm" height="900mm" viewBox="0 0 1600 900">
             <rect x="100" y="100" width="1400" height="700" fill="none" stroke="black"/></svg>"#,
    );
    // A layout placed along this very plan keeps a marker in view: check passes.
    let robot = Robot::builtin().unwrap();
    let drawing = pwm_plan::io::specimen::read_svg_file(&svg).unwrap().into();
    let mut samples = Vec::new();
    plan(
        &drawing,
        &robot,
        &PlanOptions::defaults(&robot, 1),
        &mut samples,
    )
    .unwrap();
    let planned: Vec<PlannedSample> = samples.iter().map(PlannedSample::from).collect();
    let markers = auto_markers(&planned, &robot.simulation);
    let mut good = String::from("id,x,y,theta\n");
    for m in &markers {
        good.push_str(&format!("{},{},{},{}\n", m.id, m.x, m.y, m.theta));
    }
    s.write("good.csv", &good);
    pwm_plan(s.dir.path())
        .args([
            "check",
            "box.svg",
            "--no-hints",
            "-q",
            "--markers",
            "good.csv",
        ])
        .assert()
        .success();
    // One marker far away: blind from the start, refused with the stretch.
    s.write("far.csv", "id,x,y,theta\n0,30.0,30.0,0.0\n");
    let out = pwm_plan(s.dir.path())
        .args(["check", "box.svg", "--no-hints", "--markers", "far.csv"])
        .assert()
        .code(5);
    let err = String::from_utf8_lossy(&out.get_output().stderr).into_owned();
    assert!(
        err.contains("sees none") && err.contains("t = 0.00 s to"),
        "{err}"
    );
}

#[test]
fn laps_repeat_the_printing_stretch_without_a_jump() {
    let s = Scratch::new();
    let traj = planned(&s);
    pwm_plan(s.dir.path())
        .args([
            "simulate",
            "-q",
            "--laps",
            "3",
            "-o",
            "l.csv",
            "--metrics",
            "l.json",
        ])
        .arg(&traj)
        .assert()
        .success();
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(s.path("l.json")).unwrap()).unwrap();
    // Three laps of the same layer: a jump back to park between laps would show as an offset
    // of decimetres between consecutive laps.
    let offset = m["nozzle"]["layer_offset_max"].as_f64().unwrap();
    assert!(offset < 0.01, "consecutive laps {offset} m apart");
    let passes = m["nozzle"]["per_pass"].as_array().unwrap().len();
    assert!(passes >= 3, "{passes} passes");
}
