//! Monte Carlo of a scenario **with noise**: the procedure against the truth, per parameter
//! and for heading, pitch and roll — RMS error, mean reported σ, mean Cramér–Rao bound — beside
//! the two-vector method on the last position. What `sins mc` prints and
//! `sins_py.monte_carlo_scenario` returns (schema `sins.mc/1`, `docs/schemas/`).
//!
//! Trials are readings-level by default: the dwell means and the measured turns with the noise
//! drawn from the exact laws of the sample path ([`sins_rig::sim::level_noise`]); or sample
//! level: the simulator's samples through the filters ([`sins_core::pipeline`]).
//!
//! The truth of a bias is its **constant (turn-on) part**: the Gauss–Markov and random-walk
//! terms are noise around it, as the joint estimator models them.
//!
//! # Examples
//!
//! Four readings-level trials of a short paper schedule with a navigation-grade IMU; the report
//! is the same on every run (bit for bit, whatever the threads):
//!
//! ```
//! use sins_lab::scenario_mc::{scenario_monte_carlo, McError, McMode};
//! use sins_core::procedure::ProcedureConfig;
//! use sins_rig::prelude::*;
//!
//! let sc = Scenario::paper(ImuErrors::navigation_grade(), PaperSchedule { dwell_s: 10.0, ..Default::default() });
//! let cfg = sc.procedure_config(ProcedureConfig::default())?;
//! let report = scenario_monte_carlo(&sc, &cfg, 4, McMode::Readings, &|_| {})?;
//! assert_eq!((report.schema, report.trials, report.model), ("sins.mc/1", 4, "joint"));
//! let names: Vec<&str> = report.attitude.iter().map(|q| q.name.as_str()).collect();
//! assert_eq!(names, ["heading", "pitch", "roll"]);
//! assert!(report.attitude.iter().all(|q| q.unit == "arcmin" && q.rms.is_finite()));
//! assert!(report.parameters.iter().any(|q| q.name == "gyro_bias_x"));
//! assert_eq!(scenario_monte_carlo(&sc, &cfg, 4, McMode::Readings, &|_| {})?, report);
//! assert!(matches!(
//!     scenario_monte_carlo(&sc, &cfg, 0, McMode::Readings, &|_| {}),
//!     Err(McError::NoTrials)
//! ));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::fmt;

use rayon::prelude::*;
use serde::Serialize;
use sins_core::attitude::{wrap_pi, Attitude, Euler};
use sins_core::frame::LocalFrame;
use sins_core::pipeline::{calibrate_with_table, PipelineConfig, PipelineError, TableState};
use sins_core::procedure::{Calibration, Estimate, Procedure, ProcedureConfig, ProcedureError};
use sins_core::units::{ARCMIN, DEG_PER_HOUR, G0, MICRO_G};
use sins_rig::imu::ImuErrors;
use sins_rig::sim::level::LevelError;
use sins_rig::sim::level_noise::for_each_noisy_reading;
use sins_rig::sim::{for_each_dwell, Scenario, Simulator};
use sins_rig::RigError;

/// How the trials get their readings.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum McMode {
    /// Dwell means and measured turns with the noise drawn from its exact laws (fast).
    #[default]
    Readings,
    /// The simulator's samples through the filters (the whole path).
    Samples,
}

impl McMode {
    /// `"readings"`, `"samples"`.
    pub fn as_str(self) -> &'static str {
        match self {
            McMode::Readings => "readings",
            McMode::Samples => "samples",
        }
    }
}

/// What went wrong in a scenario Monte Carlo.
#[derive(Debug)]
#[non_exhaustive]
pub enum McError {
    /// The scenario is invalid.
    Rig(RigError),
    /// The readings-level model failed.
    Level(LevelError),
    /// The sample path failed.
    Pipeline(PipelineError),
    /// The procedure failed (configuration, or a trial's solve).
    Procedure(ProcedureError),
    /// Zero trials were asked for.
    NoTrials,
}

impl fmt::Display for McError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            McError::Rig(e) => write!(f, "{e}"),
            McError::Level(e) => write!(f, "{e}"),
            McError::Pipeline(e) => write!(f, "{e}"),
            McError::Procedure(e) => write!(f, "{e}"),
            McError::NoTrials => write!(f, "the Monte Carlo needs at least one trial"),
        }
    }
}

impl std::error::Error for McError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            McError::Rig(e) => Some(e),
            McError::Level(e) => Some(e),
            McError::Pipeline(e) => Some(e),
            McError::Procedure(e) => Some(e),
            McError::NoTrials => None,
        }
    }
}

