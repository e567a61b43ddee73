//! The front door for record files: [`read_record`] takes a path, finds out from the content
//! (not only the extension) what it is, and reads the IMU samples with what the file states
//! about itself.
//!
//! | format | recognised by | read with |
//! |---|---|---|
//! | MCAP (ROS 2 / Foxglove, the project's session logs) | the magic bytes `0x89 MCAP0 \r\n` | [`ImuReader`] |
//! | rosbag2 folder | a directory holding `metadata.yaml` | its `.mcap` files in the order `relative_file_paths` lists them, samples concatenated |
//! | PSINS `.imu` text | a first row of six numbers or a `%` comment, or the extension `.imu` / `.txt` | [`psins::PsinsReader`](crate::psins::PsinsReader) |
//! | CSV | a first line holding a comma, or the extension `.csv` | [`csv::CsvReader`](crate::csv::CsvReader) with [`RecordOptions::csv`] |
//!
//! A rosbag2 folder with sqlite3 (`.db3`) storage is [`LogError::UnsupportedStorage`] (convert
//! it with `ros2 bag convert` to MCAP); anything else is [`LogError::UnknownFormat`] naming the
//! formats accepted. Errors name the file they happened in ([`LogError::InFile`];
//! [`LogError::cause`] gives the error itself).
//!
//! [`stream_record`] reads the same way without holding the samples: each goes to a sink,
//! which may stop the reading once it has what it needs (`sins align --end 600` on a long
//! record reads its first 600 s).
//!
//! Time gaps, short intervals and duplicated messages of an MCAP recording (a real driver
//! drops samples) are reported in [`Record::irregularities`] by default, not refused
//! ([`RecordOptions::strict_timing`] refuses them as [`LogError::TimeGap`] /
//! [`LogError::RateChange`] / [`LogError::TimeNotIncreasing`]).
//!
//! # Examples
//!
//! A CSV file and a session log, each read through the same door:
//!
//! ```
//! use sins_log::{read_record, RecordFormat, RecordOptions, SessionWriter, WriterOptions};
//! use sins_core::sample::ImuSample;
//!
//! let dir = std::env::temp_dir().join(format!("sins-log-recording-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).unwrap();
//! let csv = dir.join("unit.log"); // the extension says nothing: the content does
//! std::fs::write(&csv, "acc_x,acc_y,acc_z,gyr_x,gyr_y,gyr_z\n0,0,9.8,0,0,1\n0,0,9.8,0,0,1\n").unwrap();
//! let mut opts = RecordOptions::default();
//! opts.csv.rate_hz = Some(100.0);
//! let r = read_record(&csv, &opts)?;
//! assert_eq!((r.format, r.samples.len()), (RecordFormat::Csv, 2));
//!
//! let mcap = dir.join("session.mcap");
//! let mut w = SessionWriter::create(&mcap)?;
//! for k in 1..=10 {
//!     let t_s = 0.01 * k as f64;
//!     w.write_sample(&ImuSample { t_s, dt_s: 0.01, ..Default::default() })?;
//! }
//! w.finish()?;
//! let r = read_record(&mcap, &RecordOptions::default())?;
//! assert_eq!((r.format, r.samples.len()), (RecordFormat::Mcap, 10));
//! assert!(r.irregularities.is_empty());
//! std::fs::remove_dir_all(&dir).unwrap();
//! # Ok::<(), sins_log::LogError>(())
//! ```

use std::fmt;
use std::fs::File;
use std::io::{BufReader, Read};
use std::path::{Component, Path, PathBuf};

use sins_core::axes::SensorAxes;
use sins_core::units::DEG;

use crate::csv::{CsvOptions, CsvReader};
use crate::error::{excerpt, try_push, LogError};
use crate::psins::PsinsReader;
use crate::reader::{Cadence, Irregularities, IrregularityKind, TimeIrregularity};
use crate::{ImuReader, ImuSample, SOURCE_METADATA};

