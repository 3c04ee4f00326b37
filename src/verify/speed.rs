//! The nozzle speed check: while extruding, the nozzle covers the same 3D distance every
//! period on straight stretches and never more anywhere (a chord is never longer than its arc).
//!
//! On an uneven floor the path is timed as over a flat floor and the floor only adds height,
//! so the 3D speed rises with the slope under the nozzle: there the distance is measured in
//! the plane. Over a flat floor the plane's speed is the print speed wherever the path is
//! level; on the climb between layers it is less, so the lower bound is not held over the
//! first `layer_ramp` metres of a stretch ([`super::floor::Rows::in_ramp_zone`]).

use super::{CheckOutcome, Context, EXACT_TOLERANCE, Tally};
use crate::types::digits::versus;

/// Largest turn (rad) between consecutive nozzle steps for a stretch to count as straight.
const STRAIGHT: f64 = 1e-6;

pub(super) fn check_nozzle_speed(ctx: &Context) -> CheckOutcome {
    let s = ctx.samples;
    let rows = ctx.floor_rows.as_ref();
    let planar = rows.is_some();
    let step = |i: usize| {
        let d = s[i + 1].nozzle - s[i].nozzle;
        if planar { d.xy().push(0.0) } else { d }
    };
    let climbs = |i: usize| rows.is_some_and(|r| r.in_ramp_zone(i) || r.in_ramp_zone(i + 1));
    let turn = |i: usize| {
        let (a, b) = (step(i - 1), step(i));
        a.angle(&b)
    };
    // Step i (row i → i+1) is straight when the steps before and after it go the same way.
    let extruding = |i: usize| s[i].extruding && s[i + 1].extruding;
    let straight: Vec<usize> = (1..s.len().saturating_sub(2))
        .filter(|&i| extruding(i) && !climbs(i) && turn(i) < STRAIGHT && turn(i + 1) < STRAIGHT)
        .collect();
    let mut t = Tally::new("nozzle speed", "m/s", true);
    if straight.is_empty() {
        return CheckOutcome::not_checked(
            "nozzle speed",
            "m/s",
            "no straight extruding stretch of three periods to measure it on",
        );
    }
    let mut speeds: Vec<f64> = straight.iter().map(|&i| step(i).norm() / ctx.dt).collect();
    speeds.sort_by(f64::total_cmp);
    let v = speeds[speeds.len() / 2];
    let tol = EXACT_TOLERANCE * v;
    let mut on_straight = vec![false; s.len()];
    for &i in &straight {
        on_straight[i] = true;
    }
    for (i, &straight) in on_straight.iter().enumerate().take(s.len() - 1) {
        if !extruding(i) {
            continue;
        }
        let speed = step(i).norm() / ctx.dt;
        // On a turn the chord is shorter than the path: only too fast is wrong there. A
        // gently curving step (the climb between layers) is short by up to θ²/8 of it.
        let bend = if i > 0 && i + 2 < s.len() {
            turn(i).max(turn(i + 1))
        } else {
            0.0
        };
        let bad = speed > v + tol || (straight && speed < v * (1.0 - bend * bend / 8.0) - tol);
        if straight || speed > v {
            t.measure((speed - v).abs(), || ctx.at(i + 1, None));
        }
        if bad {
            t.fail(
                || {
                    let [speed, v] = versus(speed, v, 6);
                    format!(
                        "the nozzle moves at {speed} m/s while extruding; the print speed is \
                         {v} m/s"
                    )
                },
                || ctx.at(i + 1, None),
            );
        }
    }
    let mut out = t.outcome();
    out.unit = "m/s off the print speed";
    out
}
