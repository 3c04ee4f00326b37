//! Conditioning's rules, each on a hand-made case.

use super::*;

const PARAMS: ConditioningParams = ConditioningParams {
    close_gap: 0.03,
    join_gap: 0.03,
    min_length: 0.03,
    simplify_tolerance: 2e-5,
};

fn p(x: f64, y: f64) -> Point2<f64> {
    Point2::new(x, y)
}

fn open(points: &[(f64, f64)]) -> Contour {
    Contour {
        points: points.iter().map(|&(x, y)| p(x, y)).collect(),
        closed: false,
    }
}

fn drawing(contours: Vec<Contour>) -> Specimen {
    Specimen::Drawing(Drawing {
        contours,
        warnings: Vec::new(),
    })
}

fn contours(c: &Conditioned) -> &[Contour] {
    match &c.specimen {
        Specimen::Drawing(d) => &d.contours,
        Specimen::Sliced(s) => &s.layers[0].contours,
    }
}

#[test]
fn a_seam_gap_narrower_than_the_bead_is_closed_and_reported() {
    // A square that stops 4.5 mm short of its start, as PrusaSlicer writes it.
    let square = open(&[
        (0.0, 0.0),
        (1.0, 0.0),
        (1.0, 1.0),
        (0.0, 1.0),
        (0.0, 0.0045),
    ]);
    let c = condition(&drawing(vec![square.clone()]), &PARAMS).unwrap();
    let out = contours(&c);
    assert_eq!(out.len(), 1);
    assert!(out[0].closed);
    assert_eq!(out[0].points[0], p(0.0, 0.0));
    assert_eq!(c.summary.closed.count, 1);
    assert!((c.summary.closed.largest_gap - 0.0045).abs() < 1e-12);
    // 0.0045 is on the line from (0, 1) to (0, 0): collinear, simplified away.
    assert_eq!(out[0].points.len(), 4);
    // Wider than the gap: stays open.
    let wide = open(&[(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0), (0.0, 0.031)]);
    let c = condition(&drawing(vec![wide]), &PARAMS).unwrap();
    assert!(!contours(&c)[0].closed);
    assert_eq!(c.summary.closed.count, 0);
}

#[test]
fn a_line_traced_there_and_back_is_not_a_loop() {
    let back = open(&[(0.0, 0.0), (1.0, 0.0), (0.0, 1e-7)]);
    let c = condition(&drawing(vec![back]), &PARAMS).unwrap();
    assert!(!contours(&c)[0].closed);
}

#[test]
fn four_beads_of_a_rectangle_become_one_loop_whatever_their_order_and_direction() {
    let sides = [
        open(&[(0.0, 0.0), (2.0, 0.0)]),
        open(&[(2.0, 0.5), (2.0, 0.002)]),
        open(&[(0.0, 0.5), (1.99, 0.5)]),
        open(&[(0.0, 0.004), (0.0, 0.498)]),
    ];
    let c = condition(&drawing(sides.to_vec()), &PARAMS).unwrap();
    let out = contours(&c);
    assert_eq!(out.len(), 1, "{out:?}");
    assert!(out[0].closed);
    // Three joins and one closing, each bridging its gap; the first side keeps its way.
    assert_eq!((c.summary.joined.count, c.summary.closed.count), (3, 1));
    assert_eq!(out[0].points[0], p(0.0, 0.0));
    assert_eq!(out[0].points[1], p(2.0, 0.0));
    assert!((out[0].length() - 5.0).abs() < 0.03);
}

#[test]
fn crumbs_are_dropped_after_joining_and_counted() {
    let wall = open(&[(0.0, 0.0), (1.0, 0.0)]);
    // The wall's last 10 mm, written apart from it: joined, not dropped.
    let tail = open(&[(1.0001, 0.0), (1.01, 0.0)]);
    let crumbs = [
        open(&[(0.5, 0.5), (0.51, 0.5)]),
        open(&[(0.8, 0.5), (0.8, 0.52)]),
    ];
    let mut all = vec![wall, tail];
    all.extend(crumbs);
    let c = condition(&drawing(all), &PARAMS).unwrap();
    let out = contours(&c);
    assert_eq!(out.len(), 1);
    assert!((out[0].length() - 1.01).abs() < 1e-9);
    let d = &c.summary.dropped;
    assert_eq!(d.count, 2);
    assert!((d.total_length - 0.03).abs() < 1e-9);
    assert_eq!(d.first[0].contour, 2);
    let w = c.summary.warnings();
    assert!(
        w[0].starts_with("2 piece(s) shorter than 30 mm dropped (30 mm in all"),
        "{w:?}"
    );
}

