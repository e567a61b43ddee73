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

/// The shortest rotation taking the direction of `a` to the direction of `b` (about `a × b`);
/// for opposite directions a half-turn about an axis perpendicular to `a`. `None` when either
/// vector is zero or not finite.
///
/// ```
/// use nalgebra::Vector3;
/// use sins_core::attitude::rotation_between;
/// let (a, b) = (Vector3::x(), Vector3::new(0.0, 0.0, -2.0));
/// let r = rotation_between(&a, &b).unwrap();
/// assert!((r * a - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-15);
/// let flip = rotation_between(&a, &-a).unwrap();
/// assert!((flip * a + a).norm() < 1e-15);
/// ```
pub fn rotation_between(a: &Vector3<f64>, b: &Vector3<f64>) -> Option<Matrix3<f64>> {
    let (na, nb) = (a.norm(), b.norm());
    if !(na > 0.0 && nb > 0.0 && na.is_finite() && nb.is_finite()) {
        return None;
    }
    let (a, b) = (a / na, b / nb);
    let c = a.cross(&b);
    let s = c.norm();
    if s < 1e-12 {
        if a.dot(&b) > 0.0 {
            return Some(Matrix3::identity());
        }
        // Opposite: a half-turn about an axis perpendicular to `a` — x made perpendicular to
        // it, or y when `a` lies along x.
        let axis = [Vector3::x(), Vector3::y()]
            .into_iter()
            .map(|e| e - a * a.dot(&e))
            .find(|p| p.norm() > 0.5)
            .unwrap_or_else(Vector3::y)
            .normalize();
        return Some(exp_so3(&(axis * core::f64::consts::PI)));
    }
    Some(exp_so3(&(c / s * math::atan2(s, a.dot(&b)))))
}

/// The rotation vector φ with `exp([φ×]) = r` (|φ| ≤ π).
///
/// Accurate to machine precision near the identity (where the trace alone loses half the
/// digits): the angle comes from `atan2(|vee(R − Rᵀ)|/2, (tr R − 1)/2)`. Beyond a quarter turn
/// the axis comes from the symmetric part instead, so it stays accurate up to and including a
/// half turn (where the antisymmetric part vanishes). At exactly θ = π both φ and −φ are valid;
/// the sign then follows the (noise-level) antisymmetric part, else the largest axis component
/// is positive.
pub fn log_so3(r: &Matrix3<f64>) -> Vector3<f64> {
    // vee((R − Rᵀ)/2) = sin θ · u (Rodrigues: R = I + sin θ [u×] + (1 − cos θ) [u×]²).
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
        // sin θ / θ = 1 to within θ²/6 < 1e-16.
        v
    } else if c >= 0.0 {
        // θ ≤ π/2: sin θ ≥ 1/√2, so the antisymmetric part carries the axis to full precision.
        v * (theta / s)
    } else {
        theta * half_turn_side_axis(r, c, &v)
    }
}

/// The unit axis u of a rotation beyond a quarter turn (cos θ = `c` < 0) from the symmetric
/// part: `(R + Rᵀ)/2 = cos θ I + (1 − cos θ) u uᵀ`, so `B = ((R + Rᵀ)/2 − cos θ I)/(1 − cos θ)
/// = u uᵀ`; its column of largest diagonal is the best-conditioned multiple of u (its relative
/// error is ε/(1 − cos θ) ≤ ε, against ε/sin θ from the antisymmetric part, which is unbounded
/// at π). The sign is that of `v = sin θ u` where `v` is not zero.
fn half_turn_side_axis(r: &Matrix3<f64>, c: f64, v: &Vector3<f64>) -> Vector3<f64> {
    let sym = 0.5 * (r + r.transpose());
    let b = (sym - Matrix3::identity() * c) / (1.0 - c);
    let k = (0..3)
        .max_by(|&i, &j| b[(i, i)].total_cmp(&b[(j, j)]))
        .unwrap_or(0);
    let col = b.column(k).into_owned();
    let n = col.norm();
    if !(n > 0.0) {
        // Not reachable for a rotation (the largest diagonal of u uᵀ is ≥ 1/3); keep a finite
        // answer for a non-rotation instead of a NaN.
        return Vector3::zeros();
    }
    let u = col / n;
    if u.dot(v) < 0.0 {
        -u
    } else {
        u
    }
}

/// The tolerance of [`Attitude::from_dcm`]: a DCM is a rotation when ‖CᵀC − I‖_max and
/// |det C − 1| are at most this.
pub const DCM_TOLERANCE: f64 = 1e-9;

/// The tolerance for a DCM stored in single precision: float32 rounding leaves a rotation up
/// to a few ε₃₂ ≈ 1.2e-7 from orthonormal (3.6e-8 was seen in practice), so 1e-6 accepts every
/// rounded rotation and still refuses anything that is not one.
pub const DCM_TOLERANCE_F32: f64 = 1e-6;

