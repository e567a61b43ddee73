//! The autocalibration + alignment procedure of the paper (method.md §4) as a small state
//! machine fed position by position.
//!
//! 1. **Series 1** — n turns by δ about the platform axis OZ (vertical), starting with OX near
//!    west: gyro calibration (eqs. 3–8).
//! 2. **Series 2** — n turns by δ about OX (horizontal, near north), after a repositioning:
//!    accelerometer calibration (eqs. 9–14).
//! 3. Optional **series 3** — n turns by δ about OZ, horizontal after series 2: the accelerometer
//!    that series 2 cannot reach (the one on the OX turn axis).
//! 4. **Final alignment** — the two-vector method (eq. 1) on the readings of the last position,
//!    corrected with the calibration.
//!
//! The caller (a turntable controller, a log reader, the simulator) feeds one
//! [`PositionReading`] per static position with [`Procedure::feed`], in order, and calls
//! [`Procedure::finish`]. The procedure stores the readings in a fixed array (at most
//! [`MAX_POSITIONS`] per series) and allocates nothing.
//!
//! # Observation models
//! - [`ObservationModel::Paper`]: exactly eqs. (7) and (13), each series solved on its own with
//!   Greville's pseudo-inverse (eqs. 8, 14); series 3, which the paper only mentions, with the
//!   form of eq. (13).
//! - [`ObservationModel::Consistent`]: keeps what the paper drops (method.md §6). All positions
//!   of all series go into one weighted square-root least-squares problem with the unknowns
//!   `Δω (3), Δa (3), d (3), Φ₁ (3), Φ₂ (3), Φ₃ (3)` — the full small-angle error Φ_s of the
//!   initial two-vector estimate of every series (tilts included), with gyro *and*
//!   accelerometer rows at every position — relinearised a few times (Gauss–Newton).
//!
//! # Units of the unknowns and rank decisions
//! Unknowns are solved for in units of their expected size ([`ParameterScales`]) and rows are
//! weighted by the inverse variance of the reading (its standard error, with a floor), so that a
//! rank decision compares like with like: a direction of parameter space is *unobservable* when
//! the data determine it worse than its expected size (`Consistent`: singular value of the
//! scaled, weighted problem below 1), or when Greville's recursion finds its column's
//! residual below [`ProcedureConfig::paper_rank_rtol`] of the matrix norm (`Paper`). An unobservable parameter is reported with
//! `value: None` and is not used to correct the readings.
//!
//! # Sign conventions
//! `C_true = C_est (I + [Φ×])`, Φ = (Φ_N, Φ_H, Φ_E) in ONHE (the paper's ΔL of eq. 6 with
//! Φ = (Δγ, Δψ, Δϑ)); the turn matrices ΔC of eqs. (5) and (11) are passive right-handed
//! rotations of the platform axes, `C_{i+1} = ΔC C_i`.
//!
//! # Examples
//!
//! The Cramér–Rao bound ([`cramer_rao_bound`]) of the paper's schedule for an IMU with white
//! noise only: quadrupling the dwell at every position halves the best 1σ of the gyro biases.
//! (The [`Procedure`] itself is fed readings position by position; see its example.)
//!
//! ```
//! use sins_core::attitude::{Attitude, Euler};
//! use sins_core::frame::LocalFrame;
//! use sins_core::procedure::{cramer_rao_bound, Design, ProcedureConfig, TriadNoise};
//! use sins_core::units::{DEG, DEG_PER_HOUR, DEG_PER_SQRT_HOUR, M_S_PER_SQRT_HOUR};
//!
//! let mut cfg = ProcedureConfig::default(); // δ = π/8, n = 4, series 1 and 2, 60° N
//! cfg.noise.gyro = TriadNoise::white(0.005 * DEG_PER_SQRT_HOUR); // [rad/√s]
//! cfg.noise.accel = TriadNoise::white(0.01 * M_S_PER_SQRT_HOUR); // [m/s/√s]
//! // series 1 starts with OX west, OZ up
//! let c0 = Attitude::from_euler(LocalFrame::Onhe, Euler::new(-90.0 * DEG, 0.0, 0.0)).dcm();
//! let short = cramer_rao_bound(&cfg, &Design::new(c0, 30.0, 10.0))?; // 30 s dwells, 10 s turns
//! let long = cramer_rao_bound(&cfg, &Design::new(c0, 120.0, 10.0))?;
//! let (s, l) = (short.gyro_bias_rad_s[0], long.gyro_bias_rad_s[0]);
//! assert!(s > 0.0 && s < 0.1 * DEG_PER_HOUR);
//! assert!((s / l - 2.0).abs() < 0.1, "{}", s / l);
//! # Ok::<(), sins_core::procedure::ProcedureError>(())
//! ```

pub mod batch;
mod bound;
mod consistent;
mod joint;
mod paper;
mod priors;
mod synthetic_turn;

pub use bound::{cramer_rao_bound, Design};
pub use joint::{JointWorkspace, MAX_FIXED_POSITIONS, MAX_UNKNOWNS};
pub use priors::{Priors, SensorNoise, TablePrior, TriadNoise};
pub use synthetic_turn::{synthetic_turn, synthetic_turn_along};

use core::fmt;

use nalgebra::{Matrix3, SMatrix, Vector3};

use crate::attitude::{Attitude, AttitudeError, Euler};
use crate::error::Error as AttitudeMathError;
use crate::error::Num;
use crate::filters::{MeasuredTurn, PositionReading};
use crate::frame::{LocalFrame, Site};
use crate::lsq::LsqError;
use crate::math;
use crate::platform::PlatformAxis;
use crate::two_vector::{
    two_vector, two_vector_error_jacobian, two_vector_error_model, TwoVectorConfig,
};
use crate::units::{DEG_PER_HOUR, G0};

/// The largest number of turns per series.
pub const MAX_TURNS: usize = 16;
/// The largest number of positions per series (`MAX_TURNS + 1`).
pub const MAX_POSITIONS: usize = MAX_TURNS + 1;

/// A series of turns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum Series {
    /// Series 1: turns about OZ (vertical), gyro calibration.
    One,
    /// Series 2: turns about OX (horizontal), accelerometer calibration.
    Two,
    /// Series 3: turns about OZ, horizontal after series 2.
    Three,
}

impl Series {
    /// 0, 1, 2.
    pub fn index(self) -> usize {
        match self {
            Series::One => 0,
            Series::Two => 1,
            Series::Three => 2,
        }
    }

    /// The series with index 0, 1 or 2.
    pub fn from_index(i: usize) -> Option<Series> {
        match i {
            0 => Some(Series::One),
            1 => Some(Series::Two),
            2 => Some(Series::Three),
            _ => None,
        }
    }

    /// The platform axis the series turns about: OZ for series 1 and 3, OX for series 2.
    pub fn turn_axis(self) -> PlatformAxis {
        match self {
            Series::One | Series::Three => PlatformAxis::Z,
            Series::Two => PlatformAxis::X,
        }
    }

    /// 1, 2 or 3 (as in the paper).
    pub fn number(self) -> u8 {
        self.index() as u8 + 1
    }
}

