//! Stage 0: contour conditioning, between the readers and the job.
//!
//! The readers are faithful: they give the paths as the file draws them, seam gaps, crumbs,
//! sampling density and all. This stage turns them into what the planner prints, by rules
//! whose tolerances are the robot file's `[conditioning]` table ([`ConditioningParams`]),
//! and it reports what it did ([`ConditionSummary`]). On each layer of a sliced path, or on
//! the whole drawing:
//!
//! 1. **Join and close.** Open pieces whose ends are at most `join_gap` apart are joined into
//!    one, and an open piece whose own ends are at most `close_gap` apart becomes a loop; the
//!    gap is bridged by a straight segment. Candidate pairs of ends are taken nearest first,
//!    so the result does not depend on the order of the file. A piece is closed only if it
//!    encloses an area (its mean width, area / length, is more than half the simplification
//!    tolerance), so a line traced there and back stays open. A joined piece runs the way of
//!    its earliest piece in the file, and a loop starts where that piece starts (a slicer's
//!    seam).
//! 2. **Drop.** Pieces shorter than `min_length` once joined (gap fill, wipes, primes) are
//!    dropped; a warning gives their count, total length and where the first are. So is a
//!    piece that lies along another of its own layer (or drawing) within twice
//!    `simplify_tolerance`: a kept piece's copy, in either direction (a path duplicated by
//!    mistake), or a part of a longer piece before or after it (a stretch drawn over a wall),
//!    whose bead would be laid twice ([`Duplicates`]). A layer left empty is removed; a print left empty is an
//!    error.
//! 3. **Simplify.** Every contour is simplified within `simplify_tolerance` by Douglas–Peucker
//!    ([`crate::geometry::simplify`]: the Hausdorff distance to the input is at most the
//!    tolerance). Duplicate and collinear points go, and a curve keeps only the points its
//!    shape needs, whatever density and number of decimals it was written with. A closed
//!    contour keeps its first point (a slicer's seam), an open one both ends.
//!
//! 4. **Repeat.** On a sliced path, a contour that traces, before its simplification, the
//!    same path as a kept contour of an earlier layer within twice `simplify_tolerance`
//!    ([`same_within`]; a loop turning the same way, an open piece from the same end to the
//!    same end) is replaced by
//!    that one, its seam too: a slicer writes the same wall on every layer with another seam
//!    and its own rounding, and the planner then follows one wall, not one per layer. A
//!    conditioned contour is within twice the tolerance of its input (the robot file caps the
//!    tolerance at 0.025 mm, so at most 0.05 mm).
//!
//! The order is the one that keeps what prints: joining first keeps the short end of a wall
//! that a slicer wrote apart from it, which dropping first would lose.

use std::fmt;

use nalgebra::Point2;
use serde::Serialize;
use thiserror::Error;

use crate::geometry::simplify::{lies_along, same_within, simplify_contour};
use crate::io::specimen::{SAME_POINT, mm};
use crate::robot::ConditioningParams;
use crate::types::{Contour, Drawing, Sliced, SlicedLayer, Specimen, bounding_box};

/// How many places a warning or a summary lists.
const LISTED: usize = 5;

/// A specimen as the planner prints it, and what conditioning did to it.
#[derive(Clone, Debug, PartialEq)]
pub struct Conditioned {
    /// The conditioned specimen: the same kind as the input.
    pub specimen: Specimen,
    /// What was bridged, joined, dropped and simplified.
    pub summary: ConditionSummary,
}

/// Nothing printable is left.
#[derive(Clone, Debug, PartialEq, Error)]
#[error(
    "nothing printable once conditioned: all {count} extruded piece(s) are shorter than {} mm \
     (conditioning.min_length), {} mm in all",
    mm(*min_length),
    mm(*total_length)
)]
pub struct NothingLeft {
    /// How many pieces there were.
    pub count: usize,
    /// Their total length, m.
    pub total_length: f64,
    /// The shortest length kept, m.
    pub min_length: f64,
}

