//! Specimens one offset ring cannot serve: the searched base path (issue 21), planned with
//! `--base-path search`, and a column too small to drive around, printed with the base
//! standing still; checked from the files against the drawing.

use crate::common::{SMALL_COLUMN, Scratch, plan_ok, pwm_plan, replay_tip, verifies};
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

const S_WALL: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/data/slicers/inkscape/s-wall.plain.svg"
);

/// The footprint's half extents (0.96 × 0.793 m) and the clearance it keeps from a
/// centreline: the bead's half width (15 mm) and the base clearance (5 cm).
const HALF_FOOTPRINT: [f64; 2] = [0.48, 0.3965];
const FROM_CENTRELINE: f64 = 0.015 + 0.05;

/// The circle or arc of `radius` about `centre` from angle `a0` to `a1`, as `n` chords.
fn chords(centre: [f64; 2], radius: f64, a0: f64, a1: f64, n: usize) -> Vec<Segment> {
    let at = |j: usize| {
        let t = a0 + (a1 - a0) * j as f64 / n as f64;
        Vector::new(
            centre[0] + radius * t.cos(),
            centre[1] + radius * t.sin(),
            0.0,
        )
    };
    (0..n).map(|k| Segment::new(at(k), at(k + 1))).collect()
}

/// Distance from a point to the nearest of `walls`, m (in the plane z = 0).
fn to_walls(p: [f64; 2], walls: &[Segment]) -> f64 {
    let q = Vector::new(p[0], p[1], 0.0);
    walls
        .iter()
        .map(|w| {
            let (a, b) = (w.a, w.b);
            let t = ((q - a).dot(b - a) / (b - a).length_squared()).clamp(0.0, 1.0);
            (a + (b - a) * t - q).length()
        })
        .fold(f64::INFINITY, f64::min)
}

/// The least distance, by parry, between the base footprint at every other row of `csv` and
/// the centrelines `walls`.
fn footprint_clearance(csv: &crate::common::Csv, walls: &[Segment]) -> f64 {
    let box2 = Cuboid::new(Vector::new(HALF_FOOTPRINT[0], HALF_FOOTPRINT[1], 0.1));
    let (bx, by, bt) = (csv.col("base_x"), csv.col("base_y"), csv.col("base_theta"));
    let mut worst = f64::INFINITY;
    for i in (0..csv.len()).step_by(2) {
        let pose = Pose::from_parts(
            Vector::new(bx[i], by[i], 0.0),
            Rotation::from_rotation_z(bt[i]),
        );
        for seg in walls {
            let d = distance(&pose, &box2, &Pose::identity(), seg)
                .unwrap()
                .distance;
            worst = worst.min(d);
        }
    }
    worst
}

/// For each of `probes`, the nearest bead (the nozzle replayed through the URDF while it
/// extrudes) on each of ten layers, m; asserts the nozzle is within 1 mm of `walls` while it
/// extrudes.
fn nearest_beads(
    csv: &crate::common::Csv,
    walls: &[Segment],
    probes: &[[f64; 2]],
) -> Vec<[f64; 10]> {
    let tips = replay_tip(csv);
    let (extruding, layer) = (csv.col("extruding"), csv.col("layer"));
    let mut nearest = vec![[f64::INFINITY; 10]; probes.len()];
    for (i, (tip, _)) in tips.iter().enumerate() {
        if extruding[i] < 0.5 {
            continue;
        }
        let d = to_walls([tip[0], tip[1]], walls);
        assert!(d < 1e-3, "row {i}: nozzle {d} m off the design");
        let l = layer[i] as usize;
        for (k, p) in probes.iter().enumerate() {
            nearest[k][l] = nearest[k][l].min((tip[0] - p[0]).hypot(tip[1] - p[1]));
        }
    }
    nearest
}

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
    // The base footprint clear of the circles drawn as 720 chords each (chord error 0.2 mm,
    // allowed for).
    let tau = std::f64::consts::TAU;
    let walls: Vec<Segment> = CENTRES
        .iter()
        .flat_map(|&c| chords(c, RADIUS, 0.0, tau, 720))
        .collect();
    let worst = footprint_clearance(&csv, &walls);
    assert!(
        worst >= FROM_CENTRELINE - 3e-4,
        "base {worst} m from a centreline"
    );
    verifies(&s, Path::new(TWO_COLUMNS));
}

