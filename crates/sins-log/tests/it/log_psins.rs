//! The PSINS reader on the shared real recording (`lasergyro.imu`): 184,718 samples at 100 Hz
//! whose mean rate and specific force have the magnitudes its README states.
//!
//! The data lives outside the repository: `$SINS_DATA_DIR` (default `../shared/data` from the
//! repository root). Without it the test notes that and passes, unless `CI=true`.

use sins_core::units::{DEG, DEG_PER_HOUR};
use sins_log::psins::read_psins;

#[test]
fn lasergyro_has_the_readme_counts_and_magnitudes() {
    let Some(p) = sins_testkit::data::lasergyro_file() else {
        return;
    };
    let rec = read_psins(&p).unwrap();
    let h = &rec.header;
    assert_eq!(rec.samples.len(), 184_718);
    assert!((h.ts_s - 0.01).abs() < 1e-15);
    assert!((h.latitude_rad / DEG - 34.246048).abs() < 1e-9);
    assert!((h.g_m_s2 - 9.780327).abs() < 1e-12);
    assert!((h.pitch_roll_yaw0_rad.z / DEG + 90.6).abs() < 1e-9);
    // 100 Hz: consecutive samples 10 ms apart, spanning about 1847 s.
    let first = rec.samples.first().unwrap();
    let last = rec.samples.last().unwrap();
    let rate = (rec.samples.len() - 1) as f64 / (last.t_s - first.t_s);
    assert!((rate - 100.0).abs() < 1e-6, "{rate}");
    assert!((last.t_s - 1847.18).abs() < 1e-6);
    let n = rec.samples.len() as f64;
    let dtheta: nalgebra::Vector3<f64> = rec.samples.iter().map(|s| s.dtheta_rad).sum();
    let dv: nalgebra::Vector3<f64> = rec.samples.iter().map(|s| s.dv_m_s).sum();
    let rate_deg_h = (dtheta / (n * h.ts_s)).norm() / DEG_PER_HOUR;
    let force = (dv / (n * h.ts_s)).norm();
    // README: mean angular rate ≈ 14.85 deg/h, mean specific force ≈ 9.795 m/s².
    assert!(
        (rate_deg_h - 14.85).abs() < 0.05,
        "mean rate {rate_deg_h} deg/h"
    );
    assert!(
        (force - 9.795).abs() < 0.0005,
        "mean specific force {force} m/s²"
    );
}
