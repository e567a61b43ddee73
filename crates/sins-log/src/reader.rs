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

/// Most irregularities a reader lists one by one ([`ImuReader::irregularities`]); beyond
/// them it only counts ([`ImuReader::irregularity_count`]), so memory stays bounded.
pub const MAX_LISTED_IRREGULARITIES: usize = 1000;

/// What kind of departure from the nominal sample period a [`TimeIrregularity`] is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum IrregularityKind {
    /// An interval longer than the nominal period allows: samples are missing.
    Gap,
    /// An interval shorter than the nominal period allows (jammed stamps, a rate change).
    ShortInterval,
    /// A message with the same stamp as the previous one (a duplicated message): dropped.
    Duplicate,
}

/// A departure of the sample times from the nominal period, reported as data by a reader in
/// report mode ([`ImuReader::report_irregularities`]) rather than refused.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeIrregularity {
    /// Its kind.
    pub kind: IrregularityKind,
    /// Index of the sample (message on the topic, 0-based) that ends the interval; for a
    /// duplicate, of the dropped message.
    pub index: u64,
    /// Its time \[s\].
    pub t_s: f64,
    /// The interval since the previous sample \[s\] (0 for a duplicate).
    pub interval_s: f64,
    /// The nominal (median) sample period \[s\] (0 while not known yet, for a duplicate
    /// among the first samples).
    pub nominal_dt_s: f64,
}

impl TimeIrregularity {
    /// How many samples an interval of a gap misses (`round(interval / nominal) − 1`; 0 for
    /// the other kinds).
    pub fn missing_samples(&self) -> u64 {
        match self.kind {
            IrregularityKind::Gap if self.nominal_dt_s > 0.0 => {
                ((self.interval_s / self.nominal_dt_s).round() - 1.0).max(1.0) as u64
            }
            _ => 0,
        }
    }
}

/// The irregularities met so far: the first [`MAX_LISTED_IRREGULARITIES`] and a count.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct Irregularities {
    pub(crate) listed: Vec<TimeIrregularity>,
    pub(crate) count: u64,
}

impl Irregularities {
    pub(crate) fn add(&mut self, i: TimeIrregularity) {
        self.count += 1;
        if self.listed.len() < MAX_LISTED_IRREGULARITIES {
            self.listed.push(i);
        }
    }
}

/// How many intervals of host stamps a sample rebuilt from rates (`sensor_msgs/msg/Imu`, a
/// CSV of rates with a time column) takes the mean of as its `dt_s`: the jitter of the stamps
/// would otherwise weight the samples of a quantized gyro unevenly and move a dwell's mean
/// rate (by 0.05 … 0.1 deg/h at ±10 % of the period for a 1″ quantum at 100 Hz). The first
/// intervals of a run (from the start or an irregularity), until there are this many, are
/// kept as they are.
pub const STAMP_SMOOTHING_INTERVALS: usize = 128;

/// The intervals of rates rebuilt into increments (`sensor_msgs/msg/Imu`, a CSV of rates with a
/// time column): each sample's `dt_s` is the mean of the last [`STAMP_SMOOTHING_INTERVALS`]
/// stamp intervals of its regular run (since the start or the last irregularity), its
/// increments its rates × that mean; the first samples of a run, until there are that many
/// intervals, keep their own.
///
/// Why: a sensor samples at its own fixed period and the host stamps the messages late by a
/// varying delay e_k, so the interval between stamps is `T + e_k − e_{k−1}`. Rates × that
/// interval weight each sample by `1 + (e_k − e_{k−1})/T`: harmless for a smooth rate, but a
/// quantized gyro's rate jumps by a whole quantum per sample (1″ in 10 ms is 100 deg/h), and
/// the weights turn those jumps into an error of a dwell's mean rate of about
/// `σ_e √(Σ Δω_k²) / T_dwell` — 0.05 to 0.1 deg/h per 17 s dwell of a navigation-grade unit
/// at ±10 % jitter, twice the dwell's own accuracy. The mean over M intervals cuts the
/// jitter in each `dt_s` by about √2/M, and still telescopes: the intervals add up to the
/// time the stamps span, so no angle of a turn is lost.
#[derive(Debug, Clone, Default)]
pub(crate) struct StampSmoother {
    /// The stamps of the run's last M + 1 samples, oldest first.
    stamps: VecDeque<f64>,
}

