//! The searched base path: where one offset ring does not serve (an S wall whose bends are
//! tighter than the ring's offset, a concave corner the base cannot turn in, separate
//! columns), each contour gets a base path of its own, found by dynamic programming over a
//! lattice of base poses beside the nozzle (`lattice`), inside the arm's inverse
//! reachability map (`reach`) and clear of the whole print's walls (`field`); the base
//! drives between contours over the free floor with the flow off (`travel`).
//!
//! It is the second strategy: the driver turns to it only when the ring found no plan, so
//! every specimen the ring plans keeps its plan.

mod field;
mod lattice;
mod reach;
mod relax;
mod sides;
mod smooth;
mod survey;
mod travel;

#[cfg(test)]
mod tests;

pub use smooth::CorridorPath;
pub use survey::{Binding, CorridorSurvey, SurveyBreak, SurveyPiece, SurveyStation, survey};

use std::sync::{Arc, Mutex};

use nalgebra::Point2;

use super::{
    BaseMotion, BasePathError, BaseStrategy, BaseSummary, BaseTravel, Candidate, OffsetSource,
    Setup, Trial, WallCut,
};
use crate::kinematics::BasePose;
use crate::pipeline::job::{Job, Stretch};
use crate::pipeline::nozzle_path::{BlendedContour, blend_one, footprint};
use crate::robot::Robot;
use crate::types::{Contour, CorridorMethod, PlanOptions};
pub(super) use field::Walls;
use lattice::{Blocked, Field, Lattice, RowId, RowMemo};
pub(super) use reach::{LazyReach, ReachMap};
use sides::{Piece, SideMap};
pub(super) use travel::Floor;

/// Extra clearances the lattice keeps beyond the footprint's, m, in the order tried: room
/// for the smoothing to cut corners without reaching a wall.
const MARGINS: [f64; 4] = [0.03, 0.06, 0.0, 0.10];

/// Smoothing kernels tried, as fractions of the robot file's `sync_window`: the narrower
/// keeps the base nearer the lattice's poses (in a concave corner, where the wide one cuts
/// out of reach), at higher but still small accelerations (a kink of the lattice path turns
/// into `v²·J/w`, J ≤ 1.5, w = 0.1 m: 0.15 m/s² at 0.1 m/s).
const WINDOWS: [f64; 3] = [1.0, 0.6, 0.4];

/// How far beyond the walls the travel search may drive, m.
pub(super) const FLOOR_SPAN: f64 = 3.0;

/// The searched base path (see the module doc).
#[derive(Clone, Copy, Debug)]
pub struct Corridor;

impl BaseStrategy for Corridor {
    fn name(&self) -> &'static str {
        "search"
    }

    fn search(&self, job: &Job, setup: &Setup, trial: &mut dyn Trial) -> Result<(), BasePathError> {
        let robot = setup.robot;
        let ground = Ground::shared(job, setup);
        let mut ways = vec![job.clone()];
        if job.contours.len() == 1 && !job.contours[0].closed {
            ways.push(job.reversed(0));
        }
        let lattice = ground.lattice(setup);
        let mut lattices = Lattices::new(&lattice, setup.options);
        let mut number = 0;
        for (m, window) in (0..MARGINS.len()).flat_map(|m| WINDOWS.iter().map(move |&w| (m, w))) {
            let window = window * robot.planning.sync_window;
            for (w, way) in ways.iter().enumerate() {
                number += 1;
                match motion(way, w, &mut lattices, m, window, &ground.floor) {
                    Ok((job, motion, cuts)) => {
                        let summary = BaseSummary {
                            offset: motion
                                .paths
                                .iter()
                                .map(CorridorPath::mean_offset)
                                .sum::<f64>()
                                / motion.paths.len() as f64,
                            offset_source: OffsetSource::Reach,
                            path_length: motion.paths.iter().map(CorridorPath::length).sum(),
                            cuts,
                        };
                        let candidate = Candidate {
                            number,
                            job,
                            motion: Arc::new(motion),
                            summary,
                        };
                        if trial.attempt(candidate).is_break() {
                            return Ok(());
                        }
                    }
                    Err(e) => trial.unbuildable(number, e),
                }
            }
        }
        Ok(())
    }
}

