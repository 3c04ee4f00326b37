//! Stage 5: every sample is checked, and the worst margin of each check is kept with its place.
//!
//! A check that fails stops the plan with a [`Violation`] naming the check, the joint where one
//! is involved, the layer, the time and the place. A plan is only a success when every sample
//! passed every check, so a broken limit can never be reported as a success.

mod clearance;
pub mod collision;

pub use clearance::{Clearance2d, NearWalls};

use nalgebra::Vector3;

use crate::kinematics::{Arm, BasePose, IkClass, Joints};
use crate::types::{Breach, Extreme, Location, Margins, Sample, Violation};
use clearance::Footprint;

/// Thresholds beyond which a plan fails.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Thresholds {
    /// Largest tip position error, m.
    pub max_tracking_error: f64,
    /// Largest nozzle axis tilt, rad.
    pub max_axis_error: f64,
    /// Smallest gap between base footprint and bead edge, m.
    pub min_base_clearance: f64,
}

/// Second and third derivatives at a sample, by finite differences of the samples.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dynamics {
    /// Arm joint accelerations, rad/s².
    pub arm_acceleration: Joints,
    /// Arm joint jerks, rad/s³.
    pub arm_jerk: Joints,
    /// World-frame base acceleration: ax, ay (m/s²), alpha (rad/s²).
    pub base_acceleration: Vector3<f64>,
}

/// Everything a sample is checked with, besides the sample itself.
#[derive(Clone, Copy, Debug)]
pub struct SampleContext {
    /// Sample index.
    pub index: usize,
    /// Distance along the contour, m.
    pub along: f64,
    /// Tip position error, m.
    pub position_error: f64,
    /// Nozzle axis tilt, rad.
    pub axis_error: f64,
    /// Task manipulability.
    pub manipulability: f64,
    /// Accelerations and jerks.
    pub dynamics: Dynamics,
}

/// Checks samples one by one and keeps the worst margins.
pub struct Checker<'a> {
    arm: &'a Arm,
    names: &'a [String; 9],
    class: IkClass,
    limits: Limits,
    thresholds: Thresholds,
    clearance: &'a Clearance2d,
    margins: Margins,
    /// A lower bound on the current base clearance, and the pose it was last updated at.
    gap_bound: f64,
    last_pose: Option<BasePose>,
    near_walls: NearWalls,
    /// Whether the smallest base clearance is kept exact (else only violations are sought).
    exact_minimum: bool,
}

/// Rate limits beyond the URDF's positions and velocities.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// Base velocity limits in the base frame: vx, vy, omega.
    pub base_velocity: Vector3<f64>,
    /// Base acceleration limits in the base frame: ax, ay, alpha.
    pub base_acceleration: Vector3<f64>,
    /// Arm joint acceleration limits.
    pub arm_acceleration: Joints,
}

/// The sample being checked, and how to say where it is.
struct Here<'s> {
    s: &'s Sample,
    ctx: &'s SampleContext,
    names: &'s [String; 9],
}

impl Here<'_> {
    /// The sample's place, with `joint` (an index into the moving joints) when one is
    /// involved (made only when kept or reported).
    fn at(&self, joint: Option<usize>) -> Location {
        Location {
            t: self.s.t,
            sample: self.ctx.index,
            layer: self.s.layer,
            along: self.ctx.along,
            x: self.s.nozzle.x,
            y: self.s.nozzle.y,
            joint: joint.map(|j| self.names[j].clone()),
            during: None,
        }
    }

    fn fail(&self, breach: Breach, joint: Option<usize>) -> Result<(), Box<Violation>> {
        Err(Box::new(Violation {
            breach,
            at: self.at(joint),
        }))
    }
}

/// Puts `value` in `slot` if it is a new extreme, with its location (made only then).
/// Inlined: a sample takes fourteen of these, and as calls they were not.
#[inline(always)]
fn keep(slot: &mut Option<Extreme>, value: f64, at: impl FnOnce() -> Location, smaller: bool) {
    let better = match slot {
        None => true,
        Some(e) => {
            if smaller {
                value < e.value
            } else {
                value > e.value
            }
        }
    };
    if better {
        *slot = Some(Extreme { value, at: at() });
    }
}

