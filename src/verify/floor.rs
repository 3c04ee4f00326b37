//! The checks of a trajectory planned on an uneven floor (`--floor`), from the file and the
//! floor alone (the planner's levelling is not rebuilt: its inputs are not in the file):
//!
//! - **base on the floor**: the stance columns are the floor's stance under the footprint at
//!   the row's base pose, and within the tilt limit;
//! - **first layer above the floor**: every extruding row of layer 0 is the stated layer
//!   height above the floor under the nozzle;
//! - **beads on the layer below**: every extruding row of a later layer is at least one
//!   layer height and at most `1 + floor_bead_growth` of it above the top of the layer below
//!   under the nozzle (the previous layer's extruding path within half a bead width, its
//!   highest point there), except over the first `layer_ramp` metres of each extruding
//!   stretch, where the nozzle climbs out of the layer below, over that zone of the layer
//!   below, and where nothing of the layer below is under it.
//!
//! The same look-up tells the collision replay where the nozzle is on a ramp (less than a
//! layer height above the layer below), and the nozzle speed is checked in the plane.

use std::collections::HashMap;
use std::sync::Arc;

use super::{CheckOutcome, Context, Tally};
use crate::check::collision::CollisionChecker;
use crate::floor::Floor;
use crate::types::Sample;
use crate::types::digits::{apart, versus};

/// How far the stance columns may be from the floor's stance: the rounding of the fit.
const STANCE_TOLERANCE: f64 = 1e-9;

/// How much less than a layer height above the layer below a nozzle is taken as climbing out
/// of it (the planner's margin for the same decision).
const RAMP_MARGIN: f64 = 1e-4;

/// What the rows say of their layers over the floor, row by row.
pub(super) struct Rows {
    /// The layer height the file is checked against, m.
    pub(super) layer_height: f64,
    /// The top of the layer below under the nozzle, where the previous layer's extruding
    /// path passes within half a bead width (rows of layer 0: none), and whether that point
    /// of it is in its own ramp zone.
    below: Vec<Option<(f64, bool)>>,
    /// Whether the row is within the first `layer_ramp` metres (in the plane) of an
    /// extruding stretch of a layer above the first, where the nozzle may climb.
    ramp_zone: Vec<bool>,
}

impl Rows {
    /// The rows of `samples`, a layer `layer_height` tall, beads `bead_width` wide, layers
    /// climbing over `ramp` metres.
    pub(super) fn new(samples: &[Sample], layer_height: f64, bead_width: f64, ramp: f64) -> Rows {
        let mut ramp_zone = vec![false; samples.len()];
        let mut run = f64::INFINITY;
        for i in 0..samples.len() {
            let s = &samples[i];
            let fresh = i == 0 || {
                let p = &samples[i - 1];
                !p.extruding || p.layer != s.layer || p.contour != s.contour
            };
            run = if fresh {
                0.0
            } else {
                run + (s.nozzle.xy() - samples[i - 1].nozzle.xy()).norm()
            };
            ramp_zone[i] = s.extruding && s.layer > 0 && run < ramp;
        }
        let paths = Paths::new(samples, bead_width, &ramp_zone);
        let below = samples
            .iter()
            .map(|s| {
                let k = s.layer.checked_sub(1)?;
                paths.top(k, s.nozzle.x, s.nozzle.y)
            })
            .collect();
        Rows {
            layer_height,
            below,
            ramp_zone,
        }
    }

    /// Per row, whether the nozzle is on a ramp out of the layer below: less than a layer
    /// height above its top, or in its ramp zone over the layer below's (a climb laid on a
    /// climb, whose wedge the nozzle's flat end meets uphill).
    pub(super) fn on_ramp(&self, samples: &[Sample]) -> Vec<bool> {
        samples
            .iter()
            .zip(&self.below)
            .zip(&self.ramp_zone)
            .map(|((s, b), &zone)| {
                b.is_some_and(|(z, climbing)| {
                    s.nozzle.z - z < self.layer_height - RAMP_MARGIN || (zone && climbing)
                })
            })
            .collect()
    }

    /// Whether row `i` may climb (the nozzle speed's lower bound does not hold there).
    pub(super) fn in_ramp_zone(&self, i: usize) -> bool {
        self.ramp_zone[i]
    }
}

/// The floor a file was planned on, and the layer height it is checked against.
#[derive(Clone, Copy, Debug)]
pub struct OnFloor<'a> {
    /// The floor.
    pub floor: &'a Arc<Floor>,
    /// The layer height, m: the first layer is this high above the floor, and every later
    /// bead at least this thick.
    pub layer_height: f64,
}

/// `checker` replaying the rows on `floor`: the bead boxes as tall as the thickest bead the
/// beads check allows, and the rows telling where the nozzle climbs out of the layer below.
pub(super) fn on_floor<'a>(
    checker: CollisionChecker<'a>,
    ctx: &Context,
    floor: &Arc<Floor>,
    rows: &Rows,
) -> CollisionChecker<'a> {
    let r = ctx.robot;
    checker.on_floor_rows(
        floor.clone(),
        (r.base.length, r.base.width),
        (1.0 + r.process.floor_bead_growth) * rows.layer_height,
        rows.on_ramp(ctx.samples),
    )
}

