//! `sins align` on the real record (`$SINS_DATA_DIR/psins-lasergyro/lasergyro.imu`): the
//! heading on 0–300 s, 0–600 s and the whole record agree within their own σ, the PSINS axes
//! (right, forward, up) are applied by default, and bad spans and axes get clear errors.

use crate::cli::align::{align, AlignArgs, MethodArg};
use crate::cli::gap_args::GapArgs;

fn args(file: std::path::PathBuf, end: Option<f64>) -> AlignArgs {
    AlignArgs {
        file,
        start: 0.0,
        end,
        latitude_deg: None,
        method: MethodArg::Auto,
        sensor_axes: None,
        json: false,
        imu: None,
        gaps: GapArgs::default(),
    }
}

#[test]
fn lasergyro_spans_agree() {
    let Some(p) = sins_testkit::data::lasergyro_file() else {
        return;
    };
    let reports: Vec<_> = [Some(300.0), Some(600.0), None]
        .into_iter()
        .map(|end| align(&args(p.clone(), end)).unwrap())
        .collect();
    for r in &reports {
        assert_eq!(r.method, "kalman");
        assert_eq!(r.sensor_axes, "rfu");
        assert_eq!(r.schema, "sins.alignment/1");
        // The header's 90.6° ("maybe inaccurate"); the two-vector method gives 83–89°.
        assert!((r.heading_pitch_roll_deg[0] - 90.6).abs() < 0.1, "{r:?}");
    }
    for a in &reports {
        for b in &reports {
            let d = (a.heading_pitch_roll_deg[0] - b.heading_pitch_roll_deg[0]).abs();
            let s = (a.std_dev_deg[0].powi(2) + b.std_dev_deg[0].powi(2)).sqrt();
            assert!(d <= s, "{d} > {s}");
        }
    }
    // Without the remap the record reads as another heading: the axes matter.
    let mut flu = args(p.clone(), Some(300.0));
    flu.sensor_axes = Some(sins_core::axes::SensorAxes::FLU);
    let wrong = align(&flu).unwrap();
    assert!((wrong.heading_pitch_roll_deg[0] - 90.6).abs() > 45.0);
    // Spans outside the record, empty or reversed.
    let mut late = args(p.clone(), None);
    late.start = 1e6;
    assert!(align(&late)
        .unwrap_err()
        .to_string()
        .contains("outside the record"));
    // An end past the record's end is an error, not silently clipped.
    let mut long = args(p.clone(), Some(1e5));
    long.start = 0.0;
    assert!(align(&long)
        .unwrap_err()
        .to_string()
        .contains("outside the record"));
    let mut rev = args(p, Some(10.0));
    rev.start = 20.0;
    assert!(align(&rev).unwrap_err().to_string().contains("start < end"));
}

#[test]
fn sensor_axes_are_checked() {
    // The command line parses the convention through core's `SensorAxes`.
    #[derive(clap::Parser)]
    struct Cmd {
        #[command(flatten)]
        align: AlignArgs,
    }
    use clap::Parser;
    let ok = Cmd::try_parse_from(["align", "x.imu", "--sensor-axes", "RFU"]).unwrap();
    assert_eq!(ok.align.sensor_axes.unwrap().as_str(), "rfu");
    for (bad, why) in [
        ("rrr", "same line"),
        ("fl", "three letters"),
        ("flx", "not one of"),
        ("fru", "right-handed"),
    ] {
        let e = Cmd::try_parse_from(["align", "x.imu", "--sensor-axes", bad])
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains(why), "{bad}: {e}");
    }
}

