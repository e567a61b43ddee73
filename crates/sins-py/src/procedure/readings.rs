//! `calibrate_readings`: the procedure on per-position mean readings given as arrays.

use nalgebra::Vector3;
use pyo3::prelude::*;
use sins_core::filters::{MeasuredTurn, PositionReading};
use sins_core::procedure::{Calibration, Procedure};

use super::{opt_config, positions, turn_arg, PyCalibration, PyProcedureConfig};
use crate::array::{expect_shape, to_arr, Arr};
use crate::errors::{config, shape, Error, Result};

/// Runs the procedure on per-position mean readings, in the order the procedure expects
/// them (series 1 positions 0..n, series 2 positions 0..n, then series 3 if configured).
///
/// Args:
///     readings: (N, 2, 3) array: ``readings[k, 0]`` the mean angular rate [rad/s] and
///         ``readings[k, 1]`` the mean specific force [m/s²] of position k, sensor axes;
///         N = (n + 1) × (number of series).
///     config: ProcedureConfig (the paper's defaults when None).
///     duration_s: averaging interval of every position [s], a float or an (N,) array (1 s
///         when None).
///     std_err: (N, 2, 3) standard errors of the means in the same layout, 0 when None.
///     turns: with ``turns="measured"``: a sequence of N measured turns (None for position 0
///         of each series), each as ``Procedure.feed`` takes it.
///     t_start_s: (N,) start of every averaging interval [s] (its end is ``t_start_s +
///         duration_s``): the joint model's correlated noise terms use these times; laid end
///         to end when None; in order and not overlapping when given (a ConfigError names the
///         first that is not).
///
/// Returns:
///     Calibration.
///
/// Raises:
///     ShapeError: arrays of the wrong shape or N not the number of positions.
///     NonFiniteError, ProcedureError, DegenerateGeometryError: as ``Procedure.feed`` /
///         ``finish`` (the message names the position).
#[pyfunction]
#[pyo3(signature = (readings, config = None, duration_s = None, std_err = None, turns = None,
    t_start_s = None))]
pub fn calibrate_readings(
    py: Python<'_>,
    readings: &Bound<'_, PyAny>,
    config: Option<&PyProcedureConfig>,
    duration_s: Option<&Bound<'_, PyAny>>,
    std_err: Option<&Bound<'_, PyAny>>,
    turns: Option<&Bound<'_, PyAny>>,
    t_start_s: Option<&Bound<'_, PyAny>>,
) -> Result<PyCalibration> {
    let cfg = opt_config(config);
    let n = positions(&cfg);
    let r = to_arr(readings, "readings")?;
    expect_shape(&r, "readings", &[None, Some(2), Some(3)])?;
    if r.shape[0] != n {
        return Err(shape(format!(
            "readings: the procedure (n = {}, series3 = {}) needs {n} positions, got {}",
            cfg.n_turns, cfg.series3, r.shape[0]
        )));
    }
    let durations = match duration_s {
        None => vec![1.0; n],
        Some(d) => {
            let a = to_arr(d, "duration_s")?;
            match a.ndim() {
                0 => vec![a.data[0]; n],
                _ => {
                    expect_shape(&a, "duration_s", &[Some(n)])?;
                    a.data
                }
            }
        }
    };
    let se = std_err
        .map(|s| -> Result<Arr> {
            let a = to_arr(s, "std_err")?;
            expect_shape(&a, "std_err", &[Some(n), Some(2), Some(3)])?;
            Ok(a)
        })
        .transpose()?;
    let given = t_start_s
        .map(|t| -> Result<Vec<f64>> {
            let a = to_arr(t, "t_start_s")?;
            expect_shape(&a, "t_start_s", &[Some(n)])?;
            Ok(a.data)
        })
        .transpose()?;
    let starts = super::times::interval_starts(&durations, given.as_deref(), "t_start_s", "")?;
    let mut measured: Vec<Option<MeasuredTurn>> = vec![None; n];
    if let Some(t) = turns.filter(|t| !t.is_none()) {
        let items: Vec<Bound<'_, PyAny>> = t
            .try_iter()
            .map_err(|_| config_err_turns())?
            .collect::<PyResult<_>>()?;
        if items.len() != n {
            return Err(shape(format!(
                "turns: expected {n} entries (None for position 0), got {}",
                items.len()
            )));
        }
        for (k, it) in items.iter().enumerate() {
            if !it.is_none() {
                measured[k] = Some(turn_arg(it, &format!("turns[{k}]"))?);
            }
        }
    }
    let v = |a: &Arr, k: usize, j: usize| Vector3::from_column_slice(&a.data[6 * k + 3 * j..][..3]);
    let mut items = Vec::with_capacity(n);
    for k in 0..n {
        let mut reading = PositionReading::from_means(v(&r, k, 0), v(&r, k, 1), durations[k]);
        reading.t_start_s = starts[k];
        reading.t_end_s = starts[k] + durations[k];
        if let Some(s) = &se {
            reading.rate_std_err_rad_s = v(s, k, 0);
            reading.specific_force_std_err_m_s2 = v(s, k, 1);
        }
        items.push((reading, measured[k]));
    }
    let cal = py.detach(
        move || -> std::result::Result<Calibration, sins_core::procedure::ProcedureError> {
            let mut p = Procedure::new(cfg)?;
            for (reading, turn) in &items {
                // The tags come from the procedure itself: the readings are in its order.
                if let Some(tag) = p.expected() {
                    let turn = turn.as_ref().filter(|_| tag.index > 0);
                    p.feed_with_turn(tag, reading, turn)?;
                }
            }
            p.finish()
        },
    )?;
    Ok(PyCalibration(cal))
}

fn config_err_turns() -> Error {
    config("turns: expected a sequence of measured turns (or None)")
}
