//! Property tests of the frames, attitude conversions, the two-vector method (eq. 1) and its
//! first-order error model (eq. 2), over random attitudes, latitudes in (−80°, 80°) and all
//! three local-level frames.

use approx::assert_relative_eq;
use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;
use sins_core::attitude::{Attitude, Euler};
use sins_core::prelude::*;
use sins_testkit::strategies::{frame, latitude, rotation};

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn two_vector_is_a_rotation_and_exact(r in rotation(), lat in latitude(), f in frame()) {
        let site = Site::new(lat, 150.0).unwrap();
        let truth = Attitude::from_dcm(f, r).unwrap();
        let f_s = truth.dcm() * site.specific_force(f);
        let w_s = truth.dcm() * site.earth_rate(f);
        let est = two_vector(&f_s, &w_s, f, &TwoVectorConfig::default()).unwrap();
        let c = est.dcm();
        prop_assert!((c.transpose() * c - Matrix3::identity()).abs().max() < 1e-14);
        prop_assert!((c.determinant() - 1.0).abs() < 1e-14);
        prop_assert!((c - truth.dcm()).abs().max() < 1e-12, "{}", (c - truth.dcm()).abs().max());
        prop_assert!(est.error_to(&truth).angle_rad() < 1e-12);
    }

    #[test]
    fn euler_angles_agree_between_frames(r in rotation(), f in frame()) {
        let a = Attitude::from_dcm(f, r).unwrap();
        let e = a.euler();
        // Away from gimbal lock heading and roll are well defined.
        prop_assume!(e.pitch_rad.abs() < 85.0 * DEG);
        for g in LocalFrame::ALL {
            let b = a.in_frame(g);
            let d = b.euler().wrapped_sub(&e);
            prop_assert!(d.to_vector().norm() < 1e-12, "{:?} vs {:?}", b.euler(), e);
            // The same Euler angles rebuild the attitude in each frame.
            let back = Attitude::from_euler(g, e);
            prop_assert!((back.dcm() - b.dcm()).abs().max() < 1e-12);
        }
    }

    #[test]
    fn quaternion_round_trip(r in rotation(), f in frame()) {
        let a = Attitude::from_dcm(f, r).unwrap();
        let q = a.quaternion();
        let v = Vector3::new(0.3, -1.2, 2.0);
        assert_relative_eq!(q * v, a.dcm() * v, epsilon = 1e-13);
        let b = Attitude::from_quaternion(f, &q);
        prop_assert!((b.dcm() - a.dcm()).abs().max() < 1e-14);
    }

    /// Eq. (2): the predicted errors equal those of the algorithm run on biased readings, up to
    /// second-order terms.
    #[test]
    fn error_model_matches_perturbation(
        r in rotation(), lat in latitude(), f in frame(),
        ba in prop::array::uniform3(-2e-4..2e-4f64),
        bw in prop::array::uniform3(-0.01..0.01f64),
    ) {
        let site = Site::new(lat, 0.0).unwrap();
        let truth = Attitude::from_dcm(f, r).unwrap();
        prop_assume!(truth.euler().pitch_rad.abs() < 80.0 * DEG);
        let da = Vector3::from(ba) * G0;
        let dw = Vector3::from(bw) * DEG_PER_HOUR;
        let f_s = truth.dcm() * site.specific_force(f) + da;
        let w_s = truth.dcm() * site.earth_rate(f) + dw;
        let cfg = TwoVectorConfig::default();
        let est = two_vector(&f_s, &w_s, f, &cfg).unwrap();
        let actual = est.error_to(&truth);
        let model = two_vector_error_model(&truth, &site, &da, &dw, &cfg).unwrap();
        // The first-order errors are ε ≲ δω/(Ω cos φ) ≈ 4e-3 rad at 80°; the neglected terms are
        // O(ε²) ≈ ε·4e-3 relative, so 1 % of the largest component (+1e-9 rad) is a strict bound.
        let scale = model.phi.phi_onhe_rad.abs().max();
        let diff = (actual.phi_onhe_rad - model.phi.phi_onhe_rad).abs().max();
        prop_assert!(diff < 0.01 * scale + 1e-9, "Φ model {:?} actual {:?}", model.phi, actual);
        // Euler errors (estimated − true) agree too (the linearised kinematics add a further
        // O(ε·tan ϑ) term, hence 3 %).
        let de = est.euler().wrapped_sub(&truth.euler());
        let dm = model.euler.to_vector();
        let escale = dm.abs().max();
        prop_assert!((de.to_vector() - dm).abs().max() < 0.03 * escale + 1e-8,
            "Euler model {:?} actual {:?}", model.euler, de);
    }
}

