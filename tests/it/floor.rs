//! An uneven floor (issue 26, part 3), checked from the files: the tip is replayed from the
//! trajectory's joint columns by the independent `k` kinematics (the arm, the base joints at
//! zero) and placed by the base's stance columns as `docs/trajectory-format.md` states them;
//! the floor's height comes from the grid written here, by this file's own bilinear evaluation.

use std::path::{Path, PathBuf};

use crate::common::{Csv, Scratch, URDF, plan_ok, pwm_plan, robot_variant};

/// The grid's extent and spacing, m: wide enough for the circle's base and its footprint.
const X: (f64, f64) = (-1.5, 2.5);
const Y: (f64, f64) = (-2.5, 1.5);

/// A floor grid: corner `(x0, y0)`, spacing `d`, heights `f`.
struct Grid {
    x0: f64,
    y0: f64,
    d: f64,
    nx: usize,
    ny: usize,
    z: Vec<f64>,
}

impl Grid {
    /// Over [`X`] × [`Y`].
    fn new(d: f64, f: impl Fn(f64, f64) -> f64) -> Grid {
        Grid::over(X, Y, d, f)
    }

    /// Over `x` × `y`, each a whole number of `d`.
    fn over(x: (f64, f64), y: (f64, f64), d: f64, f: impl Fn(f64, f64) -> f64) -> Grid {
        let nx = ((x.1 - x.0) / d).round() as usize + 1;
        let ny = ((y.1 - y.0) / d).round() as usize + 1;
        let mut z = Vec::new();
        for j in 0..ny {
            for i in 0..nx {
                z.push(f(x.0 + i as f64 * d, y.0 + j as f64 * d));
            }
        }
        Grid {
            x0: x.0,
            y0: y.0,
            d,
            nx,
            ny,
            z,
        }
    }

    fn text(&self) -> String {
        let mut s = String::from("x,y,z\n");
        for j in 0..self.ny {
            for i in 0..self.nx {
                let (x, y) = (self.x0 + i as f64 * self.d, self.y0 + j as f64 * self.d);
                s += &format!("{x},{y},{}\n", self.z[j * self.nx + i]);
            }
        }
        s
    }

    /// Bilinear height at `(x, y)`, inside the grid.
    fn at(&self, x: f64, y: f64) -> f64 {
        let (u, v) = ((x - self.x0) / self.d, (y - self.y0) / self.d);
        assert!(u >= 0.0 && v >= 0.0 && u <= (self.nx - 1) as f64 && v <= (self.ny - 1) as f64);
        let (i, j) = ((u as usize).min(self.nx - 2), (v as usize).min(self.ny - 2));
        let (a, b) = (u - i as f64, v - j as f64);
        let z = |i: usize, j: usize| self.z[j * self.nx + i];
        (1.0 - b) * ((1.0 - a) * z(i, j) + a * z(i + 1, j))
            + b * ((1.0 - a) * z(i, j + 1) + a * z(i + 1, j + 1))
    }
}

fn circle() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/circle.svg")
}

type M3 = [[f64; 3]; 3];

fn mul(a: &M3, b: &M3) -> M3 {
    std::array::from_fn(|i| std::array::from_fn(|j| (0..3).map(|k| a[i][k] * b[k][j]).sum()))
}

/// `Rz(yaw)·Ry(pitch)·Rx(roll)`, written out.
fn rotation(yaw: f64, pitch: f64, roll: f64) -> M3 {
    let (sz, cz) = yaw.sin_cos();
    let (sy, cy) = pitch.sin_cos();
    let (sx, cx) = roll.sin_cos();
    let rz = [[cz, -sz, 0.0], [sz, cz, 0.0], [0.0, 0.0, 1.0]];
    let ry = [[cy, 0.0, sy], [0.0, 1.0, 0.0], [-sy, 0.0, cy]];
    let rx = [[1.0, 0.0, 0.0], [0.0, cx, -sx], [0.0, sx, cx]];
    mul(&mul(&rz, &ry), &rx)
}

