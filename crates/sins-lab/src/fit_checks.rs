//! Checks of a calibration against its own readings: a χ² test of the fit that names the
//! positions that fail it, and the gyro-measured Earth rate against the stated latitude —
//! so that a glitch, a wrong latitude or a noise model the data contradict give a warning,
//! not a confident wrong answer.
//!
//! # What is tested
//! At a static position p the calibrated readings (the estimated biases, scale factors,
//! misalignments and g-sensitivity taken out: `f = K_a⁻¹(f̃ − b_a)`, `ω = K_g⁻¹(ω̃ − b_g − G f)`)
//! must show, whatever the attitude, three invariants of the site (the paper's eqs. 3 and 9
//! with the true parameters):
//!
//! ```text
//! |f_p| = g        |ω_p| = Ω        ω_p · f_p/|f_p| = Ω sin φ   (the vertical Earth rate)
//! ```
//!
//! The other three dimensions of a position's six readings fix its attitude and test
//! nothing. Each invariant's residual is divided by the σ of the position's mean reading
//! from the procedure's noise model (white density over the dwell, or the reading's own
//! standard error where the model has none; the quantum's `LSB/(T√6)`; the floors; the
//! stationary σ of a Gauss–Markov term and a random walk's growth since the first position)
//! and `χ² = Σ_p z²` is compared with its 99.9 % quantile at 3P degrees of freedom. The
//! estimates were fitted to the same readings, so the true χ² has fewer degrees of freedom:
//! the test errs on the side of silence. A position whose largest |z| exceeds
//! [`Z_WARN`] is named.
//!
//! The Earth-rate check fits the raw readings on their own — the gyro bias and the latitude
//! for which every position shows `|ω̃ − b| = Ω` and a vertical component `Ω sin φ` — so a
//! wrong latitude, which the calibration's biases partly absorb, cannot hide in them; the
//! measured latitude is compared with the stated one — `--latitude-deg 0` on a record taken
//! at 60° is 60° against a σ of a few hundredths of a degree.
//!
//! # Examples
//!
//! See `crates/sins-lab/tests/fit_checks.rs`: a clean simulated log passes both, one glitch
//! is named with its position, and a wrong latitude is caught.

use nalgebra::{Matrix3, Vector3};
use serde::Serialize;
use sins_core::earth::EARTH_RATE_RAD_S;
use sins_core::filters::{PositionAverager, PositionReading};
use sins_core::procedure::{Calibration, PositionTag, ProcedureConfig, Series, TriadNoise};
use sins_core::sample::ImuSample;
use sins_core::units::DEG;

use crate::noise_from_record::interval_ranges;

/// A position whose largest |z| exceeds this is named in the warning (with 30 residuals the
/// chance of one beyond 4.5σ from Gaussian noise is 2·10⁻⁴).
pub const Z_WARN: f64 = 4.5;

/// The χ² quantile the fit is tested at.
pub const CHI2_P: f64 = 0.999;

/// The Earth-rate check warns beyond this many σ …
pub const LATITUDE_Z_WARN: f64 = 5.0;

/// … and this many degrees (the model leaves out the scale factors and misalignments, whose
/// effect on the Earth rate's direction is this small for any grade that measures it).
pub const LATITUDE_MIN_DEG: f64 = 0.2;

/// The gyro bias `b` and latitude `φ` that fit the raw readings of every position best:
/// `|ω̃_p − b| = Ω` and `(ω̃_p − b)·u_p = Ω sin φ` (`u_p` the measured up direction), weighted by
/// each reading's σ, by Gauss–Newton from `b = 0`, `φ` stated. The σ of φ from the normal
/// matrix, times the Birge ratio √(χ²/dof) where that exceeds 1. `None` when the
/// orientations leave the problem singular or the solve does not converge.
fn earth_rate_fit(
    rows: &[(Vector3<f64>, Vector3<f64>, f64)],
    stated_rad: f64,
) -> Option<EarthRateCheck> {
    use nalgebra::{Matrix4, Vector4};
    let omega = EARTH_RATE_RAD_S;
    if rows.len() < 3 {
        return None;
    }
    let mut x = Vector4::new(0.0, 0.0, 0.0, stated_rad);
    let mut cov = Matrix4::zeros();
    let mut chi2 = 0.0;
    for _ in 0..30 {
        let mut n = Matrix4::zeros();
        let mut g = Vector4::zeros();
        chi2 = 0.0;
        let b = Vector3::new(x[0], x[1], x[2]);
        let (sp, cp) = x[3].sin_cos();
        for (w, u, s) in rows {
            let d = w - b;
            let dn = d.norm().max(f64::MIN_POSITIVE);
            let r1 = (dn - omega) / s;
            let j1 = Vector4::new(-d.x / dn, -d.y / dn, -d.z / dn, 0.0) / *s;
            let r2 = (d.dot(u) - omega * sp) / s;
            let j2 = Vector4::new(-u.x, -u.y, -u.z, -omega * cp) / *s;
            for (r, j) in [(r1, j1), (r2, j2)] {
                n += j * j.transpose();
                g += j * r;
                chi2 += r * r;
            }
        }
        cov = n.try_inverse()?;
        let step = -(cov * g);
        x += step;
        if step.iter().all(|v| v.abs() < 1e-13) {
            break;
        }
    }
    let dof = (2 * rows.len()).saturating_sub(4).max(1) as f64;
    let birge = (chi2 / dof).sqrt().max(1.0);
    let sd = cov[(3, 3)].max(0.0).sqrt() * birge;
    let lat = x[3];
    if !(lat.is_finite() && sd.is_finite() && lat.abs() <= core::f64::consts::FRAC_PI_2 + 0.1) {
        return None;
    }
    Some(EarthRateCheck {
        stated_latitude_deg: stated_rad / DEG,
        measured_latitude_deg: lat / DEG,
        measured_latitude_std_deg: sd / DEG,
        z: (lat - stated_rad) / sd.max(f64::MIN_POSITIVE),
        horizontal_vertical_deg_h: [
            omega * lat.cos() / sins_core::units::DEG_PER_HOUR,
            omega * lat.sin() / sins_core::units::DEG_PER_HOUR,
        ],
    })
}

