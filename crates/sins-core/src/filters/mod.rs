//! Filters on the sample stream: averaging of a static position, a static-interval detector and
//! the integration of the gyros over a turn.
//!
//! Both take raw increments (Δθ \[rad\], Δv \[m/s\] in sensor axes over `dt` \[s\]) — what a strapdown
//! IMU outputs — and hand on a [`PositionReading`] per static position: the input of
//! [`crate::procedure`]. Neither allocates; both hold a fixed, small state whatever the length of
//! the record.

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
                    "sample {sample} has a bad interval dt = {dt_s} s (must be finite and > 0)"
                )
            }
            FilterError::Empty => write!(f, "no samples were averaged"),
            FilterError::InvalidConfig { what, value } => {
                write!(f, "invalid filter configuration: {what} = {value}")
            }
        }
    }
}

impl core::error::Error for FilterError {}
