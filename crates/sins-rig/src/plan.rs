//! Schedule design: the schedule that minimises a chosen predicted σ under a total time
//! budget, from the Cramér–Rao bound of the joint estimator
//! ([`sins_core::procedure::cramer_rao_bound`]) — what a test engineer asks before running
//! anything: "with this IMU, how long, and which turns?".
//!
//! # The family
//! A [`ScheduleDesign`] is the paper's shape with its free choices opened up: series 1 turns
//! about the platform's vertical OZ, series 2 about the horizontal OX, the optional series 3
//! about OZ (horizontal after series 2). Free are, for every series, its number of turns n and
//! turn angle δ; series 3; the repositioning turn about OZ between series 1 and 2 (π points OX
//! north for series 2 as in the paper; π/2 points it east — which horizontal direction series
//! 2 turns about); and the dwell of every position. The rig's turn rate and acceleration (the
//! table's profile) and a settling time after every turn are inputs: they cost time and give
//! nothing. Different n or δ per series need the joint estimator (the paper's eq. 13 is
//! written for one of each), which is the one the planner predicts for.
//!
//! A [`PlanFamily`] is the grid of the integer and discrete choices.
//!
//! # The optimiser and why
//! The space is small and mixed: a few hundred discrete cells (n × δ × series 3 ×
//! repositioning, one n and δ for all series) and, in each, one continuous variable once the
//! budget is spent — the share u of the dwell time given to series 1 (the rest shared equally
//! by the positions of series 2 and 3; the dwell of every position follows from the budget
//! after the turns and settling). So, in three stages:
//!
//! 1. **exhaustive enumeration of the cells, and in each a golden-section search on u**
//!    (unimodal in practice: more gyro-series time trades against accelerometer-series time),
//!    plus the equal-dwell point, which is always evaluated. Enumeration is exact over the
//!    grid, needs no gradient of the bound and cannot stall in a local optimum of the discrete
//!    choices; the paper's schedule is a cell of the default grid with its equal dwell, so the
//!    optimum is never worse than it at the same budget;
//! 2. **coordinate descent over each series' own (n, δ)** ([`PlanFamily::per_series_turns`]):
//!    from the best cell, every (n, δ) of the grid for one series with the others held, each
//!    candidate a cell with its split searched. The full product (25² or 25³ cells with the
//!    default grid) would cost 25 to 600 times stage 1; the series calibrate different
//!    parameters (series 1 the gyros, series 2 the accelerometers), so their choices interact
//!    weakly: three rounds instead of one ([`PlanFamily::refine_rounds`]) improve the heading
//!    σ of the grades' 600–7200 s plans by at most 1.4 %, at up to twice the time;
//! 3. **coordinate descent over the dwell of every position** ([`PlanFamily::per_position_dwell`]):
//!    each position's dwell scaled by a golden-section search on ln f, f ∈ [¼, 4], the others
//!    rescaled to keep the total. Positions of a series are not equivalent once the noise has
//!    slowly varying terms and the attitude is reported at the last one.
//!
//! Stages 2 and 3 only ever replace the best design by a better one, so the guarantee of stage
//! 1 holds for the result.
//!
//! # Criteria
//! [`Criterion::Sigma`]: the bound σ of one named quantity (`heading`, `pitch`, `roll`, or a
//! sensor parameter such as `accel_bias_x`, [`QUANTITIES`]). [`Criterion::All`]: the mean of
//! `ln(σᵢ / σ_prior,i)` over the sensor parameters with a datasheet prior and of `ln σ` of
//! heading, pitch and roll \[rad\] — the log of the geometric mean of how much the schedule
//! shrinks each prior, a diagonal form of the D-optimal criterion (the bound reports marginal
//! σ, not the full covariance; the attitude's fixed unit only shifts the value).
//!
//! The predicted σ are those of [`sins_core::procedure::cramer_rao_bound`] on the
//! configuration [`Scenario::procedure_config`] gives for the scenario with the planned
//! schedule — the same configuration `sins mc` runs the estimator with.
//!
//! # Examples
//!
//! The predicted σ of the paper's schedule for a navigation-grade IMU: longer dwells at the
//! same positions cost time and buy a better bound on the heading.
//!
//! ```
//! use sins_core::procedure::ProcedureConfig;
//! use sins_rig::plan::{PlanError, ScheduleDesign};
//! use sins_rig::prelude::*;
//! use sins_rig::units::ARCMIN;
//!
//! let base = Scenario::paper(ImuErrors::navigation_grade(), PaperSchedule::default());
//! let model = ProcedureConfig::default();
//! let (short, long) = (ScheduleDesign::paper(30.0, 0.0), ScheduleDesign::paper(120.0, 0.0));
//! assert_eq!(short.schedule().steps.len(), 2 * 5 + 2 * 4 + 1); // 10 dwells, 9 turns
//! assert!(long.duration_s(&base) > short.duration_s(&base));
//! let h_short = short.predict(&base, &model)?.sigma("heading")?; // [rad]
//! let h_long = long.predict(&base, &model)?.sigma("heading")?;
//! assert!(h_long < h_short && h_short < 10.0 * ARCMIN);
//! # Ok::<(), PlanError>(())
//! ```

use std::f64::consts::PI;
use std::fmt;

use sins_core::error::Num;
use sins_core::procedure::{
    cramer_rao_bound, Bound, Design, ObservationModel, ProcedureConfig, ProcedureError, Series,
    MAX_POSITIONS,
};
use sins_core::units::{ARCMIN, ARCSEC, DEG, DEG_PER_HOUR, G0, MICRO_G};

use crate::error::RigError;
use crate::schedule::{PlatformAxis, Schedule, SeriesTag, Step, NO_SERIES};
use crate::sim::Scenario;

/// The shortest dwell at a position the planner considers \[s\].
pub const MIN_DWELL_S: f64 = 1.0;

