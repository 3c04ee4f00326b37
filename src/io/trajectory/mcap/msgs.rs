//! The ROS 2 messages of the export: their `ros2msg` definitions (embedded in the file, so a
//! reader needs no ROS installation), topics, and CDR encoders and decoders for the pieces
//! the trajectory streams.

use super::cdr::{CdrReader, CdrWriter};
use super::record::{Channel, Schema};
use crate::kinematics::BasePose;
use crate::types::Sample;

/// Frame of every header: the world, as in the trajectory file.
pub const FRAME: &str = "world";
/// The multi-DOF joint that stands for the base's three planar URDF joints.
pub const BASE_JOINT: &str = "base_planar";

pub const ROBOT_DESCRIPTION: &str = "/robot_description";
pub const TRAJECTORY: &str = "/pwm_plan/trajectory";
pub const NOZZLE_PATH: &str = "/pwm_plan/nozzle_path";
pub const PRINT_STATE: &str = "/pwm_plan/print_state";

pub const STRING_TYPE: &str = "std_msgs/msg/String";
pub const TRAJECTORY_TYPE: &str = "moveit_msgs/msg/RobotTrajectory";
pub const PATH_TYPE: &str = "nav_msgs/msg/Path";
pub const PRINT_STATE_TYPE: &str = "pwm_plan_msgs/msg/PrintState";

/// Channel ids, in the order of [`channels`].
pub const CH_DESCRIPTION: u16 = 1;
pub const CH_TRAJECTORY: u16 = 2;
pub const CH_PATH: u16 = 3;
pub const CH_STATE: u16 = 4;

/// The trajectory channel's metadata key that names the base's URDF joints.
pub const BASE_JOINTS_KEY: &str = "pwm_plan.base_joints";

const HEADER: &str = "builtin_interfaces/Time stamp\nstring frame_id\n";
const TIME: &str = "int32 sec\nuint32 nanosec\n";
const VECTOR3: &str = "float64 x\nfloat64 y\nfloat64 z\n";
const QUATERNION: &str = "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n";

/// Definitions in the `ros2msg` form: the type's own, then each type it uses.
fn definition(own: &str, deps: &[(&str, &str)]) -> String {
    let mut s = own.to_string();
    for (name, text) in deps {
        s.push_str(&"=".repeat(80));
        s.push_str(&format!("\nMSG: {name}\n{text}"));
    }
    s
}

/// The four schemas, ids 1 to 4 in the channels' order.
pub fn schemas() -> Vec<Schema> {
    let header = ("std_msgs/Header", HEADER);
    let time = ("builtin_interfaces/Time", TIME);
    let duration = ("builtin_interfaces/Duration", TIME);
    let vector3 = ("geometry_msgs/Vector3", VECTOR3);
    let quaternion = ("geometry_msgs/Quaternion", QUATERNION);
    let trajectory = definition(
        "trajectory_msgs/JointTrajectory joint_trajectory\n\
         trajectory_msgs/MultiDOFJointTrajectory multi_dof_joint_trajectory\n",
        &[
            (
                "trajectory_msgs/JointTrajectory",
                "std_msgs/Header header\nstring[] joint_names\nJointTrajectoryPoint[] points\n",
            ),
            header,
            time,
            (
                "trajectory_msgs/JointTrajectoryPoint",
                "float64[] positions\nfloat64[] velocities\nfloat64[] accelerations\n\
                 float64[] effort\nbuiltin_interfaces/Duration time_from_start\n",
            ),
            duration,
            (
                "trajectory_msgs/MultiDOFJointTrajectory",
                "std_msgs/Header header\nstring[] joint_names\n\
                 MultiDOFJointTrajectoryPoint[] points\n",
            ),
            (
                "trajectory_msgs/MultiDOFJointTrajectoryPoint",
                "geometry_msgs/Transform[] transforms\ngeometry_msgs/Twist[] velocities\n\
                 geometry_msgs/Twist[] accelerations\nbuiltin_interfaces/Duration time_from_start\n",
            ),
            (
                "geometry_msgs/Transform",
                "Vector3 translation\nQuaternion rotation\n",
            ),
            vector3,
            quaternion,
            ("geometry_msgs/Twist", "Vector3 linear\nVector3 angular\n"),
        ],
    );
    let path = definition(
        "std_msgs/Header header\ngeometry_msgs/PoseStamped[] poses\n",
        &[
            header,
            time,
            (
                "geometry_msgs/PoseStamped",
                "std_msgs/Header header\nPose pose\n",
            ),
            (
                "geometry_msgs/Pose",
                "Point position\nQuaternion orientation\n",
            ),
            ("geometry_msgs/Point", VECTOR3),
            quaternion,
        ],
    );
    let state = "float64 t\nfloat64 base_yaw\nuint32 layer\nuint32 contour\nbool extruding\n";
    vec![
        Schema {
            id: CH_DESCRIPTION,
            name: STRING_TYPE,
            text: "string data\n".into(),
        },
        Schema {
            id: CH_TRAJECTORY,
            name: TRAJECTORY_TYPE,
            text: trajectory,
        },
        Schema {
            id: CH_PATH,
            name: PATH_TYPE,
            text: path,
        },
        Schema {
            id: CH_STATE,
            name: PRINT_STATE_TYPE,
            text: state.into(),
        },
    ]
}

