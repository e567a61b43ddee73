//! A full sensor correction of an IMU, in the convention the hand-calibration tools use:
//! `f = M_a (f_raw − b_a)` and `ω = M_g (ω_raw − b_g − G f)`, with `f` the *corrected* specific
//! force.
//!
//! This is the form a user loads into their own code (imu_tk, imucal and Kalibr write a
//! calibration this way): a bias vector and a 3×3 matrix per triad, plus the gyro
//! g-sensitivity. The turntable procedure's [`Calibration`](crate::procedure::Calibration)
//! reports small *errors* of the sensor (`raw = (I + ΔD) x + b`); [`ImuCorrection`] is the
//! *inverse* map, what to apply to raw data. The table-free estimators (poses, Ferraris) return
//! it directly.
//!
//! # Examples
//!
//! ```
//! use nalgebra::{Matrix3, Vector3};
//! use sins_core::correction::{AccelCorrection, GyroCorrection, ImuCorrection};
//!
//! let cal = ImuCorrection {
//!     accel: AccelCorrection {
//!         bias_m_s2: Vector3::new(0.1, 0.0, 0.0),
//!         matrix: Matrix3::from_diagonal(&Vector3::new(1.01, 1.0, 1.0)),
//!     },
//!     gyro: GyroCorrection::identity(),
//! };
//! let (f, w) = cal.apply(&Vector3::new(1.1, 0.0, 9.8), &Vector3::zeros());
//! assert!((f - Vector3::new(1.01, 0.0, 9.8)).norm() < 1e-12);
//! assert_eq!(w, Vector3::zeros());
//! ```

use nalgebra::{Matrix3, Vector3};

/// The accelerometer triad's correction: `f = matrix · (f_raw − bias_m_s2)`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct AccelCorrection {
    /// Bias in the raw sensor axes \[m/s²\].
    pub bias_m_s2: Vector3<f64>,
    /// Scale, non-orthogonality and misalignment: raw (after the bias) → corrected axes \[1\].
    pub matrix: Matrix3<f64>,
}

/// The gyro triad's correction: `ω = matrix · (ω_raw − bias_rad_s − g_sensitivity · f)`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct GyroCorrection {
    /// Bias in the raw sensor axes \[rad/s\].
    pub bias_rad_s: Vector3<f64>,
    /// Scale, non-orthogonality and misalignment: raw (after bias and g-sensitivity) →
    /// corrected axes \[1\].
    pub matrix: Matrix3<f64>,
    /// g-sensitivity `G` acting on the corrected specific force \[rad/s per m/s²\].
    pub g_sensitivity_rad_s_per_m_s2: Matrix3<f64>,
}

/// The correction of a whole IMU (both triads).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ImuCorrection {
    /// The accelerometers.
    pub accel: AccelCorrection,
    /// The gyros.
    pub gyro: GyroCorrection,
}

impl AccelCorrection {
    /// No correction: zero bias, identity matrix.
    pub fn identity() -> Self {
        AccelCorrection {
            bias_m_s2: Vector3::zeros(),
            matrix: Matrix3::identity(),
        }
    }

    /// The corrected specific force \[m/s²\] from the raw one \[m/s²\].
    pub fn apply(&self, f_raw_m_s2: &Vector3<f64>) -> Vector3<f64> {
        self.matrix * (f_raw_m_s2 - self.bias_m_s2)
    }
}

impl GyroCorrection {
    /// No correction: zero bias and g-sensitivity, identity matrix.
    pub fn identity() -> Self {
        GyroCorrection {
            bias_rad_s: Vector3::zeros(),
            matrix: Matrix3::identity(),
            g_sensitivity_rad_s_per_m_s2: Matrix3::zeros(),
        }
    }

    /// The corrected rate \[rad/s\] from the raw rate \[rad/s\] and the *corrected* specific
    /// force \[m/s²\].
    pub fn apply(&self, w_raw_rad_s: &Vector3<f64>, f_m_s2: &Vector3<f64>) -> Vector3<f64> {
        self.matrix * (w_raw_rad_s - self.bias_rad_s - self.g_sensitivity_rad_s_per_m_s2 * f_m_s2)
    }
}

impl Default for AccelCorrection {
    fn default() -> Self {
        Self::identity()
    }
}

impl Default for GyroCorrection {
    fn default() -> Self {
        Self::identity()
    }
}

impl Default for ImuCorrection {
    fn default() -> Self {
        Self::identity()
    }
}

impl ImuCorrection {
    /// No correction.
    pub fn identity() -> Self {
        ImuCorrection {
            accel: AccelCorrection::identity(),
            gyro: GyroCorrection::identity(),
        }
    }

    /// Corrected specific force \[m/s²\] and rate \[rad/s\] from raw ones.
    pub fn apply(
        &self,
        f_raw_m_s2: &Vector3<f64>,
        w_raw_rad_s: &Vector3<f64>,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let f = self.accel.apply(f_raw_m_s2);
        let w = self.gyro.apply(w_raw_rad_s, &f);
        (f, w)
    }

    /// Corrected increments over a sample of length `dt_s`: `(Δθ [rad], Δv [m/s])` from raw
    /// ones. The biases are rates, so they enter multiplied by `dt_s`; the g-sensitivity acts
    /// on the corrected velocity increment (exact for a constant specific force over the
    /// sample).
    pub fn apply_increments(
        &self,
        dtheta_raw_rad: &Vector3<f64>,
        dv_raw_m_s: &Vector3<f64>,
        dt_s: f64,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let dv = self.accel.matrix * (dv_raw_m_s - self.accel.bias_m_s2 * dt_s);
        let dtheta = self.gyro.matrix
            * (dtheta_raw_rad
                - self.gyro.bias_rad_s * dt_s
                - self.gyro.g_sensitivity_rad_s_per_m_s2 * dv);
        (dtheta, dv)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn increments_agree_with_rates() {
        let cal = ImuCorrection {
            accel: AccelCorrection {
                bias_m_s2: Vector3::new(0.1, -0.2, 0.3),
                matrix: Matrix3::new(1.01, 0.002, 0.0, 0.0, 0.99, -0.003, 0.001, 0.0, 1.02),
            },
            gyro: GyroCorrection {
                bias_rad_s: Vector3::new(1e-3, 2e-3, -1e-3),
                matrix: Matrix3::new(1.0, 0.01, 0.0, 0.0, 1.02, 0.0, -0.01, 0.0, 0.98),
                g_sensitivity_rad_s_per_m_s2: Matrix3::from_diagonal(&Vector3::new(
                    1e-5, 2e-5, 3e-5,
                )),
            },
        };
        let f_raw = Vector3::new(0.3, 0.4, 9.9);
        let w_raw = Vector3::new(0.01, -0.02, 0.5);
        let dt = 0.01;
        let (f, w) = cal.apply(&f_raw, &w_raw);
        let (dth, dv) = cal.apply_increments(&(w_raw * dt), &(f_raw * dt), dt);
        assert!((dv / dt - f).norm() < 1e-12);
        assert!((dth / dt - w).norm() < 1e-12);
        // The bias is removed before the matrix acts.
        let (f0, _) = cal.apply(&cal.accel.bias_m_s2, &Vector3::zeros());
        assert!(f0.norm() < 1e-15);
    }
}
