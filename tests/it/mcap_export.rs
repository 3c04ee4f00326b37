//! The MCAP export, read by readers we did not write: the `mcap` crate for the container and
//! the `cdr` crate (serde) for the messages, into structs that follow the ROS 2 definitions.
//! Every point must be the CSV's of the same plan, to the last bit.

use std::path::Path;

use serde::Deserialize;

use crate::common::{Csv, Scratch, pwm_plan};

#[derive(Deserialize)]
struct Time {
    sec: i32,
    nanosec: u32,
}

#[derive(Deserialize)]
struct Header {
    stamp: Time,
    frame_id: String,
}

#[derive(Deserialize)]
struct JointTrajectoryPoint {
    positions: Vec<f64>,
    velocities: Vec<f64>,
    accelerations: Vec<f64>,
    effort: Vec<f64>,
    time_from_start: Time,
}

#[derive(Deserialize)]
struct JointTrajectory {
    header: Header,
    joint_names: Vec<String>,
    points: Vec<JointTrajectoryPoint>,
}

#[derive(Deserialize)]
struct Vector3 {
    x: f64,
    y: f64,
    z: f64,
}

#[derive(Deserialize)]
struct Quaternion {
    x: f64,
    y: f64,
    z: f64,
    w: f64,
}

#[derive(Deserialize)]
struct Transform {
    translation: Vector3,
    rotation: Quaternion,
}

#[derive(Deserialize)]
struct Twist {
    linear: Vector3,
    angular: Vector3,
}

#[derive(Deserialize)]
struct MultiDofPoint {
    transforms: Vec<Transform>,
    velocities: Vec<Twist>,
    accelerations: Vec<Twist>,
    time_from_start: Time,
}

#[derive(Deserialize)]
struct MultiDofTrajectory {
    header: Header,
    joint_names: Vec<String>,
    points: Vec<MultiDofPoint>,
}

#[derive(Deserialize)]
struct RobotTrajectory {
    joint_trajectory: JointTrajectory,
    multi_dof_joint_trajectory: MultiDofTrajectory,
}

#[derive(Deserialize)]
struct Pose {
    position: Vector3,
    orientation: Quaternion,
}

#[derive(Deserialize)]
struct PoseStamped {
    header: Header,
    pose: Pose,
}

#[derive(Deserialize)]
struct NavPath {
    header: Header,
    poses: Vec<PoseStamped>,
}

#[derive(Deserialize)]
struct PrintState {
    t: f64,
    base_yaw: f64,
    layer: u32,
    contour: u32,
    extruding: bool,
}

#[derive(Deserialize)]
struct RosString {
    data: String,
}

/// What the export holds, by topic.
struct Export {
    description: String,
    trajectory: RobotTrajectory,
    path: NavPath,
    states: Vec<PrintState>,
    schemas: Vec<(String, String)>,
    base_joints: String,
}

fn read_export(bytes: &[u8]) -> Export {
    let mut description = None;
    let mut trajectory = None;
    let mut path = None;
    let mut states = Vec::new();
    let mut schemas = Vec::new();
    let mut base_joints = None;
    let crcs = mcap::read::Options::ValidateChunkCrcs.into();
    for m in mcap::MessageStream::new_with_options(bytes, crcs).unwrap() {
        let m = m.unwrap();
        assert_eq!(m.channel.message_encoding, "cdr");
        let schema = m.channel.schema.as_ref().unwrap();
        assert_eq!(schema.encoding, "ros2msg");
        let entry = (m.channel.topic.clone(), schema.name.clone());
        if !schemas.contains(&entry) {
            schemas.push(entry);
        }
        match m.channel.topic.as_str() {
            "/robot_description" => {
                description = Some(cdr::deserialize::<RosString>(&m.data).unwrap().data)
            }
            "/pwm_plan/trajectory" => {
                base_joints = m.channel.metadata.get("pwm_plan.base_joints").cloned();
                trajectory = Some(cdr::deserialize::<RobotTrajectory>(&m.data).unwrap());
            }
            "/pwm_plan/nozzle_path" => path = Some(cdr::deserialize::<NavPath>(&m.data).unwrap()),
            "/pwm_plan/print_state" => {
                assert_eq!(m.sequence as usize, states.len());
                assert_eq!(m.log_time, m.publish_time);
                let s: PrintState = cdr::deserialize(&m.data).unwrap();
                assert_eq!(m.log_time, (s.t * 1e9).round() as u64);
                states.push(s);
            }
            other => panic!("unexpected topic {other}"),
        }
    }
    Export {
        description: description.unwrap(),
        trajectory: trajectory.unwrap(),
        path: path.unwrap(),
        states,
        schemas,
        base_joints: base_joints.unwrap(),
    }
}

