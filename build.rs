//! Embeds the built-in robot's convex mesh pieces as Rust data (`OUT_DIR/builtin_pieces.rs`),
//! so that a start of the binary reads no text for them: the pieces files under
//! `robots/meshes` stay the source, read by the same parser as at run time.

use std::fmt::Write as _;
use std::path::Path;

#[path = "src/robot/pieces_file.rs"]
#[allow(dead_code)]
mod pieces_file;

/// The mesh formats a pieces file may stand beside, as the URDF names the mesh.
const MESH_EXTENSIONS: [&str; 3] = ["dae", "stl", "obj"];

fn main() {
    let folder = Path::new("robots/meshes");
    println!("cargo::rerun-if-changed={}", folder.display());
    let mut names: Vec<String> = std::fs::read_dir(folder)
        .expect("robots/meshes is readable")
        .map(|e| {
            e.expect("a folder entry")
                .file_name()
                .to_string_lossy()
                .into_owned()
        })
        .filter(|n| n.ends_with(".pieces.obj"))
        .collect();
    names.sort();
    let mut out = String::from("&[\n");
    for name in names {
        let stem = name.trim_end_matches(".pieces.obj");
        let mesh = MESH_EXTENSIONS
            .iter()
            .map(|e| format!("{stem}.{e}"))
            .find(|m| folder.join(m).is_file())
            .unwrap_or_else(|| panic!("robots/meshes/{name}: no mesh beside it"));
        let text = std::fs::read_to_string(folder.join(&name)).expect("a pieces file is UTF-8");
        let (_, pieces) = pieces_file::parse_pieces(&text)
            .unwrap_or_else(|e| panic!("robots/meshes/{name}: {e}"));
        let _ = writeln!(out, "    (\"meshes/{mesh}\", &[");
        for p in pieces {
            // Faces a pieces file gives are its vertices' hull (tests/it/meshes.rs).
            let _ = write!(out, "        ({}, &[", !p.faces.is_empty());
            for [x, y, z] in p.points {
                let _ = write!(out, "[{x:?}, {y:?}, {z:?}], ");
            }
            out.push_str("]),\n");
        }
        out.push_str("    ]),\n");
    }
    out.push_str("]\n");
    let dest =
        Path::new(&std::env::var("OUT_DIR").expect("cargo sets OUT_DIR")).join("builtin_pieces.rs");
    std::fs::write(dest, out).expect("OUT_DIR is writable");
}
