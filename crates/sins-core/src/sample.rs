//! IMU samples: the increments a strapdown IMU outputs, simulated or read from a log.
//!
//! # Examples
//!
//! The mean rate and specific force of a sample are its increments over its interval:
//!
//! ```
//! use nalgebra::Vector3;
//! use sins_core::sample::ImuSample;
//! use sins_core::units::{DEG_PER_S, G0};
//!
//! let dt_s = 0.01;
//! let s = ImuSample {
//!     t_s: 1.0,
//!     dt_s,
//!     dtheta_rad: Vector3::new(0.0, 0.0, 10.0 * DEG_PER_S * dt_s), // 10 deg/s about z
//!     dv_m_s: Vector3::new(0.0, 0.0, G0 * dt_s),                    // 1 g along z
//! };
//! assert!((s.rate_rad_s().z - 10.0 * DEG_PER_S).abs() < 1e-12);
//! assert!((s.specific_force_m_s2() - Vector3::new(0.0, 0.0, G0)).norm() < 1e-12);
//! ```

use nalgebra::Vector3;

/// One IMU output sample: increments over `[t_s − dt_s, t_s]` in sensor axes.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ImuSample {
    /// End of the sample interval \[s\].
    pub t_s: f64,
    /// Length of the sample interval \[s\].
    pub dt_s: f64,
    /// Angle increment ∫ω dt in sensor axes \[rad\].
    pub dtheta_rad: Vector3<f64>,
    /// Velocity increment ∫f dt in sensor axes \[m/s\].
    pub dv_m_s: Vector3<f64>,
}

impl ImuSample {
    /// The mean angular rate over the sample \[rad/s\].
    pub fn rate_rad_s(&self) -> Vector3<f64> {
        self.dtheta_rad / self.dt_s
    }

    /// The mean specific force over the sample \[m/s²\].
    pub fn specific_force_m_s2(&self) -> Vector3<f64> {
        self.dv_m_s / self.dt_s
    }
}
