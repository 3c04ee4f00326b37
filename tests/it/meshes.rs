//! The collision geometry against the real meshes: the shipped convex pieces are of the shipped
//! meshes, contain them and stay within the stated tolerance of them; the checker's pair
//! clearances are within that tolerance below, and never above, the distance between the full
//! meshes, computed here by parry on the triangle meshes themselves; the paper plan's self and
//! arm–base minima agree with the meshes'; a mesh path that is not a regular file is refused.

use super::common;

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use nalgebra::Isometry3;
use parry3d_f64::math::{Pose, Vector};
use parry3d_f64::query::{self, PointQuery};
use parry3d_f64::shape::{ConvexPolyhedron, Shape, TriMesh};
use pwm_plan::check::collision::{Config, pair_distances};
use pwm_plan::geometry::convert::iso_to_pose;
use pwm_plan::kinematics::{BasePose, Joints, base_transform};
use pwm_plan::robot::{ClearanceClass, PartShape, Robot, Shapes, mesh, pieces};

const ROBOTS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/robots");

/// The shipped meshes (not their pieces files).
fn meshes() -> Vec<PathBuf> {
    let mut out: Vec<PathBuf> = std::fs::read_dir(format!("{ROBOTS}/meshes"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            let ext = p.extension().map(|e| e.to_string_lossy().to_string());
            matches!(ext.as_deref(), Some("dae" | "stl"))
        })
        .collect();
    out.sort();
    out
}

fn read(path: &Path) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let bytes = std::fs::read(path).unwrap();
    mesh::read_mesh(&bytes, path).unwrap()
}

#[test]
fn shipped_pieces_are_of_the_shipped_meshes_contain_them_and_stay_within_the_tolerance() {
    assert_eq!(meshes().len(), 8);
    let mut worst = 0.0f64;
    for path in meshes() {
        let name = path.display();
        let bytes = std::fs::read(&path).unwrap();
        let text = std::fs::read_to_string(mesh::pieces_path(&path)).unwrap();
        let (hash, shipped) = mesh::parse_pieces(&text).unwrap();
        let tolerance = tolerance_of(&text);
        assert!(tolerance <= 0.003, "{name}: tolerance {tolerance}");
        // Few enough that a pair's exact query stays a handful of convex pairs (the part
        // pairs are culled by their bounding spheres): J4's fork and the arm base take 55-58.
        assert!(shipped.len() <= 64, "{name}: {} pieces", shipped.len());
        assert_eq!(
            hash,
            mesh::fnv1a64(&bytes),
            "{name}: pieces of another mesh"
        );
        let (vertices, triangles) = read(&path);
        let hulls: Vec<_> = shipped.iter().map(|p| pieces::hull_of(&p.points)).collect();
        // Every vertex of the mesh is in a piece (the pieces contain the surface, hence, by the
        // argument of `robot::pieces`, the solid).
        for v in &vertices {
            let inside = hulls
                .iter()
                .map(|h| h.distance_to_local_point(Vector::from(*v), true))
                .fold(f64::INFINITY, f64::min);
            assert!(
                inside <= 1e-9,
                "{name}: vertex {v:?} {inside} m outside the pieces"
            );
        }
        // Points spread over every piece's surface are within the tolerance of the mesh's
        // solid: measured here by parry's distance to the triangles and the winding number for
        // inside, on the mesh with its openings capped (J5's flange seat, the arm base's
        // ports), as the pieces are made and certified: the caps close the link's solid.
        let (cv, ct) = pieces::close(&vertices, &triangles).unwrap();
        let surface =
            TriMesh::new(cv.iter().map(|p| Vector::from(*p)).collect(), ct.clone()).unwrap();
        let mut next = lcg(0xd15);
        for (k, h) in hulls.iter().enumerate() {
            let (hv, hf) = h.to_trimesh();
            for f in &hf {
                let [a, b, c] = f.map(|i| hv[i as usize]);
                let area = (b - a).cross(c - a).length() * 0.5;
                // About one point per 4 mm² of the piece's surface, and its corners.
                let n = 3 + (area / 4e-6) as usize;
                for i in 0..n {
                    let (mut u, mut w) = if i < 3 {
                        ([1.0, 0.0, 0.0][i], [0.0, 1.0, 0.0][i])
                    } else {
                        (next(), next())
                    };
                    if u + w > 1.0 {
                        (u, w) = (1.0 - u, 1.0 - w);
                    }
                    let p = a + (b - a) * u + (c - a) * w;
                    let d = surface.distance_to_local_point(p, false);
                    if d > 1e-4 && winding(&cv, &ct, p).abs() < 0.5 {
                        worst = worst.max(d);
                        assert!(d <= tolerance, "{name} piece {k}: {p:?} is {d} m out");
                    }
                }
            }
        }
    }
    println!("largest distance of a piece's point outside the meshes: {worst} m");
}