/// One position's residuals in the three invariants, in units of their σ.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PositionResidual {
    /// The position (`"series 1 position 3"`), or `"static interval k"` beyond the
    /// procedure's positions.
    pub position: String,
    /// The interval's first and last stamp \[s\].
    pub span_s: [f64; 2],
    /// (|f| − g)/σ, (|ω| − Ω)/σ, (ω·u − Ω sin φ)/σ; `null` where an estimate it needs has no
    /// value (a parameter the data do not determine and no prior gives).
    pub z: [Option<f64>; 3],
}

/// The gyro-measured Earth rate against the stated latitude.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EarthRateCheck {
    /// The latitude stated (option, header or scenario) \[deg\].
    pub stated_latitude_deg: f64,
    /// The latitude the gyros measured \[deg\].
    pub measured_latitude_deg: f64,
    /// Its 1σ \[deg\].
    pub measured_latitude_std_deg: f64,
    /// (measured − stated latitude) / σ.
    pub z: f64,
    /// The horizontal and vertical Earth rate of the measured latitude \[deg/h\].
    pub horizontal_vertical_deg_h: [f64; 2],
}

/// The result of [`check_fit`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FitCheck {
    /// Σ z² over every position's three invariants.
    pub chi2: f64,
    /// The residuals tested (3 per position, less those left out).
    pub dof: usize,
    /// The χ² quantile at [`CHI2_P`] for `dof`.
    pub chi2_limit: f64,
    /// Every position's residuals.
    pub positions: Vec<PositionResidual>,
    /// The Earth-rate check (`null` when the positions' orientations do not determine it).
    pub earth_rate: Option<EarthRateCheck>,
    /// The warnings (empty: both checks pass).
    pub warnings: Vec<String>,
}

/// The procedure position of static interval `k` of a detected record (series 3, when run,
/// starts on the last interval of series 2: the table does not move between them).
pub fn position_label(cfg: &ProcedureConfig, k: usize) -> String {
    let n1 = cfg.turns_in(Series::One).n_turns + 1;
    let n2 = cfg.turns_in(Series::Two).n_turns + 1;
    let n3 = cfg.turns_in(Series::Three).n_turns + 1;
    let tag = if k < n1 {
        Some(PositionTag::new(Series::One, k))
    } else if k < n1 + n2 {
        Some(PositionTag::new(Series::Two, k - n1))
    } else if cfg.series3 && k < n1 + n2 + n3 - 1 {
        Some(PositionTag::new(Series::Three, k + 1 - n1 - n2))
    } else {
        None
    };
    match tag {
        Some(t) => t.to_string(),
        None => format!("static interval {k}"),
    }
}

/// Whether every estimate has a value or is not estimated (σ 0): the invariants they enter
/// can be formed.
fn all_valued(es: &[sins_core::procedure::Estimate]) -> bool {
    es.iter().all(|e| e.value.is_some() || e.std_dev == 0.0)
}

/// The value of an estimate, 0 where the model has none.
fn v(e: &sins_core::procedure::Estimate) -> f64 {
    e.value.unwrap_or(0.0)
}

