//! Reading session logs and foreign MCAP recordings: IMU samples (streaming or all at once)
//! and a summary of what a file holds.

use std::collections::{BTreeMap, HashMap, VecDeque};
use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::Path;

use mcap::records::{op, Record};
use nalgebra::Vector3;

use crate::error::LogError;
use crate::msgs::{self, ImuIncrementMsg, ImuMsg, IMU_SCHEMA, INCREMENT_SCHEMA};
use crate::records::{RawRecord, RecordWalker};
use crate::{
    ImuSample, IMU_TOPIC_META, INTERVAL_TOLERANCE, NOMINAL_PERIOD_WINDOW, SCENARIO_METADATA,
};

/// Checks the intervals between consecutive sample times against the nominal sample period
/// (see [`INTERVAL_TOLERANCE`]). The first [`NOMINAL_PERIOD_WINDOW`] + 1 samples are held back
/// until their median interval is known, so memory stays bounded.
#[derive(Debug)]
pub(crate) struct Cadence {
    topic: String,
    nominal_dt_s: Option<f64>,
    held: Vec<ImuSample>,
    /// Time and index of the last sample checked.
    last: Option<(f64, u64)>,
    next_index: u64,
}

impl Cadence {
    pub(crate) fn new(topic: impl Into<String>) -> Self {
        Cadence {
            topic: topic.into(),
            nominal_dt_s: None,
            held: Vec::new(),
            last: None,
            next_index: 0,
        }
    }

    fn check(&self, index: u64, t_s: f64, dt_s: f64, nominal_dt_s: f64) -> Result<(), LogError> {
        let factor = 1.0 + INTERVAL_TOLERANCE;
        let err = |gap: bool| {
            let (topic, index) = (self.topic.clone(), index);
            if gap {
                LogError::TimeGap {
                    topic,
                    index,
                    t_s,
                    dt_s,
                    nominal_dt_s,
                }
            } else {
                LogError::RateChange {
                    topic,
                    index,
                    t_s,
                    dt_s,
                    nominal_dt_s,
                }
            }
        };
        if dt_s > nominal_dt_s * factor {
            Err(err(true))
        } else if dt_s < nominal_dt_s / factor {
            Err(err(false))
        } else {
            Ok(())
        }
    }

    /// Checks the held samples against their median interval and hands them out.
    fn settle(&mut self, out: &mut VecDeque<ImuSample>) -> Result<(), LogError> {
        let mut dts: Vec<f64> = self.held.windows(2).map(|w| w[1].t_s - w[0].t_s).collect();
        if dts.is_empty() {
            out.extend(self.held.drain(..));
            return Ok(());
        }
        dts.sort_by(f64::total_cmp);
        let nominal = dts[(dts.len() - 1) / 2];
        let first = self.next_index - self.held.len() as u64;
        for (k, w) in self.held.windows(2).enumerate() {
            self.check(first + k as u64 + 1, w[1].t_s, w[1].t_s - w[0].t_s, nominal)?;
        }
        self.nominal_dt_s = Some(nominal);
        out.extend(self.held.drain(..));
        Ok(())
    }

    /// Takes the next sample (times already strictly increasing): checked and moved to `out`,
    /// or held while the nominal period is not known yet.
    pub(crate) fn push(
        &mut self,
        s: ImuSample,
        out: &mut VecDeque<ImuSample>,
    ) -> Result<(), LogError> {
        let index = self.next_index;
        self.next_index += 1;
        match self.nominal_dt_s {
            Some(nominal) => {
                if let Some((prev, _)) = self.last {
                    self.check(index, s.t_s, s.t_s - prev, nominal)?;
                }
                self.last = Some((s.t_s, index));
                out.push_back(s);
            }
            None => {
                self.last = Some((s.t_s, index));
                self.held.push(s);
                if self.held.len() > NOMINAL_PERIOD_WINDOW {
                    self.settle(out)?;
                }
            }
        }
        Ok(())
    }

    /// The end of the stream: a short stream is checked against its own median.
    pub(crate) fn finish(&mut self, out: &mut VecDeque<ImuSample>) -> Result<(), LogError> {
        if self.nominal_dt_s.is_none() {
            self.settle(out)?;
        }
        Ok(())
    }
}

