//! The two-vector method of initial alignment (paper eq. 1) and its first-order error model
//! (eq. 2).
//!
//! From one specific-force vector `f_s` (the accelerometer reading on a fixed base, pointing up)
//! and one angular-rate vector `ω_s` (the gyro reading, the Earth rate), both in sensor axes:
//!
//! ```text
//! δ_H = f / |f|,   δ_E = (ω × f) / |ω × f|,   δ_N = (f × (ω × f)) / |f × (ω × f)|
//! Ĉ = (δ_N, δ_H, δ_E)   (columns; ONHE → sensor)
//! ```
//!
//! No latitude enters the method; it enters only its error model.

use nalgebra::{Matrix3, SMatrix, Vector3};

use crate::attitude::{Attitude, AttitudeError, Euler};
use crate::error::{check_finite, Error};
use crate::frame::{LocalFrame, Site};
use crate::math;

/// Options of [`two_vector`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default))]
#[non_exhaustive]
pub struct TwoVectorConfig {
    /// The smallest accepted acute angle between `f_s` and `ω_s` \[rad\]. On a fixed base the angle
    /// is 90° − |φ|, so the default (0.5°) accepts latitudes up to 89.5°.
    pub min_angle_rad: f64,
}

impl Default for TwoVectorConfig {
    fn default() -> Self {
        TwoVectorConfig {
            min_angle_rad: 0.5 * crate::units::DEG,
        }
    }
}

/// Two-vector alignment (eq. 1): the attitude `C` (`x_s = C x_n`) in `frame` from a specific
/// force `f_s` \[m/s²\] and an angular rate `w_s` \[rad/s\], both in sensor axes.
///
/// Errors: [`Error::NonFinite`], [`Error::ZeroVector`], [`Error::NearlyParallel`] (with the
/// angle between the vectors). The result is always an orthonormal right-handed DCM.
pub fn two_vector(
    f_s: &Vector3<f64>,
    w_s: &Vector3<f64>,
    frame: LocalFrame,
    cfg: &TwoVectorConfig,
) -> Result<Attitude, Error> {
    check_finite(f_s, "specific force f_s")?;
    check_finite(w_s, "angular rate w_s")?;
    // Scale by the largest component first: |v|² of a vector near 1e200 overflows, and its
    // direction is all that is used.
    let (sf, sw) = (f_s.amax(), w_s.amax());
    let (f_s, w_s) = (
        &(f_s / if sf > 0.0 { sf } else { 1.0 }),
        &(w_s / if sw > 0.0 { sw } else { 1.0 }),
    );
    let nf = f_s.norm();
    let nw = w_s.norm();
    if !(nf > f64::MIN_POSITIVE) {
        return Err(Error::ZeroVector {
            what: "specific force f_s",
        });
    }
    if !(nw > f64::MIN_POSITIVE) {
        return Err(Error::ZeroVector {
            what: "angular rate w_s",
        });
    }
    // Normalise first so the products below neither overflow nor underflow.
    let h = f_s / nf;
    let w = w_s / nw;
    let e = w.cross(&h);
    let sin_angle = e.norm();
    // The acute angle between the lines of f and ω.
    let angle = math::atan2(sin_angle, w.dot(&h).abs());
    if !(angle >= cfg.min_angle_rad) || !(sin_angle > 0.0) {
        return Err(Error::NearlyParallel {
            angle_rad: angle,
            min_angle_rad: cfg.min_angle_rad,
        });
    }
    let e = e / sin_angle;
    // h and e are orthonormal, so h × e is already a unit vector (δ_N of eq. 1).
    let n = h.cross(&e);
    let c_onhe = Matrix3::from_columns(&[n, h, e]);
    Ok(Attitude::from_dcm_unchecked(
        frame,
        c_onhe * frame.to_onhe(),
    ))
}

/// The first-order errors of [`two_vector`] (eq. 2) caused by sensor biases.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TwoVectorErrors {
    /// Predicted attitude error Φ (ONHE components) of the estimate.
    pub phi: AttitudeError,
    /// Predicted Euler-angle errors, estimated − true (eq. 2).
    pub euler: Euler,
}

