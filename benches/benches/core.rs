//! sins-core kernels at the paper's sizes: two-vector alignment, Greville's pseudo-inverse,
//! the rank-revealing solves (Jacobi SVD, square-root accumulator, faer), the filters' per-sample
//! steps and the whole procedure from per-position readings (both models).
//!
//! `cargo bench -p sins-benches --bench core`

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use faer::Mat;
use nalgebra::{SMatrix, SVector, Vector3};
use sins_benches::{
    flat_readings, navigation_joint, noisy_readings, paper_h, paper_trials_readings,
    rerun_procedure, run_procedure, trial0,
};
use sins_core::filters::{StaticDetector, StaticDetectorConfig, TurnIntegrator};
use sins_core::frame::LocalFrame;
use sins_core::lsq::{
    default_tolerance, dynamic, greville, solve_batch, LsqConfig, SqrtInfoAccumulator,
};
use sins_core::procedure::batch::Simd;
use sins_core::procedure::batch::{JointBatch, JointBatchWorkspace, PaperBatch};
use sins_core::procedure::{
    JointWorkspace, ObservationModel, Procedure, ProcedureError, TurnSource,
};
use sins_core::two_vector::{two_vector, TwoVectorConfig};
use sins_rig::sim::level_noise::for_each_noisy_reading;

mod timed;

fn bench_two_vector(c: &mut Criterion) {
    let (_, fed) = trial0(ObservationModel::Paper, false);
    let r = fed[0].1;
    let tv = TwoVectorConfig::default();
    c.bench_function("two_vector/f64", |b| {
        b.iter(|| {
            two_vector(
                black_box(&r.specific_force_m_s2),
                black_box(&r.rate_rad_s),
                LocalFrame::Onhe,
                &tv,
            )
        })
    });
}

fn bench_lsq(c: &mut Criterion) {
    let (h1, h2, y1, y2) = paper_h();
    let mut g = c.benchmark_group("lsq");
    g.bench_function("greville/15x4", |b| {
        b.iter(|| greville(black_box(&h1), default_tolerance::<15, 4>()))
    });
    g.bench_function("greville/15x8", |b| {
        b.iter(|| greville(black_box(&h2), default_tolerance::<15, 8>()))
    });
    let cfg = LsqConfig::default();
    g.bench_function("jacobi_solve/15x4", |b| {
        b.iter(|| solve_batch(black_box(&h1), black_box(&y1), None, &cfg))
    });
    g.bench_function("jacobi_solve/15x8", |b| {
        b.iter(|| solve_batch(black_box(&h2), black_box(&y2), None, &cfg))
    });
    // Square-root accumulator: 15 rows rotated in (5 blocks of 3, as positions arrive), solved.
    g.bench_function("sqrt_info/15x8_accumulate", |b| {
        b.iter(|| {
            let mut acc = SqrtInfoAccumulator::<8>::new();
            for i in 0..5 {
                let hb: SMatrix<f64, 3, 8> = h2.fixed_rows::<3>(3 * i).into_owned();
                let yb: SVector<f64, 3> = y2.fixed_rows::<3>(3 * i).into_owned();
                acc.add_rows(black_box(&hb), &yb, None).unwrap();
            }
            acc
        })
    });
    let mut acc = SqrtInfoAccumulator::<8>::new();
    acc.add_rows(&h2, &y2, None).unwrap();
    g.bench_function("sqrt_info/8_solve", |b| {
        b.iter(|| black_box(&acc).solve(&cfg))
    });
    // The faer path (run-time sizes, allocates) at the same sizes.
    let f1 = Mat::from_fn(15, 4, |i, j| h1[(i, j)]);
    let f2 = Mat::from_fn(15, 8, |i, j| h2[(i, j)]);
    let (v1, v2): (Vec<f64>, Vec<f64>) =
        (y1.iter().copied().collect(), y2.iter().copied().collect());
    g.bench_function("faer_solve/15x4", |b| {
        b.iter(|| dynamic::solve_batch(black_box(f1.as_ref()), &v1, None, &cfg))
    });
    g.bench_function("faer_solve/15x8", |b| {
        b.iter(|| dynamic::solve_batch(black_box(f2.as_ref()), &v2, None, &cfg))
    });
    g.finish();
}

fn bench_filters(c: &mut Criterion) {
    let mut g = c.benchmark_group("filters");
    let dt = 0.01;
    let dth = Vector3::new(1e-7, 6e-7, 2e-7);
    let dv = Vector3::new(0.01, 0.098, -0.002);
    const N: u64 = 1000;
    g.throughput(Throughput::Elements(timed::AVERAGER_SAMPLES));
    g.bench_function("averager_push/1000", timed::averager);
    g.throughput(Throughput::Elements(N));
    g.bench_function("static_detector_push/1000", |b| {
        b.iter_batched(
            || StaticDetector::new(StaticDetectorConfig::default()).unwrap(),
            |mut d| {
                for k in 0..N {
                    black_box(d.push(k as f64 * dt, dt, black_box(&dth), &dv).unwrap());
                }
                d
            },
            BatchSize::SmallInput,
        )
    });
    g.bench_function("turn_integrator_push/1000", |b| {
        b.iter_batched(
            TurnIntegrator::new,
            |mut t| {
                for _ in 0..N {
                    t.push(dt, black_box(&dth)).unwrap();
                }
                t
            },
            BatchSize::SmallInput,
        )
    });
    g.finish();
}

