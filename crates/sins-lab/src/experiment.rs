//! The paper's experiment (method.md §5) on the simulated rig: two-vector method against the
//! proposed method, for every turntable-error model and both observation models.
//!
//! Every run goes through the whole data path: the paper's schedule → the simulator's samples →
//! the averaging filters and the turn integration → the procedure (`sins_core::pipeline`). The
//! readings-level mode ([`Mode::Readings`]) skips the samples and gives the same numbers
//! (tested), for large Monte Carlo runs.
//!
//! Conditions (the paper's): φ = 60°, Q = E3, gyro biases ±0.01 deg/h, accelerometer biases
//! ±2·10⁻⁴ g, scale-factor errors ±10⁻⁵, turn errors within ±0.1 mrad, no noise. What the paper
//! leaves open is decided as follows and reported:
//! - *worst case*: the largest error over all 2⁹ sign combinations of the nine sensor errors,
//!   with the turntable errors at a fixed pattern at their bound (per turn: +e every turn;
//!   encoder: alternately +e and −e at the stops; systematic: every π/8 turn long by e);
//! - *Monte Carlo*: each sensor error uniform within its bound, each turn (per-turn model),
//!   stop (encoder) or the scale (systematic) uniform within its bound; the RMS over trials.
//!
//! # Examples
//!
//! One readings-level trial on a perfect table (no noise): the paper model finds the azimuth
//! better than the two-vector method, and the consistent model, which keeps the terms the
//! paper drops, recovers the attitude and the biases to rounding:
//!
//! ```
//! use sins_lab::experiment::{run_methods, trial_scenario, Method, Mode, PaperConditions, TableErrorModel};
//!
//! let c = PaperConditions { mode: Mode::Readings, ..Default::default() };
//! c.validate().unwrap();
//! let (sc, sensors) = trial_scenario(&c, TableErrorModel::None, 0);
//! let (errors, samples) = run_methods(&c, &sc, &sensors)?; // in Method::ALL order
//! assert_eq!(samples, 0); // readings level
//! assert_eq!(Method::ALL[..2], [Method::TwoVector, Method::Paper]);
//! let (two_vector, paper, consistent) = (errors[0], errors[1], errors[2]);
//! assert!(two_vector.gyro_bias_deg_h.is_none()); // it calibrates nothing
//! assert!(paper.azimuth_arcmin < two_vector.azimuth_arcmin);
//! assert!(consistent.azimuth_arcmin < 1e-9 && consistent.vertical_arcmin < 1e-9);
//! assert!(consistent.gyro_bias_deg_h.unwrap() < 1e-12);
//! # Ok::<(), sins_lab::experiment::ExperimentError>(())
//! ```

use std::f64::consts::PI;
use std::fmt;

use rand::Rng;
use serde::Serialize;
use sins_core::attitude::Attitude;
use sins_core::pipeline::{calibrate_with_table, PipelineConfig, PipelineError, TableState};
use sins_core::procedure::batch::{BatchCalibration, PaperBatch};
use sins_core::procedure::{Calibration, ObservationModel, Procedure, ProcedureConfig, TurnSource};
use sins_core::units::{ARCMIN, DEG, DEG_PER_HOUR, G0, MRAD};
use sins_rig::imu::ImuErrors;
use sins_rig::schedule::{PaperSchedule, Schedule, Step};
use sins_rig::sim::{
    for_each_dwell, for_each_level_mean, readings_level, trial_rng, LevelError, LevelReading,
    RngStream, Scenario, Simulator, SiteConfig,
};
use sins_rig::turntable::{Turntable, TurntableErrors};
use sins_rig::RigError;

use crate::montecarlo::{paper_trials_observed, run_trials};

/// A condition of the experiment out of its range ([`PaperConditions::validate`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConditionsError {
    /// The field (`"latitude_deg"`, `"dwell_s"`, …).
    pub what: &'static str,
    /// Its value.
    pub value: f64,
    /// What it must be.
    pub expected: &'static str,
}

impl fmt::Display for ConditionsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: expected {}, got {}",
            self.what,
            self.expected,
            sins_core::error::Num(self.value)
        )
    }
}

impl std::error::Error for ConditionsError {}

/// What stopped the experiment.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum ExperimentError {
    /// The conditions are out of range.
    Conditions(ConditionsError),
    /// A scenario of the experiment is invalid.
    Rig(RigError),
    /// The data path or the procedure failed.
    Pipeline(PipelineError),
    /// The schedule has no dwell, so there is no attitude to compare with.
    NoDwell,
    /// The readings-level model failed otherwise.
    Level(LevelError),
}

