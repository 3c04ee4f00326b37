//! The paper's evaluation (§IV-A) plus the numbers a printer cares about.
//!
//! *Precision*: for each straight stretch of the planned base path, the true base positions of
//! every lap/layer are pooled and a line y = ax + b is fitted (x and y swapped for stretches
//! closer to the Y axis); e_max = max |y_i − (ax_i + b)|, e_rms = √(Σ(y_i − (ax_i + b))²/N).
//! *Accuracy*: the largest perpendicular distance from the planned points of a stretch to its
//! fitted line.

use serde::Serialize;

/// A least-squares line fit and its residuals.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LineFit {
    /// Slope a of `v = a·u + b`.
    pub a: f64,
    /// Intercept b.
    pub b: f64,
    /// `true` when u = y and v = x (a stretch closer to the Y axis).
    pub swapped: bool,
    /// Largest |v_i − (a u_i + b)|.
    pub e_max: f64,
    /// √(mean (v_i − (a u_i + b))²): the paper's "mean" error.
    pub e_rms: f64,
    /// Number of points fitted.
    pub n: usize,
}

impl LineFit {
    /// Perpendicular distance from a point (x, y) to the fitted line.
    pub fn distance(&self, p: [f64; 2]) -> f64 {
        let (u, v) = if self.swapped {
            (p[1], p[0])
        } else {
            (p[0], p[1])
        };
        (v - (self.a * u + self.b)).abs() / (1.0 + self.a * self.a).sqrt()
    }
}

/// Fits `y = a x + b` (or `x = a y + b` when `swap`) by least squares; `None` with fewer than
/// two distinct abscissae.
pub fn fit_line(points: &[[f64; 2]], swap: bool) -> Option<LineFit> {
    let n = points.len();
    if n < 2 {
        return None;
    }
    let uv = |p: &[f64; 2]| if swap { (p[1], p[0]) } else { (p[0], p[1]) };
    let nf = n as f64;
    let (mu, mv) = points.iter().fold((0.0, 0.0), |(a, b), p| {
        let (u, v) = uv(p);
        (a + u, b + v)
    });
    let (mu, mv) = (mu / nf, mv / nf);
    let (mut suu, mut suv) = (0.0, 0.0);
    for p in points {
        let (u, v) = uv(p);
        suu += (u - mu) * (u - mu);
        suv += (u - mu) * (v - mv);
    }
    if suu <= f64::EPSILON * nf * (1.0 + mu * mu) {
        return None;
    }
    let a = suv / suu;
    let b = mv - a * mu;
    let (mut e_max, mut ss) = (0.0f64, 0.0);
    for p in points {
        let (u, v) = uv(p);
        let r = v - (a * u + b);
        e_max = e_max.max(r.abs());
        ss += r * r;
    }
    Some(LineFit {
        a,
        b,
        swapped: swap,
        e_max,
        e_rms: (ss / nf).sqrt(),
        n,
    })
}

/// One straight stretch of the planned base path, pooled over every pass that drives it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SegmentMetrics {
    /// Planned start and end of the stretch's first occurrence (world xy, m).
    pub start: [f64; 2],
    /// See `start`.
    pub end: [f64; 2],
    /// How many times the stretch was driven.
    pub passes: usize,
    /// The fit through the true base positions (precision).
    pub fit: LineFit,
    /// Largest distance from the planned points to the fitted line (accuracy, m).
    pub accuracy: f64,
}

/// Precision and accuracy over all straight stretches; the figures are `None` (null in the
/// JSON) where the base path has no straight stretch to measure them on, not a zero error.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Precision {
    /// Per stretch, in order of first appearance.
    pub segments: Vec<SegmentMetrics>,
    /// Largest e_max over the stretches (m). Paper: 9.9 mm.
    pub e_max: Option<f64>,
    /// RMS residual pooled over every point of every stretch (m). Paper: 2.2 mm.
    pub e_rms: Option<f64>,
    /// Largest accuracy over the stretches (m). Paper: 9.8 mm.
    pub accuracy: Option<f64>,
}

/// Direction tolerance of a straight run (rad) and line tolerance for merging runs (m).
const ANGLE_TOL: f64 = 1e-3;
const LINE_TOL: f64 = 1e-3;
/// A straight run needs this many samples, so that a single long jump is not a stretch.
const MIN_RUN_SAMPLES: usize = 10;

