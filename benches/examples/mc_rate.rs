//! Monte Carlo trials per second of the paper's experiment at the readings level
//! (`calibrate_readings_level`: trial draw, dwell truth, readings, procedure), single thread and
//! all cores; the same through `sins_lab::montecarlo::paper_trials` (what `sins paper` and
//! `sins_py.monte_carlo` run: the Paper model in SIMD lanes, per-turn table errors; the
//! `paper_lanes_*` fields); the trial set-up alone (`readings_only_trials_per_s_1`: the readings of built
//! trial scenarios, no procedure), and the Rust time of the two-vector batch that `compare.py`
//! calls from Python.
//! Prints one JSON object.
//!
//! `cargo run --release -p sins-benches --example mc_rate -- [trials] [batch]`

use std::hint::black_box;
use std::time::Instant;

use nalgebra::Vector3;
use sins_benches::{
    all_cores, flat_readings, mc_run, paper_trial, paper_trials_readings, procedure_config,
};
use sins_core::frame::LocalFrame;
use sins_core::procedure::batch::PaperBatch;
use sins_core::procedure::{ObservationModel, ProcedureError};
use sins_core::two_vector::{two_vector, TwoVectorConfig};
use sins_lab::experiment::{Method, Mode, PaperConditions, TableErrorModel};
use sins_lab::montecarlo::paper_trials;
use sins_rig::sim::level::for_each_level_reading;

fn rate(trials: u64, threads: usize, model: ObservationModel) -> f64 {
    mc_run(7, trials.min(50), threads, model).expect("warm-up");
    let t = Instant::now();
    black_box(mc_run(2018, trials, threads, model).expect("Monte Carlo"));
    trials as f64 / t.elapsed().as_secs_f64()
}

/// Trials/s of `paper_trials` (readings level, Paper model only, per-turn table errors) on a
/// pool of `threads` threads.
fn lanes_rate(trials: u64, threads: usize) -> f64 {
    let c = PaperConditions {
        mode: Mode::Readings,
        ..Default::default()
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool");
    let sel = Method::Paper.into();
    pool.install(|| {
        paper_trials(&c, TableErrorModel::PerTurn, trials.min(500), sel).expect("warm-up");
        let t = Instant::now();
        black_box(paper_trials(&c, TableErrorModel::PerTurn, trials, sel).expect("Monte Carlo"));
        trials as f64 / t.elapsed().as_secs_f64()
    })
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let trials: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(4000);
    let batch: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(100_000);
    let cores = all_cores();
    let mut fields = vec![
        format!("\"trials\": {trials}"),
        format!("\"cores\": {cores}"),
    ];
    for (name, model) in [
        ("paper", ObservationModel::Paper),
        ("consistent", ObservationModel::Consistent),
    ] {
        let n = if model == ObservationModel::Paper {
            trials
        } else {
            trials / 4
        };
        fields.push(format!(
            "\"{name}_trials_per_s_1\": {:.1}",
            rate(n, 1, model)
        ));
        fields.push(format!(
            "\"{name}_trials_per_s_all\": {:.1}",
            rate(n, cores, model)
        ));
    }
    fields.push(format!(
        "\"paper_lanes_trials_per_s_1\": {:.1}",
        lanes_rate(trials, 1)
    ));
    fields.push(format!(
        "\"paper_lanes_trials_per_s_all\": {:.1}",
        lanes_rate(trials, cores)
    ));
    // The trial set-up alone: the readings of built trial scenarios, no procedure.
    let scenarios: Vec<_> = (0..trials).map(|t| paper_trial(2018, t).0).collect();
    let cfg = procedure_config(&scenarios[0], ObservationModel::Paper, false).expect("config");
    // The Paper model alone in SIMD lanes (`PaperBatch`) on the readings of those trials.
    let all = flat_readings(&paper_trials_readings(2018, trials).expect("readings").1);
    let paper = PaperBatch::new(cfg).expect("batch");
    let mut out = vec![
        Err(ProcedureError::Incomplete {
            missing: paper.tags()[0]
        });
        scenarios.len()
    ];
    let mut best = f64::INFINITY;
    for _ in 0..3 {
        let t = Instant::now();
        black_box(paper.solve(black_box(&all), &mut out).expect("batch"));
        best = best.min(t.elapsed().as_secs_f64());
    }
    fields.push(format!(
        "\"paper_batch_trials_per_s_1\": {:.1}",
        scenarios.len() as f64 / best
    ));
    fields.push(format!("\"paper_batch_simd\": \"{}\"", paper.simd().name()));
    let t = Instant::now();
    let mut acc = 0.0;
    for sc in &scenarios {
        for_each_level_reading(sc, &cfg, |r| {
            acc += r.reading.rate_rad_s.x;
            Ok(())
        })
        .expect("readings");
    }
    black_box(acc);
    fields.push(format!(
        "\"readings_only_trials_per_s_1\": {:.1}",
        trials as f64 / t.elapsed().as_secs_f64()
    ));
    // The same inputs compare.py gives sins_py.two_vector: f = (1e-3 k, 9.8, 0), w = (3.6e-5,
    // 6.3e-5, 1e-6 k) for k = 0..batch (mod 100).
    let f: Vec<Vector3<f64>> = (0..batch)
        .map(|k| Vector3::new(1e-3 * (k % 100) as f64, 9.8, 0.0))
        .collect();
    let w: Vec<Vector3<f64>> = (0..batch)
        .map(|k| Vector3::new(3.6e-5, 6.3e-5, 1e-6 * (k % 100) as f64))
        .collect();
    let cfg = TwoVectorConfig::default();
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let t = Instant::now();
        let mut out = Vec::with_capacity(batch);
        for k in 0..batch {
            out.push(
                two_vector(&f[k], &w[k], LocalFrame::Onhe, &cfg)
                    .expect("two-vector")
                    .dcm(),
            );
        }
        black_box(&out);
        best = best.min(t.elapsed().as_secs_f64());
    }
    fields.push(format!("\"two_vector_batch\": {batch}"));
    fields.push(format!("\"two_vector_batch_rust_s\": {best:.6e}"));
    println!("{{{}}}", fields.join(", "));
}
