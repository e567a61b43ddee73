//! `plan(...)`: schedule design from the Cramér–Rao bound ([`sins_rig::plan`]) — the best
//! schedule within a time budget (or the shortest budget for a target), its predicted σ beside
//! the paper's schedule at the same budget.

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use sins_core::frame::Site;
use sins_core::procedure::ProcedureConfig;
use sins_core::units::DEG;
use sins_rig::imu::ImuErrors;
use sins_rig::plan::{
    imu_from_path, plan as rig_plan, quantity_unit, shortest_budget, Criterion, PlanError,
    PlanFamily, ScheduleDesign, Target, QUANTITIES,
};
use sins_rig::schedule::PaperSchedule;
use sins_rig::sim::Scenario;
use sins_rig::turntable::TurntableErrors;

use crate::errors::{procedure_err, ConfigError, Error, Result};

impl From<PlanError> for Error {
    fn from(e: PlanError) -> Self {
        match e {
            PlanError::Rig(r) => Error::from(r),
            PlanError::Procedure(p) => Error::from(procedure_err(&p)),
            other => Error::from(ConfigError::new_err(other.to_string())),
        }
    }
}

fn imu_of(s: &str) -> Result<ImuErrors> {
    Ok(match s {
        "navigation" => ImuErrors::navigation_grade(),
        "tactical" => ImuErrors::tactical_grade(),
        "industrial" => ImuErrors::industrial_mems(),
        "consumer" => ImuErrors::consumer_mems(),
        path => imu_from_path(path)?,
    })
}

fn design_dict<'py>(
    py: Python<'py>,
    d: &ScheduleDesign,
    sc: &Scenario,
) -> PyResult<Bound<'py, PyDict>> {
    let o = PyDict::new(py);
    let k = d.n_series();
    o.set_item("n_turns", d.n_turns[..k].to_vec())?;
    let delta_deg: Vec<f64> = d.delta_rad[..k].iter().map(|x| x / DEG).collect();
    o.set_item("delta_deg", delta_deg)?;
    o.set_item("series", k)?;
    o.set_item("reposition_deg", d.reposition_rad / DEG)?;
    let dwells: Vec<Vec<f64>> = (0..k).map(|s| d.series_dwells(s)).collect();
    o.set_item("dwell_s", dwells)?;
    o.set_item("settle_s", d.settle_s)?;
    o.set_item("duration_s", d.duration_s(sc))?;
    Ok(o)
}

/// The best schedule within ``budget_s`` (s) for an IMU grade (``"navigation"``,
/// ``"tactical"``, ``"industrial"``, ``"consumer"``) or an IMU error file, on the paper's rig
/// at ``latitude_deg`` with a table accuracy of ``table_accuracy_mrad`` (1σ per turn, mrad),
/// minimising ``minimise`` (``"heading"``, a quantity name, or ``"all"``); with ``target``
/// (e.g. ``"heading=1arcmin"``) the shortest whole-second budget that reaches it (searched up
/// to ``budget_s``, default 48 h).
///
/// Each series may have its own n and δ and each position its own dwell; ``uniform=True``
/// keeps one n and δ for all series and one dwell per series.
///
/// Returns a dict: ``budget_s``, ``criterion``, ``design`` and ``paper`` (``n_turns`` and
/// ``delta_deg``: one per series; ``series``, ``reposition_deg``; ``dwell_s``: per series a
/// list of the dwell at each position; ``settle_s``, ``duration_s``; ``paper`` None when it
/// does not fit), ``schedule_toml`` (what ``sins simulate --schedule`` runs), ``quantities`` (name,
/// unit, plan, paper, prior — predicted 1σ in the unit given; NaN where there is none) and
/// ``evaluations``. Raises ConfigError for a bad budget, name or target, or an unreachable
/// target.
#[pyfunction]
#[pyo3(signature = (imu="navigation", budget_s=None, *, table_accuracy_mrad=0.0, latitude_deg=60.0, minimise="heading", target=None, settle_s=0.0, uniform=false))]
#[allow(clippy::too_many_arguments)]
pub fn plan<'py>(
    py: Python<'py>,
    imu: &str,
    budget_s: Option<f64>,
    table_accuracy_mrad: f64,
    latitude_deg: f64,
    minimise: &str,
    target: Option<&str>,
    settle_s: f64,
    uniform: bool,
) -> Result<Bound<'py, PyDict>> {
    if !(table_accuracy_mrad.is_finite() && table_accuracy_mrad >= 0.0) {
        return Err(Error::from(ConfigError::new_err(format!(
            "table_accuracy_mrad = {}: must be finite and >= 0",
            sins_core::error::Num(table_accuracy_mrad)
        ))));
    }
    let mut sc = Scenario::paper(imu_of(imu)?, PaperSchedule::default());
    sc.site = Site::new(latitude_deg * DEG, 0.0)?;
    sc.turntable.errors = TurntableErrors {
        per_turn_sigma_rad: table_accuracy_mrad * 1e-3,
        ..Default::default()
    };
    sc.validate()?;
    let mut family = PlanFamily::default();
    family.settle_s = settle_s;
    if uniform {
        family = family.uniform();
    }
    let model = ProcedureConfig::default();
    let p = py.detach(|| -> std::result::Result<_, PlanError> {
        match target {
            Some(t) => shortest_budget(
                &sc,
                &model,
                &family,
                Target::parse(t)?,
                budget_s.unwrap_or(48.0 * 3600.0),
            ),
            None => {
                let b = budget_s.ok_or(PlanError::InvalidBudget { budget_s: f64::NAN })?;
                rig_plan(&sc, &model, &family, Criterion::parse(minimise)?, b)
            }
        }
    })?;
    let o = PyDict::new(py);
    o.set_item("budget_s", p.budget_s)?;
    o.set_item("criterion", p.criterion.name())?;
    o.set_item("design", design_dict(py, &p.design, &sc)?)?;
    match &p.paper {
        Some((d, _)) => o.set_item("paper", design_dict(py, d, &sc)?)?,
        None => o.set_item("paper", py.None())?,
    }
    o.set_item("schedule_toml", p.schedule().to_toml_string())?;
    let rows = PyList::empty(py);
    for r in p.table() {
        let d = PyDict::new(py);
        d.set_item("name", r.name)?;
        d.set_item("unit", r.unit)?;
        d.set_item("plan", r.plan)?;
        d.set_item("paper", r.paper)?;
        d.set_item("prior", r.prior)?;
        rows.append(d)?;
    }
    o.set_item("quantities", rows)?;
    o.set_item("evaluations", p.evaluations)?;
    if let Some(t) = target.map(Target::parse).transpose()? {
        let (unit, si) = quantity_unit(t.quantity);
        let d = PyDict::new(py);
        d.set_item("name", QUANTITIES[t.quantity])?;
        d.set_item("sigma", t.sigma_si / si)?;
        d.set_item("unit", unit)?;
        o.set_item("target", d)?;
    } else {
        o.set_item("target", py.None())?;
    }
    Ok(o)
}

/// Registers `plan`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(plan, m)?)
}
