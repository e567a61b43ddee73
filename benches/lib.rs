//! Shared set-up for the criterion benchmarks (`cargo bench` from the workspace root) and for
//! the example programs that `benches/compare.py` and `tests/test_numpy_baseline.py` run.
//!
//! Everything here builds inputs outside the timed region: seeded scenarios of the paper's
//! experiment, the per-position readings a trial produces (readings level: exact dwell means,
//! as [`sins_rig::sim::level::calibrate_readings_level`] computes them) and a Monte Carlo driver
//! for single-thread and all-core trial rates.

use nalgebra::{SMatrix, SVector};
use sins_core::filters::{MeasuredTurn, PositionReading};
use sins_core::frame::{LocalFrame, Site};
use sins_core::procedure::{
    Calibration, ObservationModel, PositionTag, Procedure, ProcedureConfig, ProcedureError, Series,
    TurnSource,
};
use sins_core::two_vector::{two_vector, TwoVectorConfig};
use sins_core::units::MRAD;
use sins_lab::experiment::{PaperConditions, SensorDraw};
use sins_rig::prelude::*;
use sins_rig::sim::level::{calibrate_readings_level, readings_level, LevelError};
use sins_rig::sim::{trial_rng, RngStream};

/// One position fed to the procedure: its tag, its reading and the turn measured since the
/// previous position of the series (`None` at position 0).
pub type Fed = (PositionTag, PositionReading, Option<MeasuredTurn>);

/// The paper's conditions (method.md §5): φ = 60°, the paper's schedule and error bounds.
pub fn conditions() -> PaperConditions {
    PaperConditions::default()
}

/// Monte Carlo trial `trial` of the paper's experiment: sensor errors uniform within the
/// paper's bounds (seeded per trial), turntable per-turn errors with the standard deviation of
/// a uniform ±0.1 mrad draw. Returns the scenario and the draw.
pub fn paper_trial(seed: u64, trial: u64) -> (Scenario, SensorDraw) {
    let c = conditions();
    let draw = SensorDraw::uniform(&c, &mut trial_rng(seed, trial, RngStream::ImuConstants));
    let mut imu = ImuErrors::default();
    imu.gyro.bias_rad_s = draw.gyro_bias_rad_s.into();
    imu.accel.bias_m_s2 = draw.accel_bias_m_s2.into();
    imu.accel.scale_factor = draw.accel_scale.into();
    let mut sc = Scenario::paper(
        imu,
        PaperSchedule {
            dwell_s: c.dwell_s,
            ..Default::default()
        },
    );
    sc.site = Site::new(c.latitude_deg.to_radians(), 0.0)
        .expect("the bench conditions' latitude is valid");
    sc.turntable = Turntable {
        errors: TurntableErrors {
            per_turn_sigma_rad: c.turn_error_mrad * MRAD / 3f64.sqrt(),
            ..Default::default()
        },
        ..Turntable::ideal()
    };
    sc.seed = seed;
    sc.trial = trial;
    (sc, draw)
}

/// The procedure options of the paper's site for a model (commanded turns; `measured` for the
/// consistent model with gyro-measured turns).
pub fn procedure_config(
    sc: &Scenario,
    model: ObservationModel,
    measured: bool,
) -> Result<ProcedureConfig, LevelError> {
    Ok({
        let mut cfg = ProcedureConfig::default();
        cfg.site = sc.site;
        cfg.model = model;
        cfg.turns = if measured {
            TurnSource::Measured
        } else {
            TurnSource::Commanded
        };
        cfg
    })
}

/// The default estimator's workload in the benches and profiles: the paper's schedule on the
/// navigation-grade datasheet, the joint model with `turns`, no turn check. Returns the
/// scenario and the procedure options it gives (site, noise, priors from the datasheet).
pub fn navigation_joint(turns: TurnSource) -> (Scenario, ProcedureConfig) {
    let sc = Scenario::paper(ImuErrors::navigation_grade(), PaperSchedule::default());
    let mut base = ProcedureConfig::default();
    base.turns = turns;
    base.turn_check_rtol = None;
    let cfg = sc
        .procedure_config(base)
        .expect("the navigation-grade paper scenario gives procedure options");
    (sc, cfg)
}

