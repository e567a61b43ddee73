//! Allan deviation: the standard way to read white noise, bias instability and random walk off a
//! static record and to compare them with a datasheet.
//!
//! ```
//! use sins_rig::allan::overlapping_adev;
//! // A constant rate has zero Allan deviation.
//! let y = vec![0.5; 1000];
//! assert!(overlapping_adev(&y, 10) < 1e-15);
//! ```

/// The overlapping Allan deviation of the rate series `y` (equally spaced samples, each the mean
/// over one sample interval) at averaging time `m` samples. `NaN` if the record is shorter than
/// `2m + 1` samples or `m` is 0.
///
/// `σ²(m) = 1/(2 (N − 2m + 1)) Σ_i (ȳ_{i+m} − ȳ_i)²` over all overlapping pairs of adjacent
/// averages of `m` samples (NIST SP 1065, eq. 13).
pub fn overlapping_adev(y: &[f64], m: usize) -> f64 {
    let n = y.len();
    if m == 0 || n < 2 * m + 1 {
        return f64::NAN;
    }
    // Cumulative sums x_i = Σ_{j<i} y_j; pair i uses x_{i+2m} − 2x_{i+m} + x_i.
    let mut x = Vec::with_capacity(n + 1);
    let mut acc = 0.0;
    x.push(0.0);
    for v in y {
        acc += v;
        x.push(acc);
    }
    let terms = n + 1 - 2 * m;
    let mut s = 0.0;
    for i in 0..terms {
        let d = x[i + 2 * m] - 2.0 * x[i + m] + x[i];
        s += d * d;
    }
    (s / (2.0 * (m * m) as f64 * terms as f64)).sqrt()
}

/// The equivalent number of χ² degrees of freedom of [`overlapping_adev`] for white noise
/// (NIST SP 1065, Table 5, white FM): `(3(N−1)/(2m) − 2(N−2)/N) · 4m²/(4m² + 5)`. The relative
/// standard uncertainty of the deviation is about `1/√(2·edf)`.
pub fn edf_white(n: usize, m: usize) -> f64 {
    let (n, m) = (n as f64, m as f64);
    (3.0 * (n - 1.0) / (2.0 * m) - 2.0 * (n - 2.0) / n) * 4.0 * m * m / (4.0 * m * m + 5.0)
}
