//! Host-stamp jitter in a driver's log: a simulated paper session written as
//! `sensor_msgs/msg/Imu` rates stamped by the host, the stamps jittering uniformly by up to
//! ±`jitter` of the period about the true times, calibrated with `sins calibrate`.
//!
//! The reader rebuilds increments as rate × interval; over the raw stamp intervals the
//! jitter weighted the samples of a quantized gyro (1″ quantum: 100 deg/h per tick at
//! 100 Hz) unevenly and moved each dwell's mean rate by 0.05 … 0.1 deg/h at ±10 %: the
//! joint model's heading moved by up to 1.9σ from the jitter-free log's and its χ² check
//! failed (1.2 and 1.4 × the limit). Over the smoothed intervals
//! (`sins_log::STAMP_SMOOTHING_INTERVALS`) the result does not depend on the jitter's size.

use std::path::{Path, PathBuf};

use crate::driver_logs::{calibrate_json, driver_log, Flaws};

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sins-stamp-jitter-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A simulated paper session (navigation-grade IMU, 20 s dwells, scenario seed `seed`) as a
/// driver logs it ([`driver_log`]): host stamps jittering uniformly by up to ±`jitter` × the
/// period about the true times, no message dropped or repeated.
fn jittered_log(path: &Path, jitter: f64, seed: u64) {
    driver_log(
        path,
        &Flaws {
            jitter,
            seed,
            ..Flaws::default()
        },
    );
}

/// What one calibration of a jittered log gave.
#[derive(Debug, Clone, Copy)]
struct Outcome {
    /// Heading error \[arcmin\].
    heading_err_arcmin: f64,
    /// Predicted heading σ \[arcmin\].
    heading_sigma_arcmin: f64,
    /// The fit check's χ² over its limit (0 when there is none).
    chi2_over_limit: f64,
}

fn calibrate(p: &Path, model: &str) -> Outcome {
    let v = calibrate_json(p, model);
    let sigma = v["predicted_error_std_arcmin"][0].as_f64().unwrap();
    let z = v["attitude_error_sigmas"][0].as_f64().unwrap();
    let chi2_over_limit = match &v["fit_check"] {
        serde_json::Value::Null => 0.0,
        f => f["chi2"].as_f64().unwrap() / f["chi2_limit"].as_f64().unwrap(),
    };
    Outcome {
        heading_err_arcmin: z * sigma,
        heading_sigma_arcmin: sigma,
        chi2_over_limit,
    }
}

/// The numbers behind the finding: heading error and σ of both models for several jitter
/// amplitudes and seeds (`cargo test -p sins-cli --test it stamp_jitter_table --
/// --ignored --nocapture`).
#[test]
#[ignore = "a measurement: prints a table"]
fn stamp_jitter_table() {
    let dir = temp_dir("table");
    for jitter in [0.0, 0.005, 0.02, 0.1] {
        for seed in [301u64, 302, 303] {
            let p = dir.join(format!("j{jitter}-s{seed}.mcap"));
            jittered_log(&p, jitter, seed);
            for model in ["consistent", "joint"] {
                let o = calibrate(&p, model);
                eprintln!(
                    "jitter {:5.1} %  seed {seed}  {model:10}  heading err {:7.2}'  σ {:6.2}'  \
                     z {:5.2}  χ²/limit {:5.2}",
                    jitter * 100.0,
                    o.heading_err_arcmin,
                    o.heading_sigma_arcmin,
                    o.heading_err_arcmin / o.heading_sigma_arcmin,
                    o.chi2_over_limit
                );
            }
            std::fs::remove_file(&p).ok();
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// Measured (seeds 301, 302, 303; joint model): over the raw stamp intervals the heading at
/// ±10 % lay 1.25σ, 0.71σ, 0.06σ from the one at ±0.5 % and 1.97σ, 1.15σ, 0.13σ from the
/// jitter-free log's, χ²/limit 1.18, 1.36, 0.60; over the smoothed intervals the ±10 % and
/// ±0.5 % headings agree to 0.04σ, the ±10 % ones lie 0.27σ, 0.36σ, 0.58σ from the
/// jitter-free log's (what is left is the same at every jitter: the first 128 intervals kept
/// raw, dwell edges and the averager's 1 s batches falling a sample apart), 0.01σ, 1.90σ,
/// 0.74σ from the truth, χ²/limit 0.28 … 0.51, σ 1.01 × the jitter-free one. The consistent
/// model's σ at ±10 % was 1.39, 1.15, 1.38 × its σ at ±0.5 %, now 1.00 ×. The bounds leave
/// room for other seeds: 0.1σ between the jitters, 1σ from the jitter-free log, 3σ from the
/// truth, σ within 1.5 × (joint), 10 % (consistent, between the jitters).
#[test]
fn a_jittered_driver_log_calibrates_as_its_jitter_free_twin() {
    let dir = temp_dir("regression");
    for seed in [301u64, 302, 303] {
        let at = |jitter: f64| {
            let p = dir.join(format!("j{jitter}-s{seed}.mcap"));
            jittered_log(&p, jitter, seed);
            let o = (calibrate(&p, "joint"), calibrate(&p, "consistent"));
            std::fs::remove_file(&p).ok();
            o
        };
        let (clean, _) = at(0.0);
        let (small, small_c) = at(0.005);
        let (large, large_c) = at(0.1);
        let sigma = clean.heading_sigma_arcmin;
        for (jitter, o) in [(0.005, small), (0.1, large)] {
            let what = format!(
                "seed {seed}, ±{} %: {o:?} (jitter-free {clean:?})",
                jitter * 100.0
            );
            assert!(o.chi2_over_limit < 1.0, "χ² check fails: {what}");
            assert!(
                (o.heading_err_arcmin - clean.heading_err_arcmin).abs() < sigma,
                "heading moved by more than 1σ: {what}"
            );
            assert!(
                o.heading_err_arcmin.abs() < 3.0 * o.heading_sigma_arcmin,
                "heading beyond 3σ of the truth: {what}"
            );
            assert!(
                o.heading_sigma_arcmin < 1.5 * sigma && o.heading_sigma_arcmin > sigma / 1.5,
                "σ: {what}"
            );
        }
        assert!(
            (large.heading_err_arcmin - small.heading_err_arcmin).abs() < 0.1 * sigma,
            "seed {seed}: the heading depends on the jitter: {small:?} at ±0.5 %, {large:?} at ±10 %"
        );
        assert!(
            (large_c.heading_sigma_arcmin / small_c.heading_sigma_arcmin - 1.0).abs() < 0.1,
            "seed {seed}: the consistent model's σ depends on the jitter: {small_c:?} at ±0.5 %, \
             {large_c:?} at ±10 %"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}
