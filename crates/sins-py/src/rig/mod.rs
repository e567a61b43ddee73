//! The rig: IMU error models and presets, turntable, schedules, scenarios and the simulator.
//!
//! The configuration types are the `sins-rig` serde types; each Python class holds one and
//! exposes it as JSON/TOML text or a plain dict (the same layout as the scenario files), which is
//! also how they pickle (`__reduce__` → `from_json`), so they can be sent to worker processes.
//!
//! One file per wrapped module of `sins-rig`: [`imu`], [`turntable`], [`schedule`], [`sim`].

use pyo3::prelude::*;

use crate::errors::{json_err, Result};

pub(crate) fn to_json<T: serde::Serialize>(v: &T) -> Result<String> {
    serde_json::to_string(v).map_err(json_err)
}

/// `json.loads(text)`.
pub(crate) fn loads<'py>(py: Python<'py>, text: &str) -> Result<Bound<'py, PyAny>> {
    Ok(py.import("json")?.call_method1("loads", (text,))?)
}

/// `json.dumps(obj)`.
pub(crate) fn dumps(obj: &Bound<'_, PyAny>) -> Result<String> {
    Ok(obj
        .py()
        .import("json")?
        .call_method1("dumps", (obj,))?
        .extract::<String>()?)
}

/// The methods every configuration class shares: JSON/dict in and out, equality, pickling.
macro_rules! serde_class {
    ($py:ident, $name:literal, $rust:ty, $validate:expr, { $($extra:tt)* }) => {
        impl $py {
            fn parse(text: &str) -> Result<Self> {
                // Text that is not JSON is a bad file (LogError); JSON whose content is not a
                // valid configuration (a missing or unknown field, a site out of range) is a
                // ConfigError, as the same value set through the constructors is.
                let v: $rust = serde_json::from_str(text).map_err(|e| {
                    if e.classify() == serde_json::error::Category::Data {
                        crate::errors::config(format!("invalid configuration: {e}"))
                    } else {
                        json_err(e)
                    }
                })?;
                let check: fn(&$rust) -> std::result::Result<(), RigError> = $validate;
                check(&v)?;
                Ok($py(v))
            }
        }

        #[pymethods]
        impl $py {
            $($extra)*

            /// From JSON text (the layout of the scenario files), validated.
            #[classmethod]
            fn from_json(_cls: &Bound<'_, PyType>, text: &str) -> Result<Self> {
                Self::parse(text)
            }

            /// From a dict of the JSON layout (as `to_dict` returns), validated.
            #[classmethod]
            fn from_dict(_cls: &Bound<'_, PyType>, d: &Bound<'_, PyAny>) -> Result<Self> {
                Self::parse(&dumps(d)?)
            }

            /// As compact JSON text.
            fn to_json(&self) -> Result<String> {
                to_json(&self.0)
            }

            /// As a plain dict (SI units; 3×3 matrices as lists of rows).
            fn to_dict<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyAny>> {
                loads(py, &to_json(&self.0)?)
            }

            fn __repr__(&self) -> Result<String> {
                Ok(format!(concat!($name, ".from_json({:?})"), to_json(&self.0)?))
            }

            fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
                other
                    .cast::<$py>()
                    .is_ok_and(|o| o.borrow().0 == self.0)
            }

            fn __reduce__<'py>(
                &self,
                py: Python<'py>,
            ) -> Result<(Bound<'py, PyAny>, (String,))> {
                let f = py.get_type::<$py>().getattr("from_json")?;
                Ok((f, (to_json(&self.0)?,)))
            }
        }
    };
}

mod imu;
mod schedule;
mod sim;
mod turntable;

pub use imu::PyImuErrors;
pub use schedule::{PyPaperSchedule, PySchedule};
pub use sim::{simulate, PyScenario};
pub use turntable::PyTurntable;

/// Adds the rig classes and functions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyImuErrors>()?;
    m.add_class::<PyTurntable>()?;
    m.add_class::<PyPaperSchedule>()?;
    m.add_class::<PySchedule>()?;
    m.add_class::<PyScenario>()?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    Ok(())
}