impl StampSmoother {
    /// A regular sample (its interval within the tolerance of the nominal period, `s.dt_s`
    /// the interval since the previous stamp): its interval becomes the run's mean.
    fn regular(&mut self, s: &mut ImuSample) {
        if self.stamps.len() > STAMP_SMOOTHING_INTERVALS {
            self.stamps.pop_front();
        }
        self.stamps.push_back(s.t_s);
        let (Some(first), Some(last)) = (self.stamps.front(), self.stamps.back()) else {
            return;
        };
        // Until the window is full the sample keeps its own interval: a shorter window would
        // weight the run's first stamp by 1/1 + 1/2 + … and let the intervals add up to more
        // than the stamps span; so they telescope, and past the window stray from the span by
        // at most twice the jitter's range.
        if self.stamps.len() <= STAMP_SMOOTHING_INTERVALS || !(s.dt_s > 0.0) {
            return;
        }
        let dt_s = (last - first) / STAMP_SMOOTHING_INTERVALS as f64;
        let k = dt_s / s.dt_s;
        s.dtheta_rad *= k;
        s.dv_m_s *= k;
        s.dt_s = dt_s;
    }

    /// A run starts at the sample at `t_s` (the first, or one after an irregularity: the
    /// interval before it is no sample period).
    fn restart(&mut self, t_s: f64) {
        self.stamps.clear();
        self.stamps.push_back(t_s);
    }
}

/// Checks the intervals between consecutive sample times against the nominal sample period
/// (see [`INTERVAL_TOLERANCE`]). The first [`NOMINAL_PERIOD_WINDOW`] + 1 samples are held back
/// until their median interval is known, so memory stays bounded. Strict: a departure is an
/// error; in report mode it is recorded, and a sample ending a gap whose `dt_s` came from the
/// stamps (`dt_from_stamps`) gets the nominal period instead (its rate × the nominal
/// period): the gap is left as a hole between samples, never folded into one increment.
#[derive(Debug)]
pub(crate) struct Cadence {
    topic: String,
    nominal_dt_s: Option<f64>,
    held: Vec<ImuSample>,
    /// Time and index of the last sample checked.
    last: Option<(f64, u64)>,
    next_index: u64,
    report: bool,
    dt_from_stamps: bool,
    /// Rates rebuilt over the stamps' intervals: those intervals smoothed.
    smoother: Option<StampSmoother>,
    pub(crate) irregular: Irregularities,
}

impl Cadence {
    pub(crate) fn new(topic: impl Into<String>) -> Self {
        Cadence {
            topic: topic.into(),
            nominal_dt_s: None,
            held: Vec::new(),
            last: None,
            next_index: 0,
            report: false,
            dt_from_stamps: false,
            smoother: None,
            irregular: Irregularities::default(),
        }
    }

    /// The samples' `dt_s` is the interval since the previous stamp (rates rebuilt into
    /// increments): the intervals of each regular run are smoothed ([`StampSmoother`]).
    pub(crate) fn smoothing(mut self) -> Self {
        self.smoother = Some(StampSmoother::default());
        self
    }

    /// Report departures instead of refusing them; `dt_from_stamps`: the samples' `dt_s` is
    /// the interval since the previous stamp (rates rebuilt into increments).
    pub(crate) fn reporting(mut self, dt_from_stamps: bool) -> Self {
        self.report = true;
        self.dt_from_stamps = dt_from_stamps;
        self
    }

    /// The nominal period, once known.
    pub(crate) fn nominal_dt_s(&self) -> Option<f64> {
        self.nominal_dt_s
    }

