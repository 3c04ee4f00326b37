//! Convex pieces by approximate convex decomposition (parry's VHACD), made to enclose the
//! mesh and certified within a tolerance of it: for the meshes the axis splits of
//! [`super::pieces::decompose`] cannot cut within the tolerance (J4's wrist fork) or in
//! reasonable time (large meshes). Each connected component of the surface is decomposed on
//! its own.
//!
//! **Containment.** VHACD voxelises the (capped) component, splits the voxels into nearly convex
//! parts, and gives each part the hull of the mesh's triangles clipped to its voxels. The
//! voxels that meet a triangle cover it, so the hulls' union holds the surface up to rounding;
//! a vertex of the mesh left outside every hull (by more than 1 nm) is added to the hull
//! nearest to it. The final pieces are then moved out by [`MARGIN`] (the bound grows by what
//! that moves them), so a vertex on a piece's boundary is inside it by parry's point query too.
//! The tests check every vertex against the shipped pieces.
//!
//! **Tightness.** Each hull is certified by [`deviation`](super::pieces::deviation) against the
//! capped solid; one that is not within the tolerance is replaced by the axis splits of its box
//! (at the tolerance, else at the looser ones of `RELAXED`); where even those fail for a
//! hull, the whole component is split along the axes instead (J2). The tolerance the pieces
//! meet is the largest certified bound, stated in the file.

use parry3d_f64::bounding_volume::BoundingVolume;
use parry3d_f64::math::Vector;
use parry3d_f64::query::PointQuery;
use parry3d_f64::shape::ConvexPolyhedron;
use parry3d_f64::transformation::vhacd::{VHACD, VHACDParameters};

use super::pieces::{self, Piece, Solid};

/// VHACD's resolution (voxels along the longest side) and concavity: one decomposition, since a
/// part it leaves out of tolerance is split along the axes instead.
const VHACD_RESOLUTION: (u32, f64) = (64, 0.01);

/// The looser tolerances the axis splits of a hull's box are tried at when they cannot meet the
/// one asked for (J2's overlapping castings, J6's stepped flange), as multiples of it.
const RELAXED: [f64; 2] = [1.25, 1.5];

/// A vertex farther than this outside every hull is added to the nearest one, m.
const OUTSIDE: f64 = 1e-9;

/// How far each final piece's faces are moved out, m: parry's point query (GJK) on a piece put
/// a mesh vertex that is one of the piece's own corners (on its hull exactly, by the test of
/// every face plane) 7.8 to 22 µm outside it (J4), so a vertex on a piece's boundary is not
/// reliably "in" it; 1 µm inside, it is. The rebuilt hull and the file's digits were exact.
pub const MARGIN: f64 = 1e-6;

/// Pieces that contain the mesh, each certified within `tolerance` of its capped solid where a
/// piece gets there, and the largest certified bound (at least `tolerance`). Each connected
/// component of the surface is decomposed on its own (the chassis's top plate sits on its
/// body: one VHACD hull over both bridged the plate's overhang, 11.8 mm off), and certified
/// against the whole solid. Deterministic.
pub fn decompose(
    vertices: &[[f64; 3]],
    triangles: &[[u32; 3]],
    tolerance: f64,
) -> Result<(Vec<Piece>, f64), String> {
    let (vertices, triangles) = &pieces::close(vertices, triangles)?;
    let solid = Solid::new(vertices, triangles)?;
    let mut made = Vec::new();
    for part in pieces::components(vertices, triangles) {
        made.extend(decompose_part(&solid, vertices, &part, tolerance)?);
    }
    // Merges are certified at the tolerance asked, whatever the loosest piece met.
    let merged = pieces::merge(&solid, made, tolerance);
    let merged = merged
        .iter()
        .map(|p| inflated(p, MARGIN))
        .collect::<Result<Vec<_>, _>>()?;
    let worst = merged.iter().map(|p| p.bound).fold(tolerance, f64::max);
    Ok((merged, worst))
}