/// Which position a reading belongs to: the series and the position in it (0 = before the
/// first turn).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct PositionTag {
    /// The series.
    pub series: Series,
    /// 0..=n.
    pub index: usize,
}

impl PositionTag {
    /// `PositionTag { series, index }`.
    pub fn new(series: Series, index: usize) -> Self {
        PositionTag { series, index }
    }
}

impl fmt::Display for PositionTag {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "series {} position {}", self.series.number(), self.index)
    }
}

/// The observation model of the calibration series.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum ObservationModel {
    /// Exactly eqs. (7) and (13), solved with Greville's pseudo-inverse (eqs. 8, 14).
    Paper,
    /// All series in one problem with the full attitude error Φ of every series (the tilt terms
    /// the paper drops), relinearised; each series' attitude is its own unknown.
    Consistent,
    /// One MAP problem over every position: the initial attitude carried through every turn
    /// (commanded with the table's accuracy, or gyro-measured), the whole sensor error model
    /// with datasheet priors, readings weighted by the noise model with the slowly varying
    /// bias terms correlated across positions ([`joint`](self#observation-models)).
    #[default]
    Joint,
}

impl ObservationModel {
    /// `"paper"`, `"consistent"`, `"joint"`.
    pub const fn as_str(self) -> &'static str {
        match self {
            ObservationModel::Paper => "paper",
            ObservationModel::Consistent => "consistent",
            ObservationModel::Joint => "joint",
        }
    }
}

impl core::str::FromStr for ObservationModel {
    type Err = ProcedureError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "paper" => Ok(ObservationModel::Paper),
            "consistent" => Ok(ObservationModel::Consistent),
            "joint" => Ok(ObservationModel::Joint),
            _ => Err(ProcedureError::UnknownName {
                what: "observation model",
            }),
        }
    }
}

/// The turn between two series: `angle_rad` about platform axis `axis`, commanded like the
/// turns inside a series.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Reposition {
    /// The platform axis (serialised as its index 0 = OX, 1 = OY, 2 = OZ, the form of the
    /// configuration dicts; any other index is refused when deserialised).
    #[cfg_attr(feature = "serde", serde(with = "axis_index"))]
    pub axis: PlatformAxis,
    /// Commanded angle \[rad\] (0: the table does not move).
    pub angle_rad: f64,
}

/// Serde of a [`PlatformAxis`] as its index (0, 1, 2), refusing any other index.
#[cfg(feature = "serde")]
mod axis_index {
    use crate::platform::PlatformAxis;

    pub fn serialize<S: serde::Serializer>(a: &PlatformAxis, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_u64(a.index() as u64)
    }

    pub fn deserialize<'de, D: serde::Deserializer<'de>>(d: D) -> Result<PlatformAxis, D::Error> {
        let i = <u64 as serde::Deserialize>::deserialize(d)?;
        usize::try_from(i)
            .ok()
            .and_then(PlatformAxis::from_index)
            .ok_or_else(|| {
                serde::de::Error::custom(crate::platform::InvalidAxisIndex {
                    index: usize::try_from(i).unwrap_or(usize::MAX),
                })
            })
    }
}

/// The turns of one series: their number and angle ([`ProcedureConfig::series_turns`]).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SeriesTurns {
    /// Turns in the series n (1..=[`MAX_TURNS`]); the series has n + 1 positions.
    pub n_turns: usize,
    /// Angle δ of every turn of the series about its axis \[rad\].
    pub delta_rad: f64,
}

/// The expected size of each unknown: the unit in which it is solved for.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default))]
pub struct ParameterScales {
    /// Gyro bias \[rad/s\]. Default 0.01 deg/h (the paper's case).
    pub gyro_bias_rad_s: f64,
    /// Accelerometer bias \[m/s²\]. Default 2·10⁻⁴ g.
    pub accel_bias_m_s2: f64,
    /// Accelerometer scale-factor error \[1\]. Default 10⁻⁵.
    pub accel_scale: f64,
    /// Attitude error of an initial two-vector estimate \[rad\]. Default 1 mrad.
    pub attitude_rad: f64,
}

impl Default for ParameterScales {
    fn default() -> Self {
        ParameterScales {
            gyro_bias_rad_s: 0.01 * DEG_PER_HOUR,
            accel_bias_m_s2: 2e-4 * G0,
            accel_scale: 1e-5,
            attitude_rad: 1e-3,
        }
    }
}

impl TurnSource {
    /// `"commanded"`, `"measured"`.
    pub const fn as_str(self) -> &'static str {
        match self {
            TurnSource::Commanded => "commanded",
            TurnSource::Measured => "measured",
        }
    }
}

impl core::str::FromStr for TurnSource {
    type Err = ProcedureError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "commanded" => Ok(TurnSource::Commanded),
            "measured" => Ok(TurnSource::Measured),
            _ => Err(ProcedureError::UnknownName {
                what: "turn source",
            }),
        }
    }
}

/// Where the attitude change between the positions of a series comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum TurnSource {
    /// The commanded turn ΔC (eq. 5): exact only for a perfect turntable.
    #[default]
    Commanded,
    /// The turn the gyros measured ([`crate::filters::MeasuredTurn`], given with
    /// [`Procedure::feed_with_turn`]), with the Earth's rotation over the turn taken out: the
    /// turntable's angle errors drop out (method.md §6). The `Paper` model keeps the
    /// commanded turns of eq. (5) (the measured ones only feed its turn check).
    Measured,
}

