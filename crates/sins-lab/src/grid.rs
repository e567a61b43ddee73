//! A standing record on one time grid, for the Allan deviation: the holes a driver left
//! (dropped messages) filled with samples whose rates are interpolated across the hole.
//!
//! The Allan deviation takes the phase (the summed increments) at a uniform step τ₀
//! (`sins_rig::allan`, as AllanTools and MATLAB's `allanvar` do) and refuses a record that is
//! not on one grid. A ROS 2 driver's log read leniently (`sins_log::RecordOptions::
//! strict_timing` off) keeps a dropped message as a hole between samples: the sample after it
//! starts later than the one before it ended. [`fill_holes`] puts each hole's missing samples
//! back, each with the rate interpolated linearly between the samples beside the hole, so the
//! phase at every real sample is what the sensor measured plus the interpolated angle of the
//! missing time. A few dropped samples in a long record then change the deviation by far less
//! than its own confidence interval; a long hole would not (the interpolation removes the
//! noise of the time it covers), so holes are bounded ([`FillLimits`]) and the result says how
//! much was filled.

use std::fmt;

use sins_core::error::Num;
use sins_core::sample::ImuSample;

use crate::gaps::GAP_TOLERANCE;

/// What [`fill_holes`] accepts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FillLimits {
    /// The longest hole filled \[s\]; `None`: [`crate::gaps::MAX_GAP_SAMPLES`] sample periods.
    pub max_hole_s: Option<f64>,
    /// The largest share of the span's samples that may be filled in (0.01: 1 %).
    pub max_filled_fraction: f64,
}

impl Default for FillLimits {
    fn default() -> Self {
        FillLimits {
            max_hole_s: None,
            max_filled_fraction: MAX_FILLED_FRACTION,
        }
    }
}

/// The default largest share of filled samples: 1 %.
pub const MAX_FILLED_FRACTION: f64 = 0.01;

/// How far a hole's length may be from a whole number of sample periods, in periods (host
/// stamps jitter by a few per cent; a hole of 1.5 periods is a clock that jumped).
pub const GRID_TOLERANCE: f64 = 0.25;

/// A hole filled.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hole {
    /// End of the sample before it \[s\].
    pub after_t_s: f64,
    /// Its length \[s\].
    pub length_s: f64,
    /// Samples put in.
    pub filled: usize,
}

/// The span on one grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Filled {
    /// The samples, every interval τ₀ (the first sample's), the holes filled.
    pub samples: Vec<ImuSample>,
    /// The holes filled, in order.
    pub holes: Vec<Hole>,
}

impl Filled {
    /// Samples put in, in all.
    pub fn filled(&self) -> usize {
        self.holes.iter().map(|h| h.filled).sum()
    }

    /// One warning for the report: how many holes, how many samples, what share; `None`
    /// without holes.
    pub fn warning(&self) -> Option<String> {
        let first = self.holes.first()?;
        let n = self.filled();
        Some(format!(
            "{} time gap{} (dropped samples; the first at t = {:.3} s, {} s long) filled with \
             {n} sample{} ({:.3} % of the span) whose rates are interpolated across each gap",
            self.holes.len(),
            if self.holes.len() == 1 { "" } else { "s" },
            Num(first.after_t_s),
            Num(first.length_s),
            if n == 1 { "" } else { "s" },
            Num(100.0 * n as f64 / self.samples.len().max(1) as f64)
        ))
    }
}

/// Why a span cannot be put on one grid.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum FillError {
    /// A hole longer than [`FillLimits::max_hole_s`].
    TooLong {
        /// The hole.
        hole: Hole,
        /// The limit \[s\].
        max_hole_s: f64,
        /// The longest span without such a hole: its start and end \[s, the record's clock\].
        longest_s: (f64, f64),
    },
    /// A hole that is not a whole number of sample periods, or a sample of another interval:
    /// the rate changed, or the stamps jumped.
    OffGrid {
        /// End of the sample where the grid breaks \[s\].
        t_s: f64,
        /// The step found \[s\].
        step_s: f64,
        /// The grid's period τ₀ \[s\].
        dt_s: f64,
    },
    /// More than [`FillLimits::max_filled_fraction`] of the span would be filled in.
    TooMuch {
        /// Samples that would be filled in.
        filled: usize,
        /// Samples of the span with them.
        total: usize,
        /// The limit.
        max_fraction: f64,
    },
}

impl fmt::Display for FillError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FillError::TooLong {
                hole,
                max_hole_s,
                longest_s: (a, b),
            } => write!(
                f,
                "a time gap of {} s after t = {:.3} s (dropped samples) is longer than the {} s \
                 the Allan deviation may fill in (--max-gap-s); analyse a span without it with \
                 --start/--end: the longest is {:.3} … {:.3} s",
                Num(hole.length_s),
                Num(hole.after_t_s),
                Num(*max_hole_s),
                Num(*a),
                Num(*b)
            ),
            FillError::OffGrid { t_s, step_s, dt_s } => write!(
                f,
                "at t = {:.3} s the samples leave the grid of {} s (a step of {} s: a rate change \
                 or jumping stamps); the Allan deviation needs one sample period: analyse the \
                 span before or after it with --start/--end",
                Num(*t_s),
                Num(*dt_s),
                Num(*step_s)
            ),
            FillError::TooMuch {
                filled,
                total,
                max_fraction,
            } => write!(
                f,
                "{filled} of the span's {total} samples are missing, more than the {} % the \
                 Allan deviation may fill in: analyse a span with fewer gaps",
                Num(100.0 * max_fraction)
            ),
        }
    }
}

