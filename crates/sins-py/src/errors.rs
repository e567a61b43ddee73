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
    LimitError,
    ConfigError,
    "An input asks for more work or memory than a documented budget or the machine allows: \
     more samples than the sample budget, an array or a batch larger than accepted, a result \
     that cannot be allocated. The message names the input and the limit (raise it where one \
     is offered, e.g. simulate(sample_budget=...))."
);
create_exception!(
    sins_py,
    ConvergenceError,
    SinsError,
    "An iterative solve did not converge: a decomposition (not expected for finite input), or \
     the joint model's Gauss–Newton, whose last step after joint_max_passes passes was at least \
     three σ of an unknown (the message gives the passes and the step)."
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
    procedure_err_in(e, "")
}

/// [`procedure_err`] with its message prefixed by `prefix` (e.g. the trial of a batch).
pub fn procedure_err_in(e: &sins_core::procedure::ProcedureError, prefix: &str) -> PyErr {
    use sins_core::procedure::ProcedureError as E;
    let msg = format!("{prefix}{e}");
    match e {
        E::InvalidConfig { .. } => ConfigError::new_err(msg),
        E::NonFinite { .. } => NonFiniteError::new_err(msg),
        E::Alignment { .. } => DegenerateGeometryError::new_err(msg),
        // The class of the least-squares failure, the procedure's message (it names the series).
        E::LeastSquares { source, .. } => lsq_err_msg(source, msg),
        E::NotConverged { .. } => ConvergenceError::new_err(msg),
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

impl From<sins_core::pipeline::PipelineError> for Error {
    fn from(e: sins_core::pipeline::PipelineError) -> Self {
        use sins_core::filters::FilterError as F;
        use sins_core::pipeline::PipelineError as E;
        let msg = e.to_string();
        Error(match &e {
            E::Sample { source, .. } => match source {
                F::NonFinite { .. } => NonFiniteError::new_err(msg),
                F::InvalidConfig { .. } => ConfigError::new_err(msg),
                // A corrupt sample, like an implausible reading: the procedure cannot use it.
                F::Implausible { .. } => ProcedureError::new_err(msg),
                _ => ProcedureError::new_err(msg),
            },
            E::Procedure(p) => procedure_err(p),
            E::Positions { .. } | E::InvalidConfig { .. } => ConfigError::new_err(msg),
            E::Position { .. } => ProcedureError::new_err(msg),
            E::NoStaticIntervals | E::TooFewPositions { .. } => ProcedureError::new_err(msg),
            _ => SinsError::new_err(msg),
        })
    }
}

impl From<sins_rig::RigError> for Error {
    fn from(e: sins_rig::RigError) -> Self {
        use sins_rig::RigError as E;
        let msg = e.to_string();
        Error(match &e {
            E::NonFinite { .. } => NonFiniteError::new_err(msg),
            E::NotOrthonormal { .. } => NotRotationError::new_err(msg),
            E::Negative { .. } | E::OutOfRange { .. } | E::Invalid { .. } => {
                ConfigError::new_err(msg)
            }
            E::Parse { .. } | E::Io { .. } => LogError::new_err(msg),
            E::Site(c) => core_err(c, "invalid site: "),
            E::TooManySamples { .. } => LimitError::new_err(msg),
            _ => SinsError::new_err(msg),
        })
    }
}

impl From<sins_rig::sim::LevelError> for Error {
    fn from(e: sins_rig::sim::LevelError) -> Self {
        use sins_rig::sim::LevelError as E;
        match e {
            E::Rig(r) => Error::from(r),
            E::Pipeline(p) => Error::from(p),
            _ => Error(SinsError::new_err(e.to_string())),
        }
    }
}

impl From<sins_lab::scenario_mc::McError> for Error {
    fn from(e: sins_lab::scenario_mc::McError) -> Self {
        use sins_lab::scenario_mc::McError as E;
        match e {
            E::Rig(r) => Error::from(r),
            E::Level(l) => Error::from(l),
            E::Pipeline(p) => Error::from(p),
            E::Procedure(p) => Error::from(p),
            E::NoTrials => config(e.to_string()),
            _ => Error(SinsError::new_err(e.to_string())),
        }
    }
}

impl From<sins_lab::experiment::ExperimentError> for Error {
    fn from(e: sins_lab::experiment::ExperimentError) -> Self {
        use sins_lab::experiment::ExperimentError as E;
        match e {
            E::Conditions(c) => config(c.to_string()),
            E::Rig(r) => Error::from(r),
            E::Pipeline(p) => Error::from(p),
            E::Level(l) => Error::from(l),
            other => Error(SinsError::new_err(other.to_string())),
        }
    }
}

/// A `sins_log` error is a [`LogError`] (a file that cannot be read, parsed or written), but
/// for a record that does not fit in memory: a [`LimitError`], as for every other size limit.
impl From<sins_log::LogError> for Error {
    fn from(e: sins_log::LogError) -> Self {
        match e {
            sins_log::LogError::OutOfMemory { .. } => Error(LimitError::new_err(e.to_string())),
            _ => Error(LogError::new_err(e.to_string())),
        }
    }
}

/// A JSON text that does not parse into the expected type: a [`LogError`] (as a bad file).
pub fn json_err(e: serde_json::Error) -> Error {
    Error(LogError::new_err(format!("cannot parse json: {e}")))
}

/// A [`ShapeError`] with the message `msg`.
pub fn shape(msg: impl Into<String>) -> Error {
    Error(ShapeError::new_err(msg.into()))
}

/// A [`ConfigError`] with the message `msg`.
pub fn config(msg: impl Into<String>) -> Error {
    Error(ConfigError::new_err(msg.into()))
}

/// A [`LimitError`] with the message `msg`.
pub fn limit(msg: impl Into<String>) -> Error {
    Error(LimitError::new_err(msg.into()))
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
    m.add("LimitError", py.get_type::<LimitError>())?;
    m.add("ConvergenceError", py.get_type::<ConvergenceError>())?;
    m.add("LogError", py.get_type::<LogError>())?;
    m.add("ProcedureError", py.get_type::<ProcedureError>())?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use sins_core::filters::FilterError;
    use sins_core::pipeline::PipelineError;
    use sins_core::procedure::{PositionTag, ProcedureError as PE, Series};
    use sins_lab::experiment::{ExperimentError, PaperConditions};
    use sins_lab::scenario_mc::McError;
    use sins_rig::sim::LevelError;
    use sins_rig::RigError;

    fn class_of(e: Error) -> String {
        Python::attach(|py| {
            let e: PyErr = e.into();
            e.get_type(py)
                .name()
                .map_or_else(|_| "?".into(), |n| n.to_string())
        })
    }

    /// Asserts the Python class of every error in `cases`, naming the failing one.
    fn check(cases: Vec<(String, Error, &str)>) {
        for (what, e, want) in cases {
            assert_eq!(class_of(e), want, "{what}");
        }
    }

    macro_rules! cases {
        ($($e:expr => $class:literal),* $(,)?) => {
            vec![$((stringify!($e).to_string(), Error::from($e), $class)),*]
        };
    }

    const TAG: PositionTag = PositionTag {
        series: Series::One,
        index: 1,
    };

    #[test]
    fn core_errors_map_to_the_documented_classes() {
        Python::initialize();
        use sins_core::lsq::LsqError as L;
        use sins_core::Error as C;
        check(cases![
            C::NonFinite { what: "f" } => "NonFiniteError",
            C::ZeroVector { what: "f" } => "DegenerateGeometryError",
            C::NearlyParallel { angle_rad: 0.0, min_angle_rad: 0.1 } => "DegenerateGeometryError",
            C::PolarLatitude { latitude_rad: 1.57, max_latitude_rad: 1.55 } => "DegenerateGeometryError",
            C::InvalidSite { what: "height_m", value: f64::NAN } => "ConfigError",
            C::NotRotation { what: "dcm", deviation: 1.0 } => "NotRotationError",
            L::NonFinite { what: "h", row: 0 } => "NonFiniteError",
            L::NegativeWeight { row: 0, weight: -1.0 } => "ConfigError",
            L::InvalidStdDev { row: 0, std_dev: -1.0 } => "ConfigError",
            L::DimensionMismatch { what: "y", expected: 2, found: 3 } => "ShapeError",
            L::NoObservations => "RankDeficientError",
            L::InvalidConfig { what: "tol", value: -1.0 } => "ConfigError",
            L::NoConvergence { what: "svd" } => "ConvergenceError",
            L::NotPositiveDefinite { what: "prior", column: 0 } => "SinsError",
            PE::InvalidConfig { what: "delta_rad", value: 0.0 } => "ConfigError",
            PE::OutOfOrder { expected: None, got: TAG } => "ProcedureError",
            PE::NonFinite { position: TAG } => "NonFiniteError",
            PE::TurnNotDetected { position: TAG, expected_rad: 0.4, measured_rad: 0.0 } => "ProcedureError",
            PE::MissingTurn { position: TAG } => "ProcedureError",
            PE::Incomplete { missing: TAG } => "ProcedureError",
            PE::Alignment { position: TAG, source: C::ZeroVector { what: "f" } } => "DegenerateGeometryError",
            PE::TooManyUnknowns { needed: 40, max: 30 } => "ProcedureError",
            PE::UnknownName { what: "model" } => "ProcedureError",
            PE::NotConverged { passes: 3, step_sigma: 40.0 } => "ConvergenceError",
            // The least-squares class, the procedure's message.
            PE::LeastSquares { series: None, source: L::NoObservations } => "RankDeficientError",
            PE::LeastSquares { series: Some(Series::Two), source: L::NoConvergence { what: "svd" } } => "ConvergenceError",
        ]);
    }

    #[test]
    fn pipeline_rig_and_log_errors_map_to_the_documented_classes() {
        Python::initialize();
        let bad_cfg = PE::InvalidConfig {
            what: "delta_rad",
            value: 0.0,
        };
        let sample = |source| PipelineError::Sample { index: 3, source };
        let rig_bad = || RigError::OutOfRange {
            what: "dwell_s".into(),
            value: -1.0,
            min: 0.0,
            max: 1.0,
        };
        let conditions = PaperConditions {
            latitude_deg: 95.0,
            ..PaperConditions::default()
        }
        .validate()
        .expect_err("95° is out of range");
        check(cases![
            sample(FilterError::NonFinite { sample: 3 }) => "NonFiniteError",
            sample(FilterError::BadInterval { sample: 3, dt_s: -1.0 }) => "ProcedureError",
            sample(FilterError::Empty) => "ProcedureError",
            sample(FilterError::InvalidConfig { what: "window", value: 0.0 }) => "ConfigError",
            sample(FilterError::Implausible { sample: 3, what: "dt_s", value: 1e300 }) => "ProcedureError",
            PipelineError::Procedure(bad_cfg) => "ConfigError",
            PipelineError::Positions { series: 1, found: 3, needed: 5, n_turns: 4 } => "ConfigError",
            PipelineError::NoStaticIntervals => "ProcedureError",
            PipelineError::TooFewPositions { found: 3, needed: 10 } => "ProcedureError",
            RigError::Negative { what: "sigma".into(), value: -1.0 } => "ConfigError",
            RigError::NonFinite { what: "bias".into() } => "NonFiniteError",
            RigError::NotOrthonormal { what: "mount".into(), deviation: 0.1 } => "NotRotationError",
            rig_bad() => "ConfigError",
            RigError::Invalid { what: "schedule".into(), reason: "empty".into() } => "ConfigError",
            RigError::Parse { format: "toml", message: "x".into() } => "LogError",
            RigError::Io { path: "/x".into(), message: "gone".into() } => "LogError",
            RigError::TooManySamples { samples: 1e12, max_samples: 10 } => "LimitError",
            McError::Rig(RigError::TooManySamples { samples: 1e12, max_samples: 10 }) => "LimitError",
            RigError::Site(sins_core::Error::PolarLatitude { latitude_rad: 1.57, max_latitude_rad: 1.55 }) => "DegenerateGeometryError",
            LevelError::Rig(rig_bad()) => "ConfigError",
            LevelError::Pipeline(PipelineError::NoStaticIntervals) => "ProcedureError",
            McError::Rig(rig_bad()) => "ConfigError",
            McError::Level(LevelError::Pipeline(PipelineError::Procedure(bad_cfg))) => "ConfigError",
            McError::Pipeline(PipelineError::NoStaticIntervals) => "ProcedureError",
            McError::Procedure(bad_cfg) => "ConfigError",
            McError::NoTrials => "ConfigError",
            ExperimentError::Conditions(conditions) => "ConfigError",
            ExperimentError::Rig(rig_bad()) => "ConfigError",
            ExperimentError::Pipeline(PipelineError::NoStaticIntervals) => "ProcedureError",
            ExperimentError::NoDwell => "SinsError",
            ExperimentError::Level(LevelError::Rig(RigError::NonFinite { what: "x".into() })) => "NonFiniteError",
        ]);
        // Every sins_log error is a LogError.
        use sins_log::LogError as G;
        check(cases![
            G::Io { path: "/x".into(), message: "gone".into() } => "LogError",
            G::Empty => "LogError",
            G::BadMagic { offset: 0 } => "LogError",
            G::Truncated { offset: 0, what: "header".into() } => "LogError",
            G::RecordTooLong { offset: 0, record: 1, opcode: 2, length: 9, available: 3, chunk: None } => "LogError",
            G::TooLarge { offset: 0, size: 9, limit: 3 } => "LogError",
            G::OutOfMemory { what: "the samples".into(), bytes: 1 << 40 } => "LimitError",
            G::BadRecord { offset: 0, record: 1, opcode: 2, chunk: Some(0), reason: "x".into() } => "LogError",
            G::BadStructure { offset: 0, reason: "x".into() } => "LogError",
            G::NoImuTopic { reason: "x".into() } => "LogError",
            G::WrongSchema { topic: "/imu".into(), found: "x".into() } => "LogError",
            G::BadMessage { topic: "/imu".into(), message: 0, reason: "x".into() } => "LogError",
            G::TimeNotIncreasing { topic: "/imu".into(), message: 1, previous_s: 1.0, t_s: 0.0 } => "LogError",
            G::BadLine { line: 1, reason: "x".into() } => "LogError",
            G::Write { reason: "x".into() } => "LogError",
        ]);
        check(vec![
            ("shape".into(), shape("x"), "ShapeError"),
            ("config".into(), config("x"), "ConfigError"),
            ("limit".into(), limit("x"), "LimitError"),
            (
                "json".into(),
                json_err(serde_json::from_str::<f64>("x").unwrap_err()),
                "LogError",
            ),
        ]);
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
