//! How far each Gauss–Newton pass of the joint model (the default) still moves the estimate,
//! in units of each unknown's final σ, over seeded trials of the paper's scenario (issue 28
//! item 2): the input of the joint solve's convergence rule.
//!
//! `joint_convergence steps GRADE TURNS TRIALS [PASSES]`: for every trial the procedure is
//! finished with `joint_max_passes` = 1, 2, …, PASSES (default 5); the step of pass p is the
//! difference of the estimates after p and p − 1 passes (the very result a user gets with
//! `joint_max_passes = p`), divided by the σ of the PASSES-pass result, maximised over the
//! reported unknowns (biases, scale factors, misalignments, g-sensitivity; heading, pitch and
//! roll with the Euler σ). Prints per pass the largest, the 99th percentile and the median over
//! the trials, and the relative change of σ between the runs of p − 1 and p passes. A trial
//! whose solve fails at some limit is counted and left out. A solve that runs out of passes
//! with a step of ≥ 3 σ is not Gauss–Newton's result at that limit: it is re-solved by the
//! damped (Levenberg–Marquardt) fallback, within 4 × the limit's steps, and refused only if
//! that does not converge either (`ProcedureError::NotConverged`). So on the MEMS grades a
//! short limit's row mixes Gauss–Newton's steps with the fallback's results (the issue-28 table
//! was measured before both the refusal and the fallback).
//!
//! `joint_convergence dump GRADE TURNS TRIALS`: every trial's estimates and σ with the
//! configuration's own pass limit, one line per trial (full precision): two dumps (before and
//! after a change of the solve) compared give the change of the results in σ.
//!
//! `joint_convergence trace GRADE TURNS TRIAL [PASSES]`: one trial (`Scenario::with_trial`)
//! finished with limits 1, 2, …, PASSES (default 12): per limit the largest step from the
//! limit before in σ of the PASSES-limit result, or `refused` where that limit's solve is
//! refused (a solve stopped by a rule gives the same result for every larger limit: a step of
//! 0 says where the solve stops; a limit that Gauss–Newton runs out of at ≥ 3 σ gives the
//! damped fallback's result).
//!
//! GRADE: `navigation` | `tactical` | `industrial` | `consumer`; TURNS: `commanded` |
//! `measured`. Trial k is `Scenario::with_trial(k)` of the grade's paper scenario (the noisy
//! readings of `sins mc`'s readings level, seed 0).

use sins_benches::noisy_readings;
use sins_core::procedure::{Calibration, Estimate, Procedure, ProcedureConfig, TurnSource};
use sins_rig::prelude::*;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let usage = "joint_convergence steps|dump|rule|trace GRADE commanded|measured TRIALS [PASSES]";
    let mode = args.get(1).expect(usage).as_str();
    let imu = match args.get(2).map(String::as_str) {
        Some("navigation") => ImuErrors::navigation_grade(),
        Some("tactical") => ImuErrors::tactical_grade(),
        Some("industrial") => ImuErrors::industrial_mems(),
        Some("consumer") => ImuErrors::consumer_mems(),
        _ => panic!("{usage}"),
    };
    let turns = match args.get(3).map(String::as_str) {
        Some("commanded") => TurnSource::Commanded,
        Some("measured") => TurnSource::Measured,
        _ => panic!("{usage}"),
    };
    let trials: u64 = args.get(4).and_then(|s| s.parse().ok()).expect(usage);
    let passes: usize = args.get(5).and_then(|s| s.parse().ok()).unwrap_or(5);
    let sc = Scenario::paper(imu, PaperSchedule::default());
    let mut base = ProcedureConfig::default();
    base.turns = turns;
    base.turn_check_rtol = None;
    let cfg = sc
        .procedure_config(base)
        .expect("the scenario's procedure options");
    match mode {
        "steps" => steps(&sc, cfg, trials, passes),
        "dump" => dump(&sc, cfg, trials),
        "rule" => rule(&sc, cfg, trials, passes),
        "trace" => trace(&sc, cfg, trials, if args.len() > 5 { passes } else { 12 }),
        _ => panic!("{usage}"),
    }
}

