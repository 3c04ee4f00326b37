//! The printed specimen as it grows: beads become boxes in a BVH, sample by sample.
//!
//! Each bead segment (the nozzle's path between two extruding samples) is laid with the tip
//! on top of it: the bead fills the bead width across the path and one layer height below
//! the tip. Consecutive segments whose tips stay within [`BEND_TOLERANCE`] across one line
//! and within [`RISE_TOLERANCE`] in height join into one *run*, bounded by one box: the run's
//! length plus half a bead width at each end (so the boxes of two runs meeting at a corner
//! cover the corner), one bead width across plus the tips' spread across the line, and from
//! the lowest tip height less a layer height to the highest tip height. A box therefore
//! contains the bead it stands for; it is larger only by the square end caps, by at most the
//! bend tolerance across a curved run and by at most the rise tolerance on top of a sloped
//! one. The bend tolerance is what keeps a blended corner a few boxes at any sample rate:
//! without it, each sample's chord along the arc would be a box of its own.
//!
//! A closed run that lies on the same line as an earlier box, as wide, with ends within
//! [`MERGE_TOLERANCE`] of its ends and touching it from above, grows that box instead of adding
//! one: a wall of straight edges then stays a few boxes however many layers it has, so the
//! queries do not slow down as the print grows.
//!
//! Only beads older than the fresh-bead window (nozzle travel behind the tip) are obstacles:
//! the nozzle touches the bead it is laying by design.

mod stack;

use std::collections::VecDeque;

use nalgebra::Point3;
use parry3d_f64::bounding_volume::{Aabb, BoundingVolume};
use parry3d_f64::math::{Pose, Rotation, Vector};
use parry3d_f64::partitioning::Bvh;
use parry3d_f64::shape::Cuboid;

/// Largest spread of tip heights inside one box, m: the over-estimate of a sloped bead's top.
pub const RISE_TOLERANCE: f64 = 5e-4;
/// Largest spread of tips across a run's line, m: the over-estimate of a curved bead's width.
/// A 2 mm corner blend then takes about three boxes (each 41° of arc).
pub const BEND_TOLERANCE: f64 = 5e-4;
/// Largest difference between the ends of two stacked runs merged into one box, m.
pub const MERGE_TOLERANCE: f64 = 2e-3;
/// Largest sideways offset of a point still on a run's line, m (rounding, not geometry).
const LINE_TOLERANCE: f64 = 1e-6;
/// How far a stack may grow sideways, on each side, beyond the box it started from, to take
/// the beads of later layers laid along it, m: the over-estimate of a curved wall's width
/// where runs of different layers do not line up (see [`Specimen::stack_tolerantly`]).
pub const STACK_TOLERANCE: f64 = 5e-4;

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
    /// The stack's frame: the origin of the box it started from, on the same line `dir`.
    frame: [f64; 2],
    /// The box in its frame: along `dir` from `extent[0]` to `extent[1]`, across (to the left
    /// of `dir`) from `extent[2]` to `extent[3]`.
    extent: [f64; 4],
    /// How far [`Specimen::stack_tolerantly`] may grow `extent`: the extent of the box the
    /// stack started from, widened by [`MERGE_TOLERANCE`] at each end and
    /// [`STACK_TOLERANCE`] at each side.
    limit: [f64; 4],
    /// Grown by [`Specimen::stack_tolerantly`]: its box is no longer on one run's line, so
    /// only that merge grows it further.
    widened: bool,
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
    /// The line's direction and its [`yaw_rotation`], once the run has a second point.
    dir: Option<([f64; 2], Rotation)>,
    hi: f64,
    /// Lowest and highest offset of the tips across the line (to the left of `dir`).
    side: (f64, f64),
    top: (f64, f64),
    layers: (u32, u32),
}

/// Where the box of a run lies: its own line runs midway between the tips' extremes across
/// the run's, from `origin` along `line`; its heights; its half width.
struct Frame {
    origin: [f64; 2],
    line: ([f64; 2], Rotation),
    z: (f64, f64),
    half_width: f64,
}

impl Frame {
    /// The box of `run`, whose frame this is.
    fn open_box(&self, run: &Run) -> BeadBox {
        box_from(
            self.origin,
            self.line,
            (0.0, run.hi),
            self.z,
            self.half_width,
            run.layers,
        )
    }

