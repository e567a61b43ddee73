//! `sins calibrate --method ferraris|poses` and `sins apply` on imucal's example session
//! (shared data `imucal-ferraris/`): imucal's calibrated rows reproduced through the command
//! line in both document formats, the pose estimator beside it, and the bad inputs named.

use std::path::{Path, PathBuf};

use sins_core::units::DEG;
use sins_testkit::data::shared_file;

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sins-hand-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn stderr(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// `sins calibrate <csv> --method ferraris --sections <sections> --rate-hz <rate_hz>`.
fn ferraris<'a>(csv: &'a str, sections: &'a str, rate_hz: &'a str) -> Vec<&'a str> {
    vec![
        "calibrate",
        csv,
        "--method",
        "ferraris",
        "--sections",
        sections,
        "--rate-hz",
        rate_hz,
    ]
}

/// `sins apply <cal> <csv> --rate-hz 102.4 -o <out>`: imucal's session at its own rate.
fn apply<'a>(cal: &'a Path, csv: &'a str, out: &'a Path) -> Vec<&'a str> {
    let (cal, out) = (cal.to_str().unwrap(), out.to_str().unwrap());
    vec!["apply", cal, csv, "--rate-hz", "102.4", "-o", out]
}

fn read_json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// The largest relative difference between the corrected log's first 50 samples and imucal's
/// calibrated rows (accelerometer m/s², gyro deg/s).
fn worst_against_imucal(log: &Path, expected: &Path) -> f64 {
    let samples = sins_log::read_imu(log, None).unwrap();
    let text = std::fs::read_to_string(expected).unwrap();
    let mut worst: f64 = 0.0;
    let mut rows = 0;
    for (line, s) in text.lines().skip(1).zip(&samples) {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        let (w, f) = (s.rate_rad_s() / DEG, s.specific_force_m_s2());
        for i in 0..3 {
            for (ours, theirs) in [(w[i], v[1 + i]), (f[i], v[4 + i])] {
                worst = worst.max((ours - theirs).abs() / theirs.abs().max(1.0));
            }
        }
        rows += 1;
    }
    assert_eq!(rows, 50);
    worst
}

