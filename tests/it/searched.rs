//! The searched base path (issue 21): specimens one offset ring cannot serve, planned with
//! `--base-path search` and checked from the files against the drawing.

use crate::common::{Scratch, plan_ok, pwm_plan, replay_tip};
use parry3d_f64::math::{Pose, Rotation, Vector};
use parry3d_f64::query::distance;
use parry3d_f64::shape::{Cuboid, Segment};
use std::path::Path;

const TWO_COLUMNS: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/data/slicers/inkscape/two-columns.plain.svg"
);

/// The drawing's columns: centres (world m: SVG mm / 1000, y flipped) and radius.
const CENTRES: [[f64; 2]; 2] = [[0.4, -0.4], [3.4, -0.4]];
const RADIUS: f64 = 0.3;

#[test]
fn two_columns_plan_with_the_nozzle_on_the_drawing_and_the_base_clear() {
    let s = Scratch::new();
    let (csv, report) = plan_ok(
        &s,
        Path::new(TWO_COLUMNS),
        &["--layers", "1", "--rate", "20", "--base-path", "search"],
    );
    assert_eq!(report["inputs"]["options"]["base_path"], "search");
    // The nozzle, replayed through the URDF with `k`, on one of the two circles while it
    // extrudes; both columns printed.
    let tips = replay_tip(&csv);
    let extruding = csv.col("extruding");
    let mut seen = [0usize; 2];
    for (i, (tip, _)) in tips.iter().enumerate() {
        if extruding[i] < 0.5 {
            continue;
        }
        let (k, d) = CENTRES
            .iter()
            .map(|c| ((tip[0] - c[0]).hypot(tip[1] - c[1]) - RADIUS).abs())
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        assert!(d < 1e-3, "row {i}: nozzle {d} m off the drawing");
        seen[k] += 1;
    }
    assert!(seen[0] > 100 && seen[1] > 100, "{seen:?}");
    // The base footprint (0.96 × 0.793 m) at least the clearance (5 cm) from the bead's edge
    // (15 mm either side of the centreline) at every row, by parry against the circles
    // drawn as 720 chords each (chord error 0.2 mm, allowed for).
    let box2 = Cuboid::new(Vector::new(0.48, 0.3965, 0.1));
    let mut chords = Vec::new();
    for c in CENTRES {
        for k in 0..720 {
            let a = |j: usize| {
                let t = j as f64 * std::f64::consts::TAU / 720.0;
                Vector::new(c[0] + RADIUS * t.cos(), c[1] + RADIUS * t.sin(), 0.0)
            };
            chords.push(Segment::new(a(k), a(k + 1)));
        }
    }
    let (bx, by, bt) = (csv.col("base_x"), csv.col("base_y"), csv.col("base_theta"));
    let mut worst = f64::INFINITY;
    for i in (0..csv.len()).step_by(2) {
        let pose = Pose::from_parts(
            Vector::new(bx[i], by[i], 0.0),
            Rotation::from_rotation_z(bt[i]),
        );
        for seg in &chords {
            let d = distance(&pose, &box2, &Pose::identity(), seg)
                .unwrap()
                .distance;
            worst = worst.min(d);
        }
    }
    assert!(
        worst >= 0.015 + 0.05 - 3e-4,
        "base {worst} m from a centreline"
    );
    // The file passes `verify` from the file alone, with the specimen.
    let out = pwm_plan(s.dir.path())
        .arg("verify")
        .arg(s.path("plan.csv"))
        .arg("--specimen")
        .arg(std::fs::canonicalize(TWO_COLUMNS).unwrap())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn the_ring_alone_still_refuses_two_columns() {
    let s = Scratch::new();
    let out = pwm_plan(s.dir.path())
        .arg("check")
        .arg(std::fs::canonicalize(TWO_COLUMNS).unwrap())
        .args(["--layers", "1", "--base-path", "ring", "--no-hints"])
        .output()
        .unwrap();
    // One ring around both columns: the arm cannot serve it without a self-collision.
    assert_eq!(out.status.code(), Some(5));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("collision"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
