//! `sins align`: initial alignment of a record on a standing (possibly disturbed) base —
//! heading, pitch and roll at the end of the span with their 1σ ([`sins_core::align`]).

use std::error::Error;
use std::path::PathBuf;

use serde::Serialize;
use sins_core::align::{feed_span, AlignConfig, AlignMethod, Aligner};
use sins_core::axes::SensorAxes;
use sins_core::frame::{LocalFrame, Site};
use sins_core::units::{ARCMIN, DEG};

use sins_lab::records::Record;
use sins_lab::span::{read_span, SpanRead, SpanRequest};

use super::gap_args::GapArgs;

/// The method, as a command-line value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum MethodArg {
    /// Kalman when the span allows it; else two-vector with its σ widened to what the span's
    /// own scatter supports (batch means over sub-spans), as the base may move.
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
    /// The IMU's datasheet for the sensor model (noise densities, bias priors and random
    /// walks, [`sins_rig::imu::ImuErrors::align_config`]): a grade (`navigation`, `tactical`,
    /// `industrial`, `consumer`) or an IMU file (TOML/JSON, what `sins allan -o` writes).
    /// Default: the method's built-in model.
    #[arg(long)]
    pub imu: Option<String>,
    /// How long a time gap may be.
    #[command(flatten)]
    pub gaps: GapArgs,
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
    /// Where the σ come from: `"model"` (the method's error model of a still base and white
    /// noise) or `"batch-means"` (two-vector: the scatter of the method over
    /// [`BATCHES`] sub-spans of the span, when it is larger than the model's — a moving base,
    /// quantization or a noisier IMU than the model).
    pub std_dev_source: &'static str,
    /// The datasheet of `--imu` (a grade's name or a file's path); absent: the built-in
    /// sensor model.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub imu: Option<String>,
    /// The other methods on the same span (those it is long enough for), each with its
    /// difference from the reported one in combined σ.
    pub other_methods: Vec<MethodComparison>,
    /// Methods that disagree beyond their σ ([`DISAGREEMENT_SIGMAS`]), time gaps bridged and
    /// duplicated messages dropped in the span. Also on stderr.
    pub warnings: Vec<String>,
}

/// Another method's alignment of the same span.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct MethodComparison {
    /// The method.
    pub method: &'static str,
    /// Its heading, pitch, roll (deg).
    pub heading_pitch_roll_deg: [f64; 3],
    /// Their 1σ (deg), as the reported method's are found.
    pub std_dev_deg: [f64; 3],
    /// (this − reported) per angle over `√(σ² + σ_reported²)`, heading wrapped to ±180°.
    pub difference_sigmas: [f64; 3],
}

/// How many combined σ two methods may differ by before `sins align` warns: far beyond chance
/// (both methods see the same samples, so their errors are correlated and the combined σ of
/// independent errors is already generous).
pub const DISAGREEMENT_SIGMAS: f64 = 3.0;

/// Sub-spans of the two-vector method's batch-means σ.
pub const BATCHES: usize = 8;

/// How far the batch-means σ must exceed the model's before it replaces it: the 99th
/// percentile of `√(χ²₇/7)` (1.62), so that on a still base whose model holds the σ is widened
/// by chance in about 1 % of spans per angle, while a moving base (ratios of tens on the real
/// record) always is.
pub const WIDEN_RATIO: f64 = 1.62;

/// 1σ of heading, pitch and roll \[rad\] of the two-vector method on the whole span from the
/// scatter of the method over `BATCHES` equal sub-spans (`samples`: the span's samples in
/// forward-left-up axes): `s/√K` with `s` the sub-spans' standard deviation about the whole
/// span's angles. The mean rate and specific force of a span are what the two-vector method
/// uses, and a base that sways, tilts or vibrates moves them by far more than the white noise
/// the model's σ assumes (the real record: 16σ errors); the sub-spans see that motion, the
/// model does not. `None` when a sub-span gives no attitude (it then says nothing about σ:
/// the model's stands; the caller is told by the method's own error for the whole span).
fn two_vector_batch_std(
    samples: &[sins_core::sample::ImuSample],
    frame: LocalFrame,
    cfg: &sins_core::two_vector::TwoVectorConfig,
    whole: &sins_core::attitude::Euler,
) -> Option<[f64; 3]> {
    use sins_core::attitude::wrap_pi;
    let k = BATCHES;
    if samples.len() < 2 * k {
        return None;
    }
    let mut sum = [0.0f64; 3];
    for b in 0..k {
        let part = &samples[b * samples.len() / k..(b + 1) * samples.len() / k];
        let (mut th, mut dv, mut t) = (nalgebra::Vector3::zeros(), nalgebra::Vector3::zeros(), 0.0);
        for s in part {
            th += s.dtheta_rad;
            dv += s.dv_m_s;
            t += s.dt_s;
        }
        let a = sins_core::two_vector::two_vector(&(dv / t), &(th / t), frame, cfg).ok()?;
        let e = a.euler();
        let d = [
            wrap_pi(e.heading_rad - whole.heading_rad),
            e.pitch_rad - whole.pitch_rad,
            wrap_pi(e.roll_rad - whole.roll_rad),
        ];
        for i in 0..3 {
            sum[i] += d[i] * d[i];
        }
    }
    // About the whole span's angles (not the sub-spans' own mean): a sub-span bias common to
    // all of them is not hidden.
    Some(sum.map(|s| (s / (k as f64 * (k - 1) as f64)).sqrt()))
}

