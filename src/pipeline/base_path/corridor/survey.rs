//! The corridor as a picture needs it: for each contour (or stretch of a wall) the search's
//! stations and whether a base pose is admissible at each, the base positions of every
//! lattice state coloured by what binds there, the path found and where the search breaks.
//!
//! It is one of the search's candidates taken apart: the one that passed, or on a refused plan
//! the one whose failure got furthest (`plan::Refusal`; the first, first margin, widest
//! kernel, the job as it comes, when the search could build none), so the break drawn is the
//! break named. Every contour is surveyed, past a blocked one too.

use std::collections::BTreeMap;

use nalgebra::Point2;

use super::lattice::{Blocked, Field, Lattice, STATION};
use super::{Ground, Lattices, MARGINS, Served, WINDOWS, blocked, serve};
use crate::kinematics::BasePose;
use crate::pipeline::base_path::{BasePathError, Setup};
use crate::pipeline::job::Job;
use crate::pipeline::nozzle_path::BlendedContour;

/// Side of the cells the base positions are gathered in, m (coarser for a long print, see
/// [`MAX_CELLS`]).
const CELL: f64 = 0.05;

/// About the most cells drawn: the cell grows with the print beyond it.
const MAX_CELLS: f64 = 40_000.0;

/// Width of the band of base positions beside a contour the cell count is estimated on, m.
const BAND: f64 = 1.5;

/// What binds at a station, or at a cell of base positions: ordered from the worst.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Binding {
    /// The arm reaches the nozzle from no lattice pose (here).
    Reach,
    /// The arm reaches it, but only from poses whose footprint comes too near a wall.
    Footprint,
    /// A pose is admissible.
    Admissible,
}

/// A station of the search along a contour.
#[derive(Clone, Debug, PartialEq)]
pub struct SurveyStation {
    /// Arc length along the contour (an open wall's stations run past its ends), m.
    pub s: f64,
    /// The nozzle there, world m.
    pub nozzle: Point2<f64>,
    /// The best of its lattice states.
    pub binding: Binding,
}

/// Where the search is blocked on a contour, as [`BasePathError::NoCorridor`] names it.
#[derive(Clone, Debug, PartialEq)]
pub struct SurveyBreak {
    /// The error the plan reports for it.
    pub error: BasePathError,
    /// The nozzle along the stretch without a way past, world m (one point where a single
    /// station binds).
    pub stretch: Vec<Point2<f64>>,
}

/// One contour's, or one stretch's, part of the corridor.
#[derive(Clone, Debug, PartialEq)]
pub struct SurveyPiece {
    /// The contour, as messages name it (a stretch: with its place along the wall).
    pub name: String,
    /// The search's stations.
    pub stations: Vec<SurveyStation>,
    /// The lattice path, one pose per station (none where the lattice has no path).
    pub lattice_path: Vec<BasePose>,
    /// The smoothed base path at every station (none where it could not be made).
    pub path: Vec<BasePose>,
    /// Where the search breaks on it.
    pub broken: Option<SurveyBreak>,
}

/// The corridor of a job (see the module doc).
#[derive(Clone, Debug, PartialEq)]
pub struct CorridorSurvey {
    /// Each contour, or each stretch of a wall cut for its sides, in the job's order.
    pub pieces: Vec<SurveyPiece>,
    /// Side of the cells, m.
    pub cell: f64,
    /// Each cell of base positions (its lower left corner, world m) that some lattice state
    /// puts the base centre in, and the best binding among them.
    pub cells: Vec<(Point2<f64>, Binding)>,
    /// The footprint clearance an admissible pose keeps from every wall, m.
    pub keep: f64,
}

