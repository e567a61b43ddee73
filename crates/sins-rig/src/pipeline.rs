//! From samples to a calibration: the one data path of the project.
//!
//! samples → [`PositionAverager`] per static position (and [`TurnIntegrator`] between them) →
//! [`PositionReading`] → [`Procedure`] → [`Calibration`].
//!
//! Three entry points, one per kind of input:
//! - [`calibrate_with_table`]: samples with the turntable's state (schedule step, moving or
//!   holding) — the simulator's truth stream, or the table-state channel of a session log;
//! - [`calibrate_detected`]: samples alone (a log that carries no table state): the static
//!   intervals are found by [`StaticDetector`], then averaged and the turns between them
//!   integrated, in a second pass;
//! - [`calibrate_readings_level`]: no samples at all — the exact mean readings of every dwell
//!   from the scenario's truth and error model, for fast Monte Carlo. It gives the same numbers
//!   as the sample path on a noise-free scenario (tested).

use std::fmt;

use sins_core::attitude::exp_so3;
use sins_core::filters::{
    FilterError, MeasuredTurn, PositionAverager, PositionReading, StaticDetector,
    StaticDetectorConfig, TurnIntegrator,
};
use sins_core::frame::LocalFrame;
use sins_core::procedure::{
    Calibration, PositionTag, Procedure, ProcedureConfig, ProcedureError, Series,
};

use crate::error::RigError;
use crate::schedule::{Schedule, Step};
use crate::sim::{for_each_dwell, trial_rng, ImuSample, RngStream, Scenario, Truth};

/// What the turntable was doing during a sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TableState {
    /// The schedule step in force.
    pub step_index: usize,
    /// Whether the table moved during the sample.
    pub moving: bool,
}

impl From<&Truth> for TableState {
    fn from(t: &Truth) -> Self {
        TableState {
            step_index: t.step_index,
            moving: t.moving,
        }
    }
}

/// What went wrong between the samples and the calibration.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum PipelineError {
    /// A bad sample (NaN, bad interval): the index of the sample in the input.
    Sample {
        /// Index of the sample (0-based).
        index: u64,
        /// What is wrong with it.
        source: FilterError,
    },
    /// The procedure rejected a reading or could not finish.
    Procedure(ProcedureError),
    /// The schedule does not fit the procedure (wrong number of dwells per series …).
    Schedule(String),
    /// No static interval was found in the samples.
    NoStaticIntervals,
    /// Fewer static intervals than the procedure needs.
    TooFewPositions {
        /// Static intervals found.
        found: usize,
        /// Positions needed.
        needed: usize,
    },
    /// The scenario could not be simulated.
    Rig(RigError),
}

