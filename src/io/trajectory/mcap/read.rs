//! Reading an MCAP export back into a [`Trajectory`], for `verify`, `plot`, `markers` and
//! `simulate`: the container by the `mcap` crate (every chunk's CRC checked), the
//! messages by [`CdrReader`]. Every sample must be in all three streams, at the same time.

use std::path::Path;

use nalgebra::{Point3, Vector3};

use super::cdr::CdrReader;
use super::msgs::{self, BASE_JOINTS_KEY};
use crate::geometry::angle::wrap_angle;
use crate::io::trajectory::Trajectory;
use crate::kinematics::{BasePose, Joints};
use crate::types::{MOVING_JOINTS, OutputError, Sample};

/// The largest difference between the base heading of a `PrintState` and its transform's
/// quaternion, rad: a few rounding steps of `sin`, `cos` and `atan2`.
const YAW_AGREEMENT: f64 = 1e-9;

/// Reads an MCAP file written by [`super::McapSink`].
pub fn read_mcap(path: &Path) -> Result<Trajectory, OutputError> {
    crate::input::note_read(path);
    let bytes = std::fs::read(path).map_err(|source| OutputError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    decode(&bytes).map_err(|message| OutputError::Decode {
        path: path.to_path_buf(),
        message,
    })
}

pub(super) fn decode(bytes: &[u8]) -> Result<Trajectory, String> {
    let mut trajectory = None;
    let mut path = None;
    let mut states = Vec::new();
    let mut base_names = None;
    let stream =
        mcap::MessageStream::new_with_options(bytes, mcap::read::Options::ValidateChunkCrcs.into())
            .map_err(|e| format!("not an MCAP file: {e}"))?;
    for message in stream {
        let message = message.map_err(|e| format!("unreadable MCAP: {e}"))?;
        let channel = &message.channel;
        let schema = channel.schema.as_ref().map(|s| s.name.as_str());
        let expected = match channel.topic.as_str() {
            msgs::ROBOT_DESCRIPTION => msgs::STRING_TYPE,
            msgs::TRAJECTORY => msgs::TRAJECTORY_TYPE,
            msgs::NOZZLE_PATH => msgs::PATH_TYPE,
            msgs::PRINT_STATE => msgs::PRINT_STATE_TYPE,
            _ => continue,
        };
        if schema != Some(expected) || channel.message_encoding != "cdr" {
            return Err(format!(
                "topic {} carries {} in `{}`, not {expected} in CDR",
                channel.topic,
                schema.unwrap_or("no schema"),
                channel.message_encoding
            ));
        }
        let at = |e: String| format!("{} message {}: {e}", channel.topic, message.sequence);
        let mut r = CdrReader::new(&message.data).map_err(at)?;
        match channel.topic.as_str() {
            msgs::TRAJECTORY => {
                base_names = channel.metadata.get(BASE_JOINTS_KEY).cloned();
                once(
                    &mut trajectory,
                    msgs::read_trajectory(&mut r).map_err(at)?,
                    channel,
                )?;
            }
            msgs::NOZZLE_PATH => once(&mut path, msgs::read_path(&mut r).map_err(at)?, channel)?,
            msgs::PRINT_STATE => {
                if message.sequence as usize != states.len() {
                    return Err(at(format!("found where message {} was due", states.len())));
                }
                states.push(msgs::read_state(&mut r).map_err(at)?);
            }
            _ => {}
        }
    }
    let missing = |topic: &str| format!("no message on {topic}");
    let (arm_names, points) = trajectory.ok_or_else(|| missing(msgs::TRAJECTORY))?;
    let poses = path.ok_or_else(|| missing(msgs::NOZZLE_PATH))?;
    let base_names = base_names.ok_or_else(|| {
        format!(
            "the channel of {} has no `{BASE_JOINTS_KEY}`",
            msgs::TRAJECTORY
        )
    })?;
    let names: Vec<String> = base_names
        .split(',')
        .map(str::to_string)
        .chain(arm_names)
        .collect();
    let count = names.len();
    let joint_names: [String; MOVING_JOINTS] = names
        .try_into()
        .map_err(|_| format!("{count} joints, not the {MOVING_JOINTS} of a base and arm"))?;
    if points.len() != poses.len() || points.len() != states.len() {
        return Err(format!(
            "{} trajectory points, {} nozzle poses and {} print states: they must be as many",
            points.len(),
            poses.len(),
            states.len()
        ));
    }
    if points.is_empty() {
        return Err("the trajectory has no samples".into());
    }
    let samples = points
        .iter()
        .zip(&poses)
        .zip(&states)
        .enumerate()
        .map(|(k, ((p, (pose_ns, nozzle)), s))| {
            if p.nanos != msgs::nanos(s.t) || *pose_ns != p.nanos {
                return Err(format!("sample {k}: its times differ between the topics"));
            }
            if wrap_angle(p.base.theta - s.base_yaw).abs() > YAW_AGREEMENT {
                return Err(format!(
                    "sample {k}: the base heading {} rad is not its transform's",
                    s.base_yaw
                ));
            }
            Ok(Sample {
                t: s.t,
                layer: s.layer,
                extruding: s.extruding,
                contour: s.contour,
                base: BasePose {
                    theta: s.base_yaw,
                    ..p.base
                },
                arm: Joints::from(p.arm),
                base_vel: Vector3::from(p.base_vel),
                arm_vel: Joints::from(p.arm_vel),
                nozzle: Point3::from(*nozzle),
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Trajectory {
        joint_names,
        samples,
        stances: None,
    })
}

fn once<T>(slot: &mut Option<T>, value: T, channel: &mcap::Channel) -> Result<(), String> {
    if slot.replace(value).is_some() {
        return Err(format!("more than one message on {}", channel.topic));
    }
    Ok(())
}
