//! The printed specimen as it grows: beads become boxes in a BVH, sample by sample.
//!
//! Each bead segment (the nozzle's path between two extruding samples) is laid with the tip
//! on top of it: the bead fills the bead width across the path and one layer height below
//! the tip. Consecutive segments on one straight line whose tip heights stay within
//! [`RISE_TOLERANCE`] join into one *run*, bounded by one box: the run's length plus half a
//! bead width at each end (so the boxes of two runs meeting at a corner cover the corner),
//! one bead width across, and from the lowest tip height less a layer height to the highest
//! tip height. A box therefore contains the bead it stands for; it is larger only by the
//! square end caps and by at most the rise tolerance on top of a sloped run.
//!
//! A closed run that lies on the same line as an earlier box, with ends within
//! [`MERGE_TOLERANCE`] of its ends and touching it from above, grows that box instead of adding
//! one: a wall of straight edges then stays a few boxes however many layers it has, so the
//! queries do not slow down as the print grows.
//!
//! Only beads older than the fresh-bead window (nozzle travel behind the tip) are obstacles:
//! the nozzle touches the bead it is laying by design.

use std::collections::VecDeque;

use nalgebra::Point3;
use parry3d_f64::bounding_volume::{Aabb, BoundingVolume};
use parry3d_f64::math::{Pose, Rotation, Vector};
use parry3d_f64::partitioning::Bvh;
use parry3d_f64::shape::Cuboid;

/// Largest spread of tip heights inside one box, m: the over-estimate of a sloped bead's top.
pub const RISE_TOLERANCE: f64 = 5e-4;
/// Largest difference between the ends of two stacked runs merged into one box, m.
pub const MERGE_TOLERANCE: f64 = 2e-3;
/// Largest sideways offset of a point still on a run's line, m (rounding, not geometry).
const LINE_TOLERANCE: f64 = 1e-6;

/// One obstacle box: a run of bead, or several stacked runs merged.
#[derive(Clone, Debug)]
pub struct BeadBox {
    /// World pose of the box centre (yaw only).
    pub pose: Pose,
    /// The box.
    pub shape: Cuboid,
    /// World AABB.
    pub aabb: Aabb,
    /// Lowest and highest layer it holds.
    pub layers: (u32, u32),
    /// For a box grown by stacking: the lowest layer of the top run and the box's top below
    /// that run, so the nozzle can be measured against the layers under its own.
    pub split: Option<(u32, f64)>,
    origin: [f64; 2],
    dir: [f64; 2],
    along: (f64, f64),
    z: (f64, f64),
}

#[derive(Clone, Copy, Debug)]
struct Deposit {
    p: Point3<f64>,
    travel: f64,
    /// The segment from the previous deposit to this one carries bead.
    bead: bool,
    /// Material flows at this sample.
    flowing: bool,
    layer: u32,
}

#[derive(Clone, Copy, Debug)]
struct Run {
    origin: [f64; 2],
    dir: Option<[f64; 2]>,
    hi: f64,
    top: (f64, f64),
    layers: (u32, u32),
}

/// What became an obstacle at one push: the AABB of every box that was added or grew, and
/// the lowest layer any of them holds (the nozzle only sees layers below its own, so a change
/// confined to its layer and above does not concern it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Change {
    /// AABB of the boxes that changed.
    pub aabb: Aabb,
    /// Lowest layer held by any of them.
    pub lowest_layer: u32,
}

impl Change {
    /// Both changes as one.
    pub fn merge(&self, other: &Change) -> Change {
        Change {
            aabb: self.aabb.merged(&other.aabb),
            lowest_layer: self.lowest_layer.min(other.lowest_layer),
        }
    }
}

/// The growing set of printed beads.
#[derive(Clone, Debug)]
pub struct Specimen {
    half_width: f64,
    layer_height: f64,
    fresh: f64,
    boxes: Vec<BeadBox>,
    bvh: Bvh,
    pending: VecDeque<Deposit>,
    last: Option<Deposit>,
    last_fed: Option<Deposit>,
    travel: f64,
    run: Option<Run>,
    open: Option<BeadBox>,
    changed: Option<Change>,
    /// The index of every closed box as it is added or grows, in order: a reader that has
    /// seen the first `n` entries learns from the rest which boxes changed since.
    log: Vec<u32>,
}

