//! The climb from one layer to the next on a continuous print.

use crate::geometry::profile::smoothstep;

/// The climb between layers, `z = h·smoothstep(x / ramp)`: it starts and ends level, so the
/// nozzle's horizontal speed changes smoothly (a linear ramp would step it by a few percent at
/// both ends, and the base with it). The table maps 3D distance to contour distance, so the 3D
/// speed stays constant on the climb.
#[derive(Clone, Debug)]
pub(super) struct RampTable {
    /// 3D distance at `x = ramp·i/N`.
    length: Vec<f64>,
    ramp: f64,
}

impl RampTable {
    const N: usize = 4096;

    pub(super) fn new(ramp: f64, h: f64) -> RampTable {
        let mut length = Vec::with_capacity(Self::N + 1);
        let mut acc = 0.0;
        length.push(0.0);
        let z = |x: f64| h * smoothstep(x / ramp.max(1e-12));
        for i in 0..Self::N {
            let (x0, x1) = (
                ramp * i as f64 / Self::N as f64,
                ramp * (i + 1) as f64 / Self::N as f64,
            );
            acc += (x1 - x0).hypot(z(x1) - z(x0));
            length.push(acc);
        }
        RampTable { length, ramp }
    }

    pub(super) fn length(&self) -> f64 {
        *self.length.last().unwrap()
    }

    /// Contour distance after 3D distance `u` on the ramp.
    pub(super) fn along(&self, u: f64) -> f64 {
        let i = self.length.partition_point(|&c| c <= u).clamp(1, Self::N) - 1;
        let seg = self.length[i + 1] - self.length[i];
        let f = if seg > 0.0 {
            (u - self.length[i]) / seg
        } else {
            0.0
        };
        self.ramp * (i as f64 + f.clamp(0.0, 1.0)) / Self::N as f64
    }
}
