//! The hose: concrete reaches the nozzle from a pump that stands still, through a hose the
//! base drags behind it. A base that circles a closed wall winds the hose around it.
//!
//! **Winding.** The hose is attached at the base centre (`base_x`, `base_y`: what the
//! trajectory file gives). Its winding around the specimen is the signed, unwrapped angle the
//! base centre sweeps around a reference point inside the specimen ([`reference_point`]),
//! in turns, counter-clockwise positive:
//!
//! - with an anchor (the pump, `--hose-anchor`), measured from the anchor's direction, the
//!   base's first angle taken within half a turn of it: the hose starts straight from the
//!   pump, and `w` turns means it wraps `|w|` times around the specimen;
//! - without an anchor, measured from the base's first position: the winding since the start,
//!   as if the pump stood behind the base where it starts.
//!
//! The whole turns of that angle are a property of the hose's path around the specimen (the
//! same for every reference point inside a closed wall); the fraction depends on the point,
//! which the report gives. `max_winding_turns` is the largest `|w|` over every sample.
//!
//! **Length.** The hose must reach the base: the report gives the largest distance from the
//! anchor to the base centre, and a length that also allows one circle of the base's largest
//! distance from the reference point for each turn wound (an upper bound on the hull the hose
//! lies round).
//!
//! **Directions.** A closed contour printed the other way (clockwise, the base outside it,
//! driving its ring backwards with the same poses) unwinds what the layer before wound. The
//! plan tries the layers' directions in [`arrangements`] order, and the first whose timeline
//! keeps the winding within the limit is planned.

use nalgebra::{Point2, Vector2};
use serde::Serialize;
use thiserror::Error;

use crate::geometry::angle::wrap_angle;
use crate::geometry::polyline::Polyline;
use crate::kinematics::BasePose;
use crate::types::digits::apart;
use crate::types::{Contour, bounding_box};

/// The winding limit breaks.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum HoseError {
    /// No arrangement of the layers' directions keeps the winding within the limit; the one
    /// that came closest breaks it here.
    #[error(
        "the hose winds up to {turns:.d$} turns around the specimen (limit {limit} turns), \
         beyond the limit first at layer {layer}, t = {t:.3} s of the print (after the move \
         from park), base at ({x:.3}, {y:.3}) m, whichever way the closed contours are \
         printed ({tried}); place the pump (--hose-anchor) elsewhere or allow more turns \
         (--max-hose-turns)",
        d = apart(*turns, &[*limit], 3)
    )]
    Unwindable {
        /// The largest winding of the arrangement that came closest, turns.
        turns: f64,
        /// The limit, turns.
        limit: f64,
        /// The layer.
        layer: u32,
        /// Time since the start of the print (the move from park excluded), s.
        t: f64,
        /// The base centre there, world m.
        x: f64,
        /// The base centre there, world m.
        y: f64,
        /// What was tried, in words.
        tried: String,
    },
    /// The pump stands inside a closed wall: the hose would have to cross the wall, which
    /// rises around it layer by layer.
    #[error(
        "the pump (--hose-anchor {x},{y}) stands inside the closed wall {contour} of the \
         specimen: the hose would lie across the wall as it is printed; place the pump \
         outside the specimen"
    )]
    AnchorInside {
        /// The anchor, world m.
        x: f64,
        /// The anchor, world m.
        y: f64,
        /// The wall: its index among the specimen's distinct contours.
        contour: usize,
    },
    /// The pump stands on a wall: the bead would be laid over it.
    #[error(
        "the pump (--hose-anchor {x},{y}) stands {distance:.3} m from the centreline of wall \
         {contour}, under its bead (half the bead width is {half_bead:.3} m): place it clear of \
         every wall"
    )]
    AnchorOnWall {
        /// The anchor, world m.
        x: f64,
        /// The anchor, world m.
        y: f64,
        /// The wall: its index among the specimen's distinct contours.
        contour: usize,
        /// From the anchor to the wall's centreline, m.
        distance: f64,
        /// Half the bead width, m.
        half_bead: f64,
    },
    /// The base's footprint comes over the pump, or nearer to it than the base keeps from a
    /// wall.
    #[error(
        "the base's footprint comes {} the pump (--hose-anchor {x},{y}) at layer {layer}, \
         t = {t:.3} s, the base at ({base_x:.3}, {base_y:.3}) m (it keeps {clearance:.3} m \
         from the pump as from a wall): place the pump further from the print",
        if *distance < 0.0 {
            format!("{:.3} m over", -distance)
        } else {
            format!("within {distance:.3} m of")
        }
    )]
    BaseOverAnchor {
        /// The anchor, world m.
        x: f64,
        /// The anchor, world m.
        y: f64,
        /// From the footprint's edge to the anchor, m (negative: the anchor under it).
        distance: f64,
        /// The clearance kept, m.
        clearance: f64,
        /// The layer.
        layer: u32,
        /// Time of the sample, s.
        t: f64,
        /// The base centre, world m.
        base_x: f64,
        /// The base centre, world m.
        base_y: f64,
    },
    /// The planned samples break the limit (the arrangement chosen from the timeline did not
    /// hold on the samples: a bug).
    #[error(
        "the hose winds {turns:.d$} turns around the specimen (limit {limit} turns) at layer \
         {layer}, t = {t:.3} s",
        d = apart(*turns, &[*limit], 3)
    )]
    Exceeded {
        /// The winding, turns.
        turns: f64,
        /// The limit, turns.
        limit: f64,
        /// The layer.
        layer: u32,
        /// Time of the sample, s.
        t: f64,
    },
}

