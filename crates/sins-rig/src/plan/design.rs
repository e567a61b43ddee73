//! One schedule of the family ([`ScheduleDesign`]): its steps, its duration on a turntable
//! and its predicted σ.

use std::f64::consts::PI;

use sins_core::procedure::{
    cramer_rao_bound, Bound, Design, ObservationModel, ProcedureConfig, Series, MAX_POSITIONS,
};

use super::{PlanError, Prediction};
use crate::schedule::{PlatformAxis, Schedule, SeriesTag, Step, NO_SERIES};
use crate::sim::Scenario;

/// One schedule of the family: the paper's shape with its free choices
/// ([module docs](super)).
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
    pub(super) fn overhead_s(&self, base: &Scenario) -> f64 {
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
    pub(super) fn dwell_total_s(&self) -> f64 {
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

    pub(super) fn bound_with(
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
pub(super) fn plan_config(
    sc: &Scenario,
    model: &ProcedureConfig,
) -> Result<ProcedureConfig, PlanError> {
    let mut base = *model;
    base.model = ObservationModel::Joint;
    base.turn_check_rtol = None;
    Ok(sc.procedure_config(base)?)
}

/// The true attitude ONHE → sensor at the first position: C = Q P₀.
pub(super) fn initial_attitude(base: &Scenario) -> Result<nalgebra::Matrix3<f64>, PlanError> {
    let p0 = base.turntable.initial_platform(&base.initial_platform)?;
    Ok(base.turntable.q_sensor_from_platform * p0)
}
