//! End-to-end plans, checked from the files alone against the drawing and an independent
//! kinematics library (`k`), never against the planner's own numbers.

use crate::common::*;
use std::path::Path;

const H: f64 = 0.01;

/// The paper's specimen: a 2100 × 450 mm centreline rectangle.
const PAPER: &str = r#"<svg xmlns="http://www.w3.org/2000/svg" width="2300mm" height="650mm" viewBox="0 0 2300 650">
  <rect x="100" y="100" width="2100" height="450" fill="none" stroke="black"/>
</svg>"#;

/// The notch example: a gap narrower than the base, which no base path plans.
const NOTCH: &str = include_str!("../../examples/notch.svg");

fn paper_polyline() -> Vec<[f64; 2]> {
    vec![[0.1, -0.1], [2.2, -0.1], [2.2, -0.55], [0.1, -0.55]]
}

/// What every successful plan must satisfy, checked from the CSV.
struct Expect<'a> {
    /// The drawing's contours (points, closed), in the order of the `contour` column.
    walls: &'a [(&'a [[f64; 2]], bool)],
    layers: u32,
    speed: f64,
}

fn check_plan(csv: &Csv, e: &Expect) {
    let n = csv.len();
    assert!(n > 100);
    let (nx, ny, nz) = (
        csv.col("nozzle_x"),
        csv.col("nozzle_y"),
        csv.col("nozzle_z"),
    );
    let layer = csv.col("layer");
    let extruding = csv.col("extruding");

    // Replay through the URDF with an independent library: within 0.5 mm, nozzle pointing down.
    let tips = replay_tip(csv);
    let mut worst = 0.0f64;
    for (i, (p, z)) in tips.iter().enumerate() {
        let d = ((p[0] - nx[i]).powi(2) + (p[1] - ny[i]).powi(2) + (p[2] - nz[i]).powi(2)).sqrt();
        worst = worst.max(d);
        // Away from the print (the moves to and from park) the nozzle may point anywhere.
        assert!(
            extruding[i] == 0.0 || z[2] < -0.9999,
            "row {i}: nozzle axis {z:?} is not pointing down"
        );
    }
    assert!(
        worst < 5e-4,
        "replayed tip is {worst} m from the nozzle columns"
    );

    // Nozzle on the centreline of the drawing's contour the row names, while extruding.
    let contour = csv.col("contour");
    for i in 0..n {
        if extruding[i] == 1.0 {
            let (poly, closed) = e.walls[contour[i] as usize];
            let d = dist_to_polyline([nx[i], ny[i]], poly, closed);
            assert!(d < 1e-3, "row {i}: nozzle {d} m off the centreline");
        }
    }

    // Every layer covers each whole contour: every centimetre of it has a nozzle point.
    for (c, &(poly, closed)) in e.walls.iter().enumerate() {
        let probes = sample_polyline(poly, closed, 0.01);
        for l in 0..e.layers {
            let pts: Vec<[f64; 2]> = (0..n)
                .filter(|&i| layer[i] == l as f64 && extruding[i] == 1.0)
                .filter(|&i| contour[i] == c as f64)
                .map(|i| [nx[i], ny[i]])
                .collect();
            for p in &probes {
                let d = pts
                    .iter()
                    .map(|q| (q[0] - p[0]).hypot(q[1] - p[1]))
                    .fold(f64::INFINITY, f64::min);
                assert!(d < 2e-3, "layer {l} misses contour {c} at {p:?} by {d} m");
            }
        }
    }

    // Layers at the documented heights, one layer height apart: the most common z of layer k
    // is (k + 1)·h.
    for l in 0..e.layers {
        let mut zs: Vec<f64> = (0..n)
            .filter(|&i| layer[i] == l as f64)
            .map(|i| nz[i])
            .collect();
        zs.sort_by(f64::total_cmp);
        let median = zs[zs.len() / 2];
        assert!(
            (median - (l as f64 + 1.0) * H).abs() < 1e-9,
            "layer {l} at {median}"
        );
    }

    // Constant nozzle speed while extruding (finite differences of the file's columns).
    let t = csv.col("t");
    let errs: Vec<f64> = (1..n)
        .filter(|&i| extruding[i] == 1.0 && extruding[i - 1] == 1.0)
        .map(|i| {
            let d = ((nx[i] - nx[i - 1]).powi(2)
                + (ny[i] - ny[i - 1]).powi(2)
                + (nz[i] - nz[i - 1]).powi(2))
            .sqrt();
            (d / (t[i] - t[i - 1]) / e.speed - 1.0).abs()
        })
        .collect();
    assert!(p99(errs) < 0.02, "nozzle speed off target");

    // Joint positions inside the URDF's limits.
    for (name, lo, hi) in joint_limits() {
        for (i, &q) in csv.col(&name).iter().enumerate() {
            assert!(
                q >= lo && q <= hi,
                "row {i}: {name} = {q} outside [{lo}, {hi}]"
            );
        }
    }
    // Joint speeds under the URDF's velocity limits, from finite differences.
    let urdf = urdf_rs::read_file(URDF).unwrap();
    for j in &urdf.joints {
        if !j.name.starts_with("joint_") {
            continue;
        }
        let q = csv.col(&j.name);
        for i in 1..n {
            let v = (q[i] - q[i - 1]) / (t[i] - t[i - 1]);
            assert!(
                v.abs() <= j.limit.velocity * 1.0001,
                "row {i}: {} at {v} rad/s",
                j.name
            );
        }
    }

    // One IK class throughout: the wrist, elbow and shoulder configuration signs never change.
    let q3 = csv.col("joint_3");
    let q5 = csv.col("joint_5");
    let sign = |x: f64| x > 0.0;
    // Elbow stretched when the forearm (0.020 offset, 0.430 long) lines up with the upper arm.
    let stretched = (0.020f64).atan2(0.430);
    for i in 1..n {
        assert_eq!(sign(q5[i]), sign(q5[0]), "row {i}: wrist flipped");
        assert_eq!(
            sign(q3[i] - stretched),
            sign(q3[0] - stretched),
            "row {i}: elbow flipped"
        );
        assert!(q5[i].abs() > 0.05, "row {i}: wrist singular");
    }

    // The base footprint never over the wall: no wall point within half a bead of the
    // 0.960 × 0.793 m rectangle.
    let (bx, by, bt) = (csv.col("base_x"), csv.col("base_y"), csv.col("base_theta"));
    let wall: Vec<[f64; 2]> = e
        .walls
        .iter()
        .flat_map(|&(poly, closed)| sample_polyline(poly, closed, 0.005))
        .collect();
    for i in (0..n).step_by(5) {
        let (s, c) = bt[i].sin_cos();
        for p in &wall {
            let (dx, dy) = (p[0] - bx[i], p[1] - by[i]);
            let (lx, ly) = (c * dx + s * dy, -s * dx + c * dy);
            let gx = (lx.abs() - 0.48).max(0.0);
            let gy = (ly.abs() - 0.3965).max(0.0);
            assert!(
                gx.hypot(gy) > 0.015,
                "row {i}: base footprint over the wall at {p:?}"
            );
        }
    }
}

