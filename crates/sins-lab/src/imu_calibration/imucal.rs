//! imucal's calibration JSON (`FerrarisCalibrationInfo.to_json`, format 2.0), both ways.
//!
//! imucal stores `K_a`, `R_a`, `b_a`, `K_g`, `R_g`, `K_ga`, `b_g` and applies them as
//! `a = R_a⁻¹ K_a⁻¹ (u_a − b_a)` \[m/s²\], `ω = R_g⁻¹ K_g⁻¹ (u_g − b_g − K_ga a)` \[deg/s\], with
//! `u` the raw data in `from_acc_unit` / `from_gyr_unit`. With `s` the raw unit per SI unit
//! (1 for m/s², 180/π for deg/s, the counts per SI unit for `a.u.`), the SI correction is
//!
//! - `M_a = s_a R_a⁻¹ K_a⁻¹`, `b_a(SI) = b_a / s_a`;
//! - `M_g = s_g (π/180) R_g⁻¹ K_g⁻¹`, `b_g(SI) = b_g / s_g`, `G = K_ga / s_g`;
//!
//! and back, `K R = (M / s)⁻¹` split into the diagonal of its rows' norms (`K`) and rows of unit
//! norm (`R`), as imucal's closed form returns them.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};
use sins_core::correction::{AccelCorrection, GyroCorrection, ImuCorrection};
use sins_core::units::{DEG, G0};

use super::document::check_correction;
use super::ImuCalibrationError;

/// imucal's calibration file (format 2.0), field for field.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[allow(non_snake_case)]
pub struct ImucalCalibration {
    /// Output unit of the accelerometer (imucal: `m/s^2`).
    pub acc_unit: Option<String>,
    /// Output unit of the gyro (imucal: `deg/s`).
    pub gyr_unit: Option<String>,
    /// Unit of the raw accelerometer data.
    pub from_acc_unit: Option<String>,
    /// Unit of the raw gyro data.
    pub from_gyr_unit: Option<String>,
    /// Free text.
    pub comment: Option<String>,
    /// Accelerometer scale (diagonal).
    pub K_a: [[f64; 3]; 3],
    /// Accelerometer misalignment (rows of unit norm).
    pub R_a: [[f64; 3]; 3],
    /// Accelerometer bias \[from_acc_unit\].
    pub b_a: [f64; 3],
    /// Gyro scale (diagonal).
    pub K_g: [[f64; 3]; 3],
    /// Gyro misalignment.
    pub R_g: [[f64; 3]; 3],
    /// Gyro g-sensitivity \[from_gyr_unit per m/s²\].
    pub K_ga: [[f64; 3]; 3],
    /// Gyro bias \[from_gyr_unit\].
    pub b_g: [f64; 3],
    /// `Ferraris` or `Turntable`.
    pub cal_type: String,
    /// `2.0`.
    #[serde(rename = "_format_version")]
    pub format_version: String,
}

/// The counts per SI unit of raw data in `a.u.` (imucal's raw counts), per sensor.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CountsScale {
    /// Accelerometer counts per m/s².
    pub accel_counts_per_m_s2: Option<f64>,
    /// Gyro counts per rad/s.
    pub gyro_counts_per_rad_s: Option<f64>,
}

impl CountsScale {
    /// Raw counts taken as they are (one count per SI unit): what a record read with
    /// `counts:1` holds.
    pub const UNIT: CountsScale = CountsScale {
        accel_counts_per_m_s2: Some(1.0),
        gyro_counts_per_rad_s: Some(1.0),
    };
}

fn m(r: &[[f64; 3]; 3]) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| r[i][j])
}

fn rows(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    [0, 1, 2].map(|i| [0, 1, 2].map(|j| m[(i, j)]))
}

fn inv(x: &Matrix3<f64>, what: &'static str) -> Result<Matrix3<f64>, ImuCalibrationError> {
    let d = x.determinant();
    match x.try_inverse() {
        Some(i) if d.is_finite() && d != 0.0 => Ok(i),
        _ => Err(ImuCalibrationError::SingularMatrix {
            what,
            determinant: d,
        }),
    }
}