/// A channel of an MCAP file with its schema.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelInfo {
    /// Channel id.
    pub id: u16,
    /// Topic.
    pub topic: String,
    /// Message encoding (`cdr`, `json`, …).
    pub message_encoding: String,
    /// Schema name (`sensor_msgs/msg/Imu`), empty without a schema.
    pub schema_name: String,
    /// Schema encoding (`ros2msg`, …).
    pub schema_encoding: String,
    /// Channel metadata.
    pub metadata: BTreeMap<String, String>,
}

#[derive(Debug, Default)]
pub(crate) struct Channels {
    schemas: HashMap<u16, (String, String)>,
    pub(crate) channels: BTreeMap<u16, ChannelInfo>,
}

impl Channels {
    fn add(&mut self, rec: &RawRecord, parsed: &Record<'_>) -> Result<(), LogError> {
        match parsed {
            Record::Schema { header, .. } => {
                if header.id == 0 {
                    return Err(rec.bad("schema id 0 is reserved"));
                }
                self.schemas
                    .insert(header.id, (header.name.clone(), header.encoding.clone()));
            }
            Record::Channel(c) => {
                let (schema_name, schema_encoding) = if c.schema_id == 0 {
                    (String::new(), String::new())
                } else {
                    self.schemas.get(&c.schema_id).cloned().ok_or_else(|| {
                        rec.bad(format!(
                            "channel {:?} refers to schema {} which has not been defined",
                            c.topic, c.schema_id
                        ))
                    })?
                };
                self.channels.insert(
                    c.id,
                    ChannelInfo {
                        id: c.id,
                        topic: c.topic.clone(),
                        message_encoding: c.message_encoding.clone(),
                        schema_name,
                        schema_encoding,
                        metadata: c.metadata.clone(),
                    },
                );
            }
            _ => {}
        }
        Ok(())
    }
}

pub(crate) fn open_file(path: &Path) -> Result<(BufReader<File>, u64), LogError> {
    let f = File::open(path).map_err(|e| LogError::io(path, &e))?;
    let len = f.metadata().map_err(|e| LogError::io(path, &e))?.len();
    Ok((BufReader::with_capacity(1 << 16, f), len))
}

/// Reads the channels of the summary section, if the file has one with channels in it.
pub(crate) fn summary_channels<R: Read + Seek>(src: &mut R, len: u64) -> Option<Channels> {
    // Footer record (9 + 20 bytes) then the magic.
    if len < 8 + 29 + 8 {
        return None;
    }
    src.seek(SeekFrom::Start(len - 8 - 29)).ok()?;
    let mut footer = [0u8; 29];
    src.read_exact(&mut footer).ok()?;
    if footer[0] != op::FOOTER {
        return None;
    }
    let start = u64::from_le_bytes(footer[9..17].try_into().ok()?);
    if start == 0 || start >= len - 8 - 29 {
        return None;
    }
    src.seek(SeekFrom::Start(start)).ok()?;
    let mut ch = Channels::default();
    for rec in RecordWalker::at(&mut *src, len, start) {
        let rec = rec.ok()?;
        if matches!(rec.opcode, op::SCHEMA | op::CHANNEL) {
            let parsed = rec.parse().ok()?;
            ch.add(&rec, &parsed).ok()?;
        }
    }
    (!ch.channels.is_empty()).then_some(ch)
}

pub(crate) fn all_channels<R: Read>(src: R, len: u64) -> Result<Channels, LogError> {
    let mut ch = Channels::default();
    for rec in RecordWalker::new(src, len) {
        let rec = rec?;
        if matches!(rec.opcode, op::SCHEMA | op::CHANNEL) {
            let parsed = rec.parse()?;
            ch.add(&rec, &parsed)?;
        }
    }
    Ok(ch)
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    /// `sins_msgs/msg/ImuIncrement`: lossless.
    Increments,
    /// `sensor_msgs/msg/Imu`: increments = rate × interval between stamps.
    Imu,
}

fn is_cdr(c: &ChannelInfo) -> bool {
    c.message_encoding == "cdr"
}