/// Points along a polyline at most `step` apart, its vertices included.
fn sample_polyline(poly: &[[f64; 2]], closed: bool, step: f64) -> Vec<[f64; 2]> {
    let m = poly.len();
    let segs = if closed { m } else { m - 1 };
    let mut out = Vec::new();
    for i in 0..segs {
        let (a, b) = (poly[i], poly[(i + 1) % m]);
        let len = (b[0] - a[0]).hypot(b[1] - a[1]);
        let k = (len / step).ceil() as usize;
        for j in 0..=k {
            let f = j as f64 / k as f64;
            out.push([a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])]);
        }
    }
    out
}

#[test]
fn paper_specimen_plans_within_every_measure() {
    let s = Scratch::new();
    let svg = s.write("paper.svg", PAPER);
    let (csv, report) = plan_ok(&s, &svg, &["--layers", "3"]);
    check_plan(
        &csv,
        &Expect {
            walls: &[(&paper_polyline(), true)],
            layers: 3,
            speed: 0.1,
        },
    );
    assert_eq!(report["plan"]["layers"].as_array().unwrap().len(), 3);
    assert_eq!(
        report["plan"]["samples"].as_u64().unwrap() as usize,
        csv.len()
    );
}

/// Counts restarts and keeps the samples since the last one.
#[derive(Default)]
struct Attempts {
    samples: Vec<pwm_plan::types::Sample>,
    restarts: usize,
    pushed: usize,
}

impl pwm_plan::types::SampleSink for Attempts {
    fn push(&mut self, s: &pwm_plan::types::Sample) -> Result<(), pwm_plan::types::OutputError> {
        self.samples.push(*s);
        self.pushed += 1;
        Ok(())
    }

    fn restart(&mut self) -> Result<(), pwm_plan::types::OutputError> {
        self.samples.clear();
        self.restarts += 1;
        Ok(())
    }
}

