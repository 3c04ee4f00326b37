//! `pwm-plan verify`: a planned file passes; a file changed by hand in one value, or missing one
//! row, is rejected with the check and the place.

use crate::common::{Scratch, pwm_plan};

const PAPER: &str = include_str!("../../examples/paper-specimen.svg");

/// Plans the paper specimen (one layer) into `plan.csv`; returns its text.
fn planned(s: &Scratch) -> String {
    let svg = s.write("paper.svg", PAPER);
    pwm_plan(s.dir.path())
        .arg(&svg)
        .args([
            "--layers",
            "1",
            "-q",
            "-o",
            "plan.csv",
            "--report",
            "plan.json",
        ])
        .assert()
        .success();
    std::fs::read_to_string(s.path("plan.csv")).unwrap()
}

/// Column index of `name` in the header of `csv`.
fn column(csv: &str, name: &str) -> usize {
    csv.lines()
        .next()
        .unwrap()
        .split(',')
        .position(|c| c == name)
        .unwrap()
}

/// `csv` with field `col` of data row `row` (0-based) replaced by `f(old)`.
fn edit(csv: &str, row: usize, col: usize, f: impl Fn(f64) -> f64) -> String {
    let mut lines: Vec<String> = csv.lines().map(String::from).collect();
    let mut fields: Vec<String> = lines[row + 1].split(',').map(String::from).collect();
    fields[col] = f(fields[col].parse().unwrap()).to_string();
    lines[row + 1] = fields.join(",");
    lines.join("\n") + "\n"
}

/// Runs verify on `text` written to `name`; returns (exit code, stdout + stderr).
fn verify(s: &Scratch, name: &str, text: &str, extra: &[&str]) -> (i32, String) {
    let p = s.write(name, text);
    let out = pwm_plan(s.dir.path())
        .arg("verify")
        .arg(&p)
        .args(extra)
        .output()
        .unwrap();
    let text =
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    (out.status.code().unwrap(), text)
}