/// Picks the channel to read: see [`read_imu`].
fn select(ch: &Channels, topic: Option<&str>) -> Result<(u16, Kind, String), LogError> {
    let of_schema = |name: &str| -> Vec<&ChannelInfo> {
        ch.channels
            .values()
            .filter(|c| c.schema_name == name && is_cdr(c))
            .collect()
    };
    let incs = of_schema(INCREMENT_SCHEMA);
    let imus = of_schema(IMU_SCHEMA);
    let twin_of = |imu_topic: &str| {
        incs.iter()
            .find(|c| c.metadata.get(IMU_TOPIC_META).map(String::as_str) == Some(imu_topic))
            .map(|c| (c.id, Kind::Increments, c.topic.clone()))
    };
    match topic {
        Some(t) => {
            let Some(c) = ch.channels.values().find(|c| c.topic == t) else {
                let topics: Vec<_> = ch.channels.values().map(|c| c.topic.as_str()).collect();
                return Err(LogError::WrongSchema {
                    topic: t.into(),
                    found: format!("no such topic; the file has {topics:?}"),
                });
            };
            if c.schema_name == INCREMENT_SCHEMA && is_cdr(c) {
                Ok((c.id, Kind::Increments, c.topic.clone()))
            } else if c.schema_name == IMU_SCHEMA && is_cdr(c) {
                Ok(twin_of(t).unwrap_or((c.id, Kind::Imu, c.topic.clone())))
            } else {
                Err(LogError::WrongSchema {
                    topic: t.into(),
                    found: format!(
                        "schema {:?} ({}) with message encoding {:?}",
                        c.schema_name, c.schema_encoding, c.message_encoding
                    ),
                })
            }
        }
        None => {
            if incs.len() == 1 {
                return Ok((incs[0].id, Kind::Increments, incs[0].topic.clone()));
            }
            match imus.as_slice() {
                [c] => Ok(twin_of(&c.topic).unwrap_or((c.id, Kind::Imu, c.topic.clone()))),
                [] => Err(LogError::NoImuTopic {
                    reason: format!(
                        "no channel carries {IMU_SCHEMA} in CDR; the file has {:?}",
                        ch.channels
                            .values()
                            .map(|c| c.topic.as_str())
                            .collect::<Vec<_>>()
                    ),
                }),
                many => Err(LogError::NoImuTopic {
                    reason: format!(
                        "several topics carry {IMU_SCHEMA}: {:?}; name one",
                        many.iter().map(|c| c.topic.as_str()).collect::<Vec<_>>()
                    ),
                }),
            }
        }
    }
}

/// Streams the IMU samples of an MCAP file; made by [`ImuReader::open`] or
/// [`ImuReader::from_reader`]. Memory: one record at a time (plus the decompressor's state).
pub struct ImuReader<R: Read> {
    walker: RecordWalker<R>,
    channel: u16,
    kind: Kind,
    topic: String,
    count: u64,
    previous: Option<(f64, Vector3<f64>, Vector3<f64>)>,
    first_pending: bool,
    cadence: Cadence,
    out: VecDeque<ImuSample>,
    failed: bool,
}

impl ImuReader<BufReader<File>> {
    /// Opens `path` and picks the IMU topic (see [`read_imu`]).
    pub fn open(path: impl AsRef<Path>, topic: Option<&str>) -> Result<Self, LogError> {
        let (f, len) = open_file(path.as_ref())?;
        Self::from_reader(f, len, topic)
    }
}

impl<R: Read + Seek> ImuReader<R> {
    /// Reads from `src`, `len` bytes long: its summary (or, without one, a first pass) gives
    /// the channels, then it is rewound and streamed.
    pub fn from_reader(mut src: R, len: u64, topic: Option<&str>) -> Result<Self, LogError> {
        let rewind = |src: &mut R| {
            src.seek(SeekFrom::Start(0))
                .map(|_| ())
                .map_err(|e| LogError::io(Path::new("<reader>"), &e))
        };
        let ch = match summary_channels(&mut src, len) {
            Some(ch) => ch,
            None => {
                rewind(&mut src)?;
                all_channels(&mut src, len)?
            }
        };
        rewind(&mut src)?;
        let (channel, kind, topic) = select(&ch, topic)?;
        Ok(ImuReader {
            walker: RecordWalker::new(src, len),
            channel,
            kind,
            cadence: Cadence::new(topic.clone()),
            topic,
            count: 0,
            previous: None,
            first_pending: true,
            out: VecDeque::new(),
            failed: false,
        })
    }
}

