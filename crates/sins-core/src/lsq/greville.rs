//! Greville's recursive pseudo-inverse — the paper's ⊕ in eq. (8) and (14).
//!
//! With `A_k = [A_{k−1} a_k]`, `d_k = A_{k−1}⁺ a_k` and `c_k = a_k − A_{k−1} d_k` (the part of
//! the new column outside the span of the previous ones):
//!
//! ```text
//!            ⎡ A_{k−1}⁺ − d_k b_kᵀ ⎤          ⎧ c_k / (c_kᵀ c_k)                     if c_k ≠ 0
//!   A_k⁺  =  ⎢                     ⎥ ,  b_k = ⎨
//!            ⎣        b_kᵀ         ⎦          ⎩ A_{k−1}⁺ᵀ d_k / (1 + d_kᵀ d_k)         if c_k = 0
//! ```
//!
//! The whole question is when `c_k` counts as zero; see [`greville`].

use nalgebra::{SMatrix, SVector};

use super::LsqError;
use crate::math;

/// The result of [`greville`]: the pseudo-inverse and what the recursion learned on the way.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct Greville<const N: usize, const M: usize> {
    /// The Moore–Penrose pseudo-inverse A⁺ (N×M).
    pub pinv: SMatrix<f64, N, M>,
    /// The rank found: the number of columns taken as independent of the ones before them.
    pub rank: usize,
    /// Per column, `true` when it was taken to lie in the span of the columns before it.
    pub dependent: [bool; N],
}

/// The default relative tolerance of [`greville`] for an M×N matrix: `10⁴·max(M, N)·ε`
/// (≈ 3.3e-11 for the 15×8 H of series 2).
///
/// The computed residual `c_k` of a column that does lie in the span carries an error of order
/// `ε·κ(A_{k−1})·‖a_k‖`; the factor 10⁴ leaves room for a condition number of the columns kept
/// up to about 10⁴ before such a column would be mistaken for an independent one (which would
/// put a 1/‖c_k‖ ≈ 1/(ε‖A‖) entry into A⁺).
pub const fn default_tolerance<const M: usize, const N: usize>() -> f64 {
    let n = if M > N { M } else { N };
    1e4 * n as f64 * f64::EPSILON
}

/// Greville's pseudo-inverse of `a`; see [`greville`].
///
/// ```
/// use nalgebra::SMatrix;
/// use sins_core::lsq::{default_tolerance, greville_pinv};
/// let a = SMatrix::<f64, 3, 2>::new(1.0, 0.0, 0.0, 1.0, 0.0, 0.0);
/// let p = greville_pinv(&a, default_tolerance::<3, 2>()).unwrap();
/// assert_eq!(p, a.transpose());
/// ```
pub fn greville_pinv<const M: usize, const N: usize>(
    a: &SMatrix<f64, M, N>,
    tol: f64,
) -> Result<SMatrix<f64, N, M>, LsqError> {
    greville(a, tol).map(|g| g.pinv)
}