#[test]
fn a_planned_file_verifies_and_says_what_it_did_not_check() {
    let s = Scratch::new();
    let csv = planned(&s);
    let (code, out) = verify(&s, "ok.csv", &csv, &[]);
    assert_eq!(code, 0, "{out}");
    assert!(out.contains("verified"), "{out}");
    assert!(out.contains("skipped base clearance"), "{out}");
    let (code, out) = verify(
        &s,
        "ok.csv",
        &csv,
        &["--specimen", "paper.svg", "--json", "v.json"],
    );
    assert_eq!(code, 0, "{out}");
    assert!(out.contains("ok      base clearance"), "{out}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(s.path("v.json")).unwrap()).unwrap();
    assert_eq!(v["samples"], csv.lines().count() as u64 - 1);
    let checks = v["checks"].as_array().unwrap();
    // With the specimen given, every check runs, collisions included.
    assert!(checks.iter().all(|c| c["status"] == "passed"), "{v}");
}

#[test]
fn one_joint_value_changed_by_hand_is_rejected_at_its_row() {
    let s = Scratch::new();
    let csv = planned(&s);
    // A tenth of a milliradian: well inside every limit, so only consistency can catch it.
    let bad = edit(&csv, 1234, column(&csv, "joint_3"), |q| q + 1e-4);
    let (code, out) = verify(&s, "edited.csv", &bad, &[]);
    assert_eq!(code, 7, "{out}");
    assert!(out.contains("REJECTED"), "{out}");
    assert!(
        out.contains("FAILED  velocity columns") && out.contains("joint_3_vel"),
        "{out}"
    );
    assert!(
        out.contains("t = 12.330 s"),
        "the row before the edit: {out}"
    );
    // A milliradian moves the tip beyond the tracking tolerance too.
    let bad = edit(&csv, 1234, column(&csv, "joint_3"), |q| q + 1e-3);
    let (code, out) = verify(&s, "edited.csv", &bad, &[]);
    assert_eq!(code, 7, "{out}");
    assert!(out.contains("FAILED  tip position"), "{out}");
    assert!(out.contains("t = 12.340 s"), "{out}");
}

#[test]
fn one_row_dropped_is_rejected_at_the_gap() {
    let s = Scratch::new();
    let csv = planned(&s);
    let mut lines: Vec<&str> = csv.lines().collect();
    lines.remove(2001); // data row 2000, t = 20.00 s
    let (code, out) = verify(&s, "dropped.csv", &(lines.join("\n") + "\n"), &[]);
    assert_eq!(code, 7, "{out}");
    assert!(out.contains("FAILED  period"), "{out}");
    assert!(out.contains("t = 20.010 s"), "{out}");
    assert!(out.contains("row missing"), "{out}");
}

/// A file cut short passes every check row by row: its ends say it. Cut mid-print it ends
/// with material flowing; cut in the move back to park, away from park.
#[test]
fn a_file_cut_short_is_rejected_at_its_last_row() {
    let s = Scratch::new();
    let csv = planned(&s);
    let lines: Vec<&str> = csv.lines().collect();
    for (keep, says) in [
        (3000, "material flows at the last row (a file cut short?)"),
        (
            lines.len() - 6,
            "from its park configuration (a file cut short?)",
        ),
    ] {
        let cut = lines[..=keep].join("\n") + "\n";
        let (code, out) = verify(&s, "cut.csv", &cut, &[]);
        assert_eq!(code, 7, "{out}");
        assert!(
            out.contains("FAILED  starts and ends in park, not printing"),
            "{out}"
        );
        assert!(out.contains(says), "{keep}: {out}");
    }
    // Time that does not advance is no period.
    let t = column(&csv, "t");
    let mut frozen: Vec<String> = Vec::new();
    for (i, line) in lines.iter().enumerate() {
        let mut fields: Vec<&str> = line.split(',').collect();
        if i > 0 {
            fields[t] = "0";
        }
        frozen.push(fields.join(","));
    }
    let (code, out) = verify(&s, "frozen.csv", &(frozen.join("\n") + "\n"), &[]);
    assert_eq!(code, 7, "{out}");
    assert!(out.contains("time does not advance"), "{out}");
}

#[test]
fn a_changed_velocity_or_nozzle_column_is_rejected() {
    let s = Scratch::new();
    let csv = planned(&s);
    // Row 2500 is mid-print (the first rows are the move from park and the lead-in).
    let bad = edit(&csv, 2500, column(&csv, "base_theta_vel"), |v| v + 0.01);
    let (code, out) = verify(&s, "vel.csv", &bad, &[]);
    assert_eq!(code, 7, "{out}");
    assert!(out.contains("base_theta_vel"), "{out}");
    let bad = edit(&csv, 2500, column(&csv, "nozzle_y"), |y| y + 1e-3);
    let (code, out) = verify(&s, "nozzle.csv", &bad, &[]);
    assert_eq!(code, 7, "{out}");
    assert!(out.contains("FAILED  tip position"), "{out}");
    assert!(out.contains("FAILED  nozzle speed"), "{out}");
}

#[test]
fn a_joint_over_its_limit_is_named() {
    let s = Scratch::new();
    let csv = planned(&s);
    let col = column(&csv, "joint_2");
    let mut bad = csv.clone();
    for row in 0..5 {
        bad = edit(&bad, 100 + row, col, |_| 2.5);
    }
    let (code, out) = verify(&s, "limit.csv", &bad, &[]);
    assert_eq!(code, 7, "{out}");
    assert!(
        out.contains("FAILED  joint position limits: 2.5000 rad is outside"),
        "{out}"
    );
    assert!(out.contains("joint_2, layer 0, t = 1.000 s"), "{out}");
    assert!(out.contains("FAILED  continuity"), "{out}");
}

#[test]
fn base_clearance_is_checked_against_the_given_specimen() {
    let s = Scratch::new();
    let csv = planned(&s);
    // The same wall moved 0.5 m down: it runs under the base.
    let shifted = PAPER.replace(
        "<rect id=\"wall\" x=\"100\" y=\"100\"",
        "<rect id=\"wall\" x=\"100\" y=\"600\"",
    );
    assert_ne!(shifted, PAPER);
    s.write("shifted.svg", &shifted);
    let (code, out) = verify(&s, "ok.csv", &csv, &["--specimen", "shifted.svg"]);
    assert_eq!(code, 7, "{out}");
    assert!(out.contains("FAILED  base clearance"), "{out}");
    assert!(out.contains("ok      tip position"), "{out}");
}

/// `csv` with the extruding flag of data rows `rows` set to `on`.
fn extruding(csv: &str, rows: std::ops::Range<usize>, on: bool) -> String {
    let col = column(csv, "extruding");
    let mut out = csv.to_owned();
    for row in rows {
        out = edit(&out, row, col, |_| f64::from(u8::from(on)));
    }
    out
}

/// The FAILED line of `check` in `out`.
fn failed<'a>(out: &'a str, check: &str) -> &'a str {
    out.lines()
        .find(|l| l.contains(&format!("FAILED  {check}")))
        .unwrap_or_else(|| panic!("{check} did not fail: {out}"))
}

