//! The moving base of the simulator (`sins_rig::sim::base`): the fixed-base path untouched,
//! increments that are the exact integrals of the base's motion (a strapdown update from the
//! true start returns the truth), gravity as the mean specific force, the base's kinematics,
//! independent random streams, and the validation of the configuration.

use nalgebra::{Matrix3, Vector3};
use sins_core::frame::LocalFrame;
use sins_core::strapdown::Strapdown;
use sins_core::units::{ARCSEC, DEG};
use sins_rig::prelude::*;
use sins_rig::sim::base::{LevelAxis, RandomVibration, Sway, Vibration};
use sins_rig::sim::{for_each_dwell, BaseMotion};

use crate::golden_fingerprint::{fingerprint, fixed_base_scenario};

/// The fingerprint of [`fixed_base_scenario`] on the simulator before the base existed
/// (commit 897f3d8, measured with the same `fingerprint`): a scenario without a base gives
/// those samples bit for bit. A deliberate change of the fixed-base simulator or of the IMU
/// model changes it; a base must not.
const FIXED_BASE_FINGERPRINT: (u64, u64) = (16_929_905_639_741_702_366, 20_600);

#[test]
fn without_a_base_the_samples_are_those_of_before() {
    let sc = fixed_base_scenario();
    assert!(sc.base.is_none());
    assert_eq!(fingerprint(&sc), FIXED_BASE_FINGERPRINT);
    // A base that does not move takes the same path.
    let still = Scenario {
        base: Some(BaseMotion::default()),
        ..sc.clone()
    };
    assert_eq!(fingerprint(&still), FIXED_BASE_FINGERPRINT);
    // A scenario file without `base` is unchanged: the field is not written.
    assert!(!sc.to_json_string().unwrap().contains("\"base\""));
    assert!(!sc.to_toml_string().unwrap().contains("[base"));
}

/// Feeds the samples to a strapdown update from the true start attitude; returns the worst
/// attitude error \[rad\] and velocity error \[m/s\] (against the truth's velocity) over the
/// record, the mean specific force in ONHE \[m/s²\] and the largest |truth velocity| \[m/s\].
fn strapdown_against_truth(sc: &Scenario) -> (f64, f64, Vector3<f64>, f64) {
    let sim = Simulator::new(sc).unwrap();
    let site = sc.site;
    let c0 = sim.initial_attitude();
    // The vibrating sensor does not start at rest.
    let v0 = sim
        .base()
        .map_or(Vector3::zeros(), |b| b.state(0.0).velocity_m_s);
    let dt = sim.dt_s();
    let mut sd = Strapdown::local_level(&site, LocalFrame::Onhe, &c0).unwrap();
    // Started at the true velocity (a correction by −v₀), or its Coriolis term drifts.
    sd.correct(&Vector3::zeros(), &-v0);
    let (mut worst_att, mut worst_v, mut v_max) = (0.0f64, 0.0f64, 0.0f64);
    let mut f_sum = Vector3::zeros();
    let mut c_prev = c0.dcm();
    let mut n = 0usize;
    for (s, t) in sim {
        sd.update(s.dt_s, &s.dtheta_rad, &s.dv_m_s);
        worst_att = worst_att.max(sd.attitude().error_to(&t.attitude).angle_rad());
        worst_v = worst_v.max((sd.velocity_m_s() - t.velocity_m_s).norm());
        v_max = v_max.max(t.velocity_m_s.norm());
        // The increment resolved with the attitude at the middle of the sample.
        let c_mid = (c_prev + t.attitude.dcm()) * 0.5;
        f_sum += c_mid.transpose() * s.dv_m_s / dt;
        c_prev = t.attitude.dcm();
        n += 1;
    }
    (worst_att, worst_v, f_sum / n as f64, v_max)
}

fn static_scenario(base: BaseMotion, duration_s: f64) -> Scenario {
    let mut sc = Scenario::disturbed_base(ImuErrors::none(), duration_s);
    sc.base = Some(base);
    sc.seed = 21;
    sc
}

