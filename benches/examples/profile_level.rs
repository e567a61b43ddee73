//! Runs readings-level Monte Carlo trials of the default estimator as `sins mc --imu navigation
//! --model joint --turns commanded --threads 1` does, for profiling the part of a trial outside
//! the solve:
//! `valgrind --tool=callgrind target/profiling/examples/profile_level mc 320` (and 640: the
//! difference over 320 is one trial).
//!
//! Arguments: what to run — `mc` (`scenario_monte_carlo`: plan, readings, feeding, the joint
//! batch, the statistics), `readings` (the plan's noisy readings alone, no procedure) or `feed`
//! (the readings fed to a reused procedure, not solved) — and the number of trials (default
//! 1000). Prints the time per trial and a checksum that changes if any reading's bits do.

use std::hint::black_box;
use std::time::Instant;

use sins_benches::navigation_joint;
use sins_core::procedure::{Procedure, TurnSource};
use sins_lab::scenario_mc::{scenario_monte_carlo, McMode};
use sins_rig::sim::level_noise::LevelPlan;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let what = args.get(1).map_or("mc", String::as_str);
    let trials: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1000);
    let (sc, cfg) = navigation_joint(TurnSource::Commanded);
    let t = Instant::now();
    let check = match what {
        "readings" | "feed" => {
            let plan = LevelPlan::new(&sc).expect("plan");
            let mut p = Procedure::new(cfg).expect("procedure");
            let feed = what == "feed";
            let mut acc = 0.0;
            for k in 0..trials {
                p.reset();
                let truth = plan
                    .for_each_noisy_reading(k, |r| {
                        acc += r.reading.rate_rad_s.x + r.reading.specific_force_m_s2.z;
                        if let Some(turn) = &r.turn {
                            acc += turn.rotation[(0, 1)];
                        }
                        if feed {
                            p.feed_with_turn(r.tag, &r.reading, r.turn.as_ref())?;
                        }
                        Ok(())
                    })
                    .expect("readings");
                acc += truth.gyro_bias_mean_rad_s.x;
            }
            black_box(acc)
        }
        _ => {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(1)
                .build()
                .expect("thread pool");
            let report = pool
                .install(|| scenario_monte_carlo(&sc, &cfg, trials, McMode::Readings, &|_| {}))
                .expect("Monte Carlo");
            report.attitude[0].rms
        }
    };
    let dt = t.elapsed().as_secs_f64();
    println!(
        "{what}: {trials} trials, {:.2} us per trial, checksum {check:e}",
        dt / trials as f64 * 1e6
    );
}