/// The formats [`read_record`] reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum RecordFormat {
    /// One MCAP file.
    Mcap,
    /// A rosbag2 folder of MCAP files.
    Rosbag2,
    /// PSINS `.imu` text.
    Psins,
    /// CSV text.
    Csv,
}

impl fmt::Display for RecordFormat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            RecordFormat::Mcap => "MCAP",
            RecordFormat::Rosbag2 => "rosbag2 folder",
            RecordFormat::Psins => "PSINS text",
            RecordFormat::Csv => "CSV",
        })
    }
}

/// How [`read_record`] reads.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RecordOptions {
    /// The IMU topic of an MCAP recording (see [`read_imu`](crate::read_imu)); `None`: the
    /// only one.
    pub topic: Option<String>,
    /// How a CSV file is read (columns, rate, units).
    pub csv: CsvOptions,
    /// Refuse time gaps, short intervals and duplicated messages (the errors of
    /// [`read_imu`](crate::read_imu)) instead of reporting them in
    /// [`Record::irregularities`].
    pub strict_timing: bool,
}

/// A record as read by [`read_record`]: the samples in the file's own sensor axes, and what
/// the file states about itself.
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    /// The IMU samples, in the file's sensor axes (see `axes`).
    pub samples: Vec<ImuSample>,
    /// Latitude and height \[rad, m\] if the file states them: a PSINS header, or a converted
    /// log's `sins.source` metadata. A simulated log's scenario (`scenario_json`) states its
    /// site too: parse it with `sins_rig`.
    pub site: Option<(f64, f64)>,
    /// The sensor-axes convention the file states (PSINS: `rfu`; otherwise `flu`).
    pub axes: SensorAxes,
    /// The scenario JSON of a simulated log (its `sins.scenario` metadata).
    pub scenario_json: Option<String>,
    /// The format read.
    pub format: RecordFormat,
    /// The files read, in order (one, or a rosbag2 folder's `.mcap` files).
    pub files: Vec<PathBuf>,
    /// The MCAP topic read (`None` for text formats).
    pub topic: Option<String>,
    /// Time gaps, short intervals and dropped duplicates, in order: the first
    /// [`MAX_LISTED_IRREGULARITIES`](crate::MAX_LISTED_IRREGULARITIES) (of a rosbag2 folder:
    /// per file, indexes counting in the whole record).
    pub irregularities: Vec<TimeIrregularity>,
    /// How many irregularities there are in all, listed or not.
    pub irregularity_count: u64,
}

impl Record {
    /// The samples in (forward, left, up) axes (see [`SensorAxes::samples_to_flu`]).
    pub fn samples_flu(&self) -> Vec<ImuSample> {
        let mut s = self.samples.clone();
        self.axes.samples_to_flu(&mut s);
        s
    }
}

/// The MCAP magic bytes.
const MCAP_MAGIC: &[u8] = b"\x89MCAP0\r\n";
/// The SQLite header (a `.db3` rosbag2 storage file).
const SQLITE_MAGIC: &[u8] = b"SQLite format 3\0";
/// How much of a file the format detection looks at \[bytes\].
const SNIFF_BYTES: usize = 4096;

