//! Timed loops that more than one bench file runs under its own bench IDs (the IDs are quoted
//! in docs/performance.md, so each file keeps its own): the simulator's samples without the
//! truth or with the table state only, and the dwell averager.

// Each bench binary includes this module and uses a subset of it.
#![allow(dead_code)]

use std::hint::black_box;

use criterion::{BatchSize, Bencher};
use nalgebra::Vector3;
use sins_core::filters::PositionAverager;
use sins_rig::prelude::*;

/// Every sample of `sc` without the truth (the path a consumer of IMU data alone takes).
pub fn samples_only(b: &mut Bencher<'_>, sc: &Scenario) {
    b.iter_batched(
        || Simulator::new(sc).unwrap(),
        |mut sim| {
            let mut acc = 0.0;
            while let Some(s) = sim.next_sample() {
                acc += s.dtheta_rad.x + s.dv_m_s.y;
            }
            black_box(acc)
        },
        BatchSize::LargeInput,
    )
}

/// Every sample of `sc` with its table state (the path of the main job and of `sins mc
/// --samples`: no truth's attitude, rates and angles).
pub fn with_table_state(b: &mut Bencher<'_>, sc: &Scenario) {
    b.iter_batched(
        || Simulator::new(sc).unwrap().with_table_state(),
        |sim| {
            let mut acc = 0.0;
            for (s, t) in sim {
                acc += s.dtheta_rad.x + s.dv_m_s.y + t.step_index as f64;
            }
            black_box(acc)
        },
        BatchSize::LargeInput,
    )
}

/// Samples pushed into a fresh dwell averager per iteration.
pub const AVERAGER_SAMPLES: u64 = 1000;

/// [`AVERAGER_SAMPLES`] still samples at 100 Hz pushed into a fresh [`PositionAverager`].
pub fn averager(b: &mut Bencher<'_>) {
    let dt = 0.01;
    let dth = Vector3::new(1e-7, 6e-7, 2e-7);
    let dv = Vector3::new(0.01, 0.098, -0.002);
    b.iter_batched(
        PositionAverager::new,
        |mut a| {
            for k in 0..AVERAGER_SAMPLES {
                a.push(k as f64 * dt, dt, black_box(&dth), &dv).unwrap();
            }
            a
        },
        BatchSize::SmallInput,
    )
}
