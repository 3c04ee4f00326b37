//! Lower bounds on distances between the checker's shapes, and two exact distances written
//! out (upright boxes, the upright nozzle against a bead), with the world AABBs of bodies.

use parry3d_f64::bounding_volume::Aabb;
use parry3d_f64::math::{Pose, Vector};
use parry3d_f64::shape::Cylinder;

use crate::robot::Body;

pub(super) fn aabb_gap(a: &Aabb, b: &Aabb) -> f64 {
    let g = (a.mins - b.maxs)
        .max(b.mins - a.maxs)
        .max(parry3d_f64::math::Vector::ZERO);
    g.length()
}

/// A lower bound on the distance between two oriented boxes (centre pose, half extents):
/// the largest gap between their projections on the six face normals. Any separating gap on
/// an axis is no more than the distance; shapes inside the boxes are at least as far apart.
pub(super) fn obb_gap(pa: &Pose, ha: Vector, pb: &Pose, hb: Vector) -> f64 {
    let ea = [
        pa.rotation * Vector::X,
        pa.rotation * Vector::Y,
        pa.rotation * Vector::Z,
    ];
    let eb = [
        pb.rotation * Vector::X,
        pb.rotation * Vector::Y,
        pb.rotation * Vector::Z,
    ];
    let d = pb.translation - pa.translation;
    let radius = |n: Vector, e: &[Vector; 3], h: Vector| {
        h.x * n.dot(e[0]).abs() + h.y * n.dot(e[1]).abs() + h.z * n.dot(e[2]).abs()
    };
    let mut best = f64::NEG_INFINITY;
    for n in ea.iter().chain(eb.iter()) {
        best = best.max(n.dot(d).abs() - radius(*n, &ea, ha) - radius(*n, &eb, hb));
    }
    best
}

/// Whether a box at `p` has its z axis vertical (up or down): its shape is then a prism along z.
pub(super) fn upright(p: &Pose) -> bool {
    (p.rotation * Vector::Z).z.abs() > 1.0 - 1e-12
}

/// Slack taken off [`upright_box_gap`] so that it stays below parry's distance, m: the two
/// agree to rounding, and parry's result is only measured where the bound does not clear.
const UPRIGHT_SLACK: f64 = 1e-9;

