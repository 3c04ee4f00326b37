//! The offset-ring strategy: which rings to try, in which order, and each open wall's side.
//!
//! Candidates are the lateral offsets (from the arm's comfort, unless one is given) times the
//! concave corner fillets, most comfortable first; a lone open wall is tried in its drawn
//! direction, then reversed (the base drives on its right, so the direction picks the side).
//! A candidate that fails usually does so at its first corner, a few percent into the print,
//! on its base clearance: so the first layer's base poses are screened for that alone first
//! ([`Trial::screen`]), and a candidate that fails the screen is planned only once the others
//! of its direction have failed, for the error that says how far it got.

use std::ops::ControlFlow;
use std::sync::Arc;

use nalgebra::Point3;

use super::{BasePath, BasePathParams, Ring, RingMotion};
use crate::kinematics::{BasePose, Joints, base_transform, nozzle_down};
use crate::pipeline::base_path::{
    BaseMotion, BasePathError, BaseStrategy, BaseSummary, Candidate, OffsetSource, Setup, Trial,
};
use crate::pipeline::job::Job;
use crate::pipeline::nozzle_path::{BlendedContour, footprint};
use crate::robot::Robot;
use crate::types::Contour;

/// Fillet radii tried, after the robot file's, for rings with concave corners, m.
const FILLETS: [f64; 4] = [0.25, 0.75, 1.0, 0.0];

/// Most combinations of open walls' sides compared by their travel time (4 open walls).
const MAX_SIDE_CHOICES: usize = 16;

/// Candidate numbers of a lone open wall's reversed direction start here, so that a failure
/// of the drawn direction wins a tie with one of the reversed.
const REVERSED: usize = 1 << 20;

/// The paper's base path: a ring at a lateral offset around the whole specimen.
#[derive(Clone, Copy, Debug)]
pub struct OffsetRing;

impl BaseStrategy for OffsetRing {
    fn name(&self) -> &'static str {
        "ring"
    }

    fn search(&self, job: &Job, setup: &Setup, trial: &mut dyn Trial) -> Result<(), BasePathError> {
        let opts = setup.options;
        let (offsets, source) = offsets(job, setup)?;
        let mut ways = vec![(0, job.clone())];
        if job.contours.len() == 1 && !job.contours[0].closed {
            ways.push((REVERSED, job.reversed(0)));
        }
        for (first, job) in &ways {
            let search = Directed {
                job,
                setup,
                offsets: &offsets,
                source,
                footprint: footprint(&job.contours, opts.corner_radius),
            };
            if search.run(*first, trial).is_break() {
                break;
            }
        }
        Ok(())
    }
}

/// The lateral offsets the ring tries for `job`, in order, and where they come from: the
/// given one, or [`comfortable_offsets`] over its heights.
pub fn offsets(job: &Job, setup: &Setup) -> Result<(Vec<f64>, OffsetSource), BasePathError> {
    let (z_low, z_high) = job.z_range();
    Ok(match setup.options.base_offset {
        Some(d) => (vec![d], OffsetSource::Given),
        None => (
            comfortable_offsets(setup.robot, z_low, z_high)?,
            OffsetSource::Reach,
        ),
    })
}

/// The search over offsets and fillets for one direction of the job.
struct Directed<'a> {
    job: &'a Job,
    setup: &'a Setup<'a>,
    offsets: &'a [f64],
    source: OffsetSource,
    /// The walls the base keeps clear of.
    footprint: Vec<Contour>,
}