/// The most cells of a bead width one extruding segment is indexed over.
const MAX_PIECES: f64 = 10_000.0;

/// Each layer's extruding path, segment by segment, in cells of a bead width.
struct Paths<'a> {
    samples: &'a [Sample],
    ramp_zone: &'a [bool],
    cell: f64,
    /// (layer, cell x, cell y) → the segments (index of their first row) touching the cell.
    cells: HashMap<(u32, i64, i64), Vec<usize>>,
}

impl<'a> Paths<'a> {
    fn new(samples: &'a [Sample], bead_width: f64, ramp_zone: &'a [bool]) -> Paths<'a> {
        let cell = bead_width.max(1e-3);
        let mut cells: HashMap<(u32, i64, i64), Vec<usize>> = HashMap::new();
        for (i, w) in samples.windows(2).enumerate() {
            let (a, b) = (&w[0], &w[1]);
            if !(a.extruding && b.extruding && a.layer == b.layer) {
                continue;
            }
            // The cells along the segment, a piece at most a cell long at a time (each piece's
            // box spans at most 2 × 2 cells), so the work grows with its length, not its box.
            let (pa, pb) = (a.nozzle.xy(), b.nozzle.xy());
            let pieces = ((pb - pa).norm() / cell).ceil();
            if pieces.is_nan() || pieces > MAX_PIECES {
                // Only a row that jumps thousands of bead widths while extruding (the nozzle
                // speed check fails it): not a bead any later layer rests on.
                continue;
            }
            let pieces = (pieces as usize).max(1);
            let at = |j: usize| pa + (pb - pa) * (j as f64 / pieces as f64);
            let mut touched: Vec<(i64, i64)> = Vec::new();
            for j in 0..pieces {
                let (lo, hi) = (at(j).inf(&at(j + 1)), at(j).sup(&at(j + 1)));
                let (x0, y0) = ((lo.x / cell).floor() as i64, (lo.y / cell).floor() as i64);
                let (x1, y1) = ((hi.x / cell).floor() as i64, (hi.y / cell).floor() as i64);
                for cx in x0..=x1 {
                    for cy in y0..=y1 {
                        touched.push((cx, cy));
                    }
                }
            }
            touched.sort_unstable();
            touched.dedup();
            for (cx, cy) in touched {
                cells.entry((a.layer, cx, cy)).or_default().push(i);
            }
        }
        Paths {
            samples,
            ramp_zone,
            cell,
            cells,
        }
    }

    /// The top of layer `k` under `(x, y)`: of each stretch of its extruding path that passes
    /// within half a bead width in the plane, the height (linear along each segment) at its
    /// point nearest `(x, y)`, and of those the highest (where a layer's end overlaps its
    /// start, the end is on top), with whether it is in its stretch's ramp zone.
    fn top(&self, k: u32, x: f64, y: f64) -> Option<(f64, bool)> {
        let r = 0.5 * self.cell;
        let p = nalgebra::Vector2::new(x, y);
        let span =
            |v: f64| ((v - r) / self.cell).floor() as i64..=((v + r) / self.cell).floor() as i64;
        // (segment, distance, height) of every segment within reach.
        let mut near: Vec<(usize, f64, f64)> = Vec::new();
        for cx in span(x) {
            for cy in span(y) {
                let Some(segments) = self.cells.get(&(k, cx, cy)) else {
                    continue;
                };
                for &i in segments {
                    let (a, b) = (&self.samples[i].nozzle, &self.samples[i + 1].nozzle);
                    let d = b.xy() - a.xy();
                    let len2 = d.norm_squared();
                    let f = if len2 > 0.0 {
                        ((p - a.xy().coords).dot(&d) / len2).clamp(0.0, 1.0)
                    } else {
                        0.0
                    };
                    let gap = (a.xy().coords + d * f - p).norm();
                    if gap <= r {
                        near.push((i, gap, a.z + (b.z - a.z) * f));
                    }
                }
            }
        }
        near.sort_by_key(|a| a.0);
        near.dedup_by_key(|n| n.0);
        // Per stretch (consecutive segments), its nearest point: (last segment, distance,
        // height, segment of the nearest point).
        let mut top: Option<(f64, usize)> = None;
        let mut keep = |r: (usize, f64, f64, usize)| {
            if top.is_none_or(|t| r.2 > t.0) {
                top = Some((r.2, r.3));
            }
        };
        let mut run: Option<(usize, f64, f64, usize)> = None;
        for (i, d, z) in near {
            run = match run {
                Some(r) if i == r.0 + 1 => Some(if d < r.1 {
                    (i, d, z, i)
                } else {
                    (i, r.1, r.2, r.3)
                }),
                done => {
                    if let Some(r) = done {
                        keep(r);
                    }
                    Some((i, d, z, i))
                }
            };
        }
        if let Some(r) = run {
            keep(r);
        }
        top.map(|(z, i)| (z, self.ramp_zone[i] || self.ramp_zone[i + 1]))
    }
}

