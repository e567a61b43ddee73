//! The scenario: everything that defines a run, in a file-friendly form (TOML / JSON) —
//! including, optionally, the motion of the base the rig stands on (`base`, [`super::base`]).
//!
//! # Examples
//!
//! A scenario survives a round trip through TOML, and its duration is that of its schedule:
//!
//! ```
//! use sins_rig::prelude::*;
//!
//! let sc = Scenario::paper(ImuErrors::navigation_grade(), PaperSchedule::default());
//! let back = Scenario::from_toml_str(&sc.to_toml_string()?)?;
//! assert_eq!(back, sc);
//! // 10 dwells of 60 s, 8 turns of 22.5° (3.25 s each) and one of 180° (19 s) at 10 deg/s
//! assert!((sc.duration_s() - (600.0 + 8.0 * 3.25 + 19.0)).abs() < 1e-9);
//! // a bad value is refused on reading
//! let bad = sc.to_toml_string()?.replace("sample_rate_hz = 100.0", "sample_rate_hz = -1.0");
//! assert!(Scenario::from_toml_str(&bad).is_err());
//! # Ok::<(), RigError>(())
//! ```

use std::path::Path;

use nalgebra::Matrix3;
use serde::{Deserialize, Serialize};
use sins_core::frame::Site;

use super::base::BaseMotion;
use crate::error::{non_negative, RigError};
use crate::imu::ImuErrors;
use crate::schedule::{PaperSchedule, Schedule, Step};
use crate::turntable::{InitialPlatform, Turntable};

/// Everything that defines a run: a file holding a scenario reproduces it exactly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// The site (in a file: `latitude_rad` or `latitude_deg`, `height_m`, optional
    /// `gravity_m_s2`; checked on reading, [`Site`]).
    pub site: Site,
    /// The IMU error model (before the per-trial draws).
    #[serde(default)]
    pub imu: ImuErrors,
    /// The turntable.
    #[serde(default)]
    pub turntable: Turntable,
    /// The schedule.
    pub schedule: Schedule,
    /// The nominal initial platform attitude (the base errors of the turntable act on it).
    #[serde(default)]
    pub initial_platform: InitialPlatform,
    /// Output rate \[Hz\] (typically 1 … 2000).
    pub sample_rate_hz: f64,
    /// The Monte Carlo seed.
    #[serde(default)]
    pub seed: u64,
    /// The trial number (see [`seed_for_trial`](super::seed_for_trial)).
    #[serde(default)]
    pub trial: u64,
    /// The motion of the base the rig stands on ([`super::base`]): angular sway, tilt drift,
    /// translational vibration. `None` (the default, and absent from a file) is a fixed base.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub base: Option<BaseMotion>,
}

/// The highest accepted sample rate \[Hz\].
pub const MAX_SAMPLE_RATE_HZ: f64 = 1.0e5;

/// The lowest accepted sample rate \[Hz\]: a strapdown IMU below one sample a second cannot
/// follow a turn, and a rate of 1e-300 wrote a log without a sample (issue 29 item 9).
pub const MIN_SAMPLE_RATE_HZ: f64 = 1.0;

impl Scenario {
    /// The paper's case: φ = 60°, height 0, Q = I, an ideal turntable (10 deg/s, 10 deg/s²), the
    /// paper's schedule and initial attitude from `p`, 100 Hz, seed 0.
    pub fn paper(imu: ImuErrors, p: PaperSchedule) -> Self {
        Scenario {
            site: Site::new(60f64.to_radians(), 0.0).expect("60° N at sea level is a valid site"),
            imu,
            turntable: Turntable::ideal(),
            schedule: Schedule::paper(p),
            initial_platform: InitialPlatform::paper(&p),
            sample_rate_hz: 100.0,
            seed: 0,
            trial: 0,
            base: None,
        }
    }

    /// A static alignment on a disturbed base, after the real record
    /// `psins-lasergyro/lasergyro.imu`: φ = 34.246°, height 380 m, an ideal table standing
    /// still (one dwell of `duration_s`, no turns) with the sensor at heading 90.6°, pitch 0.8°,
    /// roll 0.3° (forward, left, up axes), the base [`BaseMotion::vehicle_idling`], 100 Hz,
    /// seed 0.
    pub fn disturbed_base(imu: ImuErrors, duration_s: f64) -> Self {
        Scenario {
            site: Site::new(34.246f64.to_radians(), 380.0)
                .expect("34.246° N at 380 m is a valid site"),
            imu,
            turntable: Turntable::ideal(),
            schedule: Schedule::single_dwell(duration_s),
            initial_platform: InitialPlatform::Euler {
                heading_rad: 90.6f64.to_radians(),
                pitch_rad: 0.8f64.to_radians(),
                roll_rad: 0.3f64.to_radians(),
            },
            sample_rate_hz: 100.0,
            seed: 0,
            trial: 0,
            base: Some(BaseMotion::vehicle_idling()),
        }
    }

    /// Whether the base moves ([`BaseMotion::is_still`] otherwise, or no base).
    pub fn has_moving_base(&self) -> bool {
        self.base.as_ref().is_some_and(|b| !b.is_still())
    }

    /// The same scenario as Monte Carlo trial `trial`.
    pub fn with_trial(&self, trial: u64) -> Self {
        Scenario {
            trial,
            ..self.clone()
        }
    }

    /// Checks everything (the simulator's constructor calls this).
    pub fn validate(&self) -> Result<(), RigError> {
        self.checked().map(|_| ())
    }

