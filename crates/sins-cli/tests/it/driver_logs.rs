//! Logs as drivers write them (issue 30 item 1) and spans in bounded memory (issue 29 item
//! 11), through the built `sins` binary.
//!
//! A driver writes `sensor_msgs/msg/Imu` only, stamped by the host (the stamps jitter about
//! the sample period), drops a sample now and then — here during a turn — and repeats a
//! message. `sins calibrate`, `sins align` and `sins info` read such a log leniently: the
//! gap in the turn is bridged with the angle it leaves unmeasured, the duplicate dropped, both
//! reported; the calibration stays within a fraction of its σ of the flawless log's; a gap
//! that leaves more of a turn unmeasured than the limit is an error naming the gap and the
//! turn, and `--max-turn-gap-deg` raises the limit.
//!
//! `sins align --end` and `sins calibrate --end` on a record far longer than the span read
//! only the span: their peak resident memory stays under the cap `sins convert` and `sins
//! info` keep, where holding the record would take several times it.

use std::collections::BTreeMap;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::process::Command;

use sins_lab::records::scenario_record;
use sins_log::msgs::{self, Header, ImuMsg, QuaternionMsg, Time, Vector3Msg};
use sins_rig::imu::ImuErrors;
use sins_rig::schedule::PaperSchedule;
use sins_rig::sim::{Scenario, Simulator};

use crate::gaps_streaming_info::run_measured;
use crate::{attitude_moved_sigma, sins_json, sins_output};

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sins-driver-logs-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// What a driver did to the stream.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Flaws {
    /// Samples dropped: this many from the 50th sample of the first turn.
    pub(crate) drop_in_turn: usize,
    /// The message of this sample written twice.
    pub(crate) duplicate: Option<usize>,
    /// Host stamps jitter uniformly by up to ± this fraction of the period about the true times.
    pub(crate) jitter: f64,
    /// The scenario's seed; the jitter's generator is seeded by it too.
    pub(crate) seed: u64,
    /// The host clock's rate against the true one: stamps are the true times × this, the rates
    /// the increments over the intervals so stamped (the increments themselves unchanged).
    pub(crate) clock_scale: f64,
}

impl Default for Flaws {
    /// No dropped or repeated message, stamps jittering by ±2 % of the period, seed 301, a
    /// true clock.
    fn default() -> Self {
        Flaws {
            drop_in_turn: 0,
            duplicate: None,
            jitter: 0.02,
            seed: 301,
            clock_scale: 1.0,
        }
    }
}

fn v3(v: nalgebra::Vector3<f64>) -> Vector3Msg {
    Vector3Msg {
        x: v.x,
        y: v.y,
        z: v.z,
    }
}

/// A simulated paper session (navigation-grade IMU, 20 s dwells, seed `flaws.seed`) as a
/// driver logs it: `Imu` messages only (rates = increments over the true interval), host
/// stamps jittering by up to ±`flaws.jitter` of the period about the true times, with the
/// dropped and repeated messages of `flaws`; the scenario stored as the project's metadata,
/// no table state.
/// `sins calibrate LOG --json -q --model MODEL`: the report.
pub(crate) fn calibrate_json(log: &Path, model: &str) -> serde_json::Value {
    sins_json(&[
        "calibrate",
        log.to_str().unwrap(),
        "--json",
        "-q",
        "--model",
        model,
    ])
}

