//! The hot loops of the rig allocate nothing: a readings-level Monte Carlo trial (scenario in,
//! calibration out) and the simulator's per-sample loop after construction. Its own test
//! binary: the counting global allocator must see this binary's allocations only.

use sins_core::procedure::{ObservationModel, Procedure, ProcedureConfig};
use sins_rig::prelude::*;
use sins_rig::sim::level::{calibrate_readings_level, for_each_level_reading};
use sins_rig::sim::level_noise::LevelPlan;
use sins_testkit::alloc::{allocations, Counting};
use sins_testkit::fixtures::all_turntable_errors;

#[global_allocator]
static GLOBAL: Counting = Counting;

/// A trial with every turntable error on (random per-turn and encoder errors, wobble, axis
/// misalignment) and random IMU constants, so that every draw of the set-up runs.
fn trial_scenario() -> Scenario {
    let mut sc = Scenario::paper(ImuErrors::navigation_grade(), PaperSchedule::default());
    sc.turntable.errors = all_turntable_errors(9);
    sc.seed = 5;
    sc
}

#[test]
fn readings_level_trial_allocates_nothing() {
    let mut sc = trial_scenario();
    for model in [ObservationModel::Paper, ObservationModel::Consistent] {
        let cfg = {
            let mut cfg = ProcedureConfig::default();
            cfg.site = sc.site;
            cfg.model = model;
            cfg
        };
        calibrate_readings_level(&sc, &cfg).unwrap();
        for trial in 1..4 {
            sc.trial = trial;
            let before = allocations();
            let mut n = 0;
            for_each_level_reading(&sc, &cfg, |_| {
                n += 1;
                Ok(())
            })
            .unwrap();
            let cal = calibrate_readings_level(&sc, &cfg).unwrap();
            assert_eq!(allocations() - before, 0, "{model:?}, trial {trial}");
            assert_eq!(n, 10);
            assert!(cal.attitude.dcm()[(1, 1)].is_finite());
        }
    }
}

/// A noisy readings-level trial through a `LevelPlan` (what `sins mc` runs), fed to a reused
/// procedure, allocates nothing once the plan is built: on a table with random errors (the
/// plan walks the trial's dwells) and on a perfect one (it keeps them).
#[test]
fn planned_noisy_trial_allocates_nothing() {
    for table in [all_turntable_errors(9), TurntableErrors::default()] {
        let mut sc = trial_scenario();
        sc.turntable.errors = table;
        let cfg = sc.procedure_config(ProcedureConfig::default()).unwrap();
        let plan = LevelPlan::new(&sc).unwrap();
        let mut p = Procedure::new(cfg).unwrap();
        for trial in 0..3 {
            p.reset();
            let before = allocations();
            let mut n = 0;
            let truth = plan
                .for_each_noisy_reading(trial, |r| {
                    p.feed_with_turn(r.tag, &r.reading, r.turn.as_ref())?;
                    n += 1;
                    Ok(())
                })
                .unwrap();
            assert_eq!(allocations() - before, 0, "trial {trial}");
            assert_eq!(n, 10);
            assert!(truth.gyro_bias_mean_rad_s.norm().is_finite());
        }
    }
}

#[test]
fn simulator_samples_allocate_nothing() {
    let mut sc = trial_scenario();
    sc.imu = ImuErrors::tactical_grade();
    sc.schedule = Schedule::paper(PaperSchedule {
        dwell_s: 5.0,
        ..Default::default()
    });
    let sim = Simulator::new(&sc).unwrap();
    let n = sim.n_samples();
    let before = allocations();
    let mut acc = 0.0;
    let mut k = 0;
    for (s, t) in sim {
        acc += s.dtheta_rad.x + t.attitude.dcm()[(0, 0)];
        k += 1;
    }
    assert_eq!(allocations() - before, 0);
    assert_eq!(k, n);
    assert!(acc.is_finite());
}

/// The counter is this binary's global allocator: an allocation is seen, so the tests above
/// fail if the code they measure allocates.
#[test]
fn the_counter_counts() {
    let before = allocations();
    std::hint::black_box(vec![1u8; 16]);
    assert!(allocations() > before);
}
