//! The paper's experiment (its §5) on the simulated rig: the worst case over the 512 sign
//! combinations of the sensor errors and a Monte Carlo run, for every turntable-error model,
//! beside the paper's figures — what `sins paper --fast` prints.
//!
//! `cargo run --release --example paper_experiment [TRIALS]`

use sins_lab::experiment::{run, Mode, PaperConditions};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let trials = std::env::args().nth(1).map_or(Ok(100), |s| s.parse())?;
    let c = PaperConditions {
        monte_carlo_trials: trials,
        // The exact mean readings of every dwell: the numbers of the sample path, faster.
        mode: Mode::Readings,
        ..Default::default()
    };
    let report = run(&c)?;
    print!("{}", report.to_text());
    Ok(())
}
