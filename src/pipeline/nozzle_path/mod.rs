//! Stage 1: the nozzle path, layer by layer, at constant speed.
//!
//! **Corners.** At constant speed a sharp corner of the drawing is a jump in nozzle velocity.
//! Each corner is blended with a circular arc (`corner_radius`, smaller where the neighbouring
//! segments are short), so the nozzle's velocity turns instead of jumping; the largest distance
//! between the blended path and the drawing is reported. Corners of flattened curves, whose
//! turn is small, take the largest radius that keeps the same deviation, which recovers the
//! curve. Arcs are evaluated exactly, so finite-difference accelerations do not depend on the
//! sample rate.
//!
//! **Heights.** The tip rides on top of the bead it lays, at the layer's height: a drawing's
//! layer `k` (0-based) is printed with the tip at `z = (k + 1)·h`, so its bead fills
//! `k·h ≤ z ≤ (k + 1)·h`; a slicer's layers come at the heights its file gives.
//!
//! **Passes.** A pass is a stretch of nozzle motion from rest to rest. A lone closed contour,
//! the same on every layer, is one pass: the layers follow each other without stopping the
//! flow, layer `k ≥ 1` climbing from the previous height over its first `ramp` metres.
//! Otherwise every contour of every layer is a pass of its own, in an order that keeps travel
//! short (see [`NozzlePath::new`]): a closed contour once round from its start, an open wall
//! from either end, running past its end with the flow off. An open wall printed again on the
//! next layer right after itself comes back from where it stopped, climbing one layer on the
//! way (back and forth); any other change of pass is a travel move
//! ([`crate::pipeline::timeline`]), before which the nozzle rises by `lift` and after which it comes down.
//! Every pass starts and ends with a *lead* of `lead` metres, outside the wall or above it,
//! over which the nozzle accelerates from rest to the print speed (and back): the flow starts
//! at the right point at the target speed.
//!
//! The path is a pure function of (pass, distance), so samples are generated one by one and
//! memory does not grow with the length of the print.

mod blend;
mod ramp;

pub use blend::{BlendedContour, blend_all, blend_job, blend_one, footprint};

use nalgebra::{Point2, Point3};

use super::job::{Layer, Placed};
use crate::geometry::profile::smoothstep;
use ramp::RampTable;

/// How the layers are printed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LayerPlan {
    /// Nozzle speed while extruding, m/s.
    pub speed: f64,
    /// Length of contour over which the nozzle climbs one layer on a closed contour, m.
    pub ramp: f64,
    /// Length of the lead at each end of a pass, m.
    pub lead: f64,
    /// Height the nozzle comes down from at the start of a pass and rises to at its end, m:
    /// the hop over the print during travel moves.
    pub lift: f64,
}

/// Where the nozzle is at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NozzleState {
    /// Layer being printed, 0-based.
    pub layer: u32,
    /// The contour being printed: index into [`NozzlePath::contours`].
    pub path: usize,
    /// Lap of the base ring (closed contours: −1 during the lead-in), for the base's heading.
    pub lap: i64,
    /// Arc length along the blended contour (outside `[0, length]` in an open wall's leads).
    pub s: f64,
    /// The tip position in the world, m.
    pub point: Point3<f64>,
    /// Whether material flows.
    pub extruding: bool,
}

/// A stretch of nozzle motion from rest to rest: `lead` metres of acceleration, `length`
/// metres at constant speed while extruding, `lead` metres of deceleration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pass {
    /// Index of the pass.
    pub index: usize,
    /// Extruding length, m (3D).
    pub length: f64,
    /// Lead at each end, m.
    pub lead: f64,
    /// The contour printed: index into [`NozzlePath::contours`].
    pub path: usize,
    /// Its `contour` label (index within its layer in the input).
    pub label: u32,
    /// Line of its file where it starts (0: none).
    pub line: usize,
    /// Layer printed (the first layer, for the spiral of a lone closed contour).
    pub layer: u32,
}

/// How one pass runs along its contour.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Kind {
    /// The only contour, closed, on every layer: layers `first..=last`, printed the same way
    /// round, in one pass, climbing over `ramp`; `lap0` is the base's lap where it starts
    /// (each run the other way round from the one before, joined to it).
    Spiral {
        first: u32,
        last: u32,
        reversed: bool,
        lap0: i64,
    },
    /// A closed contour on one layer, from its start round to its start (clockwise when
    /// `reversed`).
    Loop { reversed: bool },
    /// An open contour on one layer, forwards or backwards.
    Wall { reversed: bool },
}

