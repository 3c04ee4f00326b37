//! The driver's side of the base-path search: each candidate a strategy proposes is planned
//! through every check into the sink, and the first that passes is the plan. When none
//! passes, the failure that got furthest into the print is the one reported: it says where
//! the print cannot be done.

use std::ops::ControlFlow;
use std::sync::Arc;

use super::execute::{Attempt, Run, execute};
use super::orient::oriented_timeline;
use super::{PlanError, timeline};
use crate::check::Clearance2d;
use crate::pipeline::base_path::{BaseMotion, BasePathError, BaseSummary, Candidate, Setup, Trial};
use crate::pipeline::hose::{Hose, HoseError};
use crate::pipeline::job::Job;
use crate::pipeline::nozzle_path::footprint;
use crate::pipeline::timeline::Timeline;
use crate::types::SampleSink;

/// Rate of the timelines that compare candidates' travel times, Hz (only their travel
/// summary is read; travel moves last whole samples at the rate).
const TRAVEL_TIME_RATE: f64 = 50.0;

/// The candidate that passed: its timeline, its run, and what the strategy says of it.
pub(super) struct Passed {
    pub(super) timeline: Timeline,
    pub(super) run: Run,
    pub(super) base: BaseSummary,
    /// The strategy whose candidate it is.
    pub(super) strategy: &'static str,
    /// The candidate's number among the strategy's.
    pub(super) number: usize,
    /// Why an earlier strategy did not serve: its failure.
    pub(super) fallback: Option<String>,
}

/// A search in progress.
pub(super) struct Search<'a> {
    setup: &'a Setup<'a>,
    sink: &'a mut dyn SampleSink,
    /// The strategy proposing the candidates.
    strategy: &'static str,
    /// Only whether a candidate passes is asked (see [`execute`]).
    dry: bool,
    /// The walls the base keeps clear of.
    clearance: Clearance2d,
    /// What the hose's winding is measured against.
    hose: Hose,
    /// The timeline of the last candidate that passed the screen, to be planned next.
    screened: Option<(usize, Timeline)>,
    passed: Option<Passed>,
    /// An output failed: the search stops with it.
    fatal: Option<PlanError>,
    furthest: Furthest,
}

impl<'a> Search<'a> {
    /// A search for `job`, planning into `sink`.
    pub(super) fn new(
        job: &Job,
        setup: &'a Setup<'a>,
        sink: &'a mut dyn SampleSink,
        dry: bool,
        strategy: &'static str,
    ) -> Search<'a> {
        let (robot, opts) = (setup.robot, setup.options);
        let clearance = Clearance2d::new(
            &footprint(&job.contours, opts.corner_radius),
            robot.process.bead_width,
            robot.base.length,
            robot.base.width,
        );
        Search {
            setup,
            sink,
            dry,
            strategy,
            clearance,
            hose: Hose::new(&job.contours, opts.hose_anchor, opts.max_hose_turns),
            screened: None,
            passed: None,
            fatal: None,
            furthest: Furthest(None),
        }
    }

    /// The plan, or why there is none: an output's failure, else the furthest failure and
    /// its candidate's number.
    pub(super) fn finish(self) -> Result<Passed, (PlanError, Option<usize>)> {
        let strategy = self.strategy;
        if let Some(e) = self.fatal {
            return Err((e, None));
        }
        if let Some(p) = self.passed {
            return Ok(p);
        }
        Err(self.furthest.0.map_or_else(
            || (BasePathError::NoCandidate { strategy }.into(), None),
            |(_, n, e)| (e, Some(n)),
        ))
    }
}

impl Search<'_> {
    /// Whether the sink has stopped the search ([`SampleSink::proceed`]); its error is kept.
    fn stopped(&mut self) -> bool {
        if self.fatal.is_none()
            && let Err(e) = self.sink.proceed()
        {
            self.fatal = Some(e.into());
        }
        self.fatal.is_some()
    }
}