    /// The AABB of the box of `run` ahead of where its line ended at `from`.
    fn slab(&self, run: &Run, from: f64) -> Aabb {
        let along = (from + self.half_width, run.hi + self.half_width);
        slab_aabb(self.origin, self.line.0, along, self.z, self.half_width)
    }
}

/// What became an obstacle over some pushes: the AABB of every box that was added or grew, and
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
    /// The tips of the open run, in order (x, y).
    tips: Vec<[f64; 2]>,
    open: Option<BeadBox>,
    /// The open run has grown since `open` was made with this end (and, if `true`, its heights
    /// or width changed too): made again, and its growth counted, only when asked for (above
    /// 100 Hz most samples are not measured).
    stale: Option<(f64, bool)>,
    /// What became an obstacle since it was last taken.
    changed: Option<Change>,
    /// The index of every closed box as it is added or grows, in order: a reader that has
    /// seen the first `n` entries learns from the rest which boxes changed since.
    log: Vec<u32>,
}

/// The box's turn about z for a run along `dir`: computed once per run, not per sample.
fn yaw_rotation(dir: [f64; 2]) -> Rotation {
    Rotation::from_rotation_z(dir[1].atan2(dir[0]))
}

fn box_from(
    origin: [f64; 2],
    (dir, rot): ([f64; 2], Rotation),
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
    let pose = Pose::from_parts(centre, rot);
    let aabb = slab_aabb(origin, dir, (lo, hi), z, half_width);
    let extent = [lo, hi, -half_width, half_width];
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
        frame: origin,
        extent,
        limit: [
            lo - MERGE_TOLERANCE,
            hi + MERGE_TOLERANCE,
            -half_width - STACK_TOLERANCE,
            half_width + STACK_TOLERANCE,
        ],
        widened: false,
    }
}

/// The box `extent` (see [`BeadBox::extent`]) of the frame at `frame` along `dir`: its line
/// runs midway across it, and its half width is also its end caps'.
fn box_in_frame(
    frame: [f64; 2],
    (dir, rot): ([f64; 2], Rotation),
    extent: [f64; 4],
    z: (f64, f64),
    layers: (u32, u32),
) -> BeadBox {
    let half_width = 0.5 * (extent[3] - extent[2]);
    let mid = 0.5 * (extent[2] + extent[3]);
    let origin = [frame[0] - dir[1] * mid, frame[1] + dir[0] * mid];
    box_from(
        origin,
        (dir, rot),
        (extent[0] + half_width, extent[1] - half_width),
        z,
        half_width,
        layers,
    )
}

