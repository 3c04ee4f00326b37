//! Localisation that lets the arm correct the base (issue 25), checked from the files the
//! commands write: the simulated CSV's columns, the marker file and the trajectory, with the
//! figures recomputed here rather than taken from the metrics.

use crate::common::*;

use pwm_plan::simulate::sources::{SOURCES, all_off, only};
use pwm_plan::simulate::synthetic::RectanglePlan;
use pwm_plan::simulate::{SimConfig, auto_markers, simulate, write_csv};

const BOX: &str = r#"<svg xmlns="http://www.w3.org/2000/svg" width="1600mm" height="900mm" viewBox="0 0 1600 900">
  <rect x="100" y="100" width="1400" height="700" fill="none" stroke="black"/></svg>"#;

/// The box planned with `layers` layers; the trajectory's path.
fn planned(s: &Scratch, layers: &str) -> std::path::PathBuf {
    let svg = s.write("box.svg", BOX);
    let out = s.path("box.trajectory.csv");
    pwm_plan(s.dir.path())
        .arg(&svg)
        .args(["-q", "--layers", layers, "-o"])
        .arg(&out)
        .assert()
        .success();
    out
}

fn json(path: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Horizontal deposition error per extruding row of a simulated CSV: (layer, planned x, y,
/// error x, y) for the columns `nozzle_{prefix}x`.
fn errors(csv: &Csv, prefix: &str) -> Vec<(u32, [f64; 2], [f64; 2])> {
    let (px, py) = (csv.col("nozzle_plan_x"), csv.col("nozzle_plan_y"));
    let (dx, dy) = (
        csv.col(&format!("nozzle_{prefix}x")),
        csv.col(&format!("nozzle_{prefix}y")),
    );
    let (layer, extr) = (csv.col("layer"), csv.col("extruding"));
    (0..csv.len())
        .filter(|&i| extr[i] == 1.0)
        .map(|i| {
            (
                layer[i] as u32,
                [px[i], py[i]],
                [dx[i] - px[i], dy[i] - py[i]],
            )
        })
        .collect()
}

fn rms(e: &[(u32, [f64; 2], [f64; 2])]) -> f64 {
    (e.iter()
        .map(|(_, _, d)| d[0] * d[0] + d[1] * d[1])
        .sum::<f64>()
        / e.len() as f64)
        .sqrt()
}

/// The largest offset between consecutive layers: each point's error against the error at the
/// nearest planned point of the layer below (brute force, every point).
fn layer_offset(e: &[(u32, [f64; 2], [f64; 2])]) -> f64 {
    let top = e.iter().map(|r| r.0).max().unwrap_or(0);
    let mut worst: f64 = 0.0;
    for l in 1..=top {
        let below: Vec<_> = e.iter().filter(|r| r.0 == l - 1).collect();
        for (_, p, d) in e.iter().filter(|r| r.0 == l) {
            let near = below
                .iter()
                .min_by(|a, b| {
                    let da = (a.1[0] - p[0]).hypot(a.1[1] - p[1]);
                    let db = (b.1[0] - p[0]).hypot(b.1[1] - p[1]);
                    da.total_cmp(&db)
                })
                .unwrap();
            worst = worst.max((d[0] - near.2[0]).hypot(d[1] - near.2[1]));
        }
    }
    worst
}

/// Part 3: the planned layout keeps two markers in view at every simulated instant, with no
/// more markers than the default placement, none on the print; `check` accepts it.
#[test]
fn planned_markers_keep_two_in_view_with_no_more_than_the_default() {
    let s = Scratch::new();
    let traj = planned(&s, "1");
    pwm_plan(s.dir.path())
        .args(["markers", "-q", "-o", "m.csv"])
        .arg(&traj)
        .assert()
        .success();
    let text = std::fs::read_to_string(s.path("m.csv")).unwrap();
    let markers: Vec<[f64; 2]> = text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("id") && !l.trim().is_empty())
        .map(|l| {
            let f: Vec<f64> = l.split(',').map(|v| v.trim().parse().unwrap()).collect();
            [f[1], f[2]]
        })
        .collect();
    assert!(!markers.is_empty());
    let run = |extra: &[&str], name: &str| {
        pwm_plan(s.dir.path())
            .args(["simulate", "-q", "-o"])
            .arg(s.path(&format!("{name}.csv")))
            .arg("--metrics")
            .arg(s.path(&format!("{name}.json")))
            .args(extra)
            .arg(&traj)
            .assert()
            .success();
    };
    run(&["--markers", "m.csv"], "planned");
    run(&[], "default");
    let sim = Csv::read(&s.path("planned.csv"));
    let fewest = sim
        .col("visible")
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    assert!(
        fewest >= 2.0,
        "only {fewest} marker(s) in view at some instant"
    );
    // The default placement asks for one marker in view: planned for one, no more markers.
    pwm_plan(s.dir.path())
        .args(["markers", "-q", "--min-visible", "1", "-o", "m1.csv"])
        .arg(&traj)
        .assert()
        .success();
    let one = std::fs::read_to_string(s.path("m1.csv")).unwrap();
    let one = one
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("id") && !l.trim().is_empty())
        .count() as u64;
    let default = json(&s.path("default.json"))["markers"].as_u64().unwrap();
    eprintln!(
        "markers: {} for two in view, {one} for one, {default} by default",
        markers.len()
    );
    assert!(
        one <= default,
        "{one} planned markers for one in view, {default} by default"
    );
    // Off the print: every marker's square (half-diagonal) clear of the bead's edge.
    let robot = pwm_plan::robot::Robot::builtin().unwrap();
    let clear = robot.process.bead_width / 2.0 + robot.simulation.marker_size / 2f64.sqrt();
    let t = Csv::read(&traj);
    let (nx, ny, ex) = (t.col("nozzle_x"), t.col("nozzle_y"), t.col("extruding"));
    for m in &markers {
        let d = (0..t.len())
            .filter(|&i| ex[i] == 1.0)
            .map(|i| (nx[i] - m[0]).hypot(ny[i] - m[1]))
            .fold(f64::INFINITY, f64::min);
        assert!(
            d >= clear,
            "marker at {m:?} is {d} m from the bead's centre line"
        );
    }
    pwm_plan(s.dir.path())
        .args(["check", "box.svg", "--no-hints", "-q", "--markers", "m.csv"])
        .assert()
        .success();
}

