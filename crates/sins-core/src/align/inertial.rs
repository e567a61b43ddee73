//! Inertial-frame coarse alignment (the "i0" method).
//!
//! Two inertial frames are frozen at the start of the span: *ib0*, the sensor axes at the start,
//! and *i0*, the local-level axes at the start. In ib0 the gyros alone give the sensor's
//! attitude `C_b^{ib0}(t)` (the strapdown update with no Earth rate and no gravity), and the
//! velocity increments resolved in it integrate to `v^{ib0}(t) = ∫ C_b^{ib0} f_b dt`. In i0
//! the same integral is known analytically for a fixed base: the apparent gravity `fⁿ` turns
//! with the Earth about ω = ω_ieⁿ, so
//!
//! ```text
//! v^{i0}(t) = ∫₀ᵗ exp([ω×] s) ds fⁿ = [t I + (1 − cos Ωt)/Ω² [ω×] + (Ωt − sin Ωt)/Ω³ [ω×]²] fⁿ
//! v^{i0}(t) = C_{ib0}^{i0} v^{ib0}(t)                      for every t
//! ```
//!
//! (Gaiffe et al., "Strapdown navigation alignment in inertial frame", 2000; Qin Yongyuan,
//! *Inertial Navigation*, §9; PSINS `aligni0`). The constant rotation `C_{ib0}^{i0}` is the
//! least-squares (Wahba) solution over every sample of the span, from the SVD of
//! `B = Σ v^{i0}_k v^{ib0}_kᵀ` (Markley 1988). Angular sway of the base is integrated by the
//! gyros and never enters `v^{ib0}`; translational sway enters it as a bounded oscillation that
//! the sum averages out. The two-vector method instead takes the mean rate, to which every
//! slow base rotation adds.
//!
//! The attitude at the end of the span follows from
//! `C(T) = C_{b(T)}^{ib0}ᵀ C_{ib0}^{i0}ᵀ exp([ω×] T)` (`x_s = C x_n`).
//!
//! The magnitude of `fⁿ` is not needed for the rotation: `B` is accumulated for a unit
//! apparent gravity and the least-squares magnitude `g* = tr(A Bᵀ)/Σ|u|²` comes out of the
//! fit, so an accelerometer bias along the vertical or a wrong gravity model does not show up
//! in the residual as base motion.

use nalgebra::{Matrix3, Vector3};

use super::AlignError;
use crate::attitude::{exp_so3, Attitude};
use crate::frame::{LocalFrame, Site};
use crate::strapdown::Strapdown;

/// The i0 coarse alignment, one sample at a time. Holds a fixed small state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InertialCoarse {
    frame: LocalFrame,
    /// ω_ieⁿ \[rad/s\] and its magnitude.
    w_n: Vector3<f64>,
    omega: f64,
    /// Unit apparent gravity uⁿ (up), [ω×]u and [ω×]²u.
    up: Vector3<f64>,
    k1: Vector3<f64>,
    k2: Vector3<f64>,
    body: Strapdown,
    t_s: f64,
    samples: u64,
    /// B = Σ u_k v_kᵀ (u in i0 for unit gravity, v in ib0) \[s·m/s\].
    b: Matrix3<f64>,
    /// Σ |u_k|² \[s²\] and Σ |v_k|² \[m²/s²\].
    uu: f64,
    vv: f64,
}

/// The result of [`InertialCoarse::solve`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InertialSolution {
    /// The attitude at the start of the span.
    pub attitude_start: Attitude,
    /// The attitude at the end of the span (the start carried by the gyros and the Earth's
    /// rotation).
    pub attitude_end: Attitude,
    /// RMS of `v^{i0} − g* C v^{ib0}` over the samples \[m/s\]: near zero on a fixed base.
    pub residual_rms_m_s: f64,
    /// The least-squares magnitude of the apparent gravity g* \[m/s²\].
    pub gravity_fit_m_s2: f64,
}

