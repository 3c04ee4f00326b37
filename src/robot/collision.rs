//! The collision model: one [`Body`] per URDF `<collision>` element, attached to the frame that
//! moves it, and the list of body pairs to check, built from the allowed-pairs file.

use std::collections::HashMap;
use std::fmt;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use parry3d_f64::bounding_volume::Aabb;
use parry3d_f64::math::{Pose, Vector};
use parry3d_f64::shape::{Ball, Capsule, ConvexPolyhedron, Cuboid, Cylinder, SharedShape};
use serde::{Deserialize, Serialize};

use super::hull::Hull;
use super::mesh::{LoadedPiece, MeshFiles};
use super::{RobotError, TIP_LINK};
use crate::geometry::convert::{iso_to_pose, vec_to_point};
use crate::kinematics::Arm;

/// The pair classes the report keeps a minimum clearance for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ClearanceClass {
    /// Arm links against each other.
    #[serde(rename = "self")]
    SelfCollision,
    /// Arm links against the base and the mount.
    ArmBase,
    /// Arm links (the nozzle aside) against the printed specimen.
    ArmSpecimen,
    /// Base and mount against the printed specimen.
    BaseSpecimen,
    /// The nozzle against the printed layers, apart from the bead it is laying.
    NozzleLayer,
    /// Every body against the floor (z = 0).
    Floor,
}

impl ClearanceClass {
    /// All classes, in report order.
    pub const ALL: [ClearanceClass; 6] = [
        ClearanceClass::SelfCollision,
        ClearanceClass::ArmBase,
        ClearanceClass::ArmSpecimen,
        ClearanceClass::BaseSpecimen,
        ClearanceClass::NozzleLayer,
        ClearanceClass::Floor,
    ];

    /// Position in [`ClearanceClass::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }
}

impl fmt::Display for ClearanceClass {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            ClearanceClass::SelfCollision => "self",
            ClearanceClass::ArmBase => "arm–base",
            ClearanceClass::ArmSpecimen => "arm–specimen",
            ClearanceClass::BaseSpecimen => "base–specimen",
            ClearanceClass::NozzleLayer => "nozzle–layer",
            ClearanceClass::Floor => "floor",
        })
    }
}

/// Clearance thresholds (m) and the fresh-bead window. Defaults are the built-in robot file's,
/// with their reasons there (`[collision]` in `robots/ridgeback_vs087.toml`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CollisionParams {
    /// Arm link to arm link.
    pub self_clearance: f64,
    /// Arm link to base or mount.
    pub arm_base_clearance: f64,
    /// Arm link (nozzle aside) to the printed specimen.
    pub arm_specimen_clearance: f64,
    /// Base or mount to the printed specimen.
    pub base_specimen_clearance: f64,
    /// Nozzle to the layers below it.
    pub nozzle_layer_clearance: f64,
    /// Any body to the floor.
    pub floor_clearance: f64,
    /// Nozzle travel (m) behind the tip whose bead is the one being laid: it is not an
    /// obstacle yet.
    pub fresh_bead_length: f64,
}

impl Default for CollisionParams {
    fn default() -> Self {
        CollisionParams {
            self_clearance: 0.005,
            arm_base_clearance: 0.005,
            arm_specimen_clearance: 0.02,
            base_specimen_clearance: 0.03,
            nozzle_layer_clearance: 0.003,
            floor_clearance: 0.005,
            fresh_bead_length: 0.10,
        }
    }
}

impl CollisionParams {
    /// The threshold of a class.
    pub fn threshold(&self, class: ClearanceClass) -> f64 {
        match class {
            ClearanceClass::SelfCollision => self.self_clearance,
            ClearanceClass::ArmBase => self.arm_base_clearance,
            ClearanceClass::ArmSpecimen => self.arm_specimen_clearance,
            ClearanceClass::BaseSpecimen => self.base_specimen_clearance,
            ClearanceClass::NozzleLayer => self.nozzle_layer_clearance,
            ClearanceClass::Floor => self.floor_clearance,
        }
    }

