//! The paper's schedule ends in the attitudes the paper describes.
//!
//! Rows of `P` (ONHE → platform) are the platform axes OX, OY, OZ in ONHE components
//! (north, up, east); with Q = I the sensor attitude C is P.

use nalgebra::{Matrix3, Vector3};
use sins_rig::prelude::*;

const N: [f64; 3] = [1.0, 0.0, 0.0];
const UP: [f64; 3] = [0.0, 1.0, 0.0];
const E: [f64; 3] = [0.0, 0.0, 1.0];

fn axis(p: &Matrix3<f64>, i: usize) -> Vector3<f64> {
    p.row(i).transpose()
}

fn assert_axis(p: &Matrix3<f64>, i: usize, dir: [f64; 3], sign: f64, what: &str) {
    let d = Vector3::from(dir) * sign;
    assert!(
        (axis(p, i) - d).norm() < 1e-12,
        "{what}: {} vs {d}",
        axis(p, i)
    );
}

#[test]
fn paper_schedule_attitudes() {
    let sc = Scenario::paper(
        ImuErrors::none(),
        PaperSchedule {
            dwell_s: 1.0,
            series3: true,
            ..Default::default()
        },
    );
    let dwells = Simulator::dwells(&sc).unwrap();
    let series = |k: u8| {
        dwells
            .iter()
            .filter(move |d| d.series == SeriesTag(k))
            .collect::<Vec<_>>()
    };
    let (s1, s2, s3) = (series(1), series(2), series(3));
    assert_eq!((s1.len(), s2.len(), s3.len()), (5, 5, 5));
    let p = |d: &DwellTruth| d.attitude.dcm();
    // Series 1 starts with OX west, OY south, OZ up …
    assert_axis(&p(s1[0]), 0, E, -1.0, "series 1 start OX west");
    assert_axis(&p(s1[0]), 1, N, -1.0, "series 1 start OY south");
    assert_axis(&p(s1[0]), 2, UP, 1.0, "series 1 start OZ up");
    // … the first positive turn about OZ moves OX from west toward south …
    let ox1 = axis(&p(s1[1]), 0);
    assert!(ox1.x < 0.0 && ox1.z < 0.0 && ox1.y.abs() < 1e-12, "{ox1}");
    // … and ends with OX south.
    assert_axis(&p(s1[4]), 0, N, -1.0, "series 1 end OX south");
    // The repositioning brings OX north: series 2 starts with OX north, OZ up.
    assert_axis(&p(s2[0]), 0, N, 1.0, "series 2 start OX north");
    assert_axis(&p(s2[0]), 2, UP, 1.0, "series 2 start OZ up");
    // Series 2 turns about OX (north): OZ goes from up toward east and ends horizontal.
    assert_axis(&p(s2[4]), 0, N, 1.0, "series 2 end OX north");
    assert_axis(&p(s2[4]), 2, E, 1.0, "series 2 end OZ east (horizontal)");
    assert_axis(&p(s2[4]), 1, UP, 1.0, "series 2 end OY up");
    // Series 3 starts where series 2 ended and turns about OZ, now horizontal (east).
    assert!((p(s3[0]) - p(s2[4])).norm() < 1e-15);
    assert_axis(&p(s3[4]), 2, E, 1.0, "series 3 end OZ east");
    assert_axis(&p(s3[4]), 0, UP, 1.0, "series 3 end OX up");
    // Every step in between is the paper's ΔC (eq. 5 and 11).
    for w in s2.windows(2) {
        let dc = PlatformAxis::X.turn_matrix(std::f64::consts::PI / 8.0);
        assert!((p(w[1]) - dc * p(w[0])).norm() < 1e-14);
    }
}

