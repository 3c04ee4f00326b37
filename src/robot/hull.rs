//! A convex piece's vertices laid out for its support function, the inner loop of every exact
//! query on a mesh's pieces (GJK asks each piece for its support point several times a query).
//!
//! parry's `ConvexPolyhedron` scans its vertices one after the other, branching on each new
//! best; here the largest dot product is found in four lanes without a branch (the compiler
//! turns them into vector selects), then the first vertex reaching it. The point chosen is
//! the very one parry chooses (the first vertex of largest dot product, computed in the same
//! order of operations), so a query gives the same distance to the last bit as one on the
//! `ConvexPolyhedron`, only sooner.

use std::sync::OnceLock;

use parry3d_f64::bounding_volume::details::{
    local_point_cloud_aabb_ref, point_cloud_bounding_sphere,
};
use parry3d_f64::bounding_volume::{Aabb, BoundingSphere};
use parry3d_f64::math::Vector;
use parry3d_f64::shape::{ConvexPolyhedron, Shape, SharedShape, SupportMap};

/// Lanes scanned side by side.
const LANES: usize = 4;

/// [`LANES`] vertices, coordinates apart: blocks of fixed size, so that the scan needs no
/// bounds checks and the compiler keeps the lanes in vector registers.
#[derive(Clone, Copy, Debug)]
struct Block {
    x: [f64; LANES],
    y: [f64; LANES],
    z: [f64; LANES],
}

/// The vertices of a convex piece in its body's frame, in blocks of `LANES`.
#[derive(Clone, Debug)]
pub struct Hull {
    /// The vertices in order, then copies of vertex 0 up to a multiple of [`LANES`] (they never
    /// change the largest dot product, and come after it).
    blocks: Box<[Block]>,
    /// The vertices, in order.
    points: Box<[Vector]>,
    /// The faces over them, when a pieces file gave them (and they close a convex surface).
    faces: Option<Box<[[u32; 3]]>>,
    /// parry's polyhedron on the vertices, for the few pairs only parry's dispatcher measures
    /// (a piece and a ball): built when first asked for.
    polyhedron: OnceLock<Option<SharedShape>>,
}

impl Hull {
    /// The hull of `points` (at least one, a convex piece's vertices), in that order.
    pub fn new(points: &[Vector]) -> Hull {
        let n = points.len().div_ceil(LANES).max(1);
        let at = |i: usize| *points.get(i).unwrap_or(&points[0]);
        let blocks = (0..n)
            .map(|k| Block {
                x: std::array::from_fn(|l| at(k * LANES + l).x),
                y: std::array::from_fn(|l| at(k * LANES + l).y),
                z: std::array::from_fn(|l| at(k * LANES + l).z),
            })
            .collect();
        Hull {
            blocks,
            points: points.into(),
            faces: None,
            polyhedron: OnceLock::new(),
        }
    }

    /// The hull, with the faces over its vertices (none: unknown) that its polyhedron is then
    /// built on, as they are.
    pub fn with_faces(mut self, faces: &[[u32; 3]]) -> Hull {
        self.faces = (!faces.is_empty()).then(|| faces.into());
        self
    }

    /// The vertices, in order.
    pub fn points(&self) -> &[Vector] {
        &self.points
    }

    /// The box around the vertices, as parry's polyhedron on them computes it.
    pub fn local_aabb(&self) -> Aabb {
        local_point_cloud_aabb_ref(self.points.iter())
    }

    /// The sphere around the vertices, as parry's polyhedron on them computes it.
    pub fn local_bounding_sphere(&self) -> BoundingSphere {
        point_cloud_bounding_sphere(&self.points)
    }

    /// parry's polyhedron on the vertices: on the faces when known, else their hull (the
    /// built-in pieces' vertices are their hull's, `tests/it/meshes.rs`); `None` if they span
    /// no volume.
    pub fn polyhedron(&self) -> Option<&dyn Shape> {
        let built = self.polyhedron.get_or_init(|| {
            match &self.faces {
                Some(f) => ConvexPolyhedron::from_convex_mesh(self.points.to_vec(), f),
                None => ConvexPolyhedron::from_convex_hull(&self.points),
            }
            .map(SharedShape::new)
        });
        built.as_deref()
    }

