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
    /// The same scenario as Monte Carlo trial `trial` (an int in 0..=2**64 - 1).
    fn with_trial(&self, trial: &Bound<'_, PyAny>) -> Result<Self> {
        let trial = crate::args::int_in(trial, "trial", 0, u64::MAX)?;
        Ok(PyScenario(self.0.with_trial(trial)))
    }
    /// The same scenario with another seed (an int in 0..=2**64 - 1).
    fn with_seed(&self, seed: &Bound<'_, PyAny>) -> Result<Self> {
        let mut s = self.0.clone();
        s.seed = crate::args::int_in(seed, "seed", 0, u64::MAX)?;
        Ok(PyScenario(s))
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

/// The default sample budget of `simulate`: 1e7 samples (27.8 h at 100 Hz), about 3 GB of
/// columns at 314 bytes a sample.
pub const DEFAULT_SAMPLE_BUDGET: u64 = 10_000_000;

/// Bytes of the columns per sample (t, dt, 3 + 3 increments, 9 DCM, 3 + 3 truth, step, series,
/// moving, 3 + 3 biases, 3 + 3 table angles).
const BYTES_PER_SAMPLE: u64 = 8 * (2 + 6 + 9 + 6 + 1 + 6 + 6) + 2;

/// A column of `n` elements, or the error of an allocation the machine refuses.
fn column<T>(n: usize) -> std::result::Result<Vec<T>, std::collections::TryReserveError> {
    let mut v = Vec::new();
    v.try_reserve_exact(n)?;
    Ok(v)
}

/// What can stop a run: the scenario, or the memory for its columns.
enum RunError {
    Rig(RigError),
    Memory { samples: u64 },
}

impl From<RigError> for RunError {
    fn from(e: RigError) -> Self {
        RunError::Rig(e)
    }
}

impl From<RunError> for crate::errors::Error {
    fn from(e: RunError) -> Self {
        match e {
            RunError::Rig(r) => r.into(),
            RunError::Memory { samples } => crate::errors::limit(format!(
                "simulate: cannot allocate the columns of {samples} samples ({:.1} GB); \
                 pass max_samples to simulate fewer",
                samples as f64 * BYTES_PER_SAMPLE as f64 / 1e9
            )),
        }
    }
}

fn run(
    sc: &Scenario,
    max_samples: Option<u64>,
    budget: u64,
) -> std::result::Result<Columns, RunError> {
    // The budget applies to what is returned: the first max_samples samples of a run too
    // long for the budget are fine.
    let sim = match Simulator::with_max_samples(sc, budget) {
        Err(RigError::TooManySamples { .. }) if max_samples.is_some_and(|m| m <= budget) => {
            Simulator::with_max_samples(sc, u64::MAX)?
        }
        other => other?,
    };
    let n64 = max_samples.map_or(sim.n_samples(), |m| m.min(sim.n_samples()));
    let n = n64 as usize;
    let mem = |_| RunError::Memory { samples: n64 };
    let mut c = Columns {
        t: column(n).map_err(mem)?,
        dt: column(n).map_err(mem)?,
        dtheta: column(n.saturating_mul(3)).map_err(mem)?,
        dv: column(n.saturating_mul(3)).map_err(mem)?,
        dcm: column(n.saturating_mul(9)).map_err(mem)?,
        rate: column(n.saturating_mul(3)).map_err(mem)?,
        f: column(n.saturating_mul(3)).map_err(mem)?,
        step: column(n).map_err(mem)?,
        series: column(n).map_err(mem)?,
        moving: column(n).map_err(mem)?,
        gyro_bias: column(n.saturating_mul(3)).map_err(mem)?,
        accel_bias: column(n.saturating_mul(3)).map_err(mem)?,
        angle_cmd: column(n.saturating_mul(3)).map_err(mem)?,
        angle_act: column(n.saturating_mul(3)).map_err(mem)?,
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
///     max_samples: stop after this many samples (an int ≥ 0); the whole schedule when None.
///     sample_budget: the most samples one call returns (default 10_000_000, about 3 GB of
///         arrays): a longer run is refused before it starts, with a LimitError. Raise it for
///         a long run that fits in memory.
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
///     ConfigError, NonFiniteError, NotRotationError: an invalid scenario (every field is
///         checked against a physical range), max_samples or sample_budget not an int ≥ 0.
///     LimitError: more samples than sample_budget, or more than the memory can hold.
#[pyfunction]
#[pyo3(signature = (scenario, max_samples = None, *, sample_budget = None))]
pub fn simulate<'py>(
    py: Python<'py>,
    scenario: &PyScenario,
    max_samples: Option<&Bound<'py, PyAny>>,
    sample_budget: Option<&Bound<'py, PyAny>>,
) -> Result<Bound<'py, PyDict>> {
    let max_samples = crate::args::opt_int_in(max_samples, "max_samples", 0, u64::MAX)?;
    let budget = crate::args::opt_int_in(sample_budget, "sample_budget", 0, u64::MAX)?
        .unwrap_or(DEFAULT_SAMPLE_BUDGET);
    let sc = scenario.0.clone();
    let c = py.detach(move || run(&sc, max_samples, budget))?;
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