#[test]
fn base_path_candidates_that_fail_leave_nothing_in_the_sink() {
    use pwm_plan::io::specimen::read_svg;
    use pwm_plan::plan::plan;
    use pwm_plan::robot::Robot;
    use pwm_plan::types::PlanOptions;
    use pwm_plan::types::Specimen;
    let robot = Robot::builtin().unwrap();
    // On the paper specimen the most comfortable offsets bring the base's corner within the
    // footprint clearance at the first corner: the plan is a later candidate's, and the
    // screen of the base's poses rejects those before a sample is planned on them.
    let drawing = Specimen::from(read_svg(PAPER.as_bytes(), "paper.svg").unwrap());
    let opts = PlanOptions::defaults(&robot, 1);
    let mut sink = Attempts::default();
    let summary = plan(&drawing, &robot, &opts, &mut sink).unwrap();
    assert_eq!(
        summary.base.offset_source,
        pwm_plan::pipeline::base_path::OffsetSource::Reach
    );
    assert_eq!(sink.samples.len(), summary.samples);
    assert_eq!(
        sink.pushed, summary.samples,
        "a failed candidate was planned"
    );
    for (i, s) in sink.samples.iter().enumerate() {
        assert!(
            (s.t - i as f64 / opts.rate).abs() < 1e-9,
            "sample {i} at {}",
            s.t
        );
    }
    // The plan is the one asked for at the offset chosen, sample for sample.
    let given = PlanOptions {
        base_offset: Some(summary.base.offset),
        ..opts.clone()
    };
    let mut direct = Attempts::default();
    plan(&drawing, &robot, &given, &mut direct).unwrap();
    assert!(direct.samples == sink.samples);
    // A specimen no candidate plans: every one planned, each dropped from the sink.
    let notch = Specimen::from(read_svg(NOTCH.as_bytes(), "notch.svg").unwrap());
    let mut sink = Attempts::default();
    plan(&notch, &robot, &opts, &mut sink).unwrap_err();
    assert!(
        sink.restarts > 1 && sink.pushed > 0,
        "{} restarts",
        sink.restarts
    );
    assert!(sink.samples.is_empty());
}

#[test]
fn circle_in_centimetres() {
    let s = Scratch::new();
    let svg = s.write(
        "circle.svg",
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="100cm" height="100cm" viewBox="0 0 100 100">
             <circle cx="50" cy="50" r="30" fill="none" stroke="black"/></svg>"#,
    );
    let (csv, _) = plan_ok(&s, &svg, &["--layers", "2"]);
    let poly: Vec<[f64; 2]> = (0..2000)
        .map(|i| {
            let a = i as f64 / 2000.0 * std::f64::consts::TAU;
            [0.5 + 0.3 * a.cos(), -0.5 + 0.3 * a.sin()]
        })
        .collect();
    check_plan(
        &csv,
        &Expect {
            walls: &[(&poly, true)],
            layers: 2,
            speed: 0.1,
        },
    );
}

/// An open wall from (`x0`, 250) to (`x1`, 250) mm, drawn `width` mm wide, planned over 3
/// layers and checked against the drawing.
fn planned_wall(s: &Scratch, (x0, x1): (u32, u32), width: u32) -> Csv {
    let svg = s.write(
        "wall.svg",
        &format!(
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}mm" height="500mm" viewBox="0 0 {width} 500">
             <polyline points="{x0},250 {x1},250" fill="none" stroke="black"/></svg>"#
        ),
    );
    let (csv, _) = plan_ok(s, &svg, &["--layers", "3"]);
    let poly = [
        [f64::from(x0) / 1000.0, -0.25],
        [f64::from(x1) / 1000.0, -0.25],
    ];
    check_plan(
        &csv,
        &Expect {
            walls: &[(&poly, false)],
            layers: 3,
            speed: 0.1,
        },
    );
    csv
}

#[test]
fn open_wall_prints_back_and_forth() {
    let s = Scratch::new();
    let csv = planned_wall(&s, (200, 1700), 2000);
    // Layer 1 runs from the end back to the start.
    let (x, layer) = (csv.col("nozzle_x"), csv.col("layer"));
    let l1: Vec<f64> = (0..csv.len())
        .filter(|&i| layer[i] == 1.0)
        .map(|i| x[i])
        .collect();
    assert!(l1.first().unwrap() > l1.last().unwrap());
}

#[test]
fn a_wall_shorter_than_its_two_leads_is_printed_without_a_jump() {
    // A 10 cm wall: its leads (half its length each, not the 0.1 m the nozzle needs to reach
    // its speed in 2 s) are crossed in less time. Over 2 s the speed would have reached
    // 0.1 m/s 5 cm into the wall and jumped back to its start: refused on the base's
    // velocity, 2.5 m/s.
    let s = Scratch::new();
    let csv = planned_wall(&s, (200, 300), 500);
    // The nozzle, replayed through the URDF, never faster than the print speed while it
    // prints or runs its leads (2 % for the IK's tracking).
    let tips = replay_tip(&csv);
    let (t, layer) = (csv.col("t"), csv.col("layer"));
    let extruding = csv.col("extruding");
    let first = extruding.iter().position(|&e| e == 1.0).unwrap();
    let last = extruding.iter().rposition(|&e| e == 1.0).unwrap();
    for i in first..=last {
        let (p, q) = (tips[i - 1].0, tips[i].0);
        let v = ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2) + (q[2] - p[2]).powi(2)).sqrt()
            / (t[i] - t[i - 1]);
        assert!(v < 0.102, "row {i} (layer {}): nozzle at {v} m/s", layer[i]);
    }
}

