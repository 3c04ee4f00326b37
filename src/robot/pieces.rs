//! Convex pieces of a triangle mesh: the hulls of its parts in the cells of a split, each
//! certified to stay within a tolerance of the mesh.
//!
//! **Containment.** The cells are boxes, split in two by planes normal to the mesh frame's axes.
//! A cell's piece is the hull of the vertices of the surface's triangles clipped to the cell
//! and of the cell's corners that are inside the solid. The solid's part in the cell is
//! bounded by the clipped surface and by its sections on the cell's faces; a section is bounded
//! by the surface (clipped polygons' edges on the face) and by stretches of the cell's edges
//! inside the solid, whose ends are corners inside the solid or points of the surface. So the
//! hull contains the section's boundary, hence the section, hence the solid's part in the
//! cell: the union of the pieces contains the solid, and a distance measured on the pieces is
//! never above the mesh's.
//!
//! **Tightness.** [`deviation`] bounds from above how far any point of a piece's surface is
//! from the solid, by subdividing the piece's faces: the distance to the solid is 1-Lipschitz.
//! A cell whose piece is not certified within the tolerance is split in two. A positive
//! distance measured on the pieces is then at least the mesh's less the tolerance.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use parry3d_f64::bounding_volume::{Aabb, BoundingVolume};
use parry3d_f64::math::Vector;
use parry3d_f64::query::{PointQuery, PointQueryWithLocation, Ray, RayCast};
use parry3d_f64::shape::{ConvexPolyhedron, Shape, TriMesh, TriMeshFlags};

use super::mesh::Triangles;

/// Points this far outside a component by parry's pseudo-normal test are checked by the
/// winding number, m (nearer, either answer is within half the tolerance).
const WINDING_CHECK: f64 = 0.001;
/// A point the pseudo-normal test puts inside by less than this is taken as that far outside
/// rather than confirmed by the winding number, m: most points a certificate asks about are
/// that near the surface, and the answer is then at most twice this above the truth.
const SHALLOW: f64 = 0.000_1;
/// The tolerance the shipped pieces are generated for, m.
pub const TOLERANCE: f64 = 0.002;
/// Deepest split of one mesh.
const MAX_DEPTH: u32 = 20;
/// The certified bound of [`deviation`] subdivides down to edges this fraction of the tolerance.
pub(super) const FINEST: f64 = 1.0 / 8.0;
/// Edge of the coarse sampling that decides the splits, and rejects merges early, m:
/// certifying every cell would cost far more than certifying the pieces kept.
pub(super) const ESTIMATE_EDGE: f64 = 0.004;
/// A part whose sampled deviation is above this fraction of the tolerance is split without
/// being certified.
pub(super) const ESTIMATE_SHARE: f64 = 0.75;
/// Pieces whose boxes are this near are tried for a merge, m.
const MERGE_GAP: f64 = 0.002;

/// A closed, consistently oriented triangle mesh, for distances to its solid.
///
/// The solid is the union of the solids of the surface's connected components (CAD exports
/// are often closed parts that overlap), so each component is asked on its own: parry's
/// pseudo-normal test is exact for one closed, oriented surface, not for overlapping ones.
pub struct Solid {
    parts: Vec<(TriMesh, Aabb)>,
}

/// A triangle of a [`Solid`]'s surface: its component and its index there.
#[derive(Clone, Copy, Debug)]
struct Near {
    part: u32,
    tri: u32,
}

