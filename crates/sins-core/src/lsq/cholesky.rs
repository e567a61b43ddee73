//! Cholesky factorisation `A = L Lᵀ` of a symmetric positive-definite matrix stored row-major in
//! a caller's slice, in place and without allocation, and the solve with its factor.
//!
//! The joint model's normal equations and noise covariances are factored here; the storage is a
//! flat row-major slice with a row stride, so a leading block of a larger buffer (the fixed-size
//! workspace of the joint solve) is factored where it lies. Only the lower triangle is read and
//! written; the strict upper triangle is left as it was.

use core::ops::Mul;

use super::LsqError;
use crate::lanes::Lanes;

/// `Σ bᵢ aᵢ` over the shorter of the two slices, in four independent sums (the compiler keeps
/// them in vector registers; the order of the additions is fixed, so results are reproducible).
///
/// Written once for one problem (`f64`) and for problems side by side in SIMD lanes
/// ([`crate::lanes::F64s`], the joint model's batch): `b` holds the values of one problem or
/// of the lanes, `a` the same or a row shared by every lane (`f64`). Each product is rounded
/// once, so a lane gets the bits the `f64` call gets.
#[inline(always)]
pub(crate) fn dot<A: Copy, B: Lanes + Mul<A, Output = B>>(a: &[A], b: &[B]) -> B {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [B::default(); 4];
    let mut ca = a.chunks_exact(4);
    let mut cb = b.chunks_exact(4);
    for (x, y) in (&mut ca).zip(&mut cb) {
        acc[0] += y[0] * x[0];
        acc[1] += y[1] * x[1];
        acc[2] += y[2] * x[2];
        acc[3] += y[3] * x[3];
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for (x, y) in ca.remainder().iter().zip(cb.remainder()) {
        s += *y * *x;
    }
    s
}

/// The Cholesky–Crout factorisation in place of the leading k×k of row-major `a` with row
/// stride `stride` ≥ k, row by row, each entry one [`dot`]: for one problem (`f64`) or for
/// problems side by side in lanes, with the same operations in the same order.
///
/// `stop(d, j)` sees pivot `j` before its square root and says whether to stop there (one
/// problem stops at its first bad pivot; lanes record theirs and go on, a bad lane with
/// meaningless values). Returns whether it stopped.
#[inline(always)]
pub(crate) fn factor_in<T: Lanes>(
    a: &mut [T],
    k: usize,
    stride: usize,
    mut stop: impl FnMut(T, usize) -> bool,
) -> bool {
    debug_assert!(stride >= k && a.len() >= k * stride);
    for j in 0..k {
        let row_j = &mut a[j * stride..j * stride + k];
        let d = row_j[j] - dot(&row_j[..j], &row_j[..j]);
        if stop(d, j) {
            return true;
        }
        let d = d.sqrt();
        row_j[j] = d;
        let inv = T::splat(1.0) / d;
        // Column j below the diagonal: rows i > j use row j's first j entries.
        let (upto, below) = a.split_at_mut((j + 1) * stride);
        let row_j = &upto[j * stride..j * stride + j];
        for i in 0..k - j - 1 {
            let row_i = &mut below[i * stride..i * stride + k];
            let s = row_i[j] - dot(&row_i[..j], row_j);
            row_i[j] = s * inv;
        }
    }
    false
}

/// Cholesky in place of the leading k×k of row-major `a` (stride k): its lower triangle becomes
/// the factor L. Errors: [`LsqError::NotPositiveDefinite`] naming `what` and the first pivot
/// that is not positive (or not finite).
///
/// `a` must hold at least k² values (an internal routine: the callers size their buffers).
pub(crate) fn cholesky(a: &mut [f64], k: usize, what: &'static str) -> Result<(), LsqError> {
    cholesky_in(a, k, k, what)
}

/// [`cholesky`] of the leading k×k of row-major `a` with row stride `stride` ≥ k (only the
/// lower triangle is read; `a` holds at least k·stride values): [`factor_in`] on one problem.
pub(crate) fn cholesky_in(
    a: &mut [f64],
    k: usize,
    stride: usize,
    what: &'static str,
) -> Result<(), LsqError> {
    let mut column = 0;
    let stopped = factor_in(a, k, stride, |d, j| {
        let bad = !(d > 0.0 && d.is_finite());
        if bad {
            column = j;
        }
        bad
    });
    if stopped {
        return Err(LsqError::NotPositiveDefinite { what, column });
    }
    Ok(())
}

/// `x ← L⁻¹ x` (forward substitution) for the lower factor `l` of [`factor_in`] with row
/// stride `stride`, n = x.len(): one problem or lanes, the same operations.
#[inline(always)]
pub(crate) fn lower_solve<T: Lanes>(l: &[T], stride: usize, x: &mut [T]) {
    for i in 0..x.len() {
        let s = x[i] - dot(&l[i * stride..i * stride + i], &x[..i]);
        x[i] = s / l[i * stride + i];
    }
}

/// `x ← L⁻ᵀ x` (back substitution) for the lower factor `l` with row stride `stride`,
/// n = x.len(): one problem or lanes, the same operations.
#[inline(always)]
pub(crate) fn upper_solve<T: Lanes>(l: &[T], stride: usize, x: &mut [T]) {
    for i in (0..x.len()).rev() {
        let mut s = x[i];
        for m in i + 1..x.len() {
            s = s - l[m * stride + i] * x[m];
        }
        x[i] = s / l[i * stride + i];
    }
}

/// Solves `L Lᵀ x = b` in place (b becomes x; its first k values) with the factor L of
/// [`cholesky`] (stride k): forward then back substitution.
pub(crate) fn cholesky_solve(l: &[f64], k: usize, b: &mut [f64]) {
    let x = &mut b[..k];
    lower_solve(l, k, x);
    upper_solve(l, k, x);
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use nalgebra::{DMatrix, DVector};
    use proptest::prelude::*;
    use std::vec::Vec;

    /// A symmetric positive-definite k×k matrix `M Mᵀ + k I` from `vals`.
    fn spd(k: usize, vals: &[f64]) -> DMatrix<f64> {
        let m = DMatrix::from_fn(k, k, |i, j| vals[(i * k + j) % vals.len()]);
        &m * m.transpose() + DMatrix::identity(k, k) * k as f64
    }

    fn row_major(a: &DMatrix<f64>, stride: usize) -> Vec<f64> {
        let k = a.nrows();
        let mut out = std::vec![f64::NAN; k * stride];
        for i in 0..k {
            for j in 0..k {
                out[i * stride + j] = a[(i, j)];
            }
        }
        out
    }

    proptest! {
        /// The factor is nalgebra's (an independent implementation), and the solve is LU's.
        #[test]
        fn agrees_with_nalgebra(
            k in 1usize..12,
            pad in 0usize..4,
            vals in proptest::collection::vec(-1.0f64..1.0, 16..40),
            rhs in proptest::collection::vec(-5.0f64..5.0, 12),
        ) {
            let a = spd(k, &vals);
            let stride = k + pad;
            let mut mine = row_major(&a, stride);
            cholesky_in(&mut mine, k, stride, "test").unwrap();
            let theirs = a.clone().cholesky().unwrap().l();
            for i in 0..k {
                for j in 0..=i {
                    let d = (mine[i * stride + j] - theirs[(i, j)]).abs();
                    prop_assert!(d < 1e-12 * (1.0 + theirs[(i, j)].abs()), "L[{},{}]", i, j);
                }
                // the strict upper triangle and the padding are left alone
                for j in i + 1..stride {
                    let was = if j < k { a[(i, j)] } else { f64::NAN };
                    prop_assert!(mine[i * stride + j].to_bits() == was.to_bits());
                }
            }
            let mut l = row_major(&a, k);
            cholesky(&mut l, k, "test").unwrap();
            let b = DVector::from_column_slice(&rhs[..k]);
            let mut x = rhs[..k].to_vec();
            cholesky_solve(&l, k, &mut x);
            let want = a.clone().lu().solve(&b).unwrap();
            for i in 0..k {
                prop_assert!((x[i] - want[i]).abs() < 1e-10 * (1.0 + want[i].abs()));
            }
        }
    }

    #[test]
    fn a_matrix_that_is_not_positive_definite_names_its_pivot() {
        // [[1, 2], [2, 1]] has eigenvalues 3 and −1: the second pivot is 1 − 4 < 0.
        let mut a = [1.0, 2.0, 2.0, 1.0];
        assert_eq!(
            cholesky(&mut a, 2, "m"),
            Err(LsqError::NotPositiveDefinite {
                what: "m",
                column: 1
            })
        );
        let mut n = [f64::NAN];
        assert!(cholesky(&mut n, 1, "m").is_err());
    }

    #[test]
    fn dot_is_the_sum_of_products_over_the_shorter_slice() {
        let a: Vec<f64> = (1..=7).map(f64::from).collect();
        let b = [1.0; 9];
        assert_eq!(dot(&a, &b), 28.0);
        assert_eq!(dot::<f64, f64>(&[], &b), 0.0);
    }
}