/// The shipped faces are the hull of the shipped vertices, regenerated from them here
/// (`mesh::refresh_faces`, as `cargo run --release --example mesh_pieces` does: the file comes
/// back byte for byte), a closed surface parry builds its polyhedron on; and the built-in
/// robot, which takes each piece's vertices as embedded (`build.rs`) instead of a new hull at
/// every start, has the very vertices a hull of each piece's gives, in order, to the bit: the
/// queries, which take their support points from the vertices in order, measure what they
/// measured on hulls built at load.
#[test]
fn shipped_faces_are_the_hulls_and_the_built_in_pieces_are_their_vertices_to_the_bit() {
    let bits = |p: &[Vector]| -> Vec<[u64; 3]> {
        p.iter()
            .map(|v| [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()])
            .collect()
    };
    let mut count = 0;
    for path in meshes() {
        let text = std::fs::read_to_string(mesh::pieces_path(&path)).unwrap();
        let regenerated = mesh::refresh_faces(&text).unwrap();
        assert!(
            regenerated == text,
            "{}: faces not regenerated",
            path.display()
        );
        let (_, shipped) = mesh::parse_pieces(&text).unwrap();
        for (k, p) in shipped.iter().enumerate() {
            let points: Vec<Vector> = p.points.iter().map(|v| Vector::from(*v)).collect();
            let built = ConvexPolyhedron::from_convex_mesh(points.clone(), &p.faces);
            assert!(built.is_some(), "{} piece {k}: faces", path.display());
            count += 1;
        }
    }
    assert!(count > 200, "{count} pieces");
    let robot = on_meshes();
    let mut parts = 0;
    for body in &robot.collision.bodies {
        for part in &body.parts {
            let PartShape::Piece(piece) = &part.shape else {
                continue;
            };
            let built = piece.points();
            let hull = ConvexPolyhedron::from_convex_hull(built).unwrap();
            assert_eq!(bits(hull.points()), bits(built), "{}", body.name);
            parts += 1;
        }
    }
    assert_eq!(parts, count);
}

/// The built-in robot's pieces, embedded by `build.rs`, are those its files give when loaded
/// from `robots/`: each body's parts, vertex for vertex to the bit, with the same bounds.
#[test]
fn the_embedded_pieces_are_the_files_loaded_from_the_folder() {
    let embedded = on_meshes();
    let loaded = Robot::from_file(Path::new(&format!("{ROBOTS}/ridgeback_vs087.toml"))).unwrap();
    let bits = |v: &Vector| [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()];
    let (a, b) = (&embedded.collision.bodies, &loaded.collision.bodies);
    assert_eq!(a.len(), b.len());
    let mut pieces = 0;
    for (x, y) in a.iter().zip(b) {
        assert_eq!(x.name, y.name);
        assert_eq!(x.parts.len(), y.parts.len(), "{}", x.name);
        for (p, q) in x.parts.iter().zip(&y.parts) {
            assert_eq!(bits(&p.sphere.0), bits(&q.sphere.0), "{}", x.name);
            assert_eq!(p.sphere.1.to_bits(), q.sphere.1.to_bits(), "{}", x.name);
            if let (PartShape::Piece(h), PartShape::Piece(k)) = (&p.shape, &q.shape) {
                let points = |h: &pwm_plan::robot::hull::Hull| -> Vec<[u64; 3]> {
                    h.points().iter().map(bits).collect()
                };
                assert_eq!(points(h), points(k), "{}", x.name);
                pieces += 1;
            }
        }
    }
    assert!(pieces > 200, "{pieces} pieces");
}

/// The winding number of a closed surface about `p`: about 1 inside, 0 outside.
fn winding(vertices: &[[f64; 3]], triangles: &[[u32; 3]], p: Vector) -> f64 {
    let total: f64 = triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| Vector::from(vertices[i as usize]) - p);
            let (la, lb, lc) = (a.length(), b.length(), c.length());
            let num = a.dot(b.cross(c));
            let den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
            2.0 * num.atan2(den)
        })
        .sum();
    total / (4.0 * std::f64::consts::PI)
}

/// The tolerance a pieces file states (`# tolerance T`, m).
fn tolerance_of(text: &str) -> f64 {
    text.lines()
        .find_map(|l| l.strip_prefix("# tolerance ")?.trim().parse().ok())
        .expect("a `# tolerance` line")
}

