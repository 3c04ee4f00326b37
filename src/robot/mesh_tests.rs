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

/// A flat square, both sides: closed, each edge once each way, every vertex on every face's
/// plane, and no volume: refused, so it is hulled (and refused as spanning none) at load.
#[test]
fn faces_around_no_volume_are_not_taken() {
    let points = vec![
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
    ];
    let faces = vec![[0, 1, 2], [0, 2, 3], [0, 2, 1], [0, 3, 2]];
    assert!(!bounds_convexly(&points, &faces));
}