impl fmt::Display for PipelineError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PipelineError::Sample { index, source } => write!(f, "sample {index}: {source}"),
            PipelineError::Procedure(e) => write!(f, "{e}"),
            PipelineError::Schedule(m) => write!(f, "schedule does not fit the procedure: {m}"),
            PipelineError::NoStaticIntervals => {
                write!(f, "no static interval found in the samples")
            }
            PipelineError::TooFewPositions { found, needed } => write!(
                f,
                "only {found} static intervals found, the procedure needs {needed}"
            ),
            PipelineError::Rig(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for PipelineError {}

impl From<ProcedureError> for PipelineError {
    fn from(e: ProcedureError) -> Self {
        PipelineError::Procedure(e)
    }
}

impl From<RigError> for PipelineError {
    fn from(e: RigError) -> Self {
        PipelineError::Rig(e)
    }
}

/// The procedure position of every step of a schedule: `Some` for the dwells of series 1, 2
/// and 3 (numbered in order within their series), `None` for turns and for dwells outside a
/// series. Errors when a series has another number of dwells than `n_turns + 1`.
pub fn position_tags(
    schedule: &Schedule,
    cfg: &ProcedureConfig,
) -> Result<Vec<Option<PositionTag>>, PipelineError> {
    check_positions(schedule, cfg)?;
    let mut count = [0usize; 3];
    Ok(schedule
        .steps
        .iter()
        .map(|s| next_tag(s, &mut count))
        .collect())
}

/// The tag of `step` given the dwells of each series seen so far (`count`, advanced).
fn next_tag(step: &Step, count: &mut [usize; 3]) -> Option<PositionTag> {
    match *step {
        Step::Dwell { series, .. } if (1..=3).contains(&series) => {
            let s = Series::from_index(usize::from(series) - 1).unwrap_or(Series::One);
            let i = count[s.index()];
            count[s.index()] += 1;
            Some(PositionTag::new(s, i))
        }
        _ => None,
    }
}

/// Checks that every series the procedure needs has `n_turns + 1` dwells.
fn check_positions(schedule: &Schedule, cfg: &ProcedureConfig) -> Result<(), PipelineError> {
    let mut count = [0usize; 3];
    for step in &schedule.steps {
        next_tag(step, &mut count);
    }
    let want = cfg.n_turns + 1;
    for (k, &c) in count.iter().enumerate() {
        let needed = k < 2 || cfg.series3;
        if needed && c != want {
            return Err(PipelineError::Schedule(format!(
                "series {} has {c} dwells, the procedure (n = {}) needs {want}",
                k + 1,
                cfg.n_turns
            )));
        }
    }
    Ok(())
}

/// Options of the sample path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PipelineConfig {
    /// The procedure.
    pub procedure: ProcedureConfig,
    /// Seconds skipped at the start of every dwell before averaging (the table settling).
    /// Default 0.
    pub settle_s: f64,
    /// The static detector, for input without table state.
    pub detector: StaticDetectorConfig,
}

impl Default for PipelineConfig {
    fn default() -> Self {
        PipelineConfig {
            procedure: ProcedureConfig::default(),
            settle_s: 0.0,
            detector: StaticDetectorConfig::default(),
        }
    }
}

/// The averaging of one position and the turn measured before it.
struct OpenPosition {
    tag: PositionTag,
    averager: PositionAverager,
    turn: MeasuredTurn,
}

/// Runs the procedure on samples that come with the turntable's state: every sample of a dwell
/// of series 1–3 (after `settle_s`) goes into that position's average, every other sample into
/// the integration of the turn to the next position.
pub fn calibrate_with_table<I>(
    samples: I,
    schedule: &Schedule,
    cfg: &PipelineConfig,
) -> Result<Calibration, PipelineError>
where
    I: IntoIterator<Item = (ImuSample, TableState)>,
{
    let tags = position_tags(schedule, &cfg.procedure)?;
    let mut proc = Procedure::new(cfg.procedure)?;
    let mut turn = TurnIntegrator::new();
    let mut open: Option<OpenPosition> = None;
    let mut step_start = (usize::MAX, 0.0);
    for (index, (s, state)) in samples.into_iter().enumerate() {
        let index = index as u64;
        let bad = |source| PipelineError::Sample { index, source };
        if state.step_index != step_start.0 {
            step_start = (state.step_index, s.t_s - s.dt_s);
        }
        let tag = tags.get(state.step_index).copied().flatten();
        let settled = s.t_s - s.dt_s >= step_start.1 + cfg.settle_s - 1e-9;
        match tag.filter(|_| !state.moving && settled) {
            Some(tag) => {
                if open.as_ref().map(|o| o.tag) != Some(tag) {
                    if let Some(o) = open.take() {
                        feed(&mut proc, &o)?;
                    }
                    open = Some(OpenPosition {
                        tag,
                        averager: PositionAverager::new(),
                        turn: turn.turn(),
                    });
                    turn.reset();
                }
                if let Some(o) = open.as_mut() {
                    o.averager
                        .push(s.t_s, s.dt_s, &s.dtheta_rad, &s.dv_m_s)
                        .map_err(bad)?;
                }
            }
            None => {
                if let Some(o) = open.take() {
                    feed(&mut proc, &o)?;
                }
                turn.push_increments(s.dt_s, &s.dtheta_rad, &s.dv_m_s)
                    .map_err(bad)?;
            }
        }
    }
    if let Some(o) = open.take() {
        feed(&mut proc, &o)?;
    }
    Ok(proc.finish()?)
}

