//! Real slicer and Inkscape fixtures (`tests/data/slicers/`, its README) planned end to end and
//! checked against each specimen's design centreline (`models/design.json`,
//! `inkscape/design.json`): the distance of every extruding nozzle sample to the design's
//! lines, arcs and ellipses, computed here in closed form, and that every layer covers the
//! whole design. Never against the planner's own numbers.

use crate::common::*;
use std::path::{Path, PathBuf};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/slicers")
        .join(name)
}

/// One primitive of a design centreline, in metres.
enum Primitive {
    Line([f64; 2], [f64; 2]),
    /// A full or partial circle: centre, radius, start and sweep (rad).
    Arc([f64; 2], f64, f64, f64),
    Ellipse([f64; 2], [f64; 2]),
}

impl Primitive {
    fn distance(&self, p: [f64; 2]) -> f64 {
        match *self {
            Primitive::Line(a, b) => dist_to_polyline(p, &[a, b], false),
            Primitive::Arc(c, r, start, sweep) => {
                let (dx, dy) = (p[0] - c[0], p[1] - c[1]);
                let a = dy.atan2(dx);
                let rel = if sweep >= 0.0 { a - start } else { start - a };
                let rel = rel.rem_euclid(std::f64::consts::TAU);
                if rel <= sweep.abs() {
                    (dx.hypot(dy) - r).abs()
                } else {
                    let end = |t: f64| [c[0] + r * t.cos(), c[1] + r * t.sin()];
                    let (e0, e1) = (end(start), end(start + sweep));
                    (p[0] - e0[0])
                        .hypot(p[1] - e0[1])
                        .min((p[0] - e1[0]).hypot(p[1] - e1[1]))
                }
            }
            Primitive::Ellipse(c, [a, b]) => {
                // Newton on the parameter of the nearest point, from the point's own angle.
                let (x, y) = (p[0] - c[0], p[1] - c[1]);
                let mut t = (y / b).atan2(x / a);
                for _ in 0..30 {
                    let (s, co) = t.sin_cos();
                    let (ex, ey) = (a * co - x, b * s - y);
                    let (dx, dy) = (-a * s, b * co);
                    let f = ex * dx + ey * dy;
                    let df = dx * dx + dy * dy + ex * (-a * co) + ey * (-b * s);
                    t -= f / df;
                }
                let (s, co) = t.sin_cos();
                (a * co - x).hypot(b * s - y)
            }
        }
    }

    /// Points along the primitive at most `step` apart.
    fn samples(&self, step: f64) -> Vec<[f64; 2]> {
        let n = |len: f64| ((len / step).ceil() as usize).max(1);
        match *self {
            Primitive::Line(a, b) => {
                let k = n((b[0] - a[0]).hypot(b[1] - a[1]));
                (0..=k)
                    .map(|j| {
                        let f = j as f64 / k as f64;
                        [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])]
                    })
                    .collect()
            }
            Primitive::Arc(c, r, start, sweep) => {
                let k = n(r * sweep.abs());
                (0..=k)
                    .map(|j| {
                        let t = start + sweep * j as f64 / k as f64;
                        [c[0] + r * t.cos(), c[1] + r * t.sin()]
                    })
                    .collect()
            }
            Primitive::Ellipse(c, [a, b]) => {
                let k = n(std::f64::consts::TAU * a.max(b));
                (0..k)
                    .map(|j| {
                        let t = std::f64::consts::TAU * j as f64 / k as f64;
                        [c[0] + a * t.cos(), c[1] + b * t.sin()]
                    })
                    .collect()
            }
        }
    }
}