/// A pass and how it joins its neighbours.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Spec {
    pass: Pass,
    kind: Kind,
    /// Tip height at the start of the lead-in and at the end of the lead-out, m.
    from_z: f64,
    to_z: f64,
}

/// The nozzle path of a whole print.
#[derive(Clone, Debug)]
pub struct NozzlePath {
    contours: Vec<BlendedContour>,
    layers: Vec<Layer>,
    plan: LayerPlan,
    specs: Vec<Spec>,
    /// For a spiral: contour length of the ramp (clamped to half the contour), its 3D length,
    /// the table between them and the start (3D) of each layer, with the end appended.
    ramp: f64,
    ramp_3d: f64,
    ramp_table: RampTable,
    layer_start: Vec<f64>,
}

impl NozzlePath {
    /// Lays out `layers` of the blended `contours`: the printing order on each layer, and the
    /// passes.
    ///
    /// A lone closed contour on every layer, evenly stacked, is one pass over all layers: the
    /// flow never stops (when the layers' directions alternate, one pass over each run of
    /// layers printed the same way, each starting where the one before stopped, climbing in
    /// its lead-in, like an open wall's back and forth). Otherwise every contour on every
    /// layer is a pass of its own; each layer's contours are printed nearest-first from where
    /// the nozzle stands (the first layer starts with the first contour), an open wall from
    /// its nearer end. An open wall printed again right after itself on the next layer comes
    /// back from where it stopped, climbing in the lead-in; any other change of contour is a
    /// travel move (see [`crate::pipeline::timeline`]), for which the nozzle rises by `lift`
    /// at the end of a pass and comes down by it at the start of the next.
    pub fn new(contours: Vec<BlendedContour>, layers: Vec<Layer>, plan: LayerPlan) -> Self {
        let spiral = spiral_height(&contours, &layers);
        let first_len = layers
            .first()
            .and_then(|l| l.contours.first())
            .map_or(0.0, |p| contours[p.path].length());
        let plan = LayerPlan {
            lead: plan.lead.max(0.0),
            ..plan
        };
        let ramp = plan.ramp.clamp(0.0, 0.5 * first_len);
        let ramp_table = RampTable::new(ramp, spiral.unwrap_or(0.0));
        let ramp_3d = ramp_table.length();
        let mut path = NozzlePath {
            contours,
            layers,
            plan,
            specs: Vec::new(),
            ramp,
            ramp_3d,
            ramp_table,
            layer_start: Vec::new(),
        };
        if spiral.is_some() {
            path.spiral(first_len);
        } else {
            path.specs = path.order();
        }
        path
    }

    /// The passes of a lone closed contour over every layer: one per run of layers printed
    /// the same way round, each layer after a run's first climbing over its first `ramp`
    /// metres of the contour (of length `first_len`).
    fn spiral(&mut self, first_len: f64) {
        let n = self.layers.len();
        let run_starts =
            |k: usize| k == 0 || self.layers[k].reversed != self.layers[k - 1].reversed;
        let mut acc = 0.0;
        for k in 0..n {
            self.layer_start.push(acc);
            acc += if run_starts(k) {
                first_len
            } else {
                first_len - self.ramp + self.ramp_3d
            };
        }
        self.layer_start.push(acc);
        let first = self.layers[0].contours[0];
        let (mut k0, mut lap0) = (0, 0i64);
        while k0 < n {
            let reversed = self.layers[k0].reversed;
            let k1 = (k0 + 1..n).find(|&k| run_starts(k)).unwrap_or(n) - 1;
            let pass = Pass {
                index: self.specs.len(),
                length: self.layer_start[k1 + 1] - self.layer_start[k0],
                lead: self.lead_of(first.path),
                path: first.path,
                label: first.label,
                line: first.line,
                layer: k0 as u32,
            };
            let (first, last) = (k0 as u32, k1 as u32);
            self.specs.push(Spec {
                pass,
                kind: Kind::Spiral {
                    first,
                    last,
                    reversed,
                    lap0,
                },
                from_z: match first.checked_sub(1) {
                    None => self.layer_z(0) + self.plan.lift,
                    Some(below) => self.layer_z(below),
                },
                to_z: if k1 + 1 == n {
                    self.layer_z(last) + self.plan.lift
                } else {
                    self.layer_z(last)
                },
            });
            let m = (k1 - k0 + 1) as i64;
            lap0 += if reversed { -m } else { m };
            k0 = k1 + 1;
        }
    }

