//! The execution simulator on the paper's plan (`pwm-plan examples/paper-specimen.svg
//! --layers 10`, 100 Hz, ≈ 516 s of motion); the target is ≥ 100× faster than real time.
//! Run with `cargo bench --bench simulate`.
//!
//! - `PWM_SIM_BUDGET=1` also prints the error budget of `docs/simulator.md`: the median over
//!   seeds 1–5 of the deposition error with each source of error alone and with all but one,
//!   on the planned marker layout and on the default one.
//! - `PWM_SIM_SWEEP=1` prints the paper's 15-lap air-print metrics for a few settings (the
//!   calibration table).

use std::time::Instant;

use pwm_plan::io::specimen::read_svg_file;
use pwm_plan::plan::plan;
use pwm_plan::robot::Robot;
use pwm_plan::simulate::sources::{SOURCES, all_off, only, without};
use pwm_plan::simulate::synthetic::RectanglePlan;
use pwm_plan::simulate::{
    ArmModel, LayoutSpec, Marker, Metrics, PlannedSample, SimConfig, auto_markers, plan_markers,
    simulate, simulate_seeds, simulate_with,
};
use pwm_plan::types::{PlanOptions, Sample, Specimen};

fn paper_plan(robot: &Robot) -> Vec<PlannedSample> {
    let drawing = Specimen::from(
        read_svg_file(std::path::Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/examples/paper-specimen.svg"
        )))
        .expect("the paper specimen reads"),
    );
    let mut samples: Vec<Sample> = Vec::new();
    plan(
        &drawing,
        robot,
        &PlanOptions::defaults(robot, 10),
        &mut samples,
    )
    .expect("the paper specimen plans");
    samples.iter().map(PlannedSample::from).collect()
}

fn mm(v: f64) -> f64 {
    v * 1e3
}

fn summary(m: &Metrics) -> String {
    let c = &m.compensation;
    format!(
        "precision e_max {:5.2} mm, e_rms {:4.2} mm, accuracy {:5.2} mm | deposition rms {:4.2} -> {:4.2} mm \
         compensated (ratio {:.2}), layer offset {:4.2} -> {:4.2} mm | estimator rms {:4.2} mm | \
         tracking rms {:4.2} mm | markers in view >= {} (mean {:.2})",
        // The paper specimen's walls are straight: its precision is measured.
        mm(m.precision.e_max.expect("straight stretches")),
        mm(m.precision.e_rms.expect("straight stretches")),
        mm(m.precision.accuracy.expect("straight stretches")),
        mm(c.uncompensated.rms),
        mm(c.compensated.rms),
        c.rms_ratio,
        mm(c.uncompensated_layer_offset),
        mm(c.compensated_layer_offset),
        mm(m.estimator.position.rms),
        mm(m.tracking.position.rms),
        m.visibility.min_visible,
        m.visibility.mean_visible
    )
}

fn speed(robot: &Robot, plan: &[PlannedSample], markers: &[Marker]) {
    let cfg = robot.simulation.clone();
    let arm = ArmModel {
        arm: &robot.arm,
        class: robot.ik_class,
        max_acceleration: robot.motion.max_acceleration,
    };
    let mut best = f64::INFINITY;
    let mut last = None;
    for _ in 0..3 {
        let t = Instant::now();
        let out =
            simulate_with(plan, markers, &cfg, Some(arm), &mut |_, _| {}).expect("simulation runs");
        best = best.min(t.elapsed().as_secs_f64());
        last = Some(out);
    }
    let m = last.expect("ran at least once").metrics;
    println!(
        "simulate/paper_10_layers: {} steps, {:.1} s simulated, {} markers, best of 3 {:.3} s \
         -> {:.0}x real time (target >= 100x: {})",
        m.steps,
        m.duration,
        markers.len(),
        best,
        m.duration / best,
        if m.duration / best >= 100.0 {
            "met"
        } else {
            "NOT met"
        }
    );
    println!("  seed 0: {}", summary(&m));
}

/// One row of the budget: medians over seeds 1–5 (mm).
fn row(name: &str, plan: &[PlannedSample], markers: &[Marker], cfg: &SimConfig) -> String {
    let seeds: Vec<u64> = (1..=5).collect();
    let out = simulate_seeds(plan, markers, cfg, None, &seeds, &|_| {}).expect("runs");
    let s = out.metrics.seeds.expect("a seed summary");
    format!(
        "| {name} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} |",
        mm(s.uncompensated_rms.median),
        mm(s.compensated_rms.median),
        s.median_rms_ratio,
        mm(s.uncompensated_layer_offset.median),
        mm(s.compensated_layer_offset.median),
        mm(s.estimator_rms.median),
        mm(s.tracking_rms.median),
    )
}

