//! The simulator's noise source: xoshiro256++ and an exact standard normal by the ziggurat
//! method.
//!
//! The IMU noise needs up to 18 normal draws per sample (white noise, Gauss–Markov drive and
//! random-walk step of two triads), which made the noise the simulator's main cost when it came
//! from ChaCha8 through `rand_distr::StandardNormal`. Here the generator is xoshiro256++
//! (Blackman & Vigna 2019: 256-bit state, period 2²⁵⁶ − 1, passes BigCrush; four words of state
//! that stay in registers) and the normal is the 256-layer ziggurat of Marsaglia & Tsang in
//! Doornik's ZIGNOR form — the algorithm and tables of `rand_distr::StandardNormal`, inlined so
//! that the common case (98.8 % of draws) is one generator step, one multiply and one compare.
//! It is an exact normal: rejection covers the wedges and the tail beyond R = 3.654 is sampled
//! by Marsaglia's exact method; the only approximation is the 52-bit resolution of the uniform.
//!
//! A trial's generator is keyed from its ChaCha8 noise stream ([`crate::sim::noise_rng`]), so
//! trials stay independent and reproducible whatever the number of threads.
//!
//! # Examples
//!
//! A generator from a fixed state repeats itself, its uniforms lie in [0, 1) and its normals
//! have mean 0 and variance 1:
//!
//! ```
//! use sins_rig::noise::NoiseRng;
//!
//! let mut a = NoiseRng::from_state([1, 2, 3, 4]);
//! let mut b = NoiseRng::from_state([1, 2, 3, 4]);
//! assert_eq!(a.next_bits(), b.next_bits());
//! let n = 20_000;
//! let (mut sum, mut sum2) = (0.0, 0.0);
//! for _ in 0..n {
//!     let u = a.uniform01();
//!     assert!((0.0..1.0).contains(&u));
//!     let x = a.standard_normal();
//!     sum += x;
//!     sum2 += x * x;
//! }
//! let mean = sum / n as f64;
//! let var = sum2 / n as f64 - mean * mean;
//! assert!(mean.abs() < 0.03 && (var - 1.0).abs() < 0.05, "{mean} {var}");
//! ```

mod tables;

use nalgebra::Vector3;
use rand::RngCore;

use tables::{ZIG_NORM_F, ZIG_NORM_R, ZIG_NORM_X};

/// xoshiro256++ with an exact standard-normal sampler; see the [module docs](self).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NoiseRng {
    s: [u64; 4],
}

impl NoiseRng {
    /// A generator with the given state. The all-zero state (the one fixed point of the
    /// recurrence) is replaced by a fixed non-zero one.
    pub fn from_state(s: [u64; 4]) -> Self {
        if s == [0; 4] {
            NoiseRng {
                s: [0x9E37_79B9_7F4A_7C15, 0, 0, 0],
            }
        } else {
            NoiseRng { s }
        }
    }

    /// A generator keyed by four words of `rng` (e.g. a trial's ChaCha8 stream).
    pub fn from_rng<R: RngCore + ?Sized>(rng: &mut R) -> Self {
        Self::from_state(std::array::from_fn(|_| rng.next_u64()))
    }

    /// The next 64 random bits (xoshiro256++).
    #[inline(always)]
    pub fn next_bits(&mut self) -> u64 {
        let s = &mut self.s;
        let out = s[0].wrapping_add(s[3]).rotate_left(23).wrapping_add(s[0]);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        out
    }