    /// Every field with its dotted name, for range checks.
    pub fn fields(&self) -> [(&'static str, f64); 7] {
        [
            ("collision.self_clearance", self.self_clearance),
            ("collision.arm_base_clearance", self.arm_base_clearance),
            (
                "collision.arm_specimen_clearance",
                self.arm_specimen_clearance,
            ),
            (
                "collision.base_specimen_clearance",
                self.base_specimen_clearance,
            ),
            (
                "collision.nozzle_layer_clearance",
                self.nozzle_layer_clearance,
            ),
            ("collision.floor_clearance", self.floor_clearance),
            ("collision.fresh_bead_length", self.fresh_bead_length),
        ]
    }
}

/// Which `<collision>` elements of the URDF make the bodies: a `<collision name="box">` is used
/// only with [`Shapes::Boxes`], a `<collision name="mesh">` only with [`Shapes::Meshes`], any
/// other with both. The built-in URDF has both for every arm link and the chassis.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Shapes {
    /// The real meshes, as convex pieces within a stated distance of them.
    #[default]
    Meshes,
    /// A bounding box per link: cheaper, looser (kept for speed comparisons).
    Boxes,
}

impl Shapes {
    /// Whether a `<collision>` element of this name is used.
    fn uses(self, name: Option<&str>) -> bool {
        !matches!(
            (self, name),
            (Shapes::Meshes, Some("box")) | (Shapes::Boxes, Some("mesh"))
        )
    }
}

/// One convex part of a body, in the frame of the body's bounding shape.
#[derive(Clone, Debug)]
pub struct Part {
    /// The part.
    pub shape: PartShape,
    /// Its bounding sphere: centre (in the bounding shape's frame) and radius.
    pub sphere: (Vector, f64),
}

/// What a part is: a primitive, or a mesh piece's vertices, which the exact queries need
/// alone (their support function): a piece's parry polyhedron is built only if a query asks
/// for it.
#[derive(Clone, Debug)]
pub enum PartShape {
    /// A box, cylinder, sphere or capsule.
    Primitive(SharedShape),
    /// A mesh piece: its hull's vertices.
    Piece(Hull),
}

impl Part {
    /// The part's box, in the bounding shape's frame.
    pub fn local_aabb(&self) -> Aabb {
        match &self.shape {
            PartShape::Primitive(s) => s.compute_local_aabb(),
            PartShape::Piece(h) => h.local_aabb(),
        }
    }
}

/// A node of a body's tree of parts: a bounding sphere and a box (both in the bounding shape's
/// frame) around one part or around two nodes. The exact queries prune a pair of nodes by the
/// larger of the gaps between their spheres and between their boxes (the pieces of an axis
/// split are boxes more than balls).
#[derive(Clone, Copy, Debug)]
pub struct Node {
    /// Sphere centre.
    pub centre: Vector,
    /// Sphere radius.
    pub radius: f64,
    /// Box centre.
    pub middle: Vector,
    /// Box half extents, along the frame's axes.
    pub half: Vector,
    /// The two children (indices into the tree), or `None` for a leaf.
    pub children: Option<(u32, u32)>,
    /// The part of a leaf (index into [`Body::parts`]).
    pub part: u32,
}

