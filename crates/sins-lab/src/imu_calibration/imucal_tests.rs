//! The Ferraris method and imucal's file format against imucal's own example sessions and
//! snapshots (the shared data `imucal-ferraris/`, from mad-lab-fau/imucal).

use nalgebra::Vector3;
use sins_core::ferraris::{FerrarisConfig, FerrarisError, Section};
use sins_core::sample::ImuSample;
use sins_core::units::DEG;
use sins_log::csv::{read_csv, CsvOptions};
use sins_testkit::data::shared_file;

use super::imucal::{CountsScale, ImucalCalibration};
use super::*;

/// How closely our numbers must match imucal's (relative to max(1, |x|)).
const TOL: f64 = 1e-12;

/// imucal's `annotated_session.csv`: the sections already cut out, a `part` column, raw
/// counts at 204.8 Hz — as samples of one count per SI unit, and the row labels.
fn annotated_session(path: &std::path::Path) -> (Vec<ImuSample>, Vec<String>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let acc = [col("acc_x"), col("acc_y"), col("acc_z")];
    let gyr = [col("gyr_x"), col("gyr_y"), col("gyr_z")];
    let dt = 1.0 / 204.8;
    let mut samples = Vec::new();
    let mut labels = Vec::new();
    for (k, line) in lines.enumerate() {
        let f: Vec<&str> = line.split(',').collect();
        let v = |i: [usize; 3]| Vector3::from_fn(|r, _| f[i[r]].parse::<f64>().unwrap());
        labels.push(f[col("part")].to_string());
        samples.push(ImuSample {
            t_s: (k + 1) as f64 * dt,
            dt_s: dt,
            dtheta_rad: v(gyr) * dt,
            dv_m_s: v(acc) * dt,
        });
    }
    (samples, labels)
}

/// imucal's `example_ferraris_session.csv` read at its 102.4 Hz and its section list, or `None`
/// where the shared data is absent (a failure under CI: [`shared_file`]).
fn example_session() -> Option<(Vec<ImuSample>, SectionList)> {
    example_session_at(102.4)
}

/// [`example_session`] read as if sampled at `rate_hz` (imucal's defaults otherwise).
fn example_session_at(rate_hz: f64) -> Option<(Vec<ImuSample>, SectionList)> {
    let csv = shared_file("imucal-ferraris/example_ferraris_session.csv")?;
    let list = shared_file("imucal-ferraris/example_ferraris_session_list.json")?;
    let opts = CsvOptions {
        rate_hz: Some(rate_hz),
        ..CsvOptions::default()
    };
    let samples = read_csv(&csv, &opts).unwrap();
    let list = SectionList::from_json(&std::fs::read_to_string(list).unwrap()).unwrap();
    Some((samples, list))
}

#[test]
fn ferraris_equals_imucals_snapshot_of_the_annotated_session() {
    let (Some(csv), Some(snap)) = (
        shared_file("imucal-ferraris/annotated_session.csv"),
        shared_file("imucal-ferraris/example_cal.json"),
    ) else {
        return;
    };
    let (samples, labels) = annotated_session(&csv);
    let list = SectionList::from_row_labels(&labels).unwrap();
    // Raw counts: the integrated angle is in counts × s, no angle check.
    let mut cfg = FerrarisConfig::default();
    cfg.max_angle_error = None;
    let r = ferraris_record(&samples, &list, &cfg, None).unwrap();
    let ours = ImucalCalibration::from_correction(
        &r.result.correction,
        "a.u.",
        "a.u.",
        CountsScale::UNIT,
        None,
    )
    .unwrap();
    let theirs = ImucalCalibration::from_json(&std::fs::read_to_string(snap).unwrap()).unwrap();
    let d = ours.max_difference(&theirs);
    eprintln!("annotated_session: largest relative difference from imucal's snapshot {d:e}");
    assert!(d < TOL, "{d:e}\nours {ours:#?}\ntheirs {theirs:#?}");
    // The snapshot's session was turned the other way than imucal's −360°: R_g ≈ −I.
    assert_eq!(r.result.reversed_rotations, [true; 3]);
    assert!(r.result.gyro_mirrored);
    assert!(r.doc.warnings.iter().any(|w| w.contains("mirror")));
}

