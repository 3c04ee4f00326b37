//! Integration tests of the G-code reader (`pwm_plan::io::specimen::read_gcode`): geometry, layers
//! and feed rates are checked against values worked out by hand from the fixtures in
//! `tests/data/gcode/`, and every error by its message and line. The reader is faithful (every
//! path open, nothing dropped); what the planner prints is the reader's output once
//! conditioned (`pwm_plan::pipeline::condition`) with the built-in robot's tolerances, which
//! most tests look at.

use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use nalgebra::Point2;
use pwm_plan::io::specimen::{CHORD_TOLERANCE, SpecimenError, read_gcode, read_gcode_file};
use pwm_plan::pipeline::condition::{ConditionSummary, condition};
use pwm_plan::robot::{ConditioningParams, Robot};
use pwm_plan::types::{Contour, Sliced, Specimen};

const MM: f64 = 1e-3;

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/gcode")
        .join(name)
}

/// The built-in robot's conditioning tolerances.
fn tolerances() -> ConditioningParams {
    Robot::builtin().unwrap().conditioning
}

/// `s` as the planner prints it, and what conditioning did.
fn conditioned(s: Sliced) -> (Sliced, ConditionSummary) {
    let c = condition(&Specimen::Sliced(s), &tolerances()).unwrap_or_else(|e| panic!("{e}"));
    match c.specimen {
        Specimen::Sliced(s) => (s, c.summary),
        Specimen::Drawing(_) => unreachable!("a sliced path stays sliced"),
    }
}

/// The reader's output for the fixture `name`.
fn raw(name: &str) -> Sliced {
    read_gcode_file(&data(name)).unwrap_or_else(|e| panic!("{e}"))
}

/// The fixture `name` as the planner prints it.
fn read(name: &str) -> Sliced {
    conditioned(raw(name)).0
}

/// The 1-based line of `name` that contains `marker` (exactly one does).
fn line_of(name: &str, marker: &str) -> usize {
    let text = std::fs::read_to_string(data(name)).unwrap();
    let lines: Vec<usize> = text
        .lines()
        .enumerate()
        .filter(|(_, l)| l.contains(marker))
        .map(|(i, _)| i + 1)
        .collect();
    assert_eq!(lines.len(), 1, "{marker:?} in {name}: {lines:?}");
    lines[0]
}

/// The reader's output for `text`.
fn ok(text: &str) -> Sliced {
    read_gcode(text, "t.gcode").unwrap_or_else(|e| panic!("{e}"))
}

/// `text` as the planner prints it.
fn printed(text: &str) -> Sliced {
    conditioned(ok(text)).0
}

/// The message of the error `text` gives; it must contain every needle.
fn err(text: &str, needles: &[&str]) -> SpecimenError {
    match read_gcode(text, "t.gcode") {
        Ok(s) => panic!("expected an error, got {s:?}"),
        Err(e) => {
            let m = e.to_string();
            for n in needles {
                assert!(m.contains(n), "`{n}` not in: {m}");
            }
            e
        }
    }
}

fn p(x_mm: f64, y_mm: f64) -> Point2<f64> {
    Point2::new(x_mm * MM, y_mm * MM)
}

fn assert_points(c: &Contour, expected: &[Point2<f64>]) {
    assert_eq!(c.points.len(), expected.len(), "{:?}", c.points);
    for (a, b) in c.points.iter().zip(expected) {
        assert!((a - b).norm() < 1e-12, "{a} != {b}");
    }
}

fn close_to(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * b.abs().max(1.0)
}

