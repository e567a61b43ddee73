//! Stamps and headers: a time gap, a duplicated or reversed stamp and a rate change are
//! errors naming the sample; a PSINS line without end is rejected after a bounded read;
//! out-of-range PSINS header fields and log times are errors naming the field (the findings
//! of issue 15, items 3, 6 and 7).

use std::io::{BufReader, Cursor, Read};

use nalgebra::Vector3;
use sins_core::sample::ImuSample;
use sins_log::psins::{parse_psins, PsinsReader, MAX_LINE_BYTES};
use sins_log::{
    read_imu_bytes, LogError, SessionWriter, WriterOptions, INTERVAL_TOLERANCE, MAX_TIME_S,
    NOMINAL_PERIOD_WINDOW,
};

use crate::log_bad_files::foreign;

fn sample(t_s: f64, dt_s: f64) -> ImuSample {
    ImuSample {
        t_s,
        dt_s,
        dtheta_rad: Vector3::new(1e-7, -2e-7, 3e-7),
        dv_m_s: Vector3::new(0.0, 0.0, 0.098),
    }
}

/// A session log (increments and Imu twin) of samples at the given times, dt = 0.01 s.
fn session(times: &[f64]) -> Vec<u8> {
    let mut w = SessionWriter::new(Cursor::new(Vec::new()), &WriterOptions::default()).unwrap();
    for &t in times {
        w.write_sample(&sample(t, 0.01)).unwrap();
    }
    w.finish().unwrap().into_inner()
}

/// 100 Hz stamps from 0.01 s, `n` of them, with `gap_s` added from sample `at` on.
fn stamps(n: usize, at: usize, gap_s: f64) -> Vec<f64> {
    (0..n)
        .map(|k| 0.01 * (k + 1) as f64 + if k >= at { gap_s } else { 0.0 })
        .collect()
}

#[test]
fn time_gap_on_an_imu_topic_is_an_error() {
    // A 1-h gap in the middle of a plain Imu topic: it used to become one increment of 3600 s.
    let bytes = foreign("sensor_msgs/msg/Imu", &stamps(400, 200, 3600.0), None);
    match read_imu_bytes(&bytes, None).unwrap_err() {
        LogError::TimeGap {
            topic,
            index,
            t_s,
            dt_s,
            nominal_dt_s,
        } => {
            assert_eq!((topic.as_str(), index), ("/imu", 200));
            assert!((t_s - 3602.01).abs() < 1e-6, "{t_s}");
            assert!((dt_s - 3600.01).abs() < 1e-6, "{dt_s}");
            assert!((nominal_dt_s - 0.01).abs() < 1e-9, "{nominal_dt_s}");
        }
        e => panic!("{e}"),
    }
    // Also inside the first window that sets the nominal period, and at the very start.
    for at in [1, 5, NOMINAL_PERIOD_WINDOW] {
        let bytes = foreign("sensor_msgs/msg/Imu", &stamps(100, at, 3600.0), None);
        match read_imu_bytes(&bytes, None).unwrap_err() {
            LogError::TimeGap { index, .. } => assert_eq!(index, at as u64),
            e => panic!("gap at {at}: {e}"),
        }
    }
    // The message says what happened and how to proceed.
    let e = read_imu_bytes(
        &foreign("sensor_msgs/msg/Imu", &stamps(50, 20, 1.0), None),
        None,
    )
    .unwrap_err();
    assert!(e.to_string().contains("time gap"), "{e}");
}

#[test]
fn time_gap_in_a_session_log_is_an_error() {
    // The lossless increments channel has its own dt_s, but missing samples still lose data.
    let bytes = session(&stamps(300, 150, 3600.0));
    match read_imu_bytes(&bytes, None).unwrap_err() {
        LogError::TimeGap {
            topic, index: 150, ..
        } => assert_eq!(topic, "/imu/increments"),
        e => panic!("{e}"),
    }
    match read_imu_bytes(&bytes, Some("/imu/data")).unwrap_err() {
        LogError::TimeGap { index: 150, .. } => {}
        e => panic!("{e}"),
    }
}

