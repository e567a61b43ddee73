//! Prints, as JSON, the per-position readings of some Monte Carlo trials of the paper's
//! experiment and what the Rust `Paper` model computes from them, for the numpy baseline's test
//! (`tests/test_numpy_baseline.py`) and for `benches/compare.py`.
//!
//! `cargo run --release -p sins-benches --example paper_readings_json -- [trials] [seed]`
//!
//! Output: `{"config": {...}, "trials": [{"readings": [...], "rust": {...}}, ...]}`, every
//! number printed with 17 significant digits; unobservable parameters are `null`.

use sins_benches::{paper_trial, procedure_config, readings, run_procedure};
use sins_core::frame::LocalFrame;
use sins_core::procedure::{Estimate, ObservationModel};

fn num(x: f64) -> String {
    format!("{x:.17e}")
}

fn vec3(v: &nalgebra::Vector3<f64>) -> String {
    format!("[{}, {}, {}]", num(v[0]), num(v[1]), num(v[2]))
}

fn estimates(e: &[Estimate; 3]) -> String {
    let s: Vec<String> = e
        .iter()
        .map(|e| e.value.map_or_else(|| "null".to_string(), num))
        .collect();
    format!("[{}]", s.join(", "))
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let trials: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(5);
    let seed: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(2018);
    let mut out = Vec::new();
    let mut config = String::new();
    for trial in 0..trials {
        let (sc, _) = paper_trial(seed, trial);
        let cfg = procedure_config(&sc, ObservationModel::Paper, false).expect("paper site");
        if config.is_empty() {
            let site = cfg.site;
            config = format!(
                "{{\"latitude_rad\": {}, \"gravity_m_s2\": {}, \"earth_rate_onhe_rad_s\": {}, \"delta_rad\": {}, \"n_turns\": {}}}",
                num(site.latitude_rad),
                num(site.gravity_m_s2),
                vec3(&site.earth_rate(LocalFrame::Onhe)),
                num(cfg.delta_rad),
                cfg.n_turns
            );
        }
        let fed = readings(&sc, &cfg).expect("readings");
        let cal = run_procedure(&cfg, &fed).expect("procedure");
        let rs: Vec<String> = fed
            .iter()
            .map(|(tag, r, _)| {
                format!(
                    "{{\"series\": {}, \"index\": {}, \"rate_rad_s\": {}, \"specific_force_m_s2\": {}}}",
                    tag.series.number(),
                    tag.index,
                    vec3(&r.rate_rad_s),
                    vec3(&r.specific_force_m_s2)
                )
            })
            .collect();
        let c = cal.attitude.dcm();
        let rows: Vec<String> = (0..3)
            .map(|i| {
                format!(
                    "[{}, {}, {}]",
                    num(c[(i, 0)]),
                    num(c[(i, 1)]),
                    num(c[(i, 2)])
                )
            })
            .collect();
        out.push(format!(
            "{{\"trial\": {trial}, \"readings\": [{}], \"rust\": {{\"gyro_bias_rad_s\": {}, \"accel_bias_m_s2\": {}, \"accel_scale\": {}, \"dcm_onhe\": [{}]}}}}",
            rs.join(", "),
            estimates(&cal.gyro_bias_rad_s),
            estimates(&cal.accel_bias_m_s2),
            estimates(&cal.accel_scale),
            rows.join(", ")
        ));
    }
    println!("{{\"config\": {config}, \"trials\": [{}]}}", out.join(", "));
}