/// One trial's noisy readings of `sc` in feeding order
/// ([`sins_rig::sim::level_noise::for_each_noisy_reading`]).
pub fn noisy_readings(sc: &Scenario) -> Vec<Fed> {
    let mut fed = Vec::new();
    sins_rig::sim::level_noise::for_each_noisy_reading(sc, |r| {
        fed.push((r.tag, r.reading, r.turn));
        Ok(())
    })
    .expect("the scenario's readings");
    fed
}

/// The readings of every position of a scenario at the readings level, in feeding order
/// ([`sins_rig::sim::level::readings_level`]: the exact dwell means with the realised IMU errors,
/// and the exact turns between dwells).
pub fn readings(sc: &Scenario, cfg: &ProcedureConfig) -> Result<Vec<Fed>, LevelError> {
    Ok(readings_level(sc, cfg)?
        .into_iter()
        .map(|r| (r.tag, r.reading, r.turn))
        .collect())
}

/// The `Paper` model's options and the readings of trials `0..trials` of the paper's Monte
/// Carlo ([`paper_trial`] with `seed`), trial by trial: the input of the `PaperBatch` benches
/// (flattened) and of their one-`Procedure`-per-trial comparison.
pub fn paper_trials_readings(
    seed: u64,
    trials: u64,
) -> Result<(ProcedureConfig, Vec<Vec<Fed>>), LevelError> {
    let cfg = procedure_config(&paper_trial(seed, 0).0, ObservationModel::Paper, false)?;
    let fed = (0..trials)
        .map(|t| readings(&paper_trial(seed, t).0, &cfg))
        .collect::<Result<_, _>>()?;
    Ok((cfg, fed))
}

/// The readings alone of [`paper_trials_readings`], one trial after another.
pub fn flat_readings(fed: &[Vec<Fed>]) -> Vec<PositionReading> {
    fed.iter().flatten().map(|(_, r, _)| *r).collect()
}

/// The procedure from per-position readings: construct, feed every position, finish.
pub fn run_procedure(cfg: &ProcedureConfig, fed: &[Fed]) -> Result<Calibration, ProcedureError> {
    let mut p = Procedure::new(*cfg)?;
    for (tag, r, turn) in fed {
        p.feed_with_turn(*tag, r, turn.as_ref())?;
    }
    p.finish()
}

/// [`run_procedure`] on a procedure that already exists: [`Procedure::reset`], feed, finish.
pub fn rerun_procedure(p: &mut Procedure, fed: &[Fed]) -> Result<Calibration, ProcedureError> {
    p.reset();
    for (tag, r, turn) in fed {
        p.feed_with_turn(*tag, r, turn.as_ref())?;
    }
    p.finish()
}

/// One Monte Carlo trial at the readings level: draw the trial, run the procedure with `model`
/// from the scenario's readings ([`calibrate_readings_level`]); returns the azimuth of the
/// result (so that the work cannot be optimised away).
pub fn mc_trial(seed: u64, trial: u64, model: ObservationModel) -> Result<f64, LevelError> {
    let (sc, _) = paper_trial(seed, trial);
    let cfg = procedure_config(&sc, model, false)?;
    Ok(calibrate_readings_level(&sc, &cfg)?.euler.heading_rad)
}

/// `trials` Monte Carlo trials on `threads` threads (contiguous blocks of trial numbers, scoped
/// threads: no pool to warm up); returns the sum of the azimuths.
pub fn mc_run(
    seed: u64,
    trials: u64,
    threads: usize,
    model: ObservationModel,
) -> Result<f64, LevelError> {
    let threads = threads.max(1) as u64;
    let per = trials.div_ceil(threads);
    std::thread::scope(|s| {
        let handles: Vec<_> = (0..threads)
            .map(|k| {
                s.spawn(move || {
                    let mut acc = 0.0;
                    for t in k * per..((k + 1) * per).min(trials) {
                        acc += mc_trial(seed, t, model)?;
                    }
                    Ok::<f64, LevelError>(acc)
                })
            })
            .collect();
        let mut acc = 0.0;
        for h in handles {
            acc += h.join().expect("a Monte Carlo thread panicked")?;
        }
        Ok(acc)
    })
}