/// The design centreline of `name` in `design` (a design.json, "specimens" or "drawings").
fn design(file: &str, group: &str, name: &str) -> Vec<Primitive> {
    let text = std::fs::read_to_string(fixture(file)).unwrap();
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    let pt = |v: &serde_json::Value| [v[0].as_f64().unwrap() * 1e-3, v[1].as_f64().unwrap() * 1e-3];
    let mut out = Vec::new();
    for c in json[group][name]["contours"].as_array().unwrap() {
        for p in c["primitives"].as_array().unwrap() {
            out.push(match p["type"].as_str().unwrap() {
                "line" => Primitive::Line(pt(&p["from"]), pt(&p["to"])),
                "arc" => Primitive::Arc(
                    pt(&p["centre"]),
                    p["radius"].as_f64().unwrap() * 1e-3,
                    p["start_deg"].as_f64().unwrap().to_radians(),
                    p["sweep_deg"].as_f64().unwrap().to_radians(),
                ),
                "ellipse" => Primitive::Ellipse(pt(&p["centre"]), pt(&p["semi_axes"])),
                other => panic!("unknown primitive {other}"),
            });
        }
    }
    assert!(!out.is_empty(), "{name} has a design");
    out
}

/// Plans `file` (SVG drawings with 10 layers) at a coarse rate and checks it against the
/// design: every extruding sample within `deviation` of the centreline, every 2 cm of the
/// centreline within `cover` of a sample of each of the 10 layers, the layers 10 mm apart.
fn plans_on_design(file: &str, prims: &[Primitive], deviation: f64, cover: f64) {
    let s = Scratch::new();
    let mut args = vec!["--rate", "20"];
    if file.ends_with(".svg") {
        args.extend(["--layers", "10"]);
    }
    let (csv, report) = plan_ok(&s, &fixture(file), &args);
    let (nx, ny, nz) = (
        csv.col("nozzle_x"),
        csv.col("nozzle_y"),
        csv.col("nozzle_z"),
    );
    let (layer, extruding) = (csv.col("layer"), csv.col("extruding"));
    let near = |p: [f64; 2]| {
        prims
            .iter()
            .map(|q| q.distance(p))
            .fold(f64::INFINITY, f64::min)
    };
    let (mut worst, mut at) = (0.0f64, 0);
    for i in (0..csv.len()).filter(|&i| extruding[i] == 1.0) {
        let d = near([nx[i], ny[i]]);
        if d > worst {
            (worst, at) = (d, i);
        }
    }
    assert!(
        worst < deviation,
        "{file}: a bead is {worst} m off the design at ({}, {})",
        nx[at],
        ny[at]
    );
    let probes: Vec<[f64; 2]> = prims.iter().flat_map(|p| p.samples(0.02)).collect();
    for l in 0..10 {
        let pts: Vec<[f64; 2]> = (0..csv.len())
            .filter(|&i| layer[i] == l as f64 && extruding[i] == 1.0)
            .map(|i| [nx[i], ny[i]])
            .collect();
        let zs: Vec<f64> = (0..csv.len())
            .filter(|&i| layer[i] == l as f64 && extruding[i] == 1.0)
            .map(|i| nz[i])
            .collect();
        assert!(!zs.is_empty(), "{file}: layer {l} prints nothing");
        let z = zs[zs.len() / 2];
        assert!(
            (z - 0.01 * (l + 1) as f64).abs() < 1e-6,
            "{file}: layer {l} at {z}"
        );
        for p in &probes {
            let d = pts
                .iter()
                .map(|q| (q[0] - p[0]).hypot(q[1] - p[1]))
                .fold(f64::INFINITY, f64::min);
            assert!(
                d < cover,
                "{file}: layer {l} misses the design at {p:?} by {d} m"
            );
        }
    }
    assert_eq!(report["plan"]["layers"].as_array().unwrap().len(), 10);
}

#[test]
fn prusaslicer_rect_wall_plans_on_its_design() {
    // PrusaSlicer rounds the corners by 2.4 mm (measurements.md) and stops each loop 4.5 mm
    // short; conditioning closes the gap, so the whole rectangle is printed bar the corners.
    let d = design("models/design.json", "specimens", "rect-wall");
    plans_on_design("prusaslicer/rect-wall.gcode", &d, 3e-3, 6e-3);
}

