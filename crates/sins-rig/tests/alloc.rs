//! The hot loops of the rig allocate nothing: a readings-level Monte Carlo trial (scenario in,
//! calibration out) and the simulator's per-sample loop after construction.
#![allow(unsafe_code)] // the counting global allocator needs it

// The counting allocator of sins-core's allocation tests (one file, shared by path).
#[allow(dead_code)]
#[path = "../../sins-core/tests/common/counting_alloc.rs"]
mod counting_alloc;

use counting_alloc::{allocations, Counting};
use sins_core::procedure::{ObservationModel, ProcedureConfig};
use sins_rig::pipeline::{calibrate_readings_level, for_each_level_reading};
use sins_rig::prelude::*;

#[global_allocator]
static GLOBAL: Counting = Counting;

/// A trial with every turntable error on (random per-turn and encoder errors, wobble, axis
/// misalignment) and random IMU constants, so that every draw of the set-up runs.
fn trial_scenario() -> Scenario {
    let mut sc = Scenario::paper(ImuErrors::navigation_grade(), PaperSchedule::default());
    sc.turntable.errors = TurntableErrors {
        per_turn_sigma_rad: 1e-4,
        encoder_sigma_rad: 2e-5,
        scale_error: 1e-4,
        fixed_turn_errors_rad: vec![1e-4; 9],
        axis_misalignment_rad: [[1e-4, -1e-4], [5e-5, 0.0], [-1e-4, 2e-4]],
        wobble_amplitude_rad: 1e-5,
    };
    sc.seed = 5;
    sc
}

#[test]
fn readings_level_trial_allocates_nothing() {
    let mut sc = trial_scenario();
    for model in [ObservationModel::Paper, ObservationModel::Consistent] {
        let cfg = ProcedureConfig {
            site: sc.site.site().unwrap(),
            model,
            ..Default::default()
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
