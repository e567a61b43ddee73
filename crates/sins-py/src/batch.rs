//! `calibrate_readings_batch`: the `Paper` model on many trials at once in SIMD lanes
//! (`sins_core::procedure::batch::PaperBatch`), numpy arrays in and out.

use nalgebra::Vector3;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use sins_core::filters::PositionReading;
use sins_core::procedure::batch::{BatchCalibration, PaperBatch};
use sins_core::procedure::ProcedureError;

use crate::array::{expect_shape, out, to_arr};
use crate::errors::{procedure_err_in, shape, Error, Result};
use crate::procedure::PyProcedureConfig;

/// Runs the ``paper`` model on K trials at once, several per SIMD register (AVX2 or AVX-512
/// chosen at run time, a scalar path elsewhere): the same numbers as ``calibrate_readings`` on
/// each trial, bit for bit.
///
/// Args:
///     readings: (K, N, 2, 3) array: ``readings[t, k, 0]`` the mean angular rate [rad/s] and
///         ``readings[t, k, 1]`` the mean specific force [m/s²] of position k of trial t,
///         sensor axes, positions in the procedure's order (as ``calibrate_readings``).
///     config: ProcedureConfig with ``model="paper"`` and commanded turns (the paper's
///         defaults with the Paper model when None).
///     duration_s: averaging interval [s]: a float, or a (K, N) array (default 1 s).
///     std_err: (K, N, 2, 3) standard errors of the means, 0 when None.
///
/// Returns:
///     dict of arrays over the trials: ``gyro_bias_rad_s``, ``accel_bias_m_s2``,
///     ``accel_scale`` (K, 3) — NaN where unobservable — with their 1σ ``*_std`` (K, 3), inf
///     where unobservable; ``attitude_dcm`` (K, 3, 3), the final attitude in the config's
///     output frame; ``euler_rad`` (K, 3): its heading, pitch, roll; ``two_vector_dcm``
///     (K, 3, 3): the two-vector attitude of the raw readings of the last position;
///     ``simd``: the instruction set used; ``scalar_trials``: how many trials the batch left
///     to the procedure itself (readings near a decision of the procedure).
///
/// Raises:
///     ShapeError: arrays of the wrong shape or N not the number of positions.
///     ConfigError: a config the batch does not take (another model, measured turns,
///         ``report_crlb``).
///     NonFiniteError, ProcedureError, DegenerateGeometryError: the first trial that fails, as
///         ``calibrate_readings`` fails on it (the message names the trial and the position).
#[pyfunction]
#[pyo3(signature = (readings, config = None, duration_s = None, std_err = None))]
pub fn calibrate_readings_batch<'py>(
    py: Python<'py>,
    readings: &Bound<'py, PyAny>,
    config: Option<&PyProcedureConfig>,
    duration_s: Option<&Bound<'py, PyAny>>,
    std_err: Option<&Bound<'py, PyAny>>,
) -> Result<Bound<'py, PyDict>> {
    let cfg = config.map_or_else(
        || sins_core::procedure::ProcedureConfig {
            model: sins_core::procedure::ObservationModel::Paper,
            ..Default::default()
        },
        |c| c.0,
    );
    let batch = PaperBatch::new(cfg)?;
    let n = batch.positions_per_trial();
    let r = to_arr(readings, "readings")?;
    expect_shape(&r, "readings", &[None, None, Some(2), Some(3)])?;
    let k = r.shape[0];
    if r.shape[1] != n {
        return Err(shape(format!(
            "readings: the procedure (n = {}, series3 = {}) needs {n} positions per trial, got {}",
            cfg.n_turns, cfg.series3, r.shape[1]
        )));
    }
    let dur = match duration_s {
        None => vec![1.0; k * n],
        Some(d) => {
            let a = to_arr(d, "duration_s")?;
            if a.ndim() == 0 {
                vec![a.data[0]; k * n]
            } else {
                expect_shape(&a, "duration_s", &[Some(k), Some(n)])?;
                a.data
            }
        }
    };
    let se = std_err
        .map(|s| -> Result<_> {
            let a = to_arr(s, "std_err")?;
            expect_shape(&a, "std_err", &[Some(k), Some(n), Some(2), Some(3)])?;
            Ok(a)
        })
        .transpose()?;
    let v = |d: &[f64], p: usize, j: usize| Vector3::from_column_slice(&d[6 * p + 3 * j..][..3]);
    let reading = |p: usize| {
        let mut x = PositionReading::from_means(v(&r.data, p, 0), v(&r.data, p, 1), dur[p]);
        if let Some(s) = &se {
            x.rate_std_err_rad_s = v(&s.data, p, 0);
            x.specific_force_std_err_m_s2 = v(&s.data, p, 1);
        }
        x
    };
    // Blocks of trials through one small reused buffer (it stays in cache, and the memory of
    // all K trials' readings is never touched), the results straight into the output columns.
    let solved = py.detach(
        || -> std::result::Result<(Columns, usize), (usize, ProcedureError)> {
            const BLOCK: usize = 512;
            let mut cols = Columns::with_capacity(k);
            let mut buf = Vec::with_capacity(BLOCK * n);
            let mut res = vec![
                Err(ProcedureError::Incomplete {
                    missing: batch.tags()[0]
                });
                BLOCK
            ];
            let mut scalar = 0;
            for start in (0..k).step_by(BLOCK) {
                let m = BLOCK.min(k - start);
                buf.clear();
                buf.extend((start * n..(start + m) * n).map(reading));
                scalar += batch.solve(&buf, &mut res[..m]).map_err(|e| (start, e))?;
                for (t, x) in res[..m].iter().enumerate() {
                    match x {
                        Ok(c) => cols.push(c),
                        Err(e) => return Err((start + t, *e)),
                    }
                }
            }
            Ok((cols, scalar))
        },
    );
    let (cols, scalar) =
        solved.map_err(|(t, e)| Error::from(procedure_err_in(&e, &format!("trial {t}: "))))?;
    let d = PyDict::new(py);
    for (name, (v, s)) in [
        ("gyro_bias_rad_s", cols.gyro),
        ("accel_bias_m_s2", cols.accel_bias),
        ("accel_scale", cols.accel_scale),
    ] {
        d.set_item(name, out(py, v, &[k, 3])?)?;
        d.set_item(format!("{name}_std"), out(py, s, &[k, 3])?)?;
    }
    d.set_item("attitude_dcm", out(py, cols.attitude, &[k, 3, 3])?)?;
    d.set_item("two_vector_dcm", out(py, cols.two_vector, &[k, 3, 3])?)?;
    d.set_item("euler_rad", out(py, cols.euler, &[k, 3])?)?;
    d.set_item("simd", batch.simd().name())?;
    d.set_item("scalar_trials", scalar)?;
    Ok(d)
}

