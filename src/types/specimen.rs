//! The planner's input: contours, drawings and layer-sliced paths, in world metres.
//!
//! A drawing is the same contours on every layer; a slicer's file gives each layer its own
//! contours and height. Both become a [`Sliced`] path, so everything downstream of the readers
//! sees one shape of input.

use nalgebra::Point2;

/// One polyline of the drawing, in world metres.
#[derive(Debug, Clone, PartialEq)]
pub struct Contour {
    /// Vertices in drawing order. A closed contour does not repeat its first point; no two
    /// consecutive points (nor the last and first of a closed contour) are equal.
    pub points: Vec<Point2<f64>>,
    /// Whether the last point joins back to the first.
    pub closed: bool,
}

impl Contour {
    /// Length of the polyline (m), including the closing edge of a closed contour.
    pub fn length(&self) -> f64 {
        let open: f64 = self.points.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
        match (self.closed, self.points.first(), self.points.last()) {
            (true, Some(first), Some(last)) => open + (first - last).norm(),
            _ => open,
        }
    }

    /// Signed area (m²) by the shoelace formula: positive when counter-clockwise in the world
    /// frame (Y up). Zero for an open contour.
    pub fn signed_area(&self) -> f64 {
        if !self.closed || self.points.len() < 3 {
            return 0.0;
        }
        // Relative to the first point, to keep precision for drawings far from the origin.
        let o = self.points[0];
        let twice: f64 = self
            .points
            .windows(2)
            .map(|w| {
                let (a, b) = (w[0] - o, w[1] - o);
                a.x * b.y - a.y * b.x
            })
            .sum();
        0.5 * twice
    }

    /// Whether a closed contour runs counter-clockwise (signed area > 0) in the world frame.
    /// Always `false` for an open contour.
    pub fn is_ccw(&self) -> bool {
        self.closed && self.signed_area() > 0.0
    }
}

/// The bounding box of `contours`' points: `(min, max)`, or `None` without points.
pub fn bounding_box<'a>(
    contours: impl IntoIterator<Item = &'a Contour>,
) -> Option<(Point2<f64>, Point2<f64>)> {
    points_box(contours.into_iter().flat_map(|c| &c.points))
}

/// The bounding box of `points` (`min`, `max`); none without a point.
pub fn points_box<'a>(
    points: impl IntoIterator<Item = &'a Point2<f64>>,
) -> Option<(Point2<f64>, Point2<f64>)> {
    let mut points = points.into_iter();
    let first = *points.next()?;
    Some(points.fold((first, first), |(lo, hi), p| {
        (
            Point2::new(lo.x.min(p.x), lo.y.min(p.y)),
            Point2::new(hi.x.max(p.x), hi.y.max(p.y)),
        )
    }))
}

/// A whole drawing: its contours in document order (subpaths in path order).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Drawing {
    /// Every contour; never empty in a drawing returned by the readers.
    pub contours: Vec<Contour>,
    /// What the reader passed over (shapes that are not drawn, and so not printed) and what
    /// looks unusual (the drawing's extent).
    pub warnings: Vec<String>,
}

/// A layer-sliced nozzle path: what the planner prints.
#[derive(Debug, Clone, PartialEq)]
pub struct Sliced {
    /// Layers bottom-up, each with at least one contour.
    pub layers: Vec<SlicedLayer>,
    /// The extrusion feed rate the file asks for, m/s, if it gives one: the one covering the
    /// most extruded length.
    pub feed_rate: Option<f64>,
    /// The line of the first extrusion at that feed rate (for messages).
    pub feed_rate_line: Option<usize>,
    /// What the reader passed over: commands ignored because they do not change the path (one
    /// message per command word, with its lines), dropped crumbs, mixed feed rates.
    pub warnings: Vec<String>,
}

/// One layer of a [`Sliced`] path.
#[derive(Debug, Clone, PartialEq)]
pub struct SlicedLayer {
    /// Nozzle tip height of the layer in the world, m (a G-code file's Z, converted).
    pub z: f64,
    /// The extruded paths of the layer in input order; world metres (G-code X/Y as in the
    /// file, already Y-up).
    pub contours: Vec<Contour>,
    /// 1-based line number of each contour's first extrusion move in its file (0 for a
    /// drawing), for messages.
    pub lines: Vec<usize>,
}

impl Sliced {
    /// Lowest and highest tip height, m.
    pub fn z_range(&self) -> (f64, f64) {
        let z = self.layers.iter().map(|l| l.z);
        let lo = z.clone().fold(f64::INFINITY, f64::min);
        (lo, z.fold(f64::NEG_INFINITY, f64::max))
    }