impl InertialCoarse {
    /// Starts a span on the fixed `site`; attitudes come out in `frame`.
    pub fn new(site: &Site, frame: LocalFrame) -> Self {
        let w_n = site.earth_rate(frame);
        let up = frame.up();
        let k1 = w_n.cross(&up);
        let k2 = w_n.cross(&k1);
        InertialCoarse {
            frame,
            w_n,
            omega: w_n.norm(),
            up,
            k1,
            k2,
            body: Strapdown::inertial(),
            t_s: 0.0,
            samples: 0,
            b: Matrix3::zeros(),
            uu: 0.0,
            vv: 0.0,
        }
    }

    /// The time since the start of the span \[s\].
    pub fn elapsed_s(&self) -> f64 {
        self.t_s
    }

    /// The number of samples fed.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// Adds one sample (sensor axes; unchecked: the caller validates).
    #[inline]
    pub fn push(&mut self, dt_s: f64, dtheta_rad: &Vector3<f64>, dv_m_s: &Vector3<f64>) {
        self.body.update(dt_s, dtheta_rad, dv_m_s);
        self.t_s += dt_s;
        self.samples += 1;
        let u = self.gravity_integral(self.t_s);
        let v = self.body.velocity_m_s();
        self.b += u * v.transpose();
        self.uu += u.norm_squared();
        self.vv += v.norm_squared();
    }

    /// `∫₀ᵗ exp([ω×]s) ds u` for the unit up vector u, in i0 components.
    #[inline]
    fn gravity_integral(&self, t: f64) -> Vector3<f64> {
        let x = self.omega * t;
        let x2 = x * x;
        // (1 − cos x)/Ω² and (x − sin x)/Ω³ without the cancellation of the closed forms at
        // small x: Taylor series to x⁸ (truncation below 10⁻¹¹ relative for x ≤ 0.5, i.e. spans
        // up to 1.9 h), the closed forms beyond.
        let (a, b) = if x <= 0.5 {
            let a = t
                * t
                * (0.5 - x2 / 24.0 * (1.0 - x2 / 30.0 * (1.0 - x2 / 56.0 * (1.0 - x2 / 90.0))));
            let b = t
                * t
                * t
                * (1.0 / 6.0
                    - x2 / 120.0 * (1.0 - x2 / 42.0 * (1.0 - x2 / 72.0 * (1.0 - x2 / 110.0))));
            (a, b)
        } else {
            let o2 = self.omega * self.omega;
            let s = crate::math::sin(0.5 * x);
            (
                2.0 * s * s / o2,
                (x - crate::math::sin(x)) / (o2 * self.omega),
            )
        };
        self.up * t + self.k1 * a + self.k2 * b
    }

