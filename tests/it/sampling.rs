//! Issue 19, part 1: the plan does not depend on how densely the drawing is sampled. One
//! shape, a 100-gon inscribed in an ellipse, is written with 100, 1,000, 10,000 and 100,000
//! points (the extra points on its edges, every coordinate rounded to 1 µm as a file
//! would); the nozzle paths of the four plans agree within 0.1 mm. At 100 Hz the samples are
//! 1 mm apart, so the polyline through them cuts the 100-gon's 3.6° corners by at most
//! 0.02 mm (at 10 Hz it would be 0.16 mm, more than what is tested).

use crate::common::{Scratch, dist_to_polyline, plan_ok};

/// The 100-gon's vertices, mm (SVG user units): semi-axes 1000 × 500 about (1100, 600).
fn vertex(k: usize) -> [f64; 2] {
    let t = std::f64::consts::TAU * k as f64 / 100.0;
    [1100.0 + 1000.0 * t.cos(), 600.0 + 500.0 * t.sin()]
}

/// The 100-gon as an SVG path of `n` points (`n` a multiple of 100), each edge cut evenly.
fn svg(n: usize) -> String {
    let per_edge = n / 100;
    let mut d = String::with_capacity(n * 24);
    for k in 0..100 {
        let (a, b) = (vertex(k), vertex(k + 1));
        for j in 0..per_edge {
            let f = j as f64 / per_edge as f64;
            let x = a[0] + (b[0] - a[0]) * f;
            let y = a[1] + (b[1] - a[1]) * f;
            let cmd = if d.is_empty() { "M" } else { "L" };
            d.push_str(&format!("{cmd} {x:.3},{y:.3} "));
        }
    }
    d.push('Z');
    format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"2200mm\" height=\"1200mm\" \
         viewBox=\"0 0 2200 1200\"><path d=\"{d}\" fill=\"none\" stroke=\"black\"/></svg>"
    )
}

/// The extruding nozzle positions of a plan, x/y, m.
fn nozzle_path(s: &Scratch, n: usize) -> Vec<[f64; 2]> {
    let path = s.write(&format!("polygon-{n}.svg"), &svg(n));
    let (csv, report) = plan_ok(s, &path, &["--layers", "1", "--rate", "100"]);
    let points = report["plan"]["conditioning"]["simplified"]["points_in"].as_u64();
    assert!(points.is_some_and(|p| p as usize >= n), "{n}: {points:?}");
    let (x, y, on) = (
        csv.col("nozzle_x"),
        csv.col("nozzle_y"),
        csv.col("extruding"),
    );
    (0..csv.len())
        .filter(|&i| on[i] == 1.0)
        .map(|i| [x[i], y[i]])
        .collect()
}

#[test]
fn the_same_shape_at_any_sampling_gives_the_same_nozzle_path() {
    let s = Scratch::new();
    let reference = nozzle_path(&s, 100);
    assert!(
        reference.len() > 100,
        "{} extruding samples",
        reference.len()
    );
    for n in [1_000, 10_000, 100_000] {
        let other = nozzle_path(&s, n);
        // Both ways: every sample of each is within 0.1 mm of the other's path, a loop (the
        // last sample before the seam joins the first).
        let worst = |a: &[[f64; 2]], b: &[[f64; 2]]| {
            a.iter()
                .map(|p| dist_to_polyline(*p, b, true))
                .fold(0.0, f64::max)
        };
        let d = worst(&other, &reference).max(worst(&reference, &other));
        assert!(
            d <= 1e-4,
            "{n} points: nozzle paths {:.4} mm apart",
            d * 1e3
        );
        assert!(
            other.len().abs_diff(reference.len()) <= 1,
            "{n} points: {} extruding samples, {} at 100",
            other.len(),
            reference.len()
        );
    }
}