fn box_from(
    origin: [f64; 2],
    dir: [f64; 2],
    along: (f64, f64),
    z: (f64, f64),
    half_width: f64,
    layers: (u32, u32),
) -> BeadBox {
    let (lo, hi) = (along.0 - half_width, along.1 + half_width);
    let mid = 0.5 * (lo + hi);
    let centre = Vector::new(
        origin[0] + dir[0] * mid,
        origin[1] + dir[1] * mid,
        0.5 * (z.0 + z.1),
    );
    let half = Vector::new(0.5 * (hi - lo), half_width, 0.5 * (z.1 - z.0));
    let yaw = dir[1].atan2(dir[0]);
    let pose = Pose::from_parts(centre, Rotation::from_rotation_z(yaw));
    let aabb = slab_aabb(origin, dir, (lo, hi), z, half_width);
    BeadBox {
        pose,
        shape: Cuboid::new(half),
        aabb,
        layers,
        split: None,
        origin,
        dir,
        along,
        z,
    }
}

/// AABB of the box `along.0 ≤ u ≤ along.1`, `|v| ≤ half_width`, `z.0 ≤ z ≤ z.1` of a run frame.
fn slab_aabb(
    origin: [f64; 2],
    dir: [f64; 2],
    along: (f64, f64),
    z: (f64, f64),
    half_width: f64,
) -> Aabb {
    let n = [-dir[1], dir[0]];
    let mut mins = [f64::INFINITY; 2];
    let mut maxs = [f64::NEG_INFINITY; 2];
    for u in [along.0, along.1] {
        for v in [-half_width, half_width] {
            for k in 0..2 {
                let c = origin[k] + dir[k] * u + n[k] * v;
                mins[k] = mins[k].min(c);
                maxs[k] = maxs[k].max(c);
            }
        }
    }
    Aabb::new(
        Vector::new(mins[0], mins[1], z.0),
        Vector::new(maxs[0], maxs[1], z.1),
    )
}

fn merge_change(a: Option<Change>, aabb: Aabb, layers: (u32, u32)) -> Option<Change> {
    Some(match a {
        Some(a) => Change {
            aabb: Aabb::new(a.aabb.mins.min(aabb.mins), a.aabb.maxs.max(aabb.maxs)),
            lowest_layer: a.lowest_layer.min(layers.0),
        },
        None => Change {
            aabb,
            lowest_layer: layers.0,
        },
    })
}

impl Specimen {
    /// An empty specimen for beads `bead_width` wide and `layer_height` tall, whose last
    /// `fresh_length` metres of nozzle travel are not obstacles yet.
    pub fn new(bead_width: f64, layer_height: f64, fresh_length: f64) -> Specimen {
        Specimen {
            half_width: 0.5 * bead_width,
            layer_height,
            fresh: fresh_length,
            boxes: Vec::new(),
            bvh: Bvh::new(),
            pending: VecDeque::with_capacity(4096),
            last: None,
            last_fed: None,
            travel: 0.0,
            run: None,
            open: None,
            changed: None,
            log: Vec::new(),
        }
    }

    /// Takes the nozzle at the next sample. `extruding` says whether the segment from the
    /// previous sample carries bead. Returns what became an obstacle, or `None` if the
    /// obstacle set did not change.
    pub fn push(&mut self, nozzle: &Point3<f64>, extruding: bool, layer: u32) -> Option<Change> {
        if let Some(l) = &self.last {
            self.travel += (nozzle - l.p).norm();
        }
        let d = Deposit {
            p: *nozzle,
            travel: self.travel,
            bead: extruding && self.last.is_some_and(|l| l.flowing),
            flowing: extruding,
            layer,
        };
        self.last = Some(d);
        self.pending.push_back(d);
        self.changed = None;
        while let Some(front) = self.pending.front() {
            if front.travel > self.travel - self.fresh {
                break;
            }
            let f = *front;
            self.pending.pop_front();
            self.feed(f);
        }
        self.changed
    }