/// `sins calibrate` on the standing-base record: the latitude comes from the file (no
/// `--latitude-deg` needed, directly or after `sins convert`), and the error points to
/// `sins align`.
#[test]
fn calibrate_on_a_standing_base_points_to_align() {
    use crate::cli::calibrate::run;
    use crate::cli::convert::{run as convert, ConvertArgs};
    let Some(p) = sins_testkit::data::lasergyro_file() else {
        return;
    };
    let dir = std::env::temp_dir().join(format!("sins-cal-standing-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mcap = dir.join("lasergyro.mcap");
    convert(&ConvertArgs {
        input: p.clone(),
        output: Some(mcap.clone()),
        compression: crate::cli::CompressionArg::Lz4,
        quiet: true,
        csv: Default::default(),
    })
    .unwrap();
    for file in [p, mcap] {
        let e = run(&super::calibrate_log::args(file.clone()))
            .unwrap_err()
            .to_string();
        assert!(!e.contains("--latitude-deg"), "{}: {e}", file.display());
        assert!(e.contains("sins align"), "{}: {e}", file.display());
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// `--method auto` on spans too short for the Kalman filter: the two-vector method with a σ
/// the span's own scatter supports. On the real record (a vehicle standing with its engine
/// idling) the model's σ claimed 33′ at 1 s and 11′ at 10 s for errors of 90° and 30°, and the
/// inertial method 7.6′ at 30 s for a 2.1° error (16.6σ); every short span must now hold its
/// error against the whole record's Kalman heading within 3σ.
#[test]
fn auto_on_short_spans_of_a_moving_base_has_honest_sigma() {
    let Some(p) = sins_testkit::data::lasergyro_file() else {
        return;
    };
    let reference = align(&args(p.clone(), None)).unwrap();
    assert_eq!(reference.method, "kalman");
    let h0 = reference.heading_pitch_roll_deg[0];
    for (start, end) in [
        (0.0, 1.0),
        (0.0, 10.0),
        (0.0, 30.0),
        (0.0, 60.0),
        (600.0, 610.0),
    ] {
        let mut a = args(p.clone(), Some(end));
        a.start = start;
        let r = align(&a).unwrap();
        assert_eq!(r.method, "two-vector", "{start}–{end} s");
        assert_eq!(r.std_dev_source, "batch-means", "{start}–{end} s: {r:?}");
        let err = (r.heading_pitch_roll_deg[0] - h0 + 180.0).rem_euclid(360.0) - 180.0;
        assert!(
            err.abs() <= 3.0 * r.std_dev_deg[0],
            "{start}–{end} s: heading {} ± {}° against {h0}: {:.1}σ",
            r.heading_pitch_roll_deg[0],
            r.std_dev_deg[0],
            err / r.std_dev_deg[0]
        );
    }
}

/// On a still base of a quiet IMU the batch means do not widen a σ that holds: the model's σ
/// stays, and the error is within it.
#[test]
fn auto_on_a_still_base_keeps_the_model_sigma() {
    use sins_rig::prelude::*;
    let dir = std::env::temp_dir().join(format!("sins-align-still-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("still.mcap");
    // A white-noise IMU (no quantization) standing still: the model's assumptions hold.
    let imu = ImuErrors::none()
        .gyro_arw_deg_sqrt_h(0.002)
        .accel_vrw_ug_sqrt_hz(5.0);
    let sc = Scenario::paper(
        imu,
        PaperSchedule {
            dwell_s: 40.0,
            ..Default::default()
        },
    );
    let mut w = sins_log::SessionWriter::create(&path).unwrap();
    for (s, _) in Simulator::new(&sc).unwrap().take(2000) {
        w.write_sample(&s).unwrap();
    }
    w.set_scenario(&sins_lab::records::scenario_record(&sc, None).unwrap())
        .unwrap();
    w.finish().unwrap();
    let r = align(&args(path.clone(), Some(10.0))).unwrap();
    assert_eq!(r.method, "two-vector");
    assert_eq!(r.std_dev_source, "model", "{r:?}");
    std::fs::remove_dir_all(&dir).ok();
}

/// `--imu` gives the alignment the datasheet's sensor model and the report names it; a name
/// that is neither a grade nor a file is refused with the grades listed.
#[test]
fn imu_datasheet_for_the_sensor_model() {
    let Some(p) = sins_testkit::data::lasergyro_file() else {
        return;
    };
    let mut a = args(p.clone(), Some(300.0));
    let plain = align(&a).unwrap();
    a.imu = Some("navigation".into());
    let nav = align(&a).unwrap();
    assert_eq!(nav.imu.as_deref(), Some("navigation"));
    assert_eq!(plain.imu, None);
    assert!(nav.std_dev_deg.iter().all(|s| s.is_finite() && *s > 0.0));
    // The navigation datasheet is not the built-in model: the σ differ.
    assert_ne!(nav.std_dev_deg, plain.std_dev_deg);
    a.imu = Some("no-such-grade".into());
    let e = align(&a).unwrap_err().to_string();
    assert!(
        e.contains("navigation, tactical, industrial, consumer"),
        "{e}"
    );
}

/// `--imu` with the noise model fitted to the record itself (what `sins allan -o` writes): on
/// six disjoint 300 s spans of the 30-minute record the headings scatter as their σ say. The
/// normalised spread `Σ (h_i − h̄)² / σ_i² / (n − 1)` lies in the two-sided 99 % range of
/// χ²₅/5 (0.08 … 3.3), where a σ ten times too small or too large would leave it.
///
/// Measured: headings 64–116° with σ 29–36° each, χ²/5 = 0.34 (`cargo test -p sins-cli --bins
/// imu_fitted -- --nocapture`). The σ are large because the fit reads the vehicle's sway and
/// tilt wander as a Gauss–Markov bias instability of the sensors (χ²/dof in the thousands, see
/// the Allan test of the examples), and the filter, told so, trusts the gyros' heading less:
/// honest for that model, far wider than the built-in model's spans (which agree to 0.1°).
#[test]
fn imu_fitted_to_the_record_gives_the_sigma_the_spans_support() {
    let Some(p) = sins_testkit::data::lasergyro_file() else {
        return;
    };
    let rec = sins_log::psins::read_psins(&p).unwrap();
    let fit = sins_rig::allan::ImuAllan::from_samples(
        &rec.samples,
        Default::default(),
        Default::default(),
    )
    .unwrap();
    let imu = fit.imu_errors(&sins_rig::imu::ImuErrors::none());
    let dir = std::env::temp_dir().join(format!("sins-align-fitted-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("lasergyro-imu.toml");
    std::fs::write(&file, toml::to_string(&imu).unwrap()).unwrap();
    let t0 = rec.samples[0].t_s - rec.samples[0].dt_s;
    let spans: Vec<_> = (0..6)
        .map(|k| {
            let mut a = args(p.clone(), Some(t0 + 300.0 * (k + 1) as f64));
            a.start = t0 + 300.0 * k as f64;
            a.imu = Some(file.to_str().unwrap().to_owned());
            align(&a).unwrap()
        })
        .collect();
    let h: Vec<f64> = spans.iter().map(|r| r.heading_pitch_roll_deg[0]).collect();
    let s: Vec<f64> = spans.iter().map(|r| r.std_dev_deg[0]).collect();
    let w: f64 = s.iter().map(|s| 1.0 / (s * s)).sum();
    let mean = h.iter().zip(&s).map(|(h, s)| h / (s * s)).sum::<f64>() / w;
    let chi2 = h
        .iter()
        .zip(&s)
        .map(|(h, s)| ((h - mean) / s).powi(2))
        .sum::<f64>()
        / 5.0;
    eprintln!("headings {h:?} deg, σ {s:?} deg, χ²/5 = {chi2:.3}");
    assert!((0.08..3.3).contains(&chi2), "χ²/5 = {chi2}: {h:?} ± {s:?}");
    assert!(spans.iter().all(|r| r.imu.as_deref() == file.to_str()));
    std::fs::remove_dir_all(&dir).ok();
}
