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
use std::fmt;
use std::path::Path;

use serde::{Deserialize, Serialize};
use sins_core::pipeline::{check_position_counts, PipelineError};
use sins_core::procedure::{PositionTag, ProcedureConfig, Series, SeriesTurns};

use crate::error::{in_range, non_negative, RigError};

pub use sins_core::platform::PlatformAxis;

/// The series label of a step: [`SeriesTag::NONE`] (0) for steps in no series (e.g. the
/// repositioning turn); the paper's series are [`SeriesTag::ONE`] (gyro calibration, turns
/// about the vertical OZ), [`SeriesTag::TWO`] (accelerometer calibration, turns about the
/// horizontal OX) and [`SeriesTag::THREE`] (turns about OZ, then horizontal). Other numbers
/// label steps the procedure does not use. In a file it is the plain number (`series = 1`).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default, Serialize, Deserialize,
)]
#[serde(transparent)]
pub struct SeriesTag(pub u8);

impl SeriesTag {
    /// No series.
    pub const NONE: SeriesTag = SeriesTag(0);
    /// Series 1: turns about OZ (gyro calibration).
    pub const ONE: SeriesTag = SeriesTag(1);
    /// Series 2: turns about OX (accelerometer calibration).
    pub const TWO: SeriesTag = SeriesTag(2);
    /// Series 3: turns about OZ after series 2.
    pub const THREE: SeriesTag = SeriesTag(3);

    /// The label as a number (as in a file).
    pub const fn get(self) -> u8 {
        self.0
    }

    /// The procedure's series this label names (`None` for 0 and numbers above 3).
    pub fn series(self) -> Option<Series> {
        match self.0 {
            1..=3 => Series::from_index(usize::from(self.0) - 1),
            _ => None,
        }
    }
}

impl From<u8> for SeriesTag {
    fn from(n: u8) -> Self {
        SeriesTag(n)
    }
}

impl From<SeriesTag> for u8 {
    fn from(t: SeriesTag) -> u8 {
        t.0
    }
}

impl fmt::Display for SeriesTag {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.0)
    }
}

/// The label of steps that belong to no series.
pub const NO_SERIES: SeriesTag = SeriesTag::NONE;

/// The longest dwell of a schedule \[s\] (about 116 days): longer is a typo, not a test.
pub const MAX_DWELL_S: f64 = 1.0e7;

/// The largest |angle| of one turn step \[rad\] (about 160 revolutions).
pub const MAX_TURN_ANGLE_RAD: f64 = 1.0e3;

/// The most turns per series of [`Schedule::paper`] (a schedule of about 3000 steps; the
/// procedure itself uses at most `sins_core::procedure::MAX_TURNS`).
pub const MAX_PAPER_TURNS: u32 = 1000;

/// One step of a schedule.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "StepRepr", into = "StepRepr")]
pub enum Step {
    /// The table stands still.
    Dwell {
        /// How long \[s\].
        duration_s: f64,
        /// Calibration series this static interval belongs to.
        series: SeriesTag,
    },
    /// The table turns about a platform axis by a commanded angle.
    Turn {
        /// The platform axis turned about.
        axis: PlatformAxis,
        /// The commanded angle \[rad\], right-handed about `axis`.
        angle_rad: f64,
        /// Calibration series this turn belongs to.
        series: SeriesTag,
    },
}

impl Step {
    /// A dwell of `duration_s` in `series` (a [`SeriesTag`] or its number).
    pub fn dwell(duration_s: f64, series: impl Into<SeriesTag>) -> Self {
        Step::Dwell {
            duration_s,
            series: series.into(),
        }
    }