/// The tip of every row in the world: `k` places it with the base joints at zero (the frame
/// of a base at the origin on a flat floor), and the stance columns put that frame at
/// `T(x, y, base_z)·Rz(θ)·Ry(pitch)·Rx(roll)`.
fn tips(csv: &Csv) -> Vec<[f64; 3]> {
    let chain = k::Chain::<f64>::from_urdf_file(URDF).unwrap();
    let names: Vec<String> = chain.iter_joints().map(|j| j.name.clone()).collect();
    let tip = chain.find_link("nozzle_tip").unwrap();
    let (bx, by, bt) = (csv.col(&names[0]), csv.col(&names[1]), csv.col(&names[2]));
    let (bz, roll, pitch) = (
        csv.col("base_z"),
        csv.col("base_roll"),
        csv.col("base_pitch"),
    );
    (0..csv.len())
        .map(|i| {
            let mut q: Vec<f64> = names.iter().map(|n| csv.col(n)[i]).collect();
            q[..3].fill(0.0);
            chain.set_joint_positions_unchecked(&q);
            chain.update_transforms();
            let p = tip.world_transform().unwrap().translation.vector;
            let r = rotation(bt[i], pitch[i], roll[i]);
            let w: [f64; 3] = std::array::from_fn(|a| (0..3).map(|b| r[a][b] * p[b]).sum());
            [bx[i] + w[0], by[i] + w[1], bz[i] + w[2]]
        })
        .collect()
}

/// The base's z axis in the world from the stance columns of row `i`.
fn base_up(csv: &Csv, i: usize) -> [f64; 3] {
    let r = rotation(
        csv.col("base_theta")[i],
        csv.col("base_pitch")[i],
        csv.col("base_roll")[i],
    );
    [r[0][2], r[1][2], r[2][2]]
}

/// The floor's normal under the footprint at row `i`: the least-squares plane through the
/// floor at the footprint's four corners (0.96 × 0.793 m), fitted here by normal equations.
fn floor_up(csv: &Csv, i: usize, g: &Grid) -> ([f64; 3], f64) {
    let (x, y, t) = (
        csv.col("base_x")[i],
        csv.col("base_y")[i],
        csv.col("base_theta")[i],
    );
    let (s, c) = t.sin_cos();
    let corners = [
        (0.48, 0.3965),
        (0.48, -0.3965),
        (-0.48, 0.3965),
        (-0.48, -0.3965),
    ];
    // z = a + b·u + c·v over the corners' world (u, v) = their offsets from the base centre.
    let mut m = [[0.0; 3]; 3];
    let mut r = [0.0; 3];
    for (u, v) in corners {
        let (wx, wy) = (c * u - s * v, s * u + c * v);
        let h = g.at(x + wx, y + wy);
        let row = [1.0, wx, wy];
        for a in 0..3 {
            r[a] += row[a] * h;
            for b in 0..3 {
                m[a][b] += row[a] * row[b];
            }
        }
    }
    // Cramer's rule.
    let det = |m: &M3| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(&m);
    let solve = |k: usize| {
        let mut mk = m;
        for a in 0..3 {
            mk[a][k] = r[a];
        }
        det(&mk) / d
    };
    let (z0, gx, gy) = (solve(0), solve(1), solve(2));
    let n = (1.0 + gx * gx + gy * gy).sqrt();
    ([-gx / n, -gy / n, 1.0 / n], z0)
}