/// What went wrong in planning.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum PlanError {
    /// The budget is not finite and positive.
    InvalidBudget {
        /// The budget \[s\].
        budget_s: f64,
    },
    /// No schedule of the family fits the budget (its turns and settling alone, with
    /// [`MIN_DWELL_S`] at every position, take longer).
    BudgetTooShort {
        /// The budget \[s\].
        budget_s: f64,
        /// The shortest schedule of the family \[s\].
        shortest_s: f64,
    },
    /// The family has no cell (an empty list), or a value out of range.
    InvalidFamily {
        /// Which field.
        what: &'static str,
        /// Its (first bad) value.
        value: f64,
    },
    /// A quantity name that is not in [`QUANTITIES`].
    UnknownQuantity {
        /// The name given.
        name: String,
    },
    /// A target that cannot be read (`NAME=VALUE UNIT`, e.g. `heading=1arcmin`).
    BadTarget {
        /// The text given.
        text: String,
        /// Why.
        reason: &'static str,
    },
    /// The target is not reached within the largest budget searched.
    Unreachable {
        /// The quantity.
        name: &'static str,
        /// The target σ (SI).
        target: f64,
        /// The best σ at `budget_s` (SI).
        best: f64,
        /// The largest budget tried \[s\].
        budget_s: f64,
    },
    /// The scenario is invalid.
    Rig(RigError),
    /// The bound failed (a configuration the estimator rejects).
    Procedure(ProcedureError),
}

impl fmt::Display for PlanError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PlanError::InvalidBudget { budget_s } => {
                write!(
                    f,
                    "the time budget must be finite and > 0 s (got {})",
                    Num(*budget_s)
                )
            }
            PlanError::BudgetTooShort {
                budget_s,
                shortest_s,
            } => write!(
                f,
                "a budget of {} s is too short: the shortest schedule of the family \
                 (turns, settling and {MIN_DWELL_S} s per position) takes {:.1} s",
                Num(*budget_s),
                Num(*shortest_s)
            ),
            PlanError::InvalidFamily { what, value } => {
                write!(f, "invalid schedule family: {what} = {}", Num(*value))
            }
            PlanError::UnknownQuantity { name } => write!(
                f,
                "unknown quantity '{name}' (known: heading, pitch, roll, gyro_bias_x, \
                 accel_bias_z, accel_scale_y, gyro_misalignment_xy, … see `sins plan --help`)"
            ),
            PlanError::BadTarget { text, reason } => {
                write!(f, "cannot read the target '{text}': {reason}")
            }
            PlanError::Unreachable {
                name,
                target,
                best,
                budget_s,
            } => {
                let (unit, si) = quantity_index(name).map_or(("(SI)", 1.0), quantity_unit);
                write!(
                    f,
                    "{name} σ = {} {unit} is not reached within {} s (the best schedule \
                     there gives {:.4} {unit})",
                    Num(target / si),
                    Num(*budget_s),
                    Num(best / si)
                )
            }
            PlanError::Rig(e) => write!(f, "{e}"),
            PlanError::Procedure(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for PlanError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            PlanError::Rig(e) => Some(e),
            PlanError::Procedure(e) => Some(e),
            _ => None,
        }
    }
}

impl From<RigError> for PlanError {
    fn from(e: RigError) -> Self {
        PlanError::Rig(e)
    }
}

impl From<ProcedureError> for PlanError {
    fn from(e: ProcedureError) -> Self {
        PlanError::Procedure(e)
    }
}

/// One schedule of the family: the paper's shape with its free choices
/// ([module docs](self)).
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct ScheduleDesign {
    /// Turns n of series 1, 2 and 3 (the third unused without series 3).
    pub n_turns: [usize; 3],
    /// Turn angle δ of the turns of series 1, 2 and 3 \[rad\].
    pub delta_rad: [f64; 3],
    /// Whether series 3 is run.
    pub series3: bool,
    /// The repositioning turn about OZ between series 1 and 2 \[rad\] (π: the paper's).
    pub reposition_rad: f64,
    /// The dwell at every position of series 1, 2 and 3 \[s\] (without
    /// [`position_dwell_s`](Self::position_dwell_s)).
    pub dwell_s: [f64; 3],
    /// The dwell at each position, `[series][position]` \[s\], when the positions of a
    /// series differ ([`ScheduleDesign::with_position_dwells`]); `None`: [`dwell_s`](Self::dwell_s).
    pub position_dwell_s: Option<[[f64; MAX_POSITIONS]; 3]>,
    /// Settling after every turn, before the next position \[s\] (a dwell in no series).
    pub settle_s: f64,
}

impl ScheduleDesign {
    /// The paper's schedule (δ = π/8, n = 4, two series, π between them) with `dwell_s` at
    /// every position and `settle_s` after every turn.
    pub fn paper(dwell_s: f64, settle_s: f64) -> Self {
        Self::new(4, PI / 8.0, false, PI, [dwell_s; 3], settle_s)
    }

    /// A design from its parts, with the same n and δ in every series.
    pub fn new(
        n_turns: usize,
        delta_rad: f64,
        series3: bool,
        reposition_rad: f64,
        dwell_s: [f64; 3],
        settle_s: f64,
    ) -> Self {
        ScheduleDesign {
            n_turns: [n_turns; 3],
            delta_rad: [delta_rad; 3],
            series3,
            reposition_rad,
            dwell_s,
            position_dwell_s: None,
            settle_s,
        }
    }

    /// The same design with `n_turns` turns of `delta_rad` in `series`.
    pub fn with_series_turns(mut self, series: Series, n_turns: usize, delta_rad: f64) -> Self {
        self.n_turns[series.index()] = n_turns;
        self.delta_rad[series.index()] = delta_rad;
        self
    }

    /// The same design with its own dwell at every position, `[series][position]` \[s\]
    /// (the entries beyond a series' n + 1 positions are unused).
    pub fn with_position_dwells(mut self, dwell_s: [[f64; MAX_POSITIONS]; 3]) -> Self {
        self.position_dwell_s = Some(dwell_s);
        self
    }

