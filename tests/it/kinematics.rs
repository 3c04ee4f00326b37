//! Kinematics checked against an independent, slow implementation written here: plain 4×4
//! homogeneous matrices built straight from the URDF joint origins and axes, walking the URDF
//! by joint names. Nothing here calls the code under test to produce an expected value.

use nalgebra::{Isometry3, Matrix4, Vector3};
use pwm_plan::kinematics::{
    Arm, BasePose, Elbow, IkClass, Joints, Shoulder, Wrist, base_transform, manipulability,
};
use pwm_plan::robot::Robot;
use std::f64::consts::PI;

type M4 = [[f64; 4]; 4];

fn urdf() -> urdf_rs::Robot {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/ridgeback_vs087.urdf");
    urdf_rs::read_file(path).expect("the project URDF parses")
}

fn mul(a: &M4, b: &M4) -> M4 {
    let mut c = [[0.0; 4]; 4];
    for i in 0..4 {
        for j in 0..4 {
            for k in 0..4 {
                c[i][j] += a[i][k] * b[k][j];
            }
        }
    }
    c
}

fn ident() -> M4 {
    let mut m = [[0.0; 4]; 4];
    for (i, row) in m.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    m
}

/// URDF rpy: R = Rz(yaw) · Ry(pitch) · Rx(roll), written out by hand.
fn origin(xyz: [f64; 3], rpy: [f64; 3]) -> M4 {
    let (sr, cr) = rpy[0].sin_cos();
    let (sp, cp) = rpy[1].sin_cos();
    let (sy, cy) = rpy[2].sin_cos();
    [
        [
            cy * cp,
            cy * sp * sr - sy * cr,
            cy * sp * cr + sy * sr,
            xyz[0],
        ],
        [
            sy * cp,
            sy * sp * sr + cy * cr,
            sy * sp * cr - cy * sr,
            xyz[1],
        ],
        [-sp, cp * sr, cp * cr, xyz[2]],
        [0.0, 0.0, 0.0, 1.0],
    ]
}

/// Rodrigues rotation about a (normalised here) axis.
fn axis_angle(axis: [f64; 3], a: f64) -> M4 {
    let n = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
    let (x, y, z) = (axis[0] / n, axis[1] / n, axis[2] / n);
    let (s, c) = a.sin_cos();
    let t = 1.0 - c;
    [
        [t * x * x + c, t * x * y - s * z, t * x * z + s * y, 0.0],
        [t * x * y + s * z, t * y * y + c, t * y * z - s * x, 0.0],
        [t * x * z - s * y, t * y * z + s * x, t * z * z + c, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ]
}

/// The slow reference: transform of every link from `base_link` on the way to `nozzle_tip`,
/// with joint values looked up by joint name (`joint_1`..`joint_6`).
fn slow_frames(u: &urdf_rs::Robot, q: &Joints) -> Vec<(String, M4)> {
    // Collect the joints from nozzle_tip up to base_link.
    let mut path = Vec::new();
    let mut link = "nozzle_tip".to_string();
    while link != "base_link" {
        let j = u.joints.iter().find(|j| j.child.link == link).unwrap();
        path.push(j.clone());
        link = j.parent.link.clone();
    }
    path.reverse();
    let mut t = ident();
    let mut out = Vec::new();
    for j in &path {
        t = mul(&t, &origin(j.origin.xyz.0, j.origin.rpy.0));
        if let Some(i) = j.name.strip_prefix("joint_") {
            let i: usize = i.parse().unwrap();
            t = mul(&t, &axis_angle(j.axis.xyz.0, q[i - 1]));
        }
        out.push((j.child.link.clone(), t));
    }
    out
}

fn slow_link(u: &urdf_rs::Robot, q: &Joints, name: &str) -> M4 {
    slow_frames(u, q)
        .into_iter()
        .find(|(n, _)| n == name)
        .unwrap()
        .1
}

fn iso_to_m4(t: &Isometry3<f64>) -> M4 {
    let m: Matrix4<f64> = t.to_homogeneous();
    let mut a = [[0.0; 4]; 4];
    for (i, row) in a.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = m[(i, j)];
        }
    }
    a
}

