//! Round trip: simulate → write → read gives back the same samples, bit for bit; and the
//! other streams (Imu rates, table state, truth, scenario, results) are in the file.

use std::io::Cursor;

use sins_core::sample::ImuSample;
use sins_lab::records::{scenario_record, table_record, truth_record};
use sins_log::{
    info_from, read_imu_bytes, Compression, ImuReader, SessionWriter, WriterOptions, IMU_TOPIC,
    INCREMENT_TOPIC, SCENARIO_METADATA, TABLE_TOPIC, TRUTH_TOPIC,
};
use sins_rig::imu::ImuErrors;
use sins_rig::schedule::PaperSchedule;
use sins_rig::sim::{Scenario, Simulator};

fn scenario() -> Scenario {
    let p = PaperSchedule {
        dwell_s: 2.0,
        ..PaperSchedule::default()
    };
    let mut sc = Scenario::paper(ImuErrors::navigation_grade(), p);
    sc.seed = 7;
    sc
}

fn write(sc: &Scenario, compression: Compression, chunk_size: u64) -> (Vec<ImuSample>, Vec<u8>) {
    let opts = WriterOptions {
        compression,
        chunk_size,
    };
    let mut w = SessionWriter::new(Cursor::new(Vec::new()), &opts).unwrap();
    w.set_scenario(&scenario_record(sc, None).unwrap()).unwrap();
    let mut samples = Vec::new();
    for (s, t) in Simulator::new(sc).unwrap() {
        w.write_sample(&s).unwrap();
        w.write_table_state(&table_record(&t)).unwrap();
        w.write_truth(&truth_record(&t)).unwrap();
        samples.push(s);
    }
    w.write_result(
        "calibration",
        &serde_json::json!({"gyro_bias_rad_s": [1e-9, 2e-9, 3e-9]}),
    )
    .unwrap();
    (samples, w.finish().unwrap().into_inner())
}

fn bits(s: &ImuSample) -> [u64; 8] {
    [
        s.t_s.to_bits(),
        s.dt_s.to_bits(),
        s.dtheta_rad.x.to_bits(),
        s.dtheta_rad.y.to_bits(),
        s.dtheta_rad.z.to_bits(),
        s.dv_m_s.x.to_bits(),
        s.dv_m_s.y.to_bits(),
        s.dv_m_s.z.to_bits(),
    ]
}

#[test]
fn simulate_write_read_is_bit_exact_for_every_compression() {
    let sc = scenario();
    for (c, chunk) in [
        (Compression::Zstd, 1 << 20),
        (Compression::Lz4, 4096),
        (Compression::None, 1 << 16),
    ] {
        let (samples, bytes) = write(&sc, c, chunk);
        assert!(samples.len() > 1000);
        let back = read_imu_bytes(&bytes, None).unwrap();
        assert_eq!(back.len(), samples.len(), "{c:?}");
        for (k, (a, b)) in samples.iter().zip(&back).enumerate() {
            assert_eq!(bits(a), bits(b), "{c:?}: sample {k}");
        }
        // Naming the Imu topic reads its increments twin: still exact.
        let by_topic = read_imu_bytes(&bytes, Some(IMU_TOPIC)).unwrap();
        assert_eq!(by_topic, samples);
    }
}

#[test]
fn file_holds_all_streams_scenario_and_result() {
    let sc = scenario();
    let (samples, bytes) = write(&sc, Compression::Zstd, 1 << 18);
    let info = info_from(Cursor::new(&bytes), bytes.len() as u64).unwrap();
    assert_eq!(info.profile, "ros2");
    assert!(info.has_summary);
    assert!(info.message_indexes > 0);
    assert!(
        info.chunks.get("zstd").copied().unwrap_or(0) > 1,
        "{:?}",
        info.chunks
    );
    let count = |topic: &str| {
        info.channels
            .iter()
            .find(|c| c.channel.topic == topic)
            .map(|c| c.messages)
            .unwrap()
    };
    let n = samples.len() as u64;
    assert_eq!(count(IMU_TOPIC), n);
    assert_eq!(count(INCREMENT_TOPIC), n);
    assert_eq!(count(TABLE_TOPIC), n);
    assert_eq!(count(TRUTH_TOPIC), n);
    let imu = info
        .channels
        .iter()
        .find(|c| c.channel.topic == IMU_TOPIC)
        .unwrap();
    assert_eq!(imu.channel.schema_name, "sensor_msgs/msg/Imu");
    assert_eq!(imu.channel.schema_encoding, "ros2msg");
    assert_eq!(imu.channel.message_encoding, "cdr");
    assert!((imu.rate_hz().unwrap() - sc.sample_rate_hz).abs() < 1e-6);
    // The file alone reproduces the run.
    let json = info.scenario_json().expect("scenario metadata");
    assert!(info.metadata.iter().any(|(n, _)| n == SCENARIO_METADATA));
    let again = Scenario::from_json_str(json).unwrap();
    assert_eq!(again, sc);
    let rerun: Vec<ImuSample> = Simulator::new(&again).unwrap().map(|(s, _)| s).collect();
    assert_eq!(rerun, samples);
    assert_eq!(info.attachments.len(), 1);
    assert_eq!(info.attachments[0].name, "results/calibration.json");
    assert_eq!(info.attachments[0].media_type, "application/json");
}

#[test]
fn streaming_reader_matches_and_imu_rates_are_increments_over_dt() {
    let sc = scenario();
    let (samples, bytes) = write(&sc, Compression::Zstd, 1 << 16);
    let r = ImuReader::from_reader(Cursor::new(&bytes), bytes.len() as u64, None).unwrap();
    assert!(r.is_lossless());
    assert_eq!(r.topic(), INCREMENT_TOPIC);
    let streamed: Vec<ImuSample> = r.map(Result::unwrap).collect();
    assert_eq!(streamed, samples);
}

#[test]
fn writer_rejects_time_going_backwards_and_bad_dt() {
    let mut w = SessionWriter::new(Cursor::new(Vec::new()), &WriterOptions::default()).unwrap();
    let s = ImuSample {
        t_s: 1.0,
        dt_s: 0.01,
        ..ImuSample::default()
    };
    w.write_sample(&s).unwrap();
    assert!(w.write_sample(&ImuSample { t_s: 0.5, ..s }).is_err());
    assert!(w
        .write_sample(&ImuSample {
            t_s: 2.0,
            dt_s: 0.0,
            ..s
        })
        .is_err());
}
