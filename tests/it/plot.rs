//! Plots: `plan --plot` and `plot` write every figure as valid SVG and PNG with the expected
//! series, a broken trajectory is refused with a clear message, and the recorder keeps peaks
//! in bounded memory.

use std::path::Path;

use crate::common::{Scratch, file_names};
use assert_cmd::Command;
use nalgebra::{Point3, Vector3};
use pwm_plan::kinematics::{BasePose, Joints};
use pwm_plan::plot::{BUCKETS, Channel, FIGURES, recorder};
use pwm_plan::robot::Robot;
use pwm_plan::types::{Sample, SampleSink};

const CIRCLE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/circle.svg");

fn bin() -> Command {
    Command::cargo_bin("pwm-plan").unwrap()
}

/// Every `<text>` of an SVG file, which must parse as XML with an `<svg>` root.
fn svg_texts(path: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(path).unwrap();
    let doc = roxmltree::Document::parse(&text)
        .unwrap_or_else(|e| panic!("{}: not valid SVG: {e}", path.display()));
    assert_eq!(doc.root_element().tag_name().name(), "svg");
    // And an SVG renderer takes it.
    usvg::Tree::from_str(&text, &usvg::Options::default())
        .unwrap_or_else(|e| panic!("{}: usvg refuses it: {e}", path.display()));
    doc.descendants()
        .filter(|n| n.has_tag_name("text"))
        .filter_map(|n| n.text().map(str::to_string))
        .collect()
}

/// Decodes a PNG fully; returns its size and whether it has more than one colour.
fn png_info(path: &Path) -> (u32, u32, bool) {
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{}", path.display());
    let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    let data = &buf[..info.buffer_size()];
    let drawn = data.chunks(3).any(|px| px != &data[..3]);
    (info.width, info.height, drawn)
}

/// The plan of the circle into `s` with `--plot`.
fn circle_with_plots(s: &Scratch) -> Command {
    let mut c = bin();
    c.arg(CIRCLE)
        .arg("-o")
        .arg(s.path("c.csv"))
        .arg("--report")
        .arg(s.path("c.json"))
        .arg("--plot")
        .arg(s.path("plots"));
    c
}

/// Plans the circle with `--plot`.
fn plan_circle(s: &Scratch) {
    circle_with_plots(s)
        .assert()
        .success()
        // stderr is not a terminal here: no progress bar.
        .stderr("");
}

#[test]
fn plan_plot_writes_every_figure_as_valid_svg_and_png() {
    let s = Scratch::new();
    plan_circle(&s);
    for stem in FIGURES {
        let svg = s.path(&format!("plots/{stem}.svg"));
        let texts = svg_texts(&svg);
        let title = texts
            .iter()
            .find(|t| t.contains("circle.svg") && t.contains("Denso VS-087"))
            .unwrap_or_else(|| panic!("{stem}: no title naming specimen and robot: {texts:?}"));
        assert!(!title.is_empty());
        let (w, h, drawn) = png_info(&s.path(&format!("plots/{stem}.png")));
        assert!(w >= 1600 && h >= 1000, "{stem}: {w}x{h}");
        assert!(drawn, "{stem}: the PNG is blank");
    }
}

/// A figure that cannot be put in place fails the run with nothing written: not the
/// trajectory and report already in place, nor the other figures, nor the folder they were
/// drawn in. (A folder where a figure goes stands in for a full disk.)
#[test]
fn a_figure_that_cannot_be_written_takes_back_every_output() {
    let s = Scratch::new();
    std::fs::create_dir_all(s.path("plots/margins.png")).unwrap();
    let out = circle_with_plots(&s).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(6), "{err}");
    assert!(err.contains("margins.png"), "{err}");
    assert_eq!(file_names(s.dir.path()), ["plots"]);
    assert_eq!(file_names(&s.path("plots")), ["margins.png"]);
}