    /// Breaks the bead: the next point starts a new one (no bead is laid up to it).
    pub fn push_gap(&mut self) {
        if let Some(l) = self.last.as_mut() {
            l.flowing = false;
        }
        if let Some(d) = self.pending.back_mut() {
            d.flowing = false;
        }
    }

    /// Makes every pending bead an obstacle (the end of the print); returns what changed.
    pub fn flush(&mut self) -> Option<Change> {
        self.changed = None;
        while let Some(f) = self.pending.pop_front() {
            self.feed(f);
        }
        self.changed
    }

    fn feed(&mut self, d: Deposit) {
        let prev = self.last_fed.replace(d);
        let Some(prev) = prev else { return };
        if !d.bead {
            self.close_run();
            return;
        }
        if !self.extend_run(&d) {
            self.close_run();
            self.run = Some(Run {
                origin: [prev.p.x, prev.p.y],
                dir: None,
                hi: 0.0,
                top: (prev.p.z, prev.p.z),
                layers: (prev.layer, prev.layer),
            });
            let fits = self.extend_run(&d);
            debug_assert!(fits, "a fresh run takes its second point");
        }
    }

    /// Adds `d` to the open run if it lies on its line, ahead of it, within the rise tolerance.
    fn extend_run(&mut self, d: &Deposit) -> bool {
        let Some(run) = self.run.as_mut() else {
            return false;
        };
        let v = [d.p.x - run.origin[0], d.p.y - run.origin[1]];
        let top = (run.top.0.min(d.p.z), run.top.1.max(d.p.z));
        // A fresh run takes its second point whatever the rise (a steep step of a layer's
        // climb): its box then spans both heights, so no bead is ever left out.
        if top.1 - top.0 > RISE_TOLERANCE && run.dir.is_some() {
            return false;
        }
        let len = v[0].hypot(v[1]);
        let dir = match run.dir {
            Some(u) => {
                let along = v[0] * u[0] + v[1] * u[1];
                let side = v[0] * u[1] - v[1] * u[0];
                if side.abs() > LINE_TOLERANCE || along < run.hi - LINE_TOLERANCE {
                    return false;
                }
                run.hi = run.hi.max(along);
                u
            }
            None if len > LINE_TOLERANCE => {
                let u = [v[0] / len, v[1] / len];
                run.dir = Some(u);
                run.hi = len;
                u
            }
            None => [1.0, 0.0],
        };
        let old_z = run.top;
        run.top = top;
        run.layers = (run.layers.0.min(d.layer), run.layers.1.max(d.layer));
        let zr = (run.top.0 - self.layer_height, run.top.1);
        let open = box_from(
            run.origin,
            dir,
            (0.0, run.hi),
            zr,
            self.half_width,
            run.layers,
        );
        let grown = match (&self.open, old_z == top) {
            // Same heights: only the slab ahead of the old end is new.
            (Some(o), true) => slab_aabb(
                run.origin,
                dir,
                (o.along.1 + self.half_width, run.hi + self.half_width),
                zr,
                self.half_width,
            ),
            _ => open.aabb,
        };
        self.changed = merge_change(self.changed, grown, run.layers);
        self.open = Some(open);
        true
    }