/// Eq. (2) as printed (with δa_H read as δa_E, method.md §7), level and heading north.
#[test]
fn error_model_is_equation_2_when_level_and_north() {
    let site = Site::new(60.0 * DEG, 0.0).unwrap();
    let g = site.gravity_m_s2;
    for f in LocalFrame::ALL {
        let truth = Attitude::from_euler(f, Euler::default());
        let (da_n, da_e, dw_e) = (1.5e-4 * G0, -2e-4 * G0, 0.01 * DEG_PER_HOUR);
        // Biases given on the geographic axes, converted to sensor axes.
        let c = truth.in_frame(LocalFrame::Onhe).dcm();
        let da = c * Vector3::new(da_n, 0.3, da_e);
        let dw = c * Vector3::new(0.004 * DEG_PER_HOUR, -0.002 * DEG_PER_HOUR, dw_e);
        let m =
            two_vector_error_model(&truth, &site, &da, &dw, &TwoVectorConfig::default()).unwrap();
        let (s, co) = (site.latitude_rad.sin(), site.latitude_rad.cos());
        let dpsi = da_e / g * s / co - dw_e / (EARTH_RATE_RAD_S * co);
        assert_relative_eq!(m.euler.heading_rad, dpsi, max_relative = 1e-12);
        assert_relative_eq!(m.euler.pitch_rad, da_n / g, max_relative = 1e-12);
        assert_relative_eq!(m.euler.roll_rad, -da_e / g, max_relative = 1e-12);
    }
}

/// The paper's §5 case: ±0.01 deg/h and ±2e-4 g give about ±5 arcmin of azimuth and at most
/// ±1 arcmin of vertical error at 60°.
#[test]
fn paper_two_vector_magnitudes() {
    let site = Site::new(60.0 * DEG, 0.0).unwrap();
    let truth = Attitude::from_euler(LocalFrame::Onhe, Euler::new(-90.0 * DEG, 0.0, 0.0));
    let mut worst_az: f64 = 0.0;
    let mut worst_tilt: f64 = 0.0;
    for signs in 0..64u32 {
        let s = |k: u32| if signs >> k & 1 == 1 { 1.0 } else { -1.0 };
        let da = Vector3::new(s(0), s(1), s(2)) * 2e-4 * G0;
        let dw = Vector3::new(s(3), s(4), s(5)) * 0.01 * DEG_PER_HOUR;
        let m =
            two_vector_error_model(&truth, &site, &da, &dw, &TwoVectorConfig::default()).unwrap();
        worst_az = worst_az.max(m.euler.heading_rad.abs());
        worst_tilt = worst_tilt
            .max(m.euler.pitch_rad.abs())
            .max(m.euler.roll_rad.abs());
    }
    assert!(
        (worst_az / ARCMIN - 5.0).abs() < 1.0,
        "azimuth {} arcmin",
        worst_az / ARCMIN
    );
    assert!(
        worst_tilt / ARCMIN <= 1.0,
        "tilt {} arcmin",
        worst_tilt / ARCMIN
    );
}

#[test]
fn bad_input_errors() {
    let cfg = TwoVectorConfig::default();
    let f = LocalFrame::Onhe;
    let ok_f = Vector3::new(0.0, 9.8, 0.0);
    let ok_w = Vector3::new(3e-5, 5e-5, 0.0);
    let nan = Vector3::new(f64::NAN, 0.0, 0.0);
    assert!(matches!(
        two_vector(&nan, &ok_w, f, &cfg),
        Err(Error::NonFinite { .. })
    ));
    assert!(matches!(
        two_vector(&ok_f, &nan, f, &cfg),
        Err(Error::NonFinite { .. })
    ));
    let inf = Vector3::new(f64::INFINITY, 0.0, 0.0);
    assert!(matches!(
        two_vector(&inf, &ok_w, f, &cfg),
        Err(Error::NonFinite { .. })
    ));
    assert!(matches!(
        two_vector(&Vector3::zeros(), &ok_w, f, &cfg),
        Err(Error::ZeroVector { what }) if what.contains("specific force")
    ));
    assert!(matches!(
        two_vector(&ok_f, &Vector3::zeros(), f, &cfg),
        Err(Error::ZeroVector { what }) if what.contains("rate")
    ));
    // At 89.9° the Earth rate is 0.1° from the vertical: the error names the angle.
    let site = Site::new(89.9 * DEG, 0.0).unwrap();
    match two_vector(&site.specific_force(f), &site.earth_rate(f), f, &cfg) {
        Err(Error::NearlyParallel { angle_rad, .. }) => {
            assert!((angle_rad / DEG - 0.1).abs() < 1e-9, "{}", angle_rad / DEG)
        }
        other => panic!("{other:?}"),
    }
    // Antiparallel is parallel too.
    assert!(matches!(
        two_vector(&ok_f, &-ok_f, f, &cfg),
        Err(Error::NearlyParallel { .. })
    ));
    // The error model at a latitude without horizontal Earth rate.
    let truth = Attitude::from_euler(f, Euler::default());
    let z = Vector3::zeros();
    assert!(matches!(
        two_vector_error_model(&truth, &site, &z, &z, &cfg),
        Err(Error::PolarLatitude { .. })
    ));
    let msg = format!(
        "{}",
        Error::NearlyParallel {
            angle_rad: 0.001,
            min_angle_rad: 0.01
        }
    );
    assert!(msg.contains("deg apart"), "{msg}");
}