#[test]
fn figures_hold_the_expected_series() {
    let s = Scratch::new();
    plan_circle(&s);
    let has = |stem: &str, wanted: &[&str]| {
        let texts = svg_texts(&s.path(&format!("plots/{stem}.svg")));
        for w in wanted {
            assert!(
                texts.iter().any(|t| t.contains(w)),
                "{stem}: no `{w}` among {texts:?}"
            );
        }
    };
    has(
        "top-view",
        &[
            "nozzle path",
            "base path",
            "base footprint 0.960 × 0.793 m",
            "synchronisation at the start",
            "start of printing",
            "specimen",
            "worst joint velocity",
            "worst wrist margin",
            "world x (m)",
            "world y (m)",
        ],
    );
    has(
        "joint-positions",
        &[
            "joint_1",
            "joint_6",
            "beyond the limits",
            "position (rad)",
            "time (s)",
        ],
    );
    has(
        "joint-velocities",
        &["joint_3 velocity", "rad/s", "% of the"],
    );
    has("joint-accelerations", &["joint_2 acceleration", "rad/s²"]);
    has(
        "base-motion",
        &["base x velocity", "base yaw acceleration", "m/s²", "rad/s²"],
    );
    has(
        "margins",
        &[
            "manipulability",
            "wrist",
            "elbow",
            "shoulder",
            "base clearance",
            // A series and a threshold line per collision pair class, units on the axis.
            "self (exact, or a lower bound)",
            "arm–base (exact, or a lower bound)",
            "arm–specimen (exact, or a lower bound)",
            "base–specimen (exact, or a lower bound)",
            "nozzle–layer (exact, or a lower bound)",
            "floor (exact, or a lower bound)",
            "self threshold 5.0 mm",
            "arm–specimen threshold 20.0 mm",
            "floor threshold 5.0 mm",
            "clearance (mm)",
        ],
    );
}

/// The report's clearance of a class, mm (`None` when the report has none).
fn report_clearance(report: &serde_json::Value, key: &str) -> Option<f64> {
    report
        .pointer(&format!("/plan/clearances/{key}/value"))
        .and_then(serde_json::Value::as_f64)
        .map(|v| v * 1e3)
}

#[test]
fn margins_show_each_pair_class_clearance_as_the_report_gives_it() {
    // Two layers: the nozzle rides 10 mm over the layer below (nozzle–layer, threshold 3 mm)
    // and 10 mm over the floor on layer 0 (floor, threshold 5 mm).
    let s = Scratch::new();
    bin()
        .arg(CIRCLE)
        .args(["--layers", "2", "--no-speed-search", "-q"])
        .arg("-o")
        .arg(s.path("c.csv"))
        .arg("--report")
        .arg(s.path("c.json"))
        .arg("--plot")
        .arg(s.path("plots"))
        .assert()
        .success();
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(s.path("c.json")).unwrap()).unwrap();
    let nozzle = report_clearance(&report, "nozzle_layer").unwrap();
    let floor = report_clearance(&report, "floor").unwrap();
    assert!(nozzle > 3.0 && nozzle < 12.0, "nozzle–layer {nozzle} mm");
    assert!((floor - 10.0).abs() < 0.1, "floor {floor} mm");
    // `plan --plot` records while planning; `plot` rebuilds the collision world from the file.
    bin()
        .args(["plot", "-q"])
        .arg(s.path("c.csv"))
        .arg("-o")
        .arg(s.path("again"))
        .assert()
        .success();
    for dir in ["plots", "again"] {
        let texts = svg_texts(&s.path(&format!("{dir}/margins.svg")));
        for (class, key) in [
            ("self", "self"),
            ("arm–base", "arm_base"),
            ("arm–specimen", "arm_specimen"),
            ("base–specimen", "base_specimen"),
            ("nozzle–layer", "nozzle_layer"),
            ("floor", "floor"),
        ] {
            let want = format!(
                "{class} clearance: smallest {:.1} mm",
                report_clearance(&report, key).unwrap()
            );
            assert!(
                texts.iter().any(|t| t.trim().starts_with(&want)),
                "{dir}: no `{want}` among {texts:?}"
            );
        }
    }
}

