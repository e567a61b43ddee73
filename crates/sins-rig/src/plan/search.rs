//! The search ([module docs](super#the-optimiser-and-why)): the family's grid of cells, the
//! dwell split in each, the coordinate descents, and the shortest budget that reaches a target.

use std::f64::consts::PI;

use sins_core::procedure::{Bound, ProcedureConfig, ProcedureError, Series, MAX_POSITIONS};

use super::design::{initial_attitude, plan_config};
use super::{
    quantity_unit, Criterion, PlanError, Prediction, ScheduleDesign, Target, MIN_DWELL_S,
    QUANTITIES,
};
use crate::schedule::Schedule;
use crate::sim::Scenario;

/// The grid of discrete choices the planner enumerates ([module docs](super)).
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