/// Every reported estimate of a calibration (value, σ; heading, pitch, roll last).
fn estimates(c: &Calibration) -> Vec<(f64, f64)> {
    let mut v = Vec::new();
    let mut put = |e: &Estimate| {
        if let Some(x) = e.value {
            v.push((x, e.std_dev));
        }
    };
    c.gyro_bias_rad_s.iter().for_each(&mut put);
    c.accel_bias_m_s2.iter().for_each(&mut put);
    c.accel_scale.iter().for_each(&mut put);
    c.gyro_scale.iter().for_each(&mut put);
    c.gyro_misalignment_rad.iter().for_each(&mut put);
    c.accel_misalignment_rad.iter().for_each(&mut put);
    c.gyro_g_sensitivity.iter().for_each(&mut put);
    let (e, s) = (c.euler, c.predicted_error_std);
    v.push((e.heading_rad, s.heading_rad));
    v.push((e.pitch_rad, s.pitch_rad));
    v.push((e.roll_rad, s.roll_rad));
    v
}

fn angle_diff(a: f64, b: f64) -> f64 {
    let d = a - b;
    (d + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI
}

/// The calibration of one trial's readings, or None where the procedure refuses them (the
/// two-vector start of a coarse grade can fail: those trials are counted and skipped).
fn run(cfg: &ProcedureConfig, fed: &[sins_benches::Fed]) -> Option<Calibration> {
    let mut p = Procedure::new(*cfg).expect("procedure");
    for (tag, r, turn) in fed {
        p.feed_with_turn(*tag, r, turn.as_ref()).expect("feed");
    }
    p.finish().ok()
}

/// The estimates (value, σ) of one trial's readings solved with a pass limit of 1, 2, …,
/// `passes` (None when a solve fails).
fn runs_by_pass(
    cfg: ProcedureConfig,
    fed: &[sins_benches::Fed],
    passes: usize,
) -> Option<Vec<Vec<(f64, f64)>>> {
    (1..=passes)
        .map(|p| {
            let mut c = cfg;
            c.joint_max_passes = p;
            run(&c, fed).map(|c| estimates(&c))
        })
        .collect()
}

fn steps(sc: &Scenario, cfg: ProcedureConfig, trials: u64, passes: usize) {
    // step[p][trial]: max over unknowns of |x_p − x_{p−1}| / σ_final (p = 2..=passes);
    // dsig[p][trial]: max over unknowns of |σ_p − σ_{p−1}| / σ_final.
    let mut step = vec![Vec::new(); passes + 1];
    let mut dsig = vec![Vec::new(); passes + 1];
    let mut failed = 0;
    for k in 0..trials {
        let fed = noisy_readings(&sc.with_trial(k));
        let Some(runs) = runs_by_pass(cfg, &fed, passes) else {
            failed += 1;
            continue;
        };
        let last = &runs[passes - 1];
        let n = last.len();
        for p in 2..=passes {
            let (a, b) = (&runs[p - 2], &runs[p - 1]);
            let (mut s, mut d) = (0.0f64, 0.0f64);
            for i in 0..n {
                let sig = last[i].1;
                let dx = if i + 3 >= n {
                    angle_diff(b[i].0, a[i].0)
                } else {
                    b[i].0 - a[i].0
                };
                s = s.max(dx.abs() / sig);
                d = d.max((b[i].1 - a[i].1).abs() / sig);
            }
            step[p].push(s);
            dsig[p].push(d);
        }
    }
    println!("{} trials ({failed} refused)", step[2].len());
    println!("pass | step/σ max | 99 % | median | Δσ/σ max (p−1 → p)");
    for p in 2..=passes {
        if step[p].is_empty() {
            break;
        }
        let q = |v: &mut Vec<f64>, f: f64| {
            v.sort_by(f64::total_cmp);
            v[((v.len() - 1) as f64 * f).round() as usize]
        };
        let (s, d) = (&mut step[p], &mut dsig[p]);
        println!(
            "{p} | {:.3e} | {:.3e} | {:.3e} | {:.3e}",
            q(s, 1.0),
            q(s, 0.99),
            q(s, 0.5),
            q(d, 1.0)
        );
    }
}

fn trace(sc: &Scenario, cfg: ProcedureConfig, trial: u64, passes: usize) {
    let fed = noisy_readings(&sc.with_trial(trial));
    let runs: Vec<Option<Vec<(f64, f64)>>> = (1..=passes)
        .map(|p| {
            let mut c = cfg;
            c.joint_max_passes = p;
            run(&c, &fed).map(|c| estimates(&c))
        })
        .collect();
    let Some(last) = runs[passes - 1].as_ref() else {
        println!("trial {trial}: refused with {passes} passes");
        return;
    };
    let n = last.len();
    for p in 2..=passes {
        match (&runs[p - 2], &runs[p - 1]) {
            (Some(a), Some(b)) => {
                let s = (0..n)
                    .map(|i| {
                        let dx = if i + 3 >= n {
                            angle_diff(b[i].0, a[i].0)
                        } else {
                            b[i].0 - a[i].0
                        };
                        dx.abs() / last[i].1
                    })
                    .fold(0.0f64, f64::max);
                println!("{p} {s:.3e}");
            }
            _ => println!("{p} refused"),
        }
    }
}

fn dump(sc: &Scenario, cfg: ProcedureConfig, trials: u64) {
    for k in 0..trials {
        let fed = noisy_readings(&sc.with_trial(k));
        let Some(c) = run(&cfg, &fed) else {
            println!("refused");
            continue;
        };
        let e = estimates(&c);
        let line: Vec<String> = e.iter().map(|(x, s)| format!("{x:e} {s:e}")).collect();
        println!("{}", line.join(" "));
    }
}

/// The rule "stop after pass p ≥ 2 when every step is below τ σ_p" (σ_p: the σ that pass's
/// factors give) simulated with the results of `iterations` = 1..=limit + 3: per τ, the share
/// of trials stopped at each pass, the largest change of an estimate and of a σ against the
/// limit's result (in σ of the limit's result), and the largest distance of the rule's and of
/// the limit's results from the converged one (limit + 3 passes) over all trials.
fn rule(sc: &Scenario, cfg: ProcedureConfig, trials: u64, limit: usize) {
    let taus = [0.01, 0.05, 0.1, 0.25, 0.5, 1.0];
    let reference = limit + 3;
    let mut stopped = vec![vec![0usize; limit + 1]; taus.len()];
    let mut dx = vec![0.0f64; taus.len()];
    let mut ds = vec![0.0f64; taus.len()];
    let mut err_rule = vec![0.0f64; taus.len()];
    let mut err_limit = 0.0f64;
    let mut n = 0;
    for k in 0..trials {
        let fed = noisy_readings(&sc.with_trial(k));
        let Some(runs) = runs_by_pass(cfg, &fed, reference) else {
            continue;
        };
        n += 1;
        let m = runs[0].len();
        let diff = |a: &[(f64, f64)], b: &[(f64, f64)], i: usize| {
            if i + 3 >= m {
                angle_diff(b[i].0, a[i].0)
            } else {
                b[i].0 - a[i].0
            }
        };
        let last = &runs[limit - 1];
        let conv = &runs[reference - 1];
        for i in 0..m {
            err_limit = err_limit.max(diff(last, conv, i).abs() / conv[i].1);
        }
        for (t, tau) in taus.iter().enumerate() {
            let mut stop = limit;
            for p in 2..limit {
                let (a, b) = (&runs[p - 2], &runs[p - 1]);
                if (0..m).all(|i| diff(a, b, i).abs() < tau * b[i].1) {
                    stop = p;
                    break;
                }
            }
            stopped[t][stop] += 1;
            let r = &runs[stop - 1];
            for i in 0..m {
                dx[t] = dx[t].max(diff(r, last, i).abs() / last[i].1);
                ds[t] = ds[t].max((r[i].1 - last[i].1).abs() / last[i].1);
                err_rule[t] = err_rule[t].max(diff(r, conv, i).abs() / conv[i].1);
            }
        }
    }
    println!("{n} trials, limit {limit} passes; the limit's result from the converged ({reference} passes): max {err_limit:.3e} σ");
    println!("τ | stopped at pass 2, 3, … | max |Δx|/σ | max |Δσ|/σ (against the limit's result) | max from the converged");
    for (t, tau) in taus.iter().enumerate() {
        println!(
            "{tau} | {:?} | {:.3e} | {:.3e} | {:.3e}",
            &stopped[t][2..],
            dx[t],
            ds[t],
            err_rule[t]
        );
    }
}
