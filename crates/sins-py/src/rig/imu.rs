//! `sins_rig::imu`: the IMU error model and its presets.

use pyo3::prelude::*;
use pyo3::types::PyType;

use super::{dumps, loads, to_json};
use crate::errors::{json_err, Result};
use sins_rig::imu::ImuErrors;
use sins_rig::RigError;

/// The errors of a whole IMU (gyro and accelerometer triads, g-sensitivity), SI units; the
/// default is a perfect IMU. Presets: `ImuErrors.paper(...)`, `.navigation_grade()`,
/// `.tactical_grade()`, `.industrial_mems()`, `.consumer_mems()`; any other through
/// `from_dict` / `from_json`.
#[pyclass(name = "ImuErrors", module = "sins_py", frozen)]
#[derive(Clone)]
pub struct PyImuErrors(pub ImuErrors);
serde_class!(PyImuErrors, "ImuErrors", ImuErrors, |v| v.validate(), {
    /// A perfect IMU.
    #[new]
    fn new() -> Self {
        PyImuErrors(ImuErrors::none())
    }

    /// The paper's conditions: gyro biases ±0.01 deg/h, accelerometer biases ±2·10⁻⁴ g and
    /// scale factors ±10⁻⁵, no noise; `signs` (9 values of ±1) choose the corner: gyro x, y, z,
    /// accelerometer bias x, y, z, scale factor x, y, z.
    #[classmethod]
    #[pyo3(signature = (signs = None), text_signature = "(signs=...)")]
    fn paper(_cls: &Bound<'_, PyType>, signs: Option<&Bound<'_, PyAny>>) -> Result<Self> {
        let mut out = [1i8; 9];
        if let Some(signs) = signs.filter(|s| !s.is_none()) {
            // Compared as Python objects: an entry of 300 or 10**30 is a ConfigError, not the
            // OverflowError of a conversion to i8.
            let bad = || {
                crate::errors::config(format!(
                    "signs: expected 9 ints, each +1 or -1, got {}",
                    crate::args::short_repr(signs)
                ))
            };
            let items: Vec<Bound<'_, PyAny>> = match signs.try_iter() {
                Ok(it) => it.take(10).collect::<PyResult<_>>().map_err(|_| bad())?,
                Err(_) => return Err(bad()),
            };
            if items.len() != 9 {
                return Err(bad());
            }
            for (o, s) in out.iter_mut().zip(&items) {
                *o = match crate::args::int_in(s, "signs", 0, 1) {
                    Ok(1) => 1,
                    _ if s.is_instance_of::<pyo3::types::PyInt>() && s.eq(-1)? => -1,
                    _ => return Err(bad()),
                };
            }
        }
        Ok(PyImuErrors(ImuErrors::paper(out)))
    }
    /// A navigation-grade (ring-laser / fibre-optic) IMU.
    #[classmethod]
    fn navigation_grade(_cls: &Bound<'_, PyType>) -> Self {
        PyImuErrors(ImuErrors::navigation_grade())
    }
    /// A tactical-grade IMU.
    #[classmethod]
    fn tactical_grade(_cls: &Bound<'_, PyType>) -> Self {
        PyImuErrors(ImuErrors::tactical_grade())
    }
    /// An industrial MEMS IMU.
    #[classmethod]
    fn industrial_mems(_cls: &Bound<'_, PyType>) -> Self {
        PyImuErrors(ImuErrors::industrial_mems())
    }
    /// A consumer MEMS IMU.
    #[classmethod]
    fn consumer_mems(_cls: &Bound<'_, PyType>) -> Self {
        PyImuErrors(ImuErrors::consumer_mems())
    }
    /// Whether any noise process is on.
    #[getter]
    fn has_noise(&self) -> bool {
        self.0.has_noise()
    }
    /// The same errors without the noise processes.
    fn without_noise(&self) -> Self {
        PyImuErrors(self.0.without_noise())
    }
    /// The datasheet priors of the estimator (the ``priors`` dict of ``ProcedureConfig``, SI
    /// names, no table).
    fn priors<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyAny>> {
        loads(py, &to_json(&self.0.priors())?)
    }
    /// The noise model of the readings (the ``noise`` dict of ``ProcedureConfig``, SI).
    fn sensor_noise<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyAny>> {
        loads(py, &to_json(&self.0.sensor_noise())?)
    }
});
