//! Filters on the sample stream: averaging of a static position, a static-interval detector and
//! the integration of the gyros over a turn.
//!
//! Both take raw increments (Δθ \[rad\], Δv \[m/s\] in sensor axes over `dt` \[s\]) — what a strapdown
//! IMU outputs — and hand on a [`PositionReading`] per static position: the input of
//! [`crate::procedure`]. Neither allocates; both hold a fixed, small state whatever the length of
//! the record.
//!
//! # Examples
//!
//! A synthetic record at 100 Hz: 12 s at rest, a 90° turn about the sensor z axis at 10 deg/s,
//! 12 s at rest. The [`StaticDetector`] finds the two dwells, the [`PositionAverager`] of a
//! dwell gives the mean of its increments, and the [`TurnIntegrator`] measures the turn:
//!
//! ```
//! use nalgebra::Vector3;
//! use sins_core::filters::{PositionAverager, StaticDetector, StaticDetectorConfig, TurnIntegrator};
//! use sins_core::platform::PlatformAxis;
//! use sins_core::units::{DEG, DEG_PER_HOUR, DEG_PER_S, G0};
//!
//! let dt_s = 0.01;
//! let w_rest = Vector3::new(10.0, 0.0, 8.0) * DEG_PER_HOUR; // [rad/s]: the Earth rate
//! let w_turn = Vector3::new(0.0, 0.0, 10.0 * DEG_PER_S);
//! let f = Vector3::new(0.0, 0.0, G0); // [m/s²]
//! let (n_rest, n_turn) = (1200, 900); // 12 s, 9 s
//!
//! let mut detector = StaticDetector::new(StaticDetectorConfig::default())?;
//! let mut averager = PositionAverager::new();
//! let mut turn = TurnIntegrator::new();
//! let mut found = Vec::new();
//! for k in 0..(2 * n_rest + n_turn) {
//!     let t_s = (k + 1) as f64 * dt_s;
//!     let moving = (n_rest..n_rest + n_turn).contains(&k);
//!     let w = if moving { w_turn } else { w_rest };
//!     let (dtheta, dv) = (w * dt_s, f * dt_s);
//!     found.extend(detector.push(t_s, dt_s, &dtheta, &dv)?);
//!     if k < n_rest {
//!         averager.push(t_s, dt_s, &dtheta, &dv)?;
//!     } else if moving {
//!         turn.push(dt_s, &dtheta)?;
//!     }
//! }
//! found.extend(detector.finish());
//!
//! // two dwells, each at least the detector's shortest interval, each at rest
//! assert_eq!(found.len(), 2);
//! for r in &found {
//!     assert!(r.duration_s >= 5.0 && r.duration_s <= 12.0);
//!     assert!((r.rate_rad_s - w_rest).norm() < 1e-12);
//! }
//! assert!(found[0].t_end_s <= 12.0 && found[1].t_start_s >= 21.0);
//!
//! // the mean of the first dwell is the mean of its input
//! let first = averager.reading()?;
//! assert_eq!(first.samples, 1200);
//! assert!((first.duration_s - 12.0).abs() < 1e-9);
//! assert!((first.rate_rad_s - w_rest).norm() < 1e-15);
//! assert!((first.specific_force_m_s2 - f).norm() < 1e-12);
//!
//! // the gyros measured a right-handed turn by 90° about z
//! let g = turn.turn().rotation;
//! assert!((g - PlatformAxis::Z.turn_matrix(90.0 * DEG)).norm() < 1e-9);
//! # Ok::<(), sins_core::filters::FilterError>(())
//! ```

mod averaging;
mod static_detector;
mod turn_integrator;

pub use averaging::{PositionAverager, PositionReading};
pub use static_detector::{StaticDetector, StaticDetectorConfig};
pub use turn_integrator::{MeasuredTurn, TurnIntegrator};

use core::fmt;

/// What went wrong in a filter.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum FilterError {
    /// A sample contains NaN or infinity.
    NonFinite {
        /// Index of the sample in the stream fed to this filter (0-based).
        sample: u64,
    },
    /// A sample interval is zero, negative or not finite.
    BadInterval {
        /// Index of the sample (0-based).
        sample: u64,
        /// The interval \[s\].
        dt_s: f64,
    },
    /// A reading was asked for before any sample was added.
    Empty,
    /// An invalid configuration value.
    InvalidConfig {
        /// Which field.
        what: &'static str,
        /// Its value.
        value: f64,
    },
    /// A finite sample no strapdown IMU gives: an angular rate above
    /// [`MAX_SAMPLE_RATE_RAD_S`], a specific force above [`MAX_SAMPLE_SPECIFIC_FORCE_M_S2`] or
    /// an interval above [`MAX_SAMPLE_INTERVAL_S`]. Refused before it enters a filter, where
    /// it would overflow the sums into NaN.
    Implausible {
        /// Index of the sample (0-based).
        sample: u64,
        /// Which quantity (`"|dtheta|/dt [rad/s]"`, `"|dv|/dt [m/s²]"`, `"dt_s"`).
        what: &'static str,
        /// Its value (SI).
        value: f64,
    },
}