impl std::error::Error for FillError {}

/// `samples` (in time order, read leniently) on the grid of the first sample's interval τ₀,
/// each hole filled by samples of τ₀ whose rates run linearly from the rate of the sample
/// before the hole to that of the sample after it. A step within [`GAP_TOLERANCE`] of τ₀ is
/// no hole (host-stamp jitter).
///
/// Errors: [`FillError::TooLong`] (naming the longest span without such a hole),
/// [`FillError::OffGrid`], [`FillError::TooMuch`].
pub fn fill_holes(samples: &[ImuSample], limits: &FillLimits) -> Result<Filled, FillError> {
    let Some(first) = samples.first() else {
        return Ok(Filled {
            samples: Vec::new(),
            holes: Vec::new(),
        });
    };
    let dt = first.dt_s;
    let max_hole_s = limits
        .max_hole_s
        .unwrap_or(crate::gaps::MAX_GAP_SAMPLES * dt);
    let mut holes = Vec::new();
    // Pass 1: the holes, checked, before anything is copied.
    for (k, pair) in samples.windows(2).enumerate() {
        let (a, b) = (&pair[0], &pair[1]);
        if (b.dt_s - dt).abs() > GAP_TOLERANCE * dt {
            return Err(FillError::OffGrid {
                t_s: b.t_s,
                step_s: b.dt_s,
                dt_s: dt,
            });
        }
        let hole_s = (b.t_s - b.dt_s) - a.t_s;
        if hole_s <= GAP_TOLERANCE * dt {
            continue;
        }
        let periods = hole_s / dt;
        let missing = periods.round();
        if (periods - missing).abs() > GRID_TOLERANCE {
            return Err(FillError::OffGrid {
                t_s: b.t_s,
                step_s: b.t_s - a.t_s,
                dt_s: dt,
            });
        }
        let hole = Hole {
            after_t_s: a.t_s,
            length_s: hole_s,
            filled: missing as usize,
        };
        if hole_s > max_hole_s {
            return Err(FillError::TooLong {
                hole,
                max_hole_s,
                longest_s: longest_without(samples, max_hole_s),
            });
        }
        holes.push((k, hole));
    }
    let filled: usize = holes.iter().map(|(_, h)| h.filled).sum();
    let total = samples.len() + filled;
    if filled as f64 > limits.max_filled_fraction * total as f64 {
        return Err(FillError::TooMuch {
            filled,
            total,
            max_fraction: limits.max_filled_fraction,
        });
    }
    // Pass 2: the samples with each hole's samples after the one before it.
    let mut out = Vec::with_capacity(total);
    let mut next = holes.iter().peekable();
    for (k, s) in samples.iter().enumerate() {
        out.push(*s);
        if let Some((_, hole)) = next.next_if(|(i, _)| *i == k) {
            let b = &samples[k + 1];
            let (w0, w1) = (s.rate_rad_s(), b.rate_rad_s());
            let (f0, f1) = (s.specific_force_m_s2(), b.specific_force_m_s2());
            let n = hole.filled;
            for j in 1..=n {
                // The missing samples' midpoints lie between the two beside the hole, at
                // fractions j/(n+1) of the way.
                let u = j as f64 / (n + 1) as f64;
                out.push(ImuSample {
                    t_s: s.t_s + j as f64 * dt,
                    dt_s: dt,
                    dtheta_rad: (w0 + (w1 - w0) * u) * dt,
                    dv_m_s: (f0 + (f1 - f0) * u) * dt,
                });
            }
        }
    }
    Ok(Filled {
        samples: out,
        holes: holes.into_iter().map(|(_, h)| h).collect(),
    })
}

