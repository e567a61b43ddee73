//! The truth beside the samples: per sample ([`Truth`]) and per dwell ([`DwellTruth`]).
//!
//! # Examples
//!
//! A dwell's truth is the Earth rate and the specific force of the site in the sensor axes of
//! its attitude, and every sample of the dwell carries the same truth:
//!
//! ```
//! use sins_core::frame::LocalFrame;
//! use sins_core::pipeline::TableState;
//! use sins_rig::prelude::*;
//!
//! let sc = Scenario::paper(ImuErrors::none(), PaperSchedule { dwell_s: 1.0, ..Default::default() });
//! let site = sc.site;
//! let d = Simulator::dwells(&sc)?[0];
//! let c = d.attitude.dcm();
//! assert!((d.rate_s - c * site.earth_rate(LocalFrame::Onhe)).norm() < 1e-18);
//! assert!((d.specific_force_s - c * site.specific_force(LocalFrame::Onhe)).norm() < 1e-12);
//! let (_, t) = Simulator::new(&sc)?.nth(10).unwrap();
//! assert!(t.t_s > d.start_s && t.t_s <= d.end_s && t.step_index == d.step_index);
//! assert!((t.rate_s - d.rate_s).norm() < 1e-18);
//! assert_eq!(TableState::from(&t), TableState { step_index: d.step_index, moving: false });
//! # Ok::<(), RigError>(())
//! ```

use nalgebra::Vector3;
use sins_core::attitude::Attitude;
use sins_core::pipeline::TableState;

use crate::schedule::SeriesTag;

/// The truth beside a sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Truth {
    /// End of the sample interval \[s\].
    pub t_s: f64,
    /// The true attitude `C` (ONHE → sensor) at `t_s`, the base's motion included.
    pub attitude: Attitude,
    /// The true inertial angular rate in sensor axes at `t_s` \[rad/s\].
    pub rate_s: Vector3<f64>,
    /// The true specific force in sensor axes at `t_s` \[m/s²\].
    pub specific_force_s: Vector3<f64>,
    /// Index of the schedule step in force at `t_s`.
    pub step_index: usize,
    /// Its series label.
    pub series: SeriesTag,
    /// Whether the table moved at any time within the sample interval (the base's motion is
    /// not counted: see [`Truth::velocity_m_s`]).
    pub moving: bool,
    /// The gyro bias in force during the sample (fixed + Gauss–Markov + random walk) \[rad/s\].
    pub gyro_bias_rad_s: Vector3<f64>,
    /// The accelerometer bias in force during the sample \[m/s²\].
    pub accel_bias_m_s2: Vector3<f64>,
    /// Commanded cumulative angle of each platform axis X, Y, Z since the start \[rad\].
    pub table_angle_commanded_rad: Vector3<f64>,
    /// Realised cumulative angle of each platform axis X, Y, Z since the start \[rad\].
    pub table_angle_actual_rad: Vector3<f64>,
    /// The sensor's velocity relative to the Earth, ONHE \[m/s\]: the base's vibration (zero
    /// on a fixed base; [`super::base`]).
    pub velocity_m_s: Vector3<f64>,
}

/// The truth of one dwell: what a readings-level Monte Carlo needs without generating samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DwellTruth {
    /// Index of the dwell step in the schedule.
    pub step_index: usize,
    /// Its series label.
    pub series: SeriesTag,
    /// Start \[s\].
    pub start_s: f64,
    /// End \[s\].
    pub end_s: f64,
    /// The true attitude `C` (ONHE → sensor) during the dwell.
    pub attitude: Attitude,
    /// The true angular rate `C ω_n` in sensor axes \[rad/s\].
    pub rate_s: Vector3<f64>,
    /// The true specific force `C g_n` in sensor axes \[m/s²\].
    pub specific_force_s: Vector3<f64>,
}
impl From<&Truth> for TableState {
    /// The table state of the truth, for `sins_core::pipeline::calibrate_with_table`.
    fn from(t: &Truth) -> Self {
        TableState {
            step_index: t.step_index,
            moving: t.moving,
        }
    }
}