/// The base's `base_z`, `base_roll`, `base_pitch` columns are the floor's stance under the
/// footprint at the row's base pose, and its tilt is within the robot's limit.
pub(super) fn check_stance(ctx: &Context, floor: &Floor) -> CheckOutcome {
    let r = ctx.robot;
    let stances = ctx.stances.unwrap_or(&[]);
    let mut t = Tally::new("base on the floor", "° of tilt", true);
    for (i, (s, got)) in ctx.samples.iter().zip(stances).enumerate() {
        let when = || format!("at t = {:.3} s", s.t);
        let want = match floor.stance(&s.base, r.base.length, r.base.width, &when) {
            Ok(w) => w,
            Err(e) => {
                t.fail(|| e.to_string(), || ctx.at(i, None));
                continue;
            }
        };
        let tilt = got.tilt();
        t.measure(tilt.to_degrees(), || ctx.at(i, None));
        let off = (got.z - want.z)
            .abs()
            .max((got.roll - want.roll).abs())
            .max((got.pitch - want.pitch).abs());
        if off > STANCE_TOLERANCE {
            t.fail(
                || {
                    let pairs = [
                        (got.z, want.z),
                        (got.roll, want.roll),
                        (got.pitch, want.pitch),
                    ];
                    let d = pairs
                        .iter()
                        .map(|&(a, b)| apart(a, &[b], 6))
                        .max()
                        .unwrap_or(6);
                    format!(
                        "the stance columns (z {:.d$} m, roll {:.d$}, pitch {:.d$} rad) are not \
                         the floor's under the footprint (z {:.d$} m, roll {:.d$}, pitch {:.d$} \
                         rad)",
                        got.z, got.roll, got.pitch, want.z, want.roll, want.pitch
                    )
                },
                || ctx.at(i, None),
            );
        } else if tilt.to_degrees() > r.base.max_floor_tilt_deg {
            t.fail(
                || {
                    let [tilt, most] = versus(tilt.to_degrees(), r.base.max_floor_tilt_deg, 2);
                    format!("the base tilts {tilt}° (limit {most}°, base.max_floor_tilt)")
                },
                || ctx.at(i, None),
            );
        }
    }
    t.outcome()
}

/// Every extruding row of the first layer is the stated layer height above the floor under
/// the nozzle, within the robot's tracking tolerance.
pub(super) fn check_first_layer(ctx: &Context, floor: &Floor, rows: &Rows) -> CheckOutcome {
    let tol = ctx.robot.planning.max_tracking_error;
    let h = rows.layer_height;
    let mut t = Tally::new(
        "first layer above the floor",
        "m off the layer height",
        true,
    );
    for (i, s) in ctx.samples.iter().enumerate() {
        if !(s.extruding && s.layer == 0) {
            continue;
        }
        let Some(ground) = floor.height(s.nozzle.x, s.nozzle.y) else {
            t.fail(
                || "the floor does not cover the nozzle".to_owned(),
                || ctx.at(i, None),
            );
            continue;
        };
        let off = (s.nozzle.z - ground - h).abs();
        t.measure(off, || ctx.at(i, None));
        if off > tol {
            t.fail(
                || {
                    let [above, h] = versus((s.nozzle.z - ground) * 1e3, h * 1e3, 3);
                    format!("the nozzle is {above} mm above the floor, not the layer height {h} mm")
                },
                || ctx.at(i, None),
            );
        }
    }
    t.outcome()
}

/// Every extruding row above the first layer, past its stretch's ramp and over the layer
/// below, lays a bead between one layer height and `1 + floor_bead_growth` of it thick (the
/// nozzle's height above the layer below's top), within the robot's tracking tolerance: the
/// layers never come down on the one below, and level out no faster than the process allows.
pub(super) fn check_beads(ctx: &Context, rows: &Rows) -> CheckOutcome {
    let tol = ctx.robot.planning.max_tracking_error;
    let h = rows.layer_height;
    let most = (1.0 + ctx.robot.process.floor_bead_growth) * h;
    let mut t = Tally::new("beads on the layer below", "m thick", true);
    for (i, s) in ctx.samples.iter().enumerate() {
        let Some((top, climbing)) = rows.below[i] else {
            continue;
        };
        if !s.extruding || rows.ramp_zone[i] || climbing {
            continue;
        }
        let bead = s.nozzle.z - top;
        t.measure(bead, || ctx.at(i, None));
        if bead < h - tol || bead > most + tol {
            t.fail(
                || {
                    let (bead, h, most) = (bead * 1e3, h * 1e3, most * 1e3);
                    let d = apart(bead, &[h, most], 3);
                    format!(
                        "the bead is {bead:.d$} mm thick on the layer below, not within {h:.d$} \
                         to {most:.d$} mm (the layer height, and process.floor_bead_growth {} \
                         more)",
                        ctx.robot.process.floor_bead_growth
                    )
                },
                || ctx.at(i, None),
            );
        }
    }
    t.outcome()
}
