//! Embeds the built-in robot's convex mesh pieces as Rust data (`OUT_DIR/builtin_pieces.rs`),
//! so that a start of the binary reads no text for them: the pieces files under
//! `robots/meshes` stay the source, read by the same parser as at run time.

use std::fmt::Write as _;
use std::path::Path;

#[path = "src/robot/pieces_file.rs"]
mod pieces_file;

/// The built-in URDF, whose `<mesh filename="…">` entries name the meshes embedded.
const URDF: &str = "robots/ridgeback_vs087.urdf";

fn main() {
    println!("cargo::rerun-if-changed={URDF}");
    println!("cargo::rerun-if-changed=robots/meshes");
    let urdf = std::fs::read_to_string(URDF).expect("the built-in URDF is readable");
    let mut meshes: Vec<&str> = urdf
        .split("filename=\"")
        .skip(1)
        .filter_map(|rest| rest.split('"').next())
        .collect();
    meshes.sort_unstable();
    meshes.dedup();
    let mut out = String::from("&[\n");
    for mesh in meshes {
        let pieces = pieces_file::pieces_path(&Path::new("robots").join(mesh));
        let text = std::fs::read_to_string(&pieces)
            .unwrap_or_else(|e| panic!("{}: {e}", pieces.display()));
        let (_, pieces) = pieces_file::parse_pieces(&text)
            .unwrap_or_else(|e| panic!("{}: {e}", pieces.display()));
        let _ = writeln!(out, "    ({mesh:?}, &[");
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