/// The largest tolerance of the shipped pieces files.
fn worst_tolerance() -> f64 {
    meshes()
        .iter()
        .map(|p| tolerance_of(&std::fs::read_to_string(mesh::pieces_path(p)).unwrap()))
        .fold(0.0, f64::max)
}

/// The built-in robot on its meshes.
fn on_meshes() -> Robot {
    Robot::builtin_with(Shapes::Meshes).unwrap()
}

/// The real geometry of each body of the built-in robot in its frame: the full mesh of the
/// link's `<collision name="mesh">`, as read (`raw`) and with its openings capped (`capped`,
/// the solid the pieces are certified against), or the body's own primitive (the nozzle).
struct Real {
    raw: Vec<(Box<dyn Shape>, Pose)>,
    capped: Vec<(Box<dyn Shape>, Pose)>,
}

impl Real {
    fn new(robot: &Robot) -> Real {
        let urdf = urdf_rs::read_file(format!("{ROBOTS}/ridgeback_vs087.urdf")).unwrap();
        let mut files = HashMap::new();
        for l in &urdf.links {
            for c in &l.collision {
                if let (Some("mesh"), urdf_rs::Geometry::Mesh { filename, .. }) =
                    (c.name.as_deref(), &c.geometry)
                {
                    files.insert(l.name.clone(), format!("{ROBOTS}/{filename}"));
                }
            }
        }
        let shapes = |cap: bool| -> Vec<(Box<dyn Shape>, Pose)> {
            let trimesh = |(v, t): (Vec<[f64; 3]>, Vec<[u32; 3]>)| -> Box<dyn Shape> {
                let v = v.into_iter().map(Vector::from).collect();
                Box::new(TriMesh::new(v, t).unwrap())
            };
            robot
                .collision
                .bodies
                .iter()
                .map(|b| match files.get(&b.name) {
                    Some(f) => {
                        let (v, t) = read(Path::new(f));
                        let mesh = if cap {
                            pieces::close(&v, &t).unwrap()
                        } else {
                            (v, t)
                        };
                        (trimesh(mesh), Pose::IDENTITY)
                    }
                    None => (b.shape.clone_dyn(), b.local),
                })
                .collect()
        };
        Real {
            raw: shapes(false),
            capped: shapes(true),
        }
    }

    /// The distance between bodies `a` and `b` at `cfg`, on the meshes as read.
    fn distance(&self, robot: &Robot, cfg: &Config, a: usize, b: usize) -> f64 {
        Self::between(&self.raw, robot, cfg, a, b)
    }

    /// The distance between bodies `a` and `b` at `cfg`, on the capped meshes.
    fn capped_distance(&self, robot: &Robot, cfg: &Config, a: usize, b: usize) -> f64 {
        Self::between(&self.capped, robot, cfg, a, b)
    }

    fn between(
        shapes: &[(Box<dyn Shape>, Pose)],
        robot: &Robot,
        cfg: &Config,
        a: usize,
        b: usize,
    ) -> f64 {
        let base = base_transform(&cfg.base, robot.base.link_height);
        let lf = robot.arm.link_frames(&cfg.arm);
        let frame = |f: usize| -> Isometry3<f64> { if f == 0 { base } else { base * lf[f - 1] } };
        let body = |i: usize| {
            let f = iso_to_pose(&frame(robot.collision.bodies[i].frame));
            (f * shapes[i].1, shapes[i].0.as_ref())
        };
        let ((pa, sa), (pb, sb)) = (body(a), body(b));
        query::distance(&pa, sa, &pb, sb).unwrap().distance
    }
}

/// How far parry's GJK distance may stop above the true one, m.
const GJK: f64 = 5e-6;