impl Trial for Search<'_> {
    fn attempt(&mut self, candidate: Candidate) -> ControlFlow<()> {
        if self.stopped() {
            return ControlFlow::Break(());
        }
        let robot = self.setup.robot;
        let timeline = match self.screened.take() {
            Some((n, t)) if n == candidate.number => Ok(t),
            _ => oriented_timeline(
                &candidate.job,
                &candidate.motion,
                self.setup,
                self.setup.options.rate,
                &self.hose,
            ),
        };
        let timeline = match timeline {
            Ok(t) => t,
            Err(e) => {
                self.furthest.keep(-1.0, candidate.number, e.into());
                return ControlFlow::Continue(());
            }
        };
        let layer_height = candidate.job.layer_height;
        match execute(
            &timeline,
            &self.clearance,
            layer_height,
            &self.hose,
            robot,
            self.sink,
            Attempt {
                dry: self.dry,
                base_path: self.strategy,
                base_offset: candidate.summary.offset,
            },
        ) {
            Ok(run) => {
                self.passed = Some(Passed {
                    timeline,
                    run,
                    base: candidate.summary,
                    strategy: self.strategy,
                    number: candidate.number,
                    fallback: None,
                });
                ControlFlow::Break(())
            }
            Err(e @ PlanError::Output(_)) => {
                self.fatal = Some(e);
                ControlFlow::Break(())
            }
            Err(e) => {
                if let Err(o) = self.sink.restart() {
                    self.fatal = Some(o.into());
                    return ControlFlow::Break(());
                }
                self.furthest.keep(reached(&e), candidate.number, e);
                ControlFlow::Continue(())
            }
        }
    }

    fn screen(&mut self, candidate: &Candidate) -> bool {
        // A stopped search lets the candidate through to `attempt`, which ends the search.
        if self.stopped() {
            return true;
        }
        let robot = self.setup.robot;
        // A candidate whose hose cannot keep within its limit is refused when it is planned.
        let Ok(timeline) = oriented_timeline(
            &candidate.job,
            &candidate.motion,
            self.setup,
            self.setup.options.rate,
            &self.hose,
        ) else {
            return false;
        };
        // The first layer's poses: every layer goes round the same path.
        let below = self.clearance.first_below(
            timeline.dt(),
            &robot.base.max_velocity,
            robot.planning.base_clearance,
            |j| {
                let sp = (j < timeline.len()).then(|| timeline.setpoint(j))?;
                (sp.layer == 0).then_some(sp.base)
            },
        );
        // A timeline grows with the contour: only the one planned next is kept.
        self.screened = below.is_none().then_some((candidate.number, timeline));
        below.is_none()
    }

    fn travel_time(&mut self, job: &Job, motion: &Arc<dyn BaseMotion>) -> f64 {
        timeline(job, Arc::clone(motion), self.setup, TRAVEL_TIME_RATE)
            .travel_summary()
            .time
    }

    fn unbuildable(&mut self, number: usize, error: BasePathError) {
        self.furthest.keep(-1.0, number, error.into());
    }
}

/// The candidate failure that got furthest: how far ([`reached`]), the candidate's number
/// (the first wins a tie, as if they had been planned in order), and the error.
struct Furthest(Option<(f64, usize, PlanError)>);

impl Furthest {
    fn keep(&mut self, t: f64, n: usize, e: PlanError) {
        let further = |&(best, m, _): &(f64, usize, PlanError)| t > best || (t == best && n < m);
        if self.0.as_ref().is_none_or(further) {
            self.0 = Some((t, n, e));
        }
    }
}

/// How far into the plan a failure came: the time of a violation, −1 for anything that
/// failed before the first sample. The furthest failure is the most telling one to report.
pub(super) fn reached(e: &PlanError) -> f64 {
    match e {
        PlanError::Violation(v) => v.at.t,
        PlanError::Hose(HoseError::BaseOverAnchor { t, .. }) => *t,
        PlanError::Start { .. } => 0.0,
        _ => -1.0,
    }
}
