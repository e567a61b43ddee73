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
mod calibration;
mod config;
mod consistent;
mod error;
mod joint;
mod paper;
mod priors;
mod synthetic_turn;

pub use bound::{cramer_rao_bound, Design};
pub use calibration::{Bound, Calibration, Estimate, SeriesDiagnostics};
pub use config::{
    ObservationModel, ParameterScales, ProcedureConfig, Reposition, SeriesTurns, TurnSource,
};
pub use error::ProcedureError;
pub use joint::{JointWorkspace, MAX_FIXED_POSITIONS, MAX_UNKNOWNS};
pub use priors::{Priors, SensorNoise, TablePrior, TriadNoise};
pub use synthetic_turn::{synthetic_turn, synthetic_turn_along};

use core::fmt;

use nalgebra::{Matrix3, SMatrix, Vector3};

use crate::attitude::{Attitude, AttitudeError, Euler};
use crate::error::Error as AttitudeMathError;
use crate::error::Num;
use crate::filters::BATCH_S;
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

/// The largest angular rate (and rate standard error) a static position's reading may show
/// \[rad/s\]: 57 deg/s, far beyond any gyro bias, far below a turn.
pub const MAX_STATIC_RATE_RAD_S: f64 = 1.0;

/// The largest specific force (and its standard error) a static position's reading may show
/// \[m/s²\]: about 5 g.
pub const MAX_STATIC_SPECIFIC_FORCE_M_S2: f64 = 50.0;

/// The longest averaging interval of one position a reading may state \[s\] (about 11.6 days):
/// a σ that shrinks as 1/√T is silently wrong for a mistyped 1e12 s (issue 29 item 9).
pub const MAX_POSITION_DURATION_S: f64 = 1.0e6;

