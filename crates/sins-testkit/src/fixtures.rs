//! Fixtures on the rig (feature `rig`): the shared turntable-error table, the simulator's
//! dwell means and a strapdown integrator to check the truth against.

use nalgebra::{Matrix3, Vector3};
use sins_core::attitude::{exp_so3, log_so3};
use sins_rig::prelude::*;

/// Every turntable error on, small: per-turn, encoder and scale errors, a fixed error of
/// 10⁻⁴ rad on each of the first `fixed_turns` turns, axis misalignments and wobble (the table
/// of the simulator benches, the allocation tests and the dwell-walk test).
pub fn all_turntable_errors(fixed_turns: usize) -> TurntableErrors {
    TurntableErrors {
        per_turn_sigma_rad: 1e-4,
        encoder_sigma_rad: 2e-5,
        scale_error: 1e-4,
        fixed_turn_errors_rad: vec![1e-4; fixed_turns],
        axis_misalignment_rad: [[1e-4, -1e-4], [5e-5, 0.0], [-1e-4, 2e-4]],
        wobble_amplitude_rad: 1e-5,
    }
}

/// Sums of the increments and time over the fully static samples of one step.
pub fn dwell_means(sc: &Scenario, step_index: usize) -> (Vector3<f64>, Vector3<f64>) {
    let (mut w, mut f, mut t) = (Vector3::zeros(), Vector3::zeros(), 0.0);
    for (s, truth) in Simulator::new(sc).unwrap() {
        if truth.step_index == step_index && !truth.moving {
            w += s.dtheta_rad;
            f += s.dv_m_s;
            t += s.dt_s;
        }
    }
    (w / t, f / t)
}

/// Mean readings over every dwell of a run: (dwell truth, mean rate, mean specific force).
pub fn all_dwell_means(sc: &Scenario) -> Vec<(DwellTruth, Vector3<f64>, Vector3<f64>)> {
    let dwells = Simulator::dwells(sc).unwrap();
    let mut acc = vec![(Vector3::zeros(), Vector3::zeros(), 0.0f64); sc.schedule.steps.len()];
    for (s, truth) in Simulator::new(sc).unwrap() {
        if !truth.moving {
            let a = &mut acc[truth.step_index];
            a.0 += s.dtheta_rad;
            a.1 += s.dv_m_s;
            a.2 += s.dt_s;
        }
    }
    dwells
        .into_iter()
        .filter(|d| d.end_s > d.start_s)
        .map(|d| {
            let a = acc[d.step_index];
            (d, a.0 / a.2, a.1 / a.2)
        })
        .collect()
}

/// Strapdown attitude integration of gyro increments (sensor axes) with a two-sample coning
/// correction and the Earth-rate transport of the local-level frame:
/// `C_{k+1} = exp(−[φ_k×]) C_k exp([ω_n dt×])`.
pub struct Strapdown {
    /// The attitude C (local level → sensor) after the last step.
    pub c: Matrix3<f64>,
    prev: Vector3<f64>,
    earth_step: Matrix3<f64>,
}

impl Strapdown {
    /// Starts at `c0`, the local-level frame turning at `w_n` \[rad/s\], steps of `dt` \[s\].
    pub fn new(c0: Matrix3<f64>, w_n: Vector3<f64>, dt: f64) -> Self {
        Strapdown {
            c: c0,
            prev: Vector3::zeros(),
            earth_step: exp_so3(&(w_n * dt)),
        }
    }
    /// One step with the gyro increment `dtheta` \[rad\] (sensor axes).
    pub fn step(&mut self, dtheta: &Vector3<f64>) {
        let phi = dtheta + self.prev.cross(dtheta) / 12.0;
        self.c = exp_so3(&-phi) * self.c * self.earth_step;
        self.prev = *dtheta;
    }
}

/// The rotation angle between two DCMs \[rad\].
pub fn angle_between(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
    log_so3(&(a.transpose() * b)).norm()
}
