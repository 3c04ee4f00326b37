//! The SVG reader: usvg resolves the document, this turns its paths into contours.

use std::borrow::Cow;
use std::path::Path;

use nalgebra::Point2;
use usvg::roxmltree::Document;
use usvg::tiny_skia_path::PathSegment;

use super::flatten::{flatten_cubic, flatten_quad};
use super::validate;
use super::{
    CHORD_TOLERANCE, MAX_COORDINATE, MAX_PATH_DATA, MAX_POINTS, MAX_SVG_BYTES, MAX_SVG_DEPTH,
    SAME_POINT, SpecimenError, origin_of, read_bounded,
};
use crate::types::{Contour, Drawing};

/// usvg's user unit after the root `viewBox` transform is the CSS pixel at 96 dpi.
const METRES_PER_PX: f64 = 0.0254 / 96.0;

/// The SVG shape elements, which usvg turns into paths.
const SHAPES: [&str; 7] = [
    "path", "rect", "circle", "ellipse", "line", "polyline", "polygon",
];

/// Reads the SVG file at `path` (plain or gzip-compressed) into world-frame contours.
///
/// Messages name the file by `path` as given.
pub fn read_svg_file(path: &Path) -> Result<Drawing, SpecimenError> {
    let data = read_bounded(path, MAX_SVG_BYTES, TOO_LARGE)?;
    read_svg(&data, &origin_of(path))
}

/// Why a document past [`MAX_SVG_BYTES`] is refused.
const TOO_LARGE: &str = "a drawing of a wall is kilobytes to a few MB; this much path data would be \
                         millions of points";

/// Reads SVG bytes (plain or gzip-compressed) into world-frame contours; `origin` names the
/// file in messages.
///
/// The drawing is never empty: a document without a drawable path is
/// [`SpecimenError::NoContours`], and any degenerate or out-of-range contour fails the whole
/// read rather than being dropped. Before usvg sees the document, its nesting depth is
/// checked without recursion ([`MAX_SVG_DEPTH`]) and its path data measured
/// ([`MAX_PATH_DATA`]); while its paths are read, their points are counted ([`MAX_POINTS`]).
pub fn read_svg(data: &[u8], origin: &str) -> Result<Drawing, SpecimenError> {
    let parse = |reason| SpecimenError::Parse {
        origin: origin.to_owned(),
        reason,
        at: None,
    };
    let text = document_text(data, origin)?;
    crate::input::xml::check_depth(&text, MAX_SVG_DEPTH).map_err(|e| SpecimenError::Limit {
        origin: origin.to_owned(),
        place: Some(format!("line {}, column {}", e.line, e.column)),
        what: format!("elements nest more than {MAX_SVG_DEPTH} levels deep"),
        why: "drawing programs nest layers and groups a handful of levels; the SVG parsers \
              recurse once per level and would overflow their stack",
    })?;
    let xml = usvg::roxmltree::ParsingOptions {
        allow_dtd: true,
        ..Default::default()
    };
    let doc = usvg::roxmltree::Document::parse_with_options(&text, xml).map_err(|e| {
        use usvg::roxmltree::Error::{UnclosedRootNode, UnexpectedEndOfStream};
        // These two say no place: the document stops before its end.
        let cut = matches!(e, UnclosedRootNode | UnexpectedEndOfStream);
        SpecimenError::Parse {
            origin: origin.to_owned(),
            reason: usvg::Error::ParsingFailed(e),
            at: cut.then(|| format!("the file ends at line {}", text.lines().count().max(1))),
        }
    })?;
    check_path_data(&doc, origin)?;
    let tree = usvg::Tree::from_xmltree(&doc, &usvg::Options::default()).map_err(|e| match e {
        usvg::Error::ParsingFailed(usvg::roxmltree::Error::NodesLimitReached) => {
            SpecimenError::Limit {
                origin: origin.to_owned(),
                place: None,
                what: "groups and <use> references nest more than 1024 levels deep, or expand \
                       to more than 1,000,000 elements"
                    .to_owned(),
                why: "usvg's own limits, far beyond any drawing",
            }
        }
        e => parse(e),
    })?;
    validate::check(&doc, origin).map_err(SpecimenError::Attribute)?;
    let mut reader = Reader {
        origin,
        contours: Vec::new(),
        points: 0,
        invisible: Vec::new(),
    };
    reader.group(tree.root(), usvg::Transform::identity(), false)?;
    let mut skipped = reader.invisible;
    skipped.extend(not_displayed(&doc));
    let dangling = dangling_uses(&doc);
    if reader.contours.is_empty() {
        let detail = if skipped.is_empty() {
            explain_no_contours(&doc)
        } else {
            format!(
                "every shape is invisible, and invisible shapes are not printed: {}",
                skipped.join(", ")
            )
        };
        return Err(SpecimenError::NoContours {
            origin: origin.to_owned(),
            detail,
        });
    }
    let mut warnings = Vec::new();
    if !skipped.is_empty() {
        warnings.push(format!(
            "{} invisible shape(s) not printed: {}; make a shape visible (stroke or fill it, \
             no visibility=\"hidden\", display=\"none\" or opacity 0) to print it",
            skipped.len(),
            skipped.join(", ")
        ));
    }
    if !dangling.is_empty() {
        warnings.push(format!(
            "{} <use> element(s) refer to no element of the drawing, so draw nothing: {}",
            dangling.len(),
            dangling.join(", ")
        ));
    }
    Ok(Drawing {
        contours: reader.contours,
        warnings,
    })
}