/// The longest run of `samples` with no hole longer than `max_hole_s`: its start (the first
/// sample's `t_s − dt_s`) and end \[s\].
fn longest_without(samples: &[ImuSample], max_hole_s: f64) -> (f64, f64) {
    let mut best = (0.0, 0.0);
    let mut start = 0;
    for k in 0..samples.len() {
        let breaks = k + 1 == samples.len()
            || (samples[k + 1].t_s - samples[k + 1].dt_s) - samples[k].t_s > max_hole_s;
        if breaks {
            let (a, b) = (samples[start].t_s - samples[start].dt_s, samples[k].t_s);
            if b - a > best.1 - best.0 {
                best = (a, b);
            }
            start = k + 1;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    /// `n` samples at 100 Hz from t = 0 with rates `w(k)` and specific forces `f(k)`.
    fn ramp(n: usize) -> Vec<ImuSample> {
        (0..n)
            .map(|k| {
                let x = k as f64;
                ImuSample {
                    t_s: (k + 1) as f64 * 0.01,
                    dt_s: 0.01,
                    dtheta_rad: Vector3::new(1e-3 * x, -2e-3, 3e-5 * x * x) * 0.01,
                    dv_m_s: Vector3::new(0.1, 9.8 + 1e-3 * x, -0.2) * 0.01,
                }
            })
            .collect()
    }

    #[test]
    fn a_record_without_holes_is_returned_as_it_is() {
        let s = ramp(500);
        let f = fill_holes(&s, &FillLimits::default()).unwrap();
        assert_eq!(f.samples, s);
        assert!(f.holes.is_empty() && f.warning().is_none());
        // Host-stamp jitter within the tolerance is no hole.
        let mut j = s.clone();
        for (k, x) in j.iter_mut().enumerate() {
            x.t_s += if k % 2 == 0 { 0.002 } else { -0.002 };
        }
        assert!(fill_holes(&j, &FillLimits::default())
            .unwrap()
            .holes
            .is_empty());
    }

    #[test]
    fn dropped_samples_are_put_back_on_the_grid_with_interpolated_rates() {
        let full = ramp(1000);
        // Samples 300..303 dropped (3), and 700 (1).
        let kept: Vec<ImuSample> = full
            .iter()
            .enumerate()
            .filter(|(k, _)| !(300..303).contains(k) && *k != 700)
            .map(|(_, s)| *s)
            .collect();
        let f = fill_holes(&kept, &FillLimits::default()).unwrap();
        assert_eq!(f.samples.len(), full.len());
        assert_eq!(f.filled(), 4);
        assert_eq!(f.holes.len(), 2);
        assert!((f.holes[0].length_s - 0.03).abs() < 1e-12);
        for (a, b) in f.samples.iter().zip(&full) {
            assert!((a.t_s - b.t_s).abs() < 1e-12 && a.dt_s == b.dt_s);
        }
        // The rates are linear in time on the x axis of the ramp: the interpolation is exact
        // there; the quadratic z rate (3e-5 k² rad/s) is off by the curvature only, at most
        // w''·h²/8 = 6e-5 · 4² / 8 rad/s over the 4-step hole.
        for k in [300, 301, 302, 700] {
            let (a, b) = (&f.samples[k], &full[k]);
            assert!((a.dtheta_rad.x - b.dtheta_rad.x).abs() < 1e-15, "{k}");
            assert!((a.dv_m_s - b.dv_m_s).norm() < 1e-14, "{k}");
            assert!(
                (a.dtheta_rad.z - b.dtheta_rad.z).abs() < 1.01 * 1.2e-4 * 0.01,
                "{k}"
            );
        }
        let w = f.warning().unwrap();
        assert!(w.contains("2 time gaps") && w.contains("4 samples"), "{w}");
    }

    #[test]
    fn holes_beyond_the_limits_and_off_the_grid_are_named() {
        let full = ramp(2000);
        // 100 samples (1 s) dropped at 1500: beyond the default 50 periods.
        let kept: Vec<ImuSample> = full
            .iter()
            .enumerate()
            .filter(|(k, _)| !(1500..1600).contains(k))
            .map(|(_, s)| *s)
            .collect();
        let Err(e) = fill_holes(&kept, &FillLimits::default()) else {
            panic!("filled a 1-s hole")
        };
        let FillError::TooLong { longest_s, .. } = e else {
            panic!("{e}")
        };
        assert!((longest_s.0 - 0.0).abs() < 1e-12 && (longest_s.1 - 15.0).abs() < 1e-9);
        assert!(
            e.to_string()
                .contains("--start/--end: the longest is 0.000 … 15.000 s"),
            "{e}"
        );
        // The limit raised: filled, but 100 of 2000 is beyond 1 %.
        let lim = FillLimits {
            max_hole_s: Some(2.0),
            ..Default::default()
        };
        assert!(matches!(
            fill_holes(&kept, &lim),
            Err(FillError::TooMuch { filled: 100, .. })
        ));
        let lim = FillLimits {
            max_hole_s: Some(2.0),
            max_filled_fraction: 0.1,
        };
        assert_eq!(fill_holes(&kept, &lim).unwrap().samples.len(), 2000);
        // A hole of 1.5 periods, and a sample of another interval.
        let mut odd = full.clone();
        for s in &mut odd[1000..] {
            s.t_s += 0.005;
        }
        odd.remove(999);
        let Err(e) = fill_holes(&odd, &FillLimits::default()) else {
            panic!("filled a hole of 1.5 periods")
        };
        assert!(matches!(e, FillError::OffGrid { .. }), "{e}");
        let mut rate = full;
        rate[10].dt_s = 0.02;
        assert!(matches!(
            fill_holes(&rate, &FillLimits::default()),
            Err(FillError::OffGrid { .. })
        ));
    }
}
