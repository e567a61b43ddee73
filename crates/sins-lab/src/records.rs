//! The rig's truth and scenario as the plain records of a session log (`sins_log::session`).
//!
//! # Examples
//!
//! A simulated session written with these records reads back with its samples and its
//! scenario:
//!
//! ```
//! use sins_lab::records::{read_record, scenario_record, table_record, truth_record};
//! use sins_log::{SessionWriter, WriterOptions};
//! use sins_rig::prelude::*;
//!
//! let sc = Scenario::paper(ImuErrors::none(), PaperSchedule { dwell_s: 1.0, ..Default::default() });
//! let path = std::env::temp_dir().join(format!("sins-cli-doc-{}.mcap", std::process::id()));
//! let mut w = SessionWriter::create_with(&path, &WriterOptions::default())?;
//! let mut samples = Vec::new();
//! for (s, truth) in Simulator::new(&sc)?.take(50) {
//!     w.write_sample(&s)?;
//!     w.write_table_state(&table_record(&truth))?;
//!     w.write_truth(&truth_record(&truth))?;
//!     assert_eq!(table_record(&truth).step_index, truth.step_index);
//!     samples.push(s);
//! }
//! w.set_scenario(&scenario_record(&sc, Some(0.5))?)?;
//! w.finish()?;
//!
//! let r = read_record(&path, None);
//! std::fs::remove_file(&path)?;
//! let r = r?;
//! assert_eq!(r.samples, samples);
//! assert_eq!(r.scenario, Some(sc));
//! assert!(!sins_lab::records::is_psins_path(&path));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use sins_log::{ScenarioRecord, TableRecord, TruthRecord};
use sins_rig::sim::{Scenario, Truth};
use sins_rig::RigError;

/// The turntable state of a truth sample, as logged.
pub fn table_record(t: &Truth) -> TableRecord {
    TableRecord {
        t_s: t.t_s,
        angle_commanded_rad: t.table_angle_commanded_rad,
        angle_measured_rad: t.table_angle_actual_rad,
        step_index: t.step_index,
        series: t.series.get(),
        moving: t.moving,
    }
}

/// A truth sample, as logged.
pub fn truth_record(t: &Truth) -> TruthRecord {
    TruthRecord {
        t_s: t.t_s,
        attitude: t.attitude,
        rate_s: t.rate_s,
        specific_force_s: t.specific_force_s,
        gyro_bias_rad_s: t.gyro_bias_rad_s,
        accel_bias_m_s2: t.accel_bias_m_s2,
        table_angle_commanded_rad: t.table_angle_commanded_rad,
        table_angle_actual_rad: t.table_angle_actual_rad,
        step_index: t.step_index,
        series: t.series.get(),
        moving: t.moving,
    }
}

/// The scenario as the log stores it: its JSON, seed, trial and the simulated length.
pub fn scenario_record(sc: &Scenario, duration_s: Option<f64>) -> Result<ScenarioRecord, RigError> {
    Ok(ScenarioRecord {
        json: sc.to_json_string()?,
        seed: sc.seed,
        trial: sc.trial,
        duration_s,
    })
}

/// The scenario stored in a session log's metadata, if it has one that parses.
pub fn stored_scenario(info: &sins_log::LogInfo) -> Option<Scenario> {
    info.scenario_json()
        .and_then(|j| Scenario::from_json_str(j).ok())
}

/// A record as the commands read it: the samples in the file's own sensor axes, and what the
/// file states about itself.
#[derive(Debug, Clone)]
pub struct Record {
    /// The IMU samples, in the file's sensor axes.
    pub samples: Vec<sins_core::sample::ImuSample>,
    /// Latitude and height \[rad, m\] if the file states them (a PSINS header, a converted
    /// log's `sins.source` metadata, or a simulated log's scenario).
    pub site: Option<(f64, f64)>,
    /// The sensor-axes convention the file states (PSINS: `rfu`; otherwise `flu`).
    pub axes: sins_core::axes::SensorAxes,
    /// The scenario of a simulated log.
    pub scenario: Option<Scenario>,
}