/// Parts 2 and 4: over seeds, compensation cuts the deposition RMS by 40 % or more and keeps
/// consecutive layers within the collapse threshold, recomputed from the representative seed's
/// CSV; the seed summary agrees with single-seed runs; the per-side figure is drawn.
#[test]
fn compensation_cuts_the_deposition_error_over_seeds_and_keeps_layers_together() {
    let s = Scratch::new();
    let traj = planned(&s, "2");
    pwm_plan(s.dir.path())
        .args(["markers", "-q", "-o", "m.csv"])
        .arg(&traj)
        .assert()
        .success();
    let run = |extra: &[&str], name: &str| {
        pwm_plan(s.dir.path())
            .args(["simulate", "-q", "--compensate", "--markers", "m.csv", "-o"])
            .arg(s.path(&format!("{name}.csv")))
            .arg("--metrics")
            .arg(s.path(&format!("{name}.json")))
            .args(extra)
            .arg(&traj)
            .assert()
            .success();
        json(&s.path(&format!("{name}.json")))
    };
    let dir = s.path("plots");
    let many = run(
        &["--seeds", "1..3", "--plot", dir.to_str().unwrap()],
        "many",
    );
    let sum = &many["seeds"];
    let rep = sum["representative_seed"].as_u64().unwrap();
    // The files are the representative seed's: recompute both policies from the columns.
    let csv = Csv::read(&s.path("many.csv"));
    let (on, off) = (errors(&csv, ""), errors(&csv, "alt_"));
    let (rms_on, rms_off) = (rms(&on), rms(&off));
    let c = &many["compensation"];
    assert!((rms_on - c["compensated"]["rms"].as_f64().unwrap()).abs() < 2e-6);
    assert!((rms_off - c["uncompensated"]["rms"].as_f64().unwrap()).abs() < 2e-6);
    let (lo_on, lo_off) = (layer_offset(&on), layer_offset(&off));
    eprintln!("seed {rep}: RMS {rms_off} -> {rms_on} m, layer offset {lo_off} -> {lo_on} m");
    // On this small box the gain is a little short of the paper plan's halving (docs/simulator.md
    // has both); the estimator's own error, not the tracking, is what remains.
    assert!(
        rms_on <= 0.6 * rms_off,
        "seed {rep}: deposition RMS {rms_off} m -> {rms_on} m compensated"
    );
    assert!(
        lo_on < 0.01,
        "seed {rep}: largest layer offset {lo_off} m -> {lo_on} m compensated, past the 1 cm collapse threshold"
    );
    // The median of the rows, and each row as a run of that seed alone gives it.
    let rows = sum["runs"].as_array().unwrap();
    assert_eq!(rows.len(), 3);
    let mut v: Vec<f64> = rows
        .iter()
        .map(|r| r["compensated_rms"].as_f64().unwrap())
        .collect();
    v.sort_by(f64::total_cmp);
    assert_eq!(sum["compensated_rms"]["median"].as_f64().unwrap(), v[1]);
    assert!(sum["median_rms_ratio"].as_f64().unwrap() <= 0.6);
    let other = rows.iter().find(|r| r["seed"] != rep).unwrap();
    let seed = other["seed"].as_u64().unwrap().to_string();
    let one = run(&["--seed", &seed], "one");
    for (row, key) in [
        ("compensated_rms", "compensated"),
        ("uncompensated_rms", "uncompensated"),
    ] {
        assert_eq!(
            other[row], one["compensation"][key]["rms"],
            "seed {seed}: {row}"
        );
    }
    // The paper's Fig. 4 per side, millimetres across.
    let svg = std::fs::read_to_string(dir.join("sim-sides.svg")).unwrap();
    assert!(svg.contains("side A") && svg.contains("across (mm)"));
}