impl Directed<'_> {
    /// Tries every candidate, numbered from `first + 1`, and then those the screen held back;
    /// none when the ring cannot follow a contour at all ([`Directed::follows_at_all`]).
    fn run(&self, first: usize, trial: &mut dyn Trial) -> ControlFlow<()> {
        if let Err(e) = self.follows_at_all() {
            trial.unbuildable(first + 1, e);
            return ControlFlow::Continue(());
        }
        let robot = self.setup.robot;
        let mut fillets = vec![robot.planning.corner_fillet];
        fillets.extend(
            FILLETS
                .iter()
                .filter(|&&r| r != robot.planning.corner_fillet),
        );
        let mut screened = Vec::new();
        let mut number = first;
        for &offset in self.offsets {
            let mut ring_seen: Vec<f64> = Vec::new();
            for &fillet in &fillets {
                let params = self.params(offset, fillet);
                number += 1;
                let Some(candidate) = self.candidate(number, params, trial) else {
                    continue;
                };
                // The fillet only changes rings with concave corners: skip a ring seen
                // already, and after a convex ring the other fillets.
                let ring = candidate.1.ring();
                let length = ring.length();
                if ring_seen.iter().any(|&l| (l - length).abs() < 1e-6) {
                    continue;
                }
                ring_seen.push(length);
                let same_for_every_fillet = ring.is_convex();
                let candidate = candidate.0;
                if !trial.screen(&candidate) {
                    screened.push((number, params));
                } else {
                    trial.attempt(candidate)?;
                }
                if same_for_every_fillet {
                    break;
                }
            }
        }
        for (number, params) in screened {
            // Built once already, and building is deterministic.
            if let Some((candidate, _)) = self.candidate(number, params, trial) {
                trial.attempt(candidate)?;
            }
        }
        ControlFlow::Continue(())
    }

    /// The ring's parameters at `offset` and `fillet`.
    fn params(&self, offset: f64, fillet: f64) -> BasePathParams {
        let robot = self.setup.robot;
        BasePathParams {
            offset,
            fillet,
            window: robot.planning.sync_window,
            heading_window: robot.planning.sync_window,
            lead: robot.arm.mount().translation.x,
        }
    }

    /// Whether the plain ring (no fillet) at the smallest offset follows every contour: if it
    /// does not ([`BasePathError::DoesNotFollow`]), no candidate does, and that is the error.
    ///
    /// Every candidate's ring is at least its offset from the walls, and the smallest offset's
    /// plain ring is the set of points exactly that far. A candidate's ring point `q` at
    /// distance `e` from the walls, nearest to wall point `p`, has on the segment `p–q` the
    /// point at the smallest offset from `p`, whose disc of that radius lies in the wall-free
    /// disc of radius `e` about `q`: a point of the plain ring, on the same side of the wall,
    /// abeam of the same `p`. So the stretches of a wall that the plain ring at the smallest
    /// offset is abeam of hold those of every larger offset and every fillet, and where it
    /// does not follow a wall (an S wall's bend tighter than the base's offset), none will:
    /// the ring gives up after one plain offset, in a fraction of a second, instead of
    /// building every offset and fillet (80 s on the tight S walls). The argument is for
    /// nearest points; the ring's abeam map spreads a concave corner along its normals, where
    /// a fillet might cover what the plain ring's normals miss, so there it is a heuristic
    /// (every example and fixture keeps its outcome): a refusal it gives up too early on
    /// costs completeness, never safety.
    fn follows_at_all(&self) -> Result<(), BasePathError> {
        let Some(smallest) = self.offsets.iter().copied().reduce(f64::min) else {
            return Ok(());
        };
        let params = self.params(smallest, 0.0);
        let followed = Ring::around(&self.footprint, params).and_then(|r| self.ways(&r, params));
        match followed {
            Err(e) if does_not_follow(&e) => Err(e),
            _ => Ok(()),
        }
    }

    /// Candidate `number` on `params`, with its ring; if it cannot be built, its failure is
    /// kept.
    fn candidate(
        &self,
        number: usize,
        params: BasePathParams,
        trial: &mut dyn Trial,
    ) -> Option<(Candidate, Arc<RingMotion>)> {
        match self.motion(params, trial) {
            Ok((job, motion)) => {
                let motion = Arc::new(motion);
                let summary = BaseSummary {
                    offset: params.offset,
                    offset_source: self.source,
                    path_length: match motion.paths() {
                        [one] => one.length(),
                        _ => motion.ring().length(),
                    },
                    cuts: Vec::new(),
                };
                let candidate = Candidate {
                    number,
                    job,
                    motion: Arc::clone(&motion) as Arc<dyn BaseMotion>,
                    summary,
                };
                Some((candidate, motion))
            }
            Err(e) => {
                trial.unbuildable(number, e);
                None
            }
        }
    }

    /// The ring around every contour and each contour's base path on it, its kernels widened
    /// for the base's limits. With several contours, an open wall may be printed from either
    /// side the ring serves: of the ways round that work, the one whose travel moves take
    /// least time is taken (the drawn direction on a tie; the first way of each wall beyond
    /// [`MAX_SIDE_CHOICES`] combinations), and the job returned says which. A contour the ring
    /// serves on neither side is an error that names it.
    fn motion(
        &self,
        params: BasePathParams,
        trial: &mut dyn Trial,
    ) -> Result<(Job, RingMotion), BasePathError> {
        let job = self.job;
        let ring = Ring::around(&self.footprint, params)?;
        let ways = self.ways(&ring, params)?;
        let take = |choice: &[usize]| -> (Job, RingMotion) {
            let mut chosen = job.clone();
            let mut paths = Vec::with_capacity(ways.len());
            for (i, &c) in choice.iter().enumerate() {
                let (reversed, path) = &ways[i][c];
                if *reversed {
                    chosen = chosen.reversed(i);
                }
                paths.push(path.clone());
            }
            (chosen, RingMotion::new(ring.clone(), paths))
        };
        let combinations: usize = ways.iter().map(Vec::len).product();
        if combinations == 1 || combinations > MAX_SIDE_CHOICES {
            return Ok(take(&vec![0; ways.len()]));
        }
        let mut best: Option<(f64, (Job, RingMotion))> = None;
        for k in 0..combinations {
            // Digit i of `k` in the mixed radix of the ways counts picks contour i's way.
            let mut rest = k;
            let choice: Vec<usize> = ways
                .iter()
                .map(|w| {
                    let c = rest % w.len();
                    rest /= w.len();
                    c
                })
                .collect();
            let (chosen, motion) = take(&choice);
            let shared: Arc<dyn BaseMotion> = Arc::new(motion.clone());
            let time = trial.travel_time(&chosen, &shared);
            if best.as_ref().is_none_or(|(t, _)| time < *t - 1e-9) {
                best = Some((time, (chosen, motion)));
            }
        }
        Ok(best.expect("at least one combination").1)
    }

    /// Each contour's base paths on `ring` (the drawn way, then the other way for an open
    /// wall among several), its kernels widened for the base's limits; a contour the ring
    /// serves on neither side is an error that names it.
    fn ways(
        &self,
        ring: &Ring,
        params: BasePathParams,
    ) -> Result<Vec<Vec<(bool, BasePath)>>, BasePathError> {
        let (job, robot, opts) = (self.job, self.setup.robot, self.setup.options);
        let mut ways: Vec<Vec<(bool, BasePath)>> = Vec::with_capacity(self.footprint.len());
        for (i, flat) in self.footprint.iter().enumerate() {
            let mut found = Vec::new();
            let mut first_error = None;
            let both = !flat.closed && self.footprint.len() > 1;
            for reversed in [false, true].into_iter().take(if both { 2 } else { 1 }) {
                let (mut flat, mut contour) = (flat.clone(), job.contours[i].clone());
                if reversed {
                    flat.points.reverse();
                    contour.points.reverse();
                }
                match ring.follow(&flat, params) {
                    Ok(p) => {
                        let length = BlendedContour::new(&contour, opts.corner_radius).length();
                        let p =
                            with_limit_windows(p, robot, opts.speed).with_contour_length(length);
                        found.push((reversed, p));
                    }
                    Err(e) => {
                        first_error.get_or_insert(e);
                    }
                }
            }
            if found.is_empty() {
                let e = first_error.expect("a way that failed left its error");
                return Err(named(e, job, i));
            }
            ways.push(found);
        }
        Ok(ways)
    }
}

