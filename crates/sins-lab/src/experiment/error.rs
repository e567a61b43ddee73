//! What stops the experiment.

use std::fmt;

use sins_core::pipeline::PipelineError;
use sins_rig::sim::LevelError;
use sins_rig::RigError;

/// A condition of the experiment out of its range
/// ([`PaperConditions::validate`](super::PaperConditions::validate)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConditionsError {
    /// The field (`"latitude_deg"`, `"dwell_s"`, …).
    pub what: &'static str,
    /// Its value.
    pub value: f64,
    /// What it must be.
    pub expected: &'static str,
}

impl fmt::Display for ConditionsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: expected {}, got {}",
            self.what,
            self.expected,
            sins_core::error::Num(self.value)
        )
    }
}

impl std::error::Error for ConditionsError {}

/// What stopped the experiment.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum ExperimentError {
    /// The conditions are out of range.
    Conditions(ConditionsError),
    /// A scenario of the experiment is invalid.
    Rig(RigError),
    /// The data path or the procedure failed.
    Pipeline(PipelineError),
    /// The schedule has no dwell, so there is no attitude to compare with.
    NoDwell,
    /// The readings-level model failed otherwise.
    Level(LevelError),
}

impl fmt::Display for ExperimentError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ExperimentError::Conditions(e) => write!(f, "{e}"),
            ExperimentError::Rig(e) => write!(f, "{e}"),
            ExperimentError::Pipeline(e) => write!(f, "{e}"),
            ExperimentError::NoDwell => write!(f, "the schedule has no dwell"),
            ExperimentError::Level(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for ExperimentError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            ExperimentError::Conditions(e) => Some(e),
            ExperimentError::Rig(e) => Some(e),
            ExperimentError::Pipeline(e) => Some(e),
            ExperimentError::NoDwell => None,
            ExperimentError::Level(e) => Some(e),
        }
    }
}

impl From<ConditionsError> for ExperimentError {
    fn from(e: ConditionsError) -> Self {
        ExperimentError::Conditions(e)
    }
}

impl From<RigError> for ExperimentError {
    fn from(e: RigError) -> Self {
        ExperimentError::Rig(e)
    }
}

impl From<PipelineError> for ExperimentError {
    fn from(e: PipelineError) -> Self {
        ExperimentError::Pipeline(e)
    }
}

impl From<sins_core::procedure::ProcedureError> for ExperimentError {
    fn from(e: sins_core::procedure::ProcedureError) -> Self {
        ExperimentError::Pipeline(PipelineError::Procedure(e))
    }
}

impl From<LevelError> for ExperimentError {
    fn from(e: LevelError) -> Self {
        match e {
            LevelError::Rig(e) => ExperimentError::Rig(e),
            LevelError::Pipeline(e) => ExperimentError::Pipeline(e),
            other => ExperimentError::Level(other),
        }
    }
}
