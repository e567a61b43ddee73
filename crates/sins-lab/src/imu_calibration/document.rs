//! The `sins.imu-calibration/1` document (`docs/schemas/sins.imu-calibration-1.schema.json`).

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};
use sins_core::correction::{AccelCorrection, GyroCorrection, ImuCorrection};
use sins_core::ferraris::N_PARAMS;

use super::ImuCalibrationError;

/// The schema name and version of [`ImuCalibrationDoc`].
pub const SCHEMA: &str = "sins.imu-calibration/1";

/// The convention every document states.
pub const CONVENTION: &str = "f = M_a (f_raw - b_a); w = M_g (w_raw - b_g - G f), f the \
                              corrected specific force; raw and corrected in the sensor's own \
                              axes; SI units (m/s^2, rad/s)";

/// A table-free calibration as a document (SI units, numbers at full precision: the JSON
/// round trip is exact).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImuCalibrationDoc {
    /// [`SCHEMA`].
    pub schema: String,
    /// [`CONVENTION`].
    pub convention: String,
    /// How it was obtained: `ferraris`, `poses`, `imucal` (read from an imucal file).
    pub method: String,
    /// The record it was computed from, if any.
    pub source: Option<String>,
    /// The accelerometer triad.
    pub accel: AccelDoc,
    /// The gyro triad.
    pub gyro: GyroDoc,
    /// The parameters' covariance, if the method gives one.
    pub covariance: Option<CovarianceDoc>,
    /// What the σ and the covariance contain (and what not).
    pub sigma_note: Option<String>,
    /// The site: the gravity the calibration assumed, the latitude if it was given.
    pub site: SiteDoc,
    /// The static intervals used, in record order.
    pub static_intervals: Vec<IntervalDoc>,
    /// The rotations used (the Ferraris method's three; the poses method's transitions).
    pub rotations: Vec<RotationDoc>,
    /// Quality figures a user can judge a session by without a truth.
    pub quality: QualityDoc,
    /// What the user should know (reversed rotations, a mirrored gyro frame, …).
    pub warnings: Vec<String>,
}

/// The accelerometer correction `f = matrix (f_raw − bias_m_s2)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AccelDoc {
    /// Bias in the raw axes \[m/s²\].
    pub bias_m_s2: [f64; 3],
    /// Raw → corrected, rows \[1\].
    pub matrix: [[f64; 3]; 3],
    /// σ of the bias \[m/s²\].
    pub bias_sigma_m_s2: Option<[f64; 3]>,
    /// σ of every matrix element \[1\].
    pub matrix_sigma: Option<[[f64; 3]; 3]>,
}

/// The gyro correction `ω = matrix (ω_raw − bias_rad_s − G f)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GyroDoc {
    /// Bias in the raw axes \[rad/s\].
    pub bias_rad_s: [f64; 3],
    /// Raw → corrected, rows \[1\].
    pub matrix: [[f64; 3]; 3],
    /// `G`, acting on the corrected specific force \[rad/s per m/s²\].
    pub g_sensitivity_rad_s_per_m_s2: [[f64; 3]; 3],
    /// σ of the bias \[rad/s\].
    pub bias_sigma_rad_s: Option<[f64; 3]>,
    /// σ of every matrix element \[1\].
    pub matrix_sigma: Option<[[f64; 3]; 3]>,
    /// σ of every `G` element \[rad/s per m/s²\].
    pub g_sensitivity_sigma_rad_s_per_m_s2: Option<[[f64; 3]; 3]>,
}

/// A covariance of named parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CovarianceDoc {
    /// The parameters, in the order of the matrix's rows.
    pub parameters: Vec<String>,
    /// The covariance (SI units of the parameters).
    pub matrix: Vec<Vec<f64>>,
}

/// Where the calibration was made.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SiteDoc {
    /// Latitude \[rad\], if given (the Ferraris method does not use it).
    pub latitude_rad: Option<f64>,
    /// Height \[m\].
    pub height_m: f64,
    /// The gravity the static intervals were taken to measure \[m/s²\].
    pub gravity_m_s2: f64,
}

