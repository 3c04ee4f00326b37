//! Collision checking: constructed cases that must collide (each caught, with the bodies
//! named), cases that must pass with their margins asserted, and distances computed by hand
//! from the URDF's numbers.

use crate::common::*;
use nalgebra::{Point3, Vector3};
use pwm_plan::check::collision::{CollisionChecker, Config, motion_bound};
use pwm_plan::io::specimen::read_svg_file;
use pwm_plan::kinematics::nozzle_down;
use pwm_plan::kinematics::{BasePose, Joints, base_transform};
use pwm_plan::plan::plan;
use pwm_plan::robot::{ClearanceClass, CollisionModel, parse_allowed_pairs};
use pwm_plan::robot::{PartShape, Robot, RobotError};
use pwm_plan::types::CheckKind;
use pwm_plan::types::PlanOptions;
use pwm_plan::types::Sample;

/// A straight 1.5 m wall along world x at y = -0.2.
const LINE: &str = r#"<svg xmlns="http://www.w3.org/2000/svg" width="1700mm" height="400mm" viewBox="0 0 1700 400"><line x1="100" y1="200" x2="1600" y2="200" stroke="black"/></svg>"#;

fn robot() -> Robot {
    Robot::builtin().unwrap()
}

/// The built-in robot on its URDF boxes, for the tests whose figures are worked out by hand
/// from the boxes' dimensions.
fn boxes() -> Robot {
    Robot::builtin_with(pwm_plan::robot::Shapes::Boxes).unwrap()
}

fn sample(t: f64, base: BasePose, arm: Joints, nozzle: Point3<f64>, layer: u32) -> Sample {
    Sample {
        t,
        layer,
        extruding: false,
        contour: 0,
        base,
        arm,
        base_vel: Vector3::zeros(),
        arm_vel: Joints::zeros(),
        nozzle,
    }
}

fn origin() -> BasePose {
    BasePose {
        x: 0.0,
        y: 0.0,
        theta: 0.0,
    }
}

fn checker<'a>(r: &'a Robot, model: &'a CollisionModel) -> CollisionChecker<'a> {
    CollisionChecker::new(
        model,
        &r.arm,
        r.base.link_height,
        r.process.bead_width,
        r.process.layer_height,
    )
}

/// Plans `svg` with `layers` layers and returns the samples.
fn planned(svg: &str, layers: u32) -> (Robot, Vec<Sample>) {
    let s = Scratch::new();
    let path = s.write("w.svg", svg);
    let r = robot();
    let drawing = read_svg_file(&path).unwrap().into();
    let mut samples: Vec<Sample> = Vec::new();
    plan(
        &drawing,
        &r,
        &PlanOptions::defaults(&r, layers),
        &mut samples,
    )
    .unwrap();
    (r, samples)
}

/// Runs a fresh checker over `samples`; the first violation, if any.
fn run(
    r: &Robot,
    model: &CollisionModel,
    preload: &[(Point3<f64>, u32, bool)],
    samples: &[Sample],
) -> Result<pwm_plan::types::Clearances, Box<pwm_plan::types::Violation>> {
    let mut c = checker(r, model);
    c.preload(preload);
    for (i, s) in samples.iter().enumerate() {
        c.check(s, i, 0.0)?;
    }
    c.finish()?;
    Ok(c.into_clearances())
}

