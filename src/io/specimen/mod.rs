//! Read a specimen drawing into world-frame contours.
//!
//! The specimen is a 2-D drawing of the wall's **centreline** (not its outline): every subpath of
//! every drawable SVG shape (`path`, `rect`, `circle`, `ellipse`, `line`, `polyline`,
//! `polygon`, also through `use`) becomes one [`Contour`](crate::types::Contour), in document order. Only their
//! geometry is the wall, so fill-only and stroke-only shapes both count; but what is printed is
//! what the drawing shows: a shape that is not drawn at all (`display="none"`,
//! `visibility="hidden"`, or neither fill nor stroke) is skipped, and all such shapes are named
//! in one warning ([`Drawing::warnings`](crate::types::Drawing::warnings)). Skipping them alike, rather than printing them, is
//! what a user of a drawing program expects of a hidden layer or a guide
//! line, and an invisible extra wall is the worse surprise. Text is not read (convert it to
//! paths first); the contents of `defs`, `clipPath` and `mask` are not drawn. Markers, which
//! usvg turns into ordinary paths, would count as contours: do not use them in a specimen.
//!
//! # Limits
//!
//! A document is refused, with its place, before it can exhaust the stack or the memory:
//! past [`MAX_SVG_BYTES`] (after gzip decompression), [`MAX_SVG_DEPTH`] levels of nesting
//! (checked by a scan that does not recurse, before any parser), [`MAX_PATH_DATA`] bytes of
//! path data in one attribute (before usvg parses it) or [`MAX_POINTS`] points (while the
//! paths are read). Each constant says why it is far beyond a real drawing. The extent is
//! checked at the command line, where the bead width is known ([`check_extent`]): over
//! [`MAX_EXTENT`] or under one bead width is refused, over [`WARN_EXTENT`] or under
//! [`WARN_BEAD_WIDTHS`] bead widths is a warning; both say to check the units.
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
//! negative in the world, where [`Contour::is_ccw`](crate::types::Contour::is_ccw) measures it.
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
//! Files: `mod.rs` holds the types, the limits and the error, [`flatten`] the curve
//! flattening, `svg.rs` the usvg reader, `validate.rs` the strict attribute checks, [`gcode`]
//! the G-code reader (already-sliced nozzle paths, read into [`Sliced`](crate::types::Sliced) layers rather than a
//! [`Drawing`](crate::types::Drawing)).

pub mod flatten;
pub mod gcode;
mod svg;
mod validate;

use std::path::{Path, PathBuf};

use thiserror::Error;

pub use gcode::{read_gcode, read_gcode_file};
pub use svg::{read_svg, read_svg_file};

use crate::types::Specimen;
use crate::types::digits::apart;

