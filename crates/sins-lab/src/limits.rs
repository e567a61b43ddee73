//! The limits every front end applies to the harness's sizes — one rule for the command line
//! and the Python bindings, checked before any work or allocation.

use std::fmt;

/// The most Monte Carlo trials one run accepts (`sins mc --trials`, `sins paper --trials`,
/// `sins_py.monte_carlo(trials=…)`, `monte_carlo_scenario`). The paper's experiment keeps
/// every trial's errors (a few tens of bytes per trial and method), so 10⁸ trials of its four
/// table-error models need some 10 GB: beyond this a run is not one a user waits for.
pub const MAX_TRIALS: u64 = 100_000_000;

/// The most worker threads one run accepts: four per core the machine reports (a pool of a
/// million threads would not start in any useful time).
pub fn max_threads() -> u64 {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    4 * cores as u64
}

/// A size outside its limit.
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum LimitError {
    /// `name` is `value`, outside `min..=max`.
    OutOfRange {
        /// The argument.
        name: &'static str,
        /// Its value.
        value: u64,
        /// The smallest accepted.
        min: u64,
        /// The largest accepted.
        max: u64,
    },
}

impl fmt::Display for LimitError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LimitError::OutOfRange {
                name,
                value,
                min,
                max,
            } => write!(f, "{name} {value}: expected {min}..={max}"),
        }
    }
}

impl std::error::Error for LimitError {}

/// `value` if it lies in `min..=max`.
pub fn check(name: &'static str, value: u64, min: u64, max: u64) -> Result<u64, LimitError> {
    if (min..=max).contains(&value) {
        Ok(value)
    } else {
        Err(LimitError::OutOfRange {
            name,
            value,
            min,
            max,
        })
    }
}

/// The worker threads of `threads`: `None` is every core (0 for rayon), else 1..=[`max_threads`].
///
/// ```
/// use sins_lab::limits::threads;
/// assert_eq!(threads(None), Ok(0));
/// assert_eq!(threads(Some(2)), Ok(2));
/// assert!(threads(Some(0)).is_err());
/// assert!(threads(Some(1 << 20)).is_err());
/// ```
pub fn threads(threads: Option<u64>) -> Result<usize, LimitError> {
    match threads {
        None => Ok(0),
        Some(t) => Ok(check("threads", t, 1, max_threads())? as usize),
    }
}

/// `trials` in `min..=`[`MAX_TRIALS`].
pub fn trials(trials: u64, min: u64) -> Result<u64, LimitError> {
    check("trials", trials, min, MAX_TRIALS)
}