/// Where a piece came from: its layer (none for a drawing), its index among the contours of
/// its layer as read, and its line in the file (G-code).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Place {
    /// The layer, 0-based, for a sliced path.
    pub layer: Option<usize>,
    /// The piece's index in its layer (or drawing) as read.
    pub contour: usize,
    /// The 1-based line of the file where it starts, when the file has lines.
    pub line: Option<usize>,
}

impl fmt::Display for Place {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (self.layer, self.line) {
            (Some(k), Some(l)) => write!(f, "layer {k} line {l}"),
            (Some(k), None) => write!(f, "layer {k} contour {}", self.contour),
            (None, Some(l)) => write!(f, "line {l}"),
            (None, None) => write!(f, "contour {}", self.contour),
        }
    }
}

/// Gaps bridged, by closing loops or joining pieces.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Bridges {
    /// How many gaps wider than a micrometre were bridged.
    pub count: usize,
    /// The widest, m (0 if none).
    pub largest_gap: f64,
    /// Where the widest was.
    pub at: Option<Place>,
}

impl Bridges {
    fn add(&mut self, gap: f64, at: Place) {
        if gap <= SAME_POINT {
            return;
        }
        self.count += 1;
        if gap > self.largest_gap {
            self.largest_gap = gap;
            self.at = Some(at);
        }
    }
}

/// Pieces dropped for being too short.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Dropped {
    /// How many.
    pub count: usize,
    /// Their total length, m.
    pub total_length: f64,
    /// The longest, m.
    pub longest: f64,
    /// Where the first few were (in layer and file order).
    pub first: Vec<Place>,
    /// Layers left with nothing to print and removed, by their index as read.
    pub empty_layers: Vec<usize>,
}

/// Points before and after simplification.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Simplification {
    /// Points of the kept contours before simplification (every layer counted).
    pub points_in: usize,
    /// Points after.
    pub points_out: usize,
    /// The largest Hausdorff distance between a contour and its simplification, m.
    pub largest_deviation: f64,
}

/// What conditioning did, for the report and the summary.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ConditionSummary {
    /// The tolerances it worked with.
    pub tolerances: ConditioningParams,
    /// Loops closed across a gap.
    pub closed: Bridges,
    /// Pieces joined across a gap (each join counted).
    pub joined: Bridges,
    /// Pieces dropped.
    pub dropped: Dropped,
    /// The simplification.
    pub simplified: Simplification,
    /// Contours of a sliced path that repeat one of an earlier layer within the tolerance
    /// (another seam, the slicer's rounding) and are printed as that one.
    pub repeated: usize,
    /// Pieces that trace another of their own layer (or drawing): dropped.
    #[serde(skip_serializing_if = "Duplicates::is_empty")]
    pub duplicates: Duplicates,
}

/// Pieces that lie along another piece of the same layer within twice `simplify_tolerance`:
/// a copy of it (in either direction: of two copies the first is kept), or a part of a
/// longer one (an open stretch drawn over a wall). Printed, its bead would be laid a second
/// time on the other's, by a nozzle that rides on its own layer.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Duplicates {
    /// How many were dropped.
    pub count: usize,
    /// The first few: where each was, and the piece it repeats.
    pub first: Vec<(Place, Place)>,
}

impl Duplicates {
    fn is_empty(&self) -> bool {
        self.count == 0
    }
}

impl ConditionSummary {
    fn new(tolerances: ConditioningParams) -> ConditionSummary {
        ConditionSummary {
            tolerances,
            closed: Bridges::default(),
            joined: Bridges::default(),
            dropped: Dropped::default(),
            simplified: Simplification::default(),
            repeated: 0,
            duplicates: Duplicates::default(),
        }
    }