/// The corridor of `job` at the search's candidate `number` (1: its first; see the module
/// doc).
pub fn survey(job: &Job, setup: &Setup, number: usize) -> CorridorSurvey {
    let ground = Ground::shared(job, setup);
    let lattice = ground.lattice(setup);
    let mut lattices = Lattices::new(&lattice, setup.options);
    // The candidates go margin by margin, kernel by kernel, way by way (see `Corridor`).
    let ways = if job.contours.len() == 1 && !job.contours[0].closed {
        2
    } else {
        1
    };
    let k = number.saturating_sub(1) % (MARGINS.len() * WINDOWS.len() * ways);
    let (w, m) = (k % ways, k / ways / WINDOWS.len());
    let window = WINDOWS[k / ways % WINDOWS.len()] * setup.robot.planning.sync_window;
    let keep = lattice.need + MARGINS[m];
    let mut job = if w == 0 { job.clone() } else { job.reversed(0) };
    let mut pieces = Vec::new();
    for i in 0..job.contours.len() {
        let name = job.names[i].clone();
        match serve(&job, i, w, &mut lattices, m, window) {
            Ok(Served::Whole(_)) => {
                pieces.push(piece(&lattices, (w, i, false), m, name, window, None))
            }
            Ok(Served::Turned(turned, _)) => {
                job = turned;
                pieces.push(piece(&lattices, (w, i, true), m, name, window, None));
            }
            Ok(Served::Cut(..)) => {
                let Some((_, Ok(cuts))) = lattices
                    .stretches
                    .iter()
                    .find(|e| e.0 == ((w, i, false), m))
                else {
                    continue;
                };
                for c in cuts {
                    let (from, to, left) = c.piece;
                    let side = if left { "left" } else { "right" };
                    let label = format!("{name}, {from:.2} to {to:.2} m from its {side}");
                    let path = lattice
                        .follow(
                            lattices.method,
                            (&c.contour, &c.field, &c.chosen),
                            window,
                            keep,
                        )
                        .ok();
                    pieces.push(drawn(
                        &lattice,
                        &c.field,
                        label,
                        keep,
                        Some(&c.chosen),
                        path.map(|p| poses(&p, &c.field, &c.contour, lattice.pass_lead)),
                        None,
                    ));
                }
            }
            Err(b) => {
                let error = blocked(b.clone(), &job, i);
                let key = (w, i, false);
                pieces.push(piece(&lattices, key, m, name, window, Some((b, error))));
            }
        }
    }
    let cells = cells(&lattice, &lattices, (w, m), keep, &pieces);
    CorridorSurvey {
        pieces,
        cell: cells.0,
        cells: cells.1,
        keep,
    }
}

/// The piece of the contour whose lattice is `key`, at margin `m`, blocked at `b` (with its
/// error) or not.
fn piece(
    lattices: &Lattices,
    key: super::Key,
    m: usize,
    name: String,
    window: f64,
    b: Option<(Blocked, BasePathError)>,
) -> SurveyPiece {
    let Some((_, contour, field)) = lattices.fields.iter().find(|e| e.0 == key) else {
        return SurveyPiece {
            name,
            stations: Vec::new(),
            lattice_path: Vec::new(),
            path: Vec::new(),
            broken: None,
        };
    };
    let chosen = lattices
        .chosen
        .iter()
        .find(|e| e.0 == (key, m))
        .and_then(|e| e.1.as_ref().ok());
    let keep = lattices.lattice.need + MARGINS[m];
    let path = chosen
        .and_then(|c| {
            let lattice = lattices.lattice;
            lattice
                .follow(lattices.method, (contour, field, c), window, keep)
                .ok()
        })
        .map(|p| poses(&p, field, contour, lattices.lattice.pass_lead));
    let broken = b.map(|(b, error)| SurveyBreak {
        stretch: stretch(contour, &b),
        error,
    });
    drawn(lattices.lattice, field, name, keep, chosen, path, broken)
}