/// `Ok(deviation)` when `m` is a rotation to `tolerance`: finite, ‖mᵀm − I‖_max ≤ `tolerance`
/// and |det m − 1| ≤ `tolerance` (which refuses reflections, −I, 2·I and the zero matrix);
/// the deviation returned is the larger of the two. Otherwise [`Error::NotRotation`] naming
/// `what` (or [`Error::NonFinite`]).
pub fn check_rotation(m: &Matrix3<f64>, what: &'static str, tolerance: f64) -> Result<f64, Error> {
    check_finite(m, what)?;
    let dev = (m.transpose() * m - Matrix3::identity()).abs().max();
    if !(dev <= tolerance) {
        return Err(Error::NotRotation {
            what,
            deviation: dev,
        });
    }
    // Orthonormal to `tolerance` leaves det = ±1: the determinant separates reflections.
    let det_dev = (m.determinant() - 1.0).abs();
    if !(det_dev <= tolerance) {
        return Err(Error::NotRotation {
            what,
            deviation: det_dev,
        });
    }
    Ok(dev.max(det_dev))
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
    /// The attitude from a DCM `C` (`x_s = C x_n`), checked to be a rotation to
    /// [`DCM_TOLERANCE`] (1e-9).
    pub fn from_dcm(frame: LocalFrame, dcm: Matrix3<f64>) -> Result<Self, Error> {
        check_rotation(&dcm, "attitude DCM", DCM_TOLERANCE)?;
        Ok(Attitude { frame, dcm })
    }

    /// The attitude from a DCM known only to a coarser precision (e.g. one stored in single
    /// precision: [`DCM_TOLERANCE_F32`]), checked to be a rotation to `tolerance`. A matrix
    /// within [`DCM_TOLERANCE`] is kept as given (the same attitude as [`Attitude::from_dcm`]);
    /// a coarser one is replaced by the nearest rotation, so that an `Attitude` always holds a
    /// rotation to 1e-9. A `tolerance` that is NaN refuses every matrix.
    pub fn from_dcm_within(
        frame: LocalFrame,
        dcm: Matrix3<f64>,
        tolerance: f64,
    ) -> Result<Self, Error> {
        let dev = check_rotation(&dcm, "attitude DCM", tolerance)?;
        if dev <= DCM_TOLERANCE {
            return Ok(Attitude { frame, dcm });
        }
        // Shepperd's quaternion is within O(dev) of the input; a few iterations of the
        // nearest-rotation fixed point (nalgebra's `from_matrix_eps`) from it finish the job.
        // (`from_rotation_matrix` does not normalise what it builds from a non-rotation.)
        let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(dcm));
        let guess = UnitQuaternion::new_normalize(q.into_inner()).to_rotation_matrix();
        let r = Rotation3::from_matrix_eps(&dcm, f64::EPSILON, 32, guess);
        Ok(Attitude {
            frame,
            dcm: r.into_inner(),
        })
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

#[cfg(test)]
mod log_tests {
    //! Issue 29 item 8: `log_so3` returned zero for every exact half turn and the wrong axis
    //! near π; `dcm_to_*` paths accepted non-rotations.
    use super::*;
    use core::f64::consts::PI;
    use proptest::prelude::*;

    /// A unit axis from spherical angles (covers every direction).
    fn axis(az: f64, el: f64) -> Vector3<f64> {
        Vector3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin())
    }

    /// `exp(log R) = R` to `tol` (the round trip that holds for every rotation, at π too).
    fn assert_round_trip(r: &Matrix3<f64>, tol: f64) {
        let phi = log_so3(r);
        assert!(phi.norm() <= PI + 1e-15, "|φ| = {} > π", phi.norm());
        let back = exp_so3(&phi);
        let d = (back - r).abs().max();
        assert!(d < tol, "exp(log R) − R = {d:e} for R = {r}, φ = {phi}");
    }

    #[test]
    fn exact_half_turns_about_the_frame_axes() {
        // diag(1, −1, −1) is the FLU ↔ FRD flip, a half turn about x.
        for (k, d) in [
            Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0)),
            Matrix3::from_diagonal(&Vector3::new(-1.0, 1.0, -1.0)),
            Matrix3::from_diagonal(&Vector3::new(-1.0, -1.0, 1.0)),
        ]
        .iter()
        .enumerate()
        {
            let phi = log_so3(d);
            assert!((phi.norm() - PI).abs() < 1e-15, "{phi}");
            let mut want = Vector3::zeros();
            want[k] = PI;
            // ±π e_k are both right; the sign convention makes the axis component positive.
            assert!((phi - want).norm() < 1e-15, "axis {k}: {phi}");
            assert_round_trip(d, 1e-15);
        }
        assert!(FRD_FROM_FLU == Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0)));
    }

    #[test]
    fn exact_half_turns_about_random_axes() {
        // u uᵀ·2 − I is the exact half turn about u (no sin term at all).
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..200 {
            let u = axis(2.0 * PI * next(), PI * (next() - 0.5));
            let r = 2.0 * u * u.transpose() - Matrix3::identity();
            let phi = log_so3(&r);
            assert!((phi.norm() - PI).abs() < 1e-14, "{phi}");
            // parallel to u, either sign
            assert!(phi.normalize().dot(&u).abs() > 1.0 - 1e-14, "{phi} vs {u}");
            assert_round_trip(&r, 1e-14);
        }
    }

    #[test]
    fn near_half_turn_axis_and_angle_are_accurate() {
        let u = axis(0.7, -0.3);
        for delta in [1e-3, 1e-4, 1e-6, 1e-8, 1e-10, 1e-12] {
            for sign in [1.0, -1.0] {
                let v = sign * (PI - delta) * u;
                let phi = log_so3(&exp_so3(&v));
                // Before the fix the axis came from R − Rᵀ = 2 sin θ [u×], relative error
                // ε/δ: 1e-4 at δ = 1e-12.
                assert!((phi - v).norm() < 1e-14, "δ = {delta:e}: {phi} vs {v}");
            }
        }
    }

    #[test]
    fn error_to_of_a_half_turn_is_a_half_turn() {
        let a = Attitude::from_euler(LocalFrame::Ned, Euler::default());
        let b = Attitude::from_dcm(LocalFrame::Ned, a.dcm() * FRD_FROM_FLU).unwrap();
        let e = a.error_to(&b);
        assert!((e.angle_rad() - PI).abs() < 1e-15, "{e:?}");
    }

    proptest! {
        /// log(exp(v)) = v for |v| < π (there the logarithm is unique).
        #[test]
        fn log_inverts_exp_below_pi(
            az in 0.0..2.0 * PI,
            el in -PI / 2.0..PI / 2.0,
            theta in 0.0..PI,
        ) {
            let v = theta * axis(az, el);
            let phi = log_so3(&exp_so3(&v));
            prop_assert!((phi - v).norm() < 2e-14 * (1.0 + theta), "{} vs {}", phi, v);
        }

        /// Up to π inclusive: within 1e-9 of π the logarithm is ±v (both valid at π), and
        /// exp(log R) = R always.
        #[test]
        fn log_inverts_exp_up_to_pi(
            az in 0.0..2.0 * PI,
            el in -PI / 2.0..PI / 2.0,
            k in 0u32..13,
        ) {
            let delta = if k == 12 { 0.0 } else { 10f64.powi(-(k as i32)) };
            let v = (PI - delta) * axis(az, el);
            let r = exp_so3(&v);
            let phi = log_so3(&r);
            if delta > 1e-9 {
                prop_assert!((phi - v).norm() < 1e-13, "{} vs {}", phi, v);
            } else {
                prop_assert!(
                    (phi - v).norm() < 1e-8 || (phi + v).norm() < 1e-8,
                    "{} vs ±{}", phi, v
                );
            }
            prop_assert!((exp_so3(&phi) - r).abs().max() < 1e-14);
        }
    }

    #[test]
    fn non_rotations_are_refused_by_the_check() {
        let reflection = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0));
        for (m, name) in [
            (reflection, "reflection"),
            (-Matrix3::identity(), "−I"),
            (2.0 * Matrix3::identity(), "2·I"),
            (Matrix3::zeros(), "zero"),
        ] {
            assert!(
                matches!(
                    check_rotation(&m, "dcm", DCM_TOLERANCE_F32),
                    Err(Error::NotRotation { what: "dcm", .. })
                ),
                "{name}"
            );
            assert!(Attitude::from_dcm_within(LocalFrame::Onhe, m, DCM_TOLERANCE_F32).is_err());
        }
        assert!(matches!(
            check_rotation(&Matrix3::identity(), "dcm", f64::NAN),
            Err(Error::NotRotation { .. })
        ));
    }

    #[test]
    fn a_single_precision_rotation_is_accepted_and_made_orthonormal() {
        let r = exp_so3(&Vector3::new(0.3, -1.2, 2.0));
        // rounded to f32 like a float32 numpy array
        let r32 = r.map(|x| x as f32 as f64);
        let dev = (r32.transpose() * r32 - Matrix3::identity()).abs().max();
        assert!(
            dev > DCM_TOLERANCE,
            "the test needs a rounded matrix ({dev:e})"
        );
        assert!(Attitude::from_dcm(LocalFrame::Onhe, r32).is_err());
        let a = Attitude::from_dcm_within(LocalFrame::Onhe, r32, DCM_TOLERANCE_F32).unwrap();
        let c = a.dcm();
        let orth = (c.transpose() * c - Matrix3::identity()).abs().max();
        assert!(orth < 1e-15, "{orth:e}");
        assert!((c - r).abs().max() < 1e-7, "{}", (c - r).abs().max());
        // an f64 rotation within 1e-9 is kept bit for bit
        let b = Attitude::from_dcm_within(LocalFrame::Onhe, r, DCM_TOLERANCE_F32).unwrap();
        assert_eq!(b.dcm(), r);
    }
}