/// Maximal runs `[start, end]` (inclusive indices) over which the planned path keeps one
/// direction (within 1 mrad), at least `min_len` long and 10 samples.
pub fn straight_runs(planned: &[[f64; 2]], min_len: f64) -> Vec<(usize, usize)> {
    let mut runs = Vec::new();
    let mut k = 0;
    while k + 1 < planned.len() {
        let d0 = [
            planned[k + 1][0] - planned[k][0],
            planned[k + 1][1] - planned[k][1],
        ];
        if d0[0].hypot(d0[1]) < 1e-9 {
            k += 1;
            continue;
        }
        let phi = d0[1].atan2(d0[0]);
        let mut e = k + 1;
        while e + 1 < planned.len() {
            let d = [
                planned[e + 1][0] - planned[e][0],
                planned[e + 1][1] - planned[e][1],
            ];
            if d[0].hypot(d[1]) < 1e-9
                || crate::geometry::angle::wrap_angle(d[1].atan2(d[0]) - phi).abs() > ANGLE_TOL
            {
                break;
            }
            e += 1;
        }
        let len = (planned[e][0] - planned[k][0]).hypot(planned[e][1] - planned[k][1]);
        if len >= min_len && e + 1 - k >= MIN_RUN_SAMPLES {
            runs.push((k, e));
        }
        k = e;
    }
    runs
}

/// Sample index ranges `(first, last)`, inclusive.
pub type Runs = Vec<(usize, usize)>;

/// The straight runs of `planned` grouped by line: runs on the same line (within 1 mm, same
/// axis) are one group, which is what "all the data points of this segment across the laps"
/// means. Each group is its unit direction (x ≥ 0) and its runs, in order of first appearance.
pub fn straight_groups(planned: &[[f64; 2]], min_len: f64) -> Vec<([f64; 2], Runs)> {
    let mut groups: Vec<([f64; 2], f64, Runs)> = Vec::new();
    for (s, e) in straight_runs(planned, min_len) {
        let (p, q) = (planned[s], planned[e]);
        let len = (q[0] - p[0]).hypot(q[1] - p[1]);
        let mut u = [(q[0] - p[0]) / len, (q[1] - p[1]) / len];
        if u[0] < 0.0 || (u[0] == 0.0 && u[1] < 0.0) {
            u = [-u[0], -u[1]];
        }
        let c = -u[1] * p[0] + u[0] * p[1];
        match groups.iter_mut().find(|g| {
            (g.0[0] * u[1] - g.0[1] * u[0]).abs() < ANGLE_TOL && (g.1 - c).abs() < LINE_TOL
        }) {
            Some(g) => g.2.push((s, e)),
            None => groups.push((u, c, vec![(s, e)])),
        }
    }
    groups.into_iter().map(|(u, _, runs)| (u, runs)).collect()
}

/// Precision and accuracy of `actual` against the straight stretches of `planned` (one point
/// per sample; a longer slice is cut to the shorter), pooled by [`straight_groups`].
pub fn precision(planned: &[[f64; 2]], actual: &[[f64; 2]], min_len: f64) -> Precision {
    let n = planned.len().min(actual.len());
    let (planned, actual) = (&planned[..n], &actual[..n]);
    let groups = straight_groups(planned, min_len);
    let mut segments = Vec::new();
    let (mut ss, mut n_all) = (0.0, 0usize);
    for (u, runs) in &groups {
        let swap = u[1].abs() > u[0].abs();
        let pts: Vec<[f64; 2]> = runs
            .iter()
            .flat_map(|&(s, e)| actual[s..=e].iter().copied())
            .collect();
        let Some(fit) = fit_line(&pts, swap) else {
            continue;
        };
        let accuracy = runs
            .iter()
            .flat_map(|&(s, e)| planned[s..=e].iter())
            .map(|p| fit.distance(*p))
            .fold(0.0, f64::max);
        ss += fit.e_rms * fit.e_rms * fit.n as f64;
        n_all += fit.n;
        let (s, e) = runs[0];
        segments.push(SegmentMetrics {
            start: planned[s],
            end: planned[e],
            passes: runs.len(),
            fit,
            accuracy,
        });
    }
    let measured = |x: f64| (n_all > 0).then_some(x);
    Precision {
        e_max: measured(segments.iter().map(|s| s.fit.e_max).fold(0.0, f64::max)),
        e_rms: measured((ss / n_all as f64).sqrt()),
        accuracy: measured(segments.iter().map(|s| s.accuracy).fold(0.0, f64::max)),
        segments,
    }
}

/// Maximum and RMS of a set of non-negative errors.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct ErrorStats {
    /// Largest error.
    pub max: f64,
    /// Root mean square error.
    pub rms: f64,
    /// How many errors were measured: with none, the zeros above measure nothing.
    pub samples: usize,
}