/// Options of the procedure. The defaults are the paper's (δ = π/8, n = 4, Q = E3, 60° N).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default))]
pub struct ProcedureConfig {
    /// Where the rig stands (latitude, gravity).
    pub site: Site,
    /// The observation model.
    pub model: ObservationModel,
    /// Turn angle δ of every turn \[rad\] (of the series without their own in
    /// [`series_turns`](Self::series_turns)). Default π/8.
    pub delta_rad: f64,
    /// Turns per series n (1..=[`MAX_TURNS`]; of the series without their own). Default 4.
    pub n_turns: usize,
    /// The turns of series 1, 2 and 3 where they differ from the common
    /// [`n_turns`](Self::n_turns) and [`delta_rad`](Self::delta_rad) (`None`: the common ones;
    /// [`ProcedureConfig::turns_in`] reads them). Only the `Joint` model and the bound take
    /// series of different shapes: the `Paper` and `Consistent` models' equations (13) are
    /// written for one δ and n, and [`validate`](Self::validate) refuses them anything else.
    /// Default `[None; 3]`.
    pub series_turns: [Option<SeriesTurns>; 3],
    /// Mount matrix Q, platform → sensor: `x_s = Q x_p`. Default identity.
    pub q_sensor_from_platform: Matrix3<f64>,
    /// Whether series 3 is run. Default `false` (the paper's two series).
    pub series3: bool,
    /// Where the attitude change between positions comes from. Default commanded (the paper).
    pub turns: TurnSource,
    /// The local-level frame of the reported attitude. Default ONHE.
    pub output_frame: LocalFrame,
    /// Options of the two-vector method.
    pub two_vector: TwoVectorConfig,
    /// The units the unknowns are solved in.
    pub scales: ParameterScales,
    /// Smallest standard error assumed for a mean gyro reading \[rad/s\] (the accuracy of the
    /// first-order model and of the readings on a noise-free record). Default 10⁻⁵ deg/h.
    pub gyro_floor_rad_s: f64,
    /// Smallest standard error assumed for a mean accelerometer reading \[m/s²\]. Default 10⁻⁷ g.
    pub accel_floor_m_s2: f64,
    /// Quantum (LSB) of the gyro increments \[rad\], 0 if unknown. With the remainder carried
    /// the mean rate over T is off by (r_end − r_start)/T, r uniform within ±LSB/2: an error of
    /// `LSB/(T√6)` that the spread of the readings does not show, added to the row's variance.
    pub gyro_quantization_rad: f64,
    /// Quantum (LSB) of the velocity increments \[m/s\], 0 if unknown (as for the gyros).
    pub accel_quantization_m_s: f64,
    /// `Paper` model: the rank tolerance of Greville's recursion on the scaled H — a column whose
    /// component outside the span of the previous ones is below this fraction of ‖H‖_F is taken
    /// as dependent ([`crate::lsq::greville`]). Default 10⁻⁸: the exact degeneracies of eq. (13)
    /// leave residuals at 10⁻¹⁶, the weakest physical direction (d₂₂ − d₃₃) is at 10⁻³.
    pub paper_rank_rtol: f64,
    /// A parameter is reported unobservable when more than this share of its unit vector lies in
    /// the directions the data do not determine ([`crate::lsq::LsqSolution::null_space_share`]).
    /// Default 0.1: a parameter that leans by less on a weak direction is biased by at most a
    /// tenth of that direction's (unknown) size. Exact zeros of the design (a series not run)
    /// give shares of exactly 0 or 1.
    pub observability_tol: f64,
    /// `Consistent` model: Gauss–Newton relinearisations. Default 3: from the two-vector start
    /// (|Φ| ≈ 10⁻³ rad) the second pass leaves ~10⁻⁹ deg/h in the gyro biases, the third
    /// reaches rounding level, so that the sample path and the readings level agree to it.
    pub iterations: usize,
    /// Relative tolerance of the check that every turn happened: the turn angle measured from
    /// the readings (the rotation of the specific force, or of the horizontal Earth rate for a
    /// vertical turn axis) must be within this fraction of δ. `None` skips the check (for
    /// sensors whose gyro bias is not small against the Earth rate). Default `Some(0.3)`.
    pub turn_check_rtol: Option<f64>,
    /// The datasheet priors of the constant sensor errors and the table's accuracy (`Joint`
    /// model and the bound). Default [`Priors::none`]: biases and accelerometer scale factors
    /// flat, the rest known zero, an exact table.
    pub priors: Priors,
    /// The sensor noise model (`Joint` model and the bound). Default: none — the readings' own
    /// standard errors weight them.
    pub noise: SensorNoise,
    /// The turns between series 1 and 2 and between series 2 and 3 (`Joint` model with
    /// commanded turns). `None`: the series' attitudes are not tied. Default: the paper's
    /// schedule, π about OZ, then no motion.
    pub reposition: [Option<Reposition>; 2],
    /// Whether [`Calibration::crlb`] is computed for the `Paper` and `Consistent` models (one
    /// joint solve, several times the `Paper` model's own cost). The `Joint` model always
    /// reports it. Default `false` (the paper's experiment and its Monte Carlo runs time the
    /// models themselves).
    pub report_crlb: bool,
}

impl Default for ProcedureConfig {
    fn default() -> Self {
        ProcedureConfig {
            // The paper's site, 60° N at sea level, with normal gravity (a valid site by
            // construction, so no check is needed).
            site: Site {
                latitude_rad: 60.0 * crate::units::DEG,
                height_m: 0.0,
                gravity_m_s2: crate::earth::normal_gravity(60.0 * crate::units::DEG, 0.0),
            },
            model: ObservationModel::default(),
            delta_rad: core::f64::consts::FRAC_PI_8,
            n_turns: 4,
            series_turns: [None; 3],
            q_sensor_from_platform: Matrix3::identity(),
            series3: false,
            turns: TurnSource::Commanded,
            output_frame: LocalFrame::Onhe,
            two_vector: TwoVectorConfig::default(),
            scales: ParameterScales::default(),
            gyro_floor_rad_s: 1e-5 * DEG_PER_HOUR,
            accel_floor_m_s2: 1e-7 * G0,
            gyro_quantization_rad: 0.0,
            accel_quantization_m_s: 0.0,
            paper_rank_rtol: 1e-8,
            observability_tol: 0.1,
            iterations: 3,
            turn_check_rtol: Some(0.3),
            priors: Priors::none(),
            noise: SensorNoise {
                gyro: TriadNoise::white(0.0),
                accel: TriadNoise::white(0.0),
            },
            reposition: [
                Some(Reposition {
                    axis: PlatformAxis::Z,
                    angle_rad: core::f64::consts::PI,
                }),
                Some(Reposition {
                    axis: PlatformAxis::Z,
                    angle_rad: 0.0,
                }),
            ],
            report_crlb: false,
        }
    }
}

impl ProcedureConfig {
    /// The turns of `series`: its own ([`series_turns`](Self::series_turns)) or the common n
    /// and δ.
    #[inline]
    pub fn turns_in(&self, series: Series) -> SeriesTurns {
        self.series_turns[series.index()].unwrap_or(self.common_turns())
    }

    /// The common n and δ ([`n_turns`](Self::n_turns), [`delta_rad`](Self::delta_rad)).
    #[inline]
    pub fn common_turns(&self) -> SeriesTurns {
        SeriesTurns {
            n_turns: self.n_turns,
            delta_rad: self.delta_rad,
        }
    }

    /// Whether every series run has the common n and δ (the shape the `Paper` and
    /// `Consistent` models need).
    pub fn uniform_turns(&self) -> bool {
        self.first_other_series().is_none()
    }

    /// The first series run whose turns differ from the common ones.
    fn first_other_series(&self) -> Option<Series> {
        let run = if self.series3 { 3 } else { 2 };
        [Series::One, Series::Two, Series::Three][..run]
            .iter()
            .copied()
            .find(|s| self.turns_in(*s) != self.common_turns())
    }