pub(crate) fn driver_log(path: &Path, flaws: &Flaws) {
    let mut sc = Scenario::paper(
        ImuErrors::navigation_grade(),
        PaperSchedule {
            dwell_s: 20.0,
            ..PaperSchedule::default()
        },
    );
    sc.seed = flaws.seed;
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .create(BufWriter::new(std::fs::File::create(path).unwrap()))
        .unwrap();
    let schema = w
        .add_schema(
            "sensor_msgs/msg/Imu",
            "ros2msg",
            msgs::imu_msgdef().as_bytes(),
        )
        .unwrap();
    let ch = w
        .add_channel(schema, "/imu/data_raw", "cdr", &BTreeMap::new())
        .unwrap();
    let meta = scenario_record(&sc, None).unwrap();
    w.write_metadata(&mcap::records::Metadata {
        name: sins_log::SCENARIO_METADATA.into(),
        metadata: BTreeMap::from([("scenario".to_string(), meta.json)]),
    })
    .unwrap();
    let mut lcg = 0x2545_f491_4f6c_dd1du64 ^ flaws.seed.wrapping_mul(0x9e37_79b9_7f4a_7c15);
    let mut first_moving = None;
    let mut seq = 0u32;
    for (k, (s, t)) in Simulator::new(&sc).unwrap().enumerate() {
        if t.moving && first_moving.is_none() {
            first_moving = Some(k);
        }
        if first_moving.is_some_and(|f| (f + 50..f + 50 + flaws.drop_in_turn).contains(&k)) {
            continue;
        }
        lcg = lcg
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        let u = (lcg >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
        let dt_s = s.dt_s * flaws.clock_scale;
        let stamp = s.t_s * flaws.clock_scale + 2.0 * flaws.jitter * u * dt_s;
        let msg = ImuMsg {
            header: Header {
                stamp: Time::from_secs(stamp),
                frame_id: "imu_link".into(),
            },
            orientation: QuaternionMsg {
                x: 0.0,
                y: 0.0,
                z: 0.0,
                w: 1.0,
            },
            orientation_covariance: [-1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            angular_velocity: v3(s.dtheta_rad / dt_s),
            angular_velocity_covariance: [0.0; 9],
            linear_acceleration: v3(s.dv_m_s / dt_s),
            linear_acceleration_covariance: [0.0; 9],
        };
        let data = msgs::encode(&msg).unwrap();
        let copies = if flaws.duplicate == Some(k) { 2 } else { 1 };
        for _ in 0..copies {
            let ns = Time::from_secs(stamp).as_nanos();
            let header = mcap::records::MessageHeader {
                channel_id: ch,
                sequence: seq,
                log_time: ns,
                publish_time: ns,
            };
            seq += 1;
            w.write_to_known_channel(&header, &data).unwrap();
        }
    }
    w.finish().unwrap();
}

fn warnings(v: &serde_json::Value) -> Vec<String> {
    v["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w.as_str().unwrap().to_string())
        .collect()
}

#[test]
fn a_driver_log_with_a_dropped_sample_in_a_turn_and_a_duplicate_calibrates() {
    let dir = temp_dir("flawed");
    let clean = dir.join("clean.mcap");
    let flawed = dir.join("flawed.mcap");
    driver_log(&clean, &Flaws::default());
    driver_log(
        &flawed,
        &Flaws {
            drop_in_turn: 1,
            duplicate: Some(500),
            ..Flaws::default()
        },
    );
    let cal = |p: &Path, extra: &[&str]| {
        let mut a = vec!["calibrate", p.to_str().unwrap(), "--json", "-q"];
        a.extend_from_slice(extra);
        sins_json(&a)
    };
    let a = cal(&clean, &[]);
    assert!(
        !warnings(&a)
            .iter()
            .any(|w| w.contains("time gap") || w.contains("duplicate")),
        "the jitter alone is no flaw: {:?}",
        warnings(&a)
    );
    let b = cal(&flawed, &[]);
    let w = warnings(&b);
    assert!(
        w.iter().any(|w| w.contains("time gap of 0.0")
            && w.contains("(1 sample missing)")
            && w.contains("during turn 1 of the record")
            && w.contains("deg of the turn is not measured")),
        "{w:?}"
    );
    assert!(
        w.iter()
            .any(|w| w.contains("repeats the previous one's stamp: dropped as a duplicate")),
        "{w:?}"
    );
    // Measured on 2026-12-23, before the rates' intervals were smoothed and with another
    // jitter draw: without jitter the dropped sample moved the heading by 0.09σ, with this
    // jitter by 0.34σ.
    for (i, z) in attitude_moved_sigma(&a, &b).into_iter().enumerate() {
        assert!(z < 0.5, "angle {i}: moved {z}σ");
    }

    // `sins info` reads it as leniently and says what it met.
    let i = sins_json(&["info", "--json", flawed.to_str().unwrap()]);
    assert_eq!(i["imu"]["time_gaps"], 1, "{}", i["imu"]);
    assert_eq!(i["imu"]["duplicates_dropped"], 1, "{}", i["imu"]);
    let out = sins_output(&["info", flawed.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success());
    assert!(
        text.contains("timing      1 time gap bridged, 1 duplicated message dropped")
            && text.contains("during a turn"),
        "{text}"
    );
    let i = sins_json(&["info", "--json", clean.to_str().unwrap()]);
    assert_eq!(i["imu"]["time_gaps"], 0);

    // `sins align` on the first dwell, which holds the duplicate.
    let al = sins_json(&["align", flawed.to_str().unwrap(), "--end", "15", "--json"]);
    assert!(
        warnings(&al).iter().any(|w| w.contains("duplicate")),
        "{:?}",
        warnings(&al)
    );
    let al0 = sins_json(&["align", clean.to_str().unwrap(), "--end", "15", "--json"]);
    assert!(
        !warnings(&al0)
            .iter()
            .any(|w| w.contains("duplicate") || w.contains("time gap")),
        "{:?}",
        warnings(&al0)
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_gap_leaving_too_much_of_a_turn_unmeasured_is_refused_naming_it() {
    let dir = temp_dir("long-turn-gap");
    let p = dir.join("stalled.mcap");
    // 20 samples (0.2 s) of a turn speeding up to 10 deg/s: 1.5 deg unmeasured, beyond the
    // default 0.5 deg.
    driver_log(
        &p,
        &Flaws {
            drop_in_turn: 20,
            ..Flaws::default()
        },
    );
    let out = sins_output(&["calibrate", p.to_str().unwrap(), "-q"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{err}");
    assert!(
        err.contains("stalled.mcap")
            && err.contains("(20 samples missing)")
            && err.contains("during turn 1 of the record")
            && err.contains("deg allowed (--max-turn-gap-deg)"),
        "{err}"
    );
    let b = sins_json(&[
        "calibrate",
        p.to_str().unwrap(),
        "--json",
        "-q",
        "--max-turn-gap-deg",
        "3",
    ]);
    assert!(
        warnings(&b)
            .iter()
            .any(|w| w.contains("20 samples missing") && w.contains("not measured")),
        "{:?}",
        warnings(&b)
    );
    let out = sins_output(&["calibrate", p.to_str().unwrap(), "--max-turn-gap-deg=-1"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("--max-turn-gap-deg"));
    // `sins info` and `sins align` stream: the same gap is refused there too, naming the flag
    // they share with `sins calibrate`, and the flag raises their limit as it does calibrate's.
    let refused = "deg allowed (--max-turn-gap-deg)";
    for cmd in [vec!["info"], vec!["align", "--end", "60"]] {
        let args = [&cmd[..1], &[p.to_str().unwrap()], &cmd[1..]].concat();
        let out = sins_output(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success() && err.contains(refused),
            "{args:?}: {err}"
        );
        let raised = [&args[..], &["--max-turn-gap-deg", "3"]].concat();
        let out = sins_output(&raised);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!err.contains(refused), "{raised:?}: {err}");
    }
    // (A span across a turn does not align, but no longer for the gap.)
    let i = sins_json(&[
        "info",
        p.to_str().unwrap(),
        "--json",
        "--max-turn-gap-deg",
        "3",
    ]);
    assert_eq!(i["imu"]["time_gaps"], 1, "{}", i["imu"]);
    std::fs::remove_dir_all(&dir).ok();
}

/// Peak RSS allowed to `sins align --end` and `sins calibrate --end` \[KiB\]: the cap of
/// `sins convert` and `sins info`, which stream whole files.
const SPAN_RSS_CAP_KIB: u64 = 64 << 10;

#[test]
fn align_and_calibrate_with_an_end_read_only_the_span() {
    let Some(real) = sins_testkit::data::lasergyro_file() else {
        return;
    };
    // The real record's rows repeated: a 3-million-sample record (about 9 hours at 100 Hz)
    // whose samples alone would take 190 MB held at once, three times the cap.
    let text = std::fs::read_to_string(&real).unwrap();
    let (head, rows): (Vec<&str>, Vec<&str>) = {
        let lines: Vec<&str> = text.lines().collect();
        let first_row = lines
            .iter()
            .position(|l| !l.trim_start().starts_with('%'))
            .unwrap();
        // The header's three numeric lines stay at the top (attitude, site, LSBs).
        let (h, r) = lines.split_at(first_row + 3);
        (h.to_vec(), r.to_vec())
    };
    let dir = temp_dir("memory");
    let big = dir.join("long.imu");
    let repeats = 3_000_000usize.div_ceil(rows.len());
    {
        let mut f = BufWriter::with_capacity(1 << 20, std::fs::File::create(&big).unwrap());
        for l in &head {
            writeln!(f, "{l}").unwrap();
        }
        let block = rows.join("\n") + "\n";
        for _ in 0..repeats {
            f.write_all(block.as_bytes()).unwrap();
        }
        f.flush().unwrap();
    }
    let samples = repeats * rows.len();
    assert!(
        samples as u64 * std::mem::size_of::<sins_core::sample::ImuSample>() as u64
            > 2 * (SPAN_RSS_CAP_KIB << 10),
        "the record would fit under the cap"
    );
    let mut align = Command::new(env!("CARGO_BIN_EXE_sins"));
    align.args(["align", "--end", "120", "--json"]).arg(&big);
    let (out, align_kib) = run_measured(align);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["samples"].as_u64().unwrap() > 1000, "{v}");
    let mut cal = Command::new(env!("CARGO_BIN_EXE_sins"));
    cal.args(["calibrate", "-q", "--end", "120"]).arg(&big);
    let (out, cal_kib) = run_measured(cal);
    // The standing record has no turn: the span is read, and its calibration refused.
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("long.imu"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
    eprintln!("{samples} samples: align --end 120 {align_kib} KiB peak, calibrate --end 120 {cal_kib} KiB peak");
    assert!(align_kib > 0 && cal_kib > 0, "VmHWM not read");
    assert!(
        align_kib < SPAN_RSS_CAP_KIB,
        "sins align peaked at {align_kib} KiB"
    );
    assert!(
        cal_kib < SPAN_RSS_CAP_KIB,
        "sins calibrate peaked at {cal_kib} KiB"
    );
}
