//! The Monte Carlo of a scenario with noise (`sins_lab::scenario_mc`): the procedure's errors
//! against the truth, its reported σ and the Cramér–Rao bound, beside the two-vector method.

use pyo3::prelude::*;
use sins_core::procedure::ProcedureConfig;
use sins_lab::scenario_mc::{scenario_monte_carlo_until, McMode};

use crate::args::{int_in, threads_arg};
use crate::errors::{config as config_err, Result, SinsError};
use crate::procedure::PyProcedureConfig;
use crate::rig::{loads, to_json, PyScenario};

/// Most trials one call accepts.
pub const MAX_TRIALS: u64 = crate::experiment::MAX_TRIALS;

/// Runs ``trials`` trials of ``scenario`` (trial k is ``scenario.with_trial(k)``) through the
/// procedure and reports, per parameter and for heading/pitch/roll, the RMS error against the
/// truth (for slowly varying biases: the truth's mean over the procedure), the mean reported σ
/// and the mean Cramér–Rao bound, beside the two-vector method on the last position. The same
/// computation and numbers as ``sins mc --json``; runs on a pool of ``threads`` workers with the
/// GIL released.
///
/// Args:
///     scenario: Scenario (its seed fixes every trial).
///     trials: number of trials, 1..=100_000_000.
///     config: ProcedureConfig used as given; None means
///         ``scenario.procedure_config(ProcedureConfig(turn_check_rtol=None))`` (the joint
///         model with the datasheet's priors and noise, commanded turns). Build another with
///         ``scenario.procedure_config(ProcedureConfig(turns="measured", turn_check_rtol=None))``.
///     threads: worker threads, 1..=4 × the cores; all cores when None. The result does not depend on it.
///     mode: "readings" (dwell means and measured turns drawn from their exact laws, fast) or
///         "samples" (the simulator's samples through the filters).
///
/// Returns:
///     dict of the ``sins.mc/1`` report: schema, trials, seed, mode, model, turns, bias_truth,
///     attitude and parameters (lists of dicts with name, unit, rms, mean_sigma, mean_crlb,
///     observable_share, in the unit they name), two_vector_rms_arcmin (heading, pitch, roll);
///     when the procedure refused some trials' data (a joint solve that did not converge, a
///     degenerate two-vector alignment), refused (their count: they are left out of every
///     statistic), first_refused_trial (``scenario.with_trial(k)`` reproduces it) and
///     first_refused_error (why).
///     Non-finite numbers are None, as in the JSON.
///
/// Raises:
///     ConfigError: trials, threads or mode out of range, an invalid configuration or a
///         scenario whose schedule does not fit the procedure.
///     ConvergenceError, DegenerateGeometryError: every trial was refused (the first one's
///         error).
///     ProcedureError, DegenerateGeometryError, RankDeficientError: a trial failed.
#[pyfunction]
#[pyo3(signature = (scenario, trials, config = None, threads = None, mode = "readings"))]
pub fn monte_carlo_scenario<'py>(
    py: Python<'py>,
    scenario: &PyScenario,
    trials: &Bound<'py, PyAny>,
    config: Option<&PyProcedureConfig>,
    threads: Option<&Bound<'py, PyAny>>,
    mode: &str,
) -> Result<Bound<'py, PyAny>> {
    let trials = int_in(trials, "trials", 1, MAX_TRIALS)?;
    let threads = threads_arg(threads)?;
    let mode = match mode {
        "readings" => McMode::Readings,
        "samples" => McMode::Samples,
        _ => {
            return Err(config_err(format!(
                "mode: expected 'readings' or 'samples', got {mode:?}"
            )))
        }
    };
    let sc = scenario.0.clone();
    let cfg = match config {
        Some(c) => c.0,
        None => {
            // The turn check judges δ against the readings' noise; a Monte Carlo of noisy
            // grades would stop at the first unlucky trial.
            let base = {
                let mut cfg = ProcedureConfig::default();
                cfg.turn_check_rtol = None;
                cfg
            };
            sc.procedure_config(base)?
        }
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| SinsError::new_err(format!("cannot start the worker pool: {e}")))?;
    // Ctrl-C stops the run between trials (KeyboardInterrupt).
    let report = crate::args::interruptible(py, move |stop| {
        pool.install(|| scenario_monte_carlo_until(&sc, &cfg, trials, mode, &|_| {}, stop))
    })??;
    loads(py, &to_json(&report)?)
}

/// Adds the Monte Carlo function to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(monte_carlo_scenario, m)?)?;
    Ok(())
}