/// The tree of `parts` (root first): each node split at the median of its parts' centres
/// along the axis they spread most, so that a query visits the parts near the other body only.
fn part_tree(parts: &[Part]) -> Vec<Node> {
    fn build(parts: &[Part], mut idx: Vec<u32>, out: &mut Vec<Node>) -> u32 {
        let at = out.len() as u32;
        let sphere = |i: u32| parts[i as usize].sphere;
        if idx.len() == 1 {
            let (centre, radius) = sphere(idx[0]);
            let aabb = parts[idx[0] as usize].local_aabb();
            out.push(Node {
                centre,
                radius,
                middle: aabb.center(),
                half: aabb.half_extents(),
                children: None,
                part: idx[0],
            });
            return at;
        }
        let (lo, hi) = idx.iter().fold(
            (
                Vector::splat(f64::INFINITY),
                Vector::splat(f64::NEG_INFINITY),
            ),
            |(l, h), &i| (l.min(sphere(i).0), h.max(sphere(i).0)),
        );
        let spread = hi - lo;
        let axis = (0..3).fold(0, |b, k| if spread[k] > spread[b] { k } else { b });
        idx.sort_by(|&x, &y| {
            sphere(x).0[axis]
                .total_cmp(&sphere(y).0[axis])
                .then(x.cmp(&y))
        });
        let centre = (lo + hi) * 0.5;
        let radius = idx
            .iter()
            .map(|&i| (sphere(i).0 - centre).length() + sphere(i).1)
            .fold(0.0, f64::max);
        out.push(Node {
            centre,
            radius,
            middle: Vector::ZERO,
            half: Vector::ZERO,
            children: None,
            part: 0,
        });
        let right = idx.split_off(idx.len() / 2);
        let l = build(parts, idx, out);
        let r = build(parts, right, out);
        let (nl, nr) = (out[l as usize], out[r as usize]);
        let lo = (nl.middle - nl.half).min(nr.middle - nr.half);
        let hi = (nl.middle + nl.half).max(nr.middle + nr.half);
        let node = &mut out[at as usize];
        node.children = Some((l, r));
        node.middle = (lo + hi) * 0.5;
        node.half = (hi - lo) * 0.5;
        at
    }
    let mut out = Vec::with_capacity(2 * parts.len());
    build(parts, (0..parts.len() as u32).collect(), &mut out);
    out
}

/// Which moving frame carries a body: `base_link` (0), `arm_base_link` (1) or the child link of
/// arm joint `i` (`2 + i`, J1 … J6).
pub type FrameIndex = usize;

/// Number of frames a body can hang on.
pub const FRAMES: usize = 8;

/// What part of the robot a body belongs to; it decides the body's pair classes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    /// The base and the mount (frames 0 and 1): they never move relative to each other.
    Base,
    /// An arm link, J1 … J6.
    Arm,
    /// The nozzle: the body nearest to `nozzle_tip` up the chain. It is held to the layer
    /// clearance, not the arm–specimen one, because it must touch the bead it lays.
    Nozzle,
}

/// One convex collision shape on one frame.
#[derive(Clone, Debug)]
pub struct Body {
    /// `link` or `link[k]` when a link has several `<collision>` elements.
    pub name: String,
    /// The frame it moves with.
    pub frame: FrameIndex,
    /// Frame → shape pose, in parry's types (the shape's own axes).
    pub local: Pose,
    /// The shape (box, cylinder, sphere, capsule), convex, or for a mesh the box that bounds
    /// its pieces, centred on `local`: the checker's bounds are taken on it.
    pub shape: SharedShape,
    /// What the exact queries measure: the shape itself, or a mesh's convex pieces (which
    /// contain the mesh, see `robot::pieces`).
    pub parts: Vec<Part>,
    /// The tree of bounding spheres over `parts`, root first.
    pub tree: Vec<Node>,
    /// `shape` if it is a cylinder, looked up once: placing the bodies and the nozzle's
    /// queries write out a cylinder's AABB and distance, and ask at every sample.
    pub cylinder: Option<Cylinder>,
    /// Bounding sphere centre in the frame, and radius: a cheap lower bound on distances.
    pub sphere: (Vector3<f64>, f64),
    /// A bounding capsule in the frame: the ends of its segment (along the longest side of
    /// the shape's box) and its radius. It bounds a long body's distance from an axis much
    /// more tightly than the sphere (the nozzle: 0.028 m instead of 0.127 m).
    pub core: (Vector3<f64>, Vector3<f64>, f64),
    /// Upper bound on the distance of any point of the body from the base yaw axis (`[0]`) and
    /// from each arm joint axis (`[1 + j]`, zero for joints that do not move it), whatever the
    /// configuration. A joint step `Δq_j` moves no point of the body further than
    /// `|Δq_j|·reach[1 + j]`: the between-samples bound (see `docs/collision.md`).
    pub reach: [f64; 7],
    /// Its part of the robot.
    pub side: Side,
}

