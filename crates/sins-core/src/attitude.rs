//! Attitude: the DCM `C` (local-level → sensor), its quaternion, heading/pitch/roll, and the
//! small attitude error Φ between an estimate and the truth.
//!
//! # Conventions
//! - `C` maps local-level components to sensor components: `x_s = C x_n` (the paper's C, whose
//!   columns are the N, H, E unit vectors in sensor axes when the frame is ONHE).
//! - **Euler angles** describe the sensor axes read as body axes x forward, y left, z up (ROS
//!   REP-103, and the paper's platform with OZ up). They are the aerospace z-y-x angles of the
//!   body axes (forward, right, down) relative to (north, east, down): heading ψ clockwise from
//!   north, pitch ϑ nose-up, roll γ right-side-down. They are computed through NED whatever
//!   local-level frame the attitude is stored in, so they are the same physical angles in all
//!   three frames. A sensor whose axes are not (forward, left, up) is described by composing
//!   with its fixed mount matrix.
//! - **Attitude error** Φ (paper eq. 6): `C_true = C_est (I + [Φ×])` to first order, with
//!   Φ = (Φ_N, Φ_H, Φ_E) in ONHE components, whatever frame the attitudes are in. The paper's
//!   ΔL(Δψ, Δϑ, Δγ) is `I + [Φ×]` with Φ = (Δγ, Δψ, Δϑ). Exactly, we take
//!   `C_true = C_est exp([Φ×])`.
//! - **Euler errors** are estimated minus true (the convention of eq. 2). For a level attitude
//!   with heading 0: δψ = −Φ_H, δϑ = Φ_E, δγ = Φ_N. Note the heading sign: ΔL's "Δψ" is a
//!   counter-clockwise rotation about the vertical, eq. (2)'s δψ a clockwise heading error.
//!
//! # Examples
//!
//! Euler angles survive a round trip through the DCM and a change of local-level frame, and an
//! error Φ applied to an estimate is recovered by [`Attitude::error_to`]:
//!
//! ```
//! use nalgebra::Vector3;
//! use sins_core::attitude::{Attitude, Euler};
//! use sins_core::frame::LocalFrame;
//! use sins_core::units::{ARCMIN, DEG};
//!
//! let e = Euler::new(30.0 * DEG, 2.0 * DEG, -1.0 * DEG);
//! let est = Attitude::from_euler(LocalFrame::Onhe, e);
//! let back = est.in_frame(LocalFrame::Ned).euler(); // the same physical angles
//! assert!((back.heading_rad - e.heading_rad).abs() < 1e-12);
//! assert!((back.pitch_rad - e.pitch_rad).abs() < 1e-12);
//! assert!((back.roll_rad - e.roll_rad).abs() < 1e-12);
//!
//! // the truth is the estimate turned by 5 arcmin about the vertical (an azimuth error)
//! let phi = Vector3::new(0.0, 5.0 * ARCMIN, 0.0);
//! let truth = est.corrected_by(&phi);
//! let err = est.error_to(&truth);
//! assert!((err.vertical_rad() - 5.0 * ARCMIN).abs() < 1e-12);
//! assert!(err.tilt_rad() < 1e-12);
//! ```

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

use crate::error::{check_finite, Error};
use crate::frame::LocalFrame;
use crate::math;

/// Heading, pitch and roll \[rad\] in the convention of the [module docs](self).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Euler {
    /// Heading ψ, clockwise from north, in (−π, π] \[rad\].
    pub heading_rad: f64,
    /// Pitch ϑ, nose (x axis) up, in \[−π/2, π/2\] \[rad\].
    pub pitch_rad: f64,
    /// Roll γ, right side (−y axis) down, in (−π, π] \[rad\].
    pub roll_rad: f64,
}

impl Euler {
    /// Heading, pitch, roll \[rad\].
    pub fn new(heading_rad: f64, pitch_rad: f64, roll_rad: f64) -> Self {
        Euler {
            heading_rad,
            pitch_rad,
            roll_rad,
        }
    }

    /// Component-wise `self − other` with the heading and roll differences wrapped to (−π, π].
    pub fn wrapped_sub(&self, other: &Euler) -> Euler {
        Euler {
            heading_rad: wrap_pi(self.heading_rad - other.heading_rad),
            pitch_rad: self.pitch_rad - other.pitch_rad,
            roll_rad: wrap_pi(self.roll_rad - other.roll_rad),
        }
    }

    /// As a vector (heading, pitch, roll) \[rad\].
    pub fn to_vector(&self) -> Vector3<f64> {
        Vector3::new(self.heading_rad, self.pitch_rad, self.roll_rad)
    }
}