fn bench_procedure(c: &mut Criterion) {
    let mut g = c.benchmark_group("procedure");
    for (id, model, measured) in [
        ("paper_model/from_readings", ObservationModel::Paper, false),
        (
            "consistent_model/from_readings",
            ObservationModel::Consistent,
            false,
        ),
        (
            "consistent_gyro_turns/from_readings",
            ObservationModel::Consistent,
            true,
        ),
    ] {
        let (cfg, fed) = trial0(model, measured);
        g.bench_function(id, |b| {
            b.iter(|| run_procedure(black_box(&cfg), black_box(&fed)))
        });
        // The same on one reused `Procedure` (`reset`, feed, finish): what a Monte Carlo loop
        // or flight software that aligns more than once pays per alignment.
        let mut p = Procedure::new(cfg).unwrap();
        g.bench_function(id.replace("from_readings", "reused"), |b| {
            b.iter(|| rerun_procedure(&mut p, black_box(&fed)))
        });
    }
    // The joint model (the default) with the navigation-grade datasheet: priors on every
    // constant error, white noise and bias instability correlated across positions, the
    // quanta; the noisy readings of one trial; one reused procedure and workspace.
    for (id, turns) in [
        (
            "joint_model/navigation_grade_commanded",
            TurnSource::Commanded,
        ),
        (
            "joint_model/navigation_grade_measured",
            TurnSource::Measured,
        ),
    ] {
        let (sc, cfg) = navigation_joint(turns);
        let fed = noisy_readings(&sc);
        let mut p = Procedure::new(cfg).unwrap();
        let mut ws = JointWorkspace::new();
        g.bench_function(id, |b| {
            b.iter(|| {
                p.reset();
                for (tag, r, turn) in black_box(&fed) {
                    p.feed_with_turn(*tag, r, turn.as_ref()).unwrap();
                }
                p.finish_in(&mut ws).unwrap()
            })
        });
    }
    g.finish();
}

/// The `Paper` model on 4096 trials of the paper's Monte Carlo (their readings built outside
/// the timed region) by `PaperBatch`, on every instruction set this CPU has, beside the same
/// trials through one reused `Procedure`; throughput in trials.
fn bench_paper_batch(c: &mut Criterion) {
    const TRIALS: u64 = 4096;
    let (cfg, fed) = paper_trials_readings(2018, TRIALS).unwrap();
    let all = flat_readings(&fed);
    let mut g = c.benchmark_group("procedure/paper_batch");
    g.throughput(Throughput::Elements(TRIALS));
    let mut p = Procedure::new(cfg).unwrap();
    g.bench_function("procedure_reused", |b| {
        b.iter(|| {
            for f in black_box(&fed) {
                black_box(rerun_procedure(&mut p, f).unwrap());
            }
        })
    });
    let batch = PaperBatch::new(cfg).unwrap();
    let mut out = vec![
        Err(ProcedureError::Incomplete {
            missing: batch.tags()[0]
        });
        TRIALS as usize
    ];
    for simd in Simd::ALL {
        let Ok(b) = batch.clone().with_simd(simd) else {
            continue;
        };
        g.bench_function(simd.name(), |bn| {
            bn.iter(|| b.solve(black_box(&all), &mut out).unwrap())
        });
    }
    g.finish();
}

/// The joint model (the default) on 512 trials of the navigation-grade paper scenario
/// (commanded turns; each trial's noisy readings fed outside the timed region) by
/// `JointBatch`, on every instruction set this CPU has, beside the same procedures finished one
/// by one with one reused workspace; throughput in trials.
fn bench_joint_batch(c: &mut Criterion) {
    const TRIALS: u64 = 512;
    let (sc, cfg) = navigation_joint(TurnSource::Commanded);
    let procs: Vec<Procedure> = (0..TRIALS)
        .map(|k| {
            let mut p = Procedure::new(cfg).unwrap();
            for_each_noisy_reading(&sc.with_trial(k), |r| {
                p.feed_with_turn(r.tag, &r.reading, r.turn.as_ref())?;
                Ok(())
            })
            .unwrap();
            p
        })
        .collect();
    let mut g = c.benchmark_group("procedure/joint_batch");
    g.throughput(Throughput::Elements(TRIALS));
    let mut one = JointWorkspace::new();
    g.bench_function("procedure_reused", |b| {
        b.iter(|| {
            for p in black_box(&procs) {
                black_box(p.finish_in(&mut one).unwrap());
            }
        })
    });
    let batch = JointBatch::new(cfg).unwrap();
    let mut ws = Box::new(JointBatchWorkspace::new());
    let mut out = vec![
        Err(ProcedureError::Incomplete {
            missing: sins_core::procedure::PositionTag::new(sins_core::procedure::Series::One, 0)
        });
        TRIALS as usize
    ];
    for simd in Simd::ALL {
        let Ok(b) = batch.clone().with_simd(simd) else {
            continue;
        };
        g.bench_function(simd.name(), |bn| {
            bn.iter(|| b.finish(black_box(&procs), &mut ws, &mut out).unwrap())
        });
    }
    g.finish();
}

criterion_group!(
    benches,
    bench_two_vector,
    bench_lsq,
    bench_filters,
    bench_procedure,
    bench_paper_batch,
    bench_joint_batch
);
criterion_main!(benches);