/// What every candidate of a job shares: the arm's reach map, the walls, the footprint
/// clearance every pose keeps, the free floor the base travels over, and the lattices' rows.
/// None of it depends on the nozzle speed.
struct Ground {
    reach: ReachMap,
    walls: Arc<Walls>,
    need: f64,
    floor: Arc<Floor>,
    rows: RowMemo,
}

/// What the searched base path keeps across plans of one job at other speeds (the speed
/// search's dry runs, [`Setup::memo`]): its `Ground`, with every lattice row computed so
/// far. It is kept for one job and one robot, and built again for another job or robot
/// (told apart by address and by the numbers the ground takes from it): a memo is meant to
/// serve one robot, unchanged, for its whole life. Even a stale one could only change which
/// base path the search proposes: every sample is checked against the robot given.
#[derive(Default)]
pub struct Memo {
    kept: Mutex<Option<(Fingerprint, Arc<Ground>)>>,
}

impl std::fmt::Debug for Memo {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let kept = self.kept.lock().is_ok_and(|k| k.is_some());
        f.debug_struct("Memo").field("kept", &kept).finish()
    }
}

/// What a [`Ground`] is built from: the robot (by address, and the numbers the ground takes
/// from it: footprint, clearance, J1's lead), the job's contours, its height range and the
/// corner radius.
#[derive(PartialEq)]
struct Fingerprint(usize, [u64; 4], Vec<Contour>, (u64, u64), u64);

impl Ground {
    /// The ground of `job`: the one kept in `setup`'s memo if it is of this job, else a new
    /// one (then kept there).
    fn shared(job: &Job, setup: &Setup) -> Arc<Ground> {
        let Some(memo) = setup.memo else {
            return Arc::new(Ground::new(job, setup));
        };
        let (z_low, z_high) = job.z_range();
        let robot = setup.robot;
        let print = Fingerprint(
            std::ptr::from_ref(robot) as usize,
            [
                need(robot),
                robot.base.length,
                robot.base.width,
                lead(robot),
            ]
            .map(f64::to_bits),
            job.contours.clone(),
            (z_low.to_bits(), z_high.to_bits()),
            setup.options.corner_radius.to_bits(),
        );
        let lock = || memo.kept.lock().unwrap_or_else(|e| e.into_inner());
        if let Some((p, ground)) = &*lock()
            && *p == print
        {
            return Arc::clone(ground);
        }
        // Built without the lock held (the rows are filled in parallel).
        let ground = Arc::new(Ground::new(job, setup));
        *lock() = Some((print, Arc::clone(&ground)));
        ground
    }

    fn new(job: &Job, setup: &Setup) -> Ground {
        let (robot, opts) = (setup.robot, setup.options);
        let (z_low, z_high) = job.z_range();
        let reach = ReachMap::new(robot, z_low, z_high);
        let walls = Arc::new(Walls::new(
            &footprint(&job.contours, opts.corner_radius),
            robot.base.length,
            robot.base.width,
        ));
        let need = need(robot);
        let around: Vec<Point2<f64>> = job.contours.iter().flat_map(|c| c.points.clone()).collect();
        let floor = Arc::new(Floor::new(Arc::clone(&walls), need, &around, FLOOR_SPAN));
        Ground {
            reach,
            walls,
            need,
            floor,
            rows: RowMemo::default(),
        }
    }

    fn lattice<'a>(&'a self, setup: &Setup) -> Lattice<'a> {
        Lattice {
            walls: &self.walls,
            reach: &self.reach,
            need: self.need,
            lead: lead(setup.robot),
            pass_lead: setup.layers.lead,
            memo: Some(&self.rows),
        }
    }
}

