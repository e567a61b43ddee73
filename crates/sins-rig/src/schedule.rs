//! Schedules: the sequence of turns and dwells the rig performs, as data.
//!
//! A [`Schedule`] is a list of [`Step`]s; each is a [`Step::Turn`] (the table moves) or a
//! [`Step::Dwell`] (the table is still), and carries a series label so a consumer knows which
//! calibration series a static interval belongs to. Schedules load from TOML or JSON:
//!
//! ```
//! use sins_rig::schedule::{Schedule, Step, PlatformAxis};
//! let s = Schedule::from_toml_str(r#"
//!     [[steps]]
//!     kind = "dwell"
//!     duration_s = 60
//!     series = 1
//!     [[steps]]
//!     kind = "turn"
//!     axis = "Z"
//!     angle_deg = 180
//!     [[steps]]
//!     kind = "dwell"
//!     duration_s = 60
//!     series = 2
//! "#).unwrap();
//! assert_eq!(s, Schedule::two_position(60.0));
//! assert!(matches!(s.steps[1], Step::Turn { axis: PlatformAxis::Z, .. }));
//! ```
//!
//! In a file a turn gives `angle_rad` or `angle_deg` (one of the two), a dwell `duration_s`;
//! `series` defaults to 0 (no series).
//!
//! # Sign convention
//! A positive turn is right-handed about the platform axis, and the platform attitude
//! `P` (`x_p = P x_n`) becomes `ΔC · P` with, for a turn by δ about OZ,
//! `ΔC = [[cos δ, sin δ, 0], [−sin δ, cos δ, 0], [0, 0, 1]]` (the paper's eq. 5) and about OX
//! `ΔC = [[1, 0, 0], [0, cos δ, sin δ], [0, −sin δ, cos δ]]` (eq. 11). With OZ up, a positive
//! turn about OZ moves OX from west toward south (counter-clockwise seen from above).

use std::f64::consts::PI;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{finite, non_negative, RigError};

/// A platform axis of the turntable (the frame OXYZ).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum PlatformAxis {
    /// OX.
    #[serde(alias = "x")]
    X,
    /// OY.
    #[serde(alias = "y")]
    Y,
    /// OZ.
    #[serde(alias = "z")]
    Z,
}

impl PlatformAxis {
    /// 0, 1, 2 for X, Y, Z.
    pub fn index(self) -> usize {
        match self {
            PlatformAxis::X => 0,
            PlatformAxis::Y => 1,
            PlatformAxis::Z => 2,
        }
    }

    /// The paper's turn matrix ΔC(δ) about this axis (`P_new = ΔC P_old`, see the module docs).
    pub fn turn_matrix(self, angle_rad: f64) -> nalgebra::Matrix3<f64> {
        let (s, c) = angle_rad.sin_cos();
        match self {
            PlatformAxis::X => nalgebra::Matrix3::new(1.0, 0.0, 0.0, 0.0, c, s, 0.0, -s, c),
            PlatformAxis::Y => nalgebra::Matrix3::new(c, 0.0, -s, 0.0, 1.0, 0.0, s, 0.0, c),
            PlatformAxis::Z => nalgebra::Matrix3::new(c, s, 0.0, -s, c, 0.0, 0.0, 0.0, 1.0),
        }
    }
}

/// The series label of a step. 0 means "no series" (e.g. the repositioning turn); the paper's
/// series are 1 (gyro calibration, turns about the vertical OZ), 2 (accelerometer calibration,
/// turns about the horizontal OX) and 3 (turns about OZ, then horizontal).
pub type SeriesTag = u8;

/// The label of steps that belong to no series.
pub const NO_SERIES: SeriesTag = 0;

/// One step of a schedule.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "StepRepr", into = "StepRepr")]
pub enum Step {
    /// The table stands still.
    Dwell {
        /// How long [s].
        duration_s: f64,
        /// Calibration series this static interval belongs to.
        series: SeriesTag,
    },
    /// The table turns about a platform axis by a commanded angle.
    Turn {
        /// The platform axis turned about.
        axis: PlatformAxis,
        /// The commanded angle [rad], right-handed about `axis`.
        angle_rad: f64,
        /// Calibration series this turn belongs to.
        series: SeriesTag,
    },
}

impl Step {
    /// A dwell of `duration_s` in `series`.
    pub fn dwell(duration_s: f64, series: SeriesTag) -> Self {
        Step::Dwell { duration_s, series }
    }

    /// A turn about `axis` by `angle_rad` in `series`.
    pub fn turn(axis: PlatformAxis, angle_rad: f64, series: SeriesTag) -> Self {
        Step::Turn {
            axis,
            angle_rad,
            series,
        }
    }

