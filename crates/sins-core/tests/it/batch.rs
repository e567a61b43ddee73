//! `procedure::batch::PaperBatch` against the procedure it stands for: every lane width gives
//! the scalar path's bits, and those are `Procedure`'s own bits — the estimates, their σ, the
//! attitudes — and every error is `Procedure`'s own.

use nalgebra::Vector3;
use proptest::prelude::*;
use sins_core::filters::PositionReading;
use sins_core::prelude::*;
use sins_core::procedure::batch::Simd;
use sins_core::procedure::batch::{BatchCalibration, PaperBatch};
use sins_core::procedure::*;
use sins_testkit::gen::SplitMix64;
use sins_testkit::readings::{PaperReadings, SensorErrors};

/// `trials` trials of `cfg`'s schedule: a random heading and tilt, the paper's error sizes
/// drawn uniformly, per-turn table errors of ±1 mrad, white noise on the means with its
/// standard errors, and (with `quantize`) the standard errors of a quantized record.
fn trials(cfg: &ProcedureConfig, trials: usize, seed: u64) -> Vec<PositionReading> {
    let mut d = SplitMix64(seed);
    let mut out = Vec::new();
    for _ in 0..trials {
        let euler = Euler::new(
            -90.0 * DEG + 20.0 * DEG * d.signed(),
            0.5 * DEG * d.signed(),
            0.5 * DEG * d.signed(),
        );
        let c0 = Attitude::from_euler(LocalFrame::Onhe, euler).dcm();
        let errors = SensorErrors::new(
            Vector3::new(d.signed(), d.signed(), d.signed()) * 0.01 * DEG_PER_HOUR,
            Vector3::new(d.signed(), d.signed(), d.signed()) * 2e-4 * G0,
            Vector3::new(d.signed(), d.signed(), d.signed()) * 1e-4,
        );
        let te: Vec<f64> = (0..3 * MAX_POSITIONS).map(|_| 1e-3 * d.signed()).collect();
        for p in PaperReadings::new(cfg, c0, errors, 60.0, |k| te[k]) {
            let mut r = p.reading;
            let (sw, sa) = (1e-4 * DEG_PER_HOUR, 1e-6 * G0);
            r.rate_rad_s += Vector3::new(d.signed(), d.signed(), d.signed()) * sw;
            r.specific_force_m_s2 += Vector3::new(d.signed(), d.signed(), d.signed()) * sa;
            r.rate_std_err_rad_s = Vector3::repeat(sw * (1.0 + 0.2 * d.signed()));
            r.specific_force_std_err_m_s2 = Vector3::repeat(sa * (1.0 + 0.2 * d.signed()));
            out.push(r);
        }
    }
    out
}

fn by_procedure(b: &PaperBatch, r: &[PositionReading]) -> Result<BatchCalibration, ProcedureError> {
    let tags = b.tags();
    Procedure::run(*b.config(), tags.iter().zip(r).map(|(t, r)| (*t, *r, None)))
        .map(|c| BatchCalibration::from(&c))
}

/// The results, and how many trials the batch left to the procedure.
fn solve(
    b: &PaperBatch,
    r: &[PositionReading],
) -> (Vec<Result<BatchCalibration, ProcedureError>>, usize) {
    let k = r.len() / b.positions_per_trial();
    let mut out = vec![
        Err(ProcedureError::Incomplete {
            missing: b.tags()[0]
        });
        k
    ];
    let scalar = b.solve(r, &mut out).unwrap();
    (out, scalar)
}

/// The largest difference of the estimates in units of the configured scales, and of the DCM
/// entries; panics where observability or σ's finiteness differ.
fn compare(a: &BatchCalibration, b: &BatchCalibration, cfg: &ProcedureConfig) -> (f64, f64) {
    let s = &cfg.scales;
    let mut worst: f64 = 0.0;
    for (ea, eb, size) in [
        (&a.gyro_bias_rad_s, &b.gyro_bias_rad_s, s.gyro_bias_rad_s),
        (&a.accel_bias_m_s2, &b.accel_bias_m_s2, s.accel_bias_m_s2),
        (&a.accel_scale, &b.accel_scale, s.accel_scale),
    ] {
        for j in 0..3 {
            assert_eq!(ea[j].observable, eb[j].observable, "observability {j}");
            assert_eq!(ea[j].value.is_some(), eb[j].value.is_some());
            if let (Some(x), Some(y)) = (ea[j].value, eb[j].value) {
                worst = worst.max((x - y).abs() / size);
                worst = worst.max((ea[j].std_dev - eb[j].std_dev).abs() / eb[j].std_dev);
            } else {
                assert_eq!(ea[j].std_dev, eb[j].std_dev);
            }
        }
    }
    assert_eq!(a.attitude.frame(), b.attitude.frame());
    let dcm = (a.attitude.dcm() - b.attitude.dcm()).amax();
    let raw = (a.two_vector_attitude.dcm() - b.two_vector_attitude.dcm()).amax();
    (worst, dcm.max(raw))
}