/// The footprint clearance every base pose keeps from a wall's centreline, m: half the bead
/// and the robot file's `planning.base_clearance` from its edge.
pub(super) fn need(robot: &Robot) -> f64 {
    0.5 * robot.process.bead_width + robot.planning.base_clearance
}

/// How far J1 is ahead of the base centre, m.
fn lead(robot: &Robot) -> f64 {
    robot.arm.mount().translation.x
}

/// Which contour's lattice: the way the job is taken, the contour, whether it is turned.
type Key = (usize, usize, bool);

/// A contour's lattice path at one margin, or where it is blocked.
type Chosen = Result<Vec<usize>, Blocked>;

/// The lattices of the contours met so far, and their lattice paths at each margin: the
/// candidates differ in margin and kernel, so each contour's lattice is built once and each
/// lattice path found once; the same for the side maps of walls cut into stretches, and for
/// the stretches.
struct Lattices<'a> {
    lattice: &'a Lattice<'a>,
    corner_radius: f64,
    method: CorridorMethod,
    fields: Vec<(Key, BlendedContour, Field)>,
    chosen: Vec<((Key, usize), Chosen)>,
    sides: Vec<(Key, BlendedContour, SideMap)>,
    stretches: Vec<((Key, usize), Stretches)>,
}

/// A wall's stretches at one margin, or where one is blocked.
type Stretches = Result<Vec<Cut>, Blocked>;

/// One stretch of a wall cut for its sides: where, its lattice and its lattice path.
struct Cut {
    piece: Piece,
    contour: BlendedContour,
    field: Field,
    chosen: Vec<usize>,
}

impl<'a> Lattices<'a> {
    fn new(lattice: &'a Lattice<'a>, opts: &PlanOptions) -> Lattices<'a> {
        Lattices {
            lattice,
            corner_radius: opts.corner_radius,
            method: opts.corridor_method,
            fields: Vec::new(),
            chosen: Vec::new(),
            sides: Vec::new(),
            stretches: Vec::new(),
        }
    }

    /// The stretches of open wall `key` (taken from `job`) printed from alternate sides at
    /// margin `m` (see [`sides`]), and each one's path smoothed by `window`; `Err(None)` where
    /// one side admits a pose all along (a cut would not help).
    fn stretches(
        &mut self,
        key: Key,
        job: &Job,
        m: usize,
        window: f64,
    ) -> Result<(Vec<Piece>, Vec<CorridorPath>), Option<Blocked>> {
        let max_margin = MARGINS.iter().copied().fold(0.0, f64::max);
        let f = match self.sides.iter().position(|e| e.0 == key) {
            Some(f) => f,
            None => {
                let wall = blend_one(job, key.1, self.corner_radius);
                let map = SideMap::new(self.lattice, &wall, max_margin, key);
                self.sides.push((key, wall, map));
                self.sides.len() - 1
            }
        };
        let c = match self.stretches.iter().position(|e| e.0 == (key, m)) {
            Some(c) => c,
            None => {
                let (_, wall, map) = &self.sides[f];
                let keep = self.lattice.need + MARGINS[m];
                let cuts = map
                    .pieces(
                        wall.length(),
                        self.lattice.pass_lead,
                        (self.lattice.need, keep),
                    )
                    .and_then(|pieces| {
                        pieces
                            .into_iter()
                            .map(|piece| {
                                let contour = wall.stretch(piece.0, piece.1, piece.2);
                                let id = RowId::Stretch(
                                    key,
                                    piece.0.to_bits(),
                                    piece.1.to_bits(),
                                    piece.2,
                                );
                                let field = self.lattice.field(&contour, max_margin, &id);
                                let chosen = field
                                    .chosen(self.lattice.need, MARGINS[m])
                                    .map_err(|b| on_wall(b, piece))?;
                                Ok(Cut {
                                    piece,
                                    contour,
                                    field,
                                    chosen,
                                })
                            })
                            .collect::<Result<Vec<Cut>, Blocked>>()
                    });
                self.stretches.push(((key, m), cuts));
                self.stretches.len() - 1
            }
        };
        let cuts = self.stretches[c].1.as_ref().map_err(|b| Some(b.clone()))?;
        let keep = self.lattice.need + MARGINS[m];
        if cuts.len() < 2 {
            return Err(None);
        }
        let paths = cuts
            .iter()
            .map(|c| {
                self.lattice
                    .follow(self.method, (&c.contour, &c.field, &c.chosen), window, keep)
                    .map_err(|b| on_wall(b, c.piece))
            })
            .collect::<Result<Vec<_>, Blocked>>()?;
        Ok((cuts.iter().map(|c| c.piece).collect(), paths))
    }

    /// The path of contour `key` (taken from `job`) at margin `m`, smoothed by `window`.
    fn path(
        &mut self,
        key: Key,
        job: &Job,
        m: usize,
        window: f64,
    ) -> Result<CorridorPath, Blocked> {
        let f = match self.fields.iter().position(|e| e.0 == key) {
            Some(f) => f,
            None => {
                let contour = blend_one(job, key.1, self.corner_radius);
                let max_margin = MARGINS.iter().copied().fold(0.0, f64::max);
                let field = self
                    .lattice
                    .field(&contour, max_margin, &RowId::Contour(key));
                self.fields.push((key, contour, field));
                self.fields.len() - 1
            }
        };
        let (_, contour, field) = &self.fields[f];
        let c = match self.chosen.iter().position(|e| e.0 == (key, m)) {
            Some(c) => c,
            None => {
                let chosen = field.chosen(self.lattice.need, MARGINS[m]);
                self.chosen.push(((key, m), chosen));
                self.chosen.len() - 1
            }
        };
        let chosen = self.chosen[c].1.clone()?;
        let keep = self.lattice.need + MARGINS[m];
        self.lattice
            .follow(self.method, (contour, field, &chosen), window, keep)
    }
}

