//! `sins calibrate FILE.mcap`: the procedure on a session log (simulated or real).
//!
//! The samples are read from the log's IMU topic; the static positions are found by the static
//! detector (the log need not carry the table state), the turns between them integrated from
//! the gyros. The procedure's settings come from the scenario stored in a simulated log
//! (latitude, series 3, δ, n) or from the options. The result is printed (text or JSON) and, with
//! `--output`, written into a new log as the attachment `results/calibration.json`: an MCAP
//! input is copied whole (every channel, metadata record and attachment,
//! [`sins_log::annotate`]), a PSINS record becomes a log of its samples.

use std::error::Error;
use std::path::{Path, PathBuf};

use sins_core::axes::SensorAxes;
use sins_core::frame::Site;
use sins_core::procedure::{ObservationModel, ProcedureConfig, TurnSource};
use sins_core::units::DEG;

use sins_core::pipeline::{calibrate_with_table, PipelineConfig, TableState};
use sins_core::sample::ImuSample;
use sins_log::{SessionWriter, WriterOptions};
use sins_rig::sim::Scenario;

use sins_lab::log_calibration::{apply_noise, calibrate_samples, fit_check, NoiseChoice};
use sins_lab::records::{samples_to_flu, Record};
pub use sins_lab::report::{CalibrationReport, LogTruth};
use sins_lab::span::{read_span, SpanRead, SpanRequest};

use super::gap_args::GapArgs;

/// The observation model, as a command-line value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ModelArg {
    /// Eqs. (7) and (13) exactly as printed.
    Paper,
    /// The physically consistent model.
    Consistent,
    /// The joint estimator: one attitude carried through every turn, priors, noise weights.
    Joint,
}

impl From<ModelArg> for ObservationModel {
    fn from(m: ModelArg) -> Self {
        match m {
            ModelArg::Paper => ObservationModel::Paper,
            ModelArg::Consistent => ObservationModel::Consistent,
            ModelArg::Joint => ObservationModel::Joint,
        }
    }
}

impl From<TurnsArg> for TurnSource {
    fn from(t: TurnsArg) -> Self {
        match t {
            TurnsArg::Commanded => TurnSource::Commanded,
            TurnsArg::Measured => TurnSource::Measured,
        }
    }
}

/// Where the turns come from, as a command-line value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum TurnsArg {
    /// The commanded turn δ (eq. 5).
    Commanded,
    /// The turns integrated from the gyros.
    Measured,
}