struct Reader<'a> {
    origin: &'a str,
    contours: Vec<Contour>,
    /// Points read so far, before de-duplication (against [`MAX_POINTS`]).
    points: usize,
    /// The shapes usvg drew invisible, named for the warning.
    invisible: Vec<String>,
}

/// A usvg absolute transform composed with px → m and the Y flip, in f64.
struct ToWorld([f64; 6]);

impl ToWorld {
    fn new(t: usvg::Transform) -> Self {
        let k = METRES_PER_PX;
        ToWorld([t.sx, t.kx, t.tx, t.ky, t.sy, t.ty].map(|v| f64::from(v) * k) as [f64; 6])
    }

    fn apply(&self, p: usvg::tiny_skia_path::Point) -> Point2<f64> {
        let [sx, kx, tx, ky, sy, ty] = self.0;
        let (x, y) = (f64::from(p.x), f64::from(p.y));
        // tiny-skia: x' = sx·x + kx·y + tx, y' = ky·x + sy·y + ty; world Y = −y'.
        Point2::new(sx * x + kx * y + tx, -(ky * x + sy * y + ty))
    }
}

impl Reader<'_> {
    /// Reads `group`, whose parent's absolute transform is `parent`, inside a group of opacity
    /// 0 if `transparent`.
    ///
    /// The absolute transform is composed here from each group's own transform rather than
    /// taken from usvg's `abs_transform()`: in usvg 0.45.1 the latter counts the `transform`
    /// attribute of a `<use>` twice (linebender/resvg#1037, fixed upstream after 0.45; the
    /// test `use_defs_visibility_and_display` catches it). The group chain is what resvg
    /// renders, so it also carries resvg's own quirks (a `transform` on a nested `<svg>` is
    /// applied twice, linebender/resvg#1066).
    fn group(
        &mut self,
        group: &usvg::Group,
        parent: usvg::Transform,
        transparent: bool,
    ) -> Result<(), SpecimenError> {
        let transform = parent.pre_concat(group.transform());
        let transparent = transparent || group.opacity().get() == 0.0;
        for node in group.children() {
            match node {
                usvg::Node::Group(g) => self.group(g, transform, transparent)?,
                // A path has no transform of its own: its group's is its absolute transform.
                usvg::Node::Path(p) => self.path(p, transform, transparent)?,
                // Images and (without usvg's text feature) text carry no centreline.
                usvg::Node::Image(_) | usvg::Node::Text(_) => {}
            }
        }
        Ok(())
    }

    fn path(
        &mut self,
        path: &usvg::Path,
        transform: usvg::Transform,
        transparent: bool,
    ) -> Result<(), SpecimenError> {
        let id = (!path.id().is_empty()).then(|| path.id().to_owned());
        // Every paint it has is fully transparent (a fill or stroke of opacity 0).
        let clear = [
            path.fill().map(|f| f.opacity().get()),
            path.stroke().map(|s| s.opacity().get()),
        ];
        let clear = clear.iter().all(|o| o.is_none_or(|o| o == 0.0));
        if !path.is_visible() || transparent || clear {
            // usvg marks a shape with neither fill nor stroke invisible too.
            let why = if path.fill().is_none() && path.stroke().is_none() {
                "neither fill nor stroke"
            } else if !path.is_visible() {
                "visibility hidden"
            } else {
                "opacity 0"
            };
            let name = match &id {
                Some(id) => format!("id \"{id}\""),
                None => "a shape without id".to_owned(),
            };
            self.invisible.push(format!("{name} ({why})"));
            return Ok(());
        }
        let to_world = ToWorld::new(transform);
        let mut points: Vec<Point2<f64>> = Vec::new();
        // End of the previous segment (the start of the next curve), before de-duplication.
        let mut current = Point2::origin();
        for segment in path.data().segments() {
            match segment {
                PathSegment::MoveTo(p) => {
                    self.finish(&mut points, false, &id)?;
                    current = self.point(&to_world, p, &id)?;
                    points.push(current);
                }
                PathSegment::LineTo(p) => {
                    current = self.point(&to_world, p, &id)?;
                    points.push(current);
                }
                PathSegment::QuadTo(p1, p) => {
                    let q1 = self.point(&to_world, p1, &id)?;
                    let q = self.point(&to_world, p, &id)?;
                    flatten_quad([current, q1, q], CHORD_TOLERANCE, &mut points);
                    current = q;
                }
                PathSegment::CubicTo(p1, p2, p) => {
                    let c1 = self.point(&to_world, p1, &id)?;
                    let c2 = self.point(&to_world, p2, &id)?;
                    let c = self.point(&to_world, p, &id)?;
                    flatten_cubic([current, c1, c2, c], CHORD_TOLERANCE, &mut points);
                    current = c;
                }
                PathSegment::Close => self.finish(&mut points, true, &id)?,
            }
            if self.points + points.len() > MAX_POINTS {
                return Err(SpecimenError::Limit {
                    origin: self.origin.to_owned(),
                    place: Some(match &id {
                        Some(id) => format!("element id \"{id}\""),
                        None => format!("contour {}", self.contours.len()),
                    }),
                    what: format!(
                        "the drawing has more than {MAX_POINTS} points (curves flattened)"
                    ),
                    why: "that is a point every 0.5 mm along 100 m of wall; simplify the drawing",
                });
            }
        }
        self.finish(&mut points, false, &id)
    }

    /// Maps a point to the world and checks it is finite and in range.
    fn point(
        &self,
        to_world: &ToWorld,
        p: usvg::tiny_skia_path::Point,
        id: &Option<String>,
    ) -> Result<Point2<f64>, SpecimenError> {
        let w = to_world.apply(p);
        for value in [w.x, w.y] {
            if !value.is_finite() || value.abs() > MAX_COORDINATE {
                return Err(SpecimenError::NonFinite {
                    origin: self.origin.to_owned(),
                    index: self.contours.len(),
                    id: id.clone(),
                    value,
                });
            }
        }
        Ok(w)
    }

    /// Turns the raw points of one subpath into a checked contour (and empties `raw`).
    fn finish(
        &mut self,
        raw: &mut Vec<Point2<f64>>,
        closed: bool,
        id: &Option<String>,
    ) -> Result<(), SpecimenError> {
        if raw.is_empty() {
            return Ok(());
        }
        let mut points: Vec<Point2<f64>> = Vec::with_capacity(raw.len());
        for &p in raw.iter() {
            if points
                .last()
                .is_none_or(|last| (p - last).norm() > SAME_POINT)
            {
                points.push(p);
            }
        }
        self.points += raw.len();
        raw.clear();
        let mut closed = closed;
        if points.len() >= 2 && (points[points.len() - 1] - points[0]).norm() <= SAME_POINT {
            points.pop();
            closed = true;
        }
        let contour = Contour { points, closed };
        if let Some(reason) = degeneracy(&contour) {
            return Err(SpecimenError::Degenerate {
                origin: self.origin.to_owned(),
                index: self.contours.len(),
                id: id.clone(),
                reason,
            });
        }
        self.contours.push(contour);
        Ok(())
    }
}

