//! Integration tests of `pwm_plan::io::specimen`: geometry is checked against the drawings by
//! independent arithmetic, and every error case by its variant and message.

use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use nalgebra::Point2;
use proptest::prelude::*;
use pwm_plan::io::specimen::{CHORD_TOLERANCE, SpecimenError, read_svg, read_svg_file};
use pwm_plan::types::{Contour, Drawing};

const MM: f64 = 1e-3;
const INCH: f64 = 0.0254;
const PX: f64 = INCH / 96.0;

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/svg")
        .join(name)
}

fn example(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("examples")
        .join(name)
}

fn read(name: &str) -> Drawing {
    read_svg_file(&data(name)).unwrap_or_else(|e| panic!("{e}"))
}

fn read_err(name: &str) -> SpecimenError {
    match read_svg_file(&data(name)) {
        Ok(d) => panic!("{name}: expected an error, got {d:?}"),
        Err(e) => e,
    }
}

fn single(d: &Drawing) -> &Contour {
    assert_eq!(d.contours.len(), 1, "{d:?}");
    &d.contours[0]
}

/// Asserts that `got` equals `want` up to a cyclic shift (closed contours may start anywhere).
fn assert_points(got: &[Point2<f64>], want: &[(f64, f64)], tol: f64) {
    assert_eq!(got.len(), want.len(), "{got:?}");
    for (g, w) in got.iter().zip(want) {
        assert!(
            (g.x - w.0).abs() <= tol && (g.y - w.1).abs() <= tol,
            "got {g:?}, want {w:?}; all: {got:?}"
        );
    }
}

// ---------------------------------------------------------------- geometry of the examples

#[test]
fn paper_specimen_is_a_210_by_45_cm_rectangle() {
    let d = read_svg_file(&example("paper-specimen.svg")).unwrap();
    let c = single(&d);
    assert!(c.closed);
    // <rect x=100 y=100 width=2100 height=450> in mm, Y flipped.
    assert_points(
        &c.points,
        &[(0.1, -0.1), (2.2, -0.1), (2.2, -0.55), (0.1, -0.55)],
        1e-6,
    );
    assert!((c.length() - 2.0 * (2.1 + 0.45)).abs() < 1e-6);
    // usvg draws a rect clockwise on screen (y down); the Y flip makes that clockwise seen
    // from above. Checked against the shoelace sum of the expected corners.
    let area = 0.5
        * [(0.1, -0.1), (2.2, -0.1), (2.2, -0.55), (0.1, -0.55)]
            .iter()
            .zip([(2.2, -0.1), (2.2, -0.55), (0.1, -0.55), (0.1, -0.1)])
            .map(|(a, b)| a.0 * b.1 - a.1 * b.0)
            .sum::<f64>();
    assert!((c.signed_area() - area).abs() < 1e-6);
    assert_eq!(c.is_ccw(), area > 0.0);
    assert!((c.signed_area().abs() - 2.1 * 0.45).abs() < 1e-6);
}

#[test]
fn circle_example_lies_on_its_true_radius() {
    let d = read_svg_file(&example("circle.svg")).unwrap();
    let c = single(&d);
    assert!(c.closed);
    let (centre, r) = (Point2::new(0.4, -0.4), 0.3);
    for p in &c.points {
        let e = ((p - centre).norm() - r).abs();
        assert!(e <= CHORD_TOLERANCE, "vertex {p:?} is {e} m off the radius");
    }
    // Chord midpoints sag inwards by at most the tolerance.
    let n = c.points.len();
    for i in 0..n {
        let m = Point2::from((c.points[i].coords + c.points[(i + 1) % n].coords) * 0.5);
        let e = ((m - centre).norm() - r).abs();
        assert!(
            e <= CHORD_TOLERANCE,
            "chord midpoint {m:?} is {e} m off the radius"
        );
    }
    // An inscribed polygon with sagitta s is shorter than the circle by about 2πs/3.
    let perimeter = 2.0 * PI * r;
    assert!(c.length() <= perimeter + 1e-6);
    assert!(perimeter - c.length() <= 2.0 * PI * CHORD_TOLERANCE);
    // Not absurdly many points: the sagitta formula gives n ≈ π / sqrt(2·tol / r).
    let needed = PI / (2.0 * CHORD_TOLERANCE / r).sqrt();
    assert!((n as f64) < 4.0 * needed, "{n} points");
}