impl From<RigError> for McError {
    fn from(e: RigError) -> Self {
        McError::Rig(e)
    }
}
impl From<LevelError> for McError {
    fn from(e: LevelError) -> Self {
        McError::Level(e)
    }
}
impl From<PipelineError> for McError {
    fn from(e: PipelineError) -> Self {
        McError::Pipeline(e)
    }
}
impl From<ProcedureError> for McError {
    fn from(e: ProcedureError) -> Self {
        McError::Procedure(e)
    }
}

/// The statistics of one quantity over the trials, in the unit it names.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct QuantityStats {
    /// The quantity (`"heading"`, `"gyro_bias_x"`, …).
    pub name: String,
    /// The unit of the numbers (`"arcmin"`, `"deg/h"`, `"ug"`, `"ppm"`, `"urad"`, `"deg/h/g"`).
    pub unit: &'static str,
    /// RMS of estimate − truth (an unobservable parameter counts as not corrected: its error
    /// is −truth).
    pub rms: f64,
    /// Mean of the reported 1σ.
    pub mean_sigma: f64,
    /// Mean of the Cramér–Rao bound of the data model.
    pub mean_crlb: f64,
    /// Share of the trials in which the procedure reported it observable (1 for attitude).
    pub observable_share: f64,
}

/// The result of [`scenario_monte_carlo`] (`sins.mc/1`).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct McReport {
    /// `"sins.mc/1"`.
    pub schema: &'static str,
    /// Trials run.
    pub trials: u64,
    /// The scenario's seed.
    pub seed: u64,
    /// How the trials got their readings.
    pub mode: McMode,
    /// The observation model.
    pub model: &'static str,
    /// `"commanded"` or `"measured"`.
    pub turns: &'static str,
    /// What the truth of a bias is: `"constant"` (the turn-on part).
    pub bias_truth: &'static str,
    /// Heading, pitch and roll at the last position.
    pub attitude: Vec<QuantityStats>,
    /// The two-vector method on the uncorrected readings of the last position: RMS of
    /// heading, pitch and roll \[arcmin\].
    pub two_vector_rms_arcmin: [f64; 3],
    /// Every sensor parameter the model estimates.
    pub parameters: Vec<QuantityStats>,
}

/// Running sums of one quantity.
#[derive(Debug, Clone, Copy, Default)]
struct Acc {
    e2: f64,
    sigma: f64,
    crlb: f64,
    observable: f64,
}

impl Acc {
    fn add(&mut self, err: f64, sigma: f64, crlb: f64, observable: bool) {
        self.e2 += err * err;
        self.sigma += sigma;
        self.crlb += crlb;
        self.observable += f64::from(u8::from(observable));
    }
    fn merge(&mut self, o: &Acc) {
        self.e2 += o.e2;
        self.sigma += o.sigma;
        self.crlb += o.crlb;
        self.observable += o.observable;
    }
}

/// The parameters of the report: name, unit, SI per unit.
const PARAMS: usize = 33;

