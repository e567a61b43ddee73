//! What can go wrong in the procedure ([`ProcedureError`]): every variant names the position or
//! the setting.

use super::*;

/// What went wrong in the procedure. Every variant names the position or the setting.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum ProcedureError {
    /// A configuration value is out of range.
    InvalidConfig {
        /// Which field.
        what: &'static str,
        /// Its value.
        value: f64,
    },
    /// A reading came for another position than the next one expected.
    OutOfOrder {
        /// The position expected next (`None`: every position has been fed).
        expected: Option<PositionTag>,
        /// The position given.
        got: PositionTag,
    },
    /// A reading contains NaN or infinity.
    NonFinite {
        /// The position.
        position: PositionTag,
    },
    /// A reading no static position can give: a duration that is not positive, a negative
    /// standard error, or a rate, specific force or standard error beyond
    /// [`MAX_STATIC_RATE_RAD_S`] / [`MAX_STATIC_SPECIFIC_FORCE_M_S2`], or a duration beyond
    /// [`MAX_POSITION_DURATION_S`].
    ImplausibleReading {
        /// The position.
        position: PositionTag,
        /// Which field (`"duration_s"`, `"rate_std_err_rad_s"`, …).
        what: &'static str,
        /// Its value (SI; for a vector, the offending component or the magnitude).
        value: f64,
    },
    /// The readings show that a commanded turn did not happen (or went elsewhere).
    TurnNotDetected {
        /// The position after the turn.
        position: PositionTag,
        /// The commanded turn δ \[rad\].
        expected_rad: f64,
        /// The turn measured from the readings \[rad\].
        measured_rad: f64,
    },
    /// [`TurnSource::Measured`] is configured but no measured turn came with the reading.
    MissingTurn {
        /// The position after the turn.
        position: PositionTag,
    },
    /// [`Procedure::finish`] was called before every position had been fed.
    Incomplete {
        /// The first position missing.
        missing: PositionTag,
    },
    /// The two-vector method failed at a position.
    Alignment {
        /// The position.
        position: PositionTag,
        /// Why.
        source: AttitudeMathError,
    },
    /// The problem has more unknowns (or positions) than the fixed-size path holds.
    TooManyUnknowns {
        /// How many it needs.
        needed: usize,
        /// The most there is room for.
        max: usize,
    },
    /// A name (of a model, a turn source …) is not one of the known spellings.
    UnknownName {
        /// What was being named.
        what: &'static str,
    },
    /// The joint model's Gauss–Newton reached `ProcedureConfig::joint_max_passes` with a last
    /// step of at least three σ of some unknown, and its damped (Levenberg–Marquardt) re-solve
    /// from the same start did not converge within as many steps either: the estimate is not a
    /// solution and its σ would claim too much. The fields are Gauss–Newton's.
    NotConverged {
        /// The passes run.
        passes: usize,
        /// The last step's largest share of an unknown's σ.
        step_sigma: f64,
    },
    /// The least-squares solve failed.
    LeastSquares {
        /// The series (`None` for the joint solve of the consistent model).
        series: Option<Series>,
        /// Why.
        source: LsqError,
    },
}

