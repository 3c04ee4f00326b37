//! Planar rigid transforms as `Vector3 [x, y, theta]`, the only pose type the loop uses.

use nalgebra::{Vector2, Vector3};

/// `a ∘ b`: `b` expressed in `a`'s frame, mapped to `a`'s parent.
#[inline]
pub(crate) fn compose(a: &Vector3<f64>, b: &Vector3<f64>) -> Vector3<f64> {
    let (s, c) = a.z.sin_cos();
    Vector3::new(a.x + c * b.x - s * b.y, a.y + s * b.x + c * b.y, a.z + b.z)
}

/// `a⁻¹`.
#[inline]
pub(crate) fn inverse(a: &Vector3<f64>) -> Vector3<f64> {
    let (s, c) = a.z.sin_cos();
    Vector3::new(-(c * a.x + s * a.y), s * a.x - c * a.y, -a.z)
}

/// Maps a point from `a`'s frame to its parent.
#[inline]
pub(crate) fn apply(a: &Vector3<f64>, p: &Vector2<f64>) -> Vector2<f64> {
    let (s, c) = a.z.sin_cos();
    Vector2::new(a.x + c * p.x - s * p.y, a.y + s * p.x + c * p.y)
}

/// Maps a point from `a`'s parent into `a`'s frame.
#[inline]
pub(crate) fn apply_inverse(a: &Vector3<f64>, p: &Vector2<f64>) -> Vector2<f64> {
    let (s, c) = a.z.sin_cos();
    let (dx, dy) = (p.x - a.x, p.y - a.y);
    Vector2::new(c * dx + s * dy, -s * dx + c * dy)
}

/// Wraps an angle to (−π, π].
#[inline]
pub(crate) fn wrap(a: f64) -> f64 {
    let w = a.rem_euclid(std::f64::consts::TAU);
    if w > std::f64::consts::PI {
        w - std::f64::consts::TAU
    } else {
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compose_inverse_apply_agree() {
        let a = Vector3::new(1.0, -2.0, 0.7);
        let b = Vector3::new(0.3, 0.4, -1.1);
        let id = compose(&a, &inverse(&a));
        assert!(id.norm() < 1e-12);
        let p = Vector2::new(0.25, -0.5);
        let q = apply(&compose(&a, &b), &p);
        assert!((q - apply(&a, &apply(&b, &p))).norm() < 1e-12);
        assert!((apply_inverse(&a, &apply(&a, &p)) - p).norm() < 1e-12);
        assert!((wrap(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-12);
        assert!((wrap(-0.5) + 0.5).abs() < 1e-15);
    }
}
