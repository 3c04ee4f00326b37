//! Read a specimen drawing into world-frame contours.
//!
//! The specimen is a 2-D drawing of the wall's **centreline** (not its outline): every subpath of
//! every drawable SVG shape (`path`, `rect`, `circle`, `ellipse`, `line`, `polyline`,
//! `polygon`, also through `use`) becomes one [`Contour`], in document order. Paint and
//! visibility do not matter: fill-only, stroke-only and unpainted shapes all count, since only
//! their geometry is the wall. Text is not read (convert it to paths first); `display="none"`
//! elements and the contents of `defs`, `clipPath` and `mask` are not drawn. Markers, which usvg
//! turns into ordinary paths, would count as contours: do not use them in a specimen.
//!
//! Parsing, units (`mm`, `cm`, `in`, `pt`, `pc`, `px` at 96 dpi), the `viewBox` and every
//! nested transform are resolved by [`usvg`]; nothing here parses SVG by hand. usvg is lenient
//! (it cuts path data at its first error, reads an unparsable length as 0, ignores a broken
//! transform), so every geometry attribute is also checked with `svgtypes`, the parser usvg
//! uses, and a bad one is an error rather than a silently different wall.
//!
//! # Frame
//!
//! World X = SVG x, world Y = −SVG y, in metres, so the drawing reads the same seen from above.
//! The origin is the top-left corner of the SVG canvas, i.e. the `viewBox` origin
//! (`min-x`, `min-y`), as drawing programs show coordinates; with the usual
//! `viewBox="0 0 w h"` it is the user-space origin. A contour that looks clockwise on screen
//! looks clockwise from above too; its signed area is positive in SVG coordinates (y down) and
//! negative in the world, where [`Contour::is_ccw`] measures it.
//!
//! # Tolerance
//!
//! Curves are flattened after the transform, in metres, so that no point of a curve is farther
//! than [`CHORD_TOLERANCE`] from its chords and no chord point is farther than that from the
//! curve (see [`flatten`] for the proof). Two error sources sit upstream, in usvg:
//!
//! - elliptical arcs (and so `circle`, `ellipse` and rounded `rect`) become cubic Béziers with
//!   an error of at most 0.1 *local user unit*, and at most 2.7·10⁻⁴ × radius. With `px` user
//!   units (no `viewBox`, lengths written as `30cm`) that is ≤ 26 µm; a drawing whose user unit
//!   is 1 mm or more can see up to 0.1 mm (81 µm for a 0.3 m circle);
//! - coordinates are `f32`: a relative error of about 10⁻⁷, 1 µm at 10 m.
//!
//! Files: `mod.rs` holds the types and the error, [`flatten`] the curve flattening, `svg.rs`
//! the usvg reader, `validate.rs` the strict attribute checks, [`gcode`] the G-code reader
//! (already-sliced nozzle paths, read into [`Sliced`] layers rather than a [`Drawing`]).

pub mod flatten;
pub mod gcode;
mod svg;
mod validate;

use std::path::{Path, PathBuf};

use thiserror::Error;

pub use gcode::{read_gcode, read_gcode_file};
pub use svg::{read_svg, read_svg_file};

use crate::types::Specimen;

/// Reads a specimen by its extension: `.gcode`, `.gco`, `.g` and `.nc` are G-code, anything
/// else is an SVG drawing.
pub fn read_file(path: &Path) -> Result<Specimen, SpecimenError> {
    if is_gcode(path) {
        read_gcode_file(path).map(Specimen::Sliced)
    } else {
        read_svg_file(path).map(Specimen::Drawing)
    }
}

/// Whether `path` names a G-code file.
pub fn is_gcode(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| ["gcode", "gco", "g", "nc"].contains(&e.to_ascii_lowercase().as_str()))
}

/// Largest allowed distance (m) between a flattened curve and its chords: 0.05 mm.
///
/// A concrete bead is 30–50 mm wide and the nozzle tracks to about a millimetre, so 0.05 mm is
/// invisible in the print while keeping the point count small (a 0.3 m radius circle becomes
/// 256 chords).
pub const CHORD_TOLERANCE: f64 = 5e-5;

/// Two points closer than this (m) are the same point: consecutive duplicates are dropped and a
/// subpath whose end is this close to its start is closed.
///
/// 1 µm, not less: usvg stores coordinates as `f32`, whose spacing at 10 m (37 795 px) is about
/// 1 µm, so two ends equal in the file may come out that far apart. It is still 50 times finer
/// than [`CHORD_TOLERANCE`].
pub const SAME_POINT: f64 = 1e-6;

/// Largest allowed coordinate magnitude (m). A larger value is a broken file, not a specimen,
/// and would make flattening produce absurd numbers of points.
pub const MAX_COORDINATE: f64 = 1e4;