/// Why a contour cannot be printed, if it cannot.
fn degeneracy(c: &Contour) -> Option<String> {
    let n = c.points.len();
    if n < 2 {
        return Some("all its points are the same (zero length)".to_owned());
    }
    if c.closed && n < 3 {
        return Some(format!(
            "closed, but only {n} distinct points: a closed wall needs at least 3"
        ));
    }
    if c.closed {
        let area = c.signed_area().abs();
        let length = c.length();
        // Area / half-perimeter is about the mean width of a thin shape: below the chord
        // tolerance the "loop" is a line traced there and back.
        if area <= 0.5 * CHORD_TOLERANCE * length {
            return Some(match first_crossing(c) {
                Some(x) => format!(
                    "closed, but it crosses itself at ({:.3}, {:.3}) m and its loops' areas \
                     cancel (area {area:.3e} m² for a perimeter of {length:.3} m)",
                    x.x, x.y
                ),
                None => format!(
                    "closed, but its area ({area:.3e} m²) is about zero for its perimeter \
                     ({length:.3} m)"
                ),
            });
        }
    }
    None
}

/// Where two edges of `c` that are not neighbours first meet, if they do. For messages only:
/// it compares every pair of edges, so a contour of more than [`CROSSING_EDGES`] is not
/// searched.
fn first_crossing(c: &Contour) -> Option<Point2<f64>> {
    use geo::line_intersection::{LineIntersection, line_intersection};
    let (p, n) = (&c.points, c.points.len());
    let edges = if c.closed { n } else { n - 1 };
    if edges > CROSSING_EDGES {
        return None;
    }
    let edge = |i: usize| {
        let (a, b) = (p[i], p[(i + 1) % n]);
        geo::Line::new(
            geo::coord! { x: a.x, y: a.y },
            geo::coord! { x: b.x, y: b.y },
        )
    };
    (0..edges)
        .flat_map(|i| (i + 2..edges).map(move |j| (i, j)))
        .filter(|&(i, j)| !(c.closed && i == 0 && j == edges - 1))
        .find_map(|(i, j)| match line_intersection(edge(i), edge(j))? {
            LineIntersection::SinglePoint { intersection, .. } => Some(intersection),
            LineIntersection::Collinear { intersection } => Some(intersection.start),
        })
        .map(|x| Point2::new(x.x, x.y))
}

