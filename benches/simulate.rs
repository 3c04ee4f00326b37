//! Speed of the execution simulator on the paper's 10-layer print (≈ 490 s of motion at
//! 100 Hz); the target is ≥ 100× faster than real time. Run with
//! `cargo bench --bench simulate`. With `PWM_SIM_SWEEP=1` it also prints the paper's 15-lap
//! air-print metrics for a few noise settings (the table in `docs/simulator.md`).

use std::time::Instant;

use pwm_plan::simulate::synthetic::RectanglePlan;
use pwm_plan::simulate::{Metrics, SimConfig, auto_markers, simulate};

fn summary(m: &Metrics) -> String {
    format!(
        "precision e_max {:5.2} mm, e_rms {:4.2} mm, accuracy {:5.2} mm | nozzle max {:5.2} rms {:4.2} mm \
         (compensated max {:5.2} rms {:4.2}) | layer offset {:5.2} mm at {:.1} s | estimator rms {:4.2} max {:5.2} mm \
         | tracking max {:5.1} mm | blind {}",
        m.precision.e_max * 1e3,
        m.precision.e_rms * 1e3,
        m.precision.accuracy * 1e3,
        m.compensation.uncompensated.max * 1e3,
        m.compensation.uncompensated.rms * 1e3,
        m.compensation.compensated.max * 1e3,
        m.compensation.compensated.rms * 1e3,
        m.nozzle.layer_offset_max * 1e3,
        m.nozzle.layer_offset_at,
        m.estimator.position.rms * 1e3,
        m.estimator.position.max * 1e3,
        m.tracking.position.max * 1e3,
        m.visibility.blind_stretches
    )
}

fn main() {
    let plan = RectanglePlan::default().samples();
    let cfg = SimConfig::default();
    let t0 = Instant::now();
    let markers = auto_markers(&plan, &cfg);
    let placing = t0.elapsed().as_secs_f64();
    let mut best = f64::INFINITY;
    let mut last = None;
    for _ in 0..3 {
        let t = Instant::now();
        let out = simulate(&plan, &markers, &cfg).expect("simulation runs");
        best = best.min(t.elapsed().as_secs_f64());
        last = Some(out);
    }
    let out = last.expect("ran at least once");
    let m = &out.metrics;
    println!(
        "simulate/paper_10_layers: {} steps, {:.1} s simulated, best of 3 {:.3} s -> {:.0}x real time \
         (auto_markers: {} markers in {:.3} s)",
        m.steps,
        m.duration,
        best,
        m.duration / best,
        markers.len(),
        placing
    );
    println!("  10 layers, defaults: {}", summary(m));
    let factor = m.duration / best;
    println!(
        "  target >= 100x real time: {}",
        if factor >= 100.0 { "met" } else { "NOT met" }
    );

    if std::env::var_os("PWM_SIM_SWEEP").is_none() {
        return;
    }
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
    let quiet = SimConfig {
        measurement_sigma: [0.0; 3],
        marker_pose_sigma: [0.0; 3],
        velocity_noise_sigma: [0.0; 3],
        slip: 0.0,
        vibration_gain_camera: 0.0,
        vibration_gain_nozzle: 0.0,
        ..base.clone()
    };
    let cases: Vec<(&str, SimConfig)> = vec![
        ("defaults", base.clone()),
        ("no noise (lag only)", quiet.clone()),
        (
            "no delay compensation",
            SimConfig {
                delay_compensation: false,
                ..base.clone()
            },
        ),
        (
            "meas 1 mm/1 mrad",
            SimConfig {
                measurement_sigma: [0.001; 3],
                ..base.clone()
            },
        ),
        (
            "meas 4 mm/4 mrad",
            SimConfig {
                measurement_sigma: [0.004; 3],
                ekf_measurement_sigma: [0.004; 3],
                ..base.clone()
            },
        ),
        (
            "marker survey 3 mm",
            SimConfig {
                marker_pose_sigma: [0.003, 0.003, 0.003],
                ..base.clone()
            },
        ),
        (
            "camera shake x3",
            SimConfig {
                vibration_gain_camera: 0.006,
                ..base.clone()
            },
        ),
        (
            "velocity noise x3",
            SimConfig {
                velocity_noise_sigma: [0.006, 0.006, 0.012],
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
            "survey 7 mm/3 mrad s1",
            SimConfig {
                marker_pose_sigma: [0.007, 0.007, 0.003],
                seed: 1,
                ..base.clone()
            },
        ),
        (
            "survey 6/4, meas 3/3",
            SimConfig {
                marker_pose_sigma: [0.006, 0.006, 0.004],
                measurement_sigma: [0.003; 3],
                ekf_measurement_sigma: [0.003; 3],
                ..base.clone()
            },
        ),
    ];
    let mut cases = cases;
    // Extra settings to try without rebuilding: PWM_SIM_CONFIG='delay = 0.03 ...' (TOML).
    if let Ok(text) = std::env::var("PWM_SIM_CONFIG") {
        let cfg: SimConfig = toml::from_str(&format!("laps = 15\n{text}")).expect("valid TOML");
        cases = vec![("PWM_SIM_CONFIG", cfg)];
    }
    for (name, cfg) in cases {
        let out = simulate(&lap, &markers, &cfg).expect("simulation runs");
        println!("  15 laps, {name:<22}: {}", summary(&out.metrics));
    }
}