#[test]
fn prusaslicer_square_two_layers() {
    let name = "prusa-square.gcode";
    // As read: every path open, the gap fill kept.
    let read = raw(name);
    assert_eq!(read.layers.len(), 2, "the Z-hops at 20.6 mm make no layer");
    assert_eq!(read.layers[0].contours.len(), 2);
    assert!(
        read.layers
            .iter()
            .flat_map(|l| &l.contours)
            .all(|c| !c.closed)
    );
    assert_points(
        &read.layers[0].contours[0],
        &[
            p(100., 100.),
            p(500., 100.),
            p(500., 500.),
            p(100., 500.),
            p(100., 100.),
        ],
    );
    assert_points(
        &read.layers[0].contours[1],
        &[p(300., 300.), p(300.5, 300.)],
    );
    // As printed.
    let (s, summary) = conditioned(read);
    assert_eq!(s.layers.len(), 2);
    assert!(close_to(s.layers[0].z, 0.010));
    assert!(close_to(s.layers[1].z, 0.020));

    let first = &s.layers[0];
    assert_eq!(first.contours.len(), 1, "the 0.5 mm gap fill is dropped");
    assert!(first.contours[0].closed);
    assert_points(
        &first.contours[0],
        &[p(100., 100.), p(500., 100.), p(500., 500.), p(100., 500.)],
    );
    assert!(close_to(first.contours[0].length(), 1.6));
    assert_eq!(first.lines, vec![line_of(name, "<first wall>")]);

    let second = &s.layers[1];
    assert_eq!(second.contours.len(), 2);
    // Ends 0.3 mm short of its start: closed across the gap; the end point, on the closing
    // edge, is simplified away.
    assert!(second.contours[0].closed);
    assert_points(
        &second.contours[0],
        &[p(100., 100.), p(500., 100.), p(500., 500.), p(100., 500.)],
    );
    assert_eq!(summary.closed.count, 1);
    assert!((summary.closed.largest_gap - 0.3 * MM).abs() < 1e-12);
    assert!(!second.contours[1].closed);
    assert_points(&second.contours[1], &[p(600., 100.), p(600., 500.)]);
    assert_eq!(
        second.lines,
        vec![line_of(name, "<second wall>"), line_of(name, "<open wall>")]
    );
    let crumb = line_of(name, "<crumb>");
    assert_eq!(summary.dropped.count, 1);
    assert!(
        summary.warnings()[0].ends_with(&format!("layer 0 line {crumb}")),
        "{:?}",
        summary.warnings()
    );

    assert_eq!(s.feed_rate, Some(0.1), "F6000 mm/min");
    let m104 = line_of(name, "M104 S0 ; set extruder temp");
    assert!(
        s.warnings
            .iter()
            .any(|w| w.starts_with(&format!("M104 (line {m104}, and 2 more): ignored"))),
        "{:#?}",
        s.warnings
    );
    let m862 = line_of(name, "M862.3");
    assert!(
        s.warnings
            .iter()
            .any(|w| w.starts_with(&format!("M862.3 (line {m862}): ignored")))
    );
    for w in &s.warnings {
        assert!(!w.starts_with("G"), "no G code is ignored here: {w}");
        assert!(!w.contains("feed rates"), "{w}");
    }
}

/// The smallest number of equal chords for an arc of `sweep` radians and radius `r` whose
/// sagitta r·(1 − cos(θ/2)) is within the tolerance.
fn chords_needed(r: f64, sweep: f64) -> usize {
    (1..)
        .find(|&n| r * (1.0 - (sweep / n as f64 / 2.0).cos()) <= CHORD_TOLERANCE)
        .unwrap()
}

/// Largest distance from the circle (centre `c`, radius `r`) to the chords of `pts`
/// (a chord's midpoint is its farthest point from the arc).
fn max_sagitta(pts: &[Point2<f64>], closed: bool, c: Point2<f64>, r: f64) -> f64 {
    let mut edges: Vec<(Point2<f64>, Point2<f64>)> = pts.windows(2).map(|w| (w[0], w[1])).collect();
    if closed {
        edges.push((pts[pts.len() - 1], pts[0]));
    }
    edges
        .iter()
        .map(|(a, b)| r - (Point2::from((a.coords + b.coords) / 2.0) - c).norm())
        .fold(0.0, f64::max)
}