#[test]
fn sway_and_drift_increments_reproduce_the_analytic_attitude() {
    let mut base = BaseMotion::vehicle_idling();
    base.random_vibration.clear();
    base.heading_drift_rad_s = 2e-6;
    let sc = static_scenario(base, 600.0);
    let (att, vel, _, v_max) = strapdown_against_truth(&sc);
    println!("sway + drift, 600 s: attitude error ≤ {att:.2e} rad, velocity error ≤ {vel:.2e} m/s");
    assert!(att < 1e-9, "{att}");
    // No vibration and no lever arm: the sensor stands still.
    assert_eq!(v_max, 0.0);
    assert!(vel < 1e-6, "{vel}");
}

#[test]
fn vibration_increments_reproduce_the_truth_velocity_and_gravity_is_the_mean() {
    let mut base = BaseMotion::vehicle_idling();
    base.vibration
        .push(Vibration::new(LevelAxis::Up, 5e-6, 21.3));
    let sc = static_scenario(base, 600.0);
    let (att, vel, f_mean, v_max) = strapdown_against_truth(&sc);
    let g_n = sc.site.specific_force(LocalFrame::Onhe);
    let dev = (f_mean - g_n).norm();
    println!(
        "idling base + 21-Hz tone, 600 s: attitude error ≤ {att:.2e} rad, velocity error ≤ {vel:.2e} m/s \
         (velocity up to {v_max:.4} m/s), |mean f − g| = {dev:.2e} m/s²"
    );
    assert!(att < 1e-9, "{att}");
    assert!(v_max > 5e-3, "{v_max}");
    assert!(vel < 1e-6, "{vel}");
    // ∫ f dt = g T + Δṙ (+ 2 ω × Δr): the mean departs from gravity by at most 2 v_max / T.
    assert!(dev < 2.0 * v_max / 600.0, "{dev}");
}

#[test]
fn turns_on_a_swaying_base_reproduce_the_truth() {
    let mut sc = Scenario::paper(
        ImuErrors::none(),
        PaperSchedule {
            dwell_s: 2.0,
            ..Default::default()
        },
    );
    sc.turntable.errors.wobble_amplitude_rad = 1e-4;
    let (att_fixed, vel_fixed, _, _) = strapdown_against_truth(&sc);
    sc.base = Some(BaseMotion::vehicle_idling());
    let (att, vel, _, _) = strapdown_against_truth(&sc);
    println!(
        "paper schedule on the idling base: attitude error ≤ {att:.2e} rad, velocity error ≤ {vel:.2e} m/s; \
         on a fixed base {att_fixed:.2e} rad, {vel_fixed:.2e} m/s"
    );
    assert!(att < 1e-9, "{att}");
    // The strapdown's own error across the turns (its two-sample sculling at the profile's
    // kinks) is the same with and without the base: the base adds nothing measurable.
    assert!(vel < vel_fixed + 1e-6, "{vel} {vel_fixed}");
    // The readings-level model has no moving base: it says so.
    let r = for_each_dwell(&sc, |_| Ok::<(), RigError>(()));
    assert!(
        matches!(r, Err(RigError::Invalid { ref what, .. }) if what == "base"),
        "{r:?}"
    );
}