/// The format of the record at `path`, from its content (and, for text that could be either,
/// its extension).
pub fn detect_format(path: &Path) -> Result<RecordFormat, LogError> {
    let in_file = |e: LogError| e.in_file(path);
    let meta = std::fs::metadata(path).map_err(|e| LogError::io(path, &e))?;
    if meta.is_dir() {
        if path.join("metadata.yaml").is_file() {
            return Ok(RecordFormat::Rosbag2);
        }
        return Err(LogError::UnknownFormat {
            path: path.display().to_string(),
            found: "a folder without metadata.yaml".into(),
        });
    }
    let mut head = Vec::with_capacity(SNIFF_BYTES);
    File::open(path)
        .and_then(|f| f.take(SNIFF_BYTES as u64).read_to_end(&mut head))
        .map_err(|e| LogError::io(path, &e))?;
    if head.is_empty() {
        return Err(in_file(LogError::Empty));
    }
    if head.starts_with(MCAP_MAGIC) {
        return Ok(RecordFormat::Mcap);
    }
    if head.starts_with(SQLITE_MAGIC) {
        return Err(LogError::UnsupportedStorage {
            path: path.display().to_string(),
            storage: "sqlite3 (a .db3 file of a rosbag2 folder)".into(),
        });
    }
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    let text = head.strip_prefix(crate::psins::BOM).unwrap_or(&head);
    // The sniffed bytes may end inside a UTF-8 character.
    let text = match std::str::from_utf8(text) {
        Ok(t) => t,
        Err(e) if e.error_len().is_none() => {
            std::str::from_utf8(&text[..e.valid_up_to()]).unwrap_or("")
        }
        Err(_) => {
            let shown: Vec<String> = head.iter().take(8).map(|b| format!("{b:02x}")).collect();
            return Err(LogError::UnknownFormat {
                path: path.display().to_string(),
                found: format!("binary data starting {}", shown.join(" ")),
            });
        }
    };
    let first = text
        .lines()
        .map(str::trim)
        .find(|l| !l.is_empty())
        .unwrap_or("");
    let six_numbers = first.split_whitespace().count() == 6
        && first.split_whitespace().all(|x| x.parse::<f64>().is_ok());
    if first.starts_with('%') || six_numbers {
        return Ok(RecordFormat::Psins);
    }
    if first.contains(',') {
        return Ok(RecordFormat::Csv);
    }
    match ext.as_deref() {
        Some("imu" | "txt") => Ok(RecordFormat::Psins),
        Some("csv") => Ok(RecordFormat::Csv),
        _ => Err(LogError::UnknownFormat {
            path: path.display().to_string(),
            found: format!("text starting {}", excerpt(first)),
        }),
    }
}

/// Reads the record at `path` (any format of the [module](self)), with the latitude, height
/// and sensor axes the file states.
pub fn read_record(path: impl AsRef<Path>, opts: &RecordOptions) -> Result<Record, LogError> {
    read_record_with(path, opts, &mut |_, _| {})
}

/// [`read_record`], calling `progress(samples read, samples in the record)` as it reads
/// (every 4096 samples; the total from an MCAP log's summary, 0 when unknown — text formats).
pub fn read_record_with(
    path: impl AsRef<Path>,
    opts: &RecordOptions,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Record, LogError> {
    let mut samples = Vec::new();
    let mut r = stream_record(path, opts, progress, &mut |s| {
        try_push(&mut samples, s, "the samples of a record")?;
        Ok(Flow::Continue)
    })?;
    r.samples = samples;
    Ok(r)
}

/// What a [`stream_record`] sink asks for after a sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    /// Read on.
    Continue,
    /// Stop reading: the sink has what it needs (the rest of the file is not read, nor
    /// checked).
    Stop,
}

/// [`read_record_with`] without holding the samples: each one goes to `sink` as it is read,
/// in order, and reading stops when the sink says [`Flow::Stop`] — memory is what the sink
/// keeps. The [`Record`] returned has what the file states (site, axes, scenario, files,
/// topic) and the irregularities met up to where reading stopped; its `samples` are empty.
/// A sink error ends the reading with it. [`read_record_with`] is this with a sink that keeps
/// every sample, so a stream and a whole read give the same samples.
pub fn stream_record(
    path: impl AsRef<Path>,
    opts: &RecordOptions,
    progress: &mut dyn FnMut(u64, u64),
    sink: &mut dyn FnMut(ImuSample) -> Result<Flow, LogError>,
) -> Result<Record, LogError> {
    let path = path.as_ref();
    let mut sink = Sink {
        sink,
        count: 0,
        last: None,
        stopped: false,
    };
    match detect_format(path)? {
        RecordFormat::Mcap => {
            let mut out = Record::empty(RecordFormat::Mcap);
            read_mcap_into(path, opts, &mut out, progress, &mut sink)
                .map_err(|e| e.in_file(path))?;
            Ok(out)
        }
        RecordFormat::Rosbag2 => read_rosbag2(path, opts, progress, &mut sink),
        RecordFormat::Psins => {
            read_psins_record(path, progress, &mut sink).map_err(|e| e.in_file(path))
        }
        RecordFormat::Csv => {
            read_csv_record(path, opts, progress, &mut sink).map_err(|e| e.in_file(path))
        }
    }
}

