//! Certification of the motion between two measured samples: both ends' bound, else the
//! interval split at its samples and then halved (`docs/collision.md`).

use super::motion::{Steps, tight_motion};
use super::{CollisionChecker, Hit, Knot, MAX_DEPTH, MIN_MOTION, Query, Which, place};
use super::{Config, Here};
use crate::robot::ClearanceClass;
use crate::types::Violation;

impl CollisionChecker<'_> {
    /// The motion bound of query `q` from sample `from` to sample `to` of the interval being
    /// measured: for the whole interval the one taken when it was measured, for a part the
    /// sum over its steps (each within the whole path's axis distances).
    pub(super) fn path_motion(&self, q: Query, from: usize, to: usize) -> f64 {
        let (body, joint) = match q {
            Query::Pair(k) => {
                let p = self.model.pairs[k];
                (p.b, Some(p.joints.0))
            }
            Query::Floor(b) | Query::Specimen(b) => (b, None),
        };
        let floor = match q {
            Query::Floor(_) => self.mount.floor_factor(),
            _ => 1.0,
        };
        if (from, to) == (0, self.pending.len()) {
            return joint.map_or(self.motion[body] * floor, |j| self.pair_motion[body][j]);
        }
        let mut m = 0.0;
        for k in from..to {
            let step = Steps::between(&self.knot(k).cfg, &self.knot(k + 1).cfg);
            let mut partial = [0.0; 7];
            let b = &self.model.bodies[body];
            let world = tight_motion(
                b,
                self.mount.yaw_j1(self.model.yaw_j1),
                &self.axis_dist[body],
                &self.whole,
                &step,
                None,
                Some(&mut partial),
            ) + self.mount.drift(b.reach[0], &step);
            m += joint.map_or(world * floor, |j| partial[j]);
        }
        m
    }

    /// Sample `i` of the interval being measured (0 is the last one measured).
    pub(super) fn knot(&self, i: usize) -> Knot {
        match i {
            0 => self.last.expect("an interval starts at a measured sample"),
            _ => self.pending[i - 1],
        }
    }

    /// Certifies samples `a.0` to `b.0` of the interval being measured, their clearances
    /// `a.1` and `b.1`, along the path through the samples between: with both ends' bound,
    /// else by measuring the sample in the middle and certifying each half, down to single
    /// steps, which [`CollisionChecker::certify`] halves.
    pub(super) fn certify_path(
        &mut self,
        q: Query,
        class: ClearanceClass,
        a: (usize, f64),
        b: (usize, f64),
        depth: u32,
    ) -> Result<(), Box<Violation>> {
        let m = self.path_motion(q, a.0, b.0);
        let (start, end) = (self.knot(a.0), self.knot(b.0));
        let (ca, ta) = (start.cfg, start.here.t);
        let (cb, end) = (end.cfg, end.here);
        if b.0 - a.0 == 1 {
            return self.certify(q, class, (ca, ta, a.1), (cb, end.t, b.1), m, &end, depth);
        }
        let thr = self.model.params.threshold(class);
        if 0.5 * (a.1 + b.1 - m) >= thr {
            return Ok(());
        }
        if self.budget == 0 {
            let hit = Hit {
                d: 0.5 * (a.1 + b.1 - m),
                point: [f64::NAN; 3],
                layers: None,
            };
            let between = Some((0.5 * (ta + end.t), true, start.here.index));
            return Err(self.violation(q, class, &hit, &end, between));
        }
        self.budget -= 1;
        let mid = (a.0 + b.0) / 2;
        let knot = self.pending[mid - 1];
        place(
            self.model,
            self.arm,
            &self.mount,
            &knot.cfg,
            &mut self.scratch,
        );
        let dm = match self.exact(q, Which::Scratch, thr + m, thr + m) {
            Ok(h) => {
                self.record(q, class, &h, knot.here.t, &knot.here);
                if h.d < thr {
                    return Err(self.violation(q, class, &h, &knot.here, None));
                }
                h.d
            }
            Err(lb) => lb,
        };
        self.certify_path(q, class, a, (mid, dm), depth + 1)?;
        self.certify_path(q, class, (mid, dm), b, depth + 1)
    }

    #[allow(clippy::too_many_arguments)]
    pub(super) fn certify(
        &mut self,
        q: Query,
        class: ClearanceClass,
        a: (Config, f64, f64),
        b: (Config, f64, f64),
        m: f64,
        here: &Here,
        depth: u32,
    ) -> Result<(), Box<Violation>> {
        let thr = self.model.params.threshold(class);
        if 0.5 * (a.2 + b.2 - m) >= thr {
            return Ok(());
        }
        let mid = a.0.lerp(&b.0, 0.5);
        let tm = 0.5 * (a.1 + b.1);
        if m <= MIN_MOTION || depth >= MAX_DEPTH || self.budget == 0 {
            let hit = Hit {
                d: 0.5 * (a.2 + b.2 - m),
                point: [f64::NAN; 3],
                layers: None,
            };
            let v = self.violation(
                q,
                class,
                &hit,
                here,
                Some((tm, true, here.index.saturating_sub(1))),
            );
            return Err(v);
        }
        self.budget -= 1;
        place(self.model, self.arm, &self.mount, &mid, &mut self.scratch);
        let dm = match self.exact(q, Which::Scratch, thr + m, thr + m) {
            Ok(h) => {
                self.record(q, class, &h, tm, here);
                if h.d < thr {
                    return Err(self.violation(
                        q,
                        class,
                        &h,
                        here,
                        Some((tm, false, here.index.saturating_sub(1))),
                    ));
                }
                h.d
            }
            Err(lb) => lb,
        };
        self.certify(q, class, a, (mid, tm, dm), 0.5 * m, here, depth + 1)?;
        self.certify(q, class, (mid, tm, dm), b, 0.5 * m, here, depth + 1)
    }
}