#[test]
fn open_wall_example_is_an_open_l_of_1_5_m() {
    let d = read_svg_file(&example("open-wall.svg")).unwrap();
    let c = single(&d);
    assert!(!c.closed);
    assert!(!c.is_ccw());
    assert_points(&c.points, &[(0.1, -0.1), (1.1, -0.1), (1.1, -0.6)], 1e-6);
    assert!((c.length() - 1.5).abs() < 1e-6);
}

#[test]
fn concave_example_matches_its_hand_transformed_corners() {
    let d = read_svg_file(&example("concave.svg")).unwrap();
    let c = single(&d);
    assert!(c.closed);
    // Local (x, y) → rotate(-90) → (y, -x) → translate(300, 2300) → mm → world (x, -y).
    let local = [
        (0.0, 0.0),
        (400.0, 1000.0),
        (0.0, 2000.0),
        (1000.0, 2000.0),
        (1000.0, 0.0),
    ];
    let want: Vec<(f64, f64)> = local
        .iter()
        .map(|&(x, y)| ((y + 300.0) * MM, -(-x + 2300.0) * MM))
        .collect();
    assert_points(&c.points, &want, 1e-6);
    // A 1 m × 2 m rectangle less a triangular notch 2 m wide and 0.4 m deep.
    assert!((c.signed_area().abs() - (2.0 - 0.4)).abs() < 1e-6);
    let slant = (0.4f64 * 0.4 + 1.0).sqrt();
    assert!((c.length() - (2.0 * slant + 4.0)).abs() < 1e-6);
}

// ------------------------------------------------------------------------ units, viewBox

#[test]
fn inches_without_viewbox() {
    let c = read("units-in.svg").contours.remove(0);
    assert_points(
        &c.points,
        &[
            (1.0 * INCH, -0.5 * INCH),
            (3.0 * INCH, -0.5 * INCH),
            (3.0 * INCH, -1.5 * INCH),
            (1.0 * INCH, -1.5 * INCH),
        ],
        1e-7,
    );
}

#[test]
fn points_through_viewbox() {
    // 288 pt = 4 in over 288 user units: 1 unit = 1 pt = 1/72 in.
    let d = read("units-pt.svg");
    let c = single(&d);
    let pt = INCH / 72.0;
    assert_points(
        &c.points,
        &[(72.0 * pt, -72.0 * pt), (216.0 * pt, -72.0 * pt)],
        1e-7,
    );
    assert!(!c.closed);
}

#[test]
fn centimetres_with_a_finer_viewbox() {
    // 30 cm over 3000 units: 1 unit = 0.1 mm.
    let d = read("units-cm-viewbox.svg");
    let u = 0.1 * MM;
    assert_points(
        &single(&d).points,
        &[
            (1000.0 * u, 0.0),
            (2000.0 * u, 0.0),
            (2000.0 * u, -500.0 * u),
            (1000.0 * u, -500.0 * u),
        ],
        1e-7,
    );
}

#[test]
fn no_size_means_pixels_at_96_dpi() {
    let d = read("units-px-default.svg");
    assert_points(
        &single(&d).points,
        &[
            (96.0 * PX, 0.0),
            (192.0 * PX, 0.0),
            (192.0 * PX, -48.0 * PX),
            (96.0 * PX, -48.0 * PX),
        ],
        1e-7,
    );
    assert!((single(&d).points[1].x - 2.0 * INCH).abs() < 1e-7);
}

#[test]
fn viewbox_origin_is_the_world_origin() {
    // viewBox="-100 -100 200 200": user (0, 0) is 100 mm from the canvas corner.
    let d = read("viewbox-offset.svg");
    assert_points(
        &single(&d).points,
        &[(0.1, -0.1), (0.15, -0.1), (0.15, -0.05)],
        1e-6,
    );
}

#[test]
fn nested_translate_rotate_scale() {
    let d = read("nested-transform.svg");
    let (s, c) = (30f64.to_radians().sin(), 30f64.to_radians().cos());
    let map = |x: f64, y: f64| {
        let (x, y) = (2.0 * x, 0.5 * y); // scale(2 0.5)
        let (x, y) = (c * x - s * y, s * x + c * y); // rotate(30)
        let (x, y) = (x + 500.0, y + 300.0); // translate(500 300)
        (x * MM, -y * MM) // mm, Y flip
    };
    let want = [map(0.0, 0.0), map(100.0, 0.0), map(100.0, 100.0)];
    assert_points(&single(&d).points, &want, 1e-6);
    // Written out by hand: (500, 300), (673.205, 400), (648.205, 443.301) mm.
    assert_points(
        &single(&d).points,
        &[(0.5, -0.3), (0.673205, -0.4), (0.648205, -0.443301)],
        1e-6,
    );
}

