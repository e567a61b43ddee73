//! Alignment of the whole real record `psins-lasergyro/lasergyro.imu` (1847 s, 184,718 samples
//! at 100 Hz) single-threaded, streaming sample by sample: the Kalman method (inertial coarse
//! phase, then the 12-state zero-velocity filter) and, for comparison, the inertial and
//! two-vector methods alone. Target: the Kalman method in ≤ 50 ms.
//!
//! The record is read from `$SINS_DATA_DIR` (default `../shared/data` from the repository
//! root) before the timing; without it the bench aligns a synthetic record of the same length,
//! rate and attitude (a fixed base with navigation-grade noise, seeded).
//!
//! `cargo bench -p sins-benches --bench align`

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use nalgebra::{Matrix3, Vector3};
use sins_core::align::{AlignConfig, AlignMethod, Aligner};
use sins_core::prelude::*;

/// (dθ \[rad\], dv \[m/s\]) per sample in (forward, left, up) axes.
type Samples = Vec<(Vector3<f64>, Vector3<f64>)>;

const TS_S: f64 = 0.01;

/// The record's samples, its site and where they came from.
fn record() -> (Samples, Site, &'static str) {
    let dir = std::env::var_os("SINS_DATA_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data"));
    match std::fs::read_to_string(dir.join("psins-lasergyro/lasergyro.imu")) {
        Ok(text) => {
            let (s, lat, h) = parse_psins(&text);
            (s, Site::new(lat, h).unwrap(), "lasergyro")
        }
        Err(_) => {
            let site = Site::new(34.246 * DEG, 380.0).unwrap();
            (synthetic(&site, 184_718), site, "synthetic")
        }
    }
}

/// The PSINS text format: `%` comments, three header rows (attitude; lat lon h t0 ts g; LSBs),
/// then six integers per sample; sensor axes right, forward, up.
fn parse_psins(text: &str) -> (Samples, f64, f64) {
    let flu_from_rfu = Matrix3::new(0.0, 1.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 1.0);
    let mut header: Vec<Vec<f64>> = Vec::new();
    let mut out = Vec::with_capacity(184_718);
    let (mut lg, mut la) = (Vector3::zeros(), Vector3::zeros());
    for line in text.lines().map(str::trim) {
        if line.is_empty() || line.starts_with('%') {
            continue;
        }
        let v: Vec<f64> = line
            .split_whitespace()
            .map(|x| x.parse().unwrap())
            .collect();
        if header.len() < 3 {
            header.push(v);
            if header.len() == 3 {
                lg = Vector3::new(header[2][0], header[2][1], header[2][2]) * ARCSEC;
                la = Vector3::new(header[2][3], header[2][4], header[2][5]) * (1e-6 * header[1][5]);
            }
            continue;
        }
        let dth = Vector3::new(v[0], v[1], v[2]).component_mul(&lg);
        let dv = Vector3::new(v[3], v[4], v[5]).component_mul(&la);
        out.push((flu_from_rfu * dth, flu_from_rfu * dv));
    }
    (out, header[1][0] * DEG, header[1][2])
}

/// A fixed base at heading 90.6° with white noise of 0.002 deg/√h and 5 µg/√Hz (xorshift +
/// Box–Muller, seeded).
fn synthetic(site: &Site, n: usize) -> Samples {
    let frame = LocalFrame::Ned;
    let att = Attitude::from_euler(frame, Euler::new(90.6 * DEG, 0.9 * DEG, 0.35 * DEG));
    let (w, f) = (
        att.dcm() * site.earth_rate(frame),
        att.dcm() * site.specific_force(frame),
    );
    let mut s: u64 = 0x2545_F491_4F6C_DD1D;
    let mut uniform = move || {
        s ^= s >> 12;
        s ^= s << 25;
        s ^= s >> 27;
        ((s.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    let mut normal = move || {
        let (u1, u2) = (uniform(), uniform());
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    };
    let mut v3 = move || Vector3::new(normal(), normal(), normal());
    let (arw, vrw) = (0.002 * DEG_PER_SQRT_HOUR, 5.0 * MICRO_G_PER_SQRT_HZ);
    (0..n)
        .map(|_| {
            (
                w * TS_S + v3() * (arw * TS_S.sqrt()),
                f * TS_S + v3() * (vrw * TS_S.sqrt()),
            )
        })
        .collect()
}

fn align(samples: &Samples, site: Site, cfg: AlignConfig, method: AlignMethod) -> f64 {
    let mut a = Aligner::new(site, cfg).unwrap();
    for (dth, dv) in samples {
        black_box(a.push(TS_S, black_box(dth), black_box(dv)).unwrap());
    }
    a.finish_with(method).unwrap().euler.heading_rad
}

fn bench_align(c: &mut Criterion) {
    let (samples, site, source) = record();
    let mut g = c.benchmark_group("align");
    g.throughput(Throughput::Elements(samples.len() as u64));
    g.sample_size(20);
    let mut cfg = AlignConfig::default();
    cfg.frame = LocalFrame::Ned;
    println!(
        "{source}: {} samples, Kalman heading {:.4}°",
        samples.len(),
        align(&samples, site, cfg, AlignMethod::Kalman) / DEG
    );
    g.bench_function(format!("kalman/{source}_1847s"), |b| {
        b.iter(|| align(&samples, site, cfg, AlignMethod::Kalman))
    });
    let mut inertial = cfg;
    inertial.method = AlignMethod::Inertial;
    g.bench_function(format!("inertial/{source}_1847s"), |b| {
        b.iter(|| align(&samples, site, inertial, AlignMethod::Inertial))
    });
    let mut tv = cfg;
    tv.method = AlignMethod::TwoVector;
    g.bench_function(format!("two_vector_and_inertial/{source}_1847s"), |b| {
        b.iter(|| align(&samples, site, tv, AlignMethod::TwoVector))
    });
    g.finish();
}

criterion_group!(benches, bench_align);
criterion_main!(benches);