    fn check(
        &mut self,
        index: u64,
        s: &mut ImuSample,
        dt_s: f64,
        nominal_dt_s: f64,
    ) -> Result<(), LogError> {
        let factor = 1.0 + INTERVAL_TOLERANCE;
        let gap = dt_s > nominal_dt_s * factor;
        if !gap && dt_s >= nominal_dt_s / factor {
            if let Some(sm) = &mut self.smoother {
                sm.regular(s);
            }
            return Ok(());
        }
        if let Some(sm) = &mut self.smoother {
            sm.restart(s.t_s);
        }
        let t_s = s.t_s;
        if self.report {
            self.irregular.add(TimeIrregularity {
                kind: if gap {
                    IrregularityKind::Gap
                } else {
                    IrregularityKind::ShortInterval
                },
                index,
                t_s,
                interval_s: dt_s,
                nominal_dt_s,
            });
            if gap && self.dt_from_stamps && s.dt_s > 0.0 {
                let k = nominal_dt_s / s.dt_s;
                s.dtheta_rad *= k;
                s.dv_m_s *= k;
                s.dt_s = nominal_dt_s;
            }
            return Ok(());
        }
        let topic = self.topic.clone();
        Err(if gap {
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
        })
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
        let mut held = std::mem::take(&mut self.held);
        if let Some(sm) = &mut self.smoother {
            sm.restart(held[0].t_s);
        }
        for k in 1..held.len() {
            let dt = held[k].t_s - held[k - 1].t_s;
            self.check(first + k as u64, &mut held[k], dt, nominal)?;
        }
        // The first sample took the second's interval (rates): a gap there is the first's too.
        if self.report && self.dt_from_stamps && held.len() > 1 && held[0].dt_s > held[1].dt_s {
            let k = held[1].dt_s / held[0].dt_s;
            held[0].dtheta_rad *= k;
            held[0].dv_m_s *= k;
            held[0].dt_s = held[1].dt_s;
        }
        self.nominal_dt_s = Some(nominal);
        out.extend(held);
        Ok(())
    }