/// Plans the circle on floor `g`, 3 layers; checks the first layer's height above the floor
/// at every extruding row, the base's tilt and height against the floor's, and `verify`.
fn plans_on(g: &Grid, name: &str) -> serde_json::Value {
    let s = Scratch::new();
    let floor = s.write(name, &g.text());
    let (csv, report) = plan_ok(
        &s,
        &circle(),
        &["--layers", "3", "--floor", floor.to_str().unwrap()],
    );
    let tips = tips(&csv);
    let (layer, e) = (csv.col("layer"), csv.col("extruding"));
    let mut worst: f64 = 0.0;
    let mut rows = 0;
    for (i, p) in tips.iter().enumerate() {
        if layer[i] == 0.0 && e[i] == 1.0 {
            worst = worst.max((p[2] - g.at(p[0], p[1]) - 0.01).abs());
            rows += 1;
        }
    }
    assert!(rows > 1000, "{rows} first-layer rows");
    assert!(
        worst < 1e-3,
        "{name}: first layer {worst} m off one layer above the floor"
    );
    for i in (0..csv.len()).step_by(97) {
        let (up, z0) = floor_up(&csv, i, g);
        let got = base_up(&csv, i);
        let off = (0..3).map(|a| (got[a] - up[a]).abs()).fold(0.0, f64::max);
        assert!(
            off < 1e-9,
            "{name} row {i}: base z axis {got:?}, floor normal {up:?}"
        );
        assert!((csv.col("base_z")[i] - z0).abs() < 1e-9, "{name} row {i}");
    }
    let out = pwm_plan(s.dir.path())
        .args(["verify", "plan.csv", "--floor", name])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("first layer above the floor"), "{text}");
    // Without the floor the file cannot be verified: its stance needs it.
    let out = pwm_plan(s.dir.path())
        .args(["verify", "plan.csv"])
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(8),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    report
}

