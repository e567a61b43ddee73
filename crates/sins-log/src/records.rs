//! Bounded walking of MCAP records.
//!
//! The `mcap` crate parses record bodies and decompresses chunks, but it trusts lengths inside
//! a record (a string length makes it reserve that many bytes, a chunk's inner record length
//! makes it grow its buffer) before it finds out that the bytes are not there. So this module
//! frames the file itself: it checks every record length against what is left of the file (or
//! of the chunk), and walks the fields of each record body, checking every string, byte array
//! and map length against the body, before handing the body to `mcap::parse_record`. Memory is
//! then bounded by the largest record the file really contains, and never more than
//! [`MAX_RECORD_BYTES`]; a decompressed chunk may not exceed [`MAX_CHUNK_BYTES`].
//!
//! # Examples
//!
//! Walking a small session log: it opens with a Header record (opcode 0x01) and closes with a
//! Footer (0x02), and a cut-off copy of it ends in an error instead of a huge allocation:
//!
//! ```
//! use nalgebra::Vector3;
//! use sins_core::sample::ImuSample;
//! use sins_log::records::RecordWalker;
//! use sins_log::{SessionWriter, WriterOptions};
//!
//! let mut w = SessionWriter::new(std::io::Cursor::new(Vec::new()), &WriterOptions::default())?;
//! for k in 1..=3 {
//!     let s = ImuSample {
//!         t_s: 0.01 * k as f64,
//!         dt_s: 0.01,
//!         dtheta_rad: Vector3::new(1e-7, 2e-7, 3e-7),
//!         dv_m_s: Vector3::new(0.0, 0.0, 0.098),
//!     };
//!     w.write_sample(&s)?;
//! }
//! let bytes = w.finish()?.into_inner();
//!
//! let records = RecordWalker::new(&bytes[..], bytes.len() as u64).collect::<Result<Vec<_>, _>>()?;
//! assert_eq!(records.first().unwrap().opcode, 0x01);
//! assert_eq!(records.last().unwrap().opcode, 0x02);
//! for r in &records {
//!     r.parse()?; // every body's lengths fit, and the mcap crate parses it
//! }
//!
//! let cut = &bytes[..bytes.len() / 2];
//! let walked: Result<Vec<_>, _> = RecordWalker::new(cut, cut.len() as u64).collect();
//! assert!(walked.is_err());
//! # Ok::<(), sins_log::LogError>(())
//! ```

use std::collections::BTreeMap;
use std::io::Read;

use mcap::records::op;
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

use crate::error::LogError;

/// Largest record (or chunk-inner record) the reader loads \[bytes\].
pub const MAX_RECORD_BYTES: u64 = 256 << 20;
/// Largest decompressed chunk the reader accepts \[bytes\].
pub const MAX_CHUNK_BYTES: u64 = 1 << 30;
/// Largest ratio of a compressed chunk's declared uncompressed size to its compressed size
/// (beyond [`MIN_CHUNK_RATIO_FLOOR_BYTES`]): real IMU chunks compress 3–50 fold, so a
/// 100-byte chunk declaring 1 GiB is a corrupt (or hostile) file, refused before the
/// decompressor allocates what it declares.
pub const MAX_CHUNK_RATIO: u64 = 4096;
/// Declared uncompressed sizes up to this are accepted whatever the compressed size \[bytes\].
pub const MIN_CHUNK_RATIO_FLOOR_BYTES: u64 = 16 << 20;

const OPCODE_LEN: u64 = 9;

/// An empty vector with room for `len` bytes, or [`LogError::OutOfMemory`].
fn alloc_probe(len: u64, what: &str) -> Result<Vec<u8>, LogError> {
    let oom = || LogError::OutOfMemory {
        what: what.into(),
        bytes: len,
    };
    let n = usize::try_from(len).map_err(|_| oom())?;
    let mut v = Vec::new();
    v.try_reserve_exact(n).map_err(|_| oom())?;
    Ok(v)
}

