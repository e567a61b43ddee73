//! A session log copied whole with results added: what `sins calibrate -o` writes.
//!
//! Every record of the data section is carried over as it was — every channel and its schema
//! (the IMU and rig channels and any other topic: an operator's notes, a camera, a GPS),
//! every message with its original header, every metadata record (foreign ones too) and every
//! attachment (a calibration certificate) — and the new results are added as attachments
//! `results/<name>.json`, replacing an older result of the same name. The summary is written
//! anew. The copy streams (memory is bounded by the largest record, not the file) and every
//! CRC of the input is checked on the way, so a corrupted input is refused rather than
//! carried over. The output goes through [`crate::output`]: it is renamed into place only when
//! complete, and an output that is the input is refused.
//!
//! # Examples
//!
//! ```
//! use sins_core::sample::ImuSample;
//! use sins_log::annotate::{copy_with_results, ResultAttachment};
//! use sins_log::{info, SessionWriter};
//! use nalgebra::Vector3;
//!
//! let dir = std::env::temp_dir();
//! let input = dir.join(format!("sins-annotate-doc-in-{}.mcap", std::process::id()));
//! let output = dir.join(format!("sins-annotate-doc-out-{}.mcap", std::process::id()));
//! let mut w = SessionWriter::create(&input)?;
//! for k in 1..=10 {
//!     w.write_sample(&ImuSample {
//!         t_s: 0.01 * k as f64,
//!         dt_s: 0.01,
//!         dtheta_rad: Vector3::zeros(),
//!         dv_m_s: Vector3::new(0.0, 0.0, 0.098),
//!     })?;
//! }
//! w.finish()?;
//! let result = ResultAttachment::json("calibration", &serde_json::json!({"ok": true}))?;
//! copy_with_results(&input, &output, &[result])?;
//! let i = info(&output)?;
//! assert_eq!(i.attachments[0].name, "results/calibration.json");
//! assert_eq!(i.channels.len(), 2);
//! std::fs::remove_file(&input)?;
//! std::fs::remove_file(&output)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::collections::BTreeSet;
use std::fs::File;
use std::io::{BufReader, BufWriter, Read, Write};
use std::path::Path;

use mcap::records::Record;
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use serde::Serialize;

use crate::error::LogError;
use crate::output::{check_not_input, TempOutput};
use crate::{MAX_CHUNK_BYTES, MAX_RECORD_BYTES};

/// A result to attach: its name (`results/<name>.json` in the log) and its JSON text.
#[derive(Debug, Clone, PartialEq)]
pub struct ResultAttachment {
    /// The result's name, without `results/` and `.json`.
    pub name: String,
    /// The JSON document.
    pub json: Vec<u8>,
}

impl ResultAttachment {
    /// A result serialised as pretty JSON.
    pub fn json<T: Serialize>(name: &str, value: &T) -> Result<Self, LogError> {
        Ok(ResultAttachment {
            name: name.to_string(),
            json: serde_json::to_vec_pretty(value).map_err(LogError::write)?,
        })
    }

    fn attachment_name(&self) -> String {
        format!("results/{}.json", self.name)
    }
}

/// What [`copy_with_results`] carried over.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CopyCounts {
    /// Channels.
    pub channels: u64,
    /// Messages.
    pub messages: u64,
    /// Metadata records.
    pub metadata: u64,
    /// Attachments of the input kept (not replaced by a new result).
    pub attachments: u64,
}

