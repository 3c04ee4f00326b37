//! Execution simulator: behaviour that can fail. Plans are short so the debug build runs them
//! in seconds; the paper-sized run is the benchmark.

use pwm_plan::simulate::metrics::{fit_line, precision};
use pwm_plan::simulate::synthetic::RectanglePlan;
use pwm_plan::simulate::{
    DelayCompensation, Marker, PlannedSample, SimConfig, SimError, auto_markers, parse_markers,
    read_markers, simulate, write_csv, write_metrics_json,
};

/// A straight drive along +X at `speed` for `secs`, nozzle 0.55 m to the left of the base.
fn straight(speed: f64, secs: f64) -> Vec<PlannedSample> {
    let n = (secs * 100.0) as usize;
    (0..=n)
        .map(|i| {
            let t = i as f64 * 0.01;
            let x = speed * t;
            PlannedSample {
                t,
                layer: 0,
                extruding: true,
                base: [x, 0.0, 0.0],
                base_vel: [speed, 0.0, 0.0],
                nozzle: [x, 0.55, 0.005],
                arm: None,
            }
        })
        .collect()
}

/// A small rounded rectangle (1.0 × 0.4 m nozzle contour, 0.2 m/s): about 12 s a layer.
fn small_rectangle(layers: u32) -> Vec<PlannedSample> {
    RectanglePlan {
        length: 1.0,
        width: 0.4,
        speed: 0.2,
        layers,
        ..RectanglePlan::default()
    }
    .samples()
}

/// No noise, no lag, no slip, no shake.
fn quiet() -> SimConfig {
    SimConfig {
        corner_sigma: 0.0,
        marker_pose_sigma: [0.0; 3],
        velocity_noise_sigma: [0.0; 3],
        slip: 0.0,
        lag_time_constant: 0.0,
        odometry_scale_error: 0.0,
        odometry_heading_drift: 0.0,
        vibration_gain_camera: 0.0,
        vibration_gain_nozzle: 0.0,
        ..SimConfig::default()
    }
}

#[test]
fn line_fit_gives_the_known_error_on_synthetic_data() {
    // y = 0.5 x + 1 plus residuals +d, −d, −d, +d at x = 0, 1, 2, 3 (orthogonal to 1 and x, so
    // the fit recovers the line exactly): e_max = d and e_rms = d.
    let d = 0.004;
    let mut pts = Vec::new();
    for rep in 0..5 {
        for (x, r) in [(0.0, d), (1.0, -d), (2.0, -d), (3.0, d)] {
            pts.push([x + 0.0 * rep as f64, 0.5 * x + 1.0 + r]);
        }
    }
    let fit = fit_line(&pts, false).expect("fit");
    assert!(
        (fit.a - 0.5).abs() < 1e-12 && (fit.b - 1.0).abs() < 1e-12,
        "{fit:?}"
    );
    assert!(
        (fit.e_max - d).abs() < 1e-12 && (fit.e_rms - d).abs() < 1e-12,
        "{fit:?}"
    );
    // Swapped roles: the same data mirrored about y = x.
    let mirrored: Vec<[f64; 2]> = pts.iter().map(|p| [p[1], p[0]]).collect();
    let fit2 = fit_line(&mirrored, true).expect("fit");
    assert!((fit2.e_max - d).abs() < 1e-12 && (fit2.e_rms - d).abs() < 1e-12);
    // Accuracy: the distance from a parallel line 3 mm above is 3 mm · cos(atan 0.5).
    let dist = fit.distance([2.0, 2.0 + 0.003]);
    assert!((dist - 0.003 / (1.25f64).sqrt()).abs() < 1e-12);
    assert!(fit_line(&[[1.0, 1.0]], false).is_none());
    assert!(fit_line(&[[1.0, 1.0], [1.0, 2.0]], false).is_none());
}

