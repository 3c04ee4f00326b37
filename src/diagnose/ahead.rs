//! The speed search started before the plan is done, on a thread of its own.
//!
//! The search opens from margins of the plan it searches above: those of its first layer
//! (the corners, the leads, the move from park), which the plan tells its sinks when that
//! layer is done ([`SampleSink::first_layer`]). So the whole search runs while the rest of
//! the plan is made. The first layer's margins also predict better than the whole plan's:
//! the moves back to park at the end (a back-off, the joint move) are timed by their own
//! limits and do not speed up with the nozzle, yet on a tall column they held the worst base
//! acceleration, and opened the search far below its answer.
//!
//! When the plan is done, the search ahead's answer stands if it searched the base path the
//! plan passed on, from that candidate's first layer: it is then the answer of the search
//! run after the plan, byte for byte. If not (another candidate passed), it is stopped and
//! the search runs after the plan, from the passing candidate's first layer (a plan of one
//! layer, which tells none, from its own margins). Either way the speed reported is one whose
//! full plan passed at the plan's rate.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::thread::{Scope, ScopedJoinHandle};

use super::Budget;
use super::headroom::{
    Opening, SpeedHeadroom, headroom, predicted_from_margins, search, speed_headroom,
};
use crate::plan::{PlanError, PlanSummary};
use crate::robot::Robot;
use crate::types::{
    BasePathChoice, FirstLayer, OutputError, PlanOptions, Sample, SampleSink, Specimen,
};

/// The options of the speed search above a plan of `options` that passed on `base_path` at
/// `offset`: the same kind of base path, and on the ring at the same offset, so the speed is
/// the one this plan has room for (and a failing speed fails on one ring, not after every
/// other offset has been planned up to its violation too).
pub fn pinned(options: &PlanOptions, base_path: &'static str, offset: f64) -> PlanOptions {
    PlanOptions {
        base_path: BasePathChoice::only(base_path),
        base_offset: if base_path == "ring" {
            Some(offset)
        } else {
            options.base_offset
        },
        ..options.clone()
    }
}

/// A speed search running ahead of its plan: a sink of the plan, which opens the search when
/// it is told the plan's first layer ([`SampleSink::first_layer`]; the samples it ignores).
/// Dropped unfinished (the plan failed), it is stopped; the scope it runs in waits for it.
pub struct SearchAhead<'scope> {
    stop: Arc<AtomicBool>,
    /// The first layer of the plan's first candidate to get past it, for the search; `None`
    /// once told.
    first: Option<Sender<FirstLayer>>,
    /// The first layer of the candidate being planned, once told.
    told: Option<FirstLayer>,
    /// Where the search ahead opened.
    opened: Receiver<(PlanOptions, Opening)>,
    /// Its answer; `None` if stopped, or if the plan never told its first layer.
    thread: Option<ScopedJoinHandle<'scope, Option<SpeedHeadroom>>>,
}

impl<'scope> SearchAhead<'scope> {
    /// Starts the speed search above a plan of `specimen` at `options` in `scope`, to open
    /// from the margins of its first layer, once the plan (into this sink) tells them. If no
    /// thread can be had, the search waits for the plan.
    pub fn spawn<'env>(
        scope: &'scope Scope<'scope, 'env>,
        specimen: &'env Specimen,
        robot: &'env Robot,
        options: &'env PlanOptions,
    ) -> SearchAhead<'scope> {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&stop);
        let (first, told) = channel();
        let (open, opened) = channel();
        let thread = std::thread::Builder::new()
            .name("speed search".into())
            .spawn_scoped(scope, move || {
                let first = told.recv().ok()?;
                ahead(specimen, robot, options, &first, &flag, &open)
            })
            .ok();
        SearchAhead {
            stop,
            first: Some(first),
            told: None,
            opened,
            thread,
        }
    }

    /// The speed search above the plan `summary` of `specimen` at `options`: the search
    /// ahead's answer if it searched as the search after the plan would, else that search.
    pub fn finish(
        self,
        specimen: &Specimen,
        robot: &Robot,
        options: &PlanOptions,
        summary: &PlanSummary,
    ) -> SpeedHeadroom {
        self.answer(specimen, robot, options, summary).0
    }

    /// [`SearchAhead::finish`], and whether the answer is the search ahead's.
    fn answer(
        mut self,
        specimen: &Specimen,
        robot: &Robot,
        options: &PlanOptions,
        summary: &PlanSummary,
    ) -> (SpeedHeadroom, bool) {
        // A plan that never told its first layer (a single layer) never opened the search:
        // its thread, waiting to be told, ends here (else the wait below never would).
        self.first = None;
        let pinned = pinned(options, summary.base_path, summary.base.offset);
        let margins = match self.told.take() {
            Some(f) => f.margins,
            None => summary.margins.clone(),
        };
        let opening = Opening::new(options.speed, &margins);
        // Waits for the search to open (at once: the plan told it long ago), not for a
        // search that opened elsewhere: that one is stopped.
        let same = self
            .opened
            .recv()
            .is_ok_and(|(o, first)| o == pinned && first == opening);
        if !same {
            self.stop.store(true, Ordering::Relaxed);
        }
        let found = self.thread.take().and_then(|t| t.join().ok().flatten());
        match found {
            Some(found) if same => (found, true),
            _ => (speed_headroom(specimen, robot, &pinned, &margins), false),
        }
    }
}

