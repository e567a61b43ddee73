//! Monte Carlo trials per second of the paper's experiment at the readings level: one trial is
//! the draw, the dwell truth, the readings and the procedure (`calibrate_readings_level`).
//! Single thread and all cores (scoped threads over blocks of trials).
//!
//! `cargo bench -p sins-benches --bench montecarlo`

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use sins_benches::{all_cores, mc_run};
use sins_core::procedure::ObservationModel;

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
    g.finish();
}

criterion_group!(benches, bench_mc);
criterion_main!(benches);