/// Every contour's searched path (way `w` of the job, margin `m`, kernel `window`); with
/// several contours, an open wall the lattice cannot serve in its drawn direction is tried the
/// other way round; on the job's first way, an open wall served from neither side all along is
/// cut into stretches printed from alternate sides (the cuts are returned). A contour served
/// in none of these ways is an error that names it, where it is blocked and why.
fn motion(
    job: &Job,
    w: usize,
    lattices: &mut Lattices,
    m: usize,
    window: f64,
    floor: &Arc<Floor>,
) -> Result<(Job, CorridorMotion, Vec<WallCut>), BasePathError> {
    let mut job = job.clone();
    let mut paths = Vec::with_capacity(job.contours.len());
    let mut splits: Vec<(usize, Vec<Piece>)> = Vec::new();
    // A contour that fails is reported, but one whose corridor is empty somewhere, a later
    // one's included, before one whose poses only did not join up or smooth: that one fails
    // at every margin and kernel, and names what the print cannot have.
    let mut failed: Option<(usize, Blocked)> = None;
    for i in 0..job.contours.len() {
        let served = match serve(&job, i, w, lattices, m, window) {
            Ok(served) => served,
            Err(b) if b.empty => {
                failed = Some((i, b));
                break;
            }
            Err(b) => {
                failed.get_or_insert((i, b));
                continue;
            }
        };
        match served {
            Served::Whole(p) => paths.push(p),
            Served::Turned(turned, p) => {
                job = turned;
                paths.push(p);
            }
            Served::Cut(pieces, stretch_paths) => {
                paths.extend(stretch_paths);
                splits.push((i, pieces));
            }
        }
    }
    if let Some((i, b)) = failed {
        return Err(blocked(b, &job, i));
    }
    let mut cuts = Vec::new();
    for (i, pieces) in splits.iter().rev() {
        let wall = blend_one(&job, *i, lattices.corner_radius);
        let name = job.names[*i].clone();
        let stretches = pieces
            .iter()
            .map(|&(from, to, reversed)| {
                let polyline = wall.stretch(from, to, reversed).flatten();
                let stretch = Stretch {
                    wall: job.contours[*i].clone(),
                    from,
                    to,
                    reversed,
                    corner_radius: lattices.corner_radius,
                };
                (polyline, stretch)
            })
            .collect();
        job = job.split(*i, stretches);
        let here = pieces.iter().skip(1).map(|&(s, ..)| {
            let p = wall.at(s).0;
            WallCut {
                contour: name.clone(),
                s,
                x: p.x,
                y: p.y,
            }
        });
        cuts.splice(0..0, here);
    }
    Ok((
        job,
        CorridorMotion {
            paths,
            floor: Arc::clone(floor),
        },
        cuts,
    ))
}