#[test]
fn a_file_that_leaves_a_wall_bare_is_rejected_where_the_wall_is_bare() {
    let s = Scratch::new();
    let csv = planned(&s);
    let spec = ["--specimen", "paper.svg"];
    let (code, out) = verify(&s, "ok.csv", &csv, &spec);
    assert_eq!(code, 0, "{out}");
    assert!(out.contains("ok      walls printed") && out.contains("ok      bead on walls"));
    // Without the specimen, neither is claimed.
    let (_, out) = verify(&s, "ok.csv", &csv, &[]);
    assert!(out.contains("skipped walls printed") && out.contains("skipped bead on walls"));
    // No material at all: every other check still passes, and the wall is bare.
    let rows = csv.lines().count() - 1;
    let dry = extruding(&csv, 0..rows, false);
    let (code, out) = verify(&s, "dry.csv", &dry, &spec);
    assert_eq!(code, 7, "{out}");
    let line = failed(&out, "walls printed");
    assert!(
        line.contains("layer 0") && line.contains("has no extruding row within 0.015 m"),
        "{line}"
    );
    assert_eq!(out.matches("FAILED").count(), 1, "{out}");
    // Two seconds of flow off mid-wall at 0.1 m/s: a 0.2 m gap, found where it starts.
    let (t0, t1) = (3000, 3200);
    let t = column(&csv, "t");
    let cut = extruding(&csv, t0..t1, false);
    let (code, out) = verify(&s, "gap.csv", &cut, &spec);
    assert_eq!(code, 7, "{out}");
    let line = failed(&out, "walls printed");
    let start: f64 = csv
        .lines()
        .nth(t0)
        .unwrap()
        .split(',')
        .nth(t)
        .unwrap()
        .parse()
        .unwrap();
    assert!(
        line.contains("a 0.20") && line.contains(&format!("t = {start:.3} s")),
        "{line}"
    );
    assert!(line.ends_with("; 1 row(s) fail"), "{line}");
    // A layer number edited beyond any print fails where it is, in memory a file's size.
    let far = edit(&csv, 500, column(&csv, "layer"), |_| 4e9);
    let (code, out) = verify(&s, "far.csv", &far, &spec);
    assert_eq!(code, 7, "{out}");
    assert!(
        failed(&out, "walls printed").contains("wall of layer 4000000000,"),
        "{out}"
    );
    // Half a bead is not a gap: the beads either side spread over it (0.1 m/s at 100 Hz: a
    // millimetre a row).
    let short = extruding(&csv, t0..t0 + 12, false);
    let (code, out) = verify(&s, "short.csv", &short, &spec);
    assert_eq!(code, 0, "{out}");
}

#[test]
fn a_drawing_s_layers_are_checked_at_the_stated_layer_height() {
    let s = Scratch::new();
    let csv = planned(&s);
    // Planned at the robot file's 10 mm: at 10 mm it passes, at 12 mm its one layer is low.
    let spec = |h: &'static str| ["--specimen", "paper.svg", "--layer-height", h];
    let (code, out) = verify(&s, "ok.csv", &csv, &spec("0.01"));
    assert_eq!(code, 0, "{out}");
    let (code, out) = verify(&s, "ok.csv", &csv, &spec("0.012"));
    assert_eq!(code, 7, "{out}");
    let line = failed(&out, "layer heights");
    assert!(
        line.contains("extrudes at z = 0.0100 m, where its layer is at 0.0120 m"),
        "{line}"
    );
    // Without a floor or a drawing, nothing would use it.
    let (code, out) = verify(&s, "ok.csv", &csv, &["--layer-height", "0.01"]);
    assert_eq!(code, 2, "{out}");
    assert!(
        out.contains("--layer-height is checked on a floor"),
        "{out}"
    );
}

#[test]
fn a_bead_off_the_walls_or_another_specimen_is_rejected() {
    let s = Scratch::new();
    let csv = planned(&s);
    // The park move at the start, flowing: the nozzle is far from the wall there.
    let wet = extruding(&csv, 0..5, true);
    let (code, out) = verify(&s, "wet.csv", &wet, &["--specimen", "paper.svg"]);
    assert_eq!(code, 7, "{out}");
    let line = failed(&out, "bead on walls");
    assert!(
        line.contains("t = 0.000 s") && line.contains("from the nearest wall of its layer"),
        "{line}"
    );
    // The plan of one drawing is not the print of another.
    let circle = include_str!("../../examples/circle.svg");
    s.write("circle.svg", circle);
    let (code, out) = verify(&s, "ok.csv", &csv, &["--specimen", "circle.svg"]);
    assert_eq!(code, 7, "{out}");
    failed(&out, "walls printed");
    failed(&out, "bead on walls");
}

