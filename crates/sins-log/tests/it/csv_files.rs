//! Issue 26 item 5: the CSV reader on imucal's real sessions as they are, and bad rows,
//! stamps going backwards and bad options as typed errors naming the line or the option.

use std::path::PathBuf;

use sins_core::units::{DEG, G0};
use sins_log::csv::{parse_csv, read_csv, AccelUnit, CsvOptions, GyroUnit};
use sins_log::LogError;

/// A file of the shared `imucal-ferraris` data (`$SINS_DATA_DIR`, default `../shared/data`);
/// `None` (noted) when it is missing, a failure under `CI=true`.
fn imucal(name: &str) -> Option<PathBuf> {
    sins_testkit::data::shared_file(&format!("imucal-ferraris/{name}"))
}

#[test]
fn imucal_continuous_session_with_the_defaults() {
    let Some(p) = imucal("example_ferraris_session.csv") else {
        return;
    };
    let opts = CsvOptions {
        rate_hz: Some(102.4),
        ..CsvOptions::default()
    };
    let s = read_csv(&p, &opts).unwrap();
    // README: 10 376 rows at 102.4 Hz.
    assert_eq!(s.len(), 10_376);
    let dt = 1.0 / 102.4;
    assert!((s[0].dt_s - dt).abs() < 1e-15);
    assert!((s[10_375].t_s - 10_376.0 * dt).abs() < 1e-9);
    // Row 0: gyr_x = -0.6103515625 deg/s, acc_x = 10.332114257812501 m/s².
    assert!((s[0].dtheta_rad.x - (-0.6103515625 * DEG * dt)).abs() < 1e-18);
    assert!((s[0].dv_m_s.x - 10.332114257812501 * dt).abs() < 1e-15);
    assert!((s[0].dv_m_s.y - (-0.5795947265625 * dt)).abs() < 1e-15);
    // The first static face (x_p, rows 540..1271 of its section list): |f| near g (within
    // the uncalibrated unit's scale error: 10.34 m/s² here), at rest.
    let face = &s[540..1271];
    let f = face
        .iter()
        .map(|x| x.specific_force_m_s2())
        .sum::<nalgebra::Vector3<f64>>()
        / face.len() as f64;
    assert!((f.norm() - 9.81).abs() < 0.8, "{f}");
    assert!(f.x > 9.0, "x up on face x_p: {f}");
    let w = face
        .iter()
        .map(|x| x.rate_rad_s().norm())
        .fold(0.0, f64::max);
    assert!(w < 5.0 * DEG, "{w}");
    // The z rotation (rows 9205..9512): about a full turn about z, integrated.
    let turn: f64 = s[9205..9512].iter().map(|x| x.dtheta_rad.z).sum();
    assert!(
        (turn.abs() - 360.0 * DEG).abs() < 40.0 * DEG,
        "{}",
        turn / DEG
    );
}

#[test]
fn imucal_raw_counts_session() {
    let Some(p) = imucal("annotated_session.csv") else {
        return;
    };
    let opts = CsvOptions {
        rate_hz: Some(204.8),
        accel_unit: "counts:208.9:0".parse().unwrap(),
        gyro_unit: "counts:938.7".parse().unwrap(),
        ..CsvOptions::default()
    };
    // The file has a text column (`part`) that is not read.
    let s = read_csv(&p, &opts).unwrap();
    let text = std::fs::read_to_string(&p).unwrap();
    assert_eq!(s.len(), text.lines().count() - 1);
    // Row 1: x_a,1028,-2052.0,-28.0,-73.0,1.0,0.0,-5.0
    let dt = 1.0 / 204.8;
    assert!((s[0].dv_m_s.x - (-2052.0 / 208.9) * dt).abs() < 1e-15);
    assert!((s[0].dtheta_rad.z - (-5.0 / 938.7) * dt).abs() < 1e-18);
}

const TEXT: &str = "time,ax,ay,az,gx,gy,gz,note\n\
                    0.010,0,0,1,0,0,90,a\n\
                    0.020,0,0,1,0,0,90,b\n\
                    0.031,0,0,1,0,0,90,c\n";

fn timed() -> CsvOptions {
    CsvOptions {
        columns: "time,ax,ay,az,gx,gy,gz".parse().unwrap(),
        accel_unit: AccelUnit::G,
        gyro_unit: GyroUnit::DegPerS,
        ..CsvOptions::default()
    }
}

#[test]
fn a_time_column_gives_the_intervals() {
    let s = parse_csv(TEXT.as_bytes(), &timed()).unwrap();
    assert_eq!(s.len(), 3);
    // The first row takes the second's interval.
    assert!((s[0].dt_s - 0.01).abs() < 1e-15);
    assert!((s[2].dt_s - 0.011).abs() < 1e-12);
    assert!((s[2].t_s - 0.031).abs() < 1e-15);
    assert!((s[2].dv_m_s.z - G0 * 0.011).abs() < 1e-12);
    assert!((s[1].rate_rad_s().z - 90.0 * DEG).abs() < 1e-12);
    // Increments: taken as they are (deg → rad, g → g·s).
    let inc = CsvOptions {
        increments: true,
        ..timed()
    };
    // (0.9° and 0.01 g per sample: 90° in 10 ms is beyond any gyro and refused on reading.)
    let small = TEXT.replace(",0,0,1,0,0,90,", ",0,0,0.01,0,0,0.9,");
    let s = parse_csv(small.as_bytes(), &inc).unwrap();
    assert!((s[2].dtheta_rad.z - 0.9 * DEG).abs() < 1e-15);
    assert!((s[0].dv_m_s.z - 0.01 * G0).abs() < 1e-15);
    match parse_csv(TEXT.as_bytes(), &inc) {
        Err(sins_log::LogError::BadLine { reason, .. }) => {
            assert!(reason.contains("sample 0 is implausible"), "{reason}")
        }
        other => panic!("{other:?}"),
    }
    // A byte-order mark and quoted headers.
    let q = format!("\u{feff}{}", TEXT.replace("time,ax", "\"time\", \"ax\""));
    assert_eq!(
        parse_csv(q.as_bytes(), &timed()).unwrap(),
        parse_csv(TEXT.as_bytes(), &timed()).unwrap()
    );
}

