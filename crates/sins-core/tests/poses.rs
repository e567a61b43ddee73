//! The pose estimator (`sins_core::poses`) on sessions built here from first principles (an
//! oracle independent of the estimator: attitudes along constant-axis paths, the body's
//! rotation in inertial space sampled exactly, the error model applied to the true
//! increments): a noise-free session is recovered exactly from nominal starting values for a
//! consumer-MEMS unit at the limits, with and without the Earth rate; the session
//! checks refuse what they must; the quality figures are zero on the truth and not on a wrong
//! calibration.

use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;
use sins_core::attitude::{exp_so3, log_so3, rotation_between};
use sins_core::correction::ImuCorrection;
use sins_core::frame::{LocalFrame, Site};
use sins_core::poses::{
    calibrate, quality, scratch_len, solve, PoseConfig, PoseError, StaticIntervals, TransitionUse,
};
use sins_core::sample::ImuSample;
use sins_core::units::{DEG, G0};

/// The forward error model `f̃ = K_a f + b_a`, `ω̃ = K_g ω + b_g + G f`.
#[derive(Clone, Copy)]
struct Truth {
    k_a: Matrix3<f64>,
    b_a: Vector3<f64>,
    k_g: Matrix3<f64>,
    b_g: Vector3<f64>,
    g: Matrix3<f64>,
}

impl Truth {
    /// A consumer-MEMS unit at the limits: scale errors up to 10 %, accelerometer
    /// biases up to 1.5 m/s², gyro biases up to 5 deg/s, misalignments up to 5° (0.087).
    /// `K_a` upper triangular: the sensor frame is the accelerometers' (the estimator's
    /// convention), so the truth is the estimate's to rounding.
    fn mems() -> Self {
        Truth {
            k_a: Matrix3::new(1.08, 0.05, -0.04, 0.0, 0.92, 0.087, 0.0, 0.0, 1.05),
            b_a: Vector3::new(1.2, -1.5, 0.8),
            k_g: Matrix3::new(1.09, 0.05, -0.087, -0.04, 0.9, 0.03, 0.06, -0.05, 1.1),
            b_g: Vector3::new(5.0, -4.0, 3.0) * DEG,
            g: Matrix3::zeros(),
        }
    }

    fn correction(&self) -> ImuCorrection {
        let mut c = ImuCorrection::identity();
        c.accel.bias_m_s2 = self.b_a;
        c.accel.matrix = self.k_a.try_inverse().unwrap();
        c.gyro.bias_rad_s = self.b_g;
        c.gyro.matrix = self.k_g.try_inverse().unwrap();
        c.gyro.g_sensitivity_rad_s_per_m_s2 = self.g;
        c
    }
}

/// Options with flat priors: the MAP estimate is then the data's alone, and a noise-free
/// session is recovered to rounding (a prior would pull it by σ_post²/σ_prior² of the error).
fn flat() -> PoseConfig {
    let mut cfg = PoseConfig::default();
    cfg.accel_bias_sigma_m_s2 = None;
    cfg.accel_matrix_sigma = None;
    cfg.gyro_bias_sigma_rad_s = None;
    cfg.gyro_matrix_sigma = None;
    cfg.g_sensitivity_sigma_rad_s_per_m_s2 = None;
    cfg
}

/// Pose attitudes (sensor → ENU): gravity along `dirs` in sensor axes, headings spread.
fn poses_from(dirs: &[Vector3<f64>]) -> Vec<Matrix3<f64>> {
    dirs.iter()
        .enumerate()
        .map(|(i, d)| {
            let h = exp_so3(&(Vector3::z() * (0.7 * i as f64)));
            h * rotation_between(d, &Vector3::z()).unwrap()
        })
        .collect()
}

/// Twelve gravity directions: the six faces of a cube and six of its edges.
fn cube12() -> Vec<Vector3<f64>> {
    vec![
        Vector3::new(0.0, 0.0, 1.0),
        Vector3::new(1.0, 0.0, 0.0),
        Vector3::new(0.0, 1.0, 0.0),
        Vector3::new(0.0, 0.0, -1.0),
        Vector3::new(-1.0, 0.0, 0.0),
        Vector3::new(0.0, -1.0, 0.0),
        Vector3::new(1.0, 1.0, 0.0),
        Vector3::new(0.0, 1.0, 1.0),
        Vector3::new(1.0, 0.0, -1.0),
        Vector3::new(-1.0, 1.0, 0.0),
        Vector3::new(0.0, -1.0, 1.0),
        Vector3::new(-1.0, 0.0, -1.0),
    ]
}