/// A zeroed buffer of `len` bytes, allocated fallibly: [`LogError::OutOfMemory`] naming
/// `what` when the machine refuses (a size from the input must not abort the process).
pub(crate) fn alloc_bytes(len: u64, what: &str) -> Result<Vec<u8>, LogError> {
    let mut v = alloc_probe(len, what)?;
    v.resize(len as usize, 0);
    Ok(v)
}

/// One record, its body copied out of the file or the decompressed chunk.
#[derive(Debug, Clone)]
pub struct RawRecord {
    /// The opcode.
    pub opcode: u8,
    /// The body (without opcode and length).
    pub body: Vec<u8>,
    /// Byte offset of the record: in the file, or in the decompressed chunk when `chunk` is set.
    pub offset: u64,
    /// Index of the record in reading order (chunk-inner records counted too).
    pub index: u64,
    /// Byte offset of the enclosing chunk record.
    pub chunk: Option<u64>,
}

impl RawRecord {
    /// A [`LogError::BadRecord`] about this record.
    pub fn bad(&self, reason: impl Into<String>) -> LogError {
        LogError::BadRecord {
            offset: self.offset,
            record: self.index,
            opcode: self.opcode,
            chunk: self.chunk,
            reason: reason.into(),
        }
    }

    /// Checks the body's layout, then parses it with the `mcap` crate.
    pub fn parse(&self) -> Result<mcap::records::Record<'_>, LogError> {
        check_layout(self.opcode, &self.body).map_err(|r| self.bad(r))?;
        mcap::parse_record(self.opcode, &self.body).map_err(|e| match e {
            mcap::McapError::BadAttachmentCrc { saved, calculated } => LogError::BadCrc {
                record: "Attachment",
                offset: self.offset,
                covers: "the attachment",
                stored: saved,
                computed: calculated,
            },
            e => self.bad(e.to_string()),
        })
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    Magic,
    Records,
    EndMagic,
    Done,
}

/// The records of the chunk being read.
enum ChunkCursor {
    /// Decompressed by the `mcap` crate's sans-io reader, which checks lengths against the
    /// decompressed size.
    Compressed {
        /// Boxed: the reader is large beside the plain variant.
        reader: Box<LinearReader>,
        bytes: Vec<u8>,
        fed: usize,
        offset: u64,
        inner_offset: u64,
    },
    /// Framed here: the `mcap` reader's arithmetic overflows on an inner length larger than the
    /// chunk (a debug-build panic), so uncompressed chunks do not go through it.
    Plain {
        records: Vec<u8>,
        at: usize,
        offset: u64,
    },
}

/// Walks the records of an MCAP file (from its start, or of one section from an offset),
/// flattening chunks. Stops after the first error.
pub struct RecordWalker<R: Read> {
    src: R,
    pos: u64,
    len: u64,
    index: u64,
    phase: Phase,
    chunk: Option<ChunkCursor>,
    seen_header: bool,
    compressions: BTreeMap<String, u64>,
    /// CRC of the data section so far (from the leading magic), while in it and read from
    /// the start of the file.
    data_crc: Option<crc32fast::Hasher>,
    /// CRC of the summary so far (from the record after the Data End), once there.
    summary_crc: Option<crc32fast::Hasher>,
}

impl<R: Read> RecordWalker<R> {
    /// A walker over a whole file of `len` bytes, `src` positioned at its start.
    pub fn new(src: R, len: u64) -> Self {
        RecordWalker {
            src,
            pos: 0,
            len,
            index: 0,
            phase: Phase::Magic,
            chunk: None,
            seen_header: false,
            compressions: BTreeMap::new(),
            data_crc: Some(crc32fast::Hasher::new()),
            summary_crc: None,
        }
    }

