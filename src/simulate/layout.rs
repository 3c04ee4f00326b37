//! Marker layout planning: the fewest markers on the floor such that at least `min_visible`
//! lie wholly in the camera's view at every instant of a plan, none on the print and none
//! where the base drives.
//!
//! A set multicover, solved greedily (the classic ln n approximation) on a grid of candidate
//! spots:
//!
//! 1. *Instants*: the plan's base poses, thinned to one per centimetre or ten milliradians of
//!    motion and with repeats (every layer drives the same ring) merged.
//! 2. *Candidates*: a 5 cm grid, two headings (0 and 45°), over every floor patch the camera
//!    sees, less a keep-out raster of the printed bead (widened by the clearance) and of the
//!    base footprint at every planned pose (widened likewise). The raster is conservative by
//!    a cell, and the keep-out is re-checked exactly on the result.
//! 3. *Cover*: each candidate's set of instants from which it is in view with
//!    `auto_marker_margin` to spare (the same robustness as the default placement). Greedy:
//!    take the candidate that serves the most instants still short of `min_visible` (ties:
//!    the longer-lived, then the first), mark the spots it overlaps as taken, repeat; then drop
//!    every marker the others make redundant.
//! 4. *Verify* at every sample of the plan, exactly (no margin): an instant left short is
//!    added to the cover and the greedy resumes.
//!
//! Deterministic: fixed grid and orders, no randomness, no hash maps.

use std::collections::BTreeMap;
use std::io::Write;

use nalgebra::Vector2;
use serde::Serialize;

use super::camera::Camera;
use super::markers::nominal_visibility;
use super::{Marker, PlannedSample, SimConfig};
use crate::kinematics::BasePose;
use crate::robot::KeepOut;

/// Candidate spacing (m).
const GRID: f64 = 0.05;
/// Keep-out raster cell (m).
const CELL: f64 = 0.02;
/// Instants closer than this in position (m) and heading (rad) are one.
const MERGE: (f64, f64) = (0.01, 0.01);
/// Verification rounds before giving up.
const ROUNDS: usize = 8;

/// What the planner must respect besides the camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LayoutSpec {
    /// Markers wholly in view at every instant.
    pub min_visible: u32,
    /// The base footprint (length along base x, width), centred on the base pose (m).
    pub footprint: [f64; 2],
    /// Width of the printed bead (m).
    pub bead_width: f64,
}

/// A planned layout and what it achieves.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LayoutReport {
    /// The markers, ids from 0.
    pub markers: Vec<Marker>,
    /// Markers required in view.
    pub min_visible: u32,
    /// Fewest markers in view at a planned pose (exact, no margin).
    pub fewest_visible: u32,
    /// Mean markers in view.
    pub mean_visible: f64,
    /// Candidate spots after the keep-out.
    pub candidates: usize,
    /// Distinct instants covered.
    pub instants: usize,
    /// No layout of the candidate spots has fewer markers than this (the linear relaxation of
    /// the cover; `None` if it could not be solved).
    pub lower_bound: Option<f64>,
    /// Smallest distance from a marker's square to the printed bead's edge (m).
    pub print_clearance: f64,
    /// Smallest distance from a marker's square to the base footprint along the plan (m).
    pub base_clearance: f64,
}

/// Why no layout could be planned.
#[derive(Debug, thiserror::Error)]
pub enum LayoutError {
    /// The plan has no sample.
    #[error("the plan is empty")]
    EmptyPlan,
    /// At some planned pose no layout of the allowed spots puts enough markers in view.
    #[error(
        "at t = {t:.2} s (base at x = {x:.3}, y = {y:.3} m) only {found} allowed marker spot(s) \
         can be in the camera's view, {needed} are required: the camera sees too little floor \
         away from the print and the base's path there"
    )]
    Uncoverable {
        /// Time of the pose.
        t: f64,
        /// Base position.
        x: f64,
        /// See `x`.
        y: f64,
        /// Markers the best layout puts in view there.
        found: u32,
        /// Markers required.
        needed: u32,
    },
}

/// Keep-out raster: cells whose centre is too close to the print or the base.
struct Raster {
    origin: Vector2<f64>,
    nx: usize,
    ny: usize,
    blocked: Vec<bool>,
}

