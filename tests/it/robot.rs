//! Robot loading: the built-in robot and every kind of bad input gives the expected
//! `RobotError` variant (never a panic), naming the file and field or joint.

use pwm_plan::kinematics::{Elbow, IkClass, Shoulder, Wrist};
use pwm_plan::robot::{Robot, RobotError};
use std::path::Path;

const TOML: &str = include_str!("../../robots/ridgeback_vs087.toml");
const URDF: &str = include_str!("../../robots/ridgeback_vs087.urdf");

fn load(toml: &str, urdf: &str) -> Result<Robot, RobotError> {
    Robot::from_strs(toml, urdf, "test.toml")
}

fn replace_once(s: &str, from: &str, to: &str) -> String {
    assert_eq!(s.matches(from).count(), 1, "`{from}` must occur once");
    s.replacen(from, to, 1)
}

#[test]
// The limits are the sourced decimal values (FACTS §2), not π or 2π.
#[allow(clippy::approx_constant)]
fn builtin_loads_with_the_expected_values() {
    let r = Robot::builtin().expect("built-in robot");
    assert_eq!(r.source, "built-in");
    assert_eq!(r.name, "Clearpath Ridgeback + Denso VS-087");
    let names: Vec<&str> = r.joint_names.iter().map(String::as_str).collect();
    assert_eq!(
        names,
        [
            "base_x",
            "base_y",
            "base_theta",
            "joint_1",
            "joint_2",
            "joint_3",
            "joint_4",
            "joint_5",
            "joint_6"
        ]
    );
    assert_eq!(r.base.link_height, 0.0259);
    assert_eq!((r.base.length, r.base.width), (0.960, 0.793));
    assert_eq!(r.base.max_velocity.as_slice(), &[1.1, 1.1, 2.0]);
    assert_eq!(r.base.max_acceleration.as_slice(), &[1.0, 1.0, 1.0]);
    assert_eq!(
        r.ik_class,
        IkClass {
            shoulder: Shoulder::Back,
            elbow: Elbow::Up,
            wrist: Wrist::Flip
        }
    );
    // FACTS §2: hardware position limits (J3 from vs087.urdf), velocity = min(set A, set B).
    let lower = [
        -2.96706, -1.745329, -2.32129, -4.712389, -2.094395, -6.283185,
    ];
    let upper = [2.96706, 2.356194, 2.61799, 4.712389, 2.094395, 6.283185];
    let vel = [3.14159, 2.61799, 2.85833, 3.92699, 3.02169, 6.28319];
    assert_eq!(r.arm.lower().as_slice(), &lower);
    assert_eq!(r.arm.upper().as_slice(), &upper);
    assert_eq!(r.arm.max_velocity().as_slice(), &vel);
    // The nozzle: tip 0.25 m along the flange z axis, no rotation.
    let tool = r.arm.tool();
    assert!((tool.translation.vector - nalgebra::Vector3::new(0.0, 0.0, 0.25)).norm() < 1e-15);
    assert!(tool.rotation.angle() < 1e-15);
    assert_eq!(r.process.rate, 100.0);
    assert_eq!(r.planning.base_offset, None);
    assert!(r.urdf.links.iter().any(|l| l.name == "nozzle_tip"));
}

#[test]
fn from_file_resolves_the_urdf_next_to_the_toml() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/ridgeback_vs087.toml");
    let r = Robot::from_file(&path).expect("robot file loads");
    assert_eq!(r.source, path.display().to_string());
    // Copy to a temp dir to show the URDF path is relative to the TOML, not the cwd.
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("r.toml"), TOML).unwrap();
    std::fs::write(dir.path().join("ridgeback_vs087.urdf"), URDF).unwrap();
    std::fs::write(
        dir.path().join("ridgeback_vs087.collision.toml"),
        include_str!("../../robots/ridgeback_vs087.collision.toml"),
    )
    .unwrap();
    // The meshes the URDF names, beside it (the robot checks its meshes).
    let meshes = dir.path().join("meshes");
    std::fs::create_dir(&meshes).unwrap();
    for f in std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/robots/meshes")).unwrap() {
        let f = f.unwrap().path();
        std::fs::copy(&f, meshes.join(f.file_name().unwrap())).unwrap();
    }
    Robot::from_file(&dir.path().join("r.toml")).expect("copied robot loads");
}

#[test]
fn missing_toml_file_is_an_io_error() {
    let e = Robot::from_file(Path::new("/nonexistent/robot.toml")).unwrap_err();
    assert!(
        matches!(
            e,
            RobotError::Io {
                what: "robot file",
                ..
            }
        ),
        "{e:?}"
    );
    assert!(e.to_string().contains("/nonexistent/robot.toml"), "{e}");
}