fn budget(plan: &[PlannedSample], markers: &[Marker], cfg: &SimConfig) {
    println!(
        "| sources | deposition RMS | compensated | ratio | layer offset | compensated | \
         estimator RMS | tracking RMS |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    println!("{}", row("all (defaults)", plan, markers, cfg));
    println!("{}", row("none", plan, markers, &all_off(cfg)));
    for (i, s) in SOURCES.iter().enumerate() {
        println!(
            "{}",
            row(&format!("{} alone", s.name), plan, markers, &only(cfg, i))
        );
    }
    for (i, s) in SOURCES.iter().enumerate() {
        println!(
            "{}",
            row(
                &format!("all but {}", s.name),
                plan,
                markers,
                &without(cfg, i)
            )
        );
    }
}

fn air_print_sweep() {
    let lap = RectanglePlan {
        layers: 1,
        ..RectanglePlan::default()
    }
    .samples();
    let base = SimConfig {
        laps: 15,
        ..SimConfig::default()
    };
    let markers = auto_markers(&lap, &base);
    let cases: Vec<(&str, SimConfig)> = vec![
        ("defaults", base.clone()),
        ("no sources", all_off(&base)),
        (
            "corner noise 1 px",
            SimConfig {
                corner_sigma: 1.0,
                ekf_corner_sigma: 1.0,
                ..base.clone()
            },
        ),
        (
            "survey 3 mm/3 mrad",
            SimConfig {
                marker_pose_sigma: [0.003; 3],
                ..base.clone()
            },
        ),
        (
            "survey 5 mm/5 mrad",
            SimConfig {
                marker_pose_sigma: [0.005; 3],
                ..base.clone()
            },
        ),
        (
            "survey 5/5, paper's filter",
            paper_filter(&SimConfig {
                marker_pose_sigma: [0.005; 3],
                ..base.clone()
            }),
        ),
        ("defaults, paper's filter", paper_filter(&base)),
    ];
    let mut cases = cases;
    // Extra settings to try without rebuilding: PWM_SIM_CONFIG='delay = 0.03 ...' (TOML).
    if let Ok(text) = std::env::var("PWM_SIM_CONFIG") {
        let cfg: SimConfig = toml::from_str(&format!("laps = 15\n{text}")).expect("valid TOML");
        cases = vec![("PWM_SIM_CONFIG", cfg)];
    }
    for (name, cfg) in cases {
        let out = simulate(&lap, &markers, &cfg).expect("simulation runs");
        println!("  15 laps, {name:<26}: {}", summary(&out.metrics));
    }
}

/// The paper's filter: commands as the prediction's input, no lag, no slip estimate, surveyed
/// markers taken as exact, delayed measurements moved on by the commands.
fn paper_filter(cfg: &SimConfig) -> SimConfig {
    SimConfig {
        ekf_lag_time_constant: Some(0.0),
        ekf_scale_sigma: 0.0,
        ekf_marker_sigma: [0.0; 3],
        ekf_process_sigma: [0.0005; 3],
        delay_compensation: pwm_plan::simulate::DelayCompensation::Propagate,
        ..cfg.clone()
    }
}

fn main() {
    let robot = Robot::builtin().expect("the built-in robot loads");
    let plan = paper_plan(&robot);
    let cfg = robot.simulation.clone();
    let t = Instant::now();
    let default = auto_markers(&plan, &cfg);
    let t_default = t.elapsed().as_secs_f64();
    let spec = LayoutSpec {
        min_visible: 2,
        footprint: [robot.base.length, robot.base.width],
        bead_width: robot.process.bead_width,
    };
    let t = Instant::now();
    let planned = plan_markers(&plan, &cfg, &spec).expect("a layout").markers;
    println!(
        "markers: default placement {} in {:.3} s, planned (>= 2 in view) {} in {:.3} s",
        default.len(),
        t_default,
        planned.len(),
        t.elapsed().as_secs_f64()
    );
    speed(&robot, &plan, &planned);
    if std::env::var_os("PWM_SIM_BUDGET").is_some() {
        println!("\nerror budget, planned markers ({}):", planned.len());
        budget(&plan, &planned, &cfg);
        println!("\nerror budget, default markers ({}):", default.len());
        budget(&plan, &default, &cfg);
        println!("\nthe paper's filter, planned markers:");
        budget(&plan, &planned, &paper_filter(&cfg));
    }
    if std::env::var_os("PWM_SIM_SWEEP").is_some() {
        air_print_sweep();
    }
}