#[test]
fn slic3r_column_plans_on_its_design() {
    let d = design("models/design.json", "specimens", "column");
    plans_on_design("slic3r/column.gcode", &d, 5e-4, 4e-3);
}

#[test]
fn cura_ellipse_plans_on_its_design() {
    let d = design("models/design.json", "specimens", "ellipse");
    plans_on_design("cura/ellipse.gcode", &d, 5e-4, 4e-3);
}

#[test]
fn a_10000_point_ellipse_plans_on_its_design() {
    let d = design("inkscape/design.json", "drawings", "ellipse-10000");
    plans_on_design("inkscape/src/ellipse-10000.svg", &d, 5e-4, 4e-3);
}

/// The sane fixtures not checked above, each against its design (README "Which files are
/// sane"): every slicer's closed specimens that the ring plans, and the open walls whose
/// ends the slicer keeps. Tolerances from the slicers' own corner rule (measurements.md:
/// PrusaSlicer 2.4 mm, Slic3r 3.64 mm inside a sharp corner) and the 5 mm between samples at
/// 20 Hz; round shapes within 0.5 mm of the design.
#[test]
fn every_slicers_rectangle_plans_on_its_design() {
    let d = design("models/design.json", "specimens", "rect-wall");
    plans_on_design("slic3r/rect-wall.gcode", &d, 4e-3, 7e-3);
    plans_on_design("cura/rect-wall.gcode", &d, 1e-3, 5e-3);
    plans_on_design("prusaslicer/rect-wall.classic.gcode", &d, 4e-3, 7e-3);
}

#[test]
fn every_slicers_column_plans_on_its_design() {
    let d = design("models/design.json", "specimens", "column");
    plans_on_design("prusaslicer/column.gcode", &d, 5e-4, 4e-3);
    plans_on_design("cura/column.gcode", &d, 5e-4, 4e-3);
}

#[test]
fn every_slicers_ellipse_and_rounded_rectangle_plan_on_their_designs() {
    let e = design("models/design.json", "specimens", "ellipse");
    plans_on_design("prusaslicer/ellipse.gcode", &e, 5e-4, 4e-3);
    plans_on_design("slic3r/ellipse.gcode", &e, 5e-4, 4e-3);
    each_on_design(
        "rounded-rect",
        &[
            "prusaslicer/rounded-rect.gcode",
            "slic3r/rounded-rect.gcode",
            "cura/rounded-rect.gcode",
        ],
    );
}

/// [`plans_on_design`] for each of `files`, slicings of the specimen `name`: within 0.5 mm of
/// its design, every 2 cm of it covered within 4 mm.
fn each_on_design(name: &str, files: &[&str]) {
    let d = design("models/design.json", "specimens", name);
    for file in files {
        plans_on_design(file, &d, 5e-4, 4e-3);
    }
}

#[test]
fn the_straight_walls_and_the_inner_wall_plan_on_their_designs() {
    let d = design("models/design.json", "specimens", "straight-wall");
    // Slic3r runs an open wall to the solid's very ends.
    plans_on_design("slic3r/straight-wall.gcode", &d, 5e-4, 4e-3);
    // PrusaSlicer stops the bead centre half a bead (15 mm) inside each end; where the bead
    // stops, the last extruding sample may fall a sample (5 mm at 20 Hz) short of it.
    let [Primitive::Line(a, b)] = &d[..] else {
        panic!("the straight wall is one line")
    };
    let (ux, uy) = ((b[0] - a[0]) / 2.0, (b[1] - a[1]) / 2.0);
    let f = 0.015 / ux.hypot(uy);
    let short = Primitive::Line(
        [a[0] + f * ux, a[1] + f * uy],
        [b[0] - f * ux, b[1] - f * uy],
    );
    plans_on_design("prusaslicer/straight-wall.gcode", &[short], 5e-4, 5.5e-3);
    let d = design("models/design.json", "specimens", "rect-inner-wall");
    plans_on_design("slic3r/rect-inner-wall.gcode", &d, 4e-3, 7e-3);
    // PrusaSlicer stops the inner wall, an open one, 15 mm inside its ends.
    let mut d = d;
    let inner = d.pop().expect("the inner wall, last");
    d.extend(shortened(&[inner], 0.015, 0.015));
    plans_on_design("prusaslicer/rect-inner-wall.gcode", &d, 4e-3, 7e-3);
}

