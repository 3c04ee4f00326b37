//! The pieces file's text: a mesh's hash, then one OBJ object per convex piece (`o`, its hull's
//! `v`ertices and `f`aces, triangles). Only `# fnv1a64`, `o`, `v` and `f` lines are read.
//!
//! This module uses `std` alone: the build script reads the built-in robot's pieces with it
//! too (`build.rs`), so the binary carries them as data, and both read them the same way.

use std::path::{Path, PathBuf};

/// One piece of a pieces file: its hull's vertices and the triangles of its faces over them
/// (0-based; empty when the file gives none).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PieceHull {
    /// The hull's vertices, in the file's order.
    pub points: Vec<[f64; 3]>,
    /// Its faces' triangles, indices into `points`.
    pub faces: Vec<[u32; 3]>,
}

/// The pieces file of a mesh: `J4.dae` → `J4.pieces.obj`.
pub fn pieces_path(mesh: &Path) -> PathBuf {
    mesh.with_extension("pieces.obj")
}

/// The hash and the pieces (vertices and faces) of a pieces file.
pub fn parse_pieces(text: &str) -> Result<(u64, Vec<PieceHull>), String> {
    let mut hash = None;
    let mut pieces: Vec<PieceHull> = Vec::new();
    // OBJ's indices count from 1 over the whole file: the first vertex of the current object.
    let mut first = 1usize;
    for (i, line) in text.lines().enumerate() {
        let mut w = line.split_ascii_whitespace();
        match (w.next(), w.next()) {
            (Some("#"), Some("fnv1a64")) => {
                let h = w.next().and_then(|h| u64::from_str_radix(h, 16).ok());
                hash = Some(h.ok_or_else(|| format!("line {}: bad hash", i + 1))?);
            }
            (Some("o"), _) => {
                first += pieces.last().map_or(0, |p| p.points.len());
                pieces.push(PieceHull::default());
            }
            (Some("v"), Some(x)) => {
                let c = |w: Option<&str>| w.and_then(|w| w.parse::<f64>().ok());
                let v = match (c(Some(x)), c(w.next()), c(w.next())) {
                    (Some(x), Some(y), Some(z)) if [x, y, z].iter().all(|c| c.is_finite()) => {
                        [x, y, z]
                    }
                    _ => return Err(format!("line {}: bad vertex", i + 1)),
                };
                pieces
                    .last_mut()
                    .ok_or_else(|| format!("line {}: a vertex before the first object", i + 1))?
                    .points
                    .push(v);
            }
            (Some("f"), Some(a)) => {
                let piece = pieces
                    .last_mut()
                    .ok_or_else(|| format!("line {}: a face before the first object", i + 1))?;
                let n = piece.points.len();
                // A vertex of this object: `v` or `v/vt/vn`, from 1 over the file.
                let index = |w: Option<&str>| {
                    let w = w?;
                    let v = w[..w.find('/').unwrap_or(w.len())].parse::<usize>().ok()?;
                    v.checked_sub(first).filter(|&k| k < n).map(|k| k as u32)
                };
                let face = match (index(Some(a)), index(w.next()), index(w.next()), w.next()) {
                    (Some(a), Some(b), Some(c), None) => [a, b, c],
                    _ => {
                        return Err(format!(
                            "line {}: a face must be a triangle of its object's vertices",
                            i + 1
                        ));
                    }
                };
                piece.faces.push(face);
            }
            _ => {}
        }
    }
    let hash = hash.ok_or("no `# fnv1a64` line: not a pieces file")?;
    if pieces.is_empty() {
        return Err("no pieces".into());
    }
    // The collision model takes each piece's vertices as they are, or hulls them and refuses
    // one that spans no volume (naming the URDF element).
    Ok((hash, pieces))
}
