//! Integer arguments taken as Python ints and range-checked: a value outside the documented
//! range is a `ConfigError` naming the argument and the range, never the `OverflowError` of a
//! conversion to a fixed-width Rust integer.

use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyInt};

use crate::errors::{config, Result};

/// The Python int `v` if it lies in `lo..=hi`; a `ConfigError` naming `name` and the range
/// otherwise (also for a bool, a float or any other type: an int is documented).
pub fn int_in(v: &Bound<'_, PyAny>, name: &str, lo: u64, hi: u64) -> Result<u64> {
    let msg = || {
        config(format!(
            "{name}: expected an int in {lo}..={hi}, got {}",
            short_repr(v)
        ))
    };
    if !v.is_instance_of::<PyInt>() || v.is_instance_of::<PyBool>() {
        return Err(msg());
    }
    // Compared as Python ints: 10**30 or -1 never reach a u64 conversion.
    if v.lt(lo)? || v.gt(hi)? {
        return Err(msg());
    }
    Ok(v.extract::<u64>()?)
}

/// [`int_in`] of an optional argument (None stays None).
pub fn opt_int_in(
    v: Option<&Bound<'_, PyAny>>,
    name: &str,
    lo: u64,
    hi: u64,
) -> Result<Option<u64>> {
    v.filter(|v| !v.is_none())
        .map(|v| int_in(v, name, lo, hi))
        .transpose()
}

/// The `repr` of an argument for a message, cut to 40 characters (an int of 10**300 would
/// print 300 digits, an array thousands).
pub fn short_repr(v: &Bound<'_, PyAny>) -> String {
    let r = v.repr().map_or_else(|_| "?".into(), |r| r.to_string());
    if r.chars().count() > 40 {
        let head: String = r.chars().take(36).collect();
        format!("{head}...")
    } else {
        r
    }
}

/// The most worker threads one call accepts: the command line's rule,
/// [`sins_lab::limits::max_threads`] (four per core).
pub fn max_threads() -> u64 {
    sins_lab::limits::max_threads()
}

/// The worker-thread argument: None (all cores, 0 for rayon) or an int in 1..=[`max_threads`].
pub fn threads_arg(v: Option<&Bound<'_, PyAny>>) -> Result<usize> {
    Ok(opt_int_in(v, "threads", 1, max_threads())?.unwrap_or(0) as usize)
}

/// Refuses the keyword arguments collected by a `**renamed` catch-all: a name in `renamed`
/// (old → new) is an argument that was renamed to carry its unit (`dtheta` → `dtheta_rad`), and
/// the `TypeError` says what it is called now; any other name gets the `TypeError` Python
/// gives for an unknown keyword.
pub fn refuse_renamed(
    func: &str,
    kwargs: Option<&Bound<'_, PyDict>>,
    renamed: &[(&str, &str)],
) -> PyResult<()> {
    let Some(kwargs) = kwargs else {
        return Ok(());
    };
    if let Some((k, _)) = kwargs.iter().next() {
        let k: String = k.extract()?;
        let msg = match renamed.iter().find(|(old, _)| *old == k) {
            Some((old, new)) => {
                format!("{func}() argument '{old}' is now called '{new}' (the unit is in the name)")
            }
            None => format!("{func}() got an unexpected keyword argument '{k}'"),
        };
        return Err(PyTypeError::new_err(msg));
    }
    Ok(())
}

/// The renames of the sample-array arguments (`dtheta`, `dv` → `dtheta_rad`, `dv_m_s`, the
/// names of the dict keys `read_mcap` and `read_psins` return).
pub const SAMPLE_RENAMES: &[(&str, &str)] = &[("dtheta", "dtheta_rad"), ("dv", "dv_m_s")];

/// Runs `work` on a worker thread with the GIL released and checks for signals (Ctrl-C) every
/// 50 ms meanwhile: on a signal `stop` is set, the worker is waited for (`work` must check
/// `stop` often and return soon after), and the signal's exception (`KeyboardInterrupt`) is
/// raised. Without it a long Monte Carlo ignored Ctrl-C until it finished.
pub fn interruptible<T: Send>(
    py: Python<'_>,
    work: impl FnOnce(&std::sync::atomic::AtomicBool) -> T + Send,
) -> PyResult<T> {
    use std::sync::atomic::{AtomicBool, Ordering};
    let stop = AtomicBool::new(false);
    std::thread::scope(|s| {
        let worker = s.spawn(|| work(&stop));
        loop {
            py.detach(|| {
                let t0 = std::time::Instant::now();
                while !worker.is_finished() && t0.elapsed() < std::time::Duration::from_millis(50) {
                    std::thread::sleep(std::time::Duration::from_millis(1));
                }
            });
            if worker.is_finished() {
                return worker
                    .join()
                    .map_err(|_| pyo3::exceptions::PyRuntimeError::new_err("the worker panicked"));
            }
            if let Err(e) = py.check_signals() {
                stop.store(true, Ordering::Relaxed);
                let _ = py.detach(|| worker.join());
                return Err(e);
            }
        }
    })
}
