//! The hot paths of the README's performance table in one criterion run, for the table of
//! measured time against the arithmetic bound in docs/performance.md ("Against the bound"):
//! two-vector alignment, Greville's pseudo-inverse (15×8), the `Paper` procedure from readings,
//! the joint solve from readings, the simulator per sample, the filters per sample and the
//! Kalman alignment per sample, one core.
//!
//! `cargo bench -p sins-benches --bench bounds -- --warm-up-time 1 --measurement-time 3`

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use nalgebra::Vector3;
use sins_benches::{
    all_errors_scenario, navigation_joint, noisy_readings, paper_h, paper_trial, rerun_procedure,
    trial0,
};
use sins_core::align::{AlignConfig, AlignMethod, Aligner};
use sins_core::attitude::{Attitude, Euler};
use sins_core::filters::TurnIntegrator;
use sins_core::frame::{LocalFrame, Site};
use sins_core::lsq::{default_tolerance, greville};
use sins_core::procedure::batch::{JointBatch, JointBatchWorkspace};
use sins_core::procedure::{
    Calibration, JointWorkspace, ObservationModel, PositionTag, Procedure, ProcedureError, Series,
    TurnSource,
};
use sins_core::two_vector::{two_vector, TwoVectorConfig};
use sins_core::units::DEG;
use sins_rig::prelude::*;
use sins_rig::sim::level_noise::for_each_noisy_reading;

mod timed;

