//! The Python exception hierarchy and the mapping of the Rust error enums onto it.
//!
//! Every exception is a subclass of `SinsError`, itself a `ValueError`, so `except ValueError`
//! keeps working for callers who do not care which input was wrong. The Rust message is kept
//! verbatim (it names the offending input).
//!
//! The orphan rule forbids `impl From<sins_core::Error> for PyErr` outside pyo3, so the
//! conversions go through [`Error`], a newtype around [`PyErr`] that every binding returns:
//! `?` on a `sins_core`/`sins_rig` result picks the right Python class on the way.

use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use sins_core::lsq::LsqError;

create_exception!(
    sins_py,
    SinsError,
    PyValueError,
    "Base class of every error raised by sins_py (a ValueError)."
);
create_exception!(
    sins_py,
    ShapeError,
    SinsError,
    "An array argument has the wrong shape, or two arguments do not fit together."
);
create_exception!(
    sins_py,
    DTypeError,
    SinsError,
    "An array argument is not real-valued (complex, object, string, ... dtypes are refused)."
);
create_exception!(
    sins_py,
    NonFiniteError,
    SinsError,
    "An input contains NaN or infinity."
);
create_exception!(
    sins_py,
    DegenerateGeometryError,
    SinsError,
    "The geometry defines no attitude: a zero vector, specific force and angular rate nearly \
     parallel, or a latitude too close to a pole."
);
create_exception!(
    sins_py,
    NotRotationError,
    SinsError,
    "A matrix that must be a rotation (orthonormal, determinant +1) is not."
);
create_exception!(
    sins_py,
    RankDeficientError,
    SinsError,
    "The observations do not determine every parameter (or there are none)."
);
create_exception!(
    sins_py,
    ConfigError,
    SinsError,
    "A configuration value (site, tolerance, weight, scenario, schedule, ...) is out of range."
);
create_exception!(
    sins_py,
    ConvergenceError,
    SinsError,
    "An iterative decomposition did not converge (not expected for finite input)."
);
create_exception!(
    sins_py,
    ProcedureError,
    SinsError,
    "The procedure cannot use the readings as given: a reading out of order, a turn that did not \
     happen as commanded, a measured turn missing, positions missing at finish, or too few \
     static intervals in the samples. The message names the position."
);
create_exception!(
    sins_py,
    LogError,
    SinsError,
    "A session log or configuration file could not be read, parsed or written."
);

/// A Python exception on its way out of a binding; see the module docs.
#[derive(Debug)]
pub struct Error(PyErr);

/// The result type of the bindings.
pub type Result<T> = std::result::Result<T, Error>;

impl From<Error> for PyErr {
    fn from(e: Error) -> PyErr {
        e.0
    }
}

impl From<PyErr> for Error {
    fn from(e: PyErr) -> Self {
        Error(e)
    }
}

impl From<sins_core::Error> for Error {
    fn from(e: sins_core::Error) -> Self {
        Error(core_err(&e, ""))
    }
}

impl From<LsqError> for Error {
    fn from(e: LsqError) -> Self {
        Error(lsq_err(&e))
    }
}

/// The Python exception of a `sins_core` error, its message prefixed by `prefix` (e.g. the index
/// of a reading in a batch).
pub fn core_err(e: &sins_core::Error, prefix: &str) -> PyErr {
    use sins_core::Error as E;
    let msg = format!("{prefix}{e}");
    match e {
        E::NonFinite { .. } => NonFiniteError::new_err(msg),
        E::ZeroVector { .. } | E::NearlyParallel { .. } | E::PolarLatitude { .. } => {
            DegenerateGeometryError::new_err(msg)
        }
        E::InvalidSite { .. } => ConfigError::new_err(msg),
        E::NotRotation { .. } => NotRotationError::new_err(msg),
        // `sins_core::Error` is non-exhaustive: a future variant still reaches Python as a
        // SinsError with its message rather than a panic.
        _ => SinsError::new_err(msg),
    }
}

/// The Python exception of a procedure error (the Rust message, which names the position).
pub fn procedure_err(e: &sins_core::procedure::ProcedureError) -> PyErr {
    use sins_core::procedure::ProcedureError as E;
    let msg = e.to_string();
    match e {
        E::InvalidConfig { .. } => ConfigError::new_err(msg),
        E::NonFinite { .. } => NonFiniteError::new_err(msg),
        E::Alignment { .. } => DegenerateGeometryError::new_err(msg),
        // The class of the least-squares failure, the procedure's message (it names the series).
        E::LeastSquares { source, .. } => lsq_err_msg(source, msg),
        _ => ProcedureError::new_err(msg),
    }
}

impl From<sins_core::procedure::ProcedureError> for Error {
    fn from(e: sins_core::procedure::ProcedureError) -> Self {
        Error(procedure_err(&e))
    }
}

fn lsq_err(e: &LsqError) -> PyErr {
    lsq_err_msg(e, e.to_string())
}