/// The span the arguments ask for.
pub fn span_of(args: &AlignArgs) -> SpanRequest {
    SpanRequest {
        start_s: args.start,
        end_s: args.end,
    }
}

/// Aligns the record as the arguments say: only the span is read (up to its end), so memory
/// follows the span, not the file.
pub fn align(args: &AlignArgs) -> Result<AlignReport, Box<dyn Error>> {
    let limits = args.gaps.limits()?;
    let read = read_span(&args.file, None, &span_of(args), &mut |_, _| {})?;
    align_read(args, &read, &limits)
}

/// [`align`] on a span already read (`read.span` the arguments' span): its gaps bridged
/// within `limits`, its duplicated messages reported.
pub fn align_read(
    args: &AlignArgs,
    read: &SpanRead,
    limits: &sins_lab::gaps::GapLimits,
) -> Result<AlignReport, Box<dyn Error>> {
    let Record {
        site: stated,
        axes: default_axes,
        ..
    } = &read.record;
    let (stated, default_axes) = (*stated, *default_axes);
    let samples = read.aligner_view();
    if samples.is_empty() {
        return Err(format!("{}: no IMU samples", args.file.display()).into());
    }
    let timing = read
        .check_timing(limits, &sins_core::filters::StaticDetectorConfig::default())
        .map_err(|e| format!("{}: {e}", args.file.display()))?;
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
    if let Some(name) = &args.imu {
        cfg = super::plan::imu_arg(name)?.align_config(cfg, &site);
    }
    let mut aligner = Aligner::new(site, cfg)?;
    // The Kalman filter runs along (cfg.method is Kalman), so `auto` can pick any method
    // once the span's length is known.
    let fed = feed_span(&mut aligner, &samples, axes, args.start, args.end, |_| {})
        .map_err(|e| read.record_error(e))?;
    let span = [fed.start_s, fed.end_s];
    let span_len = span[1] - span[0];
    let method = match args.method {
        MethodArg::TwoVector => AlignMethod::TwoVector,
        MethodArg::Inertial => AlignMethod::Inertial,
        MethodArg::Kalman => AlignMethod::Kalman,
        // Below the Kalman filter's span the inertial method's σ cannot be checked against the
        // span itself (its sub-spans would be shorter than it accepts) and assumes a still
        // base; the two-vector method's can (below).
        MethodArg::Auto if span_len >= cfg.min_span_s(AlignMethod::Kalman) => AlignMethod::Kalman,
        MethodArg::Auto => AlignMethod::TwoVector,
    };
    let flu: Vec<_> = samples[fed.first_sample..fed.first_sample + fed.samples]
        .iter()
        .map(|x| axes.sample_to_flu(x))
        .collect();
    // The method's angles and σ (the two-vector σ widened by the span's own scatter).
    let result = |method: AlignMethod| -> Result<_, sins_core::align::AlignError> {
        let a = aligner.finish_with(method)?;
        let mut s = [
            a.std_dev.heading_rad,
            a.std_dev.pitch_rad,
            a.std_dev.roll_rad,
        ];
        let mut source = "model";
        if method == AlignMethod::TwoVector {
            if let Some(b) = two_vector_batch_std(&flu, cfg.frame, &cfg.two_vector, &a.euler) {
                if b.iter().zip(&s).any(|(b, m)| *b > WIDEN_RATIO * m) {
                    source = "batch-means";
                    for i in 0..3 {
                        s[i] = s[i].max(b[i]);
                    }
                }
            }
        }
        Ok((a, s, source))
    };
    let (a, s, std_dev_source) = result(method)?;
    let e = a.euler;
    let angles = |e: &sins_core::attitude::Euler| [e.heading_rad, e.pitch_rad, e.roll_rad];
    let mut other_methods = Vec::new();
    let mut warnings = timing.warnings();
    for m in [
        AlignMethod::TwoVector,
        AlignMethod::Inertial,
        AlignMethod::Kalman,
    ] {
        // A span too short for a method is not a disagreement.
        if m == method {
            continue;
        }
        let Ok((b, sb, _)) = result(m) else {
            continue;
        };
        let (x, y) = (angles(&b.euler), angles(&e));
        let diff: [f64; 3] = std::array::from_fn(|i| {
            let d = x[i] - y[i];
            let d = if i == 0 {
                sins_core::attitude::wrap_pi(d)
            } else {
                d
            };
            d / sb[i].hypot(s[i])
        });
        if let Some(i) = (0..3).find(|&i| diff[i].abs() > DISAGREEMENT_SIGMAS) {
            let name = ["heading", "pitch", "roll"][i];
            let d_deg = diff[i] * sb[i].hypot(s[i]) / DEG;
            warnings.push(format!(
                "the {} method's {name} differs from the {} one by {d_deg:.4}° ({:.1}σ of \
                 the two): one of them does not model what the base did (motion, a vibration, \
                 a tilt); check the record, or compare over a longer span",
                m.name(),
                method.name(),
                diff[i].abs()
            ));
        }
        other_methods.push(MethodComparison {
            method: m.name(),
            heading_pitch_roll_deg: [
                b.euler.heading_rad.to_degrees().rem_euclid(360.0),
                b.euler.pitch_rad.to_degrees(),
                b.euler.roll_rad.to_degrees(),
            ],
            std_dev_deg: sb.map(|x| x / DEG),
            difference_sigmas: diff,
        });
    }
    let hpr_deg = [
        e.heading_rad.to_degrees().rem_euclid(360.0),
        e.pitch_rad.to_degrees(),
        e.roll_rad.to_degrees(),
    ];
    Ok(AlignReport {
        schema: "sins.alignment/1",
        file: args.file.display().to_string(),
        method: a.method.name(),
        heading_pitch_roll_deg: hpr_deg,
        std_dev_deg: s.map(|x| x / DEG),
        span_s: span,
        samples: a.samples,
        latitude_deg: lat / DEG,
        sensor_axes: axes.to_string(),
        std_dev_source,
        imu: args.imu.clone(),
        other_methods,
        warnings,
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
            "{}: {} alignment on {:.1}–{:.1} s ({} samples, latitude {:.4}°, sensor axes {}{})",
            r.file,
            r.method,
            r.span_s[0],
            r.span_s[1],
            r.samples,
            r.latitude_deg,
            r.sensor_axes,
            r.imu
                .as_ref()
                .map_or(String::new(), |i| format!(", sensor model of --imu {i}"))
        );
        outln!(
            "at the end of the span: heading {h:.4}° ± {:.2}′, pitch {p:.4}° ± {:.2}′, roll {ro:.4}° ± {:.2}′",
            sh * DEG / ARCMIN,
            sp * DEG / ARCMIN,
            sr * DEG / ARCMIN
        );
        // A roll of 90° on a level base is the mount, said where the angle is printed.
        if let Some(note) = sins_lab::report::mount_note(r.heading_pitch_roll_deg) {
            outln!("note: {note}");
        }
        if r.std_dev_source == "batch-means" {
            outln!(
                "σ from the span's own scatter (the two-vector method over {BATCHES} sub-spans): \
                 the model's σ assumes a still base and would claim more; a span of at least \
                 {:.0} s gives the Kalman method, which models the base's motion",
                AlignConfig::default().min_span_s(AlignMethod::Kalman)
            );
        }
        for o in &r.other_methods {
            let [h, p, ro] = o.heading_pitch_roll_deg;
            let [dh, dp, dr] = o.difference_sigmas;
            outln!(
                "{}: heading {h:.4}°, pitch {p:.4}°, roll {ro:.4}° ({dh:+.1}σ, {dp:+.1}σ, \
                 {dr:+.1}σ from the {} result)",
                o.method,
                r.method
            );
        }
    }
    // On stderr too, where a script that keeps only the JSON still sees them.
    for w in &r.warnings {
        errln!("warning: {w}");
    }
    Ok(())
}