/// Raw unit per SI unit of an imucal unit name.
fn unit_scale(
    field: &'static str,
    unit: Option<&str>,
    counts: Option<f64>,
    sensor: &'static str,
) -> Result<f64, ImuCalibrationError> {
    let bad = || ImuCalibrationError::ImucalUnit {
        field,
        found: unit.unwrap_or("null").to_string(),
    };
    let s = match (sensor, unit) {
        ("acc", Some("m/s^2" | "m/s2" | "m/s²")) => 1.0,
        ("acc", Some("g")) => 1.0 / G0,
        ("gyr", Some("deg/s" | "°/s")) => 1.0 / DEG,
        ("gyr", Some("rad/s")) => 1.0,
        (_, Some("a.u.")) => counts.ok_or(ImuCalibrationError::ImucalCounts { sensor })?,
        _ => return Err(bad()),
    };
    if !(s.is_finite() && s > 0.0) {
        return Err(bad());
    }
    Ok(s)
}

/// `K R = x` with `K` the diagonal of the rows' norms and `R`'s rows of unit norm.
fn split_k_r(x: &Matrix3<f64>) -> (Matrix3<f64>, Matrix3<f64>) {
    let k = Vector3::from_fn(|i, _| x.row(i).norm());
    let r = Matrix3::from_fn(|i, j| x[(i, j)] / k[i]);
    (Matrix3::from_diagonal(&k), r)
}

impl ImucalCalibration {
    /// Reads imucal's JSON (format 2.0, `cal_type` Ferraris or Turntable; other keys, such
    /// as a custom subclass's, are ignored).
    ///
    /// # Errors
    ///
    /// Not JSON of that shape, another format version or calibration type.
    pub fn from_json(text: &str) -> Result<Self, ImuCalibrationError> {
        let c: ImucalCalibration =
            serde_json::from_str(text).map_err(|e| ImuCalibrationError::Json {
                what: "imucal calibration",
                message: e.to_string(),
            })?;
        if !matches!(c.format_version.as_str(), "2.0" | "2.0.0") {
            return Err(ImuCalibrationError::ImucalVersion {
                found: c.format_version,
            });
        }
        if !matches!(c.cal_type.as_str(), "Ferraris" | "Turntable") {
            return Err(ImuCalibrationError::ImucalCalType { found: c.cal_type });
        }
        Ok(c)
    }

    /// The file as imucal writes it (indented by 4).
    ///
    /// # Errors
    ///
    /// A non-finite number.
    pub fn to_json(&self) -> Result<String, ImuCalibrationError> {
        let mut out = Vec::new();
        let fmt = serde_json::ser::PrettyFormatter::with_indent(b"    ");
        let mut ser = serde_json::Serializer::with_formatter(&mut out, fmt);
        self.serialize(&mut ser)
            .map_err(|e| ImuCalibrationError::Json {
                what: "imucal calibration",
                message: e.to_string(),
            })?;
        Ok(String::from_utf8(out).expect("serde_json writes UTF-8"))
    }

