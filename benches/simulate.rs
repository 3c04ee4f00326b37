//! Speed of the execution simulator on the paper's 10-layer print (≈ 490 s of motion at
//! 100 Hz). The target is ≥ 100× faster than real time. Run with
//! `cargo bench --bench simulate`.

use std::time::Instant;

use pwm_plan::simulate::synthetic::RectanglePlan;
use pwm_plan::simulate::{SimConfig, auto_markers, simulate};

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
    println!(
        "  precision e_max {:.2} mm, e_rms {:.2} mm, accuracy {:.2} mm, nozzle max {:.2} mm, \
         layer offset {:.2} mm, estimator rms {:.2} mm, blind stretches {}",
        m.precision.e_max * 1e3,
        m.precision.e_rms * 1e3,
        m.precision.accuracy * 1e3,
        m.nozzle.error.max * 1e3,
        m.nozzle.layer_offset_max * 1e3,
        m.estimator.position.rms * 1e3,
        m.visibility.blind_stretches
    );
}
