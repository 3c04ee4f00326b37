//! The exact queries: a pair of bodies, a body and the floor, a body and the specimen. A body
//! is measured by its parts (a mesh's convex pieces, or its one shape).

use parry3d_f64::bounding_volume::{Aabb, BoundingVolume};
use parry3d_f64::math::{Pose, Vector};
use parry3d_f64::query;
use parry3d_f64::query::details::contact_support_map_support_map;
use parry3d_f64::shape::{HalfSpace, Shape, SupportMap};

use super::bounds::{aabb_gap, obb_gap, upright_box_gap, upright_cylinder_box};
use super::{CollisionChecker, Hit, Placed, Query, Which};
use crate::check::collision::specimen::BeadBox;
use crate::robot::hull::Hull;
use crate::robot::{Node, Part, PartShape, Side};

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
        Err(_) => Some(unmeasured(pa)),
    }
}

/// What a pair that cannot be measured reports: a collision at `a`'s origin, so it never
/// passes silently.
fn unmeasured(pa: &Pose) -> Hit {
    Hit {
        d: f64::NEG_INFINITY,
        point: [pa.translation.x, pa.translation.y, pa.translation.z],
        layers: None,
    }
}

/// What a body is measured against: another body's parts, or one shape with its bounding
/// sphere (centre in the shape's frame, radius) and box (centre, half extents).
#[derive(Clone, Copy)]
pub(super) enum Other<'a> {
    Parts(&'a [Part], &'a [Node]),
    One(&'a dyn Shape, (Vector, f64), (Vector, Vector)),
}

/// A leaf: a shape, or a mesh piece's vertices for its support function.
#[derive(Clone, Copy)]
enum Leaf<'a> {
    Shape(&'a dyn Shape),
    Hull(&'a Hull),
}

impl<'a> Leaf<'a> {
    /// The leaf's support point in `dir` (its own frame).
    #[inline]
    fn support(&self, dir: Vector) -> Option<Vector> {
        match self {
            Leaf::Hull(h) => Some(h.local_support_point(dir)),
            Leaf::Shape(s) => Some(s.as_support_map()?.local_support_point(dir)),
        }
    }

    /// The leaf as a parry shape, for the pairs only parry's dispatcher measures.
    fn shape(&self) -> Option<&'a dyn Shape> {
        match *self {
            Leaf::Hull(h) => h.polyhedron(),
            Leaf::Shape(s) => Some(s),
        }
    }
}

/// A node of either side: its bounds (see [`Node`]), children and leaf.
#[derive(Clone, Copy)]
struct View<'a> {
    centre: Vector,
    radius: f64,
    middle: Vector,
    half: Vector,
    children: Option<(u32, u32)>,
    leaf: Leaf<'a>,
}

impl<'a> Other<'a> {
    /// Node `j`.
    #[inline]
    fn node(&self, j: u32) -> View<'a> {
        match *self {
            Other::Parts(parts, nodes) => {
                let n = &nodes[j as usize];
                let part = &parts[n.part as usize];
                View {
                    centre: n.centre,
                    radius: n.radius,
                    middle: n.middle,
                    half: n.half,
                    children: n.children,
                    leaf: match &part.shape {
                        PartShape::Primitive(s) => Leaf::Shape(s.as_ref()),
                        PartShape::Piece(h) => Leaf::Hull(h),
                    },
                }
            }
            Other::One(shape, (centre, radius), (middle, half)) => View {
                centre,
                radius,
                middle,
                half,
                children: None,
                leaf: Leaf::Shape(shape),
            },
        }
    }

    /// Whether `j` is a node of this side.
    fn has(&self, j: u32) -> bool {
        match self {
            Other::Parts(_, nodes) => (j as usize) < nodes.len(),
            Other::One(..) => j == 0,
        }
    }
}

/// `b`'s frame seen from `a`'s, for the gaps between nodes: the pose, `b`'s axes, and the
/// absolute values of their coordinates (`abs[k][m]`: coordinate `k` of axis `m`).
struct Relative {
    pos12: Pose,
    axes: [Vector; 3],
    abs: [[f64; 3]; 3],
}

