//! Independent problems side by side in SIMD lanes: a portable lane vector and the run-time
//! choice of the instruction set.
//!
//! [`F64s<L>`](F64s) holds the same quantity of `L` independent problems (Monte Carlo trials,
//! say), one per lane, and every operation acts lane by lane. It is a plain `[f64; L]` with
//! arithmetic written as loops over the lanes, so it builds on stable Rust and on every target;
//! compiled inside a function with a wider instruction set enabled (AVX2: 4 lanes per register,
//! AVX-512: 8), the loops become single vector instructions. [`Simd::detect`] picks the set the
//! CPU running the program has (no `target-cpu` is needed at build time), and [`Simd::Scalar`]
//! is the fallback on every target.
//!
//! The operations are the IEEE ones (`+ − × ÷ √` rounded once each, no fused multiply–add:
//! Rust never contracts `a * b + c`), so a lane computes exactly what the same code computes
//! on one `f64`: every lane width gives the same bits (the tests of
//! [`crate::procedure::batch`] check it lane by lane).
//!
//! The module is internal: its one public item, [`Simd`], is re-exported by
//! [`crate::procedure::batch`], whose [`PaperBatch`](crate::procedure::batch::PaperBatch) takes
//! it.

use core::ops::{
    Add, AddAssign, BitAnd, BitOr, BitOrAssign, Div, Mul, MulAssign, Neg, Not, Sub, SubAssign,
};

use crate::math;

/// `L` values of one quantity, one per independent problem, operated on lane by lane.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(transparent)]
pub struct F64s<const L: usize>(pub [f64; L]);

/// A per-lane truth value: the result of a comparison of [`F64s`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(transparent)]
pub struct Mask<const L: usize>(pub [bool; L]);

impl<const L: usize> Mask<L> {
    /// Every lane `b`.
    #[inline(always)]
    pub fn splat(b: bool) -> Self {
        Mask([b; L])
    }

    /// Whether any lane is set.
    #[inline(always)]
    pub fn any(self) -> bool {
        self.0.iter().any(|b| *b)
    }

    /// Whether every lane is set.
    #[inline(always)]
    pub fn all(self) -> bool {
        self.0.iter().all(|b| *b)
    }
}

impl<const L: usize> BitAnd for Mask<L> {
    type Output = Self;
    /// Lane by lane `self && other`.
    #[inline(always)]
    fn bitand(self, other: Self) -> Self {
        let mut m = self;
        for i in 0..L {
            m.0[i] &= other.0[i];
        }
        m
    }
}

impl<const L: usize> BitOr for Mask<L> {
    type Output = Self;
    /// Lane by lane `self || other`.
    #[inline(always)]
    fn bitor(self, other: Self) -> Self {
        let mut m = self;
        for i in 0..L {
            m.0[i] |= other.0[i];
        }
        m
    }
}

impl<const L: usize> BitOrAssign for Mask<L> {
    #[inline(always)]
    fn bitor_assign(&mut self, other: Self) {
        *self = *self | other;
    }
}

impl<const L: usize> Not for Mask<L> {
    type Output = Self;
    /// Lane by lane `!self`.
    #[inline(always)]
    fn not(self) -> Self {
        let mut m = self;
        for i in 0..L {
            m.0[i] = !m.0[i];
        }
        m
    }
}

impl<const L: usize> Default for F64s<L> {
    #[inline(always)]
    fn default() -> Self {
        F64s([0.0; L])
    }
}

macro_rules! lanewise {
    ($name:ident, $op:tt) => {
        /// Lane by lane comparison; NaN compares false.
        #[inline(always)]
        pub fn $name(self, other: Self) -> Mask<L> {
            let mut m = [false; L];
            for i in 0..L {
                m[i] = self.0[i] $op other.0[i];
            }
            Mask(m)
        }
    };
}

impl<const L: usize> F64s<L> {
    /// Every lane `x`.
    #[inline(always)]
    pub fn splat(x: f64) -> Self {
        F64s([x; L])
    }