/// A session: each pose held `static_s`, a smooth constant-axis turn of `move_s` to the next.
/// Returns the samples and the static sample ranges.
fn session(
    truth: &Truth,
    poses: &[Matrix3<f64>],
    site: Option<&Site>,
    dt: f64,
    static_s: f64,
    move_s: f64,
) -> (Vec<ImuSample>, Vec<(usize, usize)>) {
    let (g_n, w_n) = match site {
        Some(s) => (
            s.specific_force(LocalFrame::Enu),
            s.earth_rate(LocalFrame::Enu),
        ),
        None => (Vector3::new(0.0, 0.0, G0), Vector3::zeros()),
    };
    let n_s = (static_s / dt).round() as usize;
    let n_m = (move_s / dt).round() as usize;
    let mut out = Vec::new();
    let mut ranges = Vec::new();
    let mut t = 0.0f64;
    let raw = |w: Vector3<f64>, f: Vector3<f64>, dt: f64| {
        let dv = (truth.k_a * f + truth.b_a) * dt;
        let dth = truth.k_g * w + truth.b_g * dt + truth.g * f * dt;
        (dth, dv)
    };
    // Body → inertial: exp([ω_n×] t) R(t).
    let inertial = |r: &Matrix3<f64>, t: f64| exp_so3(&(w_n * t)) * r;
    for (k, r) in poses.iter().enumerate() {
        let first = out.len();
        let f = r.transpose() * g_n;
        let w = r.transpose() * w_n;
        for _ in 0..n_s {
            t += dt;
            let (dth, dv) = raw(w * dt, f, dt);
            out.push(ImuSample {
                t_s: t,
                dt_s: dt,
                dtheta_rad: dth,
                dv_m_s: dv,
            });
        }
        ranges.push((first, out.len()));
        if k + 1 == poses.len() {
            break;
        }
        let phi = log_so3(&(r.transpose() * poses[k + 1]));
        let s_of = |j: usize| {
            let x = j as f64 / n_m as f64;
            x * x * (3.0 - 2.0 * x)
        };
        for j in 1..=n_m {
            let r0 = r * exp_so3(&(phi * s_of(j - 1)));
            let r1 = r * exp_so3(&(phi * s_of(j)));
            let d = inertial(&r0, t).transpose() * inertial(&r1, t + dt);
            let rm = r * exp_so3(&(phi * 0.5 * (s_of(j - 1) + s_of(j))));
            let f = rm.transpose() * g_n;
            t += dt;
            let (dth, dv) = raw(log_so3(&d), f, dt);
            out.push(ImuSample {
                t_s: t,
                dt_s: dt,
                dtheta_rad: dth,
                dv_m_s: dv,
            });
        }
    }
    (out, ranges)
}

fn max_abs(m: &Matrix3<f64>) -> f64 {
    m.amax()
}

fn assert_recovered(c: &ImuCorrection, truth: &Truth, tol: f64) {
    let want = truth.correction();
    let e = [
        (c.accel.bias_m_s2 - want.accel.bias_m_s2).amax(),
        max_abs(&(c.accel.matrix - want.accel.matrix)),
        (c.gyro.bias_rad_s - want.gyro.bias_rad_s).amax(),
        max_abs(&(c.gyro.matrix - want.gyro.matrix)),
    ];
    assert!(e.iter().all(|x| *x < tol), "errors {e:?} above {tol}");
}

#[test]
fn a_noise_free_session_is_recovered_exactly_from_nominal() {
    let truth = Truth::mems();
    let poses = poses_from(&cube12());
    let (samples, ranges) = session(&truth, &poses, None, 0.01, 3.0, 2.0);
    let iv = StaticIntervals::from_ranges(&samples, &ranges).unwrap();
    let cfg = flat();
    let mut scratch = vec![0.0; scratch_len(iv.len())];
    let c = solve(&samples, &iv, None, &cfg, TransitionUse::All, &mut scratch).unwrap();
    assert_recovered(&c.correction, &truth, 1e-9);
    assert!(c.iterations < 20, "{} passes", c.iterations);
    // The attitudes of the poses (up to the common heading nothing observes without a site):
    // gravity in sensor axes.
    for (k, r) in poses.iter().enumerate() {
        let up_est = c.attitudes[k] * Vector3::z();
        assert!((up_est - r.transpose() * Vector3::z()).norm() < 1e-9);
    }
    // σ: finite, positive, and small against the errors the solve removed.
    assert!(c
        .std_dev
        .accel_bias_m_s2
        .iter()
        .all(|s| *s > 0.0 && *s < 0.01));
    assert!(c.std_dev.gyro_matrix.iter().all(|s| *s > 0.0 && *s < 0.01));
    assert!(c.unobservable.is_empty(), "{}", c.unobservable);
}