/// A [`stream_record`] sink with the count and the last sample handed to it.
struct Sink<'a> {
    sink: &'a mut dyn FnMut(ImuSample) -> Result<Flow, LogError>,
    count: u64,
    last: Option<ImuSample>,
    stopped: bool,
}

impl Sink<'_> {
    /// Hands `s` on; `Ok(false)` once the sink has stopped.
    fn push(&mut self, s: ImuSample) -> Result<bool, LogError> {
        if self.stopped {
            return Ok(false);
        }
        self.count += 1;
        self.last = Some(s);
        if (self.sink)(s)? == Flow::Stop {
            self.stopped = true;
        }
        Ok(!self.stopped)
    }
}

impl Record {
    fn empty(format: RecordFormat) -> Self {
        Record {
            samples: Vec::new(),
            site: None,
            axes: SensorAxes::FLU,
            scenario_json: None,
            format,
            files: Vec::new(),
            topic: None,
            irregularities: Vec::new(),
            irregularity_count: 0,
        }
    }
}

/// A PSINS record's axes: X right, Y forward, Z up.
fn rfu() -> SensorAxes {
    SensorAxes::new("rfu").expect("a valid convention")
}

fn read_psins_record(
    path: &Path,
    progress: &mut dyn FnMut(u64, u64),
    sink: &mut Sink<'_>,
) -> Result<Record, LogError> {
    let r = PsinsReader::open(path)?;
    let h = *r.header();
    let mut out = Record::empty(RecordFormat::Psins);
    for s in r {
        if !sink.push(s?)? {
            break;
        }
        if sink.count % 4096 == 0 {
            progress(sink.count, 0);
        }
    }
    out.site = Some((h.latitude_rad, h.height_m));
    out.axes = rfu();
    out.files.push(path.to_path_buf());
    Ok(out)
}

fn read_csv_record(
    path: &Path,
    opts: &RecordOptions,
    progress: &mut dyn FnMut(u64, u64),
    sink: &mut Sink<'_>,
) -> Result<Record, LogError> {
    let r = CsvReader::open(path, &opts.csv)?;
    let mut out = Record::empty(RecordFormat::Csv);
    // A time column's stamps are checked as an MCAP topic's are; a rate gives regular times.
    let timed = opts.csv.columns.time.is_some();
    let mut cadence = Cadence::new("<csv>");
    if !opts.strict_timing {
        cadence = cadence.reporting(!opts.csv.increments);
    }
    if !opts.csv.increments {
        // Rates × the intervals between rows: the stamps' jitter smoothed out.
        cadence = cadence.smoothing();
    }
    let mut queue = std::collections::VecDeque::new();
    for s in r {
        let s = s?;
        if timed {
            cadence.push(s, &mut queue)?;
        } else {
            queue.push_back(s);
        }
        for s in queue.drain(..) {
            sink.push(s)?;
        }
        if sink.stopped {
            break;
        }
        if sink.count % 4096 == 0 {
            progress(sink.count, 0);
        }
    }
    if !sink.stopped {
        cadence.finish(&mut queue)?;
        for s in queue.drain(..) {
            sink.push(s)?;
        }
    }
    out.irregularities = cadence.irregular.listed;
    out.irregularity_count = cadence.irregular.count;
    out.files.push(path.to_path_buf());
    Ok(out)
}

