//! A fixed workload for instruction counts (`valgrind --tool=callgrind`): the simulator bench's
//! scenario (`all` / `off`) for one full run, or `trials` readings-level trials of the paper's
//! Monte Carlo set-up without the procedure (`trials`), or with it (`mc`).
//!
//! `cargo build --release -p sins-rig --example profile_sim`
//! `valgrind --tool=callgrind target/release/examples/profile_sim all`

use std::hint::black_box;

use sins_core::procedure::{ObservationModel, ProcedureConfig};
use sins_rig::experiment::{PaperConditions, SensorDraw};
use sins_rig::pipeline::{calibrate_readings_level, readings_level};
use sins_rig::prelude::*;
use sins_rig::sim::{trial_rng, RngStream};

/// The scenario of `benches/benches/simulator.rs` (`all_errors`).
fn all_errors(rate_hz: f64) -> Scenario {
    let mut sc = Scenario::paper(
        ImuErrors::tactical_grade(),
        PaperSchedule {
            dwell_s: 60.0,
            series3: true,
            ..Default::default()
        },
    );
    sc.imu.accel.random_walk = 1e-7;
    sc.turntable.errors = TurntableErrors {
        per_turn_sigma_rad: 1e-4,
        encoder_sigma_rad: 2e-5,
        scale_error: 1e-4,
        fixed_turn_errors_rad: vec![1e-4; 13],
        axis_misalignment_rad: [[1e-4, -1e-4], [5e-5, 0.0], [-1e-4, 2e-4]],
        wobble_amplitude_rad: 1e-5,
    };
    sc.turntable.base_misleveling_rad = [1e-3, -5e-4];
    sc.sample_rate_hz = rate_hz;
    sc.seed = 1;
    sc
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let what = args.get(1).map_or("all", String::as_str);
    let n: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(200);
    match what {
        "all" | "off" => {
            let mut sc = all_errors(100.0);
            if what == "off" {
                sc.imu = ImuErrors::none();
            }
            let sim = Simulator::new(&sc).expect("scenario");
            let n = sim.n_samples();
            let mut acc = 0.0;
            for (s, t) in sim {
                acc += s.dtheta_rad.x + s.dv_m_s.y + t.attitude.dcm()[(0, 0)];
            }
            println!("{n} samples, {acc}");
        }
        "trials" => {
            let mut sc = Scenario::paper(ImuErrors::paper([1; 9]), PaperSchedule::default());
            sc.turntable.errors.per_turn_sigma_rad = 5.8e-5;
            let cfg = ProcedureConfig {
                site: sc.site.site().expect("site"),
                ..Default::default()
            };
            let mut acc = 0.0;
            for t in 0..n {
                sc.trial = t;
                let r = readings_level(black_box(&sc), &cfg).expect("readings");
                acc += r[3].reading.rate_rad_s.x;
            }
            println!("{n} trials, {acc}");
        }
        "mc" => {
            // One Monte Carlo trial as `sins_benches::mc_trial` runs it: the paper's trial
            // scenario built, the procedure (Paper model) on its readings.
            let c = PaperConditions::default();
            let mut acc = 0.0;
            for t in 0..n {
                let draw =
                    SensorDraw::uniform(&c, &mut trial_rng(2018, t, RngStream::ImuConstants));
                let mut imu = ImuErrors::default();
                imu.gyro.bias = draw.gyro_bias_rad_s.into();
                imu.accel.bias = draw.accel_bias_m_s2.into();
                imu.accel.scale_factor = draw.accel_scale.into();
                let mut sc = Scenario::paper(imu, PaperSchedule::default());
                sc.turntable.errors.per_turn_sigma_rad = 1e-4 / 3f64.sqrt();
                sc.seed = 2018;
                sc.trial = t;
                let cfg = ProcedureConfig {
                    site: sc.site.site().expect("site"),
                    model: ObservationModel::Paper,
                    ..Default::default()
                };
                acc += calibrate_readings_level(black_box(&sc), &cfg)
                    .expect("trial")
                    .euler
                    .heading_rad;
            }
            println!("{n} trials, {acc}");
        }
        _ => eprintln!("usage: profile_sim all|off|trials|mc [n]"),
    }
}
