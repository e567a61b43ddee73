//! The `Joint` observation model (the default): one weighted least-squares / MAP problem over
//! every position of every series, in which the attitude at each position is the initial
//! attitude carried through the turns.
//!
//! # Unknowns
//! In units of their prior σ (or, where the prior is flat, of their expected size):
//! - Φ₀ (3): the error of the two-vector attitude Ĉ₀ at series 1 position 0, `C₀ = Ĉ₀(I + [Φ₀×])`;
//! - b_g, b_a (3 + 3): gyro and accelerometer biases \[rad/s, m/s²\];
//! - k_a = K_a − I (9): accelerometer scale factors (diagonal) and misalignments;
//! - k_g = K_g − I (9): gyro scale factors and misalignments;
//! - G (9): gyro g-sensitivity, `ω̃ = K_g ω + b_g + G f`;
//! - per link between consecutive positions: the angle error ε of a commanded turn (1, when the
//!   table is not exact), the noise ν of a gyro-measured turn (3, ARW·√T and the quantum), or a
//!   free attitude Ψ (3) where nothing ties a position to the previous one.
//!
//! A parameter whose prior is `Some(0)` is not an unknown (known zero).
//!
//! # Observations
//! With `Ĉ_p` the attitude predicted at position p and `Φ_p = A_p x` its error (linear in the
//! unknowns through the chain below), the mean readings of position p are (eqs. 3 and 9 with
//! the whole error model):
//!
//! ```text
//! ω̃_p = K_g C_p ω_n + b_g + G C_p g_n     C_p = Ĉ_p (I + [Φ_p×])
//! f̃_p = K_a C_p g_n + b_a
//! ```
//!
//! and the chain (eq. 5 generalised):
//!
//! ```text
//! commanded turn by α about a (sensor axes a_s = Q a):  Ĉ_p = Q ΔC(α + ε̂) Qᵀ Ĉ_{p−1},
//!                                                       Φ_p = Φ_{p−1} − ε Ĉ_{p−1}ᵀ a_s
//! measured turn G̃, T (filters::MeasuredTurn):          Ĉ_p = G̃ exp([ê×]) Ĉ_{p−1} exp([ω_n×]T),
//!                                                       Φ_p = Eᵀ(Φ_{p−1} + Ĉ_{p−1}ᵀ δe),
//!                                                       e = M b_g + Σ W_j k_g,·j + Σ V_j G·j + ν
//! free:                                                 Ĉ_p = two-vector(p) exp([Ψ̂×]), Φ_p = Ψ
//! ```
//!
//! # Weights
//! The readings of one sensor axis over all positions have the covariance
//! `R = diag(white) + slow`: white noise `N²/T` (or the reading's standard error when no
//! density is given) plus the floors and the quantization `LSB²/(6T²)`, correlated between
//! positions whose averaging intervals overlap; the Gauss–Markov and random-walk terms as the
//! exact covariance of their interval means ([`TriadNoise::slow_covariance`]). Each axis is
//! whitened by the Cholesky factor of its R. The priors enter as pseudo-observations
//! (the commanded turns' block is dense: encoder errors correlate consecutive turns on an axis,
//! a scale error all of them).
//!
//! # Solution
//! Gauss–Newton on the normal equations in scaled units, `N = Hᵀ R⁻¹ H + P₀⁻¹`, assembled and
//! factored (Cholesky) at every pass's linearisation point; from the second pass on it stops
//! after a pass whose step is below a quarter of every unknown's σ at that pass (without
//! gyro-measured turns; `solve::STOP_STEP_SIGMA`: the next pass would move the estimate by
//! ≤ 4·10⁻⁵ σ on the navigation grade), with gyro-measured turns from the third pass on after
//! one whose step and the rate since the step before leave less than 10⁻⁴ σ to go
//! (`solve::contracted`), or below 10⁻⁵ of every unknown's unit, and after
//! `ProcedureConfig::joint_max_passes` passes at the latest. The covariance is `N⁻¹` from the
//! factors of the last pass (at the point its step starts from): with the noise model of the
//! data it is the Cramér–Rao bound of the linearised model.
//!
//! The solve uses the problem's structure ([`blocks`]): a sensor axis's own parameters enter
//! only that axis's readings, so N is block-arrowhead and their blocks are eliminated by a
//! Schur complement onto the attitude and turn unknowns; the chain's Jacobian is carried over
//! those global unknowns only; each triad's rows are whitened together when its three axes
//! share one noise covariance (white noise from the model), and enter N as dot products over
//! the positions. The dense solve it replaced is kept as the tests' reference
//! (`joint::reference`, agreement to 10⁻⁹ on random designs).
//!
//! # Bias definition
//! `b_g`, `b_a` are the constant (turn-on) biases; the Gauss–Markov and random-walk terms are
//! zero-mean noise around them (the random walk from 0 at the start of the first reading).

