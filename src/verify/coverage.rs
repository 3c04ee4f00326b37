//! Whether the file prints its specimen: every wall of every layer under a bead
//! (`walls printed`), no bead off the walls (`bead on walls`), and every bead at its layer's
//! height (`layer heights`).
//!
//! The first two are measured in the plane, layer by layer, against the specimen as the planner prints
//! it: conditioned by the robot file's own rules (crumbs and duplicates dropped, pieces joined
//! and closed), so that what conditioning drops on purpose is not asked for. A row's bead
//! covers the wall within half the bead width of the nozzle, so that is the tolerance of both:
//! a stretch of wall is printed where consecutive extruding rows of its layer both lie within
//! it, and a stretch left bare is a failure once it is longer than that half width (the beads
//! on either side of a shorter one spread over it).
//!
//! A drawing's walls are those of every layer the file has; a sliced specimen's layer `k` is
//! the file's layer `k`, and a layer the specimen does not have is a bead off the walls.

use std::collections::BTreeMap;

use nalgebra::Point2;

use super::{CheckOutcome, Context, Tally};
use crate::geometry::polyline::Polyline;
use crate::types::{Contour, Specimen, bounding_box};

/// One wall, with its bounding box, so that rows far from it cost a comparison.
pub(super) struct Wall {
    line: Polyline,
    lo: Point2<f64>,
    hi: Point2<f64>,
}

impl Wall {
    fn new(contour: &Contour) -> Wall {
        // Conditioning keeps no contour without points.
        let (lo, hi) = bounding_box([contour]).unwrap_or_default();
        Wall {
            line: Polyline::new(contour),
            lo,
            hi,
        }
    }

    /// A lower bound on the distance from `p` to the wall: the distance to its box.
    fn box_distance(&self, p: &Point2<f64>) -> f64 {
        let dx = (self.lo.x - p.x).max(p.x - self.hi.x).max(0.0);
        let dy = (self.lo.y - p.y).max(p.y - self.hi.y).max(0.0);
        dx.hypot(dy)
    }

    /// Where `p` is along the wall, if it is within `tol` of it.
    fn along_within(&self, p: &Point2<f64>, tol: f64) -> Option<f64> {
        if self.box_distance(p) > tol {
            return None;
        }
        let (along, d) = self.line.project(p);
        (d <= tol).then_some(along)
    }
}

/// The walls the planner prints, by layer.
pub(super) enum Printed {
    /// A drawing: the same walls on every layer, and its layer height if stated.
    Every {
        walls: Vec<Wall>,
        layer_height: Option<f64>,
    },
    /// A sliced specimen: each layer's own, at its height.
    Each(Vec<Layer>),
}

/// A sliced specimen's layer.
pub(super) struct Layer {
    z: f64,
    walls: Vec<Wall>,
}

impl Printed {
    /// The walls of `specimen`, conditioned as the planner prints it; `layer_height`, a
    /// drawing's, if stated.
    pub(super) fn new(specimen: &Specimen, layer_height: Option<f64>) -> Printed {
        let walls = |cs: &[Contour]| cs.iter().map(Wall::new).collect();
        match specimen {
            Specimen::Drawing(d) => Printed::Every {
                walls: walls(&d.contours),
                layer_height,
            },
            Specimen::Sliced(s) => Printed::Each(
                s.layers
                    .iter()
                    .map(|l| Layer {
                        z: l.z,
                        walls: walls(&l.contours),
                    })
                    .collect(),
            ),
        }
    }

    /// The walls of layer `k`; `None` past a sliced specimen's last layer.
    fn layer(&self, k: u32) -> Option<&[Wall]> {
        match self {
            Printed::Every { walls, .. } => Some(walls),
            Printed::Each(l) => l.get(k as usize).map(|l| l.walls.as_slice()),
        }
    }

    /// How many layers a sliced specimen has.
    fn count(&self) -> Option<usize> {
        match self {
            Printed::Every { .. } => None,
            Printed::Each(l) => Some(l.len()),
        }
    }
}