#[test]
fn arm_straight_up_clearances_match_the_urdf_by_hand() {
    // q = 0: the arm stands straight up. From the URDF (arm_base_link frame, z up):
    // J4 frame at 0.1975 + 0.1975 + 0.445 + 0.287 = 1.127, its box top 1.127 + 0.195 = 1.322;
    // the nozzle starts at the flange, 1.127 + 0.143 + 0.080 = 1.350: self gap 0.028.
    // arm_base_link box top 0.200, J2 box bottom 0.395 - 0.085 = 0.310: arm–base gap 0.110.
    // Chassis box bottom: 0.0259 - 0.0079 = 0.018 above the floor.
    let r = boxes();
    let s = sample(
        0.0,
        origin(),
        Joints::zeros(),
        Point3::new(5.0, 5.0, 0.0),
        0,
    );
    let cl = run(&r, &r.collision, &[], &[s]).unwrap();
    let self_c = cl.get(ClearanceClass::SelfCollision).clone().unwrap();
    assert!((self_c.value - 0.028).abs() < 1e-6, "{self_c:?}");
    assert_eq!(self_c.bodies, ["J4".to_string(), "nozzle".to_string()]);
    let ab = cl.get(ClearanceClass::ArmBase).clone().unwrap();
    assert!((ab.value - 0.110).abs() < 1e-6, "{ab:?}");
    assert_eq!(ab.bodies, ["arm_base_link".to_string(), "J2".to_string()]);
    let fl = cl.get(ClearanceClass::Floor).clone().unwrap();
    assert!((fl.value - 0.018).abs() < 1e-9, "{fl:?}");
    assert_eq!(fl.bodies[0], "base_link");
    // No specimen: no specimen classes.
    assert!(cl.get(ClearanceClass::ArmSpecimen).is_none());
}

#[test]
fn folded_wrist_is_caught() {
    // Elbow folded to 149° (q3 = 2.6, limit 2.618): the forearm lies back along the upper
    // arm, and the wrist bent to 115° (q5 = 2.0) points the nozzle back into the shoulder.
    let r = boxes();
    let q = Joints::new(0.0, 0.0, 2.6, 0.0, 2.0, 0.0);
    // Independent check: some point of the nozzle's axis lies inside J1's box (J1 frame:
    // x ±0.115, y ±0.120, z -0.030..0.280, from the URDF).
    let f = r.arm.link_frames(&q);
    let (j1, flange) = (f[1], f[6]);
    let inside = (0..=50).any(|k| {
        let p = flange * Point3::new(0.0, 0.0, 0.25 * k as f64 / 50.0);
        let l = j1.inverse_transform_point(&p);
        l.x.abs() < 0.115 && l.y.abs() < 0.120 && l.z > -0.030 && l.z < 0.280
    });
    assert!(inside, "the nozzle axis misses J1's box");
    let s = sample(0.0, origin(), q, Point3::new(5.0, 5.0, 0.0), 0);
    let e = run(&r, &r.collision, &[], &[s]).unwrap_err();
    assert_eq!(e.kind(), CheckKind::Collision);
    assert!(
        e.breach
            .to_string()
            .starts_with("self: J1 and nozzle overlap by"),
        "{}",
        e.breach.to_string()
    );
    // Straightened (q5 = 0), the same elbow is clear.
    let q = Joints::new(0.0, 0.0, 2.6, 0.0, 0.0, 0.0);
    let s = sample(0.0, origin(), q, Point3::new(5.0, 5.0, 0.0), 0);
    let cl = run(&r, &r.collision, &[], &[s]).unwrap();
    assert!(cl.get(ClearanceClass::SelfCollision).clone().unwrap().value > 0.002);
}

#[test]
fn base_offset_too_small_runs_over_the_wall() {
    // From the command line, the plan fails (exit 5) with the base on the wall.
    let s = Scratch::new();
    let svg = s.write("line.svg", LINE);
    let out = pwm_plan(s.dir.path())
        .arg(&svg)
        .args(["--base-offset", "0.40"])
        .assert()
        .code(5);
    let err = String::from_utf8_lossy(&out.get_output().stderr).into_owned();
    assert!(err.contains("base"), "{err}");

    // The 3D check alone catches it too: the planned trajectory with every base pose moved
    // 0.082 m toward the wall (centre 0.400 m from the centreline). Hand-computed: the
    // chassis box's near side is then 0.400 - 0.3965 = 3.5 mm from the centreline, inside the
    // bead's 15 mm half-width.
    let (r, mut samples) = planned(LINE, 1);
    let side = (samples[0].base.y + 0.2).signum();
    for s in &mut samples {
        s.base.y = -0.2 + side * 0.40;
    }
    let e = run(&r, &r.collision, &[], &samples).unwrap_err();
    assert!(
        e.breach
            .to_string()
            .starts_with("base–specimen: base_link and specimen layer 0 "),
        "{}",
        e.breach.to_string()
    );
    // It fails as soon as the printed bead reaches under the chassis, not before.
    assert!(e.at.t > 0.0);
}