    /// Takes the next sample (times already strictly increasing): checked and moved to `out`,
    /// or held while the nominal period is not known yet.
    pub(crate) fn push(
        &mut self,
        mut s: ImuSample,
        out: &mut VecDeque<ImuSample>,
    ) -> Result<(), LogError> {
        let index = self.next_index;
        self.next_index += 1;
        match self.nominal_dt_s {
            Some(nominal) => {
                if let Some((prev, _)) = self.last {
                    let dt = s.t_s - prev;
                    self.check(index, &mut s, dt, nominal)?;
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

    /// Records a dropped duplicate (same stamp as the previous message) at `index`.
    pub(crate) fn duplicate(&mut self, index: u64, t_s: f64) {
        self.irregular.add(TimeIrregularity {
            kind: IrregularityKind::Duplicate,
            index,
            t_s,
            interval_s: 0.0,
            nominal_dt_s: self.nominal_dt_s.unwrap_or(0.0),
        });
    }

    /// The end of the stream: a short stream is checked against its own median.
    pub(crate) fn finish(&mut self, out: &mut VecDeque<ImuSample>) -> Result<(), LogError> {
        if self.nominal_dt_s.is_none() {
            self.settle(out)?;
        }
        Ok(())
    }
}

/// Most bytes of messages the IMU reader holds back to put them in log-time order
/// \[bytes\]: the messages of one chunk, and those of later chunks that overlap earlier ones
/// in time. A file whose disorder spans more is [`LogError::TooLarge`].
pub const MAX_REORDER_BYTES: u64 = 256 << 20;

/// Top-level messages (outside chunks) are grouped into time-map units of this many.
const TOP_LEVEL_BLOCK: u64 = 4096;
/// Most units of a time map (8 bytes each): a file with more is read in its own order.
const MAX_UNITS: usize = 1 << 24;

/// The time map of a file: for each unit in file order — a chunk, or a block of up to
/// [`TOP_LEVEL_BLOCK`] consecutive top-level messages — the earliest log time in it (a
/// chunk's `message_start_time`). Read by skipping over records, chunks unread. `None` when
/// the file cannot be skimmed (the main pass then reports what is wrong).
fn skim_units<R: Read + Seek>(src: &mut R, len: u64) -> Option<Vec<u64>> {
    fn skip<R: Read + Seek>(src: &mut R, n: u64) -> Option<()> {
        if n <= 1 << 16 {
            // Small records: read through the buffer, which a seek would discard.
            let got = std::io::copy(&mut src.by_ref().take(n), &mut std::io::sink()).ok()?;
            (got == n).then_some(())
        } else {
            src.seek(SeekFrom::Current(i64::try_from(n).ok()?))
                .ok()
                .map(|_| ())
        }
    }
    let mut magic = [0u8; 8];
    src.read_exact(&mut magic).ok()?;
    if magic != mcap::MAGIC {
        return None;
    }
    let mut pos = 8u64;
    let mut units: Vec<u64> = Vec::new();
    let (mut chunks, mut chunks_at_block, mut block_len, mut blocks) = (0u64, 0u64, 0u64, 0u64);
    loop {
        let mut h = [0u8; 9];
        if len.checked_sub(pos)? < 9 {
            return None;
        }
        src.read_exact(&mut h).ok()?;
        let rlen = u64::from_le_bytes(h[1..].try_into().ok()?);
        if rlen > len - pos - 9 || units.len() >= MAX_UNITS {
            return None;
        }
        match h[0] {
            op::CHUNK if rlen >= 16 => {
                let mut t = [0u8; 16];
                src.read_exact(&mut t).ok()?;
                let start = u64::from_le_bytes(t[..8].try_into().ok()?);
                let end = u64::from_le_bytes(t[8..].try_into().ok()?);
                // A chunk without messages holds back nothing.
                units.push(if start == 0 && end == 0 {
                    u64::MAX
                } else {
                    start
                });
                chunks += 1;
                skip(src, rlen - 16)?;
            }
            op::MESSAGE if rlen >= 22 => {
                let mut m = [0u8; 22];
                src.read_exact(&mut m).ok()?;
                let t = u64::from_le_bytes(m[6..14].try_into().ok()?);
                if blocks == 0 || chunks != chunks_at_block || block_len == TOP_LEVEL_BLOCK {
                    units.push(t);
                    blocks += 1;
                    chunks_at_block = chunks;
                    block_len = 0;
                } else if let Some(last) = units.last_mut() {
                    *last = (*last).min(t);
                }
                block_len += 1;
                skip(src, rlen - 22)?;
            }
            op::DATA_END | op::FOOTER => return Some(units),
            _ => skip(src, rlen)?,
        }
        pos += 9 + rlen;
    }
}

/// Puts one channel's messages in log-time order with bounded memory, from a file's time map
/// ([`skim_units`]): the messages of the unit being read are held; when the next unit begins,
/// every held message no later than the earliest time of all later units is handed out in
/// time order (no later message can precede it), the rest wait. A file in order holds one
/// chunk's messages at a time; chunks that overlap in time are merged.
struct LogOrder {
    /// `suffix_min[i]`: the earliest log time in units `i..`; `u64::MAX` past the last.
    suffix_min: Vec<u64>,
    /// The unit being read.
    unit: Option<usize>,
    /// Its messages (log time, payload), in file order.
    pending: Vec<(u64, Vec<u8>)>,
    /// Messages of earlier units waiting for their turn: (log time, arrival, payload).
    heap: std::collections::BinaryHeap<std::cmp::Reverse<(u64, u64, Vec<u8>)>>,
    held_bytes: u64,
    arrivals: u64,
    last_out: u64,
    chunks_at_block: u64,
    block_len: u64,
    blocks: u64,
}

impl LogOrder {
    fn new(units: Vec<u64>) -> Self {
        let mut suffix_min = vec![u64::MAX; units.len() + 1];
        for i in (0..units.len()).rev() {
            suffix_min[i] = suffix_min[i + 1].min(units[i]);
        }
        LogOrder {
            suffix_min,
            unit: None,
            pending: Vec::new(),
            heap: std::collections::BinaryHeap::new(),
            held_bytes: 0,
            arrivals: 0,
            last_out: 0,
            chunks_at_block: 0,
            block_len: 0,
            blocks: 0,
        }
    }

    /// A message (any channel's: they all place the units; `data` for the reader's own).
    fn message(
        &mut self,
        in_chunk: bool,
        chunks: u64,
        log_time: u64,
        data: Option<Vec<u8>>,
        emit: &mut dyn FnMut(&[u8]) -> Result<(), LogError>,
    ) -> Result<(), LogError> {
        if !in_chunk
            && (self.blocks == 0
                || chunks != self.chunks_at_block
                || self.block_len == TOP_LEVEL_BLOCK)
        {
            self.blocks += 1;
            self.chunks_at_block = chunks;
            self.block_len = 0;
        }
        if !in_chunk {
            self.block_len += 1;
        }
        let unit = (chunks + self.blocks).saturating_sub(1) as usize;
        if let Some(cur) = self.unit {
            if unit != cur {
                let wm = self.suffix_min.get(cur + 1).copied().unwrap_or(u64::MAX);
                self.flush(wm, emit)?;
            }
        }
        self.unit = Some(unit);
        if let Some(d) = data {
            self.held_bytes += d.len() as u64;
            if self.held_bytes > MAX_REORDER_BYTES {
                return Err(LogError::TooLarge {
                    offset: 0,
                    size: self.held_bytes,
                    limit: MAX_REORDER_BYTES,
                });
            }
            self.pending.push((log_time, d));
        }
        Ok(())
    }

    /// Ends the unit being read: hands out every held message up to `wm` in time order.
    fn flush(
        &mut self,
        wm: u64,
        emit: &mut dyn FnMut(&[u8]) -> Result<(), LogError>,
    ) -> Result<(), LogError> {
        let pending = std::mem::take(&mut self.pending);
        let in_order = self.heap.is_empty()
            && pending.first().is_none_or(|p| p.0 >= self.last_out)
            && pending.windows(2).all(|w| w[0].0 <= w[1].0)
            && pending.last().is_none_or(|p| p.0 <= wm);
        if in_order {
            // The usual case: a file in order goes straight through.
            for (t, d) in pending {
                self.held_bytes -= d.len() as u64;
                self.last_out = t;
                emit(&d)?;
            }
            return Ok(());
        }
        for (t, d) in pending {
            self.heap.push(std::cmp::Reverse((t, self.arrivals, d)));
            self.arrivals += 1;
        }
        while self.heap.peek().is_some_and(|m| m.0 .0 <= wm) {
            let std::cmp::Reverse((t, _, d)) = self.heap.pop().expect("peeked");
            self.held_bytes -= d.len() as u64;
            self.last_out = t;
            emit(&d)?;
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
    /// `sensor_msgs/msg/Imu`: increments = rate × interval between stamps (smoothed).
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
    /// The increments topic gives `dt_s` and `t_s` both: checked to agree.
    intervals: sins_core::sample::IntervalCheck,
    out: VecDeque<ImuSample>,
    failed: bool,
    report: bool,
    /// Puts the messages in log-time order (None: the file's order; no time map).
    order: Option<LogOrder>,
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
        let order = skim_units(&mut src, len).map(LogOrder::new);
        rewind(&mut src)?;
        let cadence = match kind {
            Kind::Imu => Cadence::new(topic.clone()).smoothing(),
            Kind::Increments => Cadence::new(topic.clone()),
        };
        Ok(ImuReader {
            walker: RecordWalker::new(src, len),
            channel,
            kind,
            cadence,
            topic,
            count: 0,
            previous: None,
            first_pending: true,
            intervals: sins_core::sample::IntervalCheck::default(),
            out: VecDeque::new(),
            failed: false,
            report: false,
            order,
        })
    }
}

impl<R: Read> ImuReader<R> {
    /// The topic being read.
    pub fn topic(&self) -> &str {
        &self.topic
    }

    /// Reports time gaps, short intervals and duplicated messages as data
    /// ([`irregularities`](Self::irregularities)) instead of refusing them: a real driver drops
    /// samples and repeats messages. A duplicate (the previous message's stamp again) is
    /// dropped; a sample after a gap keeps its own interval — from a plain `Imu` topic the
    /// nominal period (its rate × that period), so the gap stays a hole between samples and
    /// is never folded into one long increment. A stamp going backwards is still
    /// [`LogError::TimeNotIncreasing`].
    pub fn report_irregularities(mut self) -> Self {
        self.report = true;
        let c = std::mem::replace(&mut self.cadence, Cadence::new(String::new()));
        self.cadence = Cadence::new(c.topic).reporting(self.kind == Kind::Imu);
        if self.kind == Kind::Imu {
            self.cadence = self.cadence.smoothing();
        }
        self
    }

    /// The irregularities met so far (report mode), the first
    /// [`MAX_LISTED_IRREGULARITIES`] of them.
    pub fn irregularities(&self) -> &[TimeIrregularity] {
        &self.cadence.irregular.listed
    }

    /// How many irregularities were met so far (report mode), listed or not.
    pub fn irregularity_count(&self) -> u64 {
        self.cadence.irregular.count
    }

    /// The nominal (median) sample period, once known \[s\].
    pub fn nominal_dt_s(&self) -> Option<f64> {
        self.cadence.nominal_dt_s()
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

    /// Checks a message's time: `Ok(false)` for a duplicate dropped in report mode.
    fn check_time(&mut self, t_s: f64) -> Result<bool, LogError> {
        if !t_s.is_finite() {
            return Err(self.bad(format!("time {t_s} is not finite")));
        }
        if let Some((prev, _, _)) = self.previous {
            if t_s == prev && self.report {
                self.cadence.duplicate(self.count, t_s);
                return Ok(false);
            }
            if t_s <= prev {
                return Err(LogError::TimeNotIncreasing {
                    topic: self.topic.clone(),
                    message: self.count,
                    previous_s: prev,
                    t_s,
                });
            }
        }
        Ok(true)
    }

    fn on_message(&mut self, data: &[u8]) -> Result<(), LogError> {
        match self.kind {
            Kind::Increments => {
                let m: ImuIncrementMsg = msgs::decode_with_header(data).map_err(|r| self.bad(r))?;
                if !self.check_time(m.t_s)? {
                    self.count += 1;
                    return Ok(());
                }
                if !(m.dt_s > 0.0 && m.dt_s.is_finite()) {
                    return Err(self.bad(format!(
                        "dt_s = {} is not a positive interval",
                        crate::error::num(m.dt_s)
                    )));
                }
                self.previous = Some((m.t_s, Vector3::zeros(), Vector3::zeros()));
                let s = ImuSample {
                    t_s: m.t_s,
                    dt_s: m.dt_s,
                    dtheta_rad: m.dtheta_rad.into(),
                    dv_m_s: m.dv_m_s.into(),
                };
                // A dt_s the stamps contradict would scale every rate (a hole is a gap:
                // the cadence's to judge).
                self.intervals
                    .push(&s)
                    .map_err(|e| self.bad(e.to_string()))?;
                self.cadence.push(s, &mut self.out)?;
            }
            Kind::Imu => {
                let m: ImuMsg = msgs::decode_with_header(data).map_err(|r| self.bad(r))?;
                let t_s = m.header.stamp.as_secs();
                if !self.check_time(t_s)? {
                    self.count += 1;
                    return Ok(());
                }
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
            // The end: every message still held, in log-time order.
            if let Some(mut order) = self.order.take() {
                order.flush(u64::MAX, &mut |d| self.on_message(d))?;
            }
            if self.kind == Kind::Imu && self.first_pending && self.previous.is_some() {
                return Err(self.bad("one Imu message alone does not give a sample interval"));
            }
            self.intervals
                .finish()
                .map_err(|e| self.bad(e.to_string()))?;
            self.cadence.finish(&mut self.out)?;
            return Ok(false);
        };
        let rec = rec?;
        if rec.opcode == op::MESSAGE {
            if let Record::Message { header, data } = rec.parse()? {
                let chunks = self.walker.chunk_compressions().values().sum::<u64>();
                let ours = header.channel_id == self.channel;
                match self.order.take() {
                    Some(mut order) => {
                        let r = order.message(
                            rec.chunk.is_some(),
                            chunks,
                            header.log_time,
                            ours.then(|| data.into_owned()),
                            &mut |d| self.on_message(d),
                        );
                        self.order = Some(order);
                        r?;
                    }
                    None if ours => self.on_message(&data)?,
                    None => {}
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
/// previous message (the first sample takes the second's) smoothed over the last
/// [`STAMP_SMOOTHING_INTERVALS`] of them (host stamps jitter), `Δθ = ω dt`, `Δv = a dt`.
///
/// Timestamps must strictly increase ([`LogError::TimeNotIncreasing`] for a duplicated or
/// reversed stamp), and every interval between them must be within
/// [`INTERVAL_TOLERANCE`](crate::INTERVAL_TOLERANCE) of the nominal (median) sample period:
/// a longer one is a [`LogError::TimeGap`], a shorter one a [`LogError::RateChange`] —
/// never one long increment. The whole file is checked (truncation, lengths, CRCs of chunks)
/// as it is read.
///
/// The samples are kept in a vector grown fallibly: more than the memory holds is
/// [`LogError::OutOfMemory`], not an abort.
pub fn read_imu(path: impl AsRef<Path>, topic: Option<&str>) -> Result<Vec<ImuSample>, LogError> {
    collect_samples(ImuReader::open(path, topic)?)
}

/// [`read_imu`] on a file held in memory.
pub fn read_imu_bytes(bytes: &[u8], topic: Option<&str>) -> Result<Vec<ImuSample>, LogError> {
    collect_samples(ImuReader::from_reader(
        std::io::Cursor::new(bytes),
        bytes.len() as u64,
        topic,
    )?)
}

fn collect_samples<R: Read>(r: ImuReader<R>) -> Result<Vec<ImuSample>, LogError> {
    let mut out = Vec::new();
    for s in r {
        crate::error::try_push(&mut out, s?, "the samples of an MCAP record")?;
    }
    Ok(out)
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

#[cfg(test)]
mod stamp_smoothing_tests {
    use super::*;

    /// A quantized gyro's rates at a fixed period `T`, stamped late by a uniform delay of up to
    /// `jitter` × T, as the reader rebuilds them (rate × interval since the previous stamp):
    /// the samples and the true mean rate.
    fn jittered(n: usize, jitter: f64, skip: Option<usize>) -> (Vec<ImuSample>, f64) {
        const T: f64 = 0.01;
        let lsb = 4.85e-6; // 1″
        let rate = 7.3e-5 * 0.5; // Earth rate × cos 60°: a tick every 13.7 samples
        let mut lcg = 0x2545_f491_4f6c_dd1du64;
        let mut acc = 0.0f64;
        let (mut ticks, mut prev) = (0.0f64, None);
        let mut out = Vec::new();
        for k in 0..n {
            lcg = lcg
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            let u = (lcg >> 11) as f64 / (1u64 << 53) as f64;
            acc += rate * T;
            let q = (acc / lsb).floor() - ticks;
            ticks += q;
            if Some(k) == skip {
                continue;
            }
            let stamp = T * (k + 1) as f64 + jitter * T * u;
            if let Some(p) = prev {
                let dt = stamp - p;
                out.push(ImuSample {
                    t_s: stamp,
                    dt_s: dt,
                    dtheta_rad: Vector3::new(0.0, 0.0, q * lsb / T * dt),
                    dv_m_s: Vector3::new(0.0, 0.0, 9.8 * dt),
                });
            }
            prev = Some(stamp);
        }
        (out, rate)
    }

    fn through(c: &mut Cadence, samples: &[ImuSample]) -> Vec<ImuSample> {
        let mut out = VecDeque::new();
        for s in samples {
            c.push(*s, &mut out).unwrap();
        }
        c.finish(&mut out).unwrap();
        out.into()
    }

    /// Each smoothed interval is the period to within 2 × jitter / M (the window's two end
    /// delays), the increments stay rate × interval, the intervals add up to the time the
    /// stamps span to within twice the jitter, and a dwell's mean rate moves by far less than
    /// over the raw intervals.
    #[test]
    fn smoothed_intervals_are_the_period_and_keep_the_rates() {
        let jitter = 0.2;
        let (raw, rate) = jittered(3000, jitter, None);
        let s = through(&mut Cadence::new("t").smoothing(), &raw);
        assert_eq!(s.len(), raw.len());
        let bound = 2.0 * jitter * 0.01 / STAMP_SMOOTHING_INTERVALS as f64 + 1e-12;
        for (k, (a, b)) in s.iter().zip(&raw).enumerate() {
            if k < STAMP_SMOOTHING_INTERVALS {
                // The window fills: the sample's own interval.
                assert_eq!(a, b, "sample {k}");
                continue;
            }
            assert!(
                (a.dt_s - 0.01).abs() <= bound,
                "sample {k}: dt_s {}",
                a.dt_s
            );
            assert_eq!(a.t_s, b.t_s);
            let (wa, wb) = (a.dtheta_rad.z / a.dt_s, b.dtheta_rad.z / b.dt_s);
            assert!((wa - wb).abs() <= 1e-12 * wb.abs().max(1e-9), "sample {k}");
        }
        let mut sum = 0.0;
        for x in &s[1..] {
            sum += x.dt_s;
            let span = x.t_s - s[0].t_s;
            assert!((sum - span).abs() <= 2.0 * jitter * 0.01, "{sum} of {span}");
        }
        let mean = |v: &[ImuSample]| {
            let (th, t) = v[500..2500]
                .iter()
                .fold((0.0, 0.0), |(a, b), x| (a + x.dtheta_rad.z, b + x.dt_s));
            th / t
        };
        // Against the same quantized rates over exact intervals.
        let exact = mean(&jittered(3000, 0.0, None).0);
        let (e_smooth, e_raw) = ((mean(&s) - exact).abs(), (mean(&raw) - exact).abs());
        // Measured: 0.37 % of the rate over the raw intervals, 0.011 % smoothed.
        assert!(
            e_smooth < 0.1 * e_raw && e_smooth < 5e-4 * rate,
            "smoothed {e_smooth:e}, raw {e_raw:e}"
        );
    }

    /// A gap (report mode) restarts the run: the sample after it gets the nominal period, the
    /// next ones the mean of intervals after the gap only.
    #[test]
    fn a_gap_restarts_the_smoothing() {
        let (raw, _) = jittered(1000, 0.2, Some(600));
        let s = through(&mut Cadence::new("t").reporting(true).smoothing(), &raw);
        let after = s.iter().position(|x| x.t_s > 6.005).unwrap();
        assert_eq!(s[after].dt_s, {
            let mut d: Vec<f64> = raw[..33].windows(2).map(|w| w[1].t_s - w[0].t_s).collect();
            d.sort_by(f64::total_cmp);
            d[(d.len() - 1) / 2]
        });
        // The next ones keep their own intervals until the window, after the gap, is full.
        let full = after + STAMP_SMOOTHING_INTERVALS;
        assert_eq!(s[after + 1..full], raw[after + 1..full]);
        assert_ne!(s[full].dt_s, raw[full].dt_s);
        assert_eq!(
            s[full].dt_s,
            (raw[full].t_s - raw[after].t_s) / STAMP_SMOOTHING_INTERVALS as f64
        );
    }
}