#[test]
fn the_base_rate_is_the_derivative_of_its_attitude() {
    let mut base = BaseMotion::default();
    // Large angles make a convention error visible.
    base.sway = vec![
        Sway::new(LevelAxis::North, 0.3, 0.37),
        Sway::new(LevelAxis::East, 0.2, 0.61),
        Sway::new(LevelAxis::Up, 0.25, 0.23),
    ];
    base.tilt_drift_rad_s = [1e-3, -2e-3];
    base.heading_drift_rad_s = 5e-4;
    base.vibration
        .push(Vibration::new(LevelAxis::North, 1e-3, 1.3));
    let sc = static_scenario(base, 10.0);
    let sim = Simulator::new(&sc).unwrap();
    let r = sim.base().unwrap();
    for t in [0.3, 1.7, 4.9, 9.2] {
        let h = 1e-5;
        let (s, sp, sm) = (r.state(t), r.state(t + h), r.state(t - h));
        // Ḃ = −[ω_b×] B.
        let wx = -(sp.onhe_to_base - sm.onhe_to_base) / (2.0 * h) * s.onhe_to_base.transpose();
        let w_fd = Vector3::new(wx[(2, 1)], wx[(0, 2)], wx[(1, 0)]);
        assert!(
            (w_fd - s.rate_base_rad_s).norm() < 1e-8,
            "{t}: {w_fd} {}",
            s.rate_base_rad_s
        );
        let b = s.onhe_to_base;
        assert!((b.transpose() * b - Matrix3::identity()).norm() < 1e-14);
        let v_fd = (sp.displacement_m - sm.displacement_m) / (2.0 * h);
        let a_fd = (sp.velocity_m_s - sm.velocity_m_s) / (2.0 * h);
        assert!(
            (v_fd - s.velocity_m_s).norm() < 1e-10,
            "{v_fd} {}",
            s.velocity_m_s
        );
        assert!(
            (a_fd - s.acceleration_m_s2).norm() < 1e-8,
            "{a_fd} {}",
            s.acceleration_m_s2
        );
    }
}

#[test]
fn the_base_draws_from_its_own_stream() {
    let mut sc = Scenario::disturbed_base(ImuErrors::navigation_grade(), 10.0);
    sc.turntable.errors.per_turn_sigma_rad = 1e-4;
    let fixed = Scenario {
        base: None,
        ..sc.clone()
    };
    let (a, b) = (
        Simulator::new(&sc).unwrap(),
        Simulator::new(&fixed).unwrap(),
    );
    assert_eq!(a.imu(), b.imu());
    assert_eq!(a.turntable_errors(), b.turntable_errors());
    // The phases are drawn per trial, the frequencies and amplitudes are the scenario's.
    let c = Simulator::new(&sc.with_trial(1)).unwrap();
    let (pa, pc) = (a.base().unwrap().sway(), c.base().unwrap().sway());
    assert_eq!(pa.len(), 6);
    for (x, y) in pa.iter().zip(pc) {
        assert_eq!((x.amplitude, x.omega_rad_s), (y.amplitude, y.omega_rad_s));
        assert_ne!(x.phase_rad, y.phase_rad);
    }
    assert_eq!(Simulator::new(&sc).unwrap().base(), a.base());
}

#[test]
fn random_vibration_has_its_rms() {
    let rv = RandomVibration::new(LevelAxis::East, 1e-3, 0.5, 4.0);
    let mut base = BaseMotion::default();
    base.random_vibration.push(rv);
    let sc = static_scenario(base.clone(), 1.0);
    let sim = Simulator::new(&sc).unwrap();
    let comps = sim.base().unwrap().vibration();
    assert_eq!(comps.len(), 8);
    let rms = (comps
        .iter()
        .map(|c| c.amplitude * c.amplitude / 2.0)
        .sum::<f64>())
    .sqrt();
    assert!((rms - 1e-3).abs() < 1e-15, "{rms}");
    for (k, c) in comps.iter().enumerate() {
        let f = c.omega_rad_s / (2.0 * std::f64::consts::PI);
        let w = 3.5 / 8.0;
        assert!(
            f >= 0.5 + k as f64 * w && f <= 0.5 + (k + 1) as f64 * w,
            "{k}: {f}"
        );
    }
    // Its velocity RMS over many draws matches the model's.
    let mut sq = 0.0;
    let trials = 400;
    for trial in 0..trials {
        let sim = Simulator::new(&sc.with_trial(trial)).unwrap();
        let v2: f64 = sim
            .base()
            .unwrap()
            .vibration()
            .iter()
            .map(|c| (c.amplitude * c.omega_rad_s).powi(2) / 2.0)
            .sum();
        sq += v2;
    }
    let v = (sq / trials as f64).sqrt();
    assert!(
        (v / base.velocity_rms_m_s() - 1.0).abs() < 0.02,
        "{v} {}",
        base.velocity_rms_m_s()
    );
}

