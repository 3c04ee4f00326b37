//! [`CollisionChecker`]: every sample, every checked pair, and the motion between samples.
//!
//! Samples are measured at least [`CHECK_PERIOD`] apart; the samples between are corners of
//! the path the interval is certified along. Per measured sample, each query (a body pair, a
//! body and the floor, a body and the specimen) keeps a lower bound on its distance: the
//! previous one less the motion bound of the interval (temporal coherence), or the
//! bounding-sphere gap. An exact parry query runs only when that
//! bound is below the threshold plus the motion bound (the interval may not be certified) or
//! below the class minimum so far (the report must stay exact). The interval between two
//! measured samples is certified when `(d₀ + d₁ − M)/2 ≥ threshold`, `M` the sum of both
//! bodies' motion bounds along the path; otherwise it is split at its samples, then halved,
//! until it is, or a clearance below the threshold is found.
//! The argument is written out in `docs/collision.md`.

use std::sync::Arc;

use nalgebra::{Point3, Vector3};
use parry3d_f64::bounding_volume::Aabb;
use parry3d_f64::math::{Pose, Vector};

use super::near::Near;
use super::specimen::Specimen;
use crate::floor::{Floor, FloorError, Levelling};
use crate::geometry::convert::iso_to_pose;
use crate::kinematics::Arm;
use crate::robot::{ClearanceClass, CollisionModel, FRAMES, Side};
use crate::types::Sample;
use crate::types::{Breach, CollisionBreach, Location, Violation};
use crate::types::{ClearanceExtreme, Clearances};

/// Clearances are measured at samples at least this far apart in time, s (every sample up to
/// 100 Hz): at a higher rate the samples between are joined into one interval, certified along
/// the path through them. The motion bounds take each coordinate's total variation along that
/// path, so the certification holds as sample by sample; what is measured less often is the
/// exact clearance, which the report's minima are taken from.
pub const CHECK_PERIOD: f64 = 0.01;
/// Sample times are `index / rate`: a period of one sample at 100 Hz may round below 10 ms.
const PERIOD_ROUNDING: f64 = 1e-9;
/// Halving stops when the motion bound of a sub-interval is below this, m: the interval is then
/// reported as not certified (the clearance is within this of the threshold).
const MIN_MOTION: f64 = 1e-5;
/// How much further than the current cutoff an exact query looks, m: a distance learnt up to
/// this far stays a useful lower bound for many samples (it shrinks by the motion bound).
const SLACK: f64 = 0.05;
/// The same for specimen queries, smaller: the region searched grows with it.
const SPECIMEN_SLACK: f64 = 0.01;
/// Deepest halving of one interval.
const MAX_DEPTH: u32 = 40;
/// Most exact queries spent certifying one interval between samples. An interval whose
/// clearance stays within a hair of the threshold along a long motion needs about
/// motion / (clearance − threshold) of them; past this budget it is reported as not
/// certified, so such a stretch costs milliseconds and a failure rather than minutes.
const CERTIFY_BUDGET: u32 = 16_384;

mod bounds;
mod certify;
mod exact;
mod motion;
mod mount;

use bounds::{aabb_gap, obb_gap, world_aabb};
pub use motion::{Config, motion_bound};
use motion::{Steps, axis_distances, tight_motion};
use mount::Mount;

/// What one query measures.
#[derive(Clone, Copy, Debug)]
enum Query {
    Pair(usize),
    Floor(usize),
    Specimen(usize),
}

/// One measured clearance: value, world point and what the second body is.
#[derive(Clone, Copy, Debug)]
struct Hit {
    d: f64,
    point: [f64; 3],
    layers: Option<(u32, u32)>,
}

/// The smallest clearance of a class so far, kept without allocating.
#[derive(Clone, Copy, Debug)]
struct Best {
    q: Query,
    hit: Hit,
    t: f64,
    sample: usize,
    layer: u32,
}