#[test]
fn recorded_clearance_minimum_is_the_plans_and_lower_bounds_elsewhere() {
    use pwm_plan::plan::plan;
    use pwm_plan::robot::ClearanceClass;
    use pwm_plan::types::{Fanout, PlanOptions};

    let robot = Robot::builtin().unwrap();
    let drawing = pwm_plan::io::specimen::read_svg_file(Path::new(CIRCLE))
        .unwrap()
        .into();
    let opts = PlanOptions::defaults(&robot, 2);
    // One recorder replays the collision checks; the other takes what the planner measured.
    let mut rec = recorder(&robot, None, Some(opts.layer_height));
    let mut live = recorder(&robot, None, None);
    let mut samples: Vec<Sample> = Vec::new();
    let sinks: Vec<&mut dyn SampleSink> = vec![&mut samples, &mut rec, &mut live];
    let summary = plan(&drawing, &robot, &opts, &mut Fanout(sinks)).unwrap();
    let (r, live) = (rec.finish().unwrap(), live.finish().unwrap());
    assert!(r.collision.is_none());
    for class in ClearanceClass::ALL {
        let want = summary.clearances.get(class).as_ref().unwrap().value;
        let (lo, _) = r.range(Channel::Clearance(class));
        // The smallest value of the series is the plan's (exact) minimum: every other sample's
        // value is exact or a lower bound above it.
        assert!(
            (lo - want).abs() < 1e-12,
            "{class}: series {lo}, plan {want}"
        );
        assert_eq!(
            r.clearances.as_ref().unwrap().get(class),
            summary.clearances.get(class)
        );
        // The planner's own measurements are the replay's, sample for sample (the last one
        // aside, which the planner measures after the stream has ended).
        let (a, b) = (
            r.series(Channel::Clearance(class)),
            live.series(Channel::Clearance(class)),
        );
        assert_eq!(a.len(), b.len(), "{class}");
        // NaN where neither measured: compared by their bits.
        let same = |p: &(f64, f64), q: &(f64, f64)| {
            p.0.to_bits() == q.0.to_bits() && p.1.to_bits() == q.1.to_bits()
        };
        let differ = a.iter().zip(&b).filter(|(x, y)| !same(x, y)).count();
        assert!(
            differ <= 2,
            "{class}: {differ} of {} points differ",
            a.len()
        );
    }
    // Without collisions replayed, no clearance series.
    let mut bare = recorder(&robot, None, None);
    for s in &samples {
        bare.push(s).unwrap();
    }
    let bare = bare.finish().unwrap();
    assert!(bare.clearances.is_none());
    assert!(
        bare.range(Channel::Clearance(ClearanceClass::Floor))
            .0
            .is_infinite()
    );
}

#[test]
fn plot_command_draws_a_trajectory_file() {
    let s = Scratch::new();
    plan_circle(&s);
    let out = s.path("again");
    let markers = s.write(
        "markers.csv",
        "id,x,y,theta\n0,1.5,-1.5,0\n1,-0.8,0.5,0.3\n",
    );
    bin()
        .arg("plot")
        .arg(s.path("c.csv"))
        .arg("--report")
        .arg(s.path("c.json"))
        .arg("--specimen")
        .arg(CIRCLE)
        .arg("--markers")
        .arg(&markers)
        .arg("-o")
        .arg(&out)
        .assert()
        .success()
        .stderr("");
    for stem in FIGURES {
        svg_texts(&out.join(format!("{stem}.svg")));
        png_info(&out.join(format!("{stem}.png")));
    }
    let top = svg_texts(&out.join("top-view.svg"));
    assert!(
        top.iter().any(|t| t.contains("fiducial markers")),
        "{top:?}"
    );
    // Another specimen is plotted as given, with a warning that the file does not print it.
    let paper = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/paper-specimen.svg");
    let out = bin()
        .arg("plot")
        .arg(s.path("c.csv"))
        .arg("--specimen")
        .arg(paper)
        .arg("-o")
        .arg(s.path("other"))
        .assert()
        .success();
    let err = String::from_utf8_lossy(&out.get_output().stderr).into_owned();
    assert!(
        err.contains("paper-specimen.svg: the trajectory does not print this specimen")
            && err.contains("(walls printed: ")
            && err.contains("(bead on walls: "),
        "{err}"
    );
    // Without a specimen, no clearance series; without a report, no worst places.
    let bare = s.path("bare");
    bin()
        .args(["plot", "-q"])
        .arg(s.path("c.csv"))
        .arg("-o")
        .arg(&bare)
        .assert()
        .success()
        .stdout("");
    let top = svg_texts(&bare.join("top-view.svg"));
    assert!(top.iter().any(|t| t.contains("nozzle path")));
    assert!(!top.iter().any(|t| t.contains("worst")));
    let margins = svg_texts(&bare.join("margins.svg"));
    assert!(!margins.iter().any(|t| t.contains("base footprint")));
    // The collision clearances need no drawing: the file's extruding rows lay the specimen.
    assert!(
        margins
            .iter()
            .any(|t| t.contains("base–specimen clearance: smallest"))
    );
    // Another plan's report would mark its worst places on this file's figures: refused.
    let mut other: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(s.path("c.json")).unwrap()).unwrap();
    let n = other["plan"]["samples"].as_u64().unwrap();
    other["plan"]["samples"] = (n + 1).into();
    let other_path = s.write("other.json", &other.to_string());
    let out = bin()
        .arg("plot")
        .arg(s.path("c.csv"))
        .arg("--report")
        .arg(&other_path)
        .arg("-o")
        .arg(s.path("never"))
        .assert()
        .code(8);
    let err = String::from_utf8_lossy(&out.get_output().stderr).into_owned();
    assert!(
        err.contains("other.json: the report of another plan"),
        "{err}"
    );
    assert!(!s.path("never").exists());
}