#[test]
fn an_s_wall_plans_with_the_nozzle_on_the_drawing_and_the_base_clear() {
    let s = Scratch::new();
    let (csv, report) = plan_ok(
        &s,
        Path::new(S_WALL),
        &["--layers", "2", "--rate", "20", "--base-path", "search"],
    );
    assert_eq!(report["plan"]["base_path"], "search");
    // The drawing (world m: SVG mm / 1000, y flipped): a half circle of 1 m over the top
    // about (1.1, −1.1), then one under about (3.1, −1.1), as chords of 0.8 mm (chord error
    // under 0.1 µm).
    let pi = std::f64::consts::PI;
    let mut walls = chords([1.1, -1.1], 1.0, pi, 0.0, 4000);
    walls.extend(chords([3.1, -1.1], 1.0, pi, 2.0 * pi, 4000));
    // While it extrudes, the nozzle (replayed through the URDF with `k`) is on the drawing,
    // and it covers the drawing: every 5 cm of it has a bead within 5 mm on both layers.
    let tips = replay_tip(&csv);
    let extruding = csv.col("extruding");
    let mut covered = vec![[false; 2]; walls.len() / 62 + 1];
    let z0 = tips
        .iter()
        .zip(extruding)
        .filter(|(_, e)| **e > 0.5)
        .map(|(t, _)| t.0[2])
        .fold(f64::INFINITY, f64::min);
    for (i, (tip, _)) in tips.iter().enumerate() {
        if extruding[i] < 0.5 {
            continue;
        }
        let d = to_walls([tip[0], tip[1]], &walls);
        assert!(d < 1e-3, "row {i}: nozzle {d} m off the drawing");
        let layer = usize::from(tip[2] > z0 + 0.005);
        for (k, c) in covered.iter_mut().enumerate() {
            let w = &walls[(k * 62).min(walls.len() - 1)];
            if (w.a.x - tip[0]).hypot(w.a.y - tip[1]) < 0.005 {
                c[layer] = true;
            }
        }
    }
    let gaps: Vec<usize> = (0..covered.len())
        .filter(|&k| !(covered[k][0] && covered[k][1]))
        .collect();
    assert!(
        gaps.is_empty(),
        "no bead near the drawing at chords {gaps:?}"
    );
    // The base's footprint clears the whole S, by parry.
    let mut coarse = chords([1.1, -1.1], 1.0, pi, 0.0, 400);
    coarse.extend(chords([3.1, -1.1], 1.0, pi, 2.0 * pi, 400));
    let worst = footprint_clearance(&csv, &coarse);
    // Chords of 8 mm: 8 µm off the arc, allowed for.
    assert!(
        worst >= FROM_CENTRELINE - 1e-4,
        "base {worst} m from the centreline"
    );
    verifies(&s, Path::new(S_WALL));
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
    // One ring around both columns: the arm cannot serve it. On the boxes it failed on a
    // self-collision (the J4 box); on the meshes the wrist clears and J2 runs out of range.
    assert_eq!(out.status.code(), Some(5));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("cause: joint limit (joint_2)"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

const S_WALL_TIGHT: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/data/slicers/slic3r/s-wall-tight.gcode"
);

#[test]
fn a_tight_s_wall_is_cut_at_its_inflection_and_printed_from_both_sides() {
    let s = Scratch::new();
    let (csv, report) = plan_ok(
        &s,
        Path::new(S_WALL_TIGHT),
        &["--rate", "20", "--base-path", "search"],
    );
    // The design (`models/design.json`, m): a half circle of 0.4 m over the top about
    // (0.5, 0.5), then one under about (1.3, 0.5); they meet at (0.9, 0.5). Neither side of
    // the wall has room for the base inside both bends, so it is cut where they meet.
    let pi = std::f64::consts::PI;
    let mut walls = chords([0.5, 0.5], 0.4, pi, 0.0, 2000);
    walls.extend(chords([1.3, 0.5], 0.4, pi, 2.0 * pi, 2000));
    let cuts = report["plan"]["base_path_cuts"].as_array().unwrap();
    assert!(!cuts.is_empty());
    for c in cuts {
        let (x, y) = (c["x"].as_f64().unwrap(), c["y"].as_f64().unwrap());
        assert!((x - 0.9).hypot(y - 0.5) < 1e-3, "cut at ({x}, {y})");
    }
    // While it extrudes, the nozzle (replayed through the URDF with `k`) is on the design;
    // every 1.6 cm of the design has a bead within 5 mm on every layer, the cut included
    // (Slic3r stops the bead centre 15 mm inside the wall's ends: those are not probed), and
    // on every layer the two stretches' beads come to the cut from either side with no gap
    // across it wider than one sample (5 mm at 20 Hz).
    let tips = replay_tip(&csv);
    let (extruding, layer) = (csv.col("extruding"), csv.col("layer"));
    let probes: Vec<[f64; 2]> = walls
        .iter()
        .step_by(25)
        .map(|w| [w.a.x, w.a.y])
        .filter(|p| {
            (p[0] - 0.1)
                .hypot(p[1] - 0.5)
                .min((p[0] - 1.7).hypot(p[1] - 0.5))
                > 0.016
        })
        .collect();
    let nearest = nearest_beads(&csv, &walls, &probes);
    let mut at_cut = [[f64::INFINITY; 2]; 10];
    for (i, (tip, _)) in tips.iter().enumerate() {
        if extruding[i] < 0.5 {
            continue;
        }
        let l = layer[i] as usize;
        let side = usize::from(tip[0] > 0.9);
        at_cut[l][side] = at_cut[l][side].min((tip[0] - 0.9).hypot(tip[1] - 0.5));
    }
    for (k, n) in nearest.iter().enumerate() {
        for (l, d) in n.iter().enumerate() {
            assert!(
                *d < 5e-3,
                "layer {l}: no bead within 5 mm of {:?}",
                probes[k]
            );
        }
    }
    for (l, d) in at_cut.iter().enumerate() {
        assert!(
            d[0] + d[1] < 5.1e-3,
            "layer {l}: the stretches end {d:?} m from the cut"
        );
    }
    // The base stood on both sides of the wall: above the first bend's top and below the
    // second's bottom.
    let by = csv.col("base_y");
    assert!(by.iter().any(|&y| y > 0.9) && by.iter().any(|&y| y < 0.1));
    // The base's footprint clears the whole S, by parry (chords of 2.5 mm: 2 µm off).
    let coarse: Vec<Segment> = walls.iter().step_by(4).cloned().collect();
    let worst = footprint_clearance(&csv, &coarse);
    assert!(
        worst >= FROM_CENTRELINE - 1e-4,
        "base {worst} m from the centreline"
    );
    verifies(&s, Path::new(S_WALL_TIGHT));
}

const CURA_L_ROOM: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/data/slicers/cura/l-room.gcode"
);

