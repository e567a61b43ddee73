//! Table-free IMU calibrations as users load them: the `sins.imu-calibration/1` document
//! ([`ImuCalibrationDoc`]), imucal's calibration JSON both ways ([`imucal`]), imucal's
//! section lists and the Ferraris method on a record ([`sections`], [`ferraris_record`]), and
//! applying a calibration to samples ([`apply_to_samples`]).
//!
//! Every calibration here is a [`sins_core::correction::ImuCorrection`] in SI units:
//! `f = M_a (f_raw − b_a)`, `ω = M_g (ω_raw − b_g − G f)`, `f` the corrected specific force,
//! raw and corrected in the record's own sensor axes.
//!
//! # Examples
//!
//! ```
//! use sins_core::correction::ImuCorrection;
//! use sins_lab::imu_calibration::ImuCalibrationDoc;
//!
//! let doc = ImuCalibrationDoc::new("ferraris", &ImuCorrection::identity(), 9.81);
//! let text = doc.to_json()?;
//! let back = ImuCalibrationDoc::from_json(&text)?;
//! assert_eq!(back, doc);
//! assert_eq!(back.correction()?, ImuCorrection::identity());
//! # Ok::<(), sins_lab::imu_calibration::ImuCalibrationError>(())
//! ```

mod document;
mod error;
pub mod imucal;
pub mod poses;
pub mod sections;

pub use document::{
    AccelDoc, CovarianceDoc, GyroDoc, ImuCalibrationDoc, IntervalDoc, QualityDoc, RotationDoc,
    SiteDoc, CONVENTION, SCHEMA,
};
pub use error::ImuCalibrationError;
pub use poses::{poses_record, PosesRecord};
pub use sections::{ferraris_record, FerrarisRecord, SectionList, SectionRange};

use sins_core::correction::ImuCorrection;
use sins_core::sample::ImuSample;

/// Applies `cal` to every sample in place ([`ImuCorrection::apply_increments`]): the raw
/// increments become corrected ones; times and intervals stay.
pub fn apply_to_samples(cal: &ImuCorrection, samples: &mut [ImuSample]) {
    for s in samples {
        let (dtheta, dv) = cal.apply_increments(&s.dtheta_rad, &s.dv_m_s, s.dt_s);
        s.dtheta_rad = dtheta;
        s.dv_m_s = dv;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix3, Vector3};
    use sins_core::correction::{AccelCorrection, GyroCorrection};

    #[test]
    fn applying_a_correction_to_simulated_raw_data_recovers_the_truth() {
        let cal = ImuCorrection {
            accel: AccelCorrection {
                bias_m_s2: Vector3::new(0.4, -1.1, 0.2),
                matrix: Matrix3::new(1.04, 0.01, -0.02, 0.0, 0.96, 0.03, 0.01, 0.0, 1.07),
            },
            gyro: GyroCorrection {
                bias_rad_s: Vector3::new(0.05, -0.02, 0.07),
                matrix: Matrix3::new(0.95, 0.02, 0.0, -0.01, 1.08, 0.03, 0.0, 0.02, 1.01),
                g_sensitivity_rad_s_per_m_s2: Matrix3::from_diagonal(&Vector3::new(
                    1e-4, -2e-4, 3e-4,
                )),
            },
        };
        let a_inv = cal.accel.matrix.try_inverse().unwrap();
        let g_inv = cal.gyro.matrix.try_inverse().unwrap();
        let dt = 0.01;
        let truth: Vec<(Vector3<f64>, Vector3<f64>)> = (0..50)
            .map(|k| {
                let t = k as f64 * 0.1;
                (
                    Vector3::new(t.sin(), t.cos(), 9.8 - 0.1 * t),
                    Vector3::new(0.1 * t, -0.3, t.cos()),
                )
            })
            .collect();
        let mut samples: Vec<ImuSample> = truth
            .iter()
            .enumerate()
            .map(|(k, (f, w))| {
                let f_raw = a_inv * f + cal.accel.bias_m_s2;
                let w_raw =
                    g_inv * w + cal.gyro.bias_rad_s + cal.gyro.g_sensitivity_rad_s_per_m_s2 * f;
                ImuSample {
                    t_s: (k + 1) as f64 * dt,
                    dt_s: dt,
                    dtheta_rad: w_raw * dt,
                    dv_m_s: f_raw * dt,
                }
            })
            .collect();
        let before = samples.clone();
        apply_to_samples(&ImuCorrection::identity(), &mut samples);
        assert_eq!(samples, before, "the identity changes nothing");
        apply_to_samples(&cal, &mut samples);
        for (s, (f, w)) in samples.iter().zip(&truth) {
            assert!((s.dv_m_s / dt - f).norm() < 1e-12);
            assert!((s.dtheta_rad / dt - w).norm() < 1e-12);
        }
    }
}

#[cfg(test)]
mod imucal_tests;
#[cfg(test)]
mod schema_tests;
