//! Where a calibration's noise model and priors came from, and what they are — the `noise`
//! object of `sins.calibration/1`: a datasheet file, a built-in grade, a simulated log's
//! scenario, or the record itself (with the numbers estimated from it).

use serde::Serialize;
use sins_core::procedure::ProcedureConfig;
use sins_core::units::{
    ARCSEC, DEG_PER_HOUR, DEG_PER_SQRT_HOUR, G0, MICRO_G, MICRO_G_PER_SQRT_HZ, PPM, URAD,
};

use super::significant;
use crate::noise_from_record::{RecordNoise, PRIOR_WIDENING};

/// The priors the estimator was given, in datasheet units: `null` flat (estimated from the
/// data alone), 0 known zero (not estimated), else the 1σ.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PriorsReport {
    /// Gyro bias (deg/h).
    pub gyro_bias_deg_h: Option<f64>,
    /// Accelerometer bias (µg).
    pub accel_bias_ug: Option<f64>,
    /// Accelerometer scale factor (ppm).
    pub accel_scale_ppm: Option<f64>,
    /// Gyro scale factor (ppm).
    pub gyro_scale_ppm: Option<f64>,
    /// Gyro misalignment (µrad).
    pub gyro_misalignment_urad: Option<f64>,
    /// Accelerometer misalignment (µrad).
    pub accel_misalignment_urad: Option<f64>,
    /// Gyro g-sensitivity (deg/h per g).
    pub gyro_g_sensitivity_deg_h_per_g: Option<f64>,
}

/// The noise model and priors of a calibration and their origin.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NoiseReport {
    /// `"file"` (an IMU file given with `--imu`), `"grade"` (a built-in grade given with
    /// `--imu`), `"scenario"` (a simulated log's stored scenario) or `"record"` (estimated from
    /// the record's own dwells).
    pub source: &'static str,
    /// The file's path or the grade's name; for `"record"`, the grade whose noise is nearest
    /// the record's (the priors' scale).
    pub imu: Option<String>,
    /// Gyro white noise (angle random walk) (deg/√h); 0: the readings' own standard errors.
    pub gyro_white_deg_sqrt_h: f64,
    /// Accelerometer white noise (µg/√Hz); 0: the readings' own standard errors.
    pub accel_white_ug_sqrt_hz: f64,
    /// Gyro increment quantum (arcsec).
    pub gyro_quantum_arcsec: f64,
    /// Accelerometer increment quantum (m/s).
    pub accel_quantum_m_s: f64,
    /// Gyro bias instability (Gauss–Markov σ) (deg/h) and its correlation time (s).
    pub gyro_bias_instability_deg_h: [f64; 2],
    /// Accelerometer bias instability (Gauss–Markov σ) (µg) and its correlation time (s).
    pub accel_bias_instability_ug: [f64; 2],
    /// The priors.
    pub priors: PriorsReport,
    /// The estimate behind a `"record"` source (SI units: rad/√s, rad, m/s/√s, m/s).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub estimated: Option<RecordNoise>,
}