#[test]
fn unreadable_or_foreign_files_are_trajectory_errors() {
    let s = Scratch::new();
    let csv = planned(&s);
    let (code, out) = verify(&s, "empty.csv", "", &[]);
    assert_eq!(code, 8, "{out}");
    let (code, out) = verify(&s, "header.csv", csv.lines().next().unwrap(), &[]);
    assert_eq!(code, 8, "{out}");
    assert!(out.contains("no samples"), "{out}");
    let renamed =
        csv.replacen("joint_1,", "shoulder,", 1)
            .replacen("joint_1_vel", "shoulder_vel", 1);
    let (code, out) = verify(&s, "renamed.csv", &renamed, &[]);
    assert_eq!(code, 8, "{out}");
    assert!(out.contains("--robot"), "{out}");
    // A joint column renamed alone shows at its velocity column, which is named after it.
    let (code, out) = verify(&s, "one.csv", &csv.replacen("joint_1,", "joint1,", 1), &[]);
    assert_eq!(code, 8, "{out}");
    assert!(
        out.contains("column 17 is `joint_1_vel` where `joint1_vel` was expected (named after column 8, `joint1`)"),
        "{out}"
    );
    let text = edit(&csv, 10, 0, |_| f64::NAN);
    let (code, out) = verify(&s, "nan.csv", &text, &[]);
    assert_eq!(code, 8, "{out}");
    assert!(out.contains("line 12"), "{out}");
    // A finite but absurd coordinate (found by fuzzing: it overflowed the collision geometry
    // of the bead it stands for) is refused as a broken file, where it is.
    let text = edit(&csv, 20, column(&csv, "nozzle_z"), |_| -1e308);
    let (code, out) = verify(&s, "huge.csv", &text, &[]);
    assert_eq!(code, 8, "{out}");
    assert!(
        out.contains("line 22") && out.contains("`nozzle_z` is beyond"),
        "{out}"
    );
    // A negative contour is whole, but not a contour's number.
    let text = edit(&csv, 30, column(&csv, "contour"), |_| -1.0);
    let (code, out) = verify(&s, "negative.csv", &text, &[]);
    assert_eq!(code, 8, "{out}");
    assert!(
        out.contains("`contour` is not a whole number from 0: `-1`"),
        "{out}"
    );
    let (code, _) = verify(&s, "x.csv", &csv, &["--json", "x.csv"]);
    assert_eq!(code, 6);
}

#[test]
fn every_example_verifies_at_an_odd_rate_over_several_layers() {
    let s = Scratch::new();
    for name in ["circle", "concave", "open-wall", "notch"] {
        let text = std::fs::read_to_string(format!(
            "{}/examples/{name}.svg",
            env!("CARGO_MANIFEST_DIR")
        ))
        .unwrap();
        let svg = s.write(&format!("{name}.svg"), &text);
        let ok = pwm_plan(s.dir.path())
            .arg(&svg)
            .args([
                "--layers", "2", "--rate", "37", "-q", "-o", "x.csv", "--report", "x.json",
            ])
            .output()
            .unwrap();
        if name == "notch" {
            assert_eq!(ok.status.code(), Some(5), "the notch does not plan");
            continue;
        }
        assert!(ok.status.success(), "{name}");
        let csv = std::fs::read_to_string(s.path("x.csv")).unwrap();
        let spec = format!("{name}.svg");
        let (code, out) = verify(&s, "x.csv", &csv, &["--specimen", &spec]);
        assert_eq!(code, 0, "{name}: {out}");
    }
}

