//! # sins-log
//!
//! Session logs: one MCAP file per rig session, simulated or real, that ROS 2 tools (rosbag2,
//! whose default storage is MCAP) and Foxglove open; and readers for what other tools wrote.
//!
//! # What a session file holds
//! | topic | schema (`ros2msg`, CDR) | content |
//! |---|---|---|
//! | `/imu/data` | `sensor_msgs/msg/Imu` | per sample: `header.stamp` = `t_s`, `frame_id` `"imu"`, `angular_velocity` = Δθ/dt \[rad/s\], `linear_acceleration` = Δv/dt \[m/s²\], orientation unknown (`orientation_covariance[0] = -1`), other covariances 0 |
//! | `/imu/increments` | `sins_msgs/msg/ImuIncrement` | the raw increments, exact: `header`, `float64 t_s`, `float64 dt_s`, `geometry_msgs/Vector3 dtheta_rad`, `geometry_msgs/Vector3 dv_m_s` (sensor axes); channel metadata `imu_topic = /imu/data` |
//! | `/rig/table` | `sins_msgs/msg/TableState` | `t_s`, commanded and measured cumulative angles of the platform axes X, Y, Z (`geometry_msgs/Vector3`, rad), `uint32 step_index`, `uint8 series`, `bool moving` |
//! | `/sim/truth` | `sins_msgs/msg/Truth` | simulated sessions: attitude `C` (row-major DCM, local frame named), true rate and specific force, biases in force, table angles, step, series, moving |
//!
//! The full schema texts are in [`msgs`] (they are stored in the file too). Message
//! `log_time` = `publish_time` = `t_s` in nanoseconds. Simulated sessions carry the scenario
//! (site, IMU error model, turntable, schedule, sample rate, seed, trial) as a metadata record
//! named [`SCENARIO_METADATA`] whose key `scenario` is the scenario's JSON, so the file alone
//! reproduces the run. Results of a procedure run on the log are attachments
//! `results/<name>.json`. Chunks are zstd-compressed (lz4 or none on request) with message
//! indexes, chunk indexes, statistics and summary offsets, so readers seek fast.
//!
//! The `Imu` message carries rates, which are increments divided by `dt` and so not exact: the
//! increments channel is what makes the round trip bit for bit.
//!
//! # Reading
//! [`read_record`] is the front door: it detects the format from the content — an MCAP file,
//! a rosbag2 folder, PSINS text, CSV ([`recording`]) — and returns the samples with what the
//! file states (site, sensor axes, scenario, irregular timing); [`stream_record`] hands them
//! to a sink instead, which may stop the reading (a span of a long record in bounded memory).
//! [`read_imu`] / [`ImuReader`] read any MCAP with `sensor_msgs/msg/Imu` (see [`read_imu`] for
//! how the topic is chosen and how rates become increments), in log-time order whatever the
//! file's order, checking every CRC the format has; [`info`] summarises a file;
//! [`psins::read_psins`] reads the PSINS text format ([`psins::PsinsReader`] streams it),
//! [`csv::read_csv`] CSV ([`csv::CsvReader`] streams it).
//! Sample times must be strictly increasing and evenly spaced: a time gap or a change of rate
//! is a [`LogError::TimeGap`] / [`LogError::RateChange`] (tolerance [`INTERVAL_TOLERANCE`]
//! about the median period), never folded into one increment — or, in report mode
//! ([`ImuReader::report_irregularities`], the default of [`read_record`]), a
//! [`TimeIrregularity`] in a list, the gap left as a hole between samples; times a log cannot
//! hold are [`LogError::OutOfRange`]. The table state, the truth and the
//! scenario are written from the plain records of [`session`]; this crate depends on
//! `sins-core` alone. Bad files give a [`LogError`] that says
//! what is wrong and where; memory is bounded (see [`records`]'s limits
//! [`MAX_RECORD_BYTES`], [`MAX_CHUNK_BYTES`], and [`MAX_REORDER_BYTES`]), and a size the
//! machine cannot give is [`LogError::OutOfMemory`], not an abort.
//!
//! # Example
//! ```
//! use sins_log::{read_imu_bytes, SessionWriter, WriterOptions};
//! use sins_core::sample::ImuSample;
//! use nalgebra::Vector3;
//!
//! let mut w = SessionWriter::new(std::io::Cursor::new(Vec::new()), &WriterOptions::default())?;
//! let s = ImuSample {
//!     t_s: 0.01,
//!     dt_s: 0.01,
//!     dtheta_rad: Vector3::new(1e-7, 2e-7, 3e-7),
//!     dv_m_s: Vector3::new(0.0, 0.098, 0.0),
//! };
//! w.write_sample(&s)?;
//! let bytes = w.finish()?.into_inner();
//! assert_eq!(read_imu_bytes(&bytes, None)?, vec![s]);
//! # Ok::<(), sins_log::LogError>(())
//! ```