#[test]
fn precision_pools_laps_and_swaps_axes_for_y_segments() {
    // Two laps of an L: 1 m along +X then 0.5 m along +Y, 1 mm steps. The actual path is
    // offset by a constant 2 mm on lap 0 and −2 mm on lap 1, across each segment, so the
    // pooled fit lies on the plan (accuracy 0) with e_max = e_rms = 2 mm.
    let mut planned = Vec::new();
    let mut actual = Vec::new();
    for lap in 0..2 {
        let off = if lap == 0 { 0.002 } else { -0.002 };
        for i in 0..=1000 {
            let x = i as f64 * 0.001;
            planned.push([x, 0.0]);
            // The corner point belongs to both stretches: offset it across both.
            actual.push([if i == 1000 { x + off } else { x }, off]);
        }
        for i in 1..=500 {
            let y = i as f64 * 0.001;
            planned.push([1.0, y]);
            actual.push([1.0 + off, y]);
        }
        // Jump back to the start (a non-straight step that separates the laps).
        planned.push([0.3, 0.9]);
        actual.push([0.3, 0.9]);
    }
    let p = precision(&planned, &actual, 0.2);
    assert_eq!(p.segments.len(), 2, "{:#?}", p.segments);
    assert!(p.segments.iter().all(|s| s.passes == 2));
    assert!(!p.segments[0].fit.swapped && p.segments[1].fit.swapped);
    // The shared corner point tilts the fits by ~1e-7; otherwise exact.
    let (e_max, e_rms, accuracy) = (p.e_max.unwrap(), p.e_rms.unwrap(), p.accuracy.unwrap());
    assert!((e_max - 0.002).abs() < 1e-6, "e_max {e_max}");
    assert!((e_rms - 0.002).abs() < 1e-6, "e_rms {e_rms}");
    assert!(accuracy < 1e-6, "accuracy {accuracy}");
    // Only the curve between: nothing to fit, nothing measured (not a zero error).
    let arc: Vec<[f64; 2]> = (0..400)
        .map(|i| f64::from(i) * 0.01)
        .map(|a: f64| [a.cos(), a.sin()])
        .collect();
    let p = precision(&arc, &arc, 0.2);
    assert!(p.segments.is_empty());
    assert_eq!((p.e_max, p.e_rms, p.accuracy), (None, None, None));
}

#[test]
fn ekf_converges_without_noise() {
    // A world without noise and a filter that knows the markers are exact: the start error
    // goes. (With survey biases to estimate, the absolute pose is only known to the bias prior
    // over the square root of the markers seen: see the next test.)
    let plan = straight(0.1, 8.0);
    let cfg = SimConfig {
        initial_pose_error: [0.02, -0.015, 0.03],
        ekf_marker_sigma: [0.0; 3],
        ..quiet()
    };
    let markers = auto_markers(&plan, &cfg);
    let out = simulate(&plan, &markers, &cfg).unwrap();
    let first = out.samples[0];
    let last = out.samples.last().unwrap();
    let err = |s: &pwm_plan::simulate::SimSample| {
        (
            (s.estimate[0] - s.truth[0]).hypot(s.estimate[1] - s.truth[1]),
            (s.estimate[2] - s.truth[2]).abs(),
        )
    };
    assert!(err(&first).0 > 0.02, "starts wrong");
    let (pos, head) = err(last);
    assert!(
        pos < 1e-4 && head < 1e-4,
        "final estimator error {pos} m, {head} rad"
    );
    // And the controller then brings the true base onto the plan (2 s before the end, where
    // the horizon does not yet see the plan stop).
    let s = &out.samples[out.samples.len() - 200];
    let track = (s.truth[0] - s.planned[0]).hypot(s.truth[1] - s.planned[1]);
    assert!(track < 1e-3, "final tracking error {track}");
    assert_eq!(out.metrics.visibility.blind_stretches, 0);
}

