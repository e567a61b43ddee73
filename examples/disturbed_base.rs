//! Alignment on a simulated disturbed base against its truth: a navigation-grade IMU on a
//! vehicle idling (sway of arcseconds at 0.5–3 Hz, a slow tilt drift, millimetre vibration;
//! `BaseMotion::vehicle_idling`), the two-vector, inertial and Kalman headings at the end of
//! 300 s and 600 s spans, each with its error in units of its σ.
//!
//! `cargo run --release --example disturbed_base [SCENARIO.toml]`
//! (default: `Scenario::disturbed_base`, as in `examples/scenarios/disturbed_base.toml`)

use sins_core::align::{AlignMethod, Aligner};
use sins_core::units::{ARCMIN, DEG};
use sins_rig::prelude::*;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let sc = match std::env::args().nth(1) {
        Some(p) => Scenario::from_path(std::path::Path::new(&p))?,
        None => Scenario::disturbed_base(ImuErrors::navigation_grade(), 600.0),
    };
    // The aligner's noise, bias priors and zero-velocity σ from the datasheet and the base.
    let mut base_cfg = sins_core::align::AlignConfig::default();
    base_cfg.frame = sins_core::frame::LocalFrame::Ned;
    let (site, cfg) = sc.align_config(base_cfg)?;
    let mut aligner = Aligner::new(site, cfg)?;
    let mut sim = Simulator::new(&sc)?;
    for end_s in [300.0, 600.0] {
        let mut truth = None;
        while aligner.elapsed_s() < end_s - 1e-9 {
            let Some((s, t)) = sim.next() else { break };
            aligner.push(s.dt_s, &s.dtheta_rad, &s.dv_m_s)?;
            truth = Some(t.attitude);
        }
        let truth = truth.ok_or("the scenario is shorter than the span")?;
        let true_heading = truth.in_frame(cfg.frame).euler().heading_rad;
        for method in [
            AlignMethod::TwoVector,
            AlignMethod::Inertial,
            AlignMethod::Kalman,
        ] {
            let a = aligner.finish_with(method)?;
            let err = (a.euler.heading_rad - true_heading + std::f64::consts::PI)
                .rem_euclid(std::f64::consts::TAU)
                - std::f64::consts::PI;
            println!(
                "0–{end_s:.0} s  {:<10}  heading {:8.4}° ± {:5.2}′  error {:+7.2}′ ({:+.1}σ)",
                method.name(),
                a.euler.heading_rad.rem_euclid(std::f64::consts::TAU) / DEG,
                a.std_dev.heading_rad / ARCMIN,
                err / ARCMIN,
                err / a.std_dev.heading_rad
            );
        }
    }
    Ok(())
}