impl Raster {
    fn new(lo: Vector2<f64>, hi: Vector2<f64>) -> Self {
        let nx = ((hi.x - lo.x) / CELL).ceil() as usize + 1;
        let ny = ((hi.y - lo.y) / CELL).ceil() as usize + 1;
        Self {
            origin: lo,
            nx,
            ny,
            blocked: vec![false; nx * ny],
        }
    }

    fn centre(&self, i: usize, j: usize) -> Vector2<f64> {
        self.origin + Vector2::new(i as f64 * CELL, j as f64 * CELL)
    }

    /// Blocks every cell whose centre `inside` accepts, within the box `lo..hi`.
    fn block(&mut self, lo: Vector2<f64>, hi: Vector2<f64>, inside: impl Fn(Vector2<f64>) -> bool) {
        let idx = |v: f64, o: f64, n: usize| (((v - o) / CELL).floor().max(0.0) as usize).min(n);
        let (i0, i1) = (
            idx(lo.x, self.origin.x, self.nx),
            idx(hi.x, self.origin.x, self.nx - 1) + 1,
        );
        let (j0, j1) = (
            idx(lo.y, self.origin.y, self.ny),
            idx(hi.y, self.origin.y, self.ny - 1) + 1,
        );
        for j in j0..j1.min(self.ny) {
            for i in i0..i1.min(self.nx) {
                if !self.blocked[j * self.nx + i] && inside(self.centre(i, j)) {
                    self.blocked[j * self.nx + i] = true;
                }
            }
        }
    }

    fn is_blocked(&self, p: &Vector2<f64>) -> bool {
        let i = ((p.x - self.origin.x) / CELL).round();
        let j = ((p.y - self.origin.y) / CELL).round();
        if i < 0.0 || j < 0.0 || i >= self.nx as f64 || j >= self.ny as f64 {
            return false;
        }
        self.blocked[j as usize * self.nx + i as usize]
    }
}

/// Distance from a point to a rectangle of half-sides `half` centred at `offset` in the frame
/// of `pose` (0 inside).
fn rect_distance(pose: &BasePose, offset: &Vector2<f64>, half: [f64; 2], p: &Vector2<f64>) -> f64 {
    let l = pose.inverse_transform_point(p) - offset;
    let dx = (l.x.abs() - half[0]).max(0.0);
    let dy = (l.y.abs() - half[1]).max(0.0);
    dx.hypot(dy)
}

/// The poses worth covering: thinned by motion, repeats merged. Each comes with the index of
/// the first sample it stands for.
fn instants(plan: &[PlannedSample]) -> Vec<(usize, BasePose)> {
    let mut seen = BTreeMap::new();
    let mut last: Option<BasePose> = None;
    let mut out = Vec::new();
    for (k, s) in plan.iter().enumerate() {
        let p = BasePose::from_array(s.base);
        if let Some(q) = last
            && q.distance_to(&p) < MERGE.0
            && (q.theta - p.theta).abs() < MERGE.1
        {
            continue;
        }
        last = Some(p);
        let th = crate::geometry::angle::wrap_angle(p.theta);
        let key = (
            (p.x / MERGE.0).round() as i64,
            (p.y / MERGE.0).round() as i64,
            (th / MERGE.1).round() as i64,
        );
        if seen.insert(key, k).is_none() {
            out.push((k, p));
        }
    }
    out
}

/// The planning problem: candidates and who sees what.
struct Cover {
    spots: Vec<Marker>,
    /// For each candidate, the instants it serves.
    serves: Vec<Vec<u32>>,
}

/// Planned base poses and the floor the camera sees from them.
struct Scene<'a> {
    plan: &'a [PlannedSample],
    cfg: &'a SimConfig,
    cam: Camera,
    /// The floor patch's corners in the base frame.
    patch: Vec<Vector2<f64>>,
}

