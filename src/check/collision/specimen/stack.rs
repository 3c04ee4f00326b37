//! Stacking a run onto the boxes of the layers under it when the runs of the layers do not
//! line up: on a curved wall each run ends where its bend runs out, which depends on where the
//! layer's samples fall, so the exact merge (same line, ends within 2 mm) does not apply, and
//! without stacking every layer would add its own boxes to every body's near list.

use parry3d_f64::bounding_volume::BoundingVolume;

use super::{BeadBox, LINE_TOLERANCE, Specimen, box_in_frame, merge_change};

/// A point's coordinates in a box's frame: along its line, and across it to the left.
fn in_frame(b: &BeadBox, p: [f64; 2]) -> [f64; 2] {
    let d = [p[0] - b.frame[0], p[1] - b.frame[1]];
    [
        d[0] * b.dir[0] + d[1] * b.dir[1],
        b.dir[0] * d[1] - b.dir[1] * d[0],
    ]
}

/// The largest `t` in `[0, 1]` such that the beads from `p` to `p + t (q − p)`, each within
/// `h` of its tip, stay inside the limit of `b`; `None` when the bead at `p` does not.
fn reach(b: &BeadBox, p: [f64; 2], q: [f64; 2], h: f64) -> Option<f64> {
    let (a, e) = (in_frame(b, p), in_frame(b, q));
    let l = b.limit;
    // Each bound as `c0 + c1 t <= 0`.
    let bounds = [
        (l[0] + h - a[0], a[0] - e[0]),
        (a[0] + h - l[1], e[0] - a[0]),
        (l[2] + h - a[1], a[1] - e[1]),
        (a[1] + h - l[3], e[1] - a[1]),
    ];
    let mut t: f64 = 1.0;
    for (c0, c1) in bounds {
        if c0 > 0.0 {
            return None;
        }
        if c1 > 0.0 {
            t = t.min(-c0 / c1);
        }
    }
    Some(t)
}

/// `extent` grown to hold the bead within `h` of the point `x` (in the frame).
fn hold(extent: &mut [f64; 4], x: [f64; 2], h: f64) {
    extent[0] = extent[0].min(x[0] - h);
    extent[1] = extent[1].max(x[0] + h);
    extent[2] = extent[2].min(x[1] - h);
    extent[3] = extent[3].max(x[1] + h);
}