impl ErrorStats {
    /// Statistics of the given errors (zero when empty).
    pub fn of(errors: impl IntoIterator<Item = f64>) -> Self {
        let (mut max, mut ss, mut n) = (0.0f64, 0.0, 0usize);
        for e in errors {
            max = max.max(e.abs());
            ss += e * e;
            n += 1;
        }
        Self {
            max,
            rms: if n > 0 { (ss / n as f64).sqrt() } else { 0.0 },
            samples: n,
        }
    }
}

/// Deposition error of one pass (a layer, or a lap when laps > 1).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PassError {
    /// Layer number (or lap number when repeating layer 0).
    pub pass: u32,
    /// Horizontal distance between deposited and planned nozzle, extruding samples only (m).
    pub error: ErrorStats,
}

/// How well the nozzle put material where the plan said, for one arm policy.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NozzleMetrics {
    /// Every extruding sample (m).
    pub error: ErrorStats,
    /// Per pass, in order.
    pub per_pass: Vec<PassError>,
    /// Largest horizontal offset between a pass and the one below it at the same place (m):
    /// |e_{p+1}(s) − e_p(s')| with e = deposited − planned and s' the nearest planned point.
    pub layer_offset_max: f64,
    /// Time at which `layer_offset_max` occurs (s).
    pub layer_offset_at: f64,
    /// `layer_offset_max` exceeds the collapse threshold.
    pub collapse_risk: bool,
}

/// Search window (samples) for the corresponding point in the layer below.
const MATCH_WINDOW: usize = 200;
/// Planned points further apart than this are not the same place (m).
const MATCH_TOL: f64 = 0.02;

/// Nozzle metrics from per-sample pass index, planned and deposited xy, time, and extrusion
/// flag (one entry per sample; longer slices are cut to the shortest).
pub fn nozzle_metrics(
    pass: &[u32],
    t: &[f64],
    extruding: &[bool],
    planned: &[[f64; 2]],
    deposited: &[[f64; 2]],
    collapse_threshold: f64,
) -> NozzleMetrics {
    let err = |k: usize| {
        [
            deposited[k][0] - planned[k][0],
            deposited[k][1] - planned[k][1],
        ]
    };
    // Contiguous index ranges of each pass, extruding samples only.
    let mut passes: Vec<(u32, Vec<usize>)> = Vec::new();
    let n = pass
        .len()
        .min(t.len())
        .min(extruding.len())
        .min(planned.len())
        .min(deposited.len());
    for k in 0..n {
        if !extruding[k] {
            continue;
        }
        match passes.last_mut() {
            Some((p, v)) if *p == pass[k] => v.push(k),
            _ => passes.push((pass[k], vec![k])),
        }
    }
    let mag = |k: usize| {
        let e = err(k);
        e[0].hypot(e[1])
    };
    let per_pass: Vec<PassError> = passes
        .iter()
        .map(|(p, idx)| PassError {
            pass: *p,
            error: ErrorStats::of(idx.iter().map(|&k| mag(k))),
        })
        .collect();
    let error = ErrorStats::of(passes.iter().flat_map(|(_, v)| v.iter().map(|&k| mag(k))));
    let (mut off_max, mut off_t) = (0.0f64, 0.0);
    for w in passes.windows(2) {
        let (below, above) = (&w[0].1, &w[1].1);
        let d2 = |a: usize, b: usize| {
            (planned[a][0] - planned[b][0]).powi(2) + (planned[a][1] - planned[b][1]).powi(2)
        };
        let mut prev: Option<usize> = None;
        for &k in above {
            let range = match prev {
                Some(j) => j.saturating_sub(MATCH_WINDOW)..(j + MATCH_WINDOW + 1).min(below.len()),
                None => 0..below.len(),
            };
            let Some(j) = range.min_by(|&a, &b| d2(below[a], k).total_cmp(&d2(below[b], k))) else {
                continue;
            };
            if d2(below[j], k) > MATCH_TOL * MATCH_TOL {
                continue;
            }
            prev = Some(j);
            let (ea, eb) = (err(k), err(below[j]));
            let off = (ea[0] - eb[0]).hypot(ea[1] - eb[1]);
            if off > off_max {
                off_max = off;
                off_t = t[k];
            }
        }
    }
    NozzleMetrics {
        error,
        per_pass,
        layer_offset_max: off_max,
        layer_offset_at: off_t,
        collapse_risk: off_max > collapse_threshold,
    }
}