    /// Checks every option: the error names the first field out of range
    /// ([`ProcedureError::InvalidConfig`]). [`Procedure::new`] calls it.
    pub fn validate(&self) -> Result<(), ProcedureError> {
        let cfg = self;
        let bad = |what, value: f64| Err(ProcedureError::InvalidConfig { what, value });
        // The common turns, then each series' own: 0 < |δ| < π, 1 ≤ n ≤ MAX_TURNS.
        let common = (cfg.common_turns(), ("delta_rad", "n_turns"));
        let own = cfg
            .series_turns
            .iter()
            .flatten()
            .map(|t| (*t, ("series_turns.delta_rad", "series_turns.n_turns")));
        for (t, (what_delta, what_n)) in core::iter::once(common).chain(own) {
            let d = t.delta_rad;
            if !(d.is_finite() && d.abs() > 1e-6 && d.abs() < core::f64::consts::PI) {
                return bad(what_delta, d);
            }
            if t.n_turns == 0 || t.n_turns > MAX_TURNS {
                return bad(what_n, t.n_turns as f64);
            }
        }
        if let Some(s) = cfg.first_other_series() {
            if cfg.model != ObservationModel::Joint {
                return bad(
                    "series_turns: the Paper and Consistent models take one n and δ for every \
                     series (the Joint model takes series of different shapes); it differs in \
                     series",
                    (s.index() + 1) as f64,
                );
            }
        }
        let q = cfg.q_sensor_from_platform;
        if !q.iter().all(|x| x.is_finite()) {
            return bad("q_sensor_from_platform", f64::NAN);
        }
        let dev = (q.transpose() * q - Matrix3::identity())
            .abs()
            .max()
            .max((q.determinant() - 1.0).abs());
        if dev > 1e-9 {
            return bad("q_sensor_from_platform (not a rotation)", dev);
        }
        let s = &cfg.scales;
        for (what, v) in [
            ("scales.gyro_bias_rad_s", s.gyro_bias_rad_s),
            ("scales.accel_bias_m_s2", s.accel_bias_m_s2),
            ("scales.accel_scale", s.accel_scale),
            ("scales.attitude_rad", s.attitude_rad),
            ("gyro_floor_rad_s", cfg.gyro_floor_rad_s),
            ("accel_floor_m_s2", cfg.accel_floor_m_s2),
            ("paper_rank_rtol", cfg.paper_rank_rtol),
            ("observability_tol", cfg.observability_tol),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(what, v);
            }
        }
        for (what, v) in [
            ("gyro_quantization_rad", cfg.gyro_quantization_rad),
            ("accel_quantization_m_s", cfg.accel_quantization_m_s),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(what, v);
            }
        }
        if let Some(t) = cfg.turn_check_rtol {
            if !(t.is_finite() && t > 0.0) {
                return bad("turn_check_rtol", t);
            }
        }
        if let Err((what, v)) = cfg.priors.check() {
            return bad(what, v);
        }
        if let Err((what, v)) = cfg.noise.check() {
            return bad(what, v);
        }
        for r in cfg.reposition.iter().flatten() {
            if !r.angle_rad.is_finite() {
                return bad("reposition.angle_rad", r.angle_rad);
            }
        }
        if cfg.iterations == 0 || cfg.iterations > 20 {
            return bad("iterations", cfg.iterations as f64);
        }
        let a = cfg.two_vector.min_angle_rad;
        if !(a.is_finite() && a > 0.0 && a < core::f64::consts::FRAC_PI_2) {
            return bad("two_vector.min_angle_rad", a);
        }
        cfg.site
            .check_alignable(core::f64::consts::FRAC_PI_2 - cfg.two_vector.min_angle_rad)
            .map_err(|_| ProcedureError::InvalidConfig {
                what: "site.latitude_rad",
                value: cfg.site.latitude_rad,
            })?;
        Ok(())
    }
}

/// The largest angular rate (and rate standard error) a static position's reading may show
/// \[rad/s\]: 57 deg/s, far beyond any gyro bias, far below a turn.
pub const MAX_STATIC_RATE_RAD_S: f64 = 1.0;

/// The largest specific force (and its standard error) a static position's reading may show
/// \[m/s²\]: about 5 g.
pub const MAX_STATIC_SPECIFIC_FORCE_M_S2: f64 = 50.0;

/// The first field of `r` that no static position can give, with its value (see
/// [`ProcedureError::ImplausibleReading`]); `None` for a plausible reading. Runs after the
/// finiteness check.
fn implausible(r: &PositionReading) -> Option<(&'static str, f64)> {
    if !(r.duration_s > 0.0) {
        return Some(("duration_s", r.duration_s));
    }
    let limits = [
        (
            "rate_std_err_rad_s",
            &r.rate_std_err_rad_s,
            MAX_STATIC_RATE_RAD_S,
        ),
        (
            "specific_force_std_err_m_s2",
            &r.specific_force_std_err_m_s2,
            MAX_STATIC_SPECIFIC_FORCE_M_S2,
        ),
    ];
    for (what, v, max) in limits {
        if let Some(x) = v.iter().find(|x| !(**x >= 0.0 && **x <= max)) {
            return Some((what, *x));
        }
    }
    let w = r.rate_rad_s.norm();
    if w > MAX_STATIC_RATE_RAD_S {
        return Some(("|rate_rad_s|", w));
    }
    let f = r.specific_force_m_s2.norm();
    if f > MAX_STATIC_SPECIFIC_FORCE_M_S2 {
        return Some(("|specific_force_m_s2|", f));
    }
    None
}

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
    /// [`MAX_STATIC_RATE_RAD_S`] / [`MAX_STATIC_SPECIFIC_FORCE_M_S2`].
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
                 (need a positive duration, standard errors ≥ 0, |rate| ≤ {MAX_STATIC_RATE_RAD_S} rad/s, \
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

/// One calibrated parameter.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Estimate {
    /// The estimate (SI); `None` when the data cannot determine it and no datasheet prior
    /// does (the `Joint` model with a prior always gives its posterior mean, which is never
    /// worse than the prior's).
    pub value: Option<f64>,
    /// Its standard deviation (SI) from the standard errors of the readings (with the floors of
    /// [`ProcedureConfig`]) and the prior; infinite when unobservable without a prior.
    pub std_dev: f64,
    /// Whether the data determine it (`Joint` model: its posterior variance is below half
    /// its prior's, or below its expected size squared without a prior).
    pub observable: bool,
}

impl Estimate {
    /// An unobservable parameter.
    pub const UNOBSERVABLE: Estimate = Estimate {
        value: None,
        std_dev: f64::INFINITY,
        observable: false,
    };

    /// A parameter the model does not estimate (its prior says it is zero, or the model has
    /// no such unknown): no value, σ 0.
    pub const NOT_ESTIMATED: Estimate = Estimate {
        value: None,
        std_dev: 0.0,
        observable: false,
    };

    /// The value used to correct the readings: the estimate, or 0 when unobservable.
    pub fn correction(&self) -> f64 {
        self.value.unwrap_or(0.0)
    }
}

/// Diagnostics of one series.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SeriesDiagnostics {
    /// The series.
    pub series: Series,
    /// Positions used.
    pub positions: usize,
    /// Numerical rank of the solve the series went into.
    pub rank: usize,
    /// Unknowns of that solve.
    pub unknowns: usize,
    /// Condition number `‖A‖_F·‖A⁺‖_F` of the scaled (weighted) design matrix A of that solve
    /// over the directions it determines (Frobenius norms; between σ₁/σ_r and r·σ₁/σ_r for rank
    /// r). Finite whatever the null space: the unobservable directions are left out.
    pub condition_number: f64,
    /// RMS of the gyro residuals `y − H x` of the series \[rad/s\] (0 for `Paper` series 2 and 3,
    /// whose model has no gyro rows).
    pub gyro_residual_rms_rad_s: f64,
    /// RMS of the accelerometer residuals of the series \[m/s²\] (`Paper` series 1: 0).
    pub accel_residual_rms_m_s2: f64,
    /// The estimated error Φ of the initial two-vector attitude of the series (components not
    /// in the model are 0: the `Paper` model estimates Φ_H in series 1 and Φ_N, Φ_E in series 2).
    pub initial_attitude_error: AttitudeError,
    /// The largest |measured − commanded| turn angle of the series from the readings \[rad\]
    /// (NaN-free: 0 when the turn check is off).
    pub max_turn_deviation_rad: f64,
}