    /// The series label.
    pub fn series(&self) -> SeriesTag {
        match *self {
            Step::Dwell { series, .. } | Step::Turn { series, .. } => series,
        }
    }

    /// Whether the table is still during this step.
    pub fn is_dwell(&self) -> bool {
        matches!(self, Step::Dwell { .. })
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
enum StepKind {
    Dwell,
    Turn,
}

/// The file form of a [`Step`]: a flat table with a `kind`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct StepRepr {
    kind: StepKind,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    duration_s: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    axis: Option<PlatformAxis>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    angle_rad: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    angle_deg: Option<f64>,
    #[serde(default)]
    series: SeriesTag,
}

impl TryFrom<StepRepr> for Step {
    type Error = String;
    fn try_from(r: StepRepr) -> Result<Self, String> {
        match r.kind {
            StepKind::Dwell => {
                if r.axis.is_some() || r.angle_rad.is_some() || r.angle_deg.is_some() {
                    return Err("a dwell takes no axis or angle".into());
                }
                let d = r.duration_s.ok_or("a dwell needs duration_s")?;
                Ok(Step::Dwell {
                    duration_s: d,
                    series: r.series,
                })
            }
            StepKind::Turn => {
                if r.duration_s.is_some() {
                    return Err("a turn takes no duration_s (its duration follows from the \
                                turntable's rate and acceleration limits)"
                        .into());
                }
                let axis = r.axis.ok_or("a turn needs axis (X, Y or Z)")?;
                let a = match (r.angle_rad, r.angle_deg) {
                    (Some(a), None) => a,
                    (None, Some(d)) => d.to_radians(),
                    (Some(_), Some(_)) => {
                        return Err("give angle_rad or angle_deg, not both".into())
                    }
                    (None, None) => return Err("a turn needs angle_rad or angle_deg".into()),
                };
                Ok(Step::Turn {
                    axis,
                    angle_rad: a,
                    series: r.series,
                })
            }
        }
    }
}

impl From<Step> for StepRepr {
    fn from(s: Step) -> Self {
        match s {
            Step::Dwell { duration_s, series } => StepRepr {
                kind: StepKind::Dwell,
                duration_s: Some(duration_s),
                axis: None,
                angle_rad: None,
                angle_deg: None,
                series,
            },
            Step::Turn {
                axis,
                angle_rad,
                series,
            } => StepRepr {
                kind: StepKind::Turn,
                duration_s: None,
                axis: Some(axis),
                angle_rad: Some(angle_rad),
                angle_deg: None,
                series,
            },
        }
    }
}

/// The parameters of the paper's schedule ([`Schedule::paper`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PaperSchedule {
    /// The angle of each turn δ [rad] (paper: π/8).
    pub delta_rad: f64,
    /// Turns per series n (paper: 4).
    pub n: u32,
    /// Dwell at every position [s].
    pub dwell_s: f64,
    /// Whether to add series 3 (turns about OZ, horizontal after series 2).
    pub series3: bool,
    /// Heading of the platform's OX at the start, relative to west, clockwise seen from above
    /// [rad] ("close to west" in the paper: a few degrees).
    pub heading_offset_rad: f64,
    /// Initial pitch of the platform (OX up) [rad].
    pub pitch_offset_rad: f64,
    /// Initial roll of the platform (OY down) [rad].
    pub roll_offset_rad: f64,
}

impl Default for PaperSchedule {
    fn default() -> Self {
        PaperSchedule {
            delta_rad: PI / 8.0,
            n: 4,
            dwell_s: 60.0,
            series3: false,
            heading_offset_rad: 0.0,
            pitch_offset_rad: 0.0,
            roll_offset_rad: 0.0,
        }
    }
}

impl PaperSchedule {
    /// The initial platform attitude of series 1: OX near west, OZ near up, with the offsets.
    pub fn initial_platform(&self) -> crate::turntable::InitialPlatform {
        crate::turntable::InitialPlatform::Euler {
            heading_rad: -PI / 2.0 + self.heading_offset_rad,
            pitch_rad: self.pitch_offset_rad,
            roll_rad: self.roll_offset_rad,
        }
    }
}

/// A sequence of turns and dwells.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Schedule {
    /// The steps, in order.
    pub steps: Vec<Step>,
}

impl Schedule {
    /// A schedule from steps.
    pub fn new(steps: Vec<Step>) -> Self {
        Schedule { steps }
    }