#[test]
fn rotated_and_translated_drawing_in_mm() {
    let s = Scratch::new();
    let svg = s.write(
        "rotated.svg",
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="3000mm" height="3000mm" viewBox="0 0 3000 3000">
             <g transform="translate(1500 1500)"><g transform="rotate(30)">
               <rect x="-700" y="-300" width="1400" height="600" fill="none" stroke="black"/>
             </g></g></svg>"#,
    );
    let (csv, _) = plan_ok(&s, &svg, &["--layers", "2", "--speed", "0.08"]);
    // The corners by hand: rotate by 30° in SVG (y down), translate, then flip y.
    let (sn, cs) = 30f64.to_radians().sin_cos();
    let poly: Vec<[f64; 2]> = [
        (-700.0, -300.0),
        (700.0, -300.0),
        (700.0, 300.0),
        (-700.0, 300.0),
    ]
    .iter()
    .map(|&(x, y)| {
        let (u, v) = (cs * x - sn * y + 1500.0, sn * x + cs * y + 1500.0);
        [u / 1000.0, -v / 1000.0]
    })
    .collect();
    check_plan(
        &csv,
        &Expect {
            walls: &[(&poly, true)],
            layers: 2,
            speed: 0.08,
        },
    );
}

#[test]
fn polygon_with_a_concave_corner() {
    // A chevron: the top edge dips to a concave corner of 136° on the base's side.
    let s = Scratch::new();
    let svg = s.write(
        "chevron.svg",
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="2400mm" height="1400mm" viewBox="0 0 2400 1400">
             <polygon points="200,200 1200,600 2200,200 2200,1200 200,1200" fill="none" stroke="black"/></svg>"#,
    );
    let (csv, _) = plan_ok(&s, &svg, &["--layers", "2"]);
    let poly: Vec<[f64; 2]> = [
        (200.0, 200.0),
        (1200.0, 600.0),
        (2200.0, 200.0),
        (2200.0, 1200.0),
        (200.0, 1200.0),
    ]
    .iter()
    .map(|&(x, y)| [x / 1000.0, -y / 1000.0])
    .collect();
    check_plan(
        &csv,
        &Expect {
            walls: &[(&poly, true)],
            layers: 2,
            speed: 0.1,
        },
    );
}

/// The ring alone refuses `svg` (exit 5): its message.
fn ring_alone_refuses(s: &Scratch, svg: &Path) -> String {
    let assert = pwm_plan(s.dir.path())
        .arg(svg)
        .args(["--base-path", "ring"])
        .assert()
        .code(5);
    String::from_utf8_lossy(&assert.get_output().stderr).into_owned()
}

#[test]
fn a_right_angled_inner_corner_the_ring_cannot_turn_in_plans_by_the_search() {
    // An L whose notch is a 90° inner corner: the ring must stay 0.69 m from both walls to
    // turn there, which puts the corner beyond the arm, and the ring alone refuses it, saying
    // where. By default (`auto`) the searched path takes over, and the report says why.
    let s = Scratch::new();
    let svg = s.write(
        "ell.svg",
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="3000mm" height="2000mm" viewBox="0 0 3000 2000">
             <polygon points="200,200 2200,200 2200,800 1200,800 1200,1400 200,1400" fill="none" stroke="black"/></svg>"#,
    );
    let err = ring_alone_refuses(&s, &svg);
    assert!(
        err.contains("layer 0") && err.contains("t = ") && err.contains("nozzle at ("),
        "{err}"
    );
    assert!(!s.path("ell.trajectory.csv").exists());
    let (csv, report) = plan_ok(&s, &svg, &["--rate", "50"]);
    assert_eq!(report["plan"]["base_path"], "search");
    let why = report["plan"]["base_path_fallback"].as_str().unwrap();
    assert!(
        why.contains("layer 0") && why.contains("nozzle at ("),
        "{why}"
    );
    let poly: Vec<[f64; 2]> = [
        (200.0, 200.0),
        (2200.0, 200.0),
        (2200.0, 800.0),
        (1200.0, 800.0),
        (1200.0, 1400.0),
        (200.0, 1400.0),
    ]
    .iter()
    .map(|&(x, y)| [x / 1000.0, -y / 1000.0])
    .collect();
    check_plan(
        &csv,
        &Expect {
            walls: &[(&poly, true)],
            layers: 1,
            speed: 0.1,
        },
    );
    verifies(&s, &svg);
}