#[test]
fn the_first_layer_follows_a_tilted_floor_and_the_base_stands_on_it() {
    // 1.3° of tilt: 2 cm a metre along x, 1 cm along y.
    let g = Grid::new(0.1, |x, y| 0.02 * x + 0.01 * y + 0.05);
    let report = plans_on(&g, "tilted.csv");
    let floor = &report["plan"]["floor"];
    let tilt = (1.0f64 / (1.0f64 + 0.02 * 0.02 + 0.01 * 0.01).sqrt())
        .acos()
        .to_degrees();
    let max = floor["max_base_tilt_deg"].as_f64().unwrap();
    assert!((max - tilt).abs() < 1e-9, "{floor}");
    // The beads may grow by a fifth of the layer while the layers level out.
    let step = floor["influence_step"].as_f64().unwrap();
    let relief = floor["relief_m"].as_f64().unwrap();
    assert!(
        relief > 0.01 && (step * relief - 0.2 * 0.01).abs() < 1e-12,
        "{floor}"
    );
    assert!(
        floor["max_bead_height_m"].as_f64().unwrap() <= 0.012 + 1e-12,
        "{floor}"
    );
    // `check` says the same.
    let s = Scratch::new();
    s.write("tilted.csv", &g.text());
    let out = pwm_plan(s.dir.path())
        .arg("check")
        .arg(circle())
        .args(["--layers", "3", "--floor", "tilted.csv", "--no-hints"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    let layers = floor["layers_to_flat"].as_u64().unwrap();
    assert!(
        text.contains(&format!("flat after {layers} layers")) && text.contains("limit 3°"),
        "{text}"
    );
}

#[test]
fn the_first_layer_follows_a_bumpy_floor() {
    // Bumps of ±4 mm, 0.8 m by 0.6 m: the base rocks as it drives over them.
    let g = Grid::new(0.05, |x, y| {
        0.004 * (std::f64::consts::TAU * x / 0.8).sin() * (std::f64::consts::TAU * y / 0.6).cos()
    });
    plans_on(&g, "bumpy.csv");
}

#[test]
fn a_floor_steeper_than_the_robot_allows_is_refused_with_its_place() {
    let s = Scratch::new();
    let g = Grid::new(0.1, |x, _| 0.07 * x);
    s.write("steep.csv", &g.text());
    let out = pwm_plan(s.dir.path())
        .arg(circle())
        .args(["--floor", "steep.csv", "-o", "t.csv", "--report", "t.json"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(11), "{err}");
    assert!(
        err.contains("the floor tilts 4.00° under the base at (") && err.contains("limit of 3.00°"),
        "{err}"
    );
    assert!(!s.path("t.csv").exists() && !s.path("t.json").exists());
}

#[test]
fn a_floor_file_that_is_no_grid_or_too_small_is_refused_with_file_and_line() {
    let s = Scratch::new();
    let g = Grid::new(0.5, |_, _| 0.0);
    let cases = [
        (
            "nan.csv",
            g.text().replacen(",0\n", ",NaN\n", 1),
            "nan.csv line 2",
        ),
        (
            "small.csv",
            "x,y,z\n0,0,0\n0.5,0,0\n0,0.5,0\n0.5,0.5,0\n".into(),
            "does not cover",
        ),
    ];
    for (name, text, want) in cases {
        s.write(name, &text);
        let out = pwm_plan(s.dir.path())
            .arg("check")
            .arg(circle())
            .args(["--floor", name])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(3), "{name}: {err}");
        assert!(err.contains(want), "{name}: {err}");
    }
}

/// Runs `pwm-plan` in `s` with `args`: the exit code and what it printed.
fn run_in(s: &Scratch, args: &[&str]) -> (Option<i32>, String) {
    let out = pwm_plan(s.dir.path()).args(args).output().unwrap();
    let text =
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    (out.status.code(), text)
}

/// Plans one layer of the circle in `s` with `args`, expecting a refusal: the exit code and
/// what it printed; neither output is written.
fn refused(s: &Scratch, args: &[&str]) -> (Option<i32>, String) {
    let circle = circle();
    let mut all = vec![circle.to_str().unwrap(), "--layers", "1"];
    all.extend_from_slice(args);
    all.extend_from_slice(&["-o", "t.csv", "--report", "t.json"]);
    let out = run_in(s, &all);
    assert!(!s.path("t.csv").exists() && !s.path("t.json").exists());
    out
}

/// The text of a trajectory CSV with `by` added to `column` in data row `row`.
fn tampered(text: &str, column: &str, row: usize, by: f64) -> String {
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let k = lines[0].split(',').position(|c| c == column).unwrap();
    let mut fields: Vec<String> = lines[row + 1].split(',').map(String::from).collect();
    fields[k] = (fields[k].parse::<f64>().unwrap() + by).to_string();
    lines[row + 1] = fields.join(",");
    lines.join("\n") + "\n"
}

/// A body whose box reaches past the grid is refused, naming the body and when, as a nozzle
/// or a footprint corner off the grid is: the floor there is not known. A robot file with a
/// small footprint (0.2 m square) lets the grid end 0.15 m beyond the base's centre, inside
/// the chassis's box.
#[test]
fn a_body_whose_box_is_off_the_grid_is_refused_naming_it() {
    let s = Scratch::new();
    let robot = robot_variant(
        &s,
        "small.toml",
        &[
            ("length = 0.960", "length = 0.2"),
            ("width = 0.793", "width = 0.2"),
        ],
    );
    let robot = robot.to_str().unwrap();
    s.write("wide.csv", &Grid::new(0.05, |_, _| 0.0).text());
    let (csv, _) = plan_ok(
        &s,
        &circle(),
        &["--robot", robot, "--layers", "1", "--floor", "wide.csv"],
    );
    let range = |c: &str| {
        let v = csv.col(c);
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min) - 0.15;
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max) + 0.15;
        ((lo / 0.05).floor() * 0.05, (hi / 0.05).ceil() * 0.05)
    };
    let tight = Grid::over(range("base_x"), range("base_y"), 0.05, |_, _| 0.0);
    s.write("tight.csv", &tight.text());
    let (code, err) = refused(&s, &["--robot", robot, "--floor", "tight.csv"]);
    assert_eq!(code, Some(3), "{err}");
    assert!(
        err.contains("tight.csv does not cover the ")
            && err.contains("'s box at t = ")
            && err.contains(", layer 0"),
        "{err}"
    );
}