/// Part 1: the error budget's rows, from the CSV. Run without `compensate`, the file's
/// `nozzle_*` columns are the uncompensated bead and `nozzle_alt_*` the compensated one. With
/// every source off the compensated bead is where the plan puts it to a fraction of a
/// millimetre, while the uncompensated one keeps the base's own tracking error at the corners;
/// compensation helps with every source alone; each source alone moves the compensated bead.
#[test]
fn the_error_budget_ends_every_source_off_and_each_alone() {
    // The paper-like lap (2.10 × 0.45 m at 10 cm/s): on a faster plan the law's rate limit,
    // not the estimate, sets what compensation leaves.
    let plan = RectanglePlan {
        layers: 1,
        ..RectanglePlan::default()
    }
    .samples();
    let base = SimConfig {
        seed: 3,
        compensate: false,
        ..SimConfig::default()
    };
    let markers = auto_markers(&plan, &base);
    let from_csv = |cfg: &SimConfig| {
        let out = simulate(&plan, &markers, cfg).unwrap();
        let mut bytes = Vec::new();
        write_csv(&out, &mut bytes).unwrap();
        let s = Scratch::new();
        std::fs::write(s.path("r.csv"), bytes).unwrap();
        let csv = Csv::read(&s.path("r.csv"));
        (rms(&errors(&csv, "")), rms(&errors(&csv, "alt_")))
    };
    let (none_off, none_on) = from_csv(&all_off(&base));
    eprintln!("no source: {none_off} m -> {none_on} m");
    assert!(none_on < 0.2e-3, "no source, compensated: {none_on} m");
    assert!(
        none_off > 2.0 * none_on,
        "no source: {none_off} m -> {none_on} m compensated"
    );
    // Odometry is not fused, and an exact image fused at its capture instant is exact however
    // late: those two cost nothing alone. Every other source moves the compensated bead.
    for (i, src) in SOURCES.iter().enumerate() {
        let (off, on) = from_csv(&only(&base, i));
        eprintln!("{} alone: {off} m -> {on} m", src.name);
        assert!(
            on < off,
            "{} alone: {off} m -> {on} m compensated",
            src.name
        );
        if !matches!(src.name, "odometry drift" | "delay") {
            assert!(
                on > 1.1 * none_on,
                "{} alone: {on} m compensated, none: {none_on} m",
                src.name
            );
        }
    }
}
