//! A contour's searched base path from its lattice path: the lattice's world poses averaged
//! along `s` by a triangular kernel (the base's velocity and acceleration then bounded as for
//! the ring), interpolated by Catmull–Rom, and checked again at every half station where the
//! nozzle goes (an open wall's leads included): footprint and reach.

use super::lattice::{Blocked, Field, Lattice, STATION, triangular};
use crate::geometry::profile::catmull_rom;
use crate::kinematics::BasePose;
use crate::pipeline::nozzle_path::BlendedContour;

/// A contour's searched base path, as smoothed poses at its stations.
#[derive(Clone, Debug)]
pub struct CorridorPath {
    closed: bool,
    s0: f64,
    ds: f64,
    /// Closed: one lap of stations (the heading a turn on after it); open: all stations.
    poses: Vec<BasePose>,
    length: f64,
    /// Mean lateral distance from the nozzle to the base centre, m.
    mean_offset: f64,
}

impl Lattice<'_> {
    /// The base path of `contour` along the lattice states `chosen` of its `field`, smoothed
    /// by a kernel of half-width `window` (m of nozzle travel) and checked.
    pub(super) fn smooth(
        &self,
        contour: &BlendedContour,
        field: &Field,
        chosen: &[usize],
        window: f64,
    ) -> Result<CorridorPath, Blocked> {
        let (closed, ds, st, frame, turn) =
            (field.closed, field.ds, &field.st, &field.frame, field.turn);
        let n = st.len();
        let raw_poses: Vec<BasePose> = (0..n)
            .map(|k| self.pose(field.grid, &st[k].0, frame[k], chosen[k]))
            .collect();
        let half = ((0.5 * window / ds).round() as usize).max(1);
        let xs = triangular(
            &raw_poses.iter().map(|p| p.x).collect::<Vec<_>>(),
            half,
            closed,
            0.0,
        );
        let ys = triangular(
            &raw_poses.iter().map(|p| p.y).collect::<Vec<_>>(),
            half,
            closed,
            0.0,
        );
        // The heading over twice the width: the yaw acceleration limit (1 rad/s²) is the
        // base's tightest for the lattice's 7.5° heading steps.
        let th = triangular(
            &raw_poses.iter().map(|p| p.theta).collect::<Vec<_>>(),
            2 * half,
            closed,
            turn,
        );
        let poses: Vec<BasePose> = (0..n)
            .map(|k| BasePose {
                x: xs[k],
                y: ys[k],
                theta: th[k],
            })
            .collect();
        self.finish(contour, field, poses)
    }

    /// The base path of `contour` through `poses`, one at each station of `field`, checked.
    pub(super) fn finish(
        &self,
        contour: &BlendedContour,
        field: &Field,
        poses: Vec<BasePose>,
    ) -> Result<CorridorPath, Blocked> {
        let (closed, s0, ds, st) = (field.closed, field.s0, field.ds, &field.st);
        let n = st.len();
        let mut length = 0.0;
        let m = if closed { n } else { n - 1 };
        for k in 0..m {
            let (a, b) = (&poses[k], &poses[(k + 1) % n]);
            length += (b.x - a.x).hypot(b.y - a.y);
        }
        let mean_offset = (0..n)
            .map(|k| (poses[k].x - st[k].0.x).hypot(poses[k].y - st[k].0.y))
            .sum::<f64>()
            / n as f64;
        let path = CorridorPath {
            closed,
            s0,
            ds,
            poses,
            length,
            mean_offset,
        };
        self.verify(&path, contour)?;
        Ok(path)
    }

    /// Checks the smoothed path at every half station: footprint clearance and reach.
    fn verify(&self, path: &CorridorPath, contour: &BlendedContour) -> Result<(), Blocked> {
        // An open wall's poses are used from the start of its lead-in to the end of its
        // lead-out; the stations beyond are only the kernels' context.
        let used = -self.pass_lead - STATION..=contour.length() + self.pass_lead + STATION;
        let m = 2 * path.poses.len();
        for k in 0..m {
            let s = path.s0 + 0.5 * k as f64 * path.ds;
            if !path.closed && !used.contains(&s) {
                continue;
            }
            let pose = path.pose_at(0, s);
            let p = contour.at(s).0;
            let clear = self.walls.footprint_distance(&pose, self.need, self.need);
            if clear < self.need {
                return Err(Blocked {
                    s,
                    until: s,
                    at: p,
                    reason: format!(
                        "footprint: the smoothed base path comes {clear:.d$} m from a wall \
                         (needs {:.d$} m)",
                        self.need,
                        d = crate::types::digits::apart(clear, &[self.need], 3)
                    ),
                    empty: false,
                });
            }
            if self.reach_at(&pose, &p) <= 0.0 {
                return Err(Blocked {
                    s,
                    until: s,
                    at: p,
                    reason: "reach: the smoothed base path leaves the arm's reach".into(),
                    empty: false,
                });
            }
        }
        Ok(())
    }
}

impl CorridorPath {
    /// The base pose while the nozzle prints position `s` on lap `lap` (closed: each lap a
    /// turn more of heading).
    pub fn pose_at(&self, lap: i64, s: f64) -> BasePose {
        let n = self.poses.len() as isize;
        let u = (s - self.s0) / self.ds;
        let (k, f) = if self.closed {
            let k = u.floor();
            (k as isize, u - k)
        } else {
            let u = u.clamp(0.0, (n - 1) as f64);
            let k = u.floor().min((n - 2) as f64);
            (k as isize, u - k)
        };
        let tau = std::f64::consts::TAU;
        let at = |i: isize| -> (f64, f64, f64) {
            if self.closed {
                let q = i.div_euclid(n) as f64;
                let p = &self.poses[i.rem_euclid(n) as usize];
                (p.x, p.y, p.theta + q * tau)
            } else {
                // Open ends: extrapolate linearly, so the spline runs straight past them.
                let j = i.clamp(0, n - 1);
                let p = &self.poses[j as usize];
                if i == j {
                    (p.x, p.y, p.theta)
                } else {
                    let q = &self.poses[if i < 0 { 1 } else { (n - 2) as usize }];
                    (2.0 * p.x - q.x, 2.0 * p.y - q.y, 2.0 * p.theta - q.theta)
                }
            }
        };
        let (p0, p1, p2, p3) = (at(k - 1), at(k), at(k + 1), at(k + 2));
        let c = |a, b, c, d| catmull_rom(a, b, c, d, f);
        BasePose {
            x: c(p0.0, p1.0, p2.0, p3.0),
            y: c(p0.1, p1.1, p2.1, p3.1),
            theta: c(p0.2, p1.2, p2.2, p3.2) + lap as f64 * tau,
        }
    }

    /// Length of the path the base drives over one lap (open: stations past the ends
    /// included), m.
    pub fn length(&self) -> f64 {
        self.length
    }

    /// Mean distance from the nozzle to the base centre, m.
    pub fn mean_offset(&self) -> f64 {
        self.mean_offset
    }
}