#[test]
fn cura_arcs_full_circles_ij_and_r() {
    let name = "cura-arcs.gcode";
    let s = read(name);
    assert_eq!(s.layers.len(), 2);
    assert!(close_to(s.layers[0].z, 0.010));
    assert!(close_to(s.layers[1].z, 0.020));
    assert_eq!(s.layers[0].contours.len(), 2);
    assert_eq!(s.layers[1].contours.len(), 2);
    assert_eq!(
        s.layers[0].lines,
        vec![line_of(name, "<circle>"), line_of(name, "<rounded>")]
    );
    assert_eq!(
        s.layers[1].lines,
        vec![line_of(name, "<circle 2>"), line_of(name, "<rounded 2>")]
    );

    // Full circles about (200, 200) mm, r = 50 mm: G2 clockwise, then G3 counter-clockwise.
    let (c, r) = (p(200., 200.), 0.05);
    let n = chords_needed(r, 2.0 * PI);
    assert_eq!(n, 71, "cos(π/n) ≥ 0.999 first holds at n = 71");
    for (layer, ccw) in [(0, false), (1, true)] {
        let circle = &s.layers[layer].contours[0];
        assert!(circle.closed);
        assert_eq!(circle.is_ccw(), ccw);
        assert_eq!(circle.points.len(), n);
        assert!((circle.points[0] - p(250., 200.)).norm() < 1e-12);
        for q in &circle.points {
            assert!(((q - c).norm() - r).abs() < 1e-12);
        }
        let sag = max_sagitta(&circle.points, true, c, r);
        assert!(
            sag <= CHORD_TOLERANCE && sag > 0.9 * CHORD_TOLERANCE,
            "{sag}"
        );
    }

    // The rounded rectangle x 400..550, y 100..300 mm, corners at x = 550 rounded (r 50 mm)
    // by a G3 with I/J and a G3 with R: area 150·200 − 2·(50² − π·50²/4) mm², less the
    // chord segments, at most ⅔·sagitta·arc length.
    let rounded = &s.layers[0].contours[1];
    assert!(rounded.closed && rounded.is_ccw());
    let exact = (150. * 200. - 2. * (2500. - PI * 2500. / 4.)) * MM * MM;
    let deficit = exact - rounded.signed_area();
    assert!(
        (0.0..=2. / 3. * CHORD_TOLERANCE * PI * 0.05).contains(&deficit),
        "{deficit}"
    );
    let corner1 = p(500., 150.);
    let corner2 = p(500., 250.);
    for q in &rounded.points {
        let on_arc = ((q - corner1).norm() - 0.05).abs() < 1e-12 && q.x > 0.5 && q.y < 0.15;
        let on_arc2 = ((q - corner2).norm() - 0.05).abs() < 1e-12 && q.x > 0.5 && q.y > 0.25;
        let on_edge = [0.4, 0.55].iter().any(|x| (q.x - x).abs() < 1e-12)
            || [0.1, 0.3].iter().any(|y| (q.y - y).abs() < 1e-12);
        assert!(on_arc || on_arc2 || on_edge, "{q}");
    }

    // G2 R-50 from (500, 100) to (550, 50): the long way, 270° clockwise about (550, 100),
    // through (550, 150) and (600, 100).
    let long = &s.layers[1].contours[1];
    assert!(!long.closed);
    assert!((long.points[0] - p(400., 100.)).norm() < 1e-12);
    assert!((long.points[1] - p(500., 100.)).norm() < 1e-12);
    assert!((long.points.last().unwrap() - p(550., 50.)).norm() < 1e-12);
    assert_eq!(long.points.len(), 2 + chords_needed(0.05, 1.5 * PI));
    let max_x = long.points.iter().map(|q| q.x).fold(0.0, f64::max);
    let max_y = long.points.iter().map(|q| q.y).fold(0.0, f64::max);
    assert!((max_x - 0.6).abs() < CHORD_TOLERANCE && (max_y - 0.15).abs() < CHORD_TOLERANCE);
    assert!((long.length() - (0.1 + 1.5 * PI * 0.05)).abs() < 1e-4);

    // F3000 (0.05 m/s) everywhere but 100 mm at F1500 (0.025 m/s).
    assert_eq!(s.feed_rate, Some(0.05));
    let total: f64 = s
        .layers
        .iter()
        .flat_map(|l| &l.contours)
        .map(|c| c.length())
        .sum();
    let share = format!("{:.0}%", 100.0 * (total - 0.1) / total);
    assert!(
        s.warnings
            .iter()
            .any(|w| w.contains("from 0.0250 to 0.0500 m/s")
                && w.contains("taking 0.0500 m/s")
                && w.contains(&share)),
        "{share}: {:#?}",
        s.warnings
    );
    assert!(
        s.warnings
            .iter()
            .any(|w| w.starts_with("M140 (line 10, and 1 more)"))
    );
    assert!(s.warnings.iter().any(|w| w.starts_with("M84 (line ")));
}

#[test]
fn relative_moves_with_g91() {
    let s = read("relative-g91.gcode");
    assert_eq!(s.layers.len(), 2);
    assert!(close_to(s.layers[0].z, 0.010));
    assert!(close_to(s.layers[1].z, 0.020));
    for layer in &s.layers {
        assert_eq!(layer.contours.len(), 1);
        assert!(layer.contours[0].closed && layer.contours[0].is_ccw());
        assert_points(
            &layer.contours[0],
            &[p(0., 0.), p(100., 0.), p(100., 100.), p(0., 100.)],
        );
    }
    assert_eq!(
        s.layers[0].lines,
        vec![line_of("relative-g91.gcode", "<first>")]
    );
    assert_eq!(
        s.layers[1].lines,
        vec![line_of("relative-g91.gcode", "<second>")]
    );
    assert!(close_to(s.feed_rate.unwrap(), 0.02), "F1200 mm/min");
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
}

