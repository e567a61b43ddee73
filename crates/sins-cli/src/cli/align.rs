//! `sins align`: initial alignment of a record on a standing (possibly disturbed) base —
//! heading, pitch and roll at the end of the span with their 1σ ([`sins_core::align`]).

use std::error::Error;
use std::path::PathBuf;

use serde::Serialize;
use sins_core::align::{feed_span, AlignConfig, AlignMethod, Aligner};
use sins_core::axes::SensorAxes;
use sins_core::frame::{LocalFrame, Site};
use sins_core::units::{ARCMIN, DEG};

use sins_lab::records::{read_record, Record};

/// The method, as a command-line value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum MethodArg {
    /// Kalman when the span allows it, else inertial, else two-vector.
    Auto,
    /// The two-vector method on the span's means.
    TwoVector,
    /// Inertial-frame coarse alignment.
    Inertial,
    /// Inertial-frame coarse alignment, then Kalman fine alignment.
    Kalman,
}

/// Options of `sins align`.
#[derive(Debug, Clone, clap::Args)]
pub struct AlignArgs {
    /// The record: a PSINS `.imu` text file or an MCAP session log.
    pub file: PathBuf,
    /// Start of the span, seconds from the start of the record.
    #[arg(long, default_value_t = 0.0)]
    pub start: f64,
    /// End of the span, seconds from the start of the record (default: the end).
    #[arg(long)]
    pub end: Option<f64>,
    /// Latitude (deg) (default: the PSINS header's, or the stored scenario's).
    #[arg(long)]
    pub latitude_deg: Option<f64>,
    /// The method.
    #[arg(long, value_enum, default_value = "auto")]
    pub method: MethodArg,
    /// Where the sensor's x, y, z axes point, three letters of f(orward), b(ack), l(eft),
    /// r(ight), u(p), d(own) (default: `rfu` for PSINS records, `flu` otherwise).
    #[arg(long)]
    pub sensor_axes: Option<SensorAxes>,
    /// Print JSON (schema `sins.alignment/1`, `docs/schemas/sins.alignment-1.schema.json`).
    #[arg(long)]
    pub json: bool,
}

/// The result (`sins.alignment/1`).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct AlignReport {
    /// `"sins.alignment/1"`.
    pub schema: &'static str,
    /// The record.
    pub file: String,
    /// The method used (`"two-vector"`, `"inertial"`, `"kalman"`).
    pub method: &'static str,
    /// Heading, pitch, roll at the end of the span, of the axes read as (forward, left, up)
    /// (deg).
    pub heading_pitch_roll_deg: [f64; 3],
    /// Their 1σ (deg).
    pub std_dev_deg: [f64; 3],
    /// Start and end of the span, seconds from the start of the record.
    pub span_s: [f64; 2],
    /// Samples aligned.
    pub samples: u64,
    /// Latitude used (deg).
    pub latitude_deg: f64,
    /// The sensor-axes convention applied.
    pub sensor_axes: String,
}

/// Aligns the record as the arguments say.
pub fn align(args: &AlignArgs) -> Result<AlignReport, Box<dyn Error>> {
    let Record {
        samples,
        site: stated,
        axes: default_axes,
        ..
    } = read_record(&args.file, None)?;
    if samples.is_empty() {
        return Err(format!("{}: no IMU samples", args.file.display()).into());
    }
    let (lat, height) = match (args.latitude_deg, stated) {
        (Some(l), _) => (l * DEG, stated.map_or(0.0, |s| s.1)),
        (None, Some(s)) => s,
        (None, None) => {
            return Err(format!(
                "{}: the record states no latitude; give --latitude-deg",
                args.file.display()
            )
            .into())
        }
    };
    let site = Site::new(lat, height)?;
    let axes = args.sensor_axes.unwrap_or(default_axes);
    let mut cfg = AlignConfig::default();
    cfg.frame = LocalFrame::Ned;
    let mut aligner = Aligner::new(site, cfg)?;
    // The Kalman filter runs along (cfg.method is Kalman), so `auto` can pick any method
    // once the span's length is known.
    let fed = feed_span(&mut aligner, &samples, axes, args.start, args.end, |_| {})?;
    let span = [fed.start_s, fed.end_s];
    let span_len = span[1] - span[0];
    let method = match args.method {
        MethodArg::TwoVector => AlignMethod::TwoVector,
        MethodArg::Inertial => AlignMethod::Inertial,
        MethodArg::Kalman => AlignMethod::Kalman,
        MethodArg::Auto => {
            if span_len >= cfg.min_span_s(AlignMethod::Kalman) {
                AlignMethod::Kalman
            } else if span_len >= cfg.min_span_s(AlignMethod::Inertial) {
                AlignMethod::Inertial
            } else {
                AlignMethod::TwoVector
            }
        }
    };
    let a = aligner.finish_with(method)?;
    let e = a.euler;
    let s = a.std_dev;
    Ok(AlignReport {
        schema: "sins.alignment/1",
        file: args.file.display().to_string(),
        method: a.method.name(),
        heading_pitch_roll_deg: [
            e.heading_rad.to_degrees().rem_euclid(360.0),
            e.pitch_rad.to_degrees(),
            e.roll_rad.to_degrees(),
        ],
        std_dev_deg: [s.heading_rad / DEG, s.pitch_rad / DEG, s.roll_rad / DEG],
        span_s: span,
        samples: a.samples,
        latitude_deg: lat / DEG,
        sensor_axes: axes.to_string(),
    })
}

/// Runs `sins align` and prints the result.
pub fn run(args: &AlignArgs) -> Result<(), Box<dyn Error>> {
    let r = align(args)?;
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        let [h, p, ro] = r.heading_pitch_roll_deg;
        let [sh, sp, sr] = r.std_dev_deg;
        outln!(
            "{}: {} alignment on {:.1}–{:.1} s ({} samples, latitude {:.4}°, sensor axes {})",
            r.file,
            r.method,
            r.span_s[0],
            r.span_s[1],
            r.samples,
            r.latitude_deg,
            r.sensor_axes
        );
        outln!(
            "at the end of the span: heading {h:.4}° ± {:.2}′, pitch {p:.4}° ± {:.2}′, roll {ro:.4}° ± {:.2}′",
            sh * DEG / ARCMIN,
            sp * DEG / ARCMIN,
            sr * DEG / ARCMIN
        );
    }
    Ok(())
}
