//! Bad configuration gets a clear error naming the offending input.

use nalgebra::Matrix3;
use sins_rig::prelude::*;

fn base() -> Scenario {
    Scenario::paper(
        ImuErrors::none(),
        PaperSchedule {
            dwell_s: 1.0,
            ..Default::default()
        },
    )
}

fn err_of(sc: &Scenario) -> RigError {
    let e = Simulator::new(sc).unwrap_err();
    assert_eq!(
        Simulator::dwells(sc).unwrap_err().to_string(),
        e.to_string()
    );
    e
}

fn message_names(e: &RigError, what: &str) {
    let m = e.to_string();
    assert!(m.contains(what), "message {m:?} does not name {what:?}");
}

#[test]
fn negative_times_and_rates() {
    let mut sc = base();
    sc.schedule.steps[2] = Step::dwell(-1.0, 1);
    let e = err_of(&sc);
    assert!(
        matches!(e, RigError::Negative { value, .. } if value == -1.0),
        "{e:?}"
    );
    message_names(&e, "schedule step 2: duration_s");

    let mut sc = base();
    sc.sample_rate_hz = -100.0;
    assert!(matches!(err_of(&sc), RigError::Negative { .. }));
    sc.sample_rate_hz = 0.0;
    message_names(&err_of(&sc), "sample_rate_hz");

    let mut sc = base();
    sc.turntable.max_rate_rad_s = -0.1;
    message_names(&err_of(&sc), "turntable.max_rate_rad_s");
    sc.turntable.max_rate_rad_s = 0.0;
    assert!(matches!(err_of(&sc), RigError::Invalid { .. }));

    let mut sc = base();
    sc.imu.gyro.noise_density = -1e-6;
    message_names(&err_of(&sc), "imu.gyro.noise_density");
    let mut sc = base();
    sc.turntable.errors.per_turn_sigma_rad = -1e-4;
    message_names(&err_of(&sc), "per_turn_sigma_rad");
    let mut sc = base();
    sc.imu.accel.gauss_markov = GaussMarkov::new(1e-4, 0.0);
    message_names(&err_of(&sc), "imu.accel.gauss_markov.tau_s");
    sc.imu.accel.gauss_markov = GaussMarkov::new(1e-4, -5.0);
    assert!(matches!(err_of(&sc), RigError::Negative { .. }));
}

#[test]
fn nan_anywhere() {
    let mut sc = base();
    sc.schedule.steps[1] = Step::turn(PlatformAxis::Z, f64::NAN, 1);
    let e = err_of(&sc);
    assert!(matches!(e, RigError::NonFinite { .. }));
    message_names(&e, "schedule step 1: angle_rad");

    let mut sc = base();
    sc.imu.accel.bias.y = f64::NAN;
    message_names(&err_of(&sc), "imu.accel.bias");
    let mut sc = base();
    sc.imu.gyro_g_sensitivity_rad_s_per_m_s2[(1, 2)] = f64::INFINITY;
    assert!(matches!(err_of(&sc), RigError::NonFinite { .. }));
    let mut sc = base();
    sc.site.latitude_rad = f64::NAN;
    assert!(matches!(err_of(&sc), RigError::Site(_)));
    let mut sc = base();
    sc.sample_rate_hz = f64::NAN;
    assert!(matches!(err_of(&sc), RigError::NonFinite { .. }));
    let mut sc = base();
    sc.initial_platform = InitialPlatform::Euler {
        heading_rad: f64::NAN,
        pitch_rad: 0.0,
        roll_rad: 0.0,
    };
    assert!(matches!(err_of(&sc), RigError::NonFinite { .. }));
}

#[test]
fn non_orthonormal_matrices() {
    let mut sc = base();
    sc.turntable.q_sensor_from_platform = Matrix3::identity() * 1.001;
    let e = err_of(&sc);
    assert!(
        matches!(e, RigError::NotOrthonormal { deviation, .. } if deviation > 1e-3),
        "{e:?}"
    );
    message_names(&e, "turntable.q_sensor_from_platform");
    // A reflection is orthogonal but not a rotation.
    sc.turntable.q_sensor_from_platform =
        Matrix3::from_diagonal(&nalgebra::Vector3::new(1.0, 1.0, -1.0));
    assert!(matches!(err_of(&sc), RigError::NotOrthonormal { .. }));
    let mut sc = base();
    sc.initial_platform = InitialPlatform::Dcm {
        platform_from_onhe: Matrix3::new(1.0, 0.1, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
    };
    message_names(&err_of(&sc), "initial_platform");
}

#[test]
fn bad_files() {
    let e = Schedule::from_toml_str("[[steps]]\nkind = \"turn\"\naxis = \"W\"\nangle_deg = 10\n")
        .unwrap_err();
    assert!(matches!(e, RigError::Parse { format: "toml", .. }), "{e:?}");
    let e = Schedule::from_toml_str(
        "[[steps]]\nkind = \"turn\"\naxis = \"X\"\nangle_deg = 10\nangle_rad = 0.1\n",
    )
    .unwrap_err();
    message_names(&e, "not both");
    let e = Schedule::from_json_str(r#"{"steps": [{"kind": "dwell"}]}"#).unwrap_err();
    message_names(&e, "duration_s");
    let e =
        Schedule::from_json_str(r#"{"steps": [{"kind": "dwell", "duration_s": -3}]}"#).unwrap_err();
    assert!(matches!(e, RigError::Negative { .. }));
    let e = Schedule::from_path("/nonexistent/schedule.toml").unwrap_err();
    assert!(matches!(e, RigError::Io { .. }));
    message_names(&e, "/nonexistent/schedule.toml");
    let e = Scenario::from_toml_str("sample_rate_hz = 100\n[site]\nlatitude_deg = 60\n[schedule]\nsteps = []\n[imu.gyro]\nbias_sgima = 1\n")
        .unwrap_err();
    message_names(&e, "bias_sgima");
}
