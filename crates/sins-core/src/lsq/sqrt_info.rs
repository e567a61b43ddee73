//! Recursive square-root information accumulator: Givens-QR of observation rows as they come.
//!
//! The state is an upper-triangular R (K×K) and a rotated right-hand side z (K) with
//! `RᵀR = Σ w_i h_i h_iᵀ` and `Rᵀz = Σ w_i h_i y_i`, plus the part of the observations the
//! rotations push out of the range of R (the residual sum of squares). Each row is rotated into
//! R without ever forming the normal equations, so the condition number is not squared, and the
//! memory does not grow with the number of rows: a calibration series can feed its positions one
//! at a time (eq. 8, 14 in recursive form).

use nalgebra::{SMatrix, SVector};

use super::{check_row, finish, LsqConfig, LsqError, LsqSolution};
use crate::math;

/// Square-root information accumulator for K unknowns: upper-triangular R (K×K) and rotated
/// right-hand side z with `RᵀR = HᵀWH`, `Rᵀz = HᵀWy`, built by Givens rotations row by row;
/// memory independent of the number of rows.
///
/// ```
/// use nalgebra::{SMatrix, SVector};
/// use sins_core::lsq::{LsqConfig, SqrtInfoAccumulator};
/// // Fit y = 2 + 3t from two blocks of two rows.
/// let mut acc = SqrtInfoAccumulator::<2>::new();
/// for t0 in [0.0, 2.0] {
///     let h = SMatrix::<f64, 2, 2>::new(1.0, t0, 1.0, t0 + 1.0);
///     let y = SVector::<f64, 2>::new(2.0 + 3.0 * t0, 5.0 + 3.0 * t0);
///     acc.add_rows(&h, &y, None).unwrap();
/// }
/// let sol = acc.solve(&LsqConfig::default()).unwrap();
/// assert!((sol.x - SVector::<f64, 2>::new(2.0, 3.0)).amax() < 1e-12);
/// assert_eq!(sol.rows, 4);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SqrtInfoAccumulator<const K: usize> {
    r: SMatrix<f64, K, K>,
    z: SVector<f64, K>,
    rss: f64,
    rows: usize,
}

impl<const K: usize> Default for SqrtInfoAccumulator<K> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const K: usize> SqrtInfoAccumulator<K> {
    /// An accumulator with no information.
    pub fn new() -> Self {
        Self {
            r: SMatrix::zeros(),
            z: SVector::zeros(),
            rss: 0.0,
            rows: 0,
        }
    }

    /// Forgets everything.
    pub fn reset(&mut self) {
        *self = Self::new();
    }

    /// The upper-triangular square-root information factor R, `RᵀR = HᵀWH`.
    pub fn r(&self) -> &SMatrix<f64, K, K> {
        &self.r
    }

    /// The rotated right-hand side z, `Rᵀz = HᵀWy`.
    pub fn z(&self) -> &SVector<f64, K> {
        &self.z
    }

    /// The information matrix `HᵀWH = RᵀR`.
    pub fn information(&self) -> SMatrix<f64, K, K> {
        self.r.tr_mul(&self.r)
    }

    /// Weighted sum of squares of the observations outside the range of R so far (the residual
    /// when R has full rank; the solve adds what the minimum-norm solution leaves of z).
    pub fn rss_outside_range(&self) -> f64 {
        self.rss
    }

    /// Rows with a positive weight added so far.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Adds one observation `y ≈ hᵀx` with weight `w = 1/σ²` (≥ 0; zero ignores the row).
    ///
    /// Errors: [`LsqError::NonFinite`] (row 0), [`LsqError::NegativeWeight`]; the state is
    /// unchanged on error. No allocation.
    pub fn add_row(&mut self, h: &SVector<f64, K>, y: f64, weight: f64) -> Result<(), LsqError> {
        check_row(h.iter().copied(), y, weight, 0)?;
        self.rotate_in(h, y, weight);
        Ok(())
    }

    /// Adds a block of R observations `y ≈ H x`, with per-row weights `1/σ²` (`None` for unit
    /// weights, zero ignores a row).
    ///
    /// The whole block is checked before any row goes in: on error the state is unchanged and
    /// the error names the row of the block. No allocation.
    pub fn add_rows<const R: usize>(
        &mut self,
        h: &SMatrix<f64, R, K>,
        y: &SVector<f64, R>,
        weights: Option<&SVector<f64, R>>,
    ) -> Result<(), LsqError> {
        let w = |i: usize| weights.map_or(1.0, |w| w[i]);
        for i in 0..R {
            check_row(h.row(i).iter().copied(), y[i], w(i), i)?;
        }
        for i in 0..R {
            self.rotate_in(&h.row(i).transpose(), y[i], w(i));
        }
        Ok(())
    }

