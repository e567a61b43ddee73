//! The `sins` command-line tool.
//!
//! Its default run is the project's main job. Until the procedure lands it aligns a built-in
//! example by the two-vector method (paper eq. 1) and prints the predicted errors (eq. 2).

use nalgebra::Vector3;
use sins_core::prelude::*;

fn main() {
    let site = match Site::new(60.0 * DEG, 0.0) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("sins: {e}");
            std::process::exit(2);
        }
    };
    let frame = LocalFrame::Onhe;
    // The paper's series-1 start: OX to the west, OZ up (heading 270°).
    let truth = Attitude::from_euler(frame, Euler::new(-90.0 * DEG, 0.5 * DEG, -0.3 * DEG));
    let da = Vector3::new(2e-4, -2e-4, 2e-4) * G0;
    let dw = Vector3::new(0.01, 0.01, -0.01) * DEG_PER_HOUR;
    let f_s = truth.dcm() * site.specific_force(frame) + da;
    let w_s = truth.dcm() * site.earth_rate(frame) + dw;
    let cfg = TwoVectorConfig::default();
    let result = two_vector(&f_s, &w_s, frame, &cfg)
        .and_then(|est| Ok((est, two_vector_error_model(&truth, &site, &da, &dw, &cfg)?)));
    match result {
        Ok((est, model)) => {
            let actual = est.euler().wrapped_sub(&truth.euler());
            println!("two-vector alignment at 60° N, biases 2e-4 g and 0.01 deg/h");
            println!("              actual [arcmin]   eq. (2) [arcmin]");
            println!(
                "heading  {:>16.4} {:>18.4}",
                actual.heading_rad / ARCMIN,
                model.euler.heading_rad / ARCMIN
            );
            println!(
                "pitch    {:>16.4} {:>18.4}",
                actual.pitch_rad / ARCMIN,
                model.euler.pitch_rad / ARCMIN
            );
            println!(
                "roll     {:>16.4} {:>18.4}",
                actual.roll_rad / ARCMIN,
                model.euler.roll_rad / ARCMIN
            );
        }
        Err(e) => {
            eprintln!("sins: {e}");
            std::process::exit(1);
        }
    }
}