/// rosbag2's record of a topic's QoS: reliable, and latched (transient local) for the
/// messages that come once, so that `ros2 bag play` hands them to late subscribers too.
fn qos(latched: bool) -> String {
    let durability = if latched { 1 } else { 2 };
    format!(
        "- history: 1\n  depth: 1\n  reliability: 1\n  durability: {durability}\n  \
         deadline:\n    sec: 2147483647\n    nsec: 4294967295\n  \
         lifespan:\n    sec: 2147483647\n    nsec: 4294967295\n  liveliness: 1\n  \
         liveliness_lease_duration:\n    sec: 2147483647\n    nsec: 4294967295\n  \
         avoid_ros_namespace_conventions: false\n"
    )
}

/// The four channels; the trajectory's names the base's URDF joints.
pub fn channels(base_joints: &[String]) -> Vec<Channel> {
    let qos = |latched| vec![("offered_qos_profiles", qos(latched))];
    let mut trajectory = qos(true);
    trajectory.push((BASE_JOINTS_KEY, base_joints.join(",")));
    vec![
        Channel {
            id: CH_DESCRIPTION,
            schema: CH_DESCRIPTION,
            topic: ROBOT_DESCRIPTION,
            metadata: qos(true),
        },
        Channel {
            id: CH_TRAJECTORY,
            schema: CH_TRAJECTORY,
            topic: TRAJECTORY,
            metadata: trajectory,
        },
        Channel {
            id: CH_PATH,
            schema: CH_PATH,
            topic: NOZZLE_PATH,
            metadata: qos(true),
        },
        Channel {
            id: CH_STATE,
            schema: CH_STATE,
            topic: PRINT_STATE,
            metadata: qos(false),
        },
    ]
}

/// A plan time in whole nanoseconds: the messages' log times and `time_from_start`.
pub fn nanos(t: f64) -> u64 {
    (t * 1e9).round() as u64
}

fn stamp(w: &mut CdrWriter, ns: u64) {
    w.i32((ns / 1_000_000_000) as i32);
    w.u32((ns % 1_000_000_000) as u32);
}

/// A `std_msgs/Header` at the plan's start or at a sample.
pub fn header(w: &mut CdrWriter, ns: u64) {
    stamp(w, ns);
    w.string(FRAME);
}

/// One `trajectory_msgs/JointTrajectoryPoint`: the arm.
pub fn joint_point(w: &mut CdrWriter, s: &Sample) {
    w.f64s(s.arm.as_slice());
    w.f64s(s.arm_vel.as_slice());
    w.f64s(&[]);
    w.f64s(&[]);
    stamp(w, nanos(s.t));
}

/// One `trajectory_msgs/MultiDOFJointTrajectoryPoint`: the base as a planar joint, its twist
/// in the world frame.
pub fn base_point(w: &mut CdrWriter, s: &Sample) {
    let half = 0.5 * s.base.theta;
    w.u32(1);
    for x in [s.base.x, s.base.y, 0.0, 0.0, 0.0, half.sin(), half.cos()] {
        w.f64(x);
    }
    w.u32(1);
    for x in [s.base_vel.x, s.base_vel.y, 0.0, 0.0, 0.0, s.base_vel.z] {
        w.f64(x);
    }
    w.u32(0);
    stamp(w, nanos(s.t));
}

/// One `geometry_msgs/PoseStamped` of the nozzle path.
pub fn nozzle_pose(w: &mut CdrWriter, s: &Sample) {
    header(w, nanos(s.t));
    for x in [s.nozzle.x, s.nozzle.y, s.nozzle.z, 0.0, 0.0, 0.0, 1.0] {
        w.f64(x);
    }
}

/// One `pwm_plan_msgs/msg/PrintState`.
pub fn print_state(w: &mut CdrWriter, s: &Sample) {
    w.f64(s.t);
    w.f64(s.base.theta);
    w.u32(s.layer);
    w.u32(s.contour);
    w.bool(s.extruding);
}

