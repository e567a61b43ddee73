//! Simulator throughput: samples per second with every error term on.
//!
//! `cargo bench -p sins-benches --bench simulator`

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use sins_rig::prelude::*;

/// The paper's schedule (dwells of 60 s, series 3) with a tactical-grade IMU (every IMU term on:
/// turn-on constants, white noise, Gauss–Markov, random walk, g-sensitivity, quantization) and
/// every turntable error on.
fn all_errors(rate_hz: f64) -> Scenario {
    let mut sc = Scenario::paper(
        ImuErrors::tactical_grade(),
        PaperSchedule {
            dwell_s: 60.0,
            series3: true,
            ..Default::default()
        },
    );
    sc.imu.accel.random_walk = 1e-7;
    sc.turntable.errors = TurntableErrors {
        per_turn_sigma_rad: 1e-4,
        encoder_sigma_rad: 2e-5,
        scale_error: 1e-4,
        fixed_turn_errors_rad: vec![1e-4; 13],
        axis_misalignment_rad: [[1e-4, -1e-4], [5e-5, 0.0], [-1e-4, 2e-4]],
        wobble_amplitude_rad: 1e-5,
    };
    sc.turntable.base_misleveling_rad = [1e-3, -5e-4];
    sc.sample_rate_hz = rate_hz;
    sc.seed = 1;
    sc
}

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
        b.iter_batched(
            || Simulator::new(&sc).unwrap(),
            |mut sim| {
                let mut acc = 0.0;
                while let Some(s) = sim.next_sample() {
                    acc += s.dtheta_rad.x + s.dv_m_s.y;
                }
                black_box(acc)
            },
            BatchSize::LargeInput,
        )
    });
    g.finish();
}

criterion_group!(benches, bench_simulator);
criterion_main!(benches);