#[test]
fn tall_specimen_forearm_sweeps_the_top_layers() {
    // The robot prints layer 0 of the line beside a 0.6 m wall (60 layers) already standing on
    // the same line: the wrist, 0.25-0.41 m above the tip, runs through the wall's top layers.
    let (r, samples) = planned(LINE, 1);
    let mut wall = Vec::new();
    for k in 0..60u32 {
        let z = (k + 1) as f64 * 0.01;
        wall.push((Point3::new(0.1, -0.2, z), k, false));
        wall.push((Point3::new(0.1, -0.2, z), k, true));
        wall.push((Point3::new(1.6, -0.2, z), k, true));
    }
    // Independent check: the J6 flange centre at the first printing sample is inside the
    // wall (the samples before it are the move from park and the lead-in).
    let i0 = samples.iter().position(|s| s.extruding).unwrap();
    let s0 = &samples[i0];
    let world = base_transform(&s0.base, r.base.link_height);
    let flange = world * r.arm.link_frames(&s0.arm)[6];
    let p = flange.translation.vector;
    assert!(p.z < 0.6 && (p.y + 0.2).abs() < 0.015, "flange at {p:?}");
    let e = run(&r, &r.collision, &wall, &samples).unwrap_err();
    assert!(
        e.breach.to_string().starts_with("arm–specimen: J"),
        "{}",
        e.breach.to_string()
    );
    assert!(
        e.breach.to_string().contains("and specimen layers"),
        "{}",
        e.breach.to_string()
    );
    // Caught on the way in, at the latest where printing starts.
    assert!(e.at.sample <= i0, "{}", e.at.sample);
    // Without the wall, the same trajectory is clear.
    run(&r, &r.collision, &[], &samples).unwrap();
}

/// Beads laid before a trajectory: `(nozzle tip, layer, flowing)`, as `preload` takes them.
type Beads = Vec<(Point3<f64>, u32, bool)>;

/// A thin wall (3 cm wide, 5 cm tall, beads laid beforehand) along x at y = 0.55 beside a
/// base at the origin, a model that sees beads at once, and the arm with the nozzle tip 2 cm
/// above the floor at y = 0.48 and at y = 0.62, 3.5 cm clear of the wall on either side.
fn thin_wall(r: &Robot) -> (CollisionModel, Joints, Joints, Beads) {
    let mut model = r.collision.clone();
    model.params.fresh_bead_length = 0.0;
    let ik = |y: f64| {
        let target = base_transform(&origin(), r.base.link_height)
            .inverse_transform_point(&Point3::new(0.25, y, 0.02));
        r.arm.inverse(&nozzle_down(&target, 0.0))[r.ik_class.index()].expect("reachable")
    };
    let mut wall = Vec::new();
    for k in 0..5u32 {
        let z = (k + 1) as f64 * 0.01;
        wall.push((Point3::new(-0.2, 0.55, z), k, false));
        wall.push((Point3::new(-0.2, 0.55, z), k, true));
        wall.push((Point3::new(0.7, 0.55, z), k, true));
    }
    (model, ik(0.48), ik(0.62), wall)
}

