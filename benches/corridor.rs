//! The searched base path (`--base-path search`) on the specimens the ring cannot serve.
//!
//! - `searched base path, 1 layer at 20 Hz`: the whole plan (reach map, lattice, shortest
//!   path, smoothing, then the candidate through every check) of one layer at 20 Hz, so that
//!   the search's share dominates;
//! - `corridor and search`: the strategy alone (reach map, each contour's lattice, its
//!   shortest path, the smoothing and its check) up to the first candidate it could build,
//!   which a trial that takes it as it comes ends the search on: for the paper specimen and a
//!   50 m contour (a closed 20 × 5 m rectangle with 1 m corners), against the target of 2 s on
//!   one core. Measured on a shared 2-core machine: 0.18 s and 1.40 s.
//!
//! - `corridor methods`: the two ways of following the lattice path (`--corridor-method
//!   kernel`, the default, and `relax`) on the slicer fixtures that need the search, the
//!   strategy alone up to its first candidate (as above); and, printed once per fixture and
//!   method, the whole plan at 20 Hz (its time, the candidate that passed) and the quality
//!   of its base path measured on the planned samples: length, the largest yaw rate and
//!   linear acceleration (central differences of the sampled poses), the least footprint
//!   clearance and joint-limit margin (the plan's own checks).
//!
//! `cargo bench --bench corridor -- --warm-up-time 1 --measurement-time 3`

use std::ops::ControlFlow;
use std::sync::Arc;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Point2;
use pwm_plan::io::specimen::{read_file, read_svg_file};
use pwm_plan::kinematics::BasePose;
use pwm_plan::pipeline::base_path::corridor::Corridor;
use pwm_plan::pipeline::base_path::{
    BaseMotion, BasePathError, BaseStrategy, Candidate, Setup, Trial,
};
use pwm_plan::pipeline::condition::condition;
use pwm_plan::pipeline::job::Job;
use pwm_plan::pipeline::nozzle_path::LayerPlan;
use pwm_plan::plan::plan;
use pwm_plan::robot::Robot;
use pwm_plan::types::{
    BasePathChoice, Contour, CorridorMethod, Drawing, OutputError, PlanOptions, Sample, SampleSink,
    Specimen,
};

fn inkscape(name: &str) -> Specimen {
    let path = format!(
        "{}/tests/data/slicers/inkscape/{name}.plain.svg",
        env!("CARGO_MANIFEST_DIR")
    );
    Specimen::from(read_svg_file(std::path::Path::new(&path)).unwrap())
}

fn whole_plan(c: &mut Criterion) {
    let robot = Robot::builtin().unwrap();
    let mut g = c.benchmark_group("searched base path, 1 layer at 20 Hz");
    g.sample_size(10);
    for name in ["s-wall", "l-room", "two-columns"] {
        let drawing = inkscape(name);
        let opts = PlanOptions {
            rate: 20.0,
            base_path: BasePathChoice::Search,
            ..PlanOptions::defaults(&robot, 1)
        };
        g.bench_function(name, |b| {
            b.iter(|| plan(&drawing, &robot, &opts, &mut ()).unwrap())
        });
    }
    g.finish();
}

/// A trial that takes the first candidate that could be built, without planning it.
struct First(usize);

impl Trial for First {
    fn attempt(&mut self, _: Candidate) -> ControlFlow<()> {
        self.0 += 1;
        ControlFlow::Break(())
    }
    fn screen(&mut self, _: &Candidate) -> bool {
        true
    }
    fn travel_time(&mut self, _: &Job, _: &Arc<dyn BaseMotion>) -> f64 {
        0.0
    }
    fn unbuildable(&mut self, _: usize, _: BasePathError) {}
}

/// A closed rectangle of `w` × `h` m with corners rounded at `r`, as chords of about 1 cm.
fn rounded_rectangle(w: f64, h: f64, r: f64) -> Contour {
    let mut points = Vec::new();
    let corners = [
        (w - r, r, -0.5),
        (w - r, h - r, 0.0),
        (r, h - r, 0.5),
        (r, r, 1.0),
    ];
    for (cx, cy, start) in corners {
        let n = (r * std::f64::consts::FRAC_PI_2 / 0.01).ceil() as usize;
        for k in 0..=n {
            let a = std::f64::consts::PI * (start + 0.5 * k as f64 / n as f64);
            points.push(Point2::new(cx + r * a.cos(), cy + r * a.sin()));
        }
    }
    Contour {
        points,
        closed: true,
    }
}

/// What a strategy needs besides the job, as the plan sets it up on a flat floor.
fn setup<'a>(robot: &'a Robot, opts: &'a PlanOptions) -> Setup<'a> {
    Setup {
        robot,
        options: opts,
        layers: LayerPlan {
            speed: opts.speed,
            ramp: robot.process.layer_ramp,
            lead: 0.5 * opts.speed * robot.process.lead_time,
            lift: opts.hop,
        },
        levelling: None,
        memo: None,
    }
}

fn corridor_only(c: &mut Criterion) {
    let robot = Robot::builtin().unwrap();
    let mut g = c.benchmark_group("corridor and search");
    g.sample_size(10);
    let long = Specimen::from(Drawing {
        contours: vec![rounded_rectangle(20.0, 5.0, 1.0)],
        warnings: Vec::new(),
    });
    let paper = Specimen::from(
        read_svg_file(std::path::Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/examples/paper-specimen.svg"
        )))
        .unwrap(),
    );
    for (name, specimen) in [("paper specimen", &paper), ("50 m contour", &long)] {
        let opts = PlanOptions::defaults(&robot, 1);
        let job = Job::new(&specimen.sliced(opts.layers, opts.layer_height), true).unwrap();
        let setup = setup(&robot, &opts);
        g.bench_function(name, |b| {
            b.iter(|| {
                let mut trial = First(0);
                Corridor.search(&job, &setup, &mut trial).unwrap();
                assert_eq!(trial.0, 1, "the corridor proposes a candidate");
            })
        });
    }
    g.finish();
}

