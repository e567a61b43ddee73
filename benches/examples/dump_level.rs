//! Prints every noisy readings-level reading (`for_each_noisy_reading`, `{:?}`: every number
//! shortest round-trip) of trials `0..N` of a scenario, for checking that a change keeps the
//! readings bit for bit (`cmp` of two builds' output).
//!
//! `cargo run --release -p sins-benches --example dump_level -- [navigation|tactical|table] [N]`
//! (`table`: navigation grade with random per-turn and encoder table errors, wobble and axis
//! misalignment).

use sins_rig::prelude::*;
use sins_rig::sim::level_noise::for_each_noisy_reading;
use sins_testkit::fixtures::all_turntable_errors;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let which = args.get(1).map_or("navigation", String::as_str);
    let n: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(20);
    let imu = match which {
        "tactical" => ImuErrors::tactical_grade(),
        _ => ImuErrors::navigation_grade(),
    };
    let mut sc = Scenario::paper(imu, PaperSchedule::default());
    if which == "table" {
        sc.turntable.errors = all_turntable_errors(9);
    }
    for k in 0..n {
        let truth = for_each_noisy_reading(&sc.with_trial(k), |r| {
            println!("{k} {r:?}");
            Ok(())
        })
        .expect("readings");
        println!("{k} {truth:?}");
    }
}