impl<R: Read> ImuReader<R> {
    /// The topic being read.
    pub fn topic(&self) -> &str {
        &self.topic
    }

    /// Whether the samples come losslessly from a `sins_msgs/msg/ImuIncrement` channel (true)
    /// or are rebuilt from `sensor_msgs/msg/Imu` rates (false).
    pub fn is_lossless(&self) -> bool {
        self.kind == Kind::Increments
    }

    fn bad(&self, reason: impl Into<String>) -> LogError {
        LogError::BadMessage {
            topic: self.topic.clone(),
            message: self.count,
            reason: reason.into(),
        }
    }

    fn check_time(&self, t_s: f64) -> Result<(), LogError> {
        if !t_s.is_finite() {
            return Err(self.bad(format!("time {t_s} is not finite")));
        }
        if let Some((prev, _, _)) = self.previous {
            if t_s <= prev {
                return Err(LogError::TimeNotIncreasing {
                    topic: self.topic.clone(),
                    message: self.count,
                    previous_s: prev,
                    t_s,
                });
            }
        }
        Ok(())
    }

    fn on_message(&mut self, data: &[u8]) -> Result<(), LogError> {
        match self.kind {
            Kind::Increments => {
                let m: ImuIncrementMsg = msgs::decode_with_header(data).map_err(|r| self.bad(r))?;
                self.check_time(m.t_s)?;
                if !(m.dt_s > 0.0 && m.dt_s.is_finite()) {
                    return Err(self.bad(format!("dt_s = {} is not a positive interval", m.dt_s)));
                }
                self.previous = Some((m.t_s, Vector3::zeros(), Vector3::zeros()));
                let s = ImuSample {
                    t_s: m.t_s,
                    dt_s: m.dt_s,
                    dtheta_rad: m.dtheta_rad.into(),
                    dv_m_s: m.dv_m_s.into(),
                };
                self.cadence.push(s, &mut self.out)?;
            }
            Kind::Imu => {
                let m: ImuMsg = msgs::decode_with_header(data).map_err(|r| self.bad(r))?;
                let t_s = m.header.stamp.as_secs();
                self.check_time(t_s)?;
                let w: Vector3<f64> = m.angular_velocity.into();
                let a: Vector3<f64> = m.linear_acceleration.into();
                if let Some((prev, w0, a0)) = self.previous {
                    let dt = t_s - prev;
                    if self.first_pending {
                        // The first sample's interval is unknown: take the next one's.
                        let s = ImuSample {
                            t_s: prev,
                            dt_s: dt,
                            dtheta_rad: w0 * dt,
                            dv_m_s: a0 * dt,
                        };
                        self.cadence.push(s, &mut self.out)?;
                        self.first_pending = false;
                    }
                    // The interval is checked before it becomes an increment: a gap folded
                    // into one would silently move the result.
                    let s = ImuSample {
                        t_s,
                        dt_s: dt,
                        dtheta_rad: w * dt,
                        dv_m_s: a * dt,
                    };
                    self.cadence.push(s, &mut self.out)?;
                }
                self.previous = Some((t_s, w, a));
            }
        }
        self.count += 1;
        Ok(())
    }

    fn step(&mut self) -> Result<bool, LogError> {
        let Some(rec) = self.walker.next() else {
            if self.kind == Kind::Imu && self.first_pending && self.previous.is_some() {
                return Err(self.bad("one Imu message alone does not give a sample interval"));
            }
            self.cadence.finish(&mut self.out)?;
            return Ok(false);
        };
        let rec = rec?;
        if rec.opcode == op::MESSAGE {
            if let Record::Message { header, data } = rec.parse()? {
                if header.channel_id == self.channel {
                    let data = data.into_owned();
                    self.on_message(&data)?;
                }
            }
        } else {
            // Every record is checked, not only the ones the reader needs.
            rec.parse()?;
        }
        Ok(true)
    }
}