    /// A walker over the records from byte `start` (where `src` is positioned) to the footer.
    /// When `start` is the footer's `summary_start`, the summary CRC is checked; the data
    /// section's is not (its bytes are not read).
    pub fn at(src: R, len: u64, start: u64) -> Self {
        RecordWalker {
            src,
            pos: start,
            len,
            index: 0,
            phase: Phase::Records,
            chunk: None,
            seen_header: true,
            compressions: BTreeMap::new(),
            data_crc: None,
            summary_crc: Some(crc32fast::Hasher::new()),
        }
    }

    /// Feeds bytes of the file to the CRC of the section they belong to.
    fn hash(&mut self, bytes: &[u8]) {
        if let Some(h) = self.data_crc.as_mut().or(self.summary_crc.as_mut()) {
            h.update(bytes);
        }
    }

    /// How many chunks of each compression (`""` = none) were read so far.
    pub fn chunk_compressions(&self) -> &BTreeMap<String, u64> {
        &self.compressions
    }

    /// Bytes of the file read so far.
    pub fn position(&self) -> u64 {
        self.pos
    }

    fn read_exact(&mut self, buf: &mut [u8], what: &str) -> Result<(), LogError> {
        let at = self.pos;
        self.src.read_exact(buf).map_err(|e| {
            if e.kind() == std::io::ErrorKind::UnexpectedEof {
                LogError::Truncated {
                    offset: at,
                    what: what.into(),
                }
            } else {
                LogError::Io {
                    path: format!("byte {at}"),
                    message: e.to_string(),
                }
            }
        })?;
        self.pos += buf.len() as u64;
        Ok(())
    }

    fn next_top(&mut self) -> Result<Option<RawRecord>, LogError> {
        loop {
            match self.phase {
                Phase::Done => return Ok(None),
                Phase::Magic => {
                    if self.len == 0 {
                        return Err(LogError::Empty);
                    }
                    if self.len < 8 {
                        return Err(LogError::Truncated {
                            offset: 0,
                            what: "the magic".into(),
                        });
                    }
                    let mut m = [0u8; 8];
                    self.read_exact(&mut m, "the magic")?;
                    if m != mcap::MAGIC {
                        return Err(LogError::BadMagic { offset: 0 });
                    }
                    self.hash(&m);
                    self.phase = Phase::Records;
                }
                Phase::EndMagic => {
                    let left = self.len - self.pos;
                    if left < 8 {
                        return Err(LogError::Truncated {
                            offset: self.pos,
                            what: "the end magic".into(),
                        });
                    }
                    let mut m = [0u8; 8];
                    self.read_exact(&mut m, "the end magic")?;
                    if m != mcap::MAGIC {
                        return Err(LogError::BadMagic {
                            offset: self.pos - 8,
                        });
                    }
                    if left > 8 {
                        return Err(LogError::BadStructure {
                            offset: self.pos,
                            reason: format!("{} bytes after the end magic", left - 8),
                        });
                    }
                    self.phase = Phase::Done;
                    return Ok(None);
                }
                Phase::Records => {
                    let offset = self.pos;
                    let left = self.len - self.pos;
                    if left == 0 {
                        return Err(LogError::Truncated {
                            offset,
                            what: "the data or summary section (no footer)".into(),
                        });
                    }
                    if left < OPCODE_LEN {
                        return Err(LogError::Truncated {
                            offset,
                            what: "a record header".into(),
                        });
                    }
                    let mut h = [0u8; 9];
                    self.read_exact(&mut h, "a record header")?;
                    let opcode = h[0];
                    let length = u64::from_le_bytes(h[1..].try_into().expect("8 bytes"));
                    let index = self.index;
                    self.index += 1;
                    let available = left - OPCODE_LEN;
                    if length > available {
                        return Err(LogError::RecordTooLong {
                            offset,
                            record: index,
                            opcode,
                            length,
                            available,
                            chunk: None,
                        });
                    }
                    if length > MAX_RECORD_BYTES {
                        return Err(LogError::TooLarge {
                            offset,
                            size: length,
                            limit: MAX_RECORD_BYTES,
                        });
                    }
                    if !self.seen_header && opcode != op::HEADER {
                        return Err(LogError::BadStructure {
                            offset,
                            reason: format!(
                                "the first record must be a Header (opcode 0x01), not {opcode:#04x}"
                            ),
                        });
                    }
                    if self.seen_header && opcode == op::HEADER {
                        return Err(LogError::BadStructure {
                            offset,
                            reason: "a second Header record".into(),
                        });
                    }
                    self.seen_header = true;
                    let mut body = alloc_bytes(length, "a record body")?;
                    self.read_exact(&mut body, "a record body")?;
                    self.check_crcs(opcode, offset, &h, &body)?;
                    let rec = RawRecord {
                        opcode,
                        body,
                        offset,
                        index,
                        chunk: None,
                    };
                    if opcode == op::FOOTER {
                        self.phase = Phase::EndMagic;
                    }
                    return Ok(Some(rec));
                }
            }
        }
    }