fn max_diff(a: &M4, b: &M4) -> f64 {
    let mut d: f64 = 0.0;
    for i in 0..4 {
        for j in 0..4 {
            d = d.max((a[i][j] - b[i][j]).abs());
        }
    }
    d
}

/// A seeded LCG (Knuth's MMIX constants): reproducible random joint vectors.
struct Lcg(u64);
impl Lcg {
    fn next_f64(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn joints_within(&mut self, arm: &Arm) -> Joints {
        let mut q = Joints::zeros();
        for i in 0..6 {
            q[i] = arm.lower()[i] + (arm.upper()[i] - arm.lower()[i]) * self.next_f64();
        }
        q
    }
}

fn robot() -> Robot {
    Robot::builtin().expect("the built-in robot loads")
}

#[test]
fn forward_kinematics_matches_slow_reference() {
    let r = robot();
    let u = urdf();
    let mut rng = Lcg(1);
    for _ in 0..300 {
        let q = rng.joints_within(&r.arm);
        let tip = iso_to_m4(&r.arm.tip_pose(&q));
        let d = max_diff(&tip, &slow_link(&u, &q, "nozzle_tip"));
        assert!(d < 1e-12, "tip differs by {d:e} at {q:?}");
        let names = [
            "arm_base_link",
            "J1",
            "J2",
            "J3",
            "J4",
            "J5",
            "J6",
            "nozzle_tip",
        ];
        let frames = r.arm.link_frames(&q);
        for (f, name) in frames.iter().zip(names) {
            let d = max_diff(&iso_to_m4(f), &slow_link(&u, &q, name));
            assert!(d < 1e-12, "{name} differs by {d:e} at {q:?}");
        }
        let (t2, _) = r.arm.tip_pose_and_jacobian(&q);
        assert!(max_diff(&iso_to_m4(&t2), &tip) < 1e-12);
    }
}

/// Geometric Jacobian from the slow frames: column i = [z_i × (p_tip − p_i); z_i].
#[test]
fn jacobian_matches_slow_reference() {
    let r = robot();
    let u = urdf();
    let mut rng = Lcg(2);
    for _ in 0..300 {
        let q = rng.joints_within(&r.arm);
        let frames = slow_frames(&u, &q);
        let tip = frames.last().unwrap().1;
        let p = [tip[0][3], tip[1][3], tip[2][3]];
        let (_, j) = r.arm.tip_pose_and_jacobian(&q);
        for i in 0..6 {
            let name = format!("J{}", i + 1);
            let f = frames.iter().find(|(n, _)| *n == name).unwrap().1;
            let ax = u
                .joints
                .iter()
                .find(|jt| jt.name == format!("joint_{}", i + 1))
                .unwrap()
                .axis
                .xyz
                .0;
            let z: Vec<f64> = (0..3)
                .map(|k| f[k][0] * ax[0] + f[k][1] * ax[1] + f[k][2] * ax[2])
                .collect();
            let d = [p[0] - f[0][3], p[1] - f[1][3], p[2] - f[2][3]];
            let v = [
                z[1] * d[2] - z[2] * d[1],
                z[2] * d[0] - z[0] * d[2],
                z[0] * d[1] - z[1] * d[0],
            ];
            for k in 0..3 {
                assert!((j[(k, i)] - v[k]).abs() < 1e-12, "J[{k},{i}] at {q:?}");
                assert!(
                    (j[(k + 3, i)] - z[k]).abs() < 1e-12,
                    "J[{},{i}] at {q:?}",
                    k + 3
                );
            }
        }
    }
}

/// Jacobian against central differences of the slow FK: position columns from the tip
/// position, angular columns from the rotation difference (R(q+h) R(q−h)^T ≈ I + 2h[ω]×).
#[test]
fn jacobian_matches_finite_differences() {
    let r = robot();
    let u = urdf();
    let mut rng = Lcg(3);
    let h = 1e-6;
    for _ in 0..100 {
        let q = rng.joints_within(&r.arm);
        let (_, j) = r.arm.tip_pose_and_jacobian(&q);
        for i in 0..6 {
            let mut qp = q;
            qp[i] += h;
            let mut qm = q;
            qm[i] -= h;
            let tp = slow_link(&u, &qp, "nozzle_tip");
            let tm = slow_link(&u, &qm, "nozzle_tip");
            for k in 0..3 {
                let fd = (tp[k][3] - tm[k][3]) / (2.0 * h);
                assert!(
                    (j[(k, i)] - fd).abs() < 1e-7,
                    "linear J[{k},{i}]: {} vs {fd}",
                    j[(k, i)]
                );
            }
            // dR = Rp Rm^T, skew part / (2h) = ω.
            let mut dr = [[0.0; 3]; 3];
            for a in 0..3 {
                for b in 0..3 {
                    dr[a][b] = (0..3).map(|c| tp[a][c] * tm[b][c]).sum();
                }
            }
            let w = [
                (dr[2][1] - dr[1][2]) / (4.0 * h),
                (dr[0][2] - dr[2][0]) / (4.0 * h),
                (dr[1][0] - dr[0][1]) / (4.0 * h),
            ];
            for k in 0..3 {
                assert!(
                    (j[(k + 3, i)] - w[k]).abs() < 1e-7,
                    "angular J[{},{i}]",
                    k + 3
                );
            }
        }
    }
}

/// FACTS.md §1: at q = 0 the wrist centre is at (0.010, 0, 1.270) and the flange at
/// (0.010, 0, 1.350) in the arm base frame.
#[test]
fn hand_values_at_zero() {
    let r = robot();
    let q = Joints::zeros();
    let to_arm = r.arm.mount().inverse();
    let wc = to_arm * r.arm.wrist_centre(&q);
    assert!(
        (wc.coords - Vector3::new(0.010, 0.0, 1.270)).norm() < 1e-12,
        "{wc}"
    );
    let flange = to_arm * r.arm.link_frames(&q)[6];
    let f = flange.translation.vector;
    assert!((f - Vector3::new(0.010, 0.0, 1.350)).norm() < 1e-12, "{f}");
    // The nozzle tip is 0.25 m further along the flange z axis (straight up at q = 0).
    let tip = (to_arm * r.arm.tip_pose(&q)).translation.vector;
    assert!(
        (tip - Vector3::new(0.010, 0.0, 1.600)).norm() < 1e-12,
        "{tip}"
    );
    // Mount: base_link → arm_base_link is the Ridgeback mid_mount height, 0.280 up, at the
    // front of the plate (0.25 m ahead of the base centre).
    assert!((r.arm.mount().translation.vector - Vector3::new(0.25, 0.0, 0.280)).norm() < 1e-15);
}

fn pose_error(a: &Isometry3<f64>, b: &Isometry3<f64>) -> (f64, f64) {
    (
        (a.translation.vector - b.translation.vector).norm(),
        a.rotation.angle_to(&b.rotation),
    )
}

fn same_up_to_wraps(a: &Joints, b: &Joints) -> bool {
    (0..6).all(|i| {
        let d = a[i] - b[i];
        let k = (d / (2.0 * PI)).round();
        let wrap_ok = i == 3 || i == 5 || k == 0.0;
        wrap_ok && (d - k * 2.0 * PI).abs() < 1e-7
    })
}

#[test]
fn inverse_recovers_the_configuration_in_its_class() {
    let r = robot();
    let arm = &r.arm;
    let mut rng = Lcg(4);
    let mut tested = 0;
    let mut solutions = 0;
    while tested < 2000 {
        let q = rng.joints_within(arm);
        let m = arm.singularity_margins(&q);
        if m.any_below(1e-3, 1e-3, 1e-3) {
            continue; // on a singularity the class is ambiguous
        }
        tested += 1;
        let tip = arm.tip_pose(&q);
        let sols = arm.inverse(&tip);
        let class = arm.class_of(&q);
        let own = sols[class.index()].unwrap_or_else(|| panic!("no {class} solution for {q:?}"));
        assert!(same_up_to_wraps(&own, &q), "{class}: {own:?} vs {q:?}");
        for (i, s) in sols.iter().enumerate() {
            // One class alone is that class of all, to the bit.
            assert_eq!(
                arm.inverse_in(&tip, IkClass::from_index(i)),
                *s,
                "class {i}"
            );
            let Some(s) = s else { continue };
            solutions += 1;
            let (dp, dr) = pose_error(&arm.tip_pose(s), &tip);
            assert!(
                dp < 1e-9 && dr < 1e-9,
                "solution {i} misses by {dp:e} m, {dr:e} rad"
            );
            assert!(arm.within_limits(s), "solution {i} outside limits: {s:?}");
            assert_eq!(
                arm.class_of(s),
                IkClass::from_index(i),
                "class of solution {i}"
            );
        }
    }
    assert!(
        solutions > 4 * tested,
        "too few solutions: {solutions} for {tested} poses"
    );
}

#[test]
fn unreachable_pose_has_no_solution() {
    let r = robot();
    let far = Isometry3::translation(3.0, 0.0, 0.5);
    assert!(r.arm.inverse(&far).iter().all(|s| s.is_none()));
    assert_eq!(r.arm.inverse_in(&far, r.ik_class), None);
}

#[test]
fn ik_class_index_display_serde() {
    for (i, c) in IkClass::ALL.iter().enumerate() {
        assert_eq!(c.index(), i);
        assert_eq!(IkClass::from_index(i), *c);
    }
    let c = IkClass {
        shoulder: Shoulder::Front,
        elbow: Elbow::Up,
        wrist: Wrist::NoFlip,
    };
    assert_eq!(c.index(), 0);
    assert_eq!(c.to_string(), "shoulder front, elbow up, wrist no-flip");
    let back = IkClass {
        shoulder: Shoulder::Back,
        elbow: Elbow::Down,
        wrist: Wrist::Flip,
    };
    assert_eq!(back.index(), 7);
    assert_eq!(back.to_string(), "shoulder back, elbow down, wrist flip");
    let json = serde_json::to_string(&c).unwrap();
    assert_eq!(
        json,
        r#"{"shoulder":"front","elbow":"up","wrist":"no_flip"}"#
    );
    let parsed: IkClass = serde_json::from_str(&json).unwrap();
    assert_eq!(parsed, c);
}

#[test]
fn singularity_margins_and_manipulability() {
    let r = robot();
    let arm = &r.arm;
    // q = 0: wrist singular (q5 = 0), shoulder: wrist centre 0.010 m off the J1 axis,
    // elbow bent by psi3 = atan2(0.020, 0.430) (the forearm offset).
    let m = arm.singularity_margins(&Joints::zeros());
    assert!(m.wrist.abs() < 1e-15);
    assert!((m.shoulder - 0.010).abs() < 1e-12, "{}", m.shoulder);
    assert!(
        (m.elbow - (0.020f64).atan2(0.430)).abs() < 1e-12,
        "{}",
        m.elbow
    );
    // Stretched elbow: q3 = atan2(0.020, 0.430) makes J3 → wrist collinear with J2 → J3.
    let mut q = Joints::new(0.2, 0.6, (0.020f64).atan2(0.430), 0.3, 0.9, 0.1);
    assert!(arm.singularity_margins(&q).elbow < 1e-12);
    let (_, j) = arm.tip_pose_and_jacobian(&q);
    let stretched = manipulability(&j);
    assert!(
        j.determinant().abs() < 1e-12,
        "det at stretched elbow {}",
        j.determinant()
    );
    q[2] = 1.2;
    let (_, j) = arm.tip_pose_and_jacobian(&q);
    assert!(manipulability(&j) > stretched + 1e-3);
    assert!(j.determinant().abs() > 1e-3);
}

#[test]
fn base_transform_places_base_link() {
    let t = base_transform(
        &BasePose {
            x: 1.0,
            y: -2.0,
            theta: PI / 2.0 + 2.0 * PI,
        },
        0.0259,
    );
    let p = t * nalgebra::Point3::new(1.0, 0.0, 0.0);
    assert!(
        (p.coords - Vector3::new(1.0, -1.0, 0.0259)).norm() < 1e-12,
        "{p}"
    );
}

/// The nominal printing pose of the brief: tip pointing down (tip z = −Z), 0.05 m above the
/// floor, 0.55 m to the base's left (+y of base_link), abeam of the arm's J1 axis. Prints every class OPW returns within
/// the limits, and checks that the TOML's class is the measured best: no near-singularity
/// (wrist, elbow ≥ 0.2 rad, shoulder ≥ 0.1 m), then the joint-limit margins compared
/// smallest first (lexicographically on the sorted margins), then manipulability.
#[test]
fn printing_class_is_the_measured_best() {
    let r = robot();
    let arm = &r.arm;
    let z_tip = 0.05 - r.base.link_height;
    // Tip frame: z down; x along base +x (the direction of travel along a wall on the left).
    let rot = nalgebra::UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI);
    let x_j1 = arm.mount().translation.x;
    let tip = Isometry3::from_parts(nalgebra::Translation3::new(x_j1, 0.55, z_tip), rot);
    let mut best: Option<(IkClass, Vec<f64>, f64)> = None;
    for (i, s) in arm.inverse(&tip).iter().enumerate() {
        let c = IkClass::from_index(i);
        let Some(q) = s else {
            println!("{c}: none within limits");
            continue;
        };
        let (_, j) = arm.tip_pose_and_jacobian(q);
        let mu = manipulability(&j);
        let m = arm.singularity_margins(q);
        let margins: Vec<f64> = (0..6)
            .map(|k| (q[k] - arm.lower()[k]).min(arm.upper()[k] - q[k]))
            .collect();
        let worst = margins.iter().cloned().fold(f64::INFINITY, f64::min);
        let worst15 = margins[..5].iter().cloned().fold(f64::INFINITY, f64::min);
        println!(
            "{c}: q = [{:.3}, {:.3}, {:.3}, {:.3}, {:.3}, {:.3}], limit margins [{:.3}, {:.3}, {:.3}, {:.3}, {:.3}, {:.3}] (min {worst:.3}, J1-J5 {worst15:.3}), manipulability {mu:.4}, |det J| {:.4}, singularity wrist {:.3} rad, elbow {:.3} rad, shoulder {:.3} m",
            q[0],
            q[1],
            q[2],
            q[3],
            q[4],
            q[5],
            margins[0],
            margins[1],
            margins[2],
            margins[3],
            margins[4],
            margins[5],
            j.determinant().abs(),
            m.wrist,
            m.elbow,
            m.shoulder
        );
        let ok = !m.any_below(0.2, 0.2, 0.1);
        let mut sorted = margins.clone();
        sorted.sort_by(f64::total_cmp);
        let better = |b: &(IkClass, Vec<f64>, f64)| {
            for (x, y) in sorted.iter().zip(&b.1) {
                if (x - y).abs() > 1e-9 {
                    return x > y;
                }
            }
            mu > b.2 + 1e-9
        };
        if ok && best.as_ref().is_none_or(better) {
            best = Some((c, sorted, mu));
        }
    }
    let (chosen, _, _) = best.expect("some class is usable at the printing pose");
    println!("best: {chosen}");
    assert_eq!(
        r.ik_class, chosen,
        "the TOML class is not the measured best"
    );
}

