//! One contour's lattice of base poses beside the nozzle, and the shortest path through it by
//! dynamic programming along the contour ([`super::smooth`] turns it into the base's path).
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

use nalgebra::{Point2, Vector2};
use rayon::prelude::*;
use std::sync::{Arc, Mutex};

use super::field::Walls;
use super::reach::ReachMap;
use crate::kinematics::BasePose;
use crate::pipeline::nozzle_path::BlendedContour;

/// Spacing of the stations along the nozzle path, m.
pub(super) const STATION: f64 = 0.05;

/// Half-width of the average of the path's tangent that orients the lattice, m.
const FRAME_WINDOW: f64 = 0.5;

/// How far an open wall's stations run past its leads, m: room for the kernels that smooth
/// the heading (±2 windows of 0.25 m at most) to settle before the poses that are used.
const BEYOND: f64 = 0.3;

/// Lateral distances of the shoulder from the nozzle path tried, m: from 0.30 in steps.
const D_FROM: f64 = 0.30;
const D_STEP: f64 = 0.025;
const D_COUNT: usize = 25;

/// Shifts of the shoulder back along the path (ahead when negative) tried, m: ±0.25 m in
/// steps of one station, so the base can stand still while the nozzle passes (into a
/// concave corner the base cannot follow it into).
const A_STEP: f64 = STATION;
const A_COUNT: usize = 11;

/// The shifts for a stretch of a wall cut to be printed from its other side beyond: ±0.45 m,
/// so the base can stand back beside the bend it serves while the nozzle's lead at the cut
/// runs on along the next bend, whose inner side has no room for it.
const A_COUNT_CUT: usize = 19;

/// Headings off the tangent tried, rad: ±67.5° in 7.5° steps.
const PHI_STEP: f64 = std::f64::consts::PI / 24.0;
const PHI_COUNT: usize = 19;

/// The headings of a contour the ordinary grid leaves a station without an admissible pose
/// on, and of a stretch cut from a wall: ±90°, the base across the tangent, facing the wall
/// the nozzle runs along. Just past a concave corner (seen from the base) the lattice's frame
/// still turns with the corner behind, and a base standing in the corner with its sides along
/// both walls heads up to 90° off it (a corner the ordinary grid leaves tens of millimetres
/// short of the footprint's clearance, docs/architecture.md); at a cut, the base stands
/// beside the bend it serves, the arm reaching over the inflection.
const PHI_COUNT_FREE: usize = 25;

/// The lattice's states at a station: lateral distances × shifts × headings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Grid {
    a_count: usize,
    phi_count: usize,
}

impl Grid {
    /// The grid of a contour.
    const ORDINARY: Grid = Grid {
        a_count: A_COUNT,
        phi_count: PHI_COUNT,
    };

    /// The ordinary grid with the headings free up to ±90°.
    const FREE: Grid = Grid {
        a_count: A_COUNT,
        phi_count: PHI_COUNT_FREE,
    };

    /// The wider grid of a stretch cut from a wall.
    pub(super) const WIDE: Grid = Grid {
        a_count: A_COUNT_CUT,
        phi_count: PHI_COUNT_FREE,
    };

    /// The grid of a contour: wider shifts where it has a cut end.
    fn of(contour: &BlendedContour) -> Grid {
        let (a, b) = contour.cut_ends();
        if a || b { Grid::WIDE } else { Grid::ORDINARY }
    }

    /// States per station.
    pub(super) fn states(self) -> usize {
        D_COUNT * self.a_count * self.phi_count
    }

    /// The heading of index `j` off the frame, rad.
    fn phi(self, j: usize) -> f64 {
        (j as f64 - (self.phi_count / 2) as f64) * PHI_STEP
    }

    /// A state's indices: lateral distance, shift along, heading.
    fn split(self, q: usize) -> (usize, usize, usize) {
        (
            q / (self.a_count * self.phi_count),
            (q / self.phi_count) % self.a_count,
            q % self.phi_count,
        )
    }

    /// The state of indices `(i, b, j)`.
    fn state(self, i: usize, b: usize, j: usize) -> usize {
        (i * self.a_count + b) * self.phi_count + j
    }
}

/// Least reach margin (normalised joint-limit margin) of an admissible pose.
pub(super) const MIN_REACH: f64 = 0.1;