    /// Every pass in printing order, joined: heights at the ends of each lead.
    fn order(&self) -> Vec<Spec> {
        let mut specs: Vec<Spec> = Vec::new();
        let mut at: Option<Point2<f64>> = None;
        for (k, layer) in self.layers.iter().enumerate() {
            let mut left: Vec<Placed> = layer.contours.clone();
            while !left.is_empty() {
                // Nearest entry first; ties (and the very first pass) keep the input order.
                let mut best: Option<(f64, usize, bool)> = None;
                for (i, p) in left.iter().enumerate() {
                    let c = &self.contours[p.path];
                    let ends = if c.is_closed() {
                        vec![(c.at(0.0).0, false)]
                    } else {
                        vec![(c.at(0.0).0, false), (c.at(c.length()).0, true)]
                    };
                    for (point, reversed) in ends {
                        let d = at.map_or(0.0, |a| (point - a).norm());
                        if best.is_none_or(|(bd, _, _)| d < bd - 1e-9) {
                            best = Some((d, i, reversed));
                        }
                    }
                }
                let (_, i, reversed) = best.expect("a layer with contours left has an entry");
                let p = left.remove(i);
                let c = &self.contours[p.path];
                let kind = if c.is_closed() {
                    Kind::Loop {
                        reversed: layer.reversed,
                    }
                } else {
                    Kind::Wall { reversed }
                };
                let end = match kind {
                    Kind::Wall { reversed: false } => c.length(),
                    _ => 0.0,
                };
                at = Some(c.at(end).0);
                specs.push(Spec {
                    pass: Pass {
                        index: specs.len(),
                        length: c.length(),
                        lead: self.lead_of(p.path),
                        path: p.path,
                        label: p.label,
                        line: p.line,
                        layer: k as u32,
                    },
                    kind,
                    from_z: 0.0,
                    to_z: 0.0,
                });
            }
        }
        for i in 0..specs.len() {
            let z = self.layer_z(specs[i].pass.layer);
            let joined_before = i > 0 && joined(&specs[i - 1], &specs[i]);
            let joined_after = i + 1 < specs.len() && joined(&specs[i], &specs[i + 1]);
            specs[i].from_z = if joined_before {
                self.layer_z(specs[i - 1].pass.layer)
            } else {
                z + self.plan.lift
            };
            specs[i].to_z = if joined_after { z } else { z + self.plan.lift };
        }
        specs
    }

    /// The blended contours, by path index.
    pub fn contours(&self) -> &[BlendedContour] {
        &self.contours
    }

    /// The layer plan.
    pub fn layer_plan(&self) -> &LayerPlan {
        &self.plan
    }

    /// Number of layers.
    pub fn layer_count(&self) -> u32 {
        self.layers.len() as u32
    }

    /// The layers, bottom up.
    pub fn layers(&self) -> &[Layer] {
        &self.layers
    }

    /// Total extruding length of the print, m (3D).
    pub fn length(&self) -> f64 {
        self.specs.iter().map(|s| s.pass.length).sum()
    }

    /// Tip height of layer `k`.
    pub fn layer_z(&self, k: u32) -> f64 {
        self.layers[k as usize].z
    }

    /// Height of the bead layer `k` lays, m: from the top of the layer below (the floor under
    /// the first) to its tip height, on which the tip rides.
    pub fn layer_height(&self, k: u32) -> f64 {
        let below = k.checked_sub(1).map_or(0.0, |j| self.layer_z(j));
        self.layer_z(k) - below
    }

    /// The passes, in order.
    pub fn passes(&self) -> Vec<Pass> {
        self.specs.iter().map(|s| s.pass).collect()
    }

    /// Whether pass `i + 1` starts where pass `i` stops, so no travel move joins them.
    pub fn joined_to_next(&self, i: usize) -> bool {
        i + 1 < self.specs.len() && joined(&self.specs[i], &self.specs[i + 1])
    }

    /// The lead of a pass over contour `path`, m: the plan's, at most half the contour, so
    /// that a closed contour's lead-in stays within one lap behind its start.
    fn lead_of(&self, path: usize) -> f64 {
        self.plan.lead.min(0.5 * self.contours[path].length())
    }