#[test]
fn collision_between_two_samples_is_caught() {
    // A thin wall (3 cm wide, 5 cm tall) along x at y = 0.55 beside a base at the origin;
    // the nozzle tip, 2 cm above the floor, jumps in one sample from y = 0.48 to y = 0.62.
    // Both samples are 3.5 cm clear of the wall; the motion between them crosses it.
    let r = robot();
    let (model, qa, qb, wall) = thin_wall(&r);
    // Independent check: halfway, the tip (FK of the interpolated joints) is inside the wall.
    let mid = Config {
        base: origin(),
        arm: qa,
    }
    .lerp(
        &Config {
            base: origin(),
            arm: qb,
        },
        0.5,
    );
    let tip = base_transform(&origin(), r.base.link_height) * r.arm.tip_pose(&mid.arm);
    let p = tip.translation.vector;
    assert!(
        (p.y - 0.55).abs() < 0.035 && p.z < 0.05,
        "tip halfway at {p:?}"
    );

    let far = Point3::new(5.0, 5.0, 0.0);
    let a = sample(0.0, origin(), qa, far, 10);
    let b = sample(0.01, origin(), qb, far, 10);
    // Each configuration alone is clear ...
    for s in [a, b] {
        let cl = run(&r, &model, &wall, &[s]).unwrap();
        let n = cl.get(ClearanceClass::NozzleLayer).clone().unwrap();
        // 0.07 m from the wall's centreline, less the 20 mm nozzle radius and the 15 mm
        // bead half-width.
        assert!((n.value - 0.035).abs() < 1e-3, "{n:?}");
    }
    // ... the motion is not.
    let e = run(&r, &model, &wall, &[a, b]).unwrap_err();
    assert!(
        e.breach
            .to_string()
            .starts_with("nozzle–layer: nozzle and "),
        "{}",
        e.breach.to_string()
    );
    assert!(
        e.breach.to_string().contains("between samples 0 and 1"),
        "{}",
        e.breach.to_string()
    );
    assert!(e.at.t > 0.0 && e.at.t < 0.01, "{:?}", e.at);
}

#[test]
fn collision_at_a_sample_between_measured_ones_is_caught() {
    // The wall of the test above, and a trajectory at 1 kHz that goes from the clear side
    // through the wall to the other side and back within 10 ms. The checker measures the
    // first and the last sample only (both the same clear configuration): the samples in
    // between are certified along the path they make, not along the chord, which stays put.
    let r = robot();
    let (model, qa, qb, wall) = thin_wall(&r);
    let far = Point3::new(5.0, 5.0, 0.0);
    let there_and_back: Vec<Sample> = (0..=10)
        .map(|k| {
            let f = if k <= 5 { k as f64 } else { (10 - k) as f64 } / 5.0;
            sample(k as f64 * 1e-3, origin(), qa + (qb - qa) * f, far, 10)
        })
        .collect();
    let e = run(&r, &model, &wall, &there_and_back).unwrap_err();
    assert!(
        e.breach
            .to_string()
            .starts_with("nozzle–layer: nozzle and "),
        "{}",
        e.breach.to_string()
    );
    assert!(
        (1..10).contains(&e.at.sample) && e.at.t > 0.0 && e.at.t < 0.01,
        "{:?}",
        e.at
    );
    // Independent check: FK puts the tip of that sample within the wall's reach.
    let tip = base_transform(&origin(), r.base.link_height)
        * r.arm.tip_pose(&there_and_back[e.at.sample].arm);
    assert!(
        (tip.translation.vector.y - 0.55).abs() < 0.035 + 1e-3,
        "{:?}",
        tip.translation
    );
    // The two measured samples alone are clear, and so is the path without the wall.
    run(&r, &model, &wall, &[there_and_back[0], there_and_back[10]]).unwrap();
    run(&r, &model, &[], &there_and_back).unwrap();
}

