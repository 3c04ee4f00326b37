//! Reading a trajectory file back, for `verify`, plots and the simulator.

use std::io::Read;
use std::path::Path;

use nalgebra::{Point3, Vector3};

use super::{FLOOR_COLUMNS, header};
use crate::kinematics::{BasePose, Joints, Stance};
use crate::types::{MOVING_JOINTS, OutputError, Sample};

/// Columns before the joints: `t`, `layer`, `extruding`, `contour`.
const PREFIX: usize = 4;

/// Largest magnitude of a position, angle or rate in a trajectory (m, rad, m/s, rad/s): far
/// beyond any print (an unwrapped heading of 10⁶ rad is 160,000 laps), and small enough that
/// the geometry of the checks stays finite. A larger value is a broken file.
const MAX_VALUE: f64 = 1e6;

/// Largest time in a trajectory, s: 10⁹ samples at 10 Hz.
const MAX_TIME: f64 = 1e8;

/// A whole trajectory file in memory.
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory {
    /// Moving joint names from the header, chain order.
    pub joint_names: [String; MOVING_JOINTS],
    /// The rows.
    pub samples: Vec<Sample>,
    /// The base's stance at each row, when the file was planned on an uneven floor (its
    /// `base_z`, `base_roll`, `base_pitch` columns); none: a flat floor.
    pub stances: Option<Vec<Stance>>,
}

/// Reads a trajectory file.
pub fn read_trajectory(path: &Path) -> Result<Trajectory, OutputError> {
    let file = std::fs::File::open(path).map_err(|source| OutputError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    crate::input::note_read(path);
    read_trajectory_from(std::io::BufReader::new(file), path)
}

/// Reads a trajectory from any reader; `path` names it in messages.
pub fn read_trajectory_from(reader: impl Read, path: &Path) -> Result<Trajectory, OutputError> {
    let format = |line: u64, message: String| OutputError::Format {
        path: path.to_path_buf(),
        line,
        message,
    };
    let mut csv = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_reader(reader);
    let head: Vec<String> = csv
        .headers()
        .map_err(|e| format(1, format!("unreadable header: {e}")))?
        .iter()
        .map(str::to_string)
        .collect();
    let flat = PREFIX + 2 * MOVING_JOINTS + 3;
    let on_floor = head.len() == flat + FLOOR_COLUMNS.len();
    if head.len() != flat && !on_floor {
        return Err(format(
            1,
            format!(
                "expected {flat} columns (or {} with the floor's), found {}",
                flat + FLOOR_COLUMNS.len(),
                head.len()
            ),
        ));
    }
    let width = head.len();
    let joint_names: [String; MOVING_JOINTS] = std::array::from_fn(|i| head[PREFIX + i].clone());
    let mut expected = header(&joint_names);
    if on_floor {
        expected.extend(FLOOR_COLUMNS.map(String::from));
    }
    if let Some((i, (got, want))) = head
        .iter()
        .zip(&expected)
        .enumerate()
        .find(|(_, (g, w))| g != w)
    {
        // The joint columns name the joints; the velocity columns are named after them, so a
        // renamed joint column shows first as a velocity column that does not match it.
        let after = if (PREFIX + MOVING_JOINTS..PREFIX + 2 * MOVING_JOINTS).contains(&i) {
            let j = i - MOVING_JOINTS;
            format!(" (named after column {}, `{}`)", j + 1, head[j])
        } else {
            String::new()
        };
        return Err(format(
            1,
            format!(
                "column {} is `{got}` where `{want}` was expected{after}",
                i + 1
            ),
        ));
    }
    let mut samples = Vec::new();
    let mut stances = on_floor.then(Vec::new);
    for (row, record) in csv.records().enumerate() {
        let line = row as u64 + 2;
        let record = record.map_err(|e| format(line, e.to_string()))?;
        if record.len() != width {
            return Err(format(
                line,
                format!("expected {width} fields, found {}", record.len()),
            ));
        }
        samples.push(parse_row(&record, &expected).map_err(|m| format(line, m))?);
        if let Some(st) = &mut stances {
            st.push(parse_stance(&record, &expected, flat).map_err(|m| format(line, m))?);
        }
    }
    if samples.is_empty() {
        return Err(format(2, "the trajectory has no samples".into()));
    }
    Ok(Trajectory {
        joint_names,
        samples,
        stances,
    })
}

/// A number of the row, its column named in an error.
fn number(record: &csv::StringRecord, columns: &[String], i: usize) -> Result<f64, String> {
    let text = &record[i];
    let x: f64 = text
        .trim()
        .parse()
        .map_err(|_| format!("`{}` is not a number: `{text}`", columns[i]))?;
    if !x.is_finite() {
        return Err(format!("`{}` is not finite: `{text}`", columns[i]));
    }
    let limit = if i == 0 { MAX_TIME } else { MAX_VALUE };
    if x.abs() > limit {
        return Err(format!("`{}` is beyond ±{limit:e}: `{text}`", columns[i]));
    }
    Ok(x)
}

/// The floor's columns of a row, from column `first` on.
fn parse_stance(
    record: &csv::StringRecord,
    columns: &[String],
    first: usize,
) -> Result<Stance, String> {
    let num = |i: usize| number(record, columns, first + i);
    Ok(Stance {
        z: num(0)?,
        roll: num(1)?,
        pitch: num(2)?,
    })
}

/// One row of the file, whose columns are named `columns`; or what is wrong with it.
fn parse_row(record: &csv::StringRecord, columns: &[String]) -> Result<Sample, String> {
    let num = |i: usize| number(record, columns, i);
    let whole = |i: usize| {
        record[i].trim().parse::<u32>().map_err(|_| {
            format!(
                "`{}` is not a whole number from 0: `{}`",
                columns[i], &record[i]
            )
        })
    };
    let layer = whole(1)?;
    let extruding = match record[2].trim() {
        "0" => false,
        "1" => true,
        other => return Err(format!("`extruding` must be 0 or 1, found `{other}`")),
    };
    let contour = whole(3)?;
    let j0 = PREFIX;
    let v0 = PREFIX + MOVING_JOINTS;
    let n0 = PREFIX + 2 * MOVING_JOINTS;
    let mut arm_q = Joints::zeros();
    let mut arm_v = Joints::zeros();
    for i in 0..6 {
        arm_q[i] = num(j0 + 3 + i)?;
        arm_v[i] = num(v0 + 3 + i)?;
    }
    Ok(Sample {
        t: num(0)?,
        layer,
        extruding,
        contour,
        base: BasePose {
            x: num(j0)?,
            y: num(j0 + 1)?,
            theta: num(j0 + 2)?,
        },
        arm: arm_q,
        base_vel: Vector3::new(num(v0)?, num(v0 + 1)?, num(v0 + 2)?),
        arm_vel: arm_v,
        nozzle: Point3::new(num(n0)?, num(n0 + 1)?, num(n0 + 2)?),
    })
}