/// Whether `e` says the ring does not follow a contour.
fn does_not_follow(e: &BasePathError) -> bool {
    match e {
        BasePathError::DoesNotFollow { .. } => true,
        BasePathError::Contour { source, .. } => does_not_follow(source),
        _ => false,
    }
}

/// A base-path error of contour `i`, named when the job has several.
fn named(e: BasePathError, job: &Job, i: usize) -> BasePathError {
    if job.contours.len() == 1 {
        e
    } else {
        BasePathError::Contour {
            name: job.names[i].clone(),
            source: Box::new(e),
        }
    }
}

/// Widens the synchronisation kernels where the base's limits need it.
///
/// A convex corner makes the abeam position jump by its arc and the heading by its turn; the
/// triangular kernel of half-width `w` turns a jump `J` into an acceleration `v²·J/w²`. The
/// windows are the robot file's `sync_window`, or wider so that this stays within half the
/// base's acceleration limits (the other half is left to the curvature of the ring).
fn with_limit_windows(base: BasePath, robot: &Robot, speed: f64) -> BasePath {
    let (jump, turn) = base.corner_jumps();
    let a = &robot.base.max_acceleration;
    let linear = a.x.min(a.y);
    let w = robot.planning.sync_window;
    let window = w.max(speed * (2.0 * jump / linear).sqrt());
    let heading_window = w.max(speed * (2.0 * turn / a.z).sqrt());
    base.with_windows(window, heading_window)
}