#[test]
fn with_the_earth_rate_in_the_model_a_noise_free_session_is_recovered() {
    let site = Site::new(50.0 * DEG, 200.0).unwrap();
    let truth = Truth::mems();
    let poses = poses_from(&cube12());
    let (samples, ranges) = session(&truth, &poses, Some(&site), 0.01, 3.0, 2.0);
    let iv = StaticIntervals::from_ranges(&samples, &ranges).unwrap();
    let cfg = flat();
    let mut scratch = vec![0.0; scratch_len(iv.len())];
    let c = solve(
        &samples,
        &iv,
        Some(&site),
        &cfg,
        TransitionUse::All,
        &mut scratch,
    )
    .unwrap();
    // The two-sample coning correction of the sampled inertial rotation leaves ~1e-9 rad.
    assert_recovered(&c.correction, &truth, 1e-7);
    assert!(c.earth_rate_in_model);
    // With the Earth rate the heading is in the model: the attitudes are the truth's.
    for (k, r) in poses.iter().enumerate() {
        let e = log_so3(&(c.attitudes[k] * r)).norm();
        assert!(e < 1e-5, "pose {k}: {e}");
    }
}

#[test]
fn g_sensitivity_is_recovered_when_estimated() {
    let mut truth = Truth::mems();
    truth.g = Matrix3::new(2.0, -1.0, 0.5, 0.3, 1.5, -0.7, -0.4, 0.8, 1.0) * (0.05 * DEG / G0);
    let poses = poses_from(&cube12());
    let (samples, ranges) = session(&truth, &poses, None, 0.01, 3.0, 2.0);
    let iv = StaticIntervals::from_ranges(&samples, &ranges).unwrap();
    let mut cfg = flat();
    cfg.estimate_g_sensitivity = true;
    let mut scratch = vec![0.0; scratch_len(iv.len())];
    let c = solve(&samples, &iv, None, &cfg, TransitionUse::All, &mut scratch).unwrap();
    // dv of a turning sample is its midpoint force × dt here: G·dv is exact to ~1e-9.
    assert_recovered(&c.correction, &truth, 1e-6);
    let ge = (c.correction.gyro.g_sensitivity_rad_s_per_m_s2 - truth.g).amax();
    assert!(ge < 1e-7, "G error {ge}");
}

#[test]
fn calibrate_finds_the_poses_and_reports_quality() {
    let truth = Truth::mems();
    let poses = poses_from(&cube12());
    let (samples, ranges) = session(&truth, &poses, None, 0.01, 4.0, 2.0);
    let rep = calibrate(&samples, None, &flat()).unwrap();
    assert_eq!(rep.intervals.len(), ranges.len());
    for (iv, (a, b)) in rep.intervals.iter().zip(&ranges) {
        // Inside the true dwell, and most of it (the detector trims the edge blocks).
        assert!(iv.first >= *a && iv.end <= *b);
        assert!(iv.end - iv.first >= (b - a) / 2);
    }
    assert_recovered(&rep.calibration.correction, &truth, 1e-9);
    let q = &rep.quality;
    assert!(q.norm_error_worst_m_s2 < 1e-9);
    assert!(q.carry_worst_deg < 1e-7);
    assert!(q.held_out_rms_deg.unwrap() < 1e-6);
    // The nominal correction carries gravity badly and misses g: the figures can fail.
    let q0 = quality(
        &samples,
        &rep.intervals,
        &ImuCorrection::identity(),
        None,
        None,
        G0,
    )
    .unwrap();
    assert!(q0.carry_rms_deg > 1.0 && q0.norm_error_worst_m_s2 > 0.3);
}

#[test]
fn too_few_poses_is_an_error() {
    let truth = Truth::mems();
    let poses = poses_from(&cube12()[..5]);
    let (samples, _) = session(&truth, &poses, None, 0.01, 4.0, 2.0);
    assert!(matches!(
        calibrate(&samples, None, &PoseConfig::default()),
        Err(PoseError::TooFewPoses {
            found: 5,
            needed: 6
        })
    ));
}

