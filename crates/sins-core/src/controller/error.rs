//! What ends a session: [`ControllerError`], and what is wrong with a turn ([`TurnFault`]).

use core::fmt;

use crate::align::AlignError;
use crate::filters::FilterError;
use crate::procedure::{PositionTag, ProcedureError};

use super::State;

/// What is wrong with a turn, as the gyros saw it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TurnFault {
    /// No motion within [`start_timeout_s`](super::ControllerConfig::start_timeout_s) of the
    /// command (or the device reported the turn done and the gyros saw none).
    NoMotion,
    /// The table turned the other way.
    WrongDirection,
    /// The table turned, by an angle off the command by more than
    /// [`turn_tol_rad`](super::ControllerConfig::turn_tol_rad).
    WrongAngle,
}

impl TurnFault {
    /// `"no motion"`, `"wrong direction"`, `"wrong angle"`.
    pub const fn as_str(self) -> &'static str {
        match self {
            TurnFault::NoMotion => "no motion",
            TurnFault::WrongDirection => "wrong direction",
            TurnFault::WrongAngle => "wrong angle",
        }
    }
}

impl fmt::Display for TurnFault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Why a dwell was started again.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Disturbance {
    /// A sample turned faster than the motion threshold.
    Rate,
    /// A sample's specific force jumped from its recent mean (a bump).
    Force,
    /// Samples are missing (a gap in the time stamps: lost samples, a power cut).
    Gap,
}

impl Disturbance {
    /// `"rate"`, `"force"`, `"gap"`.
    pub const fn as_str(self) -> &'static str {
        match self {
            Disturbance::Rate => "rate",
            Disturbance::Force => "force",
            Disturbance::Gap => "gap",
        }
    }
}

/// What ended a session. Once returned, every later [`step`](super::Controller::step) returns
/// it again.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum ControllerError {
    /// An option out of range.
    InvalidConfig {
        /// Which option.
        what: &'static str,
        /// Its value.
        value: f64,
    },
    /// A bad sample (NaN, bad interval, implausible increments).
    Sample {
        /// Index of the sample in the session (0-based).
        index: u64,
        /// What is wrong with it.
        source: FilterError,
    },
    /// The device did not move after the command and its retries.
    DeviceNotMoving {
        /// The position the turn should reach.
        target: PositionTag,
        /// Commands sent.
        attempts: u8,
        /// Time waited after the last one \[s\].
        waited_s: f64,
    },
    /// The turn went wrong after its retries.
    TurnFailed {
        /// The position the turn should reach.
        target: PositionTag,
        /// What was wrong the last time.
        fault: TurnFault,
        /// The angle of the move \[rad\].
        commanded_rad: f64,
        /// The angle the gyros measured since the last position \[rad\].
        measured_rad: f64,
        /// Commands sent.
        attempts: u8,
    },
    /// The table kept moving longer than [`max_turn_s`](super::ControllerConfig::max_turn_s).
    TurnTimeout {
        /// The position the turn should reach.
        target: PositionTag,
        /// How long it moved \[s\].
        elapsed_s: f64,
    },
    /// The base did not come to rest within
    /// [`settle_timeout_s`](super::ControllerConfig::settle_timeout_s).
    NotSettled {
        /// The position waited for.
        position: PositionTag,
        /// Time waited \[s\].
        waited_s: f64,
    },
    /// A position's dwell was disturbed more often than
    /// [`max_restarts`](super::ControllerConfig::max_restarts).
    TooManyDisturbances {
        /// The position.
        position: PositionTag,
        /// Restarts made.
        restarts: u8,
        /// The last disturbance.
        last: Disturbance,
    },
    /// Samples are missing while the table may move (after a command, in a turn) or during the
    /// fine alignment: what they held cannot be recovered.
    SampleGap {
        /// The state the gap fell in.
        state: State,
        /// Time stamp of the first sample after the gap \[s\].
        t_s: f64,
        /// Length of the gap \[s\].
        gap_s: f64,
    },
    /// The procedure refused a reading or could not solve.
    Procedure(ProcedureError),
    /// The fine alignment failed.
    Align(AlignError),
    /// [`solve_in`](super::Controller::solve_in) was called before every position was in.
    NotReady,
    /// The controller was built by [`Controller::unconfigured`](super::Controller::unconfigured)
    /// and not yet given its options with [`configure`](super::Controller::configure): it
    /// refuses every sample until then.
    NotConfigured,
}

impl fmt::Display for ControllerError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ControllerError::InvalidConfig { what, value } => {
                write!(f, "invalid controller option: {what} = {value:e}")
            }
            ControllerError::Sample { index, source } => write!(f, "sample {index}: {source}"),
            ControllerError::DeviceNotMoving {
                target,
                attempts,
                waited_s,
            } => write!(
                f,
                "the rotary device did not move towards {target} after {attempts} commands \
                 (waited {waited_s:.1} s after the last)"
            ),
            ControllerError::TurnFailed {
                target,
                fault,
                commanded_rad,
                measured_rad,
                attempts,
            } => write!(
                f,
                "the turn to {target} failed after {attempts} commands: {fault} (commanded \
                 {:.3}°, measured {:.3}°)",
                commanded_rad.to_degrees(),
                measured_rad.to_degrees()
            ),
            ControllerError::TurnTimeout { target, elapsed_s } => write!(
                f,
                "the turn to {target} did not end: the table moved for {elapsed_s:.1} s"
            ),
            ControllerError::NotSettled { position, waited_s } => write!(
                f,
                "the base did not come to rest at {position} within {waited_s:.1} s"
            ),
            ControllerError::TooManyDisturbances {
                position,
                restarts,
                last,
            } => write!(
                f,
                "the dwell at {position} was disturbed {} times (last: {})",
                *restarts as u32 + 1,
                last.as_str()
            ),
            ControllerError::SampleGap { state, t_s, gap_s } => write!(
                f,
                "{gap_s:.3} s of samples missing in state {} (before t = {t_s:.3} s)",
                state.as_str()
            ),
            ControllerError::Procedure(e) => write!(f, "{e}"),
            ControllerError::Align(e) => write!(f, "fine alignment: {e}"),
            ControllerError::NotReady => {
                write!(f, "solve asked for before every position was averaged")
            }
            ControllerError::NotConfigured => {
                write!(f, "the controller has no options yet (configure it first)")
            }
        }
    }
}

impl core::error::Error for ControllerError {
    fn source(&self) -> Option<&(dyn core::error::Error + 'static)> {
        match self {
            ControllerError::Sample { source, .. } => Some(source),
            ControllerError::Procedure(e) => Some(e),
            ControllerError::Align(e) => Some(e),
            _ => None,
        }
    }
}

impl From<ProcedureError> for ControllerError {
    fn from(e: ProcedureError) -> Self {
        ControllerError::Procedure(e)
    }
}