    /// A turn about `axis` by `angle_rad` in `series` (a [`SeriesTag`] or its number).
    pub fn turn(axis: PlatformAxis, angle_rad: f64, series: impl Into<SeriesTag>) -> Self {
        Step::Turn {
            axis,
            angle_rad,
            series: series.into(),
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
    /// The angle of each turn δ \[rad\] (paper: π/8).
    pub delta_rad: f64,
    /// Turns per series n (paper: 4).
    pub n: u32,
    /// Dwell at every position \[s\].
    pub dwell_s: f64,
    /// Whether to add series 3 (turns about OZ, horizontal after series 2).
    pub series3: bool,
    /// Heading of the platform's OX at the start, relative to west, clockwise seen from above
    /// \[rad\] ("close to west" in the paper: a few degrees).
    pub heading_offset_rad: f64,
    /// Initial pitch of the platform (OX up) \[rad\].
    pub pitch_offset_rad: f64,
    /// Initial roll of the platform (OY down) \[rad\].
    pub roll_offset_rad: f64,
}

impl PaperSchedule {
    /// Checks every field: 1 ≤ n ≤ [`MAX_PAPER_TURNS`], |δ| ≤ [`MAX_TURN_ANGLE_RAD`], the
    /// dwell within \[0, [`MAX_DWELL_S`]\], the offsets within ±2π. [`Schedule::paper`] of
    /// unchecked parameters may allocate without bound (one step per turn).
    pub fn validate(&self) -> Result<(), RigError> {
        if !(1..=MAX_PAPER_TURNS).contains(&self.n) {
            return Err(RigError::OutOfRange {
                what: "schedule.n".into(),
                value: f64::from(self.n),
                min: 1.0,
                max: f64::from(MAX_PAPER_TURNS),
            });
        }
        in_range(
            self.delta_rad,
            -MAX_TURN_ANGLE_RAD,
            MAX_TURN_ANGLE_RAD,
            || "schedule.delta_rad".into(),
        )?;
        non_negative(self.dwell_s, || "schedule.dwell_s".into())?;
        in_range(self.dwell_s, 0.0, MAX_DWELL_S, || "schedule.dwell_s".into())?;
        for (v, what) in [
            (self.heading_offset_rad, "schedule.heading_offset_rad"),
            (self.pitch_offset_rad, "schedule.pitch_offset_rad"),
            (self.roll_offset_rad, "schedule.roll_offset_rad"),
        ] {
            in_range(v, -2.0 * PI, 2.0 * PI, || what.into())?;
        }
        Ok(())
    }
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
    /// `InitialPlatform::paper` in [`crate::turntable`]):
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
        series(&mut steps, PlatformAxis::Z, SeriesTag::ONE);
        steps.push(Step::turn(PlatformAxis::Z, PI, NO_SERIES));
        series(&mut steps, PlatformAxis::X, SeriesTag::TWO);
        if p.series3 {
            series(&mut steps, PlatformAxis::Z, SeriesTag::THREE);
        }
        Schedule { steps }
    }

    /// The classic two-position alignment: dwell (series 1), turn 180° about OZ, dwell
    /// (series 2).
    pub fn two_position(dwell_s: f64) -> Self {
        Schedule {
            steps: vec![
                Step::dwell(dwell_s, SeriesTag::ONE),
                Step::turn(PlatformAxis::Z, PI, NO_SERIES),
                Step::dwell(dwell_s, SeriesTag::TWO),
            ],
        }
    }

    /// One dwell of `duration_s` and no turns (in no series): a static alignment, or a noise
    /// record.
    pub fn single_dwell(duration_s: f64) -> Self {
        Schedule {
            steps: vec![Step::dwell(duration_s, NO_SERIES)],
        }
    }

    /// Checks every step: durations within \[0, [`MAX_DWELL_S`]\], |angles| at most
    /// [`MAX_TURN_ANGLE_RAD`].
    pub fn validate(&self) -> Result<(), RigError> {
        for (i, s) in self.steps.iter().enumerate() {
            match *s {
                Step::Dwell { duration_s, .. } => {
                    let what = || format!("schedule step {i}: duration_s");
                    non_negative(duration_s, what)?;
                    in_range(duration_s, 0.0, MAX_DWELL_S, what)?
                }
                Step::Turn { angle_rad, .. } => {
                    in_range(angle_rad, -MAX_TURN_ANGLE_RAD, MAX_TURN_ANGLE_RAD, || {
                        format!("schedule step {i}: angle_rad")
                    })?
                }
            }
        }
        Ok(())
    }

    /// The number of turn steps.
    pub fn n_turns(&self) -> usize {
        self.steps.iter().filter(|s| !s.is_dwell()).count()
    }

    /// The procedure position of every step: `Some` for the dwells of series 1, 2 and 3
    /// (numbered in order within their series), `None` for turns and for dwells outside a
    /// series. `sins_core::pipeline::check_positions` checks them against a procedure.
    pub fn position_tags(&self) -> Vec<Option<PositionTag>> {
        let mut count = PositionCounter::default();
        self.steps.iter().map(|s| count.next_tag(s)).collect()
    }

    /// δ, n and whether there is a series 3, as the procedure needs them: the turns of series
    /// 1 about OZ give δ (the first one's angle) and n (their number); those of series 2 about
    /// OX and of series 3 about OZ give each series' own n and δ.
    pub fn procedure_shape(&self) -> ProcedureShape {
        let series_turns = [
            (SeriesTag::ONE, PlatformAxis::Z),
            (SeriesTag::TWO, PlatformAxis::X),
            (SeriesTag::THREE, PlatformAxis::Z),
        ]
        .map(|(tag, ax)| {
            let mut turns = self.steps.iter().filter_map(|s| match *s {
                Step::Turn {
                    angle_rad,
                    series,
                    axis,
                } if series == tag && axis == ax => Some(angle_rad),
                _ => None,
            });
            let delta_rad = turns.next()?;
            Some(SeriesTurns {
                n_turns: 1 + turns.count(),
                delta_rad,
            })
        });
        let first = series_turns[0];
        ProcedureShape {
            delta_rad: first.map(|t| t.delta_rad),
            n_turns: first.map_or(0, |t| t.n_turns),
            series3: self.steps.iter().any(|s| s.series() == SeriesTag::THREE),
            series_turns,
        }
    }

    /// Parse and validate TOML (`[[steps]]` tables, see the module docs).
    pub fn from_toml_str(s: &str) -> Result<Self, RigError> {
        crate::files::from_toml_str(s)
    }

    /// Parse and validate JSON (`{"steps": [{"kind": "dwell", "duration_s": 60}, …]}`).
    pub fn from_json_str(s: &str) -> Result<Self, RigError> {
        crate::files::from_json_str(s)
    }

    /// Read a `.toml` or `.json` file (by extension; anything else is tried as TOML).
    pub fn from_path(path: impl AsRef<Path>) -> Result<Self, RigError> {
        crate::files::from_path(path.as_ref())
    }

    /// As TOML.
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).expect("a schedule always serialises")
    }
}

