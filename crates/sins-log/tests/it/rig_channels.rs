//! The table state and the truth come back from a log exactly as they were written, for
//! every compression; a log without them says which channel it lacks.

use std::io::Cursor;

use nalgebra::Vector3;
use sins_core::attitude::{Attitude, Euler};
use sins_core::frame::LocalFrame;
use sins_core::sample::ImuSample;
use sins_log::{
    read_table_from, read_truth_from, Compression, LogError, SessionWriter, TableRecord,
    TruthRecord, WriterOptions,
};

fn records(k: usize) -> (ImuSample, TableRecord, TruthRecord) {
    let t_s = (k + 1) as f64 * 0.01;
    let a = Vector3::new(0.1 * t_s, -0.2, 0.3 * t_s);
    let table = TableRecord {
        t_s,
        angle_commanded_rad: a,
        angle_measured_rad: a * (1.0 + 1e-6),
        step_index: k / 7,
        series: (k / 50) as u8,
        moving: k % 7 < 2,
    };
    let truth = TruthRecord {
        t_s,
        attitude: Attitude::from_euler(
            LocalFrame::Ned,
            Euler::new(0.3 + 1e-3 * t_s, -0.01, 0.02 * t_s),
        ),
        rate_s: Vector3::new(1e-5, -2e-5, 7.29e-5 * t_s),
        specific_force_s: Vector3::new(0.01, -0.02, 9.81),
        gyro_bias_rad_s: Vector3::new(4.8e-8, -4.8e-8, 1e-9 * t_s),
        accel_bias_m_s2: Vector3::new(1e-4, 2e-4, -3e-4),
        table_angle_commanded_rad: a,
        table_angle_actual_rad: a * (1.0 - 1e-6),
        step_index: k / 7,
        series: (k / 50) as u8,
        moving: k % 7 < 2,
    };
    let sample = ImuSample {
        t_s,
        dt_s: 0.01,
        dtheta_rad: truth.rate_s * 0.01,
        dv_m_s: truth.specific_force_s * 0.01,
    };
    (sample, table, truth)
}

fn log(compression: Compression, with_truth: bool) -> Vec<u8> {
    let opts = WriterOptions {
        compression,
        chunk_size: 4096,
    };
    let mut w = SessionWriter::new(Cursor::new(Vec::new()), &opts).unwrap();
    for k in 0..150 {
        let (s, table, truth) = records(k);
        w.write_sample(&s).unwrap();
        w.write_table_state(&table).unwrap();
        if with_truth {
            w.write_truth(&truth).unwrap();
        }
    }
    w.finish().unwrap().into_inner()
}

#[test]
fn table_and_truth_round_trip() {
    for c in [Compression::Zstd, Compression::Lz4, Compression::None] {
        let bytes = log(c, true);
        let len = bytes.len() as u64;
        let table = read_table_from(&mut Cursor::new(&bytes), len).unwrap();
        let truth = read_truth_from(&mut Cursor::new(&bytes), len).unwrap();
        assert_eq!(table.len(), 150);
        assert_eq!(truth.len(), 150);
        for k in 0..150 {
            let (_, t, tr) = records(k);
            assert_eq!(table[k], t, "{c:?} table {k}");
            // The DCM is stored as its nine elements: bit for bit.
            assert_eq!(
                truth[k].attitude.dcm(),
                tr.attitude.dcm(),
                "{c:?} truth {k}"
            );
            assert_eq!(truth[k].attitude.frame(), LocalFrame::Ned);
            assert_eq!(
                (
                    truth[k].rate_s,
                    truth[k].gyro_bias_rad_s,
                    truth[k].step_index
                ),
                (tr.rate_s, tr.gyro_bias_rad_s, tr.step_index)
            );
        }
    }
}

#[test]
fn a_missing_channel_is_named() {
    let bytes = log(Compression::Zstd, false);
    let len = bytes.len() as u64;
    assert_eq!(
        read_table_from(&mut Cursor::new(&bytes), len)
            .unwrap()
            .len(),
        150
    );
    match read_truth_from(&mut Cursor::new(&bytes), len) {
        Err(LogError::NoChannel { topic, found, .. }) => {
            assert_eq!(topic, "/sim/truth");
            assert!(found.iter().any(|t| t == "/rig/table"), "{found:?}");
        }
        other => panic!("{other:?}"),
    }
}
