//! `sins info`: what an MCAP file holds — channels, message counts, time span, sample rate,
//! metadata, attachments — after reading and checking the whole file.

use std::error::Error;
use std::path::PathBuf;

use serde_json::{json, Value};

use sins_log::{info, ImuReader, LogInfo};

/// Arguments of `sins info`.
#[derive(Debug, Clone, clap::Args)]
pub struct InfoArgs {
    /// The MCAP file.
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
}

fn secs(ns: u64) -> f64 {
    ns as f64 * 1e-9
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
        "channels": i.channels.iter().map(|c| json!({
            "id": c.channel.id,
            "topic": c.channel.topic,
            "schema": c.channel.schema_name,
            "schema_encoding": c.channel.schema_encoding,
            "message_encoding": c.channel.message_encoding,
            "metadata": c.channel.metadata,
            "messages": c.messages,
            "time_span_s": c.log_time_ns.map(|(a, b)| [secs(a), secs(b)]),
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
    let i = info(path).map_err(|e| crate::records::in_file(path, e))?;
    // The IMU stream as the project reads it (absent is not an error for `info`).
    let imu = match ImuReader::open(path, args.topic.as_deref()) {
        Ok(r) => {
            let topic = r.topic().to_string();
            let lossless = r.is_lossless();
            let samples: Vec<_> = r
                .collect::<Result<_, _>>()
                .map_err(|e| crate::records::in_file(path, e))?;
            Some((topic, lossless, samples))
        }
        Err(e) if args.topic.is_some() => return Err(crate::records::in_file(path, e).into()),
        Err(_) => None,
    };
    if args.json {
        let mut v = to_json(&i);
        if let Some((topic, lossless, samples)) = &imu {
            let span = match (samples.first(), samples.last()) {
                (Some(a), Some(b)) => Some([a.t_s, b.t_s]),
                _ => None,
            };
            let rate = (samples.len() > 1).then(|| {
                (samples.len() - 1) as f64 / (samples[samples.len() - 1].t_s - samples[0].t_s)
            });
            let mut imu = json!({
                "topic": topic,
                "lossless": lossless,
                "samples": samples.len(),
                "time_span_s": span,
                "rate_hz": rate,
            });
            if args.samples {
                imu["data"] = samples
                    .iter()
                    .map(|s| {
                        json!({
                            "t_s": s.t_s,
                            "dt_s": s.dt_s,
                            "dtheta_rad": [s.dtheta_rad.x, s.dtheta_rad.y, s.dtheta_rad.z],
                            "dv_m_s": [s.dv_m_s.x, s.dv_m_s.y, s.dv_m_s.z],
                        })
                    })
                    .collect();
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
            "time span   {:.9} s … {:.9} s ({:.3} s)",
            secs(a),
            secs(b),
            secs(b - a)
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
    if let Some((topic, lossless, samples)) = &imu {
        let rate = (samples.len() > 1).then(|| {
            (samples.len() - 1) as f64 / (samples[samples.len() - 1].t_s - samples[0].t_s)
        });
        outln!(
            "imu         {topic} ({}): {} samples, {}",
            if *lossless {
                "exact increments"
            } else {
                "increments from rates"
            },
            samples.len(),
            rate.map_or("-".into(), |r| format!("{r:.6} Hz"))
        );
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