impl fmt::Display for ExperimentError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ExperimentError::Conditions(e) => write!(f, "{e}"),
            ExperimentError::Rig(e) => write!(f, "{e}"),
            ExperimentError::Pipeline(e) => write!(f, "{e}"),
            ExperimentError::NoDwell => write!(f, "the schedule has no dwell"),
            ExperimentError::Level(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for ExperimentError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            ExperimentError::Conditions(e) => Some(e),
            ExperimentError::Rig(e) => Some(e),
            ExperimentError::Pipeline(e) => Some(e),
            ExperimentError::NoDwell => None,
            ExperimentError::Level(e) => Some(e),
        }
    }
}

impl From<ConditionsError> for ExperimentError {
    fn from(e: ConditionsError) -> Self {
        ExperimentError::Conditions(e)
    }
}

impl From<RigError> for ExperimentError {
    fn from(e: RigError) -> Self {
        ExperimentError::Rig(e)
    }
}

impl From<PipelineError> for ExperimentError {
    fn from(e: PipelineError) -> Self {
        ExperimentError::Pipeline(e)
    }
}

impl From<sins_core::procedure::ProcedureError> for ExperimentError {
    fn from(e: sins_core::procedure::ProcedureError) -> Self {
        ExperimentError::Pipeline(PipelineError::Procedure(e))
    }
}

impl From<LevelError> for ExperimentError {
    fn from(e: LevelError) -> Self {
        match e {
            LevelError::Rig(e) => ExperimentError::Rig(e),
            LevelError::Pipeline(e) => ExperimentError::Pipeline(e),
            other => ExperimentError::Level(other),
        }
    }
}

/// How a run gets its readings.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// Simulated samples through the filters (the whole path).
    Samples,
    /// Exact mean readings of every dwell (fast).
    Readings,
}

/// The conditions of the experiment. `Default` is the paper's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PaperConditions {
    /// Latitude \[deg\].
    pub latitude_deg: f64,
    /// Bound of the gyro biases \[deg/h\].
    pub gyro_bias_deg_h: f64,
    /// Bound of the accelerometer biases \[g\].
    pub accel_bias_g: f64,
    /// Bound of the accelerometer scale-factor errors \[1\].
    pub accel_scale: f64,
    /// Bound of the turntable's angle errors \[mrad\].
    pub turn_error_mrad: f64,
    /// Dwell at every position \[s\] (no noise: the length only sets the number of samples).
    pub dwell_s: f64,
    /// Sample rate \[Hz\].
    pub sample_rate_hz: f64,
    /// Monte Carlo trials per turntable-error model.
    pub monte_carlo_trials: usize,
    /// Seed of the Monte Carlo draws.
    pub seed: u64,
    /// Samples or readings.
    pub mode: Mode,
}

/// The longest dwell of the experiment \[s\]: an hour at every position.
pub const MAX_DWELL_S: f64 = 3600.0;

/// The sample budget of one run in samples mode (its samples are kept for the four methods,
/// about 80 bytes each: 0.8 GB at most per worker).
pub const MAX_RUN_SAMPLES: u64 = 10_000_000;

impl PaperConditions {
    /// Checks the conditions once, for every caller (`sins paper`, the Python bindings,
    /// [`run`]): latitude within ±89°, error bounds finite and ≥ 0, dwell and sample rate
    /// finite and > 0, the dwell at most [`MAX_DWELL_S`], the rate at most
    /// [`sins_rig::sim::MAX_SAMPLE_RATE_HZ`]. (A samples-mode run is also held to
    /// [`MAX_RUN_SAMPLES`].)
    pub fn validate(&self) -> Result<(), ConditionsError> {
        let bad = |what, value, expected| {
            Err(ConditionsError {
                what,
                value,
                expected,
            })
        };
        if !(self.latitude_deg.is_finite() && self.latitude_deg.abs() < 89.0) {
            return bad("latitude_deg", self.latitude_deg, "a value within ±89°");
        }
        for (what, v) in [
            ("gyro_bias_deg_h", self.gyro_bias_deg_h),
            ("accel_bias_g", self.accel_bias_g),
            ("accel_scale", self.accel_scale),
            ("turn_error_mrad", self.turn_error_mrad),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(what, v, "a finite bound >= 0");
            }
        }
        for (what, v) in [
            ("dwell_s", self.dwell_s),
            ("sample_rate_hz", self.sample_rate_hz),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(what, v, "a finite value > 0");
            }
        }
        if self.dwell_s > MAX_DWELL_S {
            return bad("dwell_s", self.dwell_s, "at most 3600 s");
        }
        if self.sample_rate_hz > sins_rig::sim::MAX_SAMPLE_RATE_HZ {
            return bad("sample_rate_hz", self.sample_rate_hz, "at most 1e5 Hz");
        }
        Ok(())
    }
}

