//! Many seeds of one run: the median and the spread of what a single seed reports.
//!
//! The seeds run in parallel (each run is sequential and depends on its seed alone, so the
//! result does not depend on the threads). Only their metrics are kept; the representative
//! seed, the one whose deposition RMS is the median (the lower of the two middle ones for an
//! even count), is run again for its samples, which is cheaper in memory than keeping every
//! run's and gives the same bytes.

use rayon::prelude::*;
use serde::Serialize;

use super::{ArmModel, Marker, Metrics, PlannedSample, SimConfig, SimError, SimOutcome};

/// Median and range of one figure over the seeds.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct SeedStats {
    /// The median (the mean of the two middle values for an even count).
    pub median: f64,
    /// The smallest.
    pub min: f64,
    /// The largest.
    pub max: f64,
}

impl SeedStats {
    fn of(values: impl IntoIterator<Item = f64>) -> Self {
        let mut v: Vec<f64> = values.into_iter().collect();
        if v.is_empty() {
            return Self::default();
        }
        v.sort_by(f64::total_cmp);
        let n = v.len();
        let median = if n % 2 == 1 {
            v[n / 2]
        } else {
            0.5 * (v[n / 2 - 1] + v[n / 2])
        };
        Self {
            median,
            min: v[0],
            max: v[n - 1],
        }
    }
}

/// One seed's headline figures.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SeedRow {
    /// The seed.
    pub seed: u64,
    /// Deposition RMS without compensation (m).
    pub uncompensated_rms: f64,
    /// Deposition RMS with compensation (m).
    pub compensated_rms: f64,
    /// Largest layer offset without compensation (m).
    pub uncompensated_layer_offset: f64,
    /// Largest layer offset with compensation (m).
    pub compensated_layer_offset: f64,
    /// Estimator position RMS (m).
    pub estimator_rms: f64,
    /// Tracking position RMS, true base against the plan (m).
    pub tracking_rms: f64,
    /// The paper's precision, largest e_max (m); `None` without a straight stretch.
    pub precision_e_max: Option<f64>,
    /// The paper's precision, pooled RMS (m); `None` without a straight stretch.
    pub precision_e_rms: Option<f64>,
    /// The paper's accuracy (m); `None` without a straight stretch.
    pub accuracy: Option<f64>,
    /// Fewest markers in view.
    pub min_visible: u32,
}

impl SeedRow {
    fn of(m: &Metrics) -> Self {
        let c = &m.compensation;
        Self {
            seed: m.seed,
            uncompensated_rms: c.uncompensated.rms,
            compensated_rms: c.compensated.rms,
            uncompensated_layer_offset: c.uncompensated_layer_offset,
            compensated_layer_offset: c.compensated_layer_offset,
            estimator_rms: m.estimator.position.rms,
            tracking_rms: m.tracking.position.rms,
            precision_e_max: m.precision.e_max,
            precision_e_rms: m.precision.e_rms,
            accuracy: m.precision.accuracy,
            min_visible: m.visibility.min_visible,
        }
    }
}

/// The spread of a run over seeds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SeedSummary {
    /// The seeds, in order.
    pub seeds: Vec<u64>,
    /// The seed whose run the rest of the metrics (and the CSV) are.
    pub representative_seed: u64,
    /// Each seed's figures.
    pub runs: Vec<SeedRow>,
    /// Deposition RMS without compensation (m).
    pub uncompensated_rms: SeedStats,
    /// Deposition RMS with compensation (m).
    pub compensated_rms: SeedStats,
    /// Largest layer offset without compensation (m).
    pub uncompensated_layer_offset: SeedStats,
    /// Largest layer offset with compensation (m).
    pub compensated_layer_offset: SeedStats,
    /// Per seed, compensated / uncompensated RMS.
    pub rms_ratio: SeedStats,
    /// Per seed, compensated / uncompensated largest layer offset.
    pub layer_offset_ratio: SeedStats,
    /// The compensation's gain on the deposition RMS: median compensated RMS / median
    /// uncompensated RMS (0.5 or less: halved).
    pub median_rms_ratio: f64,
    /// The compensation's gain on the largest layer offset: median compensated / median
    /// uncompensated (1 or less: it does not grow).
    pub median_layer_offset_ratio: f64,
    /// Seeds on which compensation makes the largest layer offset larger.
    pub seeds_with_larger_layer_offset: usize,
    /// Estimator position RMS (m).
    pub estimator_rms: SeedStats,
    /// Tracking position RMS (m).
    pub tracking_rms: SeedStats,
    /// The paper's precision e_max (m); `None` without a straight stretch (the plan's base
    /// path is the same for every seed).
    pub precision_e_max: Option<SeedStats>,
    /// The paper's precision RMS (m); `None` alike.
    pub precision_e_rms: Option<SeedStats>,
    /// The paper's accuracy (m); `None` alike.
    pub accuracy: Option<SeedStats>,
}