#[test]
#[ignore = "measurement printout"]
fn printing_band_sweep() {
    let r = robot();
    let arm = &r.arm;
    let rot = nalgebra::UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI);
    for c in [0usize, 1, 4, 5] {
        let class = IkClass::from_index(c);
        for y in [0.40, 0.45, 0.50, 0.55, 0.60, 0.65, 0.70] {
            let mut line = format!("{class} y={y:.2}:");
            for z in [0.05, 0.10, 0.20] {
                let mut worst = (f64::INFINITY, f64::INFINITY, f64::INFINITY, f64::INFINITY);
                for x in [-0.2, 0.0, 0.2] {
                    let tip = Isometry3::from_parts(
                        nalgebra::Translation3::new(x, y, z - r.base.link_height),
                        rot,
                    );
                    match arm.inverse(&tip)[c] {
                        None => worst.0 = -1.0,
                        Some(q) => {
                            let m = arm.singularity_margins(&q);
                            let lim = (0..5)
                                .map(|k| (q[k] - arm.lower()[k]).min(arm.upper()[k] - q[k]))
                                .fold(f64::INFINITY, f64::min);
                            let (_, j) = arm.tip_pose_and_jacobian(&q);
                            worst.0 = worst.0.min(lim);
                            worst.1 = worst.1.min(m.wrist);
                            worst.2 = worst.2.min(m.elbow);
                            worst.3 = worst.3.min(manipulability(&j));
                        }
                    }
                }
                line += &format!(
                    "  z={z:.2} lim {:.2} wr {:.2} el {:.2} mu {:.3} |",
                    worst.0, worst.1, worst.2, worst.3
                );
            }
            println!("{line}");
        }
    }
}

