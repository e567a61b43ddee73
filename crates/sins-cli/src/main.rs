//! The `sins` command-line tool.
//!
//! Its default run is the project's main job, `sins paper`: the paper's experiment on the
//! simulated rig, beside the paper's figures.

use clap::{Parser, Subcommand};
use sins_cli::cli::{align, calibrate, convert, info, mc, paper, plan, simulate};

/// Autonomous SINS alignment and rotary-rig autocalibration.
#[derive(Debug, Parser)]
#[command(name = "sins", version, about, args_conflicts_with_subcommands = true)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// Without a command: the options of `sins paper` (`sins --fast` = `sins paper --fast`).
    #[command(flatten)]
    paper: paper::PaperArgs,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Reproduce the paper's experiment on the simulated rig (the default run).
    Paper(paper::PaperArgs),
    /// Run the autocalibration and alignment procedure on a session log.
    Calibrate(calibrate::CalibrateArgs),
    /// Simulate a rig session and record it as an MCAP file.
    Simulate(simulate::SimulateArgs),
    /// Convert a PSINS .imu recording to an MCAP file.
    Convert(convert::ConvertArgs),
    /// Show what an MCAP file holds: channels, counts, time span, sample rate, metadata.
    Info(info::InfoArgs),
    /// Monte Carlo of a scenario with noise: errors against the truth, σ, Cramér–Rao bound.
    Mc(mc::McArgs),
    /// Initial alignment of a record on a standing (possibly disturbed) base.
    Align(align::AlignArgs),
    /// Design a schedule: the best turns and dwells within a time budget (Cramér–Rao bound).
    Plan(plan::PlanArgs),
}

fn main() {
    let cli = Cli::parse();
    let result = match &cli.command {
        None => paper::run(&cli.paper),
        Some(Command::Paper(a)) => paper::run(a),
        Some(Command::Calibrate(a)) => calibrate::run(a),
        Some(Command::Simulate(a)) => simulate::run(a),
        Some(Command::Convert(a)) => convert::run(a),
        Some(Command::Info(a)) => info::run(a),
        Some(Command::Mc(a)) => mc::run(a),
        Some(Command::Align(a)) => align::run(a),
        Some(Command::Plan(a)) => plan::run(a),
    };
    if let Err(e) = result {
        if sins_cli::cli::is_broken_pipe(e.as_ref()) {
            return;
        }
        eprintln!("sins: {e}");
        std::process::exit(1);
    }
}
