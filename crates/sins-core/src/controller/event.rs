//! What the controller tells its caller: the command for the rotary device, the state and its
//! transitions (telemetry), and what became of each sample.

use crate::platform::PlatformAxis;
use crate::procedure::PositionTag;

use super::{ControllerError, Disturbance, TurnFault};

/// A command for the rotary device.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Command {
    /// Turn by `angle_rad` (right-handed) about platform axis `axis`, then hold.
    Turn {
        /// The platform axis.
        axis: PlatformAxis,
        /// The angle \[rad\].
        angle_rad: f64,
    },
}

/// What the device may report back (optional: the controller runs on the gyros alone).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Ack {
    /// The device says the commanded turn is done, with the angle its encoder read, if it
    /// has one \[rad\].
    TurnDone {
        /// The turn's angle from the device's encoder \[rad\].
        encoder_angle_rad: Option<f64>,
    },
}

/// The controller's state (without its data: see [`Controller`](super::Controller)'s
/// accessors).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum State {
    /// Waiting for the base to be quiet for `settle_s` before a position.
    Settling,
    /// Averaging the position.
    Averaging,
    /// A command is due (it goes out with the next sample).
    CommandDue,
    /// Commanded; waiting for the turn to start.
    Commanded,
    /// The table is turning; waiting for it to stop.
    Turning,
    /// Every position is in; the calibration is to be solved.
    Solving,
    /// Kalman fine alignment on the last position.
    FineAligning,
    /// The session is over: calibration and attitude are ready.
    Done,
    /// The session failed ([`Controller::error`](super::Controller::error)).
    Failed,
}

impl State {
    /// The state's name in snake case (`"settling"`, …), for logs.
    pub const fn as_str(self) -> &'static str {
        match self {
            State::Settling => "settling",
            State::Averaging => "averaging",
            State::CommandDue => "command_due",
            State::Commanded => "commanded",
            State::Turning => "turning",
            State::Solving => "solving",
            State::FineAligning => "fine_aligning",
            State::Done => "done",
            State::Failed => "failed",
        }
    }
}

/// A transition of the controller, at most one per sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Event {
    /// The base has been quiet for `settle_s`: the position's averaging starts with the next
    /// sample.
    Settled {
        /// The position.
        position: PositionTag,
    },
    /// The position's reading is complete and went into the procedure.
    PositionDone {
        /// The position.
        position: PositionTag,
        /// Σ dt averaged \[s\].
        duration_s: f64,
        /// Samples averaged.
        samples: u64,
    },
    /// A command for the device (the caller sends it).
    Command {
        /// The command.
        command: Command,
        /// The position it should reach.
        target: PositionTag,
        /// 1 for the first command of this move, 2 for its first retry, …
        attempt: u8,
    },
    /// The gyros saw the turn start.
    TurnStarted {
        /// The position the turn should reach.
        target: PositionTag,
    },
    /// The turn ended and was accepted.
    TurnEnded {
        /// The position reached.
        target: PositionTag,
        /// The move's angle \[rad\].
        commanded_rad: f64,
        /// The angle the gyros measured since the last position, Earth rotation taken out
        /// \[rad\].
        measured_rad: f64,
        /// The device's encoder angle, if it reported one \[rad\].
        encoder_rad: Option<f64>,
    },
    /// The turn went wrong: a retry command follows with the next sample.
    TurnRejected {
        /// The position the turn should reach.
        target: PositionTag,
        /// What was wrong.
        fault: TurnFault,
        /// The move's angle \[rad\].
        commanded_rad: f64,
        /// The angle measured so far \[rad\].
        measured_rad: f64,
    },
    /// The dwell was disturbed: its samples are dropped and it starts again after settling.
    DwellRestarted {
        /// The position.
        position: PositionTag,
        /// The segment of the dropped samples ([`StepOutput::segment`]; `None` when the window
        /// had not opened): a log's reader takes that segment's position away.
        segment: Option<u32>,
        /// Why.
        reason: Disturbance,
        /// Restarts of this position so far.
        restarts: u8,
    },
    /// Every position is in; the solve comes next.
    ReadyToSolve,
    /// The calibration is solved ([`Controller::calibration`](super::Controller::calibration))
    /// and the fine alignment starts (without a fine alignment the solve ends the session:
    /// [`Event::Done`]).
    Solved,
    /// The session is over: the calibration and the attitude are ready. Always the last
    /// event.
    Done,
    /// The session failed.
    Failed(ControllerError),
}

/// What became of a sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SampleRole {
    /// Averaged into the reading of a position.
    Averaged(PositionTag),
    /// Not averaged: integrated into the turn between two positions (settling and command
    /// latency included), or after the last position.
    Between,
}

/// The result of one [`step`](super::Controller::step).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutput {
    /// The transition this sample caused, if any.
    pub event: Option<Event>,
    /// What became of the sample.
    pub role: SampleRole,
    /// The segment of the sample: 0 before the first averaging window, `2w − 1` inside window
    /// w (w = 1, 2, …, restarts included), `2w` after it. The samples with the table state
    /// `(segment, moving)` and each averaged segment's position (`None` for a dropped one) are
    /// what the offline path (`pipeline::calibrate_with_table`, settle 0) takes to give the
    /// controller's calibration bit for bit.
    pub segment: u32,
    /// Whether the controller sees the table moving (between the start and the end of a turn).
    pub moving: bool,
}

impl StepOutput {
    /// The command for the device this sample brought, if any.
    pub fn command(&self) -> Option<Command> {
        match self.event {
            Some(Event::Command { command, .. }) => Some(command),
            _ => None,
        }
    }
}