/// How one contour is served.
enum Served {
    /// Its own path, the way the job holds it.
    Whole(CorridorPath),
    /// Its own path, the contour turned in this job.
    Turned(Job, CorridorPath),
    /// Cut into stretches printed from alternate sides, each with its path.
    Cut(Vec<Piece>, Vec<CorridorPath>),
}

/// Contour `i` of `job` served (see [`motion`]), or where it is blocked.
fn serve(
    job: &Job,
    i: usize,
    w: usize,
    lattices: &mut Lattices,
    m: usize,
    window: f64,
) -> Result<Served, Blocked> {
    let first = match lattices.path((w, i, false), job, m, window) {
        Ok(p) => return Ok(Served::Whole(p)),
        Err(first) => first,
    };
    if job.contours[i].closed {
        return Err(first);
    }
    if job.contours.len() > 1 {
        let turned = job.reversed(i);
        if let Ok(p) = lattices.path((w, i, true), &turned, m, window) {
            return Ok(Served::Turned(turned, p));
        }
    }
    if w > 0 {
        return Err(first);
    }
    match lattices.stretches((w, i, false), job, m, window) {
        Ok((pieces, paths)) => Ok(Served::Cut(pieces, paths)),
        Err(why) => Err(why.unwrap_or(first)),
    }
}

/// Where `b`, blocked on stretch `piece` of a wall, lies along the whole wall, and which
/// stretch it is. Never `empty`: the side map found a side for every station, so a
/// stretch's failure is one of where the cut fell.
fn on_wall(b: Blocked, (from, to, left): Piece) -> Blocked {
    let along = |s: f64| if left { to - s } else { from + s };
    let (s, until) = (along(b.s), along(b.until));
    Blocked {
        s: s.min(until),
        until: s.max(until),
        reason: format!(
            "on the stretch from {from:.3} to {to:.3} m printed from the wall's {}: {}",
            if left { "left" } else { "right" },
            b.reason
        ),
        empty: false,
        ..b
    }
}

/// The error of contour `i` blocked at `b`.
fn blocked(b: Blocked, job: &Job, i: usize) -> BasePathError {
    let on = job
        .layers
        .iter()
        .enumerate()
        .filter(|(_, l)| l.contours.iter().any(|p| p.path == i));
    let layers = on
        .map(|(k, _)| k as u32)
        .fold((u32::MAX, 0), |(a, b), k| (a.min(k), b.max(k)));
    BasePathError::NoCorridor {
        contour: job.names[i].clone(),
        layers,
        s: b.s,
        length: job.contours[i].length(),
        until: b.until,
        x: b.at.x,
        y: b.at.y,
        reason: b.reason,
    }
}

/// The searched base motion: each contour's path, and travel moves over the free floor.
#[derive(Clone, Debug)]
pub struct CorridorMotion {
    paths: Vec<CorridorPath>,
    floor: Arc<Floor>,
}

impl BaseMotion for CorridorMotion {
    fn pose(&self, path: usize, lap: i64, s: f64) -> BasePose {
        self.paths[path].pose_at(lap, s)
    }

    fn travel(&self, from: &BasePose, to: &BasePose) -> Arc<dyn BaseTravel> {
        Arc::new(self.floor.travel(from, to))
    }
}
