//! One-sided Jacobi (Hestenes) SVD of fixed-size matrices, without allocation.
//!
//! Jacobi is slower than bidiagonalisation for big matrices but for the 15×8 and 8×8 matrices
//! of the calibration it is fast, simple, and accurate to high relative precision in the small
//! singular values, which is what the rank decision rests on. It also keeps the generic bounds of
//! nalgebra's own SVD (`DimMin`, `DimSub`) out of this module's signatures.

use nalgebra::{SMatrix, SVector};

use super::LsqError;
use crate::math;

/// Sweeps after which the iteration is declared not to converge; 6–10 are typical.
const MAX_SWEEPS: usize = 60;

/// A thin singular value decomposition `A = U diag(σ) Vᵀ` of an M×N matrix.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct Svd<const M: usize, const N: usize> {
    /// Left singular vectors (M×N); the column of a zero singular value is zero.
    pub u: SMatrix<f64, M, N>,
    /// Singular values σ₁ ≥ … ≥ σ_N ≥ 0 (when M < N the last N − M are zero).
    pub singular_values: SVector<f64, N>,
    /// Right singular vectors (N×N, orthogonal), each column signed so that its
    /// largest-magnitude entry is positive.
    pub v: SMatrix<f64, N, N>,
}

impl<const M: usize, const N: usize> Svd<M, N> {
    /// The number of singular values above `rtol·σ₁`.
    pub fn rank(&self, rtol: f64) -> usize {
        let s = &self.singular_values;
        let s_max = if N > 0 { s[0] } else { 0.0 };
        s.iter()
            .filter(|&&sj| sj > 0.0 && sj > rtol * s_max)
            .count()
    }

    /// The pseudo-inverse `V diag(1/σ) Uᵀ` over the singular values above `rtol·σ₁`.
    pub fn pseudo_inverse(&self, rtol: f64) -> SMatrix<f64, N, M> {
        let mut p = SMatrix::<f64, N, M>::zeros();
        for j in 0..self.rank(rtol) {
            p.ger(
                1.0 / self.singular_values[j],
                &self.v.column(j),
                &self.u.column(j),
                1.0,
            );
        }
        p
    }
}

/// The SVD of `a` by one-sided Jacobi rotations.
///
/// Errors: [`LsqError::NonFinite`] for NaN/∞ in `a`, [`LsqError::NoConvergence`] (not expected
/// for finite input).
pub fn svd<const M: usize, const N: usize>(a: &SMatrix<f64, M, N>) -> Result<Svd<M, N>, LsqError> {
    let (mut u, singular_values, v) = jacobi(a)?;
    for j in 0..N {
        let s = singular_values[j];
        if s > 0.0 {
            u.column_mut(j).unscale_mut(s);
        } else {
            u.column_mut(j).fill(0.0);
        }
    }
    Ok(Svd {
        u,
        singular_values,
        v,
    })
}

/// `(W, σ, V)` of [`jacobi`].
pub(crate) type JacobiParts<const M: usize, const N: usize> =
    (SMatrix<f64, M, N>, SVector<f64, N>, SMatrix<f64, N, N>);

/// Hestenes' iteration: rotates the columns of `a` pairwise until they are orthogonal,
/// `a V = W`. Returns `(W, σ, V)` with `σ_j = ‖w_j‖`, sorted descending, so `W = U diag(σ)`.
pub(crate) fn jacobi<const M: usize, const N: usize>(
    a: &SMatrix<f64, M, N>,
) -> Result<JacobiParts<M, N>, LsqError> {
    if let Some(idx) = a.iter().position(|x| !x.is_finite()) {
        // Column-major storage: element idx is in row idx % M.
        return Err(LsqError::NonFinite {
            what: "matrix",
            row: idx % M,
        });
    }
    let mut v = SMatrix::<f64, N, N>::identity();
    // Scaling by the largest entry keeps the squared norms clear of overflow and underflow.
    let scale = a.amax();
    if scale == 0.0 {
        return Ok((SMatrix::zeros(), SVector::zeros(), v));
    }
    let mut w = a.unscale(scale);
    // Orthogonality is declared when |w_pᵀw_q| ≤ √M·ε·‖w_p‖‖w_q‖ (rounding level of a dot
    // product of length M).
    let tol = math::sqrt(M as f64) * f64::EPSILON;
    // Columns shorter than M·N·ε·‖A‖_F are rounding noise (the backward error of the rotations):
    // they are not rotated, else the N − M noise columns of a wide matrix, which cannot all be
    // orthogonal in M dimensions, would keep the iteration going for ever.
    let frob2: f64 = w.iter().map(|x| x * x).sum();
    let negligible = {
        let e = (M * N) as f64 * f64::EPSILON;
        e * e * frob2
    };

    let mut converged = false;
    let mut norms = SVector::<f64, N>::zeros();
    for _ in 0..MAX_SWEEPS {
        let mut rotated = false;
        // Column norms are recomputed once a sweep and updated exactly after each rotation
        // (α' = α − tγ, β' = β + tγ), which saves two of the three dot products of a pair.
        for j in 0..N {
            let c = &w.as_slice()[j * M..(j + 1) * M];
            norms[j] = dot(c, c);
        }
        for p in 0..N {
            for q in p + 1..N {
                let (alpha, beta) = (norms[p], norms[q]);
                let ws = w.as_slice();
                let gamma = dot(&ws[p * M..(p + 1) * M], &ws[q * M..(q + 1) * M]);
                if gamma == 0.0
                    || alpha <= negligible
                    || beta <= negligible
                    || gamma.abs() <= tol * math::sqrt(alpha) * math::sqrt(beta)
                {
                    continue;
                }
                rotated = true;
                let zeta = (beta - alpha) / (2.0 * gamma);
                // √(1 + ζ²) without `hypot` (a slow libm call at this rate): ζ² only
                // overflows past 1e154, where √(1 + ζ²) = |ζ| to the last bit; |t| ≤ 1.
                let az = zeta.abs();
                let root = if az < 1e150 {
                    math::sqrt(1.0 + az * az)
                } else {
                    az
                };
                let t = zeta.signum() / (az + root);
                let c = 1.0 / math::sqrt(1.0 + t * t);
                let s = c * t;
                rotate_columns(&mut w, M, p, q, c, s);
                rotate_columns(&mut v, N, p, q, c, s);
                norms[p] = alpha - t * gamma;
                norms[q] = beta + t * gamma;
            }
        }
        if !rotated {
            converged = true;
            break;
        }
    }
    if !converged {
        return Err(LsqError::NoConvergence { what: "Jacobi SVD" });
    }

    let mut sigma = SVector::<f64, N>::from_fn(|j, _| {
        let c = w.column(j);
        math::sqrt(c.dot(&c))
    });
    // Selection sort, descending: N is small.
    for j in 0..N {
        let mut best = j;
        for k in j + 1..N {
            if sigma[k] > sigma[best] {
                best = k;
            }
        }
        if best != j {
            sigma.swap_rows(j, best);
            w.swap_columns(j, best);
            v.swap_columns(j, best);
        }
    }
    // Deterministic signs: largest-magnitude entry of each v_j positive.
    for j in 0..N {
        let mut imax = 0;
        for i in 1..N {
            if v[(i, j)].abs() > v[(imax, j)].abs() {
                imax = i;
            }
        }
        if v[(imax, j)] < 0.0 {
            v.column_mut(j).neg_mut();
            w.column_mut(j).neg_mut();
        }
    }
    Ok((w * scale, sigma * scale, v))
}