    /// The number of series (2 or 3).
    pub fn n_series(&self) -> usize {
        if self.series3 {
            3
        } else {
            2
        }
    }

    /// Whether every series run has the same n and δ.
    pub fn uniform_turns(&self) -> bool {
        (1..self.n_series())
            .all(|k| self.n_turns[k] == self.n_turns[0] && self.delta_rad[k] == self.delta_rad[0])
    }

    /// The number of positions of series `k` (0, 1, 2): n + 1.
    pub fn positions(&self, k: usize) -> usize {
        self.n_turns[k] + 1
    }

    /// The dwell at position `i` of series `k` (0, 1, 2) \[s\].
    pub fn dwell_at(&self, k: usize, i: usize) -> f64 {
        match &self.position_dwell_s {
            Some(d) => d[k][i],
            None => self.dwell_s[k],
        }
    }

    /// The dwells of series `k` (0, 1, 2), one per position \[s\].
    pub fn series_dwells(&self, k: usize) -> Vec<f64> {
        (0..self.positions(k))
            .map(|i| self.dwell_at(k, i))
            .collect()
    }

    /// The steps: series 1 (dwell, n × (turn δ about OZ, settle, dwell)), the repositioning
    /// turn about OZ and its settling, series 2 about OX, optionally series 3 about OZ (its
    /// first position the last one of series 2). Settling dwells are in no series.
    pub fn schedule(&self) -> Schedule {
        let mut steps = Vec::new();
        let settle = |steps: &mut Vec<Step>| {
            if self.settle_s > 0.0 {
                steps.push(Step::dwell(self.settle_s, NO_SERIES));
            }
        };
        let series = |steps: &mut Vec<Step>, axis, tag: SeriesTag, k: usize| {
            steps.push(Step::dwell(self.dwell_at(k, 0), tag));
            for i in 1..=self.n_turns[k] {
                steps.push(Step::turn(axis, self.delta_rad[k], tag));
                settle(steps);
                steps.push(Step::dwell(self.dwell_at(k, i), tag));
            }
        };
        series(&mut steps, PlatformAxis::Z, SeriesTag::ONE, 0);
        if self.reposition_rad != 0.0 {
            steps.push(Step::turn(PlatformAxis::Z, self.reposition_rad, NO_SERIES));
            settle(&mut steps);
        }
        series(&mut steps, PlatformAxis::X, SeriesTag::TWO, 1);
        if self.series3 {
            series(&mut steps, PlatformAxis::Z, SeriesTag::THREE, 2);
        }
        Schedule::new(steps)
    }

    /// The time the schedule takes on the scenario's turntable \[s\].
    pub fn duration_s(&self, base: &Scenario) -> f64 {
        self.overhead_s(base) + self.dwell_total_s()
    }

    /// The time of the turns and the settling \[s\].
    fn overhead_s(&self, base: &Scenario) -> f64 {
        let t = &base.turntable;
        let mut o: f64 = (0..self.n_series())
            .map(|k| {
                self.n_turns[k] as f64 * (t.profile(self.delta_rad[k]).duration_s() + self.settle_s)
            })
            .sum();
        if self.reposition_rad != 0.0 {
            o += t.profile(self.reposition_rad).duration_s() + self.settle_s;
        }
        o
    }

    /// The total averaged time \[s\].
    fn dwell_total_s(&self) -> f64 {
        (0..self.n_series())
            .map(|k| {
                (0..self.positions(k))
                    .map(|i| self.dwell_at(k, i))
                    .sum::<f64>()
            })
            .sum()
    }

    /// The scenario `base` with this schedule.
    pub fn scenario(&self, base: &Scenario) -> Scenario {
        Scenario {
            schedule: self.schedule(),
            ..base.clone()
        }
    }

    /// The predicted σ of this schedule on `base` (its IMU, turntable, site, initial
    /// platform) with the estimator configured from `model` ([`Scenario::procedure_config`]).
    pub fn predict(
        &self,
        base: &Scenario,
        model: &ProcedureConfig,
    ) -> Result<Prediction, PlanError> {
        let sc = self.scenario(base);
        let cfg = plan_config(&sc, model)?;
        let c0 = initial_attitude(base)?;
        let b = self.bound_with(base, &cfg, &c0)?;
        Ok(Prediction::new(b, &cfg))
    }

    fn bound_with(
        &self,
        base: &Scenario,
        cfg: &ProcedureConfig,
        c0: &nalgebra::Matrix3<f64>,
    ) -> Result<Bound, PlanError> {
        let profile = |k: usize| base.turntable.profile(self.delta_rad[k]).duration_s();
        let mut d = Design::new(*c0, self.dwell_s[0], profile(0))
            .with_series_dwells(self.dwell_s)
            .with_series_turn_times([profile(0), profile(1), profile(2)])
            .with_settle(self.settle_s);
        if let Some(p) = self.position_dwell_s {
            d = d.with_position_dwells(p);
        }
        Ok(cramer_rao_bound(cfg, &d)?)
    }
}

/// The estimator's configuration of `sc` on top of `model` as the planner and `sins mc` use
/// it: the joint model's bound, no turn check.
fn plan_config(sc: &Scenario, model: &ProcedureConfig) -> Result<ProcedureConfig, PlanError> {
    let mut base = *model;
    base.model = ObservationModel::Joint;
    base.turn_check_rtol = None;
    Ok(sc.procedure_config(base)?)
}

/// The true attitude ONHE → sensor at the first position: C = Q P₀.
fn initial_attitude(base: &Scenario) -> Result<nalgebra::Matrix3<f64>, PlanError> {
    let p0 = base.turntable.initial_platform(&base.initial_platform)?;
    Ok(base.turntable.q_sensor_from_platform * p0)
}

