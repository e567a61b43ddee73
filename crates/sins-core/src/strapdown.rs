//! The strapdown attitude and velocity update from IMU increments, with the two-sample coning
//! and sculling corrections, in a local-level frame on a fixed site or in an inertial frame.
//!
//! # Algorithm
//! One update per sample `m` with the gyro increment α_m = ∫ω dt \[rad\] and the accelerometer
//! increment υ_m = ∫f dt \[m/s\] of the sample and those of the previous sample (Savage,
//! *Strapdown Inertial Navigation Integration Algorithm Design*, JGCD 21(1–2), 1998, the
//! "previous-cycle" two-sample forms; also Savage, *Strapdown Analytics* §7.1.1.1, §7.2.2.2):
//!
//! ```text
//! φ_m      = α_m + (1/12) α_{m−1} × α_m                           coning (Part 1, eq. 50)
//! ΔV_rot   = ½ α_m × υ_m                                          rotation (Part 2, eq. 26)
//! ΔV_scul  = (1/12) (α_{m−1} × υ_m + υ_{m−1} × α_m)                sculling (Part 2, eq. 26)
//! C_bⁿ(m)  = exp(−[ζ×]) C_bⁿ(m−1) exp([φ_m×]),   ζ = ω_inⁿ T      attitude
//! vⁿ(m)    = vⁿ(m−1) + (I − ½[ζ×]) C_bⁿ(m−1) (υ_m + ΔV_rot + ΔV_scul)
//!            + (gⁿ − 2 ω_ieⁿ × vⁿ) T                              velocity
//! ```
//!
//! The coning term is the part of the rotation vector that the sum of increments misses when
//! the rotation axis moves within the sample; the sculling term is the same for a specific
//! force that rotates with the body (the rectified product of an oscillating rate and force).
//! On a fixed site the transport rate is zero, so ω_inⁿ = ω_ieⁿ, and the position does not
//! change: only attitude and velocity are integrated. With ω = 0 and g = 0 the same update
//! integrates the attitude and the specific force in an inertial frame
//! ([`Strapdown::inertial`]), which is what the inertial-frame alignment needs.
//!
//! # Conventions
//! Internally the state is `q_nb`, the rotation from sensor to reference axes
//! (`x_n = q_nb x_s`, `C_bⁿ = Cᵀ` of [`crate::attitude`]). A correction
//! [`Strapdown::correct`] takes the misalignment φ of the computed reference axes in reference
//! components, `C_bⁿ,computed = (I − [φ×]) C_bⁿ,true`, i.e. φ = −Φ of the crate's attitude
//! error convention.
//!
//! # Examples
//! ```
//! use nalgebra::Vector3;
//! use sins_core::prelude::*;
//! use sins_core::strapdown::Strapdown;
//! let site = Site::new(45.0 * DEG, 0.0).unwrap();
//! let frame = LocalFrame::Ned;
//! let truth = Attitude::from_euler(frame, Euler::new(30.0 * DEG, 1.0 * DEG, -2.0 * DEG));
//! let mut s = Strapdown::local_level(&site, frame, &truth).unwrap();
//! // A perfect IMU on a fixed base: the Earth rate and the apparent gravity in sensor axes.
//! let (w_s, f_s) = (truth.dcm() * site.earth_rate(frame), truth.dcm() * site.specific_force(frame));
//! let dt = 0.01;
//! for _ in 0..10_000 {
//!     s.update(dt, &(w_s * dt), &(f_s * dt));
//! }
//! assert!(s.attitude().error_to(&truth).angle_rad() < 1e-12);
//! assert!(s.velocity_m_s().norm() < 1e-9);
//! ```

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use crate::attitude::Attitude;
use crate::error::Error;
use crate::frame::{LocalFrame, Site};
use crate::math;