    /// The paper's schedule (method §4), starting with OX near west and OZ up (see
    /// [`PaperSchedule::initial_platform`]):
    ///
    /// 1. series 1: dwell, then n × (turn δ about OZ, dwell) — ends with OX south for δ = π/8,
    ///    n = 4;
    /// 2. repositioning: turn π about OZ (series 0) — OX north;
    /// 3. series 2: dwell, then n × (turn δ about OX, dwell) — ends with OZ horizontal (east);
    /// 4. optionally series 3: dwell, then n × (turn δ about OZ, dwell). Its first dwell is at
    ///    the same position as the last one of series 2 (each series has its own n + 1 dwells).
    pub fn paper(p: PaperSchedule) -> Self {
        let mut steps = Vec::new();
        let series = |steps: &mut Vec<Step>, axis, tag| {
            steps.push(Step::dwell(p.dwell_s, tag));
            for _ in 0..p.n {
                steps.push(Step::turn(axis, p.delta_rad, tag));
                steps.push(Step::dwell(p.dwell_s, tag));
            }
        };
        series(&mut steps, PlatformAxis::Z, 1);
        steps.push(Step::turn(PlatformAxis::Z, PI, NO_SERIES));
        series(&mut steps, PlatformAxis::X, 2);
        if p.series3 {
            series(&mut steps, PlatformAxis::Z, 3);
        }
        Schedule { steps }
    }

    /// The classic two-position alignment: dwell (series 1), turn 180° about OZ, dwell
    /// (series 2).
    pub fn two_position(dwell_s: f64) -> Self {
        Schedule {
            steps: vec![
                Step::dwell(dwell_s, 1),
                Step::turn(PlatformAxis::Z, PI, NO_SERIES),
                Step::dwell(dwell_s, 2),
            ],
        }
    }

    /// Checks every step: durations finite and ≥ 0, angles finite.
    pub fn validate(&self) -> Result<(), RigError> {
        for (i, s) in self.steps.iter().enumerate() {
            match *s {
                Step::Dwell { duration_s, .. } => {
                    non_negative(duration_s, || format!("schedule step {i}: duration_s"))?
                }
                Step::Turn { angle_rad, .. } => {
                    finite(angle_rad, || format!("schedule step {i}: angle_rad"))?
                }
            }
        }
        Ok(())
    }

    /// The number of turn steps.
    pub fn n_turns(&self) -> usize {
        self.steps.iter().filter(|s| !s.is_dwell()).count()
    }

    /// Parse and validate TOML (`[[steps]]` tables, see the module docs).
    pub fn from_toml_str(s: &str) -> Result<Self, RigError> {
        let sch: Schedule = toml::from_str(s).map_err(|e| RigError::Parse {
            format: "toml",
            message: e.to_string(),
        })?;
        sch.validate()?;
        Ok(sch)
    }

    /// Parse and validate JSON (`{"steps": [{"kind": "dwell", "duration_s": 60}, …]}`).
    pub fn from_json_str(s: &str) -> Result<Self, RigError> {
        let sch: Schedule = serde_json::from_str(s).map_err(|e| RigError::Parse {
            format: "json",
            message: e.to_string(),
        })?;
        sch.validate()?;
        Ok(sch)
    }

    /// Read a `.toml` or `.json` file (by extension; anything else is tried as TOML).
    pub fn from_path(path: impl AsRef<Path>) -> Result<Self, RigError> {
        let (text, is_json) = crate::read_text(path.as_ref())?;
        if is_json {
            Self::from_json_str(&text)
        } else {
            Self::from_toml_str(&text)
        }
    }

    /// As TOML.
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).expect("a schedule always serialises")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_schedule_shape() {
        let s = Schedule::paper(PaperSchedule {
            series3: true,
            ..Default::default()
        });
        // 3 series × (1 + 2n) steps + 1 repositioning turn
        assert_eq!(s.steps.len(), 3 * 9 + 1);
        assert_eq!(s.n_turns(), 13);
        assert_eq!(s.steps[9], Step::turn(PlatformAxis::Z, PI, 0));
        let back = Schedule::from_toml_str(&s.to_toml_string()).unwrap();
        assert_eq!(back, s);
        let json = serde_json::to_string(&s).unwrap();
        assert_eq!(Schedule::from_json_str(&json).unwrap(), s);
    }

    #[test]
    fn turn_matrix_matches_paper() {
        let d = 0.3f64;
        let m = PlatformAxis::Z.turn_matrix(d);
        assert_eq!(m[(0, 1)], d.sin());
        assert_eq!(m[(1, 0)], -d.sin());
        let m = PlatformAxis::X.turn_matrix(d);
        assert_eq!(m[(1, 2)], d.sin());
        assert_eq!(m[(2, 1)], -d.sin());
        for a in [PlatformAxis::X, PlatformAxis::Y, PlatformAxis::Z] {
            // ΔC = exp(−δ[e×]): the passive matrix of a right-handed turn
            let mut e = nalgebra::Vector3::zeros();
            e[a.index()] = -d;
            assert!((sins_core::attitude::exp_so3(&e) - a.turn_matrix(d)).norm() < 1e-15);
        }
    }
}
