//! A fixed workload for instruction counts (`valgrind --tool=callgrind`): the simulator bench's
//! scenario (`all` / `off`) for one full run, or `trials` readings-level trials of the paper's
//! Monte Carlo set-up without the procedure (`trials`), or with it (`mc`).
//!
//! `cargo build --release -p sins-benches --example profile_sim`
//! `valgrind --tool=callgrind target/release/examples/profile_sim all`

use std::hint::black_box;

use sins_benches::{all_errors_scenario as all_errors, mc_trial};
use sins_core::procedure::{ObservationModel, ProcedureConfig};
use sins_rig::prelude::*;
use sins_rig::sim::level::readings_level;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let what = args.get(1).map_or("all", String::as_str);
    let n: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(200);
    match what {
        "all" | "off" => {
            let mut sc = all_errors(100.0);
            if what == "off" {
                sc.imu = ImuErrors::none();
            }
            let sim = Simulator::new(&sc).expect("scenario");
            let n = sim.n_samples();
            let mut acc = 0.0;
            for (s, t) in sim {
                acc += s.dtheta_rad.x + s.dv_m_s.y + t.attitude.dcm()[(0, 0)];
            }
            println!("{n} samples, {acc}");
        }
        "trials" => {
            let mut sc = Scenario::paper(ImuErrors::paper([1; 9]), PaperSchedule::default());
            sc.turntable.errors.per_turn_sigma_rad = 5.8e-5;
            let cfg = {
                let mut cfg = ProcedureConfig::default();
                cfg.site = sc.site;
                cfg
            };
            let mut acc = 0.0;
            for t in 0..n {
                sc.trial = t;
                let r = readings_level(black_box(&sc), &cfg).expect("readings");
                acc += r[3].reading.rate_rad_s.x;
            }
            println!("{n} trials, {acc}");
        }
        "mc" => {
            // One Monte Carlo trial as the `monte_carlo` benches run it: the paper's trial
            // scenario built, the procedure (Paper model) on its readings.
            let mut acc = 0.0;
            for t in 0..n {
                acc += mc_trial(2018, black_box(t), ObservationModel::Paper).expect("trial");
            }
            println!("{n} trials, {acc}");
        }
        _ => eprintln!("usage: profile_sim all|off|trials|mc [n]"),
    }
}
