//! `sins paper`: the paper's experiment on the simulated rig (the main job; also the default run
//! of `sins`). See [`sins_lab::experiment`].

use sins_lab::experiment::{self, Mode, PaperConditions};

/// Options of `sins paper`; `Default` gives the same values as the command line's defaults.
#[derive(Debug, Clone, clap::Args)]
pub struct PaperArgs {
    /// Print the report as JSON (schema `sins.paper/1`, documented in the README).
    #[arg(long)]
    pub json: bool,
    /// Readings-level mode: exact mean readings of every dwell instead of simulated samples
    /// (same numbers, much faster).
    #[arg(long)]
    pub fast: bool,
    /// Monte Carlo trials per turntable-error model.
    #[arg(long, default_value_t = 100)]
    pub trials: usize,
    /// Seed of the Monte Carlo draws.
    #[arg(long, default_value_t = 2018)]
    pub seed: u64,
    /// Latitude (deg).
    #[arg(long, default_value_t = 60.0)]
    pub latitude_deg: f64,
    /// Bound of the turntable angle errors (mrad).
    #[arg(long, default_value_t = 0.1)]
    pub turn_error_mrad: f64,
    /// No progress bar.
    #[arg(short, long)]
    pub quiet: bool,
}

impl Default for PaperArgs {
    fn default() -> Self {
        PaperArgs {
            json: false,
            fast: false,
            trials: 100,
            seed: 2018,
            latitude_deg: 60.0,
            turn_error_mrad: 0.1,
            quiet: false,
        }
    }
}

impl PaperArgs {
    /// The experiment's conditions.
    pub fn conditions(&self) -> PaperConditions {
        PaperConditions {
            monte_carlo_trials: self.trials,
            seed: self.seed,
            latitude_deg: self.latitude_deg,
            turn_error_mrad: self.turn_error_mrad,
            mode: if self.fast {
                Mode::Readings
            } else {
                Mode::Samples
            },
            ..Default::default()
        }
    }
}

/// Runs the experiment and prints the report.
pub fn run(args: &PaperArgs) -> Result<(), Box<dyn std::error::Error>> {
    sins_lab::limits::trials(args.trials as u64, 0)?;
    let c = args.conditions();
    c.validate()?;
    let pb = super::progress_of(experiment::trial_count(&c), args.quiet, "paper", "trials");
    let report = experiment::run_observed(&c, &|| pb.inc(1))?;
    pb.finish_and_clear();
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        out!("{}", report.to_text());
    }
    Ok(())
}