    /// Lane `i` is `f(i)`.
    #[inline(always)]
    pub fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
        // A plain loop: `core::array::from_fn` goes through iterator adapters that are not
        // always inlined into a function compiled for a wider instruction set.
        let mut a = [0.0; L];
        for (i, x) in a.iter_mut().enumerate() {
            *x = f(i);
        }
        F64s(a)
    }

    /// Lane by lane `√x` (IEEE, correctly rounded).
    #[inline(always)]
    pub fn sqrt(self) -> Self {
        let mut r = self;
        for x in &mut r.0 {
            *x = math::sqrt(*x);
        }
        r
    }

    /// Lane by lane `|x|`.
    #[inline(always)]
    pub fn abs(self) -> Self {
        let mut r = self;
        for x in &mut r.0 {
            *x = math::abs(*x);
        }
        r
    }

    /// Lane by lane `max(self, other)` as [`f64::max`] (a NaN lane gives the other operand).
    #[inline(always)]
    pub fn max(self, other: Self) -> Self {
        let mut r = self;
        for i in 0..L {
            r.0[i] = if r.0[i] >= other.0[i] || other.0[i].is_nan() {
                r.0[i]
            } else {
                other.0[i]
            };
        }
        r
    }

    /// `a` where `m` is set, `b` elsewhere.
    #[inline(always)]
    pub fn select(m: Mask<L>, a: Self, b: Self) -> Self {
        let mut r = b;
        for i in 0..L {
            if m.0[i] {
                r.0[i] = a.0[i];
            }
        }
        r
    }

    /// Lane by lane: finite (neither NaN nor infinite).
    #[inline(always)]
    pub fn is_finite(self) -> Mask<L> {
        let mut m = [false; L];
        for i in 0..L {
            m[i] = self.0[i].is_finite();
        }
        Mask(m)
    }

    lanewise!(lt, <);
    lanewise!(le, <=);
    lanewise!(gt, >);
    lanewise!(ge, >=);
}

macro_rules! binop {
    ($tr:ident, $f:ident, $atr:ident, $af:ident, $op:tt, $aop:tt) => {
        impl<const L: usize> $tr for F64s<L> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, rhs: Self) -> Self {
                let mut r = self;
                for i in 0..L {
                    r.0[i] $aop rhs.0[i];
                }
                r
            }
        }
        impl<const L: usize> $tr<f64> for F64s<L> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, rhs: f64) -> Self {
                let mut r = self;
                for i in 0..L {
                    r.0[i] $aop rhs;
                }
                r
            }
        }
        impl<const L: usize> $atr for F64s<L> {
            #[inline(always)]
            fn $af(&mut self, rhs: Self) {
                for i in 0..L {
                    self.0[i] $aop rhs.0[i];
                }
            }
        }
    };
}

binop!(Add, add, AddAssign, add_assign, +, +=);
binop!(Sub, sub, SubAssign, sub_assign, -, -=);
binop!(Mul, mul, MulAssign, mul_assign, *, *=);

impl<const L: usize> Div for F64s<L> {
    type Output = Self;
    #[inline(always)]
    fn div(self, rhs: Self) -> Self {
        let mut r = self;
        for i in 0..L {
            r.0[i] /= rhs.0[i];
        }
        r
    }
}

impl<const L: usize> Neg for F64s<L> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        let mut r = self;
        for x in &mut r.0 {
            *x = -*x;
        }
        r
    }
}

/// The instruction set a batch runs with, and so how many problems share a register.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
#[non_exhaustive]
pub enum Simd {
    /// One problem at a time, the target's baseline instructions: every target.
    Scalar,
    /// Two lanes with the target's baseline instructions (SSE2 on x86-64, NEON on aarch64):
    /// every target.
    Lanes2,
    /// Eight lanes as two 256-bit registers per value (x86-64 with AVX2, detected at run
    /// time): the default where the CPU has AVX2.
    Avx2,
    /// Eight lanes in one 512-bit register per value (x86-64 with AVX-512F, detected at run
    /// time). Only on request: on the Xeon (family 6, model 167) the figures in
    /// `docs/performance.md` come from, code built for AVX-512 ran the batch ~35 % slower than
    /// the AVX2 path.
    Avx512,
}