/// Every wall of every layer is under a bead: no stretch of wall longer than half the bead
/// width without an extruding row of its layer within half the bead width.
pub(super) fn check_walls_printed(ctx: &Context) -> CheckOutcome {
    const NAME: &str = "walls printed";
    let Some(printed) = &ctx.printed else {
        return not_checked(NAME);
    };
    let tol = half_bead(ctx);
    let s = ctx.samples;
    // Each layer's first row and extruding rows: of every layer the file has, and every
    // layer a sliced specimen has (a drawing's layers are the file's, however numbered).
    let mut layers: BTreeMap<u32, (Option<usize>, Vec<usize>)> = match printed {
        Printed::Every { .. } => BTreeMap::new(),
        Printed::Each(l) => (0..u32::try_from(l.len()).unwrap_or(u32::MAX))
            .map(|k| (k, (None, Vec::new())))
            .collect(),
    };
    for (i, r) in s.iter().enumerate() {
        let entry = match printed {
            Printed::Every { .. } => Some(layers.entry(r.layer).or_default()),
            Printed::Each(_) => layers.get_mut(&r.layer),
        };
        if let Some((first, extruding)) = entry {
            first.get_or_insert(i);
            if r.extruding {
                extruding.push(i);
            }
        }
    }
    let mut t = Tally::new(NAME, "m", true);
    for (&k, (first, rows)) in &layers {
        for wall in printed.layer(k).unwrap_or_default() {
            let covered = covered(ctx, wall, rows, tol);
            for gap in gaps(&covered, wall.line.length(), wall.line.is_closed()) {
                // Where to point: the flow's last row before the gap (of the two rows that
                // bound it, the earlier); with nothing printed, the layer's first row, or the
                // file's last if the layer is missing.
                let row = gap.row.or(*first).unwrap_or(s.len() - 1);
                let at = || ctx.at(row, None);
                t.measure(gap.length, at);
                if gap.length > tol {
                    let len = wall.line.length();
                    let [a, b] = [gap.from, gap.from + gap.length]
                        .map(|s| wall.line.point_at(if s > len { s - len } else { s }));
                    t.fail(
                        || {
                            format!(
                                "a {:.3} m stretch of a {len:.3} m wall of layer {k}, between \
                                 ({:.3}, {:.3}) and ({:.3}, {:.3}) m, has no extruding row \
                                 within {tol:.3} m (half the bead)",
                                gap.length, a.x, a.y, b.x, b.y,
                            )
                        },
                        at,
                    );
                }
            }
        }
    }
    t.outcome()
}

/// Every extruding row lays its bead on a wall of its layer: within half the bead width of
/// one, on a layer the specimen has.
pub(super) fn check_bead_on_walls(ctx: &Context) -> CheckOutcome {
    const NAME: &str = "bead on walls";
    let Some(printed) = &ctx.printed else {
        return not_checked(NAME);
    };
    let tol = half_bead(ctx);
    let mut t = Tally::new(NAME, "m", true);
    // The wall nearest the last row, tried first: it bounds the search of the others.
    let mut last = 0;
    for (i, r) in ctx.samples.iter().enumerate() {
        if !r.extruding {
            continue;
        }
        let Some(walls) = printed.layer(r.layer) else {
            t.fail(
                || {
                    format!(
                        "the nozzle extrudes on layer {}, and the specimen has {} layer(s)",
                        r.layer,
                        printed.count().unwrap_or_default()
                    )
                },
                || ctx.at(i, None),
            );
            continue;
        };
        let p = r.nozzle.xy();
        let mut best = (f64::INFINITY, 0);
        for w in std::iter::once(last).chain(0..walls.len()) {
            let Some(wall) = walls.get(w) else { continue };
            if wall.box_distance(&p) < best.0 {
                let d = wall.line.project(&p).1;
                if d < best.0 {
                    best = (d, w);
                }
            }
        }
        let (d, w) = best;
        last = w;
        t.measure(d, || ctx.at(i, None));
        if d > tol {
            t.fail(
                || {
                    format!(
                        "the nozzle extrudes {d:.3} m from the nearest wall of its layer (at \
                         most {tol:.3} m, half the bead)"
                    )
                },
                || ctx.at(i, None),
            );
        }
    }
    t.outcome()
}