    /// Warnings for the user: what was dropped.
    pub fn warnings(&self) -> Vec<String> {
        let d = &self.dropped;
        let mut out = Vec::new();
        if d.count > 0 {
            let places: Vec<String> = d.first.iter().map(Place::to_string).collect();
            let more = if d.count > d.first.len() { ", …" } else { "" };
            out.push(format!(
                "{} piece(s) shorter than {} mm dropped ({} mm in all, the longest {} mm): {}{more}",
                d.count,
                mm(self.tolerances.min_length),
                mm(d.total_length),
                mm(d.longest),
                places.join(", ")
            ));
        }
        let dup = &self.duplicates;
        if dup.count > 0 {
            let places: Vec<String> = dup
                .first
                .iter()
                .map(|(at, of)| format!("{at} (along {of})"))
                .collect();
            let more = if dup.count > dup.first.len() {
                ", …"
            } else {
                ""
            };
            out.push(format!(
                "{} piece(s) lying along another of their layer within {} mm (a copy, or a part \
                 of it) dropped, so that no bead is laid twice: {}{more}",
                dup.count,
                mm(2.0 * self.tolerances.simplify_tolerance),
                places.join(", ")
            ));
        }
        if !d.empty_layers.is_empty() {
            let list: Vec<String> = d.empty_layers.iter().map(usize::to_string).collect();
            out.push(format!(
                "layer(s) {} held only such pieces and are not printed",
                list.join(", ")
            ));
        }
        out
    }

    /// One line on what changed, or `None` when conditioning changed nothing.
    pub fn describe(&self) -> Option<String> {
        let mut parts = Vec::new();
        let bridged = |what: &str, b: &Bridges| {
            let at = b.at.map(|p| format!(" at {p}")).unwrap_or_default();
            format!(
                "{} {what} (largest gap {} mm{at})",
                b.count,
                mm(b.largest_gap)
            )
        };
        if self.closed.count > 0 {
            parts.push(bridged("loop(s) closed", &self.closed));
        }
        if self.joined.count > 0 {
            parts.push(bridged("join(s)", &self.joined));
        }
        if self.dropped.count > 0 {
            parts.push(format!(
                "{} short piece(s) dropped ({} mm)",
                self.dropped.count,
                mm(self.dropped.total_length)
            ));
        }
        let s = &self.simplified;
        if s.points_out < s.points_in {
            parts.push(format!(
                "{} → {} points (within {} mm)",
                s.points_in,
                s.points_out,
                mm(s.largest_deviation)
            ));
        }
        if self.duplicates.count > 0 {
            parts.push(format!(
                "{} duplicate piece(s) dropped",
                self.duplicates.count
            ));
        }
        if self.repeated > 0 {
            parts.push(format!(
                "{} contour(s) printed as the same wall of an earlier layer (within {} mm)",
                self.repeated,
                mm(self.tolerances.simplify_tolerance)
            ));
        }
        (!parts.is_empty()).then(|| parts.join(", "))
    }
}

/// Why conditioning gave no specimen.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum ConditionError {
    /// Nothing printable is left.
    #[error(transparent)]
    NothingLeft(#[from] NothingLeft),
    /// The stage itself failed (a panic, caught): a bug, with its message.
    #[error("contour conditioning failed (a bug: please report it): {cause}")]
    Failed {
        /// The panic's message.
        cause: String,
    },
}

/// Conditions `specimen` by `params` (see the module doc). A panic inside the stage is
/// caught and returned as [`ConditionError::Failed`], so one bad specimen cannot take a
/// batch or the caller down with it.
pub fn condition(
    specimen: &Specimen,
    params: &ConditioningParams,
) -> Result<Conditioned, ConditionError> {
    std::panic::catch_unwind(|| condition_unguarded(specimen, params)).unwrap_or_else(|panic| {
        Err(ConditionError::Failed {
            cause: crate::error::panic_cause(panic.as_ref()),
        })
    })
}

