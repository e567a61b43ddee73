//! The paper's experiment (`sins_lab::experiment`): Monte Carlo trials returned as numpy arrays
//! (parallel over trials, GIL released) and the full report of `sins paper --json`.

use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use sins_lab::experiment::{
    run, Errors, Method, MethodSet, Mode, PaperConditions, TableErrorModel,
};
use sins_lab::montecarlo::paper_trials_in;

use crate::args::{int_in, opt_int_in, threads_arg};
use crate::errors::{config, Error, Result, SinsError};

/// Most trials one call accepts: the command line's rule, [`sins_lab::limits::MAX_TRIALS`].
pub const MAX_TRIALS: u64 = sins_lab::limits::MAX_TRIALS;

/// `trials` and `seed` as Python ints in range (defaults 100 and 2018).
fn trials_seed(
    trials: Option<&Bound<'_, PyAny>>,
    seed: Option<&Bound<'_, PyAny>>,
) -> Result<(usize, u64)> {
    let trials = opt_int_in(trials, "trials", 0, MAX_TRIALS)?.unwrap_or(100) as usize;
    let seed = match seed.filter(|s| !s.is_none()) {
        None => 2018,
        Some(s) => int_in(s, "seed", 0, u64::MAX)?,
    };
    Ok((trials, seed))
}

fn table_model(name: &str) -> Result<TableErrorModel> {
    let key = name.to_ascii_lowercase().replace('-', "_");
    TableErrorModel::ALL
        .into_iter()
        .find(|m| m.name().replace('-', "_") == key)
        .ok_or_else(|| {
            config(format!(
                "table_errors: expected 'none', 'per_turn', 'encoder' or 'systematic', got \
                 {name:?}"
            ))
        })
}

fn mode_arg(name: &str) -> Result<Mode> {
    match name.to_ascii_lowercase().as_str() {
        "readings" => Ok(Mode::Readings),
        "samples" => Ok(Mode::Samples),
        _ => Err(config(format!(
            "mode: expected 'readings' or 'samples', got {name:?}"
        ))),
    }
}

/// The conditions from optional overrides of the paper's, checked by
/// [`PaperConditions::validate`] (a `ConfigError` naming the field).
#[allow(clippy::too_many_arguments)]
fn conditions(
    trials: usize,
    seed: u64,
    mode: Mode,
    latitude_deg: Option<f64>,
    gyro_bias_deg_h: Option<f64>,
    accel_bias_g: Option<f64>,
    accel_scale: Option<f64>,
    turn_error_mrad: Option<f64>,
    dwell_s: Option<f64>,
    sample_rate_hz: Option<f64>,
) -> Result<PaperConditions> {
    let d = PaperConditions::default();
    let c = PaperConditions {
        latitude_deg: latitude_deg.unwrap_or(d.latitude_deg),
        gyro_bias_deg_h: gyro_bias_deg_h.unwrap_or(d.gyro_bias_deg_h),
        accel_bias_g: accel_bias_g.unwrap_or(d.accel_bias_g),
        accel_scale: accel_scale.unwrap_or(d.accel_scale),
        turn_error_mrad: turn_error_mrad.unwrap_or(d.turn_error_mrad),
        dwell_s: dwell_s.unwrap_or(d.dwell_s),
        sample_rate_hz: sample_rate_hz.unwrap_or(d.sample_rate_hz),
        monte_carlo_trials: trials,
        seed,
        mode,
    };
    c.validate().map_err(|e| config(e.to_string()))?;
    Ok(c)
}

/// Runs `f` on a pool of `threads` threads (rayon's global pool when 0, i.e. None).
fn on_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> Result<T> {
    match threads {
        0 => Ok(f()),
        n => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map(|p| p.install(f))
            .map_err(|e| Error::from(SinsError::new_err(format!("thread pool: {e}")))),
    }
}

fn method_key(m: Method) -> String {
    serde_json::to_value(m)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_else(|| m.name().to_string())
}

