//! The exact queries: a pair of bodies, a body and the floor, a body and the specimen. A body
//! is measured by its parts (a mesh's convex pieces, or its one shape).

use parry3d_f64::bounding_volume::{Aabb, BoundingVolume};
use parry3d_f64::math::{Pose, Vector};
use parry3d_f64::query;
use parry3d_f64::shape::Shape;

use super::bounds::{aabb_gap, obb_gap, upright_box_gap, upright_cylinder_box};
use super::{CollisionChecker, Hit, Placed, Query, Which};
use crate::check::collision::specimen::BeadBox;
use crate::robot::{Node, Part, Side};

/// parry's contact of two convex shapes, looking up to `cutoff`: `None` when farther.
fn contact(pa: &Pose, sa: &dyn Shape, pb: &Pose, sb: &dyn Shape, cutoff: f64) -> Option<Hit> {
    match query::contact(pa, sa, pb, sb, cutoff) {
        Ok(Some(c)) => Some(Hit {
            d: c.dist,
            point: {
                let m = (c.point1 + c.point2) * 0.5;
                [m.x, m.y, m.z]
            },
            layers: None,
        }),
        Ok(None) => None,
        // Every shape built is convex and supported; never let an unsupported pair pass
        // silently.
        Err(_) => Some(Hit {
            d: f64::NEG_INFINITY,
            point: [pa.translation.x, pa.translation.y, pa.translation.z],
            layers: None,
        }),
    }
}

/// What a body is measured against: another body's parts, or one shape with its bounding
/// sphere (centre in the shape's frame, radius).
#[derive(Clone, Copy)]
pub(super) enum Other<'a> {
    Parts(&'a [Part], &'a [Node]),
    One(&'a dyn Shape, (Vector, f64)),
}

impl<'a> Other<'a> {
    /// Node `j`: sphere centre, radius, children, leaf shape.
    fn node(&self, j: u32) -> (Vector, f64, Option<(u32, u32)>, &'a dyn Shape) {
        match *self {
            Other::Parts(parts, nodes) => {
                let n = &nodes[j as usize];
                (
                    n.centre,
                    n.radius,
                    n.children,
                    parts[n.part as usize].shape.as_ref(),
                )
            }
            Other::One(s, (c, r)) => (c, r, None, s),
        }
    }
}

/// The deepest pending pairs of a query between two trees of parts: each pair popped pushes at
/// most two, and a tree of a thousand parts is a dozen deep.
const STACK: usize = 128;

/// The nearest contact between a body given by its parts (`a`, `nodes`) and `b`, looking up to
/// `cutoff`: a walk down both trees of bounding spheres, nearer pairs first, that skips every
/// pair of nodes whose spheres are farther apart than the nearest distance found so far.
pub(super) fn parts_contact(
    pa: &Pose,
    a: (&[Part], &[Node]),
    pb: &Pose,
    b: Other,
    cutoff: f64,
) -> Option<Hit> {
    let ta = Other::Parts(a.0, a.1);
    let gap = |i: u32, j: u32| {
        let (ci, ri, ..) = ta.node(i);
        let (cj, rj, ..) = b.node(j);
        (*pa * ci - *pb * cj).length() - ri - rj
    };
    let mut stack = [(0u32, 0u32); STACK];
    let mut len = 1;
    let mut best: Option<Hit> = None;
    while len > 0 {
        len -= 1;
        let (i, j) = stack[len];
        let within = best.map_or(cutoff, |h| h.d);
        if gap(i, j) > within {
            continue;
        }
        let (_, ri, ki, si) = ta.node(i);
        let (_, rj, kj, sj) = b.node(j);
        let pairs = match (ki, kj) {
            (None, None) => {
                if let Some(h) = contact(pa, si, pb, sj, within)
                    && best.is_none_or(|x| h.d < x.d)
                {
                    best = Some(h);
                }
                continue;
            }
            (Some((l, r)), None) => [(l, j), (r, j)],
            (None, Some((l, r))) => [(i, l), (i, r)],
            (Some((l, r)), Some(_)) if ri >= rj => [(l, j), (r, j)],
            (Some(_), Some((l, r))) => [(i, l), (i, r)],
        };
        // The nearer pair is popped first.
        let [near, far] = if gap(pairs[0].0, pairs[0].1) <= gap(pairs[1].0, pairs[1].1) {
            pairs
        } else {
            [pairs[1], pairs[0]]
        };
        if len + 2 > STACK {
            // Never for the trees built here; measured whole rather than missed.
            return contact(pa, ta.node(i).3, pb, sj, cutoff).or(best);
        }
        stack[len] = far;
        stack[len + 1] = near;
        len += 2;
    }
    best
}