/// The L room's centreline (`models/design.json`, m), corner to corner, closed: the concave
/// corner at (1.1, 1.1), where CuraEngine puts its seam.
const L_ROOM: [[f64; 2]; 6] = [
    [0.1, 0.1],
    [3.1, 0.1],
    [3.1, 1.1],
    [1.1, 1.1],
    [1.1, 2.1],
    [0.1, 2.1],
];

#[test]
fn cura_s_l_room_seamed_in_its_concave_corner_plans_with_the_base_in_the_corner() {
    let s = Scratch::new();
    let (csv, report) = plan_ok(&s, Path::new(CURA_L_ROOM), &["--rate", "20"]);
    // The ring cannot turn in the concave corner; the search takes over.
    assert_eq!(report["plan"]["base_path"], "search");
    let walls: Vec<Segment> = (0..L_ROOM.len())
        .map(|k| {
            let (a, b) = (L_ROOM[k], L_ROOM[(k + 1) % L_ROOM.len()]);
            Segment::new(Vector::new(a[0], a[1], 0.0), Vector::new(b[0], b[1], 0.0))
        })
        .collect();
    // While it extrudes, the nozzle (replayed through the URDF with `k`) is on the design
    // (the corners blended within 1 mm), and every 5 cm of the design has a bead within
    // 5 mm on each of the ten layers.
    let probes: Vec<[f64; 2]> = walls
        .iter()
        .flat_map(|w| {
            let n = ((w.b - w.a).length() / 0.05).round() as usize;
            (0..n).map(move |j| {
                let p = w.a + (w.b - w.a) * (j as f64 / n as f64);
                [p.x, p.y]
            })
        })
        .collect();
    let nearest = nearest_beads(&csv, &walls, &probes);
    for (k, n) in nearest.iter().enumerate() {
        for (l, d) in n.iter().enumerate() {
            assert!(
                *d < 5e-3,
                "layer {l}: no bead within 5 mm of {:?}",
                probes[k]
            );
        }
    }
    // While the nozzle printed the concave corner, the base stood in the notch outside it
    // (x, y > 1.1 m), and its footprint clears the whole room, by parry.
    let (bx, by) = (csv.col("base_x"), csv.col("base_y"));
    let (nx, ny, on) = (
        csv.col("nozzle_x"),
        csv.col("nozzle_y"),
        csv.col("extruding"),
    );
    let at_corner: Vec<usize> = (0..csv.len())
        .filter(|&i| on[i] == 1.0 && (nx[i] - 1.1).hypot(ny[i] - 1.1) < 0.05)
        .collect();
    assert!(!at_corner.is_empty(), "no bead at the concave corner");
    for &i in &at_corner {
        let beside = 1.1 + HALF_FOOTPRINT[1];
        assert!(
            bx[i] > beside && by[i] > beside,
            "at t-row {i} the nozzle prints the corner from a base at ({}, {})",
            bx[i],
            by[i]
        );
    }
    let worst = footprint_clearance(&csv, &walls);
    assert!(
        worst >= FROM_CENTRELINE - 1e-9,
        "base {worst} m from the centreline"
    );
    // Every limit and the one IK class, from the file alone.
    verifies(&s, Path::new(CURA_L_ROOM));
}

