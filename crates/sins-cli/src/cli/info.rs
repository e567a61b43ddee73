//! `sins info`: what an MCAP file holds — channels, message counts, time span, sample rate,
//! metadata, attachments — after reading and checking the whole file. The file is streamed
//! (one record at a time), so memory does not grow with its size; only `--json --samples`
//! holds the samples, to print them. The IMU stream is read leniently, as `sins calibrate`
//! reads it: time gaps are bridged and duplicated messages dropped, both reported; a gap
//! beyond the limits of `sins_lab::gaps` or a short interval is an error. A PSINS or CSV
//! recording (found from the content) gets the same check of every row and a summary of its
//! samples: count, time span, rate, and the PSINS header's site and sensor axes.

use std::error::Error;
use std::path::PathBuf;

use serde_json::{json, Value};

use sins_lab::gaps::{Gap, GapFinder};
use sins_lab::span::{Timing, TimingError};
use sins_log::{info, ImuReader, IrregularityKind, LogInfo, RecordFormat};

use super::calibrate_hand::CsvArgs;
use super::gap_args::GapArgs;

/// Arguments of `sins info`.
#[derive(Debug, Clone, clap::Args)]
pub struct InfoArgs {
    /// The recording: an MCAP file, PSINS text (.imu) or CSV.
    pub file: PathBuf,
    /// The IMU topic to report on (default: the only one).
    #[arg(long)]
    pub topic: Option<String>,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
    /// With --json: include every IMU sample as the project reads it (t_s, dt_s, dtheta_rad,
    /// dv_m_s; floats printed so that they parse back exactly).
    #[arg(long, requires = "json")]
    pub samples: bool,
    /// How a CSV input is read.
    #[command(flatten)]
    pub csv: CsvArgs,
    /// How long a time gap may be.
    #[command(flatten)]
    pub gaps: GapArgs,
}

