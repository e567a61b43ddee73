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
    /// The length of the interval T \[s\] (for the Earth-rotation term).
    pub duration_s: f64,
    /// M = ∫ A(t)ᵀ dt \[s\], A(t) the rotation from the start: a constant gyro bias b (sensor
    /// axes) makes the measured rotation `G_meas = G_true (I − [(M b)×])`, so a bias estimate
    /// corrects it with [`MeasuredTurn::corrected`].
    pub bias_sensitivity_s: Matrix3<f64>,
    /// `W_j = Σ_k Δθ_k[j] Ā_kᵀ` (Ā_k the rotation from the start over sample k) \[rad\]: the
    /// gyro matrix errors `K_g − I = k` add `Σ_j W_j k_{·j}` (k's column j) to the error
    /// rotation ([`MeasuredTurn::error_rotation`]).
    pub scale_sensitivity_rad: [Matrix3<f64>; 3],
    /// `V_j = Σ_k Δv_k[j] Ā_kᵀ` \[m/s\]: a g-sensitivity G adds `Σ_j V_j G_{·j}`. Zero when the
    /// velocity increments were not given ([`TurnIntegrator::push`]).
    pub g_sensitivity_m_s: [Matrix3<f64>; 3],
}

impl MeasuredTurn {
    /// An exactly known turn (no bias sensitivity): rotation G over `duration_s`.
    ///
    /// `const` (for [`crate::controller::Controller::unconfigured`], built in a `static`).
    pub const fn exact(rotation: Matrix3<f64>, duration_s: f64) -> Self {
        MeasuredTurn {
            rotation,
            duration_s,
            bias_sensitivity_s: super::ZERO_33,
            scale_sensitivity_rad: [super::ZERO_33; 3],
            g_sensitivity_m_s: [super::ZERO_33; 3],
        }
    }

    /// The rotation vector ε (sensor axes at the start) by which gyro errors — bias `b`
    /// \[rad/s\], matrix error `k = K_g − I` \[1\], g-sensitivity `g` \[rad/s per m/s²\] — make the
    /// measured rotation differ from the true one, to first order:
    /// `G_true = G_meas exp([ε×])`, `ε = M b + Σ_j W_j k_{·j} + Σ_j V_j g_{·j}`.
    pub fn error_rotation(
        &self,
        b: &Vector3<f64>,
        k: &Matrix3<f64>,
        g: &Matrix3<f64>,
    ) -> Vector3<f64> {
        let mut e = self.bias_sensitivity_s * b;
        for j in 0..3 {
            e += self.scale_sensitivity_rad[j] * k.column(j);
            e += self.g_sensitivity_m_s[j] * g.column(j);
        }
        e
    }

    /// The rotation with the effect of a gyro bias `gyro_bias_rad_s` (sensor axes) taken out:
    /// `G_meas exp([(M b)×])`.
    pub fn corrected(&self, gyro_bias_rad_s: &Vector3<f64>) -> Matrix3<f64> {
        self.rotation * exp_so3(&(self.bias_sensitivity_s * gyro_bias_rad_s))
    }

    /// The attitude (local-level → sensor) at the end of the interval from the one at its start,
    /// given the Earth rate `w_n` \[rad/s\] in the local-level frame: `C_end = G C_start exp([ω_n×] T)`.
    pub fn propagate(&self, c_start: &Matrix3<f64>, w_n: &Vector3<f64>) -> Matrix3<f64> {
        self.rotation * c_start * exp_so3(&(w_n * self.duration_s))
    }
}

/// Integrates gyro increments into the rotation of the sensor axes: one rotation vector per
/// sample with the two-sample coning correction `φ_k = Δθ_k + (1/12) Δθ_{k−1} × Δθ_k`
/// (Savage). The Earth rate seen from turning axes is a slow coning motion; without the
/// correction it leaves errors of order |Δθ_turn × Δθ_earth| per sample.
#[derive(Debug, Clone, Copy, PartialEq)]
// The fields are the crate's for the controller's byte snapshot (`controller::snapshot`).
pub struct TurnIntegrator {
    pub(crate) g: Matrix3<f64>,
    pub(crate) m: Matrix3<f64>,
    pub(crate) w: [Matrix3<f64>; 3],
    pub(crate) v: [Matrix3<f64>; 3],
    pub(crate) prev: Vector3<f64>,
    pub(crate) t_s: f64,
    pub(crate) samples: u64,
}

impl Default for TurnIntegrator {
    fn default() -> Self {
        Self::new()
    }
}

impl TurnIntegrator {
    /// Starts at identity.
    ///
    /// `const`, so that a controller can be built in a `static` initialiser
    /// ([`crate::controller::Controller::unconfigured`]) rather than on a microcontroller's
    /// stack.
    pub const fn new() -> Self {
        TurnIntegrator {
            g: super::IDENTITY_33,
            m: super::ZERO_33,
            w: [super::ZERO_33; 3],
            v: [super::ZERO_33; 3],
            prev: super::ZERO_3,
            t_s: 0.0,
            samples: 0,
        }
    }

    /// Starts again (the last increment is kept for the coning correction of the next one:
    /// the stream of samples goes on).
    pub fn reset(&mut self) {
        *self = TurnIntegrator {
            prev: self.prev,
            ..Self::default()
        };
    }