/// Refuses a pump `anchor` (world m) inside one of the closed `contours` (see
/// [`HoseError::AnchorInside`]) or under the bead of any of them, `bead_width` wide (see
/// [`HoseError::AnchorOnWall`]).
pub fn anchor_outside(
    anchor: Option<[f64; 2]>,
    contours: &[Contour],
    bead_width: f64,
) -> Result<(), HoseError> {
    let Some([x, y]) = anchor else {
        return Ok(());
    };
    let a = Point2::new(x, y);
    if let Some(contour) = contours
        .iter()
        .position(|c| c.closed && c.points.len() >= 3 && inside(&c.points, a))
    {
        return Err(HoseError::AnchorInside { x, y, contour });
    }
    let half_bead = 0.5 * bead_width;
    for (contour, c) in contours.iter().enumerate() {
        let distance = Polyline::new(c).project(&a).1;
        if distance <= half_bead {
            return Err(HoseError::AnchorOnWall {
                x,
                y,
                contour,
                distance,
                half_bead,
            });
        }
    }
    Ok(())
}

/// Signed distance from the edge of a `length × width` footprint centred on `base` to
/// `point`, m: negative inside it.
pub fn footprint_distance(base: &BasePose, length: f64, width: f64, point: Point2<f64>) -> f64 {
    let (sin, cos) = base.theta.sin_cos();
    let d = point - Point2::new(base.x, base.y);
    let (u, v) = (cos * d.x + sin * d.y, cos * d.y - sin * d.x);
    let (ex, ey) = (u.abs() - 0.5 * length, v.abs() - 0.5 * width);
    if ex > 0.0 || ey > 0.0 {
        ex.max(0.0).hypot(ey.max(0.0))
    } else {
        ex.max(ey)
    }
}

/// What the hose is measured against.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hose {
    /// The reference point the winding is measured around, world m.
    pub centre: Point2<f64>,
    /// The pump, world m.
    pub anchor: Option<Point2<f64>>,
    /// The most turns allowed, if any.
    pub limit: Option<f64>,
}

impl Hose {
    /// The hose of a print of `contours`.
    pub fn new(contours: &[Contour], anchor: Option<[f64; 2]>, limit: Option<f64>) -> Hose {
        Hose {
            centre: reference_point(contours),
            anchor: anchor.map(|[x, y]| Point2::new(x, y)),
            limit,
        }
    }

    /// A winding tracker, before the first sample.
    pub fn winding(&self) -> Winding {
        Winding {
            hose: *self,
            angle: 0.0,
            last: None,
            turns: 0.0,
            peak: 0.0,
            lowest: f64::INFINITY,
            distance: 0.0,
            radius: 0.0,
        }
    }
}

/// The hose's winding over the samples, one base position at a time.
#[derive(Clone, Copy, Debug)]
pub struct Winding {
    hose: Hose,
    /// Unwrapped angle of the base around the centre, from the reference direction, rad.
    angle: f64,
    /// The last raw angle, rad.
    last: Option<f64>,
    turns: f64,
    peak: f64,
    lowest: f64,
    distance: f64,
    radius: f64,
}

impl Winding {
    /// Takes the base centre at `p`; returns the winding there, turns.
    pub fn push(&mut self, p: Point2<f64>) -> f64 {
        let d: Vector2<f64> = p - self.hose.centre;
        let raw = d.y.atan2(d.x);
        self.angle = match self.last {
            Some(last) => self.angle + wrap_angle(raw - last),
            None => match self.hose.anchor {
                Some(a) => {
                    let r = a - self.hose.centre;
                    wrap_angle(raw - r.y.atan2(r.x))
                }
                None => 0.0,
            },
        };
        self.last = Some(raw);
        self.turns = self.angle / std::f64::consts::TAU;
        self.peak = self.peak.max(self.turns.abs());
        self.lowest = self.lowest.min(self.turns);
        self.radius = self.radius.max(d.norm());
        if let Some(a) = self.hose.anchor {
            self.distance = self.distance.max((p - a).norm());
        }
        self.turns
    }

