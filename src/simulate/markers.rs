//! Marker layouts: read from a surveyed file, or placed automatically along the base path.

use std::collections::BTreeSet;
use std::path::Path;

use nalgebra::Vector2;

use super::camera::Camera;
use super::{Marker, PlannedSample, SimConfig, SimError};
use crate::kinematics::BasePose;

/// How many future samples a candidate marker is scored over (a longer-lived marker wins).
const LOOKAHEAD: usize = 1500;

/// Places markers on the floor so that at least one is in view, with `auto_marker_margin` to
/// spare on every side, at every planned (nominal) base pose.
///
/// Greedy: walk the plan; whenever no placed marker is comfortably in view, try candidate
/// spots on a grid across the image, and keep the one that stays in view for the most
/// consecutive future samples. Markers are aligned with the base heading at placement and
/// never overlap. Deterministic: no randomness, fixed candidate order. Poses from which the
/// configured camera sees no floor at all get no marker; `simulate` then reports them as
/// blind.
pub fn auto_markers(plan: &[PlannedSample], cfg: &SimConfig) -> Vec<Marker> {
    let cam = Camera::new(cfg);
    let size = cfg.marker_size + 2.0 * cfg.auto_marker_margin;
    let poses: Vec<BasePose> = plan
        .iter()
        .filter(|s| s.base.iter().all(|v| v.is_finite()))
        .map(|s| BasePose::from_array(s.base))
        .collect();
    let zero = Vector2::zeros();
    let grid: Vec<(f64, f64)> = (0..7)
        .flat_map(|i| (0..7).map(move |j| (-0.75 + 0.25 * i as f64, -0.75 + 0.25 * j as f64)))
        .collect();
    let min_gap = cfg.marker_size * std::f64::consts::SQRT_2 + 0.01;
    let mut markers: Vec<Marker> = Vec::new();
    let mut last_seen = 0usize;
    for (k, pose) in poses.iter().enumerate() {
        let cam_xy = cam.world_xy(pose, &zero);
        if markers
            .get(last_seen)
            .is_some_and(|m| cam.sees(pose, &cam_xy, m, size))
        {
            continue;
        }
        if let Some(i) = markers
            .iter()
            .position(|m| cam.sees(pose, &cam_xy, m, size))
        {
            last_seen = i;
            continue;
        }
        let mut best: Option<(usize, Marker)> = None;
        for &(u, v) in &grid {
            let Some(g) = cam.ground_point(u, v) else {
                continue;
            };
            let w = pose.transform_point(&g);
            let m = Marker {
                id: markers.len() as u32,
                x: w.x,
                y: w.y,
                theta: pose.theta,
            };
            if !cam.sees(pose, &cam_xy, &m, size) {
                continue;
            }
            if markers
                .iter()
                .any(|o| (o.x - m.x).hypot(o.y - m.y) < min_gap)
            {
                continue;
            }
            let life = poses[k..]
                .iter()
                .take(LOOKAHEAD)
                .take_while(|p| cam.sees(p, &cam.world_xy(p, &zero), &m, size))
                .count();
            if best.as_ref().is_none_or(|(l, _)| life > *l) {
                best = Some((life, m));
            }
        }
        if let Some((_, m)) = best {
            last_seen = markers.len();
            markers.push(m);
        }
    }
    markers
}

/// Reads a marker file: CSV with the header `id,x,y,theta` (metres, radians, world frame),
/// one marker a line; blank lines and lines starting with `#` are ignored.
pub fn read_markers(path: &Path) -> Result<Vec<Marker>, SimError> {
    crate::input::note_read(path);
    let text = std::fs::read_to_string(path).map_err(|source| SimError::MarkerIo {
        path: path.to_owned(),
        source,
    })?;
    parse_markers(&text).map_err(|(line, reason)| SimError::MarkerFile {
        path: path.to_owned(),
        line,
        reason,
    })
}