#[test]
fn missing_urdf_file_is_an_io_error() {
    let dir = tempfile::tempdir().unwrap();
    let toml = replace_once(
        TOML,
        "urdf = \"ridgeback_vs087.urdf\"",
        "urdf = \"gone.urdf\"",
    );
    std::fs::write(dir.path().join("r.toml"), toml).unwrap();
    let e = Robot::from_file(&dir.path().join("r.toml")).unwrap_err();
    assert!(matches!(e, RobotError::Io { what: "URDF", .. }), "{e:?}");
    assert!(e.to_string().contains("gone.urdf"), "{e}");
}

#[test]
fn unknown_toml_field_is_rejected_by_name() {
    let toml = replace_once(
        TOML,
        "ik_centring_rate = 0.5",
        "ik_centring_rate = 0.5\nik_centring_rat = 0.5",
    );
    let e = load(&toml, URDF).unwrap_err();
    assert!(matches!(e, RobotError::Toml { .. }), "{e:?}");
    let msg = e.to_string();
    assert!(
        msg.contains("test.toml") && msg.contains("ik_centring_rat`"),
        "{msg}"
    );
}

#[test]
fn missing_toml_field_is_rejected_by_name() {
    let toml = replace_once(TOML, "layer_ramp = 0.05", "");
    let e = load(&toml, URDF).unwrap_err();
    assert!(matches!(e, RobotError::Toml { .. }), "{e:?}");
    assert!(e.to_string().contains("layer_ramp"), "{e}");
}

#[test]
fn wrong_toml_type_is_rejected() {
    let toml = replace_once(TOML, "speed = 0.10", "speed = \"fast\"");
    let e = load(&toml, URDF).unwrap_err();
    assert!(matches!(e, RobotError::Toml { .. }), "{e:?}");
    assert!(e.to_string().contains("speed"), "{e}");
}

#[test]
fn invalid_ik_class_is_rejected() {
    let toml = replace_once(TOML, "elbow = \"up\"", "elbow = \"sideways\"");
    let e = load(&toml, URDF).unwrap_err();
    assert!(matches!(e, RobotError::Toml { .. }), "{e:?}");
    assert!(e.to_string().contains("sideways"), "{e}");
}

#[test]
fn out_of_range_value_names_the_field() {
    let toml = replace_once(TOML, "ik_centring_rate = 0.5", "ik_centring_rate = -1.5");
    let e = load(&toml, URDF).unwrap_err();
    match &e {
        RobotError::InvalidValue { field, value, .. } => {
            assert_eq!(field, "planning.ik_centring_rate");
            assert_eq!(*value, -1.5);
        }
        other => panic!("{other:?}"),
    }
    let toml = replace_once(
        TOML,
        "max_velocity = [1.1, 1.1, 2.0]",
        "max_velocity = [1.1, 0.0, 2.0]",
    );
    let e = load(&toml, URDF).unwrap_err();
    assert!(
        matches!(&e, RobotError::InvalidValue { field, .. } if field == "base.max_velocity[1]"),
        "{e:?}"
    );
}

/// A park configuration outside the limits names the joint and its value.
#[test]
fn a_park_outside_the_limits_names_its_joint() {
    let toml = replace_once(
        TOML,
        "park = [-1.5708, -0.8, -1.9,",
        "park = [-1.5708, -3.0, -1.9,",
    );
    match load(&toml, URDF).unwrap_err() {
        RobotError::InvalidValue { field, value, .. } => {
            assert_eq!((field.as_str(), value), ("arm.park[1]", -3.0));
        }
        other => panic!("{other:?}"),
    }
}

/// A park configuration in another IK class names both classes.
#[test]
fn a_park_in_another_ik_class_names_both_classes() {
    let toml = replace_once(TOML, "0.0, -0.44, 1.5708]", "0.0, 0.44, 1.5708]");
    let e = load(&toml, URDF).unwrap_err();
    match &e {
        RobotError::ParkClass { park, printing, .. } => assert_ne!(park, printing),
        other => panic!("{other:?}"),
    }
    let m = e.to_string();
    assert!(
        m.contains("arm.park is in IK class shoulder back, elbow up, wrist no-flip")
            && m.contains("not the printing class shoulder back, elbow up, wrist flip")
            && !m.contains("NaN"),
        "{m}"
    );
}

/// A floor tilt limit of a right angle or more is not a slope the base can stand on.
#[test]
fn a_floor_tilt_limit_of_90_degrees_is_refused() {
    for (limit, refused) in [("89.0", false), ("90.0", true), ("120.0", true)] {
        let toml = replace_once(
            TOML,
            "max_floor_tilt = 3.0",
            &format!("max_floor_tilt = {limit}"),
        );
        match load(&toml, URDF) {
            Err(RobotError::InvalidValue { field, .. }) if refused => {
                assert_eq!(field, "base.max_floor_tilt")
            }
            Ok(_) if !refused => {}
            other => panic!("{limit}: {:?}", other.map(|_| ())),
        }
    }
}