/// The result arrays, row-major, filled trial by trial.
struct Columns {
    /// (values, σ) of the gyro biases, accelerometer biases and scale factors, (K, 3) each.
    gyro: (Vec<f64>, Vec<f64>),
    accel_bias: (Vec<f64>, Vec<f64>),
    accel_scale: (Vec<f64>, Vec<f64>),
    /// (K, 3, 3).
    attitude: Vec<f64>,
    two_vector: Vec<f64>,
    /// (K, 3): heading, pitch, roll of `attitude`.
    euler: Vec<f64>,
}

impl Columns {
    fn with_capacity(k: usize) -> Self {
        let v3 = || (Vec::with_capacity(3 * k), Vec::with_capacity(3 * k));
        Columns {
            gyro: v3(),
            accel_bias: v3(),
            accel_scale: v3(),
            attitude: Vec::with_capacity(9 * k),
            two_vector: Vec::with_capacity(9 * k),
            euler: Vec::with_capacity(3 * k),
        }
    }

    fn push(&mut self, c: &BatchCalibration) {
        for ((v, s), e) in [
            (&mut self.gyro, &c.gyro_bias_rad_s),
            (&mut self.accel_bias, &c.accel_bias_m_s2),
            (&mut self.accel_scale, &c.accel_scale),
        ] {
            for x in e {
                v.push(x.value.unwrap_or(f64::NAN));
                s.push(x.std_dev);
            }
        }
        for (out, m) in [
            (&mut self.attitude, c.attitude.dcm()),
            (&mut self.two_vector, c.two_vector_attitude.dcm()),
        ] {
            for i in 0..3 {
                for j in 0..3 {
                    out.push(m[(i, j)]);
                }
            }
        }
        let e = c.attitude.euler();
        self.euler
            .extend_from_slice(&[e.heading_rad, e.pitch_rad, e.roll_rad]);
    }
}

/// Registers the function.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(calibrate_readings_batch, m)?)?;
    Ok(())
}
