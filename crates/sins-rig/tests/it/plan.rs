//! The schedule planner: never worse than the paper's schedule at the same budget, the
//! shortest budget of a target, the schedule it writes, and its typed errors.

use proptest::prelude::*;
use sins_core::procedure::{ProcedureConfig, Series};
use sins_core::units::{ARCMIN, DEG_PER_HOUR, MICRO_G};
use sins_rig::imu::ImuErrors;
use sins_rig::plan::{
    plan, shortest_budget, Criterion, PlanError, PlanFamily, ScheduleDesign, Target,
};
use sins_rig::schedule::{PaperSchedule, Schedule};
use sins_rig::sim::Scenario;
use sins_rig::turntable::TurntableErrors;

fn grade(i: usize) -> ImuErrors {
    match i {
        0 => ImuErrors::navigation_grade(),
        1 => ImuErrors::tactical_grade(),
        2 => ImuErrors::industrial_mems(),
        _ => ImuErrors::consumer_mems(),
    }
}

fn base(i: usize, table_mrad: f64) -> Scenario {
    let mut sc = Scenario::paper(grade(i), PaperSchedule::default());
    sc.turntable.errors = TurntableErrors {
        per_turn_sigma_rad: table_mrad * 1e-3,
        ..Default::default()
    };
    sc
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]
    /// Over budgets, grades, table accuracies and criteria, the plan's criterion is never
    /// worse than the paper's schedule filling the same budget, and its schedule takes the
    /// budget.
    #[test]
    fn never_worse_than_the_paper(
        g in 0usize..4,
        budget in 200.0f64..7200.0,
        table_mrad in prop_oneof![Just(0.0), 0.01f64..1.0],
        crit in prop_oneof![Just("heading"), Just("accel_bias_x"), Just("gyro_bias_y"), Just("all")],
    ) {
        let sc = base(g, table_mrad);
        let c = Criterion::parse(crit).unwrap();
        let p = plan(&sc, &ProcedureConfig::default(), &PlanFamily::default(), c, budget).unwrap();
        let (_, paper) = p.paper.expect("the paper's schedule fits 200 s");
        let (mine, theirs) = (p.prediction.criterion(&c), paper.criterion(&c));
        prop_assert!(mine <= theirs, "{crit}: plan {mine} > paper {theirs}");
        prop_assert!((p.design.duration_s(&sc) / budget - 1.0).abs() < 1e-9);
        let sched = p.schedule();
        let sc2 = Scenario { schedule: sched, ..sc.clone() };
        prop_assert!((sc2.duration_s() / budget - 1.0).abs() < 1e-9, "{} vs {budget}", sc2.duration_s());
    }
}

/// The paper's cell alone, at the paper's own budget, predicts what `ScheduleDesign::paper`
/// predicts (the planner's bookkeeping of the budget adds nothing).
#[test]
fn paper_cell_is_the_paper_schedule() {
    let sc = base(0, 0.0);
    let d = ScheduleDesign::paper(60.0, 0.0);
    let budget = d.duration_s(&sc);
    let p = plan(
        &sc,
        &ProcedureConfig::default(),
        &PlanFamily::paper_only(),
        Criterion::HEADING,
        budget,
    )
    .unwrap();
    for k in 0..3 {
        assert!(
            (p.design.dwell_s[k] - 60.0).abs() < 1e-9,
            "{:?}",
            p.design.dwell_s
        );
    }
    let direct = d.predict(&sc, &ProcedureConfig::default()).unwrap();
    assert_eq!(p.prediction, direct);
    assert_eq!(p.schedule(), Schedule::paper(PaperSchedule::default()));
}

/// `shortest_budget` returns a budget at which the best plan meets the target and one second
/// below which it does not.
#[test]
fn target_budget_is_the_shortest() {
    let sc = base(0, 0.0);
    let cfg = ProcedureConfig::default();
    let mut family = PlanFamily::default();
    family.n_turns = vec![2, 4];
    family.delta_rad = vec![std::f64::consts::PI / 8.0, std::f64::consts::PI / 2.0];
    for text in ["heading=3arcmin", "accel_bias_x=5ug"] {
        let t = Target::parse(text).unwrap();
        let p = shortest_budget(&sc, &cfg, &family, t, 48.0 * 3600.0).unwrap();
        let c = Criterion::Sigma(t.quantity);
        assert!(
            p.prediction.criterion(&c) <= t.sigma_si,
            "{text} at {}",
            p.budget_s
        );
        assert_eq!(p.budget_s, p.budget_s.round());
        match plan(&sc, &cfg, &family, c, p.budget_s - 1.0) {
            Ok(q) => assert!(
                q.prediction.criterion(&c) > t.sigma_si,
                "{text}: {} s also reaches it",
                p.budget_s - 1.0
            ),
            Err(PlanError::BudgetTooShort { .. }) => {}
            Err(e) => panic!("{e}"),
        }
    }
    let t = Target::parse("heading=1arcmin").unwrap();
    assert!((t.sigma_si - ARCMIN).abs() < 1e-18);
    assert!((Target::parse("accel_bias_y = 5 ug").unwrap().sigma_si - 5.0 * MICRO_G).abs() < 1e-15);
}

