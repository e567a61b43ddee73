//! `sins simulate`: run the simulator and record the session as one MCAP file.

use std::error::Error;
use std::path::PathBuf;

use sins_core::error::Num;
use sins_log::{SessionWriter, WriterOptions};
use sins_rig::imu::ImuErrors;
use sins_rig::schedule::{PaperSchedule, Schedule};
use sins_rig::sim::{Scenario, Simulator, DEFAULT_MAX_SAMPLES};

use sins_lab::records::{scenario_record, table_record, truth_record};

use super::{progress, CompressionArg, PROGRESS_STEP};

/// Arguments of `sins simulate`.
#[derive(Debug, Clone, clap::Args)]
pub struct SimulateArgs {
    /// Scenario file (.toml or .json): site, IMU errors, turntable, schedule, rate, seed.
    /// Without it (and without --schedule) the paper's scenario with a navigation-grade IMU.
    #[arg(long, conflicts_with = "schedule")]
    pub scenario: Option<PathBuf>,
    /// Schedule file (.toml or .json): the paper's scenario with this schedule.
    #[arg(long)]
    pub schedule: Option<PathBuf>,
    /// Monte Carlo seed (overrides the scenario's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Trial number (overrides the scenario's).
    #[arg(long)]
    pub trial: Option<u64>,
    /// Stop after this many seconds (s) (default: the whole schedule).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Sample rate (Hz) (overrides the scenario's).
    #[arg(long)]
    pub rate: Option<f64>,
    /// The sample budget: a run (or --duration) needing more samples is refused before
    /// anything is written. The default, 1e8, is 11.6 days at 100 Hz (a log of about 6 GB).
    #[arg(long, default_value_t = DEFAULT_MAX_SAMPLES)]
    pub max_samples: u64,
    /// Output MCAP file (replaced if it exists, only once the new one is complete; an input
    /// file is refused).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Leave out the truth stream (/sim/truth).
    #[arg(long)]
    pub no_truth: bool,
    /// Chunk compression.
    #[arg(long, value_enum, default_value = "zstd")]
    pub compression: CompressionArg,
    /// No progress bar or summary line.
    #[arg(short, long)]
    pub quiet: bool,
}

/// The scenario the arguments describe.
pub fn scenario(args: &SimulateArgs) -> Result<Scenario, Box<dyn Error>> {
    let mut sc = match (&args.scenario, &args.schedule) {
        (Some(p), _) => Scenario::from_path(p)?,
        (None, Some(p)) => {
            let mut sc = Scenario::paper(ImuErrors::navigation_grade(), PaperSchedule::default());
            sc.schedule = Schedule::from_path(p)?;
            sc
        }
        (None, None) => Scenario::paper(ImuErrors::navigation_grade(), PaperSchedule::default()),
    };
    if let Some(s) = args.seed {
        sc.seed = s;
    }
    if let Some(t) = args.trial {
        sc.trial = t;
    }
    if let Some(r) = args.rate {
        sc.sample_rate_hz = r;
    }
    sc.validate()?;
    Ok(sc)
}

/// Runs `sins simulate`.
pub fn run(args: &SimulateArgs) -> Result<(), Box<dyn Error>> {
    if let Some(d) = args.duration {
        if !(d > 0.0) {
            return Err(format!("--duration must be positive (got {})", Num(d)).into());
        }
    }
    // The output is written beside its path and renamed into place when complete; it must
    // not be one of the inputs (sins_log::output).
    let inputs: Vec<&std::path::Path> = args
        .scenario
        .iter()
        .chain(&args.schedule)
        .map(|p| p.as_path())
        .collect();
    sins_log::output::check_not_input(&args.output, &inputs)?;
    let sc = scenario(args)?;
    // The budget applies to what is written: a --duration shorter than the schedule may fit
    // where the whole schedule does not.
    let sim = match Simulator::with_max_samples(&sc, args.max_samples) {
        Err(sins_rig::RigError::TooManySamples { .. }) if args.duration.is_some() => {
            let d = args.duration.unwrap_or(0.0);
            let needed = (d * sc.sample_rate_hz).ceil();
            if needed > args.max_samples as f64 {
                return Err(sins_rig::RigError::TooManySamples {
                    samples: needed,
                    max_samples: args.max_samples,
                }
                .into());
            }
            Simulator::with_max_samples(&sc, u64::MAX)?
        }
        other => other?,
    };
    let full = sim.duration_s();
    let duration = args.duration.map_or(full, |d| d.min(full));
    // Half a sample of slack so a duration that is a whole number of samples keeps the last.
    let t_end = duration + 0.5 * sim.dt_s();
    let n = ((duration / sim.dt_s()).round() as u64).min(sim.n_samples());
    let opts = WriterOptions {
        compression: args.compression.into(),
        chunk_size: 1 << 20,
    };
    let mut w = SessionWriter::create_with(&args.output, &opts)?;
    w.set_scenario(&scenario_record(&sc, Some(duration))?)?;
    let pb = progress(n, args.quiet, "simulate");
    for (sample, truth) in sim {
        if sample.t_s > t_end {
            break;
        }
        w.write_sample(&sample)?;
        w.write_table_state(&table_record(&truth))?;
        if !args.no_truth {
            w.write_truth(&truth_record(&truth))?;
        }
        if w.samples() % PROGRESS_STEP == 0 {
            pb.set_position(w.samples());
        }
    }
    let written = w.samples();
    w.finish()?;
    pb.finish_and_clear();
    if !args.quiet {
        errln!(
            "sins: wrote {written} samples ({duration} s at {} Hz, seed {}) to {}",
            sc.sample_rate_hz,
            sc.seed,
            args.output.display()
        );
    }
    Ok(())
}