/// The methods the names select (all for `None`).
fn selected_methods(names: Option<&[String]>) -> Result<MethodSet> {
    let Some(names) = names else {
        return Ok(MethodSet::ALL);
    };
    let mut selected = MethodSet::EMPTY;
    for name in names {
        let m = Method::ALL
            .into_iter()
            .find(|m| method_key(*m) == *name)
            .ok_or_else(|| {
                config(format!(
                    "methods: expected 'two_vector', 'paper', 'consistent' or \
                     'consistent_gyro_turns', got {name:?}"
                ))
            })?;
        selected.insert(m);
    }
    if selected.is_empty() {
        return Err(config(
            "methods: empty; give at least one method".to_string(),
        ));
    }
    Ok(selected)
}

/// Monte Carlo trials of the paper's experiment under one turntable-error model: every
/// trial draws the sensor errors uniformly within their bounds (and the table's errors), runs
/// the four methods and measures their errors against the truth. Trials run in parallel
/// (rayon) with the GIL released; trial k draws exactly what trial k of ``paper_experiment``
/// draws for the same conditions, so the RMS of these arrays is the report's ``rms``.
///
/// Args:
///     trials: number of trials.
///     seed: seed of the draws.
///     table_errors: "none", "per_turn", "encoder" or "systematic".
///     mode: "readings" (exact mean readings of every dwell, fast) or "samples" (simulated
///         samples through the filters).
///     threads: worker threads, 1..=4 × the cores (rayon's default pool, one per core, when None).
///     latitude_deg: latitude [deg] (60).
///     gyro_bias_deg_h: bound of the gyro biases [deg/h] (0.01).
///     accel_bias_g: bound of the accelerometer biases [g] (2e-4).
///     accel_scale: bound of the scale-factor errors [1] (1e-5).
///     turn_error_mrad: bound of the table's angle errors [mrad] (0.1).
///     dwell_s: dwell at every position [s] (10).
///     sample_rate_hz: sample rate [Hz] (100).
///     methods: the methods to run, a sequence of "two_vector", "paper", "consistent",
///         "consistent_gyro_turns" (all four when None); a method left out costs nothing and
///         has no entry in the result, the others' numbers are those of a run of all four.
///
/// Returns:
///     dict: for every method run ("two_vector", "paper", "consistent", "consistent_gyro_turns")
///     a dict of (trials,) float arrays ``azimuth_arcmin``, ``vertical_arcmin`` (the larger of
///     the pitch and roll errors), ``gyro_bias_deg_h`` (largest error over the axes; inf when
///     a bias is unobservable) and ``accel_bias_g`` (largest over Y, Z), the last two NaN for
///     the two-vector method; and ``samples_simulated`` (int, 0 in readings mode).
///
/// Raises:
///     ConfigError: a bound, latitude, mode, table-error model or method name out of range.
#[pyfunction]
#[pyo3(signature = (trials = None, seed = None, table_errors = "none", mode = "readings",
    threads = None, latitude_deg = None, gyro_bias_deg_h = None, accel_bias_g = None,
    accel_scale = None, turn_error_mrad = None, dwell_s = None, sample_rate_hz = None,
    methods = None),
    text_signature = "(trials=100, seed=2018, table_errors='none', mode='readings', \
    threads=None, latitude_deg=None, gyro_bias_deg_h=None, accel_bias_g=None, \
    accel_scale=None, turn_error_mrad=None, dwell_s=None, sample_rate_hz=None, methods=None)")]
