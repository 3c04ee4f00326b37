//! One contour's searched base path: dynamic programming along the contour over a lattice of
//! base poses beside the nozzle, then smoothed for the base's limits.
//!
//! **Lattice.** Stations every [`STATION`] m of nozzle travel. At each, the arm's shoulder (J1)
//! stands at lateral distance `d` on the right of the nozzle path, measured along the normal
//! of the path's tangent averaged over ±[`FRAME_WINDOW`] (so the frame turns gradually at a
//! corner), and the base heads `φ` off that tangent. A pose is admissible where its footprint
//! keeps `need` (+ the candidate's margin) from every wall of the whole print (the layers to
//! come included: every wall is there from the first layer on) and the arm reaches the nozzle
//! there ([`ReachMap`]). Moving from one station to the next changes `d` and `φ` by at most
//! one lattice step, so the lattice path is continuous.
//!
//! **Why dynamic programming along s.** The nozzle's progress orders the problem: the base
//! pose is a function of `s`, so the search is a shortest path through stations, exact on the
//! lattice and linear in the contour's length (stations × states × 9), with no sampling luck.
//! Its cost prefers arm comfort, a heading along the path, room from the walls and few
//! changes. A closed contour is solved twice: free, then with its start fixed to the free
//! solution's and its end to the same state a turn later, so the path closes.
//!
//! **Smoothing.** The lattice path's world poses are averaged along `s` by a triangular
//! kernel (the base's velocity and acceleration then bounded as for the ring), interpolated by
//! Catmull–Rom, and checked again at every half station: footprint and reach.

use nalgebra::{Point2, Vector2};

use super::field::Walls;
use super::reach::ReachMap;
use crate::kinematics::BasePose;
use crate::pipeline::nozzle_path::BlendedContour;

/// Spacing of the stations along the nozzle path, m.
pub(super) const STATION: f64 = 0.05;

/// Half-width of the average of the path's tangent that orients the lattice, m.
const FRAME_WINDOW: f64 = 0.5;

/// How far an open wall's stations run past its ends, m: past the leads and the kernels.
pub(super) const EXTENSION: f64 = 0.8;

/// Lateral distances of the shoulder from the nozzle path tried, m: from 0.30 in steps.
const D_FROM: f64 = 0.30;
const D_STEP: f64 = 0.025;
const D_COUNT: usize = 25;

/// Shifts of the shoulder back along the path (ahead when negative) tried, m: ±0.25 m in
/// steps of one station, so the base can stand still while the nozzle passes (into a
/// concave corner the base cannot follow it into).
const A_STEP: f64 = STATION;
const A_COUNT: usize = 11;

/// Headings off the tangent tried, rad: ±67.5° in 7.5° steps.
const PHI_STEP: f64 = std::f64::consts::PI / 24.0;
const PHI_COUNT: usize = 19;

/// Lattice states per station.
const STATES: usize = D_COUNT * A_COUNT * PHI_COUNT;

/// A state's indices: lateral distance, shift along, heading.
fn split(q: usize) -> (usize, usize, usize) {
    (
        q / (A_COUNT * PHI_COUNT),
        (q / PHI_COUNT) % A_COUNT,
        q % PHI_COUNT,
    )
}

/// Least reach margin (normalised joint-limit margin) of an admissible pose.
const MIN_REACH: f64 = 0.1;

/// Room from the walls beyond `need` that is rewarded, m.
const ROOM: f64 = 0.10;

/// What the lattice needs to know.
pub(super) struct Lattice<'a> {
    pub(super) walls: &'a Walls,
    pub(super) reach: &'a ReachMap,
    /// Footprint clearance every pose keeps, m.
    pub(super) need: f64,
    /// Extra clearance the lattice keeps, so that smoothing has room, m.
    pub(super) margin: f64,
    /// How far J1 is ahead of the base centre, m.
    pub(super) lead: f64,
    /// Half-width of the smoothing kernel, m of nozzle travel.
    pub(super) window: f64,
}

/// Why a contour has no searched base path: where, and what binds.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Blocked {
    /// Arc length along the contour, m.
    pub(super) s: f64,
    /// The nozzle there.
    pub(super) at: Point2<f64>,
    /// What binds.
    pub(super) reason: String,
}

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

/// The stations of `contour`: arc length, nozzle point, raw tangent angle (unwrapped).
fn stations(contour: &BlendedContour) -> (f64, f64, Vec<(Point2<f64>, f64)>) {
    let len = contour.length();
    let (s0, span, n) = if contour.is_closed() {
        let n = (len / STATION).ceil().max(8.0) as usize;
        (0.0, len, n)
    } else {
        let span = len + 2.0 * EXTENSION;
        (-EXTENSION, span, (span / STATION).ceil() as usize + 1)
    };
    let ds = if contour.is_closed() {
        span / n as f64
    } else {
        span / (n - 1) as f64
    };
    let mut out = Vec::with_capacity(n);
    let mut last = f64::NAN;
    for k in 0..n {
        let (p, t) = contour.at(s0 + k as f64 * ds);
        let raw = t.y.atan2(t.x);
        let a = if last.is_nan() {
            raw
        } else {
            last + crate::geometry::angle::wrap_angle(raw - last)
        };
        out.push((p, a));
        last = a;
    }
    (s0, ds, out)
}

