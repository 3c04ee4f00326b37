//! Checks of the URDF as XML, before urdf-rs reads it: urdf-rs says only "No elements found"
//! of a file that is not XML and keeps no line numbers, and of a second `<link>` or `<joint>`
//! of the same name it keeps both under one name: every lookup by name (the chain's joints,
//! the collision bodies, the allowed pairs, the report's body names) finds only the first, so
//! the second's collision body is checked under the first's name and cannot be told apart.
//! ROS's own parser (urdfdom) refuses such a file, and so does this. Lines come from
//! roxmltree's positions; the depth is checked first by a scan that does not recurse, since
//! every XML parser here does.

use std::collections::HashMap;

use super::RobotError;
use crate::input::xml::{check_depth, line_column};

/// Deepest element nesting of a URDF: 64 levels. A URDF nests five (robot, link, collision,
/// geometry, box); the parsers recurse once per level.
pub const MAX_URDF_DEPTH: usize = 64;

/// Checks that `text` is XML with a `<robot>` root whose links and joints have distinct
/// names and whose links each have at most one parent joint; `file` names it in errors.
pub(super) fn check(text: &str, file: &str) -> Result<(), RobotError> {
    let urdf = |message: String| RobotError::Urdf {
        file: file.to_owned(),
        message,
    };
    check_depth(text, MAX_URDF_DEPTH).map_err(|e| {
        urdf(format!(
            "line {}, column {}: elements nest more than {MAX_URDF_DEPTH} levels deep (a URDF \
             nests five)",
            e.line, e.column
        ))
    })?;
    let doc = roxmltree::Document::parse(text).map_err(|e| {
        let what = match e {
            roxmltree::Error::NoRootNode => "no element at all".to_owned(),
            e => e.to_string(),
        };
        urdf(format!("not XML: {what}"))
    })?;
    let line = |node: &roxmltree::Node| line_column(text, node.range().start).0;
    let root = doc.root_element();
    if root.tag_name().name() != "robot" {
        return Err(urdf(format!(
            "the root element is <{}> (line {}), not <robot>",
            root.tag_name().name(),
            line(&root)
        )));
    }
    // urdf-rs reads the links and joints that are children of <robot>.
    for kind in ["link", "joint"] {
        let mut seen: HashMap<&str, usize> = HashMap::new();
        for node in root.children().filter(|n| n.has_tag_name(kind)) {
            let name = node.attribute("name").unwrap_or("");
            if let Some(first) = seen.insert(name, line(&node)) {
                return Err(RobotError::Duplicate {
                    file: file.to_owned(),
                    kind,
                    name: name.to_owned(),
                    lines: [first, line(&node)],
                });
            }
        }
    }
    let mut parent_of: HashMap<&str, (&str, usize)> = HashMap::new();
    for joint in root.children().filter(|n| n.has_tag_name("joint")) {
        let child = joint
            .children()
            .find(|c| c.has_tag_name("child"))
            .and_then(|c| c.attribute("link"));
        let (Some(child), Some(name)) = (child, joint.attribute("name")) else {
            continue; // urdf-rs says what is missing
        };
        if let Some((other, at)) = parent_of.insert(child, (name, line(&joint))) {
            return Err(urdf(format!(
                "link `{child}` is the child of two joints, `{other}` (line {at}) and `{name}` \
                 (line {}): a URDF is a tree",
                line(&joint)
            )));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn message(text: &str) -> String {
        check(text, "r.urdf").unwrap_err().to_string()
    }

    #[test]
    fn not_xml_and_a_wrong_root_say_so() {
        assert!(
            message("").contains("not XML: no element at all"),
            "{}",
            message("")
        );
        assert!(message("G1 X0").contains("not XML"));
        assert!(message("<robot><link></robot>").contains("not XML"));
        let m = message("<?xml version=\"1.0\"?>\n<svg/>");
        assert!(
            m.contains("root element is <svg> (line 2), not <robot>"),
            "{m}"
        );
    }

    #[test]
    fn a_name_defined_twice_names_both_lines() {
        let m = message(
            "<robot name=\"r\">\n<link name=\"a\"/>\n<link name=\"b\"/>\n<link name=\"a\"/>\n</robot>",
        );
        assert!(
            m.contains("link `a` is defined twice, at lines 2 and 4"),
            "{m}"
        );
        let j = "<joint name=\"j\" type=\"fixed\"><parent link=\"a\"/><child link=\"b\"/></joint>";
        let m = message(&format!("<robot>\n{j}\n\n{j}\n</robot>"));
        assert!(
            m.contains("joint `j` is defined twice, at lines 2 and 4"),
            "{m}"
        );
    }

    #[test]
    fn a_link_with_two_parents_is_refused() {
        let j = |n: &str, p: &str| {
            format!(
                "<joint name=\"{n}\" type=\"fixed\"><parent link=\"{p}\"/><child link=\"c\"/></joint>\n"
            )
        };
        let m = message(&format!(
            "<robot>\n{}{}</robot>",
            j("j1", "a"),
            j("j2", "b")
        ));
        assert!(
            m.contains("`c` is the child of two joints, `j1` (line 2) and `j2` (line 3)"),
            "{m}"
        );
    }

    #[test]
    fn a_deep_urdf_is_refused_before_parsing() {
        let deep = format!(
            "<robot>{}{}</robot>",
            "<a>".repeat(100_000),
            "</a>".repeat(100_000)
        );
        assert!(message(&deep).contains("more than 64 levels deep"));
    }
}
