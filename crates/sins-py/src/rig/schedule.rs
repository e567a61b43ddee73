//! `sins_rig::schedule`: the paper's schedule parameters and schedules as data.

use pyo3::prelude::*;
use pyo3::types::PyType;

use super::{dumps, loads, to_json};
use crate::errors::{json_err, Result};
use sins_rig::schedule::{PaperSchedule, Schedule};
use sins_rig::RigError;

/// The paper's schedule parameters: turn δ [rad], n turns per series, dwell [s], an optional
/// series 3, and the offsets of the initial platform attitude from the nominal one [rad].
#[pyclass(name = "PaperSchedule", module = "sins_py", frozen)]
#[derive(Clone)]
pub struct PyPaperSchedule(pub PaperSchedule);
serde_class!(
    PyPaperSchedule,
    "PaperSchedule",
    PaperSchedule,
    |p| p.validate(),
    {
        /// Raises:
        ///     ConfigError: n outside 1..=1000, a dwell outside [0, 1e7] s, |δ| above 1000 rad,
        ///         an offset beyond ±2π (NonFiniteError for NaN or infinity).
        #[new]
        #[pyo3(signature = (delta_rad = None, n = None, dwell_s = None, series3 = None,
        heading_offset_rad = None, pitch_offset_rad = None, roll_offset_rad = None))]
        #[allow(clippy::too_many_arguments)]
        fn new(
            delta_rad: Option<f64>,
            n: Option<&Bound<'_, PyAny>>,
            dwell_s: Option<f64>,
            series3: Option<bool>,
            heading_offset_rad: Option<f64>,
            pitch_offset_rad: Option<f64>,
            roll_offset_rad: Option<f64>,
        ) -> Result<Self> {
            let d = PaperSchedule::default();
            let max_n = u64::from(sins_rig::schedule::MAX_PAPER_TURNS);
            let n = crate::args::opt_int_in(n, "n", 1, max_n)?.map_or(d.n, |n| n as u32);
            let p = PaperSchedule {
                delta_rad: delta_rad.unwrap_or(d.delta_rad),
                n,
                dwell_s: dwell_s.unwrap_or(d.dwell_s),
                series3: series3.unwrap_or(d.series3),
                heading_offset_rad: heading_offset_rad.unwrap_or(d.heading_offset_rad),
                pitch_offset_rad: pitch_offset_rad.unwrap_or(d.pitch_offset_rad),
                roll_offset_rad: roll_offset_rad.unwrap_or(d.roll_offset_rad),
            };
            p.validate()?;
            Ok(PyPaperSchedule(p))
        }
    }
);

/// A schedule: turns and dwells as data. `Schedule.paper(...)`, `Schedule.two_position(...)`,
/// `Schedule.from_path(...)` (TOML or JSON) or `from_dict` / `from_json`.
#[pyclass(name = "Schedule", module = "sins_py", frozen)]
#[derive(Clone)]
pub struct PySchedule(pub Schedule);
serde_class!(PySchedule, "Schedule", Schedule, |v| v.validate(), {
    /// The paper's schedule (series 1 about OZ, series 2 about OX, optionally series 3).
    #[classmethod]
    #[pyo3(signature = (params = None))]
    fn paper(_cls: &Bound<'_, PyType>, params: Option<&PyPaperSchedule>) -> Result<Self> {
        let p = params.map_or_else(PaperSchedule::default, |p| p.0);
        // Validated on construction already; checked again so the step count stays bounded
        // whatever path built the parameters.
        p.validate()?;
        Ok(PySchedule(Schedule::paper(p)))
    }
    /// The classic two-position schedule with dwells of `dwell_s` [s].
    #[classmethod]
    fn two_position(_cls: &Bound<'_, PyType>, dwell_s: f64) -> Result<Self> {
        let s = Schedule::two_position(dwell_s);
        s.validate()?;
        Ok(PySchedule(s))
    }
    /// Read a `.toml` or `.json` schedule file.
    #[classmethod]
    fn from_path(_cls: &Bound<'_, PyType>, path: std::path::PathBuf) -> Result<Self> {
        Ok(PySchedule(Schedule::from_path(path)?))
    }
    /// From TOML text.
    #[classmethod]
    fn from_toml(_cls: &Bound<'_, PyType>, text: &str) -> Result<Self> {
        Ok(PySchedule(Schedule::from_toml_str(text)?))
    }
    /// As TOML text.
    fn to_toml(&self) -> String {
        self.0.to_toml_string()
    }
    /// The number of steps.
    fn __len__(&self) -> usize {
        self.0.steps.len()
    }
    /// The number of turns.
    #[getter]
    fn n_turns(&self) -> usize {
        self.0.n_turns()
    }
});