impl Default for PaperConditions {
    fn default() -> Self {
        PaperConditions {
            latitude_deg: 60.0,
            gyro_bias_deg_h: 0.01,
            accel_bias_g: 2e-4,
            accel_scale: 1e-5,
            turn_error_mrad: 0.1,
            dwell_s: 10.0,
            sample_rate_hz: 100.0,
            monte_carlo_trials: 100,
            seed: 2018,
            mode: Mode::Samples,
        }
    }
}

/// How the turntable's angle errors behave (method.md §6: "±0.1 mrad" does not say).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TableErrorModel {
    /// A perfect table.
    None,
    /// An error of every turn, accumulating.
    PerTurn,
    /// An absolute (encoder) error of every stop, not accumulating.
    Encoder,
    /// A systematic angle-scale error.
    Systematic,
}

impl TableErrorModel {
    /// All four.
    pub const ALL: [TableErrorModel; 4] = [
        TableErrorModel::None,
        TableErrorModel::PerTurn,
        TableErrorModel::Encoder,
        TableErrorModel::Systematic,
    ];

    /// The position in [`Self::ALL`].
    pub fn index(self) -> usize {
        match self {
            TableErrorModel::None => 0,
            TableErrorModel::PerTurn => 1,
            TableErrorModel::Encoder => 2,
            TableErrorModel::Systematic => 3,
        }
    }

    /// A short name.
    pub fn name(self) -> &'static str {
        match self {
            TableErrorModel::None => "none",
            TableErrorModel::PerTurn => "per-turn",
            TableErrorModel::Encoder => "encoder",
            TableErrorModel::Systematic => "systematic",
        }
    }
}

/// An alignment / calibration method compared.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// The known two-vector method (eq. 1) on the raw readings of the last position.
    TwoVector,
    /// The proposed method, `Paper` observation model (eqs. 7, 13), commanded turns.
    Paper,
    /// The proposed method, physically consistent model, commanded turns.
    Consistent,
    /// The consistent model with the turns measured by the gyros.
    ConsistentGyroTurns,
}

impl Method {
    /// All four.
    pub const ALL: [Method; 4] = [
        Method::TwoVector,
        Method::Paper,
        Method::Consistent,
        Method::ConsistentGyroTurns,
    ];

    /// A short name.
    pub fn name(self) -> &'static str {
        match self {
            Method::TwoVector => "two-vector",
            Method::Paper => "paper model",
            Method::Consistent => "consistent model",
            Method::ConsistentGyroTurns => "consistent + gyro turns",
        }
    }

    pub(crate) fn procedure(self, base: &ProcedureConfig) -> ProcedureConfig {
        match self {
            Method::TwoVector | Method::Paper => ProcedureConfig {
                model: ObservationModel::Paper,
                ..*base
            },
            Method::Consistent => ProcedureConfig {
                model: ObservationModel::Consistent,
                ..*base
            },
            Method::ConsistentGyroTurns => ProcedureConfig {
                model: ObservationModel::Consistent,
                turns: TurnSource::Measured,
                ..*base
            },
        }
    }
}

/// The errors of one run, or their worst case / RMS over runs.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Errors {
    /// Azimuth (heading) error \[arcmin\].
    pub azimuth_arcmin: f64,
    /// Vertical error: the larger of the pitch and roll errors \[arcmin\].
    pub vertical_arcmin: f64,
    /// Largest gyro-bias calibration error over the three axes \[deg/h\] (`None` for the
    /// two-vector method).
    pub gyro_bias_deg_h: Option<f64>,
    /// Largest accelerometer-bias calibration error over the axes orthogonal to the series-2
    /// turn axis (Y, Z) \[g\].
    pub accel_bias_g: Option<f64>,
}

/// One method under one turntable-error model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MethodResult {
    /// The method.
    pub method: Method,
    /// The worst case over the sign combinations.
    pub worst: Errors,
    /// The RMS over the Monte Carlo trials.
    pub rms: Errors,
}

/// All methods under one turntable-error model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TableResult {
    /// The turntable-error model.
    pub table_errors: TableErrorModel,
    /// One entry per method, in [`Method::ALL`] order.
    pub methods: Vec<MethodResult>,
}

/// The report of `sins paper` (JSON schema `sins.paper/1`, see the README).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PaperReport {
    /// `"sins.paper/1"`.
    pub schema: &'static str,
    /// The conditions.
    pub conditions: PaperConditions,
    /// The paper's own figures (§5): two-vector and proposed method.
    pub paper_two_vector: Errors,
    /// The paper's claims for the proposed method.
    pub paper_proposed: Errors,
    /// The results, one per turntable-error model.
    pub results: Vec<TableResult>,
    /// IMU samples simulated and filtered in all (0 in readings mode).
    pub samples_simulated: u64,
}

