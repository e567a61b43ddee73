//! `sins align` on the real record (`$SINS_DATA_DIR/psins-lasergyro/lasergyro.imu`): the
//! heading on 0–300 s, 0–600 s and the whole record agree within their own σ, the PSINS axes
//! (right, forward, up) are applied by default, and bad spans and axes get clear errors.

use sins_cli::cli::align::{align, sensor_axes_matrix, AlignArgs, MethodArg};

fn args(file: std::path::PathBuf, end: Option<f64>) -> AlignArgs {
    AlignArgs {
        file,
        start: 0.0,
        end,
        latitude_deg: None,
        method: MethodArg::Auto,
        sensor_axes: None,
        json: false,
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
    flu.sensor_axes = Some("flu".into());
    let wrong = align(&flu).unwrap();
    assert!((wrong.heading_pitch_roll_deg[0] - 90.6).abs() > 45.0);
    // Spans outside the record, empty or reversed.
    let mut late = args(p.clone(), None);
    late.start = 1e6;
    assert!(align(&late)
        .unwrap_err()
        .to_string()
        .contains("after the record's end"));
    let mut rev = args(p, Some(10.0));
    rev.start = 20.0;
    assert!(align(&rev).unwrap_err().to_string().contains("start < end"));
}

#[test]
fn sensor_axes_are_checked() {
    let m = sensor_axes_matrix("rfu").unwrap();
    assert_eq!(
        m * nalgebra::Vector3::new(1.0, 0.0, 0.0),
        nalgebra::Vector3::new(0.0, -1.0, 0.0)
    );
    assert!(sensor_axes_matrix("rrr")
        .unwrap_err()
        .contains("right-handed"));
    assert!(sensor_axes_matrix("fl")
        .unwrap_err()
        .contains("three letters"));
    assert!(sensor_axes_matrix("flx")
        .unwrap_err()
        .contains("not one of"));
    assert!(sensor_axes_matrix("fru").is_err());
}