/// `I + diag(scale) + off-diagonal(misalignment)` (order xy, xz, yx, yz, zx, zy).
fn k_matrix(
    scale: &[sins_core::procedure::Estimate; 3],
    mis: &[sins_core::procedure::Estimate; 6],
) -> Matrix3<f64> {
    let mut k = Matrix3::identity();
    for i in 0..3 {
        k[(i, i)] += v(&scale[i]);
    }
    for (e, (i, j)) in mis
        .iter()
        .zip([(0, 1), (0, 2), (1, 0), (1, 2), (2, 0), (2, 1)])
    {
        k[(i, j)] += v(e);
    }
    k
}

/// The variance of one axis's mean reading at a position (see the [module docs](self)).
#[allow(clippy::too_many_arguments)]
fn reading_var(
    tn: &TriadNoise,
    std_err: f64,
    floor: f64,
    lsb: f64,
    t: f64,
    since_start_s: f64,
) -> f64 {
    let t = t.max(f64::MIN_POSITIVE);
    let white = if tn.white_density > 0.0 {
        tn.white_density * tn.white_density / t
    } else {
        std_err * std_err
    };
    let q = lsb / (t * 6f64.sqrt());
    white
        + floor * floor
        + q * q
        + tn.gauss_markov_sigma * tn.gauss_markov_sigma
        + tn.random_walk * tn.random_walk * since_start_s
}

/// The readings of the static `intervals` of `samples` (forward-left-up axes), as the
/// pipeline averages them.
pub fn interval_readings(samples: &[ImuSample], intervals: &[(f64, f64)]) -> Vec<PositionReading> {
    interval_ranges(samples, intervals)
        .into_iter()
        .filter_map(|(a, b)| {
            let mut avg = PositionAverager::new();
            for s in &samples[a..b] {
                avg.push(s.t_s, s.dt_s, &s.dtheta_rad, &s.dv_m_s).ok()?;
            }
            avg.reading().ok()
        })
        .collect()
}