/// Triangular average (a box of half-width `half` twice) of `v` over its index: closed
/// sequences wrap, adding `turn` per wrap; open ones hold their end values.
fn triangular(v: &[f64], half: usize, closed: bool, turn: f64) -> Vec<f64> {
    let n = v.len() as isize;
    let at = |w: &[f64], k: isize| -> f64 {
        if closed {
            let q = k.div_euclid(n);
            w[k.rem_euclid(n) as usize] + q as f64 * turn
        } else {
            w[k.clamp(0, n - 1) as usize]
        }
    };
    let boxed = |w: &[f64]| -> Vec<f64> {
        (0..n)
            .map(|k| {
                (-(half as isize)..=half as isize)
                    .map(|j| at(w, k + j))
                    .sum::<f64>()
                    / (2 * half + 1) as f64
            })
            .collect()
    };
    boxed(&boxed(v))
}

impl Lattice<'_> {
    /// The base pose of lattice state `q` at a nozzle point `p` and frame angle `a`.
    fn pose(&self, p: &Point2<f64>, a: f64, q: usize) -> BasePose {
        let (i, b, j) = split(q);
        let d = D_FROM + D_STEP * i as f64;
        let back = (b as f64 - (A_COUNT / 2) as f64) * A_STEP;
        let phi = (j as f64 - (PHI_COUNT / 2) as f64) * PHI_STEP;
        let (sa, ca) = a.sin_cos();
        let shoulder = p + Vector2::new(sa, -ca) * d - Vector2::new(ca, sa) * back;
        let theta = a + phi;
        let (st, ct) = theta.sin_cos();
        BasePose {
            x: shoulder.x - self.lead * ct,
            y: shoulder.y - self.lead * st,
            theta,
        }
    }

    /// The reach margin of the nozzle at `p` from `pose`.
    fn reach_at(&self, pose: &BasePose, p: &Point2<f64>) -> f64 {
        let (s, c) = pose.theta.sin_cos();
        let d = Vector2::new(p.x - pose.x, p.y - pose.y);
        self.reach.at(c * d.x + s * d.y, -s * d.x + c * d.y)
    }

    /// The searched base path of `contour` (see the module doc).
    ///
    /// Long because it runs the module doc's steps in order on the same stations: the node
    /// costs, the shortest lattice path (twice round a closed contour), the smoothing and the
    /// re-check; each step's output is the next one's input.
    pub(super) fn path(&self, contour: &BlendedContour) -> Result<CorridorPath, Blocked> {
        let closed = contour.is_closed();
        let (s0, ds, st) = stations(contour);
        let n = st.len();
        let raw: Vec<f64> = st.iter().map(|s| s.1).collect();
        let turn = if closed {
            raw[n - 1] - raw[0] + crate::geometry::angle::wrap_angle(raw[0] - raw[n - 1])
        } else {
            0.0
        };
        let frame_half = ((0.5 * FRAME_WINDOW / ds).round() as usize).max(1);
        let frame = triangular(&raw, frame_half, closed, turn);
        let states = STATES;
        // Node costs; infinite where inadmissible.
        let mut cost = vec![f32::INFINITY; n * states];
        for k in 0..n {
            let (p, a) = (st[k].0, frame[k]);
            let (mut any_reach, mut any_clear) = (false, false);
            for q in 0..states {
                let pose = self.pose(&p, a, q);
                let r = self.reach_at(&pose, &p);
                if r < MIN_REACH {
                    continue;
                }
                any_reach = true;
                let room = self
                    .walls
                    .footprint_distance(&pose, self.need + self.margin + ROOM)
                    - self.need
                    - self.margin;
                if room < 0.0 {
                    continue;
                }
                any_clear = true;
                let (_, b, j) = split(q);
                let phi = (j as f64 - (PHI_COUNT / 2) as f64) / (PHI_COUNT / 2) as f64;
                let back = (b as f64 - (A_COUNT / 2) as f64) / (A_COUNT / 2) as f64;
                let c =
                    2.0 * (1.0 - r) + 0.2 * (phi * phi + back * back) + 0.5 * (ROOM - room) / ROOM;
                cost[k * states + q] = c as f32;
            }
            if !any_clear {
                return Err(Blocked {
                    s: s0 + k as f64 * ds,
                    at: p,
                    reason: if any_reach {
                        format!(
                            "footprint: every base pose from which the arm reaches the nozzle \
                             comes within {:.3} m of a wall",
                            self.need + self.margin
                        )
                    } else {
                        "reach: the arm reaches the nozzle from no base pose beside it".into()
                    },
                });
            }
        }
        let chosen = if closed {
            let free = self.shortest(&cost, n, None, ds, s0, &st)?;
            self.shortest(&cost, n, Some(free[0]), ds, s0, &st)?
        } else {
            self.shortest(&cost, n, None, ds, s0, &st)?
        };
        let raw_poses: Vec<BasePose> = (0..n)
            .map(|k| self.pose(&st[k].0, frame[k], chosen[k]))
            .collect();
        let half = ((0.5 * self.window / ds).round() as usize).max(1);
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

    /// The least-cost lattice path through every station: `fixed` pins the first state and,
    /// on a closed contour, the state a turn later. Returns the state at each station.
    #[allow(clippy::too_many_arguments)]
    fn shortest(
        &self,
        cost: &[f32],
        n: usize,
        fixed: Option<usize>,
        ds: f64,
        s0: f64,
        st: &[(Point2<f64>, f64)],
    ) -> Result<Vec<usize>, Blocked> {
        let states = STATES;
        // A closed contour's path ends on station 0 again, one turn later.
        let steps = if fixed.is_some() { n } else { n - 1 };
        let mut acc: Vec<f32> = match fixed {
            Some(f) => (0..states)
                .map(|q| if q == f { cost[q] } else { f32::INFINITY })
                .collect(),
            None => cost[..states].to_vec(),
        };
        let mut from = vec![0u16; steps * states];
        let mut next = vec![f32::INFINITY; states];
        for k in 1..=steps {
            let row = &cost[(k % n) * states..(k % n + 1) * states];
            for q in 0..states {
                next[q] = f32::INFINITY;
                if !row[q].is_finite() {
                    continue;
                }
                let (i, b, j) = split(q);
                let mut best = (f32::INFINITY, 0usize);
                for pi in i.saturating_sub(1)..=(i + 1).min(D_COUNT - 1) {
                    for pb in b.saturating_sub(1)..=(b + 1).min(A_COUNT - 1) {
                        for pj in j.saturating_sub(1)..=(j + 1).min(PHI_COUNT - 1) {
                            let p = (pi * A_COUNT + pb) * PHI_COUNT + pj;
                            let change = (pi != i) as u8 + (pb != b) as u8 + (pj != j) as u8;
                            let c = acc[p] + 0.3 * change as f32;
                            if c < best.0 {
                                best = (c, p);
                            }
                        }
                    }
                }
                next[q] = best.0 + row[q];
                from[(k - 1) * states + q] = best.1 as u16;
            }
            std::mem::swap(&mut acc, &mut next);
            if acc.iter().all(|c| !c.is_finite()) {
                let at = k % n;
                return Err(Blocked {
                    s: s0 + at as f64 * ds,
                    at: st[at].0,
                    reason: "limit: the admissible base poses here are not reachable from \
                             those just before without a jump the base cannot make"
                        .into(),
                });
            }
        }
        let end = match fixed {
            Some(f) if acc[f].is_finite() => f,
            Some(_) => {
                return Err(Blocked {
                    s: s0,
                    at: st[0].0,
                    reason: "limit: no base path round the contour closes on itself".into(),
                });
            }
            None => (0..states)
                .min_by(|&a, &b| acc[a].total_cmp(&acc[b]))
                .unwrap_or(0),
        };
        let mut out = vec![0usize; steps + 1];
        out[steps] = end;
        for k in (1..=steps).rev() {
            out[k - 1] = from[(k - 1) * states + out[k]] as usize;
        }
        out.truncate(n);
        Ok(out)
    }

    /// Checks the smoothed path at every half station: footprint clearance and reach.
    fn verify(&self, path: &CorridorPath, contour: &BlendedContour) -> Result<(), Blocked> {
        let m = 2 * path.poses.len();
        for k in 0..m {
            let s = path.s0 + 0.5 * k as f64 * path.ds;
            let pose = path.pose_at(0, s);
            let p = contour.at(s).0;
            let clear = self.walls.footprint_distance(&pose, self.need);
            if clear < self.need {
                return Err(Blocked {
                    s,
                    at: p,
                    reason: format!(
                        "footprint: the smoothed base path comes {clear:.3} m from a wall \
                         (needs {:.3} m)",
                        self.need
                    ),
                });
            }
            if self.reach_at(&pose, &p) <= 0.0 {
                return Err(Blocked {
                    s,
                    at: p,
                    reason: "reach: the smoothed base path leaves the arm's reach".into(),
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
        let (f2, f3) = (f * f, f * f * f);
        let c = |a: f64, b: f64, c: f64, d: f64| {
            0.5 * (2.0 * b
                + (c - a) * f
                + (2.0 * a - 5.0 * b + 4.0 * c - d) * f2
                + (3.0 * b - a - 3.0 * c + d) * f3)
        };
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
