//! What went wrong in planning.

use std::fmt;

use sins_core::error::Num;
use sins_core::procedure::ProcedureError;

use super::{quantity_index, quantity_unit, MIN_DWELL_S};
use crate::error::RigError;

/// What went wrong in planning.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum PlanError {
    /// The budget is not finite and positive.
    InvalidBudget {
        /// The budget \[s\].
        budget_s: f64,
    },
    /// No schedule of the family fits the budget (its turns and settling alone, with
    /// [`MIN_DWELL_S`] at every position, take longer).
    BudgetTooShort {
        /// The budget \[s\].
        budget_s: f64,
        /// The shortest schedule of the family \[s\].
        shortest_s: f64,
    },
    /// The family has no cell (an empty list), or a value out of range.
    InvalidFamily {
        /// Which field.
        what: &'static str,
        /// Its (first bad) value.
        value: f64,
    },
    /// A quantity name that is not in [`QUANTITIES`](super::QUANTITIES).
    UnknownQuantity {
        /// The name given.
        name: String,
    },
    /// A target that cannot be read (`NAME=VALUE UNIT`, e.g. `heading=1arcmin`).
    BadTarget {
        /// The text given.
        text: String,
        /// Why (with the units accepted, where the unit is what is wrong).
        reason: String,
    },
    /// The target is not reached within the largest budget searched.
    Unreachable {
        /// The quantity.
        name: &'static str,
        /// The target σ (SI).
        target: f64,
        /// The best σ at `budget_s` (SI).
        best: f64,
        /// The largest budget tried \[s\].
        budget_s: f64,
    },
    /// The scenario is invalid.
    Rig(RigError),
    /// The bound failed (a configuration the estimator rejects).
    Procedure(ProcedureError),
}

impl fmt::Display for PlanError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PlanError::InvalidBudget { budget_s } => {
                write!(
                    f,
                    "the time budget must be finite and > 0 s (got {})",
                    Num(*budget_s)
                )
            }
            PlanError::BudgetTooShort {
                budget_s,
                shortest_s,
            } => write!(
                f,
                "a budget of {} s is too short: the shortest schedule of the family \
                 (turns, settling and {MIN_DWELL_S} s per position) takes {:.1} s",
                Num(*budget_s),
                Num(*shortest_s)
            ),
            PlanError::InvalidFamily { what, value } => {
                write!(f, "invalid schedule family: {what} = {}", Num(*value))
            }
            PlanError::UnknownQuantity { name } => write!(
                f,
                "unknown quantity '{name}' (known: heading, pitch, roll, gyro_bias_x, \
                 accel_bias_z, accel_scale_y, gyro_misalignment_xy, … see `sins plan --help`)"
            ),
            PlanError::BadTarget { text, reason } => {
                write!(f, "cannot read the target '{text}': {reason}")
            }
            PlanError::Unreachable {
                name,
                target,
                best,
                budget_s,
            } => {
                let (unit, si) = quantity_index(name).map_or(("(SI)", 1.0), quantity_unit);
                write!(
                    f,
                    "{name} σ = {} {unit} is not reached within {} s (the best schedule \
                     there gives {:.4} {unit})",
                    Num(target / si),
                    Num(*budget_s),
                    Num(best / si)
                )
            }
            PlanError::Rig(e) => write!(f, "{e}"),
            PlanError::Procedure(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for PlanError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            PlanError::Rig(e) => Some(e),
            PlanError::Procedure(e) => Some(e),
            _ => None,
        }
    }
}

impl From<RigError> for PlanError {
    fn from(e: RigError) -> Self {
        PlanError::Rig(e)
    }
}

impl From<ProcedureError> for PlanError {
    fn from(e: ProcedureError) -> Self {
        PlanError::Procedure(e)
    }
}
