//! `sins mc`: Monte Carlo of a scenario with noise — the procedure's errors against the truth,
//! its reported σ and the Cramér–Rao bound, beside the two-vector method
//! ([`sins_lab::scenario_mc`]); with `--align`, the alignment Monte Carlo of a (disturbed)
//! base — every alignment method's heading, pitch and roll errors against its σ
//! ([`sins_lab::align_mc`]).

use std::error::Error;
use std::io::IsTerminal;
use std::path::PathBuf;

use sins_core::procedure::ProcedureConfig;
use sins_rig::imu::ImuErrors;
use sins_rig::schedule::PaperSchedule;
use sins_rig::sim::Scenario;

use super::calibrate::{ModelArg, TurnsArg};
use sins_core::align::AlignConfig;
use sins_core::frame::LocalFrame;
use sins_core::units::DEG;
use sins_lab::align_mc::{align_monte_carlo, AlignMcOptions, AlignMcReport};
use sins_lab::scenario_mc::{scenario_monte_carlo, McMode, McReport};

/// The IMU of the default scenario, as a command-line value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ImuArg {
    /// `ImuErrors::navigation_grade`.
    Navigation,
    /// `ImuErrors::tactical_grade`.
    Tactical,
    /// `ImuErrors::industrial_mems`.
    Industrial,
    /// `ImuErrors::consumer_mems`.
    Consumer,
}

impl ImuArg {
    /// The preset.
    pub fn errors(self) -> ImuErrors {
        match self {
            ImuArg::Navigation => ImuErrors::navigation_grade(),
            ImuArg::Tactical => ImuErrors::tactical_grade(),
            ImuArg::Industrial => ImuErrors::industrial_mems(),
            ImuArg::Consumer => ImuErrors::consumer_mems(),
        }
    }
}

/// Options of `sins mc`.
#[derive(Debug, Clone, clap::Args)]
pub struct McArgs {
    /// Scenario file (.toml or .json). Without it: the paper's schedule (10 × 60 s, 60° N) with
    /// the `--imu` preset on a perfect table; with `--align`, a vehicle idling for 600 s
    /// (`Scenario::disturbed_base`, as in `examples/scenarios/disturbed_base.toml`) with the
    /// `--imu` preset.
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// The alignment Monte Carlo: the scenario's samples through the aligner, every method's
    /// heading, pitch and roll errors against the truth and its reported σ (schema
    /// `sins.align-mc/1`), for a scenario on a standing or disturbed base.
    #[arg(long, conflicts_with_all = ["samples", "model", "turns"])]
    pub align: bool,
    /// With `--align`: the ends of the spans (seconds from the start), comma-separated
    /// (default: the whole scenario).
    #[arg(long, requires = "align", value_delimiter = ',', num_args = 1..)]
    pub span_s: Vec<f64>,
    /// With `--align`: turn the sensor's heading by this many degrees from trial to trial.
    #[arg(
        long,
        requires = "align",
        default_value_t = 0.0,
        allow_negative_numbers = true
    )]
    pub heading_step_deg: f64,
    /// The IMU preset of the default scenario.
    #[arg(long, value_enum, default_value = "navigation")]
    pub imu: ImuArg,
    /// Trials.
    #[arg(long, default_value_t = 200)]
    pub trials: u64,
    /// Seed (overrides the scenario's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Observation model.
    #[arg(long, value_enum, default_value = "joint")]
    pub model: ModelArg,
    /// Turn source.
    #[arg(long, value_enum, default_value = "commanded")]
    pub turns: TurnsArg,
    /// Sample-level trials (the simulator's samples through the filters) instead of the
    /// readings level.
    #[arg(long)]
    pub samples: bool,
    /// Worker threads, 1 to four per core (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Print JSON (schema `sins.mc/1`, `docs/schemas/sins.mc-1.schema.json`; with `--align`
    /// `sins.align-mc/1`, `docs/schemas/sins.align-mc-1.schema.json`).
    #[arg(long)]
    pub json: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// Runs the Monte Carlo and prints the report.