impl<'a> Scene<'a> {
    fn new(plan: &'a [PlannedSample], cfg: &'a SimConfig) -> Self {
        let cam = Camera::new(cfg);
        // The image's edges, sampled, cast on the floor (rays above the horizon are cut at the
        // detection range).
        let mut patch = Vec::new();
        for k in 0..=8 {
            let f = -1.0 + 0.25 * k as f64;
            for (u, v) in [(f, -1.0), (f, 1.0), (-1.0, f), (1.0, f)] {
                if let Some(g) = cam.ground_point(u, v) {
                    let d = g - Vector2::new(cfg.camera_position[0], cfg.camera_position[1]);
                    let r = cfg.camera_range[1];
                    patch.push(
                        if d.norm() > r { d * (r / d.norm()) } else { d }
                            + Vector2::new(cfg.camera_position[0], cfg.camera_position[1]),
                    );
                }
            }
        }
        Self {
            plan,
            cfg,
            cam,
            patch,
        }
    }

    /// The world box of the floor seen from a pose, widened by `pad`.
    fn seen_box(&self, pose: &BasePose, pad: f64) -> (Vector2<f64>, Vector2<f64>) {
        let mut lo = Vector2::repeat(f64::INFINITY);
        let mut hi = Vector2::repeat(f64::NEG_INFINITY);
        for g in &self.patch {
            let w = pose.transform_point(g);
            lo = lo.inf(&w);
            hi = hi.sup(&w);
        }
        (lo.add_scalar(-pad), hi.add_scalar(pad))
    }
}

/// The boxes of the base a marker keeps clear of: centre in the base frame and half-sides.
fn base_boxes(cfg: &SimConfig, spec: &LayoutSpec) -> Vec<(Vector2<f64>, [f64; 2])> {
    match cfg.marker_keep_out {
        KeepOut::Footprint => vec![(
            Vector2::zeros(),
            [spec.footprint[0] / 2.0, spec.footprint[1] / 2.0],
        )],
        KeepOut::Wheels => cfg
            .wheel_centres
            .iter()
            .map(|c| {
                (
                    Vector2::new(c[0], c[1]),
                    [cfg.wheel_size[0] / 2.0, cfg.wheel_size[1] / 2.0],
                )
            })
            .collect(),
    }
}

/// The keep-out raster over `lo..hi` for the print and the base.
fn keep_out(scene: &Scene, spec: &LayoutSpec, lo: Vector2<f64>, hi: Vector2<f64>) -> Raster {
    let cfg = scene.cfg;
    let half_diag = cfg.marker_size * std::f64::consts::FRAC_1_SQRT_2;
    let slack = CELL * std::f64::consts::FRAC_1_SQRT_2;
    let mut ko = Raster::new(lo, hi);
    let r_print = spec.bead_width / 2.0 + cfg.marker_clearance + half_diag + slack;
    let r_base = cfg.marker_clearance + half_diag + slack;
    let boxes = base_boxes(cfg, spec);
    let reach = boxes
        .iter()
        .map(|(c, h)| c.norm() + h[0].hypot(h[1]))
        .fold(0.0, f64::max)
        + r_base;
    let mut last_n: Option<Vector2<f64>> = None;
    let mut last_b: Option<BasePose> = None;
    for s in scene.plan {
        let n = Vector2::new(s.nozzle[0], s.nozzle[1]);
        if s.extruding && last_n.is_none_or(|q| (q - n).norm() >= 0.5 * CELL) {
            last_n = Some(n);
            let r = Vector2::repeat(r_print);
            ko.block(n - r, n + r, |c| (c - n).norm() <= r_print);
        }
        let b = BasePose::from_array(s.base);
        if last_b
            .is_none_or(|q| q.distance_to(&b) >= 0.5 * CELL || (q.theta - b.theta).abs() >= 0.005)
        {
            last_b = Some(b);
            let r = Vector2::repeat(reach);
            let c = Vector2::new(b.x, b.y);
            ko.block(c - r, c + r, |p| {
                boxes
                    .iter()
                    .any(|(o, h)| rect_distance(&b, o, *h, &p) <= r_base)
            });
        }
    }
    ko
}

