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
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;

use rayon::prelude::*;
use serde::Serialize;
use sins_core::attitude::{wrap_pi, Attitude, Euler};
use sins_core::frame::LocalFrame;
use sins_core::params::{Param, ATTITUDE, SENSOR_PARAMS};
use sins_core::pipeline::{calibrate_with_table, PipelineConfig, PipelineError};
use sins_core::procedure::batch::{JointBatch, JointBatchWorkspace};
use sins_core::procedure::{Calibration, Estimate, Procedure, ProcedureConfig, ProcedureError};
use sins_core::units::ARCMIN;
use sins_rig::imu::ImuErrors;
use sins_rig::sim::level::LevelError;
use sins_rig::sim::level_noise::LevelPlan;
use sins_rig::sim::{for_each_dwell, Scenario, Simulator, TrueMotion, DEFAULT_MAX_SAMPLES};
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
    /// The caller asked the run to stop ([`scenario_monte_carlo_until`]'s flag).
    Interrupted,
}

impl fmt::Display for McError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            McError::Rig(e) => write!(f, "{e}"),
            McError::Level(e) => write!(f, "{e}"),
            McError::Pipeline(e) => write!(f, "{e}"),
            McError::Procedure(e) => write!(f, "{e}"),
            McError::NoTrials => write!(f, "the Monte Carlo needs at least one trial"),
            McError::Interrupted => write!(f, "the Monte Carlo was interrupted"),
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
            McError::NoTrials | McError::Interrupted => None,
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
    /// Trials whose data the procedure refused: its joint solve did not converge
    /// ([`ProcedureError::NotConverged`]) or the two-vector alignment of a position was
    /// degenerate ([`ProcedureError::Alignment`]). Counted here and left out of every
    /// statistic above, which are over the `trials − refused` others. Absent from the JSON
    /// when 0.
    #[serde(skip_serializing_if = "is_zero")]
    pub refused: u64,
    /// The first refused trial's number (`sc.with_trial(k)` reproduces it), when one was.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub first_refused_trial: Option<u64>,
    /// Why the first refused trial was refused (the error's message), when one was.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub first_refused_error: Option<String>,
}