    /// The nozzle state at distance `a` along pass `pass`: `a < 0` and `a > pass.length` are
    /// the leads, where no material flows.
    pub fn at(&self, pass: &Pass, a: f64) -> NozzleState {
        let spec = &self.specs[pass.index];
        let lead = pass.lead.max(1e-9);
        let c = &self.contours[pass.path];
        let len = c.length();
        let extruding = (0.0..=pass.length).contains(&a);
        let z_at = |z: f64| {
            if a < 0.0 {
                z + (spec.from_z - z) * smoothstep(-a / lead)
            } else if a > pass.length {
                z + (spec.to_z - z) * smoothstep((a - pass.length) / lead)
            } else {
                z
            }
        };
        let (layer, lap, s, z) = match spec.kind {
            Kind::Spiral {
                first,
                last,
                reversed,
                lap0,
            } => {
                let u0 = self.layer_start[first as usize];
                // Layer, turns into the run, distance into that layer's turn (negative in the
                // lead-in, past `len` in the lead-out), height.
                let (k, turn, along, z) = if a < 0.0 {
                    (first, 0, a, z_at(self.layer_z(first)))
                } else if a > pass.length {
                    let end = self.spiral_state(u0 + pass.length, first, last);
                    let along = end.1 + (a - pass.length);
                    (last, (last - first) as i64, along, z_at(self.layer_z(last)))
                } else {
                    let (k, along, z) = self.spiral_state(u0 + a, first, last);
                    (k, (k - first) as i64, along, z)
                };
                let (lap, s) = match (reversed, a < 0.0, a > pass.length) {
                    (false, true, _) => (lap0 - 1, len + along),
                    (false, _, true) if along >= len => (lap0 + turn + 1, along - len),
                    (false, ..) => (lap0 + turn, along),
                    // The other way round: the same positions, the laps counting down.
                    (true, true, _) => (lap0, -along),
                    (true, _, true) if along > len => (lap0 - turn - 2, len - (along - len)),
                    (true, ..) => (lap0 - turn - 1, len - along),
                };
                (k, lap, s, z)
            }
            Kind::Loop { reversed } => {
                let (lap, s) = match (reversed, a < 0.0, a > len) {
                    (false, true, _) => (-1, len + a),
                    (false, _, true) => (1, a - len),
                    (false, ..) => (0, a),
                    (true, true, _) => (0, -a),
                    (true, _, true) => (-2, len - (a - len)),
                    (true, ..) => (-1, len - a),
                };
                (pass.layer, lap, s, z_at(self.layer_z(pass.layer)))
            }
            Kind::Wall { reversed } => {
                let s = if reversed { len - a } else { a };
                (pass.layer, 0, s, z_at(self.layer_z(pass.layer)))
            }
        };
        let p = c.at(s).0;
        NozzleState {
            layer,
            path: pass.path,
            lap,
            s,
            point: Point3::new(p.x, p.y, z),
            extruding,
        }
    }

    /// Layer, distance into its turn and height at distance `u` along a spiral (counted from
    /// the first layer's start), in the run of layers `first..=last`.
    fn spiral_state(&self, u: f64, first: u32, last: u32) -> (u32, f64, f64) {
        let (lo, hi) = (first as usize, last as usize);
        let u = u.clamp(self.layer_start[lo], self.layer_start[hi + 1]);
        let k = (self.layer_start.partition_point(|&c| c <= u).max(1) - 1).clamp(lo, hi) as u32;
        let local = u - self.layer_start[k as usize];
        let (along, z) = if k > first && local < self.ramp_3d {
            let x = self.ramp_table.along(local);
            let f = smoothstep(x / self.ramp.max(1e-12));
            let (below, here) = (self.layer_z(k - 1), self.layer_z(k));
            (x, below + f * (here - below))
        } else if k > first {
            (self.ramp + (local - self.ramp_3d), self.layer_z(k))
        } else {
            (local, self.layer_z(k))
        };
        let len = self.contours[self.specs[0].pass.path].length();
        (k, along.clamp(0.0, len), z)
    }
}

/// Whether `b` starts where `a` stops: the same open wall, or the same lone closed contour's
/// next run of layers, back the other way, one layer up.
fn joined(a: &Spec, b: &Spec) -> bool {
    match (a.kind, b.kind) {
        (
            Kind::Spiral {
                last, reversed: ra, ..
            },
            Kind::Spiral {
                first,
                reversed: rb,
                ..
            },
        ) => first == last + 1 && ra != rb,
        (Kind::Wall { reversed: ra }, Kind::Wall { reversed: rb }) => {
            a.pass.path == b.pass.path && b.pass.layer == a.pass.layer + 1 && ra != rb
        }
        _ => false,
    }
}