/// Reads one MCAP file's samples onto the end of `out` (the first file also gives the
/// metadata); sample and message indexes of irregularities count from `out`'s samples.
fn read_mcap_into(
    path: &Path,
    opts: &RecordOptions,
    out: &mut Record,
    progress: &mut dyn FnMut(u64, u64),
    sink: &mut Sink<'_>,
) -> Result<(), LogError> {
    let info = crate::info(path)?;
    let mut reader = ImuReader::open(path, opts.topic.as_deref())?;
    if !opts.strict_timing {
        reader = reader.report_irregularities();
    }
    let topic = reader.topic().to_string();
    match &out.topic {
        Some(t) if *t != topic => {
            return Err(LogError::NoImuTopic {
                reason: format!(
                    "this file's IMU topic is {topic:?}, the earlier files' {t:?}: name one"
                ),
            })
        }
        _ => out.topic = Some(topic),
    }
    let total = info
        .channels
        .iter()
        .find(|c| Some(&c.channel.topic) == out.topic.as_ref())
        .map_or(0, |c| c.messages);
    let first_index = sink.count;
    let last_before = sink.last;
    let mut first = true;
    for s in reader.by_ref() {
        let s = s?;
        if first {
            first = false;
            if let Some(prev) = last_before {
                join_files(prev, s, first_index, opts, out)?;
            }
        }
        if !sink.push(s)? {
            break;
        }
        if sink.count % 4096 == 0 {
            progress(sink.count, total);
        }
    }
    for mut i in reader.irregularities().iter().copied() {
        i.index += first_index;
        if out.irregularities.len() < crate::MAX_LISTED_IRREGULARITIES {
            out.irregularities.push(i);
        }
    }
    out.irregularity_count += reader.irregularity_count();
    out.files.push(path.to_path_buf());
    if out.files.len() > 1 {
        return Ok(());
    }
    out.scenario_json = info.scenario_json().map(str::to_string);
    // A converted record says where it came from (`sins convert`): its site and axes.
    let source = info
        .metadata
        .iter()
        .find(|(name, _)| name == SOURCE_METADATA)
        .map(|(_, m)| m);
    let num = |k: &str| {
        source
            .and_then(|m| m.get(k))
            .and_then(|v| v.parse::<f64>().ok())
    };
    if let Some(l) = num("latitude_deg") {
        out.site = Some((l * DEG, num("height_m").unwrap_or(0.0)));
    }
    let psins = source
        .and_then(|m| m.get("format"))
        .is_some_and(|f| f.starts_with("PSINS"));
    // The stated axes if they parse (older converted logs described them in words: a PSINS
    // record's are rfu).
    out.axes = match source
        .and_then(|m| m.get("sensor_axes"))
        .and_then(|a| a.parse::<SensorAxes>().ok())
    {
        Some(a) => a,
        None if psins => rfu(),
        None => SensorAxes::FLU,
    };
    Ok(())
}

/// Checks the seam between two files of a folder: times must increase; a gap between them is
/// an irregularity (or, strict, an error).
fn join_files(
    prev: ImuSample,
    next: ImuSample,
    index: u64,
    opts: &RecordOptions,
    out: &mut Record,
) -> Result<(), LogError> {
    let topic = out.topic.clone().unwrap_or_default();
    let dt = next.t_s - prev.t_s;
    if dt <= 0.0 {
        return Err(LogError::TimeNotIncreasing {
            topic,
            message: index,
            previous_s: prev.t_s,
            t_s: next.t_s,
        });
    }
    let nominal = prev.dt_s;
    if dt > nominal * (1.0 + crate::INTERVAL_TOLERANCE) {
        if opts.strict_timing {
            return Err(LogError::TimeGap {
                topic,
                index,
                t_s: next.t_s,
                dt_s: dt,
                nominal_dt_s: nominal,
            });
        }
        let mut irr = Irregularities {
            listed: std::mem::take(&mut out.irregularities),
            count: out.irregularity_count,
        };
        irr.add(TimeIrregularity {
            kind: IrregularityKind::Gap,
            index,
            t_s: next.t_s,
            interval_s: dt,
            nominal_dt_s: nominal,
        });
        out.irregularities = irr.listed;
        out.irregularity_count = irr.count;
    }
    Ok(())
}