/// A body pair that is checked, and its class.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Pair {
    /// First body (index into [`CollisionModel::bodies`]), the one nearer the base.
    pub a: usize,
    /// Second body, on the same frame as `a` or further down the chain.
    pub b: usize,
    /// Its class.
    pub class: ClearanceClass,
    /// The arm joints `joints.0 .. joints.1` move `b` relative to `a`'s frame; the base and
    /// the joints before move both rigidly and leave their distance unchanged.
    pub joints: (usize, usize),
}

/// A pair of links that is not checked, with the reason (SRDF's `disable_collisions`).
#[derive(Clone, Debug, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AllowedPair {
    /// The two URDF link names.
    pub links: [String; 2],
    /// Why the pair may touch or can never come close.
    pub reason: String,
    /// Skipped only with these shapes (both when absent).
    #[serde(default)]
    pub shapes: Option<Shapes>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PairFile {
    #[serde(default)]
    allowed: Vec<AllowedPair>,
}

/// Parses an allowed-pairs file (`[[allowed]] links = ["a", "b"], reason = "…"`).
pub fn parse_allowed_pairs(text: &str, file: &str) -> Result<Vec<AllowedPair>, RobotError> {
    let parsed: PairFile = toml::from_str(text).map_err(|e| RobotError::Toml {
        file: file.to_owned(),
        message: e.to_string(),
    })?;
    for (i, p) in parsed.allowed.iter().enumerate() {
        if p.reason.trim().is_empty() {
            return Err(RobotError::Collision {
                file: file.to_owned(),
                field: format!("allowed[{i}].reason"),
                reason: "every allowed pair needs its reason".into(),
            });
        }
        if p.links[0] == p.links[1] {
            return Err(RobotError::Collision {
                file: file.to_owned(),
                field: format!("allowed[{i}].links"),
                reason: format!("`{}` is paired with itself", p.links[0]),
            });
        }
    }
    Ok(parsed.allowed)
}

/// The robot's collision bodies, the pairs to check and the thresholds.
#[derive(Clone, Debug)]
pub struct CollisionModel {
    /// Every body.
    pub bodies: Vec<Body>,
    /// The body pairs that are checked against each other.
    pub pairs: Vec<Pair>,
    /// The allowed pairs, as read (kept for the report and the docs).
    pub allowed: Vec<AllowedPair>,
    /// Thresholds and the fresh-bead window.
    pub params: CollisionParams,
    /// Each arm joint's axis (unit) in its child frame.
    pub axes: [Vector3<f64>; 6],
    /// When J1's axis is vertical (parallel to the base yaw axis): the horizontal distance
    /// between the two axes, m. The motion bound then composes the two rotations.
    pub yaw_j1: Option<f64>,
}

fn origin(p: &urdf_rs::Pose) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(p.xyz[0], p.xyz[1], p.xyz[2]),
        UnitQuaternion::from_euler_angles(p.rpy[0], p.rpy[1], p.rpy[2]),
    )
}