fn configs() -> Vec<ProcedureConfig> {
    let paper = {
        let mut cfg = ProcedureConfig::default();
        cfg.model = ObservationModel::Paper;
        cfg
    };
    vec![
        paper,
        {
            let mut cfg = paper;
            cfg.series3 = true;
            cfg.output_frame = LocalFrame::Ned;
            cfg
        },
        {
            let mut cfg = paper;
            cfg.n_turns = 8;
            cfg.delta_rad = core::f64::consts::PI / 9.0;
            cfg.gyro_quantization_rad = 1e-7;
            cfg.accel_quantization_m_s = 1e-5;
            cfg
        },
        {
            // A white-noise density and quanta: the standard errors' floor and the
            // quantization's share (`Procedure::row_sigmas`) in every lane, some readings
            // below the floor, some above it.
            let mut cfg = paper;
            let root_t = 60f64.sqrt();
            cfg.noise.gyro = TriadNoise::white(1e-4 * DEG_PER_HOUR * root_t);
            cfg.noise.accel = TriadNoise::white(1e-6 * G0 * root_t);
            cfg.gyro_quantization_rad = 0.5e-4 * DEG_PER_HOUR * root_t;
            cfg.accel_quantization_m_s = 0.5e-6 * G0 * root_t;
            cfg
        },
        {
            let mut cfg = paper;
            cfg.n_turns = 16;
            cfg.delta_rad = core::f64::consts::PI / 17.0;
            cfg.series3 = true;
            cfg.turn_check_rtol = None;
            cfg
        },
    ]
}

#[test]
fn batch_equals_the_procedure() {
    for (c, cfg) in configs().into_iter().enumerate() {
        let b = PaperBatch::new(cfg).unwrap();
        // 203 trials: whole chunks of every width and a remainder.
        let r = trials(&cfg, 203, 17 + c as u64);
        let (out, scalar) = solve(&b, &r);
        // Clean trials run in the lanes, not on the procedure.
        assert_eq!(scalar, 0, "config {c}: trials left to the procedure");
        for (k, o) in out.iter().enumerate() {
            let p = by_procedure(
                &b,
                &r[k * b.positions_per_trial()..][..b.positions_per_trial()],
            );
            let (o, p) = (o.as_ref().unwrap(), p.as_ref().unwrap());
            // The same operations in the same order: the same bits.
            assert_eq!(o, p, "config {c}, trial {k}");
            // And so the differences are zero (the comparison itself is checked here).
            assert_eq!(compare(o, p, &cfg), (0.0, 0.0));
        }
        // A perturbed result is seen by the comparison.
        let mut o = *out[0].as_ref().unwrap();
        let v = o.accel_bias_m_s2[1].value.unwrap();
        o.accel_bias_m_s2[1].value = Some(v + 1e-6 * cfg.scales.accel_bias_m_s2);
        let (e, _) = compare(&o, out[0].as_ref().unwrap(), &cfg);
        assert!(e > 0.9e-6 && e < 1.1e-6);
    }
}

#[test]
fn every_lane_width_gives_the_scalar_bits() {
    for cfg in configs() {
        let scalar = PaperBatch::new(cfg)
            .unwrap()
            .with_simd(Simd::Scalar)
            .unwrap();
        let r = trials(&cfg, 37, 5);
        let (want, left) = solve(&scalar, &r);
        assert_eq!(left, 0);
        let mut ran = 0;
        for simd in Simd::ALL {
            let Ok(b) = scalar.clone().with_simd(simd) else {
                assert!(!simd.is_available());
                continue;
            };
            assert_eq!(b.simd(), simd);
            let (got, left) = solve(&b, &r);
            assert_eq!(left, 0);
            for (k, (g, w)) in got.iter().zip(&want).enumerate() {
                assert_eq!(
                    g,
                    w,
                    "{}: trial {k} differs from the scalar path",
                    simd.name()
                );
            }
            ran += 1;
        }
        assert!(ran >= 2);
    }
    // The default is what `Simd::detect` picks.
    let b = PaperBatch::new(configs()[0]).unwrap();
    assert_eq!(b.simd(), Simd::detect());
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        assert!(Simd::Avx2.is_available());
    }
}