/// Options of `sins calibrate`.
#[derive(Debug, Clone, clap::Args)]
pub struct CalibrateArgs {
    /// The record: an MCAP session log (sensor_msgs/msg/Imu) or a PSINS `.imu` text file.
    pub file: PathBuf,
    /// The IMU topic (default: the only one).
    #[arg(long)]
    pub topic: Option<String>,
    /// Latitude (deg) (default: the one the log states — a simulated log's scenario, a
    /// converted record's source metadata, a PSINS header).
    #[arg(long)]
    pub latitude_deg: Option<f64>,
    /// Height (m) (with --latitude-deg).
    #[arg(long, default_value_t = 0.0)]
    pub height_m: f64,
    /// Where the sensor's x, y, z axes point, three letters of f(orward), b(ack), l(eft),
    /// r(ight), u(p), d(own) (default: what the log states, `rfu` for PSINS records, else
    /// `flu`). The samples are turned into (forward, left, up) axes first, so the calibration
    /// and the attitude are reported in those axes.
    #[arg(long)]
    pub sensor_axes: Option<SensorAxes>,
    /// Turns per series n (default: the scenario's, else 4).
    #[arg(long)]
    pub n: Option<usize>,
    /// Turn angle δ (deg) (default: the scenario's, else 22.5).
    #[arg(long)]
    pub delta_deg: Option<f64>,
    /// A series 3 was run (default: the scenario's, else no).
    #[arg(long)]
    pub series3: bool,
    /// Observation model.
    #[arg(long, value_enum, default_value = "joint")]
    pub model: ModelArg,
    /// Turn source. `measured` takes the turntable's errors out, but a gyro quantization of
    /// the order of the turn accuracy sought (1 arcsec LSB, say) is not yet modelled in it.
    #[arg(long, value_enum, default_value = "commanded")]
    pub turns: TurnsArg,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
    /// Write a new MCAP log: the input's every channel, metadata record and attachment (a
    /// PSINS record: its samples) and the result. An existing file is replaced, only once the
    /// new one is complete; the input itself is refused.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Detect the static positions from the samples even when the log has the table state.
    #[arg(long)]
    pub detect: bool,
    /// No progress bar.
    #[arg(short, long)]
    pub quiet: bool,
    /// The method (default `table` — the rig procedure; a record without a table state and
    /// without the rig's turns gets a message naming the others). `ferraris` and `poses`
    /// calibrate without a turntable: `--json` prints and `-o cal.json` writes the
    /// sins.imu-calibration/1 document (see `sins calibrate --help` for their options).
    #[arg(long, value_enum)]
    pub method: Option<super::calibrate_hand::MethodArg>,
    /// `--method ferraris`: imucal's section list (JSON, rows of the record per section).
    #[arg(long)]
    pub sections: Option<PathBuf>,
    /// The options of the table-free methods.
    #[command(flatten)]
    pub hand: super::calibrate_hand::HandArgs,
    /// The IMU's datasheet for its noise model and priors: a grade (`navigation`,
    /// `tactical`, `industrial`, `consumer`) or an IMU file (TOML/JSON, the `imu` table of a
    /// scenario, what `sins allan -o` writes). Without it a simulated log's scenario gives
    /// them, and a record without one has its noise estimated from its own dwells (Allan
    /// variance) and priors ten times the nearest grade's — the report says which.
    #[arg(long)]
    pub imu: Option<String>,
    /// Replace every increment far outside its dwell's scatter (8σ of the dwell's trimmed
    /// scatter from its median: a glitch, a spike) by the dwell's median before averaging;
    /// each replacement is reported.
    #[arg(long)]
    pub robust: bool,
    /// How long a time gap may be.
    #[command(flatten)]
    pub gaps: GapArgs,
    /// Start of the span calibrated, seconds from the start of the record. With --start or
    /// --end only the span is read (memory follows the span, not the file) and its positions
    /// are detected from the samples.
    #[arg(long, default_value_t = 0.0)]
    pub start: f64,
    /// End of the span calibrated, seconds from the start of the record (default: the end);
    /// the reading stops there.
    #[arg(long)]
    pub end: Option<f64>,
}

/// The procedure settings for a log: from its scenario (simulated logs) and the site it
/// states (`stated_site`, latitude and height \[rad, m\]), overridden by the options.
pub fn procedure_config(
    args: &CalibrateArgs,
    scenario: Option<&Scenario>,
    stated_site: Option<(f64, f64)>,
) -> Result<ProcedureConfig, Box<dyn Error>> {
    let mut cfg = ProcedureConfig::default();
    let site = match (args.latitude_deg, scenario, stated_site) {
        (Some(lat), _, _) => Site::new(lat * DEG, args.height_m)?,
        (None, Some(sc), _) => sc.site,
        (None, None, Some((lat, h))) => Site::new(lat, h)?,
        (None, None, None) => {
            return Err(format!(
            "{}: the log states no latitude (no scenario, no source metadata): give --latitude-deg",
            args.file.display()
        )
            .into())
        }
    };
    if let Some(sc) = scenario {
        // The mount, δ, n, series 3, the repositioning turns, the quanta, the datasheet
        // priors and noise, the table's accuracy: what the rig and the datasheet tell.
        cfg = sc.procedure_config(cfg)?;
    }
    // `--imu` replaces the datasheet part (a scenario's rig part stays).
    if let NoiseChoice::Datasheet { imu, .. } = noise_choice(args, scenario)? {
        imu.apply_to_procedure(&mut cfg);
    }
    cfg.site = site;
    if let Some(n) = args.n {
        cfg.n_turns = n;
    }
    if let Some(d) = args.delta_deg {
        cfg.delta_rad = d * DEG;
    }
    cfg.series3 |= args.series3;
    cfg.model = args.model.into();
    cfg.turns = args.turns.into();
    Ok(cfg)
}

/// Where the noise model and priors come from: `--imu` (a grade or a file), else a simulated
/// log's scenario, else the record itself.
pub fn noise_choice(
    args: &CalibrateArgs,
    scenario: Option<&Scenario>,
) -> Result<NoiseChoice, Box<dyn Error>> {
    Ok(match (&args.imu, scenario) {
        (Some(name), _) => {
            let imu = super::plan::imu_arg(name)?;
            let source = if GRADES.contains(&name.as_str()) {
                "grade"
            } else {
                "file"
            };
            NoiseChoice::Datasheet {
                source,
                label: name.clone(),
                imu: Box::new(imu),
            }
        }
        (None, Some(_)) => NoiseChoice::Scenario,
        (None, None) => NoiseChoice::Record,
    })
}