/// `sins info` of a PSINS or CSV recording: every row read and checked (streamed), then the
/// samples' count, time span and rate, and what the file states of its site and axes.
fn text_info(args: &InfoArgs, format: RecordFormat) -> Result<(), Box<dyn Error>> {
    let path = &args.file;
    let in_file = |e| sins_lab::records::in_file(path, e);
    let file_bytes = std::fs::metadata(path).map_or(0, |m| m.len());
    let mut sum = ImuSummary {
        topic: String::new(),
        lossless: true,
        count: 0,
        first_t_s: None,
        last_t_s: None,
        data: Vec::new(),
    };
    let mut add = |s: sins_core::sample::ImuSample| {
        sum.count += 1;
        sum.first_t_s.get_or_insert(s.t_s);
        sum.last_t_s = Some(s.t_s);
        if args.samples {
            sum.data.push(s);
        }
    };
    let (site, axes) = match format {
        RecordFormat::Psins => {
            let mut r = sins_log::psins::PsinsReader::open(path).map_err(in_file)?;
            let h = *r.header();
            for s in &mut r {
                add(s.map_err(in_file)?);
            }
            (Some((h.latitude_rad, h.height_m)), "rfu")
        }
        _ => {
            let opts = args.csv.options(None).csv;
            for s in sins_log::csv::CsvReader::open(path, &opts).map_err(in_file)? {
                add(s.map_err(in_file)?);
            }
            (None, "flu")
        }
    };
    let span = sum.first_t_s.zip(sum.last_t_s).map(|(a, b)| [a, b]);
    if args.json {
        let mut imu = json!({
            "samples": sum.count,
            "time_span_s": span,
            "rate_hz": sum.rate_hz(),
        });
        if args.samples {
            imu["data"] = samples_json(&sum.data);
        }
        let v = json!({
            "format": format.to_string(),
            "file_bytes": file_bytes,
            "site": site.map(|(lat, h)| json!({"latitude_rad": lat, "height_m": h})),
            "sensor_axes": axes,
            "imu": imu,
        });
        outln!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    outln!(
        "file        {} ({} bytes, {format})",
        path.display(),
        file_bytes
    );
    outln!(
        "imu         {} samples, {}",
        sum.count,
        sum.rate_hz().map_or("-".into(), |r| format!("{r:.6} Hz"))
    );
    if let Some([a, b]) = span {
        outln!("time span   {a} s … {b} s");
    }
    if let Some((lat, h)) = site {
        outln!(
            "site        latitude {} deg, height {h} m (the file's header)",
            lat.to_degrees()
        );
    }
    outln!("axes        {axes}");
    Ok(())
}

/// The lines of the gaps and duplicates `sins info` met (the first ten of each), `gaps` the
/// count of all gaps.
fn timing_warnings(timing: &Timing, gaps: u64) -> Vec<String> {
    let mut w = timing.warnings();
    if gaps > timing.gaps.len() as u64 {
        w.insert(
            timing.gaps.len(),
            format!("{} more time gaps bridged", gaps - timing.gaps.len() as u64),
        );
    }
    w
}

/// The samples as JSON, floats printed so that they parse back exactly.
fn samples_json(data: &[sins_core::sample::ImuSample]) -> Value {
    data.iter()
        .map(|s| {
            json!({
                "t_s": s.t_s,
                "dt_s": s.dt_s,
                "dtheta_rad": [s.dtheta_rad.x, s.dtheta_rad.y, s.dtheta_rad.z],
                "dv_m_s": [s.dv_m_s.x, s.dv_m_s.y, s.dv_m_s.z],
            })
        })
        .collect()
}

fn secs(ns: u64) -> f64 {
    ns as f64 * 1e-9
}

/// Integer nanoseconds as exact decimal seconds (an `f64` of them is off by up to a few
/// hundred ns at today's epoch times).
pub fn exact_secs(ns: u64) -> String {
    format!("{}.{:09}", ns / 1_000_000_000, ns % 1_000_000_000)
}

/// What `sins info` reports of the IMU stream as the project reads it.
struct ImuSummary {
    topic: String,
    lossless: bool,
    count: u64,
    first_t_s: Option<f64>,
    last_t_s: Option<f64>,
    /// Every sample, only with `--json --samples`.
    data: Vec<sins_core::sample::ImuSample>,
}

impl ImuSummary {
    fn rate_hz(&self) -> Option<f64> {
        match (self.first_t_s, self.last_t_s) {
            (Some(a), Some(b)) if self.count > 1 => Some((self.count - 1) as f64 / (b - a)),
            _ => None,
        }
    }
}

fn to_json(i: &LogInfo) -> Value {
    json!({
        "file_bytes": i.file_bytes,
        "profile": i.profile,
        "library": i.library,
        "has_summary": i.has_summary,
        "message_indexes": i.message_indexes,
        "chunks": i.chunks,
        "time_span_s": i.time_span_ns().map(|(a, b)| [secs(a), secs(b)]),
        "time_span_ns": i.time_span_ns().map(|(a, b)| [a, b]),
        "channels": i.channels.iter().map(|c| json!({
            "id": c.channel.id,
            "topic": c.channel.topic,
            "schema": c.channel.schema_name,
            "schema_encoding": c.channel.schema_encoding,
            "message_encoding": c.channel.message_encoding,
            "metadata": c.channel.metadata,
            "messages": c.messages,
            "time_span_s": c.log_time_ns.map(|(a, b)| [secs(a), secs(b)]),
            "time_span_ns": c.log_time_ns.map(|(a, b)| [a, b]),
            "rate_hz": c.rate_hz(),
        })).collect::<Vec<_>>(),
        "metadata": i.metadata.iter().map(|(n, m)| json!({"name": n, "metadata": m})).collect::<Vec<_>>(),
        "attachments": i.attachments.iter().map(|a| json!({
            "name": a.name, "media_type": a.media_type, "bytes": a.size,
        })).collect::<Vec<_>>(),
    })
}

/// Runs `sins info`.
pub fn run(args: &InfoArgs) -> Result<(), Box<dyn Error>> {
    let path = &args.file;
    // An MCAP file, a rosbag2 folder or an unknown format goes on to the MCAP reader, which
    // names what is wrong with it.
    if let Ok(f @ (RecordFormat::Psins | RecordFormat::Csv)) = sins_log::detect_format(path) {
        return text_info(args, f);
    }
    let i = info(path).map_err(|e| sins_lab::records::in_file(path, e))?;
    // The IMU stream as the project reads it (absent is not an error for `info`; a bad
    // message in it is). Streamed: a count and the first and last time. Read leniently as
    // `sins calibrate` reads it: a gap is bridged and reported, a duplicated message dropped
    // and reported; a gap beyond the limits or a short interval is an error.
    let imu = match ImuReader::open(path, args.topic.as_deref()) {
        Ok(r) => {
            let mut r = r.report_irregularities();
            let mut sum = ImuSummary {
                topic: r.topic().to_string(),
                lossless: r.is_lossless(),
                count: 0,
                first_t_s: None,
                last_t_s: None,
                data: Vec::new(),
            };
            let in_path = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
            let mut finder = GapFinder::new(args.gaps.limits()?);
            let mut timing = Timing::default();
            let mut gap_count = 0u64;
            let mut keep = |g: Gap, timing: &mut Timing| {
                gap_count += 1;
                // The first ten are listed (the count says the rest): memory stays bounded.
                if timing.gaps.len() < 10 {
                    timing.gaps.push(g);
                }
            };
            for s in r.by_ref() {
                let s = s.map_err(|e| sins_lab::records::in_file(path, e))?;
                if let Some(g) = finder.push(&s).map_err(|e| in_path(&e))? {
                    keep(g, &mut timing);
                }
                sum.count += 1;
                sum.first_t_s.get_or_insert(s.t_s);
                sum.last_t_s = Some(s.t_s);
                if args.samples {
                    sum.data.push(s);
                }
            }
            for g in finder.finish().map_err(|e| in_path(&e))? {
                keep(g, &mut timing);
            }
            let short = r
                .irregularities()
                .iter()
                .find(|i| i.kind == IrregularityKind::ShortInterval);
            if let Some(i) = short {
                let e = TimingError::ShortInterval {
                    index: i.index,
                    t_s: i.t_s,
                    interval_s: i.interval_s,
                    nominal_dt_s: i.nominal_dt_s,
                };
                return Err(in_path(&e).into());
            }
            timing.duplicates = r
                .irregularities()
                .iter()
                .filter(|i| i.kind == IrregularityKind::Duplicate)
                .copied()
                .collect();
            let duplicate_count = timing.duplicates.len() as u64;
            Some((sum, timing, gap_count, duplicate_count))
        }
        Err(e) if args.topic.is_some() => return Err(sins_lab::records::in_file(path, e).into()),
        Err(_) => None,
    };
    if args.json {
        let mut v = to_json(&i);
        if let Some((sum, timing, gaps, duplicates)) = &imu {
            let span = sum.first_t_s.zip(sum.last_t_s).map(|(a, b)| [a, b]);
            let mut imu = json!({
                "topic": sum.topic,
                "lossless": sum.lossless,
                "samples": sum.count,
                "time_span_s": span,
                "rate_hz": sum.rate_hz(),
                "time_gaps": gaps,
                "duplicates_dropped": duplicates,
                "warnings": timing_warnings(timing, *gaps),
            });
            if args.samples {
                imu["data"] = samples_json(&sum.data);
            }
            v["imu"] = imu;
        }
        outln!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    outln!("file        {} ({} bytes)", path.display(), i.file_bytes);
    outln!(
        "writer      profile {:?}, library {:?}",
        i.profile,
        i.library
    );
    let chunks: Vec<String> = i
        .chunks
        .iter()
        .map(|(c, n)| format!("{n} {}", if c.is_empty() { "uncompressed" } else { c }))
        .collect();
    outln!(
        "chunks      {}; {} message indexes; summary {}",
        if chunks.is_empty() {
            "none".to_string()
        } else {
            chunks.join(", ")
        },
        i.message_indexes,
        if i.has_summary { "yes" } else { "no" }
    );
    if let Some((a, b)) = i.time_span_ns() {
        outln!(
            "time span   {} s … {} s ({} s)",
            exact_secs(a),
            exact_secs(b),
            exact_secs(b - a)
        );
    }
    outln!("channels");
    outln!(
        "  {:>3}  {:<22} {:<30} {:>10} {:>12}",
        "id",
        "topic",
        "schema",
        "messages",
        "rate [Hz]"
    );
    for c in &i.channels {
        outln!(
            "  {:>3}  {:<22} {:<30} {:>10} {:>12}",
            c.channel.id,
            c.channel.topic,
            c.channel.schema_name,
            c.messages,
            c.rate_hz().map_or("-".into(), |r| format!("{r:.3}"))
        );
    }
    if let Some((sum, timing, gaps, duplicates)) = &imu {
        outln!(
            "imu         {} ({}): {} samples, {}",
            sum.topic,
            if sum.lossless {
                "exact increments"
            } else {
                "increments from rates"
            },
            sum.count,
            sum.rate_hz().map_or("-".into(), |r| format!("{r:.6} Hz"))
        );
        if gaps + duplicates > 0 {
            outln!(
                "timing      {gaps} time gap{} bridged, {duplicates} duplicated message{} dropped",
                if *gaps == 1 { "" } else { "s" },
                if *duplicates == 1 { "" } else { "s" }
            );
            for w in timing_warnings(timing, *gaps) {
                outln!("  {w}");
            }
        }
    }
    if !i.metadata.is_empty() {
        outln!("metadata");
        for (name, m) in &i.metadata {
            outln!("  {name}");
            for (k, v) in m {
                if v.len() > 80 || v.contains('\n') {
                    outln!("    {k}: <{} bytes; `sins info --json` prints it>", v.len());
                } else {
                    outln!("    {k}: {v}");
                }
            }
        }
    }
    if !i.attachments.is_empty() {
        outln!("attachments");
        for a in &i.attachments {
            outln!("  {} ({}, {} bytes)", a.name, a.media_type, a.size);
        }
    }
    Ok(())
}
