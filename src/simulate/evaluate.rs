//! The evaluation of a run: every number the metrics JSON carries.

use serde::Serialize;

use super::compensation::{ArmMetrics, LawStats};
use super::metrics::{self, ErrorStats, NozzleMetrics, Precision};
use super::{SimConfig, SimSample};
use crate::geometry::angle::wrap_angle;

/// Estimator, tracking or odometry errors against the true pose.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct PoseErrors {
    /// Horizontal position error (m).
    pub position: ErrorStats,
    /// Heading error (rad).
    pub heading: ErrorStats,
}

/// What the controller did against its limits.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct MpcMetrics {
    /// Largest |command| per axis (m/s, m/s, rad/s).
    pub max_velocity: [f64; 3],
    /// Largest |Δcommand|/Δ per axis (m/s², m/s², rad/s²).
    pub max_acceleration: [f64; 3],
    /// QP solves that failed (the previous command was held, within limits).
    pub qp_failures: u64,
    /// Largest violation of G U ≤ w in a returned QP solution, before clipping.
    pub qp_max_violation: f64,
}

/// Marker visibility over the run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct VisibilityMetrics {
    /// Fewest markers in view at any step.
    pub min_visible: u32,
    /// Mean markers in view.
    pub mean_visible: f64,
    /// Stretches with no marker in view.
    pub blind_stretches: usize,
    /// Total time with no marker in view (s).
    pub blind_time: f64,
    /// Longest such stretch (s).
    pub longest_blind: f64,
    /// Fraction of the time with fewer than two markers in view.
    pub below_two_fraction: f64,
}

/// The markers' survey errors, and what the filter made of them at the end of the run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct SurveyMetrics {
    /// Whether the filter estimated them (`ekf_marker_sigma` not zero).
    pub estimated: bool,
    /// RMS over the markers of the true survey error (x, y in m; heading in rad).
    pub error_rms: [f64; 3],
    /// RMS of what remains once the filter's final estimate is taken off.
    pub residual_rms: [f64; 3],
}

/// What compensating the estimated base error with the arm buys.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct CompensationEffect {
    /// Nozzle error with the arm holding the planned base-frame position.
    pub uncompensated: ErrorStats,
    /// Nozzle error with the arm correcting.
    pub compensated: ErrorStats,
    /// Largest consecutive-layer offset without compensation (m).
    pub uncompensated_layer_offset: f64,
    /// Largest consecutive-layer offset with compensation (m).
    pub compensated_layer_offset: f64,
    /// Compensated RMS / uncompensated RMS: 0.5 or less is "halved".
    pub rms_ratio: f64,
    /// Compensated / uncompensated largest layer offset: 1 or less is "does not grow".
    pub layer_offset_ratio: f64,
    /// 1 − `rms_ratio` (positive: compensation helps).
    pub rms_reduction: f64,
    /// The correction's dynamics.
    pub law: LawStats,
    /// The compensating arm against its joint limits.
    pub arm: ArmMetrics,
}

/// Every number the simulation reports (serialised as the JSON metrics file).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Metrics {
    /// The seed of the run.
    pub seed: u64,
    /// Simulated time (s).
    pub duration: f64,
    /// Control steps simulated.
    pub steps: usize,
    /// Laps (1 = the plan as given).
    pub laps: u32,
    /// Markers in the layout.
    pub markers: usize,
    /// Whether `nozzle` is for the compensating arm.
    pub compensate: bool,
    /// The paper's precision and accuracy of the true base path on straight stretches.
    pub precision: Precision,
    /// Deposition error of the configured arm policy.
    pub nozzle: NozzleMetrics,
    /// Both arm policies side by side.
    pub compensation: CompensationEffect,
    /// The paper's collapse threshold used for `nozzle.collapse_risk` (m).
    pub collapse_threshold: f64,
    /// Filter estimate against the true pose.
    pub estimator: PoseErrors,
    /// True pose against the plan.
    pub tracking: PoseErrors,
    /// Odometry against the true pose (why the markers are needed).
    pub odometry: PoseErrors,
    /// The markers' survey errors.
    pub survey: SurveyMetrics,
    /// Command limits as achieved.
    pub mpc: MpcMetrics,
    /// Marker visibility.
    pub visibility: VisibilityMetrics,
    /// Over many seeds (`simulate --seeds`): this run is the representative seed's.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seeds: Option<super::SeedSummary>,
}

/// What the run hands to the evaluation besides its samples.
pub(super) struct RunFacts<'a> {
    pub markers: usize,
    pub mpc: MpcMetrics,
    pub blind: &'a [(f64, f64)],
    pub law: LawStats,
    pub arm: ArmMetrics,
    pub survey: SurveyMetrics,
}

