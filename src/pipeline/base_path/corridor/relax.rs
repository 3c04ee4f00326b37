//! The second way of following a lattice path (`--corridor-method relax`): the lattice's
//! poses relaxed inside the corridor instead of averaged blind.
//!
//! **Why.** The kernel ([`super::smooth`]) averages the lattice path without looking at the
//! corridor, then checks the result: where the average cuts a corner out of reach or into a
//! wall, the whole candidate fails and a narrower kernel or a wider margin is tried. The
//! relaxation smooths as much (the same spread along `s`) but stays inside: each step moves
//! every pose toward the mean of its neighbours (a Jacobi step of the discrete Laplacian, the
//! gradient of the path's squared length, a taut string in the corridor), and a pose whose
//! step would leave the corridor (reach below the lattice's least margin, or the footprint
//! nearer a wall than the candidate keeps) stays where it was for that step. So it bends
//! where the corridor binds and is as smooth as the kernel elsewhere.
//!
//! **How many steps.** A step of weight α spreads a pose over a variance of α stations²; the
//! triangular kernel of half-width `h` (two boxes of `2h + 1`) over `2h(h + 1)/3`. The
//! relaxation takes as many steps as give the kernel's spread, for the position at the
//! kernel's width and for the heading at twice it, as the kernel does.

use super::lattice::{Blocked, Field, Lattice, MIN_REACH};
use super::smooth::CorridorPath;
use crate::kinematics::BasePose;
use crate::pipeline::nozzle_path::BlendedContour;
use crate::types::CorridorMethod;

/// Weight of a step toward the neighbours' mean (stable below 1).
const ALPHA: f64 = 0.5;

impl Lattice<'_> {
    /// The base path of `contour` along the lattice states `chosen` of its `field` by
    /// `method`, smoothed over `window` (m of nozzle travel), its poses keeping the footprint
    /// `keep` from every wall (the relaxation), and checked.
    pub(super) fn follow(
        &self,
        method: CorridorMethod,
        (contour, field, chosen): (&BlendedContour, &Field, &[usize]),
        window: f64,
        keep: f64,
    ) -> Result<CorridorPath, Blocked> {
        match method {
            CorridorMethod::Kernel => self.smooth(contour, field, chosen, window),
            CorridorMethod::Relax => {
                let poses = self.relax(field, chosen, window, keep);
                self.finish(contour, field, poses)
            }
        }
    }

    /// The lattice path's poses relaxed inside the corridor (see the module doc).
    fn relax(&self, field: &Field, chosen: &[usize], window: f64, keep: f64) -> Vec<BasePose> {
        let (n, st, frame) = (field.st.len(), &field.st, &field.frame);
        let mut p: Vec<BasePose> = (0..n)
            .map(|k| self.pose(field.grid, &st[k].0, frame[k], chosen[k]))
            .collect();
        let h = ((0.5 * window / field.ds).round() as usize).max(1) as f64;
        let steps = |h: f64| (2.0 * h * (h + 1.0) / 3.0 / ALPHA).round() as usize;
        let (xy_steps, theta_steps) = (steps(h), steps(2.0 * h));
        let admissible = |pose: &BasePose, k: usize| {
            self.reach_at(pose, &st[k].0) >= MIN_REACH
                && self.walls.footprint_distance(pose, self.need, keep) >= keep
        };
        let mut next = p.clone();
        for step in 0..xy_steps.max(theta_steps) {
            for k in 0..n {
                let (a, b) = neighbours(&p, k, field.closed, field.turn);
                let mut q = p[k];
                if step < xy_steps {
                    q.x += ALPHA * (0.5 * (a.x + b.x) - q.x);
                    q.y += ALPHA * (0.5 * (a.y + b.y) - q.y);
                }
                if step < theta_steps {
                    q.theta += ALPHA * (0.5 * (a.theta + b.theta) - q.theta);
                }
                next[k] = if admissible(&q, k) { q } else { p[k] };
            }
            std::mem::swap(&mut p, &mut next);
        }
        p
    }
}

/// The poses before and after station `k`: a closed path wraps (its heading a turn on), an
/// open one holds its ends.
fn neighbours(p: &[BasePose], k: usize, closed: bool, turn: f64) -> (BasePose, BasePose) {
    let n = p.len();
    let shifted = |q: BasePose, by: f64| BasePose {
        theta: q.theta + by,
        ..q
    };
    let before = match (k, closed) {
        (0, true) => shifted(p[n - 1], -turn),
        (0, false) => p[0],
        _ => p[k - 1],
    };
    let after = match (k + 1 == n, closed) {
        (true, true) => shifted(p[0], turn),
        (true, false) => p[n - 1],
        _ => p[k + 1],
    };
    (before, after)
}