impl fmt::Display for ProcedureError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ProcedureError::InvalidConfig { what, value } => {
                write!(f, "invalid procedure configuration: {what} = {}", Num(*value))
            }
            ProcedureError::OutOfOrder { expected: Some(e), got } => {
                write!(f, "reading for {got} out of order: expected {e}")
            }
            ProcedureError::OutOfOrder { expected: None, got } => {
                write!(f, "reading for {got} after the last position")
            }
            ProcedureError::NonFinite { position } => {
                write!(f, "the reading of {position} contains NaN or infinity")
            }
            ProcedureError::ImplausibleReading { position, what, value } => write!(
                f,
                "the reading of {position} is not one of a static position: {what} = {value:e} \
                 (need a duration in (0, {MAX_POSITION_DURATION_S:e}] s, standard errors ≥ 0, |rate| ≤ {MAX_STATIC_RATE_RAD_S} rad/s, \
                 |specific force| ≤ {MAX_STATIC_SPECIFIC_FORCE_M_S2} m/s²)"
            ),
            ProcedureError::TurnNotDetected { position, expected_rad, measured_rad } => write!(
                f,
                "the turn before {position} did not happen as commanded: expected {:.4} deg, measured {:.4} deg",
                Num(expected_rad.to_degrees()),
                Num(measured_rad.to_degrees())
            ),
            ProcedureError::MissingTurn { position } => {
                write!(f, "no measured turn came with the reading of {position} (turns = Measured)")
            }
            ProcedureError::Incomplete { missing } => {
                write!(f, "the procedure is incomplete: no reading for {missing}")
            }
            ProcedureError::Alignment { position, source } => {
                write!(f, "two-vector alignment failed at {position}: {source}")
            }
            ProcedureError::LeastSquares { series: Some(s), source } => {
                write!(f, "least squares of series {} failed: {source}", s.number())
            }
            ProcedureError::LeastSquares { series: None, source } => {
                write!(f, "least squares failed: {source}")
            }
            ProcedureError::TooManyUnknowns { needed, max } => write!(
                f,
                "the joint problem needs {needed} unknowns or positions, the fixed-size path holds {max}"
            ),
            ProcedureError::UnknownName { what } => write!(f, "unknown {what} name"),
            ProcedureError::NotConverged { passes, step_sigma } => write!(
                f,
                "the joint solve did not converge in {passes} Gauss–Newton passes: its last step \
                 was {:.1} σ of an unknown, and a damped (Levenberg–Marquardt) re-solve from the \
                 same start did not converge either (raise joint_max_passes, or the data do not \
                 determine the model from its start)",
                Num(*step_sigma)
            ),
        }
    }
}

impl core::error::Error for ProcedureError {
    fn source(&self) -> Option<&(dyn core::error::Error + 'static)> {
        match self {
            ProcedureError::Alignment { source, .. } => Some(source),
            ProcedureError::LeastSquares { source, .. } => Some(source),
            _ => None,
        }
    }
}

#[cfg(test)]
mod error_tests {
    use super::*;
    use core::error::Error as _;

    /// Issue 24 item 3: the variants that wrap another error hand it on as `source()`.
    #[test]
    fn wrapped_errors_are_the_source() {
        let tag = PositionTag::new(Series::Two, 3);
        let inner = AttitudeMathError::ZeroVector {
            what: "specific force",
        };
        let e = ProcedureError::Alignment {
            position: tag,
            source: inner,
        };
        let src = e.source().expect("Alignment has a source");
        assert_eq!(src.to_string(), inner.to_string());
        let e = ProcedureError::LeastSquares {
            series: None,
            source: LsqError::NegativeWeight {
                row: 2,
                weight: -1.0,
            },
        };
        assert!(e.source().is_some());
        assert!(ProcedureError::MissingTurn { position: tag }
            .source()
            .is_none());
    }
    /// The step of a solve that did not converge is a figure for a person: one decimal, not
    /// the seventeen digits of an `f64` (and an exponent when it is huge).
    #[test]
    fn a_refused_solve_says_its_step_in_one_decimal() {
        extern crate std;
        use std::string::ToString;
        let e = ProcedureError::NotConverged {
            passes: 20,
            step_sigma: 35.51705875004348,
        };
        let m = e.to_string();
        assert!(m.contains("in 20 Gauss–Newton passes"), "{m}");
        assert!(m.contains("was 35.5 σ of an unknown"), "{m}");
        let huge = ProcedureError::NotConverged {
            passes: 3,
            step_sigma: 2.5e7,
        };
        assert!(huge.to_string().contains("was 2.5e7 σ"), "{huge}");
    }
}