/// The grade names `--imu` takes.
const GRADES: [&str; 4] = ["navigation", "tactical", "industrial", "consumer"];

/// A record without the rig's turns (one static interval, or the first turn missing) is a
/// standing base: say so and point to `sins align`.
/// `fitting`: the other sensor axes under which the record calibrates (tried when a turn read
/// reversed).
fn no_turns_hint(
    e: sins_core::pipeline::PipelineError,
    file: &Path,
    axes: SensorAxes,
    robust: bool,
    fitting: &[SensorAxes],
) -> Box<dyn Error> {
    use sins_core::pipeline::PipelineError as P;
    use sins_core::procedure::{ProcedureError, Series};
    let standing = match &e {
        P::TooFewPositions { found, .. } => *found <= 1,
        P::Procedure(ProcedureError::TurnNotDetected { position, .. }) => {
            position.series == Series::One && position.index == 1
        }
        _ => false,
    };
    let reversed = turn_reversed(&e);
    // No turn at all where one was commanded, past the first position: the detector split a
    // dwell in two — a glitch inside it, as often as a missing turn.
    let split = match &e {
        P::Procedure(ProcedureError::TurnNotDetected {
            measured_rad,
            expected_rad,
            ..
        }) => measured_rad.abs() < 0.05 * expected_rad.abs(),
        _ => false,
    };
    if split && !standing && !robust {
        return format!(
            "{e}\n{}: no turn between two static intervals — a dwell split in two by a glitch \
             (a spike of the increments) looks like this: try --robust, which replaces \
             increments far outside their dwell's scatter",
            file.display()
        )
        .into();
    }
    if standing {
        format!(
            "{e}\n{}: the record shows no turn of the rig — for an IMU on a standing base use `sins align {}`",
            file.display(),
            file.display()
        )
        .into()
    } else if reversed {
        let fit = if fitting.is_empty() {
            "no other axes make every turn agree with its command".to_string()
        } else {
            let names: Vec<&str> = fitting.iter().map(SensorAxes::as_str).collect();
            format!(
                "the record calibrates with --sensor-axes {}",
                names.join(" or ")
            )
        };
        format!(
            "{e}\n{}: the gyros measured the commanded turn reversed — the sensor axes are \
             probably not the ones assumed ({axes}): a mirrored or turned mount; give the \
             record's axes with --sensor-axes (three letters of f, b, l, r, u, d for x, y, z, \
             e.g. frd, rfu, flu); {fit}",
            file.display()
        )
        .into()
    } else {
        e.into()
    }
}

/// A turn of the commanded size the other way: the data are consistent, the axes are not.
fn turn_reversed(e: &sins_core::pipeline::PipelineError) -> bool {
    use sins_core::pipeline::PipelineError as P;
    use sins_core::procedure::ProcedureError;
    match e {
        P::Procedure(ProcedureError::TurnNotDetected {
            expected_rad,
            measured_rad,
            ..
        }) => (measured_rad + expected_rad).abs() < 0.2 * expected_rad.abs(),
        _ => false,
    }
}

/// The sensor axes other than `axes` under which `calibrates` accepts the samples (given in
/// FLU as read with `axes`): every valid three-letter axes, tried in turn — only after a
/// failure, where it costs one calibration each.
fn axes_that_fit(
    samples_flu: &[ImuSample],
    axes: SensorAxes,
    mut calibrates: impl FnMut(&mut Vec<ImuSample>) -> bool,
) -> Vec<SensorAxes> {
    const LETTERS: [char; 6] = ['f', 'b', 'l', 'r', 'u', 'd'];
    let back = axes.matrix().transpose();
    let mut fit = Vec::new();
    for x in LETTERS {
        for y in LETTERS {
            for z in LETTERS {
                let Ok(c) = SensorAxes::new(&format!("{x}{y}{z}")) else {
                    continue;
                };
                if c == axes {
                    continue;
                }
                // FLU under `c` of the record's own axes: M_c M_axesᵀ of FLU under `axes`.
                let m = c.matrix() * back;
                let mut s: Vec<ImuSample> = samples_flu
                    .iter()
                    .map(|s| ImuSample {
                        dtheta_rad: m * s.dtheta_rad,
                        dv_m_s: m * s.dv_m_s,
                        ..*s
                    })
                    .collect();
                if calibrates(&mut s) {
                    fit.push(c);
                }
            }
        }
    }
    fit
}