    /// Feeds a top-level record to the section CRCs and checks them at the Data End and the
    /// Footer (a stored 0 means "not computed").
    fn check_crcs(
        &mut self,
        opcode: u8,
        offset: u64,
        head: &[u8; 9],
        body: &[u8],
    ) -> Result<(), LogError> {
        let stored_at = |at: usize| {
            body.get(at..at + 4)
                .map(|b| u32::from_le_bytes(b.try_into().expect("4 bytes")))
        };
        match opcode {
            op::DATA_END => {
                // The data section: from the leading magic to the Data End record, excluded.
                let computed = self.data_crc.take().map(crc32fast::Hasher::finalize);
                self.summary_crc = Some(crc32fast::Hasher::new());
                if let (Some(computed), Some(stored)) = (computed, stored_at(0)) {
                    if stored != 0 && stored != computed {
                        return Err(LogError::BadCrc {
                            record: "DataEnd",
                            offset,
                            covers: "the data section",
                            stored,
                            computed,
                        });
                    }
                }
            }
            op::FOOTER => {
                // The summary: from the record after the Data End through the Footer's
                // summary_offset_start field.
                if let (Some(mut h), Some(stored)) = (self.summary_crc.take(), stored_at(16)) {
                    h.update(head);
                    h.update(&body[..16]);
                    let computed = h.finalize();
                    if stored != 0 && stored != computed {
                        return Err(LogError::BadCrc {
                            record: "Footer",
                            offset,
                            covers: "the summary section",
                            stored,
                            computed,
                        });
                    }
                }
            }
            _ => {
                self.hash(head);
                self.hash(body);
            }
        }
        Ok(())
    }

