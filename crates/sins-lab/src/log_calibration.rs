//! The calibration of a record as `sins calibrate` runs it on samples whose positions are
//! detected: the noise model and priors from a datasheet (`--imu`), a simulated log's
//! scenario or the record itself ([`crate::noise_from_record`]); optionally the outlier
//! increments replaced first (`--robust`, [`crate::robust`]); then the pipeline; then the
//! checks of the fit ([`crate::fit_checks`]). One function, so that the command and the
//! Monte Carlo tests of the same path run the same code.
//!
//! # Examples
//!
//! A navigation-grade session written as samples only, calibrated with the datasheet and
//! without it (the noise from the record); both pass the checks:
//!
//! ```
//! use sins_core::procedure::ProcedureConfig;
//! use sins_lab::log_calibration::{calibrate_samples, NoiseChoice};
//! use sins_rig::prelude::*;
//!
//! let imu = ImuErrors::navigation_grade();
//! let sc = Scenario::paper(imu.clone(), PaperSchedule::default());
//! let samples: Vec<ImuSample> = Simulator::new(&sc)?.map(|(s, _)| s).collect();
//! let grade = NoiseChoice::Datasheet {
//!     source: "grade",
//!     label: "navigation".into(),
//!     imu: Box::new(imu),
//! };
//! for choice in [grade, NoiseChoice::Record] {
//!     let mut s = samples.clone();
//!     let r = calibrate_samples(&mut s, ProcedureConfig::default(), &choice, false)?;
//!     assert!(r.fit.warnings.is_empty(), "{:?}", r.fit.warnings);
//!     assert!(r.cal.predicted_error_std.heading_rad < 5e-3);
//! }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use sins_core::filters::StaticDetectorConfig;
use sins_core::pipeline::{calibrate_detected, PipelineConfig, PipelineError};
use sins_core::procedure::{Calibration, ProcedureConfig};
use sins_core::sample::ImuSample;
use sins_rig::imu::ImuErrors;

use crate::fit_checks::{check_fit, interval_readings, outlier_warnings, FitCheck};
use crate::noise_from_record::{
    estimate_noise_in, nearest_grade, record_priors, static_intervals, NoiseError,
};
use crate::report::NoiseReport;
use crate::robust::{reject_outliers, Rejected};

/// Where the noise model and priors come from.
#[derive(Debug, Clone, PartialEq)]
pub enum NoiseChoice {
    /// As the configuration has them (a simulated log's scenario set them).
    Scenario,
    /// An IMU's datasheet (`--imu`): `source` is `"grade"` or `"file"`, `label` its name or
    /// path.
    Datasheet {
        /// `"grade"` or `"file"`.
        source: &'static str,
        /// The grade's name or the file's path.
        label: String,
        /// The datasheet.
        imu: Box<ImuErrors>,
    },
    /// Estimated from the record (no datasheet).
    Record,
}

/// The noise model and priors of `cfg` as `choice` says, for the record `samples` (in the
/// procedure's sensor axes; the static intervals found with `detector`), and their report.
pub fn apply_noise(
    cfg: &mut ProcedureConfig,
    choice: &NoiseChoice,
    samples: &[ImuSample],
    detector: &StaticDetectorConfig,
) -> Result<NoiseReport, NoiseError> {
    Ok(match choice {
        NoiseChoice::Scenario => NoiseReport::of(cfg, "scenario", None),
        NoiseChoice::Datasheet { source, label, imu } => {
            imu.apply_to_procedure(cfg);
            NoiseReport::of(cfg, source, Some(label.clone()))
        }
        NoiseChoice::Record => {
            let intervals = static_intervals(samples, detector)?;
            let est = estimate_noise_in(samples, &intervals)?;
            est.apply_to(cfg);
            let (name, grade) = nearest_grade(&est);
            record_priors(&grade, cfg);
            let mut r = NoiseReport::of(cfg, "record", Some(name.into()));
            r.estimated = Some(est);
            r
        }
    })
}

/// `--robust`: the outlier increments of the record's static intervals replaced by their
/// dwell's median ([`reject_outliers`]).
pub fn robust_clean(
    samples: &mut [ImuSample],
    detector: &StaticDetectorConfig,
) -> Result<Vec<Rejected>, NoiseError> {
    let intervals = static_intervals(samples, detector)?;
    Ok(reject_outliers(samples, &intervals))
}

/// The checks of `cal` on the record's static intervals: the outlier scan
/// ([`outlier_warnings`]) and the χ² and Earth-rate checks ([`check_fit`]).
pub fn fit_check(
    samples: &[ImuSample],
    cal: &Calibration,
    cfg: &ProcedureConfig,
    detector: &StaticDetectorConfig,
) -> Result<FitCheck, NoiseError> {
    let intervals = static_intervals(samples, detector)?;
    let mut fit = check_fit(cal, cfg, &interval_readings(samples, &intervals));
    let mut w = outlier_warnings(samples, &intervals, cfg);
    w.append(&mut fit.warnings);
    fit.warnings = w;
    Ok(fit)
}

/// A record's calibration with where its noise came from and its checks.
#[derive(Debug, Clone, PartialEq)]
pub struct LogCalibration {
    /// The calibration.
    pub cal: Calibration,
    /// The configuration it ran with (noise model and priors included).
    pub cfg: ProcedureConfig,
    /// Where the noise model and priors came from.
    pub noise: NoiseReport,
    /// The χ² and Earth-rate checks.
    pub fit: FitCheck,
    /// The increments `--robust` replaced (empty without it).
    pub rejected: Vec<Rejected>,
}

/// Why [`calibrate_samples`] failed.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum LogCalibrationError {
    /// The noise could not be estimated, or the static intervals not found.
    Noise(NoiseError),
    /// The pipeline failed.
    Pipeline(PipelineError),
}

impl std::fmt::Display for LogCalibrationError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LogCalibrationError::Noise(e) => write!(f, "{e}"),
            LogCalibrationError::Pipeline(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for LogCalibrationError {}

impl From<NoiseError> for LogCalibrationError {
    fn from(e: NoiseError) -> Self {
        LogCalibrationError::Noise(e)
    }
}

impl From<PipelineError> for LogCalibrationError {
    fn from(e: PipelineError) -> Self {
        LogCalibrationError::Pipeline(e)
    }
}

/// The calibration of a record whose positions are detected (`samples` in the procedure's
/// sensor axes, replaced in place where `robust` rejects an increment): outliers first
/// (`robust`), then the noise and priors (`choice`), the pipeline, the checks.
pub fn calibrate_samples(
    samples: &mut [ImuSample],
    mut cfg: ProcedureConfig,
    choice: &NoiseChoice,
    robust: bool,
) -> Result<LogCalibration, LogCalibrationError> {
    let pc0 = PipelineConfig::new(cfg);
    let detector = pc0.detector;
    let rejected = if robust {
        robust_clean(samples, &detector)?
    } else {
        Vec::new()
    };
    let noise = apply_noise(&mut cfg, choice, samples, &detector)?;
    let cal = calibrate_detected(samples, &PipelineConfig::new(cfg))?;
    let fit = fit_check(samples, &cal, &cfg, &detector)?;
    Ok(LogCalibration {
        cal,
        cfg,
        noise,
        fit,
        rejected,
    })
}