    /// The tallest layer: the largest rise from one layer's height to the next (the first
    /// layer rises from the floor). The bead model takes this height for every bead, which
    /// errs on the side of a larger obstacle.
    pub fn layer_height(&self) -> f64 {
        self.tallest_layer().map_or(0.0, |(_, rise)| rise)
    }

    /// The layer of [`Sliced::layer_height`], the first of those that rise as much, and its
    /// rise; `None` if no layer rises.
    pub fn tallest_layer(&self) -> Option<(usize, f64)> {
        let mut below = 0.0;
        let mut tallest = None;
        for (k, l) in self.layers.iter().enumerate() {
            let rise = l.z - below;
            if rise > tallest.map_or(0.0, |(_, r)| r) {
                tallest = Some((k, rise));
            }
            below = l.z;
        }
        tallest
    }

    /// `layer K (line L)`: layer `k` and the line of its first extrusion, for messages.
    pub fn layer_place(&self, k: usize) -> String {
        match self.layers.get(k).and_then(|l| l.lines.first()) {
            Some(&line) if line > 0 => format!("layer {k} (line {line})"),
            _ => format!("layer {k}"),
        }
    }

    /// Every distinct contour of the print, in order of first appearance: what the base must
    /// keep clear of, on any layer.
    pub fn footprint(&self) -> Vec<Contour> {
        let mut out: Vec<Contour> = Vec::new();
        for c in self.layers.iter().flat_map(|l| &l.contours) {
            if !out.contains(c) {
                out.push(c.clone());
            }
        }
        out
    }

    /// Total extruded length, m.
    pub fn length(&self) -> f64 {
        self.layers
            .iter()
            .flat_map(|l| &l.contours)
            .map(Contour::length)
            .sum()
    }
}

impl Drawing {
    /// The drawing printed `layers` times, `layer_height` apart: layer `k` has its tip at
    /// `(k + 1)·layer_height` (it rides on the bead it lays).
    pub fn sliced(&self, layers: u32, layer_height: f64) -> Sliced {
        Sliced {
            layers: (0..layers)
                .map(|k| SlicedLayer {
                    z: (k as f64 + 1.0) * layer_height,
                    contours: self.contours.clone(),
                    lines: vec![0; self.contours.len()],
                })
                .collect(),
            feed_rate: None,
            feed_rate_line: None,
            warnings: Vec::new(),
        }
    }
}

/// A specimen as read from its file: a drawing to be printed layer on layer, or a path a
/// slicer has already cut into layers.
#[derive(Debug, Clone, PartialEq)]
pub enum Specimen {
    /// An SVG drawing of the wall's centreline.
    Drawing(Drawing),
    /// A slicer's layered path (G-code).
    Sliced(Sliced),
}

impl From<Drawing> for Specimen {
    fn from(d: Drawing) -> Specimen {
        Specimen::Drawing(d)
    }
}

impl From<Sliced> for Specimen {
    fn from(s: Sliced) -> Specimen {
        Specimen::Sliced(s)
    }
}

impl Specimen {
    /// The layered path: a drawing is stacked `layers` times, `layer_height` apart; a sliced
    /// path has its own layers and ignores both.
    pub fn sliced(&self, layers: u32, layer_height: f64) -> Sliced {
        match self {
            Specimen::Drawing(d) => d.sliced(layers, layer_height),
            Specimen::Sliced(s) => s.clone(),
        }
    }

    /// Whether the layers come from the file rather than the options.
    pub fn has_layers(&self) -> bool {
        matches!(self, Specimen::Sliced(_))
    }

    /// What the reader passed over, and what looks unusual.
    pub fn warnings(&self) -> &[String] {
        match self {
            Specimen::Drawing(d) => &d.warnings,
            Specimen::Sliced(s) => &s.warnings,
        }
    }

    /// Adds a warning to those of the reader.
    pub fn warn(&mut self, warning: String) {
        match self {
            Specimen::Drawing(d) => d.warnings.push(warning),
            Specimen::Sliced(s) => s.warnings.push(warning),
        }
    }

    /// The bounding box of every contour of every layer, world metres: `(min, max)`, or
    /// `None` for a specimen without points.
    pub fn extent(&self) -> Option<(Point2<f64>, Point2<f64>)> {
        let contours: Box<dyn Iterator<Item = &Contour>> = match self {
            Specimen::Drawing(d) => Box::new(d.contours.iter()),
            Specimen::Sliced(s) => Box::new(s.layers.iter().flat_map(|l| &l.contours)),
        };
        bounding_box(contours)
    }

    /// Every distinct contour, for clearance checks and plots.
    pub fn footprint(&self) -> Vec<Contour> {
        match self {
            Specimen::Drawing(d) => d.contours.clone(),
            Specimen::Sliced(s) => s.footprint(),
        }
    }
}
