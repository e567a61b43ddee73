//! Times `sins_rig::plan::plan` over the default family for every IMU grade (the ≤ 1 s goal
//! of a plan): `cargo run --release -p sins-rig --example plan_timing [BUDGET_S] [--uniform] [--rounds=N]`.

use std::time::Instant;

use sins_core::procedure::ProcedureConfig;
use sins_rig::imu::ImuErrors;
use sins_rig::plan::{plan, Criterion, PlanFamily};
use sins_rig::schedule::PaperSchedule;
use sins_rig::sim::Scenario;

fn main() {
    let budget_s: f64 = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(600.0);
    // `--uniform`: one n and δ for every series, one dwell per series (stage 1 alone).
    let uniform = std::env::args().any(|a| a == "--uniform");
    let mut family = if uniform {
        PlanFamily::default().uniform()
    } else {
        PlanFamily::default()
    };
    // `--rounds=N`: rounds of each coordinate descent (default 1).
    if let Some(r) = std::env::args().find_map(|a| a.strip_prefix("--rounds=")?.parse().ok()) {
        family.refine_rounds = r;
    }
    for (name, imu) in [
        ("navigation", ImuErrors::navigation_grade()),
        ("tactical", ImuErrors::tactical_grade()),
        ("industrial", ImuErrors::industrial_mems()),
        ("consumer", ImuErrors::consumer_mems()),
    ] {
        let base = Scenario::paper(imu, PaperSchedule::default());
        for criterion in [Criterion::HEADING, Criterion::All] {
            let t0 = Instant::now();
            let p = match plan(
                &base,
                &ProcedureConfig::default(),
                &family,
                criterion,
                budget_s,
            ) {
                Ok(p) => p,
                Err(e) => {
                    eprintln!("{name}: {e}");
                    std::process::exit(1);
                }
            };
            let dt = t0.elapsed().as_secs_f64();
            let h = p.prediction.sigma("heading").unwrap_or(f64::NAN) / sins_core::units::ARCMIN;
            let hp = p.paper.map_or(f64::NAN, |(_, q)| {
                q.bound.euler_std.heading_rad / sins_core::units::ARCMIN
            });
            println!(
                "{name:<10} {:<8} budget {budget_s} s: {:.3} s for {} bounds ({:.2} ms each); criterion {:.6}; heading {h:.3}′ (paper {hp:.3}′); n={:?} δ={:.1?}° s3={} repo={:.0}° dwell={:.1?}",
                criterion.name(),
                dt,
                p.evaluations,
                1e3 * dt / p.evaluations as f64,
                p.prediction.criterion(&criterion),
                &p.design.n_turns[..p.design.n_series()],
                p.design.delta_rad[..p.design.n_series()]
                    .iter()
                    .map(|d| d.to_degrees())
                    .collect::<Vec<_>>(),
                p.design.series3,
                p.design.reposition_rad.to_degrees(),
                (0..p.design.n_series())
                    .map(|k| p.design.series_dwells(k))
                    .collect::<Vec<_>>(),
            );
        }
    }
}