/// Why a specimen drawing or G-code file cannot be read. Every message names the file, and
/// every G-code message the 1-based line.
#[derive(Debug, Error)]
pub enum SpecimenError {
    /// The file cannot be read from disk.
    #[error("{}: cannot read the specimen file: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating-system error.
        source: std::io::Error,
    },
    /// The bytes are not a valid SVG document (not UTF-8, not XML, truncated, invalid size).
    #[error("{origin}: not a readable SVG drawing: {reason}")]
    Parse {
        /// The file name.
        origin: String,
        /// usvg's reason.
        reason: usvg::Error,
    },
    /// A geometry attribute (path data, points, length, transform, viewBox) does not parse or
    /// holds a non-finite number. usvg would drop or zero it and draw a different wall.
    #[error("{}: {} attribute {}=\"{}\" is invalid: {}", .0.origin, fmt_tag(&.0.element, &.0.id), .0.attribute, .0.value, .0.reason)]
    Attribute(Box<InvalidAttribute>),
    /// The document holds no drawable path.
    #[error("{origin}: no drawable path in the drawing: {detail}")]
    NoContours {
        /// The file name.
        origin: String,
        /// What the document holds instead, and the likely cause.
        detail: String,
    },
    /// A contour has no extent: zero length, all points equal, or a closed contour with fewer
    /// than 3 distinct points or about zero area.
    #[error("{origin}: contour {index}{}: degenerate: {reason}", fmt_id(id))]
    Degenerate {
        /// The file name.
        origin: String,
        /// Index of the contour in the drawing (document order, from 0).
        index: usize,
        /// The SVG element's `id`, when it has one.
        id: Option<String>,
        /// What is wrong.
        reason: String,
    },
    /// A coordinate is not finite or is beyond ±[`MAX_COORDINATE`] m.
    #[error(
        "{origin}: contour {index}{}: coordinate {value:e} m is not finite or beyond ±{MAX_COORDINATE} m",
        fmt_id(id)
    )]
    NonFinite {
        /// The file name.
        origin: String,
        /// Index of the contour in the drawing (document order, from 0).
        index: usize,
        /// The SVG element's `id`, when it has one.
        id: Option<String>,
        /// The offending value (m).
        value: f64,
    },
    /// A G-code line cannot be split into words: a malformed number, a word without a
    /// number, an unclosed comment, an unexpected character.
    #[error("{origin}: line {line}: cannot read the G-code: {reason}")]
    GcodeSyntax {
        /// The file name.
        origin: String,
        /// The 1-based line.
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// A G-code command would change the path in a way the reader does not follow (a plane
    /// change, work offsets, a helical arc, spiral mode, ...).
    #[error("{origin}: line {line}: {command} is not supported: {reason}")]
    GcodeUnsupported {
        /// The file name.
        origin: String,
        /// The 1-based line.
        line: usize,
        /// The command, as `G18`.
        command: String,
        /// Why it cannot be read.
        reason: String,
    },
    /// A supported G-code command cannot be printed as written: a coordinate out of range,
    /// a broken arc, extrusion from an unknown position, below the floor or below the previous
    /// layer.
    #[error("{origin}: line {line}: {command}: {reason}")]
    GcodeInvalid {
        /// The file name.
        origin: String,
        /// The 1-based line.
        line: usize,
        /// The command, as `G2`.
        command: String,
        /// What is wrong.
        reason: String,
    },
    /// The G-code file extrudes nothing that can be printed.
    #[error("{origin}: no extruding moves: {detail}")]
    NoExtrusion {
        /// The file name.
        origin: String,
        /// What the file holds instead.
        detail: String,
    },
}

/// Where and why a geometry attribute is invalid (boxed in [`SpecimenError::Attribute`]).
#[derive(Debug, Clone, PartialEq)]
pub struct InvalidAttribute {
    /// The file name.
    pub origin: String,
    /// The element's tag name.
    pub element: String,
    /// The element's `id`, when it has one.
    pub id: Option<String>,
    /// The attribute's name.
    pub attribute: String,
    /// The attribute's value (shortened to 40 characters).
    pub value: String,
    /// What is wrong.
    pub reason: String,
}

fn fmt_id(id: &Option<String>) -> String {
    match id {
        Some(id) => format!(" (element id \"{id}\")"),
        None => String::new(),
    }
}

fn fmt_tag(element: &str, id: &Option<String>) -> String {
    match id {
        Some(id) => format!("<{element} id=\"{id}\">"),
        None => format!("<{element}>"),
    }
}

/// A length (m) in millimetres for messages: at most 3 decimals, no trailing zeros.
pub(crate) fn mm(v: f64) -> String {
    let t = format!("{:.3}", v * 1e3);
    let t = t.trim_end_matches('0').trim_end_matches('.');
    if t == "-0" {
        "0".to_owned()
    } else {
        t.to_owned()
    }
}

/// The name used for a file in messages.
fn origin_of(path: &Path) -> String {
    path.display().to_string()
}