/// The quantities a plan predicts, in [`Prediction::sigmas`] order: the attitude at the last
/// position, then the sensor parameters as `sins mc` names them.
pub const QUANTITIES: [&str; 36] = [
    "heading",
    "pitch",
    "roll",
    "gyro_bias_x",
    "gyro_bias_y",
    "gyro_bias_z",
    "accel_bias_x",
    "accel_bias_y",
    "accel_bias_z",
    "accel_scale_x",
    "accel_scale_y",
    "accel_scale_z",
    "gyro_scale_x",
    "gyro_scale_y",
    "gyro_scale_z",
    "gyro_misalignment_xy",
    "gyro_misalignment_xz",
    "gyro_misalignment_yx",
    "gyro_misalignment_yz",
    "gyro_misalignment_zx",
    "gyro_misalignment_zy",
    "accel_misalignment_xy",
    "accel_misalignment_xz",
    "accel_misalignment_yx",
    "accel_misalignment_yz",
    "accel_misalignment_zx",
    "accel_misalignment_zy",
    "gyro_g_sensitivity_xx",
    "gyro_g_sensitivity_xy",
    "gyro_g_sensitivity_xz",
    "gyro_g_sensitivity_yx",
    "gyro_g_sensitivity_yy",
    "gyro_g_sensitivity_yz",
    "gyro_g_sensitivity_zx",
    "gyro_g_sensitivity_zy",
    "gyro_g_sensitivity_zz",
];

/// The display unit of quantity `i` of [`QUANTITIES`] and its size in SI.
pub fn quantity_unit(i: usize) -> (&'static str, f64) {
    match i {
        0..=2 => ("arcmin", ARCMIN),
        3..=5 => ("deg/h", DEG_PER_HOUR),
        6..=8 => ("ug", MICRO_G),
        9..=14 => ("ppm", 1e-6),
        15..=26 => ("urad", 1e-6),
        _ => ("deg/h/g", DEG_PER_HOUR / G0),
    }
}

/// The index of a quantity in [`QUANTITIES`].
pub fn quantity_index(name: &str) -> Result<usize, PlanError> {
    QUANTITIES
        .iter()
        .position(|q| *q == name)
        .ok_or_else(|| PlanError::UnknownQuantity { name: name.into() })
}

/// One predicted σ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sigma {
    /// The quantity ([`QUANTITIES`]).
    pub name: &'static str,
    /// The bound σ (SI: rad, rad/s, m/s², 1, rad per … as the quantity).
    pub sigma_si: f64,
    /// The datasheet prior σ of a sensor parameter (SI); `None` for the attitude or a flat
    /// prior; `Some(0)` for a parameter known zero (not estimated).
    pub prior_si: Option<f64>,
}

/// The predicted σ of a schedule: the bound and its values by name.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prediction {
    /// The Cramér–Rao bound.
    pub bound: Bound,
    /// Every quantity of [`QUANTITIES`], in order.
    pub sigmas: [Sigma; 36],
}

impl Prediction {
    /// The σ of `bound` by name, with the priors of `cfg`.
    pub fn new(bound: Bound, cfg: &ProcedureConfig) -> Self {
        let b = &bound;
        let p = &cfg.priors;
        let mut v: [(f64, Option<f64>); 36] = [(0.0, None); 36];
        v[0].0 = b.euler_std.heading_rad;
        v[1].0 = b.euler_std.pitch_rad;
        v[2].0 = b.euler_std.roll_rad;
        for j in 0..3 {
            v[3 + j] = (b.gyro_bias_rad_s[j], p.gyro_bias_rad_s);
            v[6 + j] = (b.accel_bias_m_s2[j], p.accel_bias_m_s2);
            v[9 + j] = (b.accel_scale[j], p.accel_scale);
            v[12 + j] = (b.gyro_scale[j], p.gyro_scale);
        }
        for k in 0..6 {
            v[15 + k] = (b.gyro_misalignment_rad[k], p.gyro_misalignment_rad);
            v[21 + k] = (b.accel_misalignment_rad[k], p.accel_misalignment_rad);
        }
        for k in 0..9 {
            v[27 + k] = (b.gyro_g_sensitivity[k], p.gyro_g_sensitivity_rad_s_per_m_s2);
        }
        let sigmas = std::array::from_fn(|i| Sigma {
            name: QUANTITIES[i],
            sigma_si: v[i].0,
            prior_si: v[i].1,
        });
        Prediction { bound, sigmas }
    }

    /// The σ of quantity `name` (SI).
    pub fn sigma(&self, name: &str) -> Result<f64, PlanError> {
        Ok(self.sigmas[quantity_index(name)?].sigma_si)
    }

    /// The value of `criterion` (smaller is better): a σ in SI, or the mean log ratio of
    /// [`Criterion::All`].
    pub fn criterion(&self, criterion: &Criterion) -> f64 {
        match criterion {
            Criterion::Sigma(i) => self.sigmas[*i].sigma_si,
            Criterion::All => {
                let (sum, n) = self
                    .sigmas
                    .iter()
                    .enumerate()
                    .filter_map(|(i, s)| match s.prior_si {
                        Some(p) if p > 0.0 && s.sigma_si > 0.0 => Some((s.sigma_si / p).ln()),
                        // The attitude has no prior: its σ in rad (a fixed unit only shifts
                        // the criterion), so a schedule that loses heading is never chosen.
                        _ if i < 3 && s.sigma_si > 0.0 => Some(s.sigma_si.ln()),
                        _ => None,
                    })
                    .fold((0.0, 0usize), |(a, n), x| (a + x, n + 1));
                if n == 0 {
                    0.0
                } else {
                    sum / n as f64
                }
            }
        }
    }
}

/// What the planner minimises ([module docs](self#criteria)).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Criterion {
    /// The σ of quantity `QUANTITIES[i]`.
    Sigma(usize),
    /// The mean of ln(σ / prior σ) over the sensor parameters with a prior and of ln σ \[rad\]
    /// of the attitude.
    All,
}

