//! The Allan deviation of an hour at 1 kHz, six channels (3.6 M samples): the streaming
//! accumulation alone, and with the analysis (EDF, confidence intervals, the noise fits).
//! Target (issue 25 item 7): ≤ 1 s on one core.
//!
//! `cargo bench -p sins-benches --bench allan`

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use sins_rig::allan::{AllanAccumulator, AllanConfig, ImuAllan};
use sins_rig::noise::NoiseRng;

/// An hour at 1 kHz: Δθ, Δv of white noise on a constant rate and specific force (seeded).
fn record() -> Vec<[f64; 6]> {
    let dt = 1e-3;
    let mut rng = NoiseRng::from_state([25, 7, 1, 1]);
    (0..3_600_000)
        .map(|_| {
            let mut s = [0.0; 6];
            for (k, v) in s.iter_mut().enumerate() {
                let (mean, sd) = if k < 3 { (7e-5, 1e-5) } else { (9.8, 1e-3) };
                *v = (mean + sd * rng.standard_normal()) * dt;
            }
            s
        })
        .collect()
}

fn curves(rec: &[[f64; 6]]) -> sins_rig::allan::AllanCurves {
    let dt = 1e-3;
    let mut acc = AllanAccumulator::new(6, AllanConfig::default()).unwrap();
    for (i, s) in rec.iter().enumerate() {
        acc.push((i + 1) as f64 * dt, dt, s).unwrap();
    }
    acc.finish().unwrap()
}

fn bench_allan(c: &mut Criterion) {
    let rec = record();
    let mut g = c.benchmark_group("allan");
    g.sample_size(10);
    g.throughput(Throughput::Elements(rec.len() as u64));
    g.bench_function("oadev_octave/1h_1khz_6ch", |b| {
        b.iter(|| black_box(curves(&rec)))
    });
    g.bench_function("oadev_edf_ci_fit/1h_1khz_6ch", |b| {
        b.iter(|| {
            let r = ImuAllan::from_curves(curves(&rec), Default::default()).unwrap();
            black_box(r.gyro.map(|f| f.noise_density.value))
        })
    });
    let cv = curves(&rec);
    g.throughput(Throughput::Elements(1));
    g.bench_function("edf_ci_fit_only/6ch", |b| {
        b.iter(|| black_box(ImuAllan::from_curves(cv.clone(), Default::default()).unwrap()))
    });
    g.finish();
}

criterion_group!(benches, bench_allan);
criterion_main!(benches);