#[test]
fn bad_base_configurations_are_named() {
    let sc = Scenario::disturbed_base(ImuErrors::none(), 10.0);
    let with = |f: &dyn Fn(&mut BaseMotion)| {
        let mut s = sc.clone();
        f(s.base.as_mut().unwrap());
        s.validate()
    };
    match with(&|b| b.sway[1].amplitude_rad = -1e-5) {
        Err(RigError::Negative { what, .. }) => assert_eq!(what, "base.sway[1].amplitude_rad"),
        other => panic!("{other:?}"),
    }
    match with(&|b| b.sway[0].frequency_hz = 60.0) {
        Err(RigError::OutOfRange { what, max, .. }) => {
            assert_eq!((what.as_str(), max), ("base.sway[0].frequency_hz", 50.0))
        }
        other => panic!("{other:?}"),
    }
    match with(&|b| b.tilt_drift_rad_s[1] = f64::NAN) {
        Err(RigError::NonFinite { what }) => assert_eq!(what, "base.tilt_drift_rad_s[1]"),
        other => panic!("{other:?}"),
    }
    match with(&|b| b.random_vibration[2].high_hz = 0.1) {
        Err(e @ RigError::OutOfRange { .. }) => {
            assert!(
                e.to_string().contains("base.random_vibration[2].high_hz"),
                "{e}"
            )
        }
        other => panic!("{other:?}"),
    }
    match with(&|b| b.random_vibration[0].components = 0) {
        Err(RigError::OutOfRange { what, .. }) => {
            assert_eq!(what, "base.random_vibration[0].components")
        }
        other => panic!("{other:?}"),
    }
    match with(&|b| {
        b.vibration
            .push(Vibration::new(LevelAxis::Up, f64::INFINITY, 1.0))
    }) {
        Err(RigError::NonFinite { what }) => assert_eq!(what, "base.vibration[0].amplitude_m"),
        other => panic!("{other:?}"),
    }
    assert!(matches!(
        with(&|b| b.sway[0].amplitude_rad = 4.0),
        Err(RigError::OutOfRange { .. })
    ));
    // The simulator validates too.
    let mut bad = sc.clone();
    bad.base.as_mut().unwrap().sway[0].frequency_hz = -1.0;
    assert!(matches!(
        Simulator::new(&bad),
        Err(RigError::Negative { .. })
    ));
}

#[test]
fn the_base_reads_from_files() {
    let sc = Scenario::disturbed_base(ImuErrors::navigation_grade(), 60.0);
    let back = Scenario::from_toml_str(&sc.to_toml_string().unwrap()).unwrap();
    assert_eq!(back, sc);
    let back = Scenario::from_json_str(&sc.to_json_string().unwrap()).unwrap();
    assert_eq!(back, sc);
    let toml = r#"
        sample_rate_hz = 100.0
        schedule = { steps = [{ kind = "dwell", duration_s = 60.0 }] }
        site = { latitude_deg = 34.2 }
        [base]
        tilt_drift_rad_s = [1e-6, 0.0]
        [[base.sway]]
        axis = "east"
        amplitude_rad = 1e-4
        frequency_hz = 1.3
        [[base.random_vibration]]
        axis = "north"
        rms_m = 5e-4
        low_hz = 0.3
        high_hz = 2.0
    "#;
    let sc = Scenario::from_toml_str(toml).unwrap();
    let b = sc.base.as_ref().unwrap();
    assert_eq!(b.sway[0].axis, LevelAxis::East);
    assert_eq!(b.random_vibration[0].components, 8);
    assert!(sc.has_moving_base());
    let typo = toml.replace("amplitude_rad", "amplitude");
    assert!(matches!(
        Scenario::from_toml_str(&typo),
        Err(RigError::Parse { .. })
    ));
    let far = toml.replace("frequency_hz = 1.3", "frequency_hz = 51.0");
    assert!(matches!(
        Scenario::from_toml_str(&far),
        Err(RigError::OutOfRange { .. })
    ));
    let _ = (ARCSEC, DEG);
}