impl Criterion {
    /// The heading σ.
    pub const HEADING: Criterion = Criterion::Sigma(0);

    /// `"heading"`, a quantity name, or `"all"`.
    pub fn parse(s: &str) -> Result<Criterion, PlanError> {
        if s == "all" {
            Ok(Criterion::All)
        } else {
            Ok(Criterion::Sigma(quantity_index(s)?))
        }
    }

    /// The name (`"all"` or the quantity).
    pub fn name(&self) -> &'static str {
        match self {
            Criterion::Sigma(i) => QUANTITIES[*i],
            Criterion::All => "all",
        }
    }
}

/// A target σ of one quantity: `heading=1arcmin`, `accel_bias_x=5ug`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Target {
    /// Index in [`QUANTITIES`].
    pub quantity: usize,
    /// The σ to reach (SI).
    pub sigma_si: f64,
}

impl Target {
    /// Reads `NAME=VALUE UNIT`. Units: arcmin, arcsec, deg, mrad, urad, rad (angles); deg/h
    /// (gyro bias); ug, mg, m/s2 (accelerometer bias); ppm (scale factors); deg/h/g; or none
    /// (SI).
    pub fn parse(text: &str) -> Result<Target, PlanError> {
        let bad = |reason| PlanError::BadTarget {
            text: text.into(),
            reason,
        };
        let (name, value) = text
            .split_once('=')
            .ok_or_else(|| bad("expected NAME=VALUE, e.g. heading=1arcmin"))?;
        let quantity = quantity_index(name.trim())?;
        let v = value.trim();
        let split = v
            .find(|c: char| !(c.is_ascii_digit() || matches!(c, '.' | 'e' | 'E' | '-' | '+')))
            .unwrap_or(v.len());
        let (num, unit) = v.split_at(split);
        let x: f64 = num.parse().map_err(|_| bad("the value is not a number"))?;
        let scale =
            match unit.trim() {
                "" => 1.0,
                "arcmin" | "′" => ARCMIN,
                "arcsec" | "″" => ARCSEC,
                "deg" | "°" => DEG,
                "mrad" => 1e-3,
                "urad" | "µrad" => 1e-6,
                "rad" => 1.0,
                "deg/h" => DEG_PER_HOUR,
                "ug" | "µg" => MICRO_G,
                "mg" => 1e3 * MICRO_G,
                "m/s2" | "m/s²" => 1.0,
                "ppm" => 1e-6,
                "deg/h/g" => DEG_PER_HOUR / G0,
                _ => return Err(bad(
                    "unknown unit (arcmin, arcsec, deg, mrad, urad, deg/h, ug, mg, ppm, deg/h/g)",
                )),
            };
        let sigma_si = x * scale;
        if !(sigma_si.is_finite() && sigma_si > 0.0) {
            return Err(bad("the value must be finite and > 0"));
        }
        Ok(Target { quantity, sigma_si })
    }
}

/// The grid of discrete choices the planner enumerates ([module docs](self)).
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct PlanFamily {
    /// Turns per series n to try.
    pub n_turns: Vec<usize>,
    /// Turn angles δ to try \[rad\].
    pub delta_rad: Vec<f64>,
    /// Whether to try without and with series 3 (`[false]`: two series only).
    pub series3: Vec<bool>,
    /// Repositioning turns about OZ between series 1 and 2 to try \[rad\].
    pub reposition_rad: Vec<f64>,
    /// Whether the dwell of series 1 against series 2 and 3 is optimised (`false`: equal
    /// dwell everywhere).
    pub split_dwell: bool,
    /// Settling after every turn \[s\].
    pub settle_s: f64,
    /// Golden-section steps of the dwell split per cell.
    pub split_steps: usize,
    /// Whether each series may have its own n and δ (from the lists above): after the cells
    /// with one n and δ, a coordinate descent over each series' own (n, δ).
    pub per_series_turns: bool,
    /// Whether the positions of a series may have their own dwells: a last coordinate descent
    /// over the dwell of every position of the best schedule, the total kept.
    pub per_position_dwell: bool,
    /// Rounds of each coordinate descent (over the series, over the positions).
    pub refine_rounds: usize,
}

impl Default for PlanFamily {
    /// n ∈ 2..=6, δ ∈ {π/8, π/6, π/4, π/3, π/2}, series 3 off and on, repositioning π or π/2,
    /// split dwell with 8 golden-section steps, no settling; own n and δ per series and own
    /// dwell per position, one round of descent each.
    fn default() -> Self {
        PlanFamily {
            n_turns: (2..=6).collect(),
            delta_rad: vec![PI / 8.0, PI / 6.0, PI / 4.0, PI / 3.0, PI / 2.0],
            series3: vec![false, true],
            reposition_rad: vec![PI, PI / 2.0],
            split_dwell: true,
            settle_s: 0.0,
            split_steps: 8,
            per_series_turns: true,
            per_position_dwell: true,
            refine_rounds: 1,
        }
    }
}

impl PlanFamily {
    /// A family of the single paper cell (δ = π/8, n = 4, two series, π), equal dwell.
    pub fn paper_only() -> Self {
        PlanFamily {
            n_turns: vec![4],
            delta_rad: vec![PI / 8.0],
            series3: vec![false],
            reposition_rad: vec![PI],
            split_dwell: false,
            per_series_turns: false,
            per_position_dwell: false,
            ..Default::default()
        }
    }

    /// The family with one n and δ for every series and one dwell per series (the grid and
    /// the split alone, no coordinate descent).
    pub fn uniform(mut self) -> Self {
        self.per_series_turns = false;
        self.per_position_dwell = false;
        self
    }