/// The Cramér–Rao bound of the data model: the 1σ that no unbiased estimator of the same
/// readings (with the configured noise model and priors) can beat, for every parameter and
/// for the attitude at the last position. Parameters the model holds at zero have 0.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Bound {
    /// Gyro biases \[rad/s\].
    pub gyro_bias_rad_s: [f64; 3],
    /// Accelerometer biases \[m/s²\].
    pub accel_bias_m_s2: [f64; 3],
    /// Accelerometer scale-factor errors \[1\].
    pub accel_scale: [f64; 3],
    /// Gyro scale-factor errors \[1\].
    pub gyro_scale: [f64; 3],
    /// Gyro misalignments, off-diagonal of K_g − I in the order xy, xz, yx, yz, zx, zy \[rad\].
    pub gyro_misalignment_rad: [f64; 6],
    /// Accelerometer misalignments, same order \[rad\].
    pub accel_misalignment_rad: [f64; 6],
    /// Gyro g-sensitivity G, row-major \[rad/s per m/s²\].
    pub gyro_g_sensitivity: [f64; 9],
    /// Φ = (Φ_N, Φ_H, Φ_E) at the last position \[rad\].
    pub attitude_error_std_rad: Vector3<f64>,
    /// Heading, pitch, roll at the last position \[rad\].
    pub euler_std: Euler,
}

/// The result of the procedure.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Calibration {
    /// The model used.
    pub model: ObservationModel,
    /// Gyro biases Δω in sensor axes \[rad/s\].
    pub gyro_bias_rad_s: [Estimate; 3],
    /// Accelerometer biases Δa in sensor axes \[m/s²\].
    pub accel_bias_m_s2: [Estimate; 3],
    /// Accelerometer scale-factor errors d11, d22, d33 \[1\].
    pub accel_scale: [Estimate; 3],
    /// The final attitude: two-vector method on the corrected readings of the last position,
    /// in [`ProcedureConfig::output_frame`].
    pub attitude: Attitude,
    /// Heading, pitch, roll of [`Calibration::attitude`].
    pub euler: Euler,
    /// Predicted 1σ errors of heading, pitch, roll from the uncertainty of the calibration
    /// (eq. 2 applied to the residual sensor errors; unobservable parameters count with their
    /// expected size, [`ProcedureConfig::scales`]) \[rad\].
    pub predicted_error_std: Euler,
    /// The two-vector attitude from the uncorrected readings of the same position (the known
    /// method, for comparison).
    pub two_vector_attitude: Attitude,
    /// Diagnostics per series (`None` for a series not run).
    pub series: [Option<SeriesDiagnostics>; 3],
    /// Gyro scale-factor errors (diagonal of K_g − I) \[1\] (`Joint` model).
    pub gyro_scale: [Estimate; 3],
    /// Gyro misalignments, off-diagonal of K_g − I in the order xy, xz, yx, yz, zx, zy \[rad\]
    /// (`Joint` model).
    pub gyro_misalignment_rad: [Estimate; 6],
    /// Accelerometer misalignments, same order \[rad\] (`Joint` model).
    pub accel_misalignment_rad: [Estimate; 6],
    /// Gyro g-sensitivity G, row-major \[rad/s per m/s²\] (`Joint` model).
    pub gyro_g_sensitivity: [Estimate; 9],
    /// The Cramér–Rao bound of the data model (`None` when not computed:
    /// [`ProcedureConfig::report_crlb`]).
    pub crlb: Option<Bound>,
}

/// Stored readings and two-vector estimates of the series.
#[derive(Debug, Clone, Copy)]
struct SeriesData {
    readings: [PositionReading; MAX_POSITIONS],
    /// The measured turn before each position (index 0 unused).
    turns: [Option<MeasuredTurn>; MAX_POSITIONS],
    fed: usize,
    max_turn_deviation_rad: f64,
}

impl SeriesData {
    #[inline]
    fn empty() -> Self {
        SeriesData {
            readings: [PositionReading::from_means(Vector3::zeros(), Vector3::zeros(), 0.0);
                MAX_POSITIONS],
            turns: [None; MAX_POSITIONS],
            fed: 0,
            max_turn_deviation_rad: 0.0,
        }
    }
}

/// The procedure: feed it the readings of every position in order, then [`finish`](Self::finish).
///
/// ```
/// use nalgebra::Vector3;
/// use sins_core::prelude::*;
/// use sins_core::procedure::{PositionTag, Procedure, ProcedureConfig, Series};
///
/// let cfg = ProcedureConfig::default();
/// let (g_n, w_n) = (cfg.site.specific_force(LocalFrame::Onhe), cfg.site.earth_rate(LocalFrame::Onhe));
/// // The true platform attitude at the start of series 1: OX west, OZ up (heading 270°).
/// let mut c = Attitude::from_euler(LocalFrame::Onhe, Euler::new(-90.0 * DEG, 0.0, 0.0)).dcm();
/// let bias_w = Vector3::new(0.01, -0.01, 0.01) * DEG_PER_HOUR;
/// let bias_a = Vector3::new(2e-4, 2e-4, -2e-4) * G0;
/// let mut p = Procedure::new(cfg).unwrap();
/// for series in [Series::One, Series::Two] {
///     if series == Series::Two {
///         c = PlatformAxis::Z.turn_matrix(core::f64::consts::PI) * c; // repositioning: OX to the north
///     }
///     for i in 0..=cfg.n_turns {
///         if i > 0 {
///             c = series.turn_axis().turn_matrix(cfg.delta_rad) * c;
///         }
///         let r = PositionReading::from_means(c * w_n + bias_w, c * g_n + bias_a, 60.0);
///         p.feed(PositionTag::new(series, i), &r).unwrap();
///     }
/// }
/// let cal = p.finish().unwrap();
/// let err = cal.gyro_bias_rad_s[2].value.unwrap() - bias_w.z;
/// assert!(err.abs() < 1e-4 * DEG_PER_HOUR);
/// let truth = Attitude::from_dcm(LocalFrame::Onhe, c).unwrap();
/// assert!(cal.attitude.error_to(&truth).vertical_rad().abs() < 0.5 * ARCMIN);
/// # use sins_core::filters::PositionReading;
/// ```
#[derive(Debug, Clone)]
pub struct Procedure {
    cfg: ProcedureConfig,
    data: [SeriesData; 3],
    next: Option<PositionTag>,
}

impl Procedure {
    /// A procedure with the given options. Errors: [`ProcedureError::InvalidConfig`].
    #[inline]
    pub fn new(cfg: ProcedureConfig) -> Result<Self, ProcedureError> {
        cfg.validate()?;
        Ok(Procedure {
            cfg,
            data: [SeriesData::empty(); 3],
            next: Some(PositionTag::new(Series::One, 0)),
        })
    }