#[test]
fn motion_bound_holds_along_a_path_through_several_samples() {
    // Three samples 4 ms apart are one interval: the bound the checker takes for it must
    // exceed the real motion of every body's box corners along the path a → c → b, which
    // turns back on itself (so its total variation is more than the change from a to b).
    let r = robot();
    let a = Config {
        base: BasePose {
            x: 0.1,
            y: -0.2,
            theta: 0.3,
        },
        arm: Joints::new(0.2, -0.4, 1.0, 0.3, 0.8, -1.0),
    };
    let c = Config {
        base: BasePose {
            x: 0.2,
            y: -0.15,
            theta: 0.1,
        },
        arm: Joints::new(0.6, -0.3, 1.5, -0.4, 0.1, 0.9),
    };
    let b = Config {
        base: BasePose {
            x: 0.15,
            y: -0.1,
            theta: 0.5,
        },
        arm: Joints::new(0.5, -0.1, 1.4, -0.2, 0.2, 0.5),
    };
    let world = |cfg: &Config| {
        let base = base_transform(&cfg.base, r.base.link_height);
        let f = r.arm.link_frames(&cfg.arm);
        let mut out = vec![base];
        out.extend(f[..7].iter().map(|x| base * x));
        out
    };
    let mut checker = checker(&r, &r.collision);
    let far = Point3::new(5.0, 5.0, 0.0);
    for (k, cfg) in [a, c, b].iter().enumerate() {
        let _ = checker.check(&sample(k as f64 * 0.004, cfg.base, cfg.arm, far, 0), k, 0.0);
    }
    let _ = checker.finish();
    let tight = checker.last_motion().to_vec();
    for (k, body) in r.collision.bodies.iter().enumerate() {
        // Never above the chain bound of the two steps ...
        let chain = motion_bound(body, &a, &c) + motion_bound(body, &c, &b);
        assert!(
            tight[k] <= chain + 1e-12,
            "{}: {} > {chain}",
            body.name,
            tight[k]
        );
        // ... and more than a single step from a to b would allow, when the path turns back.
        let la = body.shape.compute_local_aabb();
        for corner in 0..8 {
            let p = body.local
                * parry3d_f64::math::Vector::new(
                    if corner & 1 == 0 {
                        la.mins.x
                    } else {
                        la.maxs.x
                    },
                    if corner & 2 == 0 {
                        la.mins.y
                    } else {
                        la.maxs.y
                    },
                    if corner & 4 == 0 {
                        la.mins.z
                    } else {
                        la.maxs.z
                    },
                );
            let p = Point3::new(p.x, p.y, p.z);
            let mut path = 0.0;
            let mut last: Option<Point3<f64>> = None;
            for (from, to) in [(a, c), (c, b)] {
                for i in 0..=200 {
                    let w = world(&from.lerp(&to, i as f64 / 200.0))[body.frame] * p;
                    if let Some(l) = last {
                        path += (w - l).norm();
                    }
                    last = Some(w);
                }
            }
            assert!(
                path <= tight[k] + 1e-9,
                "{}: moved {path} > bound {}",
                body.name,
                tight[k]
            );
        }
    }
}

#[test]
fn a_plan_at_1_khz_replays_to_the_same_minima() {
    // At 1 kHz the checker measures every tenth sample and certifies the path through the
    // others. A replay of the planned samples (as `verify` and `plot` do) must find the same
    // minima at the same samples; and the floor minimum, the nozzle tip on layer 0, must be
    // the lowest tip height of any sample (an independent reading off the samples).
    let r = robot();
    let drawing = read_svg_file(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/circle.svg"
    )))
    .unwrap()
    .into();
    let opts = PlanOptions {
        rate: 1000.0,
        ..PlanOptions::defaults(&r, 1)
    };
    let mut samples: Vec<Sample> = Vec::new();
    let summary = plan(&drawing, &r, &opts, &mut samples).unwrap();
    let replay = run(&r, &r.collision, &[], &samples).unwrap();
    for class in ClearanceClass::ALL {
        assert_eq!(summary.clearances.get(class), replay.get(class), "{class}");
    }
    let floor = replay.get(ClearanceClass::Floor).clone().unwrap();
    assert_eq!(floor.bodies[0], "nozzle");
    let lowest = samples
        .iter()
        .map(|s| s.nozzle.z)
        .fold(f64::INFINITY, f64::min);
    assert!(
        (floor.value - lowest).abs() < 1e-5,
        "{floor:?} vs tip {lowest}"
    );
    assert!(replay.exact_queries > 0);
}