fn is_zero(n: &u64) -> bool {
    *n == 0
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

/// The sensor parameters of the report: those of the catalogue.
const PARAMS: usize = SENSOR_PARAMS.len();

/// (estimate, truth, bound) of every sensor parameter, in [`SENSOR_PARAMS`] order.
fn param_values(cal: &Calibration, imu: &ImuErrors) -> [(Estimate, f64, f64); PARAMS] {
    std::array::from_fn(|i| {
        let p = &SENSOR_PARAMS[i];
        (
            p.estimate(cal),
            imu.truth(p).unwrap_or(0.0),
            cal.crlb.as_ref().map_or(f64::NAN, |b| p.bound(b)),
        )
    })
}

/// The sums of a set of trials.
#[derive(Debug, Clone, Copy)]
struct Sums {
    n: u64,
    /// Trials whose data the procedure refused ([`Sums::refuse`]), and the first of them (its
    /// number and error).
    refused: u64,
    first_refused: Option<(u64, ProcedureError)>,
    att: [Acc; 3],
    tv: [f64; 3],
    params: [Acc; PARAMS],
    estimated: [bool; PARAMS],
}

impl Default for Sums {
    fn default() -> Self {
        Sums {
            n: 0,
            refused: 0,
            first_refused: None,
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
        self.refused += o.refused;
        self.first_refused = match (self.first_refused, o.first_refused) {
            (Some(a), Some(b)) => Some(if b.0 < a.0 { b } else { a }),
            (a, b) => a.or(b),
        };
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

    /// Counts trial `k` as refused when the procedure refused its data — a solve that did not
    /// converge, a degenerate two-vector alignment: events of that trial's draws, not faults of
    /// the run — and returns `Ok`; any other error is returned.
    fn refuse(&mut self, k: u64, e: McError) -> Result<(), McError> {
        match e {
            McError::Procedure(
                pe @ (ProcedureError::NotConverged { .. } | ProcedureError::Alignment { .. }),
            ) => {
                self.refused += 1;
                if self.first_refused.is_none_or(|(j, _)| k < j) {
                    self.first_refused = Some((k, pe));
                }
                Ok(())
            }
            e => Err(e),
        }
    }

    fn add(&mut self, cal: &Calibration, imu: &ImuErrors, truth: &Euler) {
        self.n += 1;
        let two_vector = cal.two_vector_attitude.euler();
        for (i, p) in ATTITUDE.iter().enumerate() {
            let e = p.estimate(cal);
            let t = p.of_euler(truth).unwrap_or(f64::NAN);
            let crlb = cal.crlb.as_ref().map_or(f64::NAN, |b| p.bound(b));
            let err = wrap_pi(e.value.unwrap_or(f64::NAN) - t);
            self.att[i].add(err, e.std_dev, crlb, true);
            let err = wrap_pi(p.of_euler(&two_vector).unwrap_or(f64::NAN) - t);
            self.tv[i] += err * err;
        }
        for (i, (e, t, b)) in param_values(cal, imu).into_iter().enumerate() {
            let estimated = e.observable || e.std_dev > 0.0;
            self.estimated[i] |= estimated;
            self.params[i].add(e.value.unwrap_or(0.0) - t, e.std_dev, b, e.observable);
        }
    }
}

/// One readings-level trial, trial `k` of the plan's scenario: the calibration, the realised
/// IMU and the true attitude at the last position.
fn trial(
    plan: &LevelPlan,
    cfg: &ProcedureConfig,
    k: u64,
    proc: &mut Procedure,
) -> Result<(Calibration, ImuErrors, Euler), McError> {
    proc.reset();
    let truth = plan.for_each_noisy_reading(k, |r| {
        proc.feed_with_turn(r.tag, &r.reading, r.turn.as_ref())?;
        Ok(())
    })?;
    let cal = proc.finish()?;
    let truth_euler = Attitude::from_dcm_unchecked(LocalFrame::Onhe, truth.last_attitude)
        .in_frame(cfg.output_frame)
        .euler();
    Ok((cal, truth.imu, truth_euler))
}

/// One sample-level trial ([`McMode::Samples`]; [`trial`] is the readings-level one): the
/// simulator's samples through the filters and the procedure (its own, in
/// [`calibrate_with_table`]).
fn sample_trial(
    sc: &Scenario,
    cfg: &ProcedureConfig,
    k: u64,
    motion: Option<&Arc<TrueMotion>>,
) -> Result<(Calibration, ImuErrors, Euler), McError> {
    let t = sc.with_trial(k);
    let mut sim = Simulator::new(&t)?;
    if let Some(m) = motion {
        sim.use_true_motion(Arc::clone(m));
    }
    let imu = sim.imu().clone();
    // The table state alone (the truth's attitude and rates are not needed): the same
    // samples.
    let cal = calibrate_with_table(
        sim.with_table_state(),
        &t.schedule.position_tags(),
        &PipelineConfig::new(*cfg),
    )?;
    let last = last_position_attitude(&t)?.map_or_else(nalgebra::Matrix3::identity, |a| a.dcm());
    let truth = Attitude::from_dcm_unchecked(LocalFrame::Onhe, last)
        .in_frame(cfg.output_frame)
        .euler();
    Ok((cal, imu, truth))
}

/// The sample-level trials `range` of one chunk, run in parallel trial by trial (a trial is
/// ~6 ms: a chunk of 64 on one thread left the other idle at the end of a run of 200 trials
/// for a third of it) and summed in trial order, so the sums are those of the trials added
/// one by one: a trial's own sums added to the chunk's (`Sums::merge` of one trial adds the
/// same numbers to the same totals, in the same order, as `Sums::add`). The first error in
/// trial order is returned.
fn sample_chunk(
    sc: &Scenario,
    cfg: &ProcedureConfig,
    range: std::ops::Range<u64>,
    motion: Option<&Arc<TrueMotion>>,
    done: &AtomicU64,
    progress: &(dyn Fn(u64) + Sync),
    stop: &AtomicBool,
) -> Result<Sums, McError> {
    let per_trial: Vec<Result<Sums, McError>> = range
        .into_par_iter()
        .map(|k| {
            if stop.load(Ordering::Relaxed) {
                return Err(McError::Interrupted);
            }
            let mut s = Sums::default();
            match sample_trial(sc, cfg, k, motion) {
                Ok((cal, imu, truth)) => s.add(&cal, &imu, &truth),
                Err(e) => s.refuse(k, e)?,
            }
            let d = done.fetch_add(1, Ordering::Relaxed) + 1;
            progress(d);
            Ok(s)
        })
        .collect();
    per_trial
        .into_iter()
        .try_fold(Sums::default(), |a, b| Ok(a.merge(b?)))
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

/// Trials at a time through the joint batch (readings level).
const GROUP: usize = 16;

/// The readings-level trials `range` of one chunk, their procedures finished a group at a time
/// by `batch` (the same results as [`trial`] one by one, and the same first error).
fn batched_chunk(
    plan: &LevelPlan,
    batch: &JointBatch,
    ws: &mut JointBatchWorkspace,
    range: std::ops::Range<u64>,
    done: &AtomicU64,
    progress: &(dyn Fn(u64) + Sync),
    stop: &AtomicBool,
) -> Result<Sums, McError> {
    let cfg = batch.config();
    let mut s = Sums::default();
    let mut procs = vec![Procedure::new(*cfg)?; GROUP];
    let mut truths = Vec::with_capacity(GROUP);
    let mut out = vec![
        Err(ProcedureError::InvalidConfig {
            what: "unset",
            value: 0.0
        });
        GROUP
    ];
    let mut k = range.start;
    while k < range.end {
        let m = GROUP.min((range.end - k) as usize);
        truths.clear();
        // Feed the group; a trial that fails to feed ends the run after the trials before it
        // (their errors first, as trial by trial).
        let mut failed = None;
        for (i, p) in procs.iter_mut().take(m).enumerate() {
            if stop.load(Ordering::Relaxed) {
                failed = Some((i, McError::Interrupted));
                break;
            }
            p.reset();
            let fed = plan.for_each_noisy_reading(k + i as u64, |r| {
                p.feed_with_turn(r.tag, &r.reading, r.turn.as_ref())?;
                Ok(())
            });
            match fed {
                Ok(t) => truths.push((t.imu, t.last_attitude)),
                Err(e) => {
                    failed = Some((i, McError::from(e)));
                    break;
                }
            }
        }
        let n = failed.as_ref().map_or(m, |(i, _)| *i);
        batch.finish(&procs[..n], ws, &mut out[..n])?;
        for (i, (cal, (imu, last))) in out[..n].iter().zip(&truths).enumerate() {
            let cal = match cal {
                Ok(cal) => cal,
                Err(e) => {
                    s.refuse(k + i as u64, McError::Procedure(*e))?;
                    let d = done.fetch_add(1, Ordering::Relaxed) + 1;
                    progress(d);
                    continue;
                }
            };
            let truth = Attitude::from_dcm_unchecked(LocalFrame::Onhe, *last)
                .in_frame(cfg.output_frame)
                .euler();
            s.add(cal, imu, &truth);
            let d = done.fetch_add(1, Ordering::Relaxed) + 1;
            progress(d);
        }
        if let Some((_, e)) = failed {
            return Err(e);
        }
        k += m as u64;
    }
    Ok(s)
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
    scenario_monte_carlo_until(sc, cfg, trials, mode, progress, &AtomicBool::new(false))
}

/// [`scenario_monte_carlo`] that stops with [`McError::Interrupted`] once `stop` is set (from
/// any thread; checked before every trial), so a caller can cancel a long run — Python's
/// Ctrl-C.
pub fn scenario_monte_carlo_until(
    sc: &Scenario,
    cfg: &ProcedureConfig,
    trials: u64,
    mode: McMode,
    progress: &(dyn Fn(u64) + Sync),
    stop: &AtomicBool,
) -> Result<McReport, McError> {
    if trials == 0 {
        return Err(McError::NoTrials);
    }
    sc.validate()?;
    cfg.validate()?;
    let done = AtomicU64::new(0);
    // Fixed chunks of trials summed in trial order, the chunks merged in order: the report is
    // the same bit for bit whatever the number of threads and however rayon schedules them.
    const CHUNK: u64 = 64;
    let chunks = trials.div_ceil(CHUNK);
    // Readings-level trials of the joint model with commanded turns are finished in SIMD
    // lanes (`JointBatch`, bit for bit `Procedure`'s results), a group of trials at a time.
    let batch = match mode {
        McMode::Readings => JointBatch::new(*cfg).ok(),
        McMode::Samples => None,
    };
    // What the readings-level trials share, computed once (the checks of the scenario, the
    // laws of the slow noise terms, on a table without random errors the dwells and the
    // synthetic turns): the readings of every trial bit for bit, without a copy of the
    // scenario per trial. An error of the scenario is the one the first trial would give.
    let plan = match mode {
        McMode::Readings => Some(LevelPlan::new(sc)?),
        McMode::Samples => None,
    };
    let partial = (0..chunks)
        .into_par_iter()
        .map_init(
            || batch.as_ref().map(|_| Box::new(JointBatchWorkspace::new())),
            |bws, c| -> Result<Sums, McError> {
                let range = c * CHUNK..((c + 1) * CHUNK).min(trials);
                let Some(plan) = &plan else {
                    // The true motion of the chunk's first trial's turns, integrated once: the
                    // chunk's trials whose table draws the same realisation (a table without
                    // random errors) take it instead of integrating their turns again (the
                    // same samples bit for bit; the others integrate their own).
                    let motion = TrueMotion::record(&sc.with_trial(c * CHUNK), DEFAULT_MAX_SAMPLES)
                        .ok()
                        .map(Arc::new);
                    return sample_chunk(sc, cfg, range, motion.as_ref(), &done, progress, stop);
                };
                if let (Some(b), Some(ws)) = (&batch, bws.as_deref_mut()) {
                    return batched_chunk(plan, b, ws, range, &done, progress, stop);
                }
                let mut p = Procedure::new(*cfg)?;
                let mut s = Sums::default();
                for k in range {
                    if stop.load(Ordering::Relaxed) {
                        return Err(McError::Interrupted);
                    }
                    match trial(plan, cfg, k, &mut p) {
                        Ok((cal, imu, truth)) => s.add(&cal, &imu, &truth),
                        Err(e) => s.refuse(k, e)?,
                    }
                    let d = done.fetch_add(1, Ordering::Relaxed) + 1;
                    progress(d);
                }
                Ok(s)
            },
        )
        .collect::<Result<Vec<Sums>, McError>>()?;
    let sums = partial.into_iter().fold(Sums::default(), |a, b| a.merge(b));
    // Every trial refused: no statistics to give; the first trial's error says why.
    if let (0, Some((_, e))) = (sums.n, sums.first_refused) {
        return Err(McError::Procedure(e));
    }
    let n = sums.n.max(1) as f64;
    let stats = |p: &Param, a: &Acc| QuantityStats {
        name: p.name.into(),
        unit: p.datasheet_unit,
        rms: (a.e2 / n).sqrt() / p.per_datasheet_unit,
        mean_sigma: a.sigma / n / p.per_datasheet_unit,
        mean_crlb: a.crlb / n / p.per_datasheet_unit,
        observable_share: a.observable / n,
    };
    let attitude = ATTITUDE
        .iter()
        .zip(&sums.att)
        .map(|(p, a)| stats(p, a))
        .collect();
    let parameters = SENSOR_PARAMS
        .iter()
        .zip(sums.params.iter().zip(sums.estimated))
        .filter(|(_, (_, est))| *est)
        .map(|(p, (a, _))| stats(p, a))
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
        refused: sums.refused,
        first_refused_trial: sums.first_refused.map(|(k, _)| k),
        first_refused_error: sums.first_refused.map(|(_, e)| e.to_string()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use sins_core::units::{DEG_PER_HOUR, G0, MICRO_G};
    use sins_rig::sim::level_noise::for_each_noisy_reading;

    /// One readings-level trial without a plan: the scenario copied for the trial and its
    /// readings drawn by `for_each_noisy_reading`, as before `LevelPlan`.
    fn unplanned_trial(
        sc: &Scenario,
        cfg: &ProcedureConfig,
        k: u64,
        p: &mut Procedure,
    ) -> (Calibration, ImuErrors, Euler) {
        p.reset();
        let truth = for_each_noisy_reading(&sc.with_trial(k), |r| {
            p.feed_with_turn(r.tag, &r.reading, r.turn.as_ref())?;
            Ok(())
        })
        .unwrap();
        let cal = p.finish().unwrap();
        let euler = Attitude::from_dcm_unchecked(LocalFrame::Onhe, truth.last_attitude)
            .in_frame(cfg.output_frame)
            .euler();
        (cal, truth.imu, euler)
    }

    /// A trial whose joint solve does not converge is counted, named and left out of the
    /// statistics, in the lanes as trial by trial; a run of nothing but such trials is the
    /// first one's error. Two Gauss–Newton passes, and the eight damped steps that then follow
    /// (`ProcedureConfig::joint_max_passes`), are too few for some of the consumer MEMS grade's
    /// trials (heading σ ≈ 30°, a two-vector start ~100° off); the industrial grade's, which
    /// the damped solve now settles with two passes, no longer serve.
    #[test]
    fn trials_that_do_not_converge_are_counted_and_left_out() {
        let sc = Scenario::paper(
            ImuErrors::consumer_mems(),
            sins_rig::schedule::PaperSchedule::default(),
        );
        let mut cfg = sc.procedure_config(ProcedureConfig::default()).unwrap();
        // The turn check judges δ against the noise: this grade's would refuse turns (as
        // `sins mc`, without it).
        cfg.turn_check_rtol = None;
        // Two passes: 6 of these 40 trials refused, the first trial 3 (three: 4; one: none).
        cfg.joint_max_passes = 2;
        let trials = 40;
        let r = scenario_monte_carlo(&sc, &cfg, trials, McMode::Readings, &|_| {}).unwrap();
        assert!(0 < r.refused && r.refused < trials, "{} refused", r.refused);
        let plan = LevelPlan::new(&sc).unwrap();
        let mut p = Procedure::new(cfg).unwrap();
        let (mut kept, mut refused, mut first) = (Sums::default(), 0, None);
        for k in 0..trials {
            match trial(&plan, &cfg, k, &mut p) {
                Ok((cal, imu, truth)) => kept.add(&cal, &imu, &truth),
                Err(McError::Procedure(ProcedureError::NotConverged { .. })) => {
                    refused += 1;
                    first = first.or(Some(k));
                }
                Err(e) => panic!("trial {k}: {e}"),
            }
        }
        assert_eq!((r.refused, r.first_refused_trial), (refused, first));
        // The statistics are those of the other trials alone.
        let heading = &r.attitude[0];
        let rms = (kept.att[0].e2 / kept.n as f64).sqrt() / ARCMIN;
        assert_eq!(kept.n, trials - refused);
        assert!(
            (heading.rms - rms).abs() <= 1e-12 * rms,
            "{} vs {rms}",
            heading.rms
        );
        let json = serde_json::to_value(&r).unwrap();
        assert_eq!(json["refused"], refused);
        // Without a refused trial the report's JSON has neither field.
        let nav = Scenario::paper(
            ImuErrors::navigation_grade(),
            sins_rig::schedule::PaperSchedule::default(),
        );
        let ncfg = nav.procedure_config(ProcedureConfig::default()).unwrap();
        let ok = scenario_monte_carlo(&nav, &ncfg, 4, McMode::Readings, &|_| {}).unwrap();
        let json = serde_json::to_value(&ok).unwrap();
        assert!(json.get("refused").is_none() && json.get("first_refused_trial").is_none());
        // Only refused trials (two passes, seed 1: its trial 0 is): the first one's error.
        let mut one = sc.clone();
        one.seed = 1;
        let e = scenario_monte_carlo(&one, &cfg, 1, McMode::Readings, &|_| {}).unwrap_err();
        assert!(
            matches!(
                e,
                McError::Procedure(ProcedureError::NotConverged { passes: 2, .. })
            ),
            "{e}"
        );
    }

    /// Readings-level trials of the joint model through the plan and the batch (SIMD lanes,
    /// groups of trials) sum to what the trials one by one through `for_each_noisy_reading`
    /// and `Procedure::finish` sum to, bit for bit, for the navigation and tactical presets and
    /// a table with random turn errors (the plan's other path), on a range that is not a whole
    /// number of groups; so the report `sins mc` prints is unchanged.
    #[test]
    fn batched_trials_sum_as_trial_by_trial() {
        let paper = |imu| Scenario::paper(imu, sins_rig::schedule::PaperSchedule::default());
        let mut drawn_table = paper(ImuErrors::navigation_grade());
        drawn_table.turntable.errors.per_turn_sigma_rad = 1e-4;
        for sc in [
            paper(ImuErrors::navigation_grade()),
            paper(ImuErrors::tactical_grade()),
            drawn_table,
        ] {
            let cfg = sc.procedure_config(ProcedureConfig::default()).unwrap();
            let batch = JointBatch::new(cfg).unwrap();
            let plan = LevelPlan::new(&sc).unwrap();
            let mut ws = Box::new(JointBatchWorkspace::new());
            let done = AtomicU64::new(0);
            let range = 3..40;
            let batched = batched_chunk(
                &plan,
                &batch,
                &mut ws,
                range.clone(),
                &done,
                &|_| {},
                &AtomicBool::new(false),
            )
            .unwrap();
            assert_eq!(done.load(Ordering::Relaxed), 37);
            let mut p = Procedure::new(cfg).unwrap();
            let (mut one, mut planned) = (Sums::default(), Sums::default());
            for k in range {
                let (cal, imu, truth) = unplanned_trial(&sc, &cfg, k, &mut p);
                one.add(&cal, &imu, &truth);
                let (cal, imu, truth) = trial(&plan, &cfg, k, &mut p).unwrap();
                planned.add(&cal, &imu, &truth);
            }
            assert_eq!(format!("{batched:?}"), format!("{one:?}"));
            assert_eq!(format!("{planned:?}"), format!("{one:?}"));
            assert_eq!(batched.n, 37);
            // The lanes ran: only a remainder of a group is left to the procedure.
            let procs: Vec<Procedure> = (0..GROUP as u64)
                .map(|k| {
                    let mut p = Procedure::new(cfg).unwrap();
                    for_each_noisy_reading(&sc.with_trial(k), |r| {
                        p.feed_with_turn(r.tag, &r.reading, r.turn.as_ref())?;
                        Ok(())
                    })
                    .unwrap();
                    p
                })
                .collect();
            let mut out = vec![
                Err(ProcedureError::InvalidConfig {
                    what: "unset",
                    value: 0.0
                });
                GROUP
            ];
            let left = batch.finish(&procs, &mut ws, &mut out).unwrap();
            let lanes = batch.simd().lanes();
            assert_eq!(left, if lanes == 1 { GROUP } else { GROUP % lanes });
        }
    }

    /// The parameters' names, units and scales as the report listed them before the catalogue
    /// (`sins.mc/1`), built from the name parts.
    #[test]
    fn parameters_are_named_and_scaled_as_the_schema_says() {
        let ax = ["x", "y", "z"];
        let off = ["xy", "xz", "yx", "yz", "zx", "zy"];
        let mut want: Vec<(String, &str, f64)> = Vec::new();
        for (prefix, unit, per) in [
            ("gyro_bias", "deg/h", DEG_PER_HOUR),
            ("accel_bias", "ug", MICRO_G),
            ("accel_scale", "ppm", 1e-6),
            ("gyro_scale", "ppm", 1e-6),
        ] {
            want.extend(ax.map(|a| (format!("{prefix}_{a}"), unit, per)));
        }
        for prefix in ["gyro_misalignment", "accel_misalignment"] {
            want.extend(off.map(|o| (format!("{prefix}_{o}"), "urad", 1e-6)));
        }
        for a in ax {
            for b in ax {
                let name = format!("gyro_g_sensitivity_{a}{b}");
                want.push((name, "deg/h/g", DEG_PER_HOUR / G0));
            }
        }
        let got: Vec<(String, &str, f64)> = SENSOR_PARAMS
            .iter()
            .map(|p| (p.name.to_string(), p.datasheet_unit, p.per_datasheet_unit))
            .collect();
        assert_eq!(got, want);
        let att: Vec<(&str, &str, f64)> = ATTITUDE
            .iter()
            .map(|p| (p.name, p.datasheet_unit, p.per_datasheet_unit))
            .collect();
        assert_eq!(
            att,
            [
                ("heading", "arcmin", ARCMIN),
                ("pitch", "arcmin", ARCMIN),
                ("roll", "arcmin", ARCMIN)
            ]
        );
    }
}
