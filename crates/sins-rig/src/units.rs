//! Units: everything in [`sins_core::units`] plus the few the rig's datasheet builders need.
//!
//! Multiply a value in the named unit by the constant to get SI; divide to get back.
//!
//! ```
//! use sins_rig::units::*;
//! let arrw = 10.0 * MICRO_G_PER_SQRT_HOUR; // acceleration random walk [m/s²/√s]
//! assert!((arrw / MICRO_G_PER_SQRT_HOUR - 10.0).abs() < 1e-12);
//! ```
pub use sins_core::units::*;

/// One degree per second per root hertz [rad/s/√Hz = rad/√s] (gyro noise density).
pub const DEG_PER_S_PER_SQRT_HZ: f64 = DEG;
/// One micro-g per root hour \[m/s²/√s\] (acceleration random walk).
pub const MICRO_G_PER_SQRT_HOUR: f64 = MICRO_G / 60.0;
/// One metre per second per hour \[m/s²\] (accelerometer bias in velocity-drift units).
pub const M_S_PER_HOUR: f64 = 1.0 / HOUR;
/// One percent (scale-factor error, cross-axis sensitivity) \[1\].
pub const PERCENT: f64 = 1e-2;
