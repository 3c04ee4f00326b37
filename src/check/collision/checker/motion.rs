//! How far the bodies can move between samples: the chain bound and the tighter local bound
//! of `docs/collision.md`, linear in the joint steps.

use nalgebra::Vector3;

use super::Placed;
use crate::kinematics::{BasePose, Joints};
use crate::robot::Body;

/// A robot configuration: base pose and arm joints.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Config {
    /// Base pose.
    pub base: BasePose,
    /// Arm joints.
    pub arm: Joints,
}

impl Config {
    /// Linear interpolation, as an executor replays the trajectory between samples.
    #[inline]
    pub fn lerp(&self, other: &Config, f: f64) -> Config {
        let l = |a: f64, b: f64| a + (b - a) * f;
        Config {
            base: BasePose {
                x: l(self.base.x, other.base.x),
                y: l(self.base.y, other.base.y),
                theta: l(self.base.theta, other.base.theta),
            },
            arm: self.arm + (other.arm - self.arm) * f,
        }
    }
}

/// Upper bound on how far any point of `body` moves while the configuration goes linearly
/// from `a` to `b`, from the chain lengths alone: base translation, plus each joint step times
/// the body's reach from that joint's axis in any configuration.
#[inline]
pub fn motion_bound(body: &Body, a: &Config, b: &Config) -> f64 {
    let mut m = a.base.distance_to(&b.base) + (b.base.theta - a.base.theta).abs() * body.reach[0];
    for j in 0..6 {
        m += (b.arm[j] - a.arm[j]).abs() * body.reach[1 + j];
    }
    m
}

/// How far each coordinate of a configuration moves along a path: for one linear step the
/// absolute change, for a path of steps the sum of theirs (the total variation). The motion
/// bounds are linear in these, so they hold for a path through several samples as for one
/// step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct Steps {
    /// Base translation in the plane, m.
    xy: f64,
    /// Base yaw, rad.
    yaw: f64,
    /// Base yaw plus J1 (two rotations about parallel vertical axes), rad.
    yaw_j1: f64,
    /// Each arm joint, rad.
    arm: [f64; 6],
}

impl Steps {
    /// The step from `a` to `b`, moved linearly.
    #[inline]
    pub(super) fn between(a: &Config, b: &Config) -> Steps {
        let dth = b.base.theta - a.base.theta;
        Steps {
            xy: a.base.distance_to(&b.base),
            yaw: dth.abs(),
            yaw_j1: (dth + (b.arm[0] - a.arm[0])).abs(),
            arm: std::array::from_fn(|j| (b.arm[j] - a.arm[j]).abs()),
        }
    }

    /// How far a point at `radius` from the base centre, fixed to the base, travels in the
    /// plane along the path (bounds the footprint's corners).
    #[inline]
    pub(super) fn planar_path(&self, radius: f64) -> f64 {
        self.xy + self.yaw * radius
    }

    /// Appends `other` to the path.
    #[inline]
    pub(super) fn add(&mut self, other: &Steps) {
        self.xy += other.xy;
        self.yaw += other.yaw;
        self.yaw_j1 += other.yaw_j1;
        for j in 0..6 {
            self.arm[j] += other.arm[j];
        }
    }
}