/// Room from the walls beyond `need` that is rewarded, m.
const ROOM: f64 = 0.10;

/// What the lattice needs to know.
pub(super) struct Lattice<'a> {
    pub(super) walls: &'a Walls,
    pub(super) reach: &'a ReachMap,
    /// Footprint clearance every pose keeps, m.
    pub(super) need: f64,
    /// How far J1 is ahead of the base centre, m.
    pub(super) lead: f64,
    /// How far the nozzle runs past an open wall's ends (its leads), m: the base poses used
    /// end there.
    pub(super) pass_lead: f64,
    /// Where the stations' states computed for the job's plans at other speeds are kept.
    pub(super) memo: Option<&'a RowMemo>,
}

/// Why a contour has no searched base path: where, and what binds.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Blocked {
    /// Arc length along the contour where the stretch without a way past begins, m.
    pub(super) s: f64,
    /// Where it ends, m (the same where one station binds).
    pub(super) until: f64,
    /// The nozzle where it begins.
    pub(super) at: Point2<f64>,
    /// What binds.
    pub(super) reason: String,
    /// The corridor is empty there: no base pose at all keeps the footprint's clearance,
    /// whatever the candidate's margin (not only no path through the poses there are, or no
    /// smoothing of it, or none at this margin).
    pub(super) empty: bool,
}

/// A contour's stations: the first one's index, the spacing, and for each the nozzle point,
/// its raw tangent angle (unwrapped) and the averaged angle that orients its states.
struct Stations {
    first: isize,
    ds: f64,
    st: Vec<(Point2<f64>, f64)>,
    frame: Vec<f64>,
    /// The tangent's turn over a closed contour, rad (0 when open).
    turn: f64,
}

/// The stations of `contour`, an open one run at least `extension` past its start and its
/// end. An open wall's stations are those of a grid anchored at its start whose spacing
/// divides its length, and each one's angles are computed from its own neighbours, however
/// far the stations run (its angle unwrapped outward from the start, its frame averaged over
/// stations evaluated beyond the run where needed): so a station's states are a function of
/// its index alone, the same for every extension (a faster speed's longer leads), and a
/// lattice over other leads reuses them ([`Rows`]).
fn stations(contour: &BlendedContour, extension: (f64, f64)) -> Stations {
    let len = contour.length();
    let closed = contour.is_closed();
    let (first, n, ds) = if closed {
        let n = (len / STATION).ceil().max(8.0) as usize;
        (0, n, len / n as f64)
    } else {
        let m = (len / STATION).ceil().max(1.0);
        // A wall (or stretch) under half a station long keeps the full spacing, its end off
        // the grid: a spacing of its own length would put millions of stations on a sliver.
        let ds = if len >= 0.5 * STATION {
            len / m
        } else {
            STATION
        };
        let past = |e: f64| (e / ds - 1e-9).ceil().max(0.0) as isize;
        let first = -past(extension.0);
        let last = m as isize + past(extension.1);
        (first, (last - first + 1) as usize, ds)
    };
    let half = ((0.5 * FRAME_WINDOW / ds).round() as usize).max(1);
    // An open wall's frame averages over 2·half stations either side, evaluated past the run.
    let pad = if closed { 0 } else { 2 * half as isize };
    let raw_at = |k: isize| {
        let (p, t) = contour.at(k as f64 * ds);
        (p, t.y.atan2(t.x))
    };
    // Stations `first - pad` to `first + n + pad` (station 0, the start, among them), their
    // angles unwrapped outward from station 0, so that each angle is its own.
    let (lo, hi) = (first - pad, first + n as isize + pad);
    let unwrap = |last: f64, raw: f64| last + crate::geometry::angle::wrap_angle(raw - last);
    let mut ahead: Vec<(Point2<f64>, f64)> = Vec::with_capacity(hi as usize);
    for k in 0..hi {
        let (p, raw) = raw_at(k);
        let a = ahead.last().map_or(raw, |l| unwrap(l.1, raw));
        ahead.push((p, a));
    }
    let mut behind: Vec<(Point2<f64>, f64)> = Vec::with_capacity(-lo as usize);
    for k in (lo..0).rev() {
        let (p, raw) = raw_at(k);
        let a = unwrap(behind.last().unwrap_or(&ahead[0]).1, raw);
        behind.push((p, a));
    }
    let padded: Vec<(Point2<f64>, f64)> = behind.into_iter().rev().chain(ahead).collect();
    let raw: Vec<f64> = padded.iter().map(|s| s.1).collect();
    let turn = if closed {
        raw[n - 1] - raw[0] + crate::geometry::angle::wrap_angle(raw[0] - raw[n - 1])
    } else {
        0.0
    };
    let frame = triangular(&raw, half, closed, turn);
    let run = pad as usize..pad as usize + n;
    Stations {
        first,
        ds,
        st: padded[run.clone()].to_vec(),
        frame: frame[run].to_vec(),
        turn,
    }
}

