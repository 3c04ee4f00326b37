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
pub(in crate::pipeline::base_path) struct ReachMap {
    n: usize,
    score: Vec<f32>,
}

/// Nodes along each side of the map.
fn nodes() -> usize {
    (2.0 * HALF / STEP).round() as usize + 1
}

/// How the arm reaches the nodes of the map.
struct Nodes<'a> {
    robot: &'a Robot,
    base: nalgebra::Isometry3<f64>,
    z: [f64; 2],
}

impl<'a> Nodes<'a> {
    fn new(robot: &'a Robot, z_low: f64, z_high: f64) -> Nodes<'a> {
        Nodes {
            robot,
            base: base_transform(&BasePose::default(), robot.base.link_height),
            z: [z_low, z_high],
        }
    }

    /// The score of node `(ix, iy)`.
    fn score(&self, ix: usize, iy: usize) -> f32 {
        let (u, v) = (ix as f64 * STEP - HALF, iy as f64 * STEP - HALF);
        let arm = &self.robot.arm;
        let mut worst = f64::INFINITY;
        for z in self.z {
            let target = self.base.inverse_transform_point(&Point3::new(u, v, z));
            let best = (0..ROTATIONS)
                .filter_map(|k| {
                    let psi = k as f64 * std::f64::consts::TAU / ROTATIONS as f64;
                    arm.inverse_in(&nozzle_down(&target, psi), self.robot.ik_class)
                })
                .map(|q: Joints| arm.least_limit_margin(&q))
                .fold(0.0, f64::max);
            worst = worst.min(best);
        }
        worst as f32
    }
}

/// The worst of the scores of the four nodes around `(u, v)` on a map of `n` × `n` nodes; 0
/// off the map.
fn worst_around(n: usize, u: f64, v: f64, score: impl Fn(usize, usize) -> f32) -> f64 {
    let (fx, fy) = ((u + HALF) / STEP, (v + HALF) / STEP);
    if fx < 0.0 || fy < 0.0 {
        return 0.0;
    }
    let (ix, iy) = (fx.floor() as usize, fy.floor() as usize);
    if ix + 1 >= n || iy + 1 >= n {
        return 0.0;
    }
    score(ix, iy)
        .min(score(ix + 1, iy))
        .min(score(ix, iy + 1))
        .min(score(ix + 1, iy + 1)) as f64
}

impl ReachMap {
    /// [`HALF`], for the other strategies: the map covers `[-HALF, HALF]²` about the base
    /// centre.
    pub(in crate::pipeline::base_path) const HALF: f64 = HALF;

    /// The map of `robot`'s arm in its print class, for tips at heights `z_low` to `z_high`.
    pub(in crate::pipeline::base_path) fn new(robot: &Robot, z_low: f64, z_high: f64) -> ReachMap {
        let n = nodes();
        let at = Nodes::new(robot, z_low, z_high);
        let mut score = vec![0.0f32; n * n];
        for iy in 0..n {
            for ix in 0..n {
                score[iy * n + ix] = at.score(ix, iy);
            }
        }
        ReachMap { n, score }
    }

    /// The margin at `(u, v)` in the base frame (x forward, y left), m: the worst of the grid
    /// nodes around it; 0 where the arm does not reach.
    pub(in crate::pipeline::base_path) fn at(&self, u: f64, v: f64) -> f64 {
        worst_around(self.n, u, v, |x, y| self.score[y * self.n + x])
    }
}

/// [`ReachMap`] with each node solved when first asked for: for a few queries (a small
/// specimen's stances), which touch a few of its 5,000 nodes.
pub(in crate::pipeline::base_path) struct LazyReach<'a> {
    nodes: Nodes<'a>,
    n: usize,
    /// Each node's score, NaN until solved.
    score: std::cell::RefCell<Vec<f32>>,
}

impl<'a> LazyReach<'a> {
    /// [`ReachMap::new`], nothing solved yet.
    pub(in crate::pipeline::base_path) fn new(
        robot: &'a Robot,
        z_low: f64,
        z_high: f64,
    ) -> LazyReach<'a> {
        let n = nodes();
        LazyReach {
            nodes: Nodes::new(robot, z_low, z_high),
            n,
            score: std::cell::RefCell::new(vec![f32::NAN; n * n]),
        }
    }

    /// [`ReachMap::at`].
    pub(in crate::pipeline::base_path) fn at(&self, u: f64, v: f64) -> f64 {
        let n = self.n;
        worst_around(n, u, v, |x, y| {
            let known = self.score.borrow()[y * n + x];
            if !known.is_nan() {
                return known;
            }
            let s = self.nodes.score(x, y);
            self.score.borrow_mut()[y * n + x] = s;
            s
        })
    }
}