/// What a rosbag2 `metadata.yaml` says: the storage and the files, in order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Rosbag2Metadata {
    /// `storage_identifier` (`mcap`, `sqlite3`), empty if absent.
    pub storage_identifier: String,
    /// `relative_file_paths`, in order.
    pub relative_file_paths: Vec<String>,
    /// `compression_format` (`zstd` or empty).
    pub compression_format: String,
    /// `compression_mode` (`file`, `message` or empty).
    pub compression_mode: String,
}

/// A YAML scalar without its quotes and comment.
fn scalar(v: &str) -> String {
    let v = v.trim();
    let v = match v.find(" #") {
        Some(i) => v[..i].trim(),
        None => v,
    };
    let unq = v
        .strip_prefix('\'')
        .and_then(|u| u.strip_suffix('\''))
        .or_else(|| v.strip_prefix('"').and_then(|u| u.strip_suffix('"')))
        .unwrap_or(v);
    unq.to_string()
}

/// Parses the parts of a rosbag2 `metadata.yaml` the reader needs (the keys under
/// `rosbag2_bagfile_information`; `relative_file_paths` as a block or a flow list). Not a
/// general YAML parser: the file is the one rosbag2 writes.
pub fn parse_rosbag2_metadata(text: &str) -> Result<Rosbag2Metadata, LogError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut m = Rosbag2Metadata::default();
    let mut in_list: Option<usize> = None; // the key's indentation
    let mut found_list = false;
    for (k, raw) in text.lines().enumerate() {
        let line = k + 1;
        if raw.len() > crate::psins::MAX_LINE_BYTES {
            return Err(LogError::LineTooLong {
                line,
                limit: crate::psins::MAX_LINE_BYTES,
            });
        }
        let indent = raw.len() - raw.trim_start().len();
        let t = raw.trim();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        if let Some(key_indent) = in_list {
            if let Some(item) = t
                .strip_prefix("- ")
                .or(if t == "-" { Some("") } else { None })
            {
                if indent >= key_indent {
                    let item = scalar(item);
                    if item.is_empty() {
                        return Err(LogError::BadLine {
                            line,
                            reason: "an empty entry in relative_file_paths".into(),
                        });
                    }
                    m.relative_file_paths.push(item);
                    continue;
                }
            }
            in_list = None;
        }
        let Some((key, value)) = t.split_once(':') else {
            continue;
        };
        let value = value.trim();
        match key.trim() {
            "storage_identifier" => m.storage_identifier = scalar(value),
            "compression_format" => m.compression_format = scalar(value),
            "compression_mode" => m.compression_mode = scalar(value),
            "relative_file_paths" if !found_list => {
                found_list = true;
                if value.is_empty() {
                    in_list = Some(indent);
                } else if let Some(inner) = value
                    .strip_prefix('[')
                    .and_then(|v| v.trim_end().strip_suffix(']'))
                {
                    m.relative_file_paths
                        .extend(inner.split(',').map(scalar).filter(|s| !s.is_empty()));
                } else {
                    return Err(LogError::BadLine {
                        line,
                        reason: format!(
                            "relative_file_paths: {} is neither a list nor a [flow, list]",
                            excerpt(value)
                        ),
                    });
                }
            }
            _ => {}
        }
    }
    if !found_list {
        return Err(LogError::BadLine {
            line: 1,
            reason: "no relative_file_paths: not a rosbag2 metadata.yaml".into(),
        });
    }
    Ok(m)
}

/// Longest `metadata.yaml` read \[bytes\] (rosbag2's are a few KB; one per topic and file).
pub const MAX_METADATA_YAML_BYTES: u64 = 16 << 20;

