//! `sins info` and `sins convert` on text recordings (issue 30): the format is read from the
//! content, a CSV goes through the same options as `sins calibrate` (`--rate-hz`, `--columns`,
//! units), and an MCAP given to `convert` is refused with a message, not mistaken for PSINS.

use crate::{sins_json, sins_output};

fn temp_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("sins-text-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn info_summarises_a_psins_record() {
    let Some(p) = sins_testkit::data::lasergyro_file() else {
        return;
    };
    let v = sins_json(&["info", p.to_str().unwrap(), "--json"]);
    assert_eq!(v["format"], "PSINS text");
    assert_eq!(v["sensor_axes"], "rfu");
    assert_eq!(v["imu"]["samples"], 184_718);
    assert!((v["imu"]["rate_hz"].as_f64().unwrap() - 100.0).abs() < 1e-6);
    let lat = v["site"]["latitude_rad"].as_f64().unwrap();
    assert!((lat.to_degrees() - 34.246048).abs() < 1e-9, "{lat}");
    let text = sins_output(&["info", p.to_str().unwrap()]);
    assert!(text.status.success());
    assert!(String::from_utf8_lossy(&text.stdout).contains("184718 samples"));
}

#[test]
fn a_csv_converts_with_its_options_and_info_agrees() {
    let d = temp_dir("csv");
    let csv = d.join("rec.csv");
    let mut text = String::from("acc_x,acc_y,acc_z,gyr_x,gyr_y,gyr_z\n");
    for k in 0..250 {
        text.push_str(&format!("0.01,-0.02,9.81,{},0.5,-0.25\n", k % 3));
    }
    std::fs::write(&csv, &text).unwrap();
    let (c, m) = (csv.to_str().unwrap(), d.join("rec.mcap"));
    // Without a time column the rate must be given.
    let out = sins_output(&["convert", c, "-o", m.to_str().unwrap(), "-q"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("sample rate"));
    assert!(!m.exists(), "nothing is written on an error");
    let out = sins_output(&[
        "convert",
        c,
        "-o",
        m.to_str().unwrap(),
        "-q",
        "--rate-hz",
        "50",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let from_csv = sins_json(&["info", c, "--rate-hz", "50", "--json", "--samples"]);
    let from_mcap = sins_json(&["info", m.to_str().unwrap(), "--json", "--samples"]);
    assert_eq!(from_csv["format"], "CSV");
    assert_eq!(from_csv["imu"]["samples"], 250);
    assert_eq!(from_mcap["imu"]["samples"], 250);
    // The converted log holds the CSV's samples exactly (deg/s by default: 1 deg/s · 20 ms).
    assert_eq!(from_csv["imu"]["data"], from_mcap["imu"]["data"]);
    let dtheta = from_mcap["imu"]["data"][1]["dtheta_rad"][0]
        .as_f64()
        .unwrap();
    assert!(
        (dtheta - 1f64.to_radians() / 50.0).abs() < 1e-15,
        "{dtheta}"
    );
    // An MCAP needs no conversion: refused, naming the format.
    let again = d.join("again.mcap");
    let out = sins_output(&[
        "convert",
        m.to_str().unwrap(),
        "-o",
        again.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("is MCAP already"));
    std::fs::remove_dir_all(&d).ok();
}