#[test]
fn a_refusal_names_the_searched_candidate_that_failed_furthest() {
    use pwm_plan::io::specimen::read_file;
    use pwm_plan::plan::{PlanError, SearchFailure, corridor_survey, feasible, plan};
    use pwm_plan::robot::Robot;
    use pwm_plan::types::{BasePathChoice, PlanOptions};
    let robot = Robot::builtin().unwrap();
    let drawing = read_file(Path::new(TWO_COLUMNS)).unwrap();
    // Too fast for the base's turning limit: each candidate builds its path and fails a check.
    let opts = PlanOptions {
        speed: 0.45,
        rate: 20.0,
        base_path: BasePathChoice::Search,
        ..PlanOptions::defaults(&robot, 1)
    };
    let refusal = plan(&drawing, &robot, &opts, &mut ()).unwrap_err();
    let PlanError::Violation(v) = &refusal.error else {
        panic!("not a failed check: {}", refusal.error);
    };
    let failed = *refusal.search.clone().expect("the search was tried");
    assert!(failed.reported);
    assert!(failed.candidate > 1, "the first failed furthest");
    assert_eq!(failed.at.as_ref(), Some(&v.at));
    assert_eq!(failed.message, refusal.error.to_string());
    // The dry run the diagnosis asks fails the same way.
    let dry = feasible(&drawing, &robot, &opts).unwrap_err();
    assert_eq!(dry.to_string(), failed.message);
    // That candidate's corridor has its path all along (a check failed on it, not the
    // corridor), and it is not the first candidate's.
    let drawn = corridor_survey(&drawing, &robot, &opts, failed.candidate).unwrap();
    assert!(
        drawn
            .pieces
            .iter()
            .all(|p| p.broken.is_none() && !p.path.is_empty())
    );
    let first = corridor_survey(&drawing, &robot, &opts, 1).unwrap();
    assert_ne!(first.pieces[0].path, drawn.pieces[0].path);
    // Under `auto` the ring's failure (its start out of reach) is the one reported, and the
    // search's is kept beside it, for the drawing.
    let auto = PlanOptions {
        base_path: BasePathChoice::Auto,
        ..opts
    };
    let refusal = plan(&drawing, &robot, &auto, &mut ()).unwrap_err();
    assert!(
        matches!(refusal.error, PlanError::Start { .. }),
        "{}",
        refusal.error
    );
    let beside = SearchFailure {
        reported: false,
        ..failed
    };
    assert_eq!(refusal.search, Some(Box::new(beside)));
}