/// The paper's §5 figures.
pub fn paper_claims() -> (Errors, Errors) {
    (
        Errors {
            azimuth_arcmin: 5.0,
            vertical_arcmin: 1.0,
            gyro_bias_deg_h: None,
            accel_bias_g: None,
        },
        Errors {
            azimuth_arcmin: 0.46,
            vertical_arcmin: 0.6,
            gyro_bias_deg_h: Some(0.0008),
            accel_bias_g: Some(1e-6),
        },
    )
}

/// The sensor errors of one run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorDraw {
    /// Gyro biases \[rad/s\].
    pub gyro_bias_rad_s: [f64; 3],
    /// Accelerometer biases \[m/s²\].
    pub accel_bias_m_s2: [f64; 3],
    /// Accelerometer scale-factor errors \[1\].
    pub accel_scale: [f64; 3],
}

impl SensorDraw {
    /// The corner of the error box given by the bits of `signs` (bit k set: parameter k
    /// positive; k = 0..2 gyro, 3..5 accelerometer bias, 6..8 scale).
    pub fn corner(c: &PaperConditions, signs: u32) -> Self {
        let s = |k: u32| if signs >> k & 1 == 1 { 1.0 } else { -1.0 };
        SensorDraw {
            gyro_bias_rad_s: [0, 1, 2].map(|k| s(k) * c.gyro_bias_deg_h * DEG_PER_HOUR),
            accel_bias_m_s2: [3, 4, 5].map(|k| s(k) * c.accel_bias_g * G0),
            accel_scale: [6, 7, 8].map(|k| s(k) * c.accel_scale),
        }
    }

    /// Uniform within the bounds.
    pub fn uniform<R: Rng>(c: &PaperConditions, rng: &mut R) -> Self {
        let mut u = |b: f64| rng.random_range(-b..=b);
        SensorDraw {
            gyro_bias_rad_s: [(); 3].map(|_| u(c.gyro_bias_deg_h * DEG_PER_HOUR)),
            accel_bias_m_s2: [(); 3].map(|_| u(c.accel_bias_g * G0)),
            accel_scale: [(); 3].map(|_| u(c.accel_scale)),
        }
    }

    fn imu(&self) -> ImuErrors {
        let mut e = ImuErrors::default();
        e.gyro.bias = self.gyro_bias_rad_s.into();
        e.accel.bias = self.accel_bias_m_s2.into();
        e.accel.scale_factor = self.accel_scale.into();
        e
    }
}

/// The turntable errors of a run: a worst-case pattern (`rng = None`) or a random draw.
fn table_errors<R: Rng>(
    c: &PaperConditions,
    model: TableErrorModel,
    steps: &[Step],
    rng: Option<&mut R>,
) -> TurntableErrors {
    let e = c.turn_error_mrad * MRAD;
    let mut rng = rng;
    let mut draw = |k: usize| match rng.as_deref_mut() {
        Some(r) => r.random_range(-e..=e),
        None => {
            if model == TableErrorModel::Encoder && k % 2 == 1 {
                -e
            } else {
                e
            }
        }
    };
    match model {
        TableErrorModel::None => TurntableErrors::default(),
        TableErrorModel::Systematic => TurntableErrors {
            scale_error: draw(0) / (PI / 8.0),
            ..Default::default()
        },
        TableErrorModel::PerTurn => {
            let n = steps.iter().filter(|s| !s.is_dwell()).count();
            TurntableErrors::fixed((0..n).map(&mut draw).collect())
        }
        TableErrorModel::Encoder => {
            // The error of every stop, per axis; a turn's error is the difference of the
            // absolute errors of its end and its start.
            let mut at = [0.0f64; 3];
            let mut k = 0;
            let mut turns = Vec::new();
            for s in steps {
                if let Step::Turn { axis, .. } = *s {
                    let p = draw(k);
                    k += 1;
                    turns.push(p - at[axis.index()]);
                    at[axis.index()] = p;
                }
            }
            TurntableErrors::fixed(turns)
        }
    }
}

fn scenario(c: &PaperConditions, sensors: &SensorDraw, table: TurntableErrors) -> Scenario {
    let p = PaperSchedule {
        dwell_s: c.dwell_s,
        ..Default::default()
    };
    let mut sc = Scenario::paper(sensors.imu(), p);
    sc.site = SiteConfig::new(c.latitude_deg * DEG, 0.0);
    sc.sample_rate_hz = c.sample_rate_hz;
    sc.turntable = Turntable {
        errors: table,
        ..Turntable::ideal()
    };
    sc
}

/// Runs every method on one scenario; returns the errors per method and the samples used.
pub fn run_methods(
    c: &PaperConditions,
    sc: &Scenario,
    sensors: &SensorDraw,
) -> Result<([Errors; 4], u64), ExperimentError> {
    let (e, n) = run_selected(c, sc, sensors, [true; 4])?;
    Ok((e.map(Option::unwrap_or_default), n))
}