/// On the wrist singularity (q5 = 0) only q4 + q6 is defined; the solver must still return
/// solutions that reproduce the pose.
#[test]
fn inverse_on_the_wrist_singularity_reproduces_the_pose() {
    let r = robot();
    let arm = &r.arm;
    let q = Joints::new(0.3, 0.5, 0.9, 0.4, 0.0, 0.7);
    let tip = arm.tip_pose(&q);
    let sols = arm.inverse(&tip);
    let mut n = 0;
    for s in sols.iter().flatten() {
        n += 1;
        let (dp, dr) = pose_error(&arm.tip_pose(s), &tip);
        assert!(
            dp < 1e-9 && dr < 1e-9,
            "{s:?} misses by {dp:e} m, {dr:e} rad"
        );
    }
    assert!(n >= 2, "only {n} solutions");
    let own = sols[arm.class_of(&q).index()].expect("own class solved");
    let d = own[3] + own[5] - (q[3] + q[5]);
    assert!(
        (d - (d / (2.0 * PI)).round() * 2.0 * PI).abs() < 1e-9,
        "q4 + q6 off by {d}"
    );
}

/// The whole tree from `world`: slow FK through base_x, base_y, base_theta (by name) and the
/// arm, against base_transform(pose, link_height) · tip_pose(q).
#[test]
fn world_pose_through_the_base_joints() {
    let r = robot();
    let u = urdf();
    let mut rng = Lcg(5);
    for _ in 0..100 {
        let q = rng.joints_within(&r.arm);
        let pose = BasePose {
            x: 10.0 * rng.next_f64() - 5.0,
            y: 10.0 * rng.next_f64() - 5.0,
            theta: 40.0 * rng.next_f64() - 20.0,
        };
        let mut path = Vec::new();
        let mut link = "nozzle_tip".to_string();
        while link != "world" {
            let j = u.joints.iter().find(|j| j.child.link == link).unwrap();
            path.push(j.clone());
            link = j.parent.link.clone();
        }
        path.reverse();
        let mut t = ident();
        for j in &path {
            t = mul(&t, &origin(j.origin.xyz.0, j.origin.rpy.0));
            let a = j.axis.xyz.0;
            let value = match j.name.as_str() {
                "base_x" => Some(pose.x),
                "base_y" => Some(pose.y),
                "base_theta" => Some(pose.theta),
                n => n
                    .strip_prefix("joint_")
                    .map(|i| q[i.parse::<usize>().unwrap() - 1]),
            };
            if let Some(v) = value {
                if j.joint_type == urdf_rs::JointType::Prismatic {
                    let mut m = ident();
                    for k in 0..3 {
                        m[k][3] = a[k] * v;
                    }
                    t = mul(&t, &m);
                } else {
                    t = mul(&t, &axis_angle(a, v));
                }
            }
        }
        let fast = base_transform(&pose, r.base.link_height) * r.arm.tip_pose(&q);
        let d = max_diff(&iso_to_m4(&fast), &t);
        assert!(d < 1e-12, "world tip differs by {d:e}");
    }
}