    /// The index of the first vertex with the largest dot product with `dir`, as parry's
    /// point-cloud support (vertex 0 when its product is not a number): the largest found lane
    /// by lane without a branch, then the first vertex reaching it, the same products computed
    /// again in the same order (a padding copy of vertex 0 comes after it).
    #[inline]
    pub fn support_index(&self, dir: Vector) -> usize {
        let (dx, dy, dz) = (dir.x, dir.y, dir.z);
        // The same sum as glam's `dot`, left to right.
        let dot = |b: &Block, l: usize| b.x[l] * dx + b.y[l] * dy + b.z[l] * dz;
        let Some(head) = self.blocks.first() else {
            return 0;
        };
        if dot(head, 0).is_nan() {
            return 0;
        }
        let mut best = [f64::NEG_INFINITY; LANES];
        for b in &self.blocks {
            for (l, best) in best.iter_mut().enumerate() {
                let d = dot(b, l);
                *best = if d > *best { d } else { *best };
            }
        }
        let top = best
            .into_iter()
            .fold(f64::NEG_INFINITY, |m, d| if d > m { d } else { m });
        for (k, b) in self.blocks.iter().enumerate() {
            for l in 0..LANES {
                if dot(b, l) == top {
                    return k * LANES + l;
                }
            }
        }
        0
    }
}

impl SupportMap for Hull {
    #[inline]
    fn local_support_point(&self, dir: Vector) -> Vector {
        self.points[self.support_index(dir)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use parry3d_f64::shape::ConvexPolyhedron;

    /// The same support point as parry's `ConvexPolyhedron`, bit for bit, over random
    /// directions and the axis directions (where the flat faces of an axis split tie).
    #[test]
    fn support_matches_parry() {
        let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
        let mut rnd = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for n in [4, 5, 7, 8, 9, 30, 61] {
            // A box's corners (ties along the axes) and random points.
            let mut pts: Vec<Vector> = (0..8)
                .map(|k| {
                    Vector::new(
                        if k & 1 == 0 { -0.1 } else { 0.1 },
                        if k & 2 == 0 { -0.2 } else { 0.2 },
                        if k & 4 == 0 { -0.05 } else { 0.05 },
                    )
                })
                .collect();
            pts.extend((0..n).map(|_| Vector::new(rnd() * 0.1, rnd() * 0.2, rnd() * 0.05)));
            let poly = ConvexPolyhedron::from_convex_hull(&pts).unwrap();
            let hull = Hull::new(poly.points());
            let mut dirs: Vec<Vector> =
                (0..500).map(|_| Vector::new(rnd(), rnd(), rnd())).collect();
            for a in [-1.0, 0.0, 1.0] {
                for b in [-1.0, 0.0, 1.0] {
                    for c in [-1.0, 0.0, 1.0] {
                        dirs.push(Vector::new(a, b, c));
                    }
                }
            }
            dirs.push(Vector::new(f64::NAN, 0.0, 0.0));
            // Infinite and overflowing products (some of them not a number), and signed zeros.
            let inf = f64::INFINITY;
            for d in [
                [inf, 0.0, 0.0],
                [-inf, 1.0, 0.0],
                [inf, -inf, 0.0],
                [f64::MAX, f64::MAX, 0.0],
                [-0.0, 0.0, -0.0],
            ] {
                dirs.push(Vector::from(d));
            }
            for d in dirs {
                let want = poly.local_support_point(d);
                let got = hull.local_support_point(d);
                assert_eq!(
                    (want.x.to_bits(), want.y.to_bits(), want.z.to_bits()),
                    (got.x.to_bits(), got.y.to_bits(), got.z.to_bits()),
                    "{n} points, direction {d:?}"
                );
            }
        }
    }
}