fn read_rosbag2(
    dir: &Path,
    opts: &RecordOptions,
    progress: &mut dyn FnMut(u64, u64),
    sink: &mut Sink<'_>,
) -> Result<Record, LogError> {
    let yaml = dir.join("metadata.yaml");
    let in_yaml = |e: LogError| e.in_file(&yaml);
    let len = std::fs::metadata(&yaml)
        .map_err(|e| LogError::io(&yaml, &e))?
        .len();
    if len > MAX_METADATA_YAML_BYTES {
        return Err(in_yaml(LogError::TooLarge {
            offset: 0,
            size: len,
            limit: MAX_METADATA_YAML_BYTES,
        }));
    }
    let mut text = String::new();
    BufReader::new(File::open(&yaml).map_err(|e| LogError::io(&yaml, &e))?)
        .read_to_string(&mut text)
        .map_err(|e| in_yaml(LogError::io(&yaml, &e)))?;
    let meta = parse_rosbag2_metadata(&text).map_err(in_yaml)?;
    let unsupported = |storage: String| LogError::UnsupportedStorage {
        path: dir.display().to_string(),
        storage,
    };
    let storage = meta.storage_identifier.to_ascii_lowercase();
    if storage == "sqlite3" || meta.relative_file_paths.iter().any(|f| f.ends_with(".db3")) {
        return Err(unsupported("sqlite3 (.db3)".into()));
    }
    if !storage.is_empty() && storage != "mcap" {
        return Err(unsupported(excerpt(&meta.storage_identifier)));
    }
    if meta.compression_mode.eq_ignore_ascii_case("file") && !meta.compression_format.is_empty() {
        return Err(unsupported(format!(
            "MCAP compressed file by file ({})",
            excerpt(&meta.compression_format)
        )));
    }
    if meta.relative_file_paths.is_empty() {
        return Err(in_yaml(LogError::BadLine {
            line: 1,
            reason: "relative_file_paths lists no file".into(),
        }));
    }
    let mut out = Record::empty(RecordFormat::Rosbag2);
    for name in &meta.relative_file_paths {
        if sink.stopped {
            break;
        }
        let rel = Path::new(name);
        // A bag's files are inside its folder: a path that leaves it is not followed.
        if rel
            .components()
            .any(|c| !matches!(c, Component::Normal(_) | Component::CurDir))
        {
            return Err(in_yaml(LogError::BadLine {
                line: 1,
                reason: format!(
                    "relative_file_paths entry {} leaves the bag's folder",
                    excerpt(name)
                ),
            }));
        }
        let file = dir.join(rel);
        if !file.is_file() {
            return Err(in_yaml(LogError::BadLine {
                line: 1,
                reason: format!(
                    "relative_file_paths names {}, which is not in the folder",
                    excerpt(name)
                ),
            }));
        }
        match detect_format(&file)? {
            RecordFormat::Mcap => {}
            other => {
                return Err(LogError::UnknownFormat {
                    path: file.display().to_string(),
                    found: format!("{other}, not MCAP, in a rosbag2 folder"),
                })
            }
        }
        read_mcap_into(&file, opts, &mut out, progress, sink).map_err(|e| e.in_file(&file))?;
    }
    Ok(out)
}

/// The physical check every filter makes ([`sins_core::filters::check_sample`]: an interval
/// in (0, 3600] s, rates ≤ 100 rad/s, specific forces ≤ 10⁴ m/s²), made by the text readers
/// as a sample is read, so `sins convert` cannot write a log that every later command
/// refuses. `index` is the sample's index, `line` its line in the file.
pub(crate) fn check_read_sample(s: &ImuSample, index: u64, line: u64) -> Result<(), LogError> {
    sins_core::filters::check_sample(index, s.dt_s, &s.dtheta_rad, &s.dv_m_s).map_err(|e| {
        LogError::BadLine {
            line: line as usize,
            reason: e.to_string(),
        }
    })
}