    fn validate(&self) -> Result<(), PlanError> {
        let bad = |what, value: f64| Err(PlanError::InvalidFamily { what, value });
        if self.n_turns.is_empty() || self.delta_rad.is_empty() || self.series3.is_empty() {
            return bad("n_turns, delta_rad, series3 (an empty list)", 0.0);
        }
        if self.reposition_rad.is_empty() {
            return bad("reposition_rad (an empty list)", 0.0);
        }
        if let Some(&n) = self
            .n_turns
            .iter()
            .find(|&&n| n == 0 || n > sins_core::procedure::MAX_TURNS)
        {
            return bad("n_turns", n as f64);
        }
        if let Some(&d) = self
            .delta_rad
            .iter()
            .find(|d| !(d.is_finite() && d.abs() > 1e-6 && d.abs() < PI))
        {
            return bad("delta_rad", d);
        }
        if let Some(&r) = self.reposition_rad.iter().find(|r| !r.is_finite()) {
            return bad("reposition_rad", r);
        }
        if !(self.settle_s.is_finite() && self.settle_s >= 0.0) {
            return bad("settle_s", self.settle_s);
        }
        if self.split_steps > 64 {
            return bad("split_steps", self.split_steps as f64);
        }
        if self.refine_rounds > 16 {
            return bad("refine_rounds", self.refine_rounds as f64);
        }
        Ok(())
    }
}

/// A planned schedule and what it predicts, beside the paper's at the same budget.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// The budget \[s\].
    pub budget_s: f64,
    /// What was minimised.
    pub criterion: Criterion,
    /// The best design.
    pub design: ScheduleDesign,
    /// Its predicted σ.
    pub prediction: Prediction,
    /// The paper's schedule filling the same budget (equal dwell, the same settling), when it
    /// fits.
    pub paper: Option<(ScheduleDesign, Prediction)>,
    /// How many bounds were evaluated.
    pub evaluations: usize,
    /// Cells of the family the bound cannot evaluate (more positions than
    /// [`sins_core::procedure::MAX_FIXED_POSITIONS`]), left out.
    pub skipped_cells: usize,
}

impl Plan {
    /// The best design's schedule (what `sins simulate --schedule` runs).
    pub fn schedule(&self) -> Schedule {
        self.design.schedule()
    }
}

/// The designs of one cell for a dwell-time share `u` of series 1.
struct Cell {
    proto: ScheduleDesign,
    dwell_total_s: f64,
    cfg: ProcedureConfig,
}

impl Cell {
    /// Positions of series 1, and of series 2 and 3 together.
    fn positions(&self) -> (f64, f64) {
        let d = &self.proto;
        let others: usize = (1..d.n_series()).map(|k| d.positions(k)).sum();
        (d.positions(0) as f64, others as f64)
    }

    fn design(&self, u: f64) -> ScheduleDesign {
        let (p1, others) = self.positions();
        let d1 = u * self.dwell_total_s / p1;
        let d2 = (1.0 - u) * self.dwell_total_s / others;
        ScheduleDesign {
            dwell_s: [d1, d2, d2],
            position_dwell_s: None,
            ..self.proto
        }
    }
}

/// The search state: the best design so far and the counts.
struct Search<'a> {
    base: &'a Scenario,
    model: &'a ProcedureConfig,
    c0: nalgebra::Matrix3<f64>,
    criterion: Criterion,
    budget_s: f64,
    best: Option<(f64, ScheduleDesign, Bound, ProcedureConfig)>,
    evaluations: usize,
    skipped: usize,
    shortest_s: f64,
}

