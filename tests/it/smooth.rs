//! Smooth motion within every limit, asserted from the trajectory file alone (finite
//! differences of its columns) against the robot file's limits.

use crate::common::*;

/// Limits from the robot TOML, read directly (not through the planner).
struct Limits {
    base_vel: [f64; 3],
    base_acc: [f64; 3],
    arm_acc: [f64; 6],
    park: [f64; 6],
}

fn limits() -> Limits {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/robots/ridgeback_vs087.toml"
    ))
    .unwrap();
    let v: toml::Table = toml::from_str(&text).unwrap();
    let arr = |t: &toml::Value| -> Vec<f64> {
        t.as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_float().unwrap())
            .collect()
    };
    let base = &v["base"];
    let arm = &v["arm"];
    Limits {
        base_vel: arr(&base["max_velocity"]).try_into().unwrap(),
        base_acc: arr(&base["max_acceleration"]).try_into().unwrap(),
        arm_acc: arr(&arm["max_acceleration"]).try_into().unwrap(),
        park: arr(&arm["park"]).try_into().unwrap(),
    }
}

const ARM: [&str; 6] = [
    "joint_1", "joint_2", "joint_3", "joint_4", "joint_5", "joint_6",
];

fn check_smooth(csv: &Csv, speed: f64, polyline: &[[f64; 2]], closed: bool, deviation: f64) {
    let l = limits();
    let n = csv.len();
    let t = csv.col("t");
    let dt = t[1] - t[0];
    let (bx, by, bt) = (csv.col("base_x"), csv.col("base_y"), csv.col("base_theta"));
    let ext = csv.col("extruding");
    // Starts and ends at rest in the park configuration, with the flow off.
    for i in [0, n - 1] {
        assert_eq!(ext[i], 0.0, "row {i} extrudes");
        for (j, name) in ARM.iter().enumerate() {
            assert!(
                (csv.col(name)[i] - l.park[j]).abs() < 1e-9,
                "row {i}: {name} not parked"
            );
        }
    }
    assert!(ext.contains(&1.0));
    for i in 1..n - 1 {
        let (s, c) = bt[i].sin_cos();
        // Base velocity and acceleration, rotated into the base frame.
        let vx = (bx[i + 1] - bx[i - 1]) / (2.0 * dt);
        let vy = (by[i + 1] - by[i - 1]) / (2.0 * dt);
        let w = (bt[i + 1] - bt[i - 1]) / (2.0 * dt);
        let ax = (bx[i + 1] - 2.0 * bx[i] + bx[i - 1]) / (dt * dt);
        let ay = (by[i + 1] - 2.0 * by[i] + by[i - 1]) / (dt * dt);
        let al = (bt[i + 1] - 2.0 * bt[i] + bt[i - 1]) / (dt * dt);
        let v_local = [c * vx + s * vy, -s * vx + c * vy, w];
        let a_local = [c * ax + s * ay, -s * ax + c * ay, al];
        for k in 0..3 {
            assert!(
                v_local[k].abs() <= l.base_vel[k] * 1.0001,
                "row {i}: base velocity {k} = {}",
                v_local[k]
            );
            assert!(
                a_local[k].abs() <= l.base_acc[k] * 1.0001,
                "row {i}: base acceleration {k} = {}",
                a_local[k]
            );
        }
        for (j, name) in ARM.iter().enumerate() {
            let q = csv.col(name);
            let a = (q[i + 1] - 2.0 * q[i] + q[i - 1]) / (dt * dt);
            assert!(
                a.abs() <= l.arm_acc[j] * 1.0001,
                "row {i}: {name} acceleration {a}"
            );
        }
    }
    // Constant speed while extruding, and on the blended drawing.
    let (nx, ny, nz) = (
        csv.col("nozzle_x"),
        csv.col("nozzle_y"),
        csv.col("nozzle_z"),
    );
    let mut first_flow = None;
    for i in 1..n {
        if ext[i] == 1.0 && ext[i - 1] == 1.0 {
            first_flow.get_or_insert(i);
            let d = ((nx[i] - nx[i - 1]).powi(2)
                + (ny[i] - ny[i - 1]).powi(2)
                + (nz[i] - nz[i - 1]).powi(2))
            .sqrt();
            // A chord across a 2 mm corner arc is 1 % shorter than the arc.
            let v = d / dt;
            assert!((v / speed - 1.0).abs() < 0.02, "row {i}: nozzle speed {v}");
        }
        if ext[i] == 1.0 {
            let off = dist_to_polyline([nx[i], ny[i]], polyline, closed);
            assert!(off <= deviation + 1e-6, "row {i}: {off} m off the drawing");
        }
    }
    // Extrusion starts at the target speed: the sample before the flow is already moving.
    let i = first_flow.unwrap();
    let v_before = ((nx[i - 1] - nx[i - 2]).powi(2) + (ny[i - 1] - ny[i - 2]).powi(2)).sqrt() / dt;
    assert!(
        (v_before / speed - 1.0).abs() < 0.02,
        "lead-in ends at {v_before} m/s"
    );
}