fn condition_unguarded(
    specimen: &Specimen,
    params: &ConditioningParams,
) -> Result<Conditioned, ConditionError> {
    let mut summary = ConditionSummary::new(*params);
    let mut all = Tally::default();
    let specimen = match specimen {
        Specimen::Drawing(d) => {
            let (contours, _) =
                condition_group(&d.contours, &[], None, params, &mut summary, &mut all, None);
            if contours.is_empty() {
                return Err(all.nothing_left(params).into());
            }
            Specimen::Drawing(Drawing {
                contours,
                warnings: d.warnings.clone(),
            })
        }
        Specimen::Sliced(s) => {
            let mut layers = Vec::with_capacity(s.layers.len());
            let mut distinct: Vec<Contour> = Vec::new();
            for (k, layer) in s.layers.iter().enumerate() {
                let (contours, lines) = condition_group(
                    &layer.contours,
                    &layer.lines,
                    Some(k),
                    params,
                    &mut summary,
                    &mut all,
                    Some(&mut distinct),
                );
                if contours.is_empty() {
                    summary.dropped.empty_layers.push(k);
                } else {
                    layers.push(SlicedLayer {
                        z: layer.z,
                        contours,
                        lines,
                    });
                }
            }
            if layers.is_empty() {
                return Err(all.nothing_left(params).into());
            }
            Specimen::Sliced(Sliced {
                layers,
                feed_rate: s.feed_rate,
                feed_rate_line: s.feed_rate_line,
                warnings: s.warnings.clone(),
            })
        }
    };
    Ok(Conditioned { specimen, summary })
}

/// The kept contour of an earlier layer that `c`, before simplification, repeats (step 4 of
/// the module doc): within twice the tolerance both ways, as a simplification is within the
/// tolerance of its own input; a closed one turning the same way, an open one from the same
/// end to the same end.
fn repeat_of<'a>(
    c: &Contour,
    distinct: &'a [Contour],
    params: &ConditioningParams,
) -> Option<&'a Contour> {
    let tol = 2.0 * params.simplify_tolerance;
    let ends = |p: &[Point2<f64>]| (p[0], p[p.len() - 1]);
    distinct.iter().find(|d| {
        d.closed == c.closed
            && (c.closed && d.is_ccw() == c.is_ccw()
                || !c.closed && {
                    let ((a0, a1), (b0, b1)) = (ends(&d.points), ends(&c.points));
                    (a0 - b0).norm() <= tol && (a1 - b1).norm() <= tol
                })
            && same_within(&d.points, d.closed, &c.points, c.closed, tol)
    })
}

/// A kept piece, as it came, with where it was and its bounding box.
type Kept = (Contour, Place, Option<(Point2<f64>, Point2<f64>)>);

/// The kept piece of `group` that `c` (of bounding box `bounds`) traces, in either direction,
/// within twice `simplify_tolerance` (see [`Duplicates`]); bounding boxes are compared first.
fn duplicate_of<'g>(
    group: &'g [Kept],
    c: &Contour,
    bounds: Option<(Point2<f64>, Point2<f64>)>,
    params: &ConditioningParams,
) -> Option<&'g Kept> {
    let tol = 2.0 * params.simplify_tolerance;
    let (lo, hi) = bounds?;
    group.iter().find(|(g, _, b)| {
        b.is_some_and(|(g_lo, g_hi)| (g_lo - lo).amax() <= tol && (g_hi - hi).amax() <= tol)
            && same_within(&g.points, g.closed, &c.points, c.closed, tol)
    })
}