#[test]
fn curas_s_wall_plans_on_its_design() {
    // A ribbon in surface mode, from end to end; its start crumb is dropped.
    let d = design("models/design.json", "specimens", "s-wall");
    plans_on_design("cura/s-wall.gcode", &d, 5e-4, 6e-3);
}

/// Two columns 3 m apart, each slicer's sane file (Slic3r's from two objects: its one-object
/// file loses geometry, see the README): the base drives from one to the other.
#[test]
fn every_slicers_two_columns_plan_on_their_design() {
    each_on_design(
        "two-columns",
        &[
            "prusaslicer/two-columns.gcode",
            "slic3r/two-columns.two-objects.gcode",
            "cura/two-columns.gcode",
        ],
    );
}

/// `prims`, an open wall's primitives in order, with `start` metres cut off its first end and
/// `end` off its last: where a slicer stops the bead short of the solid's ends.
fn shortened(prims: &[Primitive], start: f64, end: f64) -> Vec<Primitive> {
    let n = prims.len();
    let cut = |i: usize, p: &Primitive| -> Primitive {
        let (s0, s1) = (
            if i == 0 { start } else { 0.0 },
            if i + 1 == n { end } else { 0.0 },
        );
        match *p {
            Primitive::Arc(c, r, from, sweep) => {
                let sign = sweep.signum();
                let (a0, a1) = (s0 / r, s1 / r);
                Primitive::Arc(c, r, from + sign * a0, sweep - sign * (a0 + a1))
            }
            Primitive::Line(a, b) => {
                let len = (b[0] - a[0]).hypot(b[1] - a[1]);
                let (ux, uy) = ((b[0] - a[0]) / len, (b[1] - a[1]) / len);
                Primitive::Line(
                    [a[0] + s0 * ux, a[1] + s0 * uy],
                    [b[0] - s1 * ux, b[1] - s1 * uy],
                )
            }
            Primitive::Ellipse(..) => panic!("an open wall has no ellipse"),
        }
    };
    prims.iter().enumerate().map(|(i, p)| cut(i, p)).collect()
}

/// The S walls PrusaSlicer and CuraEngine make (Cura's 1 m S wall is tested above, Slic3r's
/// is refused, its tight one in `searched.rs`), against their designs cut where the slicer
/// stops the bead short (the fixtures' README): PrusaSlicer 15 mm inside each end (its 1 m S
/// wall's end crumb at (100, 1100), 4.5 mm from the main piece, is joined to it: the bead
/// starts 15–19 mm inside); CuraEngine's ribbon to the very ends (its start crumb, up to
/// 4.7 mm, is joined to it). The last extruding sample may fall a sample (5 mm at 20 Hz) short
/// of where the bead stops.
#[test]
fn the_s_walls_of_prusaslicer_and_the_tight_one_of_curaengine_plan_on_their_designs() {
    let d = design("models/design.json", "specimens", "s-wall");
    plans_on_design(
        "prusaslicer/s-wall.gcode",
        &shortened(&d, 0.015, 0.015),
        5e-4,
        5.5e-3,
    );
    let d = design("models/design.json", "specimens", "s-wall-tight");
    let prusa = shortened(&d, 0.015, 0.015);
    plans_on_design("prusaslicer/s-wall-tight.gcode", &prusa, 5e-4, 5.5e-3);
    plans_on_design("cura/s-wall-tight.gcode", &d, 5e-4, 6e-3);
}

