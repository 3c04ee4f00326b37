//! Strict checks of the geometry attributes, which usvg is lenient about.
//!
//! usvg renders what it can: a path's data stops at its first error, a length that does not
//! parse becomes its default (often 0), a transform that does not parse is ignored. A printer
//! must not build a silently different wall, so every geometry attribute is parsed here with
//! `svgtypes` (the parser usvg itself uses) and any error or non-finite number is reported.

use std::str::FromStr;

use svgtypes::PathSegment;

use super::InvalidAttribute;

const SVG_NS: &str = "http://www.w3.org/2000/svg";

/// Attributes holding one length or number of a shape or of the root.
const LENGTHS: [&str; 13] = [
    "x", "y", "width", "height", "rx", "ry", "cx", "cy", "r", "x1", "y1", "x2", "y2",
];

/// Elements whose length attributes are geometry (elsewhere `x`, `width`… mean other things).
const SHAPED: [&str; 7] = ["svg", "rect", "circle", "ellipse", "line", "use", "symbol"];

/// Checks every geometry attribute of the document; `origin` names the file in the error.
pub(super) fn check(
    doc: &usvg::roxmltree::Document,
    origin: &str,
) -> Result<(), Box<InvalidAttribute>> {
    // Foreign elements and attributes (Inkscape's, say) are not SVG geometry.
    let svg = |ns: Option<&str>| ns.is_none_or(|ns| ns == SVG_NS);
    for node in doc.descendants().filter(|n| n.is_element()) {
        if !svg(node.tag_name().namespace()) {
            continue;
        }
        let tag = node.tag_name().name();
        for attr in node.attributes().filter(|a| a.namespace().is_none()) {
            let (name, value) = (attr.name(), attr.value());
            let outcome = match name {
                "d" if tag == "path" => check_path(value),
                "points" if tag == "polyline" || tag == "polygon" => check_points(value),
                "transform" => check_transform(value),
                "viewBox" if tag == "svg" || tag == "symbol" => check_view_box(value),
                _ if SHAPED.contains(&tag) && LENGTHS.contains(&name) => check_length(value),
                _ => Ok(()),
            };
            if let Err(reason) = outcome {
                return Err(Box::new(InvalidAttribute {
                    origin: origin.to_owned(),
                    element: tag.to_owned(),
                    id: node.attribute("id").map(str::to_owned),
                    line: doc.text_pos_at(node.range().start).row,
                    attribute: name.to_owned(),
                    value: shorten(value),
                    reason,
                }));
            }
        }
    }
    Ok(())
}

fn finite(values: &[f64]) -> Result<(), String> {
    match values.iter().find(|v| !v.is_finite()) {
        Some(v) => Err(format!("the number {v} is not finite")),
        None => Ok(()),
    }
}

fn check_path(value: &str) -> Result<(), String> {
    for segment in svgtypes::PathParser::from(value) {
        match segment.map_err(|e| e.to_string())? {
            PathSegment::MoveTo { x, y, .. }
            | PathSegment::LineTo { x, y, .. }
            | PathSegment::SmoothQuadratic { x, y, .. } => finite(&[x, y])?,
            PathSegment::HorizontalLineTo { x, .. } => finite(&[x])?,
            PathSegment::VerticalLineTo { y, .. } => finite(&[y])?,
            PathSegment::CurveTo {
                x1,
                y1,
                x2,
                y2,
                x,
                y,
                ..
            } => finite(&[x1, y1, x2, y2, x, y])?,
            PathSegment::SmoothCurveTo { x2, y2, x, y, .. } => finite(&[x2, y2, x, y])?,
            PathSegment::Quadratic { x1, y1, x, y, .. } => finite(&[x1, y1, x, y])?,
            PathSegment::EllipticalArc {
                rx,
                ry,
                x_axis_rotation,
                x,
                y,
                ..
            } => finite(&[rx, ry, x_axis_rotation, x, y])?,
            PathSegment::ClosePath { .. } => {}
        }
    }
    Ok(())
}

fn check_points(value: &str) -> Result<(), String> {
    let mut count = 0usize;
    for number in svgtypes::NumberListParser::from(value) {
        finite(&[number.map_err(|e| e.to_string())?])?;
        count += 1;
    }
    if count % 2 == 1 {
        return Err(format!("{count} numbers: x and y do not pair up"));
    }
    Ok(())
}

fn check_transform(value: &str) -> Result<(), String> {
    let t = svgtypes::Transform::from_str(value).map_err(|e| e.to_string())?;
    finite(&[t.a, t.b, t.c, t.d, t.e, t.f])
}

fn check_view_box(value: &str) -> Result<(), String> {
    let v = svgtypes::ViewBox::from_str(value).map_err(|e| e.to_string())?;
    finite(&[v.x, v.y, v.w, v.h])?;
    // The renderer holds the box in single precision and drops one it cannot hold: the
    // drawing would then be read at another scale, without a word.
    let single = [v.x, v.y, v.w, v.h].map(|x| x as f32);
    if single.iter().any(|x| !x.is_finite()) || single[2..].iter().any(|&x| x < f32::MIN_POSITIVE) {
        return Err(
            "beyond single precision (numbers within ±3.4e38, a width and height above \
             1.2e-38), which the renderer needs"
                .into(),
        );
    }
    Ok(())
}

fn check_length(value: &str) -> Result<(), String> {
    // `auto` is a valid keyword for rx/ry/width/height in SVG 2.
    if value.trim() == "auto" {
        return Ok(());
    }
    let l = svgtypes::Length::from_str(value).map_err(|e| e.to_string())?;
    finite(&[l.number])
}

/// At most 40 characters of a value, for messages.
fn shorten(value: &str) -> String {
    match value.char_indices().nth(40) {
        Some((i, _)) => format!("{}…", &value[..i]),
        None => value.to_owned(),
    }
}