/// Wrap an angle to (−π, π].
pub fn wrap_pi(a: f64) -> f64 {
    use core::f64::consts::PI;
    let mut x = a % (2.0 * PI);
    if x > PI {
        x -= 2.0 * PI;
    } else if x <= -PI {
        x += 2.0 * PI;
    }
    x
}

/// `[v×]`, the cross-product matrix: `[v×] w = v × w`.
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// The rotation `exp([φ×])` (Rodrigues), exact for any angle.
pub fn exp_so3(phi: &Vector3<f64>) -> Matrix3<f64> {
    let theta2 = phi.norm_squared();
    let k = skew(phi);
    let (a, b) = if theta2 < 1e-12 {
        // Taylor series: sin θ/θ and (1 − cos θ)/θ² to 4th order.
        (
            1.0 - theta2 / 6.0 + theta2 * theta2 / 120.0,
            0.5 - theta2 / 24.0 + theta2 * theta2 / 720.0,
        )
    } else if theta2.is_finite() {
        let theta = math::sqrt(theta2);
        (math::sin(theta) / theta, (1.0 - math::cos(theta)) / theta2)
    } else {
        // |φ|² overflows: the angle and the unit axis from the scaled vector (still a
        // rotation, not NaN, for any finite φ).
        let m = phi.amax();
        let u = phi / m;
        let theta = m * u.norm();
        let ku = skew(&(u / u.norm()));
        return Matrix3::identity() + ku * math::sin(theta) + ku * ku * (1.0 - math::cos(theta));
    };
    Matrix3::identity() + k * a + k * k * b
}

/// The rotation vector φ with `exp([φ×]) = r` (|φ| ≤ π).
///
/// Accurate to machine precision near the identity (where the trace alone loses half the
/// digits): the angle comes from `atan2(|vee(R − Rᵀ)|/2, (tr R − 1)/2)`.
pub fn log_so3(r: &Matrix3<f64>) -> Vector3<f64> {
    let v = 0.5
        * Vector3::new(
            r[(2, 1)] - r[(1, 2)],
            r[(0, 2)] - r[(2, 0)],
            r[(1, 0)] - r[(0, 1)],
        );
    let s = v.norm();
    let c = 0.5 * (r.trace() - 1.0);
    let theta = math::atan2(s, c);
    if theta < 1e-8 {
        v
    } else if theta < core::f64::consts::PI - 1e-3 {
        v * (theta / s)
    } else {
        // Near π the antisymmetric part vanishes; the axis comes from the symmetric part.
        Rotation3::from_matrix_unchecked(*r).scaled_axis()
    }
}

/// DCM from FLU body (x forward, y left, z up) to FRD body (x forward, y right, z down).
const FRD_FROM_FLU: Matrix3<f64> = Matrix3::new(1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0);

/// An attitude: the local-level frame it refers to and the DCM `C` with `x_s = C x_n`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Attitude {
    frame: LocalFrame,
    dcm: Matrix3<f64>,
}

impl Attitude {
    /// The linear map of [`AttitudeError::euler_error`] at this attitude: Euler-angle errors
    /// (δψ, δϑ, δγ) \[rad\] per attitude error Φ (ONHE components) \[rad\], `M⁻¹` of the Euler
    /// kinematics `Φ = δψ ∂Φ/∂ψ + δϑ ∂Φ/∂ϑ + δγ ∂Φ/∂γ`. `None` at pitch ±90° (gimbal lock),
    /// where the kinematics are singular.
    pub fn euler_error_jacobian(&self) -> Option<Matrix3<f64>> {
        let e = self.euler();
        // Body-to-NED DCM of the FRD body axes.
        let c_ned_frd = (FRD_FROM_FLU * self.dcm * LocalFrame::Ned.to(self.frame)).transpose();
        let (sp, cp) = (math::sin(e.heading_rad), math::cos(e.heading_rad));
        // Axes of the Euler rotations in NED: down, the rotated y (east after heading), body x.
        let ax_psi = Vector3::new(0.0, 0.0, 1.0);
        let ax_theta = Vector3::new(-sp, cp, 0.0);
        let ax_gamma = c_ned_frd.column(0).into_owned();
        let m = Matrix3::from_columns(&[ax_psi, ax_theta, ax_gamma]);
        // C_est = C_true (I − [Φ×]) means the estimated body axes are the true ones rotated by +Φ
        // about the local-level axes; Euler increments follow from the kinematics d = M⁻¹ Φ.
        m.try_inverse().map(|mi| mi * LocalFrame::Ned.from_onhe())
    }
    /// The attitude from a DCM `C` (`x_s = C x_n`), checked to be a rotation to 1e-9.
    pub fn from_dcm(frame: LocalFrame, dcm: Matrix3<f64>) -> Result<Self, Error> {
        check_finite(&dcm, "attitude DCM")?;
        let dev = (dcm.transpose() * dcm - Matrix3::identity()).abs().max();
        if dev > 1e-9 {
            return Err(Error::NotRotation {
                what: "attitude DCM",
                deviation: dev,
            });
        }
        let det = dcm.determinant();
        if (det - 1.0).abs() > 1e-9 {
            return Err(Error::NotRotation {
                what: "attitude DCM",
                deviation: (det - 1.0).abs(),
            });
        }
        Ok(Attitude { frame, dcm })
    }

