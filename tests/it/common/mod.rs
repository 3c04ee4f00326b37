//! Helpers shared by the integration tests: run the binary, read its CSV by column name, and
//! replay it through an independent kinematics library.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use assert_cmd::Command;

/// The built-in robot's URDF, replayed by the `k` crate (its own URDF parser and nalgebra).
pub const URDF: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/ridgeback_vs087.urdf");

/// PrusaSlicer's G-code of a column of 120 mm centreline diameter about (0.3, 0.3) m: too
/// small for the base to drive around.
pub const SMALL_COLUMN: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/data/slicers/prusaslicer/column-small.gcode"
);

/// A trajectory CSV, column by column.
pub struct Csv {
    pub columns: BTreeMap<String, Vec<f64>>,
    pub header: Vec<String>,
}

impl Csv {
    pub fn read(path: &Path) -> Csv {
        let mut r = csv::Reader::from_path(path).unwrap();
        let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
        let mut columns: BTreeMap<String, Vec<f64>> =
            header.iter().map(|h| (h.clone(), Vec::new())).collect();
        for rec in r.records() {
            let rec = rec.unwrap();
            for (h, v) in header.iter().zip(rec.iter()) {
                columns.get_mut(h).unwrap().push(v.parse().unwrap());
            }
        }
        Csv { columns, header }
    }
    pub fn col(&self, name: &str) -> &[f64] {
        &self.columns[name]
    }
    pub fn len(&self) -> usize {
        self.col("t").len()
    }
}

/// A scratch directory with a specimen written into it.
pub struct Scratch {
    pub dir: tempfile::TempDir,
}

impl Scratch {
    pub fn new() -> Scratch {
        Scratch {
            dir: tempfile::tempdir().unwrap(),
        }
    }
    pub fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }
    pub fn write(&self, name: &str, text: &str) -> PathBuf {
        let p = self.path(name);
        std::fs::write(&p, text).unwrap();
        p
    }
}

/// The names in the folder `dir`, sorted.
pub fn file_names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// `pwm-plan` with its working directory in `dir`.
pub fn pwm_plan(dir: &Path) -> Command {
    let mut c = Command::cargo_bin("pwm-plan").unwrap();
    c.current_dir(dir);
    c
}

/// Plans `specimen` with extra args; returns the trajectory and the report.
pub fn plan_ok(s: &Scratch, specimen: &Path, args: &[&str]) -> (Csv, serde_json::Value) {
    let out = s.path("plan.csv");
    let rep = s.path("plan.json");
    let assert = pwm_plan(s.dir.path())
        .arg(specimen)
        .args(args)
        .arg("--no-speed-search")
        .arg("-o")
        .arg(&out)
        .arg("--report")
        .arg(&rep)
        .assert();
    let output = assert.get_output();
    assert!(
        output.status.success(),
        "pwm-plan failed: {}\n{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    let report = serde_json::from_str(&std::fs::read_to_string(&rep).unwrap()).unwrap();
    (Csv::read(&out), report)
}

/// Replays every row's nine joint columns through the URDF with `k`; returns the nozzle tip
/// positions and z axes it computes.
pub fn replay_tip(csv: &Csv) -> Vec<([f64; 3], [f64; 3])> {
    let chain = k::Chain::<f64>::from_urdf_file(URDF).unwrap();
    let names: Vec<String> = chain.iter_joints().map(|j| j.name.clone()).collect();
    let tip = chain.find_link("nozzle_tip").expect("nozzle_tip link");
    let cols: Vec<&[f64]> = names.iter().map(|n| csv.col(n)).collect();
    (0..csv.len())
        .map(|i| {
            let q: Vec<f64> = cols.iter().map(|c| c[i]).collect();
            chain.set_joint_positions_unchecked(&q);
            chain.update_transforms();
            let t = tip.world_transform().unwrap();
            let z = t.rotation * k::nalgebra::Vector3::z();
            (
                [t.translation.x, t.translation.y, t.translation.z],
                [z.x, z.y, z.z],
            )
        })
        .collect()
}

/// Joint limits from the URDF, read with `k`.
pub fn joint_limits() -> Vec<(String, f64, f64)> {
    let chain = k::Chain::<f64>::from_urdf_file(URDF).unwrap();
    chain
        .iter_joints()
        .map(|j| {
            let l = j.limits.unwrap();
            (j.name.clone(), l.min, l.max)
        })
        .collect()
}

/// Distance from `p` to the polyline `pts` (closed if `closed`).
pub fn dist_to_polyline(p: [f64; 2], pts: &[[f64; 2]], closed: bool) -> f64 {
    let n = pts.len();
    let segs = if closed { n } else { n - 1 };
    (0..segs)
        .map(|i| {
            let a = pts[i];
            let b = pts[(i + 1) % n];
            let d = [b[0] - a[0], b[1] - a[1]];
            let l2 = d[0] * d[0] + d[1] * d[1];
            let f = (((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / l2).clamp(0.0, 1.0);
            (a[0] + f * d[0] - p[0]).hypot(a[1] + f * d[1] - p[1])
        })
        .fold(f64::INFINITY, f64::min)
}

/// The 99th percentile of `v`.
pub fn p99(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() as f64) * 0.99) as usize]
}

/// `verify --specimen` passes on the scratch's `plan.csv`, from the file alone: every limit,
/// the IK class, the nozzle columns against forward kinematics, the base clear of the drawing.
pub fn verifies(s: &Scratch, specimen: &Path) {
    let out = pwm_plan(s.dir.path())
        .arg("verify")
        .arg(s.path("plan.csv"))
        .arg("--specimen")
        .arg(std::fs::canonicalize(specimen).unwrap())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The built-in robot file with `edits` (text replaced once each) written into `s` as
/// `name`; the URDF and pairs it names are the built-in ones unless an edit says otherwise.
pub fn robot_variant(s: &Scratch, name: &str, edits: &[(&str, &str)]) -> PathBuf {
    let robots = Path::new(env!("CARGO_MANIFEST_DIR")).join("robots");
    let mut text = std::fs::read_to_string(robots.join("ridgeback_vs087.toml")).unwrap();
    for file in ["ridgeback_vs087.urdf", "ridgeback_vs087.collision.toml"] {
        let path = robots.join(file).to_string_lossy().replace('\\', "/");
        text = text.replacen(&format!("\"{file}\""), &format!("\"{path}\""), 1);
    }
    for (from, to) in edits {
        assert!(text.contains(from), "{from} is not in the robot file");
        text = text.replacen(from, to, 1);
    }
    s.write(name, &text)
}
