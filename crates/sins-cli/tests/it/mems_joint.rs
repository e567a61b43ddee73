//! The default (joint) estimator on the MEMS grades with the paper's schedule: its σ must stand
//! behind its numbers. Their misalignments and scale factors (10⁻³–10⁻²) start Gauss–Newton
//! far from the solution; with the three passes the joint model once stopped at, pitch and
//! roll were 40–200 σ off (`sins mc --imu industrial|consumer --model joint`). Now the solve
//! runs until its step is small (`ProcedureConfig::joint_max_passes`, default 20).

use sins_core::procedure::batch::{JointBatch, JointBatchWorkspace, Simd};
use sins_core::procedure::{Calibration, Procedure, ProcedureConfig, ProcedureError};
use sins_lab::scenario_mc::{scenario_monte_carlo, McError, McMode, McReport};
use sins_rig::imu::ImuErrors;
use sins_rig::schedule::PaperSchedule;
use sins_rig::sim::level_noise::for_each_noisy_reading;
use sins_rig::sim::Scenario;

fn scenario(imu: ImuErrors, max_passes: usize) -> (Scenario, ProcedureConfig) {
    let mut sc = Scenario::paper(imu, PaperSchedule::default());
    sc.seed = 5;
    let mut cfg = ProcedureConfig::default();
    cfg.turn_check_rtol = None;
    cfg.joint_max_passes = max_passes;
    let cfg = sc.procedure_config(cfg).unwrap();
    (sc, cfg)
}

fn mc_result(imu: ImuErrors, trials: u64, max_passes: usize) -> Result<McReport, McError> {
    let (sc, cfg) = scenario(imu, max_passes);
    scenario_monte_carlo(&sc, &cfg, trials, McMode::Readings, &|_| {})
}

fn mc(imu: ImuErrors, trials: u64, max_passes: usize) -> McReport {
    mc_result(imu, trials, max_passes).unwrap()
}

/// RMS error / mean σ of the attitude's pitch and roll, and of the accelerometer scale y.
fn ratios(r: &McReport) -> Vec<(String, f64)> {
    r.attitude
        .iter()
        .chain(&r.parameters)
        .filter(|q| ["pitch", "roll", "accel_scale_y"].contains(&q.name.as_str()))
        .map(|q| (q.name.clone(), q.rms / q.mean_sigma))
        .collect()
}

#[test]
fn the_joint_sigma_of_the_mems_grades_is_honest_on_the_paper_schedule() {
    for (imu, name) in [
        (ImuErrors::industrial_mems(), "industrial"),
        (ImuErrors::consumer_mems(), "consumer"),
    ] {
        let rep = mc(
            imu.clone(),
            120,
            ProcedureConfig::default().joint_max_passes,
        );
        // A trial whose solve does not settle is refused and left out of the figures: rare.
        assert!(rep.refused <= 2, "{name}: {} of 120 refused", rep.refused);
        let r = ratios(&rep);
        assert_eq!(r.len(), 3, "{name}: {r:?}");
        for (q, x) in &r {
            // 120 trials: the RMS of an honest σ is within ~15 % of it (2σ of its spread).
            eprintln!("{name} {q}: RMS/σ {x:.2}");
            assert!(*x < 1.7, "{name} {q}: RMS/σ {x:.2} (all: {r:?})");
        }
        // Three passes stop short of the solution for most trials; the damped solve that then
        // runs (twelve steps: four per pass allowed) settles them, or they are refused (counted
        // and left out), never given a σ that claims too much: the figures are as honest as
        // with twenty (industrial: none of the 120 refused; consumer: 6, RMS/σ 0.94–1.03).
        let short = mc(imu, 120, 3);
        let max_refused = if name == "consumer" { 12 } else { 2 };
        assert!(
            short.refused <= max_refused,
            "{name}, 3 passes: {} of 120 refused",
            short.refused
        );
        for (q, x) in &ratios(&short) {
            assert!(*x < 1.7, "{name}, 3 passes, {q}: RMS/σ {x:.2}");
        }
    }
}