/// The most edges [`first_crossing`] searches.
const CROSSING_EDGES: usize = 4000;

/// The document as text, decompressed if it is gzip (at most [`MAX_SVG_BYTES`] of it).
fn document_text<'d>(data: &'d [u8], origin: &str) -> Result<Cow<'d, str>, SpecimenError> {
    let parse = |reason| SpecimenError::Parse {
        origin: origin.to_owned(),
        reason,
        at: None,
    };
    // Where the first byte that is not UTF-8 is, of `bytes` (named `what`).
    let not_utf8 = |bytes: &[u8], valid: usize, what: &str| SpecimenError::Parse {
        origin: origin.to_owned(),
        reason: usvg::Error::NotAnUtf8Str,
        at: Some(format!("{what}byte {valid}, {}", line_column(bytes, valid))),
    };
    let too_large = || SpecimenError::Limit {
        origin: origin.to_owned(),
        place: None,
        what: format!(
            "the document is larger than {}",
            crate::input::size(MAX_SVG_BYTES)
        ),
        why: TOO_LARGE,
    };
    if data.len() as u64 > MAX_SVG_BYTES {
        return Err(too_large());
    }
    if data.starts_with(&[0x1f, 0x8b]) {
        use std::io::Read;
        let mut bytes = Vec::with_capacity(data.len() * 2);
        flate2::read::GzDecoder::new(data)
            .take(MAX_SVG_BYTES + 1)
            .read_to_end(&mut bytes)
            .map_err(|_| parse(usvg::Error::MalformedGZip))?;
        if bytes.len() as u64 > MAX_SVG_BYTES {
            return Err(too_large());
        }
        String::from_utf8(bytes).map(Cow::Owned).map_err(|e| {
            let valid = e.utf8_error().valid_up_to();
            not_utf8(e.as_bytes(), valid, "decompressed, ")
        })
    } else {
        std::str::from_utf8(data)
            .map(Cow::Borrowed)
            .map_err(|e| not_utf8(data, e.valid_up_to(), ""))
    }
}

/// `line L, column C` of byte `at` of `bytes`, both from 1, the column in bytes.
fn line_column(bytes: &[u8], at: usize) -> String {
    let before = &bytes[..at];
    let line = 1 + before.iter().filter(|&&b| b == b'\n').count();
    let column = 1 + before.iter().rev().take_while(|&&b| b != b'\n').count();
    format!("line {line}, column {column}")
}

/// Refuses path data longer than [`MAX_PATH_DATA`], before usvg parses it.
fn check_path_data(doc: &Document, origin: &str) -> Result<(), SpecimenError> {
    for node in doc.descendants().filter(|n| n.is_element()) {
        let tag = node.tag_name().name();
        for name in ["d", "points"] {
            let long = node
                .attribute(name)
                .is_some_and(|v| v.len() > MAX_PATH_DATA);
            if long && matches!(tag, "path" | "polyline" | "polygon") {
                return Err(SpecimenError::Limit {
                    origin: origin.to_owned(),
                    place: Some(tag_of(&node)),
                    what: format!(
                        "attribute {name} is longer than {}",
                        crate::input::size(MAX_PATH_DATA as u64)
                    ),
                    why: "that is millions of points, far more than a drawing of a wall needs",
                });
            }
        }
    }
    Ok(())
}