    fn start_chunk(&mut self, rec: RawRecord) -> Result<(), LogError> {
        let parsed = rec.parse()?;
        let mcap::records::Record::Chunk { header, data } = parsed else {
            return Err(rec.bad("not a chunk"));
        };
        if header.uncompressed_size > MAX_CHUNK_BYTES {
            return Err(LogError::TooLarge {
                offset: rec.offset,
                size: header.uncompressed_size,
                limit: MAX_CHUNK_BYTES,
            });
        }
        match header.compression.as_str() {
            "" | "zstd" | "lz4" => {}
            other => return Err(rec.bad(format!("unsupported chunk compression {other:?}"))),
        }
        *self
            .compressions
            .entry(header.compression.clone())
            .or_insert(0) += 1;
        if header.compression.is_empty() {
            if data.len() as u64 != header.uncompressed_size {
                return Err(rec.bad(format!(
                    "uncompressed chunk holds {} bytes but declares {}",
                    data.len(),
                    header.uncompressed_size
                )));
            }
            if header.uncompressed_crc != 0 {
                let calculated = crc32fast::hash(&data);
                if calculated != header.uncompressed_crc {
                    return Err(LogError::BadCrc {
                        record: "Chunk",
                        offset: rec.offset,
                        covers: "the chunk's records",
                        stored: header.uncompressed_crc,
                        computed: calculated,
                    });
                }
            }
            let records = data.into_owned();
            self.chunk = Some(ChunkCursor::Plain {
                records,
                at: 0,
                offset: rec.offset,
            });
            return Ok(());
        }
        let compressed = data.len() as u64;
        if header.uncompressed_size > MIN_CHUNK_RATIO_FLOOR_BYTES
            && header.uncompressed_size / MAX_CHUNK_RATIO > compressed
        {
            return Err(rec.bad(format!(
                "chunk declares {} bytes uncompressed from {compressed} compressed: more than \
                 {MAX_CHUNK_RATIO}:1, no real chunk",
                header.uncompressed_size
            )));
        }
        // The decompressor allocates the declared size inside the `mcap` crate (infallibly):
        // probe for it here so that a size the machine cannot give is an error, not an abort.
        drop(alloc_probe(
            header.uncompressed_size,
            "a decompressed chunk",
        )?);
        let mut bytes = Vec::new();
        bytes
            .try_reserve_exact(rec.body.len() + 9)
            .map_err(|_| LogError::OutOfMemory {
                what: "a chunk".into(),
                bytes: rec.body.len() as u64 + 9,
            })?;
        bytes.push(op::CHUNK);
        bytes.extend_from_slice(&(rec.body.len() as u64).to_le_bytes());
        bytes.extend_from_slice(&rec.body);
        let reader = LinearReader::new_with_options(
            LinearReaderOptions::default()
                .with_skip_start_magic(true)
                .with_skip_end_magic(true)
                .with_validate_chunk_crcs(true)
                // The whole chunk is checked before its first record is handed out: a
                // corrupt message is a CRC error, not a wrong sample or a decoding error.
                .with_prevalidate_chunk_crcs(true)
                .with_record_length_limit(MAX_RECORD_BYTES as usize),
        );
        self.chunk = Some(ChunkCursor::Compressed {
            reader: Box::new(reader),
            bytes,
            fed: 0,
            offset: rec.offset,
            inner_offset: 0,
        });
        Ok(())
    }

    fn next_in_chunk(&mut self) -> Result<Option<RawRecord>, LogError> {
        let Self { chunk, index, .. } = self;
        let rec = match chunk.as_mut() {
            None => return Ok(None),
            Some(ChunkCursor::Plain {
                records,
                at,
                offset,
            }) => {
                let left = (records.len() - *at) as u64;
                if left == 0 {
                    *chunk = None;
                    return Ok(None);
                }
                let rec_at = *at as u64;
                let record = *index;
                *index += 1;
                if left < OPCODE_LEN {
                    return Err(LogError::Truncated {
                        offset: *offset,
                        what: format!("a record header at byte {rec_at} of the chunk"),
                    });
                }
                let opcode = records[*at];
                let length = u64::from_le_bytes(records[*at + 1..*at + 9].try_into().expect("8"));
                if length > left - OPCODE_LEN {
                    return Err(LogError::RecordTooLong {
                        offset: rec_at,
                        record,
                        opcode,
                        length,
                        available: left - OPCODE_LEN,
                        chunk: Some(*offset),
                    });
                }
                let start = *at + 9;
                *at = start + length as usize;
                RawRecord {
                    opcode,
                    body: records[start..*at].to_vec(),
                    offset: rec_at,
                    index: record,
                    chunk: Some(*offset),
                }
            }
            Some(ChunkCursor::Compressed {
                reader,
                bytes,
                fed,
                offset,
                inner_offset,
            }) => loop {
                match reader.next_event() {
                    None => {
                        *chunk = None;
                        return Ok(None);
                    }
                    Some(Err(mcap::McapError::BadChunkCrc { saved, calculated })) => {
                        return Err(LogError::BadCrc {
                            record: "Chunk",
                            offset: *offset,
                            covers: "the chunk's decompressed records",
                            stored: saved,
                            computed: calculated,
                        })
                    }
                    Some(Err(e)) => {
                        return Err(LogError::BadRecord {
                            offset: *offset,
                            record: *index,
                            opcode: op::CHUNK,
                            chunk: None,
                            reason: format!(
                                "chunk contents at decompressed byte {inner_offset}: {e}"
                            ),
                        })
                    }
                    Some(Ok(LinearReadEvent::ReadRequest(n))) => {
                        let k = n.min(bytes.len() - *fed);
                        reader.insert(k).copy_from_slice(&bytes[*fed..*fed + k]);
                        reader.notify_read(k);
                        *fed += k;
                    }
                    Some(Ok(LinearReadEvent::Record { data, opcode })) => {
                        let rec = RawRecord {
                            opcode,
                            body: data.to_vec(),
                            offset: *inner_offset,
                            index: *index,
                            chunk: Some(*offset),
                        };
                        *inner_offset += OPCODE_LEN + data.len() as u64;
                        *index += 1;
                        break rec;
                    }
                }
            },
        };
        if !matches!(rec.opcode, op::SCHEMA | op::CHANNEL | op::MESSAGE) {
            return Err(rec.bad("only Schema, Channel and Message records may be in a chunk"));
        }
        Ok(Some(rec))
    }