    /// Whether the winding is over the limit.
    pub fn over(&self) -> bool {
        self.hose.limit.is_some_and(|l| self.turns.abs() > l)
    }

    /// The largest |winding| so far, turns.
    pub fn peak(&self) -> f64 {
        self.peak
    }

    /// What the samples pushed so far say, with the direction of each layer.
    pub fn summary(&self, directions: Vec<Direction>) -> HoseSummary {
        let distance = self.hose.anchor.map(|_| self.distance);
        HoseSummary {
            centre: [self.hose.centre.x, self.hose.centre.y],
            anchor: self.hose.anchor.map(|a| [a.x, a.y]),
            max_turns: self.hose.limit,
            max_winding_turns: self.peak,
            min_winding_turns: self.lowest,
            final_winding_turns: self.turns,
            max_distance_m: distance,
            length_m: distance.map(|d| d + self.peak * std::f64::consts::TAU * self.radius),
            layer_directions: directions,
        }
    }
}

/// Which way a layer's closed contours are printed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    /// Counter-clockwise: the drawn direction the planner turns closed contours to.
    Ccw,
    /// Clockwise: the base drives its ring backwards.
    Cw,
    /// The layer has only open walls (printed back and forth anyway).
    Open,
}

/// The report's `plan.hose`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct HoseSummary {
    /// The point the winding is measured around, world m.
    pub centre: [f64; 2],
    /// The pump, world m (none: the winding is measured from where the base starts).
    pub anchor: Option<[f64; 2]>,
    /// The limit, turns (none: no limit).
    pub max_turns: Option<f64>,
    /// The largest |winding| over the samples, turns.
    pub max_winding_turns: f64,
    /// The lowest winding (clockwise negative), turns.
    pub min_winding_turns: f64,
    /// The winding at the last sample, turns.
    pub final_winding_turns: f64,
    /// Largest distance from the anchor to the base centre, m.
    pub max_distance_m: Option<f64>,
    /// That distance plus, for each turn wound, one circle of the base's largest distance
    /// from the centre, m.
    pub length_m: Option<f64>,
    /// Each layer's direction, bottom up.
    pub layer_directions: Vec<Direction>,
}

/// The layers' directions to try, in order: every layer counter-clockwise (the plan without a
/// hose), every layer clockwise, then runs of `g` layers alternating, starting either way,
/// `g` from the most that can fit in `limit` turns down to one: a run of `g` layers winds
/// about `g` turns, and can swing from about −½ to `limit` (the first starts within half a
/// turn of the anchor). Each item is (`g`, first run clockwise); `g ≥ layers` is one run.
pub fn arrangements(layers: usize, limit: f64) -> Vec<(usize, bool)> {
    let mut out = vec![(layers, false), (layers, true)];
    let most = ((limit + 0.5).floor() as usize).clamp(1, layers.max(1));
    for g in (1..=most).rev().filter(|&g| g < layers) {
        out.push((g, false));
        out.push((g, true));
    }
    out
}

/// Whether layer `k` of arrangement (`g`, `first_cw`) is printed clockwise.
pub fn clockwise(k: usize, (g, first_cw): (usize, bool)) -> bool {
    ((k / g.max(1)) % 2 == 1) != first_cw
}

/// The point the winding is measured around: inside the largest closed contour (its area
/// centroid, or where that falls outside, the middle of the widest stretch of the
/// horizontal line through it inside the contour), or the centre of the print's bounding box
/// when no contour is closed.
pub fn reference_point(contours: &[Contour]) -> Point2<f64> {
    let largest = contours
        .iter()
        .filter(|c| c.closed && c.points.len() >= 3)
        .max_by(|a, b| a.signed_area().abs().total_cmp(&b.signed_area().abs()));
    match largest {
        Some(c) => {
            let g = centroid(c);
            if inside(&c.points, g) {
                g
            } else {
                widest_chord_middle(&c.points, g.y).unwrap_or(g)
            }
        }
        None => {
            bounding_box(contours).map_or(Point2::origin(), |(lo, hi)| nalgebra::center(&lo, &hi))
        }
    }
}