/// Spikes of 4 cm on every other grid point wherever the base can stand (beyond 0.5 m of the
/// circle's centre, not under the print): the chassis, 18 mm above the floor the base
/// stands on, comes down on them, and the plan is refused by the floor clearance.
#[test]
fn a_floor_bump_under_the_base_is_refused_by_the_floor_clearance() {
    let s = Scratch::new();
    let g = Grid::new(0.05, |x, y| {
        let spike = ((x / 0.05).round() as i64 + (y / 0.05).round() as i64) % 2 == 0;
        if spike && (x - 0.4).hypot(y + 0.4) > 0.5 {
            0.04
        } else {
            0.0
        }
    });
    s.write("spikes.csv", &g.text());
    let (code, err) = refused(&s, &["--floor", "spikes.csv"]);
    assert_eq!(code, Some(5), "{err}");
    assert!(err.contains("and floor"), "{err}");
}

/// `verify --floor` refuses a file whose stance columns were edited, naming the row's time.
#[test]
fn verify_refuses_an_edited_stance_column_naming_the_row() {
    let s = Scratch::new();
    let g = Grid::new(0.1, |x, y| 0.02 * x + 0.01 * y + 0.05);
    s.write("tilted.csv", &g.text());
    let (csv, _) = plan_ok(&s, &circle(), &["--layers", "1", "--floor", "tilted.csv"]);
    let text = std::fs::read_to_string(s.path("plan.csv")).unwrap();
    let row = csv.len() / 2;
    let t = csv.col("t")[row];
    for (column, by) in [("base_z", 1e-3), ("base_roll", 1e-3)] {
        s.write("edited.csv", &tampered(&text, column, row, by));
        let (code, out) = run_in(&s, &["verify", "edited.csv", "--floor", "tilted.csv"]);
        assert_eq!(code, Some(7), "{column}: {out}");
        let line = out
            .lines()
            .find(|l| l.contains("FAILED  base on the floor"))
            .unwrap_or_else(|| panic!("{column}: {out}"));
        assert!(line.contains(&format!("t = {t:.3} s")), "{column}: {line}");
    }
}

/// On a tilted floor the report's volume counts the levelling beads' real thickness, from
/// the file: each extruding segment's length times its bead's height, the nozzle's height
/// above the floor (the test's own bilinear floor) on the first layer and above the nearest
/// row of the layer below on the others. The planner counts each layer's climb out of the
/// layer below (its first `layer_ramp`, 5 cm of a 1.9 m circle) at the full height, the file
/// as the wedge it is: about 0.9 % on three layers, so 1.5 %. The levelling beads here are
/// about 10 % thicker than a layer on average: the nominal count is 6 % short.
#[test]
fn the_volume_counts_the_levelling_beads() {
    let s = Scratch::new();
    let g = Grid::new(0.1, |x, y| 0.02 * x + 0.01 * y + 0.05);
    s.write("tilted.csv", &g.text());
    let (csv, report) = plan_ok(&s, &circle(), &["--layers", "3", "--floor", "tilted.csv"]);
    let m = &report["plan"]["material"];
    let (bead, volume) = (
        m["bead_width_m"].as_f64().unwrap(),
        m["volume_m3"].as_f64().unwrap(),
    );
    let (x, y, z) = (
        csv.col("nozzle_x"),
        csv.col("nozzle_y"),
        csv.col("nozzle_z"),
    );
    let (layer, extruding) = (csv.col("layer"), csv.col("extruding"));
    let rows = |k: f64| (0..csv.len()).filter(move |&i| layer[i] == k && extruding[i] == 1.0);
    let mut from_file = 0.0;
    for k in 0..3 {
        let below: Vec<usize> = if k == 0 {
            Vec::new()
        } else {
            rows(k as f64 - 1.0).collect()
        };
        let top = |px: f64, py: f64| {
            if k == 0 {
                return g.at(px, py);
            }
            let d = |i: usize| (x[i] - px).powi(2) + (y[i] - py).powi(2);
            let i = *below
                .iter()
                .min_by(|&&a, &&b| d(a).total_cmp(&d(b)))
                .unwrap();
            z[i]
        };
        let these: Vec<usize> = rows(k as f64).collect();
        for w in these.windows(2).filter(|w| w[1] == w[0] + 1) {
            let (a, b) = (w[0], w[1]);
            let len =
                ((x[b] - x[a]).powi(2) + (y[b] - y[a]).powi(2) + (z[b] - z[a]).powi(2)).sqrt();
            let (mx, my, mz) = (
                0.5 * (x[a] + x[b]),
                0.5 * (y[a] + y[b]),
                0.5 * (z[a] + z[b]),
            );
            from_file += len * bead * (mz - top(mx, my));
        }
    }
    let nominal =
        m["extruded_length_m"].as_f64().unwrap() * bead * m["layer_height_m"].as_f64().unwrap();
    assert!(
        (volume - from_file).abs() <= 0.015 * from_file,
        "volume {volume} m³ against {from_file} m³ from the file (nominal {nominal})"
    );
    assert!(nominal < 0.96 * from_file, "{nominal} against {from_file}");
}