impl Relative {
    fn new(pa: &Pose, pb: &Pose) -> Relative {
        // As parry's `contact` takes it, so that the pieces' contacts are parry's to the bit.
        let pos12 = pa.inv_mul(pb);
        let axes = [
            pos12.rotation * Vector::X,
            pos12.rotation * Vector::Y,
            pos12.rotation * Vector::Z,
        ];
        let abs = std::array::from_fn(|k| std::array::from_fn(|m| axes[m][k].abs()));
        Relative { pos12, axes, abs }
    }

    /// `pos12 * p` by the rotation's matrix, cheaper than its quaternion (a bound needs no more
    /// than rounding agreement).
    #[inline]
    fn to_a(&self, p: Vector) -> Vector {
        self.pos12.translation + self.axes[0] * p.x + self.axes[1] * p.y + self.axes[2] * p.z
    }

    /// `v`, a direction in `a`'s frame, in `b`'s: by the transpose of the rotation.
    #[inline]
    fn to_b(&self, v: Vector) -> Vector {
        Vector::new(
            v.dot(self.axes[0]),
            v.dot(self.axes[1]),
            v.dot(self.axes[2]),
        )
    }

    /// A lower bound on the distance between two leaves, by their support points along the
    /// line from `x`'s sphere centre to `y`'s box: no point of `y` is nearer to `x` along it than
    /// `y`'s support point towards `x`, none of `x` farther than `x`'s towards `y`. The gap of
    /// [`Relative::gap`] bounds the leaves' boxes; this bounds the pieces themselves, for two
    /// support points, far less than the several GJK asks before it gives up on a pair (as it
    /// does on most pairs it is asked about). `None` when a leaf has no support map or the
    /// centres meet.
    #[inline]
    fn support_gap(&self, x: &View, y: &View) -> Option<f64> {
        // Towards the point of `y`'s box nearest to `x`'s centre (a bead's box is long: its
        // centre may lie far off the part near `x`), or its centre when `x`'s is inside.
        let c = self.to_b(x.centre - self.pos12.translation);
        let q = c.clamp(y.middle - y.half, y.middle + y.half);
        let towards = if q == c { y.centre } else { q };
        let n = (self.to_a(towards) - x.centre).try_normalize()?;
        let pa = x.leaf.support(n)?;
        let pb = self.to_a(y.leaf.support(self.to_b(-n))?);
        Some(n.dot(pb) - n.dot(pa))
    }

    /// A lower bound on the distance between anything in node `x` (of `a`) and anything in
    /// node `y` (of `b`): the larger of the spheres' gap and the boxes' separation along the
    /// six face normals (as `bounds::obb_gap`).
    #[inline]
    fn gap(&self, x: &View, y: &View) -> f64 {
        let sphere = (x.centre - self.to_a(y.centre)).length() - x.radius - y.radius;
        let t = self.to_a(y.middle) - x.middle;
        let (ha, hb) = (x.half, y.half);
        let mut sep = sphere;
        for k in 0..3 {
            let r = &self.abs[k];
            let along_a = t[k].abs() - ha[k] - (r[0] * hb.x + r[1] * hb.y + r[2] * hb.z);
            let along_b = t.dot(self.axes[k]).abs()
                - hb[k]
                - (self.abs[0][k] * ha.x + self.abs[1][k] * ha.y + self.abs[2][k] * ha.z);
            sep = sep.max(along_a).max(along_b);
        }
        sep
    }
}

/// A shape parry's dispatcher hands to its support-map contact (neither a ball nor a half
/// space, which it treats apart).
fn support_map(s: &dyn Shape) -> Option<&dyn SupportMap> {
    if s.as_ball().is_some() || s.as_shape::<HalfSpace>().is_some() {
        None
    } else {
        s.as_support_map()
    }
}

