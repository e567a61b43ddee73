//! The autocalibration + alignment procedure (`sins_core::procedure`): `ProcedureConfig`,
//! `Procedure` (fed position by position), the `Calibration` result, `calibrate_readings` and
//! `cramer_rao_bound`.
//!
//! `ProcedureConfig` goes through the core's serde layout: keyword arguments and `from_dict`
//! overlay the JSON form of the defaults, `to_dict`, the getters and pickling read it back (see
//! [`view`] for the four fields whose Python form differs).
//!
//! Files: [`config`] (`ProcedureConfig` and its serde view), this module (`Procedure`, fed
//! position by position), [`calibration`] (`Estimate`, `SeriesDiagnostics`, `Calibration`,
//! `cramer_rao_bound`), [`readings`] (`calibrate_readings`).

use pyo3::prelude::*;
use pyo3::types::PyTuple;
use sins_core::filters::{MeasuredTurn, PositionReading};
use sins_core::procedure::{PositionTag, Procedure, Series};

use crate::array::{mat3, vec3};
use crate::errors::{config, Result};
use crate::json::repr;

mod calibration;
mod config;
mod readings;
pub(crate) mod times;

pub use calibration::{cramer_rao_bound, PyCalibration, PyEstimate, PySeriesDiagnostics};
pub use config::PyProcedureConfig;
pub(crate) use config::{opt_config, positions};
pub use readings::calibrate_readings;

/// A measured turn from `(rotation (3, 3), duration_s)` or
/// `(rotation, duration_s, bias_sensitivity_s (3, 3))`.
pub(super) fn turn_arg(obj: &Bound<'_, PyAny>, name: &str) -> Result<MeasuredTurn> {
    let t = obj.cast::<PyTuple>().map_err(|_| {
        config(format!(
            "{name}: expected (rotation, duration_s[, bias_sensitivity_s]) or None, got {}",
            repr(obj)
        ))
    })?;
    if !(2..=3).contains(&t.len()) {
        return Err(config(format!(
            "{name}: expected (rotation, duration_s[, bias_sensitivity_s]), got {} items",
            t.len()
        )));
    }
    let rotation = mat3(&t.get_item(0)?, &format!("{name}[0] (rotation)"))?;
    let duration_s: f64 = t
        .get_item(1)?
        .extract()
        .map_err(|_| config(format!("{name}[1] (duration_s): expected a float")))?;
    let mut turn = MeasuredTurn::exact(rotation, duration_s);
    if t.len() == 3 {
        turn.bias_sensitivity_s =
            mat3(&t.get_item(2)?, &format!("{name}[2] (bias_sensitivity_s)"))?;
    }
    Ok(turn)
}

fn series_arg(series: &Bound<'_, PyAny>) -> Result<Series> {
    let s = crate::args::int_in(series, "series", 1, 3)?;
    Ok(Series::from_index(s as usize - 1).unwrap_or(Series::One))
}

/// The procedure as a state machine: feed the averaged readings of every static position in
/// order (series 1 positions 0..n, series 2, then series 3 if configured), then ``finish``.
///
/// Args:
///     config: ProcedureConfig (the paper's defaults when None).
///
/// Raises:
///     ConfigError: an invalid configuration.
#[pyclass(name = "Procedure", module = "sins_py")]
pub struct PyProcedure(Procedure, NextStart);

/// Where the next averaging interval starts by default \[s\]: the end of the last one fed
/// (intervals laid end to end, in order), and the end the next must not start before.
#[derive(Debug, Clone, Copy, Default)]
struct NextStart(f64);

#[pymethods]
impl PyProcedure {
    #[new]
    #[pyo3(signature = (config = None))]
    fn new(config: Option<&PyProcedureConfig>) -> Result<Self> {
        Ok(PyProcedure(
            Procedure::new(opt_config(config))?,
            NextStart::default(),
        ))
    }