    /// Adds one gyro increment `dtheta_rad` (sensor axes) over `dt_s`, without the velocity
    /// increment (the g-sensitivity of the turn stays zero; see [`Self::push_increments`]).
    ///
    /// Errors (state unchanged): [`FilterError::NonFinite`], [`FilterError::BadInterval`],
    /// [`FilterError::Implausible`].
    pub fn push(&mut self, dt_s: f64, dtheta_rad: &Vector3<f64>) -> Result<(), FilterError> {
        self.push_increments(dt_s, dtheta_rad, &Vector3::zeros())
    }

    /// Adds one sample: gyro increment `dtheta_rad` \[rad\] and velocity increment `dv_m_s`
    /// \[m/s\] (sensor axes) over `dt_s`. The velocity increment only feeds the g-sensitivity
    /// of the turn ([`MeasuredTurn::g_sensitivity_m_s`]).
    ///
    /// Errors (state unchanged): [`FilterError::NonFinite`], [`FilterError::BadInterval`],
    /// [`FilterError::Implausible`].
    pub fn push_increments(
        &mut self,
        dt_s: f64,
        dtheta_rad: &Vector3<f64>,
        dv_m_s: &Vector3<f64>,
    ) -> Result<(), FilterError> {
        // Bounded increments: the sums below stay finite, so `turn` never re-orthonormalises a
        // NaN matrix.
        super::check_sample(self.samples, dt_s, dtheta_rad, dv_m_s)?;
        let phi = dtheta_rad + self.prev.cross(dtheta_rad) / 12.0;
        self.prev = *dtheta_rad;
        // Passive: a body rotation by φ turns fixed vectors by −φ in body axes.
        let g_next = exp_so3(&(-phi)) * self.g;
        // M += ∫ Aᵀ dt over the sample (trapezoid); W_j, V_j likewise per increment.
        let a_mean_t = (self.g.transpose() + g_next.transpose()) * 0.5;
        self.m += a_mean_t * dt_s;
        for j in 0..3 {
            self.w[j] += a_mean_t * dtheta_rad[j];
            self.v[j] += a_mean_t * dv_m_s[j];
        }
        self.g = g_next;
        self.t_s += dt_s;
        self.samples += 1;
        Ok(())
    }

    /// The turn measured so far.
    pub fn turn(&self) -> MeasuredTurn {
        // Re-orthonormalise: thousands of products drift by rounding only, but a DCM it must be.
        let guess = nalgebra::Rotation3::from_matrix_unchecked(self.g);
        // A bounded number of iterations: with 0 ("until converged") a non-finite matrix never
        // converges and the call never returns.
        let r = nalgebra::Rotation3::from_matrix_eps(&self.g, 1e-15, 32, guess);
        MeasuredTurn {
            rotation: r.into_inner(),
            duration_s: self.t_s,
            bias_sensitivity_s: self.m,
            scale_sensitivity_rad: self.w,
            g_sensitivity_m_s: self.v,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::platform::PlatformAxis;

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
            (m.rotation - PlatformAxis::Z.turn_matrix(delta))
                .abs()
                .max()
                < 1e-12,
            "{}",
            (m.rotation - PlatformAxis::Z.turn_matrix(delta))
                .abs()
                .max()
        );
        assert!((m.duration_s - 10.0).abs() < 1e-9);
        assert!(matches!(
            t.push(0.0, &Vector3::zeros()),
            Err(FilterError::BadInterval { .. })
        ));
    }

    /// Issue 15 item 1: one sample of 1e308 rad made the sums NaN and the re-orthonormalisation
    /// of the turn loop for ever. It is refused where it enters, naming the sample.
    #[test]
    fn huge_increment_is_an_error_not_a_hang() {
        let mut t = TurnIntegrator::new();
        t.push(0.01, &Vector3::new(0.0, 0.0, 1e-3)).unwrap();
        for huge in [1e308, 1e154, -1e30, 2.0] {
            let e = t.push(0.01, &Vector3::new(huge, 0.0, 0.0));
            assert!(
                matches!(
                    e,
                    Err(FilterError::Implausible {
                        sample: 1,
                        what: "|dtheta|/dt [rad/s]",
                        ..
                    })
                ),
                "{huge}: {e:?}"
            );
        }
        let e = t.push_increments(0.01, &Vector3::zeros(), &Vector3::new(0.0, 1e300, 0.0));
        assert!(matches!(e, Err(FilterError::Implausible { sample: 1, .. })));
        let e = t.push(1e300, &Vector3::zeros());
        assert!(matches!(
            e,
            Err(FilterError::Implausible { what: "dt_s", .. })
        ));
        // The state is unchanged and the turn is still a rotation.
        let m = t.turn();
        assert!(m.rotation.iter().all(|x| x.is_finite()));
        assert!((m.duration_s - 0.01).abs() < 1e-15);
        // The message prints the value in exponent form, not 300 digits.
        let msg = FilterError::Implausible {
            sample: 1,
            what: "|dtheta|/dt [rad/s]",
            value: 1e308 / 0.01,
        }
        .to_string();
        assert!(msg.len() < 200 && msg.contains("e"), "{msg}");
    }
}
