//! The procedure on readings computed from the true attitudes of the paper's schedule: the
//! claims of the issue (tenfold azimuth gain of the consistent model, rank deficiency reported),
//! the `Paper` model's numbers, and bad input.

use nalgebra::{Matrix3, Vector3};
use sins_core::filters::PositionReading;
use sins_core::prelude::*;
use sins_core::procedure::*;
use sins_testkit::readings::{PaperReadings, SensorErrors as Errors};

/// The paper's sensor errors for one sign pattern (bit k of `signs` flips parameter k).
fn paper_errors(signs: u32) -> Errors {
    let s = |k: u32| if signs >> k & 1 == 1 { 1.0 } else { -1.0 };
    Errors::new(
        Vector3::new(s(0), s(1), s(2)) * 0.01 * DEG_PER_HOUR,
        Vector3::new(s(3), s(4), s(5)) * 2e-4 * G0,
        Vector3::new(s(6), s(7), s(8)) * 1e-5,
    )
}

/// Feeds the whole schedule (series 1 from OX west/OZ up, repositioning by 180° about OZ,
/// series 2 about OX, optional series 3 about OZ) with exact mean readings; `turn_error(k)` is
/// the error \[rad\] of the k-th commanded turn. Returns the calibration and the true final DCM.
fn run(
    cfg: ProcedureConfig,
    e: &Errors,
    turn_error: impl Fn(usize) -> f64,
) -> (Calibration, Matrix3<f64>) {
    run_with(cfg, e, turn_error, false)
}

/// As [`run`]; with `measured`, every reading comes with the exact turn (a perfect gyro
/// integration; no time passes, so no Earth rotation).
fn run_with(
    cfg: ProcedureConfig,
    e: &Errors,
    turn_error: impl Fn(usize) -> f64,
    measured: bool,
) -> (Calibration, Matrix3<f64>) {
    let mut p = Procedure::new(cfg).unwrap();
    let c = feed_all(&mut p, e, turn_error, measured, usize::MAX);
    (p.finish().unwrap(), c)
}

/// Feeds the first `limit` positions of the schedule of [`run_with`] into `p` (the testkit's
/// exact readings, 100 s dwells); returns the true DCM of the last position fed.
fn feed_all(
    p: &mut Procedure,
    e: &Errors,
    turn_error: impl Fn(usize) -> f64,
    measured: bool,
    limit: usize,
) -> Matrix3<f64> {
    let cfg = *p.config();
    let c0 = Attitude::from_euler(
        LocalFrame::Onhe,
        Euler::new(-88.0 * DEG, 0.3 * DEG, -0.2 * DEG),
    )
    .dcm();
    let mut c = c0;
    for pos in PaperReadings::new(&cfg, c0, *e, 100.0, turn_error).take(limit) {
        let turn = pos.turn.as_ref().filter(|_| measured);
        p.feed_with_turn(pos.tag, &pos.reading, turn).unwrap();
        c = pos.c;
    }
    c
}

#[test]
fn reset_is_as_new() {
    // A procedure reused after `reset` gives the result of a new one to the bit, whatever was
    // fed before (a whole run with other errors and turn errors, then part of another).
    for model in [ObservationModel::Paper, ObservationModel::Consistent] {
        for measured in [false, true] {
            let cfg = {
                let mut cfg = ProcedureConfig::default();
                cfg.model = model;
                cfg.series3 = true;
                cfg.turns = if measured {
                    TurnSource::Measured
                } else {
                    TurnSource::Commanded
                };
                cfg
            };
            let e = paper_errors(0b1_0110_1001);
            let fresh = run_with(cfg, &e, |_| 0.0, measured).0;

            let mut p = Procedure::new(cfg).unwrap();
            let other = paper_errors(0b0_1001_0110);
            let te = |k: usize| 1e-4 * (k as f64 - 3.0);
            feed_all(&mut p, &other, te, measured, usize::MAX);
            let first = p.finish().unwrap();
            assert_ne!(first, fresh);
            p.reset();
            assert_eq!(p.expected(), Some(PositionTag::new(Series::One, 0)));
            feed_all(&mut p, &other, te, measured, 7);
            p.reset();
            assert!(matches!(p.finish(), Err(ProcedureError::Incomplete { .. })));
            feed_all(&mut p, &e, |_| 0.0, measured, usize::MAX);
            assert_eq!(p.finish().unwrap(), fresh, "{model:?}, measured {measured}");
        }
    }
}

