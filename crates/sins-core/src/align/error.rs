//! The error type of the alignment.

use core::fmt;

use super::AlignMethod;
use crate::error::Num;

/// What went wrong in an alignment. Every variant names the offending input or quantity.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum AlignError {
    /// The span fed is shorter than the method needs.
    SpanTooShort {
        /// The method asked for.
        method: AlignMethod,
        /// The span fed \[s\].
        span_s: f64,
        /// The shortest span the method accepts with this configuration \[s\].
        min_span_s: f64,
    },
    /// A sample contains NaN or infinity.
    NonFinite {
        /// Index of the sample in the stream (0-based).
        sample: u64,
        /// Which quantity (`"dt_s"`, `"dtheta_rad"`, `"dv_m_s"`).
        what: &'static str,
    },
    /// A sample outside physical bounds: a non-positive or too long interval, an angular rate
    /// or a specific force no IMU on a standing base can show.
    AbsurdSample {
        /// Index of the sample in the stream (0-based).
        sample: u64,
        /// Which quantity (`"dt_s"`, `"angular rate \[rad/s\]"`, `"specific force \[m/s²\]"`).
        what: &'static str,
        /// Its value (SI; a magnitude for the vectors).
        value: f64,
        /// The bound it broke (SI; for `dt_s` the upper bound, the lower is 0).
        limit: f64,
    },
    /// The base was not standing still: a velocity drift or a specific force that a fixed
    /// base cannot produce (or sensor errors far beyond the configured grade).
    MovingBase {
        /// Which test failed (see [`super::AlignConfig`]'s `max_*` fields).
        what: &'static str,
        /// The measured value (SI).
        value: f64,
        /// The bound (SI).
        limit: f64,
        /// When it was detected, from the start of the span \[s\].
        at_s: f64,
    },
    /// A result was asked for of a method that was not run (the Kalman filter runs only when
    /// [`super::AlignConfig::method`] is [`AlignMethod::Kalman`]).
    MethodNotRun {
        /// The method asked for.
        method: AlignMethod,
    },
    /// An invalid configuration value.
    InvalidConfig {
        /// Which field.
        what: &'static str,
        /// Its value.
        value: f64,
    },
    /// The attitude mathematics failed (the two-vector geometry, a polar site).
    Attitude(crate::Error),
    /// A record with no samples ([`super::feed_span`]).
    EmptyRecord,
    /// A sample time that is not finite or does not follow the previous one
    /// ([`super::feed_span`]).
    TimeNotIncreasing {
        /// Index of the sample in the record (0-based).
        sample: u64,
        /// Its end time `t_s` \[s\].
        t_s: f64,
        /// The previous sample's end time \[s\].
        previous_s: f64,
    },
    /// A span that is not `0 ≤ start < end ≤` the record's length ([`super::feed_span`]).
    SpanOutsideRecord {
        /// Start asked for, from the start of the record \[s\].
        start_s: f64,
        /// End asked for, from the start of the record \[s\].
        end_s: f64,
        /// The record's length \[s\].
        record_s: f64,
    },
}

impl fmt::Display for AlignError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            AlignError::SpanTooShort {
                method,
                span_s,
                min_span_s,
            } => write!(
                f,
                "span of {span_s:.3} s is too short for the {} method: it needs at least {min_span_s:.3} s",
                method.name()
            ),
            AlignError::NonFinite { sample, what } => {
                write!(f, "sample {sample}: {what} contains NaN or infinity")
            }
            AlignError::AbsurdSample {
                sample,
                what,
                value,
                limit,
            } => write!(
                f,
                "sample {sample}: {what} = {value:.6e} is outside the physical bound {limit:.6e}"
            ),
            AlignError::MovingBase {
                what,
                value,
                limit,
                at_s,
            } => write!(
                f,
                "the base is moving (at {at_s:.3} s into the span): {what} = {value:.6e}, limit {limit:.6e} \
                 (or the sensor errors are far beyond the configured grade)"
            ),
            AlignError::MethodNotRun { method } => write!(
                f,
                "the {} method was not run: configure it as the aligner's method",
                method.name()
            ),
            AlignError::InvalidConfig { what, value } => {
                write!(f, "invalid alignment configuration: {what} = {}", Num(value))
            }
            AlignError::Attitude(e) => write!(f, "alignment: {e}"),
            AlignError::EmptyRecord => write!(f, "the record has no samples"),
            AlignError::TimeNotIncreasing {
                sample,
                t_s,
                previous_s,
            } => write!(
                f,
                "sample {sample}: time t_s = {} s does not follow the previous sample's {} s",
                Num(t_s),
                Num(previous_s)
            ),
            AlignError::SpanOutsideRecord {
                start_s,
                end_s,
                record_s,
            } => write!(
                f,
                "span {}–{} s is outside the record: need 0 ≤ start < end ≤ {:.3} s",
                Num(start_s),
                Num(end_s),
                Num(record_s)
            ),
        }
    }
}

impl core::error::Error for AlignError {
    fn source(&self) -> Option<&(dyn core::error::Error + 'static)> {
        match self {
            AlignError::Attitude(e) => Some(e),
            _ => None,
        }
    }
}

impl From<crate::Error> for AlignError {
    fn from(e: crate::Error) -> Self {
        AlignError::Attitude(e)
    }
}