impl CollisionChecker<'_> {
    /// Exact query of `q` on the bodies placed in `at`, looking up to `cutoff`. `Ok` is the
    /// exact clearance; `Err(lb)` a lower bound when it is at least `must` (no need to know
    /// better): specimen boxes whose AABB gap already clears `must` are not measured.
    pub(super) fn exact(
        &mut self,
        q: Query,
        at: Which,
        cutoff: f64,
        must: f64,
    ) -> Result<Hit, f64> {
        self.clearances.exact_queries += 1;
        let placed = match at {
            Which::Cur => &self.cur,
            Which::Prev => &self.prev,
            Which::Scratch => &self.scratch,
        };
        let bodies = &self.model.bodies;
        match q {
            Query::Pair(k) => {
                let p = self.model.pairs[k];
                let (pa, pb) = (&placed.poses[p.a], &placed.poses[p.b]);
                let (ba, bb) = (&bodies[p.a], &bodies[p.b]);
                let other = Other::Parts(&bb.parts, &bb.tree);
                parts_contact(pa, (&ba.parts, &ba.tree), pb, other, cutoff).ok_or(cutoff)
            }
            Query::Floor(b) => {
                self.clearances.exact_queries -= 1; // analytic, not a parry query
                let a = &placed.aabbs[b];
                let c = a.center();
                Some(Hit {
                    d: self.mount.floor_gap(
                        a,
                        &placed.poses[b],
                        self.halves[b],
                        placed.floor_plane,
                    ),
                    point: [c.x, c.y, 0.0],
                    layers: None,
                })
                .filter(|h| h.d <= cutoff)
                .ok_or(cutoff)
            }
            Query::Specimen(b) => self.exact_specimen(b, at, cutoff, must),
        }
    }

    /// [`CollisionChecker::exact`] of body `b` against the specimen.
    ///
    /// Over 100 lines, as one: the `measure` closure borrows the placed bodies and the running
    /// best and lower bound, which both walks below (every box near, or the body's near list)
    /// share; apart, each would take seven arguments.
    fn exact_specimen(&mut self, b: usize, at: Which, cutoff: f64, must: f64) -> Result<Hit, f64> {
        let placed: &Placed = match at {
            Which::Cur => &self.cur,
            Which::Prev => &self.prev,
            Which::Scratch => &self.scratch,
        };
        let bodies = &self.model.bodies;

        let region = {
            let a = &placed.aabbs[b];
            let e = parry3d_f64::math::Vector::splat(cutoff.max(0.0));
            Aabb::new(a.mins - e, a.maxs + e)
        };
        let mut best: Option<Hit> = None;
        // Lower bound from the boxes not measured (their AABB gap).
        let mut rest = cutoff;
        let within = |best: &Option<Hit>| best.map_or(cutoff, |x| x.d.min(cutoff));
        let cylinder = bodies[b].cylinder.as_ref();
        // One box: measured only when it may be nearer than the nearest so far, and
        // nearer than what must be known. Returns a lower bound on its distance.
        let measure = |bead: &BeadBox, best: &mut Option<Hit>, rest: &mut f64| -> f64 {
            let within = within(best);
            let mut gap = aabb_gap(&placed.aabbs[b], &bead.aabb);
            if gap > within {
                return gap;
            }
            if gap < must {
                let (pa, ha) = (&placed.poses[b], self.halves[b]);
                let (pb, hb) = (&bead.pose, bead.shape.half_extents);
                gap = gap.max(obb_gap(pa, ha, pb, hb));
                if gap < must
                    && let Some(g) = upright_box_gap(pa, ha, pb, hb)
                {
                    gap = gap.max(g);
                }
                if gap > within {
                    return gap;
                }
            }
            if gap >= must {
                *rest = rest.min(gap);
                return gap;
            }
            let upright = cylinder.and_then(|c| {
                upright_cylinder_box(&placed.poses[b], c, &bead.pose, bead.shape.half_extents)
            });
            let hit = match upright {
                Some((d, _)) if d > within => None,
                Some((d, point)) => Some(Hit {
                    d,
                    point,
                    layers: None,
                }),
                None => {
                    let sphere = (Vector::ZERO, bead.shape.half_extents.length());
                    let bead_shape = Other::One(&bead.shape, sphere);
                    let body = (&bodies[b].parts[..], &bodies[b].tree[..]);
                    parts_contact(&placed.poses[b], body, &bead.pose, bead_shape, within)
                }
            };
            match hit {
                Some(mut h) => {
                    let d = h.d;
                    if best.is_none_or(|x| h.d < x.d) {
                        h.layers = Some(bead.layers);
                        *best = Some(h);
                    }
                    d
                }
                // Farther than it looked.
                None => within,
            }
        };
        if bodies[b].side == Side::Nozzle || !matches!(at, Which::Cur) {
            let nozzle = bodies[b].side == Side::Nozzle;
            for bead in self.specimen.near(&region) {
                // The nozzle is held off the layers under its own; it rides on its own.
                let bead = if nozzle {
                    match bead.below(self.layer) {
                        Some(b) => b,
                        None => continue,
                    }
                } else {
                    std::borrow::Cow::Borrowed(bead)
                };
                measure(&bead, &mut best, &mut rest);
            }
        } else {
            // The closed boxes from the body's list, measured again only where their
            // bound no longer clears what must be known; then the open run's box.
            let near = &mut self.near[b];
            let body_aabb = &placed.aabbs[b];
            near.prepare(&self.specimen, body_aabb, cutoff, |a| {
                aabb_gap(body_aabb, a)
            });
            let specimen = &self.specimen;
            let left = near.measure_due(must, |index, bound| {
                measure(specimen.closed(index), &mut best, &mut rest).max(bound)
            });
            // Every box left clears what must be known.
            rest = rest.min(left);
            if let Some(open) = self.specimen.open().filter(|o| o.aabb.intersects(&region)) {
                measure(open, &mut best, &mut rest);
            }
        }
        match best {
            Some(h) if h.d <= rest => Ok(h),
            Some(h) => Err(h.d.min(rest)),
            None => Err(rest),
        }
    }
}