#[test]
fn nothing_but_crumbs_is_an_error_and_an_empty_layer_is_removed() {
    let crumb = open(&[(0.0, 0.0), (0.01, 0.0)]);
    let Err(ConditionError::NothingLeft(e)) = condition(&drawing(vec![crumb.clone()]), &PARAMS)
    else {
        panic!("a crumb alone is nothing left");
    };
    assert_eq!(e.count, 1);
    assert!(e.to_string().contains("shorter than 30 mm"), "{e}");
    let wall = open(&[(0.0, 0.0), (1.0, 0.0)]);
    let sliced = Specimen::Sliced(Sliced {
        layers: vec![
            SlicedLayer {
                z: 0.01,
                contours: vec![crumb],
                lines: vec![12],
            },
            SlicedLayer {
                z: 0.02,
                contours: vec![wall],
                lines: vec![40],
            },
        ],
        feed_rate: None,
        feed_rate_line: None,
        warnings: Vec::new(),
    });
    let c = condition(&sliced, &PARAMS).unwrap();
    let Specimen::Sliced(s) = &c.specimen else {
        panic!("a sliced path stays sliced")
    };
    assert_eq!(s.layers.len(), 1);
    assert_eq!(s.layers[0].lines, vec![40]);
    assert_eq!(c.summary.dropped.empty_layers, vec![0]);
    assert_eq!(c.summary.dropped.first[0].to_string(), "layer 0 line 12");
}

#[test]
fn conditioning_twice_changes_nothing_more() {
    let n = 5000;
    let circle: Vec<(f64, f64)> = (0..n)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / n as f64;
            (0.3 * a.cos(), 0.3 * a.sin())
        })
        .collect();
    let mut c = open(&circle);
    c.points.push(p(0.3, 0.001));
    let once = condition(&drawing(vec![c]), &PARAMS).unwrap();
    let twice = condition(&once.specimen, &PARAMS).unwrap();
    assert_eq!(once.specimen, twice.specimen);
    assert_eq!(
        twice.summary.simplified.points_in,
        twice.summary.simplified.points_out
    );
}

#[test]
fn a_loop_repeated_with_another_seam_is_printed_as_the_first_layer_s() {
    let circle = |n: usize, phase: f64| -> Contour {
        let mut pts: Vec<(f64, f64)> = (0..n)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / n as f64 + phase;
                (0.3 * a.cos(), 0.3 * a.sin())
            })
            .collect();
        // A seam gap of 4.7 mm (5 steps of 0.94 mm), as PrusaSlicer leaves.
        pts.truncate(n - 5);
        open(&pts)
    };
    let layer = |c: Contour, z: f64| SlicedLayer {
        z,
        contours: vec![c],
        lines: vec![0],
    };
    let layers = vec![
        layer(circle(2000, 0.0), 0.01),
        layer(circle(2000, 1.0), 0.02),
        layer(circle(2000, 2.0), 0.03),
        // 1 mm larger: another wall.
        layer(
            Contour {
                points: circle(2000, 0.0)
                    .points
                    .iter()
                    .map(|p| p * (0.301 / 0.3))
                    .collect(),
                closed: false,
            },
            0.04,
        ),
    ];
    let sliced = Specimen::Sliced(Sliced {
        layers,
        feed_rate: None,
        feed_rate_line: None,
        warnings: Vec::new(),
    });
    let c = condition(&sliced, &PARAMS).unwrap();
    let Specimen::Sliced(s) = &c.specimen else {
        panic!("a sliced path stays sliced")
    };
    assert_eq!(c.summary.repeated, 2);
    assert_eq!(s.layers[1].contours[0], s.layers[0].contours[0]);
    assert_eq!(s.layers[2].contours[0], s.layers[0].contours[0]);
    assert_ne!(s.layers[3].contours[0], s.layers[0].contours[0]);
    assert_eq!(s.footprint().len(), 2);
}