/// Candidates and their cover.
fn cover(scene: &Scene, spec: &LayoutSpec, poses: &[(usize, BasePose)]) -> Cover {
    let cfg = scene.cfg;
    let mut lo = Vector2::repeat(f64::INFINITY);
    let mut hi = Vector2::repeat(f64::NEG_INFINITY);
    for (_, p) in poses {
        let (a, b) = scene.seen_box(p, cfg.marker_size);
        lo = lo.inf(&a);
        hi = hi.sup(&b);
    }
    // Grid points on multiples of the spacing, so the written file holds them exactly.
    let lo = (lo / GRID).map(f64::floor) * GRID;
    let ko = keep_out(scene, spec, lo, hi);
    let nx = ((hi.x - lo.x) / GRID).floor() as usize + 1;
    let ny = ((hi.y - lo.y) / GRID).floor() as usize + 1;
    let headings = [0.0, std::f64::consts::FRAC_PI_4];
    // Candidate index per grid spot and heading, or none if kept out.
    let mut index = vec![u32::MAX; nx * ny * headings.len()];
    let mut spots = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            let p = lo + Vector2::new(i as f64 * GRID, j as f64 * GRID);
            if ko.is_blocked(&p) {
                continue;
            }
            for (h, th) in headings.iter().enumerate() {
                index[(j * nx + i) * headings.len() + h] = spots.len() as u32;
                spots.push(Marker {
                    id: 0,
                    x: p.x,
                    y: p.y,
                    theta: *th,
                });
            }
        }
    }
    let mut serves = vec![Vec::new(); spots.len()];
    let size = cfg.marker_size + 2.0 * cfg.auto_marker_margin;
    let zero = Vector2::zeros();
    for (n, (_, pose)) in poses.iter().enumerate() {
        let cam_xy = scene.cam.world_xy(pose, &zero);
        let (a, b) = scene.seen_box(pose, 0.0);
        let gi = |v: f64, o: f64, m: usize| (((v - o) / GRID).max(0.0) as usize).min(m - 1);
        for j in gi(a.y, lo.y, ny)..=gi(b.y, lo.y, ny) {
            for i in gi(a.x, lo.x, nx)..=gi(b.x, lo.x, nx) {
                for h in 0..headings.len() {
                    let c = index[(j * nx + i) * headings.len() + h];
                    if c != u32::MAX && scene.cam.sees(pose, &cam_xy, &spots[c as usize], size) {
                        serves[c as usize].push(n as u32);
                    }
                }
            }
        }
    }
    Cover { spots, serves }
}

/// Greedy multicover from the already `chosen` candidates; returns the instants that no
/// candidate can bring up to `need`, with how many they got.
fn greedy(
    cover: &Cover,
    need: &[u32],
    chosen: &mut Vec<usize>,
    min_gap: f64,
    rare_first: bool,
    prior: Option<&[f64]>,
) -> Vec<(usize, u32)> {
    // With `rare_first`, an instant few candidates serve weighs more: the greedy takes the
    // spots that only they can use before those that anyone could. With a `prior` (the linear
    // relaxation's fractions), a spot's gain is scaled by how much the relaxation uses it.
    let mut weight = vec![1.0f64; need.len()];
    if rare_first {
        let mut count = vec![0usize; need.len()];
        for serves in &cover.serves {
            for &i in serves {
                count[i as usize] += 1;
            }
        }
        for (w, c) in weight.iter_mut().zip(&count) {
            *w = 1.0 / (*c).max(1) as f64;
        }
    }
    let mut have = vec![0u32; need.len()];
    let mut taken = vec![false; cover.spots.len()];
    let take = |c: usize, have: &mut Vec<u32>, taken: &mut Vec<bool>| {
        for &i in &cover.serves[c] {
            have[i as usize] += 1;
        }
        let m = cover.spots[c];
        for (k, o) in cover.spots.iter().enumerate() {
            if (o.x - m.x).hypot(o.y - m.y) < min_gap {
                taken[k] = true;
            }
        }
    };
    for &c in chosen.iter() {
        take(c, &mut have, &mut taken);
    }
    loop {
        let mut best: Option<(f64, usize, usize)> = None;
        for (c, serves) in cover.serves.iter().enumerate() {
            if taken[c] || serves.is_empty() {
                continue;
            }
            let gain: f64 = serves
                .iter()
                .filter(|&&i| have[i as usize] < need[i as usize])
                .map(|&i| weight[i as usize])
                .sum::<f64>()
                * prior.map_or(1.0, |p| 0.05 + p[c]);
            let better =
                |b: &(f64, usize, usize)| gain > b.0 || (gain == b.0 && serves.len() > b.1);
            if gain > 0.0 && best.as_ref().is_none_or(better) {
                best = Some((gain, serves.len(), c));
            }
        }
        let Some((_, _, c)) = best else { break };
        chosen.push(c);
        take(c, &mut have, &mut taken);
    }
    // Drop the markers the others make redundant, the last chosen first.
    for k in (0..chosen.len()).rev() {
        let c = chosen[k];
        if cover.serves[c]
            .iter()
            .all(|&i| have[i as usize] > need[i as usize])
        {
            for &i in &cover.serves[c] {
                have[i as usize] -= 1;
            }
            chosen.remove(k);
        }
    }
    (0..need.len())
        .filter(|&i| have[i] < need[i])
        .map(|i| (i, have[i]))
        .collect()
}

