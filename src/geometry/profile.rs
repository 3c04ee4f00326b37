//! Rest-to-rest time-scaling profiles on `[0, 1]`, clamped outside it, and the spline
//! segment the base paths are smoothed with.

/// The uniform Catmull–Rom segment from `b` to `c` (neighbours `a` and `d`) at `t ∈ [0, 1]`:
/// through the points, with the tangent at each the half-difference of its neighbours.
pub fn catmull_rom(a: f64, b: f64, c: f64, d: f64, t: f64) -> f64 {
    let (t2, t3) = (t * t, t * t * t);
    0.5 * (2.0 * b
        + (c - a) * t
        + (2.0 * a - 5.0 * b + 4.0 * c - d) * t2
        + (3.0 * b - a - 3.0 * c + d) * t3)
}

/// `3x² − 2x³`: a step with zero slope at both ends.
pub fn smoothstep(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

/// Peak of the [`quintic`]'s slope, at `x = 1/2`.
pub const QUINTIC_PEAK_SLOPE: f64 = 1.875;

/// Peak of the [`quintic`]'s curvature: 10/√3.
pub const QUINTIC_PEAK_CURVATURE: f64 = 5.773_502_691_896_258;

/// `10x³ − 15x⁴ + 6x⁵`: a step with zero slope and zero curvature at both ends (peak slope
/// [`QUINTIC_PEAK_SLOPE`], peak curvature [`QUINTIC_PEAK_CURVATURE`]).
pub fn quintic(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * x * (10.0 + x * (-15.0 + 6.0 * x))
}
