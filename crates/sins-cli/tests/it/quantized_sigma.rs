//! The σ of the `consistent` and `paper` models on quantized, jitter-free driver logs.
//!
//! A simulated navigation-grade paper session (gyro increments quantized to 1″ with the
//! remainder carried: 100 deg/h per tick at 100 Hz, 1 deg/h per tick over a 1-s batch) as a
//! driver logs it ([`driver_log`]), calibrated with `sins calibrate`. The two models weight
//! each position by its reading's standard error, from the means of the averager's 1-s
//! batches.

use std::path::{Path, PathBuf};

use sins_core::units::{DEG_PER_HOUR, MICRO_G};
use sins_rig::imu::ImuErrors;
use sins_rig::schedule::PaperSchedule;
use sins_rig::sim::{Scenario, Simulator};

use crate::driver_logs::{calibrate_json, driver_log, Flaws};

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "sins-quantized-sigma-{name}-{}",
        std::process::id()
    ));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// How a log's stamps are made.
#[derive(Debug, Clone, Copy)]
struct Variant {
    name: &'static str,
    jitter: f64,
    clock_scale: f64,
}

const EXACT: Variant = Variant {
    name: "exact",
    jitter: 0.0,
    clock_scale: 1.0,
};
const SLOW: Variant = Variant {
    name: "clock 1-1e-6",
    jitter: 0.0,
    clock_scale: 1.0 - 1e-6,
};
const FAST: Variant = Variant {
    name: "clock 1+1e-6",
    jitter: 0.0,
    clock_scale: 1.0 + 1e-6,
};
const JITTER: Variant = Variant {
    name: "jitter 0.5%",
    jitter: 0.005,
    clock_scale: 1.0,
};

/// The mean over the static samples of the total biases (turn-on + Gauss–Markov) of the
/// session `seed`: (gyro \[deg/h\], accel \[µg\]).
fn session_mean_biases(seed: u64) -> ([f64; 3], [f64; 3]) {
    let mut sc = Scenario::paper(
        ImuErrors::navigation_grade(),
        PaperSchedule {
            dwell_s: 20.0,
            ..PaperSchedule::default()
        },
    );
    sc.seed = seed;
    let (mut g, mut a, mut n) = ([0.0; 3], [0.0; 3], 0.0);
    for (_, t) in Simulator::new(&sc).unwrap() {
        if !t.moving {
            for j in 0..3 {
                g[j] += t.gyro_bias_rad_s[j] / DEG_PER_HOUR;
                a[j] += t.accel_bias_m_s2[j] / MICRO_G;
            }
            n += 1.0;
        }
    }
    (g.map(|x| x / n), a.map(|x| x / n))
}

/// One calibration's errors in units of its own σ.
#[derive(Debug, Clone, Copy)]
struct Outcome {
    heading_z: f64,
    heading_sigma_arcmin: f64,
    gyro_z: [f64; 3],
    gyro_sigma_deg_h: [f64; 3],
    /// Against the turn-on part (the report's truth).
    accel_z: [f64; 3],
    /// Against the session mean of the total bias.
    accel_z_mean: [f64; 3],
    gyro_z_mean: [f64; 3],
    accel_sigma_ug: [f64; 3],
}

fn calibrate(p: &Path, model: &str, means: &([f64; 3], [f64; 3])) -> Outcome {
    let v = calibrate_json(p, model);
    let param = |g: &str, j: usize, f: &str| v[g][j][f].as_f64().unwrap_or(f64::NAN);
    let z_mean = |g: &str, j: usize, m: f64| (param(g, j, "value") - m) / param(g, j, "std_dev");
    Outcome {
        heading_z: v["attitude_error_sigmas"][0].as_f64().unwrap(),
        heading_sigma_arcmin: v["predicted_error_std_arcmin"][0].as_f64().unwrap(),
        gyro_z: std::array::from_fn(|j| param("gyro_bias_deg_h", j, "error_sigmas")),
        gyro_sigma_deg_h: std::array::from_fn(|j| param("gyro_bias_deg_h", j, "std_dev")),
        accel_z: std::array::from_fn(|j| param("accel_bias_ug", j, "error_sigmas")),
        accel_z_mean: std::array::from_fn(|j| z_mean("accel_bias_ug", j, means.1[j])),
        gyro_z_mean: std::array::from_fn(|j| z_mean("gyro_bias_deg_h", j, means.0[j])),
        accel_sigma_ug: std::array::from_fn(|j| param("accel_bias_ug", j, "std_dev")),
    }
}