impl<'a> Checker<'a> {
    /// A checker for a plan that must stay in `class`.
    pub fn new(
        arm: &'a Arm,
        names: &'a [String; 9],
        class: IkClass,
        limits: Limits,
        thresholds: Thresholds,
        clearance: &'a Clearance2d,
    ) -> Checker<'a> {
        Checker {
            arm,
            names,
            class,
            limits,
            thresholds,
            clearance,
            margins: Margins::default(),
            gap_bound: f64::NEG_INFINITY,
            last_pose: None,
            near_walls: NearWalls::default(),
            exact_minimum: true,
        }
    }

    /// Makes the checker look for violations only, for a dry run that just asks whether a plan
    /// passes: the base clearance is then measured only where it may be below its threshold,
    /// not also wherever it may be below the smallest so far. The violations found are the
    /// same; the margins' `base_clearance` is then only an upper bound of the true minimum
    /// (the speed searches read none of it).
    pub fn violations_only(mut self) -> Self {
        self.exact_minimum = false;
        self
    }

    /// The worst margins so far.
    pub fn margins(&self) -> &Margins {
        &self.margins
    }

    /// Consumes the checker, returning the margins.
    pub fn into_margins(self) -> Margins {
        self.margins
    }

    /// Checks one sample: each check in turn keeps its worst margin, and the first that
    /// fails stops the plan.
    pub fn check(&mut self, s: &Sample, ctx: &SampleContext) -> Result<(), Box<Violation>> {
        let here = Here {
            s,
            ctx,
            names: self.names,
        };
        self.joint_positions(&here)?;
        self.joint_velocities(&here)?;
        // The base's limits hold in its own frame: one sine and cosine serve every check.
        let heading = crate::geometry::trig::sin_cos(s.base.theta);
        self.base_velocity(&here, heading)?;
        self.joint_accelerations(&here)?;
        self.base_acceleration(&here, heading)?;
        self.ik_class(&here)?;
        self.tracking(&here)?;
        self.base_clearance(&here, heading)
    }

    #[inline]
    fn joint_positions(&mut self, here: &Here) -> Result<(), Box<Violation>> {
        let (s, lo, hi) = (here.s, self.arm.lower(), self.arm.upper());
        let (jp, pos_margin) = argmin(|i| (s.arm[i] - lo[i]).min(hi[i] - s.arm[i]));
        let at = || here.at(Some(jp + 3));
        keep(
            &mut self.margins.joint_position_margin,
            pos_margin,
            at,
            true,
        );
        if pos_margin < 0.0 {
            let breach = Breach::JointPosition {
                value: s.arm[jp],
                lower: lo[jp],
                upper: hi[jp],
            };
            return here.fail(breach, Some(jp + 3));
        }
        Ok(())
    }

    #[inline]
    fn joint_velocities(&mut self, here: &Here) -> Result<(), Box<Violation>> {
        let (s, vmax) = (here.s, self.arm.max_velocity());
        let (jv, vel_frac) = argmin(|i| -(s.arm_vel[i].abs() / vmax[i]));
        let vel_frac = -vel_frac;
        let at = || here.at(Some(jv + 3));
        keep(
            &mut self.margins.joint_velocity_fraction,
            vel_frac,
            at,
            false,
        );
        if vel_frac > 1.0 {
            let breach = Breach::JointVelocity {
                value: s.arm_vel[jv].abs(),
                limit: vmax[jv],
            };
            return here.fail(breach, Some(jv + 3));
        }
        Ok(())
    }

    #[inline]
    fn base_velocity(&mut self, here: &Here, heading: (f64, f64)) -> Result<(), Box<Violation>> {
        let local = to_base_frame(&here.s.base_vel, heading);
        within_axes(
            here,
            &local,
            &self.limits.base_velocity,
            &mut self.margins.base_velocity_fraction,
            |axis, value, limit| Breach::BaseVelocity { axis, value, limit },
        )
    }

    /// The joints' accelerations, and the jerk that is only reported.
    #[inline]
    fn joint_accelerations(&mut self, here: &Here) -> Result<(), Box<Violation>> {
        let (d, amax) = (&here.ctx.dynamics, &self.limits.arm_acceleration);
        let (ja, acc_frac) = argmin(|i| -(d.arm_acceleration[i].abs() / amax[i]));
        let acc_frac = -acc_frac;
        let at = || here.at(Some(ja + 3));
        keep(
            &mut self.margins.joint_acceleration_fraction,
            acc_frac,
            at,
            false,
        );
        let (jj, jerk) = argmin(|i| -d.arm_jerk[i].abs());
        let at = || here.at(Some(jj + 3));
        keep(&mut self.margins.peak_joint_jerk, -jerk, at, false);
        if acc_frac > 1.0 {
            let breach = Breach::JointAcceleration {
                value: d.arm_acceleration[ja].abs(),
                limit: amax[ja],
            };
            return here.fail(breach, Some(ja + 3));
        }
        Ok(())
    }

    #[inline]
    fn base_acceleration(
        &mut self,
        here: &Here,
        heading: (f64, f64),
    ) -> Result<(), Box<Violation>> {
        let acc = &here.ctx.dynamics.base_acceleration;
        let local = to_base_frame(acc, heading);
        let m = &mut self.margins;
        keep(
            &mut m.peak_base_acceleration,
            local.xy().norm(),
            || here.at(None),
            false,
        );
        let angular = acc.z.abs();
        keep(
            &mut m.peak_base_angular_acceleration,
            angular,
            || here.at(None),
            false,
        );
        within_axes(
            here,
            &local,
            &self.limits.base_acceleration,
            &mut m.base_acceleration_fraction,
            |axis, value, limit| Breach::BaseAcceleration { axis, value, limit },
        )
    }

    /// The IK class, and the distance to each singularity.
    #[inline]
    fn ik_class(&mut self, here: &Here) -> Result<(), Box<Violation>> {
        let (class, sing) = self.arm.class_and_margins(&here.s.arm);
        let m = &mut self.margins;
        keep(
            &mut m.wrist_singularity,
            sing.wrist,
            || here.at(Some(7)),
            true,
        );
        keep(
            &mut m.elbow_singularity,
            sing.elbow,
            || here.at(Some(5)),
            true,
        );
        keep(
            &mut m.shoulder_singularity,
            sing.shoulder,
            || here.at(Some(3)),
            true,
        );
        let manipulability = here.ctx.manipulability;
        keep(
            &mut m.manipulability,
            manipulability,
            || here.at(None),
            true,
        );
        if class != self.class {
            let breach = Breach::IkClass {
                from: self.class,
                to: class,
            };
            return here.fail(breach, None);
        }
        Ok(())
    }

    #[inline]
    fn tracking(&mut self, here: &Here) -> Result<(), Box<Violation>> {
        let (ctx, m) = (here.ctx, &mut self.margins);
        keep(
            &mut m.tracking_position_error,
            ctx.position_error,
            || here.at(None),
            false,
        );
        keep(
            &mut m.tracking_axis_error,
            ctx.axis_error,
            || here.at(None),
            false,
        );
        let limits = &self.thresholds;
        if ctx.position_error > limits.max_tracking_error {
            let breach = Breach::Tracking {
                error: ctx.position_error,
                limit: limits.max_tracking_error,
            };
            return here.fail(breach, None);
        }
        if ctx.axis_error > limits.max_axis_error {
            let breach = Breach::Tilt {
                tilt: ctx.axis_error,
                limit: limits.max_axis_error,
            };
            return here.fail(breach, None);
        }
        Ok(())
    }

    /// The base footprint against the wall. The exact query is skipped while a bound shows the
    /// gap cannot be the smallest yet nor below the threshold: no footprint point moves further
    /// per sample than the centre's step plus the heading step times the footprint's
    /// circumradius.
    #[inline]
    fn base_clearance(&mut self, here: &Here, heading: (f64, f64)) -> Result<(), Box<Violation>> {
        let s = here.s;
        let moved = self.last_pose.map_or(f64::INFINITY, |p: BasePose| {
            s.base.distance_to(&p) + (s.base.theta - p.theta).abs() * self.clearance.circumradius
        });
        self.last_pose = Some(s.base);
        self.gap_bound -= moved;
        // Looking for violations only, no gap needs measuring for the smallest.
        let smallest = match &self.margins.base_clearance {
            _ if !self.exact_minimum => f64::NEG_INFINITY,
            Some(e) => e.value,
            None => f64::INFINITY,
        };
        let minimum = self.thresholds.min_base_clearance;
        if self.gap_bound > smallest && self.gap_bound > minimum {
            return Ok(());
        }
        let frame = Footprint::facing(&s.base, heading);
        let (gap, wall) = (self.clearance).clearance_from(&frame, &mut self.near_walls);
        self.gap_bound = gap;
        keep(
            &mut self.margins.base_clearance,
            gap,
            || here.at(None),
            true,
        );
        if gap < minimum {
            let breach = Breach::BaseClearance {
                gap,
                minimum,
                wall: [wall.x, wall.y],
                base: [s.base.x, s.base.y],
            };
            return here.fail(breach, None);
        }
        Ok(())
    }
}

