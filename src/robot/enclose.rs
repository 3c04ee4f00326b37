//! Convex pieces by approximate convex decomposition (parry's VHACD), made to enclose the
//! mesh and certified within a tolerance of it: for the meshes the axis splits of
//! [`super::pieces::decompose`] cannot cut within the tolerance (J4's wrist fork) or in
//! reasonable time (J2's overlapping parts).
//!
//! **Containment.** VHACD voxelises the (capped) mesh, splits the voxels into nearly convex
//! parts, and gives each part the hull of the mesh's triangles clipped to its voxels. The
//! voxels that meet a triangle cover it, so the hulls' union holds the surface up to rounding;
//! a vertex of the mesh left outside every hull (by more than 1 nm) is added to the hull
//! nearest to it. The tests check every vertex against the shipped pieces.
//!
//! **Tightness.** Each hull is certified by [`deviation`](super::pieces::deviation) against the
//! capped solid; when one is not within the tolerance the decomposition is redone with a
//! finer resolution and concavity (a fixed list, so the result is deterministic), and past the
//! list the tolerance the pieces meet is the largest certified bound, stated in the file.

use parry3d_f64::bounding_volume::BoundingVolume;
use parry3d_f64::math::Vector;
use parry3d_f64::query::PointQuery;
use parry3d_f64::shape::ConvexPolyhedron;
use parry3d_f64::transformation::vhacd::{VHACD, VHACDParameters};

use super::pieces::{self, Piece, Solid};

/// The decompositions tried, finest last: (voxels along the longest side, concavity).
const ATTEMPTS: [(u32, f64); 2] = [(64, 0.01), (96, 0.002)];

/// A vertex farther than this outside every hull is added to the nearest one, m.
const OUTSIDE: f64 = 1e-9;

/// Pieces that contain the mesh, each certified within `tolerance` of its solid if a
/// decomposition of [`ATTEMPTS`] gets there, and the largest certified bound. Deterministic.
pub fn decompose(
    vertices: &[[f64; 3]],
    triangles: &[[u32; 3]],
    tolerance: f64,
) -> Result<(Vec<Piece>, f64), String> {
    let (vertices, triangles) = &pieces::close(vertices, triangles)?;
    let solid = Solid::new(vertices, triangles)?;
    let points: Vec<Vector> = vertices.iter().map(|v| Vector::from(*v)).collect();
    let mut best: Option<(Vec<Piece>, f64)> = None;
    for (resolution, concavity) in ATTEMPTS {
        let params = VHACDParameters {
            resolution,
            concavity,
            ..VHACDParameters::default()
        };
        let parts = VHACD::decompose(&params, &points, triangles, true)
            .compute_exact_convex_hulls(&points, triangles);
        let mut hulls: Vec<Vec<Vector>> = parts
            .into_iter()
            .map(|(v, _)| v)
            .filter(|v| ConvexPolyhedron::from_convex_hull(v).is_some())
            .collect();
        enclose(&mut hulls, &points);
        let mut made = Vec::new();
        let mut worst = 0.0f64;
        for h in &hulls {
            let hull = ConvexPolyhedron::from_convex_hull(h).ok_or("a piece spans no volume")?;
            let (found, bound, _) =
                pieces::deviation_at(&hull, &solid, tolerance, tolerance / 32.0, f64::INFINITY);
            if bound > tolerance {
                // The axis splits of the hull's box: they hold all of the mesh in the box.
                let aabb = hull.local_aabb().loosened(1e-6);
                let cell = (aabb.mins, aabb.maxs);
                if let Ok(split) =
                    pieces::decompose_cell(&solid, vertices, triangles, cell, tolerance)
                {
                    made.extend(split);
                    continue;
                }
            }
            worst = worst.max(bound);
            made.push(Piece {
                points: hull.points().iter().map(|p| [p.x, p.y, p.z]).collect(),
                found,
                bound,
            });
        }
        if worst <= tolerance {
            let merged = pieces::merge(&solid, made, tolerance);
            return Ok((merged, tolerance));
        }
        if best.as_ref().is_none_or(|(_, w)| worst < *w) {
            best = Some((made, worst));
        }
    }
    let (made, worst) = best.expect("at least one attempt");
    // Within the bound met: merges keep to it.
    Ok((pieces::merge(&solid, made, worst), worst))
}

/// Adds each point outside every hull to the hull nearest to it.
fn enclose(hulls: &mut [Vec<Vector>], points: &[Vector]) {
    let mut polys: Vec<ConvexPolyhedron> = hulls
        .iter()
        .map(|h| ConvexPolyhedron::from_convex_hull(h).expect("checked"))
        .collect();
    for p in points {
        let (k, d) = polys
            .iter()
            .map(|h| h.distance_to_local_point(*p, true))
            .enumerate()
            .fold(
                (0, f64::INFINITY),
                |b, (k, d)| if d < b.1 { (k, d) } else { b },
            );
        if d > OUTSIDE {
            hulls[k].push(*p);
            polys[k] = ConvexPolyhedron::from_convex_hull(&hulls[k]).expect("grown");
        }
    }
}