/// Plans one layer of the paper specimen into `name`; returns the file's bytes.
fn plan(s: &Scratch, name: &str, extra: &[&str]) -> Vec<u8> {
    pwm_plan(s.dir.path())
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/paper-specimen.svg"))
        .args(["--layers", "1", "--no-speed-search", "-q", "-o", name])
        .args(["--report", &format!("{name}.json")])
        .args(extra)
        .assert()
        .success();
    std::fs::read(s.path(name)).unwrap()
}

fn same(a: f64, b: f64, what: &str, k: usize) {
    assert_eq!(a.to_bits(), b.to_bits(), "{what} at row {k}: {a} vs {b}");
}

#[test]
fn an_independent_reader_gets_the_csv_of_the_same_plan_to_the_last_bit() {
    let s = Scratch::new();
    plan(&s, "plan.csv", &[]);
    let bytes = plan(&s, "plan.mcap", &[]);
    // The format follows the extension; `--format` overrides it.
    assert_eq!(plan(&s, "other.bin", &["--format", "mcap"]), bytes);
    assert_eq!(&bytes[..8], b"\x89MCAP0\r\n");
    let csv = Csv::read(&s.path("plan.csv"));
    let e = read_export(&bytes);
    let urdf = std::fs::read_to_string(crate::common::URDF).unwrap();
    assert_eq!(e.description, urdf);
    assert_eq!(e.base_joints, "base_x,base_y,base_theta");
    let mut types: Vec<(&str, &str)> = e
        .schemas
        .iter()
        .map(|(topic, t)| (topic.as_str(), t.as_str()))
        .collect();
    types.sort();
    assert_eq!(
        types,
        [
            ("/pwm_plan/nozzle_path", "nav_msgs/msg/Path"),
            ("/pwm_plan/print_state", "pwm_plan_msgs/msg/PrintState"),
            ("/pwm_plan/trajectory", "moveit_msgs/msg/RobotTrajectory"),
            ("/robot_description", "std_msgs/msg/String"),
        ]
    );
    let arm = &e.trajectory.joint_trajectory;
    let base = &e.trajectory.multi_dof_joint_trajectory;
    let arm_joints: Vec<String> = csv.header[7..13].to_vec();
    assert_eq!(arm.joint_names, arm_joints);
    assert_eq!(base.joint_names, ["base_planar"]);
    for h in [&arm.header, &base.header, &e.path.header] {
        assert_eq!(
            (h.stamp.sec, h.stamp.nanosec, h.frame_id.as_str()),
            (0, 0, "world")
        );
    }
    let n = csv.len();
    assert!(n > 1000, "{n} rows");
    assert_eq!(arm.points.len(), n);
    assert_eq!(base.points.len(), n);
    assert_eq!(e.path.poses.len(), n);
    assert_eq!(e.states.len(), n);
    let col = |name: &str| csv.col(name);
    for k in 0..n {
        let t = col("t")[k];
        let ns = (t * 1e9).round() as u64;
        let at = |d: &Time| d.sec as u64 * 1_000_000_000 + u64::from(d.nanosec);
        let (p, b, pose, st) = (
            &arm.points[k],
            &base.points[k],
            &e.path.poses[k],
            &e.states[k],
        );
        assert_eq!(at(&p.time_from_start), ns);
        assert_eq!(at(&b.time_from_start), ns);
        assert_eq!(at(&pose.header.stamp), ns);
        same(st.t, t, "t", k);
        for (i, j) in arm_joints.iter().enumerate() {
            same(p.positions[i], col(j)[k], j, k);
            same(p.velocities[i], col(&format!("{j}_vel"))[k], j, k);
        }
        assert!(p.accelerations.is_empty() && p.effort.is_empty());
        let (tf, tw) = (&b.transforms[0], &b.velocities[0]);
        assert_eq!((b.transforms.len(), b.velocities.len()), (1, 1));
        assert!(b.accelerations.is_empty());
        same(tf.translation.x, col("base_x")[k], "base_x", k);
        same(tf.translation.y, col("base_y")[k], "base_y", k);
        assert_eq!(
            (tf.translation.z, tf.rotation.x, tf.rotation.y),
            (0.0, 0.0, 0.0)
        );
        let theta = col("base_theta")[k];
        same(st.base_yaw, theta, "base_theta", k);
        let yaw = 2.0 * tf.rotation.z.atan2(tf.rotation.w);
        let wrapped = (yaw - theta) / std::f64::consts::TAU;
        assert!((wrapped - wrapped.round()).abs() < 1e-12, "yaw at row {k}");
        same(tw.linear.x, col("base_x_vel")[k], "base_x_vel", k);
        same(tw.linear.y, col("base_y_vel")[k], "base_y_vel", k);
        same(tw.angular.z, col("base_theta_vel")[k], "base_theta_vel", k);
        assert_eq!((tw.linear.z, tw.angular.x, tw.angular.y), (0.0, 0.0, 0.0));
        same(pose.pose.position.x, col("nozzle_x")[k], "nozzle_x", k);
        same(pose.pose.position.y, col("nozzle_y")[k], "nozzle_y", k);
        same(pose.pose.position.z, col("nozzle_z")[k], "nozzle_z", k);
        let q = &pose.pose.orientation;
        assert_eq!((q.x, q.y, q.z, q.w), (0.0, 0.0, 0.0, 1.0));
        assert_eq!(pose.header.frame_id, "world");
        assert_eq!(f64::from(st.layer), col("layer")[k]);
        assert_eq!(f64::from(st.contour), col("contour")[k]);
        assert_eq!(f64::from(u8::from(st.extruding)), col("extruding")[k]);
    }
    // The summary indexes every chunk and counts every message.
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let stats = summary.stats.unwrap();
    assert_eq!(stats.message_count, n as u64 + 3);
    assert_eq!(stats.channel_count, 4);
    assert!(summary.chunk_indexes.len() >= 3);
}

