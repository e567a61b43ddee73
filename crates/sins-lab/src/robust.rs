//! Robust averaging of the dwells (`sins calibrate --robust`): a sample whose increment is far
//! outside its dwell's scatter — a 10 ms glitch, a bit flip, a spike of the electronics — is
//! replaced by the dwell's median increment before the positions are averaged, and every
//! replacement is reported.
//!
//! One such sample moves a dwell's mean by its whole size divided by the dwell: a 10⁻³ rad
//! increment in a 60 s dwell is 1.7·10⁻⁵ rad/s, 3400 deg/h against a white-noise error of
//! 0.015 deg/h on a navigation-grade gyro, and the calibration follows it while its σ (from the
//! noise model) does not move. The mean of a dwell is not robust; its median increment is,
//! and so is a trimmed scatter.
//!
//! # The rule
//! Per dwell and channel (three gyro, three accelerometer increments), with `x̃` the median
//! increment and `s` the standard deviation of the increments within the 99th percentile of
//! `|x − x̃|` (the trimmed scatter, which one glitch does not inflate), a sample is an outlier
//! when `|x − x̃| > K·max(s, d₉₉/2.576, r)` with [`K_SIGMA`] = 8, `d₉₉` the 99th percentile itself and
//! `r` the smallest non-zero deviation (on quantized increments, where most samples differ by
//! 0 or 1 quantum, the trimmed σ can be near 0 while a legitimate increment is a quantum off:
//! the threshold is then 8 quanta). For Gaussian noise a false
//! rejection has a chance of 10⁻¹⁵ per sample. The samples between two static intervals that
//! are closer than [`MAX_GAP_S`] and turned by less than [`MAX_GAP_TURN_RAD`] (a glitch can split
//! one dwell in two for the static detector) are judged by the scatter of the interval before
//! them.
//!
//! # Examples
//!
//! ```
//! use nalgebra::Vector3;
//! use sins_core::sample::ImuSample;
//! use sins_lab::robust::reject_outliers;
//!
//! let mut samples: Vec<ImuSample> = (1..=1000)
//!     .map(|k| ImuSample {
//!         t_s: k as f64 * 0.01,
//!         dt_s: 0.01,
//!         dtheta_rad: Vector3::new(1e-7 * ((k * 7919) % 13) as f64, 0.0, 0.0),
//!         dv_m_s: Vector3::new(0.0, 0.0, 0.0981),
//!     })
//!     .collect();
//! samples[500].dtheta_rad.x += 1e-3;
//! let rejected = reject_outliers(&mut samples, &[(0.01, 10.0)]);
//! assert_eq!(rejected.len(), 1);
//! assert_eq!((rejected[0].index, rejected[0].channel), (500, "gyro x"));
//! assert!(samples[500].dtheta_rad.x < 2e-6);
//! ```

use serde::Serialize;
use sins_core::sample::ImuSample;

use crate::noise_from_record::interval_ranges;

/// How many (trimmed) standard deviations from the dwell's median increment make an outlier.
pub const K_SIGMA: f64 = 8.0;

/// The longest gap between two static intervals judged with the interval before it \[s\]: a
/// glitch the static detector saw as motion (it drops the blocks around it). A turn of the
/// table is told apart by its rotation ([`MAX_GAP_TURN_RAD`]).
pub const MAX_GAP_S: f64 = 5.0;

/// The largest rotation over such a gap \[rad\] (0.57°): more is a turn of the table, whose
/// samples are not the dwell's.
pub const MAX_GAP_TURN_RAD: f64 = 0.01;

/// The names of the six channels of a sample, gyros then accelerometers.
pub const CHANNELS: [&str; 6] = [
    "gyro x", "gyro y", "gyro z", "accel x", "accel y", "accel z",
];

