//! Runs the procedure from per-position readings many times, for profiling:
//! `valgrind --tool=callgrind target/release/examples/profile_procedure paper 200`.
//!
//! Arguments: `paper` | `consistent` | `gyro_turns` | `joint` | `joint_measured`, the number
//! of runs (default 1000), and `reuse` to run one `Procedure` with `reset` instead of
//! constructing one per run. The joint runs use the navigation-grade datasheet and one trial's
//! noisy readings (as the `procedure/joint_model/*` benches).

use std::hint::black_box;

use sins_benches::{
    navigation_joint, noisy_readings, paper_trial, procedure_config, readings, rerun_procedure,
    run_procedure,
};
use sins_core::procedure::{ObservationModel, Procedure, TurnSource};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let (model, measured) = match args.get(1).map(String::as_str) {
        Some("consistent") => (ObservationModel::Consistent, false),
        Some("gyro_turns") => (ObservationModel::Consistent, true),
        Some("joint") => (ObservationModel::Joint, false),
        Some("joint_measured") => (ObservationModel::Joint, true),
        _ => (ObservationModel::Paper, false),
    };
    let runs: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1000);
    let (cfg, fed) = if model == ObservationModel::Joint {
        let (sc, cfg) = navigation_joint(if measured {
            TurnSource::Measured
        } else {
            TurnSource::Commanded
        });
        (cfg, noisy_readings(&sc))
    } else {
        let (sc, _) = paper_trial(2018, 0);
        let cfg = procedure_config(&sc, model, measured).expect("paper site");
        let fed = readings(&sc, &cfg).expect("readings");
        (cfg, fed)
    };
    let reuse = args.get(3).map(String::as_str) == Some("reuse");
    let mut p = Procedure::new(cfg).expect("procedure");
    let t = std::time::Instant::now();
    let mut acc = 0.0;
    for _ in 0..runs {
        let cal = if reuse {
            rerun_procedure(&mut p, black_box(&fed))
        } else {
            run_procedure(black_box(&cfg), black_box(&fed))
        };
        acc += cal.expect("procedure").euler.heading_rad;
    }
    let dt = t.elapsed().as_secs_f64();
    println!(
        "{runs} runs, {:.2} us per run (checksum {acc:.6e})",
        dt / runs as f64 * 1e6
    );
}
