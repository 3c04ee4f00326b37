//! A convex piece's vertices laid out for its support function, the inner loop of every exact
//! query on a mesh's pieces (GJK asks each piece for its support point several times a query).
//!
//! parry's `ConvexPolyhedron` scans its vertices one after the other, branching on each new
//! best; here the largest dot product is found in four lanes without a branch (the compiler
//! turns it into vector maxima), then the first vertex that reaches it.
//! The point chosen is the very one parry chooses (the first vertex of largest dot product,
//! computed in the same order of operations), so a query gives the same distance to the last
//! bit as one on the `ConvexPolyhedron`, only sooner.

use parry3d_f64::math::Vector;
use parry3d_f64::shape::SupportMap;

/// Lanes scanned side by side.
const LANES: usize = 4;

/// The vertices of a convex piece in its body's frame, coordinates apart.
#[derive(Clone, Debug)]
pub struct Hull {
    /// x, y, z of each vertex, then copies of vertex 0 up to a multiple of [`LANES`] (they never
    /// change the largest dot product).
    x: Box<[f64]>,
    y: Box<[f64]>,
    z: Box<[f64]>,
    /// The vertices, in parry's order.
    points: Box<[Vector]>,
}

impl Hull {
    /// The hull of a `ConvexPolyhedron`'s `points` (at least one), in that order.
    pub fn new(points: &[Vector]) -> Hull {
        let n = points.len().div_ceil(LANES).max(1) * LANES;
        let lane = |f: fn(&Vector) -> f64| -> Box<[f64]> {
            (0..n)
                .map(|i| f(points.get(i).unwrap_or(&points[0])))
                .collect()
        };
        Hull {
            x: lane(|p| p.x),
            y: lane(|p| p.y),
            z: lane(|p| p.z),
            points: points.into(),
        }
    }

    /// The index of the first vertex with the largest dot product with `dir` (vertex 0 when
    /// `dir` is not a number), as parry's point-cloud support: the largest is found first, in
    /// lanes without a branch, then the first vertex that reaches it.
    #[inline]
    pub fn support_index(&self, dir: Vector) -> usize {
        let (dx, dy, dz) = (dir.x, dir.y, dir.z);
        // The same sum as glam's `dot`, left to right.
        let dot = |i: usize| self.x[i] * dx + self.y[i] * dy + self.z[i] * dz;
        let mut best: [f64; LANES] = std::array::from_fn(dot);
        for k in (LANES..self.x.len()).step_by(LANES) {
            for (l, b) in best.iter_mut().enumerate() {
                let d = dot(k + l);
                *b = if d > *b { d } else { *b };
            }
        }
        let top = best[1..]
            .iter()
            .fold(best[0], |m, &b| if b > m { b } else { m });
        (0..self.points.len()).find(|&i| dot(i) == top).unwrap_or(0)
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