    /// The least-squares attitude (Wahba's problem by SVD) from the samples so far.
    ///
    /// Errors: [`AlignError::SpanTooShort`] before two samples (no geometry at all);
    /// [`AlignError::MovingBase`] if the fit is degenerate (no rotation of gravity seen at all,
    /// which a standing base cannot give).
    pub fn solve(&self) -> Result<InertialSolution, AlignError> {
        if self.samples < 2 {
            return Err(AlignError::SpanTooShort {
                method: super::AlignMethod::Inertial,
                span_s: self.t_s,
                min_span_s: 0.0,
            });
        }
        // Wahba by SVD, B = U S Vᵀ, A = U diag(1, 1, det) Vᵀ (Markley 1988). On a standing
        // base B is nearly rank one: σ₂/σ₁ ~ (Ω T)²/100 and σ₃ smaller still, and the heading
        // lives in the second pair of singular vectors. One-sided Jacobi on B itself keeps
        // them to ε σ₁/σ₂ (nalgebra's 3×3 SVD goes through BᵀB, which squares that ratio and
        // loses the heading at these spans). The third pair is the cross product of the first
        // two, which makes A a proper rotation whatever rounding does to σ₃.
        let svd = crate::lsq::svd(&self.b).map_err(|_| AlignError::MovingBase {
            what: "inertial fit (SVD of the attitude profile matrix did not converge)",
            value: f64::NAN,
            limit: f64::NAN,
            at_s: self.t_s,
        })?;
        let s = svd.singular_values;
        let v1 = svd.v.column(0).into_owned();
        let v2 = svd.v.column(1).into_owned();
        if s[1].is_nan() || s[1] <= 0.0 {
            return Err(AlignError::SpanTooShort {
                method: super::AlignMethod::Inertial,
                span_s: self.t_s,
                min_span_s: 0.0,
            });
        }
        let u1 = self.b * v1 / s[0];
        let u2 = self.b * v2 / s[1];
        // Re-orthonormalise u2 against u1 (Gram–Schmidt): B v₂ carries ε σ₁ of u1.
        let u2 = (u2 - u1 * u1.dot(&u2)).normalize();
        let v3 = v1.cross(&v2);
        let u3 = u1.cross(&u2);
        // x_{i0} = A x_{ib0}
        let a = u1 * v1.transpose() + u2 * v2.transpose() + u3 * v3.transpose();
        // tr(A Bᵀ) = σ₁ + σ₂ ± σ₃ with the sign of the proper rotation.
        let tr = (a.transpose() * self.b).trace();
        let g_fit = tr / self.uu;
        let ss = (self.vv - tr * tr / self.uu).max(0.0);
        let residual = crate::math::sqrt(ss / self.samples as f64);
        let c_start = a.transpose();
        let c_body = self
            .body
            .sensor_to_reference()
            .to_rotation_matrix()
            .into_inner();
        let c_end = c_body.transpose() * c_start * exp_so3(&(self.w_n * self.t_s));
        Ok(InertialSolution {
            attitude_start: Attitude::from_dcm_unchecked(self.frame, c_start),
            attitude_end: Attitude::from_dcm_unchecked(self.frame, c_end),
            residual_rms_m_s: residual,
            gravity_fit_m_s2: g_fit,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::attitude::Euler;
    use crate::units::DEG;

    #[test]
    fn series_and_closed_forms_of_the_gravity_integral_agree() {
        let site = Site::new(30.0 * DEG, 0.0).unwrap();
        let c = InertialCoarse::new(&site, LocalFrame::Ned);
        let o = c.omega;
        for t in [1.0, 100.0, 1000.0, 0.5 / o - 1e-6, 0.5 / o + 1e-6, 5000.0] {
            let x = o * t;
            let a = (1.0 - x.cos()) / (o * o);
            let b = (x - x.sin()) / (o * o * o);
            let want = c.up * t + c.k1 * a + c.k2 * b;
            let got = c.gravity_integral(t);
            assert!(
                (got - want).norm() <= 1e-9 * want.norm(),
                "{t}: {got:?} {want:?}"
            );
        }
    }

    #[test]
    fn exact_fixed_base_gives_the_exact_attitude() {
        let site = Site::new(34.0 * DEG, 100.0).unwrap();
        for frame in LocalFrame::ALL {
            let truth = Attitude::from_euler(frame, Euler::new(100.0 * DEG, 2.0 * DEG, -DEG));
            let w = truth.dcm() * site.earth_rate(frame);
            let f = truth.dcm() * site.specific_force(frame);
            let mut c = InertialCoarse::new(&site, frame);
            for _ in 0..6000 {
                c.push(0.01, &(w * 0.01), &(f * 0.01));
            }
            let s = c.solve().unwrap();
            let e_end = s.attitude_end.error_to(&truth).angle_rad();
            let e_start = s.attitude_start.error_to(&truth).angle_rad();
            assert!(
                e_end < 1e-9 && e_start < 1e-9,
                "{frame:?} {e_start} {e_end} {s:?}"
            );
            assert!(s.residual_rms_m_s < 1e-6, "{}", s.residual_rms_m_s);
            assert!((s.gravity_fit_m_s2 - site.gravity_m_s2).abs() < 1e-9);
        }
    }
}
