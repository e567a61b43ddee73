//! Units: multiply a value in the named unit by the constant to get SI; divide to get back.
//!
//! ```
//! use sins_core::units::*;
//! let bias_rad_s = 0.01 * DEG_PER_HOUR;
//! assert!((bias_rad_s / DEG_PER_HOUR - 0.01).abs() < 1e-15);
//! ```
use core::f64::consts::PI;

/// One degree \[rad\].
pub const DEG: f64 = PI / 180.0;
/// One minute of arc \[rad\].
pub const ARCMIN: f64 = DEG / 60.0;
/// One second of arc \[rad\].
pub const ARCSEC: f64 = DEG / 3600.0;
/// One milliradian \[rad\].
pub const MRAD: f64 = 1e-3;
/// One microradian \[rad\].
pub const URAD: f64 = 1e-6;
/// One hour \[s\].
pub const HOUR: f64 = 3600.0;
/// One degree per hour \[rad/s\] (gyro bias, bias instability).
pub const DEG_PER_HOUR: f64 = DEG / HOUR;
/// One degree per second \[rad/s\].
pub const DEG_PER_S: f64 = DEG;
/// One degree per root hour \[rad/√s\] (angle random walk).
pub const DEG_PER_SQRT_HOUR: f64 = DEG / 60.0;
/// One degree per hour per root hour \[rad/s/√s\] (rate random walk).
pub const DEG_PER_HOUR_PER_SQRT_HOUR: f64 = DEG_PER_HOUR / 60.0;
/// Standard gravity, the unit "g" of datasheets \[m/s²\] (not the local gravity).
pub const G0: f64 = 9.806_65;
/// One milli-g \[m/s²\].
pub const MILLI_G: f64 = 1e-3 * G0;
/// One micro-g \[m/s²\].
pub const MICRO_G: f64 = 1e-6 * G0;
/// One micro-g per root hertz [m/s²/√Hz = m/s/√s] (velocity random walk).
pub const MICRO_G_PER_SQRT_HZ: f64 = MICRO_G;
/// One metre per second per root hour \[m/s/√s\] (velocity random walk).
pub const M_S_PER_SQRT_HOUR: f64 = 1.0 / 60.0;
/// One part per million (scale-factor error) \[1\].
pub const PPM: f64 = 1e-6;