/// A log error with the file it happened in: an I/O error names its path already, the
/// others (bad magic, a truncated record, …) get it in front.
pub fn in_file(path: &std::path::Path, e: sins_log::LogError) -> String {
    match e {
        sins_log::LogError::Io { .. } => e.to_string(),
        _ => format!("{}: {e}", path.display()),
    }
}

/// Whether a path names a PSINS text record (`.imu`, `.txt`).
pub fn is_psins_path(path: &std::path::Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("imu") || e.eq_ignore_ascii_case("txt"))
}

/// Reads a PSINS `.imu` record or an MCAP session log (its IMU `topic`, default the first),
/// with the latitude, height and sensor axes the file states.
pub fn read_record(
    path: &std::path::Path,
    topic: Option<&str>,
) -> Result<Record, Box<dyn std::error::Error>> {
    read_record_with(path, topic, &mut |_, _| {})
}

/// [`read_record`], calling `progress(samples read, samples in the file)` as an MCAP log is
/// read (every 4096 samples; the total from the log's summary, 0 when unknown).
pub fn read_record_with(
    path: &std::path::Path,
    topic: Option<&str>,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Record, Box<dyn std::error::Error>> {
    use sins_core::axes::SensorAxes;
    use sins_core::units::DEG;
    // A PSINS record's axes are X right, Y forward, Z up.
    let rfu: SensorAxes = "rfu".parse()?;
    if is_psins_path(path) {
        let rec = sins_log::psins::read_psins(path).map_err(|e| in_file(path, e))?;
        let h = &rec.header;
        return Ok(Record {
            samples: rec.samples,
            site: Some((h.latitude_rad, h.height_m)),
            axes: rfu,
            scenario: None,
        });
    }
    let info = sins_log::info(path).map_err(|e| in_file(path, e))?;
    let reader = sins_log::ImuReader::open(path, topic).map_err(|e| in_file(path, e))?;
    let total = info
        .channels
        .iter()
        .find(|c| c.channel.topic == reader.topic())
        .map_or(0, |c| c.messages);
    let mut samples = Vec::with_capacity(total.min(1 << 24) as usize);
    for s in reader {
        samples.push(s.map_err(|e| in_file(path, e))?);
        if samples.len() % 4096 == 0 {
            progress(samples.len() as u64, total);
        }
    }
    let scenario = stored_scenario(&info);
    // A converted record says where it came from (`sins convert`): its site and axes.
    let source = info
        .metadata
        .iter()
        .find(|(name, _)| name == sins_log::SOURCE_METADATA)
        .map(|(_, m)| m);
    let num = |k: &str| {
        source
            .and_then(|m| m.get(k))
            .and_then(|v| v.parse::<f64>().ok())
    };
    let site = match (num("latitude_deg"), num("height_m")) {
        (Some(l), h) => Some((l * DEG, h.unwrap_or(0.0))),
        _ => scenario
            .as_ref()
            .and_then(|sc| sc.site.site().ok())
            .map(|s| (s.latitude_rad, s.height_m)),
    };
    let psins = source
        .and_then(|m| m.get("format"))
        .is_some_and(|f| f.starts_with("PSINS"));
    // The stated axes if they parse (older converted logs described them in words: a PSINS
    // record's are rfu).
    let axes = match source
        .and_then(|m| m.get("sensor_axes"))
        .and_then(|a| a.parse::<SensorAxes>().ok())
    {
        Some(a) => a,
        None if psins => rfu,
        None => SensorAxes::FLU,
    };
    Ok(Record {
        samples,
        site,
        axes,
        scenario,
    })
}

/// The samples with their increments expressed in (forward, left, up) axes.
pub fn samples_to_flu(
    samples: &mut [sins_core::sample::ImuSample],
    axes: sins_core::axes::SensorAxes,
) {
    if axes.is_flu() {
        return;
    }
    for s in samples {
        *s = axes.sample_to_flu(s);
    }
}