fn param_meta() -> [(String, &'static str, f64); PARAMS] {
    let ax = ["x", "y", "z"];
    let off = ["xy", "xz", "yx", "yz", "zx", "zy"];
    let mut v: Vec<(String, &'static str, f64)> = Vec::with_capacity(PARAMS);
    for a in ax {
        v.push((format!("gyro_bias_{a}"), "deg/h", DEG_PER_HOUR));
    }
    for a in ax {
        v.push((format!("accel_bias_{a}"), "ug", MICRO_G));
    }
    for a in ax {
        v.push((format!("accel_scale_{a}"), "ppm", 1e-6));
    }
    for a in ax {
        v.push((format!("gyro_scale_{a}"), "ppm", 1e-6));
    }
    for o in off {
        v.push((format!("gyro_misalignment_{o}"), "urad", 1e-6));
    }
    for o in off {
        v.push((format!("accel_misalignment_{o}"), "urad", 1e-6));
    }
    for a in ax {
        for b in ax {
            v.push((
                format!("gyro_g_sensitivity_{a}{b}"),
                "deg/h/g",
                DEG_PER_HOUR / G0,
            ));
        }
    }
    let mut it = v.into_iter();
    std::array::from_fn(|_| it.next().unwrap_or_default())
}

const OFF: [(usize, usize); 6] = [(0, 1), (0, 2), (1, 0), (1, 2), (2, 0), (2, 1)];

/// (estimate, truth, bound) of every parameter, in [`param_meta`] order.
fn param_values(cal: &Calibration, imu: &ImuErrors) -> [(Estimate, f64, f64); PARAMS] {
    let b = cal.crlb;
    let bound = |f: &dyn Fn(&sins_core::procedure::Bound) -> f64| b.as_ref().map_or(f64::NAN, f);
    let mut v = Vec::with_capacity(PARAMS);
    for j in 0..3 {
        v.push((
            cal.gyro_bias_rad_s[j],
            imu.gyro.bias[j],
            bound(&|b| b.gyro_bias_rad_s[j]),
        ));
    }
    for j in 0..3 {
        v.push((
            cal.accel_bias_m_s2[j],
            imu.accel.bias[j],
            bound(&|b| b.accel_bias_m_s2[j]),
        ));
    }
    for j in 0..3 {
        v.push((
            cal.accel_scale[j],
            imu.accel.scale_factor[j],
            bound(&|b| b.accel_scale[j]),
        ));
    }
    for j in 0..3 {
        v.push((
            cal.gyro_scale[j],
            imu.gyro.scale_factor[j],
            bound(&|b| b.gyro_scale[j]),
        ));
    }
    for (k, (i, j)) in OFF.iter().enumerate() {
        v.push((
            cal.gyro_misalignment_rad[k],
            imu.gyro.misalignment_rad[(*i, *j)],
            bound(&|b| b.gyro_misalignment_rad[k]),
        ));
    }
    for (k, (i, j)) in OFF.iter().enumerate() {
        v.push((
            cal.accel_misalignment_rad[k],
            imu.accel.misalignment_rad[(*i, *j)],
            bound(&|b| b.accel_misalignment_rad[k]),
        ));
    }
    for k in 0..9 {
        v.push((
            cal.gyro_g_sensitivity[k],
            imu.gyro_g_sensitivity_rad_s_per_m_s2[(k / 3, k % 3)],
            bound(&|b| b.gyro_g_sensitivity[k]),
        ));
    }
    let mut it = v.into_iter();
    std::array::from_fn(|_| {
        it.next()
            .unwrap_or((Estimate::NOT_ESTIMATED, 0.0, f64::NAN))
    })
}

/// The sums of a set of trials.
#[derive(Debug, Clone, Copy)]
struct Sums {
    n: u64,
    att: [Acc; 3],
    tv: [f64; 3],
    params: [Acc; PARAMS],
    estimated: [bool; PARAMS],
}

impl Default for Sums {
    fn default() -> Self {
        Sums {
            n: 0,
            att: [Acc::default(); 3],
            tv: [0.0; 3],
            params: [Acc::default(); PARAMS],
            estimated: [false; PARAMS],
        }
    }
}

impl Sums {
    fn merge(mut self, o: Sums) -> Sums {
        self.n += o.n;
        for i in 0..3 {
            self.att[i].merge(&o.att[i]);
            self.tv[i] += o.tv[i];
        }
        for i in 0..PARAMS {
            self.params[i].merge(&o.params[i]);
            self.estimated[i] |= o.estimated[i];
        }
        self
    }

    fn add(&mut self, cal: &Calibration, imu: &ImuErrors, truth: &Euler) {
        self.n += 1;
        let est = [
            cal.euler.heading_rad,
            cal.euler.pitch_rad,
            cal.euler.roll_rad,
        ];
        let tru = [truth.heading_rad, truth.pitch_rad, truth.roll_rad];
        let sig = cal.predicted_error_std.to_vector();
        let crlb = cal
            .crlb
            .map_or(Euler::new(f64::NAN, f64::NAN, f64::NAN), |b| b.euler_std)
            .to_vector();
        let tv = cal.two_vector_attitude.euler().to_vector();
        for i in 0..3 {
            self.att[i].add(wrap_pi(est[i] - tru[i]), sig[i], crlb[i], true);
            let e = wrap_pi(tv[i] - tru[i]);
            self.tv[i] += e * e;
        }
        for (i, (e, t, b)) in param_values(cal, imu).into_iter().enumerate() {
            let estimated = e.observable || e.std_dev > 0.0;
            self.estimated[i] |= estimated;
            self.params[i].add(e.value.unwrap_or(0.0) - t, e.std_dev, b, e.observable);
        }
    }
}

/// One trial: the calibration, the realised IMU and the true attitude at the last position.
fn trial(
    sc: &Scenario,
    cfg: &ProcedureConfig,
    mode: McMode,
    k: u64,
    proc: &mut Procedure,
) -> Result<(Calibration, ImuErrors, Euler), McError> {
    let t = sc.with_trial(k);
    let (cal, imu, last) = match mode {
        McMode::Readings => {
            proc.reset();
            let truth = for_each_noisy_reading(&t, |r| {
                proc.feed_with_turn(r.tag, &r.reading, r.turn.as_ref())?;
                Ok(())
            })?;
            (proc.finish()?, truth.imu, truth.last_attitude)
        }
        McMode::Samples => {
            let sim = Simulator::new(&t)?;
            let imu = sim.imu().clone();
            let cal = calibrate_with_table(
                sim.map(|(s, tr)| (s, TableState::from(&tr))),
                &t.schedule.position_tags(),
                &PipelineConfig::new(*cfg),
            )?;
            let last =
                last_position_attitude(&t)?.map_or_else(nalgebra::Matrix3::identity, |a| a.dcm());
            (cal, imu, last)
        }
    };
    let truth = Attitude::from_dcm_unchecked(LocalFrame::Onhe, last)
        .in_frame(cfg.output_frame)
        .euler();
    Ok((cal, imu, truth))
}

/// The true attitude at the last position of the procedure in the scenario's schedule (its
/// last dwell with a position tag); `None` when the schedule has none.
pub fn last_position_attitude(sc: &Scenario) -> Result<Option<Attitude>, RigError> {
    let tags = sc.schedule.position_tags();
    let mut last = None;
    for_each_dwell(sc, |d| -> Result<(), RigError> {
        if tags.get(d.step_index).copied().flatten().is_some() {
            last = Some(d.attitude);
        }
        Ok(())
    })?;
    Ok(last)
}

/// Runs `trials` trials of the scenario (trial k is `sc.with_trial(k)`) with the procedure
/// configured by `cfg` (see [`Scenario::procedure_config`]) on the current rayon pool;
/// `progress(done)` is called as trials finish (from any thread).
pub fn scenario_monte_carlo(
    sc: &Scenario,
    cfg: &ProcedureConfig,
    trials: u64,
    mode: McMode,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<McReport, McError> {
    if trials == 0 {
        return Err(McError::NoTrials);
    }
    sc.validate()?;
    cfg.validate()?;
    let done = std::sync::atomic::AtomicU64::new(0);
    // Fixed chunks of trials summed in trial order, the chunks merged in order: the report is
    // the same bit for bit whatever the number of threads and however rayon schedules them.
    const CHUNK: u64 = 64;
    let chunks = trials.div_ceil(CHUNK);
    let partial = (0..chunks)
        .into_par_iter()
        .map(|c| -> Result<Sums, McError> {
            let mut p = Procedure::new(*cfg)?;
            let mut s = Sums::default();
            for k in c * CHUNK..((c + 1) * CHUNK).min(trials) {
                let (cal, imu, truth) = trial(sc, cfg, mode, k, &mut p)?;
                s.add(&cal, &imu, &truth);
                let d = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                progress(d);
            }
            Ok(s)
        })
        .collect::<Result<Vec<Sums>, McError>>()?;
    let sums = partial.into_iter().fold(Sums::default(), |a, b| a.merge(b));
    let n = sums.n.max(1) as f64;
    let stats = |name: String, unit: &'static str, per: f64, a: &Acc| QuantityStats {
        name,
        unit,
        rms: (a.e2 / n).sqrt() / per,
        mean_sigma: a.sigma / n / per,
        mean_crlb: a.crlb / n / per,
        observable_share: a.observable / n,
    };
    let attitude = ["heading", "pitch", "roll"]
        .iter()
        .zip(&sums.att)
        .map(|(nm, a)| stats((*nm).into(), "arcmin", ARCMIN, a))
        .collect();
    let parameters = param_meta()
        .into_iter()
        .zip(sums.params.iter().zip(sums.estimated))
        .filter(|(_, (_, est))| *est)
        .map(|((name, unit, per), (a, _))| stats(name, unit, per, a))
        .collect();
    Ok(McReport {
        schema: "sins.mc/1",
        trials,
        seed: sc.seed,
        mode,
        model: cfg.model.as_str(),
        turns: cfg.turns.as_str(),
        bias_truth: "constant",
        attitude,
        two_vector_rms_arcmin: sums.tv.map(|e| (e / n).sqrt() / ARCMIN),
        parameters,
    })
}