impl NoiseReport {
    /// The noise model and priors of `cfg`, from `source` (`imu`: its file or grade).
    pub fn of(cfg: &ProcedureConfig, source: &'static str, imu: Option<String>) -> Self {
        let p = &cfg.priors;
        let n = &cfg.noise;
        NoiseReport {
            source,
            imu,
            gyro_white_deg_sqrt_h: n.gyro.white_density / DEG_PER_SQRT_HOUR,
            accel_white_ug_sqrt_hz: n.accel.white_density / MICRO_G_PER_SQRT_HZ,
            gyro_quantum_arcsec: cfg.gyro_quantization_rad / ARCSEC,
            accel_quantum_m_s: cfg.accel_quantization_m_s,
            gyro_bias_instability_deg_h: [
                n.gyro.gauss_markov_sigma / DEG_PER_HOUR,
                n.gyro.gauss_markov_tau_s,
            ],
            accel_bias_instability_ug: [
                n.accel.gauss_markov_sigma / MICRO_G,
                n.accel.gauss_markov_tau_s,
            ],
            priors: PriorsReport {
                gyro_bias_deg_h: p.gyro_bias_rad_s.map(|x| x / DEG_PER_HOUR),
                accel_bias_ug: p.accel_bias_m_s2.map(|x| x / MICRO_G),
                accel_scale_ppm: p.accel_scale.map(|x| x / PPM),
                gyro_scale_ppm: p.gyro_scale.map(|x| x / PPM),
                gyro_misalignment_urad: p.gyro_misalignment_rad.map(|x| x / URAD),
                accel_misalignment_urad: p.accel_misalignment_rad.map(|x| x / URAD),
                gyro_g_sensitivity_deg_h_per_g: p
                    .gyro_g_sensitivity_rad_s_per_m_s2
                    .map(|x| x / (DEG_PER_HOUR / G0)),
            },
            estimated: None,
        }
    }

    /// The report as text: where the noise came from, its numbers, the priors.
    pub fn to_text(&self) -> String {
        let from = match (self.source, &self.imu) {
            ("file", Some(f)) => format!("the IMU file {f}"),
            ("grade", Some(g)) => format!("the {g} grade's datasheet"),
            ("scenario", _) => "the log's stored scenario (its IMU's datasheet)".into(),
            ("record", _) => match &self.estimated {
                Some(e) => format!(
                    "estimated from the record (Allan variance of {} dwells, {:.0} s, τ {}–{} s)",
                    e.dwells,
                    e.static_s,
                    significant(e.gyro.tau_range_s[0]),
                    significant(e.gyro.tau_range_s[1])
                ),
                None => "estimated from the record".into(),
            },
            _ => self.source.to_string(),
        };
        let mut s = format!(
            "noise: {from}: gyro white {} deg/√h, quantum {} arcsec; accel white {} µg/√Hz, \
             quantum {} m/s",
            significant(self.gyro_white_deg_sqrt_h),
            significant(self.gyro_quantum_arcsec),
            significant(self.accel_white_ug_sqrt_hz),
            significant(self.accel_quantum_m_s)
        );
        let [gb, gt] = self.gyro_bias_instability_deg_h;
        let [ab, at] = self.accel_bias_instability_ug;
        if gb > 0.0 || ab > 0.0 {
            s += &format!(
                "; bias instability {} deg/h (τ {} s), {} µg (τ {} s)",
                significant(gb),
                significant(gt),
                significant(ab),
                significant(at)
            );
        } else if self.source == "record" {
            s += "; no bias instability or random walk (a dwell is too short to show them)";
        }
        s += "\n";
        let p = &self.priors;
        let f = |name: &str, x: Option<f64>, unit: &str| match x {
            None => format!("{name} flat"),
            Some(0.0) => format!("{name} known zero"),
            Some(v) => format!("{name} {} {unit}", significant(v)),
        };
        s += &format!(
            "priors (1σ): {}, {}, {}, {}, {}, {}, {}",
            f("gyro bias", p.gyro_bias_deg_h, "deg/h"),
            f("accel bias", p.accel_bias_ug, "µg"),
            f("accel scale", p.accel_scale_ppm, "ppm"),
            f("gyro scale", p.gyro_scale_ppm, "ppm"),
            f("gyro misalign", p.gyro_misalignment_urad, "µrad"),
            f("accel misalign", p.accel_misalignment_urad, "µrad"),
            f("gyro g-sens", p.gyro_g_sensitivity_deg_h_per_g, "deg/h/g"),
        );
        if self.source == "record" {
            if let Some(g) = &self.imu {
                s += &format!(
                    " — {PRIOR_WIDENING}× the {g} grade's datasheet, the grade whose noise is \
                     nearest the record's (give --imu for the unit's own)"
                );
            }
        }
        s += "\n";
        s
    }
}