#[test]
fn broken_trajectory_is_refused_with_a_clear_error() {
    let s = Scratch::new();
    plan_circle(&s);
    let good = std::fs::read_to_string(s.path("c.csv")).unwrap();
    // Cut in the middle of a row.
    // Cut after the first field of a row halfway down: a row with one field.
    let row = good.len() / 2 + good[good.len() / 2..].find('\n').unwrap() + 1;
    let cut = s.write("cut.csv", &good[..row + good[row..].find(',').unwrap()]);
    // A number spoiled on line 5.
    let mut lines: Vec<String> = good.lines().map(String::from).collect();
    lines[4] = lines[4].replacen(',', ",x", 4);
    let spoiled = s.write("spoiled.csv", &(lines.join("\n") + "\n"));
    let header_only = s.write("empty.csv", &format!("{}\n", good.lines().next().unwrap()));
    let cases = [
        (cut, "fields"),
        (spoiled, "line 5"),
        (header_only, "no samples"),
        (s.path("missing.csv"), "missing.csv"),
    ];
    for (path, says) in cases {
        let out = s.path("never");
        let assert = bin()
            .arg("plot")
            .arg(&path)
            .arg("-o")
            .arg(&out)
            .assert()
            .failure()
            .code(8);
        let stderr = String::from_utf8(assert.get_output().stderr.clone()).unwrap();
        assert!(
            stderr.contains(says) && stderr.contains("error"),
            "{}: {stderr}",
            path.display()
        );
        assert!(!out.exists(), "a figure was written for {}", path.display());
    }
    // A report that is not one.
    let bad = s.write("bad.json", "{\"plan\": 1}");
    let assert = bin()
        .arg("plot")
        .arg(s.path("c.csv"))
        .arg("--report")
        .arg(&bad)
        .assert()
        .failure();
    let stderr = String::from_utf8(assert.get_output().stderr.clone()).unwrap();
    assert!(stderr.contains("not a pwm-plan report"), "{stderr}");
}

/// A sample at rest except for joint 2's velocity.
fn sample(i: usize, q2_vel: f64) -> Sample {
    Sample {
        t: i as f64 * 0.01,
        layer: 0,
        extruding: true,
        contour: 0,
        base: BasePose {
            x: 0.0,
            y: 0.0,
            theta: 0.0,
        },
        arm: Joints::new(-1.57, -1.38, -1.38, 0.0, -0.39, 1.57),
        base_vel: Vector3::zeros(),
        arm_vel: Joints::new(0.0, q2_vel, 0.0, 0.0, 0.0, 0.0),
        nozzle: Point3::new(0.0, 0.5, 0.05),
    }
}

#[test]
fn recorder_keeps_a_one_sample_peak_in_bounded_memory() {
    let robot = Robot::builtin().unwrap();
    let mut rec = recorder(&robot, None, None);
    let n = 100_003;
    for i in 0..n {
        let v = if i == 77_777 { 2.5 } else { 0.01 };
        rec.push(&sample(i, v)).unwrap();
    }
    let r = rec.finish().unwrap();
    assert_eq!(r.samples, n);
    let series = r.series(Channel::JointVelocity(1));
    assert!(series.len() <= 2 * BUCKETS, "{} points", series.len());
    let (peak, at) = r.peak(Channel::JointVelocity(1));
    assert_eq!(peak, 2.5);
    assert!((at - 777.77).abs() < 1e-9, "peak at {at}");
    assert!(series.iter().any(|&(t, v)| v == 2.5 && t == at));
    assert_eq!(r.range(Channel::JointVelocity(1)), (0.01, 2.5));
    // The top view keeps the last sample and a bounded number of poses.
    assert_eq!(r.path.last().unwrap().t, (n - 1) as f64 * 0.01);
    assert!(r.path.len() <= 16_384);
}

