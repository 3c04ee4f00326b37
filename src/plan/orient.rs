//! The layers' directions for the hose: each arrangement of [`hose::arrangements`] in turn,
//! its timeline's base poses run through the winding, until one keeps within the limit.
//! Only setpoints are evaluated (no IK): the samples of the plan are these setpoints, the base
//! held still during the moves to and from park, so the winding the plan then tracks
//! ([`super::execute`]) is the one found here.

use std::sync::Arc;

use nalgebra::Point2;

use super::timeline;
use crate::pipeline::base_path::{BaseMotion, Setup};
use crate::pipeline::hose::{self, Hose, HoseError};
use crate::pipeline::job::Job;
use crate::pipeline::timeline::Timeline;

/// Where an arrangement's winding first breaks the limit, and its largest winding.
struct Breach {
    peak: f64,
    layer: u32,
    t: f64,
    at: Point2<f64>,
}

/// The timeline of `job` on `motion` at `rate`, with the layers' closed contours turned so the
/// hose stays within its limit (the job as it is when there is no limit, or when it keeps
/// within it already).
pub(super) fn oriented_timeline(
    job: &Job,
    motion: &Arc<dyn BaseMotion>,
    setup: &Setup,
    rate: f64,
    hose: &Hose,
) -> Result<Timeline, HoseError> {
    let build = |j: &Job| timeline(j, Arc::clone(motion), setup, rate);
    let Some(limit) = hose.limit else {
        return Ok(build(job));
    };
    let any_closed = job.contours.iter().any(|c| c.closed);
    let arrangements = if any_closed {
        hose::arrangements(job.layers.len(), limit)
    } else {
        vec![(job.layers.len(), false)]
    };
    let mut best: Option<Breach> = None;
    for &arrangement in &arrangements {
        let j = job.with_directions(|k| hose::clockwise(k, arrangement));
        let timeline = build(&j);
        match breach(&timeline, hose) {
            None => return Ok(timeline),
            Some(b) => {
                if best.as_ref().is_none_or(|a| b.peak < a.peak) {
                    best = Some(b);
                }
            }
        }
    }
    let b = best.expect("at least one arrangement is tried");
    Err(HoseError::Unwindable {
        turns: b.peak,
        limit,
        layer: b.layer,
        t: b.t,
        x: b.at.x,
        y: b.at.y,
        tried: if any_closed {
            format!(
                "{} arrangements of the layers' directions tried",
                arrangements.len()
            )
        } else {
            "no closed contour to turn".into()
        },
    })
}

/// Where `timeline`'s base first winds the hose beyond its limit, if it does.
fn breach(timeline: &Timeline, hose: &Hose) -> Option<Breach> {
    let mut winding = hose.winding();
    let mut first: Option<Breach> = None;
    for i in 0..timeline.len() {
        let sp = timeline.setpoint(i);
        let at = Point2::new(sp.base.x, sp.base.y);
        winding.push(at);
        if first.is_none() && winding.over() {
            first = Some(Breach {
                peak: 0.0,
                layer: sp.layer,
                t: sp.t,
                at,
            });
        }
    }
    first.map(|b| Breach {
        peak: winding.peak(),
        ..b
    })
}