/// Copies the MCAP log `input` to `output` with `results` attached (see the [module
/// docs](self)). The input's profile is kept; chunks are written zstd-compressed.
pub fn copy_with_results(
    input: &Path,
    output: &Path,
    results: &[ResultAttachment],
) -> Result<CopyCounts, LogError> {
    check_not_input(output, &[input])?;
    let src = File::open(input).map_err(|e| LogError::io(input, &e))?;
    let mut src = BufReader::with_capacity(1 << 16, src);
    let mut out = TempOutput::create(output)?;
    let sink = out
        .file()
        .try_clone()
        .map_err(|e| LogError::io(output, &e))?;
    let replaced: BTreeSet<String> = results.iter().map(|r| r.attachment_name()).collect();

    let opts = LinearReaderOptions::default()
        .with_validate_chunk_crcs(true)
        .with_validate_data_section_crc(true)
        .with_validate_summary_section_crc(true)
        .with_record_length_limit(MAX_RECORD_BYTES.max(MAX_CHUNK_BYTES) as usize);
    let mut reader = LinearReader::new_with_options(opts);
    let in_err = |e: mcap::McapError| LogError::Io {
        path: input.display().to_string(),
        message: format!("not a readable MCAP log: {e}"),
    };
    let mut w: Option<mcap::Writer<BufWriter<File>>> = None;
    let mut sink = Some(BufWriter::with_capacity(1 << 16, sink));
    let mut counts = CopyCounts::default();
    let mut schemas = BTreeSet::new();
    let mut channels = BTreeSet::new();
    // The summary section repeats schemas and channels and holds indexes: regenerated, not
    // copied.
    let mut in_summary = false;
    let mut bytes_read = 0u64;
    // The new attachments' time: the log's last message (deterministic, unlike the clock).
    let mut last_log_time = 0u64;
    while let Some(event) = reader.next_event() {
        let (opcode, data) = match event.map_err(in_err)? {
            LinearReadEvent::ReadRequest(need) => {
                let n = loop {
                    match src.read(reader.insert(need)) {
                        Ok(n) => break n,
                        Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                        Err(e) => return Err(LogError::io(input, &e)),
                    }
                };
                reader.notify_read(n);
                bytes_read += n as u64;
                continue;
            }
            LinearReadEvent::Record { data, opcode } => (opcode, data),
        };
        let record = mcap::parse_record(opcode, data).map_err(in_err)?;
        if in_summary {
            continue;
        }
        if let Record::Header(h) = &record {
            let sink = sink.take().ok_or_else(|| LogError::BadStructure {
                offset: bytes_read,
                reason: "a second header record".into(),
            })?;
            w = Some(
                mcap::WriteOptions::new()
                    .profile(h.profile.clone())
                    .library(concat!("sins-log/", env!("CARGO_PKG_VERSION")))
                    .compression(Some(mcap::Compression::Zstd))
                    .create(sink)
                    .map_err(LogError::write)?,
            );
            continue;
        }
        let Some(w) = w.as_mut() else {
            return Err(LogError::BadStructure {
                offset: bytes_read,
                reason: "a record before the header".into(),
            });
        };
        match record {
            // Schemas and channels repeat (in every chunk a writer starts): add each once.
            Record::Schema { header, data } if header.id != 0 && schemas.insert(header.id) => {
                w.add_schema_with_id(header.id, &header.name, &header.encoding, &data)
                    .map_err(LogError::write)?;
            }
            Record::Channel(c) if channels.insert(c.id) => {
                w.add_channel_with_id(
                    c.id,
                    c.schema_id,
                    &c.topic,
                    &c.message_encoding,
                    &c.metadata,
                )
                .map_err(LogError::write)?;
                counts.channels += 1;
            }
            Record::Message { header, data } => {
                w.write_to_known_channel(&header, &data)
                    .map_err(LogError::write)?;
                last_log_time = last_log_time.max(header.log_time);
                counts.messages += 1;
            }
            Record::Metadata(m) => {
                w.write_metadata(&m).map_err(LogError::write)?;
                counts.metadata += 1;
            }
            Record::Attachment { header, data, .. } if !replaced.contains(&header.name) => {
                w.attach(&mcap::Attachment {
                    log_time: header.log_time,
                    create_time: header.create_time,
                    name: header.name,
                    media_type: header.media_type,
                    data,
                })
                .map_err(LogError::write)?;
                counts.attachments += 1;
            }
            Record::DataEnd(_) => in_summary = true,
            _ => {}
        }
    }
    let Some(mut w) = w else {
        return Err(LogError::Empty);
    };
    for r in results {
        w.attach(&mcap::Attachment {
            log_time: last_log_time,
            create_time: last_log_time,
            name: r.attachment_name(),
            media_type: "application/json".into(),
            data: std::borrow::Cow::Borrowed(&r.json),
        })
        .map_err(LogError::write)?;
    }
    w.finish().map_err(LogError::write)?;
    w.into_inner()
        .flush()
        .map_err(|e| LogError::io(output, &e))?;
    out.commit()?;
    Ok(counts)
}
