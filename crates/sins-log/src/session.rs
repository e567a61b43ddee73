//! What a rig session puts beside the samples, as plain data: the turntable's state, the
//! simulator's truth and the scenario (as JSON text). The rig's own types are converted to
//! these by the caller (the `sins` command), so reading or writing a log links no simulator.
//!
//! # Examples
//!
//! Table records written to a session log read back unchanged:
//!
//! ```
//! use nalgebra::Vector3;
//! use sins_core::units::DEG;
//! use sins_log::{read_table_from, SessionWriter, TableRecord, WriterOptions};
//!
//! let mut w = SessionWriter::new(std::io::Cursor::new(Vec::new()), &WriterOptions::default())?;
//! let records: Vec<TableRecord> = (0..3)
//!     .map(|k| TableRecord {
//!         t_s: 0.01 * (k + 1) as f64,
//!         angle_commanded_rad: Vector3::new(0.0, 0.0, 22.5 * DEG * k as f64),
//!         angle_measured_rad: Vector3::new(0.0, 0.0, 22.5 * DEG * k as f64 + 1e-6),
//!         step_index: 2 * k,
//!         series: 1,
//!         moving: false,
//!     })
//!     .collect();
//! for r in &records {
//!     w.write_table_state(r)?;
//! }
//! let bytes = w.finish()?.into_inner();
//! let back = read_table_from(&mut std::io::Cursor::new(&bytes), bytes.len() as u64)?;
//! assert_eq!(back, records);
//! # Ok::<(), sins_log::LogError>(())
//! ```

use nalgebra::Vector3;
use sins_core::attitude::Attitude;

/// The turntable at one instant, as logged on [`TABLE_TOPIC`](crate::TABLE_TOPIC).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TableRecord {
    /// Time \[s\].
    pub t_s: f64,
    /// Commanded cumulative angle of the platform axes X, Y, Z \[rad\].
    pub angle_commanded_rad: Vector3<f64>,
    /// Measured (realised) cumulative angle of the platform axes X, Y, Z \[rad\].
    pub angle_measured_rad: Vector3<f64>,
    /// Index of the schedule step in force.
    pub step_index: usize,
    /// The step's series label (0 = no series).
    pub series: u8,
    /// Whether the table moved within the sample.
    pub moving: bool,
}

/// The simulator's truth beside a sample, as logged on [`TRUTH_TOPIC`](crate::TRUTH_TOPIC).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruthRecord {
    /// End of the sample interval \[s\].
    pub t_s: f64,
    /// The true attitude `C` (local frame → sensor) at `t_s`.
    pub attitude: Attitude,
    /// The true inertial angular rate in sensor axes \[rad/s\].
    pub rate_s: Vector3<f64>,
    /// The true specific force in sensor axes \[m/s²\].
    pub specific_force_s: Vector3<f64>,
    /// The gyro bias in force during the sample \[rad/s\].
    pub gyro_bias_rad_s: Vector3<f64>,
    /// The accelerometer bias in force during the sample \[m/s²\].
    pub accel_bias_m_s2: Vector3<f64>,
    /// Commanded cumulative angle of each platform axis X, Y, Z \[rad\].
    pub table_angle_commanded_rad: Vector3<f64>,
    /// Realised cumulative angle of each platform axis X, Y, Z \[rad\].
    pub table_angle_actual_rad: Vector3<f64>,
    /// Index of the schedule step in force.
    pub step_index: usize,
    /// Its series label (0 = no series).
    pub series: u8,
    /// Whether the table moved at any time within the sample interval.
    pub moving: bool,
}

/// The scenario of a simulated session, stored as metadata
/// [`SCENARIO_METADATA`](crate::SCENARIO_METADATA).
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioRecord {
    /// The scenario as JSON (the rig's `Scenario::to_json_string`).
    pub json: String,
    /// Its Monte Carlo seed.
    pub seed: u64,
    /// Its trial number.
    pub trial: u64,
    /// The simulated length \[s\], when known.
    pub duration_s: Option<f64>,
}