/// Triangular average (a box of half-width `half` twice) of `v` over its index: closed
/// sequences wrap, adding `turn` per wrap; open ones hold their end values.
pub(super) fn triangular(v: &[f64], half: usize, closed: bool, turn: f64) -> Vec<f64> {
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
    pub(super) fn pose(&self, grid: Grid, p: &Point2<f64>, a: f64, q: usize) -> BasePose {
        let (i, b, j) = grid.split(q);
        let theta = a + grid.phi(j);
        self.pose_turned(grid, p, a.sin_cos(), (i, b), (theta, theta.sin_cos()))
    }

    /// [`Lattice::pose`] of the state of indices `(i, b)` at heading `theta`, given the sines
    /// and cosines of the frame angle and of the heading (shared by many states).
    fn pose_turned(
        &self,
        grid: Grid,
        p: &Point2<f64>,
        (sa, ca): (f64, f64),
        (i, b): (usize, usize),
        (theta, (st, ct)): (f64, (f64, f64)),
    ) -> BasePose {
        let d = D_FROM + D_STEP * i as f64;
        let back = (b as f64 - (grid.a_count / 2) as f64) * A_STEP;
        let shoulder = p + Vector2::new(sa, -ca) * d - Vector2::new(ca, sa) * back;
        BasePose {
            x: shoulder.x - self.lead * ct,
            y: shoulder.y - self.lead * st,
            theta,
        }
    }

    /// The reach margin of the nozzle at `p` from `pose`.
    pub(super) fn reach_at(&self, pose: &BasePose, p: &Point2<f64>) -> f64 {
        self.reach_turned(pose, pose.theta.sin_cos(), p)
    }

    /// [`Lattice::reach_at`], given `pose.theta.sin_cos()`.
    fn reach_turned(&self, pose: &BasePose, (s, c): (f64, f64), p: &Point2<f64>) -> f64 {
        let d = Vector2::new(p.x - pose.x, p.y - pose.y);
        self.reach.at(c * d.x + s * d.y, -s * d.x + c * d.y)
    }

    /// The lattice of `contour`: its stations, and at each the reach and the footprint's
    /// clearance of every state, for every margin up to `max_margin` (the costly part,
    /// computed once for all the margins and kernels tried). An open wall's stations run
    /// past its leads; at a cut end only to the lead's end, since beyond it the wall runs on
    /// along a stretch served from its other side. Where the ordinary grid leaves a station
    /// without an admissible pose, the lattice is built again with the headings free
    /// ([`PHI_COUNT_FREE`]): a third more states, spent only on the contours that need them,
    /// so a contour the ordinary grid serves keeps its path.
    pub(super) fn field(&self, contour: &BlendedContour, max_margin: f64, id: &RowId) -> Field {
        let grid = Grid::of(contour);
        let field = self.field_on(contour, max_margin, grid, id);
        let keep = self.need as f32;
        if grid == Grid::ORDINARY && (0..field.st.len()).any(|k| !field.admits(k, keep).1) {
            return self.field_on(contour, max_margin, Grid::FREE, id);
        }
        field
    }

    /// [`Lattice::field`] on `grid`; `id` names the contour in the lattice's memo, whose
    /// stations' states are reused (and those computed here kept).
    pub(super) fn field_on(
        &self,
        contour: &BlendedContour,
        max_margin: f64,
        grid: Grid,
        id: &RowId,
    ) -> Field {
        let closed = contour.is_closed();
        let states = grid.states();
        let (cut_start, cut_end) = contour.cut_ends();
        let past = |cut: bool| self.pass_lead + if cut { STATION } else { BEYOND };
        let Stations {
            first,
            ds,
            st,
            frame,
            turn,
        } = stations(contour, (past(cut_start), past(cut_end)));
        let n = st.len();
        let cap = self.need + max_margin + ROOM;
        let row = |k: usize, reach: &mut [f32], clear: &mut [f32]| {
            let (p, a) = (st[k].0, frame[k]);
            // Each heading's sine and cosine, shared by the states of a station.
            let turned: Vec<(f64, (f64, f64))> = (0..grid.phi_count)
                .map(|j| {
                    let theta = a + grid.phi(j);
                    (theta, theta.sin_cos())
                })
                .collect();
            let frame_sc = a.sin_cos();
            for q in 0..states {
                let (i, b, j) = grid.split(q);
                let pose = self.pose_turned(grid, &p, frame_sc, (i, b), turned[j]);
                let r = self.reach_turned(&pose, turned[j].1, &p);
                if r < MIN_REACH {
                    continue;
                }
                reach[q] = r as f32;
                clear[q] = self
                    .walls
                    .footprint_distance_turned(&pose, turned[j].1, self.need, cap)
                    as f32;
            }
        };
        let key = (id.clone(), grid, cap.to_bits());
        let (rows, off) = match self.memo {
            Some(memo) => memo.rows(key, first, n, states, &row),
            None => (Arc::new(Rows::new(first, n, states, None, &row)), 0),
        };
        Field {
            grid,
            closed,
            s0: first as f64 * ds,
            ds,
            st,
            frame,
            turn,
            rows,
            off,
        }
    }
}