/// The world poses, AABBs and sphere centres of every body at one configuration.
#[derive(Clone, Debug)]
struct Placed {
    /// Base yaw axis, then each arm joint's axis: a point on it and its unit direction.
    axes: [(Vector3<f64>, Vector3<f64>); 7],
    poses: Vec<Pose>,
    aabbs: Vec<Aabb>,
    centres: Vec<Vector3<f64>>,
    /// World ends of each body's bounding-capsule segment.
    cores: Vec<(Vector3<f64>, Vector3<f64>)>,
    /// The plane the base stands on, `z = p[0] + p[1]·x + p[2]·y` (see `Mount::base`).
    floor_plane: [f64; 3],
}

impl Placed {
    fn new(n: usize) -> Placed {
        Placed {
            axes: [(Vector3::zeros(), Vector3::z()); 7],
            poses: vec![Pose::IDENTITY; n],
            aabbs: vec![Aabb::new_invalid(); n],
            centres: vec![Vector3::zeros(); n],
            cores: vec![(Vector3::zeros(), Vector3::zeros()); n],
            floor_plane: [0.0; 3],
        }
    }
}

/// A sample taken: its configuration, where it is, and the layers the nozzle is held above.
#[derive(Clone, Copy, Debug)]
struct Knot {
    cfg: Config,
    here: Here,
    below: u32,
}

/// Where a sample is, for messages.
#[derive(Clone, Copy, Debug)]
struct Here {
    t: f64,
    index: usize,
    layer: u32,
    along: f64,
    x: f64,
    y: f64,
}

/// Checks samples in time order against every collision pair, the floor and the growing
/// specimen, and keeps the minimum clearance of each class.
#[derive(Clone)]
pub struct CollisionChecker<'a> {
    model: &'a CollisionModel,
    arm: &'a Arm,
    mount: Mount,
    specimen: Specimen,
    cur: Placed,
    prev: Placed,
    scratch: Placed,
    /// The last sample measured.
    last: Option<Knot>,
    /// The samples taken since, oldest first; the last is the next to be measured.
    pending: Vec<Knot>,
    /// The path of the interval being measured, from the last measured sample through the
    /// pending ones.
    whole: Steps,
    motion: Vec<f64>,
    /// Per body, the motion bound relative to each joint's parent frame (see `tight_motion`).
    pair_motion: Vec<[f64; 7]>,
    axis_dist: Vec<[f64; 7]>,
    /// Half extents of each body's local box (the shapes are centred on their pose).
    halves: Vec<Vector>,
    pair_lb: Vec<f64>,
    /// Per pair, the leaves nearest at its last exact query, measured first at the next
    /// (see `exact::parts_contact`).
    seeds: Vec<(u32, u32)>,
    /// The same per body for its specimen queries.
    spec_seeds: Vec<(u32, u32)>,
    spec_lb: Vec<f64>,
    /// Per body, the closed bead boxes near it (unused for the nozzle, whose view of the
    /// specimen changes with its layer).
    near: Vec<Near>,
    mins: [f64; 6],
    best: [Option<Best>; 6],
    /// Per class, the smallest clearance known at the last sample checked (see
    /// [`CollisionChecker::sample_clearances`]).
    sample_mins: [f64; 6],
    clearances: Clearances,
    /// The nozzle is held above beads of layers below this one.
    layer: u32,
    /// Whether the class minima must be exact (see [`CollisionChecker::violations_only`]).
    exact_minima: bool,
    layer_height: f64,
    /// Exact queries left for the interval being certified.
    budget: u32,
    /// How the layers follow an uneven floor; none: flat.
    levelling: Option<Ramp>,
    /// The first body found with its box off the floor's grid ([`Mount::off_grid`]): the
    /// corner off it, and which body when.
    off_floor: Option<(f64, f64, String)>,
}

/// On an uneven floor, how the checker tells that the nozzle is on the ramp out of the layer
/// below (and so does not see it).
#[derive(Clone, Debug)]
enum Ramp {
    /// From the plan's levelling: below the height it gives the layer there.
    Levelling(Levelling),
    /// Given, for each sample index (a file replayed, whose levelling is not known).
    Rows(Vec<bool>),
}

fn spec_class(side: Side) -> ClearanceClass {
    match side {
        Side::Base => ClearanceClass::BaseSpecimen,
        Side::Arm => ClearanceClass::ArmSpecimen,
        Side::Nozzle => ClearanceClass::NozzleLayer,
    }
}