pub fn run(args: &McArgs) -> Result<(), Box<dyn Error>> {
    if args.align {
        return run_align(args);
    }
    let mut sc = match &args.scenario {
        Some(p) => Scenario::from_path(p)?,
        None => Scenario::paper(args.imu.errors(), PaperSchedule::default()),
    };
    // A moving base (examples/scenarios/disturbed_base.toml) is an alignment scenario: the
    // calibration Monte Carlo needs the table's dwells on a fixed base. Say what to run.
    if let (Some(p), Some(b)) = (&args.scenario, &sc.base) {
        if !b.is_still() {
            return Err(format!(
                "{}: the scenario's base moves (an alignment scenario): `sins mc` runs the \
                 calibration Monte Carlo, which needs the table's dwells on a fixed base. The \
                 alignment Monte Carlo: `sins mc --align --scenario {0}`; one record: `sins \
                 simulate --scenario {0} -o base.mcap` then `sins align base.mcap`",
                p.display()
            )
            .into());
        }
    }
    if let Some(s) = args.seed {
        sc.seed = s;
    }
    let mut base = {
        let mut cfg = ProcedureConfig::default();
        cfg.model = args.model.into();
        cfg.turns = args.turns.into();
        cfg
    };
    // The turn check judges δ against the readings' noise; a Monte Carlo of noisy grades
    // would stop at the first unlucky trial.
    base.turn_check_rtol = None;
    // The bound of the data for every model, so that each estimator's gap to it shows.
    base.report_crlb = true;
    let cfg = sc.procedure_config(base)?;
    let threads = sins_lab::limits::threads(args.threads.map(|t| t as u64))?;
    sins_lab::limits::trials(args.trials, 1)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    let pb = progress_bar(args);
    let mode = if args.samples {
        McMode::Samples
    } else {
        McMode::Readings
    };
    let t0 = std::time::Instant::now();
    let report = pool.install(|| {
        scenario_monte_carlo(&sc, &cfg, args.trials, mode, &|d| {
            if d % 64 == 0 {
                pb.set_position(d);
            }
        })
    })?;
    pb.finish_and_clear();
    let text = (!args.json).then(|| to_text(&report));
    print_report(&report, text, report.trials, t0.elapsed().as_secs_f64(), 0)
}

/// Prints a Monte Carlo report: its JSON, or `text` (when given) and the trial rate with
/// `rate_digits` decimals.
fn print_report(
    report: &impl serde::Serialize,
    text: Option<String>,
    trials: u64,
    secs: f64,
    rate_digits: usize,
) -> Result<(), Box<dyn Error>> {
    match text {
        None => outln!("{}", serde_json::to_string_pretty(report)?),
        Some(text) => {
            out!("{text}");
            outln!(
                "{trials} trials in {secs:.2} s ({:.*} trials/s)",
                rate_digits,
                trials as f64 / secs.max(1e-9)
            );
        }
    }
    Ok(())
}