pub(crate) mod batch;
mod blocks;
mod damped;
mod lane;
mod layout;
mod problem;
#[cfg(test)]
mod reference;
mod solve;
mod workspace;

use nalgebra::{Matrix3, Vector3};

use blocks::{Partition, LOCAL_STORE};

use super::priors::{Priors, TriadNoise};
use super::{
    Bound, Estimate, PositionTag, Procedure, ProcedureConfig, ProcedureError, Series,
    SeriesDiagnostics, SolveOutput, TablePrior, TurnSource, MAX_POSITIONS,
};
use crate::attitude::{exp_so3, log_so3, skew, Attitude, AttitudeError, Euler};
use crate::filters::{MeasuredTurn, PositionReading};
use crate::frame::LocalFrame;
use crate::lsq::cholesky::{cholesky, cholesky_solve, dot};
use crate::lsq::LsqError;
use crate::math;
use crate::platform::PlatformAxis;
use crate::units::{DEG_PER_HOUR, G0};

/// What a failed factorisation of the joint solve names (the noise covariance of an axis or
/// the normal matrix).
const JOINT_MATRIX: &str = "joint covariance or normal matrix";

use layout::*;
use problem::*;
#[cfg(test)]
use solve::*;
pub(crate) use solve::{bound, solve, solve_on_stack, JointExtra};
pub use workspace::JointWorkspace;
use workspace::*;

/// The most unknowns of the fixed-size (allocation-free) path: 36 sensor and attitude
/// parameters and the links of the paper's schedule with series 3 and measured turns (14 × 3).
pub const MAX_UNKNOWNS: usize = 80;
/// The most positions of the fixed-size path (three series of five positions).
pub const MAX_FIXED_POSITIONS: usize = 15;
/// The most positions of any procedure (three series of [`MAX_POSITIONS`]).
pub const MAX_ALL_POSITIONS: usize = 3 * MAX_POSITIONS;

// Slots of the sensor and attitude parameters.
const PHI0: usize = 0;
const BG: usize = 3;
const BA: usize = 6;
const KA: usize = 9;
const KG: usize = 18;
const GS: usize = 27;
const N_SLOTS: usize = 36;

/// Information of a flat prior, in units of the parameter's expected size: a vanishing
/// regularisation (σ = 10³ × the expected size) that only decides directions the data leave
/// free (where it acts as the minimum-norm choice).
const FLAT_INFO: f64 = 1e-6;