#[test]
fn contours_too_far_apart_for_one_base_ring_plan_by_the_search() {
    let s = Scratch::new();
    let svg = s.write(
        "two.svg",
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="6000mm" height="1000mm" viewBox="0 0 6000 1000">
             <rect x="100" y="100" width="800" height="800"/><rect x="5000" y="100" width="800" height="800"/></svg>"#,
    );
    // The ring alone: one ring round both squares is two loops.
    let err = ring_alone_refuses(&s, &svg);
    assert!(err.contains("not one loop (2 pieces)"), "{err}");
    // By default the search plans each square with its own path, driving between them.
    let (csv, report) = plan_ok(&s, &svg, &["--rate", "50"]);
    assert_eq!(report["plan"]["base_path"], "search");
    let why = report["plan"]["base_path_fallback"].as_str().unwrap();
    assert!(why.contains("not one loop (2 pieces)"), "{why}");
    assert_eq!(report["plan"]["travel"]["moves"], 1);
    let square = |x0: f64| -> Vec<[f64; 2]> {
        [(0.0, 0.0), (0.8, 0.0), (0.8, 0.8), (0.0, 0.8)]
            .iter()
            .map(|&(x, y)| [x0 + x, -0.1 - y])
            .collect()
    };
    let (a, b) = (square(0.1), square(5.0));
    check_plan(
        &csv,
        &Expect {
            walls: &[(&a, true), (&b, true)],
            layers: 1,
            speed: 0.1,
        },
    );
    verifies(&s, &svg);
}

#[test]
fn reruns_are_byte_identical() {
    let s = Scratch::new();
    let svg = s.write("paper.svg", PAPER);
    let run = |name: &str| {
        pwm_plan(s.dir.path())
            .arg(&svg)
            .args(["--layers", "1", "-o"])
            .arg(s.path(&format!("{name}.csv")))
            .arg("--report")
            .arg(s.path(&format!("{name}.json")))
            .assert()
            .success();
        (
            std::fs::read(s.path(&format!("{name}.csv"))).unwrap(),
            std::fs::read(s.path(&format!("{name}.json"))).unwrap(),
        )
    };
    let (a, b) = (run("a"), run("b"));
    assert!(a.0 == b.0, "trajectory bytes differ");
    // The reports differ only in the output name they record.
    let ra = String::from_utf8(a.1).unwrap().replace("a.csv", "X");
    let rb = String::from_utf8(b.1).unwrap().replace("b.csv", "X");
    assert_eq!(ra, rb);
}

#[test]
fn a_base_that_runs_over_the_wall_fails_and_writes_nothing() {
    let s = Scratch::new();
    let svg = s.write("paper.svg", PAPER);
    let out = s.path("bad.csv");
    let assert = pwm_plan(s.dir.path())
        .arg(&svg)
        .args(["--layers", "1", "--base-offset", "0.3", "-o"])
        .arg(&out)
        .arg("--report")
        .arg(s.path("bad.json"))
        .assert()
        .code(5);
    let err = String::from_utf8_lossy(&assert.get_output().stderr).into_owned();
    assert!(err.contains("base footprint clearance"), "{err}");
    assert!(err.contains("layer 0") && err.contains("t = "), "{err}");
    assert!(!out.exists() && !s.path("bad.json").exists());
    // No temporary file is left behind either.
    let left: Vec<_> = std::fs::read_dir(s.dir.path()).unwrap().collect();
    assert_eq!(left.len(), 1, "{left:?}");
}

#[test]
fn default_outputs_land_in_the_working_directory() {
    let s = Scratch::new();
    let svg = s.write("spec.svg", PAPER);
    let assert = pwm_plan(s.dir.path()).arg(&svg).assert().success();
    let out = String::from_utf8_lossy(&assert.get_output().stdout).into_owned();
    assert!(out.contains("worst margins"), "{out}");
    assert!(s.path("spec.trajectory.csv").exists());
    assert!(s.path("spec.report.json").exists());
}

#[test]
fn bad_options_are_usage_errors() {
    let s = Scratch::new();
    let svg = s.write("spec.svg", PAPER);
    for args in [
        &["--layers", "0"][..],
        &["--speed", "-1"],
        &["--layer-height", "0"],
        &["--rate", "0"],
    ] {
        pwm_plan(s.dir.path()).arg(&svg).args(args).assert().code(2);
    }
    assert!(!s.path("spec.trajectory.csv").exists());
}

