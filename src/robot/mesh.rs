//! Mesh collision geometry: a URDF `<mesh>` (Collada, STL or OBJ, read by `mesh-loader`)
//! becomes the convex pieces of [`super::pieces`], which contain the mesh and stay within a
//! stated distance of it.
//!
//! The pieces are computed once, by `cargo run --release --example mesh_pieces`, and shipped
//! beside the mesh (`J4.dae` → `J4.pieces.obj`, one OBJ object per piece) with the hash of the
//! mesh's bytes: loading reads them instead of decomposing, and refuses them when the mesh
//! changed. A closed mesh with no pieces file is decomposed at load (deterministic, slower);
//! an open one (no inside) becomes the hull of its vertices, which contains it. The built-in
//! robot's pieces are embedded in the binary.
//!
//! A mesh file is read only if it is a regular file of at most [`MAX_MESH_BYTES`]: a device or
//! a FIFO named as a mesh is a robot-file error, never read. Paths are relative to the URDF's
//! folder, or `file://` URIs; `package://` URIs need a ROS workspace and are refused by name.

use std::fmt::Write as _;
use std::io::Read;
use std::path::{Path, PathBuf};

use parry3d_f64::math::Vector;
use parry3d_f64::transformation::try_convex_hull;

use super::pieces::{self, Piece};
pub use super::pieces_file::{PieceHull, parse_pieces, pieces_path};

/// The largest mesh or pieces file read, bytes: far above a robot link's mesh (the VS-087's
/// are 26–162 kB), far below what would exhaust memory.
pub const MAX_MESH_BYTES: u64 = 64 << 20;

/// A triangle mesh: vertices and the triangles over them.
pub type Triangles = (Vec<[f64; 3]>, Vec<[u32; 3]>);
/// A mesh's piece at load: its vertices (scaled), and whether they are taken as they are
/// (a pieces file's piece whose faces close a convex surface around them), with those faces
/// if known; else the loader takes their hull.
pub type LoadedPiece = (Vec<Vector>, Option<Vec<[u32; 3]>>);

/// Pieces embedded in the binary, by the URDF's mesh file name: each piece's vertices, and
/// whether they are taken as they are (they are their hull's, in its order:
/// `tests/it/meshes.rs`).
pub type Embedded = &'static [(&'static str, &'static [(bool, &'static [[f64; 3]])])];

/// Where a URDF's mesh files are found.
#[derive(Clone, Copy, Debug)]
pub enum MeshFiles<'a> {
    /// On disk, relative to this folder (the URDF's).
    Folder(&'a Path),
    /// Embedded pieces, by the URDF's mesh file name (the built-in robot).
    Embedded(Embedded),
}

/// The convex pieces of the mesh `filename`, scaled per axis (see [`LoadedPiece`]): taking
/// the vertices as they are spares the loader recomputing their hull.
pub fn load(filename: &str, scale: [f64; 3], files: MeshFiles) -> Result<Vec<LoadedPiece>, String> {
    if scale.iter().any(|s| !s.is_finite() || *s <= 0.0) {
        return Err(format!(
            "mesh `{filename}`: scale {scale:?} must be finite and > 0"
        ));
    }
    let scaled = |p: &[[f64; 3]]| -> Vec<Vector> {
        p.iter()
            .map(|v| Vector::new(v[0] * scale[0], v[1] * scale[1], v[2] * scale[2]))
            .collect()
    };
    // A positive scale keeps a hull's vertices its vertices, in their order.
    Ok(match files {
        MeshFiles::Embedded(table) => table
            .iter()
            .find(|(name, _)| *name == filename)
            .ok_or_else(|| {
                format!(
                    "the built-in robot has no pieces embedded for mesh `{filename}`; load the \
                     robot from its files (--robot) to read meshes"
                )
            })?
            .1
            .iter()
            .map(|(as_is, points)| (scaled(points), as_is.then(Vec::new)))
            .collect(),
        // A user's faces are checked: no hash covers them.
        MeshFiles::Folder(base) => from_disk(filename, base)?
            .into_iter()
            .map(|p| {
                let as_is = bounds_convexly(&p.points, &p.faces);
                (scaled(&p.points), as_is.then_some(p.faces))
            })
            .collect(),
    })
}

/// Whether `faces` close a surface around some volume, each edge once in each direction, with
/// every vertex on or behind every face's plane (outward by the winding): then the vertices
/// are taken as their hull's. Faces from a user's folder are checked so, since no hash covers
/// them; the embedded ones are tested to be their vertices' hulls.
fn bounds_convexly(points: &[[f64; 3]], faces: &[[u32; 3]]) -> bool {
    if faces.len() < 4 {
        return false;
    }
    let mut edges: Vec<(u32, u32)> = faces
        .iter()
        .flat_map(|f| [(f[0], f[1]), (f[1], f[2]), (f[2], f[0])])
        .collect();
    edges.sort_unstable();
    let once = edges.windows(2).all(|w| w[0] != w[1]);
    if !once
        || edges
            .iter()
            .any(|&(a, b)| edges.binary_search(&(b, a)).is_err())
    {
        return false;
    }
    let v: Vec<Vector> = points
        .iter()
        .map(|p| Vector::new(p[0], p[1], p[2]))
        .collect();
    let scale = v.iter().fold(1.0f64, |m, p| m.max(p.abs().max_element()));
    let (lo, hi) = v
        .iter()
        .fold((v[0], v[0]), |(l, h), p| (l.min(*p), h.max(*p)));
    let span = (hi - lo).max_element();
    faces.iter().all(|f| {
        let [a, b, c] = f.map(|i| v[i as usize]);
        let n = (b - a).cross(c - a);
        let tolerance = 1e-9 * n.length() * scale;
        tolerance > 0.0 && v.iter().all(|&p| n.dot(p - a) <= tolerance)
    }) && volume(&v, faces) > 1e-9 * span * span * span
}