/// The largest angular rate of one sample the filters accept \[rad/s\] (≈ 5700 deg/s, beyond
/// the range of any strapdown gyro): a larger |Δθ|/dt is a corrupt record.
pub const MAX_SAMPLE_RATE_RAD_S: f64 = 100.0;

/// The largest specific force of one sample the filters accept \[m/s²\] (≈ 1000 g, beyond the
/// range of any navigation accelerometer).
pub const MAX_SAMPLE_SPECIFIC_FORCE_M_S2: f64 = 1.0e4;

/// The longest sample interval the filters accept \[s\]: an hour between two samples is a
/// gap in the record, not an IMU output rate.
pub const MAX_SAMPLE_INTERVAL_S: f64 = 3600.0;

/// Checks one sample where it enters a filter: the interval finite, > 0 and at most
/// [`MAX_SAMPLE_INTERVAL_S`], the increments finite and within [`MAX_SAMPLE_RATE_RAD_S`] /
/// [`MAX_SAMPLE_SPECIFIC_FORCE_M_S2`] of the interval. Past this check no sum of a filter can
/// overflow, so no NaN reaches the re-orthonormalisation of a turn or the procedure. The
/// record readers run it too, so a sample no command can use is refused when it is read
/// (`sample` is its index, for the message).
pub fn check_sample(
    sample: u64,
    dt_s: f64,
    dtheta_rad: &nalgebra::Vector3<f64>,
    dv_m_s: &nalgebra::Vector3<f64>,
) -> Result<(), FilterError> {
    if !(dt_s.is_finite() && dt_s > 0.0) {
        return Err(FilterError::BadInterval { sample, dt_s });
    }
    if !dtheta_rad
        .iter()
        .chain(dv_m_s.iter())
        .all(|x| x.is_finite())
    {
        return Err(FilterError::NonFinite { sample });
    }
    if dt_s > MAX_SAMPLE_INTERVAL_S {
        return Err(FilterError::Implausible {
            sample,
            what: "dt_s",
            value: dt_s,
        });
    }
    // amax first: |v| of a vector near 1e200 would overflow to inf (and still be refused, but
    // with inf as the value in the message).
    let rate = scaled_norm(dtheta_rad) / dt_s;
    if !(rate <= MAX_SAMPLE_RATE_RAD_S) {
        return Err(FilterError::Implausible {
            sample,
            what: "|dtheta|/dt [rad/s]",
            value: rate,
        });
    }
    let force = scaled_norm(dv_m_s) / dt_s;
    if !(force <= MAX_SAMPLE_SPECIFIC_FORCE_M_S2) {
        return Err(FilterError::Implausible {
            sample,
            what: "|dv|/dt [m/s²]",
            value: force,
        });
    }
    Ok(())
}

/// |v| without overflow for any finite v.
fn scaled_norm(v: &nalgebra::Vector3<f64>) -> f64 {
    let m = v.amax();
    if m > 0.0 {
        m * (v / m).norm()
    } else {
        0.0
    }
}

impl fmt::Display for FilterError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            FilterError::NonFinite { sample } => {
                write!(f, "sample {sample} contains NaN or infinity")
            }
            FilterError::BadInterval { sample, dt_s } => {
                write!(
                    f,
                    "sample {sample} has a bad interval dt = {dt_s:e} s (must be finite and > 0)"
                )
            }
            FilterError::Empty => write!(f, "no samples were averaged"),
            FilterError::InvalidConfig { what, value } => {
                write!(f, "invalid filter configuration: {what} = {value:e}")
            }
            FilterError::Implausible {
                sample,
                what,
                value,
            } => write!(
                f,
                "sample {sample} is implausible: {what} = {value:.4e} (accepted: rate ≤ \
                 {MAX_SAMPLE_RATE_RAD_S} rad/s, specific force ≤ \
                 {MAX_SAMPLE_SPECIFIC_FORCE_M_S2} m/s², dt ≤ {MAX_SAMPLE_INTERVAL_S} s)"
            ),
        }
    }
}

impl core::error::Error for FilterError {}