/// A world-frame planar rate (x, y, yaw) in the frame of a base heading, given by its sine and
/// cosine (one pair serves a sample's velocity and acceleration): the Ridgeback limits its
/// axes in its own frame.
fn to_base_frame(v: &Vector3<f64>, (sn, cs): (f64, f64)) -> Vector3<f64> {
    Vector3::new(cs * v.x + sn * v.y, -sn * v.x + cs * v.y, v.z)
}

/// The base axis of `local` (base frame) using most of its `limit`: that fraction kept in
/// `margin`, and a violation made by `breach(axis, value, limit)` past it.
#[inline]
fn within_axes(
    here: &Here,
    local: &Vector3<f64>,
    limit: &Vector3<f64>,
    margin: &mut Option<Extreme>,
    breach: impl FnOnce(usize, f64, f64) -> Breach,
) -> Result<(), Box<Violation>> {
    let fracs = local.abs().component_div(limit);
    let axis = fracs.imax();
    let frac = fracs[axis];
    keep(margin, frac, || here.at(Some(axis)), false);
    if frac > 1.0 {
        return here.fail(breach(axis, local[axis].abs(), limit[axis]), Some(axis));
    }
    Ok(())
}

/// Index and value of the smallest `f(i)` over the six arm joints.
fn argmin(f: impl Fn(usize) -> f64) -> (usize, f64) {
    (0..6)
        .map(|i| (i, f(i)))
        .fold((0, f64::INFINITY), |b, c| if c.1 < b.1 { c } else { b })
}