#[test]
fn an_outer_wall_and_a_partition_are_both_printed_on_every_layer() {
    let s = Scratch::new();
    let svg = Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/two-wall.svg"
    ));
    let (csv, report) = plan_ok(&s, svg, &["--layers", "3"]);
    let outer = [[0.1, -0.1], [2.2, -0.1], [2.2, -0.35], [0.1, -0.35]];
    let partition = [[0.4, -0.225], [1.9, -0.225]];
    check_plan(
        &csv,
        &Expect {
            walls: &[(&outer, true), (&partition, false)],
            layers: 3,
            speed: 0.1,
        },
    );
    // Between contours the flow is off and the tip stays above every bead printed so far:
    // the top of the highest layer printed is (layer + 1)·h.
    let (nz, layer, extruding, contour) = (
        csv.col("nozzle_z"),
        csv.col("layer"),
        csv.col("extruding"),
        csv.col("contour"),
    );
    let mut last: Option<(f64, f64)> = None;
    let mut changes = 0;
    for i in 0..csv.len() {
        if extruding[i] == 1.0 {
            if let Some((c, _)) = last
                && c != contour[i]
            {
                changes += 1;
            }
            last = Some((contour[i], layer[i]));
        } else if let Some((c, l)) = last
            && c != contour[i]
        {
            let top = (l + 1.0) * H;
            assert!(
                nz[i] >= top - 1e-9,
                "row {i}: tip at {} under the bead top {top}",
                nz[i]
            );
        }
    }
    // Nearest first: each layer starts with the contour the last one ended on (outer,
    // partition | partition, outer | outer, partition), so the contour changes 3 times, not 5.
    assert_eq!(changes, 3, "contour changes");
    let plan = &report["plan"];
    assert_eq!(plan["contours"].as_u64(), Some(2));
    let travel = &plan["travel"];
    // The partition is joined to itself across layers 0–1 (it comes back from where it
    // stopped); every other change of pass is a travel move, the outer loop's too, from where
    // its lead-out stops back to where its next lead-in starts.
    assert_eq!(travel["moves"].as_u64(), Some(4), "{travel}");
    assert!(travel["time"].as_f64().unwrap() > 0.0 && travel["distance"].as_f64().unwrap() > 0.0);
    // The partition is printed from the side of the ring nearest the outer wall's seam: a
    // move round to the far side would take the base 4 m and about 17 s each.
    let (bx, by) = (csv.col("base_x"), csv.col("base_y"));
    let mut between = 0.0;
    let mut last = None;
    for i in 1..csv.len() {
        if extruding[i] == 1.0 {
            last = Some(contour[i]);
        } else if last.is_some_and(|c| c != contour[i]) {
            between += (bx[i] - bx[i - 1]).hypot(by[i] - by[i - 1]);
        }
    }
    assert!(
        between < 4.0,
        "the base drives {between} m between contours"
    );
    assert!(travel["time"].as_f64().unwrap() < 4.0 * 10.0, "{travel}");
    assert!(plan["extrusion_off_time"].as_f64().unwrap() >= travel["time"].as_f64().unwrap());
    // The file verifies on its own, base clearance against both walls included.
    pwm_plan(s.dir.path())
        .args(["verify", "plan.csv", "--specimen"])
        .arg(svg)
        .assert()
        .success();
}

#[test]
fn a_partition_beyond_the_arms_reach_is_refused_naming_it() {
    let s = Scratch::new();
    // The paper's wall, 45 cm wide, with a partition along its middle: 0.75 m from the base.
    let svg = s.write(
        "wide.svg",
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="2300mm" height="650mm" viewBox="0 0 2300 650">
             <rect x="100" y="100" width="2100" height="450" fill="none" stroke="black"/>
             <line x1="400" y1="325" x2="1900" y2="325" stroke="black"/></svg>"#,
    );
    let assert = pwm_plan(s.dir.path()).arg(&svg).assert().code(5);
    let err = String::from_utf8_lossy(&assert.get_output().stderr).into_owned();
    assert!(err.contains("contour 1 of layer 0"), "{err}");
}

/// The centreline of `examples/small-specimen.gcode`: a 1.2 × 0.4 m rectangle with corners
/// at (0.1, 0.1) and (1.3, 0.5) m, rounded with 50 mm arcs, sampled every ~1 mm.
fn small_specimen_centreline() -> Vec<[f64; 2]> {
    let r = 0.05;
    // Arc centres, counter-clockwise from the bottom right.
    let centres = [[1.25, 0.15], [1.25, 0.45], [0.15, 0.45], [0.15, 0.15]];
    let mut out = Vec::new();
    for (k, c) in centres.iter().enumerate() {
        let start = -std::f64::consts::FRAC_PI_2 + k as f64 * std::f64::consts::FRAC_PI_2;
        for j in 0..=80 {
            let a = start + std::f64::consts::FRAC_PI_2 * j as f64 / 80.0;
            out.push([c[0] + r * a.cos(), c[1] + r * a.sin()]);
        }
    }
    out
}

#[test]
fn a_slicers_gcode_plans_with_its_own_layers_and_feed_rate() {
    let s = Scratch::new();
    let gcode = Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/small-specimen.gcode"
    ));
    let (csv, report) = plan_ok(&s, gcode, &[]);
    check_plan(
        &csv,
        &Expect {
            walls: &[(&small_specimen_centreline(), true)],
            layers: 3,
            speed: 0.1,
        },
    );
    let options = &report["inputs"]["options"];
    assert_eq!(options["speed_source"], "file", "{options}");
    // The commands the reader passed over are in the report too.
    let warnings = report["inputs"]["warnings"].as_array().unwrap();
    assert!(
        warnings
            .iter()
            .any(|w| w.as_str().unwrap().starts_with("M73")),
        "{warnings:?}"
    );
    assert_eq!(options["layers"].as_u64(), Some(3));
    assert_eq!(report["plan"]["layers"].as_array().unwrap().len(), 3);
    // `--speed` replaces the slicer's feed rate, and the report says so.
    let (csv, report) = plan_ok(&s, gcode, &["--speed", "0.08"]);
    assert_eq!(report["inputs"]["options"]["speed_source"], "option");
    check_plan(
        &csv,
        &Expect {
            walls: &[(&small_specimen_centreline(), true)],
            layers: 3,
            speed: 0.08,
        },
    );
    // The layers are the file's: `--layers` is refused with it, as a usage error.
    let assert = pwm_plan(s.dir.path())
        .arg(gcode)
        .args(["--layers", "5"])
        .assert()
        .code(2);
    let err = String::from_utf8_lossy(&assert.get_output().stderr).into_owned();
    assert!(err.contains("layers") && err.contains("G-code"), "{err}");
}