#[test]
fn ferraris_through_the_command_line_reproduces_imucal() {
    let (Some(csv), Some(list), Some(expected)) = (
        shared_file("imucal-ferraris/example_ferraris_session.csv"),
        shared_file("imucal-ferraris/example_ferraris_session_list.json"),
        shared_file("imucal-ferraris/ferraris_example.csv"),
    ) else {
        return;
    };
    let d = dir("ferraris");
    let (c, l) = (csv.to_str().unwrap(), list.to_str().unwrap());
    let base = ferraris(c, l, "102.4");
    let doc = crate::sins_json(&[&base[..], &["--json"]].concat());
    assert_eq!(doc["schema"], "sins.imu-calibration/1", "{doc}");
    assert_eq!(doc["method"], "ferraris");
    assert_eq!(doc["static_intervals"].as_array().unwrap().len(), 6);
    assert!(doc["accel"]["bias_sigma_m_s2"][0].as_f64().unwrap() > 0.0);
    // -o writes the same document.
    let cal = d.join("cal.json");
    let out = crate::sins_output(&[&base[..], &["-o", cal.to_str().unwrap()]].concat());
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(read_json(&cal), doc);
    // Applied to the session: imucal's calibrated rows.
    let log = d.join("calibrated.mcap");
    let out = crate::sins_output(&apply(&cal, c, &log));
    assert!(out.status.success(), "{}", stderr(&out));
    let w = worst_against_imucal(&log, &expected);
    assert!(w < 1e-12, "{w:e}");
    // The same through imucal's format.
    let ical = d.join("imucal.json");
    let out = crate::sins_output(
        &[
            &base[..],
            &["--format", "imucal", "-o", ical.to_str().unwrap()],
        ]
        .concat(),
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let i = read_json(&ical);
    assert_eq!(i["cal_type"], "Ferraris");
    assert_eq!(i["from_gyr_unit"], "deg/s");
    let log2 = d.join("calibrated-imucal.mcap");
    let out = crate::sins_output(&apply(&ical, c, &log2));
    assert!(out.status.success(), "{}", stderr(&out));
    let w = worst_against_imucal(&log2, &expected);
    assert!(w < 1e-12, "{w:e}");
    // The corrected log carries the calibration it was made with.
    let info = sins_log::info(&log).unwrap();
    assert!(
        info.attachments
            .iter()
            .any(|a| a.name.contains("imu_calibration")),
        "{:?}",
        info.attachments
    );
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn the_pose_estimator_through_the_command_line() {
    let Some(csv) = shared_file("imucal-ferraris/example_ferraris_session.csv") else {
        return;
    };
    let c = csv.to_str().unwrap();
    let doc = crate::sins_json(&[
        "calibrate",
        c,
        "--method",
        "poses",
        "--rate-hz",
        "102.4",
        "--latitude-deg",
        "49.6",
        "--json",
    ]);
    assert_eq!(doc["method"], "poses", "{doc}");
    assert!(doc["static_intervals"].as_array().unwrap().len() >= 6);
    assert!(doc["quality"]["gravity_transfer_rms_deg"].as_f64().unwrap() < 2.0);
    assert!((doc["site"]["latitude_rad"].as_f64().unwrap() - 49.6 * DEG).abs() < 1e-12);
    assert!(doc["covariance"]["matrix"].as_array().unwrap().len() == 33);
}

#[test]
fn without_a_site_each_method_has_its_one_default_gravity() {
    let (Some(csv), Some(list)) = (
        shared_file("imucal-ferraris/example_ferraris_session.csv"),
        shared_file("imucal-ferraris/example_ferraris_session_list.json"),
    ) else {
        return;
    };
    let (c, l) = (csv.to_str().unwrap(), list.to_str().unwrap());
    let g = |args: &[&str]| {
        let doc = crate::sins_json(args);
        doc["site"]["gravity_m_s2"].as_f64().unwrap()
    };
    // The pose estimator: standard gravity, as sins_py.calibrate_poses and PoseConfig.
    let poses = g(&[
        "calibrate",
        c,
        "--method",
        "poses",
        "--rate-hz",
        "102.4",
        "--json",
    ]);
    assert_eq!(poses, sins_core::poses::DEFAULT_GRAVITY_M_S2);
    assert_eq!(poses, 9.80665);
    // Ferraris: imucal's, as sins_py.ferraris and FerrarisConfig.
    let imucal = g(&[&ferraris(c, l, "102.4")[..], &["--json"]].concat());
    assert_eq!(imucal, sins_core::ferraris::IMUCAL_GRAVITY_M_S2);
    assert_eq!(
        sins_core::poses::PoseConfig::default().gravity_m_s2,
        sins_core::poses::DEFAULT_GRAVITY_M_S2
    );
}

#[test]
fn bad_input_is_named() {
    let (Some(csv), Some(list)) = (
        shared_file("imucal-ferraris/example_ferraris_session.csv"),
        shared_file("imucal-ferraris/example_ferraris_session_list.json"),
    ) else {
        return;
    };
    let d = dir("bad");
    let (c, l) = (csv.to_str().unwrap(), list.to_str().unwrap());
    let fails = |args: &[&str], needle: &str| {
        let out = crate::sins_output(args);
        assert!(!out.status.success(), "{args:?} succeeded");
        let e = stderr(&out);
        assert!(e.contains(needle), "{args:?}: {e}");
    };
    // Ferraris without its section list; a list without z_rot.
    fails(
        &["calibrate", c, "--method", "ferraris", "--rate-hz", "102.4"],
        "--sections",
    );
    let short = d.join("short.json");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&list).unwrap()).unwrap();
    let mut o = v.as_object().unwrap().clone();
    o.remove("z_rot");
    std::fs::write(&short, serde_json::Value::Object(o).to_string()).unwrap();
    fails(
        &ferraris(c, short.to_str().unwrap(), "102.4"),
        "no \"z_rot\"",
    );
    // Twice the rate (imucal issue 25): each rotation integrates to half a turn.
    fails(&ferraris(c, l, "204.8"), "a wrong sample rate");
    // The input as the output.
    fails(&[&ferraris(c, l, "102.4")[..], &["-o", l]].concat(), "");
    assert!(std::fs::read_to_string(&list).unwrap().contains("x_p"));
    // Without --method a hand session gets the methods that fit.
    fails(&["calibrate", c], "--method poses");
    // sins apply with a document of another schema, and a singular matrix.
    let cal = d.join("cal.json");
    let doc = crate::sins_json(&[&ferraris(c, l, "102.4")[..], &["--json"]].concat());
    let mut other = doc.clone();
    other["schema"] = "sins.calibration/1".into();
    std::fs::write(&cal, other.to_string()).unwrap();
    let out_log = d.join("o.mcap");
    fails(&apply(&cal, c, &out_log), "sins.calibration/1");
    let mut singular = doc;
    singular["accel"]["matrix"][1] = serde_json::json!([0.0, 0.0, 0.0]);
    std::fs::write(&cal, singular.to_string()).unwrap();
    fails(&apply(&cal, c, &out_log), "singular");
    assert!(!out_log.exists());
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn poses_on_a_simulated_hand_session_beside_its_truth() {
    use sins_rig::hand::{simulate, HandConfig};
    use sins_rig::imu::ImuErrors;
    let d = dir("poses-sim");
    // A consumer MEMS unit with g-sensitivity: --imu consumer gives the fit its noise and
    // turns the g-sensitivity on (without it in the model the fit with the Earth rate does not
    // converge on this session).
    let cfg = HandConfig::default();
    let s = simulate(&cfg, &ImuErrors::consumer_mems(), 11, 0).unwrap();
    let log = d.join("hand.mcap");
    let mut w = sins_log::SessionWriter::create(&log).unwrap();
    for x in &s.samples {
        w.write_sample(x).unwrap();
    }
    w.finish().unwrap();
    let (l, cal) = (log.to_str().unwrap(), d.join("cal.json"));
    let lat = format!("{}", cfg.site.latitude_rad / DEG);
    let h = format!("{}", cfg.site.height_m);
    let out = crate::sins_output(&[
        "calibrate",
        l,
        "--method",
        "poses",
        "--imu",
        "consumer",
        "--latitude-deg",
        &lat,
        "--height-m",
        &h,
        "-o",
        cal.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let doc = read_json(&cal);
    assert_eq!(doc["method"], "poses");
    assert_eq!(
        doc["static_intervals"].as_array().unwrap().len(),
        s.static_ranges.len(),
        "every pose found"
    );
    // Every accelerometer bias within 5 σ of the truth, and the σ well below the prior.
    let truth = s.truth_correction();
    for i in 0..3 {
        let est = doc["accel"]["bias_m_s2"][i].as_f64().unwrap();
        let sig = doc["accel"]["bias_sigma_m_s2"][i].as_f64().unwrap();
        let t = truth.accel.bias_m_s2[i];
        assert!(
            (est - t).abs() < 5.0 * sig,
            "axis {i}: {est} vs {t} (σ {sig})"
        );
        assert!(sig < 0.05, "{sig}");
        let est = doc["gyro"]["bias_rad_s"][i].as_f64().unwrap();
        let sig = doc["gyro"]["bias_sigma_rad_s"][i].as_f64().unwrap();
        let t = truth.gyro.bias_rad_s[i];
        assert!(
            (est - t).abs() < 5.0 * sig,
            "gyro axis {i}: {est} vs {t} (σ {sig})"
        );
    }
    // Applied to the session, the static poses read g.
    let fixed = d.join("fixed.mcap");
    let out = crate::sins_output(&[
        "apply",
        cal.to_str().unwrap(),
        l,
        "-o",
        fixed.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let corrected = sins_log::read_imu(&fixed, None).unwrap();
    for &(a, b) in &s.static_ranges {
        let (dv, dt) = corrected[a..b]
            .iter()
            .fold((nalgebra::Vector3::zeros(), 0.0), |(v, t), x| {
                (v + x.dv_m_s, t + x.dt_s)
            });
        let resid = (dv / dt).norm() - cfg.site.gravity_m_s2;
        assert!(resid.abs() < 0.01, "{resid}");
    }
    std::fs::remove_dir_all(&d).ok();
}