    /// The whole procedure in one call: a procedure with `cfg`, fed `readings` in order (each
    /// with the gyro-measured turn since the previous position, if any), finished.
    ///
    /// ```
    /// use nalgebra::Vector3;
    /// use sins_core::filters::PositionReading;
    /// use sins_core::procedure::{Procedure, ProcedureConfig, ProcedureError};
    /// // An empty record is incomplete, and the error names the first missing position.
    /// let none: [(_, PositionReading, _); 0] = [];
    /// let err = Procedure::run(ProcedureConfig::default(), none).unwrap_err();
    /// assert!(matches!(err, ProcedureError::Incomplete { .. }));
    /// # let _ = Vector3::<f64>::zeros();
    /// ```
    pub fn run<I>(cfg: ProcedureConfig, readings: I) -> Result<Calibration, ProcedureError>
    where
        I: IntoIterator<Item = (PositionTag, PositionReading, Option<MeasuredTurn>)>,
    {
        let mut p = Procedure::new(cfg)?;
        for (tag, r, turn) in readings {
            p.feed_with_turn(tag, &r, turn.as_ref())?;
        }
        p.finish()
    }

    /// The options.
    pub fn config(&self) -> &ProcedureConfig {
        &self.cfg
    }

    /// The position expected next (`None` when every position has been fed).
    pub fn expected(&self) -> Option<PositionTag> {
        self.next
    }

    /// Forgets every reading fed so far: the procedure is as new, with the same options.
    ///
    /// O(1): the stored readings past each series' count are never read (a position is only
    /// read after it has been fed again), so only the counts are cleared. Reusing one
    /// `Procedure` this way (e.g. per Monte Carlo trial, or per alignment in flight software)
    /// avoids constructing and moving its ~15 kB of fixed-size storage.
    pub fn reset(&mut self) {
        for d in &mut self.data {
            d.fed = 0;
            d.max_turn_deviation_rad = 0.0;
        }
        self.next = Some(PositionTag::new(Series::One, 0));
    }

    /// Feeds the averaged readings of one static position.
    ///
    /// Errors (the reading is not stored): [`ProcedureError::OutOfOrder`],
    /// [`ProcedureError::NonFinite`], [`ProcedureError::TurnNotDetected`],
    /// [`ProcedureError::MissingTurn`] (with [`TurnSource::Measured`]).
    pub fn feed(
        &mut self,
        tag: PositionTag,
        reading: &PositionReading,
    ) -> Result<(), ProcedureError> {
        self.feed_with_turn(tag, reading, None)
    }

    /// Feeds the readings of one static position with the turn the gyros measured since the
    /// previous position of the series (`None` for position 0).
    ///
    /// Errors: as [`feed`](Self::feed); a measured turn whose angle differs from δ by more than
    /// [`ProcedureConfig::turn_check_rtol`] is [`ProcedureError::TurnNotDetected`].
    pub fn feed_with_turn(
        &mut self,
        tag: PositionTag,
        reading: &PositionReading,
        turn: Option<&MeasuredTurn>,
    ) -> Result<(), ProcedureError> {
        if self.next != Some(tag) {
            return Err(ProcedureError::OutOfOrder {
                expected: self.next,
                got: tag,
            });
        }
        if !reading.is_finite()
            || turn.is_some_and(|t| {
                !t.duration_s.is_finite() || !t.rotation.iter().all(|x| x.is_finite())
            })
        {
            return Err(ProcedureError::NonFinite { position: tag });
        }
        if let Some((what, value)) = implausible(reading) {
            return Err(ProcedureError::ImplausibleReading {
                position: tag,
                what,
                value,
            });
        }
        if tag.index > 0 && turn.is_none() && self.cfg.turns == TurnSource::Measured {
            return Err(ProcedureError::MissingTurn { position: tag });
        }
        let k = tag.series.index();
        let turns = self.cfg.turns_in(tag.series);
        let mut deviation = 0.0;
        if tag.index > 0 {
            if let Some(rtol) = self.cfg.turn_check_rtol {
                let prev = &self.data[k].readings[tag.index - 1];
                let measured = match turn {
                    Some(t) => Some(self.gyro_turn_angle(tag.series, t)),
                    None => self.measured_turn(tag.series, prev, reading),
                };
                if let Some(measured) = measured {
                    deviation = (measured - turns.delta_rad).abs();
                    if deviation > rtol * turns.delta_rad.abs() {
                        return Err(ProcedureError::TurnNotDetected {
                            position: tag,
                            expected_rad: turns.delta_rad,
                            measured_rad: measured,
                        });
                    }
                }
            }
        }
        let d = &mut self.data[k];
        d.max_turn_deviation_rad = d.max_turn_deviation_rad.max(deviation);
        d.readings[tag.index] = *reading;
        // Position 0 of series 2 and 3 may come with the turn since the previous series (the
        // joint model ties the series with it); series 1 position 0 has none.
        d.turns[tag.index] = if tag.index > 0 || tag.series != Series::One {
            turn.copied()
        } else {
            None
        };
        d.fed = tag.index + 1;
        self.next = if tag.index < turns.n_turns {
            Some(PositionTag::new(tag.series, tag.index + 1))
        } else {
            match tag.series {
                Series::One => Some(PositionTag::new(Series::Two, 0)),
                Series::Two if self.cfg.series3 => Some(PositionTag::new(Series::Three, 0)),
                _ => None,
            }
        };
        Ok(())
    }

    /// The signed angle of a gyro-measured turn about the series' axis, with the Earth's
    /// rotation taken out.
    fn gyro_turn_angle(&self, series: Series, t: &MeasuredTurn) -> f64 {
        let q = self.cfg.q_sensor_from_platform;
        // The platform-axes turn: ΔC = Qᵀ G Q (Earth rotation over T is below 1e-3 rad and
        // about another axis; it does not bias the angle about the turn axis to first order).
        let dc = q.transpose() * t.rotation * q;
        let r = crate::attitude::log_so3(&dc.transpose());
        r[series.turn_axis().index()]
    }

    /// The signed turn angle about the series' axis between two readings, from the vector that
    /// turns with the platform: the specific force for a horizontal axis, the Earth rate for a
    /// vertical one. `None` when that vector's component across the axis is too small or too
    /// noisy to measure δ.
    fn measured_turn(
        &self,
        series: Series,
        a: &PositionReading,
        b: &PositionReading,
    ) -> Option<f64> {
        let axis_p = Vector3::ith(series.turn_axis().index(), 1.0);
        let axis_s = self.cfg.q_sensor_from_platform * axis_p;
        let g = self.cfg.site.gravity_m_s2;
        let f_along = a.specific_force_m_s2.normalize().dot(&axis_s).abs();
        let (va, vb, ea, eb) = if f_along < 0.7 {
            (
                a.specific_force_m_s2,
                b.specific_force_m_s2,
                a.specific_force_std_err_m_s2,
                b.specific_force_std_err_m_s2,
            )
        } else {
            (
                a.rate_rad_s,
                b.rate_rad_s,
                a.rate_std_err_rad_s,
                b.rate_std_err_rad_s,
            )
        };
        let pa = va - axis_s * axis_s.dot(&va);
        let pb = vb - axis_s * axis_s.dot(&vb);
        let (na, nb) = (pa.norm(), pb.norm());
        let scale = if f_along < 0.7 {
            0.05 * g
        } else {
            0.2 * self.cfg.site.horizontal_earth_rate()
        };
        if na < scale || nb < scale {
            return None;
        }
        // 1σ of the angle from the standard errors; too noisy to judge δ → no verdict.
        let sigma = math::sqrt((ea.norm_squared()) / (na * na) + eb.norm_squared() / (nb * nb));
        if sigma > 0.1 * self.cfg.turns_in(series).delta_rad.abs() {
            return None;
        }
        // Passive turn by +δ: the fixed vector appears to turn by −δ in platform (sensor) axes.
        let sin = axis_s.dot(&pb.cross(&pa));
        let cos = pa.dot(&pb);
        Some(math::atan2(sin, cos))
    }