#[test]
fn delay_compensation_beats_no_compensation_on_the_same_seed() {
    // A long delay on a fast straight: fusing an image as if it were taken now puts the
    // estimate 0.3 s × 0.5 m/s behind the base.
    let plan = straight(0.5, 8.0);
    let update = SimConfig {
        seed: 7,
        delay: 0.3,
        ..SimConfig::default()
    };
    let markers = auto_markers(&plan, &update);
    let run = |d: DelayCompensation| {
        let cfg = SimConfig {
            delay_compensation: d,
            ..update.clone()
        };
        simulate(&plan, &markers, &cfg)
            .unwrap()
            .metrics
            .estimator
            .position
            .rms
    };
    let (a, b, c) = (
        run(DelayCompensation::Update),
        run(DelayCompensation::Propagate),
        run(DelayCompensation::None),
    );
    assert!(
        a < 0.7 * c && b < 0.7 * c,
        "update {a} m, propagate {b} m, none {c} m"
    );
    assert!(
        a <= b,
        "the update at the capture instant ({a} m) loses to the paper's propagation ({b} m)"
    );
}

#[test]
fn mpc_respects_velocity_and_acceleration_limits() {
    // The plan asks for 1.6 m/s from a standstill and a start 0.3 m off: both limits bind.
    let plan = straight(1.6, 3.0);
    let cfg = SimConfig {
        initial_pose_error: [-0.3, 0.2, 0.4],
        ..SimConfig::default()
    };
    let out = simulate(&plan, &auto_markers(&plan, &cfg), &cfg).unwrap();
    let m = out.metrics.mpc;
    for a in 0..3 {
        assert!(m.max_velocity[a] <= cfg.max_velocity[a] + 1e-12, "{m:?}");
        assert!(
            m.max_acceleration[a] <= cfg.max_acceleration[a] * (1.0 + 1e-9),
            "{m:?}"
        );
    }
    assert!(
        m.max_velocity[0] > 0.99 * cfg.max_velocity[0],
        "velocity limit never reached: {m:?}"
    );
    assert!(
        m.max_acceleration[0] > 0.99 * cfg.max_acceleration[0],
        "{m:?}"
    );
    assert_eq!(m.qp_failures, 0);
    assert!(
        m.qp_max_violation < 1e-6,
        "QP solution violates G U <= w by {}",
        m.qp_max_violation
    );
    // Same check from the recorded commands.
    for w in out.samples.windows(2) {
        for a in 0..3 {
            let acc = (w[1].command[a] - w[0].command[a]).abs() / 0.01;
            assert!(acc <= cfg.max_acceleration[a] * (1.0 + 1e-9) + 1e-9);
        }
    }
}

#[test]
fn paper_form_mpc_with_one_step_prediction_tracks_a_line() {
    // mpc_step = 1 is the paper's Δ_m = Δ (a QP every 10 ms).
    let plan = straight(0.1, 3.0);
    let cfg = SimConfig {
        mpc_step: 1,
        horizon: 10,
        initial_pose_error: [0.01, 0.0, 0.0],
        ..quiet()
    };
    let out = simulate(&plan, &auto_markers(&plan, &cfg), &cfg).unwrap();
    let s = &out.samples[out.samples.len() - 50];
    let track = (s.truth[0] - s.planned[0]).hypot(s.truth[1] - s.planned[1]);
    assert!(track < 1e-3, "tracking error {track}");
    assert_eq!(out.metrics.mpc.qp_failures, 0);
}

#[test]
fn a_single_sample_plan_runs() {
    let plan = straight(0.0, 0.0);
    assert_eq!(plan.len(), 1);
    let out = simulate(&plan, &[], &SimConfig::default()).unwrap();
    assert_eq!(out.samples.len(), 1);
    assert!(out.metrics.precision.segments.is_empty());
}

#[test]
fn same_seed_gives_identical_files_and_another_seed_does_not() {
    let plan = small_rectangle(1);
    let cfg = SimConfig {
        seed: 42,
        ..SimConfig::default()
    };
    let markers = auto_markers(&plan, &cfg);
    let files = |cfg: &SimConfig| {
        let out = simulate(&plan, &markers, cfg).unwrap();
        let (mut csv, mut json) = (Vec::new(), Vec::new());
        write_csv(&out, &mut csv).unwrap();
        write_metrics_json(&out.metrics, &mut json).unwrap();
        (csv, json)
    };
    let a = files(&cfg);
    let b = files(&cfg);
    assert!(a == b, "same seed, different output");
    let c = files(&SimConfig {
        seed: 43,
        ..cfg.clone()
    });
    assert!(a.0 != c.0, "the seed changes nothing");
    let text = String::from_utf8(a.0).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    assert!(header.starts_with("t,layer,lap,extruding,visible,plan_x"));
    let cols = header.split(',').count();
    assert_eq!(cols, 31);
    assert!(lines.all(|l| l.split(',').count() == cols));
}