/// The written schedule reads back as the same schedule, and the simulator's scenario of it
/// gives the estimator the planned shape.
#[test]
fn written_schedule_round_trips() {
    let sc = base(1, 0.1);
    let mut family = PlanFamily::default();
    family.settle_s = 2.0;
    let p = plan(
        &sc,
        &ProcedureConfig::default(),
        &family,
        Criterion::HEADING,
        1800.0,
    )
    .unwrap();
    let toml = p.schedule().to_toml_string();
    let back = Schedule::from_toml_str(&toml).unwrap();
    assert_eq!(back, p.schedule());
    let shape = back.procedure_shape();
    assert_eq!(shape.n_turns, p.design.n_turns[0]);
    assert_eq!(shape.series3, p.design.series3);
    assert_eq!(shape.delta_rad, Some(p.design.delta_rad[0]));
    for k in 0..p.design.n_series() {
        let t = shape.series_turns[k].expect("every series turns");
        assert_eq!(
            (t.n_turns, t.delta_rad),
            (p.design.n_turns[k], p.design.delta_rad[k])
        );
    }
    let tags = back.position_tags();
    let positions: usize = (0..p.design.n_series())
        .map(|k| p.design.positions(k))
        .sum();
    assert_eq!(tags.iter().flatten().count(), positions);
    // The estimator's configuration of the written schedule has the planned turns per series.
    let cfg = Scenario {
        schedule: back,
        ..sc.clone()
    }
    .procedure_config({
        let mut cfg = ProcedureConfig::default();
        cfg.model = sins_core::procedure::ObservationModel::Joint;
        cfg
    })
    .unwrap();
    for (k, s) in [Series::One, Series::Two, Series::Three]
        .into_iter()
        .take(p.design.n_series())
        .enumerate()
    {
        let t = cfg.turns_in(s);
        assert_eq!(
            (t.n_turns, t.delta_rad),
            (p.design.n_turns[k], p.design.delta_rad[k])
        );
    }
}

/// The per-series turns and per-position dwells (stages 2 and 3) never lose against the grid
/// with one n, δ and dwell per series, and over grades and budgets they do find better
/// schedules (the descent is not a no-op); every dwell stays ≥ MIN_DWELL_S.
#[test]
fn per_series_and_per_position_never_worse_than_uniform() {
    let cfg = ProcedureConfig::default();
    let mut gains = 0;
    for (g, budget, crit) in [
        (0, 900.0, "heading"),
        (1, 1800.0, "heading"),
        (0, 1200.0, "all"),
        (2, 600.0, "accel_bias_x"),
        (3, 600.0, "gyro_bias_z"),
    ] {
        let sc = base(g, 0.0);
        let c = Criterion::parse(crit).unwrap();
        let full = plan(&sc, &cfg, &PlanFamily::default(), c, budget).unwrap();
        let uni = plan(&sc, &cfg, &PlanFamily::default().uniform(), c, budget).unwrap();
        let (a, b) = (full.prediction.criterion(&c), uni.prediction.criterion(&c));
        assert!(a <= b, "grade {g} {crit}: {a} > uniform {b}");
        assert!(uni.design.uniform_turns() && uni.design.position_dwell_s.is_none());
        if a < b * (1.0 - 1e-6) {
            gains += 1;
        }
        let d = &full.design;
        for k in 0..d.n_series() {
            for x in d.series_dwells(k) {
                assert!(x >= sins_rig::plan::MIN_DWELL_S - 1e-9, "{x}");
            }
        }
        assert!((d.duration_s(&sc) / budget - 1.0).abs() < 1e-9);
        // What the plan reports is what its design predicts on its own.
        let again = d.predict(&sc, &cfg).unwrap().criterion(&c);
        assert!((again / a - 1.0).abs() < 1e-12, "{again} vs {a}");
    }
    assert!(gains >= 3, "the descent improved only {gains} of 5 plans");
}

/// Bad input: typed errors, no panic.
#[test]
fn bad_input_is_a_typed_error() {
    let sc = base(0, 0.0);
    let cfg = ProcedureConfig::default();
    let f = PlanFamily::default();
    for b in [0.0, -5.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            plan(&sc, &cfg, &f, Criterion::HEADING, b),
            Err(PlanError::InvalidBudget { .. })
        ));
    }
    assert!(matches!(
        plan(&sc, &cfg, &f, Criterion::HEADING, 10.0),
        Err(PlanError::BudgetTooShort { .. })
    ));
    let mut empty = f.clone();
    empty.n_turns.clear();
    assert!(matches!(
        plan(&sc, &cfg, &empty, Criterion::HEADING, 600.0),
        Err(PlanError::InvalidFamily { .. })
    ));
    assert!(matches!(
        Criterion::parse("headding"),
        Err(PlanError::UnknownQuantity { .. })
    ));
    for t in [
        "heading",
        "heading=abc",
        "heading=1parsec",
        "heading=-1arcmin",
        "nope=1",
        "heading=5ug",
        "gyro_bias_x=1arcmin",
    ] {
        assert!(Target::parse(t).is_err(), "{t}");
    }
    // A value without its unit is not taken as SI: the message lists the units.
    let e = Target::parse("heading=1").unwrap_err().to_string();
    assert!(
        e.contains("without its unit") && e.contains("arcmin, arcsec, deg"),
        "{e}"
    );
    let e = Target::parse("accel_bias_x=5").unwrap_err().to_string();
    assert!(e.contains("ug, mg, m/s2"), "{e}");
    assert!(
        (Target::parse("gyro_bias_z=0.01deg/h").unwrap().sigma_si - 0.01 * DEG_PER_HOUR).abs()
            < 1e-20
    );
    assert!(matches!(
        shortest_budget(
            &sc,
            &cfg,
            &f,
            Target::parse("heading=1arcsec").unwrap(),
            600.0
        ),
        Err(PlanError::Unreachable { .. })
    ));
}