    /// Runs the calibration and the final alignment on the readings fed.
    ///
    /// Errors: [`ProcedureError::Incomplete`] (naming the first missing position),
    /// [`ProcedureError::Alignment`], [`ProcedureError::LeastSquares`].
    pub fn finish(&self) -> Result<Calibration, ProcedureError> {
        if let Some(missing) = self.next {
            return Err(ProcedureError::Incomplete { missing });
        }
        // A joint workspace only where a joint solve runs (zeroing one would cost the `Paper`
        // model more than its own solve); the joint model's own is sized for its problem.
        if self.cfg.model == ObservationModel::Joint {
            let (out, extra) = joint::solve_on_stack(self)?;
            self.joint_alignment(out, extra)
        } else if self.cfg.report_crlb {
            let mut ws = JointWorkspace::new();
            self.finish_in(&mut ws)
        } else {
            self.finish_classic()
        }
    }

    /// The `Paper` and `Consistent` models without the bound.
    fn finish_classic(&self) -> Result<Calibration, ProcedureError> {
        if let Some(missing) = self.next {
            return Err(ProcedureError::Incomplete { missing });
        }
        let out = match self.cfg.model {
            ObservationModel::Paper => paper::solve(self)?,
            _ => consistent::solve(self)?,
        };
        self.final_alignment(out)
    }

    /// [`finish`](Self::finish) with a caller-owned workspace for the joint solve (about 150 kB:
    /// reuse one across runs, or keep it off a small stack).
    pub fn finish_in(&self, ws: &mut JointWorkspace) -> Result<Calibration, ProcedureError> {
        if let Some(missing) = self.next {
            return Err(ProcedureError::Incomplete { missing });
        }
        match self.cfg.model {
            ObservationModel::Joint => {
                let (out, extra) = joint::solve(self, ws)?;
                self.joint_alignment(out, extra)
            }
            _ => {
                let mut cal = self.finish_classic()?;
                if self.cfg.report_crlb {
                    // The bound of the data model does not depend on the estimator.
                    let mut cfg = self.cfg;
                    cfg.iterations = 1;
                    let p = Procedure {
                        cfg,
                        ..self.clone()
                    };
                    cal.crlb = joint::solve(&p, ws).ok().map(|(_, e)| e.bound);
                }
                Ok(cal)
            }
        }
    }

    /// The `Joint` model's result: the attitude of the last position from the chain.
    fn joint_alignment(
        &self,
        out: SolveOutput,
        extra: joint::JointExtra,
    ) -> Result<Calibration, ProcedureError> {
        let last = self.series_run().last().unwrap_or(Series::Two);
        let n_last = self.cfg.turns_in(last).n_turns;
        let tag = PositionTag::new(last, n_last);
        let r = self.reading(last, n_last);
        let frame = self.cfg.output_frame;
        let attitude =
            Attitude::from_dcm_unchecked(LocalFrame::Onhe, extra.attitude).in_frame(frame);
        let raw = two_vector(
            &r.specific_force_m_s2,
            &r.rate_rad_s,
            frame,
            &self.cfg.two_vector,
        )
        .map_err(|source| ProcedureError::Alignment {
            position: tag,
            source,
        })?;
        Ok(Calibration {
            model: self.cfg.model,
            gyro_bias_rad_s: out.gyro_bias,
            accel_bias_m_s2: out.accel_bias,
            accel_scale: out.accel_scale,
            euler: attitude.euler(),
            attitude,
            predicted_error_std: extra.bound.euler_std,
            two_vector_attitude: raw,
            series: out.series,
            gyro_scale: extra.gyro_scale,
            gyro_misalignment_rad: extra.gyro_misalignment,
            accel_misalignment_rad: extra.accel_misalignment,
            gyro_g_sensitivity: extra.g_sensitivity,
            crlb: Some(extra.bound),
        })
    }