/// A solve that runs out of passes far from the solution is refused with the same error one
/// trial at a time and in SIMD lanes (the lanes are the scalar path: a lane that stops short
/// beside lanes that converge gives its own error, the others their results). Two passes on
/// the consumer grade: the damped solve that follows (eight steps) settles trials 0–4 and 6–7
/// of these, not trial 5 (the industrial grade's, which two passes once left, it settles
/// all).
#[test]
fn a_solve_that_runs_out_of_passes_is_refused_alone_and_in_lanes() {
    let (sc, short) = scenario(ImuErrors::consumer_mems(), 2);
    let (_, enough) = scenario(ImuErrors::consumer_mems(), 20);
    let procs = |cfg: ProcedureConfig| -> Vec<Procedure> {
        (0..8)
            .map(|k| {
                let mut p = Procedure::new(cfg).unwrap();
                for_each_noisy_reading(&sc.with_trial(k), |r| {
                    p.feed_with_turn(r.tag, &r.reading, r.turn.as_ref())
                        .unwrap();
                    Ok(())
                })
                .unwrap();
                p
            })
            .collect()
    };
    for cfg in [short, enough] {
        let ps = procs(cfg);
        let alone: Vec<Result<Calibration, ProcedureError>> =
            ps.iter().map(|p| p.finish()).collect();
        if cfg.joint_max_passes == 2 {
            for (k, r) in alone.iter().enumerate() {
                if k == 5 {
                    assert!(
                        matches!(r, Err(ProcedureError::NotConverged { passes: 2, .. })),
                        "trial {k}: {r:?}"
                    );
                } else {
                    assert!(r.is_ok(), "trial {k}: {r:?}");
                }
            }
        } else {
            assert!(alone.iter().all(|r| r.is_ok()), "{alone:?}");
        }
        for simd in Simd::ALL.into_iter().filter(|s| s.is_available()) {
            let batch = JointBatch::new(cfg).unwrap().with_simd(simd).unwrap();
            let mut ws = Box::new(JointBatchWorkspace::new());
            let mut out: Vec<Result<Calibration, ProcedureError>> = (0..8)
                .map(|_| Err(ProcedureError::UnknownName { what: "-" }))
                .collect();
            batch.finish(&ps, &mut ws, &mut out).unwrap();
            assert_eq!(out, alone, "{simd:?}, {} passes", cfg.joint_max_passes);
        }
    }
}

/// `sins mc` with a trial whose data the procedure refuses — on the industrial grade, one
/// trial in 400 whose gyro bias leaves f and ω too close to parallel for the two-vector start
/// at 60° N — reports the other trials and counts and names that one, in the JSON the schema
/// describes and in the text.
#[test]
fn sins_mc_counts_a_refused_trial_and_names_it() {
    let args = ["mc", "--imu", "industrial", "--trials", "400", "--quiet"];
    let v = crate::sins_json(&[&args[..], &["--json"]].concat());
    crate::check_keys(
        &v,
        &crate::schema("sins.mc-1.schema.json"),
        "sins mc --json",
    );
    let refused = v["refused"].as_u64().expect("refused");
    assert!((1..40).contains(&refused), "{refused} refused");
    let k = v["first_refused_trial"]
        .as_u64()
        .expect("first_refused_trial");
    assert!(k < 400);
    let why = v["first_refused_error"]
        .as_str()
        .expect("first_refused_error");
    assert!(why.contains("two-vector"), "{why}");
    let out = crate::sins_output(&args);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains(&format!("{refused} of 400 trials refused"))
            && text.contains(&format!("trial {k}:")),
        "{text}"
    );
    // Without a refused trial the fields are absent (the schema's other reports).
    let ok = crate::sins_json(&["mc", "--trials", "4", "--json", "--quiet"]);
    crate::check_keys(
        &ok,
        &crate::schema("sins.mc-1.schema.json"),
        "sins mc --json",
    );
    assert!(ok.get("refused").is_none() && ok.get("first_refused_error").is_none());
}