struct Worst {
    azimuth: f64,
    vertical: f64,
    gyro: f64,
    accel_yz: f64,
    two_vector_azimuth: f64,
    two_vector_vertical: f64,
}

fn worst_case(cfg: ProcedureConfig, turn_error: impl Fn(usize) -> f64 + Copy) -> Worst {
    worst_case_with(cfg, turn_error, false)
}

fn worst_case_with(
    cfg: ProcedureConfig,
    turn_error: impl Fn(usize) -> f64 + Copy,
    measured: bool,
) -> Worst {
    let mut w = Worst {
        azimuth: 0.0,
        vertical: 0.0,
        gyro: 0.0,
        accel_yz: 0.0,
        two_vector_azimuth: 0.0,
        two_vector_vertical: 0.0,
    };
    for signs in 0..512 {
        let e = paper_errors(signs);
        let (cal, c) = run_with(cfg, &e, turn_error, measured);
        let truth = Attitude::from_dcm(LocalFrame::Onhe, c).unwrap();
        let de = cal.attitude.euler().wrapped_sub(&truth.euler());
        let dt = cal.two_vector_attitude.euler().wrapped_sub(&truth.euler());
        w.azimuth = w.azimuth.max(de.heading_rad.abs());
        w.vertical = w.vertical.max(de.pitch_rad.abs()).max(de.roll_rad.abs());
        w.two_vector_azimuth = w.two_vector_azimuth.max(dt.heading_rad.abs());
        w.two_vector_vertical = w
            .two_vector_vertical
            .max(dt.pitch_rad.abs())
            .max(dt.roll_rad.abs());
        for j in 0..3 {
            w.gyro = w
                .gyro
                .max((cal.gyro_bias_rad_s[j].value.unwrap() - e.gyro_bias_rad_s[j]).abs());
        }
        for j in 1..3 {
            w.accel_yz = w
                .accel_yz
                .max((cal.accel_bias_m_s2[j].value.unwrap() - e.accel_bias_m_s2[j]).abs());
        }
    }
    w
}

fn report(name: &str, w: &Worst) {
    println!(
        "{name}: azimuth {:.4}' (two-vector {:.3}'), vertical {:.4}' (two-vector {:.3}'), gyro {:.2e} deg/h, accel Y/Z {:.2e} g",
        w.azimuth / ARCMIN,
        w.two_vector_azimuth / ARCMIN,
        w.vertical / ARCMIN,
        w.two_vector_vertical / ARCMIN,
        w.gyro / DEG_PER_HOUR,
        w.accel_yz / G0
    );
}

#[test]
fn consistent_model_ideal_table_beats_two_vector_tenfold() {
    let cfg = ProcedureConfig::default();
    let w = worst_case(cfg, |_| 0.0);
    report("consistent, ideal table", &w);
    // The two-vector baseline: about ±5 arcmin of azimuth, within ±1 arcmin of vertical.
    assert!((w.two_vector_azimuth / ARCMIN - 5.0).abs() < 1.0);
    assert!(w.two_vector_vertical / ARCMIN <= 1.0);
    // Up to second-order terms (|Φ|² ≈ 1e-6 relative): gyro biases to 1e-5 deg/h, accel
    // biases orthogonal to the turn axis to 1e-7 g.
    assert!(w.gyro < 1e-5 * DEG_PER_HOUR, "{}", w.gyro / DEG_PER_HOUR);
    assert!(w.accel_yz < 1e-7 * G0, "{}", w.accel_yz / G0);
    assert!(w.azimuth * 10.0 < w.two_vector_azimuth);
}

#[test]
fn paper_model_as_printed() {
    let cfg = {
        let mut cfg = ProcedureConfig::default();
        cfg.model = ObservationModel::Paper;
        cfg
    };
    let w = worst_case(cfg, |_| 0.0);
    report("paper, ideal table", &w);
    // Eq. (7) drops the tilt terms Φ_N, Φ_E of series 1: the gyro biases carry errors of order
    // (δa/g)·Ω ≈ 2e-4 · 15 deg/h ≈ 3e-3 deg/h (method.md §6), above the paper's claim.
    assert!(
        w.gyro > 0.0008 * DEG_PER_HOUR && w.gyro < 0.01 * DEG_PER_HOUR,
        "{}",
        w.gyro / DEG_PER_HOUR
    );
}