/// Which contour of a job a lattice is of, for the memo: a whole contour (by [`super::Key`]),
/// one side of an open wall (the left: taken the other way), or a stretch of one (from, to,
/// printed from its left), its ends as bits.
#[derive(Clone, Debug, PartialEq)]
pub(super) enum RowId {
    Contour(super::Key),
    Side(super::Key, bool),
    Stretch(super::Key, u64, u64, bool),
}

/// The reach margins and footprint clearances of a contour's stations on one grid, from
/// station `lo` on (an open wall's stations by their index on its anchored grid, see
/// [`stations`]); 0 reach below [`MIN_REACH`].
pub(super) struct Rows {
    lo: isize,
    n: usize,
    reach: Vec<f32>,
    clear: Vec<f32>,
}

/// Fills the rows (reach, clearance) of the `k`-th station requested.
type RowFn<'r> = dyn Fn(usize, &mut [f32], &mut [f32]) + Sync + 'r;

impl Rows {
    /// The rows of the `n` stations from `first`, copied from `old` where it has them and
    /// computed by `row` (given the station's place among the `n`) where not. Stations are
    /// independent: they are filled in parallel, each by the same arithmetic as alone, so the
    /// rows are the same whatever the number of threads.
    fn new(first: isize, n: usize, states: usize, old: Option<&Rows>, row: &RowFn) -> Rows {
        let mut reach = vec![0.0f32; n * states];
        let mut clear = vec![0.0f32; n * states];
        reach
            .par_chunks_mut(states)
            .zip(clear.par_chunks_mut(states))
            .enumerate()
            .for_each(|(k, (reach, clear))| {
                let at = first + k as isize;
                match old.filter(|o| (o.lo..o.lo + o.n as isize).contains(&at)) {
                    Some(o) => {
                        let i = (at - o.lo) as usize * states;
                        reach.copy_from_slice(&o.reach[i..i + states]);
                        clear.copy_from_slice(&o.clear[i..i + states]);
                    }
                    None => row(k, reach, clear),
                }
            });
        Rows {
            lo: first,
            n,
            reach,
            clear,
        }
    }
}

/// The lattices' rows computed for one job, kept across its plans at other speeds (the speed
/// search's dry runs): a station's rows do not depend on the speed, only the stations used
/// do (the leads), so a plan reuses the rows of the stations it shares with one before.
#[derive(Default)]
pub(super) struct RowMemo {
    rows: Mutex<Vec<(RowKey, Arc<Rows>)>>,
}

/// A lattice's rows in the memo: its contour, its grid and its clearance cap (bits).
type RowKey = (RowId, Grid, u64);