/// The number of threads `std` sees.
pub fn all_cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// The paper's schedule (dwells of 60 s, series 3) with a tactical-grade IMU (every IMU term on:
/// turn-on constants, white noise, Gauss–Markov, random walk, g-sensitivity, quantization) and
/// every turntable error on, at `rate_hz`: the scenario of the simulator benches.
pub fn all_errors_scenario(rate_hz: f64) -> Scenario {
    let mut sc = Scenario::paper(
        ImuErrors::tactical_grade(),
        PaperSchedule {
            dwell_s: 60.0,
            series3: true,
            ..Default::default()
        },
    );
    sc.imu.accel.random_walk_m_s2_sqrt_s = 1e-7;
    sc.turntable.errors = sins_testkit::fixtures::all_turntable_errors(13);
    sc.turntable.base_misleveling_rad = [1e-3, -5e-4];
    sc.sample_rate_hz = rate_hz;
    sc.seed = 1;
    sc
}

/// The readings of trial 0 of the paper's Monte Carlo and the options of a model.
pub fn trial0(model: ObservationModel, measured: bool) -> (ProcedureConfig, Vec<Fed>) {
    let (sc, _) = paper_trial(2018, 0);
    let cfg = procedure_config(&sc, model, measured).unwrap();
    let fed = readings(&sc, &cfg).unwrap();
    (cfg, fed)
}

/// The design matrices of eqs. (7) and (13) for trial 0 (15×4 and 15×8, the paper's sizes),
/// with their observations, built from the readings as the Paper model builds them
/// (unknowns in SI units).
pub fn paper_h() -> (
    SMatrix<f64, 15, 4>,
    SMatrix<f64, 15, 8>,
    SVector<f64, 15>,
    SVector<f64, 15>,
) {
    let (cfg, fed) = trial0(ObservationModel::Paper, false);
    let site = cfg.site;
    let w_n = site.earth_rate(LocalFrame::Onhe);
    let g_n = site.specific_force(LocalFrame::Onhe);
    let g = site.gravity_m_s2;
    let oc = site.horizontal_earth_rate();
    let tv = TwoVectorConfig::default();
    let mut h1 = SMatrix::<f64, 15, 4>::zeros();
    let mut h2 = SMatrix::<f64, 15, 8>::zeros();
    let (mut y1, mut y2) = (SVector::<f64, 15>::zeros(), SVector::<f64, 15>::zeros());
    for series in [Series::One, Series::Two] {
        let pos: Vec<_> = fed.iter().filter(|f| f.0.series == series).collect();
        let r0 = &pos[0].1;
        let mut c = two_vector(
            &r0.specific_force_m_s2,
            &r0.rate_rad_s,
            LocalFrame::Onhe,
            &tv,
        )
        .unwrap()
        .dcm();
        let step = series.turn_axis().turn_matrix(cfg.delta_rad);
        for (i, (_, r, _)) in pos.iter().enumerate() {
            for j in 0..3 {
                let row = 3 * i + j;
                if series == Series::One {
                    h1[(row, j)] = 1.0;
                    h1[(row, 3)] = -oc * c[(j, 2)];
                    y1[row] = (r.rate_rad_s - c * w_n)[j];
                } else {
                    h2[(row, j)] = 1.0;
                    h2[(row, 3)] = -g * c[(j, 0)];
                    h2[(row, 4)] = g * c[(j, 2)];
                    h2[(row, 5 + j)] = g * c[(j, 1)];
                    y2[row] = (r.specific_force_m_s2 - c * g_n)[j];
                }
            }
            c = step * c;
        }
    }
    (h1, h2, y1, y2)
}
