//! The planner's predicted σ against a Monte Carlo of the schedule it plans (`sins mc`'s
//! driver): within 12 % for heading and the biases, readings level with 1000 trials and
//! sample level with 400, for the navigation and the tactical grade.

use sins_core::procedure::ProcedureConfig;
use sins_lab::scenario_mc::{scenario_monte_carlo, McMode, McReport};
use sins_rig::imu::ImuErrors;
use sins_rig::plan::{plan, Criterion, Plan, PlanFamily, QUANTITIES};
use sins_rig::schedule::PaperSchedule;
use sins_rig::sim::Scenario;

fn mc_of(p: &Plan, base: &Scenario, trials: u64, mode: McMode) -> McReport {
    let mut sc = p.design.scenario(base);
    sc.seed = 14;
    let cfg = {
        let mut cfg = ProcedureConfig::default();
        cfg.turn_check_rtol = None;
        cfg.report_crlb = true;
        cfg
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
        eprintln!("{name}: RMS/predicted σ {ratio:.3}");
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

/// For each (IMU, budget): the heading-optimal plan of the default family, a Monte Carlo of
/// `trials` trials of it in `mode`, every checked quantity within 12 % of its predicted σ.
fn check_plans(cases: [(ImuErrors, f64); 2], trials: u64, mode: McMode) {
    for (imu, budget_s) in cases {
        let base = Scenario::paper(imu, PaperSchedule::default());
        let p = plan(
            &base,
            &ProcedureConfig::default(),
            &PlanFamily::default(),
            Criterion::HEADING,
            budget_s,
        )
        .unwrap();
        let r = mc_of(&p, &base, trials, mode);
        compare(&p, &r, &CHECKED, 0.12);
    }
}

#[test]
fn predicted_sigma_matches_the_readings_level_monte_carlo() {
    assert!(CHECKED.iter().all(|n| QUANTITIES.contains(n)));
    // Both grades the planner is most used for, each at a budget typical of it. (The tactical
    // grade once fell 7–15 % below its σ: its g-sensitivity was simulated as a fixed diagonal
    // while the prior spread every entry; it is now a per-unit draw, as the prior says. Its
    // plans with series of different shapes once gave gyro-bias RMS/σ 1.37: the joint model
    // withheld the posterior mean of a parameter the data barely inform; it keeps it now.)
    check_plans(
        [
            (ImuErrors::navigation_grade(), 1800.0),
            (ImuErrors::tactical_grade(), 900.0),
        ],
        1000,
        McMode::Readings,
    );
}

/// Sample level (the simulator's samples through the filters and the static detector), 400
/// trials of each grade's plan: within 12 % (the RMS of 400 trials scatters by ~3.5 %).
#[test]
fn predicted_sigma_matches_a_sample_level_monte_carlo() {
    check_plans(
        [
            (ImuErrors::navigation_grade(), 300.0),
            (ImuErrors::tactical_grade(), 900.0),
        ],
        400,
        McMode::Samples,
    );
}
