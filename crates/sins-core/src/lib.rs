//! # sins-core
//!
//! The mathematics of autonomous initial alignment of a strapdown inertial navigation system
//! (SINS) with a preliminary autocalibration of its gyros and accelerometers by series of fixed
//! turns on a rotary device (Zakharin, Ponomarenko, Karnaukh, 2018 — "the paper").
//!
//! No I/O, no randomness and no allocation in anything that runs per sample or per solve;
//! `#![no_std]` when the `std` feature is off.
//!
//! ## Data path
//! samples → [`filters`] (averaging, static detection) → per-position readings →
//! [`lsq`] (least squares) inside [`procedure`] → calibration + attitude ([`attitude`]).
//! For Monte Carlo runs, [`procedure::batch`] runs the `Paper` model on many trials at once in
//! SIMD lanes (the instruction set, [`procedure::batch::Simd`], chosen at run time).
//!
//! ## Notation (the paper's, see `docs/method.md` of the project)
//! | symbol | meaning | code |
//! |---|---|---|
//! | ONHE | geographic frame: north, up (H), east | [`frame::LocalFrame::Onhe`] |
//! | OX1Y1Z1 | sensor frame (sensitive axes) | "sensor axes", suffix `_s` |
//! | OXYZ | platform (mounting) frame of the turntable | "platform axes", suffix `_p` |
//! | Q | platform → sensor DCM, `x_s = Q x_p` | `q_sensor_from_platform` |
//! | C | local-level → sensor DCM, `x_s = C x_n` | [`attitude::Attitude`] |
//! | g_n, ω_n | apparent acceleration and Earth rate in the local-level frame | [`frame::Site`] |
//! | Φ | small attitude error, `C_true = C_est (I + [Φ×])` (eq. 6) | [`attitude::AttitudeError`] |
//!
//! ## Example: two-vector alignment (eq. 1) and its predicted error (eq. 2)
//! ```
//! use sins_core::prelude::*;
//! let site = Site::new(60.0 * DEG, 0.0).unwrap();
//! let frame = LocalFrame::Ned;
//! // A level IMU facing north-east (heading 45°).
//! let truth = Attitude::from_euler(frame, Euler::new(45.0 * DEG, 0.0, 0.0));
//! let f_s = truth.dcm() * site.specific_force(frame);
//! let w_s = truth.dcm() * site.earth_rate(frame);
//! let est = two_vector(&f_s, &w_s, frame, &TwoVectorConfig::default()).unwrap();
//! let err = est.error_to(&truth);
//! assert!(err.angle_rad() < 1e-12);
//! ```
//!
//! # Feature flags
//! - `std` (default): the standard library.
//! - `libm`: float maths through `libm`, for `no_std` targets (use `default-features = false,
//!   features = ["libm"]`).
//! - `faer`: the dynamic-size least-squares path (`lsq::dynamic`) through faer; implies `std`.
//! - the [`pipeline`] module (samples with table state, or detected static intervals, through
//!   the filters to the procedure) needs `std`.
#![cfg_attr(not(feature = "std"), no_std)]
#![cfg_attr(docsrs, feature(doc_cfg))]

#[cfg(not(any(feature = "std", feature = "libm")))]
compile_error!("sins-core needs either the `std` or the `libm` feature for float maths");

pub mod align;
pub mod attitude;
pub mod axes;
pub mod controller;
pub mod correction;
pub mod earth;
pub mod error;
pub mod ferraris;
pub mod filters;
pub mod frame;
pub(crate) mod lanes;
pub mod lsq;
pub(crate) mod math;
pub mod params;
#[cfg(feature = "std")]
pub mod pipeline;
pub mod platform;
pub mod poses;
pub mod procedure;
pub mod sample;
pub mod strapdown;
pub mod two_vector;
pub mod units;

pub use error::Error;
pub use platform::PlatformAxis;
pub use sample::ImuSample;

/// The items most programs need, for `use sins_core::prelude::*`.
pub mod prelude {
    pub use crate::attitude::{Attitude, AttitudeError, Euler};
    pub use crate::axes::SensorAxes;
    pub use crate::earth::{normal_gravity, EARTH_RATE_RAD_S};
    pub use crate::frame::{LocalFrame, Site};
    pub use crate::platform::PlatformAxis;
    pub use crate::sample::ImuSample;
    pub use crate::two_vector::{two_vector, two_vector_error_model, TwoVectorConfig};
    pub use crate::units::*;
    pub use crate::Error;
}
