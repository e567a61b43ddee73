//! The error type of the rig: bad configuration, unreadable files.

use std::fmt;

use sins_core::error::Num;

/// What went wrong building a scenario, a schedule or a simulator. Every variant names the
/// offending input (`what`, e.g. `"schedule step 3: duration_s"`).
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum RigError {
    /// A quantity that must be ≥ 0 (or > 0, see the message) is negative (or zero).
    Negative {
        /// Which input.
        what: String,
        /// Its value (SI).
        value: f64,
    },
    /// An input contains NaN or infinity.
    NonFinite {
        /// Which input.
        what: String,
    },
    /// A matrix that must be a rotation (orthonormal, determinant +1) is not.
    NotOrthonormal {
        /// Which input.
        what: String,
        /// ‖MᵀM − I‖_max, or |det M − 1|.
        deviation: f64,
    },
    /// A value outside its allowed range.
    OutOfRange {
        /// Which input.
        what: String,
        /// Its value (SI).
        value: f64,
        /// The smallest allowed value.
        min: f64,
        /// The largest allowed value.
        max: f64,
    },
    /// An inconsistent configuration that no single number explains.
    Invalid {
        /// Which input.
        what: String,
        /// Why it is rejected.
        reason: String,
    },
    /// A TOML or JSON text could not be read.
    Parse {
        /// `"toml"` or `"json"`.
        format: &'static str,
        /// The parser's message (with line and column where it gives them).
        message: String,
    },
    /// A file could not be read or written.
    Io {
        /// The path.
        path: String,
        /// The operating system's message.
        message: String,
    },
    /// The site was rejected by `sins-core`.
    Site(sins_core::Error),
    /// The run needs more samples than the budget allows (a long schedule, a high rate or a
    /// slow table): raise the budget ([`crate::sim::Simulator::with_max_samples`], `sins
    /// simulate --max-samples`, `simulate(sample_budget=…)` in Python) or shorten the run.
    TooManySamples {
        /// Samples the run needs (as f64: it may exceed any integer type).
        samples: f64,
        /// The budget.
        max_samples: u64,
    },
}

impl fmt::Display for RigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RigError::Negative { what, value } => {
                write!(f, "{what} must not be negative (got {})", Num(*value))
            }
            RigError::NonFinite { what } => write!(f, "{what} contains NaN or infinity"),
            RigError::NotOrthonormal { what, deviation } => {
                write!(
                    f,
                    "{what} is not a rotation matrix (deviation {deviation:.3e})"
                )
            }
            RigError::OutOfRange {
                what,
                value,
                min,
                max,
            } => {
                write!(
                    f,
                    "{what} = {} is outside [{}, {}]",
                    Num(*value),
                    Num(*min),
                    Num(*max)
                )
            }
            RigError::Invalid { what, reason } => write!(f, "invalid {what}: {reason}"),
            RigError::Parse { format, message } => write!(f, "cannot parse {format}: {message}"),
            RigError::Io { path, message } => write!(f, "cannot read {path}: {message}"),
            RigError::Site(e) => write!(f, "invalid site: {e}"),
            RigError::TooManySamples {
                samples,
                max_samples,
            } => write!(
                f,
                "the run needs {} samples, more than the budget of {max_samples} (raise the \
                 sample budget or shorten the schedule)",
                Num(*samples)
            ),
        }
    }
}

impl std::error::Error for RigError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            RigError::Site(e) => Some(e),
            _ => None,
        }
    }
}

impl From<sins_core::Error> for RigError {
    fn from(e: sins_core::Error) -> Self {
        RigError::Site(e)
    }
}

/// `Err(NonFinite)` unless `x` is finite.
pub(crate) fn finite(x: f64, what: impl FnOnce() -> String) -> Result<(), RigError> {
    if x.is_finite() {
        Ok(())
    } else {
        Err(RigError::NonFinite { what: what() })
    }
}

/// `Err` unless `x` is finite and ≥ 0.
pub(crate) fn non_negative(x: f64, what: impl FnOnce() -> String) -> Result<(), RigError> {
    if !x.is_finite() {
        return Err(RigError::NonFinite { what: what() });
    }
    if x < 0.0 {
        return Err(RigError::Negative {
            what: what(),
            value: x,
        });
    }
    Ok(())
}

/// `Err` unless `x` is finite and within `[min, max]` (`NonFinite` or `OutOfRange` naming it).
pub(crate) fn in_range(
    x: f64,
    min: f64,
    max: f64,
    what: impl Fn() -> String,
) -> Result<(), RigError> {
    finite(x, &what)?;
    if x < min || x > max {
        return Err(RigError::OutOfRange {
            what: what(),
            value: x,
            min,
            max,
        });
    }
    Ok(())
}

/// `Err` unless every element of `m` is finite.
pub(crate) fn finite_all<'a>(
    m: impl IntoIterator<Item = &'a f64>,
    what: impl FnOnce() -> String,
) -> Result<(), RigError> {
    if m.into_iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(RigError::NonFinite { what: what() })
    }
}

/// `Err` unless `m` is a rotation to `tol`.
pub(crate) fn rotation(
    m: &nalgebra::Matrix3<f64>,
    tol: f64,
    what: impl Fn() -> String,
) -> Result<(), RigError> {
    finite_all(m.iter(), &what)?;
    let dev = (m.transpose() * m - nalgebra::Matrix3::identity())
        .abs()
        .max();
    if dev > tol {
        return Err(RigError::NotOrthonormal {
            what: what(),
            deviation: dev,
        });
    }
    let det = (m.determinant() - 1.0).abs();
    if det > tol {
        return Err(RigError::NotOrthonormal {
            what: what(),
            deviation: det,
        });
    }
    Ok(())
}