/// [`run_methods`] for the methods `k` of [`Method::ALL`] with `selected[k]` (their errors are
/// the same as in a run of all four); the others are `None` and cost nothing.
pub fn run_selected(
    c: &PaperConditions,
    sc: &Scenario,
    sensors: &SensorDraw,
    selected: [bool; 4],
) -> Result<([Option<Errors>; 4], u64), ExperimentError> {
    let site = sc.site.site()?;
    let base = ProcedureConfig {
        site,
        ..Default::default()
    };
    let truth = last_dwell_attitude(sc)?;
    let samples: Vec<_> = match c.mode {
        Mode::Samples => Simulator::with_max_samples(sc, MAX_RUN_SAMPLES)?
            .map(|(s, t)| (s, TableState::from(&t)))
            .collect(),
        Mode::Readings => Vec::new(),
    };
    // The readings do not depend on the method: computed once for all four.
    let level = match c.mode {
        Mode::Samples => Vec::new(),
        Mode::Readings => readings_level(sc, &base)?,
    };
    let tags = match c.mode {
        Mode::Samples => sc.schedule.position_tags(),
        Mode::Readings => Vec::new(),
    };
    let mut out = [None; 4];
    for (k, m) in Method::ALL.iter().enumerate() {
        if !selected[k] {
            continue;
        }
        let cfg = m.procedure(&base);
        let cal = match c.mode {
            Mode::Samples => {
                let pc = PipelineConfig::new(cfg);
                calibrate_with_table(samples.iter().copied(), &tags, &pc)?
            }
            Mode::Readings => calibrate_level(cfg, &level)?,
        };
        out[k] = Some(errors_of(*m, &cal, &truth, sensors));
    }
    Ok((out, samples.len() as u64))
}

/// The true attitude of the scenario's last dwell: what the methods' attitudes are compared
/// with.
fn last_dwell_attitude(sc: &Scenario) -> Result<Attitude, ExperimentError> {
    let mut truth = None;
    for_each_dwell(sc, |d| {
        truth = Some(d.attitude);
        Ok::<(), RigError>(())
    })?;
    truth.ok_or(ExperimentError::NoDwell)
}

/// The procedure with `cfg` on readings-level readings (with their exact turns).
fn calibrate_level(
    cfg: ProcedureConfig,
    level: &[LevelReading],
) -> Result<Calibration, ExperimentError> {
    let mut p = Procedure::new(cfg)?;
    for r in level {
        p.feed_with_turn(r.tag, &r.reading, r.turn.as_ref())?;
    }
    Ok(p.finish()?)
}