    /// Turns the open run into a box of the BVH, merged into a stacked box where one fits.
    fn close_run(&mut self) {
        self.run = None;
        let Some(new) = self.open.take() else { return };
        let mut merged = None;
        for i in self.bvh.intersect_aabb(&new.aabb) {
            let old = &self.boxes[i as usize];
            let (u, w) = (old.dir, new.dir);
            let cross = u[0] * w[1] - u[1] * w[0];
            let dot = u[0] * w[0] + u[1] * w[1];
            if cross.abs() > 1e-9 {
                continue;
            }
            let o = [new.origin[0] - old.origin[0], new.origin[1] - old.origin[1]];
            if (o[0] * u[1] - o[1] * u[0]).abs() > LINE_TOLERANCE {
                continue;
            }
            let a0 = o[0] * u[0] + o[1] * u[1];
            let (e0, e1) = (a0 + new.along.0 * dot, a0 + new.along.1 * dot);
            let (lo, hi) = (e0.min(e1), e0.max(e1));
            if (lo - old.along.0).abs() > MERGE_TOLERANCE
                || (hi - old.along.1).abs() > MERGE_TOLERANCE
                || new.z.0 > old.z.1 + LINE_TOLERANCE
                || new.z.1 < old.z.0 - LINE_TOLERANCE
            {
                continue;
            }
            merged = Some((i as usize, (lo.min(old.along.0), hi.max(old.along.1))));
            break;
        }
        let b = match merged {
            Some((i, along)) => {
                let old = &self.boxes[i];
                let z = (old.z.0.min(new.z.0), old.z.1.max(new.z.1));
                let layers = (
                    old.layers.0.min(new.layers.0),
                    old.layers.1.max(new.layers.1),
                );
                let split = if old.layers.1 < new.layers.0 {
                    Some((new.layers.0, old.z.1))
                } else {
                    old.split
                };
                let mut b = box_from(old.origin, old.dir, along, z, self.half_width, layers);
                b.split = split;
                self.boxes[i] = b;
                // Grows the leaf (the merged AABB contains the old one) and its ancestors.
                self.bvh.insert(self.boxes[i].aabb, i as u32);
                self.log.push(i as u32);
                &self.boxes[i]
            }
            None => {
                let i = self.boxes.len();
                self.bvh.insert(new.aabb, i as u32);
                self.boxes.push(new);
                self.log.push(i as u32);
                &self.boxes[i]
            }
        };
        self.changed = merge_change(self.changed, b.aabb, b.layers);
    }

    /// The indices of the closed boxes whose AABB meets `aabb`.
    pub fn closed_near<'a>(&'a self, aabb: &'a Aabb) -> impl Iterator<Item = u32> + 'a {
        self.bvh.intersect_aabb(aabb)
    }

    /// Closed box `i`.
    pub fn closed(&self, i: u32) -> &BeadBox {
        &self.boxes[i as usize]
    }

    /// The box of the run being laid, if any: it grows at every sample, outside the BVH.
    pub fn open(&self) -> Option<&BeadBox> {
        self.open.as_ref()
    }

    /// Closed boxes added or grown, in order, since the specimen was made (see `log`).
    pub fn log(&self) -> &[u32] {
        &self.log
    }

    /// Every obstacle box whose AABB meets `aabb`: the BVH's and the open run's.
    pub fn near<'a>(&'a self, aabb: &'a Aabb) -> impl Iterator<Item = &'a BeadBox> + 'a {
        self.bvh
            .intersect_aabb(aabb)
            .map(|i| &self.boxes[i as usize])
            .chain(self.open.iter().filter(|o| o.aabb.intersects(aabb)))
    }
}

impl BeadBox {
    /// The part of this box that holds layers below `layer`, as the nozzle printing `layer`
    /// sees it: `None` when all of it is that layer or above, the box clipped to the top of the
    /// layers below when it was stacked onto them, else the whole box (conservative).
    pub fn below(&self, layer: u32) -> Option<std::borrow::Cow<'_, BeadBox>> {
        use std::borrow::Cow;
        if self.layers.0 >= layer {
            return None;
        }
        if self.layers.1 < layer {
            return Some(Cow::Borrowed(self));
        }
        match self.split {
            Some((top_first, z_below)) if top_first == layer => {
                let along = (self.along.0, self.along.1);
                let z = (self.z.0, z_below);
                let mut b = box_from(
                    self.origin,
                    self.dir,
                    along,
                    z,
                    self.half_width(),
                    self.layers,
                );
                b.layers = (self.layers.0, layer - 1);
                Some(Cow::Owned(b))
            }
            _ => Some(Cow::Borrowed(self)),
        }
    }

    fn half_width(&self) -> f64 {
        self.shape.half_extents.y
    }
}

impl Specimen {
    /// Number of closed boxes (merged runs) in the BVH.
    pub fn box_count(&self) -> usize {
        self.boxes.len()
    }

    /// Every obstacle box, closed and open.
    pub fn boxes(&self) -> impl Iterator<Item = &BeadBox> {
        self.boxes.iter().chain(self.open.iter())
    }
}