/// The distance between two boxes (centre pose, half extents) whose z axes are vertical (up or
/// down), as a lower bound: the distance of their rectangles in the plane combined with the
/// gap between their heights. The base and the beads are such boxes, and the nozzle's wrist
/// while printing; where the face normals of [`obb_gap`] miss a corner-to-corner gap, this
/// does not, so far fewer exact queries are needed. `None` when a box is tilted or the boxes
/// meet.
pub(super) fn upright_box_gap(pa: &Pose, ha: Vector, pb: &Pose, hb: Vector) -> Option<f64> {
    if !upright(pa) || !upright(pb) {
        return None;
    }
    let dz = ((pa.translation.z - pb.translation.z).abs() - ha.z - hb.z).max(0.0);
    let corners = |p: &Pose, h: Vector| {
        let (u, v) = (p.rotation * Vector::X, p.rotation * Vector::Y);
        let c = [p.translation.x, p.translation.y];
        [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)].map(|(a, b)| {
            [
                c[0] + a * h.x * u.x + b * h.y * v.x,
                c[1] + a * h.x * u.y + b * h.y * v.y,
            ]
        })
    };
    let (ca, cb) = (corners(pa, ha), corners(pb, hb));
    // Separated in the plane when the corners of one lie beyond an edge line of the other, on
    // the side away from its own opposite corner (either winding: a box may be upside down).
    let separated = |p: &[[f64; 2]; 4], q: &[[f64; 2]; 4]| {
        (0..4).any(|i| {
            let (a, b) = (p[i], p[(i + 1) % 4]);
            let n = [b[1] - a[1], a[0] - b[0]];
            let side = |c: &[f64; 2]| (c[0] - a[0]) * n[0] + (c[1] - a[1]) * n[1];
            let inner = side(&p[(i + 2) % 4]);
            q.iter().all(|c| side(c) * inner < 0.0)
        })
    };
    let planar = if separated(&ca, &cb) || separated(&cb, &ca) {
        // Two convex polygons apart are nearest between a corner of one and an edge of the other.
        let point_segment = |c: &[f64; 2], a: &[f64; 2], b: &[f64; 2]| {
            let d = [b[0] - a[0], b[1] - a[1]];
            let len2 = d[0] * d[0] + d[1] * d[1];
            let f = if len2 > 0.0 {
                (((c[0] - a[0]) * d[0] + (c[1] - a[1]) * d[1]) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            (a[0] + f * d[0] - c[0]).hypot(a[1] + f * d[1] - c[1])
        };
        let mut best = f64::INFINITY;
        for (p, q) in [(&ca, &cb), (&cb, &ca)] {
            for c in p {
                for i in 0..4 {
                    best = best.min(point_segment(c, &q[i], &q[(i + 1) % 4]));
                }
            }
        }
        best
    } else {
        0.0
    };
    (planar > 0.0 || dz > 0.0).then(|| planar.hypot(dz) - UPRIGHT_SLACK)
}

/// Largest tilt (sine) of a cylinder's axis from vertical for [`upright_cylinder_box`].
const CYLINDER_TILT: f64 = 1e-4;

/// The distance between a cylinder standing nearly upright (the nozzle while printing) and a
/// box turned about z only (a bead), with the midpoint of the nearest points. The nozzle holds
/// the nozzle–layer minimum, so this exact query runs at nearly every measured sample; written
/// out, it needs no GJK. Both shapes are then prisms along z, whose distance is that of their
/// sections in the plane combined with the gap between their heights. A cylinder tilted by `s`
/// (sine) lies inside the upright one of radius `r + h·s` and half-height `h + r·s`, which is
/// measured instead: the distance is a lower bound, below the true one by at most
/// `2(h + r)·s` (30 nm for the nozzle at the planner's 10⁻⁷ rad of axis error). `None` when
/// the cylinder is tilted further, the box is not [`upright`], or the two meet (parry then
/// gives the penetration depth).
pub(super) fn upright_cylinder_box(
    pa: &Pose,
    cylinder: &Cylinder,
    pb: &Pose,
    hb: Vector,
) -> Option<(f64, [f64; 3])> {
    let axis = pa.rotation * Vector::Y;
    let tilt = axis.x.hypot(axis.y);
    if tilt > CYLINDER_TILT || !upright(pb) {
        return None;
    }
    let (h, r) = (cylinder.half_height, cylinder.radius);
    let (radius, half) = (r + h * tilt, h + r * tilt);
    let (c, b) = (pa.translation, pb.translation);
    // The cylinder's centre in the box's frame, in the plane, and the box's point nearest it.
    let (u, v) = (pb.rotation * Vector::X, pb.rotation * Vector::Y);
    let (dx, dy) = (c.x - b.x, c.y - b.y);
    let local = [dx * u.x + dy * u.y, dx * v.x + dy * v.y];
    let near = [local[0].clamp(-hb.x, hb.x), local[1].clamp(-hb.y, hb.y)];
    let q = [
        b.x + near[0] * u.x + near[1] * v.x,
        b.y + near[0] * u.y + near[1] * v.y,
    ];
    let off = [q[0] - c.x, q[1] - c.y];
    let reach = off[0].hypot(off[1]);
    let planar = (reach - radius).max(0.0);
    // The disc's point nearest the box, where the sections are apart; else the box's point.
    let disc = if planar > 0.0 {
        let k = radius / reach;
        [c.x + off[0] * k, c.y + off[1] * k]
    } else {
        q
    };
    let (lo, hi) = ((c.z - half).max(b.z - hb.z), (c.z + half).min(b.z + hb.z));
    let vertical = (lo - hi).max(0.0);
    let d = planar.hypot(vertical);
    (d > 0.0).then(|| {
        let mid = [
            0.5 * (q[0] + disc[0]),
            0.5 * (q[1] + disc[1]),
            0.5 * (lo + hi),
        ];
        (d, mid)
    })
}

/// The world AABB of `body`'s shape at `pose`.
pub(super) fn world_aabb(body: &Body, pose: &Pose) -> Aabb {
    match &body.cylinder {
        Some(c) => cylinder_aabb(c, pose),
        None => body.shape.compute_aabb(pose),
    }
}

/// The world AABB of cylinder `c` at `pose`, written out: parry finds it from six support
/// points, which made it the dearest step of placing the bodies.
pub(super) fn cylinder_aabb(c: &Cylinder, pose: &Pose) -> Aabb {
    // Along each world axis the cylinder reaches half its height times the axis' share of
    // its own (parry's cylinders stand on y) and its radius times the rest.
    let a = pose.rotation * Vector::Y;
    let reach = |ai: f64| c.half_height * ai.abs() + c.radius * (1.0 - ai * ai).max(0.0).sqrt();
    let e = Vector::new(reach(a.x), reach(a.y), reach(a.z));
    Aabb::new(pose.translation - e, pose.translation + e)
}

#[cfg(test)]
mod tests {
    use super::*;
    use parry3d_f64::math::Rotation;
    use parry3d_f64::query;
    use parry3d_f64::shape::{Cuboid, Shape};

    #[test]
    fn upright_box_gap_matches_the_distance() {
        // Boxes turned about z, some upside down, at random: the bound is parry's clearance
        // within the slack (and never above it) wherever the boxes are apart.
        let mut next = crate::sweep(0x2545_f491_4f6c_dd1d);
        let mut apart = 0;
        for _ in 0..2000 {
            let mut pose = || {
                let flip = if next() < 0.5 {
                    0.0
                } else {
                    std::f64::consts::PI
                };
                Pose::from_parts(
                    Vector::new(next() - 0.5, next() - 0.5, 0.3 * (next() - 0.5)),
                    Rotation::from_rotation_z(next() * 6.3) * Rotation::from_rotation_x(flip),
                )
            };
            let (pa, pb) = (pose(), pose());
            let mut half = || Vector::new(0.02 + next() * 0.2, 0.02 + next() * 0.2, 0.05);
            let (ha, hb) = (half(), half());
            // `contact`, as the checker measures (parry's `distance` of two boxes is the looser
            // of the two in some corner-to-face cases).
            let d = query::contact(&pa, &Cuboid::new(ha), &pb, &Cuboid::new(hb), 10.0)
                .unwrap()
                .map_or(f64::INFINITY, |c| c.dist);
            match upright_box_gap(&pa, ha, &pb, hb) {
                Some(g) => {
                    apart += 1;
                    assert!(g <= d, "bound {g} > distance {d}");
                    assert!(d - g < 1e-8, "bound {g} far below distance {d}");
                }
                None => assert!(d < 1e-9, "boxes {d} apart not seen apart"),
            }
        }
        assert!(apart > 500, "{apart}");
    }

    #[test]
    fn upright_cylinder_box_distance_matches_parry() {
        // Cylinders standing up or hanging down, tilted by up to the limit or not at all, and
        // boxes turned about z: the distance is an independent search's over the cylinder's
        // surface, less at most the tilt's allowance, never above parry's (whose GJK stops
        // above the distance), and the midpoint lies halfway between the two shapes.
        use parry3d_f64::query::PointQuery;
        let mut next = crate::sweep(0x1d8e_4e27_c47d_124f);
        let (mut apart, mut tilted) = (0, 0);
        for k in 0..2000 {
            let tilt = [0.0, 1e-7, CYLINDER_TILT][k % 3] * next();
            let flip = if next() < 0.5 {
                0.0
            } else {
                std::f64::consts::PI
            };
            let pa = Pose::from_parts(
                Vector::new(
                    0.4 * (next() - 0.5),
                    0.4 * (next() - 0.5),
                    0.3 * (next() - 0.5),
                ),
                Rotation::from_rotation_z(next() * 6.3)
                    * Rotation::from_rotation_x(std::f64::consts::FRAC_PI_2 + flip + tilt.asin()),
            );
            let cylinder = Cylinder::new(0.02 + next() * 0.1, 0.005 + next() * 0.05);
            let pb = Pose::from_parts(
                Vector::new(
                    0.4 * (next() - 0.5),
                    0.4 * (next() - 0.5),
                    0.3 * (next() - 0.5),
                ),
                Rotation::from_rotation_z(next() * 6.3),
            );
            let hb = Vector::new(
                0.01 + next() * 0.2,
                0.01 + next() * 0.05,
                0.005 + next() * 0.02,
            );
            let cuboid = Cuboid::new(hb);
            let d = query::contact(&pa, &cylinder, &pb, &cuboid, 10.0)
                .unwrap()
                .map_or(f64::INFINITY, |c| c.dist);
            let allowance = 2.0 * (cylinder.half_height + cylinder.radius) * tilt;
            match upright_cylinder_box(&pa, &cylinder, &pb, hb) {
                Some((g, mid)) => {
                    apart += 1;
                    tilted += usize::from(tilt > 0.0);
                    assert!(g <= d + 1e-12, "{k}: distance {g} > parry's {d}");
                    if apart <= 40 {
                        let near = nearest_on_cylinder(&pa, &cylinder, &|p| {
                            cuboid.distance_to_point(&pb, p, true)
                        });
                        assert!(g <= near + 1e-12, "{k}: distance {g} > found {near}");
                        assert!(near - g <= allowance + 1e-9, "{k}: {g} against {near}");
                    }
                    // parry's GJK stops above the distance, by up to a few µm for a cylinder.
                    assert!(d - g <= allowance + 1e-5, "{k}: distance {g} far below {d}");
                    let mid = Vector::new(mid[0], mid[1], mid[2]);
                    let to_box = cuboid.distance_to_point(&pb, mid, true);
                    let to_cylinder = cylinder.distance_to_point(&pa, mid, true);
                    assert!(
                        (to_box - 0.5 * g).abs() < 1e-9,
                        "{k}: {to_box} from the box, d {g}"
                    );
                    assert!(
                        (to_cylinder - 0.5 * g).abs() < allowance + 1e-9,
                        "{k}: {to_cylinder} from the cylinder, d {g}"
                    );
                }
                None => assert!(d < 1e-9, "{k}: shapes {d} apart not seen apart"),
            }
        }
        assert!(apart > 500 && tilted > 300, "{apart} {tilted}");
        // Where the answer is plain: a nozzle 1 cm over a bead's top, and 3 cm beside its side.
        let down = Rotation::from_rotation_x(-std::f64::consts::FRAC_PI_2);
        let bead = Pose::from_parts(Vector::ZERO, Rotation::from_rotation_z(0.3));
        let (nozzle, hb) = (Cylinder::new(0.1, 0.02), Vector::new(0.2, 0.015, 0.005));
        let over = Pose::from_parts(Vector::new(0.05, 0.0, 0.115), down);
        let (g, mid) = upright_cylinder_box(&over, &nozzle, &bead, hb).unwrap();
        assert!((g - 0.01).abs() < 1e-15, "{g}");
        assert!((mid[2] - 0.01).abs() < 1e-15, "{mid:?}");
        let n = bead.rotation * Vector::Y;
        let beside = Pose::from_parts(n * (0.015 + 0.03 + 0.02), down);
        let (g, _) = upright_cylinder_box(&beside, &nozzle, &bead, hb).unwrap();
        assert!((g - 0.03).abs() < 1e-15, "{g}");
        // Tilted past the limit: left to parry.
        let leaning = Pose::from_parts(Vector::new(0.0, 0.0, 1.0), Rotation::from_rotation_x(1.0));
        let flat = Pose::from_parts(Vector::ZERO, Rotation::IDENTITY);
        let cylinder = Cylinder::new(0.1, 0.02);
        assert!(upright_cylinder_box(&leaning, &cylinder, &flat, Vector::splat(0.1)).is_none());
    }

    /// The least of `dist` over the cylinder's surface, by an independent search: the best of a
    /// grid on its side and caps, refined by pattern search over (angle, height, radius) down
    /// to 10⁻¹² steps. A point on the cylinder, so never below the true distance.
    fn nearest_on_cylinder(pose: &Pose, c: &Cylinder, dist: &dyn Fn(Vector) -> f64) -> f64 {
        let (h, r) = (c.half_height, c.radius);
        let at = |x: [f64; 3]| {
            let (a, y, f) = (x[0], x[1].clamp(-h, h), x[2].clamp(0.0, 1.0));
            dist(*pose * Vector::new(f * r * a.cos(), y, f * r * a.sin()))
        };
        let mut best = ([0.0; 3], f64::INFINITY);
        for i in 0..=40 {
            for j in 0..180 {
                for f in [0.0, 0.5, 1.0] {
                    let x = [
                        j as f64 * std::f64::consts::TAU / 180.0,
                        h * (i as f64 / 20.0 - 1.0),
                        f,
                    ];
                    let d = at(x);
                    if d < best.1 {
                        best = (x, d);
                    }
                }
            }
        }
        let mut step = [0.05, h / 20.0, 0.5];
        while step.iter().any(|s| *s > 1e-12) {
            let mut moved = false;
            for k in 0..3 {
                for sign in [-1.0, 1.0] {
                    let mut x = best.0;
                    x[k] += sign * step[k];
                    let d = at(x);
                    if d < best.1 {
                        best = (x, d);
                        moved = true;
                    }
                }
            }
            if !moved {
                step.iter_mut().for_each(|s| *s *= 0.5);
            }
        }
        best.1
    }

    /// A pose in the unit cube about the origin, turned any way.
    fn random_pose(next: &mut impl FnMut() -> f64) -> Pose {
        Pose::from_parts(
            Vector::new(next() - 0.5, next() - 0.5, next() - 0.5),
            Rotation::from_euler(
                glamx::EulerRot::XYZ,
                next() * 6.3,
                next() * 6.3,
                next() * 6.3,
            ),
        )
    }

    #[test]
    fn oriented_box_gap_never_exceeds_the_distance() {
        // A fixed pseudo-random sweep of box pairs: the bound must stay below parry's distance.
        let mut next = crate::sweep(0x9e37_79b9_7f4a_7c15);
        for _ in 0..500 {
            let (pa, pb) = (random_pose(&mut next), random_pose(&mut next));
            let ha = Vector::new(
                0.05 + next() * 0.2,
                0.05 + next() * 0.2,
                0.05 + next() * 0.2,
            );
            let hb = Vector::new(
                0.05 + next() * 0.2,
                0.05 + next() * 0.2,
                0.05 + next() * 0.2,
            );
            let d = query::distance(&pa, &Cuboid::new(ha), &pb, &Cuboid::new(hb))
                .unwrap()
                .distance;
            let g = obb_gap(&pa, ha, &pb, hb);
            assert!(g <= d + 1e-9, "bound {g} > distance {d}");
        }
    }

    #[test]
    fn cylinder_aabb_holds_its_rim_and_matches_the_support_points() {
        // Against points on both rims (an independent sampling) and against parry's own
        // support-point AABB, on a fixed pseudo-random sweep of poses.
        let mut next = crate::sweep(0x2545_f491_4f6c_dd1d);
        for _ in 0..200 {
            let c = parry3d_f64::shape::Cylinder::new(0.02 + next() * 0.3, 0.01 + next() * 0.1);
            let pose = random_pose(&mut next);
            let a = cylinder_aabb(&c, &pose);
            let support = c.compute_aabb(&pose);
            assert!((a.mins - support.mins).abs().max_element() < 1e-12);
            assert!((a.maxs - support.maxs).abs().max_element() < 1e-12);
            let mut reached = Vector::ZERO;
            for k in 0..720 {
                let phi = k as f64 * std::f64::consts::TAU / 720.0;
                for y in [-c.half_height, c.half_height] {
                    let local = Vector::new(c.radius * phi.cos(), y, c.radius * phi.sin());
                    let p = pose * local;
                    assert!(
                        a.contains_local_point(p) || {
                            let e = (p - a.center()).abs() - a.half_extents();
                            e.max_element() < 1e-12
                        }
                    );
                    reached = reached.max((p - a.center()).abs());
                }
            }
            // Tight: the rim reaches the box faces to within the sampling step.
            let slack = a.half_extents() - reached;
            assert!(slack.max_element() < c.radius * 1e-4 + 1e-12, "{slack:?}");
        }
    }
}