#[allow(clippy::too_many_arguments)]
pub fn monte_carlo<'py>(
    py: Python<'py>,
    trials: Option<&Bound<'py, PyAny>>,
    seed: Option<&Bound<'py, PyAny>>,
    table_errors: &str,
    mode: &str,
    threads: Option<&Bound<'py, PyAny>>,
    latitude_deg: Option<f64>,
    gyro_bias_deg_h: Option<f64>,
    accel_bias_g: Option<f64>,
    accel_scale: Option<f64>,
    turn_error_mrad: Option<f64>,
    dwell_s: Option<f64>,
    sample_rate_hz: Option<f64>,
    methods: Option<Vec<String>>,
) -> Result<Bound<'py, PyDict>> {
    let (trials, seed) = trials_seed(trials, seed)?;
    let threads = threads_arg(threads)?;
    let model = table_model(table_errors)?;
    let selected = selected_methods(methods.as_deref())?;
    let c = conditions(
        trials,
        seed,
        mode_arg(mode)?,
        latitude_deg,
        gyro_bias_deg_h,
        accel_bias_g,
        accel_scale,
        turn_error_mrad,
        dwell_s,
        sample_rate_hz,
    )?;
    // In blocks of trials (each trial's result is independent of the others), stopping
    // between blocks on Ctrl-C (KeyboardInterrupt).
    let trials = trials as u64;
    let runs = crate::args::interruptible(py, move |stop| {
        on_pool(threads, move || {
            const BLOCK: u64 = 128;
            let mut runs = Vec::new();
            let mut first = 0;
            while first < trials {
                if stop.load(std::sync::atomic::Ordering::Relaxed) {
                    break;
                }
                let end = (first + BLOCK).min(trials);
                runs.extend(paper_trials_in(&c, model, first..end, selected, &|| {})?);
                first = end;
            }
            Ok::<_, sins_lab::experiment::ExperimentError>(runs)
        })
    })???;
    let d = PyDict::new(py);
    for m in selected {
        let k = m.index();
        let col = |f: &dyn Fn(&Errors) -> f64| -> Bound<'py, PyArray1<f64>> {
            PyArray1::from_vec(
                py,
                runs.iter()
                    .map(|r| r.0[k].as_ref().map_or(f64::NAN, f))
                    .collect(),
            )
        };
        let e = PyDict::new(py);
        e.set_item("azimuth_arcmin", col(&|e| e.azimuth_arcmin))?;
        e.set_item("vertical_arcmin", col(&|e| e.vertical_arcmin))?;
        e.set_item(
            "gyro_bias_deg_h",
            col(&|e| e.gyro_bias_deg_h.unwrap_or(f64::NAN)),
        )?;
        e.set_item("accel_bias_g", col(&|e| e.accel_bias_g.unwrap_or(f64::NAN)))?;
        d.set_item(method_key(m), e)?;
    }
    d.set_item("samples_simulated", runs.iter().map(|r| r.1).sum::<u64>())?;
    Ok(d)
}

/// The paper's experiment (``sins paper --json``): worst case over the 512 sign combinations
/// of the sensor errors and the RMS over Monte Carlo trials, for every turntable-error model
/// and method. Runs in parallel with the GIL released.
///
/// Args:
///     trials: Monte Carlo trials per turntable-error model.
///     seed: seed of the draws.
///     fast: readings-level mode (same numbers as the sample path, much faster).
///     latitude_deg: latitude [deg] (60).
///     turn_error_mrad: bound of the table's angle errors [mrad] (0.1).
///     threads: worker threads, 1..=4 × the cores (rayon's default pool when None).
///
/// Returns:
///     dict: the JSON report (schema ``sins.paper/1``, see the README) parsed by ``json``:
///     infinite errors (unobservable parameters) are None, as in the JSON.
///
/// Raises:
///     ConfigError: a latitude or bound out of range.
#[pyfunction]
#[pyo3(signature = (trials = None, seed = None, fast = true, latitude_deg = None,
    turn_error_mrad = None, threads = None),
    text_signature = "(trials=100, seed=2018, fast=True, latitude_deg=None, \
    turn_error_mrad=None, threads=None)")]
pub fn paper_experiment<'py>(
    py: Python<'py>,
    trials: Option<&Bound<'py, PyAny>>,
    seed: Option<&Bound<'py, PyAny>>,
    fast: bool,
    latitude_deg: Option<f64>,
    turn_error_mrad: Option<f64>,
    threads: Option<&Bound<'py, PyAny>>,
) -> Result<Bound<'py, PyAny>> {
    let (trials, seed) = trials_seed(trials, seed)?;
    let threads = threads_arg(threads)?;
    let mode = if fast { Mode::Readings } else { Mode::Samples };
    let c = conditions(
        trials,
        seed,
        mode,
        latitude_deg,
        None,
        None,
        None,
        turn_error_mrad,
        None,
        None,
    )?;
    let report = py.detach(move || on_pool(threads, move || run(&c)))??;
    let text = serde_json::to_string(&report)
        .map_err(|e| Error::from(SinsError::new_err(format!("report to JSON: {e}"))))?;
    Ok(py.import("json")?.call_method1("loads", (text,))?)
}

/// Adds the experiment functions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(monte_carlo, m)?)?;
    m.add_function(wrap_pyfunction!(paper_experiment, m)?)?;
    Ok(())
}