    /// Without the orthonormality check (the caller guarantees a rotation).
    pub fn from_dcm_unchecked(frame: LocalFrame, dcm: Matrix3<f64>) -> Self {
        Attitude { frame, dcm }
    }

    /// From a unit quaternion `q` rotating local-level components into sensor components
    /// (`x_s = q * x_n`).
    pub fn from_quaternion(frame: LocalFrame, q: &UnitQuaternion<f64>) -> Self {
        Attitude {
            frame,
            dcm: q.to_rotation_matrix().into_inner(),
        }
    }

    /// From heading, pitch and roll (sensor axes = forward, left, up; see the module docs).
    pub fn from_euler(frame: LocalFrame, e: Euler) -> Self {
        let (sp, cp) = (math::sin(e.heading_rad), math::cos(e.heading_rad));
        let (st, ct) = (math::sin(e.pitch_rad), math::cos(e.pitch_rad));
        let (sr, cr) = (math::sin(e.roll_rad), math::cos(e.roll_rad));
        // C_frd←ned = R1(γ) R2(ϑ) R3(ψ)
        let c_frd_ned = Matrix3::new(
            ct * cp,
            ct * sp,
            -st,
            sr * st * cp - cr * sp,
            sr * st * sp + cr * cp,
            sr * ct,
            cr * st * cp + sr * sp,
            cr * st * sp - sr * cp,
            cr * ct,
        );
        let c_s_ned = FRD_FROM_FLU.transpose() * c_frd_ned;
        Attitude {
            frame,
            dcm: c_s_ned * frame.to(LocalFrame::Ned),
        }
    }

    /// The local-level frame `C` refers to.
    pub fn frame(&self) -> LocalFrame {
        self.frame
    }

    /// The DCM `C` (`x_s = C x_n`).
    pub fn dcm(&self) -> Matrix3<f64> {
        self.dcm
    }

    /// The unit quaternion of `C` (`x_s = q * x_n`).
    pub fn quaternion(&self) -> UnitQuaternion<f64> {
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(self.dcm))
    }

    /// The same physical attitude referred to another local-level frame.
    pub fn in_frame(&self, frame: LocalFrame) -> Attitude {
        Attitude {
            frame,
            dcm: self.dcm * frame.to(self.frame),
        }
    }

    /// Heading, pitch and roll (module-docs convention; the same in every frame).
    pub fn euler(&self) -> Euler {
        let c = FRD_FROM_FLU * self.dcm * LocalFrame::Ned.to(self.frame);
        let s = (-c[(0, 2)]).clamp(-1.0, 1.0);
        Euler {
            heading_rad: math::atan2(c[(0, 1)], c[(0, 0)]),
            pitch_rad: math::asin(s),
            roll_rad: math::atan2(c[(1, 2)], c[(2, 2)]),
        }
    }

    /// The attitude `C exp([Φ×])` for an error Φ in ONHE components (`self` taken as the
    /// estimate, the result is the truth it implies).
    pub fn corrected_by(&self, phi_onhe: &Vector3<f64>) -> Attitude {
        let phi_n = self.frame.from_onhe() * phi_onhe;
        Attitude {
            frame: self.frame,
            dcm: self.dcm * exp_so3(&phi_n),
        }
    }

    /// The error of `self` (the estimate) against `truth`: Φ with `C_true = C_est exp([Φ×])`.
    pub fn error_to(&self, truth: &Attitude) -> AttitudeError {
        let truth = truth.in_frame(self.frame);
        let phi_n = log_so3(&(self.dcm.transpose() * truth.dcm));
        AttitudeError {
            phi_onhe_rad: self.frame.to_onhe() * phi_n,
        }
    }
}

/// A small attitude error Φ (paper eq. 6): `C_true = C_est (I + [Φ×])`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct AttitudeError {
    /// Φ = (Φ_N, Φ_H, Φ_E) in ONHE components \[rad\]: about north, up and east.
    pub phi_onhe_rad: Vector3<f64>,
}