#[test]
fn motion_bound_holds_along_the_interpolation() {
    // The bound on how far any body point moves must exceed the real motion of the corners of
    // every body's box, sampled finely along a large joint step.
    let r = robot();
    let a = Config {
        base: BasePose {
            x: 0.1,
            y: -0.2,
            theta: 0.3,
        },
        arm: Joints::new(0.2, -0.4, 1.0, 0.3, 0.8, -1.0),
    };
    let b = Config {
        base: BasePose {
            x: 0.15,
            y: -0.1,
            theta: 0.5,
        },
        arm: Joints::new(0.5, -0.1, 1.4, -0.2, 0.2, 0.5),
    };
    let world = |c: &Config| {
        let base = base_transform(&c.base, r.base.link_height);
        let f = r.arm.link_frames(&c.arm);
        let mut out = vec![base];
        out.extend(f[..7].iter().map(|x| base * x));
        out
    };
    // The checker's own, configuration-dependent bound, for the same interval.
    let mut c = checker(&r, &r.collision);
    let far = Point3::new(5.0, 5.0, 0.0);
    let _ = c.check(&sample(0.0, a.base, a.arm, far, 0), 0, 0.0);
    let _ = c.check(&sample(0.01, b.base, b.arm, far, 0), 1, 0.0);
    let tight = c.last_motion().to_vec();
    for (k, body) in r.collision.bodies.iter().enumerate() {
        let bound = motion_bound(body, &a, &b);
        assert!(
            tight[k] <= bound + 1e-12,
            "{}: {} > {bound}",
            body.name,
            tight[k]
        );
        let bound = tight[k];
        // The body's extreme points, in its frame: its pieces' vertices for a mesh (a point's
        // path length is convex in the point, so largest at a vertex; the corners of the box
        // around the pieces are not points of the body), else the corners of its shape's box.
        let la = body.shape.compute_local_aabb();
        let vertices: Vec<Vector3<f64>> = body
            .parts
            .iter()
            .filter_map(|p| match &p.shape {
                PartShape::Piece(h) => Some(h.points().to_vec()),
                PartShape::Primitive(_) => None,
            })
            .flatten()
            .map(|c| {
                let p = body.local * c;
                Vector3::new(p.x, p.y, p.z)
            })
            .collect();
        let corners = (0..8).map(|k| {
            let c = parry3d_f64::math::Vector::new(
                if k & 1 == 0 { la.mins.x } else { la.maxs.x },
                if k & 2 == 0 { la.mins.y } else { la.maxs.y },
                if k & 4 == 0 { la.mins.z } else { la.maxs.z },
            );
            let p = body.local * c;
            Vector3::new(p.x, p.y, p.z)
        });
        let probes: Vec<Vector3<f64>> = if vertices.is_empty() {
            corners.collect()
        } else {
            vertices
        };
        for p in probes {
            let mut path = 0.0;
            let mut last: Option<Point3<f64>> = None;
            for i in 0..=200 {
                let cfg = a.lerp(&b, i as f64 / 200.0);
                let w = world(&cfg)[body.frame] * Point3::from(p);
                if let Some(l) = last {
                    path += (w - l).norm();
                }
                last = Some(w);
            }
            assert!(
                path <= bound + 1e-9,
                "{}: moved {path} > bound {bound}",
                body.name
            );
        }
    }
}