impl<'a> CollisionChecker<'a> {
    /// A checker for `model` on `arm` (base_link `link_height` above the floor), for beads
    /// `bead_width` wide and `layer_height` tall.
    pub fn new(
        model: &'a CollisionModel,
        arm: &'a Arm,
        link_height: f64,
        bead_width: f64,
        layer_height: f64,
    ) -> CollisionChecker<'a> {
        let n = model.bodies.len();
        let placed = Placed::new(n);
        CollisionChecker {
            model,
            arm,
            mount: Mount::flat(link_height),
            specimen: Specimen::new(bead_width, layer_height, model.params.fresh_bead_length),
            cur: placed.clone(),
            prev: placed.clone(),
            scratch: placed,
            last: None,
            pending: Vec::new(),
            whole: Steps::default(),
            motion: vec![0.0; n],
            pair_motion: vec![[0.0; 7]; n],
            axis_dist: vec![[0.0; 7]; n],
            halves: model
                .bodies
                .iter()
                .map(|b| b.shape.compute_local_aabb().half_extents())
                .collect(),
            pair_lb: vec![f64::NEG_INFINITY; model.pairs.len()],
            seeds: vec![exact::NO_SEED; model.pairs.len()],
            spec_seeds: vec![exact::NO_SEED; model.bodies.len()],
            spec_lb: vec![f64::NEG_INFINITY; n],
            near: vec![Near::default(); n],
            mins: [f64::INFINITY; 6],
            best: [None; 6],
            sample_mins: [f64::INFINITY; 6],
            clearances: Clearances::default(),
            layer: 0,
            layer_height,
            budget: CERTIFY_BUDGET,
            levelling: None,
            off_floor: None,
            exact_minima: true,
        }
    }

    /// Makes the checker look for violations only, for a dry run that just asks whether a plan
    /// passes: an exact query then runs only where a clearance may be below its threshold, and
    /// not also wherever it may be below the smallest of its class so far. The violations found
    /// are the same (every sample whose clearance is within the threshold plus the motion bound
    /// is still measured exactly, and its interval certified the same way); the minima of
    /// [`CollisionChecker::clearances`] are then only upper bounds of the true ones.
    pub fn violations_only(mut self) -> Self {
        self.exact_minima = false;
        self
    }

    /// The base stands on the floor of `levelling` with a footprint `length` × `width` (m):
    /// its height and tilt are the floor's under it, the floor's height is what the bodies
    /// clear, the layers' heights are the levelling's, and the bead boxes are as tall as its
    /// thickest bead.
    pub fn on_floor(mut self, levelling: Levelling, length: f64, width: f64) -> Self {
        self.mount.on(levelling.floor().clone(), length, width);
        self.specimen.set_bead_height(levelling.max_bead_height());
        self.levelling = Some(Ramp::Levelling(levelling));
        self
    }

    /// [`CollisionChecker::on_floor`] for rows whose levelling is not known: `on_ramp[i]` says
    /// whether the nozzle at sample `i` climbs out of the layer below, and beads are up to
    /// `bead_height` tall.
    pub fn on_floor_rows(
        mut self,
        floor: Arc<Floor>,
        (length, width): (f64, f64),
        bead_height: f64,
        on_ramp: Vec<bool>,
    ) -> Self {
        self.mount.on(floor, length, width);
        self.specimen.set_bead_height(bead_height);
        self.levelling = Some(Ramp::Rows(on_ramp));
        self
    }

    /// The first body whose box was off the floor's grid at a sample checked: the check
    /// cannot say how far it is from the floor, and the plan must not pass.
    pub fn take_off_floor(&mut self) -> Option<FloorError> {
        let (x, y, what) = self.off_floor.take()?;
        self.mount.outside(x, y, what)
    }

    /// Below what a query must be measured so that the minimum of `class` stays exact.
    fn must_beat(&self, class: ClearanceClass) -> f64 {
        if self.exact_minima {
            self.mins[class.index()]
        } else {
            f64::NEG_INFINITY
        }
    }

    /// Adds beads printed before the trajectory starts (a specimen being continued, or a
    /// fixture): each `(nozzle tip, layer, flowing)` in order, a bead laid between two
    /// consecutive flowing points. They are obstacles at once, fresh-bead window or not.
    pub fn preload(&mut self, points: &[(Point3<f64>, u32, bool)]) {
        for (p, layer, flowing) in points {
            self.specimen.push(p, *flowing, *layer);
        }
        self.specimen.push_gap();
        self.specimen.flush();
        // Seen at once: every lower bound is dropped instead.
        self.specimen.take_changed();
        self.spec_lb.iter_mut().for_each(|l| *l = f64::NEG_INFINITY);
    }

    /// The motion bound of every body (in [`CollisionModel::bodies`] order) over the last
    /// interval checked, m: no point of the body moved further.
    pub fn last_motion(&self) -> &[f64] {
        &self.motion
    }

    /// The printed specimen so far.
    pub fn specimen(&self) -> &Specimen {
        &self.specimen
    }

    /// The minimum clearances so far.
    pub fn clearances(&self) -> Clearances {
        let mut out = self.clearances.clone();
        for class in ClearanceClass::ALL {
            if let Some(m) = &self.best[class.index()] {
                *out.get_mut(class) = Some(ClearanceExtreme {
                    value: m.hit.d,
                    threshold: self.model.params.threshold(class),
                    t: m.t,
                    sample: m.sample,
                    layer: m.layer,
                    bodies: self.names(m.q, &m.hit),
                    point: m.hit.point,
                });
            }
        }
        out
    }

    /// Per class (in [`ClearanceClass::ALL`] order), the smallest clearance known at the last
    /// sample checked and on the interval before it, m: for plots of the clearance over time.
    ///
    /// Where the checker ran an exact query it is the exact distance (a point found by halving
    /// the interval from the previous sample included). Where a motion bound proved a query far
    /// enough that the exact query was skipped, it is that lower bound instead: never more than
    /// the true clearance, so the value is conservative, but it may be well below it (a body
    /// half a metre away can show as a few centimetres past the threshold). The smallest value
    /// over the samples is the class minimum of [`CollisionChecker::clearances`], which is exact.
    ///
    /// `f64::INFINITY` for a class with no query (no pair of it is checked). After a sample
    /// that failed its check only the queries run before the failure are counted.
    pub fn sample_clearances(&self) -> [f64; 6] {
        self.sample_mins
    }

    /// Consumes the checker, returning the minimum clearances.
    pub fn into_clearances(self) -> Clearances {
        self.clearances()
    }

    /// Takes sample `s` (index `index`, `along` metres along the contour). Clearances are
    /// measured at samples at least `CHECK_PERIOD` apart, and at the first; the motion from
    /// the last measured sample is certified along the path through the samples in between.
    /// [`CollisionChecker::finish`] measures the last sample if it is still pending.
    pub fn check(&mut self, s: &Sample, index: usize, along: f64) -> Result<(), Box<Violation>> {
        self.sample_mins = [f64::INFINITY; 6];
        // The layers the nozzle is held above: those under its own, and on the ramp that
        // starts a layer also not the one it climbs out of (the ramp's bead is a wedge laid on
        // it, so the nozzle starts the ramp touching it: that layer is the bead being laid).
        let layer_z = (s.layer as f64 + 1.0) * self.layer_height;
        let on_ramp = match &self.levelling {
            None => s.nozzle.z < layer_z - 1e-7,
            // Where the levelling puts the layer's height here (it keeps heights in order); a
            // tenth of a millimetre off it, the nozzle is a layer clear of the one below.
            Some(Ramp::Levelling(l)) => s.nozzle.z < l.lift(s.nozzle.x, s.nozzle.y, layer_z) - 1e-4,
            Some(Ramp::Rows(r)) => r.get(index).copied().unwrap_or(false),
        };
        let below = if on_ramp {
            s.layer.saturating_sub(1)
        } else {
            s.layer
        };
        // An interval is measured with the nozzle's view of its last sample: where that view
        // changes, the interval ends at the sample before.
        if self.pending.last().is_some_and(|k| k.below != below) {
            self.measure()?;
        }
        self.specimen.push(&s.nozzle, s.extruding, s.layer);
        let cfg = Config {
            base: s.base,
            arm: s.arm,
        };
        let here = Here {
            t: s.t,
            index,
            layer: s.layer,
            along,
            x: s.nozzle.x,
            y: s.nozzle.y,
        };
        self.pending.push(Knot { cfg, here, below });
        match self.last {
            Some(k) if s.t - k.here.t < CHECK_PERIOD - PERIOD_ROUNDING => Ok(()),
            _ => self.measure(),
        }
    }

    /// Measures the last sample taken, if it is still pending (see
    /// [`CollisionChecker::check`]): call it after the last sample, before reading the
    /// clearances.
    pub fn finish(&mut self) -> Result<(), Box<Violation>> {
        if self.pending.is_empty() {
            Ok(())
        } else {
            self.measure()
        }
    }

    /// Measures the last pending sample and the path to it from the last one measured.
    fn measure(&mut self) -> Result<(), Box<Violation>> {
        let end = *self.pending.last().expect("a sample to measure");
        let result = self.measure_inner(&end);
        // The next interval starts here, whether or not this sample passed.
        self.last = Some(end);
        self.pending.clear();
        result
    }

    fn measure_inner(&mut self, end: &Knot) -> Result<(), Box<Violation>> {
        let (cfg, here, below) = (end.cfg, end.here, end.below);
        let changed = self.specimen.take_changed();
        if below != self.layer {
            // The set of beads the nozzle sees changed: its lower bound is stale.
            for (b, body) in self.model.bodies.iter().enumerate() {
                if body.side == Side::Nozzle {
                    self.spec_lb[b] = f64::NEG_INFINITY;
                }
            }
        }
        self.layer = below;
        std::mem::swap(&mut self.cur, &mut self.prev);
        place(self.model, self.arm, &self.mount, &cfg, &mut self.cur);
        let prev_cfg = self.last.map(|k| k.cfg);
        // The path from the last measured sample through the pending ones.
        let mut whole = Steps::default();
        if let Some(p) = prev_cfg {
            let mut from = p;
            for k in &self.pending {
                whole.add(&Steps::between(&from, &k.cfg));
                from = k.cfg;
            }
        }
        self.whole = whole;
        for (i, b) in self.model.bodies.iter().enumerate() {
            self.axis_dist[i] = axis_distances(b, &self.cur, i);
            let drift = self.mount.drift(b.reach[0], &whole);
            self.motion[i] = prev_cfg.map_or(0.0, |_| {
                let partial = Some(&mut self.pair_motion[i]);
                let yaw = self.mount.yaw_j1(self.model.yaw_j1);
                tight_motion(b, yaw, &self.axis_dist[i], &whole, &whole, None, partial) + drift
            });
            self.near[i].travel += self.motion[i];
        }
        for k in 0..self.model.pairs.len() {
            let p = self.model.pairs[k];
            let c = &self.cur;
            // `tight_motion(b, None, .., Some(p.joints))`, kept from the world bound of `b`.
            let m = prev_cfg.map_or(0.0, |_| self.pair_motion[p.b][p.joints.0]);
            let cutoff = (self.model.params.threshold(p.class) + m).max(self.must_beat(p.class));
            // The last bound less the motion; when it does not suffice, the spheres and the
            // AABBs, and then the oriented boxes, dearer.
            let mut lb = self.pair_lb[k] - m;
            if lb < cutoff {
                let (ra, rb) = (
                    self.model.bodies[p.a].sphere.1,
                    self.model.bodies[p.b].sphere.1,
                );
                let sphere = (c.centres[p.a] - c.centres[p.b]).norm() - ra - rb;
                lb = sphere.max(aabb_gap(&c.aabbs[p.a], &c.aabbs[p.b])).max(lb);
            }
            if lb < cutoff {
                lb = lb.max(obb_gap(
                    &c.poses[p.a],
                    self.halves[p.a],
                    &c.poses[p.b],
                    self.halves[p.b],
                ));
            }
            let d = self.settle(Query::Pair(k), p.class, lb, m, &here)?;
            self.pair_lb[k] = d;
            self.note(p.class, d);
        }
        for b in 0..self.model.bodies.len() {
            let m = self.motion[b] * self.mount.floor_factor();
            let c = &self.cur;
            if self.off_floor.is_none()
                && let Some((x, y)) = self.mount.off_grid(&c.aabbs[b])
            {
                let what = format!(
                    "the {}'s box at t = {:.3} s, layer {}",
                    self.model.bodies[b].name, here.t, here.layer
                );
                self.off_floor = Some((x, y, what));
            }
            let z = self
                .mount
                .floor_gap(&c.aabbs[b], &c.poses[b], self.halves[b], c.floor_plane);
            let d = self.settle(Query::Floor(b), ClearanceClass::Floor, z, m, &here)?;
            self.note(ClearanceClass::Floor, d);
        }
        for b in 0..self.model.bodies.len() {
            let m = self.motion[b];
            let mut lb = self.spec_lb[b] - m;
            if let Some(ch) = &changed {
                // The nozzle does not see boxes of its own layer and above (see `exact`).
                let seen =
                    self.model.bodies[b].side != Side::Nozzle || ch.lowest_layer < self.layer;
                if seen {
                    lb = lb.min(aabb_gap(&self.cur.aabbs[b], &ch.aabb));
                }
            }
            let class = spec_class(self.model.bodies[b].side);
            let d = self.settle(Query::Specimen(b), class, lb, m, &here)?;
            self.spec_lb[b] = d;
            self.note(class, d);
        }
        Ok(())
    }

    /// Counts `d`, a clearance of `class` at the current sample (exact or a lower bound), in
    /// [`CollisionChecker::sample_clearances`].
    #[inline]
    fn note(&mut self, class: ClearanceClass, d: f64) {
        let m = &mut self.sample_mins[class.index()];
        *m = m.min(d);
    }

    /// From a lower bound `lb` on the query at the current sample, runs the exact query where
    /// needed, keeps the class minimum, certifies the interval from the previous sample and
    /// returns the new lower bound.
    ///
    /// Inlined: most of the 44 queries of a sample stop at the bound.
    #[inline(always)]
    fn settle(
        &mut self,
        q: Query,
        class: ClearanceClass,
        lb: f64,
        m: f64,
        here: &Here,
    ) -> Result<f64, Box<Violation>> {
        let cutoff = (self.model.params.threshold(class) + m).max(self.must_beat(class));
        if lb >= cutoff {
            Ok(lb)
        } else {
            self.settle_exactly(q, class, m, cutoff, here)
        }
    }

    /// [`CollisionChecker::settle`] where the bound does not clear `cutoff`.
    #[inline(never)]
    fn settle_exactly(
        &mut self,
        q: Query,
        class: ClearanceClass,
        m: f64,
        cutoff: f64,
        here: &Here,
    ) -> Result<f64, Box<Violation>> {
        let thr = self.model.params.threshold(class);
        let need = thr + m;
        // Look further than needed, so the bound learnt lasts many samples.
        let reach = cutoff
            + match q {
                Query::Specimen(_) => SPECIMEN_SLACK,
                _ => SLACK,
            };
        let hit = match self.exact(q, Which::Cur, reach, cutoff) {
            Ok(h) => h,
            Err(lb) => return Ok(lb),
        };
        self.record(q, class, &hit, here.t, here);
        if hit.d < thr {
            return Err(self.violation(q, class, &hit, here, None));
        }
        if hit.d < need && self.last.is_some() {
            // The one-sided bound d₁ − M does not clear the threshold: use both ends, then halve.
            let d0 = match self.exact(q, Which::Prev, thr + m, thr + m) {
                Ok(h) => h.d,
                Err(lb) => lb,
            };
            self.clearances.subdivided_intervals += 1;
            self.budget = CERTIFY_BUDGET;
            self.certify_path(q, class, (0, d0), (self.pending.len(), hit.d), 0)?;
        }
        Ok(hit.d)
    }

    fn names(&self, q: Query, hit: &Hit) -> [String; 2] {
        let bodies = &self.model.bodies;
        match q {
            Query::Pair(k) => {
                let p = self.model.pairs[k];
                [bodies[p.a].name.clone(), bodies[p.b].name.clone()]
            }
            Query::Floor(b) => [bodies[b].name.clone(), "floor".into()],
            Query::Specimen(b) => [
                bodies[b].name.clone(),
                match hit.layers {
                    Some((l0, l1)) if l0 == l1 => format!("specimen layer {l0}"),
                    Some((l0, l1)) => format!("specimen layers {l0}–{l1}"),
                    None => "specimen".into(),
                },
            ],
        }
    }

    /// Keeps `hit` if it is the class's smallest so far (no allocation: names are made when
    /// the clearances are read).
    fn record(&mut self, q: Query, class: ClearanceClass, hit: &Hit, t: f64, here: &Here) {
        let i = class.index();
        self.sample_mins[i] = self.sample_mins[i].min(hit.d);
        if hit.d < self.mins[i] {
            self.mins[i] = hit.d;
            self.best[i] = Some(Best {
                q,
                hit: *hit,
                t,
                sample: here.index,
                layer: here.layer,
            });
        }
    }

    fn violation(
        &self,
        q: Query,
        class: ClearanceClass,
        hit: &Hit,
        here: &Here,
        between: Option<(f64, bool, usize)>,
    ) -> Box<Violation> {
        let breach = CollisionBreach {
            class,
            bodies: self.names(q, hit),
            distance: hit.d,
            minimum: self.model.params.threshold(class),
            point: hit.point,
            between: between.map(|(_, _, from)| (from, here.index)),
            uncertified: between.is_some_and(|(_, uncertified, _)| uncertified),
        };
        Box::new(Violation {
            breach: Breach::Collision(Box::new(breach)),
            at: Location {
                t: between.map_or(here.t, |(t, _, _)| t),
                sample: here.index,
                layer: here.layer,
                along: here.along,
                x: here.x,
                y: here.y,
                joint: None,
                during: None,
            },
        })
    }
}