/// Lateral base offsets worth trying, most comfortable first.
///
/// Offsets start at the smallest that keeps the footprint clear of the bead (plus a 2 cm
/// allowance for the corners) and run outward in 2 cm steps. Each is scored by the smallest
/// normalised joint-limit margin over the lowest and highest layer, with the nozzle abeam and a
/// synchronisation window ahead or behind (where it is at corners); offsets the arm cannot
/// reach are dropped. The offset therefore follows from the robot's geometry, not a constant.
pub fn comfortable_offsets(
    robot: &Robot,
    z_low: f64,
    z_high: f64,
) -> Result<Vec<f64>, BasePathError> {
    let from = 0.5 * robot.base.width
        + 0.5 * robot.process.bead_width
        + robot.planning.base_clearance
        + 0.02;
    let to = from + 0.6;
    let w = robot.planning.sync_window;
    let arm = &robot.arm;
    let margin = |q: &Joints| arm.least_limit_margin(q);
    let base = base_transform(&BasePose::default(), robot.base.link_height);
    let score = |d: f64| -> f64 {
        let mut worst = f64::INFINITY;
        for z in [z_low, z_high] {
            for along in [-w, 0.0, w] {
                let abeam = robot.arm.mount().translation.x + along;
                let target = base.inverse_transform_point(&Point3::new(abeam, d, z));
                let best = (0..36)
                    .filter_map(|k| {
                        let psi = k as f64 * std::f64::consts::TAU / 36.0;
                        arm.inverse_in(&nozzle_down(&target, psi), robot.ik_class)
                    })
                    .map(|q| margin(&q))
                    .fold(0.0, f64::max);
                worst = worst.min(best);
            }
        }
        worst
    };
    let mut scored: Vec<(f64, f64)> = (0..=30)
        .map(|k| {
            let d = ((from + 0.02 * k as f64) * 1000.0).round() / 1000.0;
            (score(d), d)
        })
        .filter(|(s, d)| *s > 0.0 && *d <= to + 1e-9)
        .collect();
    if scored.is_empty() {
        return Err(BasePathError::NoReach {
            from,
            to,
            class: robot.ik_class,
            z_low,
            z_high,
        });
    }
    scored.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.total_cmp(&b.1)));
    Ok(scored.into_iter().map(|(_, d)| d).collect())
}