#[test]
fn paper_specimen_passes_with_its_margins() {
    let (r, samples) = planned(
        &std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/examples/paper-specimen.svg"
        ))
        .unwrap(),
        10,
    );
    let cl = run(&r, &r.collision, &[], &samples).unwrap();
    let get = |c| cl.get(c).clone().unwrap();
    // Floor: the nozzle on layer 0, its tip one layer height (10 mm) above the floor.
    let fl = get(ClearanceClass::Floor);
    assert!((fl.value - 0.010).abs() < 1e-6, "{fl:?}");
    assert_eq!(fl.bodies[0], "nozzle");
    // Nozzle over the layer below: one layer height, less at most the ramp's slope under the
    // nozzle's 20 mm radius (1:5 → 4 mm) and the boxes' 0.5 mm rise tolerance.
    let nl = get(ClearanceClass::NozzleLayer);
    assert!(nl.value > 0.0055 && nl.value <= 0.010 + 1e-6, "{nl:?}");
    // Arm over the printed wall: the flange face is 0.25 m above the tip, and so above the top
    // of the wall it has just printed.
    let asp = get(ClearanceClass::ArmSpecimen);
    assert!((asp.value - 0.25).abs() < 1e-3, "{asp:?}");
    assert_eq!(asp.bodies[0], "J6");
    // Base over the wall: at least the threshold, and no more than the 2D footprint clearance
    // the plan reported (70.2 mm; the 3D boxes square the bead's corners).
    let bs = get(ClearanceClass::BaseSpecimen);
    assert!(bs.value >= 0.03 && bs.value < 0.0703, "{bs:?}");
    assert_eq!(bs.bodies[0], "base_link");
    // On the meshes: self 13.2 mm (J4–J6), arm–base 53.4 mm (chassis–nozzle).
    for (c, most) in [
        (ClearanceClass::SelfCollision, 0.02),
        (ClearanceClass::ArmBase, 0.06),
    ] {
        let e = get(c);
        assert!(e.value >= e.threshold && e.value < most, "{c}: {e:?}");
    }
}

#[test]
fn bad_allowed_pairs_files_name_the_file_and_field() {
    let e = parse_allowed_pairs(
        "[[allowed]]\nlinks = [\"J1\", \"J2\"]\nreason = \" \"\n",
        "p.toml",
    )
    .unwrap_err();
    assert!(
        matches!(&e, RobotError::Collision { file, field, .. } if file == "p.toml" && field == "allowed[0].reason"),
        "{e:?}"
    );
    let e = parse_allowed_pairs("[[allowed]]\nlinks = [\"J1\"]\nreason = \"x\"\n", "p.toml")
        .unwrap_err();
    assert!(matches!(e, RobotError::Toml { .. }), "{e:?}");
    // An unknown link is refused when the robot is built.
    let toml = include_str!("../../robots/ridgeback_vs087.toml");
    let urdf = include_str!("../../robots/ridgeback_vs087.urdf");
    let e = Robot::from_strs_with_pairs(
        toml,
        urdf,
        Some("[[allowed]]\nlinks = [\"J1\", \"J9\"]\nreason = \"x\"\n"),
        "t.toml",
    )
    .unwrap_err();
    assert!(
        matches!(&e, RobotError::Collision { field, reason, .. } if field == "allowed[0].links" && reason.contains("J9")),
        "{e:?}"
    );
    // A negative threshold is refused with its field.
    let bad = toml.replace("floor_clearance = 0.005", "floor_clearance = -0.005");
    let e = Robot::from_strs(&bad, urdf, "t.toml").unwrap_err();
    assert!(
        matches!(&e, RobotError::InvalidValue { field, .. } if field == "collision.floor_clearance"),
        "{e:?}"
    );
    // Without the allowed pairs, the built-in robot collides with itself at once.
    let r = Robot::from_strs_with_pairs(toml, urdf, None, "t.toml").unwrap();
    let s = sample(
        0.0,
        origin(),
        Joints::zeros(),
        Point3::new(5.0, 5.0, 0.0),
        0,
    );
    // (On the meshes the first breach is the chassis and the arm base 4.5 mm apart, under
    // the 5 mm threshold; on the boxes they overlap.)
    let e = run(&r, &r.collision, &[], &[s]).unwrap_err();
    assert_eq!(e.kind(), CheckKind::Collision, "{}", e.breach);
}

