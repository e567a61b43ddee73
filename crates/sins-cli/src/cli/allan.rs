//! `sins allan FILE`: the Allan deviation of a standing record and the noise model fitted to it
//! ([`sins_rig::allan`]), as text, as the `sins.allan/1` document (`--json`), and as an IMU
//! file (`-o imu.toml`) that `sins plan --imu`, `sins simulate --scenario` and the estimator
//! read as they read a built-in grade, as Kalibr's `imu.yaml` (`--kalibr`), and as a figure
//! (`--plot adev.svg`).

use std::error::Error;
use std::path::PathBuf;

use sins_core::units::{ARCSEC, DEG_PER_HOUR, DEG_PER_SQRT_HOUR, MICRO_G};
use sins_rig::allan::{AllanConfig, AnalysisConfig, ImuAllan, TauSpec};
use sins_rig::imu::{GaussMarkov, ImuErrors};

use sins_lab::grid::{fill_holes, FillLimits};
use sins_lab::span::{read_span, SpanRequest};

mod plot;

/// The cluster times, as a command-line value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum TausArg {
    /// m = 1, 2, 4, 8, … (AllanTools' default).
    Octave,
    /// 1, 2, 4 and 10, 20, 40, … per decade.
    Decade,
    /// Every cluster size (slow on long records).
    All,
}

/// Options of `sins allan`.
#[derive(Debug, Clone, clap::Args)]
pub struct AllanArgs {
    /// The standing record: MCAP, rosbag2 folder, PSINS `.imu` or CSV.
    pub file: PathBuf,
    /// The cluster times.
    #[arg(long, value_enum, default_value = "octave")]
    pub taus: TausArg,
    /// Print the `sins.allan/1` document (`docs/schemas/sins.allan-1.schema.json`).
    #[arg(long)]
    pub json: bool,
    /// Start of the standing span to analyse \[s, the record's clock\]; default its start.
    #[arg(long, value_name = "T_S")]
    pub start: Option<f64>,
    /// End of the standing span \[s\]; default the record's end.
    #[arg(long, value_name = "T_S")]
    pub end: Option<f64>,
    /// The longest time gap (dropped samples) filled in, s (default: 50 sample periods): the
    /// missing samples are put back with rates interpolated across the gap, so that the
    /// record is on one time grid, and the report says how many; a longer gap is an error
    /// naming the longest span without one. At most 1 % of the span may be filled in.
    #[arg(long)]
    pub max_gap_s: Option<f64>,
    /// Analyse the span even where it turns (a turn inflates the deviation at every cluster
    /// time that spans it); lesser motion is only a warning.
    #[arg(long)]
    pub allow_motion: bool,
    /// Write the fitted noise model as an IMU file (TOML, the `imu` table of a scenario;
    /// replaced if it exists, only once complete; the record itself is refused).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Also write the fitted noise as Kalibr's `imu.yaml` (noise densities and bias random
    /// walks in Kalibr's names and units; the Gauss–Markov bias instability folded into the
    /// random walk as 2σ²/τ). `--imu FILE.yaml` of the other commands reads it back.
    #[arg(long, value_name = "IMU.yaml")]
    pub kalibr: Option<PathBuf>,
    /// Draw the curves, their confidence bands and the fitted model's terms as an SVG figure
    /// (`sp.plots.allan` draws the same with matplotlib, for PNG).
    #[arg(long, value_name = "ADEV.svg")]
    pub plot: Option<PathBuf>,
    /// The ROS topic written into the Kalibr file.
    #[arg(long, default_value = "/imu0", requires = "kalibr")]
    pub rostopic: String,
}

/// The analysis of the record the arguments name, and the warnings about its span.
pub fn analyse(args: &AllanArgs) -> Result<(ImuAllan, Vec<String>), Box<dyn Error>> {
    let (samples, warnings) = standing_span(args)?;
    let mut allan = AllanConfig::default();
    allan.taus = match args.taus {
        TausArg::Octave => TauSpec::Octave,
        TausArg::Decade => TauSpec::Decade,
        TausArg::All => TauSpec::All,
    };
    let r = ImuAllan::from_samples(&samples, allan, AnalysisConfig::default())?;
    Ok((r, warnings))
}