pub mod annotate;
pub mod controller;
pub mod csv;
mod error;
pub mod msgs;
pub mod output;
pub mod psins;
mod reader;
pub mod recording;
pub mod records;
mod rig_reader;
pub mod session;
mod writer;

pub use error::LogError;
pub use reader::{
    info, info_from, read_imu, read_imu_bytes, AttachmentInfo, ChannelInfo, ChannelSummary,
    ImuReader, IrregularityKind, LogInfo, TimeIrregularity, MAX_LISTED_IRREGULARITIES,
    MAX_REORDER_BYTES, STAMP_SMOOTHING_INTERVALS,
};
pub use recording::{
    detect_format, read_record, read_record_with, stream_record, Flow, Record, RecordFormat,
    RecordOptions,
};
pub use records::{MAX_CHUNK_BYTES, MAX_RECORD_BYTES};
pub use rig_reader::{read_table, read_table_from, read_truth, read_truth_from};
pub use session::{ScenarioRecord, TableRecord, TruthRecord};
pub use sins_core::sample::ImuSample;
pub use writer::{
    Compression, SessionWriter, WriterOptions, IMU_FRAME_ID, IMU_TOPIC, INCREMENT_TOPIC,
    TABLE_TOPIC, TRUTH_TOPIC,
};

/// Name of the metadata record describing a converted recording's source (`sins convert`:
/// its format, site and sensor axes).
pub const SOURCE_METADATA: &str = "sins.source";

/// Name of the metadata record holding a simulated session's scenario.
pub const SCENARIO_METADATA: &str = "sins.scenario";
/// Channel metadata key of an increments channel naming its `Imu` twin topic.
pub const IMU_TOPIC_META: &str = "imu_topic";

/// The earliest time a log holds \[s\]: an MCAP `log_time` is unsigned nanoseconds, so a
/// negative time would be clamped to 0 (and reorder the samples).
pub const MIN_TIME_S: f64 = 0.0;
/// The latest time a log holds \[s\]: a ROS `builtin_interfaces/Time` stamp has `int32`
/// seconds, so a later time would be pinned at 2147483647 s.
pub const MAX_TIME_S: f64 = i32::MAX as f64;

/// How far an interval between IMU stamps may stray from the nominal sample period, relative
/// to it: an interval in `[nominal / (1 + tol), nominal × (1 + tol)]` is accepted, a longer
/// one is a [`LogError::TimeGap`] (one lost sample already doubles it), a shorter one a
/// [`LogError::RateChange`]. Wide enough for the jitter of host-stamped ROS messages.
pub const INTERVAL_TOLERANCE: f64 = 0.5;
/// How many intervals at the start of a stream give the nominal sample period (their median,
/// the lower one for an even count): a gap among them is an outlier the median ignores.
pub const NOMINAL_PERIOD_WINDOW: usize = 32;

/// A time a log can hold, or [`LogError::OutOfRange`] naming `field`.
pub(crate) fn check_time_range(
    t_s: f64,
    field: impl FnOnce() -> String,
    line: Option<usize>,
) -> Result<(), LogError> {
    if (MIN_TIME_S..=MAX_TIME_S).contains(&t_s) {
        Ok(())
    } else {
        Err(LogError::OutOfRange {
            field: field(),
            value: t_s,
            min: MIN_TIME_S,
            max: MAX_TIME_S,
            line,
        })
    }
}
