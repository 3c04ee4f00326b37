//! The checks of a trajectory planned on an uneven floor (`--floor`): the base's stance
//! columns against the floor under its footprint, and the first layer's height above the
//! floor under the nozzle. Only a file with the floor's columns has them.

use std::sync::Arc;

use super::{CheckOutcome, Context, Tally};
use crate::floor::{Floor, Levelling};
use crate::robot::Robot;
use crate::types::Sample;

/// How far the stance columns may be from the floor's stance: the rounding of the fit.
const STANCE_TOLERANCE: f64 = 1e-9;

/// The base's `base_z`, `base_roll`, `base_pitch` columns are the floor's stance under the
/// footprint at the row's base pose, and its tilt is within the robot's limit.
pub(super) fn check_stance(ctx: &Context, floor: &Floor) -> CheckOutcome {
    let r = ctx.robot;
    let stances = ctx.stances.unwrap_or(&[]);
    let mut t = Tally::new("base on the floor", "° of tilt", true);
    for (i, (s, got)) in ctx.samples.iter().zip(stances).enumerate() {
        let when = || format!("at t = {:.3} s", s.t);
        let want = match floor.stance(&s.base, r.base.length, r.base.width, &when) {
            Ok(w) => w,
            Err(e) => {
                t.fail(|| e.to_string(), || ctx.at(i, None));
                continue;
            }
        };
        let tilt = got.tilt();
        t.measure(tilt.to_degrees(), || ctx.at(i, None));
        let off = (got.z - want.z)
            .abs()
            .max((got.roll - want.roll).abs())
            .max((got.pitch - want.pitch).abs());
        if off > STANCE_TOLERANCE {
            t.fail(
                || {
                    format!(
                        "the stance columns (z {:.6} m, roll {:.6}, pitch {:.6} rad) are not the \
                         floor's under the footprint (z {:.6} m, roll {:.6}, pitch {:.6} rad)",
                        got.z, got.roll, got.pitch, want.z, want.roll, want.pitch
                    )
                },
                || ctx.at(i, None),
            );
        } else if tilt.to_degrees() > r.base.max_floor_tilt_deg {
            t.fail(
                || {
                    format!(
                        "the base tilts {:.2}° (limit {:.2}°, base.max_floor_tilt)",
                        tilt.to_degrees(),
                        r.base.max_floor_tilt_deg
                    )
                },
                || ctx.at(i, None),
            );
        }
    }
    t.outcome()
}

/// Every extruding row of the first layer is one layer height above the floor under the
/// nozzle, within the robot's tracking tolerance; the layer height is the rows' median height
/// above the floor (a bead's height is not a column).
pub(super) fn check_first_layer(ctx: &Context, floor: &Floor) -> CheckOutcome {
    let tol = ctx.robot.planning.max_tracking_error;
    let h = layer_height_above(ctx.samples, floor, ctx.robot.process.layer_height);
    let mut t = Tally::new(
        "first layer above the floor",
        "m off the layer height",
        true,
    );
    for (i, s) in ctx.samples.iter().enumerate() {
        if !(s.extruding && s.layer == 0) {
            continue;
        }
        let Some(ground) = floor.height(s.nozzle.x, s.nozzle.y) else {
            t.fail(
                || "the floor does not cover the nozzle".to_owned(),
                || ctx.at(i, None),
            );
            continue;
        };
        let off = (s.nozzle.z - ground - h).abs();
        t.measure(off, || ctx.at(i, None));
        if off > tol {
            t.fail(
                || {
                    format!(
                        "the nozzle is {:.3} mm above the floor, not the layer's {:.3} mm",
                        (s.nozzle.z - ground) * 1e3,
                        h * 1e3
                    )
                },
                || ctx.at(i, None),
            );
        }
    }
    t.outcome()
}

/// The median height above `floor` of layer 0's extruding rows, `fallback` if none extrudes
/// over the floor.
pub(super) fn layer_height_above(samples: &[Sample], floor: &Floor, fallback: f64) -> f64 {
    let mut h: Vec<f64> = first_layer_over(samples, floor)
        .map(|(s, g)| s.nozzle.z - g)
        .collect();
    h.sort_by(f64::total_cmp);
    h.get(h.len() / 2).copied().unwrap_or(fallback)
}

/// The layers' levelling over `floor` as the file's first layer gives it: from the extruding
/// rows of layer 0, layer height `h`, at the robot's bead growth (see
/// [`crate::floor::Levelling`]). Only where the collision replay tells a layer's ramp from it.
pub(super) fn levelling(
    samples: &[Sample],
    floor: &Arc<Floor>,
    h: f64,
    robot: &Robot,
) -> Levelling {
    let first: Vec<f64> = first_layer_over(samples, floor).map(|(_, g)| g).collect();
    Levelling::from_heights(floor.clone(), &first, h, h, robot.process.floor_bead_growth)
}

/// The extruding rows of layer 0 over the grid, each with the floor's height under its nozzle.
fn first_layer_over<'a>(
    samples: &'a [Sample],
    floor: &'a Floor,
) -> impl Iterator<Item = (&'a Sample, f64)> + 'a {
    samples
        .iter()
        .filter(|s| s.extruding && s.layer == 0)
        .filter_map(|s| floor.height(s.nozzle.x, s.nozzle.y).map(|g| (s, g)))
}
