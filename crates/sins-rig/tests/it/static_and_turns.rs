//! With every error switched off, static readings equal `C g_n` and `C ω_n`, and the gyro
//! increments integrated over the turns reproduce the commanded (or realised) turns.

use nalgebra::Vector3;
use sins_core::frame::LocalFrame;
use sins_core::frame::Site;
use sins_rig::prelude::*;
use sins_testkit::fixtures::*;

fn scenario(rate_hz: f64) -> Scenario {
    let mut sc = Scenario::paper(
        ImuErrors::none(),
        PaperSchedule {
            dwell_s: 3.3,
            series3: true,
            heading_offset_rad: 0.05,
            ..Default::default()
        },
    );
    sc.sample_rate_hz = rate_hz;
    // Dwells of 3.3 s and turns of non-integer length: samples straddle step boundaries.
    sc.turntable.max_rate_rad_s = 19f64.to_radians();
    sc.turntable.max_accel_rad_s2 = 31f64.to_radians();
    sc
}

/// Static means equal C·g_n and C·ω_n to 1e-12 relative: in a dwell each increment is the
/// precomputed `C g_n dt`, so only the rounding of the sum (N ≈ 300 terms, ~1e-14) remains.
#[test]
fn static_means_are_exact() {
    for rate in [1.0, 100.0, 2000.0] {
        let mut sc = scenario(rate);
        if rate > 1000.0 {
            // Keep the debug-build test short at 2 kHz: the paper's series 1 only.
            sc.schedule.steps.truncate(9);
        }
        let site = sc.site;
        let (g_n, w_n) = (
            site.specific_force(LocalFrame::Onhe),
            site.earth_rate(LocalFrame::Onhe),
        );
        let means = all_dwell_means(&sc);
        assert_eq!(means.len(), if rate > 1000.0 { 5 } else { 3 * 5 });
        for (d, w, f) in means {
            let c = d.attitude.dcm();
            assert!(
                (f - c * g_n).norm() <= 1e-12 * g_n.norm(),
                "{rate} Hz step {}: {f} vs {}",
                d.step_index,
                c * g_n
            );
            assert!(
                (w - c * w_n).norm() <= 1e-12 * w_n.norm(),
                "{rate} Hz step {}: {w} vs {}",
                d.step_index,
                c * w_n
            );
        }
    }
}

/// Integrating the gyro increments (strapdown, two-sample coning correction) from the true
/// initial attitude reproduces the true attitude at every sample to 1e-10 rad over the whole
/// paper schedule (13 turns, 500° of turning): the increments are exact integrals, and the
/// remaining error is that of the coning algorithm (~1e-13 per turn sample at 100 Hz).
#[test]
fn integrated_gyros_follow_the_truth() {
    for errors in [
        TurntableErrors::default(),
        TurntableErrors {
            per_turn_sigma_rad: 1e-4,
            encoder_sigma_rad: 5e-5,
            scale_error: 2e-4,
            axis_misalignment_rad: [[1e-4, -2e-4], [0.0, 3e-4], [2e-4, 1e-4]],
            wobble_amplitude_rad: 5e-5,
            fixed_turn_errors_rad: vec![1e-4, -1e-4],
        },
    ] {
        let mut sc = scenario(100.0);
        sc.turntable.errors = errors;
        let site = sc.site;
        let sim = Simulator::new(&sc).unwrap();
        let c0 = Simulator::dwells(&sc).unwrap()[0].attitude.dcm();
        let mut sd = Strapdown::new(c0, site.earth_rate(LocalFrame::Onhe), sim.dt_s());
        let mut worst = 0.0f64;
        for (s, truth) in sim {
            sd.step(&s.dtheta_rad);
            worst = worst.max(angle_between(&sd.c, &truth.attitude.dcm()));
        }
        assert!(
            worst < 1e-10,
            "attitude from integrated gyros is off by {worst:e} rad"
        );
    }
}

/// Each turn's attitude change (between the dwells around it) is the commanded turn: a rotation
/// by the commanded angle about the commanded platform axis, `P_after = ΔC P_before`. With turn
/// errors on it is the realised angle instead, and the gyros measure it.
#[test]
fn turns_are_the_commanded_turns() {
    let mut sc = scenario(100.0);
    let dwells = Simulator::dwells(&sc).unwrap();
    let q = sc.turntable.q_sensor_from_platform;
    let mut di = 0;
    for (i, step) in sc.schedule.steps.iter().enumerate() {
        if let Step::Turn {
            axis, angle_rad, ..
        } = *step
        {
            while dwells[di + 1].step_index < i {
                di += 1;
            }
            let (before, after) = (dwells[di].attitude.dcm(), dwells[di + 1].attitude.dcm());
            let p_before = q.transpose() * before;
            let p_after = q.transpose() * after;
            let expected = axis.turn_matrix(angle_rad) * p_before;
            assert!((p_after - expected).norm() < 1e-14, "step {i}");
        }
    }
    // Realised turns with fixed errors: the gyro-integrated turn angle shows the error.
    let errs: Vec<f64> = (0..sc.schedule.n_turns())
        .map(|k| if k % 2 == 0 { 1e-4 } else { -1e-4 })
        .collect();
    sc.turntable.errors = TurntableErrors::fixed(errs.clone());
    sc.site = Site::new(0.5, 0.0).unwrap();
    let dwells = Simulator::dwells(&sc).unwrap();
    let sim = Simulator::new(&sc).unwrap();
    assert_eq!(sim.turntable_errors().angle_error_rad, errs);
    // The Earth rate adds C(t) ω_n to the gyros; remove it with the truth to isolate the turn.
    let mut turn_angle = vec![Vector3::zeros(); sc.schedule.steps.len()];
    for (s, truth) in sim {
        if truth.moving {
            turn_angle[truth.step_index] += s.dtheta_rad;
        }
    }
    let mut k = 0;
    for (i, step) in sc.schedule.steps.iter().enumerate() {
        if let Step::Turn {
            axis, angle_rad, ..
        } = *step
        {
            let before = dwells
                .iter()
                .rev()
                .find(|d| d.step_index < i)
                .unwrap()
                .attitude
                .dcm();
            let after = dwells
                .iter()
                .find(|d| d.step_index > i)
                .unwrap()
                .attitude
                .dcm();
            // Q = I: the sensor attitude is the platform's.
            let expected = axis.turn_matrix(angle_rad + errs[k]) * before;
            assert!((after - expected).norm() < 1e-14, "step {i}");
            let realised = (angle_rad + errs[k]).abs();
            // Summed gyro increments ≈ angle·axis + ∫Cω_n dt (≤ Ω·T ≈ 3e-4 rad here).
            let gyro = turn_angle[i].norm();
            assert!(
                (gyro - realised).abs() < 5e-4,
                "step {i}: {gyro} vs {realised}"
            );
            k += 1;
        }
    }
}

/// The truth's table angles: commanded and realised cumulative angles per platform axis.
#[test]
fn truth_table_angles() {
    let mut sc = scenario(50.0);
    sc.turntable.errors.scale_error = 1e-3;
    let last = Simulator::new(&sc).unwrap().last().unwrap().1;
    let pi = std::f64::consts::PI;
    // Z: 4·π/8 + π + 4·π/8 (series 3); X: 4·π/8.
    assert!(
        (last.table_angle_commanded_rad - Vector3::new(pi / 2.0, 0.0, 2.0 * pi)).norm() < 1e-12
    );
    assert!((last.table_angle_actual_rad - last.table_angle_commanded_rad * 1.001).norm() < 1e-12);
    assert!(!last.moving);
}
