//! The platform's attitude and rate during a turn (with the table's wobble), from the
//! definitions and in the fast form with per-turn constants; the quadrature rules over turns.

use nalgebra::{Matrix3, Vector3};
use sins_core::attitude::{exp_so3, skew};

use crate::turntable::TurnProfile;

#[derive(Debug, Clone)]
pub(super) struct Wobble {
    pub(super) amp: f64,
    pub(super) eb: Vector3<f64>,
    pub(super) ec: Vector3<f64>,
    /// Bearing angle of the axis at the start of the turn \[rad\].
    pub(super) phi0: f64,
    /// exp([ε(φ₀)×]).
    pub(super) a0_inv: Matrix3<f64>,
}

impl Wobble {
    pub(super) fn eps(&self, phi: f64) -> (Vector3<f64>, Vector3<f64>) {
        let (s, c) = phi.sin_cos();
        (
            self.amp * (self.eb * c + self.ec * s),
            self.amp * (self.ec * c - self.eb * s),
        )
    }
}

/// The constants of a wobbling turn that make one evaluation of the turn's state cost one
/// `sin_cos`: |ε(φ)| is the amplitude for every φ (e_b ⟂ e_c), so the coefficients of
/// `exp(−[ε×])` and of the left Jacobian are constant, and `sincos(φ₀ + θ)` follows from
/// `sincos θ` by the addition theorem.
#[derive(Debug, Clone)]
pub(super) struct WobbleFast {
    pub(super) amp: f64,
    pub(super) eb: Vector3<f64>,
    pub(super) ec: Vector3<f64>,
    pub(super) sin_phi0: f64,
    pub(super) cos_phi0: f64,
    /// `exp(−[ε×]) = I − α[ε×] + β[ε×]²` (exp_so3's coefficients at |ε|).
    pub(super) alpha: f64,
    pub(super) beta: f64,
    /// `J_l(−ε) = I − b[ε×] + c[ε×]²` (left_jacobian's coefficients at |ε|).
    pub(super) jb: f64,
    pub(super) jc: f64,
}

impl WobbleFast {
    pub(super) fn new(wb: &Wobble) -> Self {
        let t2 = wb.amp * wb.amp;
        let (alpha, beta) = if t2 < 1e-12 {
            (
                1.0 - t2 / 6.0 + t2 * t2 / 120.0,
                0.5 - t2 / 24.0 + t2 * t2 / 720.0,
            )
        } else {
            (wb.amp.sin() / wb.amp, (1.0 - wb.amp.cos()) / t2)
        };
        let (jb, jc) = left_jacobian_coefficients(t2);
        let (sin_phi0, cos_phi0) = wb.phi0.sin_cos();
        WobbleFast {
            amp: wb.amp,
            eb: wb.eb,
            ec: wb.ec,
            sin_phi0,
            cos_phi0,
            alpha,
            beta,
            jb,
            jc,
        }
    }

    /// ε, ε̇/θ̇ and the maps `exp(−[ε×])`, `J_l(−ε)` at the bearing φ₀ + θ given `sincos θ`.
    #[inline(always)]
    pub(super) fn at(&self, s: f64, c: f64) -> (Vector3<f64>, Vector3<f64>) {
        let sp = self.sin_phi0 * c + self.cos_phi0 * s;
        let cp = self.cos_phi0 * c - self.sin_phi0 * s;
        (
            self.amp * (self.eb * cp + self.ec * sp),
            self.amp * (self.ec * cp - self.eb * sp),
        )
    }

    /// `exp(−[ε×]) x`.
    #[inline(always)]
    pub(super) fn rotate(&self, eps: &Vector3<f64>, x: &Vector3<f64>) -> Vector3<f64> {
        let ex = eps.cross(x);
        x - ex * self.alpha + eps.cross(&ex) * self.beta
    }

    /// `J_l(−ε) d`.
    #[inline(always)]
    pub(super) fn jacobian(&self, eps: &Vector3<f64>, d: &Vector3<f64>) -> Vector3<f64> {
        let ed = eps.cross(d);
        d - ed * self.jb + eps.cross(&ed) * self.jc
    }
}

#[derive(Debug, Clone)]
pub(super) struct TurnSeg {
    pub(super) axis: usize,
    /// Realised axis, platform components.
    pub(super) u: Vector3<f64>,
    pub(super) p0: Matrix3<f64>,
    pub(super) profile: TurnProfile,
    /// Realised angle per unit of the profile's angle (signed).
    pub(super) scale: f64,
    /// Sign of the commanded angle.
    pub(super) sign: f64,
    pub(super) wobble: Option<Wobble>,
    pub(super) fast: TurnFast,
}

