//! The options of the procedure ([`ProcedureConfig`]): the observation model, the schedule's
//! turns and repositioning, the source of the turns, the parameter scales of the rank
//! decisions, with their checks.

use super::*;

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
    /// bias terms correlated across positions ([`joint`](super#observation-models)).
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
///
/// New options are added without breaking callers (`#[non_exhaustive]`): outside this crate,
/// start from [`ProcedureConfig::default`] and set the fields that differ.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default))]
#[non_exhaustive]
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
    /// `Joint` model (the default): the most Gauss–Newton passes. The solve stops earlier, after
    /// a pass whose step is below a quarter of every unknown's σ (commanded turns) or below
    /// 10⁻⁵ of every unknown's scale. Default 20: the navigation grade stops after two passes,
    /// the tactical after three or four; the MEMS grades, whose large misalignments and scale
    /// factors start far from the solution, need up to ten on the paper's schedule (with the
    /// three passes this limit once was, their attitude was 40–200 σ off).
    pub joint_max_passes: usize,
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
            joint_max_passes: 20,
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
        if cfg.joint_max_passes == 0 || cfg.joint_max_passes > 100 {
            return bad("joint_max_passes", cfg.joint_max_passes as f64);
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