impl Search<'_> {
    /// The criterion of `d` (∞ when not finite), recorded if best.
    fn eval(&mut self, d: &ScheduleDesign, cfg: &ProcedureConfig) -> Result<f64, PlanError> {
        let b = d.bound_with(self.base, cfg, &self.c0)?;
        self.evaluations += 1;
        let v = Prediction::new(b, cfg).criterion(&self.criterion);
        if !v.is_finite() {
            return Ok(f64::INFINITY);
        }
        if self.best.as_ref().is_none_or(|(bv, ..)| v < *bv) {
            self.best = Some((v, *d, b, *cfg));
        }
        Ok(v)
    }

    fn best_design(&self) -> Option<ScheduleDesign> {
        self.best.as_ref().map(|(_, d, ..)| *d)
    }

    /// The cell of `proto`'s turns (its dwells are replaced): the equal-dwell point and, with
    /// `split`, the golden-section search of the dwell share of series 1. A cell that does not
    /// fit the budget, or that the bound's fixed-size path cannot judge, is left out.
    fn cell(&mut self, proto: ScheduleDesign, split: bool, steps: usize) -> Result<(), PlanError> {
        let proto = ScheduleDesign {
            dwell_s: [MIN_DWELL_S; 3],
            position_dwell_s: None,
            ..proto
        };
        let min_s = proto.duration_s(self.base);
        self.shortest_s = self.shortest_s.min(min_s);
        if min_s > self.budget_s {
            return Ok(());
        }
        let cfg = plan_config(&proto.scenario(self.base), self.model)?;
        let cell = Cell {
            proto,
            dwell_total_s: self.budget_s - proto.overhead_s(self.base),
            cfg,
        };
        // Shares that keep every dwell ≥ MIN_DWELL_S.
        let (p1, others) = cell.positions();
        let u_lo = p1 * MIN_DWELL_S / cell.dwell_total_s;
        let u_hi = 1.0 - others * MIN_DWELL_S / cell.dwell_total_s;
        let u_eq = (p1 / (p1 + others)).clamp(u_lo, u_hi);
        match self.eval(&cell.design(u_eq), &cell.cfg) {
            // A cell beyond the bound's fixed-size path (more than MAX_FIXED_POSITIONS
            // positions) is outside the family it can judge.
            Err(PlanError::Procedure(ProcedureError::TooManyUnknowns { .. })) => {
                self.skipped += 1;
                return Ok(());
            }
            r => {
                r?;
            }
        }
        if split && u_hi > u_lo {
            golden_section(u_lo, u_hi, steps, &mut |u| {
                self.eval(&cell.design(u), &cell.cfg)
            })?;
        }
        Ok(())
    }

    /// Coordinate descent over each series' own n and δ from the best design, every candidate
    /// a cell with its split searched.
    fn refine_series_turns(&mut self, family: &PlanFamily) -> Result<(), PlanError> {
        for _ in 0..family.refine_rounds {
            let Some(start) = self.best_design() else {
                return Ok(());
            };
            for k in 0..start.n_series() {
                let Some(cur) = self.best_design() else {
                    return Ok(());
                };
                for &n in &family.n_turns {
                    for &delta in &family.delta_rad {
                        if (n, delta) != (cur.n_turns[k], cur.delta_rad[k]) {
                            let series = [Series::One, Series::Two, Series::Three][k];
                            let proto = cur.with_series_turns(series, n, delta);
                            self.cell(proto, family.split_dwell, family.split_steps)?;
                        }
                    }
                }
            }
            if self.best_design() == Some(start) {
                break;
            }
        }
        Ok(())
    }

    /// Coordinate descent over the dwell of every position of the best design: position j's
    /// dwell scaled by f (golden-section search on ln f within [¼, 4]), the other positions'
    /// scaled to keep the total, every dwell ≥ [`MIN_DWELL_S`].
    fn refine_position_dwells(&mut self, family: &PlanFamily) -> Result<(), PlanError> {
        let Some((_, start, _, cfg)) = self.best else {
            return Ok(());
        };
        let total = start.dwell_total_s();
        let mut dw = [[0.0; MAX_POSITIONS]; 3];
        for (k, row) in dw.iter_mut().enumerate().take(start.n_series()) {
            for (i, x) in row.iter_mut().enumerate().take(start.positions(k)) {
                *x = start.dwell_at(k, i);
            }
        }
        let slots: Vec<(usize, usize)> = (0..start.n_series())
            .flat_map(|k| (0..start.positions(k)).map(move |i| (k, i)))
            .collect();
        let scaled = |dw: &[[f64; MAX_POSITIONS]; 3], (k, i): (usize, usize), f: f64| {
            let mut out = *dw;
            let dj = dw[k][i];
            let rest = (total - f * dj) / (total - dj);
            for &(a, b) in &slots {
                out[a][b] *= rest;
            }
            out[k][i] = f * dj;
            out
        };
        for _ in 0..family.refine_rounds {
            let before = self.best_design();
            for &j in &slots {
                let (k, i) = j;
                let dj = dw[k][i];
                let min_other = slots
                    .iter()
                    .filter(|&&s| s != j)
                    .map(|&(a, b)| dw[a][b])
                    .fold(f64::INFINITY, f64::min);
                // f·dj ≥ MIN and (total − f·dj)/(total − dj)·min_other ≥ MIN.
                let f_hi = (total - (total - dj) * MIN_DWELL_S / min_other) / dj;
                let (lo, hi) = ((MIN_DWELL_S / dj).max(0.25).ln(), f_hi.min(4.0).ln());
                if !(hi > lo) {
                    continue;
                }
                let cur = dw;
                golden_section(lo, hi, family.split_steps, &mut |lnf| {
                    let d = start.with_position_dwells(scaled(&cur, j, lnf.exp()));
                    self.eval(&d, &cfg)
                })?;
                if let Some(p) = self.best_design().and_then(|d| d.position_dwell_s) {
                    dw = p;
                }
            }
            if self.best_design() == before {
                break;
            }
        }
        Ok(())
    }
}

/// The best schedule of `family` for `criterion` within `budget_s` on `base` (its IMU,
/// turntable with its accuracy, site, initial platform; its schedule is replaced), with the
/// estimator configured from `model` (turn source etc.; the joint model is always used).
///
/// Errors: [`PlanError::InvalidBudget`], [`PlanError::BudgetTooShort`],
/// [`PlanError::InvalidFamily`], and the scenario's or the bound's errors.
pub fn plan(
    base: &Scenario,
    model: &ProcedureConfig,
    family: &PlanFamily,
    criterion: Criterion,
    budget_s: f64,
) -> Result<Plan, PlanError> {
    if !(budget_s.is_finite() && budget_s > 0.0) {
        return Err(PlanError::InvalidBudget { budget_s });
    }
    family.validate()?;
    base.validate()?;
    let c0 = initial_attitude(base)?;
    let mut search = Search {
        base,
        model,
        c0,
        criterion,
        budget_s,
        best: None,
        evaluations: 0,
        skipped: 0,
        shortest_s: f64::INFINITY,
    };
    // The grid of cells with one n and δ in every series.
    for &series3 in &family.series3 {
        for &n_turns in &family.n_turns {
            for &delta_rad in &family.delta_rad {
                for &reposition_rad in &family.reposition_rad {
                    let proto = ScheduleDesign::new(
                        n_turns,
                        delta_rad,
                        series3,
                        reposition_rad,
                        [MIN_DWELL_S; 3],
                        family.settle_s,
                    );
                    search.cell(proto, family.split_dwell, family.split_steps)?;
                }
            }
        }
    }
    if family.per_series_turns {
        search.refine_series_turns(family)?;
    }
    if family.per_position_dwell {
        search.refine_position_dwells(family)?;
    }
    let Some((_, design, bound, cfg)) = search.best else {
        return Err(PlanError::BudgetTooShort {
            budget_s,
            shortest_s: search.shortest_s,
        });
    };
    let paper = paper_at(base, model, budget_s, family.settle_s, &c0)?;
    Ok(Plan {
        budget_s,
        criterion,
        design,
        prediction: Prediction::new(bound, &cfg),
        paper,
        evaluations: search.evaluations,
        skipped_cells: search.skipped,
    })
}

