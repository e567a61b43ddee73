//! `sins_rig::sim`: scenarios and the simulator.

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyType};

use super::{dumps, loads, to_json};
use crate::errors::{json_err, Result};
use numpy::PyArray1;
use sins_core::procedure::ProcedureConfig;
use sins_rig::imu::ImuErrors;
use sins_rig::schedule::PaperSchedule;
use sins_rig::sim::{Scenario, Simulator};
use sins_rig::RigError;

use super::{PyImuErrors, PyPaperSchedule, PySchedule, PyTurntable};
use crate::array::{out, rows3};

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