impl CollisionModel {
    /// Builds the model from the URDF's `<collision>` elements.
    ///
    /// Over 100 lines: it reads as the steps of one build (frames and chain lengths, each
    /// body with its motion bounds, the allowed pairs, the pairs and their classes); splitting
    /// it along those steps is left for the architecture issue (20).
    ///
    /// `frame_links` names the links of the eight frames (`base_link`, `arm_base_link`,
    /// J1 … J6); a body on any other link is carried to its frame through fixed joints.
    /// `shapes` picks the `<collision>` elements, `files` finds the meshes; `urdf_file` and
    /// `pairs_file` name the files in errors.
    pub fn build(
        urdf: &urdf_rs::Robot,
        arm: &Arm,
        frame_links: [&str; FRAMES],
        allowed: Vec<AllowedPair>,
        params: CollisionParams,
        (shapes, files): (Shapes, MeshFiles),
        (urdf_file, pairs_file): (&str, &str),
    ) -> Result<CollisionModel, RobotError> {
        let allowed: Vec<AllowedPair> = allowed
            .into_iter()
            .filter(|p| p.shapes.is_none_or(|s| s == shapes))
            .collect();
        let err = |file: &str, field: String, reason: String| RobotError::Collision {
            file: file.to_owned(),
            field,
            reason,
        };
        let frame_of: HashMap<&str, usize> = frame_links
            .iter()
            .enumerate()
            .map(|(i, l)| (*l, i))
            .collect();
        let parent_fixed: HashMap<&str, &urdf_rs::Joint> = urdf
            .joints
            .iter()
            .filter(|j| j.joint_type == urdf_rs::JointType::Fixed)
            .map(|j| (j.child.link.as_str(), j))
            .collect();
        // The nozzle: the first link with collision geometry from the tip up.
        let mut nozzle_link = None;
        let mut l = TIP_LINK;
        loop {
            if urdf
                .links
                .iter()
                .any(|k| k.name == l && !k.collision.is_empty())
            {
                nozzle_link = Some(l.to_owned());
                break;
            }
            match parent_fixed.get(l) {
                Some(j) if !frame_of.contains_key(l) => l = j.parent.link.as_str(),
                _ => break,
            }
        }

        // Origin-to-origin lengths along the chain: invariant under the joints, so they bound
        // distances from the axes in every configuration.
        let zero = arm.link_frames(&crate::kinematics::Joints::zeros());
        let mut hop = [0.0; FRAMES]; // hop[f]: |origin(f) - origin(f-1)|
        hop[1] = arm.mount().translation.vector.norm();
        for f in 2..FRAMES {
            hop[f] = (zero[f - 1].translation.vector - zero[f - 2].translation.vector).norm();
        }

        // Each arm joint's axis in its child frame.
        let mut axes = [Vector3::z(); 6];
        for (f, link) in frame_links.iter().enumerate().skip(2) {
            if let Some(j) = urdf.joints.iter().find(|j| j.child.link == *link) {
                let a = Vector3::from(j.axis.xyz.0);
                if a.norm() > 0.0 {
                    axes[f - 2] = a.normalize();
                }
            }
        }
        let mut bodies = Vec::new();
        for link in &urdf.links {
            let used: Vec<&urdf_rs::Collision> = link
                .collision
                .iter()
                .filter(|c| shapes.uses(c.name.as_deref()))
                .collect();
            if used.is_empty() {
                continue;
            }
            // Carry the link to its frame through fixed joints.
            let mut to_frame = Isometry3::identity();
            let mut cur = link.name.as_str();
            let frame = loop {
                if let Some(&f) = frame_of.get(cur) {
                    break f;
                }
                match parent_fixed.get(cur) {
                    Some(j) => {
                        to_frame = origin(&j.origin) * to_frame;
                        cur = j.parent.link.as_str();
                    }
                    None => {
                        return Err(err(
                            urdf_file,
                            format!("link `{}` <collision>", link.name),
                            "the link is not fixed to base_link, arm_base_link or an arm link, \
                             so it cannot be placed"
                                .into(),
                        ));
                    }
                }
            };
            let several = used.len() > 1;
            for (k, c) in used.into_iter().enumerate() {
                let field = format!("link `{}` <collision> #{k}", link.name);
                let (shape, axis_fix, parts) = shape_of(&c.geometry, files)
                    .map_err(|reason| err(urdf_file, field.clone(), reason))?;
                let iso = to_frame * origin(&c.origin) * axis_fix;
                let local = iso_to_pose(&iso);
                let (centre, radius) = match parts.as_slice() {
                    [] => {
                        let bs = shape.compute_local_bounding_sphere();
                        (iso * vec_to_point(bs.center), bs.radius)
                    }
                    // The box's centre, and the farthest of the pieces' spheres from it.
                    _ => (
                        iso * nalgebra::Point3::origin(),
                        parts
                            .iter()
                            .map(|p| p.sphere.0.length() + p.sphere.1)
                            .fold(0.0, f64::max),
                    ),
                };
                let parts = if parts.is_empty() {
                    let bs = shape.compute_local_bounding_sphere();
                    vec![Part {
                        shape: PartShape::Primitive(shape.clone()),
                        sphere: (bs.center, bs.radius),
                    }]
                } else {
                    parts
                };
                // Farthest point of the body from its frame origin.
                let extent = centre.coords.norm() + radius;
                // Joint j's axis passes through frame (j + 2)'s origin, so a point of a body on
                // frame f >= j + 2 is at most the chain length from there, plus the extent.
                let core = {
                    let la = shape.compute_local_aabb();
                    let (c, h) = (la.center(), la.half_extents());
                    let h = [h.x, h.y, h.z];
                    let i = (0..3).fold(0, |b, k| if h[k] > h[b] { k } else { b });
                    let mut e = [0.0; 3];
                    e[i] = h[i];
                    let e = Vector3::from(e);
                    let c = Vector3::new(c.x, c.y, c.z);
                    let r = ((0..3).filter(|&k| k != i).map(|k| h[k] * h[k]).sum::<f64>()).sqrt();
                    (
                        (iso * nalgebra::Point3::from(c - e)).coords,
                        (iso * nalgebra::Point3::from(c + e)).coords,
                        r,
                    )
                };
                let mut reach = [0.0; 7];
                for j in 0..6 {
                    if frame >= j + 2 {
                        reach[1 + j] = extent + hop[j + 3..=frame].iter().sum::<f64>();
                    }
                }
                reach[0] = extent + hop[1..=frame].iter().sum::<f64>();
                if frame >= 2 {
                    // The body's own joint axis is fixed in its frame: the farthest corner of
                    // the body's box in the frame is a tighter bound than the chain length.
                    let axis = axes[frame - 2];
                    let aabb = shape.compute_aabb(&local);
                    let mut far: f64 = 0.0;
                    for k in 0..8 {
                        let c = Vector3::new(
                            if k & 1 == 0 { aabb.mins.x } else { aabb.maxs.x },
                            if k & 2 == 0 { aabb.mins.y } else { aabb.maxs.y },
                            if k & 4 == 0 { aabb.mins.z } else { aabb.maxs.z },
                        );
                        far = far.max((c - axis * c.dot(&axis)).norm());
                    }
                    reach[frame - 1] = reach[frame - 1].min(far);
                }
                let side = if frame <= 1 {
                    Side::Base
                } else if nozzle_link.as_deref() == Some(link.name.as_str()) {
                    Side::Nozzle
                } else {
                    Side::Arm
                };
                bodies.push(Body {
                    name: if several {
                        format!("{}[{k}]", link.name)
                    } else {
                        link.name.clone()
                    },
                    frame,
                    local,
                    cylinder: shape.as_cylinder().copied(),
                    shape,
                    tree: part_tree(&parts),
                    parts,
                    sphere: (centre.coords, radius),
                    core,
                    reach,
                    side,
                });
            }
        }
        let link_of = |b: &Body| b.name.split('[').next().unwrap_or("").to_owned();
        for (i, p) in allowed.iter().enumerate() {
            for l in &p.links {
                if !urdf.links.iter().any(|k| &k.name == l) {
                    return Err(err(
                        pairs_file,
                        format!("allowed[{i}].links"),
                        format!("no link named `{l}` in the URDF"),
                    ));
                }
            }
        }
        let is_allowed = |a: &str, b: &str| {
            allowed.iter().any(|p| {
                (p.links[0] == a && p.links[1] == b) || (p.links[0] == b && p.links[1] == a)
            })
        };
        let mut pairs = Vec::new();
        for a in 0..bodies.len() {
            for b in a + 1..bodies.len() {
                let (la, lb) = (link_of(&bodies[a]), link_of(&bodies[b]));
                if la == lb || bodies[a].frame == bodies[b].frame || is_allowed(&la, &lb) {
                    // Bodies on one frame never move relative to each other.
                    continue;
                }
                let class = match (bodies[a].side, bodies[b].side) {
                    (Side::Base, _) | (_, Side::Base) => ClearanceClass::ArmBase,
                    _ => ClearanceClass::SelfCollision,
                };
                let (a, b) = if bodies[a].frame <= bodies[b].frame {
                    (a, b)
                } else {
                    (b, a)
                };
                let joints = (
                    bodies[a].frame.saturating_sub(1),
                    bodies[b].frame.saturating_sub(1),
                );
                pairs.push(Pair {
                    a,
                    b,
                    class,
                    joints,
                });
            }
        }
        let j1_axis = zero[1].rotation * axes[0];
        let yaw_j1 = ((j1_axis - Vector3::z()).norm() < 1e-9)
            .then(|| zero[1].translation.vector.xy().norm());
        Ok(CollisionModel {
            bodies,
            pairs,
            allowed,
            params,
            axes,
            yaw_j1,
        })
    }