// ------------------------------------------------------------------- contours and curves

#[test]
fn open_closed_and_subpaths() {
    let d = read("open-closed.svg");
    let kinds: Vec<(bool, usize)> = d
        .contours
        .iter()
        .map(|c| (c.closed, c.points.len()))
        .collect();
    // open; Z-closed; returns to its start (closed, end dropped); a path with two subpaths
    // (closed then open); consecutive duplicates dropped.
    assert_eq!(
        kinds,
        [
            (false, 3),
            (true, 3),
            (true, 3),
            (true, 3),
            (false, 3),
            (false, 3)
        ]
    );
    assert_points(
        &d.contours[2].points,
        &[(0.5, -0.1), (0.6, -0.1), (0.6, -0.2)],
        1e-6,
    );
    assert_points(
        &d.contours[5].points,
        &[(0.1, -0.8), (0.2, -0.8), (0.2, -0.9)],
        1e-6,
    );
    // Triangle (300,100) (400,100) (400,200) on screen: legs 0.1 m and hypotenuse.
    let want = 0.2 + 0.1 * 2f64.sqrt();
    assert!((d.contours[1].length() - want).abs() < 1e-6);
    assert!((d.contours[0].length() - 0.2).abs() < 1e-6);
    for c in &d.contours {
        for w in c.points.windows(2) {
            assert!((w[1] - w[0]).norm() > 1e-9);
        }
        if c.closed {
            assert!((c.points[0] - c.points[c.points.len() - 1]).norm() > 1e-9);
        }
    }
}

/// A viewBox the renderer cannot hold (it keeps it in single precision) would be dropped,
/// and the drawing read at another scale: it is refused, named.
#[test]
fn a_view_box_beyond_single_precision_is_refused() {
    for view_box in [
        "0 0 1e300 1e300",
        "0 0 1e39 1e39",
        "0 0 1e-46 1e-46",
        "1e39 0 1200 600",
    ] {
        let svg = format!(
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="1200mm" height="600mm" viewBox="{view_box}">
            <rect x="100" y="100" width="1000" height="400" stroke="black"/></svg>"#
        );
        let e = read_svg(svg.as_bytes(), "vb.svg").unwrap_err().to_string();
        assert!(
            e.contains("viewBox") && e.contains("single precision"),
            "{view_box}: {e}"
        );
    }
    let svg = br#"<svg xmlns="http://www.w3.org/2000/svg" width="1200mm" height="600mm" viewBox="0 0 1200 600">
        <rect x="100" y="100" width="1000" height="400" stroke="black"/></svg>"#;
    assert!(read_svg(svg, "vb.svg").is_ok());
}

#[test]
fn y_flip_reverses_the_turning_sense() {
    // A triangle counter-clockwise on screen (y down) is clockwise seen from above (y up).
    let svg = br#"<svg xmlns="http://www.w3.org/2000/svg" width="100mm" height="100mm" viewBox="0 0 100 100">
        <polygon points="10,10 10,60 60,60" stroke="black"/></svg>"#;
    // Screen: down, then right → counter-clockwise on screen (y down).
    let d = read_svg(svg, "flip.svg").unwrap();
    let c = single(&d);
    assert_points(
        &c.points,
        &[(0.01, -0.01), (0.01, -0.06), (0.06, -0.06)],
        1e-6,
    );
    // World: down then right, with y up, is counter-clockwise.
    assert!(c.is_ccw());
    assert!((c.signed_area() - 0.5 * 0.05 * 0.05).abs() < 1e-9);
}

fn bezier(ctrl: &[(f64, f64)], t: f64) -> (f64, f64) {
    // de Casteljau in f64, on the drawing's own numbers.
    let mut p: Vec<(f64, f64)> = ctrl.to_vec();
    while p.len() > 1 {
        p = p
            .windows(2)
            .map(|w| {
                (
                    w[0].0 + t * (w[1].0 - w[0].0),
                    w[0].1 + t * (w[1].1 - w[0].1),
                )
            })
            .collect();
    }
    p[0]
}

