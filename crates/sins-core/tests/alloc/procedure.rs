//! The two-vector method, the filters and the whole procedure — fed position by position and
//! finished, with both observation models — allocate nothing after construction.

use nalgebra::Vector3;
use sins_core::filters::{
    PositionAverager, PositionReading, StaticDetector, StaticDetectorConfig, TurnIntegrator,
};
use sins_core::prelude::*;
use sins_core::procedure::*;
use sins_testkit::alloc::allocations_of;
use sins_testkit::readings::{PaperReadings, Position, SensorErrors};

/// Exact readings of the paper's schedule with constant biases (the testkit's generator).
fn readings(cfg: &ProcedureConfig) -> Vec<(PositionTag, PositionReading)> {
    positions(cfg).map(|p| (p.tag, p.reading)).collect()
}

/// The paper's schedule's exact positions from a fixed start and sensor errors.
fn positions(cfg: &ProcedureConfig) -> impl Iterator<Item = Position> + '_ {
    let c0 = Attitude::from_euler(
        LocalFrame::Onhe,
        Euler::new(-90.0 * DEG, 0.1 * DEG, 0.2 * DEG),
    )
    .dcm();
    let errors = SensorErrors::new(
        Vector3::new(1.0, -1.0, 1.0) * 0.01 * DEG_PER_HOUR,
        Vector3::new(-1.0, 1.0, 1.0) * 2e-4 * G0,
        Vector3::zeros(),
    );
    PaperReadings::new(cfg, c0, errors, 60.0, |_| 0.0)
}

#[test]
fn procedure_allocates_nothing() {
    for model in [ObservationModel::Paper, ObservationModel::Consistent] {
        let cfg = {
            let mut cfg = ProcedureConfig::default();
            cfg.model = model;
            cfg.series3 = true;
            cfg
        };
        let input = readings(&cfg);
        let mut p = Procedure::new(cfg).unwrap();
        let n = allocations_of(|| {
            p.reset();
            for (tag, r) in &input {
                p.feed(*tag, r).unwrap();
            }
            p.finish().unwrap()
        });
        assert_eq!(n, 0, "{model:?}: {n} allocations");
    }
}

/// A navigation-grade datasheet's priors on every parameter, and a table prior.
fn datasheet_priors() -> Priors {
    let mut pr = Priors::none();
    pr.gyro_bias_rad_s = Some(0.01 * DEG_PER_HOUR);
    pr.gyro_scale = Some(5e-6);
    pr.gyro_misalignment_rad = Some(1e-5);
    pr.gyro_g_sensitivity_rad_s_per_m_s2 = Some(1e-9);
    pr.accel_bias_m_s2 = Some(25.0 * MICRO_G);
    pr.accel_scale = Some(2e-5);
    pr.accel_misalignment_rad = Some(1e-5);
    pr.table = Some(TablePrior::new(1e-4, 1e-4, 0.0));
    pr
}

/// The joint model (the default) with series 3 and the whole datasheet: quantization, priors
/// ([`datasheet_priors`]), slow gyro noise terms (bias instability, and a rate random walk of
/// `gyro_random_walk` \[rad/s/√s\]); no turn check.
fn datasheet_config(turns: TurnSource, gyro_random_walk: f64) -> ProcedureConfig {
    let mut cfg = ProcedureConfig::default();
    cfg.model = ObservationModel::Joint;
    cfg.series3 = true;
    cfg.turns = turns;
    cfg.turn_check_rtol = None;
    cfg.gyro_quantization_rad = 1.0 * ARCSEC;
    cfg.accel_quantization_m_s = 1e-5;
    cfg.priors = datasheet_priors();
    let mut g = TriadNoise::white(0.002 * DEG_PER_SQRT_HOUR);
    g.gauss_markov_sigma = 0.003 * DEG_PER_HOUR;
    g.gauss_markov_tau_s = HOUR;
    g.random_walk = gyro_random_walk;
    cfg.noise.gyro = g;
    cfg.noise.accel = TriadNoise::white(5.0 * MICRO_G_PER_SQRT_HZ);
    cfg
}

