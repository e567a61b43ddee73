//! Cluster times: the log-spaced sequences of cluster sizes `m` (τ = m·τ₀) that AllanTools and
//! Stable32 offer, and the rule that puts a large `m` on a decimated phase series.

use serde::{Deserialize, Serialize};

/// Which cluster sizes `m` (τ = m·τ₀, τ₀ the sample interval) to evaluate. Every sequence
/// runs until the record is too short: a cluster size is evaluated when the record holds at
/// least `2m + 2` phase points (two terms of the overlapping sum, as AllanTools keeps them).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum TauSpec {
    /// `m = 1, 2, 4, 8, …` (AllanTools `taus="octave"`, its default).
    #[default]
    Octave,
    /// `m = 1, 2, 4, 10, 20, 40, 100, …` (AllanTools `taus="decade"`, Stable32's spacing).
    Decade,
    /// `m = round(10^(j/n))` for j = 0, 1, 2, …, duplicates removed: about `n` points per
    /// decade (like AllanTools' `tau_reduction` of an `"all"` list).
    PerDecade(u32),
    /// Every `m = 1, 2, 3, …` (AllanTools `taus="all"`). The cost is O(N·M): for short
    /// records and tests.
    All,
    /// The given cluster times \[s\], each rounded to the nearest whole number of samples (as
    /// AllanTools does); the ones the record is too short for are listed in
    /// [`super::AllanCurves::omitted_tau_s`].
    Taus(Vec<f64>),
}

impl TauSpec {
    /// The first requested cluster size greater than `after` (0 for the first of all), or
    /// `None` when the sequence has ended. `dt_s` converts explicit taus to sizes.
    pub(crate) fn next_m(&self, after: u64, dt_s: f64) -> Option<u64> {
        match self {
            TauSpec::Octave => Some(if after == 0 {
                1
            } else {
                after.checked_next_power_of_two().map(|p| {
                    if p == after {
                        p.saturating_mul(2)
                    } else {
                        p
                    }
                })?
            }),
            TauSpec::Decade => {
                let mut decade = 1u64;
                loop {
                    for f in [1u64, 2, 4] {
                        let m = f.checked_mul(decade)?;
                        if m > after {
                            return Some(m);
                        }
                    }
                    decade = decade.checked_mul(10)?;
                }
            }
            TauSpec::PerDecade(n) => {
                let n = f64::from((*n).max(1));
                // The smallest j with round(10^(j/n)) > after.
                let mut j = if after == 0 {
                    0.0
                } else {
                    ((after as f64).log10() * n).floor().max(0.0)
                };
                loop {
                    let m = 10f64.powf(j / n).round();
                    if m >= 1.8e19 {
                        return None;
                    }
                    if m as u64 > after {
                        return Some(m as u64);
                    }
                    j += 1.0;
                }
            }
            TauSpec::All => after.checked_add(1),
            TauSpec::Taus(taus) => taus
                .iter()
                .filter_map(|t| m_of_tau(*t, dt_s))
                .filter(|m| *m > after)
                .min(),
        }
    }
}

/// A cluster time as a whole number of samples (≥ 1), `None` for a non-finite or
/// non-positive one or one that rounds to 0.
pub(crate) fn m_of_tau(tau_s: f64, dt_s: f64) -> Option<u64> {
    let m = (tau_s / dt_s).round();
    (1.0..1.8e19).contains(&m).then_some(m as u64)
}

/// Where a requested cluster size `m` is evaluated when clusters beyond `cap` samples are
/// decimated: `(level, m_used)`, the phase series decimated by `d = 2^level` and the size
/// actually evaluated, `m` rounded to the nearest multiple of `d` (exact for `m ≤ cap`, and
/// for octave sizes at every level). `m_used / d ≤ cap`.
pub(crate) fn placement(m: u64, cap: u64) -> (u32, u64) {
    if m <= cap {
        return (0, m);
    }
    let k_at = |level: u32| (m as f64 / (1u64 << level) as f64).round() as u64;
    let mut level = 0u32;
    while k_at(level) > cap {
        level += 1;
    }
    let d = 1u64 << level;
    let k = k_at(level).max(1);
    (level, k * d)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seq(spec: &TauSpec, n: usize) -> Vec<u64> {
        let mut out = vec![];
        let mut m = 0;
        while out.len() < n {
            match spec.next_m(m, 0.01) {
                Some(x) => {
                    out.push(x);
                    m = x;
                }
                None => break,
            }
        }
        out
    }

    #[test]
    fn sequences_follow_allantools() {
        assert_eq!(seq(&TauSpec::Octave, 6), [1, 2, 4, 8, 16, 32]);
        assert_eq!(seq(&TauSpec::Decade, 8), [1, 2, 4, 10, 20, 40, 100, 200]);
        assert_eq!(seq(&TauSpec::All, 4), [1, 2, 3, 4]);
        assert_eq!(
            seq(&TauSpec::PerDecade(5), 10),
            [1, 2, 3, 4, 6, 10, 16, 25, 40, 63]
        );
        let t = TauSpec::Taus(vec![0.1, 0.0149, 0.02, 0.004]);
        assert_eq!(seq(&t, 10), [1, 2, 10]);
    }

    #[test]
    fn placement_rounds_to_the_decimation_step() {
        assert_eq!(placement(1000, 1024), (0, 1000));
        assert_eq!(placement(1024, 1024), (0, 1024));
        assert_eq!(placement(2048, 1024), (1, 2048));
        assert_eq!(placement(1 << 20, 1024), (10, 1 << 20));
        // 4·10⁵ = 2⁷·3125: on level 9 (d = 512) as 781.25 → 781·512.
        let (l, m) = placement(400_000, 1024);
        assert_eq!(l, 9);
        assert_eq!(m, 781 * 512);
        assert!(m / (1 << l) <= 1024);
    }
}