/// The piece of `pieces` (other than `c` itself, at `at`) that `c` (of bounding box
/// `bounds`) lies along within twice `simplify_tolerance` without being a copy of it: `c` is
/// a part of a longer path (see [`Duplicates`]). Bounding boxes are compared first.
fn part_of<'g>(
    pieces: &[&'g Kept],
    c: &Contour,
    at: Place,
    bounds: Option<(Point2<f64>, Point2<f64>)>,
    params: &ConditioningParams,
) -> Option<&'g Kept> {
    let tol = 2.0 * params.simplify_tolerance;
    let (lo, hi) = bounds?;
    pieces.iter().copied().find(|(g, g_at, b)| {
        *g_at != at
            && b.is_some_and(|(g_lo, g_hi)| (g_lo - lo).max() <= tol && (hi - g_hi).max() <= tol)
            && lies_along(&c.points, c.closed, &g.points, g.closed, tol)
            && !lies_along(&g.points, g.closed, &c.points, c.closed, tol)
    })
}

/// Every piece read, for the error when none is kept.
#[derive(Default)]
struct Tally {
    count: usize,
    length: f64,
}

impl Tally {
    fn nothing_left(&self, params: &ConditioningParams) -> NothingLeft {
        NothingLeft {
            count: self.count,
            total_length: self.length,
            min_length: params.min_length,
        }
    }
}

/// A contour on its way through the stage: its points, whether closed, and the place of its
/// earliest piece.
struct Piece {
    points: Vec<Point2<f64>>,
    closed: bool,
    at: Place,
}

/// Conditions the contours of one layer (or drawing); `lines` gives each one's line in the
/// file (empty or 0: none). Returns the kept contours and their lines. With `distinct` (the
/// contours of the layers before), a contour that repeats one of them is replaced by it.
fn condition_group(
    contours: &[Contour],
    lines: &[usize],
    layer: Option<usize>,
    params: &ConditioningParams,
    summary: &mut ConditionSummary,
    all: &mut Tally,
    mut distinct: Option<&mut Vec<Contour>>,
) -> (Vec<Contour>, Vec<usize>) {
    let place = |i: usize| Place {
        layer,
        contour: i,
        line: lines.get(i).copied().filter(|&l| l > 0),
    };
    let mut closed = Vec::new();
    let mut open = Vec::new();
    for (i, c) in contours.iter().enumerate() {
        all.count += 1;
        all.length += c.length();
        // A contour without a point has no end to join or compare (and nothing to print,
        // even with `min_length = 0`).
        if c.points.is_empty() {
            continue;
        }
        let piece = Piece {
            points: deduplicated(&c.points),
            closed: c.closed,
            at: place(i),
        };
        if c.closed {
            closed.push(piece);
        } else {
            open.push(piece);
        }
    }
    let mut pieces = closed;
    pieces.extend(chain(open, params, summary));
    pieces.sort_by_key(|p| p.at.contour);
    let mut kept = Vec::with_capacity(pieces.len());
    let mut kept_lines = Vec::with_capacity(pieces.len());
    // This group's kept pieces as they came, to tell a copy by.
    let mut group: Vec<Kept> = Vec::new();
    // Every piece as a contour with its place, box and length, once.
    let pieces: Vec<(Kept, f64)> = pieces
        .into_iter()
        .map(|p| {
            let c = Contour {
                points: p.points,
                closed: p.closed,
            };
            let (b, length) = (bounding_box([&c]), c.length());
            ((c, p.at, b), length)
        })
        .collect();
    // Those long enough to print, to tell a part of a longer one by.
    let printable: Vec<&Kept> = pieces
        .iter()
        .filter(|(_, length)| *length >= params.min_length)
        .map(|(k, _)| k)
        .collect();
    for ((contour, at, bounds), length) in &pieces {
        let (at, bounds, length) = (*at, *bounds, *length);
        if length < params.min_length {
            let d = &mut summary.dropped;
            d.count += 1;
            d.total_length += length;
            d.longest = d.longest.max(length);
            if d.first.len() < LISTED {
                d.first.push(at);
            }
            continue;
        }
        if let Some((_, of, _)) = duplicate_of(&group, contour, bounds, params)
            .or_else(|| part_of(&printable, contour, at, bounds, params))
        {
            let d = &mut summary.duplicates;
            d.count += 1;
            if d.first.len() < LISTED {
                d.first.push((at, *of));
            }
            continue;
        }
        group.push((contour.clone(), at, bounds));
        kept_lines.push(at.line.unwrap_or(0));
        if let Some(d) = distinct
            .as_deref()
            .and_then(|d| repeat_of(contour, d, params))
        {
            if d != contour {
                summary.repeated += 1;
            }
            kept.push(d.clone());
            continue;
        }
        let s = simplify_contour(&contour.points, contour.closed, params.simplify_tolerance);
        let sim = &mut summary.simplified;
        sim.points_in += contour.points.len();
        sim.points_out += s.points.len();
        sim.largest_deviation = sim.largest_deviation.max(s.deviation);
        let c = Contour {
            points: s.points,
            closed: contour.closed,
        };
        if let Some(d) = distinct.as_deref_mut() {
            d.push(c.clone());
        }
        kept.push(c);
    }
    (kept, kept_lines)
}