/// Six times the volume a closed surface encloses (positive when its faces wind outward),
/// taken about its first vertex, so that a piece far from the origin keeps its digits.
fn volume(v: &[Vector], faces: &[[u32; 3]]) -> f64 {
    faces
        .iter()
        .map(|f| {
            let [a, b, c] = f.map(|i| v[i as usize] - v[0]);
            a.dot(b.cross(c))
        })
        .sum()
}

/// The pieces of a mesh on disk: its pieces file when there is one (and it is of these bytes),
/// else decomposed now.
fn from_disk(filename: &str, base: &Path) -> Result<Vec<PieceHull>, String> {
    let path = resolve(filename, base)?;
    let shown = path.display();
    let bytes = read_capped(&path).map_err(|e| format!("mesh `{shown}`: {e}"))?;
    let hash = fnv1a64(&bytes);
    let pieces_path = pieces_path(&path);
    if pieces_path.exists() {
        let shown_p = pieces_path.display();
        let text = read_capped(&pieces_path).map_err(|e| format!("pieces `{shown_p}`: {e}"))?;
        let text = String::from_utf8(text).map_err(|_| format!("pieces `{shown_p}`: not UTF-8"))?;
        let (h, pieces) = parse_pieces(&text).map_err(|e| format!("pieces `{shown_p}`: {e}"))?;
        if h != hash {
            return Err(format!(
                "pieces `{shown_p}` were made from another version of `{shown}` (hash \
                 {h:016x}, the mesh's is {hash:016x}); regenerate them with `cargo run \
                 --release --example mesh_pieces -- FOLDER`"
            ));
        }
        return Ok(pieces);
    }
    let (vertices, triangles) =
        read_mesh(&bytes, &path).map_err(|e| format!("mesh `{shown}`: {e}"))?;
    if pieces::Solid::new(&vertices, &triangles).is_err() {
        // An open surface has no inside to stay near at load: its one hull contains it (the
        // generator, `mesh_pieces`, caps its openings instead).
        return Ok(vec![PieceHull {
            points: vertices,
            faces: Vec::new(),
        }]);
    }
    log::warn!(
        "mesh `{shown}` has no pieces file (`{}`): decomposing it into convex pieces now, which \
         can take minutes at every run; `cargo run --release --example mesh_pieces -- FOLDER` \
         writes them once",
        pieces_path.display()
    );
    let pieces = pieces::decompose(&vertices, &triangles, pieces::TOLERANCE)
        .map_err(|e| format!("mesh `{shown}`: {e}"))?;
    Ok(pieces
        .into_iter()
        .map(|p| PieceHull {
            points: p.points,
            faces: Vec::new(),
        })
        .collect())
}

/// The bytes of `path`, if it is a regular file of at most [`MAX_MESH_BYTES`].
pub fn read_capped(path: &Path) -> Result<Vec<u8>, String> {
    let meta = std::fs::metadata(path).map_err(|e| e.to_string())?;
    if !meta.is_file() {
        return Err("not a regular file (a folder, device or FIFO is not read)".into());
    }
    let too_big = || {
        format!(
            "larger than the {} MiB a mesh may have",
            MAX_MESH_BYTES >> 20
        )
    };
    if meta.len() > MAX_MESH_BYTES {
        return Err(too_big());
    }
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    crate::input::note_read(path);
    std::fs::File::open(path)
        .and_then(|f| f.take(MAX_MESH_BYTES + 1).read_to_end(&mut bytes))
        .map_err(|e| e.to_string())?;
    if bytes.len() as u64 > MAX_MESH_BYTES {
        return Err(too_big());
    }
    Ok(bytes)
}

fn resolve(filename: &str, base: &Path) -> Result<PathBuf, String> {
    if filename.starts_with("package://") {
        return Err(format!(
            "mesh `{filename}`: package:// paths need a ROS workspace; give a path relative to \
             the URDF or a file:// URI"
        ));
    }
    let f = filename.strip_prefix("file://").unwrap_or(filename);
    let p = Path::new(f);
    Ok(if p.is_absolute() {
        p.to_path_buf()
    } else {
        base.join(p)
    })
}

