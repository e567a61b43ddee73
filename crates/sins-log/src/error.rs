//! The error type of session logs: every variant says what is wrong and where (byte offset,
//! record index, message index, topic or line).

use std::fmt;

/// What went wrong reading or writing a session log or a PSINS file.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum LogError {
    /// The file could not be opened, read or written.
    Io {
        /// The path (or `"<memory>"`).
        path: String,
        /// The operating system's message.
        message: String,
    },
    /// The file is empty (0 bytes).
    Empty,
    /// The file does not start (or end) with the MCAP magic bytes.
    BadMagic {
        /// Byte offset of the bytes that should be the magic.
        offset: u64,
    },
    /// The file ends inside a record or before the footer: a truncated or unfinished file.
    Truncated {
        /// Byte offset where the incomplete part starts.
        offset: u64,
        /// What was being read there.
        what: String,
    },
    /// A record declares a length larger than what is left of the file (or of its chunk).
    RecordTooLong {
        /// Byte offset of the record (in the file, or in the decompressed chunk if `chunk` is set).
        offset: u64,
        /// Index of the record in the file (0 = the header), counting chunk records separately.
        record: u64,
        /// The record's opcode.
        opcode: u8,
        /// The declared length \[bytes\].
        length: u64,
        /// The bytes actually available.
        available: u64,
        /// Byte offset of the enclosing chunk record, when the record is inside a chunk.
        chunk: Option<u64>,
    },
    /// A record (or decompressed chunk) is larger than the reader's memory limit.
    TooLarge {
        /// Byte offset of the record.
        offset: u64,
        /// Its declared size \[bytes\].
        size: u64,
        /// The limit \[bytes\].
        limit: u64,
    },
    /// A record's body is malformed (a field runs past its end, bad UTF-8, bad CRC, ...).
    BadRecord {
        /// Byte offset of the record (file offset, or offset inside the decompressed chunk).
        offset: u64,
        /// Index of the record.
        record: u64,
        /// The record's opcode.
        opcode: u8,
        /// Byte offset of the enclosing chunk record, when inside a chunk.
        chunk: Option<u64>,
        /// What is wrong.
        reason: String,
    },
    /// The records are not in an order the MCAP specification allows.
    BadStructure {
        /// Byte offset of the offending record.
        offset: u64,
        /// What is wrong.
        reason: String,
    },
    /// No channel carries IMU data, or several do and none was named.
    NoImuTopic {
        /// Why no topic could be chosen (with the candidate topics).
        reason: String,
    },
    /// The named topic is missing or does not carry a supported IMU schema.
    WrongSchema {
        /// The topic.
        topic: String,
        /// Its schema name and encoding, or `"missing"`.
        found: String,
    },
    /// The file has no channel on this topic with the schema the reader needs.
    NoChannel {
        /// The topic.
        topic: String,
        /// The schema the reader needs.
        schema: &'static str,
        /// The topics the file has.
        found: Vec<String>,
    },
    /// A message could not be decoded with its schema.
    BadMessage {
        /// The topic.
        topic: String,
        /// Index of the message on that topic (0-based).
        message: u64,
        /// What is wrong.
        reason: String,
    },
    /// IMU timestamps do not strictly increase.
    TimeNotIncreasing {
        /// The topic.
        topic: String,
        /// Index of the offending message on that topic (0-based).
        message: u64,
        /// The previous message's time \[s\].
        previous_s: f64,
        /// This message's time \[s\].
        t_s: f64,
    },
    /// An interval between IMU stamps is longer than the nominal sample period allows: samples
    /// are missing (a time gap). It is not folded into one long increment, which would move
    /// the result without a word. The nominal period is the median of the first intervals;
    /// the tolerance is [`INTERVAL_TOLERANCE`](crate::INTERVAL_TOLERANCE).
    TimeGap {
        /// The topic (`"<psins>"` for a PSINS file).
        topic: String,
        /// Index of the sample (= message on the topic, 0-based) that ends the gap.
        index: u64,
        /// Its time \[s\].
        t_s: f64,
        /// The interval since the previous sample \[s\].
        dt_s: f64,
        /// The nominal (median) sample period \[s\].
        nominal_dt_s: f64,
    },
    /// An interval between IMU stamps is shorter than the nominal sample period allows: the
    /// sample rate changed (or stamps are jammed together).
    RateChange {
        /// The topic.
        topic: String,
        /// Index of the sample (= message on the topic, 0-based).
        index: u64,
        /// Its time \[s\].
        t_s: f64,
        /// The interval since the previous sample \[s\].
        dt_s: f64,
        /// The nominal (median) sample period \[s\].
        nominal_dt_s: f64,
    },
    /// A number (a PSINS header field, a sample time) is outside the range the logs can hold
    /// or the physics allows.
    OutOfRange {
        /// What the number is, with its unit (`"latitude [deg]"`, `"t_s [s] of sample 3"`).
        field: String,
        /// Its value.
        value: f64,
        /// The smallest allowed value.
        min: f64,
        /// The largest allowed value.
        max: f64,
        /// 1-based line of a text file, when it comes from one.
        line: Option<usize>,
    },
    /// A line of a text file is longer than the reader's limit
    /// ([`psins::MAX_LINE_BYTES`](crate::psins::MAX_LINE_BYTES)): it is rejected before it is
    /// read whole, so memory stays bounded.
    LineTooLong {
        /// 1-based line number.
        line: usize,
        /// The limit \[bytes\].
        limit: usize,
    },
    /// A line of a text file (PSINS) could not be parsed.
    BadLine {
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// A CRC stored in the file does not match the bytes it covers: the file is corrupt (a
    /// flipped bit, a bad copy). Checked for every CRC the MCAP format has — the data section's
    /// (Data End record), the summary's (Footer), each chunk's and each attachment's — when it
    /// is nonzero (zero means "not computed" in the specification).
    BadCrc {
        /// The record holding the CRC: `"DataEnd"`, `"Footer"`, `"Chunk"` or `"Attachment"`.
        record: &'static str,
        /// Byte offset of that record in the file.
        offset: u64,
        /// What the CRC covers (`"the data section"`, …).
        covers: &'static str,
        /// The CRC stored in the file.
        stored: u32,
        /// The CRC of the bytes as read.
        computed: u32,
    },
    /// The input asks for more memory than the machine gives (a fallible allocation failed,
    /// or a size read from the input exceeds what can be addressed): refused with this error
    /// rather than an abort.
    OutOfMemory {
        /// What was being allocated.
        what: String,
        /// The bytes asked for.
        bytes: u64,
    },
    /// The input is none of the formats the record reader accepts.
    UnknownFormat {
        /// The path.
        path: String,
        /// What the reader found instead.
        found: String,
    },
    /// A rosbag2 folder whose storage is not MCAP (`.db3`, sqlite3): not read.
    UnsupportedStorage {
        /// The folder.
        path: String,
        /// The storage identifier or the file that shows it (`sqlite3`, `rosbag2_0.db3`).
        storage: String,
    },
    /// A time stamp of a text record (a CSV time column) does not follow the previous row's.
    TimeBackwards {
        /// 1-based line of the row.
        line: usize,
        /// The previous row's time \[s\].
        previous_s: f64,
        /// This row's time \[s\].
        t_s: f64,
    },
    /// The options of a reader are not usable (a unit that does not parse, a rate out of
    /// range, a time column and a rate both given).
    BadOption {
        /// The option (`"accel unit"`, `"rate [Hz]"`, …).
        option: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// An error in one file of a recording (a rosbag2 folder's `.mcap`, its `metadata.yaml`,
    /// or the file [`read_record`](crate::read_record) was given): the error with its path.
    InFile {
        /// The file.
        path: String,
        /// What went wrong in it.
        error: Box<LogError>,
    },
    /// The writer was given something it cannot store.
    Write {
        /// What is wrong.
        reason: String,
    },
}

impl fmt::Display for LogError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let chunk_note = |c: &Option<u64>| match c {
            Some(c) => format!(" inside the chunk at byte {c}"),
            None => String::new(),
        };
        match self {
            LogError::Io { path, message } => write!(f, "{path}: {message}"),
            LogError::Empty => write!(f, "the file is empty"),
            LogError::BadMagic { offset } => {
                write!(f, "not an MCAP file: no MCAP magic bytes at byte {offset}")
            }
            LogError::Truncated { offset, what } => {
                write!(f, "truncated file: it ends inside {what} starting at byte {offset}")
            }
            LogError::RecordTooLong { offset, record, opcode, length, available, chunk } => write!(
                f,
                "record {record} (opcode {opcode:#04x}) at byte {offset}{} declares {length} bytes \
                 but only {available} are left",
                chunk_note(chunk)
            ),
            LogError::TooLarge { offset, size, limit } => write!(
                f,
                "record at byte {offset} needs {size} bytes, more than the reader's limit of {limit}"
            ),
            LogError::BadRecord { offset, record, opcode, chunk, reason } => write!(
                f,
                "record {record} (opcode {opcode:#04x}) at byte {offset}{}: {reason}",
                chunk_note(chunk)
            ),
            LogError::BadStructure { offset, reason } => write!(f, "at byte {offset}: {reason}"),
            LogError::NoImuTopic { reason } => write!(f, "no IMU topic: {reason}"),
            LogError::WrongSchema { topic, found } => write!(
                f,
                "topic {topic:?} does not carry sensor_msgs/msg/Imu or sins_msgs/msg/ImuIncrement \
                 (found {found})"
            ),
            LogError::NoChannel { topic, schema, found } => write!(
                f,
                "no channel {topic:?} carrying {schema} in CDR (the file has {found:?})"
            ),
            LogError::BadMessage { topic, message, reason } => {
                write!(f, "message {message} on {topic:?}: {reason}")
            }
            LogError::TimeNotIncreasing { topic, message, previous_s, t_s } => write!(
                f,
                "message {message} on {topic:?}: time {} s does not follow the previous \
                 message's {} s (timestamps must increase)",
                num(*t_s),
                num(*previous_s)
            ),
            LogError::TimeGap { topic, index, t_s, dt_s, nominal_dt_s } => write!(
                f,
                "sample {index} on {topic:?} at {} s: a time gap of {} s after the \
                 previous sample, the nominal sample period being {} s (samples are \
                 missing; split the recording at the gap)",
                num(*t_s),
                num(*dt_s),
                num(*nominal_dt_s)
            ),
            LogError::RateChange { topic, index, t_s, dt_s, nominal_dt_s } => write!(
                f,
                "sample {index} on {topic:?} at {} s: an interval of {} s, much shorter \
                 than the nominal sample period {} s (the sample rate changed)",
                num(*t_s),
                num(*dt_s),
                num(*nominal_dt_s)
            ),
            LogError::OutOfRange { field, value, min, max, line } => {
                if let Some(l) = line {
                    write!(f, "line {l}: ")?;
                }
                write!(
                    f,
                    "{field} = {} is outside [{}, {}]",
                    num(*value),
                    num(*min),
                    num(*max)
                )
            }
            LogError::LineTooLong { line, limit } => {
                write!(f, "line {line}: longer than the limit of {limit} bytes")
            }
            LogError::BadLine { line, reason } => write!(f, "line {line}: {reason}"),
            LogError::BadCrc { record, offset, covers, stored, computed } => write!(
                f,
                "corrupt file: the {record} record at byte {offset} stores the CRC {stored:08x} \
                 of {covers}, but those bytes give {computed:08x}"
            ),
            LogError::OutOfMemory { what, bytes } => write!(
                f,
                "cannot allocate {bytes} bytes for {what}: more than the memory available"
            ),
            LogError::UnknownFormat { path, found } => write!(
                f,
                "{path}: not a record this reader accepts ({found}); accepted: an MCAP file \
                 (ROS 2 / Foxglove, magic 0x89 MCAP0), a rosbag2 folder (metadata.yaml with \
                 .mcap storage), a PSINS .imu text record, a CSV file with a header row"
            ),
            LogError::UnsupportedStorage { path, storage } => write!(
                f,
                "{path}: a rosbag2 folder with {storage} storage, which is not read; convert it \
                 to MCAP first (`ros2 bag convert -i {path} -o out.yaml`, out.yaml holding \
                 `output_bags: [{{uri: converted, storage_id: mcap}}]`) and read the new folder"
            ),
            LogError::TimeBackwards { line, previous_s, t_s } => write!(
                f,
                "line {line}: time {} s does not follow the previous row's {} s (time stamps \
                 must increase)",
                num(*t_s),
                num(*previous_s)
            ),
            LogError::BadOption { option, reason } => write!(f, "{option}: {reason}"),
            LogError::InFile { path, error } => match **error {
                // An I/O error names its path already.
                LogError::Io { .. } | LogError::UnknownFormat { .. } => write!(f, "{error}"),
                _ => write!(f, "{path}: {error}"),
            },
            LogError::Write { reason } => write!(f, "cannot write the log: {reason}"),
        }
    }
}