#[test]
fn a_column_too_small_to_drive_around_is_printed_with_the_base_standing_still() {
    let s = Scratch::new();
    // Circling a 12 cm column, the ring turns the base a whole turn a lap: its yaw passes
    // its acceleration limit, and the ring alone refuses the print (exit 5).
    pwm_plan(s.dir.path())
        .arg(SMALL_COLUMN)
        .args(["--base-path", "ring", "--rate", "50", "-q"])
        .assert()
        .code(5);
    let (csv, report) = plan_ok(&s, Path::new(SMALL_COLUMN), &["--rate", "50"]);
    assert_eq!(report["plan"]["base_path"], "stand");
    // Every row's base pose the first's, and at rest.
    for (column, rest) in [
        ("base_x", None),
        ("base_y", None),
        ("base_theta", None),
        ("base_x_vel", Some(0.0)),
        ("base_y_vel", Some(0.0)),
        ("base_theta_vel", Some(0.0)),
    ] {
        let v = csv.col(column);
        let at = rest.unwrap_or(v[0]);
        assert!(v.iter().all(|&x| x == at), "{column} moves");
    }
    // The nozzle, replayed through the URDF with `k`, on the column's circle while it
    // extrudes (Prusa's polygon is within 0.1 mm of it), and on every layer.
    let tips = replay_tip(&csv);
    let (extruding, layer) = (csv.col("extruding"), csv.col("layer"));
    let mut layers = std::collections::BTreeSet::new();
    for (i, (tip, _)) in tips.iter().enumerate() {
        if extruding[i] < 0.5 {
            continue;
        }
        let d = ((tip[0] - 0.3).hypot(tip[1] - 0.3) - 0.06).abs();
        assert!(d < 1e-3, "row {i}: nozzle {d} m off the column");
        layers.insert(layer[i] as u32);
    }
    assert_eq!(layers.len(), 10, "{layers:?}");
    // The footprint clear of the circle, drawn as 360 chords (chord error 0.02 mm), by parry.
    let walls = chords([0.3, 0.3], 0.06, 0.0, std::f64::consts::TAU, 360);
    let worst = footprint_clearance(&csv, &walls);
    assert!(
        worst >= FROM_CENTRELINE - 1e-4,
        "base {worst} m from the centreline"
    );
    verifies(&s, Path::new(SMALL_COLUMN));
}

#[test]
fn the_standing_base_s_failure_is_reported_only_when_it_was_asked_for_alone() {
    // Slic3r's S wall: the ring does not follow its bends, the search finds no way past its
    // lead-in, and the arm cannot reach it from one place either. The search's failure is
    // the one that says what to fix.
    let wall = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/slicers/slic3r/s-wall.gcode"
    );
    let s = Scratch::new();
    let refusal = |extra: &[&str]| {
        let out = pwm_plan(s.dir.path())
            .args(["check", wall, "--no-hints", "--rate", "20"])
            .args(extra)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(5));
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    let auto = refusal(&[]);
    assert!(auto.contains("no searched base path past"), "{auto}");
    assert!(!auto.contains("standing still"), "{auto}");
    let stand = refusal(&["--base-path", "stand"]);
    assert!(
        stand.contains("the base cannot print it standing still: no place beside it"),
        "{stand}"
    );
}

