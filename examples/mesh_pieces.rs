//! Generates the convex pieces of every mesh in a folder (default `robots/meshes`): for each
//! `NAME.dae`, `NAME.stl` or `NAME.obj` (not `*.pieces.obj`), `NAME.pieces.obj`, the pieces of
//! `pwm_plan::robot::enclose::decompose` (VHACD, enclosed, certified; a piece out of tolerance
//! redone by axis splits), within `pieces::TOLERANCE` of the mesh where it gets there, else
//! within the bound it meets, which the file states; with the hash of the mesh's bytes.
//! Deterministic: the same meshes give byte-identical files.
//!
//! `cargo run --release --example mesh_pieces [-- [--force] FOLDER]`: meshes whose pieces file
//! is already of their bytes are not decomposed again unless `--force`; their faces are
//! regenerated from their vertices (`mesh::refresh_faces`), and the file rewritten if they
//! differ.

use std::path::{Path, PathBuf};

use pwm_plan::io::AtomicFile;
use pwm_plan::robot::{enclose, mesh, pieces};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let force = args.iter().any(|a| a == "--force");
    let folder = args
        .iter()
        .find(|a| *a != "--force")
        .cloned()
        .unwrap_or_else(|| "robots/meshes".into());
    if let Err(e) = run(Path::new(&folder), force) {
        eprintln!("mesh_pieces: {e}");
        std::process::exit(1);
    }
}

fn run(folder: &Path, force: bool) -> Result<(), String> {
    let mut meshes: Vec<PathBuf> = std::fs::read_dir(folder)
        .map_err(|e| format!("{}: {e}", folder.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            let name = p
                .file_name()
                .map(|n| n.to_string_lossy().to_string())
                .unwrap_or_default();
            let ext = p
                .extension()
                .map(|e| e.to_string_lossy().to_ascii_lowercase());
            !name.ends_with(".pieces.obj") && matches!(ext.as_deref(), Some("dae" | "stl" | "obj"))
        })
        .collect();
    meshes.sort();
    for path in &meshes {
        let shown = path.display();
        let bytes = mesh::read_capped(path).map_err(|e| format!("{shown}: {e}"))?;
        let (vertices, triangles) =
            mesh::read_mesh(&bytes, path).map_err(|e| format!("{shown}: {e}"))?;
        let hash = mesh::fnv1a64(&bytes);
        let name = path.file_name().unwrap().to_string_lossy();
        let old = std::fs::read_to_string(mesh::pieces_path(path)).ok();
        let current = old.filter(|t| mesh::parse_pieces(t).is_ok_and(|(h, _)| h == hash));
        if let Some(old) = current.filter(|_| !force) {
            // The pieces are of these bytes; their faces are regenerated from their vertices.
            let text = mesh::refresh_faces(&old).map_err(|e| format!("{shown}: {e}"))?;
            if text == old {
                println!("{name}: pieces up to date");
            } else {
                AtomicFile::write_all(&mesh::pieces_path(path), text.as_bytes())
                    .map_err(|e| format!("{shown}: {e}"))?;
                println!("{name}: pieces up to date, faces regenerated");
            }
            continue;
        }
        let start = std::time::Instant::now();
        let (pieces, tolerance) = enclose::decompose(&vertices, &triangles, pieces::TOLERANCE)
            .map_err(|e| format!("{shown}: {e}"))?;
        let text = mesh::write_pieces(&name, hash, tolerance, &pieces);
        AtomicFile::write_all(&mesh::pieces_path(path), text.as_bytes())
            .map_err(|e| format!("{shown}: {e}"))?;
        let worst = pieces.iter().map(|p| p.bound).fold(0.0, f64::max);
        let verts: usize = pieces.iter().map(|p| p.points.len()).sum();
        use std::io::Write as _;
        println!(
            "{name}: {} triangles, {} pieces, {verts} hull vertices, certified within {:.3} mm \
             of the {:.0} mm asked ({:.1} s)",
            triangles.len(),
            pieces.len(),
            worst * 1e3,
            pieces::TOLERANCE * 1e3,
            start.elapsed().as_secs_f64()
        );
        let _ = std::io::stdout().flush();
    }
    Ok(())
}