/// Each slicer's 91-layer column (285 m of bead, 0.91 m tall) plans whole. Taller than the parked
/// nozzle, it stood in the way of the move to park from every base offset the arm reaches
/// the top from: the base now backs off before that move. Checked from the file: every bead
/// on the design, every layer at its height, the nozzle (through the URDF, by `k`) held off
/// the column's faces by its radius and the layer threshold on the way to park wherever it is
/// below the top, the base backing straight away from the column before it parks, and
/// `verify` passing on each file.
#[test]
fn every_slicers_91_layer_column_plans_with_the_base_backing_off_it_before_parking() {
    let prims = design("models/design.json", "specimens", "column-91");
    for slicer in ["prusaslicer", "slic3r", "cura"] {
        plans_tall_column(&format!("{slicer}/column-91.gcode"), &prims);
    }
}

fn plans_tall_column(file: &str, prims: &[Primitive]) {
    let s = Scratch::new();
    let (csv, report) = plan_ok(&s, &fixture(file), &["--rate", "10"]);
    verifies(&s, &fixture(file));
    let (layer, extruding) = (csv.col("layer"), csv.col("extruding"));
    let (nx, ny, nz) = (
        csv.col("nozzle_x"),
        csv.col("nozzle_y"),
        csv.col("nozzle_z"),
    );
    let near = |p: [f64; 2]| {
        prims
            .iter()
            .map(|q| q.distance(p))
            .fold(f64::INFINITY, f64::min)
    };
    let printed: Vec<usize> = (0..csv.len()).filter(|&i| extruding[i] == 1.0).collect();
    for &i in &printed {
        let off = near([nx[i], ny[i]]);
        assert!(off < 5e-4, "{file}: a bead is {off} m off the design");
        let l = layer[i];
        assert!(
            nz[i] > 0.01 * l - 1e-6 && nz[i] < 0.01 * (l + 1.0) + 1e-6,
            "layer {l} at {}",
            nz[i]
        );
    }
    assert_eq!(layer[*printed.last().unwrap()], 90.0);
    let last = *printed.last().unwrap();
    let tips = replay_tip(&csv);
    let top = 0.91;
    // The URDF's nozzle cylinder is 20 mm in radius; the bead 30 mm wide.
    let needs = 0.015 + 0.020 + 0.003;
    // The lead-out runs on along the wall, rising to its lift: the way to park starts there.
    let lifted = (last..csv.len())
        .max_by(|&a, &b| nz[a].total_cmp(&nz[b]))
        .unwrap();
    assert!(nz[lifted] > top + 0.015, "the nozzle rises off the top");
    for (i, (tip, _)) in tips.iter().enumerate().skip(lifted) {
        if tip[2] < top + 0.003 {
            let off = near([tip[0], tip[1]]);
            assert!(
                off >= needs,
                "t = {} s: the nozzle {off} m from the wall's centre",
                csv.col("t")[i]
            );
        }
    }
    let centre = [0.6, 0.6];
    let from_centre =
        |i: usize| (csv.col("base_x")[i] - centre[0]).hypot(csv.col("base_y")[i] - centre[1]);
    let back_off = report["plan"]["park_back_off"]
        .as_f64()
        .expect("the base backs off");
    let n = csv.len() - 1;
    assert!(back_off > 0.02, "{back_off}");
    assert!(
        (from_centre(n) - from_centre(last) - back_off).abs() < 0.01,
        "the base backed {} m away from the column, the report says {back_off}",
        from_centre(n) - from_centre(last)
    );
}