/// The joint model with the whole datasheet (priors on every term, a table prior, white and
/// slowly varying noise), commanded and gyro-measured turns, series 3, a caller-owned
/// workspace: nothing allocates from feeding to the result with its bound.
#[test]
fn joint_model_allocates_nothing() {
    for turns in [TurnSource::Commanded, TurnSource::Measured] {
        let cfg = datasheet_config(turns, 1e-9);
        // Measured turns: each position's exact turn of the commanded chain, its sensitivities
        // included (a turn of 3 s about that turn's own axis; the Earth's rotation over it is
        // in the data model, not in these readings, which the solve then fits as it can: it
        // converges). One Z turn for every position, as this test once fed, made it diverge.
        let input: Vec<_> = positions(&cfg)
            .map(|p| {
                let turn = p
                    .turn
                    .map(|t| synthetic_turn(&t.rotation, 3.0, &Vector3::new(0.0, 0.0, 9.8)));
                (p.tag, p.reading, turn)
            })
            .collect();
        let mut p = Procedure::new(cfg).unwrap();
        let mut ws = JointWorkspace::new();
        let n = allocations_of(|| {
            p.reset();
            for (tag, r, t) in &input {
                p.feed_with_turn(*tag, r, t.as_ref()).unwrap();
            }
            p.finish_in(&mut ws).unwrap()
        });
        assert_eq!(n, 0, "{turns:?}: {n} allocations");
        let cal = p.finish_in(&mut ws).unwrap();
        assert!(cal.crlb.is_some());
    }
}

#[test]
fn two_vector_and_filters_allocate_nothing() {
    let f = Vector3::new(0.1, 0.2, 9.8);
    let w = Vector3::new(3e-5, 1e-5, 6e-5);
    let cfg = TwoVectorConfig::default();
    assert_eq!(
        allocations_of(|| two_vector(&f, &w, LocalFrame::Ned, &cfg).unwrap()),
        0
    );
    let mut avg = PositionAverager::new();
    let mut det = StaticDetector::new(StaticDetectorConfig::default()).unwrap();
    let mut tint = TurnIntegrator::new();
    let n = allocations_of(|| {
        for k in 0..2000 {
            let t = f64::from(k) * 0.01;
            avg.push(t, 0.01, &(w * 0.01), &(f * 0.01)).unwrap();
            let _ = det.push(t, 0.01, &(w * 0.01), &(f * 0.01)).unwrap();
            tint.push(0.01, &(w * 0.01)).unwrap();
        }
        (avg.reading().unwrap(), det.finish(), tint.turn())
    });
    assert_eq!(n, 0);
}

/// The batch of the `Paper` model allocates nothing either: on every instruction set this CPU
/// has, for whole chunks of lanes, a remainder, and a spoiled trial the procedure takes over.
#[test]
fn paper_batch_allocates_nothing() {
    use sins_core::procedure::batch::PaperBatch;
    use sins_core::procedure::batch::Simd;
    let cfg = {
        let mut cfg = ProcedureConfig::default();
        cfg.model = ObservationModel::Paper;
        cfg
    };
    let one: Vec<PositionReading> = readings(&cfg).into_iter().map(|(_, r)| r).collect();
    let mut all: Vec<PositionReading> = (0..19).flat_map(|_| one.iter().copied()).collect();
    all[3 * one.len() + 4].duration_s = -1.0;
    let batch = PaperBatch::new(cfg).unwrap();
    let mut out = vec![
        Err(ProcedureError::Incomplete {
            missing: batch.tags()[0]
        });
        19
    ];
    for simd in Simd::ALL {
        let Ok(b) = batch.clone().with_simd(simd) else {
            continue;
        };
        let mut left = 0;
        let n = allocations_of(|| left = b.solve(&all, &mut out).unwrap());
        assert_eq!(n, 0, "{}", simd.name());
        assert_eq!(left, 1, "{}", simd.name());
        assert!(out[3].is_err() && out.iter().filter(|o| o.is_ok()).count() == 18);
    }
}

/// The batch of the joint model allocates nothing: on every instruction set this CPU has,
/// with the whole datasheet (priors, a table prior, slow noise terms), series 3, whole chunks
/// of lanes, a remainder, and an incomplete trial the procedure takes over.
#[test]
fn joint_batch_allocates_nothing() {
    use sins_core::procedure::batch::{JointBatch, JointBatchWorkspace, Simd};
    let cfg = datasheet_config(TurnSource::Commanded, 0.0);
    let input = readings(&cfg);
    let mut p = Procedure::new(cfg).unwrap();
    for (tag, r) in &input {
        p.feed(*tag, r).unwrap();
    }
    let mut procs = vec![p; 19];
    procs[4] = Procedure::new(cfg).unwrap();
    let batch = JointBatch::new(cfg).unwrap();
    let mut ws = Box::new(JointBatchWorkspace::new());
    let mut out = vec![
        Err(ProcedureError::Incomplete {
            missing: PositionTag::new(Series::One, 0)
        });
        19
    ];
    for simd in Simd::ALL {
        let Ok(b) = batch.clone().with_simd(simd) else {
            continue;
        };
        let mut left = 0;
        let n = allocations_of(|| left = b.finish(&procs, &mut ws, &mut out).unwrap());
        assert_eq!(n, 0, "{}", simd.name());
        assert!(out[4].is_err() && out.iter().filter(|o| o.is_ok()).count() == 18);
        if simd.lanes() > 1 {
            assert!(
                left < 19,
                "{}: every trial left to the procedure",
                simd.name()
            );
        }
    }
}