fn pose_errors(
    samples: &[SimSample],
    f: impl Fn(&SimSample) -> [f64; 3],
    g: impl Fn(&SimSample) -> [f64; 3],
) -> PoseErrors {
    let d = |s: &SimSample| {
        let (a, b) = (f(s), g(s));
        ((a[0] - b[0]).hypot(a[1] - b[1]), wrap_angle(a[2] - b[2]))
    };
    PoseErrors {
        position: ErrorStats::of(samples.iter().map(|s| d(s).0)),
        heading: ErrorStats::of(samples.iter().map(|s| d(s).1)),
    }
}

fn visibility(samples: &[SimSample], blind: &[(f64, f64)]) -> VisibilityMetrics {
    let n = samples.len().max(1) as f64;
    VisibilityMetrics {
        min_visible: samples.iter().map(|s| s.visible).min().unwrap_or(0),
        mean_visible: samples.iter().map(|s| s.visible as f64).sum::<f64>() / n,
        blind_stretches: blind.len(),
        blind_time: blind.iter().map(|(a, b)| b - a).sum(),
        longest_blind: blind.iter().map(|(a, b)| b - a).fold(0.0, f64::max),
        below_two_fraction: samples.iter().filter(|s| s.visible < 2).count() as f64 / n,
    }
}

fn ratio(a: f64, b: f64) -> f64 {
    if b > 0.0 { a / b } else { 1.0 }
}

/// The metrics of a run's samples.
pub(super) fn evaluate(samples: &[SimSample], cfg: &SimConfig, facts: RunFacts) -> Metrics {
    let xy = |p: [f64; 3]| [p[0], p[1]];
    let planned: Vec<[f64; 2]> = samples.iter().map(|s| xy(s.planned)).collect();
    let truth: Vec<[f64; 2]> = samples.iter().map(|s| xy(s.truth)).collect();
    let precision = metrics::precision(&planned, &truth, cfg.min_segment_length);
    let pass: Vec<u32> = samples
        .iter()
        .map(|s| if cfg.laps > 1 { s.lap } else { s.layer })
        .collect();
    let t: Vec<f64> = samples.iter().map(|s| s.t).collect();
    let extr: Vec<bool> = samples.iter().map(|s| s.extruding).collect();
    let noz_plan: Vec<[f64; 2]> = samples.iter().map(|s| xy(s.nozzle_planned)).collect();
    let dep: Vec<[f64; 2]> = samples.iter().map(|s| xy(s.nozzle_deposited)).collect();
    let alt: Vec<[f64; 2]> = samples.iter().map(|s| xy(s.nozzle_alternative)).collect();
    let threshold = cfg.collapse_threshold;
    let nozzle = metrics::nozzle_metrics(&pass, &t, &extr, &noz_plan, &dep, threshold);
    let other = metrics::nozzle_metrics(&pass, &t, &extr, &noz_plan, &alt, threshold);
    let (unc, comp) = if cfg.compensate {
        (&other, &nozzle)
    } else {
        (&nozzle, &other)
    };
    let mut law = facts.law;
    law.limited_fraction = law.limited_steps as f64 / samples.len().max(1) as f64;
    let rms_ratio = ratio(comp.error.rms, unc.error.rms);
    let compensation = CompensationEffect {
        uncompensated: unc.error,
        compensated: comp.error,
        uncompensated_layer_offset: unc.layer_offset_max,
        compensated_layer_offset: comp.layer_offset_max,
        rms_ratio,
        layer_offset_ratio: ratio(comp.layer_offset_max, unc.layer_offset_max),
        rms_reduction: 1.0 - rms_ratio,
        law,
        arm: facts.arm,
    };
    let duration = match (samples.first(), samples.last()) {
        (Some(a), Some(b)) => b.t - a.t,
        _ => 0.0,
    };
    Metrics {
        seed: cfg.seed,
        duration,
        steps: samples.len(),
        laps: cfg.laps,
        markers: facts.markers,
        compensate: cfg.compensate,
        precision,
        nozzle,
        compensation,
        collapse_threshold: threshold,
        estimator: pose_errors(samples, |s| s.estimate, |s| s.truth),
        tracking: pose_errors(samples, |s| s.truth, |s| s.planned),
        odometry: pose_errors(samples, |s| s.odometry, |s| s.truth),
        survey: facts.survey,
        mpc: facts.mpc,
        visibility: visibility(samples, facts.blind),
        seeds: None,
    }
}
