//! The rig: IMU error models and presets, turntable, schedules, scenarios and the simulator.
//!
//! The configuration types are the `sins-rig` serde types; each Python class holds one and
//! exposes it as JSON/TOML text or a plain dict (the same layout as the scenario files), which is
//! also how they pickle (`__reduce__` → `from_json`), so they can be sent to worker processes.

use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyType};
use sins_core::procedure::ProcedureConfig;
use sins_rig::imu::ImuErrors;
use sins_rig::schedule::{PaperSchedule, Schedule};
use sins_rig::sim::{Scenario, Simulator};
use sins_rig::turntable::Turntable;
use sins_rig::RigError;

use crate::array::{out, rows3};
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
                let v: $rust = serde_json::from_str(text).map_err(json_err)?;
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
    #[pyo3(signature = (signs = [1, 1, 1, 1, 1, 1, 1, 1, 1]))]
    fn paper(_cls: &Bound<'_, PyType>, signs: [i8; 9]) -> Result<Self> {
        if signs.iter().any(|s| s.abs() != 1) {
            return Err(crate::errors::config("signs: every entry must be +1 or -1"));
        }
        Ok(PyImuErrors(ImuErrors::paper(signs)))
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

/// The turntable: mount matrix Q (`x_s = Q x_p`), turn profile and the table's errors.
#[pyclass(name = "Turntable", module = "sins_py", frozen)]
#[derive(Clone)]
pub struct PyTurntable(pub Turntable);
serde_class!(PyTurntable, "Turntable", Turntable, |v| v.validate(), {
    /// An ideal table (Q = I, 10 deg/s, 10 deg/s², no errors).
    #[new]
    fn new() -> Self {
        PyTurntable(Turntable::ideal())
    }
});

/// The paper's schedule parameters: turn δ [rad], n turns per series, dwell [s], an optional
/// series 3, and the offsets of the initial platform attitude from the nominal one [rad].
#[pyclass(name = "PaperSchedule", module = "sins_py", frozen)]
#[derive(Clone)]
pub struct PyPaperSchedule(pub PaperSchedule);
serde_class!(
    PyPaperSchedule,
    "PaperSchedule",
    PaperSchedule,
    |_| Ok(()),
    {
        #[new]
        #[pyo3(signature = (delta_rad = None, n = None, dwell_s = None, series3 = None,
        heading_offset_rad = None, pitch_offset_rad = None, roll_offset_rad = None))]
        #[allow(clippy::too_many_arguments)]
        fn new(
            delta_rad: Option<f64>,
            n: Option<u32>,
            dwell_s: Option<f64>,
            series3: Option<bool>,
            heading_offset_rad: Option<f64>,
            pitch_offset_rad: Option<f64>,
            roll_offset_rad: Option<f64>,
        ) -> Self {
            let d = PaperSchedule::default();
            PyPaperSchedule(PaperSchedule {
                delta_rad: delta_rad.unwrap_or(d.delta_rad),
                n: n.unwrap_or(d.n),
                dwell_s: dwell_s.unwrap_or(d.dwell_s),
                series3: series3.unwrap_or(d.series3),
                heading_offset_rad: heading_offset_rad.unwrap_or(d.heading_offset_rad),
                pitch_offset_rad: pitch_offset_rad.unwrap_or(d.pitch_offset_rad),
                roll_offset_rad: roll_offset_rad.unwrap_or(d.roll_offset_rad),
            })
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
    fn paper(_cls: &Bound<'_, PyType>, params: Option<&PyPaperSchedule>) -> Self {
        PySchedule(Schedule::paper(
            params.map_or_else(PaperSchedule::default, |p| p.0),
        ))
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

/// Everything that defines a run (site, IMU errors, turntable, schedule, initial platform
/// attitude, sample rate, seed, trial): a file holding a scenario reproduces it exactly.
#[pyclass(name = "Scenario", module = "sins_py", frozen)]
#[derive(Clone)]
pub struct PyScenario(pub Scenario);
serde_class!(PyScenario, "Scenario", Scenario, |v| v.validate(), {
    /// The paper's case: φ = 60°, Q = I, an ideal turntable, the paper's schedule and initial
    /// attitude, 100 Hz, seed 0.
    #[classmethod]
    #[pyo3(signature = (imu = None, schedule = None))]
    fn paper(
        _cls: &Bound<'_, PyType>,
        imu: Option<&PyImuErrors>,
        schedule: Option<&PyPaperSchedule>,
    ) -> Self {
        PyScenario(Scenario::paper(
            imu.map_or_else(ImuErrors::none, |i| i.0.clone()),
            schedule.map_or_else(PaperSchedule::default, |p| p.0),
        ))
    }
    /// Read a `.toml` or `.json` scenario file.
    #[classmethod]
    fn from_path(_cls: &Bound<'_, PyType>, path: std::path::PathBuf) -> Result<Self> {
        Ok(PyScenario(Scenario::from_path(path)?))
    }
    /// From TOML text.
    #[classmethod]
    fn from_toml(_cls: &Bound<'_, PyType>, text: &str) -> Result<Self> {
        Ok(PyScenario(Scenario::from_toml_str(text)?))
    }
    /// As TOML text.
    fn to_toml(&self) -> Result<String> {
        Ok(self.0.to_toml_string()?)
    }
    /// The procedure's configuration for this scenario on top of ``base``: the site, the
    /// mount, δ, n and series 3 of the schedule, the turns between series, the IMU's quanta,
    /// its datasheet priors and noise model and the table's accuracy — what an estimator that
    /// knows the datasheet and the rig is given. ``base`` keeps the model, turn source, output
    /// frame, tolerances (the defaults when None).
    ///
    /// Args:
    ///     base: ProcedureConfig or None.
    ///
    /// Returns:
    ///     ProcedureConfig.
    ///
    /// Raises:
    ///     ConfigError: a schedule that does not fit the procedure.
    #[pyo3(signature = (base = None))]
    fn procedure_config(
        &self,
        base: Option<&crate::procedure::PyProcedureConfig>,
    ) -> Result<crate::procedure::PyProcedureConfig> {
        let base = base.map_or_else(ProcedureConfig::default, |b| b.0);
        let cfg = self.0.procedure_config(base)?;
        cfg.validate()?;
        Ok(crate::procedure::PyProcedureConfig(cfg))
    }
    /// The same scenario as Monte Carlo trial `trial`.
    fn with_trial(&self, trial: u64) -> Self {
        PyScenario(self.0.with_trial(trial))
    }
    /// The same scenario with another seed.
    fn with_seed(&self, seed: u64) -> Self {
        let mut s = self.0.clone();
        s.seed = seed;
        PyScenario(s)
    }
    /// The same scenario with another sample rate [Hz].
    fn with_sample_rate(&self, sample_rate_hz: f64) -> Result<Self> {
        let mut s = self.0.clone();
        s.sample_rate_hz = sample_rate_hz;
        s.validate()?;
        Ok(PyScenario(s))
    }
    /// The duration of the schedule [s].
    #[getter]
    fn duration_s(&self) -> f64 {
        self.0.duration_s()
    }
    /// Output rate [Hz].
    #[getter]
    fn sample_rate_hz(&self) -> f64 {
        self.0.sample_rate_hz
    }
    /// The Monte Carlo seed.
    #[getter]
    fn seed(&self) -> u64 {
        self.0.seed
    }
    /// The trial number.
    #[getter]
    fn trial(&self) -> u64 {
        self.0.trial
    }
    /// The IMU error model.
    #[getter]
    fn imu(&self) -> PyImuErrors {
        PyImuErrors(self.0.imu.clone())
    }
    /// The schedule.
    #[getter]
    fn schedule(&self) -> PySchedule {
        PySchedule(self.0.schedule.clone())
    }
    /// The turntable.
    #[getter]
    fn turntable(&self) -> PyTurntable {
        PyTurntable(self.0.turntable.clone())
    }
});

/// Column buffers of a simulated run.
#[derive(Default)]
struct Columns {
    t: Vec<f64>,
    dt: Vec<f64>,
    dtheta: Vec<f64>,
    dv: Vec<f64>,
    dcm: Vec<f64>,
    rate: Vec<f64>,
    f: Vec<f64>,
    step: Vec<u64>,
    series: Vec<u8>,
    moving: Vec<bool>,
    gyro_bias: Vec<f64>,
    accel_bias: Vec<f64>,
    angle_cmd: Vec<f64>,
    angle_act: Vec<f64>,
}

fn run(sc: &Scenario, max_samples: Option<u64>) -> std::result::Result<Columns, RigError> {
    let sim = Simulator::new(sc)?;
    let n = max_samples.map_or(sim.n_samples(), |m| m.min(sim.n_samples())) as usize;
    let mut c = Columns {
        t: Vec::with_capacity(n),
        dt: Vec::with_capacity(n),
        dtheta: Vec::with_capacity(3 * n),
        dv: Vec::with_capacity(3 * n),
        dcm: Vec::with_capacity(9 * n),
        ..Default::default()
    };
    for (s, tr) in sim.take(n) {
        c.t.push(s.t_s);
        c.dt.push(s.dt_s);
        c.dtheta.extend(s.dtheta_rad.iter());
        c.dv.extend(s.dv_m_s.iter());
        c.dcm.extend(rows3(&tr.attitude.dcm()));
        c.rate.extend(tr.rate_s.iter());
        c.f.extend(tr.specific_force_s.iter());
        c.step.push(tr.step_index as u64);
        c.series.push(tr.series.get());
        c.moving.push(tr.moving);
        c.gyro_bias.extend(tr.gyro_bias_rad_s.iter());
        c.accel_bias.extend(tr.accel_bias_m_s2.iter());
        c.angle_cmd.extend(tr.table_angle_commanded_rad.iter());
        c.angle_act.extend(tr.table_angle_actual_rad.iter());
    }
    Ok(c)
}

/// Runs the simulator over the whole scenario (or its first `max_samples` samples) in Rust with
/// the GIL released, and returns numpy arrays: no per-sample Python overhead.
///
/// Args:
///     scenario: the Scenario.
///     max_samples: stop after this many samples; the whole schedule when None.
///
/// Returns:
///     dict with the IMU output — ``t_s`` (N,) end of each sample interval [s], ``dt_s`` (N,)
///     [s], ``dtheta_rad`` (N, 3) angle increments and ``dv_m_s`` (N, 3) velocity increments in
///     sensor axes — and the truth: ``dcm`` (N, 3, 3) the attitude C (ONHE → sensor) at t_s,
///     ``rate_s`` (N, 3) [rad/s] and ``specific_force_s`` (N, 3) [m/s²] in sensor axes,
///     ``step_index`` (N,) uint64, ``series`` (N,) uint8, ``moving`` (N,) bool,
///     ``gyro_bias_rad_s`` (N, 3), ``accel_bias_m_s2`` (N, 3), ``table_angle_commanded_rad``
///     and ``table_angle_actual_rad`` (N, 3) per platform axis X, Y, Z.
///
/// Raises:
///     ConfigError, NonFiniteError, NotRotationError: an invalid scenario.
#[pyfunction]
#[pyo3(signature = (scenario, max_samples = None))]
pub fn simulate<'py>(
    py: Python<'py>,
    scenario: &PyScenario,
    max_samples: Option<u64>,
) -> Result<Bound<'py, PyDict>> {
    let sc = scenario.0.clone();
    let c = py.detach(move || run(&sc, max_samples))?;
    let n = c.t.len();
    let d = PyDict::new(py);
    d.set_item("t_s", out(py, c.t, &[n])?)?;
    d.set_item("dt_s", out(py, c.dt, &[n])?)?;
    d.set_item("dtheta_rad", out(py, c.dtheta, &[n, 3])?)?;
    d.set_item("dv_m_s", out(py, c.dv, &[n, 3])?)?;
    d.set_item("dcm", out(py, c.dcm, &[n, 3, 3])?)?;
    d.set_item("rate_s", out(py, c.rate, &[n, 3])?)?;
    d.set_item("specific_force_s", out(py, c.f, &[n, 3])?)?;
    d.set_item("step_index", PyArray1::from_vec(py, c.step))?;
    d.set_item("series", PyArray1::from_vec(py, c.series))?;
    d.set_item("moving", PyArray1::from_vec(py, c.moving))?;
    d.set_item("gyro_bias_rad_s", out(py, c.gyro_bias, &[n, 3])?)?;
    d.set_item("accel_bias_m_s2", out(py, c.accel_bias, &[n, 3])?)?;
    d.set_item("table_angle_commanded_rad", out(py, c.angle_cmd, &[n, 3])?)?;
    d.set_item("table_angle_actual_rad", out(py, c.angle_act, &[n, 3])?)?;
    Ok(d)
}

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
