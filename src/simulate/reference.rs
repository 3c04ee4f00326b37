//! The plan on the control grid: checked, repeated for laps, resampled.

use nalgebra::Vector3;

use super::{PlannedSample, SimConfig, SimError};
use crate::geometry::angle::wrap_angle;
use crate::kinematics::Joints;

/// Upper bound on control steps (about 5.8 days at 100 Hz), so a bad plan cannot exhaust memory.
const MAX_STEPS: usize = 50_000_000;

/// The reference on the control grid.
pub(super) struct Reference {
    pub t: Vec<f64>,
    pub pose: Vec<Vector3<f64>>,
    pub vel: Vec<Vector3<f64>>,
    pub nozzle: Vec<Vector3<f64>>,
    pub layer: Vec<u32>,
    pub lap: Vec<u32>,
    pub extruding: Vec<bool>,
    /// Planned arm joints and their velocities, when the plan carries them.
    pub arm: Option<Vec<(Joints, Joints)>>,
}

/// Refuses an empty plan, non-finite values and time that does not increase.
pub(super) fn check_plan(plan: &[PlannedSample]) -> Result<(), SimError> {
    if plan.is_empty() {
        return Err(SimError::EmptyPlan);
    }
    for (index, s) in plan.iter().enumerate() {
        let nf = |field| SimError::NonFinite {
            index,
            t: s.t,
            field,
        };
        if !s.t.is_finite() {
            return Err(nf("t"));
        }
        if !s.base.iter().all(|v| v.is_finite()) {
            return Err(nf("base"));
        }
        if !s.base_vel.iter().all(|v| v.is_finite()) {
            return Err(nf("base_vel"));
        }
        if !s.nozzle.iter().all(|v| v.is_finite()) {
            return Err(nf("nozzle"));
        }
        if let Some(a) = &s.arm
            && !a.joints.iter().chain(&a.velocities).all(|v| v.is_finite())
        {
            return Err(nf("arm"));
        }
        if index > 0 && s.t <= plan[index - 1].t {
            return Err(SimError::NonMonotonicTime {
                index,
                t: s.t,
                prev: plan[index - 1].t,
            });
        }
    }
    Ok(())
}

/// Repeats the first layer `laps` times (shifting time by its period) and resamples onto the
/// control grid by linear interpolation, with the planned heading unwrapped.
pub(super) fn build_reference(
    plan: &[PlannedSample],
    cfg: &SimConfig,
) -> Result<Reference, SimError> {
    let dt = cfg.dt();
    let src = laps(plan, cfg.laps, dt);
    // Unwrap the heading along the sequence.
    let mut theta = Vec::with_capacity(src.len());
    let mut prev = src[0].2.base[2];
    let mut acc = prev;
    for (_, _, s) in &src {
        acc += wrap_angle(s.base[2] - prev);
        prev = s.base[2];
        theta.push(acc);
    }
    let t0 = src[0].0;
    let span = src[src.len() - 1].0 - t0;
    let steps_f = (span / dt + 1e-9).floor() + 1.0;
    if steps_f.is_nan() || steps_f > MAX_STEPS as f64 {
        return Err(SimError::TooLong {
            steps: steps_f,
            max: MAX_STEPS,
        });
    }
    let steps = steps_f as usize;
    let with_arm = src.iter().all(|(_, _, s)| s.arm.is_some());
    let mut r = Reference {
        t: Vec::with_capacity(steps),
        pose: Vec::with_capacity(steps),
        vel: Vec::with_capacity(steps),
        nozzle: Vec::with_capacity(steps),
        layer: Vec::with_capacity(steps),
        lap: Vec::with_capacity(steps),
        extruding: Vec::with_capacity(steps),
        arm: with_arm.then(|| Vec::with_capacity(steps)),
    };
    let mut i = 0;
    for k in 0..steps {
        let t = t0 + k as f64 * dt;
        while i + 1 < src.len() && src[i + 1].0 <= t {
            i += 1;
        }
        let (ta, lap, a) = src[i];
        let (f, b, thb) = if i + 1 < src.len() {
            let tb = src[i + 1].0;
            (
                ((t - ta) / (tb - ta)).clamp(0.0, 1.0),
                src[i + 1].2,
                theta[i + 1],
            )
        } else {
            (0.0, a, theta[i])
        };
        let lerp = |x: &[f64; 3], y: &[f64; 3]| Vector3::from_fn(|a, _| x[a] + f * (y[a] - x[a]));
        let mut pose = lerp(&a.base, &b.base);
        pose.z = theta[i] + f * (thb - theta[i]);
        r.t.push(t);
        r.pose.push(pose);
        r.vel.push(lerp(&a.base_vel, &b.base_vel));
        r.nozzle.push(lerp(&a.nozzle, &b.nozzle));
        r.layer.push(a.layer);
        r.lap.push(lap);
        r.extruding.push(a.extruding);
        if let (Some(out), Some(qa), Some(qb)) = (r.arm.as_mut(), &a.arm, &b.arm) {
            let l6 = |x: &[f64; 6], y: &[f64; 6]| Joints::from_fn(|j, _| x[j] + f * (y[j] - x[j]));
            out.push((
                l6(&qa.joints, &qb.joints),
                l6(&qa.velocities, &qb.velocities),
            ));
        }
    }
    Ok(r)
}

/// `(t, lap, sample)` in order: the plan, or its first layer `laps` times.
fn laps(plan: &[PlannedSample], laps: u32, dt: f64) -> Vec<(f64, u32, PlannedSample)> {
    if laps <= 1 {
        return plan.iter().map(|s| (s.t, 0, *s)).collect();
    }
    let first = plan[0].layer;
    let lap: Vec<PlannedSample> = plan
        .iter()
        .copied()
        .take_while(|s| s.layer == first)
        .collect();
    let n = lap.len();
    let span = lap[n - 1].t - lap[0].t;
    let gap = if n > 1 {
        lap[n - 1].t - lap[n - 2].t
    } else {
        dt
    };
    let period = span + gap;
    let mut src = Vec::with_capacity(n * laps as usize);
    for l in 0..laps {
        let shift = l as f64 * period;
        src.extend(lap.iter().map(|s| (s.t + shift, l, *s)));
    }
    src
}