/// Close to the wrist singularity (|q5| from 1e-9 to 1e-3) q4 and q6 are ill-conditioned
/// one by one, but every solution must still reproduce the pose.
#[test]
fn inverse_near_the_wrist_singularity_reproduces_the_pose() {
    let r = robot();
    let arm = &r.arm;
    let mut rng = Lcg(6);
    for k in 0..600 {
        let mut q = rng.joints_within(arm);
        let mag = 10f64.powf(-9.0 + 6.0 * rng.next_f64());
        q[4] = if k % 2 == 0 { mag } else { -mag };
        let tip = arm.tip_pose(&q);
        let sols = arm.inverse(&tip);
        assert!(sols[arm.class_of(&q).index()].is_some() || !arm.within_limits(&q));
        for s in sols.iter().flatten() {
            let (dp, dr) = pose_error(&arm.tip_pose(s), &tip);
            assert!(
                dp < 1e-9 && dr < 1e-9,
                "q5 = {mag:e}: misses by {dp:e} m, {dr:e} rad"
            );
        }
    }
}

/// The class definitions are geometric (see `kinematics::ik_class`): check `class_of` against
/// the link positions. Shoulder front ⇔ the wrist centre is on the +x side of the J1 frame;
/// elbow up ⇔ the elbow lies left of the shoulder → wrist line in the arm plane drawn with the
/// wrist's side to the right (i.e. above it for a horizontal reach); no-flip ⇔ q5 > 0.
#[test]
fn ik_classes_match_their_geometric_definition() {
    let r = robot();
    let arm = &r.arm;
    let mut rng = Lcg(7);
    let mut seen = [0usize; 8];
    for _ in 0..3000 {
        let q = rng.joints_within(arm);
        if arm.singularity_margins(&q).any_below(1e-6, 1e-6, 1e-6) {
            continue;
        }
        let f = arm.link_frames(&q);
        let j1 = f[1];
        let x1 = j1.rotation * Vector3::x();
        let z = Vector3::z();
        let w = arm.wrist_centre(&q).coords;
        let front = (w - j1.translation.vector).dot(&x1) > 0.0;
        let h = if front { x1 } else { -x1 };
        let s = f[2].translation.vector; // J2 origin: the shoulder
        let e = f[3].translation.vector; // J3 origin: the elbow
        let (wu, ww) = ((w - s).dot(&h), (w - s).dot(&z));
        let (eu, ew) = ((e - s).dot(&h), (e - s).dot(&z));
        // Left of the direction S → W (counter-clockwise in the (u, w) plane).
        let up = wu * ew - ww * eu > 0.0;
        let c = arm.class_of(&q);
        assert_eq!(c.shoulder == Shoulder::Front, front, "{q:?}");
        assert_eq!(c.elbow == Elbow::Up, up, "{q:?}");
        assert_eq!(c.wrist == Wrist::NoFlip, q[4] > 0.0, "{q:?}");
        seen[c.index()] += 1;
    }
    assert!(
        seen.iter().all(|n| *n > 0),
        "not every class sampled: {seen:?}"
    );
}
