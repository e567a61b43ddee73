//! The pose estimator ([`sins_core::poses`]) on a record, as a `sins.imu-calibration/1`
//! document.

use sins_core::frame::Site;
use sins_core::poses::{calibrate, PoseConfig, PoseError, PoseReport};
use sins_core::sample::ImuSample;

use super::document::{ImuCalibrationDoc, IntervalDoc};

/// The note on what the pose estimator's σ contains.
pub const POSES_SIGMA_NOTE: &str = "the inverse normal matrix of the MAP fit at the \
     solution (the Cramér–Rao bound of the linearised pose model with the configured noise \
     densities and datasheet priors); compare the held-out carry figure with it";

/// The pose estimator's calibration of a record and its document.
#[derive(Debug, Clone)]
pub struct PosesRecord {
    /// The estimator's report (calibration, intervals, quality, warnings).
    pub report: PoseReport,
    /// The `sins.imu-calibration/1` document.
    pub doc: ImuCalibrationDoc,
}

/// Runs [`sins_core::poses::calibrate`] on `samples` (the record's own axes) and writes its
/// result as a document.
///
/// # Errors
///
/// What the estimator refuses ([`PoseError`]).
pub fn poses_record(
    samples: &[ImuSample],
    site: Option<&Site>,
    cfg: &PoseConfig,
) -> Result<PosesRecord, PoseError> {
    let report = calibrate(samples, site, cfg)?;
    let cal = &report.calibration;
    let mut doc = ImuCalibrationDoc::new("poses", &cal.correction, cal.gravity_m_s2);
    doc.set_covariance(&cal.covariance, POSES_SIGMA_NOTE);
    if let Some(s) = site {
        doc.site.latitude_rad = Some(s.latitude_rad);
        doc.site.height_m = s.height_m;
    }
    let q = &report.quality;
    for (k, iv) in report.intervals.iter().enumerate() {
        doc.static_intervals.push(IntervalDoc {
            label: None,
            start_s: iv.t_start_s,
            end_s: iv.t_end_s,
            samples: (iv.end - iv.first) as u64,
            mean_specific_force_m_s2: iv.specific_force_m_s2.into(),
            norm_residual_m_s2: q.norm_error_m_s2[k],
        });
    }
    doc.quality.pose_norm_rms_m_s2 = Some(q.norm_error_rms_m_s2);
    doc.quality.pose_norm_max_m_s2 = Some(q.norm_error_worst_m_s2);
    if q.transitions > 0 {
        doc.quality.gravity_transfer_rms_deg = Some(q.carry_rms_deg);
        doc.quality.gravity_transfer_max_deg = Some(q.carry_worst_deg);
    }
    doc.quality.held_out_gravity_transfer_rms_deg = q.held_out_rms_deg;
    doc.warnings = report.warnings.iter().map(|w| w.to_string()).collect();
    if !cal.earth_rate_in_model {
        doc.warnings.push(
            "no site given: the Earth rate is not in the model (negligible for a MEMS gyro; a \
             navigation-grade gyro reads it as bias — give the latitude)"
                .into(),
        );
    }
    Ok(PosesRecord { report, doc })
}