/// `<tag id="...">` or `<tag>`, for messages.
fn tag_of(node: &usvg::roxmltree::Node) -> String {
    match node.attribute("id") {
        Some(id) => format!("<{} id=\"{id}\">", node.tag_name().name()),
        None => format!("<{}>", node.tag_name().name()),
    }
}

/// Containers whose content is not drawn where it stands.
const NOT_DRAWN: [&str; 6] = ["defs", "clipPath", "mask", "symbol", "marker", "pattern"];

/// The elements hidden by `display="none"` (as an attribute or in a `style`) that hold shapes
/// which would otherwise be drawn: usvg drops them without a word. A `display` set by a style
/// sheet rule is not seen here (the shape is still not printed; only the warning is missing).
fn not_displayed(doc: &Document) -> Vec<String> {
    let hidden = |n: &usvg::roxmltree::Node| {
        n.attribute("display").is_some_and(|v| v.trim() == "none")
            || n.attribute("style").is_some_and(|s| {
                s.split(';').any(|d| {
                    let mut kv = d.splitn(2, ':');
                    kv.next().is_some_and(|k| k.trim() == "display")
                        && kv.next().is_some_and(|v| v.trim() == "none")
                })
            })
    };
    let mut out = Vec::new();
    for node in doc.descendants().filter(|n| n.is_element() && hidden(n)) {
        let drawn_place = node
            .ancestors()
            .skip(1)
            .all(|a| !NOT_DRAWN.contains(&a.tag_name().name()) && !hidden(&a));
        let shapes = node
            .descendants()
            .filter(|d| SHAPES.contains(&d.tag_name().name()))
            .count();
        if drawn_place && shapes > 0 {
            out.push(format!(
                "{} (display none, {shapes} shape(s))",
                tag_of(&node)
            ));
        }
    }
    out
}

/// The `<use>` elements whose `href` names no element of the document (by `#id`), by line:
/// usvg draws nothing for them without a word.
fn dangling_uses(doc: &Document) -> Vec<String> {
    const XLINK: &str = "http://www.w3.org/1999/xlink";
    let ids: std::collections::HashSet<&str> = doc
        .descendants()
        .filter_map(|m| m.attribute("id"))
        .collect();
    // Lines are counted on from the last one named (the nodes come in document order), so
    // that many of them cost one pass over the text.
    let text = doc.input_text();
    let (mut at, mut line) = (0, 1);
    doc.descendants()
        .filter(|n| n.is_element() && n.tag_name().name() == "use")
        .filter_map(|n| {
            let href = n.attribute((XLINK, "href")).or(n.attribute("href"))?;
            let id = href.trim().strip_prefix('#')?;
            (!ids.contains(id)).then(|| {
                let start = n.range().start;
                line += text.as_bytes()[at..start]
                    .iter()
                    .filter(|&&b| b == b'\n')
                    .count();
                at = start;
                format!("the <use> at line {line} (#{id})")
            })
        })
        .collect()
}

/// Says why a document that usvg accepted gave no path, by looking at its XML elements.
fn explain_no_contours(doc: &Document) -> String {
    let root = doc.root_element().tag_name().name();
    if root != "svg" {
        return format!("the root element is <{root}>, not <svg>");
    }
    let elements: Vec<_> = doc.descendants().filter(|n| n.is_element()).collect();
    let shapes: Vec<_> = elements
        .iter()
        .filter(|n| SHAPES.contains(&n.tag_name().name()))
        .collect();
    if !shapes.is_empty() {
        let named: Vec<String> = shapes.iter().take(3).map(|n| tag_of(n)).collect();
        let more = if shapes.len() > 3 { ", …" } else { "" };
        return format!(
            "{} shape element(s) ({}{more}) but none is drawable: zero or negative size, \
             fewer than 2 points, a transform that overflows, display=\"none\", \
             or only inside defs, clipPath or mask",
            shapes.len(),
            named.join(", ")
        );
    }
    if elements.iter().any(|n| n.tag_name().name() == "text") {
        return "only text, which is not read: convert the text to paths".to_owned();
    }
    format!("no shape element ({}) in the document", SHAPES.join(", "))
}