/// The chunk holding byte `at` of an MCAP file: the offset of its CRC field.
fn chunk_crc_at(bytes: &[u8], at: usize) -> usize {
    let mut pos = 8;
    loop {
        let op = bytes[pos];
        let len = u64::from_le_bytes(bytes[pos + 1..pos + 9].try_into().unwrap()) as usize;
        if op == 0x06 && (pos..pos + 9 + len).contains(&at) {
            return pos + 9 + 24;
        }
        pos += 9 + len;
    }
}

#[test]
fn verify_accepts_the_export_and_refuses_it_changed_by_one_joint_value() {
    let s = Scratch::new();
    plan(&s, "plan.csv", &[]);
    let bytes = plan(&s, "plan.mcap", &[]);
    let verify = |name: &str| {
        let out = pwm_plan(s.dir.path())
            .args(["verify", name])
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&out.stdout).into_owned()
            + &String::from_utf8_lossy(&out.stderr);
        (out.status.code().unwrap(), text)
    };
    let (code, text) = verify("plan.mcap");
    assert_eq!(code, 0, "{text}");
    // Under a CSV's name it is still read as MCAP, by its magic bytes.
    std::fs::write(s.path("named.csv"), &bytes).unwrap();
    let (code, text) = verify("named.csv");
    assert_eq!(code, 0, "{text}");
    // `plot` reads it as it reads the CSV.
    pwm_plan(s.dir.path())
        .args(["plot", "plan.mcap", "-o", "figures"])
        .assert()
        .success();
    assert!(std::fs::read_dir(s.path("figures")).unwrap().count() > 4);
    // One J2 position of row 200 moved by 0.01 rad, the chunk's CRC and the data section's
    // cleared (0: not computed) so that the container still reads: verify's checks must
    // find it.
    let csv = Csv::read(&s.path("plan.csv"));
    let j2 = csv.header[8].clone();
    let value = csv.col(&j2)[200].to_le_bytes();
    let hits: Vec<usize> = bytes
        .windows(8)
        .enumerate()
        .filter(|(_, w)| *w == value)
        .map(|(i, _)| i)
        .collect();
    assert!(!hits.is_empty());
    let mut changed = bytes.clone();
    let at = hits[0];
    changed[at..at + 8].copy_from_slice(&(csv.col(&j2)[200] + 0.01).to_le_bytes());
    let crc = chunk_crc_at(&changed, at);
    changed[crc..crc + 4].fill(0);
    let data_end = changed.len() - 8 - 29 - summary_len(&changed) - 13;
    assert_eq!(changed[data_end], 0x0F);
    changed[data_end + 9..data_end + 13].fill(0);
    std::fs::write(s.path("changed.mcap"), &changed).unwrap();
    let (code, text) = verify("changed.mcap");
    assert_eq!(code, 7, "{text}");
    // A byte changed under an intact CRC: the file cannot be read (exit 8).
    let mut flipped = bytes.clone();
    flipped[at] ^= 1;
    std::fs::write(s.path("flipped.mcap"), &flipped).unwrap();
    let (code, text) = verify("flipped.mcap");
    assert_eq!(code, 8, "{text}");
    assert!(text.contains("flipped.mcap"), "{text}");
}

/// Bytes from the summary's start to the footer.
fn summary_len(bytes: &[u8]) -> usize {
    let footer = bytes.len() - 8 - 29;
    let start = u64::from_le_bytes(bytes[footer + 9..footer + 17].try_into().unwrap()) as usize;
    footer - start
}