/// Central-difference joint velocity at the middle of three samples.
pub fn joint_velocity(prev: &Joints, next: &Joints, span: f64) -> Joints {
    (next - prev) / span
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::{BasePose, Joints};
    use nalgebra::Point3;

    /// The worst axis is taken in the base's frame, kept with its joint's name, and past its
    /// limit it is the breach its check makes.
    #[test]
    fn the_base_axis_nearest_its_limit_is_kept_and_fails_past_it() {
        let names: [String; 9] = std::array::from_fn(|i| format!("axis {i}"));
        let s = Sample {
            t: 1.5,
            layer: 2,
            extruding: true,
            contour: 0,
            base: BasePose {
                x: 0.0,
                y: 0.0,
                theta: std::f64::consts::FRAC_PI_2,
            },
            arm: Joints::zeros(),
            base_vel: Vector3::zeros(),
            arm_vel: Joints::zeros(),
            nozzle: Point3::new(0.3, 0.4, 0.0),
        };
        let ctx = SampleContext {
            index: 7,
            along: 0.25,
            position_error: 0.0,
            axis_error: 0.0,
            manipulability: 1.0,
            dynamics: Dynamics {
                arm_acceleration: Joints::zeros(),
                arm_jerk: Joints::zeros(),
                base_acceleration: Vector3::zeros(),
            },
        };
        let here = Here {
            s: &s,
            ctx: &ctx,
            names: &names,
        };
        // Heading +90°: world +x is the base's −y.
        let heading = crate::geometry::trig::sin_cos(s.base.theta);
        let limit = Vector3::new(1.0, 0.4, 1.0);
        let mut margin = None;
        let local = to_base_frame(&Vector3::new(0.2, 0.1, 0.3), heading);
        let ok = within_axes(&here, &local, &limit, &mut margin, |axis, value, limit| {
            Breach::BaseVelocity { axis, value, limit }
        });
        assert!(ok.is_ok());
        let kept = margin.clone().expect("a margin kept");
        assert!((kept.value - 0.5).abs() < 1e-12, "{kept:?}");
        assert_eq!(kept.at.joint.as_deref(), Some("axis 1"));
        assert_eq!((kept.at.sample, kept.at.layer), (7, 2));

        let local = to_base_frame(&Vector3::new(0.5, 0.1, 0.3), heading);
        let e = within_axes(&here, &local, &limit, &mut margin, |axis, value, limit| {
            Breach::BaseAcceleration { axis, value, limit }
        })
        .unwrap_err();
        match e.breach {
            Breach::BaseAcceleration { axis, value, limit } => {
                assert_eq!(axis, 1);
                assert!(
                    (value - 0.5).abs() < 1e-12 && limit == 0.4,
                    "{value} {limit}"
                );
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(e.at.joint.as_deref(), Some("axis 1"));
        assert!((margin.unwrap().value - 1.25).abs() < 1e-12);
    }
}