/// The contact of two leaves, `pos12` being `pa⁻¹·pb` once for the whole query: what
/// [`contact`] gives, bit for bit, with a mesh piece's support taken on its [`Hull`] and the
/// common case (two pieces) without dynamic dispatch.
fn leaf_contact(
    pos12: &Pose,
    (pa, a): (&Pose, Leaf),
    (pb, b): (&Pose, Leaf),
    cutoff: f64,
) -> Option<Hit> {
    let by_parry = || match (a.shape(), b.shape()) {
        (Some(sa), Some(sb)) => contact(pa, sa, pb, sb, cutoff),
        _ => Some(unmeasured(pa)),
    };
    let c = match (a, b) {
        (Leaf::Hull(ha), Leaf::Hull(hb)) => contact_support_map_support_map(pos12, ha, hb, cutoff),
        (Leaf::Hull(ha), Leaf::Shape(sb)) => match support_map(sb) {
            Some(sb) => contact_support_map_support_map(pos12, ha, sb, cutoff),
            None => return by_parry(),
        },
        (Leaf::Shape(sa), Leaf::Hull(hb)) => match support_map(sa) {
            Some(sa) => contact_support_map_support_map(pos12, sa, hb, cutoff),
            None => return by_parry(),
        },
        (Leaf::Shape(sa), Leaf::Shape(sb)) => return contact(pa, sa, pb, sb, cutoff),
    };
    c.map(|mut c| {
        c.transform_by_mut(pa, pb);
        let m = (c.point1 + c.point2) * 0.5;
        Hit {
            d: c.dist,
            point: [m.x, m.y, m.z],
            layers: None,
        }
    })
}

/// The deepest pending pairs of a query between two trees of parts: each pair popped pushes at
/// most two, and a tree of a thousand parts is a dozen deep.
const STACK: usize = 128;

/// How much farther than the nearest so far a leaf pair's [`Relative::support_gap`] must be
/// for its exact contact to be skipped, m: far above rounding and GJK's own tolerance, so a
/// pair skipped is one whose contact would not have been kept.
const LEAF_MARGIN: f64 = 1e-6;

/// No leaf pair remembered (see [`parts_contact`]'s `seed`).
pub(super) const NO_SEED: (u32, u32) = (u32::MAX, u32::MAX);

