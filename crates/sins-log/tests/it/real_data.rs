//! The real navigation-grade recording of `../shared/data/psins-lasergyro` (a vehicle standing
//! still "with some disturbance"): the static detector keeps the quiet part of it and the
//! two-vector method (eq. 1) aligns it to the attitude in the file's header.
//!
//! The data lives outside the repository: `$SINS_DATA_DIR` (default `../shared/data` from the
//! repository root). Without it the test notes that and passes, unless `CI=true`.

use nalgebra::Matrix3;
use sins_core::filters::{PositionAverager, StaticDetector, StaticDetectorConfig};
use sins_core::prelude::*;
use sins_log::psins::read_psins;

#[test]
fn lasergyro_static_alignment() {
    let Some(p) = sins_testkit::data::lasergyro_file() else {
        return;
    };
    let rec = read_psins(&p).unwrap();
    let total_s: f64 = rec.samples.iter().map(|s| s.dt_s).sum();
    // Static detection on the disturbed base: the quiet intervals cover most of the record.
    let mut det = StaticDetector::new(StaticDetectorConfig::default()).unwrap();
    let mut quiet = Vec::new();
    for s in &rec.samples {
        quiet.extend(det.push(s.t_s, s.dt_s, &s.dtheta_rad, &s.dv_m_s).unwrap());
    }
    quiet.extend(det.finish());
    let quiet_s: f64 = quiet.iter().map(|r| r.duration_s).sum();
    println!(
        "{} static intervals, {quiet_s:.0} s of {total_s:.0} s",
        quiet.len()
    );
    assert!(quiet_s > 0.8 * total_s, "{quiet_s} of {total_s}");
    // The whole record averaged, then aligned. PSINS sensor axes are (right, forward, up); ours
    // for Euler angles (forward, left, up): x_flu = M x_rfu.
    let mut avg = PositionAverager::new();
    for s in &rec.samples {
        avg.push(s.t_s, s.dt_s, &s.dtheta_rad, &s.dv_m_s).unwrap();
    }
    let r = avg.reading().unwrap();
    let m = Matrix3::new(0.0, 1.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 1.0);
    let att = two_vector(
        &(m * r.specific_force_m_s2),
        &(m * r.rate_rad_s),
        LocalFrame::Enu,
        &TwoVectorConfig::default(),
    )
    .unwrap();
    let e = att.euler();
    let h = &rec.header;
    // PSINS yaw is counter-clockwise from north: heading = −yaw.
    let heading_header = -h.pitch_roll_yaw0_rad.z;
    println!(
        "two-vector: heading {:.4}°, pitch {:.4}°, roll {:.4}°; header (\"maybe inaccurate\"): heading {:.4}°",
        e.heading_rad.to_degrees(),
        e.pitch_rad.to_degrees(),
        e.roll_rad.to_degrees(),
        heading_header.to_degrees()
    );
    // The header's attitude is only a rough start value: 3° in heading, 1.5° in tilt.
    assert!(wrap(e.heading_rad - heading_header).abs() < 3.0 * DEG);
    assert!((e.pitch_rad - h.pitch_roll_yaw0_rad.x).abs() < 1.5 * DEG);
    assert!((e.roll_rad - h.pitch_roll_yaw0_rad.y).abs() < 1.5 * DEG);
    // The two halves of the record, aligned separately, agree in tilt to 0.2°. In heading they
    // differ by about 3°: the disturbed vehicle's attitude drifts by ~0.1° over the record,
    // ~0.4 deg/h of mean rate, which the two-vector method takes for Earth rate (the limit of
    // any single-position method on a moving base; an inertial-frame alignment integrating the
    // gyros would remove it). The bound says so: 5°.
    let half = rec.samples.len() / 2;
    let align = |part: &[sins_core::sample::ImuSample]| {
        let mut a = PositionAverager::new();
        for s in part {
            a.push(s.t_s, s.dt_s, &s.dtheta_rad, &s.dv_m_s).unwrap();
        }
        let r = a.reading().unwrap();
        two_vector(
            &(m * r.specific_force_m_s2),
            &(m * r.rate_rad_s),
            LocalFrame::Enu,
            &TwoVectorConfig::default(),
        )
        .unwrap()
    };
    let (a1, a2) = (align(&rec.samples[..half]), align(&rec.samples[half..]));
    let d = a1.euler().wrapped_sub(&a2.euler());
    println!(
        "halves differ by heading {:.4}°, pitch {:.4}°, roll {:.4}°",
        d.heading_rad.to_degrees(),
        d.pitch_rad.to_degrees(),
        d.roll_rad.to_degrees()
    );
    assert!(
        d.heading_rad.abs() < 5.0 * DEG
            && d.pitch_rad.abs() < 0.2 * DEG
            && d.roll_rad.abs() < 0.2 * DEG
    );
    // The Earth rate the gyros see is the site's: 15.04 deg/h, the horizontal part at 34.25° N
    // 12.43 deg/h (README of the data), to the accuracy of a disturbed vehicle (0.5 deg/h).
    let site = Site::new(h.latitude_rad, h.height_m).unwrap();
    let w_n = att.dcm().transpose() * (m * r.rate_rad_s);
    let horizontal = (w_n - LocalFrame::Enu.up() * LocalFrame::Enu.up().dot(&w_n)).norm();
    assert!(
        (horizontal - site.horizontal_earth_rate()).abs() < 0.5 * DEG_PER_HOUR,
        "{}",
        horizontal / DEG_PER_HOUR
    );
}

fn wrap(a: f64) -> f64 {
    sins_core::attitude::wrap_pi(a)
}