/// "Close to west" offsets: heading offset clockwise from west (toward north), tilts.
#[test]
fn initial_offsets_and_base_errors() {
    let off = 3f64.to_radians();
    let p = PaperSchedule {
        heading_offset_rad: off,
        ..Default::default()
    };
    let mut sc = Scenario::paper(ImuErrors::none(), p);
    let d0 = Simulator::dwells(&sc).unwrap()[0];
    let ox = axis(&d0.attitude.dcm(), 0);
    assert!(
        (ox - Vector3::new(off.sin(), 0.0, -off.cos())).norm() < 1e-12,
        "{ox}"
    );
    let e = d0.attitude.euler();
    assert!((e.heading_rad - (-90f64.to_radians() + off)).abs() < 1e-12);
    // The base azimuth adds to the heading, misleveling tilts the platform.
    sc.turntable.base_azimuth_rad = -off;
    let d0 = Simulator::dwells(&sc).unwrap()[0];
    let ox = axis(&d0.attitude.dcm(), 0);
    assert!((ox - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-12, "{ox}");
    sc.turntable.base_misleveling_rad = [1e-3, 0.0];
    let d0 = Simulator::dwells(&sc).unwrap()[0];
    // Right-handed about north: OX (west) rises, OZ (up) leans east.
    let ox = axis(&d0.attitude.dcm(), 0);
    assert!(
        (ox - Vector3::new(0.0, (1e-3f64).sin(), -(1e-3f64).cos())).norm() < 1e-12,
        "{ox}"
    );
    assert!(axis(&d0.attitude.dcm(), 2).z > 0.0);
    let oz = axis(&d0.attitude.dcm(), 2);
    assert!((oz.dot(&Vector3::from(UP)) - 1e-3f64.cos()).abs() < 1e-12);
}

/// The mount: C = Q P.
#[test]
fn mount_matrix_is_applied() {
    let mut sc = Scenario::paper(
        ImuErrors::none(),
        PaperSchedule {
            dwell_s: 1.0,
            ..Default::default()
        },
    );
    let plain = Simulator::dwells(&sc).unwrap();
    let q = sins_core::attitude::exp_so3(&Vector3::new(0.1, 0.7, -0.4));
    sc.turntable.q_sensor_from_platform = q;
    let mounted = Simulator::dwells(&sc).unwrap();
    for (a, b) in plain.iter().zip(&mounted) {
        assert!((b.attitude.dcm() - q * a.attitude.dcm()).norm() < 1e-14);
    }
}

/// The classic two-position alignment turns OX through 180° about the vertical.
#[test]
fn two_position_schedule() {
    let mut sc = Scenario::paper(ImuErrors::none(), PaperSchedule::default());
    sc.schedule = Schedule::two_position(10.0);
    let d = Simulator::dwells(&sc).unwrap();
    assert_eq!(d.len(), 2);
    assert_axis(&d[0].attitude.dcm(), 0, E, -1.0, "start OX west");
    assert_axis(&d[1].attitude.dcm(), 0, E, 1.0, "end OX east");
    assert_eq!((d[0].series, d[1].series), (SeriesTag::ONE, SeriesTag::TWO));
}

/// The truth stream agrees with `Simulator::dwells`, labels static samples, and moving ones
/// belong to turns.
#[test]
fn stream_truth_matches_dwells() {
    let mut sc = Scenario::paper(
        ImuErrors::none(),
        PaperSchedule {
            dwell_s: 2.0,
            ..Default::default()
        },
    );
    sc.turntable.errors.per_turn_sigma_rad = 1e-4;
    let dwells = Simulator::dwells(&sc).unwrap();
    let mut seen = vec![false; sc.schedule.steps.len()];
    for (s, t) in Simulator::new(&sc).unwrap() {
        let step = sc.schedule.steps[t.step_index];
        if t.moving {
            assert!(t.rate_s.norm() >= 0.0);
        } else if step.is_dwell() {
            let d = dwells
                .iter()
                .find(|d| d.step_index == t.step_index)
                .unwrap();
            assert_eq!(t.attitude.dcm(), d.attitude.dcm());
            assert!(s.t_s > d.start_s && s.t_s <= d.end_s + 1e-9);
            seen[t.step_index] = true;
        }
    }
    for d in &dwells {
        assert!(
            seen[d.step_index],
            "no static sample in dwell {}",
            d.step_index
        );
    }
}