#[test]
fn opw_mismatch_is_detected() {
    let toml = replace_once(TOML, "c2 = 0.445", "c2 = 0.450");
    let e = load(&toml, URDF).unwrap_err();
    match &e {
        RobotError::OpwMismatch { position_error, .. } => {
            assert!(*position_error > 1e-3, "{e}")
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn malformed_urdf_is_a_urdf_error() {
    let e = load(TOML, "<robot name=\"x\"><link name=\"world\"></robot").unwrap_err();
    assert!(matches!(e, RobotError::Urdf { .. }), "{e:?}");
}

#[test]
fn urdf_without_nozzle_tip_is_rejected() {
    let urdf = URDF.replace("nozzle_tip", "nozzle_end");
    let e = load(TOML, &urdf).unwrap_err();
    assert!(
        matches!(&e, RobotError::MissingLink { link, .. } if link == "nozzle_tip"),
        "{e:?}"
    );
}

#[test]
fn wrong_joint_type_is_rejected() {
    let urdf = replace_once(
        URDF,
        "<joint name=\"joint_3\" type=\"revolute\">",
        "<joint name=\"joint_3\" type=\"prismatic\">",
    );
    let e = load(TOML, &urdf).unwrap_err();
    match &e {
        RobotError::JointType {
            joint,
            expected,
            found,
            ..
        } => {
            assert_eq!(joint, "joint_3");
            assert_eq!(*expected, "revolute");
            assert_eq!(found, "prismatic");
        }
        other => panic!("{other:?}"),
    }
    let urdf = replace_once(
        URDF,
        "<joint name=\"base_y\" type=\"prismatic\">",
        "<joint name=\"base_y\" type=\"revolute\">",
    );
    let e = load(TOML, &urdf).unwrap_err();
    assert!(
        matches!(&e, RobotError::JointType { joint, .. } if joint == "base_y"),
        "{e:?}"
    );
}

#[test]
fn wrong_base_axis_is_rejected() {
    // base_x is the first `axis xyz="1 0 0"` in the file.
    let urdf = URDF.replacen("<axis xyz=\"1 0 0\"/>", "<axis xyz=\"0 1 0\"/>", 1);
    let e = load(TOML, &urdf).unwrap_err();
    assert!(
        matches!(&e, RobotError::JointAxis { joint, .. } if joint == "base_x"),
        "{e:?}"
    );
}

#[test]
fn renamed_base_joint_is_rejected() {
    let urdf = URDF.replace("\"base_theta\"", "\"base_yaw\"");
    let e = load(TOML, &urdf).unwrap_err();
    assert!(
        matches!(&e, RobotError::JointName { expected: "base_theta", found, .. } if found == "base_yaw"),
        "{e:?}"
    );
}

#[test]
fn bad_limits_are_rejected() {
    let urdf = replace_once(
        URDF,
        "lower=\"-2.094395\" upper=\"2.094395\"",
        "lower=\"2.094395\" upper=\"-2.094395\"",
    );
    let e = load(TOML, &urdf).unwrap_err();
    assert!(
        matches!(&e, RobotError::Limit { joint, .. } if joint == "joint_5"),
        "{e:?}"
    );
    let urdf = replace_once(URDF, "velocity=\"3.02169\"", "velocity=\"0\"");
    let e = load(TOML, &urdf).unwrap_err();
    assert!(
        matches!(&e, RobotError::Limit { joint, .. } if joint == "joint_5"),
        "{e:?}"
    );
}

#[test]
fn extra_arm_joint_is_rejected() {
    let urdf = replace_once(
        URDF,
        "<joint name=\"nozzle_joint\" type=\"fixed\">",
        "<joint name=\"nozzle_joint\" type=\"revolute\"><axis xyz=\"0 0 1\"/><limit lower=\"-1\" upper=\"1\" velocity=\"1\"/>",
    );
    let e = load(TOML, &urdf).unwrap_err();
    assert!(
        matches!(e, RobotError::ArmJointCount { found: 7, .. }),
        "{e:?}"
    );
}

#[test]
fn tilted_base_is_rejected() {
    let urdf = replace_once(
        URDF,
        "<origin xyz=\"0 0 0.0259\" rpy=\"0 0 0\"/>",
        "<origin xyz=\"0 0 0.0259\" rpy=\"0.1 0 0\"/>",
    );
    let e = load(TOML, &urdf).unwrap_err();
    assert!(
        matches!(&e, RobotError::BaseFrame { joint, .. } if joint == "base_theta"),
        "{e:?}"
    );
}

#[test]
fn link_frame_names_follow_the_urdf() {
    let r = Robot::builtin().unwrap();
    assert_eq!(
        r.link_frame_names(),
        [
            "arm_base_link",
            "J1",
            "J2",
            "J3",
            "J4",
            "J5",
            "J6",
            "nozzle_tip"
        ]
    );
}
