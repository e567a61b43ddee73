//! Honest σ on a log with no stored scenario (issue 25 item 4): navigation-grade sessions on
//! the paper's schedule, as a real rig writes them — the samples only, positions detected —
//! calibrated through the library path of `sins calibrate` ([`calibrate_samples`]) with the
//! datasheet (`--imu navigation`) and without one (noise from the record's dwells, priors
//! ten times the nearest grade's), with commanded and with gyro-measured turns.
//!
//! Targets, over 150 seeded trials each: heading RMS ≤ 1.15 × the Cramér–Rao bound of the
//! problem solved, and the reported σ within 0.85–1.15 of the RMS. The RMS of 150 trials has
//! a relative standard error of 1/√300 = 5.8 %: the targets are ±2.6 of those about 1.
//! (`crates/sins-cli/tests/it/calibrate_log.rs` checks that an MCAP log of samples only
//! gives the same calibration as these in-memory samples.)
//!
//! The 600 calibrations run on rayon's pool in about 30 s on two cores (the test profile is
//! optimised). Measured figures: see the assertion messages (`--nocapture` prints them).

use rayon::prelude::*;
use sins_core::attitude::wrap_pi;
use sins_core::procedure::{ProcedureConfig, TurnSource};
use sins_core::units::ARCMIN;
use sins_lab::log_calibration::{calibrate_samples, NoiseChoice};
use sins_lab::report::LogTruth;
use sins_rig::prelude::*;

/// One trial: heading error, σ, bound \[rad\], whether the checks warned.
type Trial = (f64, f64, f64, bool);

/// Trials per configuration.
const TRIALS: u64 = 150;

/// RMS heading error, RMS σ, RMS bound (arcmin) and how many trials warned.
fn monte_carlo(turns: TurnSource, choice: &NoiseChoice) -> (f64, f64, f64, usize) {
    let base = Scenario::paper(ImuErrors::navigation_grade(), PaperSchedule::default());
    let r: Vec<Trial> = (0..TRIALS)
        .into_par_iter()
        .map(|k| {
            let sc = base.with_trial(k);
            let mut samples: Vec<ImuSample> =
                Simulator::new(&sc).unwrap().map(|(s, _)| s).collect();
            let mut cfg = ProcedureConfig::default();
            cfg.turns = turns;
            let r = calibrate_samples(&mut samples, cfg, choice, false).unwrap();
            let t = LogTruth::of(&sc)
                .unwrap()
                .last_attitude
                .in_frame(r.cal.attitude.frame())
                .euler();
            let e = wrap_pi(r.cal.euler.heading_rad - t.heading_rad);
            let bound = r.cal.crlb.expect("the joint model reports its bound");
            (
                e,
                r.cal.predicted_error_std.heading_rad,
                bound.euler_std.heading_rad,
                !r.fit.warnings.is_empty(),
            )
        })
        .collect();
    let n = r.len() as f64;
    let rms = |f: &dyn Fn(&Trial) -> f64| {
        (r.iter().map(|x| f(x).powi(2)).sum::<f64>() / n).sqrt() / ARCMIN
    };
    (
        rms(&|x| x.0),
        rms(&|x| x.1),
        rms(&|x| x.2),
        r.iter().filter(|x| x.3).count(),
    )
}

fn check(label: &str, turns: TurnSource, choice: &NoiseChoice) {
    let (rms, sigma, bound, warned) = monte_carlo(turns, choice);
    let msg = format!(
        "{label}, {turns:?} turns, {TRIALS} trials: heading RMS {rms:.3}′, σ {sigma:.3}′, bound \
         {bound:.3}′ (RMS/bound {:.3}, σ/RMS {:.3}), {warned} warned",
        rms / bound,
        sigma / rms
    );
    println!("{msg}");
    assert!(rms <= 1.15 * bound, "{msg}");
    assert!((0.85..=1.15).contains(&(sigma / rms)), "{msg}");
    // The checks stay quiet on clean logs: none warned with the datasheet, 7 and 4 of 150
    // with the record's noise (which leaves out the slow bias terms a dwell cannot show).
    assert!(warned * 10 <= TRIALS as usize, "{msg}");
}

#[test]
fn datasheet_navigation_grade_reaches_the_bound_with_honest_sigma() {
    let choice = NoiseChoice::Datasheet {
        source: "grade",
        label: "navigation".into(),
        imu: Box::new(ImuErrors::navigation_grade()),
    };
    for turns in [TurnSource::Commanded, TurnSource::Measured] {
        check("--imu navigation", turns, &choice);
    }
}

#[test]
fn record_noise_gives_honest_sigma_at_its_own_bound() {
    for turns in [TurnSource::Commanded, TurnSource::Measured] {
        check("noise from the record", turns, &NoiseChoice::Record);
    }
}
