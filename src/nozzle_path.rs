//! Stage 1: the nozzle path, layer by layer, at constant speed.
//!
//! The nozzle's tip rides on top of the bead it lays: layer `k` (0-based) is printed with the
//! tip at `z = (k + 1)·h`, so the bead of layer `k` fills `k·h ≤ z ≤ (k + 1)·h` and its centre is
//! at `(k + ½)·h`. Constant 3D speed keeps the material flow constant.
//!
//! The pump never stops at a layer change. Layer `k ≥ 1` begins with a *ramp*: over its first
//! `ramp` metres of contour the tip climbs from the previous layer's height to its own. A closed
//! contour is therefore one continuous helix-like path; an open wall is printed back and forth,
//! odd layers running from the end of the contour to its start.
//!
//! The path is a pure function of time, so samples can be generated one by one and memory does
//! not grow with the length of the print.

use nalgebra::{Point2, Point3, Vector2};

use crate::specimen::Contour;

/// A contour as a polyline with cumulative arc length, for O(log n) lookup by distance.
#[derive(Clone, Debug)]
pub struct Polyline {
    points: Vec<Point2<f64>>,
    /// `cum[i]` is the arc length from the first point to `points[i]`.
    cum: Vec<f64>,
    closed: bool,
}

impl Polyline {
    /// Builds the polyline of a contour; a closed contour gets its closing segment.
    pub fn new(contour: &Contour) -> Self {
        let mut points = contour.points.clone();
        if contour.closed {
            points.push(contour.points[0]);
        }
        let mut cum = Vec::with_capacity(points.len());
        let mut acc = 0.0;
        cum.push(0.0);
        for w in points.windows(2) {
            acc += (w[1] - w[0]).norm();
            cum.push(acc);
        }
        Polyline {
            points,
            cum,
            closed: contour.closed,
        }
    }

    /// Total length, closing segment included.
    pub fn length(&self) -> f64 {
        *self.cum.last().unwrap_or(&0.0)
    }

    /// Whether the contour is a loop.
    pub fn is_closed(&self) -> bool {
        self.closed
    }

    /// The vertices; a closed polyline repeats its first point at the end.
    pub fn points(&self) -> &[Point2<f64>] {
        &self.points
    }

    /// Cumulative arc length at each vertex.
    pub fn cumulative(&self) -> &[f64] {
        &self.cum
    }

    /// The segment index holding arc length `s` (clamped to the polyline).
    fn segment_at(&self, s: f64) -> usize {
        let n = self.points.len() - 1;
        match self.cum.binary_search_by(|c| c.total_cmp(&s)) {
            Ok(i) => i.min(n - 1),
            Err(i) => i.saturating_sub(1).min(n - 1),
        }
    }

    /// The point at arc length `s` (clamped to `[0, length]`).
    pub fn point_at(&self, s: f64) -> Point2<f64> {
        let i = self.segment_at(s);
        let (a, b) = (self.points[i], self.points[i + 1]);
        let len = self.cum[i + 1] - self.cum[i];
        let f = if len > 0.0 {
            ((s - self.cum[i]) / len).clamp(0.0, 1.0)
        } else {
            0.0
        };
        a + (b - a) * f
    }

    /// Unit tangent of the segment holding arc length `s`.
    pub fn tangent_at(&self, s: f64) -> Vector2<f64> {
        let i = self.segment_at(s);
        (self.points[i + 1] - self.points[i]).normalize()
    }

    /// The closest point of the polyline to `p`: its arc length and distance.
    pub fn project(&self, p: &Point2<f64>) -> (f64, f64) {
        let mut best = (0.0, f64::INFINITY);
        for (i, w) in self.points.windows(2).enumerate() {
            let (a, b) = (w[0], w[1]);
            let ab = b - a;
            let len2 = ab.norm_squared();
            let f = if len2 > 0.0 {
                ((p - a).dot(&ab) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let d = (a + ab * f - p).norm();
            if d < best.1 {
                best = (self.cum[i] + f * len2.sqrt(), d);
            }
        }
        best
    }
}

/// How the layers are printed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LayerPlan {
    /// Number of layers, at least 1.
    pub layers: u32,
    /// Layer height h, m.
    pub layer_height: f64,
    /// Nozzle speed while extruding, m/s.
    pub speed: f64,
    /// Length of contour over which the nozzle climbs one layer, m.
    pub ramp: f64,
}

/// Where the nozzle is at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NozzleState {
    /// Layer being printed, 0-based.
    pub layer: u32,
    /// Arc length along the contour, measured from the contour's first point, m.
    pub s: f64,
    /// The tip position in the world, m.
    pub point: Point3<f64>,
}

/// The nozzle path of a whole print: every layer of one contour, at constant speed.
#[derive(Clone, Debug)]
pub struct NozzlePath {
    contour: Polyline,
    plan: LayerPlan,
    /// Contour length used by the ramp (clamped to half the contour).
    ramp: f64,
    /// 3D length of the ramp part.
    ramp_3d: f64,
    /// Start distance (3D, along the whole print) of each layer; one extra entry for the end.
    layer_start: Vec<f64>,
}

