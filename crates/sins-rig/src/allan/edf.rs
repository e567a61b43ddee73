//! Equivalent degrees of freedom of the overlapping Allan variance and its χ² confidence
//! interval.
//!
//! The EDF used is Greenhall's (C. A. Greenhall, W. J. Riley, "Uncertainty of stability
//! variances based on finite differences", PTTI 2003; the algorithm NIST's Stable32 and
//! AllanTools' `edf_greenhall` implement) for the overlapping, unmodified Allan variance
//! (d = 2, F = m, S = m), for the power-law noise type α of the rate's spectrum
//! `S_y(f) ∝ f^α` that dominates at the cluster time: α = +2 white phase (angle or velocity
//! quantization), 0 white rate (angle/velocity random walk), −1 flicker rate (bias
//! instability), −2 random-walk rate (rate random walk). The simple formulas of NIST SP 1065
//! Table 5 ([`edf_simple`]) are the fallback where Greenhall's algorithm has no case (α = 2
//! with fewer than three non-overlapped clusters).

use super::chi2::chi2_quantile;

/// The coverage of a one-sigma interval of a normal law, erf(1/√2).
pub const ONE_SIGMA_CI: f64 = 0.682_689_492_137_085_9;

/// Greenhall's `sw(t)` (eq. 7 of the paper), the generalised autocovariance of the phase for
/// noise type α.
fn sw(t: f64, alpha: i32) -> f64 {
    let lnt = |t: f64| if t == 0.0 { 0.0 } else { t.abs().ln() };
    match alpha {
        2 => -t.abs(),
        1 => t * t * lnt(t),
        0 => t.abs().powi(3),
        -1 => t.powi(4) * lnt(t),
        -2 => t.abs().powi(5),
        -3 => t.powi(6) * lnt(t),
        _ => t.abs().powi(7),
    }
}

/// `sx(t)` (eq. 8): the phase filtered by the cluster average, F = ∞ the unfiltered limit.
fn sx(t: f64, f: f64, alpha: i32) -> f64 {
    if f.is_infinite() {
        return sw(t, alpha + 2);
    }
    f * f * (2.0 * sw(t, alpha) - sw(t - 1.0 / f, alpha) - sw(t + 1.0 / f, alpha))
}

/// `sz(t)` (eq. 9) for the second difference (d = 2).
fn sz(t: f64, f: f64, alpha: i32) -> f64 {
    6.0 * sx(t, f, alpha) - 4.0 * sx(t - 1.0, f, alpha) - 4.0 * sx(t + 1.0, f, alpha)
        + sx(t - 2.0, f, alpha)
        + sx(t + 2.0, f, alpha)
}

/// The basic sum (eq. 10).
fn basic_sum(j: f64, m: f64, s: f64, f: f64, alpha: i32) -> f64 {
    let mut sum = sz(0.0, f, alpha).powi(2) + (1.0 - j / m) * sz(j / s, f, alpha).powi(2);
    let mut i = 1.0;
    while i < j {
        sum += 2.0 * (1.0 - i / m) * sz(i / s, f, alpha).powi(2);
        i += 1.0;
    }
    sum
}

/// Greenhall's Table 2 (d = 2 column): `(a0, a1)` of `1/edf ≈ (a0 − a1/r)/r`.
fn table2(alpha: i32) -> (f64, f64) {
    match alpha {
        2 => (35.0 / 18.0, 1.0),
        1 => (790.0, 410.0),
        0 => (2.0 / 3.0, 1.0 / 3.0),
        -1 => (0.852, 0.375),
        _ => (1.079, 0.368),
    }
}