#[test]
fn poses_in_a_plane_name_what_is_unobservable() {
    let truth = Truth::mems();
    let dirs: Vec<_> = (0..8)
        .map(|i| {
            let a = i as f64 * 0.8;
            Vector3::new(a.cos(), a.sin(), 0.0)
        })
        .collect();
    let (samples, _) = session(&truth, &poses_from(&dirs), None, 0.01, 4.0, 2.0);
    match calibrate(&samples, None, &PoseConfig::default()) {
        Err(PoseError::TooFewDirections {
            rank,
            missing_direction_s,
            unobservable,
        }) => {
            assert_eq!(rank, 2);
            assert!(missing_direction_s[2].abs() > 0.99);
            // What couples the accelerometers to z is what a plane ⊥ z cannot see.
            let names: Vec<_> = unobservable.names().collect();
            assert!(
                names.contains(&"accel K_xz") && names.contains(&"accel K_yz"),
                "{names:?}"
            );
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_wrong_sample_rate_is_caught() {
    let truth = Truth::mems();
    let poses = poses_from(&cube12());
    let (samples, _) = session(&truth, &poses, None, 0.01, 4.0, 2.0);
    // Rates read at half the true interval: the increments and dt halve, f̃ stays, the angles
    // halve (imucal issue 25).
    let half: Vec<_> = samples
        .iter()
        .map(|s| ImuSample {
            t_s: s.t_s * 0.5,
            dt_s: s.dt_s * 0.5,
            dtheta_rad: s.dtheta_rad * 0.5,
            dv_m_s: s.dv_m_s * 0.5,
        })
        .collect();
    let mut cfg = PoseConfig::default();
    cfg.detector.block_s = 0.25;
    cfg.detector.min_duration_s = 1.0;
    // Either the carry of gravity by the recorded angles (before the solve) or the solved gyro
    // matrix (a common factor of 2 on every angle; the unit's own scale errors are 10 %) says so.
    match calibrate(&half, None, &cfg) {
        Err(PoseError::SampleRate { factor, .. }) => assert_eq!(factor, 2.0),
        Err(PoseError::GyroScale { scale }) => assert!((scale - 2.0).abs() < 0.25, "{scale}"),
        other => panic!("{other:?}"),
    }
    // Increments with a wrong interval: |f̃| is twice g.
    let wrong_dt: Vec<_> = samples
        .iter()
        .map(|s| ImuSample {
            t_s: s.t_s * 0.5,
            dt_s: s.dt_s * 0.5,
            ..*s
        })
        .collect();
    match calibrate(&wrong_dt, None, &cfg) {
        Err(PoseError::AccelMagnitude { ratio }) => assert!((ratio - 2.0).abs() < 0.2),
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_mirrored_gyro_axis_is_caught() {
    let truth = Truth::mems();
    let poses = poses_from(&cube12());
    let (mut samples, _) = session(&truth, &poses, None, 0.01, 4.0, 2.0);
    for s in &mut samples {
        s.dtheta_rad.z = -s.dtheta_rad.z;
    }
    match calibrate(&samples, None, &PoseConfig::default()) {
        Err(PoseError::MirroredGyro { flipped_axes, .. }) => {
            assert_eq!(flipped_axes, [false, false, true])
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn stamps_going_backwards_saturation_and_fast_turns_are_errors() {
    let truth = Truth::mems();
    let poses = poses_from(&cube12());
    let (samples, _) = session(&truth, &poses, None, 0.01, 4.0, 2.0);
    let mut back = samples.clone();
    back[500].t_s = back[498].t_s;
    assert!(matches!(
        calibrate(&back, None, &PoseConfig::default()),
        Err(PoseError::StampsBackwards { sample: 500, .. })
    ));
    let mut cfg = PoseConfig::default();
    cfg.gyro_range_rad_s = Some(60.0 * DEG);
    assert!(matches!(
        calibrate(&samples, None, &cfg),
        Err(PoseError::Saturated { .. })
    ));
    let mut cfg = PoseConfig::default();
    cfg.max_angle_per_sample_rad = 0.005;
    assert!(matches!(
        calibrate(&samples, None, &cfg),
        Err(PoseError::RotationTooFast { .. })
    ));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(6))]
    /// A rotation of the whole session about the vertical (every pose's heading changed by
    /// the same angle) changes nothing of the calibration: the estimate is invariant.
    #[test]
    fn the_estimate_is_invariant_to_a_heading_of_the_whole_session(h in -3.0f64..3.0) {
        let truth = Truth::mems();
        let poses = poses_from(&cube12());
        let turned: Vec<_> = poses
            .iter()
            .map(|r| exp_so3(&(Vector3::z() * h)) * r)
            .collect();
        let cfg = flat();
        let run = |p: &[Matrix3<f64>]| {
            let (samples, ranges) = session(&truth, p, None, 0.02, 3.0, 2.0);
            let iv = StaticIntervals::from_ranges(&samples, &ranges).unwrap();
            let mut scratch = vec![0.0; scratch_len(iv.len())];
            solve(&samples, &iv, None, &cfg, TransitionUse::All, &mut scratch).unwrap()
        };
        let (a, b) = (run(&poses), run(&turned));
        let d = (a.correction.gyro.matrix - b.correction.gyro.matrix).amax()
            .max((a.correction.accel.matrix - b.correction.accel.matrix).amax());
        prop_assert!(d < 1e-9, "{}", d);
        let ds = (a.std_dev.gyro_matrix - b.std_dev.gyro_matrix).amax();
        prop_assert!(ds < 1e-6 * a.std_dev.gyro_matrix.amax());
    }
}