/// The progress bar of a run (hidden with `--quiet` or when stderr is not a terminal).
fn progress_bar(args: &McArgs) -> indicatif::ProgressBar {
    if args.quiet || !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let pb = indicatif::ProgressBar::new(args.trials);
    pb.set_style(
        indicatif::ProgressStyle::with_template(
            "mc [{elapsed_precise}] {wide_bar} {pos}/{len} trials ({eta} left)",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    pb
}

/// `sins mc --align`: the alignment Monte Carlo of the scenario.
fn run_align(args: &McArgs) -> Result<(), Box<dyn Error>> {
    let mut sc = match &args.scenario {
        Some(p) => Scenario::from_path(p)?,
        None => Scenario::disturbed_base(args.imu.errors(), 600.0),
    };
    if let Some(s) = args.seed {
        sc.seed = s;
    }
    // The aligner's noise and bias priors from the scenario's datasheet, its zero-velocity σ
    // from the base's vibration; NED, as `sins align` reports.
    let mut base = AlignConfig::default();
    base.frame = LocalFrame::Ned;
    let (_, cfg) = sc.align_config(base)?;
    let spans_s = if args.span_s.is_empty() {
        vec![sc.duration_s()]
    } else {
        args.span_s.clone()
    };
    let threads = sins_lab::limits::threads(args.threads.map(|t| t as u64))?;
    sins_lab::limits::trials(args.trials, 1)?;
    let mut opts = AlignMcOptions::new(spans_s, args.trials);
    opts.heading_step_rad = args.heading_step_deg * DEG;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    let pb = progress_bar(args);
    let t0 = std::time::Instant::now();
    let report = pool.install(|| {
        align_monte_carlo(&sc, &cfg, &opts, &|d| {
            if d % 4 == 0 {
                pb.set_position(d);
            }
        })
    })?;
    pb.finish_and_clear();
    let text = (!args.json).then(|| align_to_text(&report));
    print_report(&report, text, report.trials, t0.elapsed().as_secs_f64(), 2)
}

/// The range of RMS/σ read as an honest σ over `trials` trials: 0.5–2, widened to three
/// standard errors of the ratio (about 1/√(2N) for N trials) when there are few trials.
fn honest_ratio(trials: u64) -> (f64, f64) {
    let se3 = 3.0 / (2.0 * trials.max(1) as f64).sqrt();
    ((1.0 - se3).clamp(0.0, 0.5), (1.0 + se3).max(2.0))
}

/// The alignment report as a table; an RMS/σ outside [`honest_ratio`] is flagged.
pub fn align_to_text(r: &AlignMcReport) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ =
        writeln!(
        s,
        "Alignment Monte Carlo: {} trials, seed {}, {} Hz, latitude {:.3}°, {} base, heading step \
         {}° per trial; errors (estimate − truth, {}) at the end of each span",
        r.trials,
        r.seed,
        r.sample_rate_hz,
        r.latitude_deg,
        if r.disturbed_base { "disturbed" } else { "still" },
        r.heading_step_deg,
        r.frame.to_uppercase()
    );
    let _ = writeln!(
        s,
        "{:<10} {:<11} {:<8} {:>10} {:>11} {:>10} {:>7} {:>10}",
        "span", "method", "angle", "RMS [′]", "mean [′]", "mean σ [′]", "RMS/σ", "beyond 3σ"
    );
    let (lo, hi) = honest_ratio(r.trials);
    let mut flagged = false;
    for sp in &r.spans {
        for m in &sp.methods {
            for a in &m.attitude {
                let flag = !(lo..=hi).contains(&a.rms_over_sigma);
                flagged |= flag;
                let _ = writeln!(
                    s,
                    "{:<10} {:<11} {:<8} {:>10} {:>11} {:>10} {:>7.3} {:>10}{}",
                    format!("0–{} s", sp.span_s),
                    m.method,
                    a.name,
                    fmt_num(a.rms),
                    fmt_num(a.mean_error),
                    fmt_num(a.mean_sigma),
                    a.rms_over_sigma,
                    a.beyond_3sigma,
                    if flag { "  !" } else { "" }
                );
            }
        }
    }
    if flagged {
        let _ = writeln!(
            s,
            "! RMS/σ outside {lo:.2}–{hi:.2} over {} trials: that method's σ does not describe its \
             error here (the two-vector σ, eq. 2, knows the sensor's noise and biases, not the \
             base's motion: on a disturbed base it takes the tilt drift and the sway for Earth \
             rate)",
            r.trials
        );
    }
    s
}

/// The report as a table.
pub fn to_text(r: &McReport) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Monte Carlo: {} trials ({}), model {}, {} turns, seed {}; truth of a bias: its {} part",
        r.trials,
        r.mode.as_str(),
        r.model,
        r.turns,
        r.seed,
        r.bias_truth
    );
    let _ = writeln!(
        s,
        "{:<26} {:>8} {:>12} {:>12} {:>12} {:>9} {:>11}",
        "quantity", "unit", "RMS error", "mean σ", "CRLB", "RMS/σ", "observable"
    );
    for q in r.attitude.iter().chain(&r.parameters) {
        let _ = writeln!(
            s,
            "{:<26} {:>8} {:>12} {:>12} {:>12} {:>9.3} {:>10.0}%",
            q.name,
            q.unit,
            fmt_num(q.rms),
            fmt_num(q.mean_sigma),
            fmt_num(q.mean_crlb),
            q.rms / q.mean_sigma,
            100.0 * q.observable_share
        );
    }
    let t = r.two_vector_rms_arcmin;
    let _ = writeln!(
        s,
        "two-vector on the last position: heading {} ′, pitch {} ′, roll {} ′ (RMS)",
        fmt_num(t[0]),
        fmt_num(t[1]),
        fmt_num(t[2])
    );
    if let (Some(k), Some(why)) = (r.first_refused_trial, &r.first_refused_error) {
        let _ = writeln!(
            s,
            "! {} of {} trials refused: the procedure refused their data (the first, trial {k}: \
             {why}); every figure above is over the other {}",
            r.refused,
            r.trials,
            r.trials - r.refused
        );
    }
    s
}

/// Four significant digits, plain for ordinary magnitudes.
fn fmt_num(x: f64) -> String {
    super::significant(x)
}