    /// Adds an independent Gaussian prior `x_i ~ N(mean_i, std_dev_i²)` as K pseudo-observations
    /// (they count in [`rows`](Self::rows) and in the residual). An infinite `std_dev_i` adds no
    /// information on parameter i.
    ///
    /// Errors: [`LsqError::NonFinite`] for a non-finite mean or a NaN standard deviation,
    /// [`LsqError::InvalidStdDev`] for one ≤ 0; the state is unchanged on error.
    pub fn add_prior(
        &mut self,
        mean: &SVector<f64, K>,
        std_dev: &SVector<f64, K>,
    ) -> Result<(), LsqError> {
        super::check_prior(mean.as_slice(), std_dev.as_slice())?;
        for i in 0..K {
            let w = 1.0 / (std_dev[i] * std_dev[i]);
            let mut e = SVector::<f64, K>::zeros();
            e[i] = 1.0;
            self.rotate_in(&e, mean[i], w);
        }
        Ok(())
    }

    /// Adds everything another accumulator holds, as if its rows had been added here.
    pub fn merge(&mut self, other: &Self) {
        let rows = self.rows;
        // Rotating other's (R, z) in adds the misfit between the two sets to `rss`.
        for i in 0..K {
            self.rotate_in(&other.r.row(i).transpose(), other.z[i], 1.0);
        }
        // The rows of R are not observations: count other's.
        self.rows = rows + other.rows;
        self.rss += other.rss;
    }

    /// Solves the accumulated problem with the rank-revealing SVD of R; see [`LsqSolution`].
    ///
    /// Errors: [`LsqError::NoObservations`] before the first row with a positive weight,
    /// [`LsqError::InvalidConfig`]. No allocation.
    pub fn solve(&self, cfg: &LsqConfig) -> Result<LsqSolution<K>, LsqError> {
        cfg.validate()?;
        if self.rows == 0 {
            return Err(LsqError::NoObservations);
        }
        finish(&self.r, &self.z, self.rss, self.rows, cfg)
    }

    /// The solution `x = R⁻¹ z` and its covariance `σ² R⁻¹R⁻ᵀ` by back substitution, for a
    /// regular R: every pivot finite and above `10⁻¹⁰·max|r_ii|` — `None` otherwise, and then
    /// the rank-revealing [`solve`](Self::solve) is the way. O(K³/3) instead of the SVD's
    /// sweeps; for a problem that is full rank by construction (the `Consistent` model with its
    /// null space pinned by pseudo-observations) it is the same least-squares solution.
    pub(crate) fn solve_regular(
        &self,
        noise_sigma: f64,
    ) -> Option<(SVector<f64, K>, SMatrix<f64, K, K>)> {
        let d_max = (0..K).map(|i| self.r[(i, i)].abs()).fold(0.0, f64::max);
        if !(d_max.is_finite() && d_max > 0.0)
            || (0..K).any(|i| !(self.r[(i, i)].abs() > 1e-10 * d_max))
        {
            return None;
        }
        // X = R⁻¹ (upper triangular), column by column: R X_j = e_j.
        let mut x_inv = SMatrix::<f64, K, K>::zeros();
        for j in 0..K {
            for i in (0..=j).rev() {
                let mut s = if i == j { 1.0 } else { 0.0 };
                for k in i + 1..=j {
                    s -= self.r[(i, k)] * x_inv[(k, j)];
                }
                x_inv[(i, j)] = s / self.r[(i, i)];
            }
        }
        let x = x_inv * self.z;
        let cov = (x_inv * x_inv.transpose()) * (noise_sigma * noise_sigma);
        (x.iter().chain(cov.iter()).all(|v| v.is_finite())).then_some((x, cov))
    }