/// One static interval.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IntervalDoc {
    /// Its label (imucal's `x_p` …), if it has one.
    pub label: Option<String>,
    /// Start: the beginning of its first sample's interval \[s, record time\].
    pub start_s: f64,
    /// End: the end of its last sample \[s, record time\].
    pub end_s: f64,
    /// Samples in it.
    pub samples: u64,
    /// The mean raw specific force \[m/s²\].
    pub mean_specific_force_m_s2: [f64; 3],
    /// `|f| − g` of the mean after the calibration \[m/s²\].
    pub norm_residual_m_s2: f64,
}

/// One rotation between static intervals.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RotationDoc {
    /// Its label (imucal's `x_rot` …), if it has one.
    pub label: Option<String>,
    /// Start \[s, record time\].
    pub start_s: f64,
    /// End \[s, record time\].
    pub end_s: f64,
    /// Samples in it.
    pub samples: u64,
    /// The angle the raw gyros integrated (bias and g-sensitivity removed, before the gyro
    /// matrix), signed along the rotation's axis \[rad\].
    pub integrated_angle_rad: f64,
    /// The angle stated, if the method takes one \[rad\].
    pub stated_angle_rad: Option<f64>,
}

/// Quality figures (`null`: not computed by this method / not yet).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QualityDoc {
    /// RMS over the static intervals of `|f| − g` after the calibration \[m/s²\].
    pub pose_norm_rms_m_s2: Option<f64>,
    /// The largest `||f| − g|` \[m/s²\].
    pub pose_norm_max_m_s2: Option<f64>,
    /// RMS angle between the gravity direction the calibrated gyros carry across each
    /// transition and the next interval's \[deg\].
    pub gravity_transfer_rms_deg: Option<f64>,
    /// The largest such angle \[deg\].
    pub gravity_transfer_max_deg: Option<f64>,
    /// The RMS on transitions held out of the fit \[deg\].
    pub held_out_gravity_transfer_rms_deg: Option<f64>,
    /// Ferraris: for each axis the largest difference between the bias from the faces where
    /// it is vertical (used) and from those where it is horizontal \[m/s²\].
    pub accel_bias_spread_m_s2: Option<[f64; 3]>,
}

fn rows(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    [0, 1, 2].map(|i| [0, 1, 2].map(|j| m[(i, j)]))
}

fn matrix(r: &[[f64; 3]; 3]) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| r[i][j])
}