/// Readings-level trials `trials` of the experiment under `model`, as [`run_selected`] runs
/// them one by one, with the `Paper` model (and the two-vector attitude that comes with it)
/// solved for all of them at once in SIMD lanes by [`PaperBatch`]: the same errors, bit for
/// bit (`PaperBatch` is `Procedure`'s arithmetic). The other selected methods run per trial.
/// The first error in trial order (and, within a trial, in method order) is returned.
pub(crate) fn run_level_chunk(
    c: &PaperConditions,
    model: TableErrorModel,
    mi: usize,
    steps: &[Step],
    trials: std::ops::Range<u64>,
    selected: [bool; 4],
) -> Result<Vec<crate::montecarlo::TrialResult>, ExperimentError> {
    struct Prepared {
        sensors: SensorDraw,
        /// The true attitude at the last dwell (`None` once the trial has failed).
        truth: Option<Attitude>,
        /// Errors of the methods run here; `Err` stops the chunk at this trial.
        others: Result<[Option<Errors>; 4], ExperimentError>,
        /// Whether the trial's readings went into the batch (else `others` holds every method).
        batched: bool,
    }
    let len = (trials.end - trials.start) as usize;
    let mut prepared: Vec<Prepared> = Vec::with_capacity(len);
    let mut batch: Option<PaperBatch> = None;
    let mut readings = Vec::new();
    let dwells = steps.iter().filter(|s| s.is_dwell()).count();
    for trial in trials {
        let (sc, sensors) = trial_scenario_in(c, model, mi, steps, trial);
        let mut truth = None;
        let others = (|| {
            let base = ProcedureConfig {
                site: sc.site.site()?,
                ..Default::default()
            };
            let paper = Method::Paper.procedure(&base);
            if batch.as_ref().is_none_or(|b| b.config() != &paper) {
                batch = Some(PaperBatch::new(paper)?);
            }
            let b = batch.as_ref().expect("set above");
            if !selected[2] && !selected[3] {
                // Only the batched methods: the readings straight into the batch's buffer,
                // without the exact turns (commanded turns need none).
                let start = readings.len();
                let (mut n, mut fits, mut last) = (0, true, None);
                for_each_level_mean(&sc, &base, |tag, r, att| {
                    fits &= b.tags().get(n) == Some(&tag);
                    if fits {
                        readings.push(*r);
                    }
                    n += 1;
                    last = Some(*att);
                    Ok(())
                })?;
                fits &= n == b.positions_per_trial();
                truth = Some(level_truth(&sc, last, n, dwells)?);
                if fits {
                    return Ok(([None; 4], true));
                }
                readings.truncate(start);
            }
            let level = readings_level(&sc, &base)?;
            let t = level_truth(&sc, level.last().map(|r| r.attitude), level.len(), dwells)?;
            truth = Some(t);
            let fits = level.len() == b.positions_per_trial()
                && level.iter().zip(b.tags()).all(|(r, t)| r.tag == *t);
            let mut errs = [None; 4];
            for (k, m) in Method::ALL.iter().enumerate() {
                if !selected[k] || (k < 2 && fits) {
                    continue;
                }
                let cal = calibrate_level(m.procedure(&base), &level)?;
                errs[k] = Some(errors_of(*m, &cal, &t, &sensors));
            }
            if fits {
                readings.extend(level.iter().map(|r| r.reading));
            }
            Ok((errs, fits))
        })();
        let stop = others.is_err();
        let (others, batched) = match others {
            Ok((e, fits)) => (Ok(e), fits),
            Err(e) => (Err(e), false),
        };
        prepared.push(Prepared {
            sensors,
            truth,
            others,
            batched,
        });
        if stop {
            break;
        }
    }
    let mut solved = Vec::new();
    if let Some(b) = &batch {
        let k = readings.len() / b.positions_per_trial();
        solved = vec![
            Err(sins_core::procedure::ProcedureError::Incomplete {
                missing: b.tags()[0]
            });
            k
        ];
        b.solve(&readings, &mut solved)?;
    }
    let mut solved = solved.into_iter();
    let mut out = Vec::with_capacity(prepared.len());
    for p in prepared {
        let mut errs = [None; 4];
        if let (true, Some(truth)) = (p.batched, &p.truth) {
            let cal = solved.next().expect("one result per batched trial")?;
            for k in 0..2 {
                if selected[k] {
                    errs[k] = Some(errors_of_batch(Method::ALL[k], &cal, truth, &p.sensors));
                }
            }
        }
        let others = p.others?;
        for k in 0..4 {
            if others[k].is_some() {
                errs[k] = others[k];
            }
        }
        out.push((errs, 0));
    }
    Ok(out)
}

/// The truth of a readings-level trial: the attitude of the last dwell (as `run_selected` takes
/// it) — the last of its `positions` readings' when every one of the `dwells` is a position
/// (`last`), else from a walk of its own.
fn level_truth(
    sc: &Scenario,
    last: Option<Attitude>,
    positions: usize,
    dwells: usize,
) -> Result<Attitude, ExperimentError> {
    match last {
        Some(a) if positions == dwells => Ok(a),
        _ => last_dwell_attitude(sc),
    }
}

/// The errors of a calibration against the truth.
pub fn errors_of(method: Method, cal: &Calibration, truth: &Attitude, s: &SensorDraw) -> Errors {
    errors_of_batch(method, &BatchCalibration::from(cal), truth, s)
}

/// [`errors_of`] for the estimates and attitudes of a [`BatchCalibration`] (which a
/// [`Calibration`] converts to).
pub fn errors_of_batch(
    method: Method,
    cal: &BatchCalibration,
    truth: &Attitude,
    s: &SensorDraw,
) -> Errors {
    let att = if method == Method::TwoVector {
        &cal.two_vector_attitude
    } else {
        &cal.attitude
    };
    let d = att.euler().wrapped_sub(&truth.euler());
    let mut e = Errors {
        azimuth_arcmin: d.heading_rad.abs() / ARCMIN,
        vertical_arcmin: d.pitch_rad.abs().max(d.roll_rad.abs()) / ARCMIN,
        gyro_bias_deg_h: None,
        accel_bias_g: None,
    };
    if method != Method::TwoVector {
        let g = (0..3)
            .map(|j| {
                cal.gyro_bias_rad_s[j]
                    .value
                    .map_or(f64::INFINITY, |v| (v - s.gyro_bias_rad_s[j]).abs())
            })
            .fold(0.0, f64::max);
        let a = (1..3)
            .map(|j| {
                cal.accel_bias_m_s2[j]
                    .value
                    .map_or(f64::INFINITY, |v| (v - s.accel_bias_m_s2[j]).abs())
            })
            .fold(0.0, f64::max);
        e.gyro_bias_deg_h = Some(g / DEG_PER_HOUR);
        e.accel_bias_g = Some(a / G0);
    }
    e
}