    /// The series run, in order.
    fn series_run(&self) -> impl Iterator<Item = Series> + '_ {
        [Series::One, Series::Two, Series::Three]
            .into_iter()
            .filter(move |s| *s != Series::Three || self.cfg.series3)
    }

    fn reading(&self, series: Series, i: usize) -> &PositionReading {
        &self.data[series.index()].readings[i]
    }

    /// The two-vector attitude (ONHE → sensor) from the readings of a position.
    fn two_vector_at(
        &self,
        tag: PositionTag,
        r: &PositionReading,
    ) -> Result<Matrix3<f64>, ProcedureError> {
        two_vector(
            &r.specific_force_m_s2,
            &r.rate_rad_s,
            LocalFrame::Onhe,
            &self.cfg.two_vector,
        )
        .map(|a| a.dcm())
        .map_err(|source| ProcedureError::Alignment {
            position: tag,
            source,
        })
    }

    /// The predicted attitudes Ĉ_i (ONHE → sensor) of the positions of a series from the
    /// estimate Ĉ_0 at its position 0, and the accumulated Earth rotation E_i since position 0
    /// (identity for commanded turns).
    ///
    /// Commanded (eq. 5): `Ĉ_i = Q ΔC Qᵀ Ĉ_{i−1}`. Measured: `Ĉ_i = G_i Ĉ_{i−1} exp([ω_n×] T_i)`,
    /// where an initial error Φ becomes `E_iᵀ Φ` at position i.
    /// `gyro_bias_rad_s`: the current estimate of the gyro bias, taken out of measured turns.
    fn predicted_chain(
        &self,
        series: Series,
        c0: &Matrix3<f64>,
        gyro_bias_rad_s: &Vector3<f64>,
    ) -> ([Matrix3<f64>; MAX_POSITIONS], [Matrix3<f64>; MAX_POSITIONS]) {
        let q = self.cfg.q_sensor_from_platform;
        let turns = self.cfg.turns_in(series);
        let step = q * series.turn_axis().turn_matrix(turns.delta_rad) * q.transpose();
        let w_n = self.cfg.site.earth_rate(LocalFrame::Onhe);
        let mut c = [*c0; MAX_POSITIONS];
        let mut e = [Matrix3::identity(); MAX_POSITIONS];
        for i in 1..=turns.n_turns {
            // The Paper model is eq. (5) as printed: commanded turns whatever `turns` says (its
            // eqs. 7 and 13 have no room for the Earth's rotation over a measured turn, and its
            // rank decisions break on the chain that carries it).
            let measured = self.cfg.model != ObservationModel::Paper;
            match (self.cfg.turns, self.data[series.index()].turns[i]) {
                (TurnSource::Measured, Some(t)) if measured => {
                    let ei = crate::attitude::exp_so3(&(w_n * t.duration_s));
                    c[i] = t.corrected(gyro_bias_rad_s) * c[i - 1] * ei;
                    e[i] = e[i - 1] * ei;
                }
                _ => {
                    c[i] = step * c[i - 1];
                    e[i] = e[i - 1];
                }
            }
        }
        (c, e)
    }

    /// Standard errors of a reading with the floors and the quantization of the means:
    /// (gyro, accel) per axis.
    fn row_sigmas(&self, r: &PositionReading) -> (Vector3<f64>, Vector3<f64>) {
        // √6 = 2.449…
        let t = r.duration_s.max(f64::MIN_POSITIVE) * 2.449_489_742_783_178;
        let qg = self.cfg.gyro_quantization_rad / t;
        let qa = self.cfg.accel_quantization_m_s / t;
        let fg2 = self.cfg.gyro_floor_rad_s * self.cfg.gyro_floor_rad_s + qg * qg;
        let fa2 = self.cfg.accel_floor_m_s2 * self.cfg.accel_floor_m_s2 + qa * qa;
        (
            r.rate_std_err_rad_s.map(|s| math::sqrt(s * s + fg2)),
            r.specific_force_std_err_m_s2
                .map(|s| math::sqrt(s * s + fa2)),
        )
    }

    fn final_alignment(&self, out: SolveOutput) -> Result<Calibration, ProcedureError> {
        let last = self.series_run().last().unwrap_or(Series::Two);
        let n_last = self.cfg.turns_in(last).n_turns;
        let tag = PositionTag::new(last, n_last);
        let r = self.reading(last, n_last);
        let mut w = r.rate_rad_s;
        let mut f = r.specific_force_m_s2;
        for j in 0..3 {
            w[j] -= out.gyro_bias[j].correction();
            f[j] =
                (f[j] - out.accel_bias[j].correction()) / (1.0 + out.accel_scale[j].correction());
        }
        let frame = self.cfg.output_frame;
        let tv = &self.cfg.two_vector;
        let attitude =
            two_vector(&f, &w, frame, tv).map_err(|source| ProcedureError::Alignment {
                position: tag,
                source,
            })?;
        let raw =
            two_vector(&r.specific_force_m_s2, &r.rate_rad_s, frame, tv).map_err(|source| {
                ProcedureError::Alignment {
                    position: tag,
                    source,
                }
            })?;
        let predicted_error_std = self.predicted_error(tag, &attitude, &out, &f)?;
        Ok(Calibration {
            model: self.cfg.model,
            gyro_bias_rad_s: out.gyro_bias,
            accel_bias_m_s2: out.accel_bias,
            accel_scale: out.accel_scale,
            euler: attitude.euler(),
            attitude,
            predicted_error_std,
            two_vector_attitude: raw,
            series: out.series,
            gyro_scale: [Estimate::NOT_ESTIMATED; 3],
            gyro_misalignment_rad: [Estimate::NOT_ESTIMATED; 6],
            accel_misalignment_rad: [Estimate::NOT_ESTIMATED; 6],
            gyro_g_sensitivity: [Estimate::NOT_ESTIMATED; 9],
            crlb: None,
        })
    }

    /// 1σ Euler errors of the final alignment: eq. (2) applied to the residual errors of the
    /// corrected readings, `δω = Δω − Δω̂`, `δa = Δa − Δâ + diag(C g) (d − d̂)`. `tag` is the
    /// position the final alignment uses (the last one), named by an error of the error model.
    fn predicted_error(
        &self,
        tag: PositionTag,
        att: &Attitude,
        out: &SolveOutput,
        f_s: &Vector3<f64>,
    ) -> Result<Euler, ProcedureError> {
        let s = &self.cfg.scales;
        // Covariance of (Δω, Δa, d), unobservable parameters with their expected size.
        let mut p = out.covariance;
        let ests = [out.gyro_bias, out.accel_bias, out.accel_scale];
        let sizes = [s.gyro_bias_rad_s, s.accel_bias_m_s2, s.accel_scale];
        for (b, (e, size)) in ests.iter().zip(sizes).enumerate() {
            for j in 0..3 {
                if !e[j].observable {
                    let k = 3 * b + j;
                    for m in 0..9 {
                        p[(k, m)] = 0.0;
                        p[(m, k)] = 0.0;
                    }
                    p[(k, k)] = size * size;
                }
            }
        }
        // L: (Δω, Δa, d) → (δω, δa) at the last position.
        let mut l = SMatrix::<f64, 6, 9>::zeros();
        for j in 0..3 {
            l[(j, j)] = 1.0;
            l[(3 + j, 3 + j)] = 1.0;
            l[(3 + j, 6 + j)] = f_s[j];
        }
        // E: (δa, δω) → Euler errors, from the linear error model of eq. (2).
        let mut e = SMatrix::<f64, 3, 6>::zeros();
        let alignment = |source| ProcedureError::Alignment {
            position: tag,
            source,
        };
        if let Some(k) = att.euler_error_jacobian() {
            let j = two_vector_error_jacobian(att, &self.cfg.site, &self.cfg.two_vector)
                .map_err(alignment)?;
            let kj = k * j;
            // Columns of `kj`: (δa, δω); of `e`: (δω, δa).
            e.fixed_columns_mut::<3>(0)
                .copy_from(&kj.fixed_columns::<3>(3));
            e.fixed_columns_mut::<3>(3)
                .copy_from(&kj.fixed_columns::<3>(0));
        } else {
            // At gimbal lock the Euler errors are not linear in Φ: eq. (2) column by column.
            let z = Vector3::zeros();
            for j in 0..6 {
                let mut v = Vector3::zeros();
                v[j % 3] = 1.0;
                let (dw, da) = if j < 3 { (v, z) } else { (z, v) };
                let m = two_vector_error_model(att, &self.cfg.site, &da, &dw, &self.cfg.two_vector)
                    .map_err(alignment)?;
                e.set_column(j, &m.euler.to_vector());
            }
        }
        let el = e * l;
        let pe = el * p * el.transpose();
        Ok(Euler::new(
            math::sqrt(pe[(0, 0)].max(0.0)),
            math::sqrt(pe[(1, 1)].max(0.0)),
            math::sqrt(pe[(2, 2)].max(0.0)),
        ))
    }
}

/// What a model hands to the final alignment.
#[derive(Debug, Clone, Copy)]
struct SolveOutput {
    gyro_bias: [Estimate; 3],
    accel_bias: [Estimate; 3],
    accel_scale: [Estimate; 3],
    /// Covariance of (Δω, Δa, d) \[SI²\] (entries of unobservable parameters meaningless).
    covariance: SMatrix<f64, 9, 9>,
    series: [Option<SeriesDiagnostics>; 3],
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
}