#[test]
fn inches_with_g20() {
    let s = read("inches.gcode");
    assert_eq!(s.layers.len(), 1);
    assert!(close_to(s.layers[0].z, 0.5 * 0.0254));
    let i = 0.254;
    assert_points(
        &s.layers[0].contours[0],
        &[
            Point2::new(0.0, 0.0),
            Point2::new(i, 0.0),
            Point2::new(i, i),
            Point2::new(0.0, i),
        ],
    );
    assert!(s.layers[0].contours[0].closed);
    // F600 in/min = 600 · 0.0254 / 60 m/s.
    assert!(close_to(s.feed_rate.unwrap(), 0.254));
}

#[test]
fn a_pump_switched_by_m3_and_m5_without_e() {
    let name = "pump-m3.gcode";
    let s = read(name);
    assert_eq!(s.layers.len(), 2);
    assert!(close_to(s.layers[0].z, 0.010));
    assert!(close_to(s.layers[1].z, 0.020));
    for layer in &s.layers {
        assert_eq!(layer.contours.len(), 1, "G0 travels do not extrude");
        assert!(layer.contours[0].closed);
        assert_points(
            &layer.contours[0],
            &[p(0., 0.), p(400., 0.), p(400., 400.), p(0., 400.)],
        );
    }
    assert_eq!(s.layers[1].lines, vec![line_of(name, "<second>")]);
    assert_eq!(s.feed_rate, Some(0.1));
    assert_eq!(s.warnings.len(), 1, "{:?}", s.warnings);
    assert!(s.warnings[0].starts_with(&format!("M30 (line {})", line_of(name, "M30"))));
}

#[test]
fn m101_and_m103_switch_the_extruder_and_g0_never_extrudes() {
    let s = ok("G0 X0 Y0 Z5\nM101\nG1 X10\nG0 X20\nG1 X30\nM103\nG1 X40\n");
    assert_eq!(s.layers.len(), 1);
    let c = &s.layers[0].contours;
    assert_eq!(c.len(), 2);
    assert_points(&c[0], &[p(0., 0.), p(10., 0.)]);
    assert_points(&c[1], &[p(20., 0.), p(30., 0.)]);
    assert_eq!(s.layers[0].lines, vec![3, 5]);
    assert_eq!(s.feed_rate, None, "no F at all");
}

#[test]
fn loops_are_closed_by_conditioning_within_the_close_gap() {
    let gap = tolerances().close_gap;
    assert_eq!(gap, 0.03, "one bead width");
    let square = |gap_mm: f64| {
        format!(
            "G90\nM83\nG0 X0 Y{gap_mm} Z10\nG1 X0 Y100 E1\nG1 X100 Y100 E1\nG1 X100 Y0 E1\nG1 X0 Y0 E1\n"
        )
    };
    // The reader closes nothing: a loop is a path that ends near its start.
    let read = ok(&square(4.5));
    assert!(!read.layers[0].contours[0].closed);
    assert_eq!(read.layers[0].contours[0].points.len(), 5);
    let (inside, summary) = conditioned(ok(&square(0.9 * gap / MM)));
    assert!(inside.layers[0].contours[0].closed);
    // The start (0, 27) is on the closing edge, but it is the seam: kept.
    assert_points(
        &inside.layers[0].contours[0],
        &[
            p(0., 27.),
            p(0., 100.),
            p(100., 100.),
            p(100., 0.),
            p(0., 0.),
        ],
    );
    assert_eq!(summary.closed.count, 1);
    assert!((summary.closed.largest_gap - 0.9 * gap).abs() < 1e-12);
    assert_eq!(summary.closed.at.unwrap().line, Some(4));
    let outside = printed(&square(1.1 * gap / MM));
    assert!(!outside.layers[0].contours[0].closed);
    // Exactly closed: the end point, which repeats the start, is dropped; clockwise here.
    let (exact, summary) = conditioned(ok(&square(0.0)));
    assert!(exact.layers[0].contours[0].closed && !exact.layers[0].contours[0].is_ccw());
    assert_eq!(exact.layers[0].contours[0].points.len(), 4);
    assert_eq!(summary.closed.count, 0, "no gap was bridged");
    // A line traced there and back ends at its start but encloses nothing: open.
    let back = printed("G0 X0 Y0 Z10\nG1 X100 E1\nG1 X0 E2\n");
    assert!(!back.layers[0].contours[0].closed);
}