impl Solid {
    /// The solid bounded by `triangles` over `vertices`. An error when the mesh is not a closed,
    /// consistently oriented surface (its inside is then not defined).
    pub fn new(vertices: &[[f64; 3]], triangles: &[[u32; 3]]) -> Result<Solid, String> {
        // Closed: every edge (between vertices at the same positions) bounds two triangles.
        let key = |i: u32| vertices[i as usize].map(f64::to_bits);
        let mut edges = std::collections::HashMap::new();
        for t in triangles {
            for k in 0..3 {
                let (a, b) = (key(t[k]), key(t[(k + 1) % 3]));
                *edges
                    .entry(if a < b { (a, b) } else { (b, a) })
                    .or_insert(0u32) += 1;
            }
        }
        if let Some(n) = edges.values().find(|n| **n != 2) {
            return Err(format!(
                "not a closed surface (an edge bounds {n} triangles)"
            ));
        }
        let flags = TriMeshFlags::MERGE_DUPLICATE_VERTICES
            | TriMeshFlags::HALF_EDGE_TOPOLOGY
            | TriMeshFlags::ORIENTED;
        let mut parts = Vec::new();
        for comp in components(vertices, triangles) {
            let (v, mut t) = renumbered(vertices, &comp);
            // Outward: a component wound inward has a negative signed volume.
            let signed: f64 = t
                .iter()
                .map(|tri| {
                    let [a, b, c] = tri.map(|i| v[i as usize]);
                    a.dot(b.cross(c))
                })
                .sum();
            if signed < 0.0 {
                t.iter_mut().for_each(|tri| tri.swap(1, 2));
            }
            let mesh = TriMesh::with_flags(v, t, flags)
                .map_err(|e| format!("not a closed, oriented surface ({e:?})"))?;
            let aabb = mesh.local_aabb();
            parts.push((mesh, aabb));
        }
        Ok(Solid { parts })
    }

    /// Distance from `p` to the solid: zero inside.
    pub fn distance(&self, p: Vector) -> f64 {
        self.signed(p).max(0.0)
    }

    /// An upper bound on the signed distance from `p` to the solid: the distance outside it,
    /// less than zero inside, where it is minus a depth the point is known to have (a ball of
    /// that radius about it lies in one component). Signed distance is 1-Lipschitz, so a point
    /// deep inside certifies the whole ball around it at once (`deviation_at`).
    ///
    /// An inside answer of the pseudo-normal test deeper than `SHALLOW` is confirmed by the
    /// winding number (a wrong one would certify what is outside); an outside one farther than
    /// `WINDING_CHECK` too, since overlapping parts mislead it that way as well, and a wrong
    /// outside answer only loosens the bound.
    pub fn signed(&self, p: Vector) -> f64 {
        self.signed_near(p).0
    }

    /// [`Solid::signed`], and the nearest triangle of the surface found on the way (any
    /// triangle of the surface bounds the distance to the solid from above).
    fn signed_near(&self, p: Vector) -> (f64, Option<Near>) {
        let mut best = f64::INFINITY;
        let mut depth = 0.0f64;
        let mut near: Option<(f64, Near)> = None;
        for (part, (mesh, aabb)) in self.parts.iter().enumerate() {
            if aabb.distance_to_local_point(p, true) >= best {
                continue;
            }
            let (pr, (tri, _)) = mesh.project_local_point_and_get_location(p, false);
            let d = (pr.point - p).length();
            if near.is_none_or(|(n, _)| d < n) {
                let part = part as u32;
                near = Some((d, Near { part, tri }));
            }
            let deep = pr.is_inside && d > SHALLOW;
            if (deep || (!pr.is_inside && d > WINDING_CHECK && d < best)) && winding(mesh, p) > 0 {
                // Inside: by the pseudo-normal test and the winding number the point is `d`
                // deep; by the winding number alone, of unknown depth.
                depth = depth.max(if pr.is_inside { d } else { 0.0 });
                best = 0.0;
                continue;
            }
            // Outside, or inside by less than SHALLOW unconfirmed: taken as outside by `d`.
            best = best.min(d);
        }
        let signed = if best > 0.0 { best } else { -depth };
        (signed, near.map(|(_, n)| n))
    }

