//! Unit tests of the solid's distances and the deviation bound.

use super::*;

/// The unit cube's corners and its 12 outward triangles.
fn cube() -> (Vec<Vector>, Vec<[u32; 3]>) {
    let v: Vec<Vector> = (0..8)
        .map(|k| Vector::new((k & 1) as f64, ((k >> 1) & 1) as f64, ((k >> 2) & 1) as f64))
        .collect();
    let t = vec![
        [0, 2, 1],
        [1, 2, 3],
        [4, 5, 6],
        [5, 7, 6],
        [0, 1, 4],
        [1, 5, 4],
        [2, 6, 3],
        [3, 6, 7],
        [0, 4, 2],
        [2, 4, 6],
        [1, 3, 5],
        [3, 7, 5],
    ];
    (v, t)
}

/// The convex bound clears a triangle 0.6-0.85 m across lying in one of the mesh's faces
/// (where the Lipschitz bound is its edge), a piece that is the mesh's own hull is certified
/// within the limit, and the bound stays above the true distance of a piece that overhangs the
/// mesh by 0.1 m (its face x = 1.1; refined to edges of 0.25 m).
#[test]
fn deviation_is_zero_on_the_mesh_faces_and_never_below_the_overhang() {
    let (v, t) = cube();
    let v: Vec<[f64; 3]> = v.iter().map(|p| p.to_array()).collect();
    let solid = Solid::new(&v, &t).unwrap();
    let flat = [[0.1, 0.1, 1.0], [0.7, 0.1, 1.0], [0.1, 0.7, 1.0]].map(Vector::from);
    let near = flat.map(|p| solid.signed_near(p).1);
    assert!(solid.convex_bound(&flat, &near) < 1e-12);
    let (lower, upper) = deviation(&hull_of(&v), &solid, 1e-3, 1e-4);
    assert!(upper <= 1e-3 && lower < 1e-12, "{lower} {upper}");
    let wide: Vec<[f64; 3]> = v.iter().map(|p| [p[0] * 1.1, p[1], p[2]]).collect();
    let (lower, upper) = deviation(&hull_of(&wide), &solid, 1e-3, 0.25);
    assert!((lower - 0.1).abs() < 1e-9, "{lower}");
    assert!((0.1 - 1e-12..=0.35).contains(&upper), "{upper}");
}

/// The rays' count agrees with the sum of the triangles' solid angles (the definition) on
/// a cube's surface, inside, outside and near its faces.
#[test]
fn winding_by_rays_is_the_solid_angle_sum() {
    let (v, t) = cube();
    let mesh = TriMesh::new(v.clone(), t.clone()).unwrap();
    let solid_angle = |p: Vector| -> f64 {
        let total: f64 = t
            .iter()
            .map(|tri: &[u32; 3]| {
                let [a, b, c] = tri.map(|i| v[i as usize] - p);
                let (la, lb, lc) = (a.length(), b.length(), c.length());
                let den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
                2.0 * a.dot(b.cross(c)).atan2(den)
            })
            .sum();
        total / (4.0 * std::f64::consts::PI)
    };
    let mut s = 7u64;
    let mut next = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let (mut inside, mut outside) = (0, 0);
    for _ in 0..500 {
        let p = Vector::new(next(), next(), next()) * 1.6 - Vector::splat(0.3);
        let w = winding(&mesh, p);
        assert_eq!(w, solid_angle(p).round() as i32, "{p:?}");
        if w == 1 { inside += 1 } else { outside += 1 }
    }
    assert!(inside > 100 && outside > 100, "{inside} {outside}");
}