#[test]
fn duplicate_points_are_merged_and_crumbs_dropped_by_conditioning() {
    let text = "G0 X0 Y0 Z10\nG1 X10 E1\nG1 X10.0000001 E2\nG1 X50 E3\nG0 X150\nG1 X155.5 E4\n";
    // The reader merges points within 1 µm and keeps the 5.5 mm crumb.
    let read = ok(text);
    assert_eq!(read.layers[0].contours.len(), 2);
    assert_points(
        &read.layers[0].contours[0],
        &[p(0., 0.), p(10., 0.), p(50., 0.)],
    );
    assert!(read.warnings.is_empty(), "{:?}", read.warnings);
    // Conditioning drops it (shorter than the 30 mm bead) and says so; (10, 0) is collinear.
    let (s, summary) = conditioned(read);
    assert_eq!(s.layers[0].contours.len(), 1);
    assert_points(&s.layers[0].contours[0], &[p(0., 0.), p(50., 0.)]);
    assert_eq!(s.layers[0].lines, vec![2]);
    let w = summary.warnings();
    assert_eq!(
        w,
        vec![
            "1 piece(s) shorter than 30 mm dropped (5.5 mm in all, the longest 5.5 mm): layer 0 line 6"
        ]
    );
    // A path without extent is no path: the reader leaves it out, and says so.
    let s = ok("G0 X0 Y0 Z10\nG1 X40 E1\nG0 X50\nG1 X50.0000001 E2\n");
    assert_eq!(s.layers[0].contours.len(), 1);
    assert!(
        s.warnings
            .iter()
            .any(|w| w.contains("1 extruded path(s) without extent (under 1 µm) left out (line 4)")),
        "{:?}",
        s.warnings
    );
}

#[test]
fn layers_by_extrusion_z_and_z_hops_make_none() {
    let s =
        ok("G0 X0 Y0 Z10\nG1 X100 E1\nG1 Z10.4\nG0 X0 Y50\nG1 Z10\nG1 X100 E2\nG0 Z30\nG1 X0 E3\n");
    assert_eq!(s.layers.len(), 2);
    assert_eq!(s.layers[0].contours.len(), 2);
    assert_eq!(s.layers[0].lines, vec![2, 6]);
    assert!(close_to(s.layers[1].z, 0.030));
    assert_eq!(s.layers[1].lines, vec![8]);
}

#[test]
fn retractions_and_unretracts_do_not_extrude_and_g92_resets_e() {
    // Absolute E: a retraction to 0.5, an unretract to 1, G92 E0, then E rises again.
    let s = ok("M82\nG0 X0 Y0 Z10\nG1 X10 E1\nG1 E0.5\nG1 E1\nG1 X20 E1\nG92 E0\nG1 X30 E0.5\n");
    let c = &s.layers[0].contours;
    assert_eq!(c.len(), 2, "{c:?}");
    assert_points(&c[0], &[p(0., 0.), p(10., 0.)]);
    // X20 with E unchanged is a travel; after G92 E0, E0.5 is an increase.
    assert_points(&c[1], &[p(20., 0.), p(30., 0.)]);
    assert_eq!(s.layers[0].lines, vec![3, 8]);
}

#[test]
fn g28_then_absolute_moves_is_fine() {
    let s = ok("G28\nG1 X0 Y0 Z10 F6000\nG1 X100 E1\n");
    assert_eq!(s.layers[0].contours.len(), 1);
    assert_eq!(s.feed_rate, Some(0.1));
}

#[test]
fn modal_coordinates_repeat_the_last_move() {
    let s = ok("G0 X0 Y0 Z10\nG1 X10 E1\nX20 E2\nY10 E3\n");
    assert_points(
        &s.layers[0].contours[0],
        &[p(0., 0.), p(10., 0.), p(20., 0.), p(20., 10.)],
    );
}

#[test]
fn feed_rate_by_extruded_length() {
    // 10 mm at F600 then 30 mm at F1200: 0.02 m/s covers 75 %.
    let s = ok("G0 X0 Y0 Z10 F9000\nG1 X10 E1 F600\nG1 X40 E2 F1200\n");
    assert!(close_to(s.feed_rate.unwrap(), 0.02));
    assert!(s.warnings.iter().any(
        |w| w.contains("2 extrusion feed rates from 0.0100 to 0.0200 m/s")
            && w.contains("covers 75%")
    ));
    // The travel's F9000 does not count.
    let s = ok("G0 X0 Y0 Z10 F9000\nG1 X10 E1\n");
    assert_eq!(s.feed_rate, Some(0.15));
    assert!(s.warnings.is_empty());
}

#[test]
fn ignored_commands_are_named_once_with_their_lines() {
    let s = ok(
        "M104 S200 T0\nT0\nG4 P100\nM9999\nSTART_PRINT BED=60\nM104 S210\nM104 S0\nG0 X0 Y0 Z10\nG1 X10 E1\n",
    );
    assert_eq!(s.warnings.len(), 5, "{:#?}", s.warnings);
    assert!(s.warnings[0].starts_with("M104 (line 1, and 2 more): ignored"));
    assert!(s.warnings[1].starts_with("T0 (line 2): ignored"));
    assert!(s.warnings[2].starts_with("G4 (line 3): ignored"));
    assert!(s.warnings[3].starts_with("M9999 (line 4): ignored: unknown M code"));
    assert!(s.warnings[4].starts_with("START_PRINT (line 5): ignored"));
}