impl<R: Read> Iterator for ImuReader<R> {
    type Item = Result<ImuSample, LogError>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            if let Some(s) = self.out.pop_front() {
                return Some(Ok(s));
            }
            if self.failed {
                return None;
            }
            match self.step() {
                Ok(true) => {}
                Ok(false) => {
                    self.failed = true;
                }
                Err(e) => {
                    self.failed = true;
                    self.out.clear();
                    return Some(Err(e));
                }
            }
        }
    }
}

/// Reads every IMU sample of an MCAP file.
///
/// The topic: with `Some(t)`, topic `t`, which must carry `sensor_msgs/msg/Imu` or
/// `sins_msgs/msg/ImuIncrement` in CDR; with `None`, the only `sins_msgs/msg/ImuIncrement`
/// topic, else the only `sensor_msgs/msg/Imu` topic. An `Imu` topic whose increments twin (an
/// `ImuIncrement` channel with metadata `imu_topic` naming it, as [`super::SessionWriter`]
/// writes) is in the file is read from the twin, so the project's own logs come back bit for
/// bit. From a plain `Imu` topic, `t_s` is `header.stamp`, `dt_s` the interval since the
/// previous message (the first sample takes the second's), `Δθ = ω dt`, `Δv = a dt`.
///
/// Timestamps must strictly increase ([`LogError::TimeNotIncreasing`] for a duplicated or
/// reversed stamp), and every interval between them must be within
/// [`INTERVAL_TOLERANCE`](crate::INTERVAL_TOLERANCE) of the nominal (median) sample period:
/// a longer one is a [`LogError::TimeGap`], a shorter one a [`LogError::RateChange`] —
/// never one long increment. The whole file is checked (truncation, lengths, CRCs of chunks)
/// as it is read.
pub fn read_imu(path: impl AsRef<Path>, topic: Option<&str>) -> Result<Vec<ImuSample>, LogError> {
    ImuReader::open(path, topic)?.collect()
}

/// [`read_imu`] on a file held in memory.
pub fn read_imu_bytes(bytes: &[u8], topic: Option<&str>) -> Result<Vec<ImuSample>, LogError> {
    ImuReader::from_reader(std::io::Cursor::new(bytes), bytes.len() as u64, topic)?.collect()
}

/// Per-channel statistics of a file.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelSummary {
    /// The channel.
    pub channel: ChannelInfo,
    /// Number of messages.
    pub messages: u64,
    /// First and last `log_time` \[ns\].
    pub log_time_ns: Option<(u64, u64)>,
}

impl ChannelSummary {
    /// Mean message rate \[Hz\] from the count and the time span.
    pub fn rate_hz(&self) -> Option<f64> {
        let (a, b) = self.log_time_ns?;
        (self.messages > 1 && b > a).then(|| (self.messages - 1) as f64 / ((b - a) as f64 * 1e-9))
    }
}

/// An attachment's name, media type and size.
#[derive(Debug, Clone, PartialEq)]
pub struct AttachmentInfo {
    /// Name.
    pub name: String,
    /// Media type.
    pub media_type: String,
    /// Size \[bytes\].
    pub size: u64,
}

/// What an MCAP file holds: the whole file is read and checked.
#[derive(Debug, Clone, PartialEq)]
pub struct LogInfo {
    /// Header profile (`ros2`, …).
    pub profile: String,
    /// Header library (the writer).
    pub library: String,
    /// Channels in id order: those of the data section and those declared only in the
    /// summary (with 0 messages).
    pub channels: Vec<ChannelSummary>,
    /// Metadata records: name → key/value map.
    pub metadata: Vec<(String, BTreeMap<String, String>)>,
    /// Attachments.
    pub attachments: Vec<AttachmentInfo>,
    /// Chunk compressions seen (`zstd`, `lz4`, `""` for none) and chunk count.
    pub chunks: BTreeMap<String, u64>,
    /// Whether there is a summary section: any record between the data end and the footer
    /// (statistics, indexes, repeated schemas or channels, summary offsets).
    pub has_summary: bool,
    /// Number of message-index records.
    pub message_indexes: u64,
    /// File size \[bytes\].
    pub file_bytes: u64,
}