/// The unit quaternion of the rotation vector `phi` \[rad\] (`exp([φ×])`).
///
/// Below 10 mrad the half-angle functions come from their Taylor series (the truncation,
/// θ⁶/46080, stays below 3·10⁻¹⁷): per-sample rotations are that small, and the series saves
/// a square root and two transcendental calls in the hottest line of the update.
#[inline]
pub fn quaternion_from_rotation_vector(phi: &Vector3<f64>) -> UnitQuaternion<f64> {
    let t2 = phi.norm_squared();
    let (c, s) = if t2 < 1e-4 {
        (
            1.0 - t2 / 8.0 + t2 * t2 / 384.0,
            0.5 - t2 / 48.0 + t2 * t2 / 3840.0,
        )
    } else {
        let t = math::sqrt(t2);
        (math::cos(0.5 * t), math::sin(0.5 * t) / t)
    };
    UnitQuaternion::new_unchecked(Quaternion::new(c, s * phi.x, s * phi.y, s * phi.z))
}

/// The two-sample coning and sculling compensation of one stream of increments (see the
/// [module docs](self)): it keeps the previous sample's increments.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ConingSculling {
    prev_dtheta: Vector3<f64>,
    prev_dv: Vector3<f64>,
}

/// One sample's compensated increments (sensor axes at the start of the sample).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Compensated {
    /// The rotation vector φ_m of the sample \[rad\]: α_m with the coning correction.
    pub rotation_vector_rad: Vector3<f64>,
    /// The velocity increment υ_m + ΔV_rot + ΔV_scul \[m/s\], referred to the sensor axes at the
    /// start of the sample.
    pub dv_m_s: Vector3<f64>,
}

impl ConingSculling {
    /// No previous sample (the first sample gets no coning or sculling term).
    pub fn new() -> Self {
        Self::default()
    }

    /// Forgets the previous sample (after a gap in the stream).
    pub fn reset(&mut self) {
        *self = Self::default();
    }

    /// Compensates one sample: gyro increment `dtheta_rad` \[rad\] and velocity increment
    /// `dv_m_s` \[m/s\] in sensor axes.
    #[inline]
    pub fn compensate(&mut self, dtheta_rad: &Vector3<f64>, dv_m_s: &Vector3<f64>) -> Compensated {
        let a = dtheta_rad;
        let u = dv_m_s;
        let phi = a + self.prev_dtheta.cross(a) * (1.0 / 12.0);
        let dv = u
            + a.cross(u) * 0.5
            + (self.prev_dtheta.cross(u) + self.prev_dv.cross(a)) * (1.0 / 12.0);
        self.prev_dtheta = *a;
        self.prev_dv = *u;
        Compensated {
            rotation_vector_rad: phi,
            dv_m_s: dv,
        }
    }
}

/// Strapdown attitude and velocity of a sensor in a reference frame that is either a
/// local-level frame on a fixed site (rotating with the Earth) or inertial.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Strapdown {
    frame: LocalFrame,
    q_nb: UnitQuaternion<f64>,
    v_n: Vector3<f64>,
    /// Rotation rate of the reference frame ω_inⁿ \[rad/s\] (zero for an inertial frame).
    w_n: Vector3<f64>,
    /// Gravity (plumb-bob, pointing down) gⁿ \[m/s²\] (zero for the integration of specific
    /// force in an inertial frame).
    g_n: Vector3<f64>,
    cs: ConingSculling,
    updates: u32,
}

impl Strapdown {
    /// In the local-level `frame` on the fixed `site`, starting at `attitude` (converted to
    /// `frame`) at rest: the frame turns with the Earth rate of the site, gravity is the site's.
    ///
    /// Errors: [`Error::NonFinite`] if the attitude is not finite.
    pub fn local_level(site: &Site, frame: LocalFrame, attitude: &Attitude) -> Result<Self, Error> {
        let a = attitude.in_frame(frame);
        crate::error::check_finite(&a.dcm(), "strapdown start attitude")?;
        Ok(Strapdown {
            frame,
            q_nb: a.quaternion().inverse(),
            v_n: Vector3::zeros(),
            w_n: site.earth_rate(frame),
            g_n: -site.specific_force(frame),
            cs: ConingSculling::new(),
            updates: 0,
        })
    }

