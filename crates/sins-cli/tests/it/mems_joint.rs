//! The default (joint) estimator on the MEMS grades with the paper's schedule: its σ must stand
//! behind its numbers. Their misalignments and scale factors (10⁻³–10⁻²) start Gauss–Newton
//! far from the solution; with the three passes the joint model once stopped at, pitch and
//! roll were 40–200 σ off (`sins mc --imu industrial|consumer --model joint`). Now the solve
//! runs until its step is small (`ProcedureConfig::joint_max_passes`, default 20).

use sins_core::procedure::ProcedureConfig;
use sins_lab::scenario_mc::{scenario_monte_carlo, McMode, McReport};
use sins_rig::imu::ImuErrors;
use sins_rig::schedule::PaperSchedule;
use sins_rig::sim::Scenario;

fn mc(imu: ImuErrors, trials: u64, max_passes: usize) -> McReport {
    let mut sc = Scenario::paper(imu, PaperSchedule::default());
    sc.seed = 5;
    let mut cfg = ProcedureConfig::default();
    cfg.turn_check_rtol = None;
    cfg.joint_max_passes = max_passes;
    let cfg = sc.procedure_config(cfg).unwrap();
    scenario_monte_carlo(&sc, &cfg, trials, McMode::Readings, &|_| {}).unwrap()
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
        let r = ratios(&mc(
            imu.clone(),
            120,
            ProcedureConfig::default().joint_max_passes,
        ));
        assert_eq!(r.len(), 3, "{name}: {r:?}");
        for (q, x) in &r {
            // 120 trials: the RMS of an honest σ is within ~15 % of it (2σ of its spread).
            eprintln!("{name} {q}: RMS/σ {x:.2}");
            assert!(*x < 1.7, "{name} {q}: RMS/σ {x:.2} (all: {r:?})");
        }
        // The check can fail: three passes leave the attitude far off.
        let three = ratios(&mc(imu, 120, 3));
        assert!(
            three.iter().any(|(_, x)| *x > 5.0),
            "{name}: three passes were expected to stop short: {three:?}"
        );
    }
}