/// AABB of the box `along.0 ≤ u ≤ along.1`, `|v| ≤ half_width`, `z.0 ≤ z ≤ z.1` of a run frame.
///
/// Per world axis, the extremes of a corner `origin + dir·u + n·v` are taken from the extremes
/// of its terms: a rounded sum is monotone in each addend, so these are the extreme corners'
/// own bits (but perhaps the sign of a zero), from three products instead of eight. Every
/// sample grows the open run and takes two of these.
fn slab_aabb(
    origin: [f64; 2],
    dir: [f64; 2],
    along: (f64, f64),
    z: (f64, f64),
    half_width: f64,
) -> Aabb {
    let n = [-dir[1], dir[0]];
    let mut mins = [0.0; 2];
    let mut maxs = [0.0; 2];
    for k in 0..2 {
        let (a, b) = (dir[k] * along.0, dir[k] * along.1);
        // `n·(−w)` is `−(n·w)` exactly.
        let side = (n[k] * half_width).abs();
        mins[k] = origin[k] + a.min(b) - side;
        maxs[k] = origin[k] + a.max(b) + side;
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
    /// Beads up to `height` tall from here on (on an uneven floor the levelling lays them
    /// thicker than a layer): each box reaches that far below its tip height.
    pub fn set_bead_height(&mut self, height: f64) {
        self.layer_height = height;
    }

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
            tips: Vec::new(),
            open: None,
            stale: None,
            changed: None,
            log: Vec::new(),
        }
    }

    /// Takes the nozzle at the next sample. `extruding` says whether the segment from the
    /// previous sample carries bead. What became an obstacle is kept for
    /// [`Specimen::take_changed`].
    pub fn push(&mut self, nozzle: &Point3<f64>, extruding: bool, layer: u32) {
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
        while let Some(front) = self.pending.front() {
            if front.travel > self.travel - self.fresh {
                break;
            }
            let f = *front;
            self.pending.pop_front();
            self.feed(f);
        }
    }

    /// What became an obstacle since the last take (`None` if nothing did): the AABB of every
    /// box added or grown, and the lowest layer they hold. Brings the open run's box up to
    /// date, as every query needs it.
    pub fn take_changed(&mut self) -> Option<Change> {
        self.settle();
        self.changed.take()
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

    /// Makes every pending bead an obstacle (the end of the print).
    pub fn flush(&mut self) {
        while let Some(f) = self.pending.pop_front() {
            self.feed(f);
        }
        self.settle();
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
                side: (0.0, 0.0),
                top: (prev.p.z, prev.p.z),
                layers: (prev.layer, prev.layer),
            });
            self.tips.clear();
            self.tips.push([prev.p.x, prev.p.y]);
            let fits = self.extend_run(&d);
            debug_assert!(fits, "a fresh run takes its second point");
        }
    }

    /// Adds `d` to the open run if it lies ahead of it, within the bend and rise tolerances.
    fn extend_run(&mut self, d: &Deposit) -> bool {
        let Some(run) = self.run else {
            return false;
        };
        let v = [d.p.x - run.origin[0], d.p.y - run.origin[1]];
        let top = (run.top.0.min(d.p.z), run.top.1.max(d.p.z));
        // A fresh run takes its second point whatever the rise (a steep step of a layer's
        // climb): its box then spans both heights, so no bead is ever left out.
        if top.1 - top.0 > RISE_TOLERANCE && run.dir.is_some() {
            return false;
        }
        let mut next = run;
        match run.dir {
            Some((u, _)) => {
                let along = v[0] * u[0] + v[1] * u[1];
                let left = v[1] * u[0] - v[0] * u[1];
                let side = (run.side.0.min(left), run.side.1.max(left));
                if side.1 - side.0 > BEND_TOLERANCE || along < run.hi - LINE_TOLERANCE {
                    return false;
                }
                next.hi = run.hi.max(along);
                next.side = side;
            }
            None => {
                let len = v[0].hypot(v[1]);
                if len > LINE_TOLERANCE {
                    let u = [v[0] / len, v[1] / len];
                    next.dir = Some((u, yaw_rotation(u)));
                    next.hi = len;
                }
            }
        }
        next.top = top;
        next.layers = (run.layers.0.min(d.layer), run.layers.1.max(d.layer));
        self.tips.push([d.p.x, d.p.y]);
        let same_box = top == run.top && next.side == run.side;
        if let Some(o) = &self.open
            && next.dir.is_some() == run.dir.is_some()
        {
            // Counted in `settle`. The run's box only grows (its line's extent, the tips'
            // spread across it, its heights), so the last box holds every box made on the way;
            // and where only its end moved, the one slab from the first end is exactly the
            // slabs of each step together (their ends only move forwards).
            let stale = self.stale.get_or_insert((o.along.1, false));
            stale.1 |= !same_box;
            self.run = Some(next);
            return true;
        }
        self.settle();
        self.run = Some(next);
        let f = self.frame(&next);
        let open = f.open_box(&next);
        let grown = match (&self.open, same_box) {
            // Same heights and width: only the slab ahead of the old end is new.
            (Some(o), true) => f.slab(&next, o.along.1),
            _ => open.aabb,
        };
        self.changed = merge_change(self.changed, grown, next.layers);
        self.open = Some(open);
        true
    }

    /// The open run's box made again at its end, and its growth since `stale` counted.
    fn settle(&mut self) {
        let (Some((from, reshaped)), Some(run)) = (self.stale.take(), self.run) else {
            return;
        };
        let f = self.frame(&run);
        let open = f.open_box(&run);
        let grown = if reshaped {
            open.aabb
        } else {
            f.slab(&run, from)
        };
        self.changed = merge_change(self.changed, grown, run.layers);
        self.open = Some(open);
    }

    fn frame(&self, run: &Run) -> Frame {
        let line = run.dir.unwrap_or(([1.0, 0.0], Rotation::IDENTITY));
        let (dir, mid) = (line.0, 0.5 * (run.side.0 + run.side.1));
        Frame {
            origin: [run.origin[0] - dir[1] * mid, run.origin[1] + dir[0] * mid],
            line,
            z: (run.top.0 - self.layer_height, run.top.1),
            half_width: self.half_width + 0.5 * (run.side.1 - run.side.0),
        }
    }

    /// Turns the open run into a box of the BVH, merged into a stacked box where one fits.
    fn close_run(&mut self) {
        self.settle();
        self.run = None;
        let Some(new) = self.open.take() else { return };
        let mut merged = None;
        for i in self.bvh.intersect_aabb(&new.aabb) {
            let old = &self.boxes[i as usize];
            let (u, w) = (old.dir, new.dir);
            let cross = u[0] * w[1] - u[1] * w[0];
            let dot = u[0] * w[0] + u[1] * w[1];
            if old.widened || cross.abs() > 1e-9 {
                continue;
            }
            let o = [new.origin[0] - old.origin[0], new.origin[1] - old.origin[1]];
            if (o[0] * u[1] - o[1] * u[0]).abs() > LINE_TOLERANCE
                || (old.half_width() - new.half_width()).abs() > LINE_TOLERANCE
            {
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
        if merged.is_none() && self.stack_tolerantly(&new) {
            return;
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
                let mut b = box_from(
                    old.origin,
                    (old.dir, old.pose.rotation),
                    along,
                    z,
                    old.half_width(),
                    layers,
                );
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
        debug_assert!(self.stale.is_none(), "the open box was not settled");
        self.open.as_ref()
    }

    /// Closed boxes added or grown, in order, since the specimen was made (see `log`).
    pub fn log(&self) -> &[u32] {
        &self.log
    }

    /// Every obstacle box whose AABB meets `aabb`: the BVH's and the open run's.
    pub fn near<'a>(&'a self, aabb: &'a Aabb) -> impl Iterator<Item = &'a BeadBox> + 'a {
        debug_assert!(self.stale.is_none(), "the open box was not settled");
        self.bvh
            .intersect_aabb(aabb)
            .map(|i| &self.boxes[i as usize])
            .chain(self.open.iter().filter(|o| o.aabb.intersects(aabb)))
    }
}

impl BeadBox {
    /// The part of this box that holds layers below `layer`, as the nozzle printing `layer`
    /// sees it: `None` when all of it is that layer or above, the box clipped to the top of the
    /// layers below its split when it was stacked onto them at `layer` or above, else the
    /// whole box (conservative).
    pub fn below(&self, layer: u32) -> Option<std::borrow::Cow<'_, BeadBox>> {
        use std::borrow::Cow;
        if self.layers.0 >= layer {
            return None;
        }
        if self.layers.1 < layer {
            return Some(Cow::Borrowed(self));
        }
        match self.split {
            // Every layer under the split lies below it: a nozzle held off fewer layers (on the
            // ramp out of the layer under the split) sees them there too, not the layers above.
            Some((top_first, z_below)) if top_first >= layer => {
                let along = (self.along.0, self.along.1);
                let z = (self.z.0, z_below);
                let mut b = box_from(
                    self.origin,
                    (self.dir, self.pose.rotation),
                    along,
                    z,
                    self.half_width(),
                    self.layers,
                );
                b.layers = (self.layers.0, top_first - 1);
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
        debug_assert!(self.stale.is_none(), "the open box was not settled");
        self.boxes.iter().chain(self.open.iter())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_slabs_aabb_is_its_extreme_corners() {
        // Against the four corners, each summed as the box's own points are, bit for bit.
        let mut uniform = crate::sweep(0x94d0_49bb_1331_11eb);
        for k in 0..5000 {
            let heading = std::f64::consts::TAU * uniform();
            // Runs along the axes too, where a corner's terms are exact zeros.
            let heading = if k % 5 == 0 {
                (k % 4) as f64 * std::f64::consts::FRAC_PI_2
            } else {
                heading
            };
            let dir = [heading.cos(), heading.sin()];
            let origin = [20.0 * uniform() - 10.0, 20.0 * uniform() - 10.0];
            let lo = 2.0 * uniform() - 1.0;
            let along = (lo, lo + 3.0 * uniform());
            let (z, half_width) = ((0.0, 0.01), 0.05 * uniform());
            let n = [-dir[1], dir[0]];
            let corners: Vec<[f64; 2]> = [along.0, along.1]
                .into_iter()
                .flat_map(|u| {
                    [-half_width, half_width]
                        .map(|v| std::array::from_fn(|k| origin[k] + dir[k] * u + n[k] * v))
                })
                .collect();
            let a = slab_aabb(origin, dir, along, z, half_width);
            for k in 0..2 {
                let low = corners.iter().map(|c| c[k]).fold(f64::INFINITY, f64::min);
                let high = corners
                    .iter()
                    .map(|c| c[k])
                    .fold(f64::NEG_INFINITY, f64::max);
                assert_eq!(
                    (a.mins[k], a.maxs[k]),
                    (low, high),
                    "{k}: {dir:?} {along:?}"
                );
            }
        }
    }

    pub(super) const BEAD: f64 = 0.03;
    pub(super) const LAYER: f64 = 0.01;

    /// Tips along a 0.3 × 0.2 m rectangle with 2 mm corner arcs (a blended contour), `step` m
    /// apart, one flat loop per layer.
    fn rounded_rectangle(step: f64, layers: u32) -> Vec<Vec<Point3<f64>>> {
        let (w, h, r) = (0.3, 0.2, 0.002);
        let straight = [w - 2.0 * r, h - 2.0 * r, w - 2.0 * r, h - 2.0 * r];
        let arc = 0.5 * std::f64::consts::PI * r;
        let length = 2.0 * (w + h - 4.0 * r) + 4.0 * arc;
        let point = |mut s: f64| {
            // Walk the sides anticlockwise from the start of the bottom side.
            let (mut p, mut heading) = ([r, 0.0], 0.0_f64);
            for side in straight {
                let run = s.min(side);
                p = [p[0] + run * heading.cos(), p[1] + run * heading.sin()];
                s -= run;
                let turn = (s / r).min(0.5 * std::f64::consts::PI);
                let c = [p[0] - r * heading.sin(), p[1] + r * heading.cos()];
                let a = heading - 0.5 * std::f64::consts::PI + turn;
                p = [c[0] + r * a.cos(), c[1] + r * a.sin()];
                heading += turn;
                s -= turn * r;
                if s <= 0.0 {
                    break;
                }
            }
            p
        };
        let n = (length / step).round() as usize;
        (0..layers)
            .map(|k| {
                let z = (k + 1) as f64 * LAYER;
                (0..=n)
                    .map(|i| {
                        let p = point(length * i as f64 / n as f64);
                        Point3::new(p[0], p[1], z)
                    })
                    .collect()
            })
            .collect()
    }

    /// The open run's box is made again only when asked (`take_changed`): what became an
    /// obstacle over many pushes, taken at the end, is what each push made, taken one by one
    /// (to rounding where a box widened on the way; bit for bit along a straight run), and
    /// the boxes are the same.
    #[test]
    fn a_change_taken_late_is_every_push_s_change_together() {
        let layers = rounded_rectangle(1e-4, 3);
        let mut each = Specimen::new(BEAD, LAYER, 0.02);
        let mut late = each.clone();
        let mut merged: Option<Change> = None;
        let (mut compared, mut exact) = (0, 0);
        for (k, tips) in layers.iter().enumerate() {
            for (i, p) in tips.iter().enumerate() {
                each.push(p, true, k as u32);
                late.push(p, true, k as u32);
                if let Some(c) = each.take_changed() {
                    merged = Some(merged.map_or(c, |m| m.merge(&c)));
                }
                if i % 10 != 9 {
                    continue;
                }
                let taken = late.take_changed();
                assert_eq!(taken.is_some(), merged.is_some(), "layer {k}, tip {i}");
                if let (Some(a), Some(b)) = (taken, merged.take()) {
                    assert_eq!(a.lowest_layer, b.lowest_layer);
                    let gap = (a.aabb.mins - b.aabb.mins)
                        .abs()
                        .max_element()
                        .max((a.aabb.maxs - b.aabb.maxs).abs().max_element());
                    assert!(gap < 1e-12, "layer {k}, tip {i}: {a:?} against {b:?}");
                    compared += 1;
                    exact += usize::from(a == b);
                }
                let open = |s: &Specimen| s.open().map(|o| (o.pose, o.aabb, o.layers));
                assert_eq!(open(&late), open(&each), "layer {k}, tip {i}");
            }
            each.push_gap();
            late.push_gap();
        }
        each.flush();
        late.flush();
        assert_eq!(late.log(), each.log());
        for (a, b) in late.boxes().zip(each.boxes()) {
            assert_eq!(
                (a.pose, a.aabb, a.layers, a.split),
                (b.pose, b.aabb, b.layers, b.split)
            );
        }
        // Most comparisons fall on the straight sides.
        assert!(exact * 10 > compared * 9, "{exact} of {compared} exact");
    }

    /// The specimen of `layers` of tips, each a bead of its own.
    pub(super) fn printed(layers: &[Vec<Point3<f64>>]) -> Specimen {
        let mut s = Specimen::new(BEAD, LAYER, 0.0);
        for (k, tips) in layers.iter().enumerate() {
            for p in tips {
                s.push(p, true, k as u32);
            }
            s.push_gap();
        }
        s.flush();
        s
    }

    fn inside(b: &BeadBox, p: &Point3<f64>) -> bool {
        let l = b
            .pose
            .inverse_transform_point(crate::geometry::convert::point_to_vec(p));
        let e = b.shape.half_extents;
        l.x.abs() <= e.x + 1e-9 && l.y.abs() <= e.y + 1e-9 && l.z.abs() <= e.z + 1e-9
    }

    #[test]
    fn every_bead_segment_lies_in_one_box() {
        for step in [1e-4, 1e-3] {
            let layers = rounded_rectangle(step, 3);
            let s = printed(&layers);
            let boxes: Vec<&BeadBox> = s.boxes().collect();
            for (k, tips) in layers.iter().enumerate() {
                for (i, w) in tips.windows(2).enumerate() {
                    let d = (w[1] - w[0]).xy().normalize();
                    let n = nalgebra::Vector3::new(-d.y, d.x, 0.0) * (0.5 * BEAD);
                    let down = nalgebra::Vector3::z() * LAYER;
                    let corners: Vec<Point3<f64>> = [w[0], w[1]]
                        .iter()
                        .flat_map(|p| [p + n, p - n])
                        .flat_map(|p| [p, p - down])
                        .collect();
                    assert!(
                        boxes.iter().any(|b| corners.iter().all(|c| inside(b, c))),
                        "step {step}: segment {i} of layer {k} is in no box"
                    );
                }
            }
        }
    }

    #[test]
    fn a_curved_run_is_wider_by_at_most_the_bend_tolerance() {
        // A box grown by stacking later layers onto it may be wider by the stacking
        // tolerance at each side, and no more.
        let s = printed(&rounded_rectangle(1e-4, 2));
        for b in s.boxes() {
            let e = b.shape.half_extents;
            let most =
                0.5 * (BEAD + BEND_TOLERANCE) + if b.widened { STACK_TOLERANCE } else { 0.0 };
            assert!(e.y >= 0.5 * BEAD && e.y <= most + 1e-12, "{e:?}");
            if b.layers.0 == b.layers.1 {
                assert!(e.z <= 0.5 * (LAYER + RISE_TOLERANCE) + 1e-12, "{e:?}");
            }
        }
    }

    #[test]
    fn a_blended_corner_takes_a_few_boxes_at_any_sample_spacing() {
        // Each 90° arc takes at most three boxes of 41°; the straight sides stack into four.
        // One box per chord would be 32 per corner at 0.1 mm.
        for layers in [1, 4] {
            for step in [1e-3, 1e-4] {
                let n = printed(&rounded_rectangle(step, layers)).box_count();
                assert!(
                    n <= 4 + 12 * layers as usize,
                    "{layers} layers, step {step}: {n}"
                );
            }
        }
    }
}