#[test]
fn auto_markers_keep_a_marker_in_view_along_the_nominal_path() {
    let plan = small_rectangle(2);
    let cfg = quiet();
    let markers = auto_markers(&plan, &cfg);
    assert!(!markers.is_empty());
    let out = simulate(&plan, &markers, &cfg).unwrap();
    assert!(
        out.blind_stretches.is_empty(),
        "{:?} {:?}",
        out.blind_stretches,
        out.metrics.tracking
    );
    assert!(out.metrics.visibility.min_visible >= 1);
}

#[test]
fn no_markers_means_one_blind_stretch_over_the_whole_run() {
    let plan = straight(0.1, 1.0);
    let out = simulate(&plan, &[], &quiet()).unwrap();
    assert_eq!(out.blind_stretches, vec![(0.0, 1.0)]);
    assert_eq!(out.metrics.visibility.min_visible, 0);
}

#[test]
fn a_marker_counts_only_when_wholly_inside_the_view() {
    // Base at the origin facing +X; the default camera (0.5 m behind the centre, 0.4 m up,
    // looking back 45° down) sees the floor around x ≈ −0.9.
    let plan = straight(0.0, 0.1);
    let cfg = quiet();
    let seen = |m: Marker| simulate(&plan, &[m], &cfg).unwrap().samples[0].visible;
    assert_eq!(
        seen(Marker {
            id: 0,
            x: -0.9,
            y: 0.0,
            theta: 0.0
        }),
        1
    );
    assert_eq!(
        seen(Marker {
            id: 0,
            x: -0.9,
            y: 0.0,
            theta: 0.7
        }),
        1
    );
    // Straddling the lateral edge of the view: some corners out.
    assert_eq!(
        seen(Marker {
            id: 0,
            x: -0.9,
            y: 0.52,
            theta: 0.0
        }),
        0
    );
    // In front of the base (behind the camera) and beyond the range.
    assert_eq!(
        seen(Marker {
            id: 0,
            x: 0.9,
            y: 0.0,
            theta: 0.0
        }),
        0
    );
    assert_eq!(
        seen(Marker {
            id: 0,
            x: -3.5,
            y: 0.0,
            theta: 0.0
        }),
        0
    );
}

#[test]
fn laps_repeat_the_first_layer() {
    let plan = small_rectangle(2);
    let layer0 = plan.iter().filter(|s| s.layer == 0).count();
    let cfg = SimConfig { laps: 3, ..quiet() };
    let out = simulate(&plan, &auto_markers(&plan, &cfg), &cfg).unwrap();
    let n = out.samples.len();
    assert!(
        n.abs_diff(3 * layer0) <= 1,
        "{n} steps for 3 laps of {layer0}"
    );
    assert!(out.samples.iter().all(|s| s.layer == 0));
    assert_eq!(out.samples.last().unwrap().lap, 2);
    assert!(
        out.samples
            .windows(2)
            .all(|w| w[1].t > w[0].t && w[1].lap >= w[0].lap)
    );
    assert_eq!(out.metrics.nozzle.per_pass.len(), 3);
    // The straight stretches are pooled over the laps.
    assert!(out.metrics.precision.segments.iter().any(|s| s.passes == 3));
}

#[test]
fn compensation_with_the_arm_reduces_the_nozzle_error() {
    let plan = small_rectangle(1);
    let cfg = SimConfig {
        compensate: true,
        ..SimConfig::default()
    };
    let out = simulate(&plan, &auto_markers(&plan, &cfg), &cfg).unwrap();
    let c = out.metrics.compensation;
    assert!(c.compensated.rms < c.uncompensated.rms, "{c:?}");
    assert!(c.rms_reduction > 0.0);
    assert_eq!(out.metrics.nozzle.error, c.compensated);
}