impl SampleSink for SearchAhead<'_> {
    fn push(&mut self, _: &Sample) -> Result<(), OutputError> {
        Ok(())
    }

    /// Forgets the failed candidate's first layer. The search ahead opened on the first
    /// candidate told: unless the one that passes pins the same options and its first layer
    /// opens the search the same way, the search runs again after the plan.
    fn restart(&mut self) -> Result<(), OutputError> {
        self.told = None;
        Ok(())
    }

    fn first_layer(&mut self, first: &FirstLayer) {
        self.told = Some(first.clone());
        if let Some(send) = self.first.take() {
            // A search that could not start waits for the plan instead.
            let _ = send.send(first.clone());
        }
    }
}

impl Drop for SearchAhead<'_> {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}

/// The search ahead, from the margins of the plan's `first` layer; `None` if stopped.
fn ahead(
    specimen: &Specimen,
    robot: &Robot,
    options: &PlanOptions,
    first: &FirstLayer,
    stop: &AtomicBool,
    open: &Sender<(PlanOptions, Opening)>,
) -> Option<SpeedHeadroom> {
    let mut watch = Watch(stop);
    let pinned = pinned(options, first.base_path, first.base_offset);
    open.send((pinned.clone(), Opening::new(options.speed, &first.margins)))
        .ok()?;
    let mut budget = Budget::new();
    let target = predicted_from_margins(options.speed, &first.margins);
    let (pass, fail) = search(&pinned, target, &mut |o| match budget
        .dry_run(specimen, robot, o, &mut watch)?
    {
        Err(PlanError::Output(OutputError::Stopped)) => None,
        result => Some(result),
    });
    (!stop.load(Ordering::Relaxed)).then(|| headroom(pass, fail, &budget))
}

/// Discards the samples of a dry run, and stops it once `0` is set.
struct Watch<'a>(&'a AtomicBool);