/// Expected sizes of the parameters without a [`super::ParameterScales`] field, for flat priors.
const GYRO_SCALE_UNIT: f64 = 1e-5;
const MISALIGNMENT_UNIT_RAD: f64 = 1e-5;
const G_SENSITIVITY_UNIT: f64 = 0.01 * DEG_PER_HOUR / G0;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::procedure::{Procedure, ProcedureConfig};
    use crate::units::{ARCMIN, DEG};

    /// Exact mean readings of the paper's schedule for the given errors; returns the true
    /// attitude at the last position.
    fn feed_paper(
        p: &mut Procedure,
        bias_w: Vector3<f64>,
        bias_a: Vector3<f64>,
        scale_a: Vector3<f64>,
    ) -> Matrix3<f64> {
        let cfg = *p.config();
        let g_n = cfg.site.specific_force(LocalFrame::Onhe);
        let w_n = cfg.site.earth_rate(LocalFrame::Onhe);
        let mut c = Attitude::from_euler(
            LocalFrame::Onhe,
            Euler::new(-88.0 * DEG, 0.3 * DEG, -0.2 * DEG),
        )
        .dcm();
        let mut t = 0.0;
        for series in [Series::One, Series::Two] {
            if series == Series::Two {
                c = PlatformAxis::Z.turn_matrix(core::f64::consts::PI) * c;
            }
            let turns = cfg.turns_in(series);
            for i in 0..=turns.n_turns {
                if i > 0 {
                    c = series.turn_axis().turn_matrix(turns.delta_rad) * c;
                }
                let f =
                    (Matrix3::identity() + Matrix3::from_diagonal(&scale_a)) * (c * g_n) + bias_a;
                let r = PositionReading {
                    t_start_s: t,
                    t_end_s: t + 60.0,
                    ..PositionReading::from_means(c * w_n + bias_w, f, 60.0)
                };
                t += 65.0;
                p.feed(PositionTag::new(series, i), &r).unwrap();
            }
        }
        c
    }

    #[test]
    fn noise_free_paper_schedule_is_exact() {
        let cfg = ProcedureConfig::default();
        assert_eq!(cfg.model, crate::procedure::ObservationModel::Joint);
        let mut p = Procedure::new(cfg).unwrap();
        let bw = Vector3::new(0.01, -0.01, 0.01) * DEG_PER_HOUR;
        let ba = Vector3::new(2e-4, 2e-4, -2e-4) * G0;
        let sa = Vector3::new(1e-5, -1e-5, 1e-5);
        let c = feed_paper(&mut p, bw, ba, sa);
        let cal = p.finish().unwrap();
        let truth = Attitude::from_dcm(LocalFrame::Onhe, c).unwrap();
        let err = cal.attitude.error_to(&truth);
        for j in 0..3 {
            let e = cal.gyro_bias_rad_s[j].value.unwrap() - bw[j];
            assert!(e.abs() < 1e-9 * DEG_PER_HOUR, "gyro {j}: {e}");
        }
        assert!(err.angle_rad() < 1e-8 * ARCMIN, "{:?}", err);
        let b = cal.crlb.unwrap();
        assert!(b.euler_std.heading_rad > 0.0);
    }

    /// A parameter with a datasheet prior that the data barely inform keeps its posterior
    /// mean (never worse than the prior's) and says `observable: false`; one without a prior
    /// that the data cannot determine has no value.
    #[test]
    fn weakly_informed_prior_parameter_keeps_its_value() {
        let mut cfg = ProcedureConfig::default();
        let mut pr = crate::procedure::Priors::none();
        pr.gyro_bias_rad_s = Some(0.01 * DEG_PER_HOUR);
        pr.gyro_scale = Some(1e-5);
        cfg.priors = pr;
        cfg.gyro_floor_rad_s = 1.0 * DEG_PER_HOUR; // readings 100× noisier than the prior
        let mut p = Procedure::new(cfg).unwrap();
        let _ = feed_paper(&mut p, Vector3::zeros(), Vector3::zeros(), Vector3::zeros());
        let cal = p.finish().unwrap();
        for e in cal.gyro_bias_rad_s {
            assert!(!e.observable);
            assert!(e.value.is_some());
            assert!(e.std_dev <= 0.01 * DEG_PER_HOUR * (1.0 + 1e-9) && e.std_dev > 0.0);
        }
    }

    /// Series of their own n and δ (3 turns of 90° about OZ, 5 of 30° about OX): the joint
    /// model is exact on noise-free readings, and the procedure expects each series' own
    /// number of positions.
    #[test]
    fn noise_free_own_series_turns_are_exact() {
        let mut cfg = ProcedureConfig {
            n_turns: 3,
            delta_rad: core::f64::consts::FRAC_PI_2,
            ..Default::default()
        };
        cfg.series_turns[1] = Some(crate::procedure::SeriesTurns {
            n_turns: 5,
            delta_rad: core::f64::consts::FRAC_PI_6,
        });
        let mut p = Procedure::new(cfg).unwrap();
        let bw = Vector3::new(0.01, -0.02, 0.015) * DEG_PER_HOUR;
        let ba = Vector3::new(2e-4, -1e-4, -2e-4) * G0;
        let sa = Vector3::new(1e-5, -2e-5, 1e-5);
        let c = feed_paper(&mut p, bw, ba, sa);
        assert_eq!(p.expected(), None);
        let cal = p.finish().unwrap();
        let truth = Attitude::from_dcm(LocalFrame::Onhe, c).unwrap();
        assert!(cal.attitude.error_to(&truth).angle_rad() < 1e-8 * ARCMIN);
        for j in 0..3 {
            let e = cal.gyro_bias_rad_s[j].value.unwrap() - bw[j];
            assert!(e.abs() < 1e-9 * DEG_PER_HOUR, "gyro {j}: {e}");
            let e = cal.accel_bias_m_s2[j].value.unwrap() - ba[j];
            assert!(e.abs() < 1e-9 * G0, "accel {j}: {e}");
        }
        let s = cal.series[1].unwrap();
        assert_eq!(s.positions, 6);
        assert_eq!(cal.series[0].unwrap().positions, 4);
        // Fed as the common shape, series 2 runs out of order at its fifth position.
        let mut q = Procedure::new(ProcedureConfig {
            series_turns: [None; 3],
            turn_check_rtol: None,
            ..cfg
        })
        .unwrap();
        let r = PositionReading::from_means(Vector3::zeros(), Vector3::new(0.0, 0.0, 9.8), 1.0);
        for i in 0..=3 {
            q.feed(PositionTag::new(Series::One, i), &r).unwrap();
        }
        for i in 0..=3 {
            q.feed(PositionTag::new(Series::Two, i), &r).unwrap();
        }
        assert!(matches!(
            q.feed(PositionTag::new(Series::Two, 4), &r),
            Err(ProcedureError::OutOfOrder { .. })
        ));
    }

    /// A small deterministic normal generator (xorshift64* + Box–Muller) for the tests.
    pub(super) struct Normal(pub u64, pub Option<f64>);
    impl Normal {
        pub fn uniform(&mut self) -> f64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            ((self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        }
        pub fn next(&mut self) -> f64 {
            if let Some(x) = self.1.take() {
                return x;
            }
            let (u, v) = (self.uniform(), self.uniform());
            let r = (-2.0 * u.ln()).sqrt();
            let t = 2.0 * core::f64::consts::PI * v;
            self.1 = Some(r * t.sin());
            r * t.cos()
        }
        pub fn v3(&mut self, s: f64) -> Vector3<f64> {
            Vector3::new(self.next() * s, self.next() * s, self.next() * s)
        }
        pub fn m3_off(&mut self, s: f64) -> Matrix3<f64> {
            let mut m = Matrix3::zeros();
            for (i, j) in OFF_DIAGONAL {
                m[(i, j)] = self.next() * s;
            }
            m
        }
    }

    /// Navigation-grade white noise and constants, exact turns: the reported σ of heading and
    /// biases is the Monte Carlo RMS, and the heading beats the two-vector method.
    #[test]
    fn white_noise_sigma_is_honest() {
        let arw = 0.002 * DEG / 60.0; // rad/√s
        let vrw = 5e-6 * G0; // m/s/√s
        let (sbg, sba, ssa, ssg, smis) = (0.01 * DEG_PER_HOUR, 25e-6 * G0, 20e-6, 5e-6, 10e-6);
        let cfg = ProcedureConfig {
            priors: Priors {
                gyro_bias_rad_s: Some(sbg),
                gyro_scale: Some(ssg),
                gyro_misalignment_rad: Some(smis),
                gyro_g_sensitivity_rad_s_per_m_s2: Some(0.0),
                accel_bias_m_s2: Some(sba),
                accel_scale: Some(ssa),
                accel_misalignment_rad: Some(smis),
                table: None,
            },
            noise: super::super::SensorNoise {
                gyro: TriadNoise::white(arw),
                accel: TriadNoise::white(vrw),
            },
            turn_check_rtol: None,
            ..Default::default()
        };
        let g_n = cfg.site.specific_force(LocalFrame::Onhe);
        let w_n = cfg.site.earth_rate(LocalFrame::Onhe);
        let mut rng = Normal(0x1234_5678_9abc_def1, None);
        let trials = 300;
        let (mut e2_h, mut s_h, mut e2_bg, mut s_bg, mut e2_tv) = (0.0, 0.0, 0.0, 0.0, 0.0);
        let mut e2_ba = 0.0;
        let mut s_ba = 0.0;
        for _ in 0..trials {
            let bw = rng.v3(sbg);
            let ba = rng.v3(sba);
            let ka = Matrix3::from_diagonal(&rng.v3(ssa)) + rng.m3_off(smis);
            let kg = Matrix3::from_diagonal(&rng.v3(ssg)) + rng.m3_off(smis);
            let mut p = Procedure::new(cfg).unwrap();
            let mut c =
                Attitude::from_euler(LocalFrame::Onhe, Euler::new(-90.0 * DEG, 0.0, 0.0)).dcm();
            let mut t = 0.0;
            let dwell: f64 = 60.0;
            for series in [Series::One, Series::Two] {
                if series == Series::Two {
                    c = PlatformAxis::Z.turn_matrix(core::f64::consts::PI) * c;
                }
                for i in 0..=cfg.n_turns {
                    if i > 0 {
                        c = series.turn_axis().turn_matrix(cfg.delta_rad) * c;
                    }
                    let w =
                        (Matrix3::identity() + kg) * (c * w_n) + bw + rng.v3(arw / dwell.sqrt());
                    let f =
                        (Matrix3::identity() + ka) * (c * g_n) + ba + rng.v3(vrw / dwell.sqrt());
                    let r = PositionReading {
                        t_start_s: t,
                        t_end_s: t + dwell,
                        ..PositionReading::from_means(w, f, dwell)
                    };
                    t += dwell + 3.0;
                    p.feed(PositionTag::new(series, i), &r).unwrap();
                }
            }
            let cal = p.finish().unwrap();
            let truth = Attitude::from_dcm(LocalFrame::Onhe, c).unwrap();
            let eh = crate::attitude::wrap_pi(cal.euler.heading_rad - truth.euler().heading_rad);
            let etv = crate::attitude::wrap_pi(
                cal.two_vector_attitude.euler().heading_rad - truth.euler().heading_rad,
            );
            e2_h += eh * eh;
            e2_tv += etv * etv;
            s_h += cal.predicted_error_std.heading_rad;
            let gb = cal.gyro_bias_rad_s[2];
            let v = if gb.observable {
                gb.value.unwrap()
            } else {
                0.0
            };
            e2_bg += (v - bw[2]) * (v - bw[2]);
            s_bg += gb.std_dev;
            let ab = cal.accel_bias_m_s2[1];
            let v = ab.value.unwrap_or(0.0);
            e2_ba += (v - ba[1]) * (v - ba[1]);
            s_ba += ab.std_dev;
        }
        let n = trials as f64;
        let (rms_h, sig_h) = ((e2_h / n).sqrt(), s_h / n);
        let (rms_bg, sig_bg) = ((e2_bg / n).sqrt(), s_bg / n);
        let (rms_ba, sig_ba) = ((e2_ba / n).sqrt(), s_ba / n);
        let rms_tv = (e2_tv / n).sqrt();
        std::println!(
            "heading rms {:.3}′ σ {:.3}′ two-vector {:.3}′; gyro z rms {:.5} σ {:.5} deg/h; accel y rms {:.2} σ {:.2} µg",
            rms_h / ARCMIN,
            sig_h / ARCMIN,
            rms_tv / ARCMIN,
            rms_bg / DEG_PER_HOUR,
            sig_bg / DEG_PER_HOUR,
            rms_ba / G0 * 1e6,
            sig_ba / G0 * 1e6
        );
        assert!(
            (rms_h / sig_h - 1.0).abs() < 0.12,
            "heading rms/σ = {}",
            rms_h / sig_h
        );
        assert!(
            (rms_bg / sig_bg - 1.0).abs() < 0.12,
            "gyro rms/σ = {}",
            rms_bg / sig_bg
        );
        assert!(
            (rms_ba / sig_ba - 1.0).abs() < 0.12,
            "accel rms/σ = {}",
            rms_ba / sig_ba
        );
        assert!(rms_h < 0.6 * rms_tv);
    }
}
