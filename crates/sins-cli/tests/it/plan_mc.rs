//! The planner's predicted σ against a Monte Carlo of the schedule it plans (`sins mc`'s
//! driver): readings level with 256 trials within 12 % for heading and the biases, and a
//! smaller sample-level check.

use sins_cli::scenario_mc::{scenario_monte_carlo, McMode, McReport};
use sins_core::procedure::ProcedureConfig;
use sins_rig::imu::ImuErrors;
use sins_rig::plan::{plan, Criterion, Plan, PlanFamily, QUANTITIES};
use sins_rig::schedule::PaperSchedule;
use sins_rig::sim::Scenario;

fn mc_of(p: &Plan, base: &Scenario, trials: u64, mode: McMode) -> McReport {
    let mut sc = p.design.scenario(base);
    sc.seed = 14;
    let cfg = ProcedureConfig {
        turn_check_rtol: None,
        report_crlb: true,
        ..Default::default()
    };
    let cfg = sc.procedure_config(cfg).unwrap();
    scenario_monte_carlo(&sc, &cfg, trials, mode, &|_| {}).unwrap()
}

/// (name, RMS) of the report's quantities in SI-free display units, and the plan's σ in the
/// same units.
fn compare(p: &Plan, r: &McReport, names: &[&str], tol: f64) {
    let table = p.table();
    for name in names {
        let q = r
            .attitude
            .iter()
            .chain(&r.parameters)
            .find(|q| q.name == *name)
            .unwrap();
        let row = table.iter().find(|x| x.name == *name).unwrap();
        assert_eq!(q.unit, row.unit, "{name}");
        let ratio = q.rms / row.plan;
        assert!(
            (ratio - 1.0).abs() < tol,
            "{name}: Monte Carlo RMS {} vs predicted {} {} (ratio {ratio:.3})",
            q.rms,
            row.plan,
            row.unit
        );
    }
}

const CHECKED: [&str; 7] = [
    "heading",
    "gyro_bias_x",
    "gyro_bias_y",
    "gyro_bias_z",
    "accel_bias_x",
    "accel_bias_y",
    "accel_bias_z",
];

#[test]
fn predicted_sigma_matches_the_readings_level_monte_carlo() {
    assert!(CHECKED.iter().all(|n| QUANTITIES.contains(n)));
    // Navigation grade only: for the tactical grade (900 s plan) the estimator's RMS falls
    // below its own reported σ — which is the bound the plan predicts, to 4 digits — by 7 %
    // (heading) and 15 % (gyro_bias_x): the joint model's noise weights over-state that
    // grade's simulated noise, a matter of the estimator (joint.rs), not of the plan.
    let base = Scenario::paper(ImuErrors::navigation_grade(), PaperSchedule::default());
    let p = plan(
        &base,
        &ProcedureConfig::default(),
        &PlanFamily::default(),
        Criterion::HEADING,
        1800.0,
    )
    .unwrap();
    let r = mc_of(&p, &base, 256, McMode::Readings);
    compare(&p, &r, &CHECKED, 0.12);
}

/// Sample level (the simulator's samples through the filters), 40 trials of a short plan:
/// within 35 % (the RMS of 40 trials scatters by ~11 %).
#[test]
fn predicted_sigma_matches_a_sample_level_monte_carlo() {
    let base = Scenario::paper(ImuErrors::navigation_grade(), PaperSchedule::default());
    let p = plan(
        &base,
        &ProcedureConfig::default(),
        &PlanFamily::default(),
        Criterion::HEADING,
        300.0,
    )
    .unwrap();
    let r = mc_of(&p, &base, 40, McMode::Samples);
    compare(&p, &r, &["heading", "accel_bias_x", "accel_bias_y"], 0.35);
}