    /// In the inertial frame that coincides with the sensor axes at the start: the attitude is
    /// the rotation of the sensor since the start, the "velocity" the integral of the specific
    /// force in those frozen axes (no gravity, no Coriolis). The frame tag is meaningless here.
    pub fn inertial() -> Self {
        Strapdown {
            frame: LocalFrame::Onhe,
            q_nb: UnitQuaternion::identity(),
            v_n: Vector3::zeros(),
            w_n: Vector3::zeros(),
            g_n: Vector3::zeros(),
            cs: ConingSculling::new(),
            updates: 0,
        }
    }

    /// One sample: gyro increment `dtheta_rad` \[rad\] and velocity increment `dv_m_s` \[m/s\] in
    /// sensor axes over `dt_s` \[s\]. No checks: the caller validates its samples.
    #[inline]
    pub fn update(&mut self, dt_s: f64, dtheta_rad: &Vector3<f64>, dv_m_s: &Vector3<f64>) {
        let c = self.cs.compensate(dtheta_rad, dv_m_s);
        let zeta = self.w_n * dt_s;
        // The increment is resolved with the attitude at the start of the sample; the reference
        // frame turns by ζ meanwhile, on average by ζ/2 (Savage Part 2, eq. 11).
        let dv_n = self.q_nb.transform_vector(&c.dv_m_s);
        let dv_n = dv_n - zeta.cross(&dv_n) * 0.5;
        self.v_n += dv_n + (self.g_n - self.w_n.cross(&self.v_n) * 2.0) * dt_s;
        let q_body = quaternion_from_rotation_vector(&c.rotation_vector_rad);
        self.q_nb = if zeta.norm_squared() > 0.0 {
            quaternion_from_rotation_vector(&(-zeta)) * self.q_nb * q_body
        } else {
            self.q_nb * q_body
        };
        // Products of unit quaternions drift from unit norm by rounding only; one Newton step
        // every 64 updates keeps them at machine precision without a square root per sample.
        self.updates = self.updates.wrapping_add(1);
        if self.updates % 64 == 0 {
            self.q_nb.renormalize_fast();
        }
    }

    /// The attitude (local-level → sensor, `x_s = C x_n`) in the frame given at construction.
    pub fn attitude(&self) -> Attitude {
        Attitude::from_quaternion(self.frame, &self.q_nb.inverse())
    }

    /// The rotation from sensor to reference axes, `x_n = q x_s`.
    pub fn sensor_to_reference(&self) -> UnitQuaternion<f64> {
        self.q_nb
    }

    /// The velocity \[m/s\] in reference axes (for [`Strapdown::inertial`], the integrated
    /// specific force).
    pub fn velocity_m_s(&self) -> Vector3<f64> {
        self.v_n
    }