impl AttitudeError {
    /// About north Φ_N (the paper's Δγ) \[rad\].
    pub fn north_rad(&self) -> f64 {
        self.phi_onhe_rad.x
    }
    /// About the vertical Φ_H (the paper's Δψ in ΔL) \[rad\]: the azimuth error.
    pub fn vertical_rad(&self) -> f64 {
        self.phi_onhe_rad.y
    }
    /// About east Φ_E (the paper's Δϑ) \[rad\].
    pub fn east_rad(&self) -> f64 {
        self.phi_onhe_rad.z
    }
    /// The tilt (vertical) error √(Φ_N² + Φ_E²) \[rad\].
    pub fn tilt_rad(&self) -> f64 {
        math::hypot(self.phi_onhe_rad.x, self.phi_onhe_rad.z)
    }
    /// The whole rotation angle |Φ| \[rad\].
    pub fn angle_rad(&self) -> f64 {
        self.phi_onhe_rad.norm()
    }

    /// First-order Euler-angle errors (estimated − true, eq. 2 convention) for this error,
    /// linearised at the attitude `est` (the estimate or the truth: the two differ by second-order
    /// terms only): solves `Φ = δψ ∂Φ/∂ψ + δϑ ∂Φ/∂ϑ + δγ ∂Φ/∂γ` from the Euler kinematics.
    /// At pitch ±90° (gimbal lock) the kinematics are singular; then it returns the exact
    /// difference of the Euler angles of `est` and the truth it implies.
    pub fn euler_error(&self, est: &Attitude) -> Euler {
        match est.euler_error_jacobian() {
            Some(k) => {
                let d = k * self.phi_onhe_rad;
                Euler::new(d.x, d.y, d.z)
            }
            None => est
                .euler()
                .wrapped_sub(&est.corrected_by(&self.phi_onhe_rad).euler()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::units::DEG;

    #[test]
    fn euler_round_trip_all_frames() {
        let e = Euler::new(30.0 * DEG, -10.0 * DEG, 5.0 * DEG);
        for f in LocalFrame::ALL {
            let a = Attitude::from_euler(f, e);
            let back = a.euler();
            assert!(
                (back.to_vector() - e.to_vector()).norm() < 1e-14,
                "{f:?} {back:?}"
            );
            // quaternion round trip
            let q = a.quaternion();
            assert!((Attitude::from_quaternion(f, &q).dcm() - a.dcm()).norm() < 1e-14);
        }
    }

    #[test]
    fn paper_series_one_start_is_heading_west() {
        // Platform OX to the west and OZ up (ONHE): x_s = C x_n, columns of C are N, H, E in
        // sensor axes. OX = −E, OZ = H, OY = OZ × OX = H × (−E) = −N.
        let c = Matrix3::from_rows(&[
            Vector3::new(0.0, 0.0, -1.0).transpose(),
            Vector3::new(-1.0, 0.0, 0.0).transpose(),
            Vector3::new(0.0, 1.0, 0.0).transpose(),
        ]);
        let a = Attitude::from_dcm(LocalFrame::Onhe, c).unwrap();
        let e = a.euler();
        assert!((e.heading_rad.abs() - 0.0).abs() > 1.0);
        assert!((wrap_pi(e.heading_rad + 90.0 * DEG)).abs() < 1e-12, "{e:?}");
        assert!(e.pitch_rad.abs() < 1e-12 && e.roll_rad.abs() < 1e-12);
    }

    #[test]
    fn level_north_error_signs() {
        let truth = Attitude::from_euler(LocalFrame::Onhe, Euler::default());
        // Estimated attitude whose heading is 1 mrad clockwise of the truth.
        let est = Attitude::from_euler(LocalFrame::Onhe, Euler::new(1e-3, 0.0, 0.0));
        let phi = est.error_to(&truth);
        assert!((phi.vertical_rad() + 1e-3).abs() < 1e-12 * 1e3, "{phi:?}");
        let de = phi.euler_error(&est);
        assert!((de.heading_rad - 1e-3).abs() < 1e-9, "{de:?}");
    }

    #[test]
    fn non_rotation_rejected() {
        let m = Matrix3::identity() * 1.1;
        assert!(matches!(
            Attitude::from_dcm(LocalFrame::Ned, m),
            Err(Error::NotRotation { .. })
        ));
        let r = Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, -1.0);
        assert!(Attitude::from_dcm(LocalFrame::Ned, r).is_err());
        let mut n = Matrix3::identity();
        n[(0, 0)] = f64::NAN;
        assert!(matches!(
            Attitude::from_dcm(LocalFrame::Ned, n),
            Err(Error::NonFinite { .. })
        ));
    }
}

#[cfg(test)]
mod huge_input_tests {
    use super::*;

    /// Issue 15: `corrected_by([1e160, 0, 0])` gave a NaN DCM.
    #[test]
    fn exp_of_a_huge_rotation_vector_is_a_rotation() {
        let r = exp_so3(&Vector3::new(1e160, 0.0, 0.0));
        assert!(r.iter().all(|x| x.is_finite()));
        assert!((r.transpose() * r - Matrix3::identity()).abs().max() < 1e-12);
    }
}