/// G-code for `layers` layers of an outer rectangle (x 100–2200 mm, y 100–`top` mm) and a
/// partition along its middle, from x 400 to 1900 mm, as a slicer writes them.
fn two_wall_gcode(layers: u32, top: f64) -> String {
    let mid = 0.5 * (100.0 + top);
    let mut g = String::from("; generated by hand, PrusaSlicer style\nG21\nG90\nM83\nG92 E0\n");
    for k in 1..=layers {
        let z = 10 * k;
        g += &format!(";LAYER_CHANGE\n;Z:{z}\nG1 Z{z} F720\nG1 X1000 Y100 F12000\n");
        g += &format!(
            ";TYPE:External perimeter\nG1 X2200 Y100 E1 F6000\nG1 X2200 Y{top} E1\n\
             G1 X100 Y{top} E1\nG1 X100 Y100 E1\nG1 X1000 Y100 E1\n"
        );
        g += &format!(
            "G1 E-1 F2400\nG1 Z{} F720\nG1 X400 Y{mid} F12000\nG1 Z{z}\nG1 E1\n\
             ;TYPE:Internal perimeter\nG1 X1900 Y{mid} E1 F6000\nG1 E-1\nG1 Z{} F720\n",
            z + 2,
            z + 2
        );
    }
    g
}

#[test]
fn gcode_with_two_contours_per_layer_travels_between_them() {
    let s = Scratch::new();
    let g = s.write("two.gcode", &two_wall_gcode(2, 350.0));
    let (csv, report) = plan_ok(&s, &g, &[]);
    let outer = [[0.1, 0.1], [2.2, 0.1], [2.2, 0.35], [0.1, 0.35]];
    let partition = [[0.4, 0.225], [1.9, 0.225]];
    check_plan(
        &csv,
        &Expect {
            walls: &[(&outer, true), (&partition, false)],
            layers: 2,
            speed: 0.1,
        },
    );
    assert_eq!(report["plan"]["contours"].as_u64(), Some(2));
    assert!(report["plan"]["travel"]["moves"].as_u64().unwrap() >= 1);
    // Too wide for the arm to reach the partition: the error names it and its line.
    let g = s.write("wide.gcode", &two_wall_gcode(1, 550.0));
    let assert = pwm_plan(s.dir.path()).arg(&g).assert().code(5);
    let err = String::from_utf8_lossy(&assert.get_output().stderr).into_owned();
    let line = two_wall_gcode(1, 550.0)
        .lines()
        .position(|l| l.starts_with("G1 X1900"))
        .unwrap()
        + 1;
    assert!(
        err.contains(&format!("contour 1 of layer 0 (line {line})")),
        "{err}"
    );
}