/// Per-turn constants of the fast evaluation (quadrature nodes and the truth during turns):
/// `P(θ) = A(θ) R(θ) M₀` with `R(θ) = exp(−θ[u×]) = cos θ I − sin θ [u×] + (1 − cos θ) u uᵀ`,
/// `M₀ = exp([ε(φ₀)×]) P_start` and `A = exp(−[ε(φ₀+θ)×])` (I without wobble), so the
/// integrands `P ω_n`, `P g_n` need `R` only on the two constant vectors `M₀ ω_n`, `M₀ g_n`.
#[derive(Debug, Clone)]
pub(super) struct TurnFast {
    pub(super) m0: Matrix3<f64>,
    /// `[u×] M₀` and `u uᵀ M₀`.
    pub(super) k_m0: Matrix3<f64>,
    pub(super) uu_m0: Matrix3<f64>,
    /// `M₀ ω_n`, `u × M₀ ω_n`, `u (u · M₀ ω_n)`; the same for `g_n`.
    pub(super) vw: [Vector3<f64>; 3],
    pub(super) vg: [Vector3<f64>; 3],
    pub(super) wobble: Option<WobbleFast>,
}

impl TurnFast {
    pub(super) fn new(
        u: &Vector3<f64>,
        p0: &Matrix3<f64>,
        wobble: Option<&Wobble>,
        w_n: &Vector3<f64>,
        g_n: &Vector3<f64>,
    ) -> Self {
        let m0 = wobble.map_or(*p0, |wb| wb.a0_inv * p0);
        let split = |v: Vector3<f64>| [v, u.cross(&v), u * u.dot(&v)];
        TurnFast {
            m0,
            k_m0: skew(u) * m0,
            uu_m0: (u * u.transpose()) * m0,
            vw: split(m0 * w_n),
            vg: split(m0 * g_n),
            wobble: wobble.map(WobbleFast::new),
        }
    }
}

impl TurnSeg {
    /// Platform attitude `P` and platform rate relative to ONHE (platform axes) at `t` s into
    /// the turn, from the definitions (`exp_so3`, left Jacobian). The timeline takes the end
    /// attitude of every turn from here, so the dwells' truth does not depend on the fast path.
    pub(super) fn state_exact(&self, t: f64) -> (Matrix3<f64>, Vector3<f64>, f64) {
        let (th_p, w_p) = self.profile.at(t);
        let th = self.scale * th_p;
        let thd = self.scale * w_p;
        let p = turn_attitude(&self.u, &self.p0, self.wobble.as_ref(), th);
        match &self.wobble {
            None => (p, self.u * thd, th),
            Some(wb) => {
                let (eps, deps) = wb.eps(wb.phi0 + th);
                let w = (exp_so3(&-eps) * self.u + left_jacobian(&-eps) * deps) * thd;
                (p, w, th)
            }
        }
    }

    /// [`Self::state_exact`] with the per-turn constants of [`TurnFast`] (one `sin_cos`; equal
    /// to rounding).
    #[inline]
    pub(super) fn state(&self, t: f64) -> (Matrix3<f64>, Vector3<f64>, f64) {
        let (th_p, w_p) = self.profile.at(t);
        let th = self.scale * th_p;
        let thd = self.scale * w_p;
        let (s, c) = th.sin_cos();
        let f = &self.fast;
        let rm0 = f.m0 * c - f.k_m0 * s + f.uu_m0 * (1.0 - c);
        match &f.wobble {
            None => (rm0, self.u * thd, th),
            Some(wb) => {
                let (eps, deps) = wb.at(s, c);
                let p = Matrix3::from_columns(&[
                    wb.rotate(&eps, &rm0.column(0).into_owned()),
                    wb.rotate(&eps, &rm0.column(1).into_owned()),
                    wb.rotate(&eps, &rm0.column(2).into_owned()),
                ]);
                let w = (wb.rotate(&eps, &self.u) + wb.jacobian(&eps, &deps)) * thd;
                (p, w, th)
            }
        }
    }