/// The simulator's synthetic rectangle plan at 0.2 m/s, its markers and the default config.
fn rectangle(
    length: f64,
    width: f64,
    layers: u32,
) -> (
    Vec<pwm_plan::simulate::PlannedSample>,
    Vec<pwm_plan::simulate::Marker>,
    pwm_plan::simulate::SimConfig,
) {
    use pwm_plan::simulate::synthetic::RectanglePlan;
    let plan = RectanglePlan {
        length,
        width,
        speed: 0.2,
        layers,
        ..RectanglePlan::default()
    }
    .samples();
    let cfg = pwm_plan::simulate::SimConfig::default();
    let markers = pwm_plan::simulate::auto_markers(&plan, &cfg);
    (plan, markers, cfg)
}

#[test]
fn simulation_plots_show_true_and_planned_paths_fits_and_deposition_per_layer() {
    use pwm_plan::plot::{PlotContext, SIM_FIGURES, write_simulation_plots};
    use pwm_plan::simulate::simulate;

    let (plan, markers, cfg) = rectangle(1.0, 0.4, 2);
    let outcome = simulate(&plan, &markers, &cfg).unwrap();
    let robot = Robot::builtin().unwrap();
    let ctx = PlotContext {
        robot: &robot,
        joint_names: &robot.joint_names,
        specimen: "small rectangle".into(),
        contours: &[],
        worst: Vec::new(),
        markers: Vec::new(),
    };
    let s = Scratch::new();
    let files = write_simulation_plots(&outcome, &markers, &ctx, &s.path("sim")).unwrap();
    assert_eq!(files.len(), 2 * SIM_FIGURES.len());
    let paths = svg_texts(&s.path("sim/sim-paths.svg"));
    for want in [
        "small rectangle",
        "base, true path, 2 passes",
        "base, planned path",
        "nozzle as deposited",
        "lines fitted to the true base",
        "fiducial markers",
        "accuracy",
    ] {
        assert!(
            paths.iter().any(|t| t.contains(want)),
            "no `{want}`: {paths:?}"
        );
    }
    let deposition = svg_texts(&s.path("sim/sim-deposition.svg"));
    for want in ["layer 0: max", "layer 1: max", "deposition error (mm)"] {
        assert!(
            deposition.iter().any(|t| t.contains(want)),
            "no `{want}`: {deposition:?}"
        );
    }
    for stem in SIM_FIGURES {
        let (_, _, drawn) = png_info(&s.path(&format!("sim/{stem}.png")));
        assert!(drawn);
    }
}

#[test]
fn simulate_plot_draws_the_simulated_execution() {
    let s = Scratch::new();
    plan_circle(&s);
    let dir = s.path("sim");
    bin()
        .args(["simulate", "-q"])
        .arg(s.path("c.csv"))
        .arg("-o")
        .arg(s.path("c.sim.csv"))
        .arg("--metrics")
        .arg(s.path("c.sim.json"))
        .arg("--plot")
        .arg(&dir)
        .assert()
        .success()
        .stderr("");
    let paths = svg_texts(&dir.join("sim-paths.svg"));
    assert!(
        paths
            .iter()
            .any(|t| t.contains("c.csv") && t.contains("simulated execution"))
    );
    assert!(paths.iter().any(|t| t.contains("base, true path")));
    let deposition = svg_texts(&dir.join("sim-deposition.svg"));
    assert!(deposition.iter().any(|t| t.contains("layer 0: max")));
    png_info(&dir.join("sim-paths.png"));
    png_info(&dir.join("sim-deposition.png"));
}