/// The distance of every checked pair of `model` at `cfg` (negative: penetration depth;
/// infinite: farther than `cutoff`), in [`CollisionModel::pairs`] order, measured as the checker
/// measures them: for tests and tools that compare the collision shapes with other geometry.
pub fn pair_distances(
    model: &CollisionModel,
    arm: &Arm,
    link_height: f64,
    cfg: &Config,
    cutoff: f64,
) -> Vec<f64> {
    let n = model.bodies.len();
    let mut placed = Placed::new(n);
    place(model, arm, &Mount::flat(link_height), cfg, &mut placed);
    model
        .pairs
        .iter()
        .map(|p| {
            let (pa, pb) = (&placed.poses[p.a], &placed.poses[p.b]);
            let (ba, bb) = (&model.bodies[p.a], &model.bodies[p.b]);
            let other = exact::Other::Parts(&bb.parts, &bb.tree);
            exact::parts_contact(pa, (&ba.parts, &ba.tree), pb, other, cutoff, None)
                .map_or(f64::INFINITY, |h| h.d)
        })
        .collect()
}

/// Places every body of `model` at `cfg` into `out`.
fn place(model: &CollisionModel, arm: &Arm, mount: &Mount, cfg: &Config, out: &mut Placed) {
    let (base, plane) = mount.base(&cfg.base);
    out.floor_plane = plane;
    let lf = arm.link_frames(&cfg.arm);
    let mut frames = [base; FRAMES];
    for f in 1..FRAMES {
        frames[f] = base * lf[f - 1];
    }
    // Vertical, which `axis_distances` relies on, through the base centre (on a tilted
    // base, `base_link` stands off it by its height times the tilt's sine).
    let centre = Vector3::new(cfg.base.x, cfg.base.y, base.translation.vector.z);
    out.axes[0] = (centre, Vector3::z());
    for j in 0..6 {
        let f = &frames[j + 2];
        out.axes[1 + j] = (f.translation.vector, f.rotation * model.axes[j]);
    }
    let poses = frames.map(|f| iso_to_pose(&f));
    for (i, b) in model.bodies.iter().enumerate() {
        let p = poses[b.frame] * b.local;
        out.poses[i] = p;
        out.aabbs[i] = world_aabb(b, &p);
        out.centres[i] = (frames[b.frame] * Point3::from(b.sphere.0)).coords;
        out.cores[i] = (
            (frames[b.frame] * Point3::from(b.core.0)).coords,
            (frames[b.frame] * Point3::from(b.core.1)).coords,
        );
    }
}

#[derive(Clone, Copy, Debug)]
enum Which {
    Cur,
    Prev,
    Scratch,
}