    /// Feeds the readings of one static position.
    ///
    /// Args:
    ///     series: 1, 2 or 3 (the paper's numbering).
    ///     index: position in the series, 0 (before the first turn) .. n.
    ///     rate_rad_s: mean angular rate (3,) in sensor axes [rad/s].
    ///     specific_force_m_s2: mean specific force (3,) in sensor axes [m/s²].
    ///     duration_s: length of the averaging interval [s].
    ///     rate_std_err: standard error of the mean rate (3,) [rad/s]; 0 when None.
    ///     force_std_err: standard error of the mean specific force (3,) [m/s²]; 0 when None.
    ///     turn: the turn the gyros measured since the previous position of the series,
    ///         ``(rotation (3, 3), duration_s)`` or ``(rotation, duration_s,
    ///         bias_sensitivity_s (3, 3))``; needed with ``turns="measured"`` for index > 0.
    ///     t_start_s: start of the averaging interval [s]; by default the end of the previous
    ///         one (the intervals laid end to end). The joint model's correlated noise terms use
    ///         these times. It may not start before the previous interval ends.
    ///
    /// Raises:
    ///     ProcedureError: out of order, a turn not detected, a measured turn missing.
    ///     NonFiniteError: NaN or infinity in the reading.
    ///     ShapeError: a vector of the wrong shape.
    ///     ConfigError: series not an int 1..=3, index not an int ≥ 0.
    #[pyo3(signature = (series, index, rate_rad_s, specific_force_m_s2, duration_s,
        rate_std_err = None, force_std_err = None, turn = None, t_start_s = None))]
    #[allow(clippy::too_many_arguments)]
    fn feed(
        &mut self,
        series: &Bound<'_, PyAny>,
        index: &Bound<'_, PyAny>,
        rate_rad_s: &Bound<'_, PyAny>,
        specific_force_m_s2: &Bound<'_, PyAny>,
        duration_s: f64,
        rate_std_err: Option<&Bound<'_, PyAny>>,
        force_std_err: Option<&Bound<'_, PyAny>>,
        turn: Option<&Bound<'_, PyAny>>,
        t_start_s: Option<f64>,
    ) -> Result<()> {
        let start = match t_start_s {
            Some(t) => times::interval_starts(&[duration_s], Some(&[t]), "t_start_s", "")?[0],
            None => times::interval_starts(&[duration_s], None, "t_start_s", "")?[0] + self.1 .0,
        };
        if start < self.1 .0 - 1e-9 * self.1 .0.abs().max(1.0) {
            return Err(config(format!(
                "t_start_s = {} s starts before the previous interval ends ({} s): the \
                 intervals must be in order and not overlap",
                sins_core::error::Num(start),
                sins_core::error::Num(self.1 .0)
            )));
        }
        let mut r = PositionReading::from_means(
            vec3(rate_rad_s, "rate_rad_s")?,
            vec3(specific_force_m_s2, "specific_force_m_s2")?,
            duration_s,
        );
        if let Some(e) = rate_std_err {
            r.rate_std_err_rad_s = vec3(e, "rate_std_err")?;
        }
        if let Some(e) = force_std_err {
            r.specific_force_std_err_m_s2 = vec3(e, "force_std_err")?;
        }
        let turn = turn
            .filter(|t| !t.is_none())
            .map(|t| turn_arg(t, "turn"))
            .transpose()?;
        // Past the largest n the procedure takes no position: the error of `feed` names it.
        let index = crate::args::int_in(index, "index", 0, u32::MAX.into())? as usize;
        let tag = PositionTag::new(series_arg(series)?, index);
        r.t_start_s = start;
        r.t_end_s = start + duration_s;
        self.0.feed_with_turn(tag, &r, turn.as_ref())?;
        self.1 = NextStart(r.t_end_s);
        Ok(())
    }

    /// The position expected next as ``(series, index)``, None when every position is fed.
    #[getter]
    fn expected(&self) -> Option<(u8, usize)> {
        self.0.expected().map(|t| (t.series.number(), t.index))
    }

    /// The configuration.
    #[getter]
    fn config(&self) -> PyProcedureConfig {
        PyProcedureConfig(*self.0.config())
    }

    /// Forgets every reading fed so far.
    fn reset(&mut self) {
        self.0.reset();
        self.1 = NextStart::default();
    }

    /// Runs the calibration and the final alignment on the readings fed.
    ///
    /// Returns:
    ///     Calibration.
    ///
    /// Raises:
    ///     ProcedureError: positions missing (the first is named).
    ///     DegenerateGeometryError: the two-vector method failed at a position.
    ///     RankDeficientError, ConvergenceError: the least-squares solve failed.
    fn finish(&self, py: Python<'_>) -> Result<PyCalibration> {
        let p = self.0.clone();
        Ok(PyCalibration(py.detach(move || p.finish())?))
    }

    fn __repr__(&self) -> String {
        match self.0.expected() {
            Some(t) => format!("<Procedure: next {t}>"),
            None => "<Procedure: complete>".into(),
        }
    }
}

/// Adds the procedure classes and functions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyProcedureConfig>()?;
    m.add_class::<PyProcedure>()?;
    m.add_class::<PyEstimate>()?;
    m.add_class::<PySeriesDiagnostics>()?;
    m.add_class::<PyCalibration>()?;
    m.add_function(wrap_pyfunction!(calibrate_readings, m)?)?;
    m.add_function(wrap_pyfunction!(cramer_rao_bound, m)?)?;
    Ok(())
}
