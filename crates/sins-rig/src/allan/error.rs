//! The errors of the Allan analysis: a record that cannot be read as one uniformly sampled
//! static series, and options out of range.

use std::fmt;

use sins_core::error::Num;

/// Why a record or an option was refused. Sample indices are 0-based, in the order pushed.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum AllanError {
    /// An increment, a rate, a time stamp or an interval is NaN or infinite.
    NonFinite {
        /// The sample.
        sample: u64,
        /// What: `"t_s"`, `"dt_s"` or `"channel 3"`.
        what: String,
    },
    /// A sample's interval `dt_s` is not within the tolerance of the first sample's: the
    /// estimator needs one sample period.
    NonUniformInterval {
        /// The sample.
        sample: u64,
        /// Its interval \[s\].
        dt_s: f64,
        /// The first sample's interval \[s\].
        expected_s: f64,
        /// The relative tolerance.
        tolerance: f64,
    },
    /// A time stamp is not after the previous one (a repeated or reversed stamp).
    TimeNotIncreasing {
        /// The sample.
        sample: u64,
        /// Its stamp \[s\].
        t_s: f64,
        /// The previous stamp \[s\].
        previous_t_s: f64,
    },
    /// Two stamps are further apart than one interval (beyond the tolerance): samples are
    /// missing (or the stamps jump).
    Gap {
        /// The sample after the gap.
        sample: u64,
        /// Its stamp \[s\].
        t_s: f64,
        /// The previous stamp \[s\].
        previous_t_s: f64,
        /// The expected step \[s\].
        expected_s: f64,
    },
    /// The record is too short for any cluster time: at least `needed` samples are required.
    TooShort {
        /// Samples pushed.
        samples: u64,
        /// The least that gives one point (two terms at the smallest cluster size).
        needed: u64,
    },
    /// An option is out of range.
    InvalidConfig {
        /// Which option.
        what: &'static str,
        /// Its value.
        value: f64,
    },
    /// The arrays given do not fit together (lengths, channel counts).
    Shape {
        /// What does not fit.
        what: String,
    },
    /// The noise-model fit has too few usable points.
    TooFewPoints {
        /// Usable points (finite, positive deviation, at least one degree of freedom).
        points: usize,
        /// The least the fit needs.
        needed: usize,
    },
}

impl fmt::Display for AllanError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            AllanError::NonFinite { sample, what } => {
                write!(f, "sample {sample}: {what} is not finite")
            }
            AllanError::NonUniformInterval {
                sample,
                dt_s,
                expected_s,
                tolerance,
            } => write!(
                f,
                "sample {sample}: interval dt_s = {} s differs from the first sample's \
                 {} s by more than {} (relative): the Allan deviation needs \
                 uniformly sampled data",
                Num(*dt_s),
                Num(*expected_s),
                Num(*tolerance)
            ),
            AllanError::TimeNotIncreasing {
                sample,
                t_s,
                previous_t_s,
            } => write!(
                f,
                "sample {sample}: time stamp {} s is not after the previous one \
                 ({} s): a repeated or reversed stamp",
                Num(*t_s),
                Num(*previous_t_s)
            ),
            AllanError::Gap {
                sample,
                t_s,
                previous_t_s,
                expected_s,
            } => write!(
                f,
                "sample {sample}: time stamp {} s is {} s after the previous one \
                 ({} s), expected {} s: samples missing",
                Num(*t_s),
                Num(t_s - previous_t_s),
                Num(*previous_t_s),
                Num(*expected_s)
            ),
            AllanError::TooShort { samples, needed } => write!(
                f,
                "record too short for any cluster time: {samples} samples, at least {needed} \
                 needed"
            ),
            AllanError::InvalidConfig { what, value } => {
                write!(f, "invalid option {what} = {}", Num(*value))
            }
            AllanError::Shape { what } => write!(f, "{what}"),
            AllanError::TooFewPoints { points, needed } => write!(
                f,
                "noise fit: {points} usable Allan-deviation points, at least {needed} needed"
            ),
        }
    }
}

impl std::error::Error for AllanError {}