#[test]
fn bad_rows_name_their_line() {
    let cases = [
        (
            TEXT.replace("0.020,0,0,1,0,0,90,b", "0.020,0,0,x,0,0,90,b"),
            3,
            "column \"az\"",
        ),
        (
            TEXT.replace("0.020,0,0,1,0,0,90,b", "0.020,0,0"),
            3,
            "no column",
        ),
        (
            TEXT.replace("0.020,0,0,1,0,0,90,b", "0.020,0,0,1,0,NaN,90,b"),
            3,
            "not finite",
        ),
        (
            TEXT.replace("0.031,0,0,1", "0.031,0,0,1e400"),
            4,
            "not finite",
        ),
        (
            TEXT.replace("0.031,0,0,1", "0.031,0,0,1.2.3"),
            4,
            "not a number",
        ),
        (
            TEXT.replace("0.020,0,0,1,0,0,90,b\n", "\n0.020,0,0,1,0,0,90,b\n"),
            3,
            "blank line",
        ),
    ];
    for (text, line, what) in cases {
        match parse_csv(text.as_bytes(), &timed()) {
            Err(e @ LogError::BadLine { .. }) => {
                assert!(
                    matches!(e, LogError::BadLine { line: l, .. } if l == line),
                    "{e}"
                );
                assert!(e.to_string().contains(what), "{e}");
            }
            other => panic!("{text:?}: {other:?}"),
        }
    }
    // Blank lines at the end are fine.
    assert_eq!(
        parse_csv(format!("{TEXT}\n\n").as_bytes(), &timed())
            .unwrap()
            .len(),
        3
    );
    // A 400-KB cell is not echoed.
    let long = TEXT.replace(
        "0.020,0,0,1",
        &format!("0.020,0,0,{}", "9".repeat(60_000) + "x"),
    );
    let msg = parse_csv(long.as_bytes(), &timed())
        .unwrap_err()
        .to_string();
    assert!(msg.len() < 300 && msg.contains("line 3"), "{msg}");
}

#[test]
fn stamps_going_backwards_or_repeated_are_typed_errors() {
    for (bad, t) in [("0.031", 0.015), ("0.031", 0.020)] {
        let text = TEXT.replace(bad, &t.to_string());
        match parse_csv(text.as_bytes(), &timed()) {
            Err(LogError::TimeBackwards {
                line: 4,
                previous_s,
                t_s,
            }) => {
                assert_eq!(previous_s, 0.02);
                assert_eq!(t_s, t);
            }
            other => panic!("{other:?}"),
        }
    }
    // Negative and enormous times: out of range, short message.
    let text = TEXT.replace("0.010", "-1").replace("0.020", "1e300");
    let e = parse_csv(text.as_bytes(), &timed()).unwrap_err();
    assert!(
        matches!(e, LogError::OutOfRange { line: Some(2), .. }),
        "{e:?}"
    );
}

#[test]
fn the_header_and_the_options_are_checked() {
    // A missing column: the message lists what the file has.
    let e = parse_csv(
        TEXT.as_bytes(),
        &CsvOptions {
            rate_hz: Some(100.0),
            ..CsvOptions::default()
        },
    )
    .unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, LogError::BadLine { line: 1, .. }));
    assert!(msg.contains("acc_x") && msg.contains("\"time\""), "{msg}");
    // No time column and no rate; both; a rate out of range.
    for (opts, what) in [
        (CsvOptions::default(), "give the sample rate"),
        (
            CsvOptions {
                rate_hz: Some(100.0),
                ..timed()
            },
            "not both",
        ),
        (
            CsvOptions {
                rate_hz: Some(1e300),
                ..CsvOptions::default()
            },
            "outside",
        ),
        (
            CsvOptions {
                rate_hz: Some(0.0),
                ..CsvOptions::default()
            },
            "outside",
        ),
    ] {
        match parse_csv(b"acc_x,acc_y,acc_z,gyr_x,gyr_y,gyr_z\n", &opts) {
            Err(
                e @ LogError::BadOption {
                    option: "rate [Hz]",
                    ..
                },
            ) => {
                assert!(e.to_string().contains(what), "{e}");
                assert!(e.to_string().len() < 200, "{e}");
            }
            other => panic!("{other:?}"),
        }
    }
    assert_eq!(
        parse_csv(
            b"",
            &CsvOptions {
                rate_hz: Some(1.0),
                ..CsvOptions::default()
            }
        ),
        Err(LogError::Empty)
    );
    // One timed row alone has no interval.
    let one = "time,ax,ay,az,gx,gy,gz\n0.01,0,0,1,0,0,0\n";
    assert!(matches!(
        parse_csv(one.as_bytes(), &timed()),
        Err(LogError::BadLine { line: 2, .. })
    ));
}