impl SampleSink for Watch<'_> {
    fn push(&mut self, _: &Sample) -> Result<(), OutputError> {
        self.proceed()
    }

    fn restart(&mut self) -> Result<(), OutputError> {
        self.proceed()
    }

    fn proceed(&mut self) -> Result<(), OutputError> {
        match self.0.load(Ordering::Relaxed) {
            true => Err(OutputError::Stopped),
            false => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnose::headroom::tests::two_wall;
    use crate::plan::{dry_run, plan};
    use crate::types::Margins;

    /// The search ahead of a plan of `layers` of the two-wall example, planned into it, above
    /// `summary` (the plan's, or another): its answer and whether it was the search ahead's;
    /// the search after the plan above `summary` from `margins` (given the plan's, and the
    /// first layer's as told, if told); and the plan's speed.
    fn ahead_and_after(
        layers: u32,
        summary: impl Fn(&PlanSummary) -> PlanSummary,
        margins: impl Fn(&PlanSummary, Option<&FirstLayer>) -> Margins,
    ) -> ((SpeedHeadroom, bool), SpeedHeadroom, f64) {
        let (specimen, robot, opts) = two_wall(layers);
        std::thread::scope(|scope| {
            let mut ahead = SearchAhead::spawn(scope, &specimen, &robot, &opts);
            let planned = plan(&specimen, &robot, &opts, &mut ahead).unwrap();
            let s = summary(&planned);
            let pinned = pinned(&opts, s.base_path, s.base.offset);
            let m = margins(&planned, ahead.told.as_ref());
            let after = speed_headroom(&specimen, &robot, &pinned, &m);
            (
                ahead.answer(&specimen, &robot, &opts, &s),
                after,
                opts.speed,
            )
        })
    }

    fn first_layers(_: &PlanSummary, first: Option<&FirstLayer>) -> Margins {
        first.expect("a first layer told").margins.clone()
    }

    /// Searched ahead or after the plan, the same answer: the search from the first layer's
    /// margins, even where the whole plan's (here, a worse acceleration later on) would open
    /// it elsewhere.
    #[test]
    fn the_search_ahead_answers_as_the_search_after_the_plan() {
        let ((found, guessed), after, speed) = ahead_and_after(2, PlanSummary::clone, first_layers);
        assert!(guessed, "the search ahead searched the plan's base path");
        assert!(found.speed > speed, "{found:?}");
        assert_eq!(found, after);
        let worse = |s: &PlanSummary| {
            let mut worse = s.clone();
            let worst = worse.margins.joint_acceleration_fraction.as_mut().unwrap();
            worst.value = 0.5 * (1.0 + worst.value);
            worse
        };
        let ((kept, guessed), after, _) = ahead_and_after(2, worse, first_layers);
        assert!(guessed, "the whole plan's margins decide nothing");
        assert_eq!(kept, after);
        assert_eq!(kept, found);
    }

    /// The first layer kept is the candidate's being planned: a restart forgets it.
    #[test]
    fn a_restart_forgets_the_first_layer_told() {
        let (specimen, robot, opts) = two_wall(2);
        let told = |offset| FirstLayer {
            base_path: "ring",
            base_offset: offset,
            margins: Margins::default(),
        };
        std::thread::scope(|scope| {
            let mut ahead = SearchAhead::spawn(scope, &specimen, &robot, &opts);
            ahead.first_layer(&told(0.5));
            ahead.restart().unwrap();
            assert_eq!(ahead.told, None);
            ahead.first_layer(&told(0.6));
            assert_eq!(ahead.told, Some(told(0.6)));
            // Dropped here, the search ahead (opened on the first told) is stopped.
        });
    }

    /// A plan that passed on another base path than the one searched ahead (here, told
    /// another ring offset: the two-wall example plans on the ring) is searched again after
    /// it, on its own base path.
    #[test]
    fn a_plan_on_another_base_path_is_searched_after_it() {
        let elsewhere = |s: &PlanSummary| {
            let mut other = s.clone();
            other.base.offset += 0.01;
            other
        };
        let ((found, guessed), after, _) = ahead_and_after(2, elsewhere, first_layers);
        assert!(!guessed);
        assert_eq!(found, after);
    }

    /// A plan of one layer never tells a first layer done: the search runs after it, from the
    /// plan's own margins.
    #[test]
    fn a_single_layer_is_searched_after_its_plan() {
        let own = |s: &PlanSummary, first: Option<&FirstLayer>| {
            assert!(first.is_none(), "one layer told a first layer");
            s.margins.clone()
        };
        let ((found, guessed), after, speed) = ahead_and_after(1, PlanSummary::clone, own);
        assert!(!guessed);
        assert!(found.speed > speed, "{found:?}");
        assert_eq!(found, after);
    }

    /// What a plan tells of its first layer: once, for the candidate that passed (the
    /// example's first), with margins no worse than the whole plan's and taken before the
    /// first sample of the next layer.
    #[test]
    fn a_plan_tells_its_first_layer_once() {
        struct Told(Vec<(usize, FirstLayer)>, Vec<u32>);
        impl SampleSink for Told {
            fn push(&mut self, s: &Sample) -> Result<(), OutputError> {
                self.1.push(s.layer);
                Ok(())
            }
            fn restart(&mut self) -> Result<(), OutputError> {
                self.1.clear();
                Ok(())
            }
            fn first_layer(&mut self, first: &FirstLayer) {
                self.0.push((self.1.len(), first.clone()));
            }
        }
        let (specimen, robot, opts) = two_wall(2);
        let mut told = Told(Vec::new(), Vec::new());
        let summary = plan(&specimen, &robot, &opts, &mut told).unwrap();
        let [(at, first)] = told.0.as_slice() else {
            panic!("told {} times", told.0.len());
        };
        // Between the first layer's last sample and the next layer's first.
        assert!(told.1[..*at].iter().all(|&l| l == 0), "told after layer 0");
        assert_eq!(told.1[*at], 1, "told before the end of layer 0");
        assert_eq!(first.base_path, summary.base_path);
        assert_eq!(first.base_offset, summary.base.offset);
        let worst = |m: &Margins| m.joint_acceleration_fraction.as_ref().unwrap().value;
        assert!(worst(&first.margins) <= worst(&summary.margins));
    }

    /// Stops the planner when asked, and says whether a sample reached it.
    struct Refusing(bool);

    impl SampleSink for Refusing {
        fn push(&mut self, _: &Sample) -> Result<(), OutputError> {
            self.0 = true;
            Err(OutputError::Stopped)
        }

        fn restart(&mut self) -> Result<(), OutputError> {
            Ok(())
        }

        fn proceed(&mut self) -> Result<(), OutputError> {
            Err(OutputError::Stopped)
        }
    }

    #[test]
    fn a_stopped_dry_run_stops_before_it_plans_a_candidate() {
        let (specimen, robot, opts) = two_wall(1);
        let mut sink = Refusing(false);
        let e = dry_run(&specimen, &robot, &opts, &mut sink).unwrap_err();
        assert!(matches!(e, PlanError::Output(OutputError::Stopped)), "{e}");
        assert!(!sink.0, "a sample was planned after the stop");
    }

    #[test]
    fn a_stopped_dry_run_stops_at_its_first_sample() {
        let (specimen, robot, opts) = two_wall(2);
        let stop = AtomicBool::new(true);
        let e = dry_run(&specimen, &robot, &opts, &mut Watch(&stop)).unwrap_err();
        assert!(matches!(e, PlanError::Output(OutputError::Stopped)), "{e}");
        stop.store(false, Ordering::Relaxed);
        assert!(dry_run(&specimen, &robot, &opts, &mut Watch(&stop)).is_ok());
    }
}