/// The Python class of a least-squares error with the message `msg`.
fn lsq_err_msg(e: &LsqError, msg: String) -> PyErr {
    match e {
        LsqError::NonFinite { .. } => NonFiniteError::new_err(msg),
        LsqError::NegativeWeight { .. }
        | LsqError::InvalidStdDev { .. }
        | LsqError::InvalidConfig { .. } => ConfigError::new_err(msg),
        LsqError::DimensionMismatch { .. } => ShapeError::new_err(msg),
        LsqError::NoObservations => RankDeficientError::new_err(msg),
        LsqError::NoConvergence { .. } => ConvergenceError::new_err(msg),
        _ => SinsError::new_err(msg),
    }
}

impl From<sins_cli::scenario_mc::McError> for Error {
    fn from(e: sins_cli::scenario_mc::McError) -> Self {
        use sins_cli::scenario_mc::McError as E;
        use sins_rig::sim::LevelError;
        match e {
            E::Rig(r) | E::Level(LevelError::Rig(r)) => Error::from(r),
            E::Pipeline(p) | E::Level(LevelError::Pipeline(p)) => Error::from(p),
            E::Procedure(p) => Error::from(p),
            E::NoTrials => config(e.to_string()),
            _ => Error(SinsError::new_err(e.to_string())),
        }
    }
}

/// A [`ShapeError`] with the message `msg`.
pub fn shape(msg: impl Into<String>) -> Error {
    Error(ShapeError::new_err(msg.into()))
}

/// A [`ConfigError`] with the message `msg`.
pub fn config(msg: impl Into<String>) -> Error {
    Error(ConfigError::new_err(msg.into()))
}

/// Adds the exception classes to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("SinsError", py.get_type::<SinsError>())?;
    m.add("ShapeError", py.get_type::<ShapeError>())?;
    m.add("DTypeError", py.get_type::<DTypeError>())?;
    m.add("NonFiniteError", py.get_type::<NonFiniteError>())?;
    m.add(
        "DegenerateGeometryError",
        py.get_type::<DegenerateGeometryError>(),
    )?;
    m.add("NotRotationError", py.get_type::<NotRotationError>())?;
    m.add("RankDeficientError", py.get_type::<RankDeficientError>())?;
    m.add("ConfigError", py.get_type::<ConfigError>())?;
    m.add("ConvergenceError", py.get_type::<ConvergenceError>())?;
    m.add("LogError", py.get_type::<LogError>())?;
    m.add("ProcedureError", py.get_type::<ProcedureError>())?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use sins_cli::scenario_mc::McError;
    use sins_core::procedure::ProcedureError as CoreProcedureError;

    fn class_of(e: Error) -> String {
        Python::attach(|py| {
            let e: PyErr = e.into();
            e.get_type(py)
                .name()
                .map_or_else(|_| "?".into(), |n| n.to_string())
        })
    }

    #[test]
    fn rust_errors_map_to_the_documented_classes() {
        Python::initialize();
        let bad = CoreProcedureError::InvalidConfig {
            what: "delta_rad",
            value: 0.0,
        };
        assert_eq!(class_of(Error::from(bad)), "ConfigError");
        assert_eq!(class_of(Error::from(McError::NoTrials)), "ConfigError");
        assert_eq!(
            class_of(Error::from(McError::Procedure(bad))),
            "ConfigError"
        );
        assert_eq!(
            class_of(Error::from(LsqError::NoObservations)),
            "RankDeficientError"
        );
        assert_eq!(class_of(shape("x")), "ShapeError");
        assert_eq!(class_of(config("x")), "ConfigError");
    }
}

// ---- Alignment (`sins_core::align`) and sensor axes (`sins_core::axes`) ----

create_exception!(
    sins_py,
    AlignError,
    SinsError,
    "The alignment cannot use the record as given: no samples, times not increasing, a span \
     not within the record or shorter than the method needs, a sample outside physical bounds."
);
create_exception!(
    sins_py,
    MovingBaseError,
    AlignError,
    "The base was not standing still during the span (or the sensor errors are far beyond the \
     configured grade): the mean specific force far from gravity, a large velocity residual of \
     the inertial fit or a large Kalman velocity. The message gives the quantity and when."
);

/// The Python exception of an alignment error (the Rust message).
pub fn align_err(e: &sins_core::align::AlignError) -> PyErr {
    use sins_core::align::AlignError as E;
    let msg = e.to_string();
    match e {
        E::NonFinite { .. } => NonFiniteError::new_err(msg),
        E::TimeNotIncreasing { t_s, .. } if !t_s.is_finite() => NonFiniteError::new_err(msg),
        E::InvalidConfig { .. } => ConfigError::new_err(msg),
        E::MovingBase { .. } => MovingBaseError::new_err(msg),
        E::Attitude(inner) => core_err(inner, "alignment: "),
        _ => AlignError::new_err(msg),
    }
}

impl From<sins_core::align::AlignError> for Error {
    fn from(e: sins_core::align::AlignError) -> Self {
        Error(align_err(&e))
    }
}

/// A [`ConfigError`] for the sensor-axes convention `given`.
pub fn axes_err(e: &sins_core::axes::AxesError, given: &str) -> Error {
    config(format!("sensor_axes {given:?}: {e}"))
}

/// Adds the alignment's exception classes to the module.
pub fn register_align(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("AlignError", py.get_type::<AlignError>())?;
    m.add("MovingBaseError", py.get_type::<MovingBaseError>())?;
    Ok(())
}
