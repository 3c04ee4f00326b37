//! The arm's inverse reachability map: how comfortably the arm reaches a nozzle-down pose at
//! each horizontal position relative to the base, the same wherever the base stands.

use nalgebra::Point3;

use crate::kinematics::{BasePose, Joints, base_transform, nozzle_down};
use crate::robot::Robot;

/// Grid step of the map, m. A query takes the worst of the four nodes around it, so a point
/// the map calls reachable has every node within one step of it reachable; the joint margins
/// change by a few percent over 4 cm, and the driver solves the exact IK at every sample.
pub(super) const STEP: f64 = 0.04;

/// Half-width of the square the map covers around the base centre, m (beyond the reach of
/// the VS-087, 0.905 m from its shoulder, and its mount's offset).
const HALF: f64 = 1.4;

/// Nozzle rotations about its axis tried at each node (every 10°): the nozzle is round, so
/// the best is kept.
const ROTATIONS: usize = 36;

/// The smallest normalised joint-limit margin the arm keeps, at the best nozzle rotation,
/// over the lowest and the highest tip height, at each node of a grid in the base frame.
#[derive(Clone, Debug)]
pub(super) struct ReachMap {
    n: usize,
    score: Vec<f32>,
}

impl ReachMap {
    /// The map of `robot`'s arm in its print class, for tips at heights `z_low` to `z_high`.
    pub(super) fn new(robot: &Robot, z_low: f64, z_high: f64) -> ReachMap {
        let n = (2.0 * HALF / STEP).round() as usize + 1;
        let arm = &robot.arm;
        let margin = |q: &Joints| arm.least_limit_margin(q);
        let base = base_transform(&BasePose::default(), robot.base.link_height);
        let mut score = vec![0.0f32; n * n];
        for iy in 0..n {
            for ix in 0..n {
                let (u, v) = (ix as f64 * STEP - HALF, iy as f64 * STEP - HALF);
                let mut worst = f64::INFINITY;
                for z in [z_low, z_high] {
                    let target = base.inverse_transform_point(&Point3::new(u, v, z));
                    let best = (0..ROTATIONS)
                        .filter_map(|k| {
                            let psi = k as f64 * std::f64::consts::TAU / ROTATIONS as f64;
                            arm.inverse_in(&nozzle_down(&target, psi), robot.ik_class)
                        })
                        .map(|q| margin(&q))
                        .fold(0.0, f64::max);
                    worst = worst.min(best);
                }
                score[iy * n + ix] = worst as f32;
            }
        }
        ReachMap { n, score }
    }

    /// The margin at `(u, v)` in the base frame (x forward, y left), m: the worst of the grid
    /// nodes around it; 0 where the arm does not reach.
    pub(super) fn at(&self, u: f64, v: f64) -> f64 {
        let (fx, fy) = ((u + HALF) / STEP, (v + HALF) / STEP);
        if fx < 0.0 || fy < 0.0 {
            return 0.0;
        }
        let (ix, iy) = (fx.floor() as usize, fy.floor() as usize);
        if ix + 1 >= self.n || iy + 1 >= self.n {
            return 0.0;
        }
        let s = |x: usize, y: usize| self.score[y * self.n + x];
        s(ix, iy)
            .min(s(ix + 1, iy))
            .min(s(ix, iy + 1))
            .min(s(ix + 1, iy + 1)) as f64
    }
}