    /// Feedback of estimated errors: `phi_rad` is the misalignment of the computed reference
    /// axes (`C_bⁿ,computed = (I − [φ×]) C_bⁿ,true`, reference components) and `dv_m_s` the
    /// velocity error (computed − true) \[m/s\]; both are removed.
    pub fn correct(&mut self, phi_rad: &Vector3<f64>, dv_m_s: &Vector3<f64>) {
        // C_true = (I − [φ×])⁻¹ C_computed = exp([φ×]) C_computed to first order.
        self.q_nb = quaternion_from_rotation_vector(phi_rad) * self.q_nb;
        self.q_nb.renormalize_fast();
        self.v_n -= dv_m_s;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::attitude::{exp_so3, Euler};
    use crate::units::DEG;

    #[test]
    fn quaternion_series_matches_exact_rotation() {
        for phi in [
            Vector3::new(1e-3, -2e-3, 5e-4),
            Vector3::new(9e-3, 1e-3, -3e-3),
            Vector3::new(0.3, -0.2, 0.9),
        ] {
            let q = quaternion_from_rotation_vector(&phi);
            let r = q.to_rotation_matrix().into_inner();
            assert!((r - exp_so3(&phi)).norm() < 1e-15, "{phi:?}");
            assert!((q.norm() - 1.0).abs() < 1e-15);
        }
    }

    /// A coning motion (the rotation vector β(cos Ωt, sin Ωt, 0) of the sensor relative to
    /// inertial axes): the sum of increments drifts at the coning rate ~½β²Ω, the two-sample
    /// algorithm follows the truth.
    #[test]
    fn coning_motion_is_tracked() {
        let (beta, omega) = (0.02_f64, 2.0 * core::f64::consts::PI * 2.0);
        let attitude = |t: f64| {
            let (s, c) = (math::sin(omega * t), math::cos(omega * t));
            exp_so3(&Vector3::new(beta * c, beta * s, 0.0))
        };
        // Body rate from [ω×] = Cᵀ Ċ (central difference; its error is far below the test's).
        let rate = |t: f64| {
            let h = 1e-5;
            let w = attitude(t).transpose() * (attitude(t + h) - attitude(t - h)) / (2.0 * h);
            Vector3::new(
                w[(2, 1)] - w[(1, 2)],
                w[(0, 2)] - w[(2, 0)],
                w[(1, 0)] - w[(0, 1)],
            ) * 0.5
        };
        let dt = 0.01;
        let n = 1000;
        // Increments by Gauss–Legendre quadrature (3 points: exact to degree 5).
        let gl = [
            (-0.774_596_669_241_483_4, 5.0 / 9.0),
            (0.0, 8.0 / 9.0),
            (0.774_596_669_241_483_4, 5.0 / 9.0),
        ];
        let c0 = attitude(0.0);
        let mut s = Strapdown::inertial();
        s.q_nb = UnitQuaternion::from_matrix(&c0);
        let mut plain = c0;
        for k in 0..n {
            let t0 = k as f64 * dt;
            let mut a = Vector3::zeros();
            for (x, w) in gl {
                a += rate(t0 + 0.5 * dt * (1.0 + x)) * (0.5 * dt * w);
            }
            s.update(dt, &a, &Vector3::zeros());
            plain *= exp_so3(&a);
        }
        let truth = attitude(n as f64 * dt);
        let r = s.q_nb.to_rotation_matrix().into_inner();
        let e_cs = crate::attitude::log_so3(&(r.transpose() * truth)).norm();
        let e_plain = crate::attitude::log_so3(&(plain.transpose() * truth)).norm();
        assert!(e_plain > 1e-5, "{e_plain}");
        assert!(e_cs < 1e-2 * e_plain, "{e_cs} vs {e_plain}");
    }

    #[test]
    fn fixed_base_stays_fixed_in_every_frame() {
        let site = Site::new(34.0 * DEG, 400.0).unwrap();
        for frame in LocalFrame::ALL {
            let truth = Attitude::from_euler(frame, Euler::new(-120.0 * DEG, 3.0 * DEG, 1.0 * DEG));
            let mut s = Strapdown::local_level(&site, frame, &truth).unwrap();
            let w = truth.dcm() * site.earth_rate(frame);
            let f = truth.dcm() * site.specific_force(frame);
            for _ in 0..36_000 {
                s.update(0.01, &(w * 0.01), &(f * 0.01));
            }
            let e = s.attitude().error_to(&truth).angle_rad();
            assert!(e < 1e-10, "{frame:?} {e}");
            assert!(
                s.velocity_m_s().norm() < 1e-7,
                "{frame:?} {:?}",
                s.velocity_m_s()
            );
        }
    }

    #[test]
    fn correction_undoes_a_misalignment() {
        let site = Site::new(10.0 * DEG, 0.0).unwrap();
        let frame = LocalFrame::Enu;
        let truth = Attitude::from_euler(frame, Euler::new(1.0, 0.1, -0.2));
        let phi = Vector3::new(1e-3, -2e-3, 3e-3);
        // Computed axes (I − [φ×]) C_bⁿ: C_computed = C_true (I + [φ×]) in x_s = C x_n form.
        let est = Attitude::from_dcm_unchecked(frame, truth.dcm() * exp_so3(&phi));
        let mut s = Strapdown::local_level(&site, frame, &est).unwrap();
        s.correct(&phi, &Vector3::zeros());
        assert!(s.attitude().error_to(&truth).angle_rad() < 1e-15);
    }
}