/// The layer height, when the print is a spiral: one closed contour on every layer, the same
/// one, layers evenly spaced.
fn spiral_height(contours: &[BlendedContour], layers: &[Layer]) -> Option<f64> {
    let first = layers.first()?.contours.first()?.path;
    let lone = layers
        .iter()
        .all(|l| l.contours.len() == 1 && l.contours[0].path == first);
    if !lone || !contours[first].is_closed() {
        return None;
    }
    let h = layers.get(1).map_or(0.0, |l| l.z - layers[0].z);
    let even = layers
        .windows(2)
        .all(|w| ((w[1].z - w[0].z) - h).abs() <= 1e-9 * h.abs().max(1.0));
    (even && (layers.len() == 1 || h > 0.0)).then_some(h)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::types::Contour;

    fn square() -> Contour {
        Contour {
            points: vec![
                Point2::new(0.0, 0.0),
                Point2::new(1.0, 0.0),
                Point2::new(1.0, 1.0),
                Point2::new(0.0, 1.0),
            ],
            closed: true,
        }
    }

    const PLAN: LayerPlan = LayerPlan {
        speed: 0.1,
        ramp: 0.05,
        lead: 0.1,
        lift: 0.02,
    };

    /// `contours` on each of `layers` layers 1 cm apart.
    fn stacked(contours: &[BlendedContour], layers: u32) -> NozzlePath {
        let layers = (0..layers)
            .map(|k| Layer {
                z: 0.01 * (k + 1) as f64,
                contours: (0..contours.len())
                    .map(|i| Placed {
                        path: i,
                        label: i as u32,
                        line: 0,
                    })
                    .collect(),
                reversed: false,
            })
            .collect();
        NozzlePath::new(contours.to_vec(), layers, PLAN)
    }

    #[test]
    fn layers_climb_by_the_layer_height() {
        let b = BlendedContour::new(&square(), 0.0);
        let path = stacked(&[b], 3);
        // The smoothstep climb is a little longer than the straight one.
        let straight = (0.05f64 * 0.05 + 0.01 * 0.01).sqrt();
        let ramp_3d = path.ramp_3d;
        assert!(ramp_3d > straight && ramp_3d < straight * 1.02, "{ramp_3d}");
        assert!((path.length() - (4.0 + 2.0 * (4.0 - 0.05 + ramp_3d))).abs() < 1e-12);
        let pass = path.passes()[0];
        let mid0 = path.at(&pass, 2.0);
        assert_eq!(mid0.layer, 0);
        assert!((mid0.point.z - 0.01).abs() < 1e-15 && mid0.extruding);
        let mid1 = path.at(&pass, 6.0);
        assert!(mid1.layer == 1 && (mid1.point.z - 0.02).abs() < 1e-15);
        let ramp_mid = path.at(&pass, 4.0 + 0.5 * ramp_3d);
        assert!((ramp_mid.point.z - 0.015).abs() < 1e-12);
        // The leads: above the layer, not extruding.
        let before = path.at(&pass, -0.1);
        assert!(!before.extruding && (before.point.z - 0.03).abs() < 1e-12);
        assert_eq!(before.lap, -1);
    }

    #[test]
    fn a_short_contour_shortens_its_own_leads_only() {
        let wall = |x: f64| {
            BlendedContour::new(
                &Contour {
                    points: vec![Point2::new(0.0, 0.0), Point2::new(x, 0.0)],
                    closed: false,
                },
                0.0,
            )
        };
        // A 10 cm wall beside a 1 m one: its leads are half its length; the long wall's are
        // the plan's.
        let path = stacked(&[wall(1.0), wall(0.1)], 1);
        let leads: Vec<(usize, f64)> = path.passes().iter().map(|p| (p.path, p.lead)).collect();
        assert_eq!(leads, [(0, 0.1), (1, 0.05)]);
        // The short wall's lead-in climbs from the hop above it to its layer over its own
        // lead.
        let short = path.passes()[1];
        let before = path.at(&short, -short.lead);
        assert!((before.point.z - 0.03).abs() < 1e-12, "{:?}", before.point);
        assert!((path.at(&short, 0.0).point.z - 0.01).abs() < 1e-12);
    }

    #[test]
    fn open_walls_are_one_pass_per_layer_reversing() {
        let wall = Contour {
            points: vec![Point2::new(0.0, 0.0), Point2::new(2.0, 0.0)],
            closed: false,
        };
        let path = stacked(&[BlendedContour::new(&wall, 0.002)], 2);
        let passes = path.passes();
        assert_eq!(passes.len(), 2);
        let end0 = path.at(&passes[0], passes[0].length + 0.1);
        let start1 = path.at(&passes[1], -0.1);
        // The overshoot of one pass is where the next starts, at rest.
        assert!((end0.point - start1.point).norm() < 1e-12);
        assert!((end0.point.x - 2.1).abs() < 1e-12 && !end0.extruding);
        let late1 = path.at(&passes[1], passes[1].length);
        assert!(late1.point.x.abs() < 1e-12 && (late1.point.z - 0.02).abs() < 1e-15);
    }

    #[test]
    fn contours_are_printed_nearest_first_from_their_nearer_end() {
        let wall = |y: f64| {
            BlendedContour::new(
                &Contour {
                    points: vec![Point2::new(0.0, y), Point2::new(1.0, y)],
                    closed: false,
                },
                0.0,
            )
        };
        // Input order: y = 0, y = 1, y = 0.5. From the end of the first, (1, 0), the middle
        // wall's right end is nearest; from its left end the last wall starts at (0, 1).
        let path = stacked(&[wall(0.0), wall(1.0), wall(0.5)], 2);
        let passes = path.passes();
        let labels: Vec<u32> = passes.iter().map(|p| p.label).collect();
        // Layer 1 starts with the wall layer 0 ended on, coming back along it.
        assert_eq!(labels, [0, 2, 1, 1, 2, 0]);
        let start = |i: usize| path.at(&passes[i], 0.0).point;
        assert!((start(1) - Point3::new(1.0, 0.5, 0.01)).norm() < 1e-12);
        assert!((start(2) - Point3::new(0.0, 1.0, 0.01)).norm() < 1e-12);
        assert!((start(3) - Point3::new(1.0, 1.0, 0.02)).norm() < 1e-12);
        // Only the wall that comes straight back is joined; every other change travels.
        let joined: Vec<bool> = (0..passes.len()).map(|i| path.joined_to_next(i)).collect();
        assert_eq!(joined, [false, false, true, false, false, false]);
        // A travel starts and ends `lift` above the layer; a joined pass climbs from the layer
        // below without rising.
        let end = |i: usize| path.at(&passes[i], passes[i].length + passes[i].lead).point;
        assert!((end(0).z - 0.03).abs() < 1e-12 && (end(2).z - 0.01).abs() < 1e-12);
        assert!((path.at(&passes[3], -passes[3].lead).point.z - 0.01).abs() < 1e-12);
    }

    #[test]
    fn alternating_runs_join_where_they_stop_and_run_back() {
        let b = BlendedContour::new(&square(), 0.0);
        let mut path = stacked(&[b], 3);
        let layers: Vec<Layer> = path
            .layers
            .iter()
            .enumerate()
            .map(|(k, l)| Layer {
                reversed: k == 1,
                ..l.clone()
            })
            .collect();
        path = NozzlePath::new(path.contours.clone(), layers, PLAN);
        let passes = path.passes();
        assert_eq!(passes.len(), 3);
        assert!((0..2).all(|i| path.joined_to_next(i)));
        // Each run is one layer: no ramp, the whole contour.
        assert!(passes.iter().all(|p| (p.length - 4.0).abs() < 1e-12));
        for i in 0..2 {
            let (a, b) = (&passes[i], &passes[i + 1]);
            let end = path.at(a, a.length + a.lead);
            let start = path.at(b, -b.lead);
            assert!(
                (end.point - start.point).norm() < 1e-12,
                "{end:?} {start:?}"
            );
            assert!(end.lap == start.lap && (end.s - start.s).abs() < 1e-12);
        }
        // The reversed layer runs clockwise, continuously, the laps counting down.
        let p = &passes[1];
        let n = 4000;
        let mut last = path.at(p, -p.lead);
        for j in 1..=n {
            let a = -p.lead + (p.length + 2.0 * p.lead) * j as f64 / n as f64;
            let st = path.at(p, a);
            let step = (st.point - last.point).norm();
            assert!(step < 2e-3, "{a}: {step} {last:?} {st:?}");
            last = st;
        }
        let mid = path.at(p, 0.5);
        assert!(
            (mid.point - Point3::new(0.0, 0.5, 0.02)).norm() < 1e-12,
            "{mid:?}"
        );
        assert_eq!((path.at(p, -0.05).lap, mid.lap, last.lap), (1, 0, -1));
    }
}