    /// The SI correction (see the [module](self)); `counts` converts raw counts (`a.u.`).
    ///
    /// # Errors
    ///
    /// Output units other than imucal's (m/s^2, deg/s), a raw unit not converted, counts
    /// without their scale, a singular `K` or `R`.
    pub fn to_correction(&self, counts: CountsScale) -> Result<ImuCorrection, ImuCalibrationError> {
        unit_scale("acc_unit", self.acc_unit.as_deref(), None, "acc").and_then(|s| {
            if s == 1.0 {
                Ok(())
            } else {
                Err(ImuCalibrationError::ImucalUnit {
                    field: "acc_unit",
                    found: self.acc_unit.clone().unwrap_or_default(),
                })
            }
        })?;
        if self.gyr_unit.as_deref() != Some("deg/s") {
            return Err(ImuCalibrationError::ImucalUnit {
                field: "gyr_unit",
                found: self.gyr_unit.clone().unwrap_or("null".into()),
            });
        }
        let s_a = unit_scale(
            "from_acc_unit",
            self.from_acc_unit.as_deref(),
            counts.accel_counts_per_m_s2,
            "acc",
        )?;
        let s_g = unit_scale(
            "from_gyr_unit",
            self.from_gyr_unit.as_deref(),
            counts.gyro_counts_per_rad_s,
            "gyr",
        )?;
        let m_a = inv(&m(&self.R_a), "R_a")? * inv(&m(&self.K_a), "K_a")? * s_a;
        let m_g = inv(&m(&self.R_g), "R_g")? * inv(&m(&self.K_g), "K_g")? * (s_g * DEG);
        let c = ImuCorrection {
            accel: AccelCorrection {
                bias_m_s2: Vector3::from(self.b_a) / s_a,
                matrix: m_a,
            },
            gyro: GyroCorrection {
                bias_rad_s: Vector3::from(self.b_g) / s_g,
                matrix: m_g,
                g_sensitivity_rad_s_per_m_s2: m(&self.K_ga) / s_g,
            },
        };
        check_correction(&c)?;
        Ok(c)
    }

    /// imucal's form of an SI correction, for raw data in `from_acc_unit` / `from_gyr_unit`
    /// (`m/s^2`, `g`, `a.u.`; `deg/s`, `rad/s`, `a.u.` — counts with their scale).
    ///
    /// # Errors
    ///
    /// A unit not converted, counts without their scale, a singular matrix.
    pub fn from_correction(
        c: &ImuCorrection,
        from_acc_unit: &str,
        from_gyr_unit: &str,
        counts: CountsScale,
        comment: Option<String>,
    ) -> Result<Self, ImuCalibrationError> {
        check_correction(c)?;
        let s_a = unit_scale(
            "from_acc_unit",
            Some(from_acc_unit),
            counts.accel_counts_per_m_s2,
            "acc",
        )?;
        let s_g = unit_scale(
            "from_gyr_unit",
            Some(from_gyr_unit),
            counts.gyro_counts_per_rad_s,
            "gyr",
        )?;
        let (k_a, r_a) = split_k_r(&inv(&(c.accel.matrix / s_a), "accel.matrix")?);
        let (k_g, r_g) = split_k_r(&inv(&(c.gyro.matrix / (s_g * DEG)), "gyro.matrix")?);
        Ok(ImucalCalibration {
            acc_unit: Some("m/s^2".into()),
            gyr_unit: Some("deg/s".into()),
            from_acc_unit: Some(from_acc_unit.into()),
            from_gyr_unit: Some(from_gyr_unit.into()),
            comment,
            K_a: rows(&k_a),
            R_a: rows(&r_a),
            b_a: (c.accel.bias_m_s2 * s_a).into(),
            K_g: rows(&k_g),
            R_g: rows(&r_g),
            K_ga: rows(&(c.gyro.g_sensitivity_rad_s_per_m_s2 * s_g)),
            b_g: (c.gyro.bias_rad_s * s_g).into(),
            cal_type: "Ferraris".into(),
            format_version: "2.0".into(),
        })
    }

    /// The largest difference of any number from `other`'s, relative to the larger magnitude
    /// (at least 1): how closely two calibrations agree.
    pub fn max_difference(&self, other: &ImucalCalibration) -> f64 {
        let flat = |c: &ImucalCalibration| -> Vec<f64> {
            let mut v = Vec::with_capacity(51);
            for mm in [&c.K_a, &c.R_a, &c.K_g, &c.R_g, &c.K_ga] {
                v.extend(mm.iter().flatten());
            }
            v.extend(c.b_a);
            v.extend(c.b_g);
            v
        };
        flat(self)
            .iter()
            .zip(flat(other))
            .map(|(a, b)| (a - b).abs() / a.abs().max(b.abs()).max(1.0))
            .fold(0.0, f64::max)
    }
}