fn arr(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// The names of the 33 parameters, in [`sins_core::ferraris::param_vector`]'s order.
pub fn parameter_names() -> Vec<String> {
    let axes = ["x", "y", "z"];
    let mut out = Vec::with_capacity(N_PARAMS);
    let vec3 = |out: &mut Vec<String>, p: &str| {
        out.extend(axes.iter().map(|a| format!("{p}.{a}")));
    };
    let mat3 = |out: &mut Vec<String>, p: &str| {
        for i in axes {
            out.extend(axes.iter().map(|j| format!("{p}.{i}{j}")));
        }
    };
    vec3(&mut out, "accel.bias_m_s2");
    mat3(&mut out, "accel.matrix");
    vec3(&mut out, "gyro.bias_rad_s");
    mat3(&mut out, "gyro.matrix");
    mat3(&mut out, "gyro.g_sensitivity_rad_s_per_m_s2");
    out
}

impl ImuCalibrationDoc {
    /// A document of `correction` by `method`, with no σ, intervals or figures yet.
    pub fn new(method: &str, correction: &ImuCorrection, gravity_m_s2: f64) -> Self {
        let a = &correction.accel;
        let g = &correction.gyro;
        ImuCalibrationDoc {
            schema: SCHEMA.into(),
            convention: CONVENTION.into(),
            method: method.into(),
            source: None,
            accel: AccelDoc {
                bias_m_s2: arr(&a.bias_m_s2),
                matrix: rows(&a.matrix),
                bias_sigma_m_s2: None,
                matrix_sigma: None,
            },
            gyro: GyroDoc {
                bias_rad_s: arr(&g.bias_rad_s),
                matrix: rows(&g.matrix),
                g_sensitivity_rad_s_per_m_s2: rows(&g.g_sensitivity_rad_s_per_m_s2),
                bias_sigma_rad_s: None,
                matrix_sigma: None,
                g_sensitivity_sigma_rad_s_per_m_s2: None,
            },
            covariance: None,
            sigma_note: None,
            site: SiteDoc {
                latitude_rad: None,
                height_m: 0.0,
                gravity_m_s2,
            },
            static_intervals: Vec::new(),
            rotations: Vec::new(),
            quality: QualityDoc::default(),
            warnings: Vec::new(),
        }
    }

    /// Sets the covariance (in [`sins_core::ferraris::param_vector`]'s order) and the σ of
    /// every parameter from it.
    pub fn set_covariance(&mut self, cov: &nalgebra::SMatrix<f64, N_PARAMS, N_PARAMS>, note: &str) {
        let s: Vec<f64> = (0..N_PARAMS).map(|k| cov[(k, k)].max(0.0).sqrt()).collect();
        let v3 = |o: usize| [s[o], s[o + 1], s[o + 2]];
        let m3 = |o: usize| [0, 1, 2].map(|i| [0, 1, 2].map(|j| s[o + 3 * i + j]));
        self.accel.bias_sigma_m_s2 = Some(v3(0));
        self.accel.matrix_sigma = Some(m3(3));
        self.gyro.bias_sigma_rad_s = Some(v3(12));
        self.gyro.matrix_sigma = Some(m3(15));
        self.gyro.g_sensitivity_sigma_rad_s_per_m_s2 = Some(m3(24));
        self.covariance = Some(CovarianceDoc {
            parameters: parameter_names(),
            matrix: (0..N_PARAMS)
                .map(|i| (0..N_PARAMS).map(|j| cov[(i, j)]).collect())
                .collect(),
        });
        self.sigma_note = Some(note.into());
    }

    /// The correction the document holds.
    ///
    /// # Errors
    ///
    /// A non-finite number, or an accelerometer or gyro matrix that is singular.
    pub fn correction(&self) -> Result<ImuCorrection, ImuCalibrationError> {
        let c = ImuCorrection {
            accel: AccelCorrection {
                bias_m_s2: Vector3::from(self.accel.bias_m_s2),
                matrix: matrix(&self.accel.matrix),
            },
            gyro: GyroCorrection {
                bias_rad_s: Vector3::from(self.gyro.bias_rad_s),
                matrix: matrix(&self.gyro.matrix),
                g_sensitivity_rad_s_per_m_s2: matrix(&self.gyro.g_sensitivity_rad_s_per_m_s2),
            },
        };
        check_correction(&c)?;
        Ok(c)
    }

    /// The document as pretty JSON (every number at full precision).
    ///
    /// # Errors
    ///
    /// A non-finite number (JSON has none).
    pub fn to_json(&self) -> Result<String, ImuCalibrationError> {
        serde_json::to_string_pretty(self).map_err(|e| ImuCalibrationError::Json {
            what: SCHEMA,
            message: e.to_string(),
        })
    }

    /// Reads a document, checking its schema first (another schema or version is
    /// [`ImuCalibrationError::Schema`]) and its correction ([`Self::correction`]).
    ///
    /// # Errors
    ///
    /// Not JSON, another schema, a missing or unknown key, a singular matrix.
    pub fn from_json(text: &str) -> Result<Self, ImuCalibrationError> {
        let json = |e: serde_json::Error| ImuCalibrationError::Json {
            what: SCHEMA,
            message: e.to_string(),
        };
        let v: serde_json::Value = serde_json::from_str(text).map_err(json)?;
        match v.get("schema").and_then(|s| s.as_str()) {
            Some(SCHEMA) => {}
            found => {
                return Err(ImuCalibrationError::Schema {
                    expected: SCHEMA,
                    found: found.map(str::to_string),
                })
            }
        }
        let doc: ImuCalibrationDoc = serde_json::from_value(v).map_err(json)?;
        doc.correction()?;
        Ok(doc)
    }
}

/// Below it (|det|) a correction matrix is singular: it would erase a direction.
const MIN_DETERMINANT: f64 = 1e-9;

/// The checks of [`ImuCalibrationDoc::correction`]: finite numbers, invertible matrices.
pub(crate) fn check_correction(c: &ImuCorrection) -> Result<(), ImuCalibrationError> {
    let finite = |xs: &[f64], what| {
        if xs.iter().all(|x| x.is_finite()) {
            Ok(())
        } else {
            Err(ImuCalibrationError::NonFinite { what })
        }
    };
    finite(c.accel.bias_m_s2.as_slice(), "accel.bias_m_s2")?;
    finite(c.accel.matrix.as_slice(), "accel.matrix")?;
    finite(c.gyro.bias_rad_s.as_slice(), "gyro.bias_rad_s")?;
    finite(c.gyro.matrix.as_slice(), "gyro.matrix")?;
    finite(
        c.gyro.g_sensitivity_rad_s_per_m_s2.as_slice(),
        "gyro.g_sensitivity_rad_s_per_m_s2",
    )?;
    for (what, m) in [
        ("accel.matrix", &c.accel.matrix),
        ("gyro.matrix", &c.gyro.matrix),
    ] {
        let d = m.determinant();
        if !(d.abs() > MIN_DETERMINANT) {
            return Err(ImuCalibrationError::SingularMatrix {
                what,
                determinant: d,
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample_doc() -> ImuCalibrationDoc {
        let c = ImuCorrection {
            accel: AccelCorrection {
                bias_m_s2: Vector3::new(0.1 + 0.2, -1.0 / 3.0, 1e-17),
                matrix: Matrix3::new(1.0 / 7.0 + 1.0, 0.1, 0.0, 0.0, 0.99, 1e-300, 0.0, 0.0, 1.0),
            },
            gyro: GyroCorrection {
                bias_rad_s: Vector3::new(std::f64::consts::PI * 1e-5, 0.0, -2.5e-7),
                matrix: Matrix3::identity() * (1.0 + f64::EPSILON),
                g_sensitivity_rad_s_per_m_s2: Matrix3::from_element(1.0 / 3.0e5),
            },
        };
        let mut d = ImuCalibrationDoc::new("ferraris", &c, 9.81);
        d.set_covariance(
            &nalgebra::SMatrix::<f64, N_PARAMS, N_PARAMS>::from_fn(|i, j| {
                if i == j {
                    1e-6 / (i + 1) as f64
                } else {
                    0.0
                }
            }),
            "noise",
        );
        d.static_intervals.push(IntervalDoc {
            label: Some("x_p".into()),
            start_s: 0.1,
            end_s: 7.3,
            samples: 731,
            mean_specific_force_m_s2: [9.8, 0.01, -0.02],
            norm_residual_m_s2: 1e-3 / 3.0,
        });
        d
    }

    #[test]
    fn json_round_trip_is_exact() {
        let d = sample_doc();
        let back = ImuCalibrationDoc::from_json(&d.to_json().unwrap()).unwrap();
        assert_eq!(back, d);
        assert_eq!(back.correction().unwrap(), d.correction().unwrap());
        assert_eq!(parameter_names().len(), N_PARAMS);
    }

    #[test]
    fn another_schema_or_a_singular_matrix_is_refused() {
        let text = sample_doc().to_json().unwrap();
        let other = text.replace(SCHEMA, "sins.imu-calibration/2");
        assert_eq!(
            ImuCalibrationDoc::from_json(&other).unwrap_err(),
            ImuCalibrationError::Schema {
                expected: SCHEMA,
                found: Some("sins.imu-calibration/2".into())
            }
        );
        let e = ImuCalibrationDoc::from_json("{\"K_a\": 1}").unwrap_err();
        assert!(
            matches!(e, ImuCalibrationError::Schema { found: None, .. }),
            "{e}"
        );
        let mut d = sample_doc();
        d.gyro.matrix[2] = [0.0; 3];
        let e = ImuCalibrationDoc::from_json(&d.to_json().unwrap()).unwrap_err();
        assert!(
            matches!(
                e,
                ImuCalibrationError::SingularMatrix {
                    what: "gyro.matrix",
                    ..
                }
            ),
            "{e}"
        );
        let e = ImuCalibrationDoc::from_json(&text.replace("\"method\"", "\"mthd\"")).unwrap_err();
        assert!(matches!(e, ImuCalibrationError::Json { .. }), "{e}");
    }
}