fn combine(runs: &[Errors], f: impl Fn(&[f64]) -> f64) -> Errors {
    let col = |g: &dyn Fn(&Errors) -> Option<f64>| -> Option<f64> {
        let v: Option<Vec<f64>> = runs.iter().map(g).collect();
        v.map(|v| f(&v))
    };
    Errors {
        azimuth_arcmin: col(&|e| Some(e.azimuth_arcmin)).unwrap_or(0.0),
        vertical_arcmin: col(&|e| Some(e.vertical_arcmin)).unwrap_or(0.0),
        gyro_bias_deg_h: col(&|e| e.gyro_bias_deg_h),
        accel_bias_g: col(&|e| e.accel_bias_g),
    }
}

fn max(v: &[f64]) -> f64 {
    v.iter().copied().fold(0.0, f64::max)
}

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt()
}

/// Monte Carlo trial `trial` of the experiment under `model`: the scenario and the sensor
/// errors drawn for it, exactly as [`run`] draws them (so [`run_methods`] on the result gives
/// the numbers behind the report's RMS).
pub fn trial_scenario(
    c: &PaperConditions,
    model: TableErrorModel,
    trial: u64,
) -> (Scenario, SensorDraw) {
    trial_scenario_in(c, model, model.index(), &paper_steps(c), trial)
}

/// The steps of the experiment's schedule (the paper's, with the conditions' dwell).
pub(crate) fn paper_steps(c: &PaperConditions) -> Vec<Step> {
    Schedule::paper(PaperSchedule {
        dwell_s: c.dwell_s,
        ..Default::default()
    })
    .steps
}

/// [`trial_scenario`] with the model's index and the schedule's steps computed by the caller.
pub(crate) fn trial_scenario_in(
    c: &PaperConditions,
    model: TableErrorModel,
    mi: usize,
    steps: &[Step],
    trial: u64,
) -> (Scenario, SensorDraw) {
    let mut rng = trial_rng(
        c.seed,
        trial + 1_000_000 * mi as u64,
        RngStream::ImuConstants,
    );
    let s = SensorDraw::uniform(c, &mut rng);
    let sc = scenario(c, &s, table_errors(c, model, steps, Some(&mut rng)));
    (sc, s)
}

/// Runs the experiment: worst case over the 512 sign combinations and a Monte Carlo run, for
/// every turntable-error model, in parallel. The conditions are validated first.
pub fn run(c: &PaperConditions) -> Result<PaperReport, ExperimentError> {
    run_observed(c, &|| {})
}

/// How many trials [`run`] runs: 512 sign combinations and the Monte Carlo trials, for each
/// turntable-error model (what a progress bar counts).
pub fn trial_count(c: &PaperConditions) -> u64 {
    TableErrorModel::ALL.len() as u64 * (512 + c.monte_carlo_trials as u64)
}

/// [`run`], calling `tick` after every trial (from the worker threads).
pub fn run_observed(
    c: &PaperConditions,
    tick: &(dyn Fn() + Sync),
) -> Result<PaperReport, ExperimentError> {
    c.validate()?;
    let steps = paper_steps(c);
    let mut results = Vec::new();
    let mut samples = 0u64;
    for &model in &TableErrorModel::ALL {
        let worst: Vec<([Errors; 4], u64)> = run_trials(512, |signs| {
            let s = SensorDraw::corner(c, signs as u32);
            let sc = scenario(
                c,
                &s,
                table_errors::<rand_chacha::ChaCha8Rng>(c, model, &steps, None),
            );
            let r = run_methods(c, &sc, &s);
            tick();
            r
        })?;
        let mc: Vec<([Errors; 4], u64)> =
            paper_trials_observed(c, model, c.monte_carlo_trials as u64, [true; 4], tick)?
                .into_iter()
                .map(|(e, n)| (e.map(Option::unwrap_or_default), n))
                .collect();
        samples += worst.iter().chain(&mc).map(|r| r.1).sum::<u64>();
        let methods = Method::ALL
            .iter()
            .enumerate()
            .map(|(k, &method)| {
                let w: Vec<Errors> = worst.iter().map(|r| r.0[k]).collect();
                let m: Vec<Errors> = mc.iter().map(|r| r.0[k]).collect();
                MethodResult {
                    method,
                    worst: combine(&w, max),
                    rms: combine(&m, rms),
                }
            })
            .collect();
        results.push(TableResult {
            table_errors: model,
            methods,
        });
    }
    let (paper_two_vector, paper_proposed) = paper_claims();
    Ok(PaperReport {
        schema: "sins.paper/1",
        conditions: *c,
        paper_two_vector,
        paper_proposed,
        results,
        samples_simulated: samples,
    })
}