fn feed(proc: &mut Procedure, o: &OpenPosition) -> Result<(), PipelineError> {
    let r = o
        .averager
        .reading()
        .map_err(|source| PipelineError::Sample { index: 0, source })?;
    // Every position after the very first comes with the turn since the previous one (the
    // repositioning between series too: the joint model ties the series with it).
    let first = o.tag.index == 0 && o.tag.series == Series::One;
    let turn = (!first).then_some(&o.turn);
    proc.feed_with_turn(o.tag, &r, turn)?;
    Ok(())
}

/// Runs the procedure on samples without table state: static intervals are detected, each is
/// one position, in the order the procedure expects them (series 1, 2, and 3 if configured;
/// with series 3 the last interval of series 2 is also the first of series 3, since the table
/// does not move between them). The turns between intervals are integrated from the gyros.
pub fn calibrate_detected(
    samples: &[ImuSample],
    cfg: &PipelineConfig,
) -> Result<Calibration, PipelineError> {
    // Pass 1: where the static intervals are.
    let mut det = StaticDetector::new(cfg.detector)
        .map_err(|source| PipelineError::Sample { index: 0, source })?;
    let mut intervals = Vec::new();
    for (index, s) in samples.iter().enumerate() {
        let r = det
            .push(s.t_s, s.dt_s, &s.dtheta_rad, &s.dv_m_s)
            .map_err(|source| PipelineError::Sample {
                index: index as u64,
                source,
            })?;
        intervals.extend(r.map(|r| (r.t_start_s, r.t_end_s)));
    }
    intervals.extend(det.finish().map(|r| (r.t_start_s, r.t_end_s)));
    if intervals.is_empty() {
        return Err(PipelineError::NoStaticIntervals);
    }
    let pc = &cfg.procedure;
    let per_series = pc.n_turns + 1;
    let needed = if pc.series3 {
        3 * per_series - 1
    } else {
        2 * per_series
    };
    if intervals.len() < needed {
        return Err(PipelineError::TooFewPositions {
            found: intervals.len(),
            needed,
        });
    }
    // Pass 2: average each interval, integrate the gyros between them.
    let mut proc = Procedure::new(*pc)?;
    let mut turn = TurnIntegrator::new();
    let mut k = 0;
    let mut avg = PositionAverager::new();
    let mut pending_turn = MeasuredTurn::exact(nalgebra::Matrix3::identity(), 0.0);
    let mut last: Option<PositionReading> = None;
    for (index, s) in samples.iter().enumerate() {
        if k >= intervals.len() || proc.expected().is_none() {
            break;
        }
        let bad = |source| PipelineError::Sample {
            index: index as u64,
            source,
        };
        let (t0, t1) = intervals[k];
        if s.t_s < t0 - 1e-9 {
            turn.push_increments(s.dt_s, &s.dtheta_rad, &s.dv_m_s)
                .map_err(bad)?;
            continue;
        }
        if avg.samples() == 0 {
            pending_turn = turn.turn();
            turn.reset();
        }
        avg.push(s.t_s, s.dt_s, &s.dtheta_rad, &s.dv_m_s)
            .map_err(bad)?;
        if s.t_s >= t1 - 1e-9 {
            let r = avg.reading().map_err(bad)?;
            feed_detected(&mut proc, &r, &pending_turn, &mut last)?;
            avg.reset();
            k += 1;
        }
    }
    Ok(proc.finish()?)
}

fn feed_detected(
    proc: &mut Procedure,
    r: &PositionReading,
    turn: &MeasuredTurn,
    last: &mut Option<PositionReading>,
) -> Result<(), PipelineError> {
    if let Some(tag) = proc.expected() {
        if tag.series == Series::Three && tag.index == 0 {
            // The table does not move from the last position of series 2 to the first of series
            // 3: the detector sees one interval; it serves both.
            if let Some(prev) = last.take() {
                proc.feed_with_turn(tag, &prev, None)?;
            }
        }
    }
    if let Some(tag) = proc.expected() {
        proc.feed_with_turn(tag, r, (tag.index > 0).then_some(turn))?;
    }
    *last = Some(*r);
    Ok(())
}

