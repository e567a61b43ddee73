//! The turn a perfect gyro triad would measure for a known rotation: the rotation itself and
//! the error sensitivities of [`MeasuredTurn`] integrated along the turn. The Cramér–Rao
//! bound ([`super::cramer_rao_bound`]) and the readings-level simulation of `sins-rig` use it
//! to give measured turns the sensitivities the gyros would give them.
//!
//! The formulas are in [`synthetic_turn_along`]'s docs.

use nalgebra::{Matrix3, Vector3};

use crate::attitude::{log_so3, skew};
use crate::filters::MeasuredTurn;
use crate::math;

/// Gauss–Legendre nodes on [0, 1] and their weights (8 points; the weights sum to 1).
const GAUSS8: [(f64, f64); 8] = {
    // Nodes ±ξ and weights w on [−1, 1].
    const XI: [f64; 4] = [
        0.183_434_642_495_649_8,
        0.525_532_409_916_329,
        0.796_666_477_413_626_7,
        0.960_289_856_497_536_3,
    ];
    const W: [f64; 4] = [
        0.362_683_783_378_362,
        0.313_706_645_877_887_3,
        0.222_381_034_453_374_5,
        0.101_228_536_290_376_3,
    ];
    let mut g = [(0.0, 0.0); 8];
    let mut i = 0;
    while i < 4 {
        g[2 * i] = ((1.0 - XI[i]) / 2.0, W[i] / 2.0);
        g[2 * i + 1] = ((1.0 + XI[i]) / 2.0, W[i] / 2.0);
        i += 1;
    }
    g
};

/// At most this many Gauss pieces per smooth piece of the profile.
const MAX_SUBPIECES: usize = 16;

/// The time means ⟨s⟩, ⟨c⟩, ⟨s²⟩, ⟨s c⟩, ⟨c²⟩ over τ ∈ [0, 1].
#[derive(Default)]
struct Means {
    s: f64,
    c: f64,
    ss: f64,
    sc: f64,
    cc: f64,
}

impl Means {
    fn add(&mut self, w: f64, x: f64) {
        // s = sin x and c = 1 − cos x = 2 sin²(x/2) without cancellation near 0.
        let (h, k) = (math::sin(0.5 * x), math::cos(0.5 * x));
        let s = 2.0 * h * k;
        let c = 2.0 * h * h;
        self.s += w * s;
        self.c += w * c;
        self.ss += w * s * s;
        self.sc += w * s * c;
        self.cc += w * c * c;
    }
}

/// The turn a perfect gyro triad would measure for the true rotation `g_true` (passive, sensor
/// axes, as [`MeasuredTurn::rotation`]) over `duration_s` at a constant rate, with the
/// specific force `f0_s` (sensor axes at the start, inertially fixed): the rotation and the
/// error sensitivities M, W, V integrated along the turn ([`synthetic_turn_along`]).
///
/// ```
/// use nalgebra::Vector3;
/// use sins_core::attitude::exp_so3;
/// use sins_core::procedure::synthetic_turn;
///
/// // A quarter turn about the sensor z axis in 10 s, gravity along z.
/// let g = exp_so3(&Vector3::new(0.0, 0.0, -core::f64::consts::FRAC_PI_2));
/// let t = synthetic_turn(&g, 10.0, &Vector3::new(0.0, 0.0, 9.8));
/// assert_eq!(t.rotation, g);
/// // A bias along the turn axis integrates to b·T about that axis.
/// let e = t.bias_sensitivity_s * Vector3::new(0.0, 0.0, 1e-6);
/// assert!((e - Vector3::new(0.0, 0.0, 1e-5)).norm() < 1e-18);
/// ```
pub fn synthetic_turn(g_true: &Matrix3<f64>, duration_s: f64, f0_s: &Vector3<f64>) -> MeasuredTurn {
    synthetic_turn_along(g_true, duration_s, f0_s, |tau| tau, &[])
}