    /// Index of the body named `name`.
    pub fn body(&self, name: &str) -> Option<usize> {
        self.bodies.iter().position(|b| b.name == name)
    }
}

/// The parry shape of a URDF geometry, the transform from the element's frame to the shape's
/// (URDF cylinders and capsules run along z, parry's cylinders along y; a mesh's bounding box
/// is centred on its own frame) and, for a mesh, its convex pieces in the shape's frame.
type Geometry = (SharedShape, Isometry3<f64>, Vec<Part>);

fn shape_of(g: &urdf_rs::Geometry, files: MeshFiles) -> Result<Geometry, String> {
    let pos = |v: f64, what: &str| {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(format!("{what} {v} must be finite and > 0"))
        }
    };
    let y_to_z = Isometry3::rotation(Vector3::x() * std::f64::consts::FRAC_PI_2);
    Ok(match g {
        urdf_rs::Geometry::Box { size } => {
            let h = Vector::new(
                pos(size[0], "box size x")? * 0.5,
                pos(size[1], "box size y")? * 0.5,
                pos(size[2], "box size z")? * 0.5,
            );
            (
                SharedShape::new(Cuboid::new(h)),
                Isometry3::identity(),
                Vec::new(),
            )
        }
        urdf_rs::Geometry::Cylinder { radius, length } => (
            SharedShape::new(Cylinder::new(
                pos(*length, "cylinder length")? * 0.5,
                pos(*radius, "cylinder radius")?,
            )),
            y_to_z,
            Vec::new(),
        ),
        urdf_rs::Geometry::Capsule { radius, length } => (
            SharedShape::new(Capsule::new_z(
                pos(*length, "capsule length")? * 0.5,
                pos(*radius, "capsule radius")?,
            )),
            Isometry3::identity(),
            Vec::new(),
        ),
        urdf_rs::Geometry::Sphere { radius } => (
            SharedShape::new(Ball::new(pos(*radius, "sphere radius")?)),
            Isometry3::identity(),
            Vec::new(),
        ),
        urdf_rs::Geometry::Mesh { filename, scale } => {
            let scale = scale.as_ref().map_or([1.0; 3], |s| **s);
            mesh_geometry(super::mesh::load(filename, scale, files)?)?
        }
    })
}