/// A failed calibration's error with the turn gaps bridged in the record, whose unmeasured
/// angle a failed turn check may come from.
fn with_turn_gaps(e: Box<dyn Error>, timing: &sins_lab::span::Timing) -> Box<dyn Error> {
    let turn_gaps: Vec<String> = timing
        .gaps
        .iter()
        .filter(|g| matches!(g.place, sins_lab::gaps::GapPlace::Turn { .. }))
        .take(3)
        .map(|g| format!("\nnote: {g}"))
        .collect();
    if turn_gaps.is_empty() {
        e
    } else {
        format!("{e}{}", turn_gaps.concat()).into()
    }
}

/// The samples' table state from the log's `/rig/table`, when it has one sample for sample
/// (`None`: detect the positions instead).
fn table_states(path: &Path, samples: &[ImuSample]) -> Option<Vec<TableState>> {
    let table = sins_log::read_table(path).ok()?;
    let same = table.len() == samples.len()
        && table
            .iter()
            .zip(samples)
            .all(|(t, s)| (t.t_s - s.t_s).abs() <= 1e-9 * s.t_s.abs().max(1.0));
    same.then(|| {
        table
            .iter()
            .map(|t| TableState {
                step_index: t.step_index,
                moving: t.moving,
            })
            .collect()
    })
}

/// Whether `path` is one MCAP file (found from its content, not its name): only such a log can
/// hold a table state and be copied whole with the result attached. A PSINS or CSV record or
/// a rosbag2 folder has its positions detected and, with `--output`, becomes a new log of its
/// samples.
fn is_mcap_log(path: &Path) -> bool {
    matches!(
        sins_log::detect_format(path),
        Ok(sins_log::RecordFormat::Mcap)
    )
}

/// The span of `--start`/`--end`, checked: a span of the record, not past its start.
pub fn span_of(args: &CalibrateArgs) -> Result<SpanRequest, Box<dyn Error>> {
    let ok = args.start.is_finite()
        && args.start >= 0.0
        && args.end.is_none_or(|e| e.is_finite() && e > args.start);
    if !ok {
        return Err(format!(
            "--start {} --end {}: expected 0 ≤ start < end (seconds from the start of the record)",
            args.start,
            args.end.map_or("(the end)".into(), |e| e.to_string())
        )
        .into());
    }
    Ok(SpanRequest {
        start_s: args.start,
        end_s: args.end,
    })
}

/// The calibration of a log as the arguments say (and, with `--output`, the new log). Only
/// the span of `--start`/`--end` is read.
pub fn calibrate(args: &CalibrateArgs) -> Result<CalibrationReport, Box<dyn Error>> {
    // Refused before the work, not after it: `-o` naming the input would replace the only copy.
    if let Some(out) = &args.output {
        sins_log::output::check_not_input(out, &[&args.file])?;
    }
    let limits = args.gaps.limits()?;
    let span = span_of(args)?;
    let read = {
        let pb = super::progress(0, args.quiet || args.json, "read");
        let r = read_span(
            &args.file,
            args.topic.as_deref(),
            &span,
            &mut |done, total| {
                pb.set_length(total.max(done));
                pb.set_position(done);
            },
        )?;
        pb.finish_and_clear();
        r
    };
    calibrate_read(args, read, &limits)
}