/// A decoded `PrintState`.
pub struct State {
    pub t: f64,
    pub base_yaw: f64,
    pub layer: u32,
    pub contour: u32,
    pub extruding: bool,
}

pub fn read_state(r: &mut CdrReader) -> Result<State, String> {
    Ok(State {
        t: r.f64()?,
        base_yaw: r.f64()?,
        layer: r.u32()?,
        contour: r.u32()?,
        extruding: r.bool()?,
    })
}

fn read_stamp(r: &mut CdrReader) -> Result<u64, String> {
    let sec = r.i32()?;
    let nanosec = r.u32()?;
    if sec < 0 || nanosec >= 1_000_000_000 {
        return Err(format!(
            "time {sec} s {nanosec} ns is not a time since the start"
        ));
    }
    Ok(sec as u64 * 1_000_000_000 + u64::from(nanosec))
}

fn read_header(r: &mut CdrReader) -> Result<u64, String> {
    let ns = read_stamp(r)?;
    let frame = r.string()?;
    if frame != FRAME {
        return Err(format!("frame `{frame}`, not `{FRAME}`"));
    }
    Ok(ns)
}

/// A decoded point of both trajectories: the arm's positions and velocities, the base's
/// pose and world twist, and its time.
pub struct Point {
    pub arm: [f64; 6],
    pub arm_vel: [f64; 6],
    pub base: BasePose,
    pub base_vel: [f64; 3],
    pub nanos: u64,
}

fn six(xs: Vec<f64>, what: &str) -> Result<[f64; 6], String> {
    let n = xs.len();
    xs.try_into()
        .map_err(|_| format!("{what}: {n} values, not the arm's 6"))
}

/// A whole `RobotTrajectory`: the arm's joint names, the base joint's, and every point.
pub fn read_trajectory(r: &mut CdrReader) -> Result<(Vec<String>, Vec<Point>), String> {
    read_header(r)?;
    let names = r.strings()?;
    let n = r.len()?;
    let mut points = Vec::with_capacity(n.min(1 << 20));
    for k in 0..n {
        let at = |e: String| format!("joint point {k}: {e}");
        let arm = six(r.f64s().map_err(at)?, "positions").map_err(at)?;
        let arm_vel = six(r.f64s().map_err(at)?, "velocities").map_err(at)?;
        r.f64s().map_err(at)?;
        r.f64s().map_err(at)?;
        let nanos = read_stamp(r).map_err(at)?;
        points.push(Point {
            arm,
            arm_vel,
            base: BasePose::default(),
            base_vel: [0.0; 3],
            nanos,
        });
    }
    read_header(r)?;
    let base_names = r.strings()?;
    if base_names != [BASE_JOINT] {
        return Err(format!(
            "multi-DOF joints {base_names:?}, not [{BASE_JOINT}]"
        ));
    }
    let m = r.len()?;
    if m != n {
        return Err(format!("{m} base points for {n} arm points"));
    }
    for (k, p) in points.iter_mut().enumerate() {
        let at = |e: String| format!("base point {k}: {e}");
        let one = |r: &mut CdrReader, what: &str| match r.len().map_err(at)? {
            1 => Ok(()),
            c => Err(at(format!("{c} {what}, not 1"))),
        };
        one(r, "transforms")?;
        let mut pose = [0.0; 7];
        for x in &mut pose {
            *x = r.f64().map_err(at)?;
        }
        one(r, "velocities")?;
        let mut twist = [0.0; 6];
        for x in &mut twist {
            *x = r.f64().map_err(at)?;
        }
        r.len().map_err(at)?;
        if read_stamp(r).map_err(at)? != p.nanos {
            return Err(at("its time differs from the arm point's".into()));
        }
        p.base = BasePose {
            x: pose[0],
            y: pose[1],
            theta: 2.0 * pose[5].atan2(pose[6]),
        };
        p.base_vel = [twist[0], twist[1], twist[5]];
    }
    Ok((names, points))
}

/// A whole `nav_msgs/Path`: each pose's time and position.
pub fn read_path(r: &mut CdrReader) -> Result<Vec<(u64, [f64; 3])>, String> {
    read_header(r)?;
    let n = r.len()?;
    let mut poses = Vec::with_capacity(n.min(1 << 20));
    for k in 0..n {
        let at = |e: String| format!("pose {k}: {e}");
        let ns = read_header(r).map_err(at)?;
        let mut pose = [0.0; 7];
        for x in &mut pose {
            *x = r.f64().map_err(at)?;
        }
        poses.push((ns, [pose[0], pose[1], pose[2]]));
    }
    Ok(poses)
}