#[test]
fn bad_input_gives_typed_errors() {
    let cfg = SimConfig::default();
    assert!(matches!(simulate(&[], &[], &cfg), Err(SimError::EmptyPlan)));
    let mut plan = straight(0.1, 0.5);
    plan[10].base[1] = f64::NAN;
    assert!(matches!(
        simulate(&plan, &[], &cfg),
        Err(SimError::NonFinite {
            index: 10,
            field: "base",
            ..
        })
    ));
    let mut plan = straight(0.1, 0.5);
    plan[20].t = plan[19].t;
    assert!(matches!(
        simulate(&plan, &[], &cfg),
        Err(SimError::NonMonotonicTime { index: 20, .. })
    ));
    let plan = straight(0.1, 0.5);
    let bad = SimConfig {
        delay: 0.8,
        ..SimConfig::default()
    };
    assert!(matches!(
        simulate(&plan, &[], &bad),
        Err(SimError::Config { field: "delay", .. })
    ));
    let bad = SimConfig {
        laps: 0,
        ..SimConfig::default()
    };
    assert!(matches!(
        simulate(&plan, &[], &bad),
        Err(SimError::Config { field: "laps", .. })
    ));
    let m = Marker {
        id: 3,
        x: f64::INFINITY,
        y: 0.0,
        theta: 0.0,
    };
    assert!(matches!(
        simulate(&plan, &[m], &cfg),
        Err(SimError::BadMarker { id: 3 })
    ));
    let mut plan = straight(0.1, 0.5);
    plan[1].t = 1e12;
    assert!(matches!(
        simulate(&plan, &[], &cfg),
        Err(SimError::NonMonotonicTime { .. }) | Err(SimError::TooLong { .. })
    ));
}

#[test]
fn marker_files_parse_or_say_which_line_is_wrong() {
    let ok = "# surveyed 2026-12-01\nid,x,y,theta\n0, 1.0, -0.5, 0.0\n\n7,2.5,0.25,1.25\n";
    let m = parse_markers(ok).unwrap();
    assert_eq!(m.len(), 2);
    // A spreadsheet's byte-order mark before the header is skipped.
    let bom = "\u{FEFF}id,x,y,theta\n0,1.0,-0.5,0.0\n";
    assert_eq!(parse_markers(bom).unwrap().len(), 1);
    assert_eq!(
        m[1],
        Marker {
            id: 7,
            x: 2.5,
            y: 0.25,
            theta: 1.25
        }
    );
    for (text, line) in [
        ("", 1),
        ("x,y\n", 1),
        ("id,x,y,theta\n0,1,2\n", 2),
        ("id,x,y,theta\n0,1,2,nan\n", 2),
        ("id,x,y,theta\n-1,1,2,0\n", 2),
        ("id,x,y,theta\n0,1,2,0\n0,3,4,0\n", 3),
        ("id,x,y,theta\n0,1,abc,0\n", 2),
        // A header and no marker: nothing to localise by.
        ("id,x,y,theta\n", 1),
        ("# none yet\nid,x,y,theta\n\n", 3),
    ] {
        let err = parse_markers(text).unwrap_err();
        assert_eq!(err.0, line, "{text:?}: {err:?}");
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("markers.csv");
    std::fs::write(&path, "id,x,y,theta\n1,0,0,oops\n").unwrap();
    match read_markers(&path) {
        Err(SimError::MarkerFile { line: 2, .. }) => {}
        other => panic!("{other:?}"),
    }
    assert!(matches!(
        read_markers(&dir.path().join("missing.csv")),
        Err(SimError::MarkerIo { .. })
    ));
    std::fs::write(&path, ok).unwrap();
    assert_eq!(read_markers(&path).unwrap().len(), 2);
}

#[test]
fn config_deserialises_with_defaults_and_rejects_unknown_fields() {
    let cfg: SimConfig = toml::from_str("delay = 0.03\nlaps = 15\n").unwrap();
    assert_eq!(cfg.delay, 0.03);
    assert_eq!(cfg.laps, 15);
    assert_eq!(cfg.horizon, SimConfig::default().horizon);
    assert!(toml::from_str::<SimConfig>("dleay = 0.03\n").is_err());
}
