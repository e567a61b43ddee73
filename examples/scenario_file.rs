//! Load a scenario file (`examples/scenarios/*.toml`), simulate it and calibrate with the
//! table state — the same as `sins simulate --scenario F -o run.mcap && sins calibrate run.mcap`
//! without the log in between.
//!
//! `cargo run --release --example scenario_file -- examples/scenarios/navigation_paper.toml`

use sins_core::pipeline::{calibrate_with_table, PipelineConfig, TableState};
use sins_core::procedure::ProcedureConfig;
use sins_core::units::{ARCMIN, DEG};
use sins_rig::prelude::*;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args()
        .nth(1)
        .ok_or("usage: scenario_file SCENARIO.toml")?;
    let sc = Scenario::from_path(std::path::Path::new(&path))?;
    let cfg = sc.procedure_config(ProcedureConfig::default())?;
    let tags = sc.schedule.position_tags();
    let sim = Simulator::new(&sc)?;
    let n = sim.n_samples();
    let cal = calibrate_with_table(
        sim.map(|(s, t)| (s, TableState::from(&t))),
        &tags,
        &PipelineConfig::new(cfg),
    )?;
    println!(
        "{path}: {n} samples; heading {:.4}° ± {:.2}′, pitch {:.4}°, roll {:.4}°",
        cal.euler.heading_rad / DEG,
        cal.predicted_error_std.heading_rad / ARCMIN,
        cal.euler.pitch_rad / DEG,
        cal.euler.roll_rad / DEG
    );
    Ok(())
}