#[test]
fn rank_deficiency_is_reported() {
    let e = paper_errors(0b1_0110_1001);
    for model in [ObservationModel::Paper, ObservationModel::Consistent] {
        let cfg = {
            let mut cfg = ProcedureConfig::default();
            cfg.model = model;
            cfg
        };
        let (cal, _) = run(cfg, &e, |_| 0.0);
        // The accelerometer on the turn axis of series 2 (X) never sees g: its scale factor is
        // unobservable in both models.
        assert!(!cal.accel_scale[0].observable, "{model:?}");
        assert_eq!(cal.accel_scale[0].value, None);
        assert!(cal.accel_scale[0].std_dev.is_infinite());
        assert!(
            cal.accel_scale[1].observable && cal.accel_scale[2].observable,
            "{model:?}"
        );
        // With series 3 (about OZ, horizontal after series 2) it is.
        let cfg3 = {
            let mut cfg_ = cfg;
            cfg_.series3 = true;
            cfg_
        };
        let (cal3, _) = run(cfg3, &e, |_| 0.0);
        assert!(cal3.accel_scale[0].observable, "{model:?} series 3");
        let err = cal3.accel_scale[0].value.unwrap() - e.accel_scale[0];
        assert!(err.abs() < 2e-6, "{model:?}: {err}");
    }
    // The paper's series 2 alone cannot split the X accelerometer bias from the tilt Δϑ.
    let cfg = {
        let mut cfg = ProcedureConfig::default();
        cfg.model = ObservationModel::Paper;
        cfg
    };
    let (cal, _) = run(cfg, &e, |_| 0.0);
    assert!(!cal.accel_bias_m_s2[0].observable);
    assert_eq!(cal.series[1].unwrap().rank, 6);
}

#[test]
fn bad_input_names_the_position() {
    let cfg = ProcedureConfig::default();
    let mut p = Procedure::new(cfg).unwrap();
    let r = PositionReading::from_means(
        Vector3::new(3.6e-5, 0.0, 6.3e-5),
        Vector3::new(0.0, 0.0, 9.8),
        10.0,
    );
    // Out of order.
    match p.feed(PositionTag::new(Series::One, 1), &r) {
        Err(ProcedureError::OutOfOrder {
            expected: Some(t), ..
        }) => assert_eq!(t, PositionTag::new(Series::One, 0)),
        other => panic!("{other:?}"),
    }
    p.feed(PositionTag::new(Series::One, 0), &r).unwrap();
    // NaN.
    let mut bad = r;
    bad.rate_rad_s.x = f64::NAN;
    assert!(
        matches!(p.feed(PositionTag::new(Series::One, 1), &bad), Err(ProcedureError::NonFinite { position }) if position.index == 1)
    );
    // Readings no static position gives (issue: "calibrate_readings accepts nonsense"): a
    // duration of 0 or below, a negative or absurd standard error, an absurd rate.
    let one = PositionTag::new(Series::One, 1);
    for (what, edit) in [
        (
            "duration_s",
            (|b: &mut PositionReading| b.duration_s = 0.0) as fn(&mut PositionReading),
        ),
        ("duration_s", |b| b.duration_s = -60.0),
        ("rate_std_err_rad_s", |b| b.rate_std_err_rad_s.y = -1e-9),
        ("rate_std_err_rad_s", |b| b.rate_std_err_rad_s.z = 1e300),
        ("specific_force_std_err_m_s2", |b| {
            b.specific_force_std_err_m_s2.x = 1e300
        }),
        ("|rate_rad_s|", |b| b.rate_rad_s.x = 3.0),
        ("|specific_force_m_s2|", |b| b.specific_force_m_s2.z = 1e6),
    ] {
        let mut bad = r;
        edit(&mut bad);
        match p.feed(one, &bad) {
            Err(ProcedureError::ImplausibleReading {
                position, what: w, ..
            }) => {
                assert_eq!((position, w), (one, what));
            }
            other => panic!("{what}: {other:?}"),
        }
    }
    // A turn that did not happen: the same reading again.
    match p.feed(PositionTag::new(Series::One, 1), &r) {
        Err(ProcedureError::TurnNotDetected {
            position,
            measured_rad,
            ..
        }) => {
            assert_eq!(position, PositionTag::new(Series::One, 1));
            assert!(measured_rad.abs() < 1e-9);
        }
        other => panic!("{other:?}"),
    }
    // Finishing early names the missing position.
    match p.finish() {
        Err(ProcedureError::Incomplete { missing }) => {
            assert_eq!(missing, PositionTag::new(Series::One, 1))
        }
        other => panic!("{other:?}"),
    }
    // Bad configuration.
    assert!(matches!(
        Procedure::new({
            let mut cfg_ = cfg;
            cfg_.n_turns = 0;
            cfg_
        }),
        Err(ProcedureError::InvalidConfig {
            what: "n_turns",
            ..
        })
    ));
    let q = Matrix3::identity() * 2.0;
    assert!(matches!(
        Procedure::new({
            let mut cfg_ = cfg;
            cfg_.q_sensor_from_platform = q;
            cfg_
        }),
        Err(ProcedureError::InvalidConfig { .. })
    ));
    let msg = ProcedureError::TurnNotDetected {
        position: PositionTag::new(Series::Two, 3),
        expected_rad: 0.39,
        measured_rad: 0.0,
    }
    .to_string();
    assert!(msg.contains("series 2 position 3"), "{msg}");
}