    fn next_record(&mut self) -> Result<Option<RawRecord>, LogError> {
        loop {
            if self.chunk.is_some() {
                if let Some(r) = self.next_in_chunk()? {
                    return Ok(Some(r));
                }
                continue;
            }
            match self.next_top()? {
                Some(r) if r.opcode == op::CHUNK => self.start_chunk(r)?,
                other => return Ok(other),
            }
        }
    }
}

impl<R: Read> Iterator for RecordWalker<R> {
    type Item = Result<RawRecord, LogError>;

    fn next(&mut self) -> Option<Self::Item> {
        match self.next_record() {
            Ok(Some(r)) => Some(Ok(r)),
            Ok(None) => {
                self.phase = Phase::Done;
                None
            }
            Err(e) => {
                self.phase = Phase::Done;
                self.chunk = None;
                Some(Err(e))
            }
        }
    }
}

#[derive(Clone, Copy)]
enum Field {
    U8,
    U16,
    U32,
    U64,
    /// u32 length + UTF-8 bytes.
    Str,
    /// u32 length + bytes.
    Bytes32,
    /// u64 length + bytes.
    Bytes64,
    /// u32 byte length + (string, string) pairs.
    StrMap,
    /// u32 byte length + entries of this many bytes: the length must be a whole number of
    /// entries, or the `mcap` crate's map reader, which reads entries while it is short of the
    /// length, runs past the map into the next field (a string length read from inside an
    /// entry: the read_mcap fuzzer's 4 GiB allocation).
    FixedMap(u64),
}