/// `points` without consecutive repeats (closer than [`SAME_POINT`]).
fn deduplicated(points: &[Point2<f64>]) -> Vec<Point2<f64>> {
    let mut out: Vec<Point2<f64>> = Vec::with_capacity(points.len());
    for p in points {
        if out.last().is_none_or(|l| (p - l).norm() > SAME_POINT) {
            out.push(*p);
        }
    }
    out
}

/// An end of an open piece: `2·piece` for its start, `2·piece + 1` for its end.
type End = usize;

/// A chain of open pieces, each run forwards or backwards.
struct Chain {
    parts: Vec<(usize, bool)>,
    closed: bool,
}

impl Chain {
    /// The end the chain starts at, and the one it ends at.
    fn ends(&self) -> (End, End) {
        let (first, rev_first) = self.parts[0];
        let (last, rev_last) = self.parts[self.parts.len() - 1];
        (
            2 * first + rev_first as usize,
            2 * last + 1 - rev_last as usize,
        )
    }

    fn reverse(&mut self) {
        self.parts.reverse();
        for p in &mut self.parts {
            p.1 = !p.1;
        }
    }
}

/// Joins and closes the open `pieces` (step 1 of the module doc), nearest ends first.
///
/// Long because its three steps share the pieces' end points and the chains built so far:
/// the pairs of ends within reach (a sweep along x), the greedy joins nearest first, and the
/// chains laid out as pieces (closed where their ends meet).
fn chain(
    pieces: Vec<Piece>,
    params: &ConditioningParams,
    summary: &mut ConditionSummary,
) -> Vec<Piece> {
    let n = pieces.len();
    let point = |e: End| -> Point2<f64> {
        let pts = &pieces[e / 2].points;
        if e % 2 == 0 {
            pts[0]
        } else {
            pts[pts.len() - 1]
        }
    };
    let reach = params.join_gap.max(params.close_gap);
    // Every pair of ends within reach, by a sweep along x.
    let mut ends: Vec<End> = (0..2 * n).collect();
    ends.sort_by(|&a, &b| point(a).x.total_cmp(&point(b).x).then(a.cmp(&b)));
    let mut pairs: Vec<(f64, End, End)> = Vec::new();
    for (i, &a) in ends.iter().enumerate() {
        let pa = point(a);
        for &b in &ends[i + 1..] {
            let pb = point(b);
            if pb.x - pa.x > reach {
                break;
            }
            let d = (pb - pa).norm();
            if d <= reach && a / 2 != b / 2 || d <= params.close_gap && a / 2 == b / 2 {
                pairs.push((d, a.min(b), a.max(b)));
            }
        }
    }
    pairs.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)).then(x.2.cmp(&y.2)));
    let mut chains: Vec<Option<Chain>> = (0..n)
        .map(|i| {
            Some(Chain {
                parts: vec![(i, false)],
                closed: false,
            })
        })
        .collect();
    let mut chain_of: Vec<usize> = (0..n).collect();
    let earliest = |c: &Chain| c.parts.iter().map(|p| p.0).min().unwrap_or(0);
    for (d, a, b) in pairs {
        let (ca, cb) = (chain_of[a / 2], chain_of[b / 2]);
        let free = |c: usize, e: End, chains: &[Option<Chain>]| {
            chains[c]
                .as_ref()
                .is_some_and(|ch| !ch.closed && (ch.ends().0 == e || ch.ends().1 == e))
        };
        if !free(ca, a, &chains) || !free(cb, b, &chains) {
            continue;
        }
        if ca == cb {
            let ch = chains[ca].as_ref().expect("a live chain");
            if d > params.close_gap {
                continue;
            }
            if as_loop(points_of(ch, &pieces), params.simplify_tolerance).is_some() {
                summary.closed.add(d, pieces[earliest(ch)].at);
                chains[ca].as_mut().expect("a live chain").closed = true;
            }
            continue;
        }
        if d > params.join_gap {
            continue;
        }
        // The chain with the earliest piece keeps its way; the other is turned to meet it.
        let (base, other, e_base, e_other) = {
            let (ea, eb) = (
                earliest(chains[ca].as_ref().expect("a live chain")),
                earliest(chains[cb].as_ref().expect("a live chain")),
            );
            if ea <= eb {
                (ca, cb, a, b)
            } else {
                (cb, ca, b, a)
            }
        };
        let mut o = chains[other].take().expect("a live chain");
        let at = pieces[earliest(chains[base].as_ref().expect("a live chain"))].at;
        summary.joined.add(d, at);
        let bc = chains[base].as_mut().expect("a live chain");
        if bc.ends().1 == e_base {
            if o.ends().0 != e_other {
                o.reverse();
            }
            bc.parts.extend(o.parts);
        } else {
            if o.ends().1 != e_other {
                o.reverse();
            }
            o.parts.append(&mut bc.parts);
            bc.parts = o.parts;
        }
        for &(p, _) in &bc.parts {
            chain_of[p] = base;
        }
    }
    chains
        .into_iter()
        .flatten()
        .map(|mut ch| {
            let first = earliest(&ch);
            if ch.closed {
                // A loop starts where its earliest piece does (which runs forwards).
                let k = ch.parts.iter().position(|p| p.0 == first).unwrap_or(0);
                ch.parts.rotate_left(k);
            }
            let at = pieces[first].at;
            let points = points_of(&ch, &pieces);
            let (points, closed) = if ch.closed {
                (
                    as_loop(points, params.simplify_tolerance).expect("checked when closed"),
                    true,
                )
            } else {
                (points, false)
            };
            Piece { points, closed, at }
        })
        .collect()
}

/// The points of a chain, end to end, without a repeat where two pieces meet.
fn points_of(ch: &Chain, pieces: &[Piece]) -> Vec<Point2<f64>> {
    let mut out: Vec<Point2<f64>> = Vec::new();
    for &(p, rev) in &ch.parts {
        let pts = &pieces[p].points;
        let mut push = |q: &Point2<f64>| {
            if out.last().is_none_or(|l| (q - l).norm() > SAME_POINT) {
                out.push(*q);
            }
        };
        if rev {
            pts.iter().rev().for_each(&mut push);
        } else {
            pts.iter().for_each(&mut push);
        }
    }
    out
}

/// The open polyline `points` as a loop (its last point dropped if it repeats the first), if
/// it is one: at least 3 points and an area, not a line traced there and back.
fn as_loop(mut points: Vec<Point2<f64>>, tolerance: f64) -> Option<Vec<Point2<f64>>> {
    if points.len() >= 2 && (points[points.len() - 1] - points[0]).norm() <= SAME_POINT {
        points.pop();
    }
    let c = Contour {
        points,
        closed: true,
    };
    (c.points.len() >= 3 && c.signed_area().abs() > 0.5 * tolerance * c.length())
        .then_some(c.points)
}

#[cfg(test)]
mod tests;