/// One position of the readings-level path: what the procedure is fed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LevelReading {
    /// The position.
    pub tag: PositionTag,
    /// The exact mean readings of its dwell.
    pub reading: PositionReading,
    /// The exact turn from the previous position (`None` at the first position).
    pub turn: Option<MeasuredTurn>,
}

/// The exact mean readings of every dwell of the scenario's trial (no samples, no noise): the
/// realised turntable and IMU errors applied to the true attitude of each dwell, with the exact
/// attitude change between dwells including the Earth's rotation (a perfect gyro integration).
/// [`for_each_level_reading`] gives the same without the `Vec`.
pub fn readings_level(
    sc: &Scenario,
    cfg: &ProcedureConfig,
) -> Result<Vec<LevelReading>, PipelineError> {
    let mut out = Vec::with_capacity(3 * (cfg.n_turns + 1));
    for_each_level_reading(sc, cfg, |r| {
        out.push(*r);
        Ok(())
    })?;
    Ok(out)
}

/// Calls `f` with every reading of [`readings_level`], in feeding order, without allocating
/// and without building a [`Simulator`](crate::sim::Simulator): the trial's IMU constants are drawn, the dwells come
/// from [`for_each_dwell`]. This is the whole set-up of a readings-level Monte Carlo trial.
/// Stops at the first error of `f`.
pub fn for_each_level_reading(
    sc: &Scenario,
    cfg: &ProcedureConfig,
    mut f: impl FnMut(&LevelReading) -> Result<(), PipelineError>,
) -> Result<(), PipelineError> {
    check_positions(&sc.schedule, cfg)?;
    // An invalid site or model is reported by for_each_dwell's validation before `f` runs.
    let w_n = sc.site.site()?.earth_rate(LocalFrame::Onhe);
    let imu = sc
        .imu
        .realise(&mut trial_rng(sc.seed, sc.trial, RngStream::ImuConstants));
    let mut count = [0usize; 3];
    let mut prev: Option<(nalgebra::Matrix3<f64>, f64)> = None;
    let mut earth = (f64::NAN, nalgebra::Matrix3::identity());
    let mean = imu.mean_model();
    for_each_dwell(sc, |d| {
        let Some(tag) = next_tag(&sc.schedule.steps[d.step_index], &mut count) else {
            return Ok(());
        };
        let (w, fs) = mean.apply(&d.rate_s, &d.specific_force_s);
        let reading = PositionReading {
            t_start_s: d.start_s,
            t_end_s: d.end_s,
            ..PositionReading::from_means(w, fs, d.end_s - d.start_s)
        };
        let c = d.attitude.dcm();
        // C_i = G C_{i−1} exp([ω_n×] T)  ⇒  G = C_i exp(−[ω_n×] T) C_{i−1}ᵀ. The turns of a
        // series mostly take the same time: the Earth's rotation over it is kept.
        let turn = match prev {
            Some((c_prev, t_prev)) => {
                let t = d.start_s - t_prev;
                if earth.0 != t {
                    earth = (t, exp_so3(&(-w_n * t)));
                }
                Some(MeasuredTurn::exact(c * earth.1 * c_prev.transpose(), t))
            }
            _ => None,
        };
        prev = Some((c, d.end_s));
        f(&LevelReading { tag, reading, turn })
    })
}

/// The procedure on [`readings_level`]: the fast path for Monte Carlo, with the numbers of the
/// sample path on a noise-free scenario (tested).
pub fn calibrate_readings_level(
    sc: &Scenario,
    cfg: &ProcedureConfig,
) -> Result<Calibration, PipelineError> {
    // Used where it was built: a Procedure is ~10 kB, and moving it out of the Result
    // would copy it once per Monte Carlo trial.
    let mut built = Procedure::new(*cfg);
    let proc = match &mut built {
        Ok(p) => p,
        Err(e) => return Err(PipelineError::Procedure(*e)),
    };
    for_each_level_reading(sc, cfg, |r| {
        proc.feed_with_turn(r.tag, &r.reading, r.turn.as_ref())?;
        Ok(())
    })?;
    Ok(proc.finish()?)
}