/// The tighter bound the checker uses, for `step`, one linear step of a path whose steps sum
/// to `whole` and that ends at the configuration where the body was placed: the
/// distance of the body from each joint axis is taken there (its bounding sphere) plus how far
/// the joints after that one can change it along the whole path, never more than the chain
/// bound. `joints` restricts the sum to the joints that move the body relative to another one
/// (a pair), with no base term; `None` counts the base and every joint (world motion). For a
/// path of one step, `whole` is `step`.
///
/// `partial[j]`, when given, receives the sum over the joints from `j` on, before any base
/// term: the pair bound for joints `j..` (the joints past the body's frame add nothing, and
/// the sum runs in the same order), so the pairs of a body need no loop of their own.
#[inline]
#[allow(clippy::too_many_arguments)]
pub(super) fn tight_motion(
    body: &Body,
    yaw_j1: Option<f64>,
    axis_dist: &[f64; 7],
    whole: &Steps,
    step: &Steps,
    joints: Option<(usize, usize)>,
    mut partial: Option<&mut [f64; 7]>,
) -> f64 {
    let (lo, hi) = joints.unwrap_or((0, 6));
    let dist = |k: usize| axis_dist[k];
    let mut tail = 0.0;
    let mut m = 0.0;
    // Per-radian bound of joint 0 (J1), kept to combine it with the base yaw below.
    let mut j1 = (0.0, 0.0);
    for j in (lo..hi).rev() {
        let dq = step.arm[j];
        if dq > 0.0 && body.reach[1 + j] > 0.0 {
            let per = (dist(1 + j) + tail).min(body.reach[1 + j]);
            m += dq * per;
            if j == 0 {
                j1 = (dq, per);
            }
        }
        tail += whole.arm[j] * body.reach[1 + j];
        if let Some(p) = partial.as_deref_mut() {
            p[j] = m;
        }
    }
    if joints.is_none() {
        m += step.xy;
        if step.yaw != 0.0 {
            let separate = step.yaw * (dist(0) + tail).min(body.reach[0]);
            // J1 turns about a vertical axis, parallel to the base yaw, and while printing
            // it turns against the base: the two rotations compose into one by their sum
            // about J1's axis plus the yaw carrying that axis round the base centre. Taken
            // apart, their bounds would add up instead of cancelling.
            let combined = match yaw_j1 {
                Some(offset) if j1.0 > 0.0 => step.yaw_j1 * j1.1 + step.yaw * offset - j1.0 * j1.1,
                _ => f64::INFINITY,
            };
            m += separate.min(combined);
        }
    }
    m
}

/// Farthest point of body `i` from each axis (base yaw, J1 … J6) as placed: the bounding
/// sphere or the bounding capsule, whichever gives less (distance from a line is convex along
/// the capsule's segment, so it is largest at an end).
#[inline]
pub(super) fn axis_distances(body: &Body, placed: &Placed, i: usize) -> [f64; 7] {
    let (centre, (e0, e1)) = (&placed.centres[i], &placed.cores[i]);
    let from_axis_sq = |k: usize, p: &Vector3<f64>| {
        let (o, d) = &placed.axes[k];
        let v = p - o;
        if k == 0 {
            // The base yaw axis is vertical (see `place`): the general form's other terms
            // are exact zeros, so these are its bits, at a third of its arithmetic.
            v.x * v.x + v.y * v.y
        } else {
            (v - d * v.dot(d)).norm_squared()
        }
    };
    let mut out = [0.0; 7];
    for (k, o) in out.iter_mut().enumerate() {
        if body.reach[k] > 0.0 {
            // One root for both capsule ends: the root is monotone (and correctly rounded).
            let ends = from_axis_sq(k, e0).max(from_axis_sq(k, e1)).sqrt();
            *o = (from_axis_sq(k, centre).sqrt() + body.sphere.1).min(ends + body.core.2);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::super::place;
    use super::*;

    #[test]
    fn pair_motion_from_the_world_bound_is_the_pair_bound_bit_for_bit() {
        let robot = crate::robot::Robot::builtin().unwrap();
        let model = &robot.collision;
        let n = model.bodies.len();
        let mut placed = Placed::new(n);
        let config = |k: f64| Config {
            base: BasePose {
                x: 0.1 * k,
                y: -0.05 * k,
                theta: 0.3 * k,
            },
            arm: Joints::new(0.2, -0.4, 1.1, 0.3, -0.9, 0.5) + Joints::repeat(0.07 * k),
        };
        for k in 0..20 {
            let (a, b) = (config(k as f64), config(k as f64 + 0.37));
            place(
                model,
                &robot.arm,
                &super::super::Mount::flat(robot.base.link_height),
                &b,
                &mut placed,
            );
            let mut partial = vec![[0.0; 7]; n];
            let dist: Vec<[f64; 7]> = (0..n)
                .map(|i| axis_distances(&model.bodies[i], &placed, i))
                .collect();
            for (i, body) in model.bodies.iter().enumerate() {
                let yaw = model.yaw_j1;
                let step = Steps::between(&a, &b);
                tight_motion(
                    body,
                    yaw,
                    &dist[i],
                    &step,
                    &step,
                    None,
                    Some(&mut partial[i]),
                );
            }
            for p in &model.pairs {
                let body = &model.bodies[p.b];
                let step = Steps::between(&a, &b);
                let direct =
                    tight_motion(body, None, &dist[p.b], &step, &step, Some(p.joints), None);
                assert_eq!(
                    direct.to_bits(),
                    partial[p.b][p.joints.0].to_bits(),
                    "{p:?}"
                );
            }
        }
    }
}