impl RowMemo {
    /// The rows of the `n` stations from `first` of the lattice `key` (of `states` states a
    /// station), and the offset of `first` in them: those kept, or computed by `row` (given
    /// a station's place among the `n`) where missing and then kept. A request that overlaps
    /// those kept extends them.
    fn rows(
        &self,
        key: RowKey,
        first: isize,
        n: usize,
        states: usize,
        row: &RowFn,
    ) -> (Arc<Rows>, usize) {
        let last = first + n as isize;
        let old = {
            let kept = self.rows.lock().unwrap_or_else(|e| e.into_inner());
            kept.iter()
                .find(|(k, _)| *k == key)
                .map(|(_, r)| Arc::clone(r))
        };
        if let Some(o) = &old
            && o.lo <= first
            && last <= o.lo + o.n as isize
        {
            return (Arc::clone(o), (first - o.lo) as usize);
        }
        // Computed without the lock held (the rows are filled in parallel).
        let overlap = old.filter(|o| o.lo <= last && first <= o.lo + o.n as isize);
        let rows = Arc::new(match overlap {
            Some(o) => {
                let (lo, hi) = (o.lo.min(first), (o.lo + o.n as isize).max(last));
                // Every station of the union is kept or requested.
                let shifted = |k: usize, reach: &mut [f32], clear: &mut [f32]| {
                    row((lo + k as isize - first) as usize, reach, clear)
                };
                Rows::new(lo, (hi - lo) as usize, states, Some(&o), &shifted)
            }
            None => Rows::new(first, n, states, None, row),
        });
        let off = (first - rows.lo) as usize;
        let mut kept = self.rows.lock().unwrap_or_else(|e| e.into_inner());
        match kept.iter().position(|(k, _)| *k == key) {
            Some(i) => kept[i].1 = Arc::clone(&rows),
            None => kept.push((key, Arc::clone(&rows))),
        }
        drop(kept);
        (rows, off)
    }
}

/// One contour's lattice (see [`Lattice::field`]).
pub(super) struct Field {
    pub(super) grid: Grid,
    pub(super) closed: bool,
    /// Arc length of the first station and the spacing, m.
    pub(super) s0: f64,
    pub(super) ds: f64,
    /// Nozzle point and raw tangent angle of each station.
    pub(super) st: Vec<(Point2<f64>, f64)>,
    /// The averaged tangent angle that orients each station's states.
    pub(super) frame: Vec<f64>,
    /// The tangent's turn over a closed contour, rad.
    pub(super) turn: f64,
    /// Reach margin of each station's states (0 below [`MIN_REACH`]) and the footprint
    /// clearance of the reachable ones, m (capped): from station `off` of `rows` on.
    rows: Arc<Rows>,
    off: usize,
}

impl Field {
    /// Whether `other`'s states are this one's, kept once for both.
    #[cfg(test)]
    pub(super) fn shares_rows(&self, other: &Field) -> bool {
        Arc::ptr_eq(&self.rows, &other.rows)
    }

    /// Reach margins and clearances of the states of station `k`.
    fn row(&self, k: usize) -> (&[f32], &[f32]) {
        let states = self.grid.states();
        let i = (k + self.off) * states;
        (
            &self.rows.reach[i..i + states],
            &self.rows.clear[i..i + states],
        )
    }

    /// The state at each station of the least-cost lattice path that keeps the footprint
    /// `need + margin` from every wall, or where none does and why.
    pub(super) fn chosen(&self, need: f64, margin: f64) -> Result<Vec<usize>, Blocked> {
        let n = self.st.len();
        let (grid, states) = (self.grid, self.grid.states());
        let keep = (need + margin) as f32;
        let mut cost = vec![f32::INFINITY; n * states];
        for (k, row) in cost.chunks_mut(states).enumerate() {
            let (reach, clear) = self.row(k);
            for (q, c) in row.iter_mut().enumerate() {
                let (r, d) = (reach[q], clear[q]);
                if r <= 0.0 || d < keep {
                    continue;
                }
                let room = (d - keep).min(ROOM as f32) as f64;
                let (_, b, j) = grid.split(q);
                // Normalised by the ordinary ranges, so a wider grid costs its states alike.
                let phi = (j as f64 - (grid.phi_count / 2) as f64) / (PHI_COUNT / 2) as f64;
                let back = (b as f64 - (grid.a_count / 2) as f64) / (A_COUNT / 2) as f64;
                *c = (2.0 * (1.0 - r as f64)
                    + 0.2 * (phi * phi + back * back)
                    + 0.5 * (ROOM - room) / ROOM) as f32;
            }
            if row.iter().all(|c| !c.is_finite()) {
                return Err(self.empty(k, keep, need as f32));
            }
        }
        if self.closed {
            let free = shortest(&cost, n, None, self)?;
            shortest(&cost, n, Some(free[0]), self)
        } else {
            shortest(&cost, n, None, self)
        }
    }