/// A number as people read it: plain decimals in a usual range, else exponent notation
/// (Rust's `{}` would print 1e-300 with 300 zeros).
pub(crate) fn num(x: f64) -> String {
    if x == 0.0 || (1e-4..1e16).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

impl std::error::Error for LogError {}

/// Longest excerpt of the input an error message echoes \[characters\].
pub(crate) const EXCERPT_CHARS: usize = 60;

/// `text` as an error message quotes it: at most [`EXCERPT_CHARS`] characters, with the
/// length of what was cut (a 400-KB line is not echoed whole).
pub(crate) fn excerpt(text: &str) -> String {
    let n = text.chars().count();
    if n <= EXCERPT_CHARS {
        format!("{text:?}")
    } else {
        let head: String = text.chars().take(EXCERPT_CHARS).collect();
        format!("{head:?}… ({n} characters)")
    }
}

/// Appends `x` to `v`, growing it fallibly: [`LogError::OutOfMemory`] naming `what` when the
/// machine refuses (a record of more samples than the memory holds must not abort).
pub(crate) fn try_push<T>(v: &mut Vec<T>, x: T, what: &str) -> Result<(), LogError> {
    if v.len() == v.capacity() {
        // `try_reserve` grows geometrically, as `push` does.
        v.try_reserve(1).map_err(|_| LogError::OutOfMemory {
            what: what.into(),
            bytes: (v.capacity().max(4) as u64).saturating_mul(2 * std::mem::size_of::<T>() as u64),
        })?;
    }
    v.push(x);
    Ok(())
}

impl LogError {
    /// The error itself, without the file it happened in ([`LogError::InFile`] unwrapped).
    pub fn cause(&self) -> &LogError {
        match self {
            LogError::InFile { error, .. } => error.cause(),
            e => e,
        }
    }

    /// This error as one in file `path` (an error already naming its file is kept).
    pub fn in_file(self, path: &std::path::Path) -> LogError {
        match self {
            e @ LogError::InFile { .. } => e,
            e => LogError::InFile {
                path: path.display().to_string(),
                error: Box::new(e),
            },
        }
    }

    pub(crate) fn io(path: &std::path::Path, e: &std::io::Error) -> Self {
        LogError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        }
    }

    pub(crate) fn write(e: impl fmt::Display) -> Self {
        LogError::Write {
            reason: e.to_string(),
        }
    }
}
