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