/// Turn errors of the table (+0.1 mrad every turn, accumulating) cost the commanded-turn models
/// about g·e in the accelerometer observations; with the turns the gyros measured the
/// consistent model is as good as on an ideal table.
#[test]
fn turntable_errors_and_measured_turns() {
    let e = |_k: usize| 1e-4;
    for model in [ObservationModel::Paper, ObservationModel::Consistent] {
        let cfg = {
            let mut cfg = ProcedureConfig::default();
            cfg.model = model;
            cfg
        };
        let w = worst_case(cfg, e);
        report(
            &format!("{model:?}, per-turn +0.1 mrad, commanded turns"),
            &w,
        );
    }
    let cfg = {
        let mut cfg = ProcedureConfig::default();
        cfg.turns = TurnSource::Measured;
        cfg
    };
    let ideal = worst_case(ProcedureConfig::default(), |_| 0.0);
    let w = worst_case_with(cfg, e, true);
    report("Consistent, per-turn +0.1 mrad, measured turns", &w);
    assert!(
        w.azimuth < 2.0 * ideal.azimuth + 1e-3 * ARCMIN,
        "{} vs {}",
        w.azimuth / ARCMIN,
        ideal.azimuth / ARCMIN
    );
    assert!(w.gyro < 1e-5 * DEG_PER_HOUR && w.accel_yz < 1e-7 * G0);
    // Measured turns are required once configured.
    let mut p = Procedure::new(cfg).unwrap();
    let r = PositionReading::from_means(
        Vector3::new(3.6e-5, 0.0, 6.3e-5),
        Vector3::new(0.0, 0.0, 9.8),
        10.0,
    );
    p.feed(PositionTag::new(Series::One, 0), &r).unwrap();
    assert!(matches!(
        p.feed(PositionTag::new(Series::One, 1), &r),
        Err(ProcedureError::MissingTurn { .. })
    ));
}

#[test]
fn longer_schedules() {
    // Every row count the Paper model sizes its matrices for (15, 27 and 51 rows): the gyro
    // biases within the tilt-term error of eq. (7), the azimuth better than the two-vector
    // method's; the Consistent model exact.
    for n in [2, 4, 6, 8, 12, 16] {
        let paper = {
            let mut cfg = ProcedureConfig::default();
            cfg.model = ObservationModel::Paper;
            cfg.n_turns = n;
            cfg
        };
        let w = worst_case(paper, |_| 0.0);
        assert!(
            w.gyro < 0.01 * DEG_PER_HOUR,
            "n = {n}: {}",
            w.gyro / DEG_PER_HOUR
        );
        assert!(w.azimuth < 0.5 * w.two_vector_azimuth, "n = {n}");
        if n % 8 == 0 {
            let consistent = {
                let mut cfg = paper;
                cfg.model = ObservationModel::Consistent;
                cfg
            };
            let w = worst_case(consistent, |_| 0.0);
            assert!(
                w.gyro < 1e-6 * DEG_PER_HOUR,
                "n = {n}: {}",
                w.gyro / DEG_PER_HOUR
            );
            assert!(w.azimuth < 1e-3 * ARCMIN, "n = {n}: {}", w.azimuth / ARCMIN);
        }
    }
}