#[test]
fn errors_are_the_procedures() {
    let cfg = configs()[0];
    let b = PaperBatch::new(cfg).unwrap();
    let p = b.positions_per_trial();
    let mut r = trials(&cfg, 24, 3);
    // One spoiled trial per chunk of eight, the rest of each chunk fine.
    r[p + 3].rate_rad_s.y = f64::NAN; // trial 1: not finite
    r[9 * p + 2].duration_s = 0.0; // trial 9: implausible
    r[10 * p + 7] = r[10 * p + 6]; // trial 10: a turn that did not happen
    let w = r[17 * p + 5].rate_rad_s; // trial 17: ω along f at series 2's first position
    r[17 * p + 5].rate_rad_s = r[17 * p + 5].specific_force_m_s2 * (w.norm() / 9.8);
    r[18 * p + 9].specific_force_std_err_m_s2.x = -1.0; // trial 18: negative standard error
    r[20 * p + 1].rate_rad_s *= 1e6; // trial 20: faster than a static position
    let (out, left) = solve(&b, &r);
    assert_eq!(
        left, 6,
        "the six spoiled trials, and only they, ran on the procedure"
    );
    let mut errors = 0;
    for (k, o) in out.iter().enumerate() {
        let want = by_procedure(&b, &r[k * p..(k + 1) * p]);
        match (o, &want) {
            (Err(e), Err(w)) => {
                assert_eq!(e, w, "trial {k}");
                errors += 1;
            }
            (Ok(o), Ok(w)) => assert_eq!(o, w, "trial {k}"),
            _ => panic!("trial {k}: batch {o:?}, procedure {want:?}"),
        }
    }
    assert_eq!(errors, 6);
}

#[test]
fn bad_input_is_refused() {
    let cfg = configs()[0];
    let b = PaperBatch::new(cfg).unwrap();
    let r = trials(&cfg, 2, 1);
    let mut out = vec![
        Err(ProcedureError::Incomplete {
            missing: b.tags()[0]
        });
        3
    ];
    assert!(matches!(
        b.solve(&r, &mut out),
        Err(ProcedureError::InvalidConfig { value, .. }) if value == 20.0
    ));
    for bad in [
        {
            let mut cfg_ = cfg;
            cfg_.model = ObservationModel::Joint;
            cfg_
        },
        {
            let mut cfg_ = cfg;
            cfg_.turns = TurnSource::Measured;
            cfg_
        },
        {
            let mut cfg_ = cfg;
            cfg_.report_crlb = true;
            cfg_
        },
        {
            let mut cfg_ = cfg;
            cfg_.n_turns = 0;
            cfg_
        },
    ] {
        assert!(matches!(
            PaperBatch::new(bad),
            Err(ProcedureError::InvalidConfig { .. })
        ));
    }
    // No trials: nothing to do, and no error.
    assert!(b.solve(&[], &mut []).is_ok());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// Random sites, schedules and draws: the batch is the procedure, and the default lanes are
    /// the scalar path.
    #[test]
    fn batch_is_the_procedure_on_random_schedules(
        lat in -70.0f64..70.0,
        n in 2usize..=10,
        series3 in any::<bool>(),
        seed in any::<u64>(),
    ) {
        let cfg = { let mut cfg = ProcedureConfig::default(); cfg.model = ObservationModel::Paper; cfg.site = Site::new(lat * DEG, 0.0).unwrap(); cfg.n_turns = n; cfg.delta_rad = core::f64::consts::PI / (n as f64 + 1.0); cfg.series3 = series3; cfg };
        let b = PaperBatch::new(cfg).unwrap();
        let r = trials(&cfg, 11, seed);
        let (out, left) = solve(&b, &r);
        let (scalar, _) = solve(&b.clone().with_simd(Simd::Scalar).unwrap(), &r);
        prop_assert_eq!(&out, &scalar);
        prop_assert!(left <= 1, "{} of 11 trials left to the procedure", left);
        let p = b.positions_per_trial();
        for (k, o) in out.iter().enumerate() {
            let want = by_procedure(&b, &r[k * p..(k + 1) * p]);
            prop_assert_eq!(o, &want, "trial {}", k);
        }
    }
}