    /// A uniform number in [0, 1) with 53 random bits.
    #[inline]
    pub fn uniform01(&mut self) -> f64 {
        (self.next_bits() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// A uniform number in (0, 1) (never 0, so its logarithm is finite).
    #[inline]
    fn open01(&mut self) -> f64 {
        ((self.next_bits() >> 12) as f64 + 0.5) * (1.0 / (1u64 << 52) as f64)
    }

    /// A standard normal number N(0, 1) (ziggurat; exact, see the [module docs](self)).
    #[inline(always)]
    pub fn standard_normal(&mut self) -> f64 {
        let bits = self.next_bits();
        // The low 8 bits choose the layer, the high 52 make u uniform in [−1, 1): the bits
        // of one draw serve both, as in rand_distr.
        let i = (bits & 0xff) as usize;
        let u = f64::from_bits((bits >> 12) | 0x4000_0000_0000_0000) - 3.0;
        let x = u * ZIG_NORM_X[i];
        if x.abs() < ZIG_NORM_X[i + 1] {
            return x;
        }
        // The state goes by value, so that a caller's copy of the generator can stay in
        // registers: no reference to it escapes into the out-of-line slow path.
        let (s, x) = Self::normal_slow(self.clone(), i, u, x);
        *self = s;
        x
    }

    /// The rare cases of the ziggurat: the base layer's tail and the wedges. Returns the
    /// advanced generator and the draw.
    #[cold]
    #[inline(never)]
    fn normal_slow(mut r: NoiseRng, i: usize, u: f64, x: f64) -> (NoiseRng, f64) {
        let x = r.normal_rejection(i, u, x);
        (r, x)
    }

    fn normal_rejection(&mut self, mut i: usize, mut u: f64, mut x: f64) -> f64 {
        loop {
            if i == 0 {
                // Marsaglia's exact tail beyond R.
                loop {
                    let xt = self.open01().ln() / ZIG_NORM_R;
                    let y = self.open01().ln();
                    if -2.0 * y >= xt * xt {
                        return if u < 0.0 {
                            xt - ZIG_NORM_R
                        } else {
                            ZIG_NORM_R - xt
                        };
                    }
                }
            }
            // The wedge between layer i's rectangle and the density.
            let f1 = ZIG_NORM_F[i + 1];
            if f1 + (ZIG_NORM_F[i] - f1) * self.uniform01() < (-0.5 * x * x).exp() {
                return x;
            }
            // Rejected: a fresh draw, exactly as the fast path.
            let bits = self.next_bits();
            i = (bits & 0xff) as usize;
            u = f64::from_bits((bits >> 12) | 0x4000_0000_0000_0000) - 3.0;
            x = u * ZIG_NORM_X[i];
            if x.abs() < ZIG_NORM_X[i + 1] {
                return x;
            }
        }
    }

    /// Three independent standard normals (x first).
    #[inline(always)]
    pub fn normal3(&mut self) -> Vector3<f64> {
        let x = self.standard_normal();
        let y = self.standard_normal();
        let z = self.standard_normal();
        Vector3::new(x, y, z)
    }
}

impl RngCore for NoiseRng {
    #[inline]
    fn next_u32(&mut self) -> u32 {
        (self.next_bits() >> 32) as u32
    }

    #[inline]
    fn next_u64(&mut self) -> u64 {
        self.next_bits()
    }

    fn fill_bytes(&mut self, dst: &mut [u8]) {
        for chunk in dst.chunks_mut(8) {
            let b = self.next_bits().to_le_bytes();
            chunk.copy_from_slice(&b[..chunk.len()]);
        }
    }
}

/// `x.round()` (nearest integer, halves away from zero), bit for bit, without the library
/// call that `f64::round` is on x86-64 without SSE4.1: the quantizer rounds six numbers per
/// sample.
#[inline(always)]
pub(crate) fn round(x: f64) -> f64 {
    // 1.5·2⁵²: adding it leaves no fraction bits for |x| < 2⁵¹, so the sum is x rounded to the
    // nearest integer (ties to even); a tie is then moved away from zero.
    const SHIFT: f64 = 6_755_399_441_055_744.0;
    const LIMIT: f64 = 2_251_799_813_685_248.0; // 2⁵¹
    if x.abs() < LIMIT {
        let r = (x + SHIFT) - SHIFT;
        if (x - r).abs() == 0.5 {
            x + 0.5f64.copysign(x)
        } else {
            // −0.3 rounds to −0, as in f64::round.
            r.copysign(x)
        }
    } else {
        x.round()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The published xoshiro256++ reference: state (1, 2, 3, 4) gives these first outputs
    /// (the reference C implementation, also rand_xoshiro's test vector).
    #[test]
    fn xoshiro256plusplus_reference_outputs() {
        let mut r = NoiseRng::from_state([1, 2, 3, 4]);
        let want: [u64; 10] = [
            41943041,
            58720359,
            3588806011781223,
            3591011842654386,
            9228616714210784205,
            9973669472204895162,
            14011001112246962877,
            12406186145184390807,
            15849039046786891736,
            10450023813501588000,
        ];
        for w in want {
            assert_eq!(r.next_bits(), w);
        }
    }

    /// The tables are the ZIGNOR construction: equal layer areas V, F = f(X). The areas agree
    /// to the 12 digits to which the generating script fixed V (a layer chosen 10⁻⁹ too often
    /// or too rarely: far below what any test of the distribution can see).
    #[test]
    fn ziggurat_tables_follow_the_recurrence() {
        let f = |x: f64| (-0.5 * x * x).exp();
        let r = ZIG_NORM_R;
        assert_eq!(ZIG_NORM_X[1], r);
        // The base layer: rectangle R·f(R) plus the tail ∫_R^∞ f = X[0]·f(R).
        let v = ZIG_NORM_X[0] * f(r);
        for i in 1..256 {
            let area = ZIG_NORM_X[i] * (ZIG_NORM_F[i + 1] - ZIG_NORM_F[i]);
            assert!((area / v - 1.0).abs() < 1e-8, "layer {i}: {area} vs {v}");
        }
        for i in 0..257 {
            assert!((ZIG_NORM_F[i] - f(ZIG_NORM_X[i])).abs() < 1e-15, "F[{i}]");
        }
        assert_eq!(ZIG_NORM_X[256], 0.0);
        assert_eq!(ZIG_NORM_F[256], 1.0);
    }

    /// The distribution: the empirical CDF of 2·10⁶ draws against Φ (from Simpson's rule on the
    /// density, exact to 1e-12) within the Kolmogorov–Smirnov bound at p = 10⁻⁴
    /// (2.0/√n = 1.4·10⁻³ is exceeded with probability ~10⁻⁴ by a correct generator), and
    /// the tail beyond R (where the exact tail method runs) with its expected frequency.
    #[test]
    fn normal_draws_have_the_normal_distribution() {
        let n = 2_000_000usize;
        let mut r = NoiseRng::from_state([7, 11, 13, 17]);
        let mut v: Vec<f64> = (0..n).map(|_| r.standard_normal()).collect();
        let (m1, m2) = v.iter().fold((0.0, 0.0), |(a, b), x| (a + x, b + x * x));
        let (mean, var) = (m1 / n as f64, m2 / n as f64);
        // s.d. of the mean 1/√n = 7e-4, of the variance √(2/n) = 1e-3: within 5 of them.
        assert!(
            mean.abs() < 3.5e-3 && (var - 1.0).abs() < 5e-3,
            "{mean} {var}"
        );
        let tail = v.iter().filter(|x| x.abs() > ZIG_NORM_R).count() as f64 / n as f64;
        let p_tail = 2.0 * (1.0 - phi(ZIG_NORM_R)); // 2.58e-4, ~516 expected
        assert!((tail / p_tail - 1.0).abs() < 0.25, "{tail} vs {p_tail}");
        v.sort_by(f64::total_cmp);
        let mut d: f64 = 0.0;
        for (k, x) in v.iter().enumerate().step_by(97) {
            let p = phi(*x);
            d = d.max((p - k as f64 / n as f64).abs());
            d = d.max((p - (k + 1) as f64 / n as f64).abs());
        }
        assert!(d < 2.0 / (n as f64).sqrt(), "KS distance {d}");
    }

    /// Φ(x) by Simpson's rule on [0, |x|] (4000 intervals: error < 1e-13 for |x| < 8).
    fn phi(x: f64) -> f64 {
        let a = x.abs().min(8.0);
        let m = 4000;
        let h = a / m as f64;
        let f = |t: f64| (-0.5 * t * t).exp();
        let mut s = f(0.0) + f(a);
        for k in 1..m {
            s += f(k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 };
        }
        let half = s * h / 3.0 / (2.0 * std::f64::consts::PI).sqrt();
        if x >= 0.0 {
            0.5 + half
        } else {
            0.5 - half
        }
    }

    #[test]
    fn round_is_f64_round() {
        let mut r = NoiseRng::from_state([3, 5, 7, 9]);
        let special = [
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.5,
            -1.5,
            2.5,
            -2.5,
            0.49999999999999994,
            -0.49999999999999994,
            4503599627370495.5,
            -4503599627370495.5,
            2251799813685247.5,
            2251799813685248.0,
            1e300,
            -1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        for x in special {
            assert_eq!(round(x).to_bits(), x.round().to_bits(), "{x}");
        }
        assert!(round(f64::NAN).is_nan());
        for k in 0..200_000 {
            let scale = 10f64.powi(k % 18 - 3);
            let x = (r.uniform01() - 0.5) * scale;
            let x = if k % 5 == 0 {
                (x * 2.0).round() / 2.0
            } else {
                x
            }; // ties
            assert_eq!(round(x).to_bits(), x.round().to_bits(), "{x}");
        }
    }
}
