//! Runs the joint model's solve from readings many times as the `bounds/joint_solve` and
//! `bounds/joint_solve_lanes_per_trial` benches do, for profiling:
//! `valgrind --tool=callgrind target/release/examples/profile_joint solve 200`.
//!
//! Arguments: `solve` (one reused `Procedure` fed with one trial's noisy readings of the
//! navigation-grade paper scenario, commanded turns unless said, finished with one reused
//! `JointWorkspace`) or an instruction set (`scalar` | `lanes2` | `avx2` | `avx512`: `JointBatch`
//! on 64 such trials fed outside the loop), and the number of runs (default 1000). Prints the
//! time per trial and a checksum of the headings (the same for every build that keeps the
//! results' bits).

use std::hint::black_box;
use std::time::Instant;

use sins_benches::{navigation_joint, noisy_readings};
use sins_core::procedure::batch::{JointBatch, JointBatchWorkspace, Simd};
use sins_core::procedure::{
    Calibration, JointWorkspace, PositionTag, Procedure, ProcedureError, Series, TurnSource,
};
use sins_rig::sim::level_noise::for_each_noisy_reading;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let runs: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1000);
    let mut acc = 0.0;
    if args.get(1).map(String::as_str) == Some("solve") {
        let turns = match args.get(3).map(String::as_str) {
            None | Some("commanded") => TurnSource::Commanded,
            Some("measured") => TurnSource::Measured,
            Some(other) => panic!("turns: commanded or measured, not {other}"),
        };
        let (sc, cfg) = navigation_joint(turns);
        let fed = noisy_readings(&sc);
        let mut p = Procedure::new(cfg).expect("procedure");
        let mut ws = JointWorkspace::new();
        let t = Instant::now();
        for _ in 0..runs {
            p.reset();
            for (tag, r, turn) in black_box(&fed) {
                p.feed_with_turn(*tag, r, turn.as_ref()).expect("feed");
            }
            acc += p.finish_in(&mut ws).expect("solve").euler.heading_rad;
        }
        report(t, runs, acc);
        return;
    }
    let (sc, cfg) = navigation_joint(TurnSource::Commanded);
    let trials: u64 = 64;
    let simd = Simd::ALL
        .into_iter()
        .find(|s| args.get(1).map(String::as_str) == Some(s.name()))
        .unwrap_or_else(Simd::detect);
    let procs: Vec<Procedure> = (0..trials)
        .map(|k| {
            let mut p = Procedure::new(cfg).expect("procedure");
            for_each_noisy_reading(&sc.with_trial(k), |r| {
                p.feed_with_turn(r.tag, &r.reading, r.turn.as_ref())?;
                Ok(())
            })
            .expect("readings");
            p
        })
        .collect();
    let batch = JointBatch::new(cfg)
        .and_then(|b| b.with_simd(simd))
        .expect("batch");
    let mut ws = Box::new(JointBatchWorkspace::new());
    let mut out: Vec<Result<Calibration, ProcedureError>> = (0..trials)
        .map(|_| {
            Err(ProcedureError::Incomplete {
                missing: PositionTag::new(Series::One, 0),
            })
        })
        .collect();
    let t = Instant::now();
    for _ in 0..runs {
        batch
            .finish(black_box(&procs), &mut ws, &mut out)
            .expect("batch");
        acc += out
            .iter()
            .map(|o| o.as_ref().expect("trial").euler.heading_rad)
            .sum::<f64>();
    }
    report(t, runs * trials as usize, acc);
}

fn report(t: Instant, trials: usize, acc: f64) {
    println!(
        "{trials} trials, {:.2} us per trial (checksum {acc:.12e})",
        t.elapsed().as_secs_f64() / trials as f64 * 1e6
    );
}
