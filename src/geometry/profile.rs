//! Rest-to-rest time-scaling profiles on `[0, 1]`, clamped outside it.

/// `3x² − 2x³`: a step with zero slope at both ends.
pub fn smoothstep(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

/// `10x³ − 15x⁴ + 6x⁵`: a step with zero slope and zero curvature at both ends (peak slope
/// 1.875, peak curvature 5.77).
pub fn quintic(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * x * (10.0 + x * (-15.0 + 6.0 * x))
}