/// A piece from its lattice, lattice path, smoothed path and break.
fn drawn(
    lattice: &Lattice,
    field: &Field,
    name: String,
    keep: f64,
    chosen: Option<&Vec<usize>>,
    path: Option<Vec<BasePose>>,
    broken: Option<SurveyBreak>,
) -> SurveyPiece {
    let stations = (0..field.st.len())
        .map(|k| SurveyStation {
            s: field.s0 + k as f64 * field.ds,
            nozzle: field.st[k].0,
            binding: match field.admits(k, keep as f32) {
                (_, true) => Binding::Admissible,
                (true, false) => Binding::Footprint,
                (false, false) => Binding::Reach,
            },
        })
        .collect();
    let lattice_path = chosen
        .map(|c| {
            (0..field.st.len())
                .map(|k| lattice.pose(field.grid, &field.st[k].0, field.frame[k], c[k]))
                .collect()
        })
        .unwrap_or_default();
    SurveyPiece {
        name,
        stations,
        lattice_path,
        path: path.unwrap_or_default(),
        broken,
    }
}

/// The smoothed path's pose at each station of `field` where the base drives on it (an open
/// wall's stations past its leads are only the kernels' context).
fn poses(
    path: &super::CorridorPath,
    field: &Field,
    contour: &BlendedContour,
    pass_lead: f64,
) -> Vec<BasePose> {
    let used = -pass_lead - STATION..=contour.length() + pass_lead + STATION;
    (0..field.st.len())
        .map(|k| field.s0 + k as f64 * field.ds)
        .filter(|s| field.closed || used.contains(s))
        .map(|s| path.pose_at(0, s))
        .collect()
}

/// The nozzle along the stretch `b` blocks, every centimetre; `b`'s arc lengths are along
/// the whole wall when it was blocked on a stretch of it, as `contour` is.
fn stretch(contour: &BlendedContour, b: &Blocked) -> Vec<Point2<f64>> {
    let n = ((b.until - b.s) / 0.01).ceil().max(0.0) as usize;
    let mut out: Vec<Point2<f64>> = (0..=n)
        .map(|k| {
            contour
                .at(b.s + (b.until - b.s) * k as f64 / n.max(1) as f64)
                .0
        })
        .collect();
    out[0] = b.at;
    out
}

/// The cells the lattice states of every surveyed lattice put the base centre in, each with
/// the best binding among them; and the cells' side.
fn cells(
    lattice: &Lattice,
    lattices: &Lattices,
    (w, m): (usize, usize),
    keep: f64,
    pieces: &[SurveyPiece],
) -> (f64, Vec<(Point2<f64>, Binding)>) {
    let length: f64 = pieces
        .iter()
        .map(|p| p.stations.len() as f64 * STATION)
        .sum();
    let cell = CELL.max((length * BAND / MAX_CELLS).sqrt());
    let mut best: BTreeMap<(i64, i64), Binding> = BTreeMap::new();
    let fields = lattices.fields.iter().filter(|e| e.0.0 == w).map(|e| &e.2);
    let cut = lattices
        .stretches
        .iter()
        .filter(|e| e.0.1 == m)
        .filter_map(|e| e.1.as_ref().ok())
        .flatten()
        .map(|c| &c.field);
    for field in fields.chain(cut) {
        for k in 0..field.st.len() {
            for q in 0..field.grid.states() {
                let pose = lattice.pose(field.grid, &field.st[k].0, field.frame[k], q);
                let (r, d) = field.state(k, q);
                let binding = if r <= 0.0 {
                    Binding::Reach
                } else if (d as f64) < keep {
                    Binding::Footprint
                } else {
                    Binding::Admissible
                };
                let at = (
                    (pose.x / cell).floor() as i64,
                    (pose.y / cell).floor() as i64,
                );
                let e = best.entry(at).or_insert(binding);
                *e = (*e).max(binding);
            }
        }
    }
    let cells = best
        .into_iter()
        .map(|((i, j), b)| (Point2::new(i as f64 * cell, j as f64 * cell), b))
        .collect();
    (cell, cells)
}