/// A G0 that raises E is travel, as the reader documents, but Marlin prints it: a warning
/// names it, so a wall the file meant is not lost unnoticed.
#[test]
fn a_g0_that_extrudes_is_travel_with_a_warning() {
    let s = ok("G0 X0 Y0 Z10\nG1 X100 E1\nG0 X100 Y100 E2\nG1 X0 E3\nG0 X0 Y0 E4\n");
    assert_eq!(s.layers[0].contours.len(), 2);
    assert_eq!(s.warnings.len(), 1, "{:#?}", s.warnings);
    assert!(
        s.warnings[0].starts_with("G0 with E rising (line 3, and 1 more): ignored: G0 is travel"),
        "{}",
        s.warnings[0]
    );
    // A travel without E says nothing.
    assert!(
        ok("G0 X0 Y0 Z10\nG1 X100 E1\nG0 X100 Y100\n")
            .warnings
            .is_empty()
    );
}

/// `M2` and `M30` end the program: a machine prints nothing after them, so nothing after
/// them is read, and a warning says how much was left; at the end of a file, as slicers put
/// them, they say only that they are ignored.
#[test]
fn a_program_end_stops_the_reading() {
    let layers = "G0 X0 Y0 Z10\nG1 X100 E1\nG1 Y100 E2\nG0 Z20\nG1 X0 E3\nG1 Y0 E4\n";
    for end in ["M2", "M30"] {
        let s = ok(&format!(
            "{layers}{end}\nG0 Z30\nG1 X100 E5\n; comment\n\nG1 Y100 E6\n"
        ));
        assert_eq!(s.layers.len(), 2, "{end}");
        assert!((s.layers[1].z - 0.02).abs() < 1e-12);
        assert!(
            s.warnings.iter().any(|w| w
                == &format!(
                    "{end} (line 7) ends the program: the 3 command line(s) after it are not read"
                )),
            "{:#?}",
            s.warnings
        );
        let at_end = ok(&format!("{layers}{end}\n"));
        assert_eq!(at_end.layers.len(), 2);
        assert_eq!(at_end.warnings.len(), 1, "{:#?}", at_end.warnings);
        assert!(at_end.warnings[0].contains("ignored: program end"));
    }
}

/// A drawing under a G-code name says what it looks like.
#[test]
fn an_svg_named_as_gcode_says_it_looks_like_xml() {
    let svg = "<?xml version=\"1.0\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\"/>\n";
    let e = pwm_plan::io::specimen::read_gcode(svg, "drawing.gcode").unwrap_err();
    assert!(
        e.to_string().contains(
            "line 1: cannot read the G-code: unexpected character '<': the file looks like XML"
        ),
        "{e}"
    );
}

#[test]
fn syntax_errors_name_the_line() {
    let cases: &[(&str, &[&str])] = &[
        (
            "G0 X0\nG1 X1.2.3 E1\n",
            &["t.gcode: line 2:", "malformed number in X1.2.3"],
        ),
        (
            "G0 X0\n\nG1 X Y5 E1\n",
            &["t.gcode: line 3:", "the word X has no number"],
        ),
        ("G\n", &["t.gcode: line 1:", "the word G has no number"]),
        ("G1 X1 X2\n", &["line 1:", "the word X is given twice"]),
        ("G1 X1 (open\n", &["line 1:", "not closed"]),
        ("G1 X1 #3\n", &["line 1:", "unexpected character '#'"]),
        ("X10 Y10\n", &["line 1:", "coordinates without a command"]),
        ("G1 X1 *\n", &["line 1:", "checksum"]),
    ];
    for (text, needles) in cases {
        assert!(matches!(
            err(text, needles),
            SpecimenError::GcodeSyntax { .. }
        ));
    }
    let huge = format!("G0 X0\nG1 X1{}\n", "0".repeat(400));
    err(&huge, &["line 2:", "too large"]);
}

#[test]
fn coordinates_out_of_range() {
    err(
        "G0 X0 Y0 Z10\nG1 X20000000 E1\n",
        &["t.gcode: line 2: G1:", "X = 2e4 m", "beyond ±10000 m"],
    );
    err(
        "G0 X0 Y0 Z10\nG91\nG1 X9000000\nG1 X9000000\n",
        &["line 4: G1:", "X = 1.8e4 m"],
    );
    err(
        "G0 X0 Y0 Z10\nG2 X1 Y0 I-20000000 J0 E1\n",
        &["line 2: G2:", "I = "],
    );
    err(
        "G0 X0 Y0 Z10\nG1 X10 E1 F0\n",
        &["line 2: G1:", "F0 is not positive"],
    );
}