fn log(dir: &Path, v: &Variant, seed: u64) -> PathBuf {
    let p = dir.join(format!(
        "{}-{seed}.mcap",
        v.clock_scale.to_bits() ^ v.jitter.to_bits()
    ));
    driver_log(
        &p,
        &Flaws {
            jitter: v.jitter,
            clock_scale: v.clock_scale,
            seed,
            ..Flaws::default()
        },
    );
    p
}

fn f3(x: &[f64; 3], prec: usize) -> String {
    x.iter()
        .map(|v| format!("{v:>7.prec$}"))
        .collect::<Vec<_>>()
        .join(" ")
}

/// The table behind the finding (`cargo test --release -p sins-cli --test it
/// quantized_sigma_table -- --ignored --nocapture`).
#[test]
#[ignore = "a measurement: prints a table"]
fn quantized_sigma_table() {
    let dir = temp_dir("table");
    let seeds: Vec<u64> = std::env::var("SEEDS")
        .map(|s| s.split(',').map(|x| x.parse().unwrap()).collect())
        .unwrap_or_else(|_| (301..=308).collect());
    for seed in seeds {
        let means = session_mean_biases(seed);
        for v in [EXACT, FAST, SLOW, JITTER] {
            let p = log(&dir, &v, seed);
            for model in ["consistent", "paper"] {
                let o = calibrate(&p, model, &means);
                eprintln!(
                    "seed {seed} {:13} {model:10} heading z {:6.2} σ {:6.2}'  gyro z {}  \
                     (vs mean {}) σ {} deg/h  accel z {} (vs mean {}) σ {} µg",
                    v.name,
                    o.heading_z,
                    o.heading_sigma_arcmin,
                    f3(&o.gyro_z, 2),
                    f3(&o.gyro_z_mean, 2),
                    f3(&o.gyro_sigma_deg_h, 4),
                    f3(&o.accel_z, 2),
                    f3(&o.accel_z_mean, 2),
                    f3(&o.accel_sigma_ug, 3),
                );
            }
            std::fs::remove_file(&p).ok();
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// The readings behind the σ: every detected position of the sessions, its standard error,
/// the white noise's `N/√T`, the quantization's `q/(√6 T)` and its mean's error against the
/// truth (noise: the samples' true rate and bias; edge: the true rate against the dwell's),
/// in the simulator's own samples with the exact and a slow clock (`cargo test --release -p
/// sins-cli --test it quantized_readings_table -- --ignored --nocapture`).
#[test]
#[ignore = "a measurement: prints a table"]
fn quantized_readings_table() {
    use sins_core::filters::{StaticDetector, StaticDetectorConfig};
    let imu = ImuErrors::navigation_grade();
    let (d_g, q_g) = (imu.gyro.noise_density_rad_sqrt_s, imu.gyro.quantization_rad);
    for scale in [1.0, 1.0 - 1e-6] {
        let (mut sum_b, mut sum_a, mut n) = ([0.0; 3], [0.0; 3], 0.0);
        for seed in 301..=308u64 {
            let mut sc = Scenario::paper(
                imu.clone(),
                PaperSchedule {
                    dwell_s: 20.0,
                    ..PaperSchedule::default()
                },
            );
            sc.seed = seed;
            let run: Vec<_> = Simulator::new(&sc).unwrap().collect();
            let mut det = StaticDetector::new(StaticDetectorConfig::default()).unwrap();
            let mut readings = Vec::new();
            for (s, _) in &run {
                let r = det
                    .push(s.t_s * scale, s.dt_s * scale, &s.dtheta_rad, &s.dv_m_s)
                    .unwrap();
                readings.extend(r);
            }
            readings.extend(det.finish());
            for r in &readings {
                let inside: Vec<_> = run
                    .iter()
                    .filter(|(s, _)| {
                        s.t_s * scale >= r.t_start_s - 1e-9 && s.t_s * scale <= r.t_end_s + 1e-9
                    })
                    .collect();
                let m = inside.len() as f64;
                let mut truth = [0.0; 3];
                let mut edge = [0.0; 3];
                let still = inside.iter().find(|(_, t)| !t.moving).unwrap().1.rate_s;
                for (_, t) in &inside {
                    for j in 0..3 {
                        truth[j] += (t.rate_s[j] + t.gyro_bias_rad_s[j]) / m;
                        edge[j] += (t.rate_s[j] - still[j]) / m;
                    }
                }
                let dur = r.duration_s;
                let white = d_g / dur.sqrt();
                let quant = q_g / (6f64.sqrt() * dur);
                let mut line = format!("scale {scale:.7} seed {seed} T {dur:6.2} s:");
                for j in 0..3 {
                    let se = r.rate_std_err_rad_s[j];
                    let e = r.rate_rad_s[j] - truth[j];
                    let before = (se * se + quant * quant).sqrt();
                    let after = (se.max(white).powi(2) + quant * quant).sqrt();
                    sum_b[j] += (e / before).powi(2);
                    sum_a[j] += (e / after).powi(2);
                    line += &format!(
                        "  [se {:.4} err {:+.4} edge {:+.1e}]",
                        se / DEG_PER_HOUR,
                        e / DEG_PER_HOUR,
                        edge[j] / DEG_PER_HOUR
                    );
                }
                if j_all(&r.rate_std_err_rad_s, white) {
                    line += "  (locked)";
                }
                eprintln!("{line}");
                n += 1.0;
            }
        }
        eprintln!(
            "scale {scale:.7}: N/√T {:.4} q/(√6T) {:.4} deg/h at 20 s; RMS err/σ per axis: \
             without the floor {:?}, with it {:?} ({n} readings)",
            d_g / 20f64.sqrt() / DEG_PER_HOUR,
            q_g / (6f64.sqrt() * 20.0) / DEG_PER_HOUR,
            sum_b.map(|s| (s / n).sqrt()),
            sum_a.map(|s| (s / n).sqrt()),
        );
    }
}

/// Whether any axis's standard error is below half the white noise's.
fn j_all(se: &nalgebra::Vector3<f64>, white: f64) -> bool {
    se.iter().any(|s| *s < 0.5 * white)
}

/// Measured (seeds 301–308, `quantized_sigma_table`). Before: the consistent model's heading
/// σ was 4.90–11.46′ on the exact clock and 13.37–15.77′ on a clock 10⁻⁶ slow (101-sample
/// batches), the paper model's 10.63–18.69′ and 18.58–21.58′; seed 303's consistent heading
/// lay 6.98σ from the truth on the exact clock, seed 304's 2.39σ. One reading's gyro standard
/// error was 0 where its batch tick counts locked, others 0.06–0.15 deg/h against errors of
/// 0.038 deg/h RMS (`quantized_readings_table`); and the heading's σ left out the noise of the
/// last reading itself, which the final alignment uses (0.038 deg/h east: 17′). With the
/// standard errors floored at the white noise and less the quantum's batch share, σ was
/// 6.08–6.09′ and 6.16′ (consistent), 7.54′ and 7.60′ (paper), and seed 303 5.36σ off. With
/// the last reading's noise too: 16.59–16.60′ and 17.10–17.11′ (consistent), 17.66′ and
/// 18.13′ (paper), the ±0.5 % jitter's 17.15–17.19′ and 18.20–18.23′; every heading within
/// 1.97σ of the truth (RMS 0.85σ), every gyro bias within 2.45σ.
#[test]
fn quantized_logs_have_an_honest_sigma_whatever_the_clock() {
    let dir = temp_dir("clock");
    for seed in [303u64, 304, 308] {
        let means = session_mean_biases(seed);
        let (exact, slow) = (log(&dir, &EXACT, seed), log(&dir, &SLOW, seed));
        for model in ["consistent", "paper"] {
            let (a, b) = (
                calibrate(&exact, model, &means),
                calibrate(&slow, model, &means),
            );
            let what = format!("seed {seed}, {model}: exact clock {a:?}, slow clock {b:?}");
            let ratio = b.heading_sigma_arcmin / a.heading_sigma_arcmin;
            assert!((ratio - 1.0).abs() < 0.2, "heading σ ×{ratio}: {what}");
            for j in 0..3 {
                let ratio = b.gyro_sigma_deg_h[j] / a.gyro_sigma_deg_h[j];
                assert!((ratio - 1.0).abs() < 0.2, "gyro {j} σ ×{ratio}: {what}");
            }
            for o in [a, b] {
                assert!(o.heading_z.abs() < 3.0, "heading beyond 3σ: {what}");
                for j in 0..3 {
                    assert!(o.gyro_z[j].abs() < 3.0, "gyro {j} beyond 3σ: {what}");
                }
            }
        }
        std::fs::remove_file(&exact).ok();
        std::fs::remove_file(&slow).ok();
    }
    std::fs::remove_dir_all(&dir).ok();
}