impl LogInfo {
    /// The first and last `log_time` over all channels \[ns\].
    pub fn time_span_ns(&self) -> Option<(u64, u64)> {
        self.channels
            .iter()
            .filter_map(|c| c.log_time_ns)
            .reduce(|a, b| (a.0.min(b.0), a.1.max(b.1)))
    }

    /// The scenario JSON of a simulated session, if present.
    pub fn scenario_json(&self) -> Option<&str> {
        self.metadata
            .iter()
            .find(|(n, _)| n == SCENARIO_METADATA)
            .and_then(|(_, m)| m.get("scenario").map(String::as_str))
    }
}

/// Reads and checks the whole file, summarising it.
pub fn info(path: impl AsRef<Path>) -> Result<LogInfo, LogError> {
    let (f, len) = open_file(path.as_ref())?;
    info_from(f, len)
}

/// [`info`] on any reader of `len` bytes.
pub fn info_from<R: Read>(src: R, len: u64) -> Result<LogInfo, LogError> {
    let mut info = LogInfo {
        profile: String::new(),
        library: String::new(),
        channels: Vec::new(),
        metadata: Vec::new(),
        attachments: Vec::new(),
        chunks: BTreeMap::new(),
        has_summary: false,
        message_indexes: 0,
        file_bytes: len,
    };
    let mut ch = Channels::default();
    let mut stats: BTreeMap<u16, (u64, Option<(u64, u64)>)> = BTreeMap::new();
    let mut in_summary = false;
    let mut walker = RecordWalker::new(src, len);
    for rec in walker.by_ref() {
        let rec = rec?;
        let parsed = rec.parse()?;
        match &parsed {
            Record::Header(h) => {
                info.profile = h.profile.clone();
                info.library = h.library.clone();
            }
            Record::Schema { .. } | Record::Channel(_) if !in_summary => {
                ch.add(&rec, &parsed)?;
            }
            // The summary repeats the data section's schemas and channels, and may declare
            // channels that carry no message (rosbag2 lists every topic of the bag there):
            // those are channels of the file too. A repeat does not replace the first.
            Record::Schema { header, .. } if !ch.schemas.contains_key(&header.id) => {
                ch.add(&rec, &parsed)?;
            }
            Record::Channel(c) if !ch.channels.contains_key(&c.id) => {
                ch.add(&rec, &parsed)?;
            }
            Record::Message { header, .. } => {
                if !ch.channels.contains_key(&header.channel_id) {
                    return Err(rec.bad(format!(
                        "message on channel {} which has not been defined",
                        header.channel_id
                    )));
                }
                let e = stats.entry(header.channel_id).or_insert((0, None));
                e.0 += 1;
                let t = header.log_time;
                e.1 = Some(match e.1 {
                    None => (t, t),
                    Some((a, b)) => (a.min(t), b.max(t)),
                });
            }
            Record::Metadata(m) if !in_summary => {
                info.metadata.push((m.name.clone(), m.metadata.clone()));
            }
            Record::Attachment { header, data, .. } => info.attachments.push(AttachmentInfo {
                name: header.name.clone(),
                media_type: header.media_type.clone(),
                size: data.len() as u64,
            }),
            Record::MessageIndex(_) => info.message_indexes += 1,
            Record::DataEnd(_) => in_summary = true,
            _ => {}
        }
        // Any record between the data end and the footer is a summary section, be it only
        // repeated schemas or an attachment index.
        if in_summary && !matches!(rec.opcode, op::DATA_END | op::FOOTER) {
            info.has_summary = true;
        }
    }
    info.chunks = walker.chunk_compressions().clone();
    info.channels = ch
        .channels
        .into_values()
        .map(|c| {
            let (messages, log_time_ns) = stats.get(&c.id).copied().unwrap_or((0, None));
            ChannelSummary {
                channel: c,
                messages,
                log_time_ns,
            }
        })
        .collect();
    Ok(info)
}
