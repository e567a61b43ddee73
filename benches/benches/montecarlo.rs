//! Monte Carlo trials per second of the paper's experiment at the readings level: one trial is
//! the draw, the dwell truth, the readings and the procedure (`calibrate_readings_level`).
//! Single thread and all cores (scoped threads over blocks of trials). `readings_only` is the
//! trial set-up alone (the readings of a built trial scenario, `for_each_level_reading`, no
//! procedure): what bounds the rate once the procedure is fast.
//!
//! `cargo bench -p sins-benches --bench montecarlo`

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use sins_benches::{all_cores, mc_run, paper_trial, procedure_config};
use sins_core::procedure::ObservationModel;
use sins_rig::sim::level::for_each_level_reading;

fn bench_mc(c: &mut Criterion) {
    let mut g = c.benchmark_group("monte_carlo");
    g.sample_size(10);
    for (name, model, trials) in [
        ("paper_model", ObservationModel::Paper, 400u64),
        ("consistent_model", ObservationModel::Consistent, 100u64),
    ] {
        g.throughput(Throughput::Elements(trials));
        for (threads, label) in [(1, "1_thread"), (all_cores(), "all_cores")] {
            g.bench_function(format!("{name}/readings_level/{label}"), |b| {
                b.iter(|| black_box(mc_run(2018, trials, threads, model).unwrap()))
            });
        }
    }
    let trials = 400u64;
    g.throughput(Throughput::Elements(trials));
    g.bench_function("readings_only/1_thread", |b| {
        b.iter_batched(
            || {
                (0..trials)
                    .map(|t| paper_trial(2018, t).0)
                    .collect::<Vec<_>>()
            },
            |scenarios| {
                let cfg = procedure_config(&scenarios[0], ObservationModel::Paper, false).unwrap();
                let mut acc = 0.0;
                for sc in &scenarios {
                    for_each_level_reading(sc, &cfg, |r| {
                        acc += r.reading.rate_rad_s.x;
                        Ok(())
                    })
                    .unwrap();
                }
                black_box(acc)
            },
            BatchSize::LargeInput,
        )
    });
    g.finish();
}

criterion_group!(benches, bench_mc);
criterion_main!(benches);