    /// Rotates `√w·(hᵀ, y)` into `(R, z)` with Givens rotations, one per nonzero entry.
    fn rotate_in(&mut self, h: &SVector<f64, K>, y: f64, w: f64) {
        if w == 0.0 {
            return;
        }
        let sw = math::sqrt(w);
        let mut h = h * sw;
        let mut y = y * sw;
        for j in 0..K {
            let hj = h[j];
            if hj == 0.0 {
                continue;
            }
            let rjj = self.r[(j, j)];
            let rho = math::hypot_fast(rjj, hj);
            let (c, s) = (rjj / rho, hj / rho);
            self.r[(j, j)] = rho;
            h[j] = 0.0;
            for l in j + 1..K {
                let (a, b) = (self.r[(j, l)], h[l]);
                self.r[(j, l)] = c * a + s * b;
                h[l] = c * b - s * a;
            }
            let zj = self.z[j];
            self.z[j] = c * zj + s * y;
            y = c * y - s * zj;
        }
        self.rss += y * y;
        self.rows += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regular_solve_equals_the_svd_solve() {
        let mut acc = SqrtInfoAccumulator::<3>::new();
        let h = SMatrix::<f64, 4, 3>::new(
            1.0, 0.5, -0.2, 0.3, 2.0, 0.1, -1.0, 0.4, 3.0, 0.7, -0.6, 1.5,
        );
        let y = SVector::<f64, 4>::new(1.0, -2.0, 0.5, 3.0);
        acc.add_rows(&h, &y, None).unwrap();
        let (x, cov) = acc.solve_regular(0.5).unwrap();
        let svd = acc
            .solve(&LsqConfig::default().with_noise_sigma(0.5))
            .unwrap();
        assert!((x - svd.x).amax() < 1e-13);
        assert!((cov - svd.covariance).amax() < 1e-13);
        // A singular R (a parameter no row touches) is left to the SVD.
        let mut acc = SqrtInfoAccumulator::<2>::new();
        acc.add_row(&SVector::<f64, 2>::new(1.0, 0.0), 1.0, 1.0)
            .unwrap();
        assert_eq!(acc.solve_regular(1.0), None);
    }

    #[test]
    fn triangular_and_consistent() {
        let mut acc = SqrtInfoAccumulator::<3>::new();
        let h = SMatrix::<f64, 4, 3>::from_row_slice(&[
            1.0, 2.0, 0.5, //
            -1.0, 0.0, 3.0, //
            2.0, 1.0, 1.0, //
            0.0, 4.0, -2.0,
        ]);
        let y = SVector::<f64, 4>::new(1.0, 2.0, 3.0, 4.0);
        acc.add_rows(&h, &y, None).unwrap();
        for i in 0..3 {
            for j in 0..i {
                assert_eq!(acc.r()[(i, j)], 0.0);
            }
        }
        assert!((acc.information() - h.tr_mul(&h)).amax() < 1e-13);
        assert!((acc.r().tr_mul(acc.z()) - h.tr_mul(&y)).amax() < 1e-13);
    }

    #[test]
    fn merge_equals_sequential() {
        let h = SMatrix::<f64, 3, 2>::new(1.0, 0.0, 1.0, 1.0, 1.0, 2.0);
        let y = SVector::<f64, 3>::new(0.1, 1.2, 1.9);
        let mut a = SqrtInfoAccumulator::<2>::new();
        a.add_rows(&h, &y, None).unwrap();
        let mut b = SqrtInfoAccumulator::<2>::new();
        b.add_rows(&h, &y, None).unwrap();
        let mut both = a;
        both.add_rows(&h, &y, None).unwrap();
        a.merge(&b);
        assert_eq!(a.rows(), 6);
        let cfg = LsqConfig::default();
        let (sa, sb) = (a.solve(&cfg).unwrap(), both.solve(&cfg).unwrap());
        assert!((sa.x - sb.x).amax() < 1e-14);
        assert!((sa.rss - sb.rss).abs() < 1e-14);
    }

    #[test]
    fn prior_only() {
        let mut acc = SqrtInfoAccumulator::<2>::new();
        assert_eq!(
            acc.solve(&LsqConfig::default()),
            Err(LsqError::NoObservations)
        );
        let bad = acc.add_prior(&SVector::zeros(), &SVector::<f64, 2>::new(1.0, 0.0));
        assert_eq!(
            bad,
            Err(LsqError::InvalidStdDev {
                row: 1,
                std_dev: 0.0
            })
        );
        acc.add_prior(
            &SVector::<f64, 2>::new(1.0, 2.0),
            &SVector::<f64, 2>::new(0.5, f64::INFINITY),
        )
        .unwrap();
        let sol = acc.solve(&LsqConfig::default()).unwrap();
        assert_eq!(sol.rank, 1);
        assert!((sol.x[0] - 1.0).abs() < 1e-15 && sol.x[1] == 0.0);
        assert!((sol.std_dev[0] - 0.5).abs() < 1e-15);
        assert!(!sol.observable[1] && sol.std_dev[1].is_infinite());
    }
}