    /// [`Self::validate`], returning what the checks computed: the site and the realised
    /// initial platform attitude (so a trial's set-up computes them once).
    pub(crate) fn checked(&self) -> Result<(Site, Matrix3<f64>), RigError> {
        self.site.validate()?;
        let site = self.site;
        self.imu.validate()?;
        self.turntable.validate()?;
        self.schedule.validate()?;
        let p0 = self.turntable.initial_platform(&self.initial_platform)?;
        non_negative(self.sample_rate_hz, || "sample_rate_hz".into())?;
        if !(MIN_SAMPLE_RATE_HZ..=MAX_SAMPLE_RATE_HZ).contains(&self.sample_rate_hz) {
            return Err(RigError::OutOfRange {
                what: "sample_rate_hz".into(),
                value: self.sample_rate_hz,
                min: MIN_SAMPLE_RATE_HZ,
                max: MAX_SAMPLE_RATE_HZ,
            });
        }
        if let Some(b) = &self.base {
            b.validate(self.sample_rate_hz)?;
        }
        Ok((site, p0))
    }

    /// The duration of the schedule \[s\].
    pub fn duration_s(&self) -> f64 {
        self.schedule
            .steps
            .iter()
            .map(|s| match *s {
                Step::Dwell { duration_s, .. } => duration_s,
                Step::Turn { angle_rad, .. } => self.turntable.profile(angle_rad).duration_s(),
            })
            .sum()
    }

    /// Parse and validate TOML.
    pub fn from_toml_str(s: &str) -> Result<Self, RigError> {
        crate::files::from_toml_str(s)
    }

    /// Parse and validate JSON.
    pub fn from_json_str(s: &str) -> Result<Self, RigError> {
        crate::files::from_json_str(s)
    }

    /// Read a `.toml` or `.json` file (by extension; anything else is tried as TOML).
    pub fn from_path(path: impl AsRef<Path>) -> Result<Self, RigError> {
        crate::files::from_path(path.as_ref())
    }

    /// As TOML.
    pub fn to_toml_string(&self) -> Result<String, RigError> {
        toml::to_string(self).map_err(|e| RigError::Parse {
            format: "toml",
            message: e.to_string(),
        })
    }

    /// As pretty JSON.
    pub fn to_json_string(&self) -> Result<String, RigError> {
        serde_json::to_string_pretty(self).map_err(|e| RigError::Parse {
            format: "json",
            message: e.to_string(),
        })
    }
}

impl Scenario {
    /// The procedure's configuration for this scenario, on top of `base` (model, turn source,
    /// output frame …): the site, the mount, δ, n and series 3 of the schedule, the turns
    /// between series, the IMU's quanta, its datasheet priors and noise model
    /// ([`ImuErrors::priors`], [`ImuErrors::sensor_noise`]), and the table's accuracy
    /// ([`crate::turntable::TurntableErrors::table_prior`]) — what an estimator that knows the
    /// datasheet and the rig would be given.
    pub fn procedure_config(
        &self,
        base: sins_core::procedure::ProcedureConfig,
    ) -> Result<sins_core::procedure::ProcedureConfig, RigError> {
        self.site.validate()?;
        let mut cfg = base;
        cfg.site = self.site;
        cfg.q_sensor_from_platform = self.turntable.q_sensor_from_platform;
        self.schedule.procedure_shape().apply_to(&mut cfg);
        cfg.reposition = [self.reposition_between(1), self.reposition_between(2)];
        // The datasheet part, as `sins calibrate --imu` gives it to a record without a scenario.
        self.imu.apply_to_procedure(&mut cfg);
        cfg.priors.table = Some(self.turntable.errors.table_prior());
        Ok(cfg)
    }

    /// The alignment's configuration for this scenario, on top of `base`: the IMU's datasheet
    /// ([`ImuErrors::align_config`]) and, on a vibrating base, the zero-velocity σ from the
    /// base's RMS velocity ([`BaseMotion::velocity_rms_m_s`]: the velocity the filter is told
    /// is zero). Returns the site too, for [`sins_core::align::Aligner::new`].
    pub fn align_config(
        &self,
        base: sins_core::align::AlignConfig,
    ) -> Result<(Site, sins_core::align::AlignConfig), RigError> {
        self.site.validate()?;
        let site = self.site;
        let mut cfg = self.imu.align_config(base, &site);
        if let Some(v) = self.base.as_ref().map(BaseMotion::velocity_rms_m_s) {
            if v > 0.0 {
                cfg.zero_velocity_sigma_m_s = v;
            }
        }
        Ok((site, cfg))
    }

    /// The turn from the last dwell of series `s` to the first of series `s + 1`: one turn
    /// step (its axis and angle), none (angle 0), or several (`None`: not tied).
    fn reposition_between(&self, s: u8) -> Option<sins_core::procedure::Reposition> {
        let steps = &self.schedule.steps;
        let last = steps
            .iter()
            .rposition(|st| st.is_dwell() && st.series().0 == s)?;
        let next = steps[last..]
            .iter()
            .position(|st| st.is_dwell() && st.series().0 == s + 1)?
            + last;
        let turns: Vec<&Step> = steps[last..next]
            .iter()
            .filter(|st| matches!(st, Step::Turn { angle_rad, .. } if *angle_rad != 0.0))
            .collect();
        match turns.as_slice() {
            [] => Some(sins_core::procedure::Reposition {
                axis: sins_core::PlatformAxis::Z,
                angle_rad: 0.0,
            }),
            [Step::Turn {
                axis, angle_rad, ..
            }] => Some(sins_core::procedure::Reposition {
                axis: *axis,
                angle_rad: *angle_rad,
            }),
            _ => None,
        }
    }
}

impl crate::files::ConfigFile for Scenario {
    fn check(&self) -> Result<(), RigError> {
        self.validate()
    }
}