/// The rectangle whose partition is joined to both long walls is refused, drawn and by
/// PrusaSlicer's and Slic3r's files, on the footprint, the drawing and Slic3r's file at the
/// partition: a refusal of the robot, not a gap of the planner. Checked here from the design
/// and the robot file: the base, with its clearance from each bead's edge all round, fits in
/// neither room at any heading (a rectangle fits in another at heading θ if and only if its
/// bounding box does). From beyond the long walls, J1 stands at least 0.23 m (the footprint's
/// front edge is 0.23 m ahead of it) plus the clearance and half the bead from the wall's
/// centreline, so the partition's middle, 0.5 m inside, is at least 0.795 m from J1: beyond
/// the robot file's printing class (the fixtures' README gives the figures).
#[test]
fn the_rectangle_with_a_partition_joined_to_both_walls_is_refused_at_the_partition() {
    let robot: toml::Value = toml::from_str(
        &std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/ridgeback_vs087.toml"),
        )
        .unwrap(),
    )
    .unwrap();
    let f = |table: &str, key: &str| robot[table][key].as_float().unwrap();
    let (bead, clearance) = (f("process", "bead_width"), f("planning", "base_clearance"));
    let (a, b) = (
        f("base", "length") + 2.0 * clearance,
        f("base", "width") + 2.0 * clearance,
    );
    let text = std::fs::read_to_string(fixture("models/design.json")).unwrap();
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    let spec = &json["specimens"]["rect-partition"]["contours"];
    let corners = spec[0]["corners"].as_array().unwrap();
    let x = |i: usize| corners[i][0].as_f64().unwrap() * 1e-3;
    let y = |i: usize| corners[i][1].as_f64().unwrap() * 1e-3;
    let partition = spec[1]["primitives"][0]["from"][0].as_f64().unwrap() * 1e-3;
    for width in [partition - x(0), x(1) - partition] {
        let (w, h) = (width - bead, y(2) - y(0) - bead);
        let fits = (0..=9000).any(|k| {
            let t = (k as f64 * 0.01).to_radians();
            a * t.cos() + b * t.sin() <= w && a * t.sin() + b * t.cos() <= h
        });
        assert!(!fits, "a {a} × {b} m base fits in a {w} × {h} m room");
    }
    // The design itself, drawn (10 layers): the rectangle and the partition as an open wall.
    let s = Scratch::new();
    let svg = s.path("rect-partition.svg");
    let mm = |v: f64| v * 1e3;
    std::fs::write(
        &svg,
        format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"3000mm\" height=\"2000mm\" \
             viewBox=\"0 0 3000 2000\"><g transform=\"matrix(1 0 0 -1 0 0)\">\
             <rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"black\"/>\
             <path d=\"M {p} {} L {p} {}\" fill=\"none\" stroke=\"black\"/></g></svg>",
            mm(x(0)),
            mm(y(0)),
            mm(x(1) - x(0)),
            mm(y(2) - y(0)),
            mm(y(0)),
            mm(y(2)),
            p = mm(partition),
        ),
    )
    .unwrap();
    let refusal = |specimen: &Path, args: &[&str]| -> (String, [f64; 2]) {
        let out = pwm_plan(s.dir.path())
            .arg(specimen)
            .args(args)
            .args(["--rate", "20", "--no-speed-search", "-o"])
            .arg(s.path("t.csv"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr).to_string();
        assert_eq!(out.status.code(), Some(5), "{err}");
        assert!(err.contains("footprint"), "{err}");
        assert!(!s.path("t.csv").exists(), "no output on a refusal");
        let at: Vec<f64> = err
            .split("nozzle at (")
            .nth(1)
            .and_then(|t| t.split(')').next())
            .unwrap()
            .split(", ")
            .map(|v| v.parse().unwrap())
            .collect();
        (err, [at[0], at[1]])
    };
    let on_partition =
        |at: [f64; 2]| (at[0] - partition).abs() < 0.02 && at[1] > y(0) && at[1] < y(2);
    let (err, at) = refusal(&svg, &["--layers", "10"]);
    assert!(on_partition(at), "{err}");
    // Slic3r prints it as one piece, the partition last: refused there. PrusaSlicer's first
    // piece, the U round the left room, already fails where its lead runs into that room.
    let (err, at) = refusal(&fixture("slic3r/rect-partition.gcode"), &[]);
    assert!(on_partition(at), "{err}");
    refusal(&fixture("prusaslicer/rect-partition.gcode"), &[]);
}