/// An extruding row of the second layer moved 20 km along x and y: `verify --floor` answers (the
/// layer below is indexed along each segment, not over its box, which here would be about
/// 10¹¹ cells) and fails the file.
#[test]
fn verify_answers_on_a_row_that_jumps_far_while_extruding() {
    let s = Scratch::new();
    let g = Grid::new(0.1, |x, y| 0.02 * x + 0.01 * y + 0.05);
    s.write("tilted.csv", &g.text());
    let (csv, _) = plan_ok(&s, &circle(), &["--layers", "2", "--floor", "tilted.csv"]);
    let text = std::fs::read_to_string(s.path("plan.csv")).unwrap();
    let (layer, extruding) = (csv.col("layer"), csv.col("extruding"));
    let row = (0..csv.len())
        .rev()
        .find(|&i| layer[i] == 1.0 && extruding[i] == 1.0 && extruding[i - 1] == 1.0)
        .unwrap();
    let jumped = tampered(&tampered(&text, "nozzle_x", row, 2e4), "nozzle_y", row, 2e4);
    s.write("jump.csv", &jumped);
    let (code, out) = run_in(&s, &["verify", "jump.csv", "--floor", "tilted.csv"]);
    assert_eq!(code, Some(7), "{out}");
}

/// `verify --floor` checks the first layer against the layer height it is told (the robot
/// file's unless `--layer-height`), not against the file's own: a plan at 12 mm layers fails
/// at the robot file's 10 mm and passes at 12 mm.
#[test]
fn verify_checks_the_first_layer_against_the_stated_layer_height() {
    let s = Scratch::new();
    let g = Grid::new(0.1, |x, y| 0.02 * x + 0.01 * y + 0.05);
    s.write("tilted.csv", &g.text());
    plan_ok(
        &s,
        &circle(),
        &[
            "--layers",
            "2",
            "--layer-height",
            "0.012",
            "--floor",
            "tilted.csv",
        ],
    );
    let (code, out) = run_in(&s, &["verify", "plan.csv", "--floor", "tilted.csv"]);
    assert_eq!(code, Some(7), "{out}");
    assert!(
        out.contains(
            "FAILED  first layer above the floor: the nozzle is 12.000 mm above the floor"
        ),
        "{out}"
    );
    let (code, out) = run_in(
        &s,
        &[
            "verify",
            "plan.csv",
            "--floor",
            "tilted.csv",
            "--layer-height",
            "0.012",
        ],
    );
    assert_eq!(code, Some(0), "{out}");
}

