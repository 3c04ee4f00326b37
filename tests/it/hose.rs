//! The hose (issue 26, part 2), checked from the files: the winding is computed here from the
//! trajectory's base columns by a plain angle-unwrapping sum around the print's centre (taken
//! from the nozzle columns), not by the library's tracker, and compared with the report.

use std::f64::consts::{PI, TAU};
use std::path::{Path, PathBuf};

use crate::common::{Csv, Scratch, dist_to_polyline, plan_ok, pwm_plan};
use parry3d_f64::math::{Pose, Rotation, Vector};
use parry3d_f64::query::PointQuery;
use parry3d_f64::shape::Cuboid;

fn example(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("examples")
        .join(name)
}

/// The paper specimen's centreline, world m (SVG y flipped).
const PAPER: [[f64; 2]; 4] = [[0.1, -0.1], [2.2, -0.1], [2.2, -0.55], [0.1, -0.55]];

/// The centre of the extruding nozzle positions' bounding box.
fn print_centre(csv: &Csv) -> [f64; 2] {
    let (x, y, e) = (
        csv.col("nozzle_x"),
        csv.col("nozzle_y"),
        csv.col("extruding"),
    );
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for i in (0..csv.len()).filter(|&i| e[i] == 1.0) {
        lo = [lo[0].min(x[i]), lo[1].min(y[i])];
        hi = [hi[0].max(x[i]), hi[1].max(y[i])];
    }
    [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])]
}

/// The base centre's winding around `c` at every row, turns: from the anchor's direction
/// (the first angle within half a turn of it), or from the first row without one.
fn winding(csv: &Csv, c: [f64; 2], anchor: Option<[f64; 2]>) -> Vec<f64> {
    let (bx, by) = (csv.col("base_x"), csv.col("base_y"));
    let angle = |x: f64, y: f64| (y - c[1]).atan2(x - c[0]);
    let mut prev = angle(bx[0], by[0]);
    let mut total = match anchor {
        Some(a) => {
            let mut d = prev - angle(a[0], a[1]);
            while d > PI {
                d -= TAU;
            }
            while d <= -PI {
                d += TAU;
            }
            d
        }
        None => 0.0,
    };
    let mut out = Vec::with_capacity(csv.len());
    for i in 0..csv.len() {
        let a = angle(bx[i], by[i]);
        let mut d = a - prev;
        if d > PI {
            d -= TAU;
        } else if d < -PI {
            d += TAU;
        }
        total += d;
        prev = a;
        out.push(total / TAU);
    }
    out
}