/// [`synthetic_turn`] along a profile: `frac(τ)` is the fraction of the angle turned at the
/// normalised time τ ∈ [0, 1] (0 at 0, 1 at 1), e.g. a turntable's accelerate–cruise–brake.
/// `frac` must be smooth (a polynomial is ideal) between the `knots_tau` (increasing, in
/// (0, 1); the others are ignored): the integrals are by Gauss–Legendre on each piece.
///
/// The rotation is taken about one fixed axis: with θ = −log G the rotation vector and
/// φ(t) ∈ [0, 1] the fraction turned, the rotation from the start is
/// `A(φ) = exp(−φ[θ×]) = I − s K + c K²` with `K = [u×]`, `u = θ/α`, `α = |θ|`,
/// `s = sin αφ`, `c = 1 − cos αφ`. The sensitivities of [`MeasuredTurn`] are then
///
/// * `M = ∫ Aᵀ dt = T (I + ⟨s⟩ K + ⟨c⟩ K²)`,
/// * `W_j = θ_j ∫₀¹ Aᵀ dφ = θ_j (I + (1 − cos α)/α K + (1 − sin α/α) K²)` (whatever the profile),
/// * `V_j = ∫ (A f₀)_j Aᵀ dt` with `A f₀ = a − s b + c d` (`a = f₀`, `b = K f₀`, `d = K² f₀`),
///
/// ⟨·⟩ the mean over the interval. The means of s, c, s², s c and c² are five scalar
/// integrals over time, computed by 8-point Gauss–Legendre on each smooth piece of the profile
/// (pieces split further so that αφ changes by at most π/4 on each). Along a trapezoidal
/// profile they agree with 40 000 integrated increments to 2.3 × 10⁻¹⁰ relative, that
/// integration's own step error (the tests). Integrating 64 gyro increments instead (what this did before) cost two
/// `exp_so3` and a 3 × 3 product per increment, ~3.7 µs per turn and most of a readings-level
/// trial of the joint model, and carried a discretisation error of order 10⁻⁴.
pub fn synthetic_turn_along(
    g_true: &Matrix3<f64>,
    duration_s: f64,
    f0_s: &Vector3<f64>,
    frac: impl Fn(f64) -> f64,
    knots_tau: &[f64],
) -> MeasuredTurn {
    let theta = -log_so3(g_true);
    let alpha = theta.norm();
    // K = [u×]; with no rotation every term it multiplies is zero.
    let k = if alpha > 0.0 {
        skew(&(theta / alpha))
    } else {
        Matrix3::zeros()
    };
    let k2 = k * k;
    let mut m = Means::default();
    let mut a = 0.0;
    let mut fa = frac(0.0);
    let ends = knots_tau.iter().copied().chain(core::iter::once(1.0));
    for b in ends {
        // Only knots in (a, 1]; a NaN knot fails the test and is skipped.
        if !(b > a && b <= 1.0) {
            continue;
        }
        let fb = frac(b);
        let turned = math::abs(alpha * (fb - fa));
        let pieces = if turned.is_finite() {
            ((turned / core::f64::consts::FRAC_PI_4) as usize + 1).min(MAX_SUBPIECES)
        } else {
            1
        };
        let h = (b - a) / pieces as f64;
        for p in 0..pieces {
            let lo = a + h * p as f64;
            for &(x, w) in &GAUSS8 {
                m.add(w * h, alpha * frac(lo + h * x));
            }
        }
        a = b;
        fa = fb;
    }
    let t = duration_s;
    let id = Matrix3::identity();
    let bias = (id + k * m.s + k2 * m.c) * t;
    // ∫₀¹ sin αφ dφ = (1 − cos α)/α and ∫₀¹ (1 − cos αφ) dφ = 1 − sin α/α (series near 0).
    let (js, jc) = if alpha < 1e-2 {
        let a2 = alpha * alpha;
        (
            alpha * (0.5 - a2 / 24.0 + a2 * a2 / 720.0),
            a2 * (1.0 / 6.0 - a2 / 120.0 + a2 * a2 / 5040.0),
        )
    } else {
        let h = math::sin(0.5 * alpha);
        (2.0 * h * h / alpha, 1.0 - math::sin(alpha) / alpha)
    };
    let w_unit = id + k * js + k2 * jc;
    let (fa0, fb0, fd0) = (*f0_s, k * f0_s, k2 * f0_s);
    let scale_sensitivity_rad = core::array::from_fn(|j| w_unit * theta[j]);
    let g_sensitivity_m_s = core::array::from_fn(|j| {
        let (a, b, d) = (fa0[j], fb0[j], fd0[j]);
        (id * (a - m.s * b + m.c * d)
            + k * (m.s * a - m.ss * b + m.sc * d)
            + k2 * (m.c * a - m.sc * b + m.cc * d))
            * t
    });
    MeasuredTurn {
        rotation: *g_true,
        duration_s,
        bias_sensitivity_s: bias,
        scale_sensitivity_rad,
        g_sensitivity_m_s,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::attitude::exp_so3;
    use crate::filters::TurnIntegrator;
    use proptest::prelude::*;

    /// The old way, with many increments: the gyro and velocity increments of the turn fed to
    /// the [`TurnIntegrator`] (an independent path through the integrator the pipeline uses).
    fn integrated(
        g_true: &Matrix3<f64>,
        duration_s: f64,
        f0_s: &Vector3<f64>,
        frac: impl Fn(f64) -> f64,
        steps: usize,
    ) -> MeasuredTurn {
        let theta = -log_so3(g_true);
        let dt = duration_s / steps as f64;
        let mut ti = TurnIntegrator::new();
        let mut prev = 0.0;
        for k in 1..=steps {
            let fk = frac(k as f64 / steps as f64);
            let fm = frac((k as f64 - 0.5) / steps as f64);
            let dv = exp_so3(&(-theta * fm)) * f0_s * dt;
            ti.push_increments(dt, &(theta * (fk - prev)), &dv).unwrap();
            prev = fk;
        }
        ti.turn()
    }

    /// The largest error of M, of the W_j and of the V_j, each relative to its family's
    /// largest entry.
    fn max_rel(a: &MeasuredTurn, b: &MeasuredTurn) -> f64 {
        let fam = |x: &[Matrix3<f64>], y: &[Matrix3<f64>]| {
            let err = x
                .iter()
                .zip(y)
                .map(|(x, y)| (x - y).abs().max())
                .fold(0.0, f64::max);
            let size = y.iter().map(|y| y.abs().max()).fold(1e-300, f64::max);
            err / size
        };
        fam(&[a.bias_sensitivity_s], &[b.bias_sensitivity_s])
            .max(fam(&a.scale_sensitivity_rad, &b.scale_sensitivity_rad))
            .max(fam(&a.g_sensitivity_m_s, &b.g_sensitivity_m_s))
    }

    /// A trapezoidal rate profile over [0, 1] with the turn ending at `end` and `acc` of it
    /// accelerating (and as much braking): fraction turned and its knots.
    fn trapezoid(end: f64, acc: f64) -> (impl Fn(f64) -> f64, [f64; 3]) {
        let (ta, tc) = (acc * end, (1.0 - 2.0 * acc) * end);
        // Peak rate so that the whole angle is 1.
        let w = 1.0 / (ta + tc);
        let f = move |tau: f64| {
            if tau <= ta {
                0.5 * w / ta * tau * tau
            } else if tau <= ta + tc {
                0.5 * w * ta + w * (tau - ta)
            } else if tau < end {
                let r = end - tau;
                1.0 - 0.5 * w / ta * r * r
            } else {
                1.0
            }
        };
        (f, [ta, ta + tc, end])
    }

    #[test]
    fn equals_the_integrator_at_a_constant_rate() {
        let g = exp_so3(&Vector3::new(0.3, -0.5, 0.7));
        let f0 = Vector3::new(0.1, -0.2, 9.8);
        let fine = integrated(&g, 12.0, &f0, |t| t, 20_000);
        let s = synthetic_turn(&g, 12.0, &f0);
        assert!(max_rel(&s, &fine) < 1e-8, "{}", max_rel(&s, &fine));
        assert_eq!(s.rotation, g);
        assert_eq!(s.duration_s, 12.0);
    }

    #[test]
    fn equals_the_integrator_along_a_trapezoid_with_a_settling_rest() {
        let g = exp_so3(&Vector3::new(0.0, 0.0, core::f64::consts::FRAC_PI_2 + 1e-4));
        let f0 = Vector3::new(0.05, 9.7, 1.3);
        let (f, knots) = trapezoid(0.7, 0.2);
        let fine = integrated(&g, 9.0, &f0, &f, 40_000);
        let s = synthetic_turn_along(&g, 9.0, &f0, &f, &knots);
        // 2.3e-10 measured: the fine integration's own step error (1.8e-10 from 80 000 steps).
        assert!(max_rel(&s, &fine) < 1e-8, "{}", max_rel(&s, &fine));
        // Without the knots the kinks cost accuracy: the knots are used.
        let blind = synthetic_turn_along(&g, 9.0, &f0, &f, &[]);
        assert!(max_rel(&blind, &fine) > 10.0 * max_rel(&s, &fine));
    }

    #[test]
    fn no_rotation_gives_the_plain_integrals() {
        let f0 = Vector3::new(1.0, 2.0, 3.0);
        let s = synthetic_turn(&Matrix3::identity(), 5.0, &f0);
        assert_eq!(s.bias_sensitivity_s, Matrix3::identity() * 5.0);
        for j in 0..3 {
            assert_eq!(s.scale_sensitivity_rad[j], Matrix3::zeros());
            assert_eq!(s.g_sensitivity_m_s[j], Matrix3::identity() * (5.0 * f0[j]));
        }
    }

    #[test]
    fn bad_knots_are_ignored() {
        let g = exp_so3(&Vector3::new(0.2, 0.1, -0.4));
        let f0 = Vector3::new(0.0, 0.0, 9.8);
        let plain = synthetic_turn(&g, 3.0, &f0);
        let odd = synthetic_turn_along(&g, 3.0, &f0, |t| t, &[f64::NAN, -1.0, 0.5, 0.25, 2.0]);
        assert!(max_rel(&odd, &plain) < 1e-14, "{}", max_rel(&odd, &plain));
    }

    proptest! {
        #[test]
        fn any_turn_matches_the_integrator(
            r in prop::array::uniform3(-1.5f64..1.5),
            f in prop::array::uniform3(-10.0f64..10.0),
            t in 0.5f64..30.0,
            end in 0.3f64..1.0,
            acc in 0.05f64..0.5,
        ) {
            let g = exp_so3(&Vector3::from(r));
            let f0 = Vector3::from(f);
            let (fr, knots) = trapezoid(end, acc);
            let fine = integrated(&g, t, &f0, &fr, 8_000);
            let s = synthetic_turn_along(&g, t, &f0, &fr, &knots);
            prop_assert!(max_rel(&s, &fine) < 1e-6, "{}", max_rel(&s, &fine));
        }
    }
}