    /// The convex bound on the distance from the triangle `t` to the solid: the least, over
    /// the triangles of the surface in `near`, of the largest distance from a corner of `t`
    /// to it. The distance to a convex set (a triangle of the surface, which lies in the
    /// solid) is a convex function, so over `t` it is largest at a corner, and the distance to
    /// the solid is at most it. A piece's face lying on a flat face of the mesh is certified
    /// at once, where the Lipschitz bound needs edges within the tolerance.
    fn convex_bound(&self, t: &[Vector; 3], near: &[Option<Near>; 3]) -> f64 {
        near.iter()
            .flatten()
            .map(|n| {
                let tri = self.parts[n.part as usize].0.triangle(n.tri);
                t.iter()
                    .map(|c| tri.distance_to_local_point(*c, true))
                    .fold(0.0, f64::max)
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// Whether `p` may be inside the solid: inside, or within `WINDING_CHECK` of it, where
    /// the inside test is not confirmed. A cell corner taken in by mistake only widens its
    /// piece, which is then certified; one left out could leave the solid uncovered.
    pub fn contains(&self, p: Vector) -> bool {
        self.distance(p) <= WINDING_CHECK
    }
}

/// The mesh with each loop of its boundary (edges that bound one triangle) capped by a fan
/// around the loop's centroid: a CAD export's openings (J5's flange seat, the arm base's cable
/// ports) become walls, which only adds to the solid, so pieces that contain the capped solid
/// contain the mesh. A closed mesh is returned as it is; an error when the boundary does not
/// form simple loops.
pub fn close(vertices: &[[f64; 3]], triangles: &[[u32; 3]]) -> Result<Triangles, String> {
    let key = |i: u32| vertices[i as usize].map(f64::to_bits);
    let mut count = std::collections::HashMap::new();
    for t in triangles {
        for k in 0..3 {
            let (a, b) = (key(t[k]), key(t[(k + 1) % 3]));
            *count
                .entry(if a < b { (a, b) } else { (b, a) })
                .or_insert(0u32) += 1;
        }
    }
    // Boundary edges as their triangle runs them, by their start; in mesh order.
    let mut next = std::collections::BTreeMap::new();
    for t in triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            let (ka, kb) = (key(a), key(b));
            if count[&if ka < kb { (ka, kb) } else { (kb, ka) }] == 1
                && next.insert(ka, (a, b, kb)).is_some()
            {
                return Err("the open boundary is not a set of simple loops".into());
            }
        }
    }
    let (mut vertices, mut triangles) = (vertices.to_vec(), triangles.to_vec());
    while let Some((&start, _)) = next.iter().next() {
        let mut edges = Vec::new();
        let mut at = start;
        while let Some((a, b, kb)) = next.remove(&at) {
            edges.push((a, b));
            at = kb;
        }
        if at != start || edges.len() < 3 {
            return Err("the open boundary is not a set of closed loops".into());
        }
        let sum = edges.iter().fold([0.0; 3], |s, &(a, _)| {
            let p = vertices[a as usize];
            [s[0] + p[0], s[1] + p[1], s[2] + p[2]]
        });
        let n = edges.len() as f64;
        let c = vertices.len() as u32;
        vertices.push(sum.map(|x| x / n));
        triangles.extend(edges.iter().map(|&(a, b)| [b, a, c]));
    }
    Ok((vertices, triangles))
}

/// The winding number of a closed, outward-oriented surface about `p`: 1 (or more, where
/// parts overlap) inside, 0 outside. parry's pseudo-normal test answers from the nearest
/// triangle alone, which a CAD export's self-overlapping parts (J2's) mislead; this is asked
/// where that test says a point is farther outside than [`WINDING_CHECK`]. Each of three rays
/// from `p` counts the triangles it leaves through less those it enters (found through the
/// mesh's BVH), and the median of the three is taken, so a ray grazing an edge does not decide.
fn winding(mesh: &TriMesh, p: Vector) -> i32 {
    const DIRS: [[f64; 3]; 3] = [
        [0.5773, 0.5774, 0.5775],
        [-0.7072, 0.3162, 0.6325],
        [0.2673, -0.8018, -0.5345],
    ];
    let v = mesh.vertices();
    let mut counts = DIRS.map(|d| {
        let dir = Vector::from(d).normalize();
        let ray = Ray::new(p, dir);
        let mut count = 0;
        for leaf in mesh
            .bvh()
            .leaves(|node| node.aabb().intersects_local_ray(&ray, f64::MAX))
        {
            let [a, b, c] = mesh.indices()[leaf as usize].map(|i| v[i as usize]);
            if let Some(sign) = crossing(p, dir, a, b, c) {
                count += sign;
            }
        }
        count
    });
    counts.sort_unstable();
    counts[1]
}

/// +1 where the ray from `o` along `d` leaves through triangle abc (outward normal along the
/// ray), −1 where it enters, none where it misses (Möller–Trumbore).
fn crossing(o: Vector, d: Vector, a: Vector, b: Vector, c: Vector) -> Option<i32> {
    let (e1, e2) = (b - a, c - a);
    let h = d.cross(e2);
    let det = e1.dot(h);
    if det.abs() < 1e-18 {
        return None;
    }
    let s = o - a;
    let u = s.dot(h) / det;
    let q = s.cross(e1);
    let w = d.dot(q) / det;
    let t = e2.dot(q) / det;
    (u >= 0.0 && w >= 0.0 && u + w <= 1.0 && t > 0.0).then_some(if det < 0.0 { 1 } else { -1 })
}

/// The vertices `triangles` use, in the order they are first used, and the triangles over them.
pub(super) fn renumbered(
    vertices: &[[f64; 3]],
    triangles: &[[u32; 3]],
) -> (Vec<Vector>, Vec<[u32; 3]>) {
    let mut index = std::collections::HashMap::new();
    let mut v: Vec<Vector> = Vec::new();
    let t = triangles
        .iter()
        .map(|tri| {
            tri.map(|i| {
                *index.entry(i).or_insert_with(|| {
                    v.push(Vector::from(vertices[i as usize]));
                    v.len() as u32 - 1
                })
            })
        })
        .collect();
    (v, t)
}

/// The triangles of each connected component of the surface (triangles sharing a vertex
/// position), in a deterministic order.
pub(super) fn components(vertices: &[[f64; 3]], triangles: &[[u32; 3]]) -> Vec<Vec<[u32; 3]>> {
    let mut id = std::collections::HashMap::new();
    let node: Vec<usize> = vertices
        .iter()
        .map(|p| {
            let n = id.len();
            *id.entry(p.map(f64::to_bits)).or_insert(n)
        })
        .collect();
    let mut parent: Vec<usize> = (0..id.len()).collect();
    fn root(parent: &mut [usize], mut x: usize) -> usize {
        while parent[x] != x {
            parent[x] = parent[parent[x]];
            x = parent[x];
        }
        x
    }
    for t in triangles {
        let a = root(&mut parent, node[t[0] as usize]);
        for k in 1..3 {
            let b = root(&mut parent, node[t[k] as usize]);
            parent[b] = a;
        }
    }
    let mut index = std::collections::BTreeMap::new();
    let mut out: Vec<Vec<[u32; 3]>> = Vec::new();
    for t in triangles {
        let r = root(&mut parent, node[t[0] as usize]);
        let k = *index.entry(r).or_insert_with(|| {
            out.push(Vec::new());
            out.len() - 1
        });
        out[k].push(*t);
    }
    out
}

/// Lower and upper bounds on the largest distance from a point of the surface of `hull` to
/// `solid`: the largest found at the corners of a subdivision of its faces, and a certified
/// bound. The signed distance `s` to the solid is 1-Lipschitz, so on a triangle the distance
/// is at most `max(0, s(c) + e)` for each corner c and the longest edge e from it (a corner
/// deep inside clears the triangle at once), and at most the convex bound of the triangles of
/// the surface nearest to its corners (`Solid::convex_bound`: a triangle lying on a flat face
/// of the mesh at once); triangles are quartered until the smaller is within `limit`, or their
/// edges are below `finest` (the bound is then what it is).
///
/// The surface is what matters: a body that does not meet the pieces is nearest to a point on
/// the surface of one of them, so its clearance on the pieces is at least its clearance on the
/// mesh less this bound. (A body that meets them has a clearance of zero or less and fails its
/// check whatever the mesh says.)
pub fn deviation(hull: &ConvexPolyhedron, solid: &Solid, limit: f64, finest: f64) -> (f64, f64) {
    let (lower, upper, _) = deviation_at(hull, solid, limit, finest, f64::INFINITY);
    (lower, upper)
}

/// [`deviation`], and a corner where the largest distance was found; it stops with an upper
/// bound of infinity as soon as a distance above `abort` is found.
pub(super) fn deviation_at(
    hull: &ConvexPolyhedron,
    solid: &Solid,
    limit: f64,
    finest: f64,
    abort: f64,
) -> (f64, f64, Vector) {
    let (vertices, faces) = hull.to_trimesh();
    let dist: Vec<(f64, Option<Near>)> = vertices.iter().map(|v| solid.signed_near(*v)).collect();
    type Corners = ([Vector; 3], [f64; 3], [Option<Near>; 3]);
    let mut stack: Vec<Corners> = faces
        .iter()
        .map(|f| {
            let i = f.map(|i| i as usize);
            (
                i.map(|i| vertices[i]),
                i.map(|i| dist[i].0),
                i.map(|i| dist[i].1),
            )
        })
        .collect();
    let (mut lower, mut upper, mut worst) = (0.0f64, 0.0f64, vertices[0]);
    while let Some((t, d, n)) = stack.pop() {
        for k in 0..3 {
            if d[k] > lower {
                (lower, worst) = (d[k], t[k]);
            }
        }
        if lower > abort {
            return (lower, f64::INFINITY, worst);
        }
        let edge = [
            (t[1] - t[0]).length(),
            (t[2] - t[1]).length(),
            (t[0] - t[2]).length(),
        ];
        let lipschitz = (0..3)
            .map(|k| d[k] + edge[k].max(edge[(k + 2) % 3]))
            .fold(f64::INFINITY, f64::min)
            .max(0.0);
        let mut bound = lipschitz;
        if bound > limit {
            bound = bound.min(solid.convex_bound(&t, &n));
        }
        if bound <= limit || edge.iter().all(|e| *e <= finest) {
            upper = upper.max(bound);
            continue;
        }
        let m = [
            (t[0] + t[1]) * 0.5,
            (t[1] + t[2]) * 0.5,
            (t[2] + t[0]) * 0.5,
        ];
        let q = m.map(|p| solid.signed_near(p));
        // The four quarters, by corners of [t0, t1, t2, m01, m12, m20].
        let p = [t[0], t[1], t[2], m[0], m[1], m[2]];
        let dp = [d[0], d[1], d[2], q[0].0, q[1].0, q[2].0];
        let np = [n[0], n[1], n[2], q[0].1, q[1].1, q[2].1];
        for c in [[0, 3, 5], [3, 1, 4], [5, 4, 2], [3, 4, 5]] {
            stack.push((c.map(|i| p[i]), c.map(|i| dp[i]), c.map(|i| np[i])));
        }
    }
    (lower, upper, worst)
}

/// One certified piece: its hull's vertices and the bounds of [`deviation`].
#[derive(Clone, Debug)]
pub struct Piece {
    /// The hull's vertices, in the mesh's frame.
    pub points: Vec<[f64; 3]>,
    /// Largest distance from the piece to the mesh found at a point of the piece, m.
    pub found: f64,
    /// Certified bound on that distance, m.
    pub bound: f64,
}

/// Splits the mesh into convex pieces, each within `tolerance` of its solid. Deterministic:
/// the same mesh gives the same pieces.
pub fn decompose(
    vertices: &[[f64; 3]],
    triangles: &[[u32; 3]],
    tolerance: f64,
) -> Result<Vec<Piece>, String> {
    let (vertices, triangles) = &close(vertices, triangles)?;
    let solid = Solid::new(vertices, triangles)?;
    let polygons = polygons_of(vertices, triangles);
    let (lo, hi) = polygons.iter().flatten().fold(
        (
            Vector::splat(f64::INFINITY),
            Vector::splat(f64::NEG_INFINITY),
        ),
        |(l, h), p| (l.min(*p), h.max(*p)),
    );
    let margin = Vector::splat(1e-6);
    let mut out = Vec::new();
    split(
        &solid,
        polygons,
        (lo - margin, hi + margin),
        tolerance,
        0,
        &mut out,
    )?;
    Ok(merge(&solid, out, tolerance))
}

/// The triangles as polygons, for clipping.
fn polygons_of(vertices: &[[f64; 3]], triangles: &[[u32; 3]]) -> Vec<Vec<Vector>> {
    triangles
        .iter()
        .map(|t| {
            t.iter()
                .map(|&i| Vector::from(vertices[i as usize]))
                .collect()
        })
        .collect()
}

/// The pieces of the solid's part in `cell`, by the axis splits of [`decompose`]: they contain
/// every point of the mesh in the cell, each certified within `tolerance`.
pub(super) fn decompose_cell(
    solid: &Solid,
    vertices: &[[f64; 3]],
    triangles: &[[u32; 3]],
    cell: (Vector, Vector),
    tolerance: f64,
) -> Result<Vec<Piece>, String> {
    let mut polygons = polygons_of(vertices, triangles);
    for axis in 0..3 {
        polygons = clip_all(&polygons, axis, cell.0[axis]).1;
        polygons = clip_all(&polygons, axis, cell.1[axis]).0;
    }
    let mut out = Vec::new();
    split(solid, polygons, cell, tolerance, 0, &mut out)?;
    Ok(out)
}

/// A piece while merging: its hull, volume and box.
struct Draft {
    hull: ConvexPolyhedron,
    volume: f64,
    aabb: Aabb,
    piece: Piece,
}

impl Draft {
    fn new(hull: ConvexPolyhedron, found: f64, bound: f64) -> Draft {
        let aabb = hull.local_aabb();
        Draft {
            volume: volume(&hull),
            aabb,
            piece: Piece {
                points: hull.points().iter().map(|p| [p.x, p.y, p.z]).collect(),
                found,
                bound,
            },
            hull,
        }
    }
}

/// Merges neighbouring pieces, the pair whose hull adds the least volume first, while the hull
/// of the two is certified within `tolerance` of the solid: the hull contains both, so the
/// union still contains the solid, with fewer pieces. Deterministic.
pub(super) fn merge(solid: &Solid, pieces: Vec<Piece>, tolerance: f64) -> Vec<Piece> {
    let mut drafts: Vec<Option<Draft>> = pieces
        .into_iter()
        .map(|p| Some(Draft::new(hull_of(&p.points), p.found, p.bound)))
        .collect();
    // (added volume, a, b): smallest first, ties by index.
    let mut heap: BinaryHeap<Reverse<(Key, usize, usize)>> = BinaryHeap::new();
    let push = |heap: &mut BinaryHeap<_>, drafts: &[Option<Draft>], b: usize| {
        let db = drafts[b].as_ref().expect("a live piece");
        for (a, da) in drafts.iter().enumerate().take(b) {
            let Some(da) = da else { continue };
            if da.aabb.loosened(MERGE_GAP).intersects(&db.aabb) {
                if let Some(h) = joined(da, db) {
                    heap.push(Reverse((Key(volume(&h) - da.volume - db.volume), a, b)));
                }
            }
        }
    };
    for b in 0..drafts.len() {
        push(&mut heap, &drafts, b);
    }
    while let Some(Reverse((_, a, b))) = heap.pop() {
        let (Some(da), Some(db)) = (&drafts[a], &drafts[b]) else {
            continue;
        };
        let Some(h) = joined(da, db) else { continue };
        // A coarse look first: most merges that fail, fail far from the mesh.
        let (estimate, ..) = deviation_at(&h, solid, 0.0, ESTIMATE_EDGE, tolerance);
        if estimate > ESTIMATE_SHARE * tolerance {
            continue;
        }
        let (found, bound, _) = deviation_at(&h, solid, tolerance, tolerance * FINEST, tolerance);
        if bound > tolerance {
            continue;
        }
        drafts[a] = None;
        drafts[b] = None;
        drafts.push(Some(Draft::new(h, found, bound)));
        push(&mut heap, &drafts, drafts.len() - 1);
    }
    drafts.into_iter().flatten().map(|d| d.piece).collect()
}

/// The hull of two drafts' vertices.
fn joined(a: &Draft, b: &Draft) -> Option<ConvexPolyhedron> {
    let points: Vec<Vector> = a
        .hull
        .points()
        .iter()
        .chain(b.hull.points())
        .copied()
        .collect();
    ConvexPolyhedron::from_convex_hull(&points)
}

/// An `f64` ordered by `total_cmp`, for the merge queue.
#[derive(Clone, Copy, PartialEq)]
struct Key(f64);

impl Eq for Key {}

impl PartialOrd for Key {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Key {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&other.0)
    }
}