/// `Σ x_i y_i` in four interleaved partial sums (a single running sum is bound by the latency
/// of the additions).
///
/// Not [`super::cholesky::dot`]: that one adds the tail's products to the sum one by one, this
/// one sums the tail first and adds it last. The rotations' results depend on the order, and
/// the `Consistent` model's figures (the main job's printed numbers) are those of this order.
#[inline]
fn dot(x: &[f64], y: &[f64]) -> f64 {
    let mut s = [0.0f64; 4];
    let (xc, yc) = (x.chunks_exact(4), y.chunks_exact(4));
    let tail: f64 = xc
        .remainder()
        .iter()
        .zip(yc.remainder())
        .map(|(a, b)| a * b)
        .sum();
    for (a, b) in xc.zip(yc) {
        for l in 0..4 {
            s[l] += a[l] * b[l];
        }
    }
    (s[0] + s[1]) + (s[2] + s[3]) + tail
}

/// Rotates columns p < q of the first `rows` rows of `m`.
fn rotate_columns<const R: usize, const C: usize>(
    m: &mut SMatrix<f64, R, C>,
    rows: usize,
    p: usize,
    q: usize,
    c: f64,
    s: f64,
) {
    debug_assert!(p < q);
    let (lo, hi) = m.as_mut_slice().split_at_mut(q * R);
    let (cp, cq) = (&mut lo[p * R..p * R + rows], &mut hi[..rows]);
    for (x, y) in cp.iter_mut().zip(cq.iter_mut()) {
        let (a, b) = (*x, *y);
        *x = c * a - s * b;
        *y = s * a + c * b;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reconstructs_and_orders() {
        let a = SMatrix::<f64, 4, 3>::from_row_slice(&[
            1.0, 2.0, 3.0, //
            4.0, 5.0, 6.0, //
            7.0, 8.0, 10.0, //
            -1.0, 0.5, 2.0,
        ]);
        let d = svd(&a).unwrap();
        let rec = d.u * SMatrix::<f64, 3, 3>::from_diagonal(&d.singular_values) * d.v.transpose();
        assert!((rec - a).amax() < 1e-13);
        assert!(d.singular_values[0] >= d.singular_values[1]);
        assert!(d.singular_values[1] >= d.singular_values[2]);
        assert!((d.v.transpose() * d.v - SMatrix::<f64, 3, 3>::identity()).amax() < 1e-14);
        assert!((d.u.transpose() * d.u - SMatrix::<f64, 3, 3>::identity()).amax() < 1e-14);
    }

    #[test]
    fn wide_and_zero() {
        let a = SMatrix::<f64, 2, 3>::new(1.0, 2.0, 3.0, 2.0, 4.0, 6.0);
        let d = svd(&a).unwrap();
        assert_eq!(d.rank(1e-12), 1);
        assert!(d.singular_values[2] == 0.0 || d.singular_values[2] < 1e-15);
        let z = svd(&SMatrix::<f64, 3, 2>::zeros()).unwrap();
        assert_eq!(z.rank(0.0), 0);
        assert_eq!(z.pseudo_inverse(0.0), SMatrix::<f64, 2, 3>::zeros());
    }

    #[test]
    fn rejects_nan() {
        let mut a = SMatrix::<f64, 3, 2>::zeros();
        a[(2, 1)] = f64::NAN;
        assert_eq!(
            svd(&a),
            Err(LsqError::NonFinite {
                what: "matrix",
                row: 2
            })
        );
    }
}