#[test]
fn ferraris_calibrates_the_example_session_as_imucal_does() {
    let (Some((samples, list)), Some(expected)) = (
        example_session(),
        shared_file("imucal-ferraris/ferraris_example.csv"),
    ) else {
        return;
    };
    let r = ferraris_record(&samples, &list, &FerrarisConfig::default(), None).unwrap();
    // Turned clockwise by hand, as imucal states: each rotation integrates near −360°.
    for a in r.result.integrated_angles_rad {
        assert!((a / DEG + 360.0).abs() < 30.0, "{}", a / DEG);
    }
    assert!(r.doc.warnings.is_empty(), "{:?}", r.doc.warnings);
    // The face-to-face moves (not used by the fit) carry gravity within a few degrees.
    let carry = r.doc.quality.gravity_transfer_rms_deg.unwrap();
    eprintln!("example session: gravity carried across the 5 face moves, RMS {carry:.3} deg");
    assert!(carry > 0.0 && carry < 5.0, "{carry}");
    // imucal's calibrated first 50 rows: accelerometer in m/s², gyro in deg/s.
    let mut head = samples[..50].to_vec();
    apply_to_samples(&r.result.correction, &mut head);
    let text = std::fs::read_to_string(expected).unwrap();
    let mut worst: f64 = 0.0;
    for (line, s) in text.lines().skip(1).zip(&head) {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        let gyr_deg_s = s.rate_rad_s() / DEG;
        let acc = s.specific_force_m_s2();
        for i in 0..3 {
            for (ours, theirs) in [(gyr_deg_s[i], v[1 + i]), (acc[i], v[4 + i])] {
                worst = worst.max((ours - theirs).abs() / theirs.abs().max(1.0));
            }
        }
    }
    eprintln!("example session: largest relative difference from imucal's output {worst:e}");
    assert!(worst < TOL, "{worst:e}");
    assert_eq!(text.lines().count(), 51);
    // σ: positive and small beside the values for an accelerometer bias of this session.
    let sa = r.doc.accel.bias_sigma_m_s2.unwrap();
    assert!(sa.iter().all(|s| *s > 0.0 && *s < 0.01), "{sa:?}");
    // The document of it reads back exactly.
    let back = ImuCalibrationDoc::from_json(&r.doc.to_json().unwrap()).unwrap();
    assert_eq!(back, r.doc);
    assert_eq!(back.static_intervals.len(), 6);
    assert!((back.static_intervals[0].start_s - 540.0 / 102.4).abs() < 1e-9);

    // At twice the rate (imucal issue 25) every rotation integrates to about −180°.
    let (fast, _) = example_session_at(204.8).unwrap();
    let e = ferraris_record(&fast, &list, &FerrarisConfig::default(), None).unwrap_err();
    match e {
        ImuCalibrationError::Ferraris(FerrarisError::RotationAngle {
            section: Section::XRot,
            integrated_rad,
            ..
        }) => assert!(
            (integrated_rad / DEG + 180.0).abs() < 20.0,
            "{}",
            integrated_rad / DEG
        ),
        e => panic!("{e}"),
    }
}

#[test]
fn imucals_snapshot_round_trips() {
    let Some(snap) = shared_file("imucal-ferraris/example_cal.json") else {
        return;
    };
    let text = std::fs::read_to_string(snap).unwrap();
    let theirs = ImucalCalibration::from_json(&text).unwrap();
    // Raw counts need their scale to become SI.
    assert_eq!(
        theirs.to_correction(CountsScale::default()).unwrap_err(),
        ImuCalibrationError::ImucalCounts { sensor: "acc" }
    );
    let c = theirs.to_correction(CountsScale::UNIT).unwrap();
    let back =
        ImucalCalibration::from_correction(&c, "a.u.", "a.u.", CountsScale::UNIT, None).unwrap();
    let d = back.max_difference(&theirs);
    assert!(d < TOL, "{d:e}");
    // imucal's own JSON layout, read back field for field.
    assert_eq!(
        ImucalCalibration::from_json(&theirs.to_json().unwrap()).unwrap(),
        theirs
    );
    // Through our document and back.
    let doc = ImuCalibrationDoc::new("imucal", &c, 9.81);
    let c2 = ImuCalibrationDoc::from_json(&doc.to_json().unwrap())
        .unwrap()
        .correction()
        .unwrap();
    assert_eq!(c2, c);
}