/// Area centroid of a closed contour (relative to its first point, for precision).
fn centroid(c: &Contour) -> Point2<f64> {
    let o = c.points[0];
    let n = c.points.len();
    let (mut a2, mut sx, mut sy) = (0.0, 0.0, 0.0);
    for i in 0..n {
        let (p, q) = (c.points[i] - o, c.points[(i + 1) % n] - o);
        let cross = p.x * q.y - q.x * p.y;
        a2 += cross;
        sx += (p.x + q.x) * cross;
        sy += (p.y + q.y) * cross;
    }
    if a2.abs() < 1e-300 {
        return o;
    }
    o + Vector2::new(sx, sy) / (3.0 * a2)
}

/// Whether `p` is inside the polygon `pts` (crossing number).
fn inside(pts: &[Point2<f64>], p: Point2<f64>) -> bool {
    crossings(pts, p.y).iter().filter(|&&x| x > p.x).count() % 2 == 1
}

/// Where the horizontal line at `y` crosses the polygon's edges, sorted.
fn crossings(pts: &[Point2<f64>], y: f64) -> Vec<f64> {
    let n = pts.len();
    let mut xs: Vec<f64> = (0..n)
        .filter_map(|i| {
            let (a, b) = (pts[i], pts[(i + 1) % n]);
            ((a.y > y) != (b.y > y)).then(|| a.x + (y - a.y) / (b.y - a.y) * (b.x - a.x))
        })
        .collect();
    xs.sort_by(f64::total_cmp);
    xs
}

/// The middle of the widest inside stretch of the line at `y`.
fn widest_chord_middle(pts: &[Point2<f64>], y: f64) -> Option<Point2<f64>> {
    let xs = crossings(pts, y);
    xs.chunks_exact(2)
        .max_by(|a, b| (a[1] - a[0]).total_cmp(&(b[1] - b[0])))
        .map(|w| Point2::new(0.5 * (w[0] + w[1]), y))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_winding_just_past_its_limit_prints_apart_from_it() {
        let e = HoseError::Exceeded {
            turns: 1.0002,
            limit: 1.0,
            layer: 3,
            t: 12.0,
        };
        assert_eq!(
            e.to_string(),
            "the hose winds 1.0002 turns around the specimen (limit 1 turns) at layer 3, \
             t = 12.000 s"
        );
    }

    fn closed(points: &[(f64, f64)]) -> Contour {
        Contour {
            points: points.iter().map(|&(x, y)| Point2::new(x, y)).collect(),
            closed: true,
        }
    }

    #[test]
    fn reference_point_is_inside_even_for_a_c_shape() {
        let rect = closed(&[(0.0, 0.0), (2.0, 0.0), (2.0, 1.0), (0.0, 1.0)]);
        assert!((reference_point(&[rect]) - Point2::new(1.0, 0.5)).norm() < 1e-12);
        // A C open to the right: the centroid lies in the mouth, outside the walls' region.
        let c = closed(&[
            (0.0, 0.0),
            (3.0, 0.0),
            (3.0, 0.2),
            (0.2, 0.2),
            (0.2, 2.8),
            (3.0, 2.8),
            (3.0, 3.0),
            (0.0, 3.0),
        ]);
        let p = reference_point(std::slice::from_ref(&c));
        assert!(!inside(&c.points, centroid(&c)));
        assert!(inside(&c.points, p), "{p}");
    }

    #[test]
    fn winding_counts_turns_from_the_anchor() {
        let hose = Hose {
            centre: Point2::origin(),
            anchor: Some(Point2::new(10.0, 0.0)),
            limit: Some(1.0),
        };
        let mut w = hose.winding();
        // Start a quarter turn counter-clockwise of the anchor, go round 1.5 turns.
        let n = 600;
        for i in 0..=n {
            let a = std::f64::consts::FRAC_PI_2 + 1.5 * std::f64::consts::TAU * i as f64 / n as f64;
            w.push(Point2::new(a.cos(), a.sin()));
        }
        assert!((w.peak() - 1.75).abs() < 1e-9);
        assert!(w.over());
        let s = w.summary(vec![]);
        assert!((s.min_winding_turns - 0.25).abs() < 1e-9);
        assert!((s.max_distance_m.unwrap() - 11.0).abs() < 1e-9);
        // Without an anchor the winding starts at zero.
        let mut free = Hose {
            anchor: None,
            ..hose
        }
        .winding();
        free.push(Point2::new(0.0, 1.0));
        assert_eq!(free.peak(), 0.0);
    }

    #[test]
    fn arrangements_alternate_in_runs() {
        let a = arrangements(10, 1.0);
        assert_eq!(a, [(10, false), (10, true), (1, false), (1, true)]);
        let dirs: Vec<bool> = (0..4).map(|k| clockwise(k, (2, true))).collect();
        assert_eq!(dirs, [true, true, false, false]);
        assert_eq!(arrangements(1, 3.0), [(1, false), (1, true)]);
    }
}