fn bench_bounds(c: &mut Criterion) {
    let mut g = c.benchmark_group("bounds");
    // Two-vector alignment on the first reading of trial 0.
    let (cfg, fed) = trial0(ObservationModel::Paper, false);
    let r = fed[0].1;
    let tv = TwoVectorConfig::default();
    g.bench_function("two_vector", |b| {
        b.iter(|| {
            two_vector(
                black_box(&r.specific_force_m_s2),
                black_box(&r.rate_rad_s),
                LocalFrame::Onhe,
                &tv,
            )
        })
    });
    // Greville's pseudo-inverse of eq. (13)'s 15×8 design.
    let (_, h2, _, _) = paper_h();
    g.bench_function("greville_15x8", |b| {
        b.iter(|| greville(black_box(&h2), default_tolerance::<15, 8>()))
    });
    // The Paper procedure from the ten readings, one reused `Procedure`.
    let mut p = Procedure::new(cfg).unwrap();
    g.bench_function("paper_procedure", |b| {
        b.iter(|| rerun_procedure(&mut p, black_box(&fed)))
    });
    // The joint solve from one trial's noisy readings, navigation grade, commanded turns.
    let (sc, jcfg) = navigation_joint(TurnSource::Commanded);
    let jfed = noisy_readings(&sc);
    let mut jp = Procedure::new(jcfg).unwrap();
    let mut ws = JointWorkspace::new();
    g.bench_function("joint_solve", |b| {
        b.iter(|| {
            jp.reset();
            for (tag, r, turn) in black_box(&jfed) {
                jp.feed_with_turn(*tag, r, turn.as_ref()).unwrap();
            }
            jp.finish_in(&mut ws).unwrap()
        })
    });
    // The same solve of 64 trials in SIMD lanes (`JointBatch`, the instruction set this CPU
    // runs best), per trial: the procedures fed outside the timed region.
    let procs: Vec<Procedure> = (0..64)
        .map(|k| {
            let mut p = Procedure::new(jcfg).unwrap();
            for_each_noisy_reading(&sc.with_trial(k), |r| {
                p.feed_with_turn(r.tag, &r.reading, r.turn.as_ref())?;
                Ok(())
            })
            .unwrap();
            p
        })
        .collect();
    let batch = JointBatch::new(jcfg).unwrap();
    let mut bws = Box::new(JointBatchWorkspace::new());
    let mut out: Vec<Result<Calibration, ProcedureError>> = (0..64)
        .map(|_| {
            Err(ProcedureError::Incomplete {
                missing: PositionTag::new(Series::One, 0),
            })
        })
        .collect();
    g.throughput(Throughput::Elements(64));
    g.bench_function("joint_solve_lanes_per_trial", |b| {
        b.iter(|| batch.finish(black_box(&procs), &mut bws, &mut out).unwrap())
    });
    // The simulator per sample: the main job's scenario (trial 0 of the paper's Monte Carlo, no
    // noise, 31 % of the samples in turns) with the table state, and the simulator bench's
    // scenario with every error term (noise, quantization, wobble) without the truth.
    let (psc, _) = paper_trial(2018, 0);
    let n = Simulator::new(&psc).unwrap().n_samples();
    g.throughput(Throughput::Elements(n));
    g.bench_function("simulator_paper_per_sample", |b| {
        timed::with_table_state(b, &psc)
    });
    let asc = all_errors_scenario(100.0);
    let n = Simulator::new(&asc).unwrap().n_samples();
    g.throughput(Throughput::Elements(n));
    g.bench_function("simulator_all_errors_per_sample", |b| {
        timed::samples_only(b, &asc)
    });
    // `sins mc --samples`'s scenario: the paper's schedule with the navigation grade (12
    // normal draws per sample: white noise and Gauss–Markov drive of both triads; both
    // quantized), samples with the table state.
    let nsc = Scenario::paper(ImuErrors::navigation_grade(), PaperSchedule::default());
    let n = Simulator::new(&nsc).unwrap().n_samples();
    g.throughput(Throughput::Elements(n));
    g.bench_function("simulator_navigation_per_sample", |b| {
        timed::with_table_state(b, &nsc)
    });
    // One exact standard normal (xoshiro256++ and the ziggurat): the simulator's unit of
    // noise.
    const DRAWS: u64 = 10_000;
    g.throughput(Throughput::Elements(DRAWS));
    g.bench_function("standard_normal_per_draw", |b| {
        let mut rng = sins_rig::noise::NoiseRng::from_state([1, 2, 3, 4]);
        b.iter(|| {
            let mut acc = 0.0;
            for _ in 0..DRAWS {
                acc += rng.standard_normal();
            }
            black_box(acc)
        })
    });
    // The averager over a whole dwell of the paper's schedule (60 s at 100 Hz): past its 10th
    // batch the samples' moments are no longer updated (`averager_per_sample`, 10 s, is all
    // before that point).
    const DWELL: u64 = 6000;
    g.throughput(Throughput::Elements(DWELL));
    g.bench_function("averager_dwell_60s_per_sample", |b| {
        let dt = 0.01;
        let dth = Vector3::new(1e-7, 6e-7, 2e-7);
        let dv = Vector3::new(0.01, 0.098, -0.002);
        b.iter_batched(
            sins_core::filters::PositionAverager::new,
            |mut a| {
                for k in 0..DWELL {
                    a.push(k as f64 * dt, dt, black_box(&dth), &dv).unwrap();
                }
                a
            },
            BatchSize::SmallInput,
        )
    });
    // The filters per sample: the averager of a dwell and the turn integrator.
    const N: u64 = 1000;
    let dt = 0.01;
    let dth_turn = Vector3::new(1e-7, 6e-7, 1.7e-3);
    let dv = Vector3::new(0.01, 0.098, -0.002);
    g.throughput(Throughput::Elements(timed::AVERAGER_SAMPLES));
    g.bench_function("averager_per_sample", timed::averager);
    g.throughput(Throughput::Elements(N));
    g.bench_function("turn_integrator_per_sample", |b| {
        b.iter_batched(
            TurnIntegrator::new,
            |mut t| {
                for _ in 0..N {
                    t.push_increments(dt, black_box(&dth_turn), &dv).unwrap();
                }
                t
            },
            BatchSize::SmallInput,
        )
    });
    // The Kalman alignment per sample (inertial coarse phase, then the 12-state filter) on a
    // noise-free fixed base, 100 s at 100 Hz (the Kalman method needs 90 s).
    let site = Site::new(34.246 * DEG, 380.0).unwrap();
    let frame = LocalFrame::Ned;
    let att = Attitude::from_euler(frame, Euler::new(90.6 * DEG, 0.9 * DEG, 0.35 * DEG));
    let (w, f) = (
        att.dcm() * site.earth_rate(frame),
        att.dcm() * site.specific_force(frame),
    );
    let mut acfg = AlignConfig::default();
    acfg.frame = frame;
    const M: u64 = 10_000;
    g.throughput(Throughput::Elements(M));
    g.bench_function("kalman_alignment_per_sample", |b| {
        b.iter(|| {
            let mut a = Aligner::new(site, acfg).unwrap();
            for _ in 0..M {
                a.push(dt, black_box(&(w * dt)), black_box(&(f * dt)))
                    .unwrap();
            }
            a.finish_with(AlignMethod::Kalman)
                .unwrap()
                .euler
                .heading_rad
        })
    });
    g.finish();
}

criterion_group!(benches, bench_bounds);
criterion_main!(benches);