#[test]
fn a_mesh_collision_element_becomes_its_convex_hull() {
    // The nozzle's cylinder replaced by an ASCII STL box, 4 × 6 × 250 mm, scaled by 2 in x.
    let s = Scratch::new();
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/robots");
    let urdf = std::fs::read_to_string(format!("{dir}/ridgeback_vs087.urdf")).unwrap();
    let urdf = urdf.replacen(
        r#"<geometry><cylinder radius="0.020" length="0.250"/></geometry>"#,
        r#"<geometry><mesh filename="nozzle.stl" scale="2 1 1"/></geometry>"#,
        1,
    );
    assert!(urdf.contains("nozzle.stl"));
    let (hx, hy, hz) = (0.002, 0.003, 0.125);
    let c = |i: u32| {
        [
            if i & 1 == 0 { -hx } else { hx },
            if i & 2 == 0 { -hy } else { hy },
            if i & 4 == 0 { -hz } else { hz },
        ]
    };
    let mut stl = String::from("solid box\n");
    for tri in [
        [0, 1, 3],
        [0, 3, 2],
        [4, 7, 5],
        [4, 6, 7],
        [0, 4, 5],
        [0, 5, 1],
        [2, 3, 7],
        [2, 7, 6],
    ] {
        stl.push_str("facet normal 0 0 0\nouter loop\n");
        for v in tri {
            let p = c(v);
            stl.push_str(&format!("vertex {} {} {}\n", p[0], p[1], p[2]));
        }
        stl.push_str("endloop\nendfacet\n");
    }
    stl.push_str("endsolid box\n");
    s.write("nozzle.stl", &stl);
    s.write("robot.urdf", &urdf);
    let toml = std::fs::read_to_string(format!("{dir}/ridgeback_vs087.toml"))
        .unwrap()
        .replacen(
            "urdf = \"ridgeback_vs087.urdf\"",
            "urdf = \"robot.urdf\"",
            1,
        )
        // The links' boxes: the meshes are not copied here (the nozzle's element, unnamed, is
        // used with both geometries).
        .replacen("\nshapes = \"meshes\"", "\nshapes = \"boxes\"", 1);
    assert!(toml.contains("\nshapes = \"boxes\""));
    s.write("robot.toml", &toml);
    let pairs = std::fs::read_to_string(format!("{dir}/ridgeback_vs087.collision.toml")).unwrap();
    s.write("ridgeback_vs087.collision.toml", &pairs);
    let robot = pwm_plan::robot::Robot::from_file(&s.path("robot.toml")).unwrap();
    let body = &robot.collision.bodies[robot.collision.body("nozzle").unwrap()];
    let aabb = body.shape.compute_local_aabb();
    let half = (aabb.maxs - aabb.mins) * 0.5;
    // The hull of the box's vertices is the box, scaled: half extents 4 × 3 × 125 mm.
    assert!((half.x - 2.0 * hx).abs() < 1e-9, "{half:?}");
    assert!(
        (half.y - hy).abs() < 1e-9 && (half.z - hz).abs() < 1e-9,
        "{half:?}"
    );
    // A mesh that is not there is a robot-file error naming it.
    std::fs::remove_file(s.path("nozzle.stl")).unwrap();
    let e = pwm_plan::robot::Robot::from_file(&s.path("robot.toml")).unwrap_err();
    assert!(e.to_string().contains("nozzle.stl"), "{e}");
}