#[test]
fn a_cluster_too_tight_for_the_ring_reports_the_standing_base_s_limit_and_its_speed() {
    // Nine 5 cm squares 10 cm apart: the ring around the cluster starts out of reach; the
    // base standing beside it prints several squares before a corner meets joint_3's
    // acceleration limit. That limit is the one reported, with the speed at which the
    // standing base plans, and that speed plans.
    let squares = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/svg/nine-small-squares.svg"
    );
    let s = Scratch::new();
    let refusal = |extra: &[&str]| {
        let out = pwm_plan(s.dir.path())
            .args(["check", squares])
            .args(extra)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(5));
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    let ring = refusal(&["--base-path", "ring", "--no-hints"]);
    assert!(ring.contains("has no IK solution"), "{ring}");
    let auto = refusal(&[]);
    assert!(auto.contains("joint acceleration limit"), "{auto}");
    assert!(!auto.contains("has no IK solution"), "{auto}");
    let speed = auto
        .split("(--speed ")
        .nth(1)
        .and_then(|t| t.split(')').next())
        .unwrap_or_else(|| panic!("no speed hint: {auto}"));
    let v: f64 = speed.parse().unwrap();
    assert!(v < 0.1, "{auto}");
    let (_, report) = plan_ok(&s, Path::new(squares), &["--speed", speed]);
    assert_eq!(report["plan"]["base_path"], "stand");
    verifies(&s, Path::new(squares));
}

#[test]
fn small_columns_apart_are_each_printed_from_a_stance_of_their_own() {
    let columns = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/svg/two-small-columns.svg"
    );
    // Centres, world m (SVG mm / 1000, y flipped): 1.5 m apart, beyond one stance's reach.
    let centres = [[0.3, -0.3], [1.8, -0.3]];
    let s = Scratch::new();
    let (csv, report) = plan_ok(&s, Path::new(columns), &["--layers", "2", "--rate", "50"]);
    assert_eq!(report["plan"]["base_path"], "stand");
    // While the flow is on the base stands still, at one pose per column: each row's pose
    // is its column's first.
    let tips = replay_tip(&csv);
    let (bx, by, bt) = (csv.col("base_x"), csv.col("base_y"), csv.col("base_theta"));
    let extruding = csv.col("extruding");
    let mut stance: [Option<[f64; 3]>; 2] = [None; 2];
    for (i, (tip, _)) in tips.iter().enumerate() {
        if extruding[i] < 0.5 {
            continue;
        }
        let (k, d) = centres
            .iter()
            .map(|c| ((tip[0] - c[0]).hypot(tip[1] - c[1]) - 0.06).abs())
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        assert!(d < 1e-3, "row {i}: nozzle {d} m off the columns");
        let pose = [bx[i], by[i], bt[i]];
        assert_eq!(
            *stance[k].get_or_insert(pose),
            pose,
            "row {i}: the base moves"
        );
    }
    let [Some(a), Some(b)] = stance else {
        panic!("a column not printed: {stance:?}")
    };
    assert!((a[0] - b[0]).hypot(a[1] - b[1]) > 1.0, "{a:?} {b:?}");
    // The footprint clear of both circles at every other row, travel moves included.
    let tau = std::f64::consts::TAU;
    let walls: Vec<Segment> = centres
        .iter()
        .flat_map(|&c| chords(c, 0.06, 0.0, tau, 360))
        .collect();
    let worst = footprint_clearance(&csv, &walls);
    assert!(
        worst >= FROM_CENTRELINE - 1e-4,
        "base {worst} m from a centreline"
    );
    verifies(&s, Path::new(columns));
}