/// Parses the marker CSV text; errors carry the 1-based line number.
pub fn parse_markers(text: &str) -> Result<Vec<Marker>, (usize, String)> {
    // Spreadsheets start a UTF-8 CSV with a byte-order mark.
    let text = text.strip_prefix('\u{FEFF}').unwrap_or(text);
    let mut markers = Vec::new();
    let mut ids = BTreeSet::new();
    let mut header_seen = false;
    for (i, raw) in text.lines().enumerate() {
        let line_no = i + 1;
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if !header_seen {
            if fields != ["id", "x", "y", "theta"] {
                return Err((
                    line_no,
                    format!("expected the header `id,x,y,theta`, found `{line}`"),
                ));
            }
            header_seen = true;
            continue;
        }
        if fields.len() != 4 {
            return Err((
                line_no,
                format!("expected 4 fields, found {}", fields.len()),
            ));
        }
        let id: u32 = fields[0].parse().map_err(|_| {
            (
                line_no,
                format!("id `{}` is not a non-negative integer", fields[0]),
            )
        })?;
        let mut v = [0.0; 3];
        for (k, name) in ["x", "y", "theta"].iter().enumerate() {
            v[k] = fields[k + 1]
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| {
                    (
                        line_no,
                        format!("{name} `{}` is not a finite number", fields[k + 1]),
                    )
                })?;
        }
        if !ids.insert(id) {
            return Err((line_no, format!("marker id {id} appears twice")));
        }
        markers.push(Marker {
            id,
            x: v[0],
            y: v[1],
            theta: v[2],
        });
    }
    if !header_seen {
        return Err((
            1,
            "empty marker file: expected the header `id,x,y,theta`".into(),
        ));
    }
    if markers.is_empty() {
        // Nothing to localise by: every camera frame would be blind.
        return Err((
            text.lines().count(),
            "no markers: the file has its header and no marker rows".into(),
        ));
    }
    Ok(markers)
}

/// How many markers of `markers` lie wholly in the camera's view, each with `margin` to spare
/// on every side, at each planned (nominal) base pose.
pub fn nominal_visibility(
    plan: &[PlannedSample],
    markers: &[Marker],
    cfg: &SimConfig,
    margin: f64,
) -> Vec<u32> {
    let cam = Camera::new(cfg);
    let zero = Vector2::zeros();
    let size = cfg.marker_size + 2.0 * margin;
    plan.iter()
        .map(|s| {
            let pose = BasePose::from_array(s.base);
            let cam_xy = cam.world_xy(&pose, &zero);
            markers
                .iter()
                .filter(|m| cam.sees(&pose, &cam_xy, m, size))
                .count() as u32
        })
        .collect()
}

/// Every stretch of time `(start, end)` in which no marker of `markers` lies wholly in the
/// camera's view at the planned (nominal) base poses: the paper's requirement of one visible
/// marker at every instant, checked before anything is simulated.
pub fn nominal_blind_stretches(
    plan: &[PlannedSample],
    markers: &[Marker],
    cfg: &SimConfig,
) -> Vec<(f64, f64)> {
    below_stretches(plan, &nominal_visibility(plan, markers, cfg, 0.0), 1)
}

/// Every stretch of time `(start, end)` in which fewer than `min` markers are in view, from
/// per-sample counts.
pub fn below_stretches(plan: &[PlannedSample], counts: &[u32], min: u32) -> Vec<(f64, f64)> {
    let mut stretches = Vec::new();
    let mut since: Option<f64> = None;
    for (s, &n) in plan.iter().zip(counts) {
        match (n >= min, since) {
            (false, None) => since = Some(s.t),
            (true, Some(t0)) => {
                stretches.push((t0, s.t));
                since = None;
            }
            _ => {}
        }
    }
    if let (Some(t0), Some(last)) = (since, plan.last()) {
        stretches.push((t0, last.t));
    }
    stretches
}