#[test]
fn paper_specimen_is_smooth_from_park_to_park() {
    let s = Scratch::new();
    let svg = s.write(
        "paper.svg",
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="2300mm" height="650mm" viewBox="0 0 2300 650">
             <rect x="100" y="100" width="2100" height="450" fill="none" stroke="black"/></svg>"#,
    );
    let (csv, report) = plan_ok(&s, &svg, &["--layers", "2"]);
    let dev = report["plan"]["corner_deviation"].as_f64().unwrap();
    // A right-angle corner blended at 2 mm deviates by r(√2 − 1).
    assert!((dev - 0.002 * (2f64.sqrt() - 1.0)).abs() < 1e-9, "{dev}");
    let poly = [[0.1, -0.1], [2.2, -0.1], [2.2, -0.55], [0.1, -0.55]];
    check_smooth(&csv, 0.1, &poly, true, dev);
    let m = &report["plan"]["margins"];
    assert!(m["peak_base_acceleration"]["value"].as_f64().unwrap() > 0.0);
    assert!(m["peak_joint_jerk"]["value"].as_f64().unwrap() > 0.0);
}

#[test]
fn open_wall_reverses_at_rest_with_the_flow_off() {
    let s = Scratch::new();
    let svg = s.write(
        "wall.svg",
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="2000mm" height="500mm" viewBox="0 0 2000 500">
             <polyline points="200,250 1700,250" fill="none" stroke="black"/></svg>"#,
    );
    let (csv, _) = plan_ok(&s, &svg, &["--layers", "3"]);
    check_smooth(&csv, 0.1, &[[0.2, -0.25], [1.7, -0.25]], false, 0.0);
    // Between layers the nozzle stops beyond the wall's end, with the flow off.
    let (x, ext, layer) = (csv.col("nozzle_x"), csv.col("extruding"), csv.col("layer"));
    let turn = (1..csv.len())
        .find(|&i| layer[i] == 1.0 && layer[i - 1] == 0.0)
        .unwrap();
    assert_eq!(ext[turn], 0.0);
    assert!(x[turn] > 1.7, "the nozzle turns at {} m", x[turn]);
}

#[test]
fn sharp_corners_report_their_accelerations() {
    let s = Scratch::new();
    let svg = s.write(
        "square.svg",
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="2000mm" height="2000mm" viewBox="0 0 2000 2000">
             <rect x="200" y="200" width="1500" height="1500" fill="none" stroke="black"/></svg>"#,
    );
    // At a zero radius a corner is a velocity step: the acceleration check refuses it, naming
    // the joint and the place.
    let out = pwm_plan(s.dir.path())
        .arg(&svg)
        .args(["--corner-radius", "0"])
        .assert()
        .code(5);
    let err = String::from_utf8_lossy(&out.get_output().stderr).into_owned();
    assert!(err.contains("acceleration limit"), "{err}");
}

#[test]
fn the_highest_feasible_speed_is_true_and_names_what_binds() {
    let s = Scratch::new();
    let svg = s.write(
        "paper.svg",
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="2300mm" height="650mm" viewBox="0 0 2300 650">
             <rect x="100" y="100" width="2100" height="450" fill="none" stroke="black"/></svg>"#,
    );
    let out = pwm_plan(s.dir.path())
        .arg(&svg)
        .args(["-o", "a.csv", "--report", "a.json"])
        .assert()
        .success();
    let text = String::from_utf8_lossy(&out.get_output().stdout).into_owned();
    assert!(text.contains("highest feasible nozzle speed"), "{text}");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(s.path("a.json")).unwrap()).unwrap();
    let h = &report["speed_headroom"];
    let v = h["speed"].as_f64().unwrap();
    assert!(v > 0.1 && v < 2.0, "{v}");
    let binding = h["binding"].as_str().unwrap();
    assert!(binding.contains("limit"), "{binding}");
    // True: that speed plans, and a tenth faster does not, failing on what was named.
    let at = |speed: f64| {
        pwm_plan(s.dir.path())
            .arg(&svg)
            .args([
                "--no-speed-search",
                "-o",
                "b.csv",
                "--report",
                "b.json",
                "--speed",
            ])
            .arg(format!("{speed}"))
            .output()
            .unwrap()
    };
    assert!(at(v).status.success());
    let faster = at(v * 1.1);
    assert_eq!(faster.status.code(), Some(5));
    let err = String::from_utf8_lossy(&faster.stderr).into_owned();
    let kind = binding.split(" (").next().unwrap();
    assert!(err.contains(kind), "{kind} not in {err}");
}