/// The equivalent degrees of freedom of the overlapping Allan variance at cluster size `m`
/// from `n` phase points, for the power-law noise α ∈ {2, 1, 0, −1, −2} (clamped to that
/// range): Greenhall's algorithm (module docs) with J_max = 100, the cases of the paper for
/// unmodified variances (2: α ≤ 0, 3: α = 1, 4: α = 2). Needs `n ≥ 2m + 2`; NaN below.
pub fn edf_greenhall(alpha: i32, m: u64, n: u64) -> f64 {
    let alpha = alpha.clamp(-2, 2);
    if n < 2 * m + 2 || m == 0 {
        return f64::NAN;
    }
    const D: f64 = 2.0;
    const J_MAX: f64 = 100.0;
    let (mf, nf) = (m as f64, n as f64);
    let (f, s) = (mf, mf);
    let l = mf / f + mf * D;
    let big_m = 1.0 + (s * (nf - l) / mf).floor();
    let j = big_m.min((D + 1.0) * s);
    let r = big_m / s;
    let inv = match alpha {
        a if a <= 0 => {
            if j <= J_MAX {
                let mp = if mf * (D + 1.0) <= J_MAX {
                    mf
                } else {
                    f64::INFINITY
                };
                basic_sum(j, big_m, s, mp, a) / (sz(0.0, mp, a).powi(2) * big_m)
            } else if r > D + 1.0 {
                let (a0, a1) = table2(a);
                (a0 - a1 / r) / r
            } else {
                let mp = J_MAX / r;
                basic_sum(J_MAX, J_MAX, mp, f64::INFINITY, a)
                    / (sz(0.0, f64::INFINITY, a).powi(2) * J_MAX)
            }
        }
        1 => {
            // Table 3 (d = 2): sz(0) ≈ b0 + b1 ln m for large m.
            let (b0, b1) = (15.23, 12.0);
            if j <= J_MAX {
                basic_sum(j, big_m, s, mf, 1) / (sz(0.0, mf, 1).powi(2) * big_m)
            } else if r > D + 1.0 {
                let (a0, a1) = table2(1);
                (a0 - a1 / r) / ((b0 + b1 * mf.ln()).powi(2) * r)
            } else {
                let mp = J_MAX / r;
                basic_sum(J_MAX, J_MAX, mp, mp, 1) / ((b0 + b1 * mf.ln()).powi(2) * J_MAX)
            }
        }
        _ => {
            if r.ceil() <= D {
                return edf_simple(n, m, 2);
            }
            // C(8, 4)/C(4, 2)² = 70/36, a1 = d/2.
            (70.0 / 36.0 - (D / 2.0) / r) / big_m
        }
    };
    1.0 / inv
}

/// The simple EDF formulas of NIST SP 1065 Table 5 (after Howe, Allan & Barnes) for the
/// overlapping Allan variance at cluster size `m` from `n` phase points, noise type α ∈
/// {2, 1, 0, −1, −2}; any other α gives `n − 1` (uncorrelated samples), as AllanTools'
/// `edf_simple`.
pub fn edf_simple(n: u64, m: u64, alpha: i32) -> f64 {
    let (n, m) = (n as f64, m as f64);
    match alpha {
        2 => (n + 1.0) * (n - 2.0 * m) / (2.0 * (n - m)),
        0 => {
            (3.0 * (n - 1.0) / (2.0 * m) - 2.0 * (n - 2.0) / n) * (4.0 * m * m)
                / (4.0 * m * m + 5.0)
        }
        1 => {
            let a = (n - 1.0) / (2.0 * m);
            let b = (2.0 * m + 1.0) * (n - 1.0) / 4.0;
            (a.ln() * b.ln()).sqrt().exp()
        }
        -1 => {
            if m == 1.0 {
                2.0 * (n - 2.0) / (2.3 * n - 4.9)
            } else {
                5.0 * n * n / (4.0 * m * (n + 3.0 * m))
            }
        }
        -2 => {
            let a = (n - 2.0) / (m * (n - 3.0).powi(2));
            a * ((n - 1.0).powi(2) - 3.0 * m * (n - 1.0) + 4.0 * m * m)
        }
        _ => n - 1.0,
    }
}