    /// Reach margin (0: unreached) and footprint clearance of state `q` at station `k`.
    pub(super) fn state(&self, k: usize, q: usize) -> (f32, f32) {
        let (reach, clear) = self.row(k);
        (reach[q], clear[q])
    }

    /// Whether station `k` has a state the arm reaches from, and one that also keeps `keep`.
    pub(super) fn admits(&self, k: usize, keep: f32) -> (bool, bool) {
        let (reach, clear) = self.row(k);
        let reached = reach.iter().any(|&r| r > 0.0);
        let kept = reach.iter().zip(clear).any(|(&r, &d)| r > 0.0 && d >= keep);
        (reached, kept)
    }

    /// Why the corridor is empty at station `k`: the stretch of stations around it where no
    /// state is admissible, and what binds there (reach where the arm reaches from no state,
    /// else the footprint).
    /// `empty` where some station of that stretch admits no pose even at `need`, the
    /// clearance without the candidate's margin.
    fn empty(&self, k: usize, keep: f32, need: f32) -> Blocked {
        let n = self.st.len();
        let blocked = |i: usize| !self.admits(i, keep).1;
        let (mut a, mut b) = (k, k);
        while a > 0 && blocked(a - 1) {
            a -= 1;
        }
        while b + 1 < n && blocked(b + 1) {
            b += 1;
        }
        let (unreached, reached) = (a..=b).fold((0, 0), |(u, r), i| {
            if self.admits(i, keep).0 {
                (u, r + 1)
            } else {
                (u + 1, r)
            }
        });
        let reason = match (unreached, reached) {
            (_, 0) => "reach: the arm reaches the nozzle from no base pose beside it".to_string(),
            (0, _) => format!(
                "footprint: every base pose from which the arm reaches the nozzle comes within \
                 {keep:.3} m of a wall"
            ),
            (u, r) => format!(
                "reach at {u} of its stations, footprint at {r}: the arm reaches the nozzle from \
                 no base pose beside it, or only from poses within {keep:.3} m of a wall"
            ),
        };
        Blocked {
            s: self.s0 + a as f64 * self.ds,
            until: self.s0 + b as f64 * self.ds,
            at: self.st[a].0,
            reason,
            empty: (a..=b).any(|i| !self.admits(i, need).1),
        }
    }
}

/// The least-cost lattice path through every station of `field`: `fixed` pins the first
/// state and, on a closed contour, the state a turn later. Returns the state at each station.
fn shortest(
    cost: &[f32],
    n: usize,
    fixed: Option<usize>,
    field: &Field,
) -> Result<Vec<usize>, Blocked> {
    let (ds, s0, st) = (field.ds, field.s0, &field.st);
    let (grid, states) = (field.grid, field.grid.states());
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
            let (i, b, j) = grid.split(q);
            let mut best = (f32::INFINITY, 0usize);
            for pi in i.saturating_sub(1)..=(i + 1).min(D_COUNT - 1) {
                for pb in b.saturating_sub(1)..=(b + 1).min(grid.a_count - 1) {
                    for pj in j.saturating_sub(1)..=(j + 1).min(grid.phi_count - 1) {
                        let p = grid.state(pi, pb, pj);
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
                until: s0 + at as f64 * ds,
                at: st[at].0,
                reason: "limit: the admissible base poses here are not reachable from \
                         those just before without a jump the base cannot make"
                    .into(),
                empty: false,
            });
        }
    }
    let end = match fixed {
        Some(f) if acc[f].is_finite() => f,
        Some(_) => {
            return Err(Blocked {
                s: s0,
                until: s0 + (n - 1) as f64 * ds,
                at: st[0].0,
                reason: "limit: no base path round the contour closes on itself".into(),
                empty: false,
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