/// `verify --floor` checks every later layer's bead against the one below it: a plan whose
/// beads grew by half a layer (a robot file's `floor_bead_growth = 0.5`) fails with the
/// built-in robot's 0.2 and passes with its own.
#[test]
fn verify_checks_the_later_beads_against_the_stated_growth() {
    let s = Scratch::new();
    let g = Grid::new(0.1, |x, y| 0.02 * x + 0.01 * y + 0.05);
    s.write("tilted.csv", &g.text());
    let robot = robot_variant(
        &s,
        "grows.toml",
        &[("floor_bead_growth = 0.2", "floor_bead_growth = 0.5")],
    );
    let robot = robot.to_str().unwrap();
    let (_, report) = plan_ok(
        &s,
        &circle(),
        &["--robot", robot, "--layers", "3", "--floor", "tilted.csv"],
    );
    let bead = report["plan"]["floor"]["max_bead_height_m"]
        .as_f64()
        .unwrap();
    assert!(bead > 0.0149, "{bead}");
    let (code, out) = run_in(&s, &["verify", "plan.csv", "--floor", "tilted.csv"]);
    assert_eq!(code, Some(7), "{out}");
    assert!(out.contains("FAILED  beads on the layer below"), "{out}");
    let (code, out) = run_in(
        &s,
        &[
            "verify",
            "plan.csv",
            "--floor",
            "tilted.csv",
            "--robot",
            robot,
        ],
    );
    assert_eq!(code, Some(0), "{out}");
    assert!(out.contains("ok      beads on the layer below"), "{out}");
}

/// On a floor `verify` checks the nozzle's speed in the plane, where the path keeps the
/// print speed (the floor only adds height): the open wall's straight stretches.
#[test]
fn verify_checks_the_nozzle_speed_on_a_floor() {
    let s = Scratch::new();
    let g = Grid::new(0.1, |x, y| 0.02 * x + 0.01 * y + 0.05);
    s.write("tilted.csv", &g.text());
    let wall = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/open-wall.svg");
    plan_ok(&s, &wall, &["--layers", "2", "--floor", "tilted.csv"]);
    let (code, out) = run_in(&s, &["verify", "plan.csv", "--floor", "tilted.csv"]);
    assert_eq!(code, Some(0), "{out}");
    assert!(out.contains("ok      nozzle speed (worst"), "{out}");
}

/// A slicer's file whose second layer runs on past the first, over a floor that rises 24 mm
/// only there: the levelling takes the floor under everything printed, so that layer's bead
/// is never thinner than a layer (taken from the first layer alone, the flat top would put
/// the nozzle under the floor).
#[test]
fn the_levelling_counts_the_floor_under_later_layers() {
    let s = Scratch::new();
    let mut gcode = String::from("G21\nG90\nM83\n");
    for (z, x1) in [(10, 500), (20, 1800)] {
        gcode += &format!(
            ";LAYER_CHANGE\n;Z:{z}\n;HEIGHT:10\nG1 Z{} F720\nG1 X0 Y0 F12000\nG1 Z{z} F720\n\
             ;TYPE:External perimeter\n;WIDTH:40\nG1 F6000\nG1 X{x1} Y0 E{}\n",
            z + 5,
            x1 / 10
        );
    }
    s.write("wall.gcode", &gcode);
    let rise = |x: f64| (0.03 * (x - 0.7)).clamp(0.0, 0.024);
    let g = Grid::over((-1.2, 2.8), (-1.8, 1.8), 0.1, |x, _| rise(x));
    s.write("rise.csv", &g.text());
    let (csv, report) = plan_ok(&s, &s.path("wall.gcode"), &["--floor", "rise.csv"]);
    let floor = &report["plan"]["floor"];
    assert!(
        (floor["top_m"].as_f64().unwrap() - 0.024).abs() < 1e-9
            && (floor["relief_m"].as_f64().unwrap() - 0.024).abs() < 1e-9,
        "{floor}"
    );
    let (x, y, z) = (
        csv.col("nozzle_x"),
        csv.col("nozzle_y"),
        csv.col("nozzle_z"),
    );
    let e = csv.col("extruding");
    let mut over_rise = 0;
    for i in 0..csv.len() {
        if e[i] == 1.0 {
            let above = z[i] - g.at(x[i], y[i]);
            assert!(above > 0.01 - 1e-4, "row {i}: {above} m above the floor");
            over_rise += usize::from(x[i] > 1.5);
        }
    }
    assert!(over_rise > 10, "{over_rise}");
    let (code, out) = run_in(&s, &["verify", "plan.csv", "--floor", "rise.csv"]);
    assert_eq!(code, Some(0), "{out}");
}