/// The χ² test of `cal` on the `readings` of the static intervals and the Earth-rate check
/// against `cfg.site` (see the [module docs](self)). `readings` in the procedure's sensor
/// axes; their order is the record's (interval k is named by [`position_label`]).
pub fn check_fit(
    cal: &Calibration,
    cfg: &ProcedureConfig,
    readings: &[PositionReading],
) -> FitCheck {
    let ka = k_matrix(&cal.accel_scale, &cal.accel_misalignment_rad);
    let kg = k_matrix(&cal.gyro_scale, &cal.gyro_misalignment_rad);
    let ka_inv = ka.try_inverse().unwrap_or_else(Matrix3::identity);
    let kg_inv = kg.try_inverse().unwrap_or_else(Matrix3::identity);
    let ba = Vector3::from_fn(|i, _| v(&cal.accel_bias_m_s2[i]));
    let bg = Vector3::from_fn(|i, _| v(&cal.gyro_bias_rad_s[i]));
    let g_sens = Matrix3::from_fn(|i, j| v(&cal.gyro_g_sensitivity[3 * i + j]));
    let site = &cfg.site;
    let (g, omega) = (site.gravity_m_s2, EARTH_RATE_RAD_S);
    let sin_phi = site.latitude_rad.sin();
    let t0 = readings.first().map_or(0.0, |r| r.t_start_s);
    let accel_ok = all_valued(&cal.accel_bias_m_s2)
        && all_valued(&cal.accel_scale)
        && all_valued(&cal.accel_misalignment_rad);
    let gyro_ok = accel_ok
        && all_valued(&cal.gyro_bias_rad_s)
        && all_valued(&cal.gyro_scale)
        && all_valued(&cal.gyro_misalignment_rad)
        && all_valued(&cal.gyro_g_sensitivity);
    let mut positions = Vec::new();
    let mut chi2 = 0.0;
    let mut dof = 0;
    let mut lat_rows = Vec::new();
    for (k, r) in readings.iter().enumerate() {
        let f = ka_inv * (r.specific_force_m_s2 - ba);
        let w = kg_inv * (r.rate_rad_s - bg - g_sens * f);
        let since = (0.5 * (r.t_start_s + r.t_end_s) - t0).max(0.0);
        let axis_sd = |gyro: bool| {
            let (tn, se, floor, lsb) = if gyro {
                (
                    &cfg.noise.gyro,
                    r.rate_std_err_rad_s.max(),
                    cfg.gyro_floor_rad_s,
                    cfg.gyro_quantization_rad,
                )
            } else {
                (
                    &cfg.noise.accel,
                    r.specific_force_std_err_m_s2.max(),
                    cfg.accel_floor_m_s2,
                    cfg.accel_quantization_m_s,
                )
            };
            reading_var(tn, se, floor, lsb, r.duration_s, since).sqrt()
        };
        let (sf, sw) = (axis_sd(false), axis_sd(true));
        let u = f / f.norm().max(f64::MIN_POSITIVE);
        let vert = w.dot(&u);
        let z = [
            accel_ok.then(|| (f.norm() - g) / sf),
            gyro_ok.then(|| (w.norm() - omega) / sw),
            gyro_ok.then(|| (vert - omega * sin_phi) / sw),
        ];
        for x in z.iter().flatten() {
            chi2 += x * x;
            dof += 1;
        }
        // The raw readings for the Earth-rate check: its own biases, not the fit's (which a
        // wrong latitude distorts).
        let u_raw = r.specific_force_m_s2 / r.specific_force_m_s2.norm().max(f64::MIN_POSITIVE);
        lat_rows.push((r.rate_rad_s, u_raw, sw));
        positions.push(PositionResidual {
            position: position_label(cfg, k),
            span_s: [r.t_start_s, r.t_end_s],
            z,
        });
    }
    let earth = earth_rate_fit(&lat_rows, site.latitude_rad);
    let chi2_limit = if dof > 0 {
        sins_rig::allan::chi2::chi2_quantile(CHI2_P, dof as f64)
    } else {
        0.0
    };
    let mut warnings = Vec::new();
    if chi2 > chi2_limit {
        let mut named: Vec<&PositionResidual> = positions
            .iter()
            .filter(|r| r.z.iter().flatten().any(|z| z.abs() > Z_WARN))
            .collect();
        named.sort_by(|a, b| {
            let m = |r: &PositionResidual| r.z.iter().flatten().fold(0.0f64, |m, z| m.max(z.abs()));
            m(b).total_cmp(&m(a))
        });
        let names: Vec<String> = named
            .iter()
            .take(3)
            .map(|r| {
                let worst =
                    r.z.iter()
                        .zip(["|f| − g", "|ω| − Ω", "vertical Earth rate"])
                        .filter_map(|(z, n)| z.map(|z| (z, n)))
                        .max_by(|a, b| a.0.abs().total_cmp(&b.0.abs()))
                        .map(|(z, n)| format!("{n} {z:+.1}σ"))
                        .unwrap_or_default();
                format!(
                    "{} ({:.1}–{:.1} s: {worst})",
                    r.position, r.span_s[0], r.span_s[1]
                )
            })
            .collect();
        warnings.push(format!(
            "the fit fails its χ² test: χ² = {chi2:.4e} for {dof} residuals (99.9 % limit \
             {chi2_limit:.1}){}; the σ do not describe these readings — an outlier (try \
             --robust), a wrong latitude, or a noise model the data contradict (give the IMU's \
             datasheet with --imu)",
            if names.is_empty() {
                String::new()
            } else {
                format!(", worst at {}", names.join(", "))
            }
        ));
    }
    if let Some(e) = &earth {
        let d = (e.measured_latitude_deg - e.stated_latitude_deg).abs();
        if e.z.abs() > LATITUDE_Z_WARN && d > LATITUDE_MIN_DEG {
            warnings.push(format!(
                "the gyros measured the Earth rate of latitude {:.3}° ± {:.3}° (horizontal \
                 {:.4}, vertical {:.4} deg/h), not of the stated {:.3}° ({:+.1}σ): check \
                 --latitude-deg",
                e.measured_latitude_deg,
                e.measured_latitude_std_deg,
                e.horizontal_vertical_deg_h[0],
                e.horizontal_vertical_deg_h[1],
                e.stated_latitude_deg,
                e.z
            ));
        }
    }
    let earth_rate = earth;
    FitCheck {
        chi2,
        dof,
        chi2_limit,
        positions,
        earth_rate,
        warnings,
    }
}

/// The increments of the static intervals far outside their dwell's scatter (the rule of
/// [`crate::robust`], without replacing them): one warning per interval that has any, naming
/// its position, the first such sample's time and channel — what `--robust` would replace.
pub fn outlier_warnings(
    samples: &[ImuSample],
    intervals: &[(f64, f64)],
    cfg: &ProcedureConfig,
) -> Vec<String> {
    let mut copy = samples.to_vec();
    let found = crate::robust::reject_outliers(&mut copy, intervals);
    let mut out = Vec::new();
    let mut k_last = usize::MAX;
    for r in &found {
        if r.interval == k_last {
            continue;
        }
        k_last = r.interval;
        let n = found.iter().filter(|x| x.interval == r.interval).count();
        out.push(format!(
            "{} ({:.1}–{:.1} s): {n} increment(s) far outside the dwell's scatter, the first \
             at {:.3} s ({}, {:.0}σ from the dwell's median): a glitch moves the dwell's mean \
             and the calibration with it while the σ do not move — try --robust",
            position_label(cfg, r.interval),
            intervals[r.interval].0,
            intervals[r.interval].1,
            r.t_s,
            r.channel,
            r.sigmas
        ));
    }
    out
}