/// A fixed pseudo-random sequence in [0, 1).
fn lcg(seed: u64) -> impl FnMut() -> f64 {
    let mut s = seed;
    move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[test]
fn pair_clearances_are_within_the_tolerance_below_the_real_meshes() {
    let robot = on_meshes();
    let real = Real::new(&robot);
    let limits: Vec<(f64, f64)> = common::joint_limits()[3..]
        .iter()
        .map(|(_, lo, hi)| (*lo, *hi))
        .collect();
    let tolerance = worst_tolerance();
    let mut next = lcg(0x5eed);
    let (mut near, mut checked) = (0, 0);
    let mut capped_nearer = 0.0f64;
    for k in 0..60 {
        // Half the configurations spread over the joint ranges, half near the printing pose
        // with the wrist bent far (where the flange and nozzle pass the fork).
        let arm = Joints::from_fn(|j, _| {
            let (lo, hi) = limits[j];
            if k % 2 == 0 {
                lo + (hi - lo) * next()
            } else {
                let print = [0.0, 0.3, 1.6, 0.0, 1.2, 0.0][j];
                (print + (next() - 0.5) * [2.0, 1.0, 1.0, 3.0, 1.8, 3.0][j]).clamp(lo, hi)
            }
        });
        let cfg = Config {
            base: BasePose {
                x: 0.0,
                y: 0.0,
                theta: 0.0,
            },
            arm,
        };
        let d = pair_distances(
            &robot.collision,
            &robot.arm,
            robot.base.link_height,
            &cfg,
            1.0,
        );
        for (p, &reported) in robot.collision.pairs.iter().zip(&d) {
            // Never above the meshes as read; within the tolerance below the capped ones,
            // whose caps the pieces hold (the caps only bring the meshes nearer).
            // Within GJK's error: parry's distance to a cylinder (the nozzle) stops up to a
            // few µm above it (docs/collision.md); a pair of the nozzle read 1.5 nm above.
            let raw = real.distance(&robot, &cfg, p.a, p.b);
            // Infinite: farther than the 1 m asked (checked below).
            assert!(
                reported.is_infinite() || reported <= raw + GJK,
                "{k}: reported {reported} above the meshes' {raw}"
            );
            let true_d = real.capped_distance(&robot, &cfg, p.a, p.b);
            capped_nearer = capped_nearer.max(raw - true_d);
            let names = (
                &robot.collision.bodies[p.a].name,
                &robot.collision.bodies[p.b].name,
            );
            checked += 1;
            assert!(
                reported.is_infinite() || reported <= true_d + GJK,
                "{k} {names:?}: reported {reported} above the meshes' {true_d}"
            );
            // Pieces that meet (reported ≤ 0) are a clearance of zero or less, refused
            // whatever the mesh says; parry's distance between the triangle meshes is between
            // their surfaces, so a link inside the other's solid (random poses fold the wrist
            // into the chassis: J5 120 mm deep, 4.4 mm from its surface) reads as clear there.
            if true_d > 0.0 && reported > 0.0 && reported.is_finite() {
                near += usize::from(true_d < 0.03);
                assert!(
                    reported >= true_d - tolerance - 1e-9,
                    "{k} {names:?}: reported {reported}, meshes {true_d}"
                );
            } else if reported.is_infinite() {
                assert!(true_d >= 1.0 - tolerance, "{k} {names:?}: {true_d}");
            }
        }
    }
    assert!(
        checked > 500 && near > 20,
        "{checked} pairs, {near} within 30 mm"
    );
    println!("the caps bring a pair at most {capped_nearer} m nearer");
}

#[test]
fn the_paper_plan_reports_the_meshes_self_and_arm_base_clearances_within_5_mm() {
    let s = common::Scratch::new();
    let specimen = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/paper-specimen.svg");
    let (csv, report) = common::plan_ok(&s, &specimen, &["--layers", "10"]);
    let robot = on_meshes();
    let real = Real::new(&robot);
    let col = |n: &str| csv.col(n).to_vec();
    let (bx, by, bt) = (col("base_x"), col("base_y"), col("base_theta"));
    let q: Vec<Vec<f64>> = (1..=6).map(|j| col(&format!("joint_{j}"))).collect();
    let cfg = |i: usize| Config {
        base: BasePose {
            x: bx[i],
            y: by[i],
            theta: bt[i],
        },
        arm: Joints::from_fn(|j, _| q[j][i]),
    };
    for (class, key) in [
        (ClearanceClass::SelfCollision, "self"),
        (ClearanceClass::ArmBase, "arm_base"),
    ] {
        let extreme = &report["plan"]["clearances"][key];
        let reported = extreme["value"].as_f64().unwrap();
        let at = extreme["sample"].as_u64().unwrap() as usize;
        let pairs: Vec<_> = robot
            .collision
            .pairs
            .iter()
            .filter(|p| p.class == class)
            .collect();
        let mesh_min = |i: usize| {
            pairs
                .iter()
                .map(|p| real.distance(&robot, &cfg(i), p.a, p.b))
                .fold(f64::INFINITY, f64::min)
        };
        let here = mesh_min(at);
        assert!(
            reported <= here + 1e-9,
            "{key}: reported {reported} above the meshes' {here}"
        );
        let mut least = here;
        for i in (0..csv.len()).step_by(97) {
            least = least.min(mesh_min(i));
        }
        assert!(
            (reported - least).abs() <= 0.005,
            "{key}: reported {reported}, meshes {least} (at the reported sample {here})"
        );
    }
}

/// A copy of the shipped robot folder in a scratch folder, but its URDF (returned).
fn robot_copy(s: &common::Scratch) -> String {
    std::fs::create_dir(s.path("meshes")).unwrap();
    for f in std::fs::read_dir(format!("{ROBOTS}/meshes")).unwrap() {
        let f = f.unwrap().path();
        std::fs::copy(&f, s.path("meshes").join(f.file_name().unwrap())).unwrap();
    }
    std::fs::copy(
        format!("{ROBOTS}/ridgeback_vs087.collision.toml"),
        s.path("ridgeback_vs087.collision.toml"),
    )
    .unwrap();
    // The robot file as shipped: on its meshes.
    let toml = std::fs::read_to_string(format!("{ROBOTS}/ridgeback_vs087.toml")).unwrap();
    assert!(toml.contains("\nshapes = \"meshes\""));
    s.write("ridgeback_vs087.toml", &toml);
    std::fs::read_to_string(format!("{ROBOTS}/ridgeback_vs087.urdf")).unwrap()
}

/// A mesh without its pieces file is decomposed at load, which can take minutes: the user is
/// told before, unless `--quiet`.
#[test]
fn a_mesh_without_its_pieces_file_is_decomposed_with_a_warning() {
    let s = common::Scratch::new();
    let urdf = robot_copy(&s);
    // The arm's base as a closed cube of its size, which has no pieces file and decomposes
    // at once (the shipped meshes take seconds to minutes).
    let corner = |k: usize| [0, 1, 2].map(|a| if k >> a & 1 == 1 { 0.08 } else { -0.08 });
    let mut stl = String::from("solid cube\n");
    for (a, b, c) in [
        (0, 2, 3),
        (0, 3, 1),
        (4, 5, 7),
        (4, 7, 6),
        (0, 1, 5),
        (0, 5, 4),
        (2, 6, 7),
        (2, 7, 3),
        (0, 4, 6),
        (0, 6, 2),
        (1, 3, 7),
        (1, 7, 5),
    ] {
        stl.push_str("facet normal 0 0 0\nouter loop\n");
        for k in [a, b, c] {
            let [x, y, z] = corner(k);
            stl.push_str(&format!("vertex {x} {y} {z}\n"));
        }
        stl.push_str("endloop\nendfacet\n");
    }
    s.write("meshes/cube.stl", &(stl + "endsolid cube\n"));
    let cubed = urdf.replacen("meshes/base_link.dae", "meshes/cube.stl", 1);
    assert_ne!(cubed, urdf);
    s.write("ridgeback_vs087.urdf", &cubed);
    let specimen = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/circle.svg");
    let check = |quiet: bool| {
        let mut cmd = common::pwm_plan(s.dir.path());
        cmd.arg("check").arg(&specimen).args([
            "--layers",
            "1",
            "--no-hints",
            "--robot",
            "ridgeback_vs087.toml",
        ]);
        if quiet {
            cmd.arg("-q");
        }
        let out = cmd.output().unwrap();
        assert!(out.status.success(), "{out:?}");
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    let err = check(false);
    assert!(
        err.starts_with("warning: mesh `")
            && err.contains("cube.stl` has no pieces file")
            && err.contains("cube.pieces.obj")
            && err.lines().count() == 1,
        "{err}"
    );
    assert_eq!(check(true), "");
}

#[test]
fn a_mesh_that_is_not_a_regular_file_is_a_robot_file_error() {
    let s = common::Scratch::new();
    let urdf = robot_copy(&s);
    let fifo = s.path("fifo.stl");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status();
    let mut cases = vec![("/dev/zero".to_string(), "not a regular file")];
    if made.is_ok_and(|m| m.success()) {
        cases.push((fifo.display().to_string(), "not a regular file"));
    }
    for (target, expect) in cases {
        // The first mesh the robot reads: the chassis's.
        let first = "meshes/ridgeback_body-collision.stl";
        let bad = urdf.replacen(first, &format!("file://{target}"), 1);
        assert_ne!(bad, urdf);
        s.write("ridgeback_vs087.urdf", &bad);
        let e = Robot::from_file(&s.path("ridgeback_vs087.toml")).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains(expect) && msg.contains(&target), "{msg}");
        let out = common::pwm_plan(s.dir.path())
            .args(["check", "x.svg", "--robot", "ridgeback_vs087.toml"])
            .output()
            .unwrap();
        assert_eq!(
            out.status.code(),
            Some(4),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}