/// A mesh's pieces as a body: the box that bounds them, centred on the shape's frame, and the
/// pieces in that frame: the vertices as loaded where they are taken as they are
/// (`tests/it/meshes.rs` checks the built-in robot's against a hull of them, to the bit), else
/// the hull of the vertices loaded.
fn mesh_geometry(pieces: Vec<LoadedPiece>) -> Result<Geometry, String> {
    let (lo, hi) = pieces.iter().flat_map(|p| &p.0).fold(
        (
            Vector::splat(f64::INFINITY),
            Vector::splat(f64::NEG_INFINITY),
        ),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    );
    let centre = (lo + hi) * 0.5;
    let parts = pieces
        .iter()
        .enumerate()
        .map(|(k, (points, as_is))| {
            let moved: Vec<Vector> = points.iter().map(|v| *v - centre).collect();
            let hull = match as_is {
                Some(faces) => Hull::new(&moved).with_faces(faces),
                None => {
                    let hull = ConvexPolyhedron::from_convex_hull(&moved)
                        .ok_or_else(|| format!("piece {k} spans no volume"))?;
                    Hull::new(hull.points())
                }
            };
            let bs = hull.local_bounding_sphere();
            Ok(Part {
                shape: PartShape::Piece(hull),
                sphere: (bs.center, bs.radius),
            })
        })
        .collect::<Result<Vec<_>, String>>()?;
    let half = (hi - lo) * 0.5;
    let fix = Isometry3::translation(centre.x, centre.y, centre.z);
    Ok((SharedShape::new(Cuboid::new(half)), fix, parts))
}