/// The nearest contact between a body given by its parts (`a`, `nodes`) and `b`, looking up to
/// `cutoff`: a walk down both trees of bounding spheres, nearer pairs first, that skips every
/// pair of nodes whose spheres are farther apart than the nearest distance found so far.
///
/// `seed`, when given, is the pair of leaves (tree nodes) nearest at the last query of these
/// two bodies: measured first, it gives the walk a near distance to prune by from the start
/// (the bodies move little between queries), and it is set to this query's nearest pair. The
/// result is the minimum over the same pieces, whichever order they are measured in.
///
/// The spheres' gaps are taken in `a`'s frame (one transform each), kept on the stack with
/// their pair, and the pieces' contacts given the one relative pose.
pub(super) fn parts_contact(
    pa: &Pose,
    a: (&[Part], &[Node]),
    pb: &Pose,
    b: Other,
    cutoff: f64,
    seed: Option<&mut (u32, u32)>,
) -> Option<Hit> {
    let ta = Other::Parts(a.0, a.1);
    let rel = Relative::new(pa, pb);
    let pos12 = &rel.pos12;
    let mut best: Option<Hit> = None;
    let mut nearest = NO_SEED;
    let seeded = seed
        .as_deref()
        .copied()
        .filter(|&(i, j)| ta.has(i) && b.has(j));
    if let Some((i, j)) = seeded {
        let (x, y) = (ta.node(i), b.node(j));
        if x.children.is_none() && y.children.is_none() && rel.gap(&x, &y) <= cutoff {
            best = leaf_contact(pos12, (pa, x.leaf), (pb, y.leaf), cutoff);
            nearest = (i, j);
        }
    }
    let mut stack = [(0u32, 0u32, 0.0f64); STACK];
    stack[0] = (0, 0, rel.gap(&ta.node(0), &b.node(0)));
    let mut len = 1;
    // Pairs past the stack's depth (never for the trees built here), so that none is missed.
    let mut spill: Vec<(u32, u32, f64)> = Vec::new();
    loop {
        let (i, j, g) = if len > 0 {
            len -= 1;
            stack[len]
        } else if let Some(p) = spill.pop() {
            p
        } else {
            break;
        };
        let within = best.map_or(cutoff, |h| h.d);
        if g > within {
            continue;
        }
        let (x, y) = (ta.node(i), b.node(j));
        let pairs = match (x.children, y.children) {
            (None, None) => {
                if Some((i, j)) != seeded
                    && rel
                        .support_gap(&x, &y)
                        .is_none_or(|g| g <= within + LEAF_MARGIN)
                    && let Some(h) = leaf_contact(pos12, (pa, x.leaf), (pb, y.leaf), within)
                    && best.is_none_or(|x| h.d < x.d)
                {
                    best = Some(h);
                    nearest = (i, j);
                }
                continue;
            }
            (Some((l, r)), None) => [(l, j), (r, j)],
            (None, Some((l, r))) => [(i, l), (i, r)],
            (Some((l, r)), Some(_)) if x.radius >= y.radius => [(l, j), (r, j)],
            (Some(_), Some((l, r))) => [(i, l), (i, r)],
        };
        let gap = |(i, j): (u32, u32)| rel.gap(&ta.node(i), &b.node(j));
        let (g0, g1) = (gap(pairs[0]), gap(pairs[1]));
        // The nearer pair is popped first.
        let [near, far] = if g0 <= g1 {
            [(pairs[0], g0), (pairs[1], g1)]
        } else {
            [(pairs[1], g1), (pairs[0], g0)]
        };
        if len + 2 > STACK {
            spill.extend([(far.0.0, far.0.1, far.1), (near.0.0, near.0.1, near.1)]);
            continue;
        }
        stack[len] = (far.0.0, far.0.1, far.1);
        stack[len + 1] = (near.0.0, near.0.1, near.1);
        len += 2;
    }
    if let (Some(seed), Some(_)) = (seed, best) {
        *seed = nearest;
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
                let seed = Some(&mut self.seeds[k]);
                parts_contact(pa, (&ba.parts, &ba.tree), pb, other, cutoff, seed).ok_or(cutoff)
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
        // The body's piece nearest the last box measured, measured first against the next.
        let seed = std::cell::Cell::new(self.spec_seeds[b]);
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
                    let h = bead.shape.half_extents;
                    let bead_shape =
                        Other::One(&bead.shape, (Vector::ZERO, h.length()), (Vector::ZERO, h));
                    let body = (&bodies[b].parts[..], &bodies[b].tree[..]);
                    let mut s = seed.get();
                    let hit = parts_contact(
                        &placed.poses[b],
                        body,
                        &bead.pose,
                        bead_shape,
                        within,
                        Some(&mut s),
                    );
                    seed.set(s);
                    hit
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
        self.spec_seeds[b] = seed.get();
        match best {
            Some(h) if h.d <= rest => Ok(h),
            Some(h) => Err(h.d.min(rest)),
            None => Err(rest),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use parry3d_f64::shape::{Ball, ConvexPolyhedron};

    /// A mesh piece against a ball, which only parry's dispatcher measures: the piece's
    /// polyhedron, built when first asked for, gives parry's contact of the polyhedron of the
    /// same vertices, bit for bit, near, touching and overlapping.
    #[test]
    fn a_piece_and_a_ball_are_measured_as_parry_measures_the_polyhedron() {
        let corners: Vec<Vector> = (0..8)
            .map(|k| {
                Vector::new(
                    if k & 1 == 0 { -0.1 } else { 0.1 },
                    if k & 2 == 0 { -0.05 } else { 0.05 },
                    if k & 4 == 0 { -0.02 } else { 0.03 },
                )
            })
            .chain([Vector::new(0.0, 0.0, 0.06)])
            .collect();
        let poly = ConvexPolyhedron::from_convex_hull(&corners).unwrap();
        let hull = Hull::new(poly.points());
        let ball = Ball::new(0.02);
        let pa = Pose::from_parts(Vector::new(0.3, -0.2, 0.1), Default::default());
        for x in [0.2, 0.13, 0.12, 0.05] {
            let pb = Pose::translation(0.3 + x, -0.2, 0.12);
            let rel = Relative::new(&pa, &pb);
            let got = leaf_contact(
                &rel.pos12,
                (&pa, Leaf::Hull(&hull)),
                (&pb, Leaf::Shape(&ball)),
                1.0,
            )
            .unwrap();
            let want = contact(&pa, &poly, &pb, &ball, 1.0).unwrap();
            assert_eq!(got.d.to_bits(), want.d.to_bits(), "x = {x}");
            assert_eq!(got.point.map(f64::to_bits), want.point.map(f64::to_bits));
        }
    }
}