#[test]
fn a_robot_with_lower_limits_rejects_the_plan_of_the_built_in_one() {
    let s = Scratch::new();
    let csv = planned(&s);
    let urdf = std::fs::read_to_string(crate::common::URDF).unwrap();
    // joint_1's velocity limit, 3.14159 rad/s, cut to 0.2: the plan reaches 0.40.
    let slow = urdf.replacen(
        r#"<limit lower="-2.96706" upper="2.96706" effort="1" velocity="3.14159"/>"#,
        r#"<limit lower="-2.96706" upper="2.96706" effort="1" velocity="0.02"/>"#,
        1,
    );
    assert_ne!(slow, urdf);
    s.write("slow.urdf", &slow);
    // The meshes the URDF names, beside it (the robot checks its meshes).
    std::fs::create_dir(s.path("meshes")).unwrap();
    for f in std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/robots/meshes")).unwrap() {
        let f = f.unwrap().path();
        std::fs::copy(&f, s.path("meshes").join(f.file_name().unwrap())).unwrap();
    }
    let toml = std::fs::read_to_string(format!(
        "{}/robots/ridgeback_vs087.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap();
    let toml: String = toml
        .lines()
        .map(|l| {
            if l.starts_with("urdf =") {
                "urdf = \"slow.urdf\""
            } else {
                l
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    s.write("slow.toml", &toml);
    let pairs = std::fs::read_to_string(format!(
        "{}/robots/ridgeback_vs087.collision.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap();
    s.write("ridgeback_vs087.collision.toml", &pairs);
    let (code, out) = verify(&s, "ok.csv", &csv, &["--robot", "slow.toml"]);
    assert_eq!(code, 7, "{out}");
    assert!(out.contains("FAILED  joint velocity limits"), "{out}");
    // 0.0203 against 0.0200: at the usual 3 decimals both read 0.020 (the message once said
    // "0.020 rad/s exceeds 0.020 rad/s").
    assert!(
        out.contains("0.0203 rad/s exceeds 0.0200 rad/s (joint_1"),
        "{out}"
    );
    assert!(out.contains("FAILED  continuity"), "{out}");
}

#[test]
fn a_flipped_wrist_is_an_ik_class_failure_naming_the_singularity() {
    let s = Scratch::new();
    let csv = planned(&s);
    // Negate q5 on one row: the wrist flips (and the tip moves).
    let bad = edit(&csv, 2500, column(&csv, "joint_5"), |q| -q);
    let (code, out) = verify(&s, "flip.csv", &bad, &[]);
    assert_eq!(code, 7, "{out}");
    assert!(out.contains("FAILED  IK class"), "{out}");
    assert!(
        out.contains("crossed the wrist singularity (joint_5, layer 0, t = 25.000 s"),
        "{out}"
    );
}

#[test]
fn a_base_moved_onto_the_wall_is_a_collision() {
    let s = Scratch::new();
    let csv = planned(&s);
    // Every base pose 0.2 m toward the wall's centre: the chassis then stands on the beads
    // (the plan's base clearance is about 50 mm), with the joints unchanged.
    let (cx, cy) = (1.15, -0.325);
    let (ix, iy) = (column(&csv, "base_x"), column(&csv, "base_y"));
    let mut lines: Vec<String> = csv.lines().map(String::from).collect();
    for line in lines.iter_mut().skip(1) {
        let mut f: Vec<String> = line.split(',').map(String::from).collect();
        let (x, y): (f64, f64) = (f[ix].parse().unwrap(), f[iy].parse().unwrap());
        let (dx, dy) = (cx - x, cy - y);
        let d = dx.hypot(dy);
        f[ix] = (x + 0.2 * dx / d).to_string();
        f[iy] = (y + 0.2 * dy / d).to_string();
        *line = f.join(",");
    }
    let moved = lines.join("\n") + "\n";
    let (code, out) = verify(&s, "moved.csv", &moved, &[]);
    assert_eq!(code, 7, "{out}");
    assert!(out.contains("FAILED  collisions"), "{out}");
    assert!(out.contains("base_link"), "{out}");
}

/// Slic3r's column of ten 10 mm layers.
const COLUMN: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/data/slicers/slic3r/column.gcode"
);

/// Plans [`COLUMN`] into `col.csv`; returns its text.
fn planned_column(s: &Scratch) -> String {
    pwm_plan(s.dir.path())
        .arg(COLUMN)
        .args(["--no-speed-search", "-q", "-o", "col.csv"])
        .assert()
        .success();
    std::fs::read_to_string(s.path("col.csv")).unwrap()
}

#[test]
fn a_sliced_file_s_layers_are_checked_against_the_specimen_s() {
    let s = Scratch::new();
    let (gcode, csv) = (COLUMN, planned_column(&s));
    // The column's G-code cut before its sixth layer (Z = 60 mm): the plan's last five layers
    // are beads the specimen does not have.
    let text = std::fs::read_to_string(gcode).unwrap();
    let cut = &text[..text.find("G1 Z60.000").unwrap()];
    s.write("five.gcode", cut);
    let (code, out) = verify(&s, "col.csv", &csv, &["--specimen", "five.gcode"]);
    assert_eq!(code, 7, "{out}");
    let line = failed(&out, "bead on walls");
    assert!(
        line.contains("extrudes on layer 5, and the specimen has 5 layer(s)")
            && line.contains("(layer 5, t = "),
        "{line}"
    );
    assert!(out.contains("ok      walls printed"), "{out}");
    // The same walls with the first layer 5 mm higher: printed in the plane, not at its height.
    s.write(
        "higher.gcode",
        &text.replacen("G1 Z10.000 F12000.000", "G1 Z15.000 F12000.000", 1),
    );
    let (code, out) = verify(&s, "col.csv", &csv, &["--specimen", "higher.gcode"]);
    assert_eq!(code, 7, "{out}");
    let line = failed(&out, "layer heights");
    assert!(
        line.contains("extrudes at z = 0.0100 m, where its layer is at 0.0150 m")
            && line.contains("(layer 0, t = "),
        "{line}"
    );
    assert_eq!(out.matches("FAILED").count(), 1, "{out}");
    // The other way round, the plan of five layers leaves the column's last five bare.
    pwm_plan(s.dir.path())
        .arg("five.gcode")
        .args(["--no-speed-search", "-q", "-o", "five.csv"])
        .assert()
        .success();
    let five = std::fs::read_to_string(s.path("five.csv")).unwrap();
    let (code, out) = verify(&s, "five.csv", &five, &["--specimen", gcode]);
    assert_eq!(code, 7, "{out}");
    assert!(
        failed(&out, "walls printed").contains("wall of layer 5,"),
        "{out}"
    );
    assert!(out.contains("ok      bead on walls"), "{out}");
}

#[test]
fn a_base_clearance_breach_deep_in_a_tall_column_is_found_at_its_row() {
    // A sliced column of ten layers: its walls stack in the plane, so every row's base has
    // ten near-equal copies of the nearest wall to measure.
    let s = Scratch::new();
    let (gcode, csv) = (COLUMN, planned_column(&s));
    let (code, out) = verify(&s, "col.csv", &csv, &["--specimen", gcode]);
    assert_eq!(code, 0, "{out}");
    assert!(out.contains("ok      base clearance"), "{out}");
    // The column's centre: the mean of the extruding nozzle positions.
    let rows: Vec<Vec<f64>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|f| f.parse().unwrap_or(0.0)).collect())
        .collect();
    let (ie, nx, ny) = (
        column(&csv, "extruding"),
        column(&csv, "nozzle_x"),
        column(&csv, "nozzle_y"),
    );
    let printing: Vec<&Vec<f64>> = rows.iter().filter(|r| r[ie] == 1.0).collect();
    let n = printing.len() as f64;
    let centre = [
        printing.iter().map(|r| r[nx]).sum::<f64>() / n,
        printing.iter().map(|r| r[ny]).sum::<f64>() / n,
    ];
    // One row nine tenths in, on the top layer, its base moved toward the column.
    let row = rows.len() * 9 / 10;
    let (ix, iy) = (column(&csv, "base_x"), column(&csv, "base_y"));
    let toward = |by: f64| {
        let (x, y) = (rows[row][ix], rows[row][iy]);
        let (dx, dy) = (centre[0] - x, centre[1] - y);
        let d = dx.hypot(dy);
        let moved = edit(&csv, row, ix, |v| v + by * dx / d);
        edit(&moved, row, iy, |v| v + by * dy / d)
    };
    let at = format!("t = {:.3} s", rows[row][column(&csv, "t")]);
    // 40 mm: inside the base clearance's 50 mm, outside the collision pairs' clearances.
    let (code, out) = verify(&s, "near.csv", &toward(0.04), &["--specimen", gcode]);
    assert_eq!(code, 7, "{out}");
    let line = failed(&out, "base clearance");
    assert!(
        line.contains(&at) && line.ends_with("; 1 row(s) fail"),
        "{line}"
    );
    assert!(out.contains("ok      collisions"), "{out}");
    // 120 mm: the chassis stands on every layer's bead.
    let (code, out) = verify(&s, "on.csv", &toward(0.12), &["--specimen", gcode]);
    assert_eq!(code, 7, "{out}");
    let line = failed(&out, "collisions");
    assert!(line.contains("base_link") && line.contains(&at), "{line}");
    assert!(failed(&out, "base clearance").contains(&at), "{out}");
}