/// The pieces of one component of the surface (`triangles`, over the mesh's `vertices`): its
/// VHACD hulls, each certified or replaced by the axis splits of its box. Where a hull gets
/// within none of the tolerances (J2's castings: one hull of 64 at 11.4 mm), the axis splits
/// of the whole component are taken instead, at the tolerance or the looser ones of
/// [`RELAXED`]; failing those too, the hulls stay with the bounds they have.
fn decompose_part(
    solid: &Solid,
    vertices: &[[f64; 3]],
    triangles: &[[u32; 3]],
    tolerance: f64,
) -> Result<Vec<Piece>, String> {
    // The component's own vertices, so VHACD's voxels span the component.
    let (points, local) = pieces::renumbered(vertices, triangles);
    let (resolution, concavity) = VHACD_RESOLUTION;
    let params = VHACDParameters {
        resolution,
        concavity,
        ..VHACDParameters::default()
    };
    let parts = VHACD::decompose(&params, &points, &local, true)
        .compute_exact_convex_hulls(&points, &local);
    let mut hulls: Vec<Vec<Vector>> = parts
        .into_iter()
        .map(|(v, _)| v)
        .filter(|v| ConvexPolyhedron::from_convex_hull(v).is_some())
        .collect();
    enclose(&mut hulls, &points);
    let tolerances = || std::iter::once(1.0).chain(RELAXED).map(|f| f * tolerance);
    let mut made = Vec::new();
    let mut stuck = Vec::new();
    'hulls: for h in &hulls {
        let hull = ConvexPolyhedron::from_convex_hull(h).ok_or("a piece spans no volume")?;
        if let Some(piece) = certify(&hull, solid, tolerance) {
            made.push(piece);
            continue;
        }
        // The axis splits of the hull's box: they hold all of the component in the box.
        let cell = boxed(hull.local_aabb());
        for t in tolerances() {
            if let Ok(split) = pieces::decompose_cell(solid, vertices, triangles, cell, t) {
                made.extend(split);
                continue 'hulls;
            }
        }
        stuck.push(hull);
    }
    if stuck.is_empty() {
        return Ok(made);
    }
    let whole = ConvexPolyhedron::from_convex_hull(&points).ok_or("a part spans no volume")?;
    let cell = boxed(whole.local_aabb());
    for t in tolerances() {
        if let Ok(split) = pieces::decompose_cell(solid, vertices, triangles, cell, t) {
            return Ok(split);
        }
    }
    // Neither is within the loosest tolerance: the hulls stay, with the bounds they have
    // (refined only where above the loosest tolerance, to edges of half the asked).
    let loosest = RELAXED[RELAXED.len() - 1] * tolerance;
    for hull in &stuck {
        let (found, bound, _) =
            pieces::deviation_at(hull, solid, loosest, tolerance / 2.0, f64::INFINITY);
        made.push(piece_of(hull, found, bound));
    }
    Ok(made)
}

/// A box as a cell of the axis splits, loosened by 1 µm so that it holds what it bounds.
fn boxed(aabb: parry3d_f64::bounding_volume::Aabb) -> (Vector, Vector) {
    let aabb = aabb.loosened(1e-6);
    (aabb.mins, aabb.maxs)
}

/// The hull as a piece if it is certified within `tolerance` of the solid: a coarse look first
/// ([`pieces::ESTIMATE_EDGE`]), which rejects most hulls that bridge a concavity, then the
/// certificate down to edges of [`pieces::FINEST`] of the tolerance, given up as soon as a point
/// beyond the tolerance is found. A hull far out of tolerance is thus rejected after a few
/// hundred distance queries instead of being subdivided to the finest edge over its whole face.
fn certify(hull: &ConvexPolyhedron, solid: &Solid, tolerance: f64) -> Option<Piece> {
    let (estimate, ..) = pieces::deviation_at(hull, solid, 0.0, pieces::ESTIMATE_EDGE, tolerance);
    if estimate > pieces::ESTIMATE_SHARE * tolerance {
        return None;
    }
    let finest = tolerance * pieces::FINEST;
    let (found, bound, _) = pieces::deviation_at(hull, solid, tolerance, finest, tolerance);
    (bound <= tolerance).then(|| piece_of(hull, found, bound))
}

fn piece_of(hull: &ConvexPolyhedron, found: f64, bound: f64) -> Piece {
    Piece {
        points: hull.points().iter().map(|p| [p.x, p.y, p.z]).collect(),
        found,
        bound,
    }
}

/// The piece scaled about the mean of its vertices so that every face moves out by at least
/// `margin`: by `1 + margin / h` for `h` the nearest face's distance from that interior point.
/// A point moves by at most `(k - 1) r` (`r` the farthest vertex's distance), added to the
/// piece's bound (the found distance stays the one measured before).
fn inflated(piece: &Piece, margin: f64) -> Result<Piece, String> {
    let hull = pieces::hull_of(&piece.points);
    let hv = hull.points();
    let c = hv.iter().copied().sum::<Vector>() / hv.len() as f64;
    // Each face's plane distance from `c`, the least over the face's corners (a face parry
    // merged from nearly coplanar triangles is not exactly flat).
    let adj = hull.vertices_adj_to_face();
    let h = hull
        .faces()
        .iter()
        .flat_map(|f| {
            let first = f.first_vertex_or_edge as usize;
            let corners = &adj[first..first + f.num_vertices_or_edges as usize];
            corners.iter().map(|&i| f.normal.dot(hv[i as usize] - c))
        })
        .fold(f64::INFINITY, f64::min);
    if h <= 0.0 {
        return Err("a piece's centroid is on its boundary (a flat piece)".into());
    }
    let r = hv.iter().map(|p| (*p - c).length()).fold(0.0, f64::max);
    let k = 1.0 + margin / h;
    let grown = (k - 1.0) * r;
    Ok(Piece {
        points: hv.iter().map(|p| (c + (*p - c) * k).into()).collect(),
        found: piece.found,
        bound: piece.bound + grown,
    })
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
