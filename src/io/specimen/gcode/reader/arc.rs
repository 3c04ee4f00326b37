//! Arcs (`G2`, `G3`): centre or radius form, flattened within the chord tolerance.

use nalgebra::{Point2, Vector2};

use super::{Params, Reader};
use crate::io::specimen::gcode::ARC_RADIUS_TOLERANCE;
use crate::io::specimen::{CHORD_TOLERANCE, SAME_POINT, SpecimenError, mm};

impl Reader<'_> {
    /// The points after the start of the arc from the current position to `target`, within
    /// [`CHORD_TOLERANCE`] of the arc, ending exactly at the target.
    pub(super) fn arc_points(
        &self,
        line: usize,
        name: &str,
        params: Params,
        target: &[Option<f64>; 3],
        ccw: bool,
    ) -> Result<Vec<Point2<f64>>, SpecimenError> {
        let bad = |reason: String| self.invalid(line, name, reason);
        let (Some(x0), Some(y0)) = (self.pos[0], self.pos[1]) else {
            return Ok(Vec::new());
        };
        let (Some(x1), Some(y1)) = (target[0], target[1]) else {
            return Ok(Vec::new());
        };
        let start = Point2::new(x0, y0);
        let end = Point2::new(x1, y1);
        let chord = end - start;
        let i = self.length(line, name, params, b'I')?;
        let j = self.length(line, name, params, b'J')?;
        let r = self.length(line, name, params, b'R')?;
        let (centre, full) = match (i, j, r) {
            (None, None, Some(r)) => {
                let d = chord.norm();
                if d <= SAME_POINT {
                    return Err(bad(
                        "an R arc that ends where it starts has no defined centre; use I/J \
                         for a full circle"
                            .to_owned(),
                    ));
                }
                if d / 2.0 > r.abs() + ARC_RADIUS_TOLERANCE {
                    return Err(bad(format!(
                        "R = {} mm is less than half the distance to the end ({} mm)",
                        mm(r),
                        mm(d / 2.0)
                    )));
                }
                let h = (r * r - d * d / 4.0).max(0.0).sqrt();
                let left = Vector2::new(-chord.y, chord.x) / d;
                // Counter-clockwise round a centre on the left of the chord is the short way.
                let side = if ccw == (r > 0.0) { 1.0 } else { -1.0 };
                (start + chord / 2.0 + left * (h * side), false)
            }
            (_, _, None) => {
                let (i, j) = (i.unwrap_or(0.0), j.unwrap_or(0.0));
                let c = if self.abs_ij {
                    Point2::new(i, j)
                } else {
                    Point2::new(
                        self.in_range(line, name, b'I', x0 + i)?,
                        self.in_range(line, name, b'J', y0 + j)?,
                    )
                };
                (c, chord.norm() <= SAME_POINT)
            }
            _ => return Err(bad("an arc takes I/J or R, not both".to_owned())),
        };
        let r0 = (start - centre).norm();
        let r1 = (end - centre).norm();
        if r0 <= SAME_POINT {
            return Err(bad("the arc's radius is zero".to_owned()));
        }
        if (r1 - r0).abs() > ARC_RADIUS_TOLERANCE {
            return Err(bad(format!(
                "the end is {} mm off the circle of radius {} mm through the start",
                mm((r1 - r0).abs()),
                mm(r0)
            )));
        }
        let a0 = (start.y - centre.y).atan2(start.x - centre.x);
        let a1 = (end.y - centre.y).atan2(end.x - centre.x);
        let tau = std::f64::consts::TAU;
        let sweep = if full {
            if ccw { tau } else { -tau }
        } else if ccw {
            (a1 - a0).rem_euclid(tau)
        } else {
            -(a0 - a1).rem_euclid(tau)
        };
        // Sagitta r·(1 − cos(θ/2)) = 2r·sin²(θ/4) ≤ tolerance.
        let rmax = r0.max(r1);
        let theta = 4.0 * (CHORD_TOLERANCE / (2.0 * rmax)).min(1.0).sqrt().asin();
        let n = (sweep.abs() / theta).ceil().clamp(1.0, 1e6) as usize;
        let mut out = Vec::with_capacity(n);
        for k in 1..n {
            let t = k as f64 / n as f64;
            let a = a0 + sweep * t;
            let radius = r0 + (r1 - r0) * t;
            out.push(centre + Vector2::new(a.cos(), a.sin()) * radius);
        }
        out.push(if full { start } else { end });
        Ok(out)
    }
}