/// a / b, 1 when b is zero (nothing to compare).
fn ratio(a: f64, b: f64) -> f64 {
    if b > 0.0 { a / b } else { 1.0 }
}

impl SeedSummary {
    fn of(runs: Vec<SeedRow>, representative_seed: u64) -> Self {
        let st = |f: &dyn Fn(&SeedRow) -> f64| SeedStats::of(runs.iter().map(f));
        let measured = |f: &dyn Fn(&SeedRow) -> Option<f64>| {
            let values: Option<Vec<f64>> = runs.iter().map(f).collect();
            values.map(SeedStats::of)
        };
        let unc = st(&|r| r.uncompensated_rms);
        let comp = st(&|r| r.compensated_rms);
        let unc_off = st(&|r| r.uncompensated_layer_offset);
        let comp_off = st(&|r| r.compensated_layer_offset);
        Self {
            seeds: runs.iter().map(|r| r.seed).collect(),
            representative_seed,
            rms_ratio: st(&|r| ratio(r.compensated_rms, r.uncompensated_rms)),
            layer_offset_ratio: st(&|r| {
                ratio(r.compensated_layer_offset, r.uncompensated_layer_offset)
            }),
            median_rms_ratio: ratio(comp.median, unc.median),
            median_layer_offset_ratio: ratio(comp_off.median, unc_off.median),
            seeds_with_larger_layer_offset: runs
                .iter()
                .filter(|r| r.compensated_layer_offset > r.uncompensated_layer_offset)
                .count(),
            estimator_rms: st(&|r| r.estimator_rms),
            tracking_rms: st(&|r| r.tracking_rms),
            precision_e_max: measured(&|r| r.precision_e_max),
            precision_e_rms: measured(&|r| r.precision_e_rms),
            accuracy: measured(&|r| r.accuracy),
            uncompensated_rms: unc,
            compensated_rms: comp,
            uncompensated_layer_offset: unc_off,
            compensated_layer_offset: comp_off,
            runs,
        }
    }
}

/// Runs `seeds` (each replacing `cfg.seed`) and returns the representative seed's run, its
/// metrics carrying the summary. `progress(done, total)` counts simulator steps over all runs.
pub fn simulate_seeds(
    plan: &[PlannedSample],
    markers: &[Marker],
    cfg: &SimConfig,
    arm: Option<ArmModel>,
    seeds: &[u64],
    progress: &(dyn Fn(usize) + Sync),
) -> Result<SimOutcome, SimError> {
    let run = |seed: u64, report: &mut dyn FnMut(usize, usize)| {
        let cfg = SimConfig {
            seed,
            ..cfg.clone()
        };
        super::simulate_with(plan, markers, &cfg, arm, report)
    };
    let counted = |seed: u64| {
        let mut last = 0;
        run(seed, &mut |done, _| {
            if done - last >= 64 {
                progress(done - last);
                last = done;
            }
        })
        .map(|o| SeedRow::of(&o.metrics))
    };
    let rows: Vec<SeedRow> = seeds
        .par_iter()
        .map(|&s| counted(s))
        .collect::<Result<_, _>>()?;
    let representative = representative(&rows, cfg.compensate);
    let mut out = run(representative, &mut |_, _| {})?;
    out.metrics.seeds = Some(SeedSummary::of(rows, representative));
    Ok(out)
}

/// The seed whose configured-policy deposition RMS is the median (the lower middle).
fn representative(rows: &[SeedRow], compensate: bool) -> u64 {
    let key = |r: &SeedRow| {
        if compensate {
            r.compensated_rms
        } else {
            r.uncompensated_rms
        }
    };
    let mut order: Vec<&SeedRow> = rows.iter().collect();
    order.sort_by(|a, b| key(a).total_cmp(&key(b)).then(a.seed.cmp(&b.seed)));
    order
        .get((order.len().max(1) - 1) / 2)
        .map_or(0, |r| r.seed)
}