#[test]
fn arc_errors() {
    let start = "G0 X0 Y0 Z10\n";
    let cases: &[(&str, &[&str])] = &[
        (
            "G2 X10 Y0 Z11 I5 J0 E1\n",
            &["line 2: G2 is not supported:", "helical"],
        ),
        ("G3 X0 Y0 R5 E1\n", &["line 2: G3:", "ends where it starts"]),
        (
            "G2 X10 Y0 R4 E1\n",
            &["line 2: G2:", "R = 4 mm is less than half"],
        ),
        ("G2 X10 Y0 I4 J0 E1\n", &["line 2: G2:", "off the circle"]),
        ("G2 X10 Y0 I5 R5 E1\n", &["line 2: G2:", "not both"]),
        ("G2 X10 Y0 E1\n", &["line 2: G2:", "needs I/J or R"]),
        (
            "G2 X10 Y0 I5 P2 E1\n",
            &["line 2: G2 is not supported:", "P2"],
        ),
        (
            "G2 X10 Y0 I5 K1 E1\n",
            &["line 2: G2 is not supported:", "K"],
        ),
        ("G2 X0 Y0 I0 J0 E1\n", &["line 2: G2:", "radius is zero"]),
    ];
    for (arc, needles) in cases {
        err(&format!("{start}{arc}"), needles);
    }
}

#[test]
fn path_changing_commands_are_refused() {
    let cases: &[(&str, &str)] = &[
        ("G18", "plane"),
        ("G19", "plane"),
        ("G5 I1 J1 P1 Q1 X2 Y2", "splines"),
        ("G54", "work offsets"),
        ("G59.3", "work offsets"),
        ("G68 X0 Y0 R45", "rotation"),
        ("G41", "compensation"),
        ("G81 X1 Y1 Z-1 R1", "canned"),
        ("G123", "unknown G code"),
        ("G1.5 X1", "unknown G code"),
        ("M206 X10", "home offset"),
        ("G92 X0", "G92 X would shift the path"),
        ("G10 L2 P1 X0", "offsets"),
        ("G1 X1 A90", "axis A"),
    ];
    for (command, needle) in cases {
        let name = command.split(' ').next().unwrap();
        let e = err(
            &format!("G0 X0 Y0 Z10\nG1 X10 E1\n{command}\nG1 X20 E2\n"),
            &[
                &format!("t.gcode: line 3: {name} is not supported:"),
                needle,
            ],
        );
        assert!(matches!(e, SpecimenError::GcodeUnsupported { line: 3, .. }));
    }
    // G17 and G92 E are fine.
    ok("G17\nG92 E0\nG0 X0 Y0 Z10\nG1 X10 E1\n");
}

#[test]
fn homing_then_relative_moves_fails_at_the_extrusion() {
    err(
        "G0 X0 Y0 Z10\nG28\nG91\nG1 X10 Y10\nG1 X10 E1\n",
        &[
            "t.gcode: line 5: G1:",
            "X unknown",
            "homing or probing at line 2",
        ],
    );
    err(
        "G1 X10 Y10 E1\n",
        &["line 1: G1:", "X unknown", "since the start of the file"],
    );
    err("G0 X0 Y0\nG1 X10 E1\n", &["line 2: G1:", "Z unknown"]);
}

#[test]
fn layers_must_rise_and_z_must_not_change_while_extruding() {
    err(
        "G0 X0 Y0 Z10\nG1 X10 E1\nG0 Z20\nG1 X0 E2\nG0 Z15\nG1 X10 E3\n",
        &[
            "t.gcode: line 6: G1:",
            "Z = 15 mm",
            "previous layer's Z = 20 mm (line 4)",
        ],
    );
    err(
        "G0 X0 Y0 Z10\nG1 X10 Z10.2 E1\n",
        &[
            "t.gcode: line 2: G1 is not supported:",
            "spiral (vase) mode",
        ],
    );
    err(
        "G0 X0 Y0 Z0\nG1 X10 E1\n",
        &["line 2: G1:", "at or below the floor"],
    );
}

#[test]
fn files_without_extrusion() {
    for (text, needle) in [
        ("", "the file is empty"),
        ("\n  \n", "the file is empty"),
        ("; only\n(comments)\n", "only comments"),
        ("G0 X0 Y0 Z10\nG1 X10 E-1\nG1 E0\n", "E increases"),
        ("G0 X0 Y0 Z10\nG1 X10 F100\n", "pump is on"),
        (
            "G0 X0 Y0 Z10\nG1 X0.0005 E1\n",
            "all 1 extruded paths have no extent",
        ),
    ] {
        let e = err(text, &["t.gcode: no extruding moves:", needle]);
        assert!(matches!(e, SpecimenError::NoExtrusion { .. }));
    }
    let missing = read_gcode_file(&data("missing.gcode")).unwrap_err();
    assert!(matches!(missing, SpecimenError::Io { .. }));
    assert!(missing.to_string().contains("missing.gcode"));
}