/// The points whose hull is a cell's piece: the clipped polygons' vertices and the cell's
/// corners inside the solid (see the module's containment argument).
fn cell_points(solid: &Solid, polygons: &[Vec<Vector>], cell: (Vector, Vector)) -> Vec<Vector> {
    let mut points: Vec<Vector> = polygons.iter().flatten().copied().collect();
    for k in 0..8 {
        let pick = |b: usize, i: usize| if k & b == 0 { cell.0[i] } else { cell.1[i] };
        let c = Vector::new(pick(1, 0), pick(2, 1), pick(4, 2));
        if solid.contains(c) {
            points.push(c);
        }
    }
    points
}

/// The hull of `points` (which span a volume: every piece does).
pub fn hull_of(points: &[[f64; 3]]) -> ConvexPolyhedron {
    let v: Vec<Vector> = points.iter().map(|p| Vector::from(*p)).collect();
    ConvexPolyhedron::from_convex_hull(&v).expect("a piece spans a volume")
}

fn volume(hull: &ConvexPolyhedron) -> f64 {
    hull.mass_properties(1.0).mass()
}

/// Certifies the piece of a cell or splits the cell in two along an axis, through the farthest
/// point found or at a quarter, half or three quarters of its extent, where the two halves'
/// pieces have the least volume.
fn split(
    solid: &Solid,
    polygons: Vec<Vec<Vector>>,
    cell: (Vector, Vector),
    tolerance: f64,
    depth: u32,
    out: &mut Vec<Piece>,
) -> Result<(), String> {
    let points = cell_points(solid, &polygons, cell);
    if points.is_empty() {
        return Ok(()); // no surface and no solid in the cell
    }
    let hull = ConvexPolyhedron::from_convex_hull(&points)
        .ok_or_else(|| "a part of the mesh spans no volume".to_string())?;
    let (estimate, _, mut worst) = deviation_at(&hull, solid, 0.0, ESTIMATE_EDGE, f64::INFINITY);
    let mut bound = estimate;
    if estimate <= ESTIMATE_SHARE * tolerance || (depth >= MAX_DEPTH && estimate <= tolerance) {
        // Given up at the first point beyond the tolerance: the cell is then split.
        let (found, b, at) = deviation_at(&hull, solid, tolerance, tolerance * FINEST, tolerance);
        (bound, worst) = (b, at);
        if bound <= tolerance {
            out.push(Piece {
                points: hull.points().iter().map(|p| [p.x, p.y, p.z]).collect(),
                found,
                bound,
            });
            return Ok(());
        }
    }
    if depth >= MAX_DEPTH {
        return Err(format!(
            "no split into convex pieces within {:.d$} mm found ({:.d$} mm after {MAX_DEPTH} \
             splits)",
            tolerance * 1e3,
            bound * 1e3,
            d = crate::types::digits::apart(bound * 1e3, &[tolerance * 1e3], 1)
        ));
    }
    let (lo, hi) = points.iter().fold(
        (
            Vector::splat(f64::INFINITY),
            Vector::splat(f64::NEG_INFINITY),
        ),
        |(l, h), p| (l.min(*p), h.max(*p)),
    );
    let mut choice: Option<(f64, usize, f64)> = None;
    for axis in 0..3 {
        let (l, h) = (lo[axis], hi[axis]);
        let through = worst[axis];
        let inner = through > l + 1e-3 && through < h - 1e-3;
        let cuts = [0.5, 0.25, 0.75].map(|f| l + f * (h - l));
        for at in cuts.into_iter().chain(inner.then_some(through)) {
            let (a, b) = clip_all(&polygons, axis, at);
            let (ca, cb) = halves(cell, axis, at);
            let mut v = 0.0;
            let mut ok = true;
            for (side, c) in [(&a, ca), (&b, cb)] {
                let p = cell_points(solid, side, c);
                if p.is_empty() {
                    continue;
                }
                match ConvexPolyhedron::from_convex_hull(&p) {
                    Some(h) => v += volume(&h),
                    None => ok = false,
                }
            }
            if ok && choice.is_none_or(|(best, _, _)| v < best) {
                choice = Some((v, axis, at));
            }
        }
    }
    let Some((_, axis, at)) = choice else {
        return Err(format!(
            "a part of the mesh cannot be split further ({:.1} mm from the mesh)",
            bound * 1e3
        ));
    };
    let (a, b) = clip_all(&polygons, axis, at);
    let (ca, cb) = halves(cell, axis, at);
    split(solid, a, ca, tolerance, depth + 1, out)?;
    split(solid, b, cb, tolerance, depth + 1, out)
}