/// Checks that every length inside a record body fits in the body. Unknown and private
/// opcodes pass (they are skipped by the readers).
pub fn check_layout(opcode: u8, body: &[u8]) -> Result<(), String> {
    use Field::*;
    let fields: &[(Field, &str)] = match opcode {
        op::HEADER => &[(Str, "profile"), (Str, "library")],
        op::FOOTER => &[
            (U64, "summary_start"),
            (U64, "summary_offset_start"),
            (U32, "crc"),
        ],
        op::SCHEMA => &[
            (U16, "id"),
            (Str, "name"),
            (Str, "encoding"),
            (Bytes32, "data"),
        ],
        op::CHANNEL => &[
            (U16, "id"),
            (U16, "schema_id"),
            (Str, "topic"),
            (Str, "message_encoding"),
            (StrMap, "metadata"),
        ],
        op::MESSAGE => &[
            (U16, "channel_id"),
            (U32, "sequence"),
            (U64, "log_time"),
            (U64, "publish_time"),
        ],
        op::CHUNK => &[
            (U64, "message_start_time"),
            (U64, "message_end_time"),
            (U64, "uncompressed_size"),
            (U32, "uncompressed_crc"),
            (Str, "compression"),
            (Bytes64, "records"),
        ],
        op::MESSAGE_INDEX => &[(U16, "channel_id"), (FixedMap(16), "records")],
        op::CHUNK_INDEX => &[
            (U64, "message_start_time"),
            (U64, "message_end_time"),
            (U64, "chunk_start_offset"),
            (U64, "chunk_length"),
            (FixedMap(10), "message_index_offsets"),
            (U64, "message_index_length"),
            (Str, "compression"),
            (U64, "compressed_size"),
            (U64, "uncompressed_size"),
        ],
        op::ATTACHMENT => &[
            (U64, "log_time"),
            (U64, "create_time"),
            (Str, "name"),
            (Str, "media_type"),
            (Bytes64, "data"),
            (U32, "crc"),
        ],
        op::ATTACHMENT_INDEX => &[
            (U64, "offset"),
            (U64, "length"),
            (U64, "log_time"),
            (U64, "create_time"),
            (U64, "data_size"),
            (Str, "name"),
            (Str, "media_type"),
        ],
        op::STATISTICS => &[
            (U64, "message_count"),
            (U16, "schema_count"),
            (U32, "channel_count"),
            (U32, "attachment_count"),
            (U32, "metadata_count"),
            (U32, "chunk_count"),
            (U64, "message_start_time"),
            (U64, "message_end_time"),
            (FixedMap(10), "channel_message_counts"),
        ],
        op::METADATA => &[(Str, "name"), (StrMap, "metadata")],
        op::METADATA_INDEX => &[(U64, "offset"), (U64, "length"), (Str, "name")],
        op::SUMMARY_OFFSET => &[
            (U8, "group_opcode"),
            (U64, "group_start"),
            (U64, "group_length"),
        ],
        op::DATA_END => &[(U32, "data_section_crc")],
        _ => &[],
    };
    let mut at = 0usize;
    let take = |at: &mut usize, n: u64, name: &str| -> Result<(), String> {
        let left = (body.len() - *at) as u64;
        if n > left {
            return Err(format!(
                "field {name} at body byte {} needs {n} bytes, {left} left",
                *at
            ));
        }
        *at += n as usize;
        Ok(())
    };
    let len32 = |at: usize| u32::from_le_bytes(body[at..at + 4].try_into().expect("4")) as u64;
    for &(f, name) in fields {
        match f {
            U8 => take(&mut at, 1, name)?,
            U16 => take(&mut at, 2, name)?,
            U32 => take(&mut at, 4, name)?,
            U64 => take(&mut at, 8, name)?,
            Str | Bytes32 => {
                take(&mut at, 4, name)?;
                let n = len32(at - 4);
                take(&mut at, n, name)?;
            }
            FixedMap(entry) => {
                take(&mut at, 4, name)?;
                let n = len32(at - 4);
                if n % entry != 0 {
                    return Err(format!(
                        "map {name} declares {n} bytes, not a whole number of its {entry}-byte \
                         entries"
                    ));
                }
                take(&mut at, n, name)?;
            }
            Bytes64 => {
                take(&mut at, 8, name)?;
                let n = u64::from_le_bytes(body[at - 8..at].try_into().expect("8"));
                take(&mut at, n, name)?;
            }
            StrMap => {
                take(&mut at, 4, name)?;
                let n = len32(at - 4);
                let start = at;
                take(&mut at, n, name)?;
                let mut p = start;
                while p < at {
                    for _ in 0..2 {
                        if at - p < 4 {
                            return Err(format!("map {name} ends inside an entry"));
                        }
                        let s = len32(p);
                        p += 4;
                        if s > (at - p) as u64 {
                            return Err(format!(
                                "a string in map {name} declares {s} bytes, {} left in the map",
                                at - p
                            ));
                        }
                        p += s as usize;
                    }
                }
            }
        }
    }
    Ok(())
}
