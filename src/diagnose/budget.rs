//! The searches' budget: how many samples of dry runs they may plan before they stop.
//!
//! Each search re-plans the print, and a plan's cost grows with its samples (its length over
//! its speed, times its rate): the hints for a long print at a low speed could take minutes.
//! So every dry run is charged, before it runs, the samples of the whole print at its speed
//! and rate (an upper bound for one candidate: a failing run stops at its violation), and a
//! run that the budget cannot pay for is not made. The budget is counted in samples, not in
//! seconds, so the same inputs give the same hints on any machine.

use crate::pipeline::base_path::BaseMemo;
use crate::plan::{PlanError, dry_run_in};
use crate::robot::Robot;
use crate::types::{Contour, Margins, PlanOptions, SampleSink, Specimen};

/// Samples of dry runs the hints of one failure, or one speed search, may plan: 3·10⁶, a
/// few seconds on this project's 2-core machine at about a microsecond a sample (the
/// pipeline benchmark). The paper specimen's 10 layers are 51,000 samples at 100 Hz.
pub const BUDGET_SAMPLES: f64 = 3e6;

/// What a search may still spend, and what its dry runs keep of each other's base paths.
#[derive(Debug)]
pub struct Budget {
    left: f64,
    ran_out: bool,
    memo: BaseMemo,
}

/// A full budget of [`BUDGET_SAMPLES`].
impl Default for Budget {
    fn default() -> Budget {
        Budget::of(BUDGET_SAMPLES)
    }
}

impl Budget {
    /// A full budget of [`BUDGET_SAMPLES`].
    pub fn new() -> Budget {
        Budget::default()
    }

    /// A budget of `samples`.
    pub fn of(samples: f64) -> Budget {
        Budget {
            left: samples,
            ran_out: false,
            memo: BaseMemo::default(),
        }
    }

    /// Whether a dry run was refused for want of budget.
    pub fn ran_out(&self) -> bool {
        self.ran_out
    }

    /// Whether the budget pays for a plan of `specimen` at `opts` (and then it does); if not,
    /// it has run out, and pays for nothing more.
    pub fn pay(&mut self, specimen: &Specimen, opts: &PlanOptions) -> bool {
        let cost = print_samples(specimen, opts);
        // A NaN cost is refused too.
        let affordable = cost.partial_cmp(&self.left).is_some_and(|o| o.is_le());
        if self.ran_out || !affordable {
            self.ran_out = true;
            return false;
        }
        self.left -= cost;
        true
    }

    /// A dry run at `opts`, its samples handed to `sink` (see [`dry_run_in`]), with the
    /// search's memo, if the budget pays for it; `None` (and the budget has run out) if not.
    pub fn dry_run(
        &mut self,
        specimen: &Specimen,
        robot: &Robot,
        opts: &PlanOptions,
        sink: &mut dyn SampleSink,
    ) -> Option<Result<Margins, PlanError>> {
        self.pay(specimen, opts)
            .then(|| dry_run_in(specimen, robot, opts, sink, Some(&self.memo)))
    }

    /// [`Budget::dry_run`] whose samples go nowhere.
    pub fn feasible(
        &mut self,
        specimen: &Specimen,
        robot: &Robot,
        opts: &PlanOptions,
    ) -> Option<Result<Margins, PlanError>> {
        self.dry_run(specimen, robot, opts, &mut ())
    }
}

/// Samples of a plan of `specimen` at `opts`: its nozzle path over the speed, at the rate.
pub fn print_samples(specimen: &Specimen, opts: &PlanOptions) -> f64 {
    let length = match specimen {
        Specimen::Drawing(d) => {
            d.contours.iter().map(Contour::length).sum::<f64>() * f64::from(opts.layers)
        }
        Specimen::Sliced(s) => s.length(),
    };
    length / opts.speed * opts.rate
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_the_budget_cannot_pay_for_is_not_made() {
        let (specimen, robot, opts) = crate::diagnose::headroom::tests::two_wall(1);
        let opts = PlanOptions { rate: 20.0, ..opts };
        let cost = print_samples(&specimen, &opts);
        let mut budget = Budget::of(1.5 * cost);
        assert!(budget.feasible(&specimen, &robot, &opts).is_some());
        assert!(!budget.ran_out());
        assert!(budget.feasible(&specimen, &robot, &opts).is_none());
        assert!(budget.ran_out());
    }
}