/// Reads a specimen by its extension: `.gcode`, `.gco`, `.g` and `.nc` are G-code, anything
/// else is an SVG drawing.
pub fn read_file(path: &Path) -> Result<Specimen, SpecimenError> {
    if is_gcode(path) {
        return read_gcode_file(path).map(Specimen::Sliced);
    }
    let svg = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| ["svg", "svgz"].contains(&e.to_ascii_lowercase().as_str()));
    match read_svg_file(path) {
        // A name that is neither: say how it was read (a G-code file named `.txt`).
        Err(SpecimenError::Parse { origin, reason, at }) if !svg => {
            let how = "read as SVG, the name's extension being neither .svg, .svgz nor one of \
                       G-code's (.gcode, .gco, .g, .nc)";
            Err(SpecimenError::Parse {
                origin,
                reason,
                at: Some(at.map_or_else(|| how.to_owned(), |a| format!("{a}; {how}"))),
            })
        }
        read => read.map(Specimen::Drawing),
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

/// Largest SVG document, bytes (after gzip decompression): 64 MiB.
///
/// The examples are 1–2 KB and an Inkscape drawing with embedded photographs some MB; 64 MiB
/// of path data would be millions of points, far past [`MAX_POINTS`]. usvg holds the document
/// several times over while it parses, so this caps its memory at about a gigabyte.
pub const MAX_SVG_BYTES: u64 = 64 << 20;

/// Largest G-code file, bytes: 256 MiB.
///
/// A 300 m print sliced into 0.1 mm moves is 3 million lines, about 100 MB; slicers' files for
/// whole plastic build plates stay under that too. The text is held in memory while it is read.
pub const MAX_GCODE_BYTES: u64 = 256 << 20;

/// Deepest element nesting of an SVG document: 256 levels (the root `<svg>` is level 1).
///
/// Drawing programs nest layers, groups and clones a handful of levels (rarely past 20). The
/// XML parser and usvg recurse once per level: 20,000 levels overflow the main thread's stack,
/// while 1,000 were measured to read on a 2 MiB thread (a `batch` worker's stack). 256 keeps a
/// fourfold margin under that, and is checked by a scan that does not recurse
/// ([`crate::input::xml`]) before any parser runs. (usvg adds its own cap of 1024 levels, with
/// `<use>` references counted, which it meets without overflowing.)
pub const MAX_SVG_DEPTH: usize = 256;

/// Longest path data of one element (`d` of a path, `points` of a polyline or polygon),
/// bytes: 8 MiB: [`MAX_POINTS`] points written with 20 characters each are 4 MB. Checked
/// before usvg parses it.
pub const MAX_PATH_DATA: usize = 8 << 20;

/// Most points of a drawing, after flattening its curves, and of one layer of a G-code file:
/// 200,000.
///
/// That is a point every 0.5 mm along 100 m of wall per layer (1,000 s of printing at
/// 0.1 m/s); a 0.05 mm flattening of a 10 m-radius circle is about 1,000 points, and the
/// examples have under 1,000 in all. The planner's memory grows with the points (a
/// 1,000,000-point drawing reached 12 GB), so more is refused while reading.
pub const MAX_POINTS: usize = 200_000;

/// Most extruded points of a G-code file, all layers together: 5,000,000 (a 300 m print at a
/// point every 0.1 mm, a slicer's finest resolution, is 3 million).
pub const MAX_GCODE_POINTS: usize = 5_000_000;

/// Most lines of a G-code file: 10,000,000 (a 300 m print at 0.1 mm moves is 3 million).
pub const MAX_GCODE_LINES: usize = 10_000_000;

/// Longest G-code line, bytes: 64 KiB. A command with its words is under 100 characters and
/// slicers' longest comment lines (settings, thumbnails) are a few hundred.
pub const MAX_GCODE_LINE: usize = 64 << 10;

/// Largest extent (the longer side of the bounding box) of a specimen, m: 200 m. Beyond it
/// the drawing's units are wrong (a wall drawn in millimetres and read as metres is 1,000
/// times too large), not the print: the robot builds walls of metres to tens of metres.
pub const MAX_EXTENT: f64 = 200.0;

/// Extent above which a specimen is planned with a warning to check the units, m: 50 m,
/// larger than the footprint of most buildings (inches read as centimetres are 2.54 times too
/// large, centimetres as decimetres 10 times).
pub const WARN_EXTENT: f64 = 50.0;

/// How many bead widths a specimen must span before it plans without a warning: 4. Smaller,
/// the beads of its walls merge into a blob, which is what a drawing in pixels read as
/// millimetres looks like.
pub const WARN_BEAD_WIDTHS: f64 = 4.0;

/// Checks that `specimen`'s extent is plausible for a print with beads `bead_width` wide:
/// refused beyond [`MAX_EXTENT`] or under one bead width, planned with a warning beyond
/// [`WARN_EXTENT`] or under [`WARN_BEAD_WIDTHS`] bead widths. `origin` names the file.
pub fn check_extent(
    specimen: &mut Specimen,
    origin: &str,
    bead_width: f64,
) -> Result<(), SpecimenError> {
    let Some((lo, hi)) = specimen.extent() else {
        return Ok(());
    };
    let size = [hi.x - lo.x, hi.y - lo.y];
    let longest = size[0].max(size[1]);
    let refuse = |reason: String, limit: f64| {
        Err(SpecimenError::Extent {
            origin: origin.to_owned(),
            size,
            limit,
            reason,
        })
    };
    if longest > MAX_EXTENT {
        return refuse(format!("more than {MAX_EXTENT} m"), MAX_EXTENT);
    }
    if longest < bead_width {
        return refuse(
            format!("less than one bead width ({} mm)", bead_width * 1e3),
            bead_width,
        );
    }
    let (unusual, limit) = if longest > WARN_EXTENT {
        (format!("more than {WARN_EXTENT} m"), WARN_EXTENT)
    } else if longest < WARN_BEAD_WIDTHS * bead_width {
        let limit = WARN_BEAD_WIDTHS * bead_width;
        let mm = limit * 1e3;
        (
            format!("less than {WARN_BEAD_WIDTHS} bead widths ({mm} mm)"),
            limit,
        )
    } else {
        return Ok(());
    };
    let d = apart(longest, &[limit], 3);
    specimen.warn(format!(
        "the specimen spans {:.d$} m × {:.d$} m, {unusual}, which is unusual for a print: \
         check the units",
        size[0], size[1]
    ));
    Ok(())
}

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
    /// The file, or something in it, is beyond a limit set far above any real print: refused
    /// before it is read whole or planned.
    #[error("{origin}: {}{what}: {why}", fmt_place(place))]
    Limit {
        /// The file name.
        origin: String,
        /// Where, when known (`line 3, column 7`, `<path id=\"p\">`).
        place: Option<String>,
        /// What went past the limit, and the limit (`more than 256 levels deep`).
        what: String,
        /// Why the limit is far beyond a real print.
        why: &'static str,
    },
    /// The specimen's extent is implausible for a print: usually a unit error.
    #[error(
        "{origin}: the specimen spans {:.d$} m × {:.d$} m, {reason}: check the units",
        size[0],
        size[1],
        d = apart(size[0].max(size[1]), &[*limit], 3)
    )]
    Extent {
        /// The file name.
        origin: String,
        /// Width and depth of its bounding box, m.
        size: [f64; 2],
        /// The bound the longer side is beyond, m.
        limit: f64,
        /// What is implausible.
        reason: String,
    },
    /// A value the file itself brings (a G-code file's layer count, layer height or feed rate)
    /// is outside what the planner accepts.
    #[error("{origin}: {field} {value} from the file{}: {reason}", at.as_ref().map_or(String::new(), |a| format!(", at {a}")))]
    Value {
        /// The file name.
        origin: String,
        /// What the value is, and where it comes from in the file.
        field: String,
        /// The value.
        value: f64,
        /// Where in the file, when one place holds it: the tallest layer, the first layer
        /// past the count.
        at: Option<String>,
        /// The accepted range.
        reason: &'static str,
    },
    /// The bytes are not a valid SVG document (not UTF-8, not XML, truncated, invalid size).
    #[error("{origin}: not a readable SVG drawing: {reason}{}", at.as_ref().map_or(String::new(), |a| format!(" ({a})")))]
    Parse {
        /// The file name.
        origin: String,
        /// usvg's reason.
        reason: usvg::Error,
        /// Where, when the reason does not say: the first byte that is not UTF-8, the end
        /// of a document cut short.
        at: Option<String>,
    },
    /// A geometry attribute (path data, points, length, transform, viewBox) does not parse or
    /// holds a non-finite number. usvg would drop or zero it and draw a different wall.
    #[error("{}: {} attribute {}=\"{}\" is invalid: {} (the element at line {})", .0.origin, fmt_tag(&.0.element, &.0.id), .0.attribute, .0.value, .0.reason, .0.line)]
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
    /// The line the element starts on, from 1.
    pub line: u32,
    /// The attribute's name.
    pub attribute: String,
    /// The attribute's value (shortened to 40 characters).
    pub value: String,
    /// What is wrong.
    pub reason: String,
}

fn fmt_place(place: &Option<String>) -> String {
    place
        .as_deref()
        .map(|p| format!("{p}: "))
        .unwrap_or_default()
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

/// Reads at most `limit` bytes of the specimen file at `path`; `why` says why a larger file
/// is not a specimen.
fn read_bounded(path: &Path, limit: u64, why: &'static str) -> Result<Vec<u8>, SpecimenError> {
    use crate::input::{ReadError, read_limited, size};
    read_limited(path, limit).map_err(|e| match e {
        ReadError::Io(source) => SpecimenError::Io {
            path: path.to_path_buf(),
            source,
        },
        ReadError::TooLarge { limit } => SpecimenError::Limit {
            origin: origin_of(path),
            place: None,
            what: format!("the file is larger than {}", size(limit)),
            why,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_extent_just_past_its_bound_prints_apart_from_it() {
        let e = SpecimenError::Extent {
            origin: "big.svg".into(),
            size: [200.0004, 1.0],
            limit: MAX_EXTENT,
            reason: format!("more than {MAX_EXTENT} m"),
        };
        assert_eq!(
            e.to_string(),
            "big.svg: the specimen spans 200.0004 m × 1.0000 m, more than 200 m: check the units"
        );
    }
}
