//! Runs `PaperBatch` on the readings of the paper's Monte Carlo trials many times, for
//! profiling: `perf record target/profiling/examples/profile_batch avx512 200`.
//!
//! Arguments: the instruction set (`scalar` | `lanes2` | `avx2` | `avx512`, default: the
//! one `Simd::detect` picks), the number of runs over 4096 trials (default 100). Prints the trials
//! per second of the runs. `profile_batch mc K` instead runs K readings-level trials of the
//! paper's experiment through `paper_trials` (Paper model only, per-turn table errors) on one
//! thread: the whole Monte Carlo trial with the batch inside.

use std::hint::black_box;
use std::time::Instant;

use sins_benches::{flat_readings, paper_trials_readings};
use sins_core::procedure::batch::PaperBatch;
use sins_core::procedure::batch::Simd;
use sins_core::procedure::ProcedureError;
use sins_lab::experiment::{Method, Mode, PaperConditions, TableErrorModel};
use sins_lab::montecarlo::paper_trials;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.get(1).map(String::as_str) == Some("mc") {
        let k: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(20_000);
        let c = PaperConditions {
            mode: Mode::Readings,
            ..Default::default()
        };
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .expect("pool");
        let t = Instant::now();
        pool.install(|| {
            black_box(paper_trials(
                &c,
                TableErrorModel::PerTurn,
                k,
                Method::Paper.into(),
            ))
            .expect("trials")
        });
        println!("mc: {:.0} trials/s", k as f64 / t.elapsed().as_secs_f64());
        return;
    }
    let simd = Simd::ALL
        .into_iter()
        .find(|s| args.get(1).map(String::as_str) == Some(s.name()))
        .unwrap_or_else(Simd::detect);
    let runs: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(100);
    let trials = 4096;
    let (cfg, fed) = paper_trials_readings(2018, trials).expect("readings");
    let all = flat_readings(&fed);
    let b = PaperBatch::new(cfg)
        .and_then(|b| b.with_simd(simd))
        .expect("batch");
    let mut out = vec![
        Err(ProcedureError::Incomplete {
            missing: b.tags()[0]
        });
        trials as usize
    ];
    let t = Instant::now();
    for _ in 0..runs {
        black_box(b.solve(black_box(&all), &mut out).expect("solve"));
    }
    let rate = (runs as u64 * trials) as f64 / t.elapsed().as_secs_f64();
    println!("{}: {rate:.0} trials/s", simd.name());
}