/// Fixed-point above 10⁻³, scientific below (the consistent model reaches rounding level).
fn fmt_num(x: f64) -> String {
    if x != 0.0 && x.abs() < 1e-3 {
        format!("{x:.1e}")
    } else {
        format!("{x:.4}")
    }
}

fn fmt_opt(v: Option<f64>, prec: usize, sci: bool) -> String {
    match v {
        None => "—".into(),
        Some(x) if x.is_infinite() => "n/o".into(),
        Some(x) if sci => format!("{x:.prec$e}"),
        Some(x) => format!("{x:.prec$}"),
    }
}

impl PaperReport {
    /// The report as a text table beside the paper's figures.
    pub fn to_text(&self) -> String {
        let c = &self.conditions;
        let mut s = String::new();
        s += &format!(
            "The paper's experiment (Zakharin et al. 2018, §5) on the simulated rig\n\
             φ = {}°, gyro bias ±{} deg/h, accel bias ±{:e} g, scale ±{:e}, turn errors ±{} mrad, no noise\n\
             worst case over 512 sign combinations; RMS over {} Monte Carlo trials; {}\n\n",
            c.latitude_deg, c.gyro_bias_deg_h, c.accel_bias_g, c.accel_scale, c.turn_error_mrad,
            c.monte_carlo_trials,
            match c.mode {
                Mode::Samples => format!(
                    "{} simulated samples through the filters",
                    self.samples_simulated
                ),
                Mode::Readings => "readings level: the exact mean readings of every dwell, no samples (--fast)".to_string(),
            }
        );
        let head = format!(
            "{:<12} {:<24} {:>9} {:>9} {:>10} {:>10} {:>9} {:>9} {:>9} {:>9}\n",
            "table",
            "method",
            "az worst'",
            "az rms'",
            "vert wst'",
            "vert rms'",
            "gyro w°/h",
            "gyro rms",
            "acc w [g]",
            "acc rms"
        );
        s += &head;
        s += &"-".repeat(head.chars().count() - 1);
        s += "\n";
        let (pt, pp) = (&self.paper_two_vector, &self.paper_proposed);
        s += &format!(
            "{:<12} {:<24} {:>9.3} {:>9} {:>10.3} {:>10} {:>9} {:>9} {:>9} {:>9}\n",
            "paper §5",
            "two-vector",
            pt.azimuth_arcmin,
            "",
            pt.vertical_arcmin,
            "",
            "—",
            "",
            "—",
            ""
        );
        s += &format!(
            "{:<12} {:<24} {:>9.3} {:>9} {:>10.3} {:>10} {:>9} {:>9} {:>9} {:>9}\n",
            "paper §5",
            "proposed",
            pp.azimuth_arcmin,
            "",
            pp.vertical_arcmin,
            "",
            fmt_opt(pp.gyro_bias_deg_h, 1, true),
            "",
            fmt_opt(pp.accel_bias_g, 0, true),
            ""
        );
        for r in &self.results {
            for m in &r.methods {
                s += &format!(
                    "{:<12} {:<24} {:>9} {:>9} {:>10} {:>10} {:>9} {:>9} {:>9} {:>9}\n",
                    r.table_errors.name(),
                    m.method.name(),
                    fmt_num(m.worst.azimuth_arcmin),
                    fmt_num(m.rms.azimuth_arcmin),
                    fmt_num(m.worst.vertical_arcmin),
                    fmt_num(m.rms.vertical_arcmin),
                    fmt_opt(m.worst.gyro_bias_deg_h, 1, true),
                    fmt_opt(m.rms.gyro_bias_deg_h, 1, true),
                    fmt_opt(m.worst.accel_bias_g, 1, true),
                    fmt_opt(m.rms.accel_bias_g, 1, true),
                );
            }
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conditions_are_validated_once_with_the_field_named() {
        assert_eq!(PaperConditions::default().validate(), Ok(()));
        for (c, what) in [
            (
                PaperConditions {
                    latitude_deg: 89.5,
                    ..Default::default()
                },
                "latitude_deg",
            ),
            (
                PaperConditions {
                    turn_error_mrad: f64::NAN,
                    ..Default::default()
                },
                "turn_error_mrad",
            ),
            (
                PaperConditions {
                    dwell_s: 0.0,
                    ..Default::default()
                },
                "dwell_s",
            ),
        ] {
            let e = c.validate().unwrap_err();
            assert_eq!(e.what, what);
            assert!(matches!(run(&c), Err(ExperimentError::Conditions(_))));
        }
    }

    #[test]
    fn table_error_model_index_is_its_place_in_all() {
        for (k, m) in TableErrorModel::ALL.iter().enumerate() {
            assert_eq!(m.index(), k);
        }
    }
}