impl NozzlePath {
    /// Lays out the layers of `contour`.
    pub fn new(contour: &Contour, plan: LayerPlan) -> Self {
        let contour = Polyline::new(contour);
        let len = contour.length();
        let ramp = plan.ramp.clamp(0.0, 0.5 * len);
        let ramp_3d = (ramp * ramp + plan.layer_height * plan.layer_height).sqrt();
        let mut layer_start = Vec::with_capacity(plan.layers as usize + 1);
        let mut acc = 0.0;
        for k in 0..plan.layers {
            layer_start.push(acc);
            acc += if k == 0 { len } else { len - ramp + ramp_3d };
        }
        layer_start.push(acc);
        NozzlePath {
            contour,
            plan,
            ramp,
            ramp_3d,
            layer_start,
        }
    }

    /// The contour this path prints.
    pub fn contour(&self) -> &Polyline {
        &self.contour
    }

    /// The layer plan.
    pub fn layer_plan(&self) -> &LayerPlan {
        &self.plan
    }

    /// Total 3D path length of the print, m.
    pub fn length(&self) -> f64 {
        *self.layer_start.last().unwrap_or(&0.0)
    }

    /// Tip height of layer `k`.
    pub fn layer_z(&self, k: u32) -> f64 {
        (k as f64 + 1.0) * self.plan.layer_height
    }

    /// Distance along the whole print at which layer `k` starts.
    pub fn layer_start(&self, k: u32) -> f64 {
        self.layer_start[k as usize]
    }

    /// Whether layer `k` runs the contour backwards (open walls, odd layers).
    pub fn is_reversed(&self, k: u32) -> bool {
        !self.contour.is_closed() && k % 2 == 1
    }

    /// The nozzle state at distance `u` along the whole print (clamped to the print).
    pub fn at_distance(&self, u: f64) -> NozzleState {
        let u = u.clamp(0.0, self.length());
        let k = match self.layer_start.binary_search_by(|c| c.total_cmp(&u)) {
            Ok(i) => i,
            Err(i) => i - 1,
        }
        .min(self.plan.layers as usize - 1) as u32;
        let local = u - self.layer_start[k as usize];
        let (along, z) = if k > 0 && local < self.ramp_3d {
            let f = local / self.ramp_3d;
            (
                f * self.ramp,
                self.layer_z(k - 1) + f * self.plan.layer_height,
            )
        } else if k > 0 {
            (self.ramp + (local - self.ramp_3d), self.layer_z(k))
        } else {
            (local, self.layer_z(0))
        };
        let len = self.contour.length();
        let along = along.clamp(0.0, len);
        let s = if self.is_reversed(k) {
            len - along
        } else {
            along
        };
        let p = self.contour.point_at(s);
        NozzleState {
            layer: k,
            s,
            point: Point3::new(p.x, p.y, z),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> Contour {
        Contour {
            points: vec![
                Point2::new(0.0, 0.0),
                Point2::new(1.0, 0.0),
                Point2::new(1.0, 1.0),
                Point2::new(0.0, 1.0),
            ],
            closed: true,
        }
    }

    #[test]
    fn layers_climb_by_the_layer_height() {
        let plan = LayerPlan {
            layers: 3,
            layer_height: 0.01,
            speed: 0.1,
            ramp: 0.05,
        };
        let path = NozzlePath::new(&square(), plan);
        let ramp_3d = (0.05f64 * 0.05 + 0.01 * 0.01).sqrt();
        assert!((path.length() - (4.0 + 2.0 * (4.0 - 0.05 + ramp_3d))).abs() < 1e-12);
        let mid0 = path.at_distance(2.0);
        assert_eq!(mid0.layer, 0);
        assert!((mid0.point.z - 0.01).abs() < 1e-15);
        let mid1 = path.at_distance(4.0 + 2.0);
        assert_eq!(mid1.layer, 1);
        assert!((mid1.point.z - 0.02).abs() < 1e-15);
        // Halfway up the ramp the tip is halfway between the layers.
        let ramp_mid = path.at_distance(4.0 + 0.5 * ramp_3d);
        assert!((ramp_mid.point.z - 0.015).abs() < 1e-12);
        assert!((ramp_mid.s - 0.025).abs() < 1e-12);
    }

    #[test]
    fn open_walls_reverse_on_odd_layers() {
        let wall = Contour {
            points: vec![Point2::new(0.0, 0.0), Point2::new(2.0, 0.0)],
            closed: false,
        };
        let plan = LayerPlan {
            layers: 2,
            layer_height: 0.01,
            speed: 0.1,
            ramp: 0.05,
        };
        let path = NozzlePath::new(&wall, plan);
        let end0 = path.at_distance(2.0 - 1e-9);
        assert!((end0.point.x - 2.0).abs() < 1e-6);
        let late1 = path.at_distance(path.length());
        assert_eq!(late1.layer, 1);
        assert!(late1.point.x.abs() < 1e-12);
    }

    #[test]
    fn projection_finds_the_nearest_segment() {
        let poly = Polyline::new(&square());
        let (s, d) = poly.project(&Point2::new(1.5, 0.5));
        assert!((s - 1.5).abs() < 1e-12);
        assert!((d - 0.5).abs() < 1e-12);
    }
}
