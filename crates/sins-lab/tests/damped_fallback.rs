//! The joint solve's damped fallback (Levenberg–Marquardt, `sins_core`'s `joint/damped.rs`) on
//! the consumer MEMS grade with the paper's schedule (heading σ ≈ 30°, a two-vector start ~100°
//! off): the trials Gauss–Newton's 20 passes left unsettled — one in 400 of `sins mc --imu
//! consumer` at seeds 0 and 1 — now converge, to the truth within their σ; and a solve the
//! damped steps do not settle either is still refused, saying so.

use sins_core::attitude::{wrap_pi, Attitude, Euler};
use sins_core::frame::LocalFrame;
use sins_core::params::ATTITUDE;
use sins_core::procedure::{Calibration, Procedure, ProcedureConfig, ProcedureError, TurnSource};
use sins_rig::imu::ImuErrors;
use sins_rig::schedule::PaperSchedule;
use sins_rig::sim::level_noise::for_each_noisy_reading;
use sins_rig::sim::Scenario;

/// The consumer grade's scenario of `sins mc` at `seed` and its procedure's configuration.
fn consumer(seed: u64, turns: TurnSource) -> (Scenario, ProcedureConfig) {
    let mut sc = Scenario::paper(ImuErrors::consumer_mems(), PaperSchedule::default());
    sc.seed = seed;
    let mut cfg = ProcedureConfig::default();
    cfg.turn_check_rtol = None;
    cfg.turns = turns;
    let cfg = sc.procedure_config(cfg).unwrap();
    (sc, cfg)
}

/// Trial `k` of the scenario: the procedure's result and the true heading, pitch and roll at
/// the last position (in the output frame).
fn trial(
    sc: &Scenario,
    cfg: ProcedureConfig,
    k: u64,
) -> (Result<Calibration, ProcedureError>, Euler) {
    let mut p = Procedure::new(cfg).unwrap();
    let truth = for_each_noisy_reading(&sc.with_trial(k), |r| {
        p.feed_with_turn(r.tag, &r.reading, r.turn.as_ref())
            .unwrap();
        Ok(())
    })
    .unwrap();
    let e = Attitude::from_dcm_unchecked(LocalFrame::Onhe, truth.last_attitude)
        .in_frame(cfg.output_frame)
        .euler();
    (p.finish(), e)
}

/// Seed 0's trial 312 (Gauss–Newton's last step 35.5 σ: it diverged) and seed 1's trial 16
/// (3.5 σ: it swung) converge now, and heading, pitch and roll are within 3.5 σ of the truth
/// (σ the undamped N⁻¹ at the solution, as for every other trial).
#[test]
fn the_consumer_trials_gauss_newton_left_converge_to_the_truth_within_their_sigma() {
    for (seed, k) in [(0u64, 312u64), (1, 16)] {
        let (sc, cfg) = consumer(seed, TurnSource::Commanded);
        let (cal, truth) = trial(&sc, cfg, k);
        let cal = cal.unwrap_or_else(|e| panic!("seed {seed} trial {k}: {e}"));
        for p in ATTITUDE {
            let e = p.estimate(&cal);
            let t = p.of_euler(&truth).unwrap();
            let z = wrap_pi(e.value.unwrap() - t) / e.std_dev;
            assert!(
                e.std_dev.is_finite() && e.std_dev > 0.0 && z.abs() < 3.5,
                "seed {seed} trial {k} {}: error {z:.2} σ (σ {:e} rad)",
                p.name,
                e.std_dev
            );
        }
    }
}

/// With gyro-measured turns two of seed 0's 400 consumer trials are still refused (trial 98
/// first): the damped steps stall at a cost of ~3·10⁶ (a solution's is ~60), far from any
/// solution, and the error says that the damped solve was tried, with Gauss–Newton's passes
/// and last step.
#[test]
fn a_solve_the_damped_steps_do_not_settle_is_refused_saying_so() {
    let (sc, cfg) = consumer(0, TurnSource::Measured);
    let (r, _) = trial(&sc, cfg, 98);
    match r {
        Err(
            e @ ProcedureError::NotConverged {
                passes: 20,
                step_sigma,
            },
        ) => {
            assert!(step_sigma >= 3.0, "{step_sigma}");
            let msg = e.to_string();
            assert!(
                msg.contains("did not converge") && msg.contains("Levenberg–Marquardt"),
                "{msg}"
            );
        }
        other => panic!("trial 98 was expected to be refused: {other:?}"),
    }
}
