//! Simulator throughput: samples per second with every error term on.
//!
//! `cargo bench -p sins-benches --bench simulator`

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use sins_benches::all_errors_scenario as all_errors;
use sins_rig::prelude::*;

mod timed;

fn bench_simulator(c: &mut Criterion) {
    let mut g = c.benchmark_group("simulator");
    for (id, sc) in [
        ("all_errors_100hz", all_errors(100.0)),
        ("all_errors_2khz", all_errors(2000.0)),
        (
            "errors_off_100hz",
            Scenario {
                imu: ImuErrors::none(),
                ..all_errors(100.0)
            },
        ),
    ] {
        let n = Simulator::new(&sc).unwrap().n_samples();
        g.throughput(Throughput::Elements(n));
        g.sample_size(10);
        g.bench_function(id, |b| {
            b.iter_batched(
                || Simulator::new(&sc).unwrap(),
                |sim| {
                    let mut acc = 0.0;
                    for (s, t) in sim {
                        acc += s.dtheta_rad.x + s.dv_m_s.y + t.attitude.dcm()[(0, 0)];
                    }
                    black_box(acc)
                },
                BatchSize::LargeInput,
            )
        });
    }
    // Samples only (no truth), the path a consumer of IMU data alone takes.
    let sc = all_errors(100.0);
    g.throughput(Throughput::Elements(
        Simulator::new(&sc).unwrap().n_samples(),
    ));
    g.bench_function("all_errors_100hz_samples_only", |b| {
        timed::samples_only(b, &sc)
    });
    g.finish();
}

criterion_group!(benches, bench_simulator);
criterion_main!(benches);