#[test]
fn a_collision_stops_the_clearance_series_and_is_named_in_the_margins_title() {
    use pwm_plan::check::collision::CollisionChecker;
    use pwm_plan::plan::plan;
    use pwm_plan::plot::{PlotContext, write_plots};
    use pwm_plan::robot::ClearanceClass;
    use pwm_plan::types::PlanOptions;

    // A straight 1.5 m wall printed beside a 0.6 m wall already standing on the same line:
    // the wrist runs through the standing wall's top layers (as in tests/collision.rs).
    let s = Scratch::new();
    let svg = s.write(
        "line.svg",
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="1700mm" height="400mm" viewBox="0 0 1700 400"><line x1="100" y1="200" x2="1600" y2="200" stroke="black"/></svg>"#,
    );
    let robot = Robot::builtin().unwrap();
    let opts = PlanOptions::defaults(&robot, 1);
    let mut samples: Vec<Sample> = Vec::new();
    plan(
        &pwm_plan::io::specimen::read_svg_file(&svg).unwrap().into(),
        &robot,
        &opts,
        &mut samples,
    )
    .unwrap();
    let mut wall = Vec::new();
    for k in 0..60u32 {
        let z = (k + 1) as f64 * 0.01;
        wall.push((Point3::new(0.1, -0.2, z), k, false));
        wall.push((Point3::new(0.1, -0.2, z), k, true));
        wall.push((Point3::new(1.6, -0.2, z), k, true));
    }
    let mut checker = CollisionChecker::new(
        &robot.collision,
        &robot.arm,
        robot.base.link_height,
        robot.process.bead_width,
        opts.layer_height,
    );
    checker.preload(&wall);
    let mut rec = recorder(&robot, None, None).with_collisions(checker);
    for x in &samples {
        rec.push(x).unwrap();
    }
    let r = rec.finish().unwrap();
    let hit = r.collision.clone().expect("the wall is hit");
    assert!(hit.detail.starts_with("arm–specimen"), "{}", hit.detail);
    let series = r.series(Channel::Clearance(ClearanceClass::ArmSpecimen));
    assert!(series.iter().any(|(t, v)| *t <= hit.t && v.is_finite()));
    // Nothing after the collision: the checker's bounds are not defined past it.
    for class in ClearanceClass::ALL {
        let late = r.series(Channel::Clearance(class));
        assert!(
            late.iter().all(|(t, v)| *t <= hit.t + 0.02 || v.is_nan()),
            "{class}"
        );
    }
    let ctx = PlotContext {
        robot: &robot,
        joint_names: &robot.joint_names,
        specimen: "line".into(),
        contours: &[],
        worst: Vec::new(),
        markers: Vec::new(),
    };
    write_plots(&r, &ctx, &s.path("plots")).unwrap();
    let texts = svg_texts(&s.path("plots/margins.svg"));
    let want = format!("collision at {:.2} s", hit.t);
    assert!(texts.iter().any(|t| t.contains(&want)), "{texts:?}");
}

// Progress: the bars of batches and simulations are ticked by the work itself; here they are
// hidden (no terminal), and only the counts are checked.

#[test]
fn batch_ticks_its_bar_once_per_specimen_from_the_workers() {
    use pwm_plan::cli::batch::{BatchOptions, run_batch_with};
    use pwm_plan::progress::Progress;
    use pwm_plan::types::PlanOptions;

    let s = Scratch::new();
    // Unreadable specimens fail fast, and still count as done.
    let paths: Vec<_> = (0..5)
        .map(|i| s.write(&format!("bad{i}.svg"), "not an svg"))
        .collect();
    let robot = Robot::builtin().unwrap();
    let progress = Progress::counting(paths.len() as u64, "planning", "specimens", true);
    assert!(!progress.is_visible());
    let tick = |_: &pwm_plan::cli::batch::SpecimenResult| progress.inc(1);
    let opts = BatchOptions {
        jobs: 2,
        hints: false,
        out_dir: None,
    };
    let results = run_batch_with(
        &paths,
        &robot,
        &PlanOptions::defaults(&robot, 1),
        &opts,
        &tick,
    )
    .unwrap();
    assert_eq!(results.len(), 5);
    assert_eq!((progress.position(), progress.length()), (5, 5));
}

#[test]
fn simulation_reports_every_step_and_is_unchanged_by_it() {
    use pwm_plan::simulate::{simulate, simulate_with};

    let (plan, markers, cfg) = rectangle(0.6, 0.3, 1);
    let mut calls = 0usize;
    let mut last = (0, 0);
    let out = simulate_with(&plan, &markers, &cfg, None, &mut |done, total| {
        calls += 1;
        assert_eq!(done, calls);
        last = (done, total);
    })
    .unwrap();
    assert!(calls > 0);
    assert_eq!(last, (calls, calls));
    // About the plan's span at the simulator's step.
    let span = plan.last().unwrap().t - plan[0].t;
    assert!(
        (calls as f64 * cfg.dt() - span).abs() <= 0.05 * span + 2.0 * cfg.dt(),
        "{calls} steps for {span} s"
    );
    let plain = simulate(&plan, &markers, &cfg).unwrap();
    assert_eq!(out.metrics, plain.metrics);
}