/// Every extruding row is at its layer's height: a sliced specimen's Z, or a drawing's
/// `(k + 1)·h`, `h` the stated layer height or else the file's first layer's (a drawing
/// brings none), or on the
/// climb from the layer below to it (a lone closed contour's ramp). A row above its layer
/// lays no bead on it; one below the layer under it digs into that. Within the robot's
/// tracking tolerance. On an uneven floor the floor's own checks measure the heights.
pub(super) fn check_layer_heights(ctx: &Context) -> CheckOutcome {
    const NAME: &str = "layer heights";
    let Some(printed) = &ctx.printed else {
        return not_checked(NAME);
    };
    if ctx.floor.is_some() {
        return CheckOutcome::not_checked(
            NAME,
            "m",
            "on an uneven floor the layers level out: the first layer and beads checks measure them",
        );
    }
    let h = match printed {
        Printed::Every { layer_height, .. } => {
            layer_height.unwrap_or_else(|| super::layer_height_of(ctx.samples, f64::NAN))
        }
        Printed::Each(_) => f64::NAN,
    };
    // Where layer `k`'s nozzle rides.
    let height = |k: u32| match printed {
        Printed::Every { .. } => Some((f64::from(k) + 1.0) * h).filter(|z| z.is_finite()),
        Printed::Each(l) => l.get(k as usize).map(|l| l.z),
    };
    let tol = ctx.robot.planning.max_tracking_error;
    let mut t = Tally::new(NAME, "m", true);
    for (i, r) in ctx.samples.iter().enumerate().filter(|(_, r)| r.extruding) {
        // A layer the specimen lacks is the bead check's failure.
        let (Some(top), Some(below)) = (height(r.layer), height(r.layer.saturating_sub(1))) else {
            continue;
        };
        let z = r.nozzle.z;
        let off = (z - top).max(below - z).max(0.0);
        t.measure(off, || ctx.at(i, None));
        if off > tol {
            t.fail(
                || {
                    let range = if below < top {
                        format!("from {below:.4} m (the layer below) to {top:.4} m")
                    } else {
                        format!("{top:.4} m")
                    };
                    format!(
                        "the nozzle extrudes at z = {z:.4} m, where its layer is at {range} \
                         (tolerance {tol:.4} m)"
                    )
                },
                || ctx.at(i, None),
            );
        }
    }
    t.outcome()
}

fn not_checked(check: &'static str) -> CheckOutcome {
    CheckOutcome::not_checked(
        check,
        "m",
        "needs the specimen (--specimen FILE.svg or FILE.gcode)",
    )
}

fn half_bead(ctx: &Context) -> f64 {
    0.5 * ctx.robot.process.bead_width
}

/// A stretch of wall printed: from and to along it, and the row at each end.
#[derive(Clone, Copy, Debug)]
struct Stretch {
    from: f64,
    to: f64,
    rows: [usize; 2],
}

/// The stretches of `wall` that the extruding `rows` (of its layer, in order) print: between
/// two consecutive rows both within `tol` of it.
fn covered(ctx: &Context, wall: &Wall, rows: &[usize], tol: f64) -> Vec<Stretch> {
    let (len, closed) = (wall.line.length(), wall.line.is_closed());
    let mut out = Vec::new();
    let mut last: Option<(usize, Point2<f64>, Option<f64>)> = None;
    for &i in rows {
        let p = ctx.samples[i].nozzle.xy();
        let here = wall.along_within(&p, tol);
        if let (Some((j, q, Some(a))), Some(b)) = (last, here)
            && j + 1 == i
        {
            let mut d = b - a;
            if closed && d > 0.5 * len {
                d -= len;
            } else if closed && d < -0.5 * len {
                d += len;
            }
            // Two points this near each other and the wall are this near along it; a larger
            // jump crosses to another part of the wall that the bead between them does not.
            if d.abs() <= (p - q).norm() + 2.0 * tol {
                let rows = if d >= 0.0 { [j, i] } else { [i, j] };
                push_stretch(&mut out, [a.min(a + d), a.max(a + d)], rows, len, closed);
            }
        }
        last = Some((i, p, here));
    }
    out
}