/// The sampled base poses of the plan that passed.
#[derive(Default)]
struct Poses(Vec<(f64, BasePose)>);

impl SampleSink for Poses {
    fn push(&mut self, s: &Sample) -> Result<(), OutputError> {
        self.0.push((s.t, s.base));
        Ok(())
    }
    fn restart(&mut self) -> Result<(), OutputError> {
        self.0.clear();
        Ok(())
    }
}

impl Poses {
    /// The largest |yaw rate| (rad/s) and linear acceleration (m/s²), by central differences.
    fn peaks(&self) -> (f64, f64) {
        let p = &self.0;
        let (mut yaw, mut acc) = (0.0f64, 0.0f64);
        for w in p.windows(3) {
            let (a, b, c) = (&w[0], &w[1], &w[2]);
            let (h0, h1) = (b.0 - a.0, c.0 - b.0);
            if h0 <= 0.0 || h1 <= 0.0 {
                continue;
            }
            yaw = yaw.max(((c.1.theta - a.1.theta) / (h0 + h1)).abs());
            let ax = ((c.1.x - b.1.x) / h1 - (b.1.x - a.1.x) / h0) / (0.5 * (h0 + h1));
            let ay = ((c.1.y - b.1.y) / h1 - (b.1.y - a.1.y) / h0) / (0.5 * (h0 + h1));
            acc = acc.max(ax.hypot(ay));
        }
        (yaw, acc)
    }
}

const METHODS: [(&str, CorridorMethod); 2] = [
    ("kernel", CorridorMethod::Kernel),
    ("relax", CorridorMethod::Relax),
];

/// The fixtures that need the search, by name and file under `tests/data/slicers/`.
const FIXTURES: [(&str, &str); 4] = [
    ("s-wall-tight", "cura/s-wall-tight.gcode"),
    ("l-room", "inkscape/l-room.plain.svg"),
    ("l-room-cura", "cura/l-room.gcode"),
    ("two-columns", "inkscape/two-columns.plain.svg"),
];

/// A fixture and its options: one layer of a drawing, a G-code's own layers; 20 Hz.
fn fixture(file: &str) -> (Specimen, PlanOptions) {
    let robot = Robot::builtin().unwrap();
    let path = format!("{}/tests/data/slicers/{file}", env!("CARGO_MANIFEST_DIR"));
    let specimen = read_file(std::path::Path::new(&path)).unwrap();
    let opts = PlanOptions {
        rate: 20.0,
        base_path: BasePathChoice::Search,
        ..PlanOptions::defaults(&robot, 1)
    }
    .for_specimen(&specimen);
    (specimen, opts)
}

fn methods(c: &mut Criterion) {
    let robot = Robot::builtin().unwrap();
    println!(
        "{:<14} {:<7} {:>7} {:>4} {:>9} {:>9} {:>10} {:>10} {:>9}",
        "fixture",
        "method",
        "plan s",
        "cand",
        "length m",
        "yaw rad/s",
        "acc m/s²",
        "clear mm",
        "joint rad"
    );
    for (name, file) in FIXTURES {
        let (specimen, opts) = fixture(file);
        for (label, method) in METHODS {
            let opts = PlanOptions {
                corridor_method: method,
                ..opts.clone()
            };
            let mut poses = Poses::default();
            let start = std::time::Instant::now();
            let summary = match plan(&specimen, &robot, &opts, &mut poses) {
                Ok(s) => s,
                Err(e) => {
                    println!("{name:<14} {label:<7} refused: {e}");
                    continue;
                }
            };
            let time = start.elapsed().as_secs_f64();
            let (yaw, acc) = poses.peaks();
            let m = &summary.margins;
            let value =
                |e: &Option<pwm_plan::types::Extreme>| e.as_ref().map_or(f64::NAN, |e| e.value);
            println!(
                "{name:<14} {label:<7} {time:>7.2} {:>4} {:>9.3} {yaw:>9.3} {acc:>10.3} {:>10.1} {:>9.3}",
                summary.base_candidate,
                summary.base.path_length,
                value(&m.base_clearance) * 1e3,
                value(&m.joint_position_margin),
            );
        }
    }
    let mut g = c.benchmark_group("corridor methods");
    g.sample_size(10);
    for (name, file) in FIXTURES {
        let (specimen, opts) = fixture(file);
        // The job as the plan makes it: conditioned (a slicer's tiny segments merged).
        let printed = condition(&specimen, &robot.conditioning).unwrap().specimen;
        let sliced = printed.sliced(opts.layers, opts.layer_height);
        let job = Job::new(&sliced, matches!(printed, Specimen::Drawing(_))).unwrap();
        for (label, method) in METHODS {
            let opts = PlanOptions {
                corridor_method: method,
                ..opts.clone()
            };
            let setup = setup(&robot, &opts);
            g.bench_function(format!("{name}, {label}"), |b| {
                b.iter(|| {
                    let mut trial = First(0);
                    Corridor.search(&job, &setup, &mut trial).unwrap();
                    assert_eq!(trial.0, 1, "the corridor proposes a candidate");
                })
            });
        }
    }
    g.finish();
}

criterion_group!(benches, whole_plan, corridor_only, methods);
criterion_main!(benches);
