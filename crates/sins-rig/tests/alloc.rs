//! The hot loops of the rig allocate nothing: a readings-level Monte Carlo trial (scenario in,
//! calibration out) and the simulator's per-sample loop after construction.
#![allow(unsafe_code)] // the counting global allocator needs it

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use sins_core::procedure::{ObservationModel, ProcedureConfig};
use sins_rig::pipeline::{calibrate_readings_level, for_each_level_reading};
use sins_rig::prelude::*;

/// Counts the allocations of each thread (the harness's other threads do not interfere) and
/// forwards everything to the system allocator.
struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn bump() {
    // `try_with`: the thread-local may already be gone while a thread is being torn down.
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

// SAFETY: every call is forwarded unchanged to the system allocator; counting has no effect on
// the memory handed out.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        bump();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        bump();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        bump();
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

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