/// The samples of `--start … --end` on one time grid, and the warnings about them. The
/// record is read leniently and only up to the end of the span (`sins_lab::span`): a time gap
/// outside the span does not matter, one inside it is filled ([`sins_lab::grid`]) up to
/// `--max-gap-s`, a duplicated message is dropped; each is a warning. A turn in the span
/// ([`sins_lab::standing`]) is an error unless `--allow-motion` — the Allan deviation of a
/// record with a turn in it is a number, but not the sensors' noise — and a disturbed base or
/// a clipped channel is a warning.
fn standing_span(
    args: &AllanArgs,
) -> Result<(Vec<sins_core::sample::ImuSample>, Vec<String>), Box<dyn Error>> {
    let file = args.file.display();
    // The range check of --max-gap-s is the other commands' (a standing record has no turns).
    super::gap_args::GapArgs {
        max_gap_s: args.max_gap_s,
        max_turn_gap_deg: None,
    }
    .limits()?;
    if let (Some(start), Some(end)) = (args.start, args.end) {
        if !(start < end) {
            return Err(
                format!("{file}: the span {start}…{end} s does not have start < end").into(),
            );
        }
    }
    // --start and --end are on the record's clock; the span reader counts from the record's
    // start, which the first sample gives.
    let t0 = read_span(
        &args.file,
        None,
        &SpanRequest {
            start_s: 0.0,
            end_s: Some(1e-9),
        },
        &mut |_, _| {},
    )?
    .t0_s;
    let request = SpanRequest {
        start_s: args.start.map_or(0.0, |s| (s - t0).max(0.0)),
        end_s: args.end.map(|e| e - t0),
    };
    let read = read_span(&args.file, None, &request, &mut |_, _| {})?;
    let samples = read.record.samples;
    let Some(last) = samples.last() else {
        return Err(format!("{file}: no IMU samples").into());
    };
    let t_last = last.t_s;
    let start = args.start.unwrap_or(t0);
    let end = args.end.unwrap_or(t_last);
    // Read to its end, the record's last sample bounds the span; stopped early, the record
    // goes on past `end`.
    if !(start < end) || start < t0 - 1e-9 || (read.read_to_end && end > t_last + 1e-9) {
        let last = if read.read_to_end {
            format!("{t_last}")
        } else {
            format!("beyond {end}")
        };
        return Err(format!(
            "{file}: the span {start}…{end} s is not inside the record ({t0}…{last} s) with \
             start < end"
        )
        .into());
    }
    let samples: Vec<_> = samples
        .into_iter()
        .filter(|s| s.t_s - s.dt_s >= start - 1e-9 && s.t_s <= end + 1e-9)
        .collect();
    let limits = FillLimits {
        max_hole_s: args.max_gap_s,
        ..FillLimits::default()
    };
    let filled = fill_holes(&samples, &limits).map_err(|e| format!("{file}: {e}"))?;
    let mut warnings: Vec<String> = filled.warning().into_iter().collect();
    let duplicates = read
        .irregularities
        .iter()
        .filter(|i| {
            i.kind == sins_log::IrregularityKind::Duplicate && i.t_s >= start && i.t_s <= end
        })
        .count();
    if duplicates > 0 {
        warnings.push(format!(
            "{duplicates} duplicated message{} (the previous one's stamp repeated) dropped",
            if duplicates == 1 { "" } else { "s" }
        ));
    }
    let samples = filled.samples;
    let check = sins_lab::standing::check_standing(&samples)?;
    if let (Some(turns), false) = (check.turns_message(), args.allow_motion) {
        return Err(format!(
            "{file}: not a standing record: {turns}. Analyse a still span with --start/--end, \
             or --allow-motion to analyse it anyway"
        )
        .into());
    }
    warnings.extend(check.warnings());
    Ok((samples, warnings))
}