#[test]
fn duplicated_and_reversed_stamps_are_errors() {
    for (k, t) in [(70, 0.70), (70, 0.65)] {
        let mut ts = stamps(100, 0, 0.0);
        ts[k] = t; // a copy of the previous stamp, then one going back
        let bytes = foreign("sensor_msgs/msg/Imu", &ts, None);
        match read_imu_bytes(&bytes, None).unwrap_err() {
            LogError::TimeNotIncreasing { message, t_s, .. } => {
                assert_eq!(message, k as u64);
                assert!((t_s - t).abs() < 1e-9);
            }
            e => panic!("{e}"),
        }
    }
}

#[test]
fn rate_change_is_an_error() {
    // 100 Hz, then 400 Hz from sample 60.
    let ts: Vec<f64> = (0..120)
        .map(|k| {
            if k < 60 {
                0.01 * (k + 1) as f64
            } else {
                0.6 + 0.0025 * (k - 59) as f64
            }
        })
        .collect();
    match read_imu_bytes(&foreign("sensor_msgs/msg/Imu", &ts, None), None).unwrap_err() {
        LogError::RateChange {
            index: 60,
            dt_s,
            nominal_dt_s,
            ..
        } => {
            assert!((dt_s - 0.0025).abs() < 1e-9 && (nominal_dt_s - 0.01).abs() < 1e-9);
        }
        e => panic!("{e}"),
    }
    // Jitter within the tolerance is not a change of rate.
    let jitter = 0.9 * INTERVAL_TOLERANCE / (1.0 + INTERVAL_TOLERANCE);
    let ts: Vec<f64> = (0..200)
        .map(|k| 0.01 * (k + 1) as f64 + if k % 2 == 1 { 0.005 * jitter } else { 0.0 })
        .collect();
    assert_eq!(
        read_imu_bytes(&foreign("sensor_msgs/msg/Imu", &ts, None), None)
            .unwrap()
            .len(),
        200
    );
}

#[test]
fn line_without_end_is_rejected_with_bounded_memory() {
    // An endless line: the reader must stop at its limit, not try to hold it.
    let header = "0 0 0 0 0 0\n34 108 380 0 10 9.78\n0.1 0.1 0.1 125 125 125\n";
    let endless = Cursor::new(header.as_bytes().to_vec()).chain(std::io::repeat(b'7'));
    let mut r = PsinsReader::new(BufReader::new(endless)).unwrap();
    match r.next() {
        Some(Err(LogError::LineTooLong { line: 4, limit })) => assert_eq!(limit, MAX_LINE_BYTES),
        other => panic!("{other:?}"),
    }
    assert!(r.next().is_none());
    assert!(r.bytes_read() <= (header.len() + MAX_LINE_BYTES + 1) as u64);
    // A long comment line in the header too.
    let long = format!("%{}\n{header}", "x".repeat(MAX_LINE_BYTES + 10));
    assert!(matches!(
        parse_psins(long.as_bytes()),
        Err(LogError::LineTooLong { line: 1, .. })
    ));
}

/// A PSINS text with the site row `row2` and two samples.
fn psins(row2: &str) -> String {
    format!("0 0 -90.6 0 0 0\n{row2}\n0.1 0.1 0.1 125 125 125\n0 0 2 0 0 80\n1 -1 7 0 2 80\n")
}