fn distance_to_polyline(q: Point2<f64>, pts: &[Point2<f64>]) -> f64 {
    pts.windows(2)
        .map(|w| {
            let d = w[1] - w[0];
            let t = ((q - w[0]).dot(&d) / d.norm_squared()).clamp(0.0, 1.0);
            (q - (w[0] + d * t)).norm()
        })
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn curves_are_flattened_within_the_tolerance() {
    let d = read("curves.svg");
    let curves: [&[(f64, f64)]; 2] = [
        &[(100.0, 500.0), (300.0, 100.0), (500.0, 500.0)],
        &[
            (100.0, 900.0),
            (200.0, 600.0),
            (400.0, 1000.0),
            (500.0, 700.0),
        ],
    ];
    assert_eq!(d.contours.len(), 2);
    for (c, ctrl) in d.contours.iter().zip(curves) {
        assert!(!c.closed);
        assert!(c.points.len() > 8, "{} points", c.points.len());
        let to_world = |(x, y): (f64, f64)| Point2::new(x * MM, -y * MM);
        // Every curve point is near the polyline, and every vertex is on the curve.
        for i in 0..=2000 {
            let q = to_world(bezier(ctrl, i as f64 / 2000.0));
            let e = distance_to_polyline(q, &c.points);
            assert!(
                e <= CHORD_TOLERANCE + 1e-7,
                "curve point {q:?} is {e} m away"
            );
        }
        let samples: Vec<Point2<f64>> = (0..=20000)
            .map(|i| to_world(bezier(ctrl, i as f64 / 20000.0)))
            .collect();
        for p in &c.points {
            assert!(
                distance_to_polyline(*p, &samples) < 1e-6,
                "vertex {p:?} off the curve"
            );
        }
        let (first, last) = (to_world(ctrl[0]), to_world(ctrl[ctrl.len() - 1]));
        assert!((c.points[0] - first).norm() < 1e-6);
        assert!((c.points[c.points.len() - 1] - last).norm() < 1e-6);
    }
}

#[test]
fn arcs_in_coarse_user_units_carry_usvg_s_own_error() {
    // usvg approximates arcs by cubics to 0.1 local user unit, here 1 mm, capped by its
    // four-cubics-per-circle minimum at 2.7e-4 × r. The module doc states this bound.
    let d = read("circle-cm-userunits.svg");
    let c = single(&d);
    let (centre, r) = (Point2::new(0.4, -0.4), 0.3);
    let bound = CHORD_TOLERANCE + 2.8e-4 * r;
    for p in &c.points {
        assert!(((p - centre).norm() - r).abs() <= bound);
    }
}

// ------------------------------------------------------------------------------ errors

fn message(e: &SpecimenError) -> String {
    e.to_string()
}

#[test]
fn empty_file_is_a_parse_error() {
    let e = read_err("empty.svg");
    assert!(matches!(e, SpecimenError::Parse { .. }), "{e:?}");
    assert!(message(&e).contains("empty.svg"), "{e}");
}

#[test]
fn non_xml_is_a_parse_error() {
    let e = read_err("not-xml.svg");
    assert!(matches!(e, SpecimenError::Parse { .. }), "{e:?}");
    assert!(message(&e).contains("not-xml.svg"), "{e}");
}

#[test]
fn binary_bytes_are_a_parse_error() {
    let bytes: Vec<u8> = (0..=255u8).rev().cycle().take(1000).collect();
    let e = read_svg(&bytes, "noise.bin").unwrap_err();
    assert!(matches!(e, SpecimenError::Parse { .. }), "{e:?}");
    assert!(message(&e).starts_with("noise.bin: "), "{e}");
    // A broken gzip header too.
    let e = read_svg(&[0x1f, 0x8b, 1, 2, 3], "broken.svgz").unwrap_err();
    assert!(matches!(e, SpecimenError::Parse { .. }), "{e:?}");
}

#[test]
fn truncated_xml_is_a_parse_error() {
    let e = read_err("truncated.svg");
    assert!(matches!(e, SpecimenError::Parse { .. }), "{e:?}");
    assert!(message(&e).contains("truncated.svg"), "{e}");
    // Cut inside its root element: where the file ends.
    let text = "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"10mm\" height=\"10mm\">\n\
                <circle cx=\"5\" cy=\"5\" r=\"3\"/>\n";
    let e = read_svg(text.as_bytes(), "cut.svg").unwrap_err();
    assert!(message(&e).ends_with("(the file ends at line 2)"), "{e}");
}

#[test]
fn a_byte_that_is_not_utf8_is_named_by_line_and_column() {
    let mut bytes = b"<svg xmlns=\"http://www.w3.org/2000/svg\">\n<title>ab".to_vec();
    bytes.extend([0xff, 0xfe]);
    bytes.extend(b"</title></svg>");
    let e = read_svg(&bytes, "latin.svg").unwrap_err();
    assert!(matches!(e, SpecimenError::Parse { .. }), "{e:?}");
    assert!(message(&e).ends_with("(byte 50, line 2, column 10)"), "{e}");
}

#[test]
fn missing_file_is_an_io_error() {
    let e = read_svg_file(&data("no-such-file.svg")).unwrap_err();
    assert!(matches!(e, SpecimenError::Io { .. }), "{e:?}");
    assert!(message(&e).contains("no-such-file.svg"), "{e}");
}

#[test]
fn text_only_has_no_contours_and_says_why() {
    let e = read_err("text-only.svg");
    assert!(matches!(e, SpecimenError::NoContours { .. }), "{e:?}");
    let m = message(&e);
    assert!(m.contains("text-only.svg") && m.contains("text"), "{m}");
}

#[test]
fn empty_svg_has_no_contours() {
    let e = read_err("empty-svg.svg");
    assert!(matches!(e, SpecimenError::NoContours { .. }), "{e:?}");
    assert!(message(&e).contains("no shape element"), "{e}");
}

#[test]
fn zero_size_shapes_are_named_not_silently_dropped() {
    let e = read_err("zero-rect.svg");
    assert!(matches!(e, SpecimenError::NoContours { .. }), "{e:?}");
    let m = message(&e);
    assert!(m.contains("zero-rect.svg"), "{m}");
    assert!(
        m.contains(r#"<rect id="flat">"#) && m.contains(r#"<circle id="dot">"#),
        "{m}"
    );
}

#[test]
fn zero_length_line_is_degenerate_with_index_and_id() {
    let e = read_err("zero-line.svg");
    match &e {
        SpecimenError::Degenerate { index, id, .. } => {
            assert_eq!(*index, 1);
            assert_eq!(id.as_deref(), Some("point"));
        }
        _ => panic!("{e:?}"),
    }
    let m = message(&e);
    assert!(
        m.contains("zero-line.svg") && m.contains("contour 1") && m.contains("\"point\""),
        "{m}"
    );
}

#[test]
fn flat_polygon_is_degenerate() {
    let e = read_err("flat-polygon.svg");
    assert!(
        matches!(&e, SpecimenError::Degenerate { index: 0, id: Some(id), .. } if id == "sliver"),
        "{e:?}"
    );
    assert!(message(&e).contains("area"), "{e}");
}

#[test]
fn a_figure_eight_is_refused_where_it_crosses_itself() {
    // Loops of equal area turning opposite ways, crossing at (5, 5) mm of the drawing: the
    // reader's y runs up, so that is (0.005, -0.005) m.
    let svg =
        br#"<svg xmlns="http://www.w3.org/2000/svg" width="10mm" height="10mm" viewBox="0 0 10 10">
        <path id="eight" d="M 1 1 L 9 9 L 9 1 L 1 9 Z" stroke="black"/></svg>"#;
    let e = read_svg(svg, "eight.svg").unwrap_err();
    assert!(
        matches!(&e, SpecimenError::Degenerate { index: 0, id: Some(id), .. } if id == "eight"),
        "{e:?}"
    );
    assert!(
        message(&e).contains("crosses itself at (0.005, -0.005) m"),
        "{e}"
    );
    // A thin sliver does not cross itself: its message is the area's alone.
    let e = read_err("flat-polygon.svg");
    assert!(!message(&e).contains("crosses"), "{e}");
}

#[test]
fn closed_with_two_points_is_degenerate() {
    let svg =
        br#"<svg xmlns="http://www.w3.org/2000/svg" width="10mm" height="10mm" viewBox="0 0 10 10">
        <path id="back-and-forth" d="M 1 1 L 9 1 Z" stroke="black"/></svg>"#;
    let e = read_svg(svg, "two.svg").unwrap_err();
    assert!(
        matches!(e, SpecimenError::Degenerate { index: 0, .. }),
        "{e:?}"
    );
    assert!(message(&e).contains("3"), "{e}");
}

#[test]
fn nan_coordinate_gives_an_error() {
    // usvg would read "NaN" as the default 0 and drop the rect: the strict check names it.
    let e = read_err("nan-coordinate.svg");
    assert!(
        matches!(&e, SpecimenError::Attribute(bad)
            if bad.element == "rect" && bad.id.as_deref() == Some("r") && bad.attribute == "x"),
        "{e:?}"
    );
    let m = message(&e);
    assert!(
        m.contains("nan-coordinate.svg") && m.contains(r#"x="NaN""#),
        "{m}"
    );
}

fn svg_with(body: &str) -> Vec<u8> {
    format!(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="100mm" height="100mm" viewBox="0 0 100 100">
        <rect id="ok" x="1" y="1" width="10" height="10"/>{body}</svg>"#
    )
    .into_bytes()
}

/// Invalid attributes that usvg would silently cut, zero or ignore while still drawing the
/// other (valid) rect: each must fail the read and name the element and attribute.
#[test]
fn invalid_geometry_is_not_silently_dropped() {
    let cases = [
        (r#"<path id="p" d="M 0 0 L 10 0 L NaN 5"/>"#, "p", "d"),
        (r#"<path id="p" d="M 0 0 L 1e400 0"/>"#, "p", "d"),
        (r#"<polyline id="q" points="0,0 10,0 10"/>"#, "q", "points"),
        (r#"<polygon id="q" points="0,0 10,0 x,3"/>"#, "q", "points"),
        (r#"<line id="l" x1="0" y1="0" x2="ten" y2="0"/>"#, "l", "x2"),
        (
            r#"<g id="g" transform="rotate(30"><rect width="5" height="5"/></g>"#,
            "g",
            "transform",
        ),
        (r#"<circle id="c" cx="5" cy="5" r="1e999"/>"#, "c", "r"),
    ];
    for (body, want_id, want_attribute) in cases {
        let e = read_svg(&svg_with(body), "bad.svg").unwrap_err();
        match &e {
            SpecimenError::Attribute(bad) => {
                assert_eq!(bad.id.as_deref(), Some(want_id), "{body}: {e}");
                assert_eq!(bad.attribute, want_attribute, "{body}: {e}");
                // The bad element is on the drawing's second line.
                assert_eq!(bad.line, 2, "{body}: {e}");
            }
            _ => panic!("{body}: {e:?}"),
        }
        assert!(message(&e).starts_with("bad.svg: "), "{e}");
        assert!(message(&e).ends_with(" (the element at line 2)"), "{e}");
    }
    // Foreign attributes and elements are not checked, and a missing xmlns is accepted.
    let foreign =
        br#"<svg xmlns="http://www.w3.org/2000/svg" xmlns:i="urn:x" width="10mm" height="10mm"
        viewBox="0 0 10 10"><rect i:x="bad" width="5" height="5"/><i:rect x="bad"/></svg>"#;
    assert_eq!(read_svg(foreign, "foreign.svg").unwrap().contours.len(), 1);
    let bare = br#"<svg width="10mm" height="10mm" viewBox="0 0 10 10"><rect width="5" height="5"/></svg>"#;
    assert_eq!(read_svg(bare, "bare.svg").unwrap().contours.len(), 1);
    // The valid drawing itself reads.
    assert_eq!(read_svg(&svg_with(""), "ok.svg").unwrap().contours.len(), 1);
}

#[test]
fn huge_coordinate_is_out_of_range() {
    let e = read_err("huge-coordinate.svg");
    assert!(
        matches!(&e, SpecimenError::NonFinite { index: 0, id: Some(id), .. } if id == "far"),
        "{e:?}"
    );
    assert!(message(&e).contains("huge-coordinate.svg"), "{e}");
}

// ------------------------------------------------------------------------ never panics

const BASE: &str = r#"<svg xmlns="http://www.w3.org/2000/svg" width="300mm" height="100mm" viewBox="0 0 300 100">
<g transform="translate(10 5) rotate(20)"><rect id="a" x="10" y="10" width="100" height="50" rx="5"/>
<circle cx="150" cy="50" r="30"/><path d="M 0 0 Q 10 20 30 0 C 40 -10 50 10 60 0 A 20 10 0 1 1 80 0 Z"/>
<polyline points="0,0 10,10 20,0"/><line x1="0" y1="0" x2="5" y2="5"/></g></svg>"#;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..512)) {
        let _ = read_svg(&bytes, "fuzz.svg");
    }

    #[test]
    fn mutated_svg_never_panics(
        edits in proptest::collection::vec(
            (any::<prop::sample::Index>(), 0..3u8, prop::sample::select(
                b"0123456789-+.eE ,<>/\"=NaInf%zZMLCQAmm".to_vec())),
            1..12)
    ) {
        let mut s = BASE.as_bytes().to_vec();
        for (at, kind, byte) in edits {
            let i = at.index(s.len() + 1);
            match kind {
                0 => s.insert(i, byte),
                1 if i < s.len() => { s.remove(i); }
                _ if i < s.len() => s[i] = byte,
                _ => {}
            }
        }
        let _ = read_svg(&s, "mutated.svg");
    }
}

#[test]
fn base_of_the_mutation_test_reads() {
    let d = read_svg(BASE.as_bytes(), "base.svg").unwrap();
    assert_eq!(d.contours.len(), 5);
}

#[test]
fn gzip_compressed_svg_reads() {
    let d = read("paper-specimen.svgz");
    assert!((single(&d).length() - 5.1).abs() < 1e-6);
}

#[test]
fn transparent_shapes_and_dangling_uses_are_named_not_printed() {
    let svg = r##"<svg xmlns="http://www.w3.org/2000/svg" xmlns:xlink="http://www.w3.org/1999/xlink"
        width="1000mm" height="1000mm" viewBox="0 0 1000 1000">
      <path id="kept" d="M 100 100 L 200 100" stroke="black" fill="none"/>
      <g opacity="0"><path id="ghost" d="M 100 300 L 200 300" stroke="black"/></g>
      <path id="clear" d="M 100 500 L 200 500" stroke="black" stroke-opacity="0" fill="none"/>
      <path id="faint" d="M 100 700 L 200 700" stroke="black" stroke-opacity="0.2" fill="none"/>
      <use xlink:href="#kept" y="50"/>
      <use xlink:href="#nothing" x="10"/>
      <use href="#neither"/>
    </svg>"##;
    let d = read_svg(svg.as_bytes(), "t.svg").unwrap();
    // Printed: the visible path, the faint one (drawn, if faintly) and the use of the first.
    let ys: Vec<f64> = d.contours.iter().map(|c| c.points[0].y).collect();
    assert_eq!(ys.len(), 3, "{ys:?}");
    for (y, want) in ys.iter().zip([0.1, 0.7, 0.15]) {
        assert!((y + want).abs() < 1e-6, "{ys:?}");
    }
    assert_eq!(d.warnings.len(), 2, "{:?}", d.warnings);
    for name in ["id \"ghost\" (opacity 0)", "id \"clear\" (opacity 0)"] {
        assert!(d.warnings[0].contains(name), "{name}: {}", d.warnings[0]);
    }
    assert!(
        d.warnings[1].contains("2 <use> element(s) refer to no element")
            && d.warnings[1].contains("the <use> at line 8 (#nothing)")
            && d.warnings[1].contains("the <use> at line 9 (#neither)"),
        "{}",
        d.warnings[1]
    );
}

#[test]
fn use_defs_visibility_and_display() {
    // defs and clipPath contents are not drawn; each use instantiates; visibility="hidden"
    // and display="none" are both skipped, each named in the warning.
    let d = read("defs-use.svg");
    assert_eq!(d.warnings.len(), 1, "{:?}", d.warnings);
    for name in [
        "2 invisible shape(s) not printed",
        "id \"hidden\" (visibility hidden)",
        "<line id=\"gone\"> (display none, 1 shape(s))",
    ] {
        assert!(d.warnings[0].contains(name), "{name}: {}", d.warnings[0]);
    }
    let starts: Vec<(f64, f64)> = d
        .contours
        .iter()
        .map(|c| (c.points[0].x, c.points[0].y))
        .collect();
    let want = [(0.1, -0.2), (0.3, -0.4), (0.5, -0.5)];
    assert_eq!(starts.len(), want.len(), "{starts:?}");
    for (g, w) in starts.iter().zip(want) {
        assert!(
            (g.0 - w.0).abs() < 1e-6 && (g.1 - w.1).abs() < 1e-6,
            "{starts:?}"
        );
    }
    for c in &d.contours {
        assert!((c.length() - 0.1).abs() < 1e-6);
    }
}