#[test]
fn words_are_case_insensitive_with_line_numbers_and_checksums() {
    let a = ok("N1 g0 x0 y0 z10*33\nN2 g1 x10 e1 f600*90 ; comment\n");
    let b = ok("G0 X0 Y0 Z10\nG1 X10 E1 F600\n");
    assert_eq!(a, b);
    // CRLF line ends and bytes that are not UTF-8 inside a comment.
    let mut bytes = b"G0 X0 Y0 Z10\r\nG1 X10 E1 ; \xff\xfe\r\n".to_vec();
    bytes.extend_from_slice(b"\r\n");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("crlf.gcode");
    std::fs::write(&path, &bytes).unwrap();
    let c = read_gcode_file(&path).unwrap();
    assert_eq!(c.layers, b.layers);
}

#[test]
fn the_small_specimen_example() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/small-specimen.gcode");
    let (s, summary) = conditioned(read_gcode_file(&path).unwrap_or_else(|e| panic!("{e}")));
    // Every loop ends exactly at its start, and the arcs' chords are all needed.
    assert_eq!(summary.describe(), None);
    assert_eq!(s.layers.len(), 3);
    // Perimeter of a 1.2 × 0.4 m rectangle with 50 mm corner radii: 2·1.1 + 2·0.3 m of
    // straight wall and four quarter circles of n chords 2r·sin(θ/2) each.
    let n = chords_needed(0.05, PI / 2.0);
    let theta = PI / 2.0 / n as f64;
    let perimeter = 2.0 * 1.1 + 2.0 * 0.3 + 4.0 * n as f64 * 2.0 * 0.05 * (theta / 2.0).sin();
    for (k, layer) in s.layers.iter().enumerate() {
        assert!(close_to(layer.z, 0.010 * (k + 1) as f64));
        assert_eq!(layer.contours.len(), 1);
        let c = &layer.contours[0];
        assert!(c.closed && c.is_ccw());
        assert!(
            (c.length() - perimeter).abs() < 1e-9,
            "{} {perimeter}",
            c.length()
        );
        assert!(c.length() < 2.2 + 0.6 + 2.0 * PI * 0.05);
        let (xs, ys): (Vec<f64>, Vec<f64>) = c.points.iter().map(|q| (q.x, q.y)).unzip();
        let fold = |v: &[f64], f: fn(f64, f64) -> f64, s: f64| v.iter().copied().fold(s, f);
        assert!((fold(&xs, f64::min, 9.0) - 0.1).abs() < 1e-9);
        assert!((fold(&xs, f64::max, -9.0) - 1.3).abs() < 1e-9);
        assert!((fold(&ys, f64::min, 9.0) - 0.1).abs() < 1e-9);
        assert!((fold(&ys, f64::max, -9.0) - 0.5).abs() < 1e-9);
    }
    assert_eq!(s.feed_rate, Some(0.1));
}

#[test]
fn absolute_arc_centres_with_g90_1_and_commands_left_to_right() {
    // G90.1: I/J are the centre itself, here (200, 200) mm as in the Cura fixture's circle.
    let s = printed("G90.1\nG0 X250 Y200 Z10\nG2 X250 Y200 I200 J200 E1\n");
    let circle = &s.layers[0].contours[0];
    assert!(circle.closed && !circle.is_ccw());
    assert_eq!(circle.points.len(), chords_needed(0.05, 2.0 * PI));
    for q in &circle.points {
        assert!(((q - p(200., 200.)).norm() - 0.05).abs() < 1e-12);
    }
    // G91 then G1 on one line: the move is relative; G90 G0 then returns.
    let s = ok("G0 X10 Y10 Z10\nG91 G1 X10 E1\nG90 G0 X0 Y0\nG1 X0 Y20 E2\n");
    assert_points(&s.layers[0].contours[0], &[p(10., 10.), p(20., 10.)]);
    assert_points(&s.layers[0].contours[1], &[p(0., 0.), p(0., 20.)]);
    // An arc while travelling is checked but extrudes nothing.
    let s = ok("G0 X0 Y0 Z10\nG2 X10 Y0 I5 J0\nG1 X20 E1\n");
    assert_points(&s.layers[0].contours[0], &[p(10., 0.), p(20., 0.)]);
}