/// A lower bound on the markers any layout of the candidate spots needs: the linear
/// relaxation of the multicover (each spot a fraction in [0, 1], every instant served at least
/// `need` times, overlaps allowed), solved by Clarabel. `None` if the solver fails.
fn lower_bound(cover: &Cover, need: u32) -> Option<(f64, Vec<f64>)> {
    use clarabel::algebra::CscMatrix;
    use clarabel::solver::{
        DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
    };
    let used: Vec<usize> = (0..cover.spots.len())
        .filter(|&c| !cover.serves[c].is_empty())
        .collect();
    let n = used.len();
    let m = cover
        .serves
        .iter()
        .flatten()
        .map(|&i| i as usize + 1)
        .max()?;
    // Rows: −(coverage) ≤ −need (m rows), x ≤ 1 (n rows), −x ≤ 0 (n rows).
    let (mut ri, mut ci, mut v) = (Vec::new(), Vec::new(), Vec::new());
    for (col, &c) in used.iter().enumerate() {
        for &i in &cover.serves[c] {
            ri.push(i as usize);
            ci.push(col);
            v.push(-1.0);
        }
        ri.push(m + col);
        ci.push(col);
        v.push(1.0);
        ri.push(m + n + col);
        ci.push(col);
        v.push(-1.0);
    }
    let a = CscMatrix::new_from_triplets(m + 2 * n, n, ri, ci, v);
    let p = CscMatrix::zeros((n, n));
    let q = vec![1.0; n];
    let mut b = vec![-(need as f64); m];
    b.extend(std::iter::repeat_n(1.0, n));
    b.extend(std::iter::repeat_n(0.0, n));
    let settings = DefaultSettings {
        verbose: false,
        ..DefaultSettings::default()
    };
    let cones = [NonnegativeConeT(m + 2 * n)];
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings).ok()?;
    solver.solve();
    if !matches!(
        solver.solution.status,
        SolverStatus::Solved | SolverStatus::AlmostSolved
    ) {
        return None;
    }
    let mut frac = vec![0.0; cover.spots.len()];
    for (col, &c) in used.iter().enumerate() {
        frac[c] = solver.solution.x[col].clamp(0.0, 1.0);
    }
    Some((solver.solution.obj_val, frac))
}