/// Runs `sins allan`.
pub fn run(args: &AllanArgs) -> Result<(), Box<dyn Error>> {
    for o in [&args.output, &args.kalibr, &args.plot]
        .into_iter()
        .flatten()
    {
        sins_log::output::check_not_input(o, &[&args.file])?;
    }
    if let Some(p) = &args.plot {
        if !p.extension().is_some_and(|e| e.eq_ignore_ascii_case("svg")) {
            return Err(format!(
                "--plot {}: the figure is written as SVG, give a .svg file (for PNG, \
                 sp.plots.allan in Python draws the same figure)",
                p.display()
            )
            .into());
        }
    }
    let (r, warnings) = analyse(args)?;
    for w in &warnings {
        errln!("warning: {w}");
    }
    let imu = r.imu_errors(&ImuErrors::none());
    if let Some(o) = &args.output {
        let text = toml::to_string(&imu).map_err(|e| format!("cannot write the IMU file: {e}"))?;
        sins_log::output::write_atomic(o, text.as_bytes())?;
    }
    if let Some(o) = &args.plot {
        let title = format!("Allan deviation of {}", args.file.display());
        sins_log::output::write_atomic(o, plot::svg(&r, &title).as_bytes())?;
    }
    if let Some(o) = &args.kalibr {
        let rate_hz = 1.0 / r.analysis.curves.dt_s;
        let k = sins_rig::allan::KalibrImu::from_imu_errors(&imu, rate_hz, &args.rostopic);
        sins_log::output::write_atomic(o, k.to_yaml().as_bytes())?;
    }
    if args.json {
        let mut doc = r.document();
        doc["warnings"] = serde_json::json!(warnings);
        outln!("{}", serde_json::to_string_pretty(&doc)?);
        return Ok(());
    }
    let c = &r.analysis.curves;
    outln!(
        "Allan deviation of {}: {} cluster times, τ {} … {} s",
        args.file.display(),
        c.m.len(),
        c.tau_s.first().copied().unwrap_or(f64::NAN),
        c.tau_s.last().copied().unwrap_or(f64::NAN)
    );
    // (white density, Gauss–Markov, random walk, quantum) of a triad, in its SI units.
    let triad = |name: &str,
                 (noise, gm, rw, quantum): (f64, GaussMarkov, f64, f64),
                 white: (f64, &str),
                 rate: (f64, &str),
                 q: (f64, &str)| {
        format!(
            "{name}: white {:.4} {}, Gauss–Markov σ {:.4} {} τ {:.4} s, random walk {:.4} {}/√h, quantum {:.4} {}",
            noise / white.0,
            white.1,
            gm.sigma / rate.0,
            rate.1,
            gm.tau_s,
            rw * 60.0 / rate.0,
            rate.1,
            quantum / q.0,
            q.1
        )
    };
    if r.gyro.is_some() {
        outln!(
            "{}",
            triad(
                "gyros",
                (
                    imu.gyro.noise_density_rad_sqrt_s,
                    imu.gyro.gauss_markov,
                    imu.gyro.random_walk_rad_s_sqrt_s,
                    imu.gyro.quantization_rad
                ),
                (DEG_PER_SQRT_HOUR, "deg/√h"),
                (DEG_PER_HOUR, "deg/h"),
                (ARCSEC, "arcsec")
            )
        );
    }
    if r.accel.is_some() {
        outln!(
            "{}",
            triad(
                "accelerometers",
                (
                    imu.accel.noise_density_m_s_sqrt_s,
                    imu.accel.gauss_markov,
                    imu.accel.random_walk_m_s2_sqrt_s,
                    imu.accel.quantization_m_s
                ),
                (MICRO_G, "µg/√Hz"),
                (MICRO_G, "µg"),
                (1e-3, "mm/s")
            )
        );
    }
    if let Some(o) = &args.output {
        outln!("wrote the fitted model to {}", o.display());
    }
    if let Some(o) = &args.kalibr {
        outln!("wrote the Kalibr noise model to {}", o.display());
    }
    if let Some(o) = &args.plot {
        outln!("wrote the figure to {}", o.display());
    }
    Ok(())
}