/// The report's material from the trajectory file: the nozzle path between consecutive
/// extruding rows times the bead's section, the flow's time from the rows' count, and the
/// volume against the drawing (every layer lays the whole contour once).
#[test]
fn material_and_time_match_the_trajectory_and_the_drawing() {
    let s = Scratch::new();
    let two_wall = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/two-wall.svg");
    let (csv, report) = plan_ok(&s, &two_wall, &["--layers", "3"]);
    let m = &report["plan"]["material"];
    let f = |k: &str| {
        m[k].as_f64()
            .unwrap_or_else(|| panic!("plan.material.{k}: {m}"))
    };
    let (x, y, z) = (
        csv.col("nozzle_x"),
        csv.col("nozzle_y"),
        csv.col("nozzle_z"),
    );
    let (t, extruding) = (csv.col("t"), csv.col("extruding"));
    let flowing: Vec<usize> = (0..csv.len()).filter(|&i| extruding[i] == 1.0).collect();
    let length: f64 = flowing
        .windows(2)
        .filter(|w| w[1] == w[0] + 1)
        .map(|w| {
            let (a, b) = (w[0], w[1]);
            ((x[b] - x[a]).powi(2) + (y[b] - y[a]).powi(2) + (z[b] - z[a]).powi(2)).sqrt()
        })
        .sum();
    let (bead, h) = (f("bead_width_m"), f("layer_height_m"));
    assert_eq!((bead, h), (0.03, H), "{m}");
    let volume = length * bead * h;
    assert!(
        (f("volume_m3") - volume).abs() <= 0.01 * volume,
        "volume {} against {volume} from the file",
        f("volume_m3")
    );
    assert!((f("mass_kg") - f("volume_m3") * f("density_kg_m3")).abs() < 1e-9);
    let dt = 1.0 / report["plan"]["rate"].as_f64().unwrap();
    let flow_time = flowing.len() as f64 * dt;
    assert!((f("flow_time_s") - flow_time).abs() < 1e-6, "{m}");
    let print_time = t[*flowing.last().unwrap()] - t[flowing[0]] + dt;
    assert!((f("print_time_s") - print_time).abs() < 1e-6, "{m}");
    assert!(
        f("flow_off_time_s") > 0.0,
        "two walls need a travel move: {m}"
    );
    let litres_a_minute = f("volume_m3") * 1e3 / (flow_time / 60.0);
    assert!(
        (f("pump_rate_l_per_min") - litres_a_minute).abs() < 1e-9,
        "{m}"
    );
    // The flow is on only at the print speed: the bead's section swept at 0.10 m/s.
    let closed_form = 0.10 * bead * h * 1e3 * 60.0;
    assert!(
        (f("pump_rate_l_per_min") - closed_form).abs() <= 0.01 * closed_form,
        "pump {} L/min against {closed_form}",
        f("pump_rate_l_per_min")
    );
    // The drawing: an outer 2.1 × 0.25 m rectangle and a 1.5 m partition
    // (examples/two-wall.svg), each laid once per layer.
    let drawn = 3.0 * (2.0 * (2.1 + 0.25) + 1.5);
    assert!(
        (f("extruded_length_m") - drawn).abs() <= 0.01 * drawn,
        "extruded {} m against {drawn} m drawn",
        f("extruded_length_m")
    );
}

/// A low print left without a hop (`--hop 0`): the nozzle leaves the last bead at its height,
/// as the checks allow, and the base does not back off before the move to park (it did when
/// the probe held the nozzle to the last layer, which it stands on). From the file: the base
/// is where the print left it from the last bead to the end.
#[test]
fn a_low_print_left_without_a_hop_parks_without_backing_off() {
    let s = Scratch::new();
    let svg = s.write("paper.svg", PAPER);
    let (csv, report) = plan_ok(&s, &svg, &["--layers", "3", "--hop", "0", "--rate", "20"]);
    assert!(
        report["plan"].get("park_back_off").is_none(),
        "{}",
        report["plan"]
    );
    let extruding = csv.col("extruding");
    let last = (0..csv.len()).rev().find(|&i| extruding[i] == 1.0).unwrap();
    let (bx, by) = (csv.col("base_x"), csv.col("base_y"));
    let n = csv.len() - 1;
    // The lead-out brings the base to rest; then it stays.
    let rest = (last..n)
        .find(|&i| bx[i] == bx[n] && by[i] == by[n])
        .unwrap();
    assert!((rest..=n).all(|i| bx[i] == bx[n] && by[i] == by[n]));
    let q1 = csv.col("joint_1");
    assert!(
        (rest..n).any(|i| q1[i] != q1[n]),
        "the arm parks with the base at rest ({rest} of {n})"
    );
}

/// A layer rising less than the nozzle–layer clearance above the one under it is refused by
/// the library itself, not only by the command line: the checker would hold the nozzle that
/// close to the layer under its own only where that layer is a box of its own.
#[test]
fn a_layer_thinner_than_the_nozzle_clearance_is_refused_before_planning() {
    let layer = |z: f64| {
        format!("G1 Z{z} F720\nG0 X100 Y100\nG1 X1100 Y100 E10 F6000\nG1 X1100 Y500 E10\n")
    };
    let robot = pwm_plan::robot::Robot::builtin().unwrap();
    let minimum = robot.collision.params.nozzle_layer_clearance;
    for (second, thin) in [(12.0, true), (10.0 + 1e3 * minimum, false)] {
        let text = format!("G21\nG90\nM83\n{}{}", layer(10.0), layer(second));
        let sliced = pwm_plan::io::specimen::read_gcode(&text, "thin.gcode").unwrap();
        let specimen = pwm_plan::types::Specimen::from(sliced);
        let opts = pwm_plan::types::PlanOptions::defaults(&robot, 1).for_specimen(&specimen);
        let mut samples: Vec<pwm_plan::types::Sample> = Vec::new();
        let got = pwm_plan::plan::plan(&specimen, &robot, &opts, &mut samples);
        match got {
            Err(r) if thin => match r.error {
                pwm_plan::plan::PlanError::ThinLayer { layer, rise, .. } => {
                    assert_eq!(layer, 1);
                    assert!((rise - 0.002).abs() < 1e-9, "{rise}");
                }
                other => panic!("{other}"),
            },
            Err(r) => assert!(
                !matches!(r.error, pwm_plan::plan::PlanError::ThinLayer { .. }),
                "{}",
                r.error
            ),
            Ok(_) if thin => panic!("a 2 mm layer planned"),
            Ok(_) => {}
        }
    }
}