fn f(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

/// Twice the signed area the extruding nozzle sweeps over `layer`: positive counter-clockwise.
fn swept_area(csv: &Csv, layer: f64) -> f64 {
    let (x, y) = (csv.col("nozzle_x"), csv.col("nozzle_y"));
    let (l, e) = (csv.col("layer"), csv.col("extruding"));
    let rows: Vec<usize> = (0..csv.len())
        .filter(|&i| l[i] == layer && e[i] == 1.0)
        .collect();
    rows.windows(2)
        .map(|w| x[w[0]] * y[w[1]] - x[w[1]] * y[w[0]])
        .sum()
}

/// With the pump beyond the wall's end and at most one turn, all ten layers of the paper
/// specimen plan, alternating, the nozzle on the drawing, and the base never winds more than
/// one turn around the specimen; the report's winding is the file's.
#[test]
fn paper_specimen_with_an_anchor_stays_within_one_turn() {
    let s = Scratch::new();
    let anchor = [3.5, 0.0];
    let (csv, report) = plan_ok(
        &s,
        &example("paper-specimen.svg"),
        &[
            "--layers",
            "10",
            "--hose-anchor",
            "3.5,0",
            "--max-hose-turns",
            "1",
        ],
    );
    let hose = &report["plan"]["hose"];
    let layers = csv.col("layer");
    assert_eq!(layers.iter().fold(0.0, |a: f64, &b| a.max(b)), 9.0);
    assert_eq!(report["plan"]["layers"].as_array().unwrap().len(), 10);
    let c = print_centre(&csv);
    let centre = [f(&hose["centre"][0]), f(&hose["centre"][1])];
    assert!(
        (centre[0] - c[0]).hypot(centre[1] - c[1]) < 2e-3,
        "{hose} against {c:?}"
    );
    let w = winding(&csv, c, Some(anchor));
    let peak = w.iter().fold(0.0, |a: f64, b| a.max(b.abs()));
    assert!(peak <= 1.0, "the base winds {peak} turns");
    assert!(
        (f(&hose["max_winding_turns"]) - peak).abs() < 1e-3,
        "{hose}: {peak} from the file"
    );
    assert!((f(&hose["final_winding_turns"]) - w[w.len() - 1]).abs() < 1e-3);
    // The largest distance from the anchor, from the base columns.
    let (bx, by) = (csv.col("base_x"), csv.col("base_y"));
    let far = (0..csv.len())
        .map(|i| (bx[i] - anchor[0]).hypot(by[i] - anchor[1]))
        .fold(0.0, f64::max);
    assert!((f(&hose["max_distance_m"]) - far).abs() < 1e-9, "{hose}");
    // Every layer printed the way the report says, alternating, each on the drawing.
    let dirs = hose["layer_directions"].as_array().unwrap();
    assert_eq!(dirs.len(), 10);
    for (k, d) in dirs.iter().enumerate() {
        let area = swept_area(&csv, k as f64);
        let expected = if d == "ccw" { 1.0 } else { -1.0 };
        assert!(area * expected > 1.5, "layer {k} is {d} but sweeps {area}");
        if k > 0 {
            assert_ne!(d, &dirs[k - 1], "layer {k}: the directions must alternate");
        }
    }
    let (nx, ny, e) = (
        csv.col("nozzle_x"),
        csv.col("nozzle_y"),
        csv.col("extruding"),
    );
    let worst = (0..csv.len())
        .filter(|&i| e[i] == 1.0)
        .map(|i| dist_to_polyline([nx[i], ny[i]], &PAPER, true))
        .fold(0.0, f64::max);
    assert!(worst < 1e-3, "the nozzle leaves the drawing by {worst} m");
    // The file alone passes every check of `verify`, with the drawing.
    pwm_plan(s.dir.path())
        .arg("verify")
        .arg(s.path("plan.csv"))
        .arg("--specimen")
        .arg(example("paper-specimen.svg"))
        .assert()
        .success();
}

/// Without an anchor nothing changes but the report: the winding since the start, which the
/// file's base columns give too (three layers round a circle: three turns and the leads).
#[test]
fn without_an_anchor_the_report_gives_the_winding_since_the_start() {
    let s = Scratch::new();
    let (csv, report) = plan_ok(&s, &example("circle.svg"), &["--layers", "3"]);
    let hose = &report["plan"]["hose"];
    assert!(
        hose["anchor"].is_null() && hose["max_turns"].is_null(),
        "{hose}"
    );
    assert!(report["inputs"]["options"].get("max_hose_turns").is_none());
    let w = winding(&csv, print_centre(&csv), None);
    let peak = w.iter().fold(0.0, |a: f64, b| a.max(b.abs()));
    assert!(peak > 3.0 && peak < 3.5, "{peak}");
    assert!(
        (f(&hose["max_winding_turns"]) - peak).abs() < 1e-3,
        "{hose}: {peak}"
    );
    let dirs = hose["layer_directions"].as_array().unwrap();
    assert!(dirs.iter().all(|d| d == "ccw"), "{hose}");
}

/// With the pump in line with where the print starts, no arrangement keeps within 0.75
/// turns: refused with the hose's exit code, the winding, the layer and the time, and no file.
#[test]
fn a_limit_no_direction_keeps_is_refused_with_its_place() {
    let s = Scratch::new();
    let out = pwm_plan(s.dir.path())
        .arg(example("paper-specimen.svg"))
        .args(["--layers", "10", "--hose-anchor", "1.15,3"])
        .args(["--max-hose-turns", "0.75", "--no-speed-search"])
        .assert()
        .code(10);
    let err = String::from_utf8_lossy(&out.get_output().stderr).into_owned();
    for needle in [
        "the hose winds up to",
        "(limit 0.75 turns)",
        "at layer 0, t = ",
    ] {
        assert!(err.contains(needle), "{needle:?} not in {err}");
    }
    assert!(!s.path("paper-specimen.trajectory.csv").exists());
    assert!(!s.path("paper-specimen.report.json").exists());
    // A pump inside the wall: refused before planning, naming the wall.
    let out = pwm_plan(s.dir.path())
        .args(["check", "--no-hints"])
        .arg(example("circle.svg"))
        .args(["--hose-anchor", "0.4,-0.4"])
        .assert()
        .code(10);
    let err = String::from_utf8_lossy(&out.get_output().stderr).into_owned();
    assert!(
        err.contains("the pump (--hose-anchor 0.4,-0.4) stands inside the closed wall 0"),
        "{err}"
    );
    // Outside it, clear of the base, the same print plans.
    pwm_plan(s.dir.path())
        .args(["check", "--no-hints", "-q"])
        .arg(example("circle.svg"))
        .args(["--hose-anchor", "2,-0.4"])
        .assert()
        .success();
    // Bad values are the command line's.
    for args in [
        ["--hose-anchor", "3"],
        ["--hose-anchor", "3,x"],
        ["--max-hose-turns", "0"],
    ] {
        pwm_plan(s.dir.path())
            .arg("check")
            .arg(example("circle.svg"))
            .args(args)
            .assert()
            .code(2);
    }
}

/// The pump stands clear of the print and of the base: on a wall's bead it is refused before
/// planning; where the base's footprint would come within its clearance (5 cm) of it, the
/// plan is refused with the time and place (the paper specimen with the pump at (3, 0): the
/// start binary's plan drove the footprint 0.21 m over it). Where it stands clear, every row
/// of the plan keeps the footprint 5 cm from it, measured by parry.
#[test]
fn a_pump_on_a_wall_or_where_the_base_drives_is_refused() {
    let s = Scratch::new();
    let refused = |specimen: &str, anchor: &str| {
        let out = pwm_plan(s.dir.path())
            .args(["check", "--no-hints", "--layers", "2"])
            .arg(example(specimen))
            .args(["--hose-anchor", anchor])
            .assert()
            .code(10);
        String::from_utf8_lossy(&out.get_output().stderr).into_owned()
    };
    let on_wall = refused("circle.svg", "0.4,-0.1");
    assert!(
        on_wall.contains("stands 0.000 m from the centreline of wall 0, under its bead"),
        "{on_wall}"
    );
    let under = refused("paper-specimen.svg", "3,0");
    assert!(
        under.contains("the base's footprint comes within"),
        "{under}"
    );
    assert!(
        under.contains("of the pump (--hose-anchor 3,0) at layer 0, t = "),
        "{under}"
    );
    let anchor = [2.0, -0.4];
    let (csv, _) = plan_ok(&s, &example("circle.svg"), &["--hose-anchor", "2,-0.4"]);
    let footprint = Cuboid::new(Vector::new(0.48, 0.3965, 0.1));
    let (bx, by, bt) = (csv.col("base_x"), csv.col("base_y"), csv.col("base_theta"));
    let nearest = (0..csv.len())
        .map(|i| {
            let pose = Pose::from_parts(
                Vector::new(bx[i], by[i], 0.0),
                Rotation::from_rotation_z(bt[i]),
            );
            footprint.distance_to_point(&pose, Vector::new(anchor[0], anchor[1], 0.0), true)
        })
        .fold(f64::INFINITY, f64::min);
    assert!((0.05..0.5).contains(&nearest), "{nearest}");
}
