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
//! `cargo bench --bench corridor -- --warm-up-time 1 --measurement-time 3`

use std::ops::ControlFlow;
use std::sync::Arc;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Point2;
use pwm_plan::io::specimen::read_svg_file;
use pwm_plan::pipeline::base_path::corridor::Corridor;
use pwm_plan::pipeline::base_path::{
    BaseMotion, BasePathError, BaseStrategy, Candidate, Setup, Trial,
};
use pwm_plan::pipeline::job::Job;
use pwm_plan::pipeline::nozzle_path::LayerPlan;
use pwm_plan::plan::plan;
use pwm_plan::robot::Robot;
use pwm_plan::types::{BasePathChoice, Contour, Drawing, PlanOptions, Specimen};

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
        let setup = Setup {
            robot: &robot,
            options: &opts,
            layers: LayerPlan {
                speed: opts.speed,
                ramp: robot.process.layer_ramp,
                lead: 0.5 * opts.speed * robot.process.lead_time,
                lift: opts.hop,
            },
            levelling: None,
        };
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

criterion_group!(benches, whole_plan, corridor_only);
criterion_main!(benches);