#[test]
fn a_contour_without_points_is_no_panic_even_with_no_minimum_length() {
    // `min_length = 0` is a valid robot file; an empty open piece used to index its ends.
    let params = ConditioningParams {
        min_length: 0.0,
        ..PARAMS
    };
    let empty = |closed| Contour {
        points: Vec::new(),
        closed,
    };
    let wall = open(&[(0.0, 0.0), (1.0, 0.0)]);
    let c = condition(
        &drawing(vec![empty(false), wall.clone(), empty(true)]),
        &params,
    )
    .unwrap();
    assert_eq!(contours(&c), &[wall]);
    let e = condition(&drawing(vec![empty(false)]), &params).unwrap_err();
    assert!(matches!(e, ConditionError::NothingLeft(_)), "{e}");
}

#[test]
fn a_path_duplicated_in_its_layer_is_dropped_in_either_direction() {
    let square = |scale: f64| {
        let mut c = open(&[(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]);
        c.points.iter_mut().for_each(|q| *q *= scale);
        c.closed = true;
        c
    };
    let mut reversed = square(1.0);
    reversed.points.reverse();
    // Moved by a hundredth of a millimetre: the same path to the tolerance.
    let mut nudged = square(1.0);
    nudged.points.iter_mut().for_each(|q| q.x += 1e-5);
    // A centimetre larger: another wall, kept.
    let others = [square(1.0), reversed, nudged, square(1.01)];
    let c = condition(&drawing(others.to_vec()), &PARAMS).unwrap();
    assert_eq!(contours(&c).len(), 2);
    let d = &c.summary.duplicates;
    assert_eq!(d.count, 2);
    let at = |contour| Place {
        layer: None,
        contour,
        line: None,
    };
    assert_eq!(d.first, [(at(1), at(0)), (at(2), at(0))]);
    let warnings = c.summary.warnings();
    assert!(
        warnings
            .iter()
            .any(|w| w.contains("contour 1 (along contour 0)")),
        "{warnings:?}"
    );
    // On a sliced path the duplicate of a layer goes; the next layer's repeat is a repeat.
    let layer = |contours: Vec<Contour>, z: f64| SlicedLayer {
        z,
        lines: (1..=contours.len()).map(|k| 10 * k).collect(),
        contours,
    };
    let sliced = Specimen::Sliced(Sliced {
        layers: vec![
            layer(vec![square(1.0), square(1.0)], 0.01),
            layer(vec![square(1.0)], 0.02),
        ],
        feed_rate: None,
        feed_rate_line: None,
        warnings: Vec::new(),
    });
    let c = condition(&sliced, &PARAMS).unwrap();
    let Specimen::Sliced(s) = &c.specimen else {
        panic!("a sliced path stays sliced")
    };
    assert_eq!(s.layers[0].contours.len(), 1);
    assert_eq!(s.layers[1].contours.len(), 1);
    assert_eq!(c.summary.duplicates.count, 1);
    assert_eq!(
        c.summary.duplicates.first[0].0.to_string(),
        "layer 0 line 20"
    );
}

#[test]
fn a_part_of_a_wall_drawn_over_it_is_dropped_before_or_after_it() {
    let mut wall = open(&[(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]);
    wall.closed = true;
    // Along the bottom side, from 0.2 to 0.7 m, a hundredth of a millimetre off it.
    let part = open(&[(0.2, 1e-5), (0.7, 1e-5)]);
    // Along the side and a centimetre beyond the corner: not a part of the wall.
    let beyond = open(&[(0.5, 0.0), (1.01, 0.0)]);
    let at = |contour| Place {
        layer: None,
        contour,
        line: None,
    };
    for (pieces, dropped) in [
        (vec![wall.clone(), part.clone()], (at(1), at(0))),
        (vec![part.clone(), wall.clone()], (at(0), at(1))),
    ] {
        let c = condition(&drawing(pieces), &PARAMS).unwrap();
        assert_eq!(contours(&c).len(), 1);
        assert!(contours(&c)[0].closed, "the wall is kept");
        assert_eq!(c.summary.duplicates.first, [dropped]);
        let warnings = c.summary.warnings();
        assert!(
            warnings.iter().any(|w| w.contains("lying along another")),
            "{warnings:?}"
        );
    }
    // A crumb before them shifts nothing: the part is named along the wall, not the crumb.
    let crumb = open(&[(3.0, 3.0), (3.01, 3.0)]);
    let c = condition(&drawing(vec![crumb, wall.clone(), part]), &PARAMS).unwrap();
    assert_eq!(c.summary.duplicates.first, [(at(2), at(1))]);
    let c = condition(&drawing(vec![wall, beyond]), &PARAMS).unwrap();
    assert_eq!(contours(&c).len(), 2);
    assert_eq!(c.summary.duplicates.count, 0);
}