/// The two halves of `cell` either side of `x[axis] = at`.
fn halves(cell: (Vector, Vector), axis: usize, at: f64) -> ((Vector, Vector), (Vector, Vector)) {
    let (mut a_hi, mut b_lo) = (cell.1, cell.0);
    a_hi[axis] = at;
    b_lo[axis] = at;
    ((cell.0, a_hi), (b_lo, cell.1))
}

/// The parts of `polygons` below and above `at` along `axis` (points on the plane go to both).
fn clip_all(
    polygons: &[Vec<Vector>],
    axis: usize,
    at: f64,
) -> (Vec<Vec<Vector>>, Vec<Vec<Vector>>) {
    let (mut below, mut above) = (Vec::new(), Vec::new());
    for p in polygons {
        let lo = clip(p, axis, at, -1.0);
        if lo.len() >= 3 {
            below.push(lo);
        }
        let hi = clip(p, axis, at, 1.0);
        if hi.len() >= 3 {
            above.push(hi);
        }
    }
    (below, above)
}

/// The part of convex polygon `p` on side `sign` of the plane `x[axis] = at` (Sutherland–
/// Hodgman); crossing points are placed exactly on the plane.
fn clip(p: &[Vector], axis: usize, at: f64, sign: f64) -> Vec<Vector> {
    let inside = |v: &Vector| sign * (v[axis] - at) >= 0.0;
    let mut out = Vec::with_capacity(p.len() + 1);
    for i in 0..p.len() {
        let (a, b) = (p[i], p[(i + 1) % p.len()]);
        if inside(&a) {
            out.push(a);
        }
        if inside(&a) != inside(&b) {
            let f = (at - a[axis]) / (b[axis] - a[axis]);
            let mut x = a + (b - a) * f;
            x[axis] = at;
            out.push(x);
        }
    }
    out
}

#[cfg(test)]
mod tests;