#[test]
fn imucal_units_convert_to_si() {
    // A calibration of m/s² and deg/s data (imucal's example session): the SI gyro bias is
    // the deg/s one in rad/s, the matrices the same.
    let c = sins_core::correction::ImuCorrection {
        accel: sins_core::correction::AccelCorrection {
            bias_m_s2: Vector3::new(0.1, 0.2, -0.3),
            matrix: nalgebra::Matrix3::new(1.01, 0.02, 0.0, -0.01, 0.98, 0.0, 0.0, 0.03, 1.0),
        },
        gyro: sins_core::correction::GyroCorrection {
            bias_rad_s: Vector3::new(0.01, -0.02, 0.03),
            matrix: nalgebra::Matrix3::new(1.1, 0.0, 0.01, 0.0, 0.9, 0.0, 0.02, 0.0, 1.0),
            g_sensitivity_rad_s_per_m_s2: nalgebra::Matrix3::from_element(1e-4),
        },
    };
    let i = ImucalCalibration::from_correction(&c, "m/s^2", "deg/s", CountsScale::default(), None)
        .unwrap();
    assert!((i.b_g[1] - (-0.02 / DEG)).abs() < 1e-12);
    assert!((i.b_a[2] + 0.3).abs() < 1e-15);
    let back = i.to_correction(CountsScale::default()).unwrap();
    assert!((back.gyro.matrix - c.gyro.matrix).norm() < 1e-14);
    assert!((back.accel.matrix - c.accel.matrix).norm() < 1e-14);
    assert!((back.gyro.bias_rad_s - c.gyro.bias_rad_s).norm() < 1e-15);
    let mut bad = i.clone();
    bad.from_gyr_unit = Some("rpm".into());
    assert!(matches!(
        bad.to_correction(CountsScale::default()).unwrap_err(),
        ImuCalibrationError::ImucalUnit {
            field: "from_gyr_unit",
            ..
        }
    ));
    let text = i.to_json().unwrap().replace("\"2.0\"", "\"1.0\"");
    assert!(matches!(
        ImucalCalibration::from_json(&text).unwrap_err(),
        ImuCalibrationError::ImucalVersion { .. }
    ));
}

#[test]
fn section_lists_name_what_is_wrong() {
    let full = r#"{"x_p":{"start":0,"end":5},"x_a":{"start":5,"end":10},"y_p":{"start":10,"end":15},
        "y_a":{"start":15,"end":20},"z_p":{"start":20,"end":25},"z_a":{"start":25,"end":30},
        "x_rot":{"start":30,"end":35},"y_rot":{"start":35,"end":40},"z_rot":{"start":40,"end":45}}"#;
    let l = SectionList::from_json(full).unwrap();
    assert_eq!(l.range(Section::YA), SectionRange { start: 15, end: 20 });
    let missing = full.replace("\"z_rot\"", "\"z_rotation\"");
    assert_eq!(
        SectionList::from_json(&missing).unwrap_err(),
        ImuCalibrationError::SectionUnknown {
            label: "z_rotation".into()
        }
    );
    let v: serde_json::Value = serde_json::from_str(full).unwrap();
    let mut o = v.as_object().unwrap().clone();
    o.remove("y_rot");
    assert_eq!(
        SectionList::from_json(&serde_json::Value::Object(o).to_string()).unwrap_err(),
        ImuCalibrationError::SectionMissing { label: "y_rot" }
    );
    // pandas' transposed form.
    let t = r#"{"start":{"x_p":0,"x_a":5,"y_p":10,"y_a":15,"z_p":20,"z_a":25,"x_rot":30,"y_rot":35,"z_rot":40},
                "end":{"x_p":5,"x_a":10,"y_p":15,"y_a":20,"z_p":25,"z_a":30,"x_rot":35,"y_rot":40,"z_rot":45}}"#;
    assert_eq!(SectionList::from_json(t).unwrap(), l);
    // A section beyond the record.
    let samples = vec![
        ImuSample {
            t_s: 0.01,
            dt_s: 0.01,
            ..Default::default()
        };
        44
    ];
    assert!(matches!(
        ferraris_record(&samples, &l, &FerrarisConfig::default(), None).unwrap_err(),
        ImuCalibrationError::SectionOutOfRange {
            end: 45,
            samples: 44,
            ..
        }
    ));
}

#[test]
fn the_pose_estimator_runs_beside_ferraris_on_the_example_session() {
    let Some((samples, list)) = example_session() else {
        return;
    };
    let f = ferraris_record(&samples, &list, &FerrarisConfig::default(), None).unwrap();
    let mut cfg = sins_core::poses::PoseConfig::default();
    cfg.gravity_m_s2 = 9.81;
    let p = poses_record(&samples, None, &cfg).unwrap();
    let (fa, pa) = (
        &f.result.correction.accel,
        &p.report.calibration.correction.accel,
    );
    eprintln!(
        "poses: {} intervals; accel bias ferraris {:?} poses {:?}; |f|-g rms {:?}; carry {:?}; warnings {:?}",
        p.doc.static_intervals.len(),
        fa.bias_m_s2.as_slice(),
        pa.bias_m_s2.as_slice(),
        p.doc.quality.pose_norm_rms_m_s2,
        p.doc.quality.gravity_transfer_rms_deg,
        p.doc.warnings
    );
    assert!(p.doc.static_intervals.len() >= 6);
    // Two methods, one sensor: the accelerometer biases agree within 2 cm/s², the scale
    // factors within 0.5 %.
    assert!((fa.bias_m_s2 - pa.bias_m_s2).amax() < 0.02);
    for i in 0..3 {
        assert!((fa.matrix[(i, i)] / pa.matrix[(i, i)] - 1.0).abs() < 5e-3);
    }
    assert!(p.doc.quality.gravity_transfer_rms_deg.unwrap() < 2.0);
}