/// The confidence interval `(lo, hi)` of a deviation `dev` estimated with `edf` degrees of
/// freedom at coverage `ci` (e.g. [`ONE_SIGMA_CI`]): `σ² edf / χ²_{(1±ci)/2}(edf)`, NIST
/// SP 1065 eq. 45 (AllanTools' `confidence_interval`).
pub fn confidence_interval(dev: f64, edf: f64, ci: f64) -> (f64, f64) {
    let lo_p = ci.min(1.0 - ci).abs() / 2.0;
    let hi_p = 1.0 - lo_p;
    let var = dev * dev;
    let lo = (edf * var / chi2_quantile(hi_p, edf)).sqrt();
    let hi = (edf * var / chi2_quantile(lo_p, edf)).sqrt();
    (lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Values of AllanTools 2024.06 `edf_greenhall(alpha, 2, m, N, overlapping=True,
    /// modified=False)` (each case of the algorithm) and of `edf_simple`.
    #[test]
    fn edf_matches_reference_values() {
        let cases: [(i32, u64, u64, f64); 38] = [
            (2, 1, 1001, 514.0360545969612),
            (2, 4, 1001, 511.745869734452),
            (2, 20, 1001, 499.5755972952666),
            (2, 40, 100001, 51398.524627521976),
            (2, 300, 100001, 51199.98457466026),
            (2, 16384, 65537, 22685.991126791807),
            (1, 1, 1001, 635.4659059507518),
            (1, 4, 1001, 388.8919934830313),
            (1, 20, 1001, 167.1982351084006),
            (1, 40, 100001, 11195.50127972335),
            (1, 300, 1001, 19.314998037067394),
            (1, 300, 100001, 2941.1602165091363),
            (1, 2000, 5000, 15.658903304190092),
            (1, 16384, 65537, 60.195390659739424),
            (0, 1, 1001, 782.0302990727438),
            (0, 4, 1001, 306.09156823429913),
            (0, 20, 1001, 69.44700023258297),
            (0, 40, 100001, 3747.7876501486476),
            (0, 300, 1001, 3.1567167899731023),
            (0, 300, 100001, 497.7561334898389),
            (0, 2000, 5000, 1.684095298742719),
            (0, 16384, 65537, 3.9976875107719922),
            (-1, 1, 1001, 895.2473612695801),
            (-1, 4, 1001, 282.35770397054387),
            (-1, 20, 1001, 56.750109868404984),
            (-1, 40, 100001, 2932.4709136262763),
            (-1, 300, 1001, 2.2459540858450913),
            (-1, 300, 100001, 389.4100856379431),
            (-1, 2000, 5000, 1.2532335748492327),
            (-1, 16384, 65537, 2.998773709773526),
            (-2, 1, 1001, 762.2904904738508),
            (-2, 4, 1001, 227.092409332942),
            (-2, 20, 1001, 44.83868450795044),
            (-2, 40, 100001, 2315.4458786884115),
            (-2, 300, 1001, 1.6636560264793603),
            (-2, 300, 100001, 307.3939523853226),
            (-2, 2000, 5000, 1.1109892261932774),
            (-2, 16384, 65537, 2.235499826832762),
        ];
        for (alpha, m, n, want) in cases {
            let e = edf_greenhall(alpha, m, n);
            assert!(
                (e / want - 1.0).abs() < 1e-9,
                "α {alpha} m {m} N {n}: {e} vs {want}"
            );
        }
    }

    /// For white rate noise Greenhall's EDF and the simple formula (an approximation: 15 %
    /// below at m = 1, 12 % above at m = 4) agree within 5 % from m = 64 on, and the EDF falls
    /// as m grows.
    #[test]
    fn edf_white_agrees_with_simple_formula() {
        let n = 100_001;
        let mut last = f64::INFINITY;
        for m in [1u64, 2, 4, 16, 64, 256, 1024, 8192] {
            let g = edf_greenhall(0, m, n);
            let s = edf_simple(n, m, 0);
            if m >= 64 {
                assert!((g / s - 1.0).abs() < 0.05, "m {m}: {g} vs {s}");
            }
            assert!(g < last);
            last = g;
        }
        assert!(edf_greenhall(0, 10, 20).is_nan());
    }
}