/// Adds the stretch from `from` to `to` along a wall of length `len`, printed by `rows` at
/// its ends, split where a closed wall's start falls inside it.
fn push_stretch(
    out: &mut Vec<Stretch>,
    [from, to]: [f64; 2],
    rows: [usize; 2],
    len: f64,
    closed: bool,
) {
    let mut push = |from, to| out.push(Stretch { from, to, rows });
    if closed && from < 0.0 {
        push(from + len, len);
        push(0.0, to);
    } else if closed && to > len {
        push(from, len);
        push(0.0, to - len);
    } else {
        push(from, to);
    }
}

/// A stretch of wall no row prints.
#[derive(Clone, Copy, Debug)]
struct Gap {
    from: f64,
    length: f64,
    /// The earlier of the rows at the ends of the printed stretches either side of it (the
    /// one there is, at an open wall's end); `None` if nothing of the wall is printed.
    row: Option<usize>,
}

/// The stretches of a wall of length `len` that `covered` leaves bare, in order along it.
fn gaps(covered: &[Stretch], len: f64, closed: bool) -> Vec<Gap> {
    let mut spans = covered.to_vec();
    spans.sort_by(|a, b| a.from.total_cmp(&b.from));
    let Some(first) = spans.first().copied() else {
        return vec![Gap {
            from: 0.0,
            length: len,
            row: None,
        }];
    };
    let mut out = Vec::new();
    let mut gap = |from: f64, to: f64, row: usize| {
        if to > from {
            out.push(Gap {
                from,
                length: to - from,
                row: Some(row),
            });
        }
    };
    if !closed {
        gap(0.0, first.from, first.rows[0]);
    }
    // The printed reach so far, and the row at its end.
    let (mut reach, mut row) = (first.to, first.rows[1]);
    for s in &spans[1..] {
        gap(reach, s.from, row.min(s.rows[0]));
        if s.to > reach {
            (reach, row) = (s.to, s.rows[1]);
        }
    }
    if closed {
        // Round the start: from the reach to the first stretch's start, one lap on.
        gap(reach, first.from + len, row.min(first.rows[0]));
    } else {
        gap(reach, len, row);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lengths(g: &[Gap]) -> Vec<f64> {
        g.iter().map(|g| (g.length * 1e6).round() / 1e6).collect()
    }

    fn s(from: f64, to: f64) -> Stretch {
        Stretch {
            from,
            to,
            rows: [0, 0],
        }
    }

    #[test]
    fn the_bare_stretches_of_an_open_and_a_closed_wall() {
        // Open, 10 long: bare at the start, between and at the end.
        let g = gaps(&[s(1.0, 4.0), s(3.0, 5.0), s(6.0, 9.5)], 10.0, false);
        assert_eq!(lengths(&g), [1.0, 1.0, 0.5]);
        // Closed: the bare stretch round the start is one, from 9.5 to 1 a lap on.
        let g = gaps(&[s(1.0, 4.0), s(3.0, 5.0), s(6.0, 9.5)], 10.0, true);
        assert_eq!(lengths(&g), [1.0, 1.5]);
        assert!((g[1].from - 9.5).abs() < 1e-12);
        // All of it, and none of it.
        assert!(gaps(&[s(0.0, 10.0)], 10.0, true).is_empty());
        assert!(gaps(&[s(0.0, 10.0)], 10.0, false).is_empty());
        let g = gaps(&[], 10.0, true);
        assert_eq!(lengths(&g), [10.0]);
        assert!(g[0].row.is_none());
    }

    #[test]
    fn a_stretch_across_a_closed_wall_s_start_is_split_there() {
        let mut out = Vec::new();
        push_stretch(&mut out, [9.0, 11.0], [0, 1], 10.0, true);
        push_stretch(&mut out, [-0.5, 0.5], [1, 0], 10.0, true);
        let ends: Vec<(f64, f64)> = out.iter().map(|s| (s.from, s.to)).collect();
        assert_eq!(ends, [(9.0, 10.0), (0.0, 1.0), (9.5, 10.0), (0.0, 0.5)]);
        assert!(gaps(&out, 10.0, true).iter().all(|g| g.length < 8.1));
    }
}