impl Simd {
    /// Every variant, narrowest first.
    pub const ALL: [Simd; 4] = [Simd::Scalar, Simd::Lanes2, Simd::Avx2, Simd::Avx512];

    /// Problems per batch step.
    pub const fn lanes(self) -> usize {
        match self {
            Simd::Scalar => 1,
            Simd::Lanes2 => 2,
            Simd::Avx2 => 8,
            Simd::Avx512 => 8,
        }
    }

    /// The lower-case name (`"scalar"`, `"lanes2"`, `"avx2"`, `"avx512"`).
    pub const fn name(self) -> &'static str {
        match self {
            Simd::Scalar => "scalar",
            Simd::Lanes2 => "lanes2",
            Simd::Avx2 => "avx2",
            Simd::Avx512 => "avx512",
        }
    }

    /// Whether the CPU running this program can execute this variant. `Scalar` and `Lanes2`
    /// always; the x86-64 extensions by run-time detection (with `std`; without it, only when
    /// the build itself enables them).
    pub fn is_available(self) -> bool {
        match self {
            Simd::Scalar | Simd::Lanes2 => true,
            Simd::Avx2 => has_avx2(),
            Simd::Avx512 => has_avx512(),
        }
    }

    /// The fastest available variant as measured: AVX2 where the CPU has it, else two
    /// lanes. [`Simd::Avx512`] is never chosen here (see its note); ask for it by name.
    pub fn detect() -> Simd {
        if has_avx2() {
            Simd::Avx2
        } else {
            Simd::Lanes2
        }
    }
}

#[cfg(all(feature = "std", target_arch = "x86_64"))]
fn has_avx2() -> bool {
    std::is_x86_feature_detected!("avx2")
}

#[cfg(all(feature = "std", target_arch = "x86_64"))]
fn has_avx512() -> bool {
    std::is_x86_feature_detected!("avx512f")
}

#[cfg(not(all(feature = "std", target_arch = "x86_64")))]
fn has_avx2() -> bool {
    cfg!(all(target_arch = "x86_64", target_feature = "avx2"))
}

#[cfg(not(all(feature = "std", target_arch = "x86_64")))]
fn has_avx512() -> bool {
    cfg!(all(target_arch = "x86_64", target_feature = "avx512f"))
}

/// The arithmetic of Greville's recursion on one value (`f64`) or on `L` lanes at once
/// ([`F64s`]): [`crate::lsq::greville`]'s recursion is written once over it, so the lanes of
/// [`crate::procedure::batch`] compute what the scalar path computes, bit for bit.
pub(crate) trait Lanes:
    Copy
    + Default
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
{
    /// The truth value of a comparison.
    type Mask: Copy;
    /// The value `x` (in every lane).
    fn splat(x: f64) -> Self;
    /// The IEEE square root.
    fn sqrt(self) -> Self;
    /// The larger of the two (`other` where `self` is NaN).
    fn max(self, other: Self) -> Self;
    /// `self > other` (NaN: false).
    fn gt(self, other: Self) -> Self::Mask;
    /// `self < other` (NaN: false).
    fn lt(self, other: Self) -> Self::Mask;
    /// Whether the mask is true (in any lane).
    fn any(m: Self::Mask) -> bool;
    /// `a()` where `m` holds, `b()` elsewhere: one value evaluates only the branch it takes,
    /// lanes evaluate both and select (the branches have no side effects).
    fn choose(m: Self::Mask, a: impl FnOnce() -> Self, b: impl FnOnce() -> Self) -> Self;
}

