//! The planner's input: a layer-sliced nozzle path.
//!
//! A drawing is the same contours on every layer; a slicer's file gives each layer its own
//! contours and height. Both become a [`Sliced`] path, so everything downstream of the readers
//! sees one shape of input.

use std::path::Path;

use super::{Contour, Drawing, SpecimenError};

/// A layer-sliced nozzle path: what the planner prints.
#[derive(Debug, Clone, PartialEq)]
pub struct Sliced {
    /// Layers bottom-up, each with at least one contour.
    pub layers: Vec<SlicedLayer>,
    /// The extrusion feed rate the file asks for, m/s, if it gives one: the one covering the
    /// most extruded length.
    pub feed_rate: Option<f64>,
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
        let mut below = 0.0;
        let mut tallest = 0.0f64;
        for l in &self.layers {
            tallest = tallest.max(l.z - below);
            below = l.z;
        }
        tallest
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
    /// Reads a specimen by its extension: `.gcode`, `.gco`, `.g` and `.nc` are G-code,
    /// anything else is an SVG drawing.
    pub fn read_file(path: &Path) -> Result<Specimen, SpecimenError> {
        if is_gcode(path) {
            super::read_gcode_file(path).map(Specimen::Sliced)
        } else {
            super::read_svg_file(path).map(Specimen::Drawing)
        }
    }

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

    /// What the reader passed over (empty for a drawing).
    pub fn warnings(&self) -> &[String] {
        match self {
            Specimen::Drawing(_) => &[],
            Specimen::Sliced(s) => &s.warnings,
        }
    }

    /// Every distinct contour, for clearance checks and plots.
    pub fn footprint(&self) -> Vec<Contour> {
        match self {
            Specimen::Drawing(d) => d.contours.clone(),
            Specimen::Sliced(s) => s.footprint(),
        }
    }
}

/// Whether `path` names a G-code file.
pub fn is_gcode(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| ["gcode", "gco", "g", "nc"].contains(&e.to_ascii_lowercase().as_str()))
}