/// The first field of `r` that no static position can give, with its value (see
/// [`ProcedureError::ImplausibleReading`]); `None` for a plausible reading. Runs after the
/// finiteness check.
fn implausible(r: &PositionReading) -> Option<(&'static str, f64)> {
    if !(r.duration_s > 0.0 && r.duration_s <= MAX_POSITION_DURATION_S) {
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

/// Stored readings and two-vector estimates of the series.
#[derive(Debug, Clone, Copy)]
struct SeriesData {
    readings: [PositionReading; MAX_POSITIONS],
    /// The measured turn before each position (index 0 unused).
    turns: [Option<MeasuredTurn>; MAX_POSITIONS],
    fed: usize,
    max_turn_deviation_rad: f64,
}

/// What a stored reading is before it is fed (never read: see [`Procedure::reset`]).
const NO_READING: PositionReading =
    PositionReading::from_means(crate::filters::ZERO_3, crate::filters::ZERO_3, 0.0);

impl SeriesData {
    /// No reading fed (`const`: [`Procedure::unconfigured`] is built in a `static`).
    const EMPTY: SeriesData = SeriesData {
        readings: [NO_READING; MAX_POSITIONS],
        turns: [None; MAX_POSITIONS],
        fed: 0,
        max_turn_deviation_rad: 0.0,
    };

    /// Back to [`SeriesData::EMPTY`] in place: element by element, so that no copy of the
    /// storage is built on the stack (what an assignment of `EMPTY` may do).
    fn clear(&mut self) {
        self.readings.fill(NO_READING);
        self.turns.fill(None);
        self.fed = 0;
        self.max_turn_deviation_rad = 0.0;
    }
}

/// The options of a procedure (and a controller) that has not been configured: placeholders
/// that are not valid options (every number 0, no turns), for the `const` constructors
/// ([`Procedure::unconfigured`], [`crate::controller::Controller::unconfigured`]). Never used
/// to compute: an unconfigured controller refuses every sample.
pub(crate) const UNCONFIGURED: ProcedureConfig = ProcedureConfig {
    site: Site {
        latitude_rad: 0.0,
        height_m: 0.0,
        gravity_m_s2: 0.0,
    },
    model: ObservationModel::Paper,
    delta_rad: 0.0,
    n_turns: 0,
    series_turns: [None; 3],
    q_sensor_from_platform: crate::filters::ZERO_33,
    series3: false,
    turns: TurnSource::Commanded,
    output_frame: LocalFrame::Onhe,
    two_vector: TwoVectorConfig { min_angle_rad: 0.0 },
    scales: ParameterScales {
        gyro_bias_rad_s: 0.0,
        accel_bias_m_s2: 0.0,
        accel_scale: 0.0,
        attitude_rad: 0.0,
    },
    gyro_floor_rad_s: 0.0,
    accel_floor_m_s2: 0.0,
    gyro_quantization_rad: 0.0,
    accel_quantization_m_s: 0.0,
    paper_rank_rtol: 0.0,
    observability_tol: 0.0,
    iterations: 0,
    joint_max_passes: 0,
    turn_check_rtol: None,
    priors: Priors::none(),
    noise: SensorNoise {
        gyro: TriadNoise::white(0.0),
        accel: TriadNoise::white(0.0),
    },
    reposition: [None; 2],
    report_crlb: false,
};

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
    ///
    /// The procedure is returned by value (its ~37 kB of fixed-size storage): where that must
    /// not pass through the stack (a microcontroller's), [`configure`](Self::configure) one that
    /// exists. The two give the same procedure.
    #[inline]
    pub fn new(cfg: ProcedureConfig) -> Result<Self, ProcedureError> {
        cfg.validate()?;
        Ok(Procedure {
            cfg,
            data: [SeriesData::EMPTY; 3],
            next: Some(PositionTag::new(Series::One, 0)),
        })
    }

    /// A procedure without options ([`UNCONFIGURED`]) that expects nothing
    /// ([`expected`](Self::expected) is `None`): the storage of
    /// [`crate::controller::Controller::unconfigured`], built in `const` context so that it can
    /// live in a `static`; [`configure`](Self::configure) makes it a procedure.
    pub(crate) const fn unconfigured() -> Self {
        Procedure {
            cfg: UNCONFIGURED,
            data: [SeriesData::EMPTY; 3],
            next: None,
        }
    }

    /// Gives this procedure the options `cfg` and forgets every reading: it is then the
    /// procedure [`new`](Self::new) returns for `cfg`, field for field (the stored readings
    /// cleared too, not only their counts as by [`reset`](Self::reset)), built in place.
    ///
    /// Why: `new` returns the procedure by value, and the compiler may build that value on the
    /// stack before moving it where it goes; a `Procedure` in a `static` on a microcontroller is
    /// (re)configured here without a second copy of its storage on the stack.
    ///
    /// Errors: [`ProcedureError::InvalidConfig`] (as `new`); the procedure is then unchanged.
    pub fn configure(&mut self, cfg: ProcedureConfig) -> Result<(), ProcedureError> {
        cfg.validate()?;
        self.install(cfg);
        Ok(())
    }

    /// [`configure`](Self::configure) with options already validated.
    pub(crate) fn install(&mut self, cfg: ProcedureConfig) {
        self.cfg = cfg;
        for d in &mut self.data {
            d.clear();
        }
        self.next = Some(PositionTag::new(Series::One, 0));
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
    /// avoids constructing and moving its fixed-size storage (37 kB on a 32-bit target).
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

    /// The reading fed for `tag` and the turn fed with it (what the controller's byte snapshot
    /// stores to feed a fresh procedure again: `controller::snapshot`).
    pub(crate) fn fed_input(&self, tag: PositionTag) -> (PositionReading, Option<MeasuredTurn>) {
        let d = &self.data[tag.series.index()];
        (d.readings[tag.index], d.turns[tag.index])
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
            self.finish_joint_on_stack()
        } else if self.cfg.report_crlb {
            self.finish_with_bound_on_stack()
        } else {
            self.finish_classic()
        }
    }

    /// The `Joint` model with a workspace on the stack. In a frame of its own, as
    /// [`finish_with_bound_on_stack`](Self::finish_with_bound_on_stack): inlined into
    /// [`finish`](Self::finish), the two made its frame 200 kB on the Cortex-M4F
    /// (`examples/embedded`), which every model's finish then took (the stack pointer of the
    /// `Paper` model went 200 kB down and back, untouched, before its 32 kB solve: an interrupt
    /// there would have pushed its frame 200 kB down).
    #[inline(never)]
    fn finish_joint_on_stack(&self) -> Result<Calibration, ProcedureError> {
        let (out, extra) = joint::solve_on_stack(self)?;
        self.joint_alignment(out, extra)
    }

    /// The `Paper` or `Consistent` model with the bound, from a joint workspace on the stack.
    #[inline(never)]
    fn finish_with_bound_on_stack(&self) -> Result<Calibration, ProcedureError> {
        let mut ws = JointWorkspace::new();
        self.finish_in(&mut ws)
    }

    /// The `Paper` and `Consistent` models without the bound.
    fn finish_classic(&self) -> Result<Calibration, ProcedureError> {
        if let Some(missing) = self.next {
            return Err(ProcedureError::Incomplete { missing });
        }
        let sigma = self.last_reading_sigma();
        // Both models return the cross with the last reading in closed form (the `Paper`
        // model: its gain's columns, paper.rs; the `Consistent` model: P A_lᵀ).
        let (out, cross) = match self.cfg.model {
            ObservationModel::Paper => paper::solve(self)?,
            _ => consistent::solve(self)?,
        };
        let noise = LastReadingNoise { sigma, cross };
        self.final_alignment(out, &noise)
    }

    /// The σ of the last position's reading (`row_sigmas`): rate, specific force.
    fn last_reading_sigma(&self) -> [f64; 6] {
        let last = self.series_run().last().unwrap_or(Series::Two);
        let (sw, sa) = self.row_sigmas(self.reading(last, self.cfg.turns_in(last).n_turns));
        [sw.x, sw.y, sw.z, sa.x, sa.y, sa.z]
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
                    cfg.joint_max_passes = 1;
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
    ///
    /// `σ² = s_w² + floor² + (q/(√6 T))²`: the white noise's share `s_w` of the reading's
    /// standard error `s`; the model's floor; the quantization of the mean over `T` (the
    /// remainders at its two ends, each uniform over a quantum `q`).
    ///
    /// With a white-noise density `N` configured ([`ProcedureConfig::noise`], the datasheet's
    /// or the record's), `s_w² = max(s² − q²/(T_b T), N²/T)` ([`white_share`]): the batch
    /// means (`T_b` = [`BATCH_S`], `T/T_b` of them) of a quantized output scatter by the
    /// quantization of every batch — the difference of the remainders at its ends, less than
    /// a quantum, so less than `q/T_b` — although the carried remainders cancel in the mean
    /// but for its ends (the last term of σ²); and their tick counts can lock to a batch of a
    /// whole number of samples and leave `s` near 0 (a 1″ gyro at 100 Hz: 100 deg/h a tick
    /// per sample, 1 deg/h per 1-s batch), whatever the white noise under the ticks. So the
    /// batch scatter counts only where it exceeds both the most the quantization can put into
    /// it and the white noise's `N/√T`. Without a density `s_w = s`.
    fn row_sigmas(&self, r: &PositionReading) -> (Vector3<f64>, Vector3<f64>) {
        let dur = r.duration_s.max(f64::MIN_POSITIVE);
        // √6 = 2.449…
        let t = dur * 2.449_489_742_783_178;
        let (gq, aq) = (
            self.cfg.gyro_quantization_rad,
            self.cfg.accel_quantization_m_s,
        );
        let (qg, qa) = (gq / t, aq / t);
        let fg2 = self.cfg.gyro_floor_rad_s * self.cfg.gyro_floor_rad_s + qg * qg;
        let fa2 = self.cfg.accel_floor_m_s2 * self.cfg.accel_floor_m_s2 + qa * qa;
        let noise = &self.cfg.noise;
        let (ng, na) = (noise.gyro.white_density, noise.accel.white_density);
        let root_t = math::sqrt(dur);
        let tb_t = dur * BATCH_S;
        let (bg2, ba2) = (gq * gq / tb_t, aq * aq / tb_t);
        let (wg, wa) = (ng / root_t, na / root_t);
        (
            r.rate_std_err_rad_s.map(|s| {
                let s = if ng > 0.0 { white_share(s, bg2, wg) } else { s };
                math::sqrt(s * s + fg2)
            }),
            r.specific_force_std_err_m_s2.map(|s| {
                let s = if na > 0.0 { white_share(s, ba2, wa) } else { s };
                math::sqrt(s * s + fa2)
            }),
        )
    }

    fn final_alignment(
        &self,
        out: SolveOutput,
        noise: &LastReadingNoise,
    ) -> Result<Calibration, ProcedureError> {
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
        let predicted_error_std = self.predicted_error(tag, &attitude, &out, noise, &f)?;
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

    /// 1σ Euler errors of the final alignment: eq. (2) applied to the errors of the
    /// corrected readings of the last position, `δω = e_ω − (Δω̂ − Δω)`,
    /// `δa = e_a − (Δâ − Δa) − diag(C g) (d̂ − d)`, with `e` the noise of that reading itself
    /// (one dwell's white noise and quanta: the two-vector method's own error, which the
    /// calibration does not take out) and its covariance `C` with the estimate's error:
    /// `Cov(δ) = L P Lᵀ + Σ − L C − (L C)ᵀ`. `tag` is the position the final alignment uses
    /// (the last one), named by an error of the error model.
    fn predicted_error(
        &self,
        tag: PositionTag,
        att: &Attitude,
        out: &SolveOutput,
        noise: &LastReadingNoise,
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
        let lc = l * noise.cross;
        let mut cov = l * p * l.transpose() - lc - lc.transpose();
        for (k, s) in noise.sigma.iter().enumerate() {
            cov[(k, k)] += s * s;
        }
        let pe = e * cov * e.transpose();
        Ok(Euler::new(
            math::sqrt(pe[(0, 0)].max(0.0)),
            math::sqrt(pe[(1, 1)].max(0.0)),
            math::sqrt(pe[(2, 2)].max(0.0)),
        ))
    }
}

/// The white noise's share of a reading's standard error `s` ([`Procedure::row_sigmas`]):
/// `√max(s² − b², w²)` where `s > w`, else `w` (exactly: the σ of a reading whose standard
/// error is the white noise's alone, as the readings-level simulation gives it, stays that
/// bit for bit). `b²`: the most a quantum's batch-by-batch share can add to `s²`; `w`: the
/// white noise's `N/√T`. Never below `w`, never above `max(s, w)`.
/// Written once over the lane type: one reading (`f64`) or the lanes of
/// [`batch::PaperBatch`], the same operations.
#[inline(always)]
pub(crate) fn white_share<T: crate::lanes::Lanes>(s: T, b2: T, w: T) -> T {
    T::choose(s.gt(w), || (s * s - b2).max(w * w).sqrt(), || w)
}

/// The noise of the last position's reading, which the final alignment corrects and uses.
#[derive(Debug, Clone, Copy)]
struct LastReadingNoise {
    /// Its σ: rate (3) \[rad/s\], specific force (3) \[m/s²\].
    sigma: [f64; 6],
    /// `Cov(x̂ − x, e)`: the estimate's error of (Δω, Δa, d) against the reading's noise
    /// (rate, specific force) \[SI²\].
    cross: SMatrix<f64, 9, 6>,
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
mod row_sigma_tests {
    use super::*;
    use proptest::prelude::*;

    /// A reading of a 20 s dwell with the given standard errors.
    fn reading(se_rad_s: f64, se_m_s2: f64) -> PositionReading {
        PositionReading {
            rate_std_err_rad_s: Vector3::repeat(se_rad_s),
            specific_force_std_err_m_s2: Vector3::repeat(se_m_s2),
            ..PositionReading::from_means(Vector3::zeros(), Vector3::new(0.0, 0.0, G0), 20.0)
        }
    }

    /// The navigation grade's white noise and quanta (0.002 deg/√h, 5 µg/√Hz, 1″, 10 µm/s).
    fn navigation(cfg: &mut ProcedureConfig) {
        cfg.noise.gyro = TriadNoise::white(0.002 * crate::units::DEG_PER_SQRT_HOUR);
        cfg.noise.accel = TriadNoise::white(5e-6 * G0);
        cfg.gyro_quantization_rad = crate::units::ARCSEC;
        cfg.accel_quantization_m_s = 1e-5;
    }

    /// A gyro whose batch tick counts locked (standard error 0) is weighted by its white noise
    /// and quantum, as one whose batches showed the white noise alone: 0.0268 deg/h and
    /// 0.0204 deg/h over 20 s, 0.0337 deg/h together. Before the floor it had the quantum's
    /// 0.0204 deg/h alone.
    #[test]
    fn a_locked_reading_gets_the_white_noise() {
        let mut cfg = ProcedureConfig::default();
        navigation(&mut cfg);
        let p = Procedure::new(cfg).unwrap();
        let white = cfg.noise.gyro.white_density / 20f64.sqrt();
        let (locked, _) = p.row_sigmas(&reading(0.0, 0.0));
        let (clean, _) = p.row_sigmas(&reading(white, 0.0));
        assert_eq!(locked, clean);
        let sigma = locked.x / DEG_PER_HOUR;
        assert!((sigma - 0.0337).abs() < 2e-4, "{sigma}");
        // A batch scatter of the quantum's largest share over the white noise's is the white
        // noise's: √(s² − q²/(T_b T)) = N/√T.
        let b = cfg.gyro_quantization_rad / (BATCH_S * 20.0).sqrt();
        let (worst, _) = p.row_sigmas(&reading((white * white + b * b).sqrt(), 0.0));
        assert!((worst.x / clean.x - 1.0).abs() < 1e-12);
        // Without a noise model a standard error is taken as it is (0 stays the quantum's).
        let mut bare = cfg;
        bare.noise = SensorNoise::default();
        let (q_only, _) = Procedure::new(bare).unwrap().row_sigmas(&reading(0.0, 0.0));
        let quantum = cfg.gyro_quantization_rad / (6f64.sqrt() * 20.0);
        assert!((q_only.x / quantum - 1.0).abs() < 1e-6);
    }

    proptest! {
        /// The white noise's share of a standard error is never below the white noise's
        /// `N/√T`, never above the larger of the two, and the standard error itself when it
        /// is at or below the white noise's or there is no quantum.
        #[test]
        fn white_share_lies_between_the_floor_and_the_standard_error(
            s in 0.0f64..1e-3,
            w in 0.0f64..1e-3,
            b in 0.0f64..1e-3,
        ) {
            let v = white_share(s, b * b, w);
            prop_assert!(v >= w);
            prop_assert!(v <= s.max(w));
            if s <= w {
                prop_assert_eq!(v, w);
            }
            prop_assert_eq!(white_share(s, 0.0, w), s.max(w));
        }

        /// The reading's σ never falls below what it was without the noise model's floor less
        /// the quantum's batch share, and never below the white noise's and the quantum's.
        #[test]
        fn row_sigmas_stay_above_the_white_noise_and_the_quantum(
            se in 0.0f64..1e-6,
            dur in 10.0f64..600.0,
        ) {
            let mut cfg = ProcedureConfig::default();
            navigation(&mut cfg);
            let p = Procedure::new(cfg).unwrap();
            let mut r = reading(se, se);
            r.duration_s = dur;
            let (g, _) = p.row_sigmas(&r);
            let white = cfg.noise.gyro.white_density / dur.sqrt();
            let quantum = cfg.gyro_quantization_rad / (6f64.sqrt() * dur);
            let least = (white * white + quantum * quantum).sqrt();
            prop_assert!(g.x >= least * (1.0 - 1e-12));
            let b2 = cfg.gyro_quantization_rad.powi(2) / (BATCH_S * dur);
            let reduced = (se * se - b2).max(0.0).sqrt();
            prop_assert!(g.x >= (reduced * reduced + quantum * quantum).sqrt() * (1.0 - 1e-12));
        }
    }
}
