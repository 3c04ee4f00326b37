use super::*;

/// A triangular bipyramid: apexes above and below a triangle, faces wound outward.
fn bipyramid(bottom_z: f64) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let points = vec![
        [1.0, 0.0, 0.0],
        [-0.5, 0.8, 0.0],
        [-0.5, -0.8, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 0.0, bottom_z],
    ];
    let faces = vec![
        [0, 1, 3],
        [1, 2, 3],
        [2, 0, 3],
        [1, 0, 4],
        [2, 1, 4],
        [0, 2, 4],
    ];
    (points, faces)
}

#[test]
fn faces_that_bound_a_convex_solid_are_taken_and_others_are_not() {
    let (points, faces) = bipyramid(-1.0);
    assert!(bounds_convexly(&points, &faces));
    // One face wound the wrong way: its edges run twice in one direction.
    let mut flipped = faces.clone();
    flipped[0] = [0, 3, 1];
    assert!(!bounds_convexly(&points, &flipped));
    // A face missing: the surface is open.
    assert!(!bounds_convexly(&points, &faces[1..]));
    // The lower apex pushed up inside: closed and wound outward, but not convex.
    let (dented, faces) = bipyramid(0.5);
    assert!(!bounds_convexly(&dented, &faces));
}

/// The bipyramid flattened onto its triangle's plane: closed, each edge once each way, every
/// vertex on every face's plane, and no volume: refused, so it is hulled (and refused as
/// spanning none) at load.
#[test]
fn faces_around_no_volume_are_not_taken() {
    let (mut flat, faces) = bipyramid(0.0);
    flat[3] = [0.1, 0.0, 0.0];
    assert!(flat.iter().all(|p| p[2] == 0.0));
    assert!(!bounds_convexly(&flat, &faces));
    // Its apexes a millimetre off the plane: a volume, far from the origin too.
    let (mut thin, faces) = bipyramid(-1e-3);
    thin[3] = [0.1, 0.0, 1e-3];
    for p in &mut thin {
        p[0] += 1e3;
    }
    assert!(bounds_convexly(&thin, &faces));
}