/// A sample replaced by [`reject_outliers`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Rejected {
    /// Index of the sample in the record.
    pub index: usize,
    /// Its stamp \[s\].
    pub t_s: f64,
    /// The channel (`"gyro x"`, …, `"accel z"`).
    pub channel: &'static str,
    /// Its increment \[rad | m/s\].
    pub increment: f64,
    /// The dwell's median increment it was replaced with \[rad | m/s\].
    pub replaced_with: f64,
    /// |increment − median| in units of the dwell's (trimmed) scatter.
    pub sigmas: f64,
    /// The static interval (0-based, in the order of the record).
    pub interval: usize,
}

fn channel(s: &ImuSample, c: usize) -> f64 {
    if c < 3 {
        s.dtheta_rad[c]
    } else {
        s.dv_m_s[c - 3]
    }
}

fn set_channel(s: &mut ImuSample, c: usize, v: f64) {
    if c < 3 {
        s.dtheta_rad[c] = v;
    } else {
        s.dv_m_s[c - 3] = v;
    }
}

/// The median and the outlier scale `max(s, d₉₉/2.576)` of `x` (see the
/// [module docs](self#the-rule)); `None` for fewer than 8 values.
fn median_and_scale(x: &mut [f64]) -> Option<(f64, f64)> {
    if x.len() < 8 {
        return None;
    }
    x.sort_by(f64::total_cmp);
    let med = x[x.len() / 2];
    let mut d: Vec<f64> = x.iter().map(|v| (v - med).abs()).collect();
    d.sort_by(f64::total_cmp);
    let d99 = d[((d.len() - 1) as f64 * 0.99) as usize];
    let inner: Vec<f64> = x
        .iter()
        .copied()
        .filter(|v| (v - med).abs() <= d99)
        .collect();
    let n = inner.len() as f64;
    let mean = inner.iter().sum::<f64>() / n;
    let sd =
        (inner.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1.0).max(1.0)).sqrt();
    // Quantized increments mostly equal the median (a scale of 0): the data's resolution —
    // the smallest non-zero deviation, one quantum — is the floor, so a legitimate increment
    // a quantum off is never an outlier; a noise-free channel's floor is its rounding.
    let resolution = d.iter().copied().find(|v| *v > 0.0).unwrap_or(0.0);
    let floor = (med.abs() * 1e-9).max(resolution).max(f64::MIN_POSITIVE);
    Some((med, sd.max(d99 / 2.576).max(floor)))
}

/// Replaces every outlier increment inside the static `intervals` `(t_start_s, t_end_s)` (and
/// in the short gaps between them, see [`MAX_GAP_S`]) by its dwell's median increment (see
/// the [module docs](self)); returns what was replaced, in the order of the record.
pub fn reject_outliers(samples: &mut [ImuSample], intervals: &[(f64, f64)]) -> Vec<Rejected> {
    let ranges = interval_ranges(samples, intervals);
    let mut out = Vec::new();
    for (k, &(a, b)) in ranges.iter().enumerate() {
        // The gap after this interval, when the next one follows within MAX_GAP_S.
        let gap_end = match ranges.get(k + 1) {
            Some(&(na, _)) if na > b => {
                let gap_s = samples[na - 1].t_s - samples[b.saturating_sub(1).max(a)].t_s;
                let turned: nalgebra::Vector3<f64> =
                    samples[b..na].iter().map(|s| s.dtheta_rad).sum();
                if gap_s <= MAX_GAP_S && turned.norm() < MAX_GAP_TURN_RAD {
                    na
                } else {
                    b
                }
            }
            _ => b,
        };
        for c in 0..6 {
            let mut x: Vec<f64> = samples[a..b].iter().map(|s| channel(s, c)).collect();
            let Some((med, scale)) = median_and_scale(&mut x) else {
                continue;
            };
            for (i, s) in samples[a..gap_end].iter_mut().enumerate() {
                let v = channel(s, c);
                let z = (v - med).abs() / scale;
                if z > K_SIGMA {
                    out.push(Rejected {
                        index: a + i,
                        t_s: s.t_s,
                        channel: CHANNELS[c],
                        increment: v,
                        replaced_with: med,
                        sigmas: z,
                        interval: k,
                    });
                    set_channel(s, c, med);
                }
            }
        }
    }
    out.sort_by_key(|r| r.index);
    out
}