/// [`calibrate`] on a span already read (`read.span` the arguments' span): its gaps bridged
/// within `limits` (a refused one is an error naming it), its duplicated messages reported.
pub fn calibrate_read(
    args: &CalibrateArgs,
    read: SpanRead,
    limits: &sins_lab::gaps::GapLimits,
) -> Result<CalibrationReport, Box<dyn Error>> {
    let whole = read.span.is_whole();
    let cfg = procedure_config(args, read.record.scenario.as_ref(), read.record.site)?;
    let detector = PipelineConfig::new(cfg).detector;
    // A simulated log states its table's rate: the default limits follow it.
    let mut limits = *limits;
    if let Some(sc) = &read.record.scenario {
        limits.turn_rate_rad_s = sc.turntable.max_rate_rad_s;
    }
    let timing = read
        .check_timing(&limits, &detector)
        .map_err(|e| format!("{}: {e}", args.file.display()))?;
    let Record {
        mut samples,
        axes,
        scenario,
        ..
    } = read.into_inside();
    if samples.is_empty() {
        return Err(format!("{}: no IMU samples in the span", args.file.display()).into());
    }
    let axes = args.sensor_axes.unwrap_or(axes);
    samples_to_flu(&mut samples, axes);
    let choice = noise_choice(args, scenario.as_ref())?;
    // The table state the log recorded gives the positions exactly (of the whole session:
    // a span has its positions detected); detection otherwise.
    let table = match (
        &scenario,
        args.detect || args.robust || !whole || !is_mcap_log(&args.file),
    ) {
        (Some(sc), false) => table_states(&args.file, &samples).map(|t| (sc, t)),
        _ => None,
    };
    let (cal, positions, noise, fit, rejected) = match &table {
        Some((sc, states)) => {
            let mut cfg = cfg;
            let noise = apply_noise(&mut cfg, &choice, &samples, &detector)?;
            // A `sins run` log: the segments are the controller's, their positions in its events.
            let run_tags = sins_log::controller::read_position_tags(&args.file)?;
            let cal = calibrate_with_table(
                samples.iter().copied().zip(states.iter().copied()),
                &run_tags.unwrap_or_else(|| sc.schedule.position_tags()),
                &PipelineConfig::new(cfg),
            )?;
            // The checks on the detected dwells (a table log has them too).
            let fit = fit_check(&samples, &cal, &cfg, &detector).ok();
            (cal, "table", noise, fit, Vec::new())
        }
        None => {
            let r = match calibrate_samples(&mut samples, cfg, &choice, args.robust) {
                Ok(r) => r,
                Err(sins_lab::log_calibration::LogCalibrationError::Pipeline(p)) => {
                    let fitting = if turn_reversed(&p) {
                        // The samples as read (a robust pass only replaced outliers).
                        axes_that_fit(&samples, axes, |s| {
                            calibrate_samples(s, cfg, &choice, args.robust).is_ok()
                        })
                    } else {
                        Vec::new()
                    };
                    let e = no_turns_hint(p, &args.file, axes, args.robust, &fitting);
                    return Err(with_turn_gaps(e, &timing));
                }
                Err(e) => return Err(e.into()),
            };
            (r.cal, "detected", r.noise, Some(r.fit), r.rejected)
        }
    };
    let mut report = CalibrationReport::new(&cal).with_checks(noise, fit, rejected);
    report.positions = positions;
    // Every bridged gap and dropped duplicate is said (the first ten, then how many more).
    report.warnings.extend(timing.warnings());
    // A simulated log in its own axes: the truth beside every estimate.
    if let (Some(sc), true) = (&scenario, axes.is_flu()) {
        report = report.with_truth(&cal, &LogTruth::of(sc)?);
    }
    if let Some(out) = &args.output {
        write_output(out, &args.file, &samples, &report)?;
    }
    Ok(report)
}

/// Runs `sins calibrate` and prints the result.
pub fn run(args: &CalibrateArgs) -> Result<(), Box<dyn Error>> {
    use super::calibrate_hand::{self as hand, MethodArg};
    let report = match args.method {
        // The table-free methods read the whole record: a span would be ignored.
        Some(MethodArg::Ferraris | MethodArg::Poses) if !span_of(args)?.is_whole() => {
            return Err("--start/--end: a span is calibrated by the table method only".into())
        }
        Some(m @ (MethodArg::Ferraris | MethodArg::Poses)) => return hand::run(args, m),
        Some(MethodArg::Table) => calibrate(args)?,
        None => calibrate(args).map_err(|e| hand::with_method_hint(e, &args.file))?,
    };
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        out!("{}", report.to_text());
    }
    // In the report (its `warnings` and its text) and on stderr, where a script that keeps
    // only the JSON still sees them.
    for w in &report.warnings {
        errln!("warning: {w}");
    }
    Ok(())
}

/// The new log of `calibrate --output`: an MCAP input copied whole with the result attached;
/// a PSINS record's samples (in forward-left-up axes) with the result.
fn write_output(
    out: &Path,
    input: &Path,
    samples: &[ImuSample],
    report: &CalibrationReport,
) -> Result<(), Box<dyn Error>> {
    if is_mcap_log(input) {
        let result = sins_log::annotate::ResultAttachment::json("calibration", report)?;
        sins_log::annotate::copy_with_results(input, out, &[result])?;
        return Ok(());
    }
    // A text record (or a rosbag2 folder) is not copied whole: its samples and the result.
    let mut w = SessionWriter::create_with(out, &WriterOptions::default())?;
    for s in samples {
        w.write_sample(s)?;
    }
    w.write_result("calibration", report)?;
    w.finish()?;
    Ok(())
}
