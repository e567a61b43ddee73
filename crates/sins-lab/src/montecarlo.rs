//! The Monte Carlo driver: trials in parallel (rayon), in trial order, stopping at the first
//! error. The paper's experiment, `sins paper` and the Python bindings all run their trials
//! through [`run_trials`]; [`paper_trials`] is the experiment's trial loop.
//!
//! # Examples
//!
//! Trials come back in trial order whatever the thread that ran them; two readings-level
//! trials of the paper's experiment on a perfect table, the paper model only:
//!
//! ```
//! use sins_lab::experiment::{Method, Mode, PaperConditions, TableErrorModel};
//! use sins_lab::montecarlo::{paper_trials, run_trials};
//!
//! let squares = run_trials(100, |k| Ok::<_, String>(k * k)).unwrap();
//! assert_eq!(squares, (0..100).map(|k| k * k).collect::<Vec<u64>>());
//! assert_eq!(run_trials(100, |k| if k == 7 { Err(k) } else { Ok(k) }), Err(7));
//!
//! let c = PaperConditions { mode: Mode::Readings, ..Default::default() };
//! let trials = paper_trials(&c, TableErrorModel::None, 2, Method::Paper.into())?;
//! assert_eq!(trials.len(), 2);
//! for (errors, samples) in &trials {
//!     assert!(errors[0].is_none() && errors[1].is_some()); // two-vector not run, paper model run
//!     assert_eq!(*samples, 0); // readings level: no samples simulated
//! }
//! # Ok::<(), sins_lab::experiment::ExperimentError>(())
//! ```

use rayon::prelude::*;

use crate::experiment::{
    paper_steps, run_level_chunk, run_selected, trial_scenario_in, Errors, ExperimentError, Method,
    MethodSet, Mode, PaperConditions, TableErrorModel,
};

/// Trials per batch of the readings-level runs: a few chunks of the widest lanes, small enough
/// that the parallel runs stay balanced.
const CHUNK: u64 = 64;

/// `f(0), …, f(trials − 1)` in parallel on the current rayon pool, collected in trial order;
/// the first error stops the run.
pub fn run_trials<T, E, F>(trials: u64, f: F) -> Result<Vec<T>, E>
where
    T: Send,
    E: Send,
    F: Fn(u64) -> Result<T, E> + Sync + Send,
{
    (0..trials).into_par_iter().map(f).collect()
}

/// The errors of the methods of one trial ([`crate::experiment::Method::ALL`] order; `None`
/// for a method not selected) and the samples it simulated.
pub type TrialResult = ([Option<Errors>; 4], u64);

/// `trials` Monte Carlo trials of the paper's experiment under `model`: trial k draws what
/// [`crate::experiment::trial_scenario`] draws for k and runs the `selected` methods. The
/// conditions are validated first.
pub fn paper_trials(
    c: &PaperConditions,
    model: TableErrorModel,
    trials: u64,
    selected: MethodSet,
) -> Result<Vec<TrialResult>, ExperimentError> {
    paper_trials_observed(c, model, trials, selected, &|| {})
}

/// [`paper_trials`], calling `tick` after every trial (from the worker threads).
pub fn paper_trials_observed(
    c: &PaperConditions,
    model: TableErrorModel,
    trials: u64,
    selected: MethodSet,
    tick: &(dyn Fn() + Sync),
) -> Result<Vec<TrialResult>, ExperimentError> {
    paper_trials_in(c, model, 0..trials, selected, tick)
}

/// Trials `range` of [`paper_trials_observed`]: trial k's result does not depend on which
/// other trials run, so a long run can be split into ranges (and stopped between them) and
/// give the same results.
pub fn paper_trials_in(
    c: &PaperConditions,
    model: TableErrorModel,
    range: std::ops::Range<u64>,
    selected: MethodSet,
    tick: &(dyn Fn() + Sync),
) -> Result<Vec<TrialResult>, ExperimentError> {
    c.validate()?;
    let steps = paper_steps(c);
    let mi = model.index();
    let (first, end) = (range.start, range.end.max(range.start));
    if c.mode == Mode::Readings && selected.iter().any(Method::batched) {
        // The Paper model (and the two-vector attitude) of CHUNK trials at a time in SIMD
        // lanes; the same errors as trial by trial.
        let chunks = (end - first).div_ceil(CHUNK);
        let runs: Result<Vec<Vec<TrialResult>>, ExperimentError> = (0..chunks)
            .into_par_iter()
            .map(|k| {
                let range = first + k * CHUNK..(first + (k + 1) * CHUNK).min(end);
                let r = run_level_chunk(c, model, mi, &steps, range, selected);
                if let Ok(r) = &r {
                    r.iter().for_each(|_| tick());
                }
                r
            })
            .collect();
        return Ok(runs?.into_iter().flatten().collect());
    }
    run_trials(end - first, |k| {
        let trial = first + k;
        let (sc, s) = trial_scenario_in(c, model, mi, &steps, trial)?;
        let r = run_selected(c, &sc, &s, selected);
        tick();
        r
    })
}