/// The first-order error model of the two-vector method (eq. 2, generalised to any attitude):
/// the attitude error of [`two_vector`] applied to `C_true g_n + δa` and `C_true ω_n + δω`.
///
/// With the biases projected on the geographic axes (δa_N, δa_E, δω_E = components of
/// `C_trueᵀ δa`, `C_trueᵀ δω`):
///
/// ```text
/// Φ_N = −δa_E / g,   Φ_E = δa_N / g,   Φ_H = δω_E / (Ω cos φ) − (δa_E / g) tan φ
/// ```
///
/// and for a level attitude with heading 0 the Euler errors are (eq. 2 as corrected in
/// method.md §7): `δψ = −Φ_H = (δa_E/g) tan φ − δω_E/(Ω cos φ)`, `δϑ = δa_N/g`,
/// `δγ = −δa_E/g`. For other attitudes the Euler errors come from
/// [`AttitudeError::euler_error`].
///
/// `accel_bias_s` \[m/s²\] and `gyro_bias_s` \[rad/s\] are in sensor axes. Errors:
/// [`Error::PolarLatitude`] where `cos φ` is below `sin(min_angle_rad)` (no horizontal Earth
/// rate), [`Error::NonFinite`].
pub fn two_vector_error_model(
    truth: &Attitude,
    site: &Site,
    accel_bias_s: &Vector3<f64>,
    gyro_bias_s: &Vector3<f64>,
    cfg: &TwoVectorConfig,
) -> Result<TwoVectorErrors, Error> {
    check_finite(accel_bias_s, "accelerometer bias")?;
    check_finite(gyro_bias_s, "gyro bias")?;
    let max_lat = core::f64::consts::FRAC_PI_2 - cfg.min_angle_rad;
    site.check_alignable(max_lat)?;
    let c_onhe = truth.in_frame(LocalFrame::Onhe).dcm();
    let da = c_onhe.transpose() * accel_bias_s;
    let dw = c_onhe.transpose() * gyro_bias_s;
    let g = site.gravity_m_s2;
    let (s, c) = (math::sin(site.latitude_rad), math::cos(site.latitude_rad));
    let omega_h = site.horizontal_earth_rate();
    let phi = Vector3::new(-da.z / g, dw.z / omega_h - (da.z / g) * (s / c), da.x / g);
    let phi = AttitudeError { phi_onhe_rad: phi };
    Ok(TwoVectorErrors {
        phi,
        euler: phi.euler_error(truth),
    })
}

/// The linear map of [`two_vector_error_model`]: the attitude error Φ (ONHE components) \[rad\]
/// per sensor-axes accelerometer bias (columns 0..3, per m/s²) and gyro bias (columns 3..6, per
/// rad/s), at the attitude `truth`: `Φ = J (δa_s, δω_s)`.
///
/// Errors as [`two_vector_error_model`] ([`Error::PolarLatitude`]).
///
/// ```
/// use nalgebra::{SVector, Vector3};
/// use sins_core::prelude::*;
/// use sins_core::two_vector::{two_vector_error_jacobian, two_vector_error_model, TwoVectorConfig};
/// let site = Site::new(60.0 * DEG, 0.0).unwrap();
/// let truth = Attitude::from_euler(LocalFrame::Onhe, Euler::new(0.3, 0.01, -0.02));
/// let (da, dw) = (Vector3::new(1e-3, -2e-3, 5e-4), Vector3::new(1e-7, 3e-8, -2e-7));
/// let cfg = TwoVectorConfig::default();
/// let j = two_vector_error_jacobian(&truth, &site, &cfg).unwrap();
/// let phi = j * SVector::<f64, 6>::from_iterator(da.iter().chain(dw.iter()).copied());
/// let m = two_vector_error_model(&truth, &site, &da, &dw, &cfg).unwrap();
/// assert!((phi - m.phi.phi_onhe_rad).norm() < 1e-15);
/// ```
pub fn two_vector_error_jacobian(
    truth: &Attitude,
    site: &Site,
    cfg: &TwoVectorConfig,
) -> Result<SMatrix<f64, 3, 6>, Error> {
    let max_lat = core::f64::consts::FRAC_PI_2 - cfg.min_angle_rad;
    site.check_alignable(max_lat)?;
    let c_onhe = truth.in_frame(LocalFrame::Onhe).dcm();
    let g = site.gravity_m_s2;
    let (s, c) = (math::sin(site.latitude_rad), math::cos(site.latitude_rad));
    let omega_h = site.horizontal_earth_rate();
    // δa_N = C(:,1)·δa_s, δa_E = C(:,3)·δa_s, δω_E = C(:,3)·δω_s (x_s = C x_n).
    let north = c_onhe.column(0);
    let east = c_onhe.column(2);
    let mut j = SMatrix::<f64, 3, 6>::zeros();
    for k in 0..3 {
        j[(0, k)] = -east[k] / g;
        j[(1, k)] = -(east[k] / g) * (s / c);
        j[(1, 3 + k)] = east[k] / omega_h;
        j[(2, k)] = north[k] / g;
    }
    Ok(j)
}

#[cfg(test)]
mod huge_input_tests {
    use super::*;

    /// Issue 15: f = (0, 1e200, 0), w = (1e200, 1e200, 0) overflowed and were called parallel;
    /// they are 45° apart.
    #[test]
    fn two_vector_scales_before_crossing() {
        let f = Vector3::new(0.0, 1e200, 0.0);
        let w = Vector3::new(1e200, 1e200, 0.0);
        let a = two_vector(&f, &w, LocalFrame::Onhe, &TwoVectorConfig::default()).unwrap();
        let c = a.dcm();
        assert!((c.transpose() * c - Matrix3::identity()).abs().max() < 1e-12);
    }
}