impl Specimen {
    /// Lays the closed run `new` (its tips in `self.tips`) on the boxes under it, each grown
    /// within its limit, and returns whether all of its bead found a place; if not, nothing
    /// changed.
    ///
    /// The bead from tip `p` to tip `q` lies within half a bead width `h` of the segment, so in
    /// any box's frame it lies inside the rectangle of the two tips' coordinates widened by
    /// `h`: a box grown to hold that rectangle holds that bead. A segment that leaves a box's
    /// limit is cut where it does, and the rest is laid on another box (each box's limit meets
    /// a segment in one interval, so a segment takes at most one piece per box). A grown box
    /// holds every bead laid on it and exceeds them at most by what the box it started from did
    /// and its limit: [`super::STACK_TOLERANCE`] at each side, [`super::MERGE_TOLERANCE`] at
    /// each end. Only a run of one layer is laid, on boxes of layers under it, of its layer
    /// alone, or already split at its layer, so that [`BeadBox::below`] still clips the box to
    /// the layers under the nozzle's.
    pub(super) fn stack_tolerantly(&mut self, new: &BeadBox) -> bool {
        let (h, layer) = (self.half_width, new.layers.0);
        if new.layers.1 != layer || self.tips.len() < 2 {
            return false;
        }
        // Loosened: a layer's bottom, its tip height less the layer height, may lie an ulp
        // above the top of the layer under it.
        let region = new.aabb.loosened(LINE_TOLERANCE);
        let under: Vec<usize> = self
            .bvh
            .intersect_aabb(&region)
            .map(|i| i as usize)
            .filter(|&i| {
                let old = &self.boxes[i];
                let stackable = old.layers.1 < layer
                    || old.layers == (layer, layer)
                    || old.split.is_some_and(|(first, _)| first == layer);
                stackable
                    && new.z.0 <= old.z.1 + LINE_TOLERANCE
                    && new.z.1 >= old.z.0 - LINE_TOLERANCE
            })
            .collect();
        if under.is_empty() {
            return false;
        }
        let mut grown: Vec<Option<[f64; 4]>> = vec![None; under.len()];
        let mut current = 0;
        for w in self.tips.windows(2) {
            let (mut p, q) = (w[0], w[1]);
            for _ in 0..under.len() {
                // The box that takes most of the rest of the segment; on a tie, the one it is on
                // (so where that one takes all of it, no other is asked).
                let mut best = reach(&self.boxes[under[current]], p, q, h).map(|t| (current, t));
                if best.is_none_or(|(_, t)| t < 1.0) {
                    for (k, &i) in under.iter().enumerate() {
                        if let Some(t) = reach(&self.boxes[i], p, q, h)
                            && best.is_none_or(|(_, b)| t > b)
                        {
                            best = Some((k, t));
                        }
                    }
                }
                let Some((k, t)) = best else { return false };
                let m = if t >= 1.0 {
                    q
                } else {
                    [p[0] + (q[0] - p[0]) * t, p[1] + (q[1] - p[1]) * t]
                };
                if m == p && m != q {
                    return false;
                }
                let b = &self.boxes[under[k]];
                let extent = grown[k].get_or_insert(b.extent);
                hold(extent, in_frame(b, p), h);
                hold(extent, in_frame(b, m), h);
                current = k;
                p = m;
                if m == q {
                    break;
                }
            }
            if p != q {
                return false;
            }
        }
        for (k, extent) in grown.into_iter().enumerate() {
            let Some(extent) = extent else { continue };
            let i = under[k];
            let old = &self.boxes[i];
            let z = (old.z.0.min(new.z.0), old.z.1.max(new.z.1));
            let layers = (old.layers.0.min(layer), old.layers.1.max(layer));
            let split = if old.layers.1 < layer {
                Some((layer, old.z.1))
            } else {
                old.split
            };
            let mut b = box_in_frame(old.frame, (old.dir, old.pose.rotation), extent, z, layers);
            b.split = split;
            b.frame = old.frame;
            b.extent = extent;
            b.limit = old.limit;
            b.widened = true;
            self.boxes[i] = b;
            // Grows the leaf (the grown AABB contains the old one) and its ancestors.
            self.bvh.insert(self.boxes[i].aabb, i as u32);
            self.log.push(i as u32);
            self.changed = merge_change(self.changed, self.boxes[i].aabb, layers);
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::Point3;

    use super::super::tests::{BEAD, LAYER, printed};
    use super::super::{BEND_TOLERANCE, STACK_TOLERANCE};
    use super::*;

    /// A round column of radius `r`, one loop a layer, its tips `step` m apart, each layer's
    /// first tip turned by a different angle (the seam and the samples fall elsewhere).
    fn column(r: f64, step: f64, layers: u32) -> Vec<Vec<Point3<f64>>> {
        let n = (std::f64::consts::TAU * r / step).round() as usize;
        (0..layers)
            .map(|k| {
                let phase = 0.37 * k as f64;
                let z = (k + 1) as f64 * LAYER;
                (0..=n)
                    .map(|i| {
                        let a = phase + std::f64::consts::TAU * i as f64 / n as f64;
                        Point3::new(r * a.cos(), r * a.sin(), z)
                    })
                    .collect()
            })
            .collect()
    }

    #[test]
    fn a_round_columns_layers_stack_on_the_first() {
        for step in [3e-3, 1e-3] {
            let one = printed(&column(0.5, step, 1)).box_count();
            let many = printed(&column(0.5, step, 30)).box_count();
            // 30 layers take a few boxes more than one (149 and 150 at 3 mm), not 30 times
            // as many.
            assert!(
                many <= one + 10,
                "step {step}: {one} boxes for one layer, {many} for 30"
            );
        }
    }

    #[test]
    fn stacked_boxes_hold_their_beads_and_stay_within_the_tolerance() {
        let layers = column(0.5, 3e-3, 12);
        let s = printed(&layers);
        let boxes: Vec<&BeadBox> = s.boxes().collect();
        let inside = |b: &BeadBox, p: &Point3<f64>| {
            let l = b
                .pose
                .inverse_transform_point(crate::geometry::convert::point_to_vec(p));
            let e = b.shape.half_extents;
            l.x.abs() <= e.x + 1e-12 && l.y.abs() <= e.y + 1e-12 && l.z.abs() <= e.z + 1e-12
        };
        // Every point of every bead, sampled along and across each segment and at its top
        // and bottom, is in some box; a segment may be cut between two boxes.
        for (k, tips) in layers.iter().enumerate() {
            for (i, w) in tips.windows(2).enumerate() {
                let d = (w[1] - w[0]).xy().normalize();
                let n = nalgebra::Vector3::new(-d.y, d.x, 0.0) * (0.5 * BEAD);
                for f in 0..=20 {
                    let c = w[0] + (w[1] - w[0]) * (f as f64 / 20.0);
                    for across in [-1.0, 0.0, 1.0] {
                        for down in [0.0, LAYER] {
                            let p = c + n * across - nalgebra::Vector3::z() * down;
                            assert!(
                                boxes.iter().any(|b| inside(b, &p)),
                                "layer {k}, segment {i}: {p} is in no box"
                            );
                        }
                    }
                }
            }
        }
        // No box is wider than a bead, its bend and the stacking tolerance on each side.
        for b in &boxes {
            let e = b.shape.half_extents;
            assert!(
                e.y <= 0.5 * (BEAD + BEND_TOLERANCE) + STACK_TOLERANCE + 1e-12,
                "{e:?}"
            );
        }
    }

    #[test]
    fn what_the_nozzle_sees_below_a_layer_holds_every_bead_under_it() {
        // Each view `below(l)` (the nozzle printing layer `l`, or on the ramp out of `l − 1`
        // into `l + 1`) holds every point of every bead of the layers under `l`; a stacked box
        // seen from a layer under its split is clipped to the split, not kept whole.
        let layers = column(0.5, 3e-3, 6);
        let s = printed(&layers);
        let mut clipped = 0;
        for l in 1..=layers.len() as u32 {
            let views: Vec<BeadBox> = s
                .boxes()
                .filter_map(|b| b.below(l))
                .map(|b| b.into_owned())
                .collect();
            for b in s.boxes() {
                if let (Some((first, _)), Some(v)) = (b.split, b.below(l))
                    && first > l
                {
                    assert!(v.aabb.maxs.z < b.aabb.maxs.z, "{:?} at {l}", b.layers);
                    clipped += 1;
                }
            }
            for tips in &layers[..l as usize] {
                for w in tips.windows(2) {
                    let d = (w[1] - w[0]).xy().normalize();
                    let n = nalgebra::Vector3::new(-d.y, d.x, 0.0) * (0.5 * BEAD);
                    for f in 0..=4 {
                        let c = w[0] + (w[1] - w[0]) * (f as f64 / 4.0);
                        for across in [-1.0, 1.0] {
                            for down in [0.0, LAYER] {
                                let p = c + n * across - nalgebra::Vector3::z() * down;
                                let l_inside = |b: &BeadBox| {
                                    let q = b.pose.inverse_transform_point(
                                        crate::geometry::convert::point_to_vec(&p),
                                    );
                                    let e = b.shape.half_extents;
                                    q.x.abs() <= e.x + 1e-12
                                        && q.y.abs() <= e.y + 1e-12
                                        && q.z.abs() <= e.z + 1e-12
                                };
                                assert!(views.iter().any(l_inside), "below({l}): {p} unseen");
                            }
                        }
                    }
                }
            }
        }
        assert!(clipped > 0, "no stacked box was seen from under its split");
    }
}