/// Plans the fewest markers that keep `spec.min_visible` in view at every planned pose.
pub fn plan_markers(
    plan: &[PlannedSample],
    cfg: &SimConfig,
    spec: &LayoutSpec,
) -> Result<LayoutReport, LayoutError> {
    if plan.is_empty() {
        return Err(LayoutError::EmptyPlan);
    }
    let scene = Scene::new(plan, cfg);
    let mut poses = instants(plan);
    let min_gap = cfg.marker_size * std::f64::consts::SQRT_2 + 0.01;
    let mut chosen = Vec::new();
    for _ in 0..ROUNDS {
        let cov = cover(&scene, spec, &poses);
        let need = vec![spec.min_visible; poses.len()];
        // Three weightings from the same start; the fewer markers win.
        let bound = lower_bound(&cov, spec.min_visible);
        let start = chosen.clone();
        let short = greedy(&cov, &need, &mut chosen, min_gap, false, None);
        let priors = [
            (true, None),
            (false, bound.as_ref().map(|b| b.1.as_slice())),
        ];
        for (rare_first, prior) in priors {
            let mut other = start.clone();
            if greedy(&cov, &need, &mut other, min_gap, rare_first, prior).is_empty()
                && other.len() < chosen.len()
            {
                chosen = other;
            }
        }
        if let Some(&(i, found)) = short.first() {
            let (k, p) = poses[i];
            return Err(LayoutError::Uncoverable {
                t: plan[k].t,
                x: p.x,
                y: p.y,
                found,
                needed: spec.min_visible,
            });
        }
        // As the file will hold them, so the check below is of what is written.
        let markers: Vec<Marker> = chosen
            .iter()
            .enumerate()
            .map(|(id, &c)| {
                let m = cov.spots[c];
                Marker {
                    id: id as u32,
                    x: (m.x * 1e4).round() / 1e4,
                    y: (m.y * 1e4).round() / 1e4,
                    theta: (m.theta * 1e6).round() / 1e6,
                }
            })
            .collect();
        let counts = nominal_visibility(plan, &markers, cfg, 0.0);
        let missed: Vec<usize> = (0..plan.len())
            .filter(|&k| counts[k] < spec.min_visible)
            .collect();
        if missed.is_empty() {
            let mut r = report(plan, cfg, spec, markers, &counts);
            r.candidates = cov.spots.len();
            r.instants = poses.len();
            r.lower_bound = bound.map(|b| b.0);
            return Ok(r);
        }
        // Cover the samples the thinning passed over too, and plan again from this layout.
        let spots: Vec<Marker> = chosen.iter().map(|&c| cov.spots[c]).collect();
        poses.extend(
            missed
                .iter()
                .map(|&k| (k, BasePose::from_array(plan[k].base))),
        );
        chosen = reindex(&spots, &cover(&scene, spec, &poses));
    }
    let counts = nominal_visibility(plan, &[], cfg, 0.0);
    let k = counts
        .iter()
        .position(|&c| c < spec.min_visible)
        .unwrap_or(0);
    Err(LayoutError::Uncoverable {
        t: plan[k].t,
        x: plan[k].base[0],
        y: plan[k].base[1],
        found: 0,
        needed: spec.min_visible,
    })
}

/// The candidate indices of `spots` in a rebuilt cover (same grid, so the same spots).
fn reindex(spots: &[Marker], cov: &Cover) -> Vec<usize> {
    spots
        .iter()
        .filter_map(|m| cov.spots.iter().position(|s| s == m))
        .collect()
}

fn report(
    plan: &[PlannedSample],
    cfg: &SimConfig,
    spec: &LayoutSpec,
    markers: Vec<Marker>,
    counts: &[u32],
) -> LayoutReport {
    let half_diag = cfg.marker_size * std::f64::consts::FRAC_1_SQRT_2;
    let boxes = base_boxes(cfg, spec);
    let (mut print, mut base) = (f64::INFINITY, f64::INFINITY);
    for s in plan {
        let b = BasePose::from_array(s.base);
        let n = Vector2::new(s.nozzle[0], s.nozzle[1]);
        for m in &markers {
            let c = Vector2::new(m.x, m.y);
            if s.extruding {
                print = print.min((c - n).norm() - spec.bead_width / 2.0 - half_diag);
            }
            for (o, h) in &boxes {
                base = base.min(rect_distance(&b, o, *h, &c) - half_diag);
            }
        }
    }
    LayoutReport {
        fewest_visible: counts.iter().copied().min().unwrap_or(0),
        mean_visible: counts.iter().map(|&c| c as f64).sum::<f64>() / counts.len().max(1) as f64,
        markers,
        min_visible: spec.min_visible,
        candidates: 0,
        instants: 0,
        lower_bound: None,
        print_clearance: print,
        base_clearance: base,
    }
}

/// Writes a marker file (`id,x,y,theta`, docs/simulator.md) with `comment` lines first.
pub fn write_markers(
    markers: &[Marker],
    comment: &[String],
    mut w: impl Write,
) -> std::io::Result<()> {
    for c in comment {
        writeln!(w, "# {c}")?;
    }
    writeln!(w, "id,x,y,theta")?;
    for m in markers {
        writeln!(w, "{},{:.4},{:.4},{:.6}", m.id, m.x, m.y, m.theta)?;
    }
    Ok(())
}
