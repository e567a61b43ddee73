//! Attitude integration between two static positions: the turn the gyros measured.
//!
//! The paper predicts the attitude of every position from the commanded turn angle (eq. 5), so a
//! turntable error of e rad costs about g·e in the accelerometer observations (method.md §6).
//! The gyros of a navigation-grade IMU measure the same turn far better: integrating them from
//! the end of one static position to the start of the next gives the rotation of the sensor
//! axes, and with the Earth's rotation over that interval taken out, the true attitude change
//! relative to the local-level frame: `C_i = G C_{i−1} exp([ω_n×] T)`.

use nalgebra::{Matrix3, Vector3};

use super::FilterError;
use crate::attitude::exp_so3;

/// What the gyros measured between two static positions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeasuredTurn {
    /// G: the passive rotation of the sensor axes relative to inertial space over the interval,
    /// `x_s(end) = G x_s(start)` for an inertially fixed vector.
    pub rotation: Matrix3<f64>,
    /// The length of the interval T [s] (for the Earth-rotation term).
    pub duration_s: f64,
}

impl MeasuredTurn {
    /// The attitude (local-level → sensor) at the end of the interval from the one at its start,
    /// given the Earth rate `w_n` [rad/s] in the local-level frame: `C_end = G C_start exp([ω_n×] T)`.
    pub fn propagate(&self, c_start: &Matrix3<f64>, w_n: &Vector3<f64>) -> Matrix3<f64> {
        self.rotation * c_start * exp_so3(&(w_n * self.duration_s))
    }
}

/// Integrates gyro increments into the rotation of the sensor axes (one exponential per
/// sample; the increments of a rate-integrating gyro over a sample with a fixed rotation axis
/// make this exact, and a turntable turns about a fixed axis).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TurnIntegrator {
    g: Matrix3<f64>,
    t_s: f64,
    samples: u64,
}

impl Default for TurnIntegrator {
    fn default() -> Self {
        TurnIntegrator {
            g: Matrix3::identity(),
            t_s: 0.0,
            samples: 0,
        }
    }
}

impl TurnIntegrator {
    /// Starts at identity.
    pub fn new() -> Self {
        Self::default()
    }

    /// Starts again.
    pub fn reset(&mut self) {
        *self = Self::default();
    }

    /// Adds one gyro increment `dtheta_rad` (sensor axes) over `dt_s`.
    ///
    /// Errors (state unchanged): [`FilterError::NonFinite`], [`FilterError::BadInterval`].
    pub fn push(&mut self, dt_s: f64, dtheta_rad: &Vector3<f64>) -> Result<(), FilterError> {
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(FilterError::BadInterval {
                sample: self.samples,
                dt_s,
            });
        }
        if !dtheta_rad.iter().all(|x| x.is_finite()) {
            return Err(FilterError::NonFinite {
                sample: self.samples,
            });
        }
        // Passive: a body rotation by Δθ turns fixed vectors by −Δθ in body axes.
        self.g = exp_so3(&(-dtheta_rad)) * self.g;
        self.t_s += dt_s;
        self.samples += 1;
        Ok(())
    }

    /// The turn measured so far.
    pub fn turn(&self) -> MeasuredTurn {
        // Re-orthonormalise: thousands of products drift by rounding only, but a DCM it must be.
        let guess = nalgebra::Rotation3::from_matrix_unchecked(self.g);
        let r = nalgebra::Rotation3::from_matrix_eps(&self.g, 1e-15, 0, guess);
        MeasuredTurn {
            rotation: r.into_inner(),
            duration_s: self.t_s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::procedure::turn_matrix;

    #[test]
    fn a_turn_about_z_is_the_paper_turn_matrix() {
        let mut t = TurnIntegrator::new();
        let delta = core::f64::consts::FRAC_PI_8;
        for _ in 0..1000 {
            t.push(0.01, &Vector3::new(0.0, 0.0, delta / 1000.0))
                .unwrap();
        }
        let m = t.turn();
        assert!(
            (m.rotation - turn_matrix(2, delta)).abs().max() < 1e-12,
            "{}",
            (m.rotation - turn_matrix(2, delta)).abs().max()
        );
        assert!((m.duration_s - 10.0).abs() < 1e-9);
        assert!(matches!(
            t.push(0.0, &Vector3::zeros()),
            Err(FilterError::BadInterval { .. })
        ));
    }
}