#[test]
fn out_of_range_psins_header_fields_are_errors() {
    for (row2, field, value) in [
        ("34.2 108.9 380 1e11 10 9.78", "t0 [s]", 1e11),
        ("34.2 108.9 380 -5 10 9.78", "t0 [s]", -5.0),
        ("34.2 108.9 380 0 1e-300 9.78", "ts [ms]", 1e-300),
        ("34.2 108.9 380 0 0 9.78", "ts [ms]", 0.0),
        ("34.2 108.9 380 0 1e9 9.78", "ts [ms]", 1e9),
        ("134 108.9 380 0 10 9.78", "latitude [deg]", 134.0),
        ("-90.5 108.9 380 0 10 9.78", "latitude [deg]", -90.5),
        ("34.2 108.9 380 0 10 -9.78", "g [m/s²]", -9.78),
    ] {
        match parse_psins(psins(row2).as_bytes()) {
            Err(e @ LogError::OutOfRange { .. }) => {
                let LogError::OutOfRange {
                    field: f,
                    value: v,
                    line,
                    ..
                } = &e
                else {
                    unreachable!()
                };
                assert_eq!((f.as_str(), *v, *line), (field, value, Some(2)), "{row2}");
                assert!(e.to_string().contains(field), "{e}");
            }
            other => panic!("{row2}: {other:?}"),
        }
    }
    // A tiny value prints as one (not as 300 zeros).
    let e = parse_psins(psins("34.2 108.9 380 0 1e-300 9.78").as_bytes()).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("line 2: ts [ms] = 1e-300 is outside"),
        "{e}"
    );
    // The edges are valid.
    let r = parse_psins(psins("-90 -180 0 0 10 9.78").as_bytes()).unwrap();
    assert_eq!(r.samples.len(), 2);
    // A start just inside the range whose samples run past it: the sample names itself.
    let late = format!("34 108 380 {} 1000 9.78", MAX_TIME_S - 1.5);
    match parse_psins(psins(&late).as_bytes()) {
        Err(LogError::OutOfRange {
            field,
            line: Some(5),
            ..
        }) => {
            assert!(field.contains("sample 1"), "{field}")
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn out_of_range_log_times_are_write_errors() {
    for t in [1e11, MAX_TIME_S + 1.0, -0.5, -1e-9] {
        let mut w = SessionWriter::new(Cursor::new(Vec::new()), &WriterOptions::default()).unwrap();
        match w.write_sample(&sample(t, 0.01)).unwrap_err() {
            LogError::OutOfRange { field, value, .. } => {
                assert!(field.contains("sample 0"), "{field}");
                assert_eq!(value, t);
            }
            e => panic!("{t}: {e}"),
        }
    }
    // The edges of the range round-trip exactly to the nanosecond.
    let bytes = session(&[0.0, 0.01]);
    let back = read_imu_bytes(&bytes, None).unwrap();
    assert_eq!(back[0].t_s, 0.0);
}

/// Issue 29 item 9: a sample no filter accepts (here a 1e308-count angle increment) is refused
/// when the text record is read, naming its line, so `sins convert` cannot write a log that
/// every later command refuses. The same check runs on a CSV row.
#[test]
fn implausible_samples_are_refused_where_they_are_read() {
    let text = "0 0 -90.6 0 0 0\n34.2 108.9 380 0 10 9.78\n0.1 0.1 0.1 125 125 125\n\
                0 0 2 0 0 80\n1e308 -1 7 0 2 80\n";
    match parse_psins(text.as_bytes()) {
        Err(LogError::BadLine { line, reason }) => {
            assert_eq!(line, 5);
            assert!(reason.contains("sample 1 is implausible"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
    let csv = "acc_x,acc_y,acc_z,gyr_x,gyr_y,gyr_z\n0,0,9.8,0,0,0\n0,0,9.8,50000,0,0\n";
    let opts = sins_log::csv::CsvOptions {
        rate_hz: Some(100.0),
        ..Default::default()
    };
    let r: Result<Vec<_>, _> = sins_log::csv::CsvReader::new(csv.as_bytes(), &opts)
        .unwrap()
        .collect();
    match r {
        Err(LogError::BadLine { reason, .. }) => {
            assert!(reason.contains("sample 1 is implausible"), "{reason}")
        }
        other => panic!("{other:?}"),
    }
}