/// The paper's schedule filling `budget_s` (equal dwell), `None` when it does not fit.
fn paper_at(
    base: &Scenario,
    model: &ProcedureConfig,
    budget_s: f64,
    settle_s: f64,
    c0: &nalgebra::Matrix3<f64>,
) -> Result<Option<(ScheduleDesign, Prediction)>, PlanError> {
    let proto = ScheduleDesign::paper(1.0, settle_s);
    let dwell = (budget_s - proto.overhead_s(base)) / (2.0 * proto.positions(0) as f64);
    if dwell < MIN_DWELL_S {
        return Ok(None);
    }
    let d = ScheduleDesign::paper(dwell, settle_s);
    let cfg = plan_config(&d.scenario(base), model)?;
    let b = d.bound_with(base, &cfg, c0)?;
    Ok(Some((d, Prediction::new(b, &cfg))))
}

/// Golden-section search of `f` on `[lo, hi]` with `steps` reductions (the evaluations are
/// what matters: `f` records the best point itself).
fn golden_section(
    lo: f64,
    hi: f64,
    steps: usize,
    f: &mut impl FnMut(f64) -> Result<f64, PlanError>,
) -> Result<(), PlanError> {
    const R: f64 = 0.618_033_988_749_894_9;
    let (mut a, mut b) = (lo, hi);
    let mut x1 = b - R * (b - a);
    let mut x2 = a + R * (b - a);
    let mut f1 = f(x1)?;
    let mut f2 = f(x2)?;
    for _ in 0..steps {
        if f1 <= f2 {
            b = x2;
            x2 = x1;
            f2 = f1;
            x1 = b - R * (b - a);
            f1 = f(x1)?;
        } else {
            a = x1;
            x1 = x2;
            f1 = f2;
            x2 = a + R * (b - a);
            f2 = f(x2)?;
        }
    }
    Ok(())
}

/// The shortest budget (whole seconds) at which the best schedule of `family` for the
/// target's quantity reaches `target`, searched up to `max_budget_s`, and the plan there.
/// The budget returned reaches the target and one second less does not (bisection on whole
/// seconds between a budget that does not reach it and one that does).
///
/// Errors: [`PlanError::Unreachable`] when even `max_budget_s` does not reach it, and those
/// of [`plan`].
pub fn shortest_budget(
    base: &Scenario,
    model: &ProcedureConfig,
    family: &PlanFamily,
    target: Target,
    max_budget_s: f64,
) -> Result<Plan, PlanError> {
    if !(max_budget_s.is_finite() && max_budget_s > 0.0) {
        return Err(PlanError::InvalidBudget {
            budget_s: max_budget_s,
        });
    }
    let criterion = Criterion::Sigma(target.quantity);
    // A budget below the shortest schedule reaches nothing; find where the family starts.
    let start = plan(base, model, family, criterion, max_budget_s.ceil())?;
    let best = start.prediction.criterion(&criterion);
    if best > target.sigma_si {
        return Err(PlanError::Unreachable {
            name: QUANTITIES[target.quantity],
            target: target.sigma_si,
            best,
            budget_s: max_budget_s.ceil(),
        });
    }
    let meets = |b: f64| -> Result<Option<Plan>, PlanError> {
        match plan(base, model, family, criterion, b) {
            Ok(p) if p.prediction.criterion(&criterion) <= target.sigma_si => Ok(Some(p)),
            Ok(_) | Err(PlanError::BudgetTooShort { .. }) => Ok(None),
            Err(e) => Err(e),
        }
    };
    // Invariant: `lo` does not reach the target (or fits nothing), `hi` does.
    let (mut lo, mut hi, mut at_hi) = (0.0f64, max_budget_s.ceil(), start);
    // Doubling from below first: targets are usually met far below the largest budget.
    let mut probe = 60.0f64;
    while probe < hi {
        match meets(probe)? {
            Some(p) => {
                hi = probe;
                at_hi = p;
                break;
            }
            None => {
                lo = probe;
                probe *= 2.0;
            }
        }
    }
    while hi - lo > 1.0 {
        let mid = ((lo + hi) / 2.0).floor();
        match meets(mid)? {
            Some(p) => {
                hi = mid;
                at_hi = p;
            }
            None => lo = mid,
        }
    }
    Ok(at_hi)
}

/// One row of a plan's table, in display units ([`quantity_unit`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanRow {
    /// The quantity ([`QUANTITIES`]).
    pub name: &'static str,
    /// Its display unit (`"arcmin"`, `"deg/h"`, `"ug"`, `"ppm"`, `"urad"`, `"deg/h/g"`).
    pub unit: &'static str,
    /// The plan's predicted σ.
    pub plan: f64,
    /// The paper's schedule's predicted σ at the same budget (NaN when it does not fit).
    pub paper: f64,
    /// The datasheet prior σ (NaN for the attitude or a flat prior; 0 for a term known zero).
    pub prior: f64,
}

impl Plan {
    /// The predicted σ of every quantity, the plan's beside the paper's, in display units.
    pub fn table(&self) -> Vec<PlanRow> {
        (0..QUANTITIES.len())
            .map(|i| {
                let (unit, si) = quantity_unit(i);
                let s = &self.prediction.sigmas[i];
                PlanRow {
                    name: s.name,
                    unit,
                    plan: s.sigma_si / si,
                    paper: self
                        .paper
                        .as_ref()
                        .map_or(f64::NAN, |(_, p)| p.sigmas[i].sigma_si / si),
                    prior: s.prior_si.map_or(f64::NAN, |p| p / si),
                }
            })
            .collect()
    }
}

/// Reads an IMU error model ([`crate::imu::ImuErrors`], SI fields) from a `.toml` or `.json`
/// file.
pub fn imu_from_path(path: impl AsRef<std::path::Path>) -> Result<crate::imu::ImuErrors, RigError> {
    let (text, is_json) = crate::read_text(path.as_ref())?;
    let imu: crate::imu::ImuErrors = if is_json {
        serde_json::from_str(&text).map_err(|e| RigError::Parse {
            format: "json",
            message: e.to_string(),
        })?
    } else {
        toml::from_str(&text).map_err(|e| RigError::Parse {
            format: "toml",
            message: e.to_string(),
        })?
    };
    imu.validate()?;
    Ok(imu)
}