impl Lanes for f64 {
    type Mask = bool;
    #[inline(always)]
    fn splat(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        math::sqrt(self)
    }
    #[inline(always)]
    fn max(self, other: Self) -> Self {
        f64::max(self, other)
    }
    #[inline(always)]
    fn gt(self, other: Self) -> bool {
        self > other
    }
    #[inline(always)]
    fn lt(self, other: Self) -> bool {
        self < other
    }
    #[inline(always)]
    fn any(m: bool) -> bool {
        m
    }
    #[inline(always)]
    fn choose(m: bool, a: impl FnOnce() -> Self, b: impl FnOnce() -> Self) -> Self {
        if m {
            a()
        } else {
            b()
        }
    }
}

impl<const L: usize> Lanes for F64s<L> {
    type Mask = Mask<L>;
    #[inline(always)]
    fn splat(x: f64) -> Self {
        F64s::splat(x)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        F64s::sqrt(self)
    }
    #[inline(always)]
    fn max(self, other: Self) -> Self {
        F64s::max(self, other)
    }
    #[inline(always)]
    fn gt(self, other: Self) -> Mask<L> {
        F64s::gt(self, other)
    }
    #[inline(always)]
    fn lt(self, other: Self) -> Mask<L> {
        F64s::lt(self, other)
    }
    #[inline(always)]
    fn any(m: Mask<L>) -> bool {
        m.any()
    }
    #[inline(always)]
    fn choose(m: Mask<L>, a: impl FnOnce() -> Self, b: impl FnOnce() -> Self) -> Self {
        F64s::select(m, a(), b())
    }
}

#[cfg(test)]
mod usage_tests {
    use super::*;

    /// What the module docs used to show: lane-wise arithmetic, comparison and selection.
    #[test]
    fn lanes_act_lane_by_lane() {
        let a = F64s([1.0, 4.0, 9.0, 16.0]);
        let b = (a * F64s::splat(2.0)).sqrt();
        assert_eq!(b.0[1], 8.0f64.sqrt());
        let m = a.gt(F64s::splat(5.0));
        assert_eq!(
            F64s::select(m, a, F64s::splat(0.0)).0,
            [0.0, 0.0, 9.0, 16.0]
        );
        // Whatever the CPU, the detected set is available on it.
        assert!(Simd::detect().is_available());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lanes_are_the_scalar_operations() {
        let a = F64s([1.5, -2.0, 3.25, 1e-300]);
        let b = F64s([0.1, 7.0, -3.0, 1e300]);
        for i in 0..4 {
            assert_eq!((a + b).0[i], a.0[i] + b.0[i]);
            assert_eq!((a - b).0[i], a.0[i] - b.0[i]);
            assert_eq!((a * b).0[i], a.0[i] * b.0[i]);
            assert_eq!((a / b).0[i], a.0[i] / b.0[i]);
            assert_eq!(a.abs().sqrt().0[i], a.0[i].abs().sqrt());
            assert_eq!(a.max(b).0[i], a.0[i].max(b.0[i]));
            assert_eq!((-a).0[i], -a.0[i]);
        }
        let n = F64s([f64::NAN, 1.0]);
        assert_eq!(n.max(F64s::splat(0.0)).0, [0.0, 1.0]);
        assert_eq!(n.is_finite().0, [false, true]);
        assert_eq!(n.gt(F64s::splat(0.0)).0, [false, true]);
        assert!(!Mask::<3>::splat(false).any() && (!Mask::<3>::splat(false)).all());
        let (t, f) = (Mask([true, false]), Mask([true, true]));
        assert_eq!(((t & f).0, (t | !f).0), ([true, false], [true, false]));
    }

    #[test]
    fn detection_is_consistent() {
        let d = Simd::detect();
        assert!(d.is_available());
        assert!(Simd::Scalar.is_available() && Simd::Lanes2.is_available());
        if Simd::Avx2.is_available() {
            assert_eq!(d, Simd::Avx2);
        }
        for s in Simd::ALL {
            assert!(s.lanes().is_power_of_two() && !s.name().is_empty());
        }
    }
}