/// Vertices and triangles of a Collada, STL (binary or ASCII) or OBJ mesh, all its parts
/// together, in the file's units and frame (as ROS tools read them: Collada's `up_axis` is not
/// applied, its `unit` and node transforms are).
pub fn read_mesh(bytes: &[u8], path: &Path) -> Result<Triangles, String> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    if !matches!(ext.as_str(), "dae" | "stl" | "obj") {
        return Err(
            "only Collada (.dae), STL and OBJ meshes are read; convert it, or bound the link \
             with a box, cylinder, sphere or capsule"
                .into(),
        );
    }
    let scene = mesh_loader::Loader::default()
        .load_from_slice(bytes, path)
        .map_err(|e| e.to_string())?;
    let (mut vertices, mut triangles) = (Vec::new(), Vec::new());
    for m in &scene.meshes {
        let offset = vertices.len() as u32;
        vertices.extend(m.vertices.iter().map(|v| v.map(f64::from)));
        for f in &m.faces {
            if f.iter().any(|&i| i as usize >= m.vertices.len()) {
                return Err(format!(
                    "part `{}`: a face names a vertex it does not have",
                    m.name
                ));
            }
            triangles.push(f.map(|i| i + offset));
        }
    }
    if triangles.is_empty() {
        return Err("no triangles".into());
    }
    if vertices.iter().flatten().any(|x| !x.is_finite()) {
        return Err("a vertex is not finite".into());
    }
    Ok((vertices, triangles))
}

/// FNV-1a, 64 bits: ties a pieces file to the bytes of its mesh.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// A pieces file: the mesh's hash, then one OBJ object per piece (`o`, its hull's `v`ertices
/// and `f`aces, triangles). Only `# fnv1a64`, `o`, `v` and `f` lines are read back: the faces
/// show that the vertices are their hull's, so the loader need not recompute it (the exact
/// queries use only the vertices).
pub fn write_pieces(mesh_name: &str, hash: u64, tolerance: f64, pieces: &[Piece]) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "# Convex pieces of `{mesh_name}` for pwm-plan's collision check: each object is one\n\
         # piece, the hull of its vertices; together they contain the mesh, and every point of a\n\
         # piece is within the tolerance of it. Made by `cargo run --release --example\n\
         # mesh_pieces`; do not edit (loading checks the hash of the mesh they were made from).\n\
         # fnv1a64 {hash:016x}\n# tolerance {tolerance}"
    );
    let mut base = 1;
    for (k, p) in pieces.iter().enumerate() {
        let _ = writeln!(
            out,
            "# piece {k}: {} vertices, within {:.3} mm of the mesh (certified; {:.3} mm found)\n\
             o piece_{k}",
            p.points.len(),
            p.bound * 1e3,
            p.found * 1e3
        );
        let vertices = pieces::hull_of(&p.points).points().to_vec();
        let faces = faces_of(&vertices).unwrap_or_default();
        write_object(&mut out, &vertices, &faces, base);
        base += vertices.len();
    }
    out
}

/// The triangles parry's quickhull gives the hull of `vertices` (those its `ConvexPolyhedron`
/// is built on), if it gives back the vertices as they are, in their order: a hull's vertices,
/// taken again, nearly always come back so; when not, the piece is written without faces and
/// its hull built at load, as it would be.
pub fn faces_of(vertices: &[Vector]) -> Option<Vec<[u32; 3]>> {
    let bits = |p: &[Vector]| -> Vec<[u64; 3]> {
        p.iter().map(|v| v.to_array().map(f64::to_bits)).collect()
    };
    let (again, faces) = try_convex_hull(vertices).ok()?;
    (bits(&again) == bits(vertices)).then_some(faces)
}

/// An object's `v` and `f` lines, its first vertex numbered `base` (OBJ counts from 1).
fn write_object(out: &mut String, vertices: &[Vector], faces: &[[u32; 3]], base: usize) {
    for v in vertices {
        let _ = writeln!(out, "v {} {} {}", v.x, v.y, v.z);
    }
    let b = base as u32;
    for f in faces {
        let _ = writeln!(out, "f {} {} {}", f[0] + b, f[1] + b, f[2] + b);
    }
}

/// A pieces file with each object's faces regenerated from its vertices ([`faces_of`]), every
/// other line as it was: a file the generator wrote comes back byte for byte.
pub fn refresh_faces(text: &str) -> Result<String, String> {
    let (_, pieces) = parse_pieces(text)?;
    let mut out = String::with_capacity(text.len());
    let (mut k, mut base, mut in_object) = (0usize, 1usize, false);
    let close = |out: &mut String, k: &mut usize, base: &mut usize| {
        let points: Vec<Vector> = pieces[*k].points.iter().map(|v| Vector::from(*v)).collect();
        write_object(out, &points, &faces_of(&points).unwrap_or_default(), *base);
        *base += points.len();
        *k += 1;
    };
    for line in text.lines() {
        let tag = line.split_whitespace().next();
        if matches!(tag, Some("v" | "f")) {
            in_object = true;
            continue;
        }
        if in_object {
            close(&mut out, &mut k, &mut base);
            in_object = false;
        }
        out.push_str(line);
        out.push('\n');
    }
    if in_object {
        close(&mut out, &mut k, &mut base);
    }
    Ok(out)
}

#[cfg(test)]
#[path = "mesh_tests.rs"]
mod tests;