/// What the procedure needs to know of a schedule ([`Schedule::procedure_shape`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProcedureShape {
    /// The turn angle δ of series 1 \[rad\]; `None` when series 1 has no turn about OZ.
    pub delta_rad: Option<f64>,
    /// Turns per series n (the number of series-1 turns about OZ; 0 without).
    pub n_turns: usize,
    /// Whether any step belongs to series 3.
    pub series3: bool,
    /// The turns of series 1 (about OZ), 2 (about OX) and 3 (about OZ): their number and the
    /// first one's angle; `None` for a series without turns about its axis.
    pub series_turns: [Option<SeriesTurns>; 3],
}

impl ProcedureShape {
    /// Sets δ and n (series 1's, when the schedule gives them), series 3, and the own turns
    /// of series 2 and 3 where they differ from series 1's
    /// ([`ProcedureConfig::series_turns`]) on `cfg`.
    pub fn apply_to(&self, cfg: &mut ProcedureConfig) {
        if let Some(d) = self.delta_rad {
            cfg.delta_rad = d;
            cfg.n_turns = self.n_turns;
        }
        cfg.series3 = self.series3;
        let common = cfg.common_turns();
        cfg.series_turns = self
            .series_turns
            .map(|t| t.filter(|t| self.delta_rad.is_some() && *t != common));
    }
}

/// Numbers the dwells of series 1–3 in schedule order, without allocating (the position of
/// each step, as [`Schedule::position_tags`] gives them).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PositionCounter {
    count: [usize; 3],
}

impl PositionCounter {
    /// The position of `step`, counting it: `Some` for a dwell of series 1, 2 or 3.
    pub fn next_tag(&mut self, step: &Step) -> Option<PositionTag> {
        match *step {
            Step::Dwell { series, .. } => {
                let s = series.series()?;
                let i = self.count[s.index()];
                self.count[s.index()] += 1;
                Some(PositionTag::new(s, i))
            }
            Step::Turn { .. } => None,
        }
    }

    /// The positions counted so far in series 1, 2 and 3.
    pub fn counts(&self) -> [usize; 3] {
        self.count
    }

    /// `sins_core::pipeline::check_position_counts` on the counts.
    pub fn check(&self, cfg: &ProcedureConfig) -> Result<(), PipelineError> {
        check_position_counts(&self.count, cfg)
    }
}

impl crate::files::ConfigFile for Schedule {
    fn check(&self) -> Result<(), RigError> {
        self.validate()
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
    fn axis_and_series_spelling() {
        let s = Schedule::from_toml_str(
            "[[steps]]\nkind = \"turn\"\naxis = \"x\"\nangle_deg = 90\nseries = 2\n",
        )
        .unwrap();
        assert_eq!(
            s.steps[0],
            Step::turn(PlatformAxis::X, PI / 2.0, SeriesTag::TWO)
        );
        let json = serde_json::to_string(&s).unwrap();
        assert!(
            json.contains("\"axis\":\"X\"") && json.contains("\"series\":2"),
            "{json}"
        );
    }

    #[test]
    fn shape_and_tags_of_the_paper_schedule() {
        let s = Schedule::paper(PaperSchedule {
            series3: true,
            ..Default::default()
        });
        let shape = s.procedure_shape();
        assert_eq!(shape.delta_rad, Some(PI / 8.0));
        assert_eq!((shape.n_turns, shape.series3), (4, true));
        let tags = s.position_tags();
        assert_eq!(tags.iter().flatten().count(), 15);
        assert_eq!(tags[0], Some(PositionTag::new(Series::One, 0)));
    }
}