    /// The integrands at `t` s into the turn, platform axes: the sensed rate `ω_p + P ω_n`
    /// and specific force `P g_n` (the mount Q is applied to the integrals).
    #[inline(always)]
    pub(super) fn integrand(&self, t: f64) -> (Vector3<f64>, Vector3<f64>) {
        let (th_p, w_p) = self.profile.at(t);
        let th = self.scale * th_p;
        let thd = self.scale * w_p;
        let (s, c) = th.sin_cos();
        let f = &self.fast;
        let rot = |v: &[Vector3<f64>; 3]| v[0] * c - v[1] * s + v[2] * (1.0 - c);
        let (rw, rg) = (rot(&f.vw), rot(&f.vg));
        match &f.wobble {
            None => (self.u * thd + rw, rg),
            Some(wb) => {
                let (eps, deps) = wb.at(s, c);
                let wp = (wb.rotate(&eps, &self.u) + wb.jacobian(&eps, &deps)) * thd;
                (wp + wb.rotate(&eps, &rw), wb.rotate(&eps, &rg))
            }
        }
    }
}

/// The platform attitude `θ` into a turn about the realised axis `u` that started at `p0`
/// (module docs of [`crate::turntable`]): `exp(−θ[u×]) P₀`, with wobble
/// `exp(−[ε(φ₀+θ)×]) exp(−θ[u×]) exp([ε(φ₀)×]) P₀`. The timeline and [`for_each_dwell`] take
/// every turn's end from here, so their dwell attitudes are the same bit for bit.
pub(super) fn turn_attitude(
    u: &Vector3<f64>,
    p0: &Matrix3<f64>,
    wobble: Option<&Wobble>,
    th: f64,
) -> Matrix3<f64> {
    let r = exp_so3(&(u * -th));
    match wobble {
        None => r * p0,
        Some(wb) => {
            let (eps, _) = wb.eps(wb.phi0 + th);
            exp_so3(&-eps) * r * wb.a0_inv * p0
        }
    }
}

/// The wobble of a turn about platform axis `a` (realised unit axis `u`) that starts at the
/// axis's realised bearing `phi0`; `None` for a table without wobble.
pub(super) fn wobble_of(u: &Vector3<f64>, a: usize, amp: f64, phi0: f64) -> Option<Wobble> {
    (amp > 0.0).then(|| {
        // Two unit vectors perpendicular to the realised axis.
        let mut b = Vector3::zeros();
        b[(a + 1) % 3] = 1.0;
        let eb = (b - u * u.dot(&b)).normalize();
        let ec = u.cross(&eb);
        let mut wb = Wobble {
            amp,
            eb,
            ec,
            phi0,
            a0_inv: Matrix3::identity(),
        };
        wb.a0_inv = exp_so3(&wb.eps(wb.phi0).0);
        wb
    })
}

/// The coefficients `(b, c)` of the left Jacobian `I + b[a×] + c[a×]²` at `|a|² = t2`.
pub(super) fn left_jacobian_coefficients(t2: f64) -> (f64, f64) {
    if t2 < 1e-8 {
        (0.5 - t2 / 24.0, 1.0 / 6.0 - t2 / 120.0)
    } else {
        let t = t2.sqrt();
        ((1.0 - t.cos()) / t2, (t - t.sin()) / (t2 * t))
    }
}

/// The left Jacobian of SO(3): `d/dt exp([a×]) = [(J_l(a) ȧ)×] exp([a×])`.
pub(super) fn left_jacobian(a: &Vector3<f64>) -> Matrix3<f64> {
    let (b, c) = left_jacobian_coefficients(a.norm_squared());
    let k = skew(a);
    Matrix3::identity() + k * b + k * k * c
}

/// Gauss–Legendre nodes and weights on [−1, 1], 5 points.
pub(super) const GL5: [(f64, f64); 5] = [
    (0.0, 0.568_888_888_888_888_9),
    (-0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
    (0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
    (-0.906_179_845_938_664, 0.236_926_885_056_189_08),
    (0.906_179_845_938_664, 0.236_926_885_056_189_08),
];

/// Gauss–Legendre nodes and weights on [−1, 1], 3 points.
pub(super) const GL3: [(f64, f64); 3] = [
    (0.0, 8.0 / 9.0),
    (-0.774_596_669_241_483_4, 5.0 / 9.0),
    (0.774_596_669_241_483_4, 5.0 / 9.0),
];

/// The longest angle a quadrature piece may span \[rad\].
pub(super) const MAX_PIECE_ANGLE_RAD: f64 = 0.2;

/// The longest angle a piece may span for the 3-point rule \[rad\]. Its relative error is about
/// `θ⁶/2·10⁶` (the 6th derivative of a rotation by θ over the piece, and the rule's error
/// constant `h⁷(3!)⁴/(7·(6!)³)`): 3·10⁻¹⁷ at 0.02 rad, below rounding, as the 5-point rule
/// is up to 0.2 rad. A 100 Hz sample of a 10 deg/s turn spans 1.7 mrad.
pub(super) const MAX_PIECE_ANGLE_GL3_RAD: f64 = 0.02;