/// Greville's recursive pseudo-inverse of an M×N matrix, column by column, with the rank it
/// found.
///
/// Rank decision: column k is taken as dependent on columns 0..k when
/// `‖c_k‖ ≤ tol·‖A‖_F`, with `c_k` its component orthogonal to the previous columns and `‖A‖_F`
/// the Frobenius norm of the whole matrix. Comparing with the matrix scale rather than with
/// `‖a_k‖` means a column that is tiny compared with the others (e.g. a scale-factor column
/// `g·Ĉ_i(1,2)` that is zero up to rounding) is treated as zero instead of being inverted into
/// 1/ε-sized entries; a column that is legitimately small but independent (the
/// `−Ω cos φ Ĉ_i(:,3)` column of eq. 7, ~10⁻⁵ of the bias columns) is kept as long as
/// `tol` is below its relative size. `tol` is relative; [`default_tolerance`] is the default.
/// The residual is re-orthogonalised once ("twice is enough") to keep `c_k` accurate.
///
/// Errors: [`LsqError::NonFinite`] for NaN/∞ entries, [`LsqError::InvalidConfig`] when `tol` is
/// negative or not finite. No allocation; O(M·N²) operations.
pub fn greville<const M: usize, const N: usize>(
    a: &SMatrix<f64, M, N>,
    tol: f64,
) -> Result<Greville<N, M>, LsqError> {
    if !(tol.is_finite() && tol >= 0.0) {
        return Err(LsqError::InvalidConfig {
            what: "greville tol",
            value: tol,
        });
    }
    if let Some(idx) = a.iter().position(|x| !x.is_finite()) {
        return Err(LsqError::NonFinite {
            what: "matrix",
            row: idx % M,
        });
    }
    let mut dependent = [true; N];
    let scale = a.amax();
    if scale == 0.0 {
        return Ok(Greville {
            pinv: SMatrix::zeros(),
            rank: 0,
            dependent,
        });
    }
    // pinv(A) = pinv(A/s)/s; the scaled matrix has entries ≤ 1, so no norm overflows.
    let a = a.unscale(scale);
    let threshold = tol * math::sqrt(a.iter().map(|x| x * x).sum::<f64>());

    // Rows k.. of `p` stay zero until column k is processed, so p·a_k is A_{k−1}⁺ a_k and
    // A·d equals A_{k−1} d (d has no entries past k−1).
    let mut p = SMatrix::<f64, N, M>::zeros();
    let mut rank = 0;
    for (k, dependent_k) in dependent.iter_mut().enumerate() {
        let ak: SVector<f64, M> = a.column(k).into_owned();
        let mut d: SVector<f64, N> = p * ak;
        let mut c = ak - a * d;
        let d2: SVector<f64, N> = p * c;
        c -= a * d2;
        d += d2;
        let c_norm2 = c.dot(&c);

        let b: SVector<f64, M> = if math::sqrt(c_norm2) > threshold {
            *dependent_k = false;
            rank += 1;
            c / c_norm2
        } else {
            p.tr_mul(&d) / (1.0 + d.dot(&d))
        };
        p.ger(-1.0, &d, &b, 1.0);
        p.set_row(k, &b.transpose());
    }
    Ok(Greville {
        pinv: p.unscale(scale),
        rank,
        dependent,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn full_rank_square_is_inverse() {
        let a = SMatrix::<f64, 3, 3>::new(4.0, 1.0, 0.0, 1.0, 3.0, 1.0, 0.0, 1.0, 2.0);
        let g = greville(&a, default_tolerance::<3, 3>()).unwrap();
        assert_eq!(g.rank, 3);
        assert!((g.pinv * a - SMatrix::<f64, 3, 3>::identity()).amax() < 1e-14);
    }

    #[test]
    fn duplicate_and_zero_columns() {
        // Columns: c, c, 0.
        let a = SMatrix::<f64, 3, 3>::new(1.0, 1.0, 0.0, 2.0, 2.0, 0.0, 3.0, 3.0, 0.0);
        let g = greville(&a, default_tolerance::<3, 3>()).unwrap();
        assert_eq!(g.rank, 1);
        assert_eq!(g.dependent, [false, true, true]);
        // A⁺ = [c/(2‖c‖²); c/(2‖c‖²); 0].
        for j in 0..3 {
            let cj = a[(j, 0)] / 28.0;
            assert!((g.pinv[(0, j)] - cj).abs() < 1e-15);
            assert!((g.pinv[(1, j)] - cj).abs() < 1e-15);
            assert_eq!(g.pinv[(2, j)], 0.0);
        }
    }

    #[test]
    fn rounding_level_column_is_zero() {
        let mut a = SMatrix::<f64, 4, 2>::new(1.0, 0.0, 2.0, 0.0, 3.0, 0.0, 4.0, 0.0);
        a[(2, 1)] = 1e-17;
        let g = greville(&a, default_tolerance::<4, 2>()).unwrap();
        assert_eq!(g.rank, 1);
        assert!(g.pinv.amax() < 1.0);
    }

    #[test]
    fn bad_input() {
        let mut a = SMatrix::<f64, 2, 2>::identity();
        assert!(matches!(
            greville(&a, -1.0),
            Err(LsqError::InvalidConfig { .. })
        ));
        a[(1, 0)] = f64::INFINITY;
        assert_eq!(
            greville(&a, 1e-10),
            Err(LsqError::NonFinite {
                what: "matrix",
                row: 1
            })
        );
    }
}
