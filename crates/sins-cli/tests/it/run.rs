//! `sins run` and `sins table-server` at the command line (issue 27, items 2 and 3): the
//! controller's session on the simulated table, its log calibrated offline by `sins calibrate`
//! to the same result bit for bit; the same session through a real socket to
//! `sins table-server`; a device that does not answer, one that never turns, and bad
//! `--device` values.

use std::io::{BufRead, BufReader, Write};
use std::net::TcpListener;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;
use sins_log::controller::{read_controller_events, EventKind};

fn sins() -> Command {
    Command::new(env!("CARGO_BIN_EXE_sins"))
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sins-run-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A short session of the paper's schedule: 5-s dwells, 1 s of settling, seed 7.
const SHORT: [&str; 6] = ["--dwell-s", "5", "--settle-s", "1", "--seed", "7"];

fn run_json(extra: &[&str]) -> Value {
    let mut args = vec!["run", "--json"];
    args.extend_from_slice(&SHORT);
    args.extend_from_slice(extra);
    crate::sins_json(&args)
}

/// The estimates of a `sins.calibration/1` document (what the arithmetic gives: not where the
/// positions came from, nor the checks `sins calibrate` adds).
fn estimates(cal: &Value) -> Value {
    let mut c = cal.clone();
    let m = c.as_object_mut().unwrap();
    for k in [
        "positions",
        "noise",
        "fit_check",
        "warnings",
        "rejected_samples",
    ] {
        m.remove(k);
    }
    c
}

#[test]
fn sins_calibrate_on_the_run_log_gives_the_controllers_calibration() {
    let dir = temp_dir("offline");
    for (model, turns) in [("joint", "commanded"), ("paper", "measured")] {
        let log = dir.join(format!("{model}.mcap"));
        let l = log.to_str().unwrap();
        let run = run_json(&["--model", model, "--turns", turns, "-o", l]);
        assert_eq!(run["schema"], "sins.run/1");
        assert_eq!(run["state"], "done");
        assert_eq!(run["positions"], 10, "{run}");
        assert_eq!(run["commands"], 9, "{run}");
        assert_eq!(run["calibration"]["positions"], "controller");
        // The document has the keys its schema lists, and no others.
        crate::check_keys(&run, &crate::schema("sins.run-1.schema.json"), "run");
        let cal = crate::sins_json(&["calibrate", l, "--json", "--model", model, "--turns", turns]);
        assert_eq!(cal["positions"], "table", "the log's segmentation was used");
        // Equality, not a tolerance: the same samples through the same filters in the same
        // order (every number printed as the shortest string that reads back to its f64).
        assert_eq!(estimates(&cal), estimates(&run["calibration"]), "{model}");
        // The log holds the controller's commands and events.
        let ev = read_controller_events(&log).unwrap();
        let count = |k| ev.iter().filter(|r| r.kind == k).count();
        assert_eq!(count(EventKind::Command), 9);
        assert_eq!(count(EventKind::PositionDone), 10);
        assert_eq!(count(EventKind::Done), 1);
        assert_eq!(ev.last().unwrap().kind, EventKind::Done);
        assert!(ev.windows(2).all(|w| w[0].sample <= w[1].sample));
        let samples = sins_log::read_imu(&log, None).unwrap();
        assert_eq!(samples.len() as u64, run["samples"].as_u64().unwrap());
    }
    // The encoder's reports are in the log too, and change nothing of the calibration.
    let log = dir.join("acks.mcap");
    let run = run_json(&["--acks", "-o", log.to_str().unwrap()]);
    let plain = run_json(&[]);
    assert_eq!(
        estimates(&run["calibration"]),
        estimates(&plain["calibration"])
    );
    let ev = read_controller_events(&log).unwrap();
    let acks: Vec<_> = ev.iter().filter(|r| r.kind == EventKind::Ack).collect();
    assert_eq!(acks.len(), 9);
    assert!(acks.iter().all(|a| a.encoder_rad.is_some()));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Starts `sins table-server --once` on a free port; returns it and its address.
fn table_server(extra: &[&str]) -> (std::process::Child, String) {
    let mut child = sins()
        .args([
            "table-server",
            "--addr",
            "127.0.0.1:0",
            "--once",
            "--seed",
            "7",
        ])
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let addr = line
        .trim()
        .strip_prefix("listening on ")
        .unwrap_or_else(|| panic!("{line:?}"))
        .to_string();
    assert!(addr.starts_with("tcp://127.0.0.1:"), "{addr}");
    (child, addr)
}

#[test]
fn a_session_through_the_table_server_equals_the_in_process_one() {
    let dir = temp_dir("tcp");
    let (a, b) = (dir.join("sim.mcap"), dir.join("tcp.mcap"));
    let local = run_json(&["-o", a.to_str().unwrap()]);
    let (mut server, addr) = table_server(&[]);
    let remote = run_json(&["--device", &addr, "-o", b.to_str().unwrap()]);
    assert!(
        server.wait().unwrap().success(),
        "the server ends after its one client"
    );
    assert_eq!(remote["device"], addr.as_str());
    for k in [
        "state",
        "samples",
        "duration_s",
        "commands",
        "positions",
        "calibration",
    ] {
        assert_eq!(remote[k], local[k], "{k}");
    }
    assert_eq!(
        remote["final_heading_pitch_roll_deg"],
        local["final_heading_pitch_roll_deg"]
    );
    // The samples and the table angles came through the socket bit for bit.
    assert_eq!(
        sins_log::read_imu(&b, None).unwrap(),
        sins_log::read_imu(&a, None).unwrap()
    );
    assert_eq!(
        sins_log::read_table(&b).unwrap(),
        sins_log::read_table(&a).unwrap()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_silent_device_times_out_and_bad_devices_are_refused() {
    // Accepts, reads, never answers.
    let l = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = format!("tcp://{}", l.local_addr().unwrap());
    let h = std::thread::spawn(move || {
        let (s, _) = l.accept().unwrap();
        std::thread::sleep(Duration::from_millis(1500));
        drop(s);
    });
    let t0 = Instant::now();
    let out = sins()
        .args(["run", "--device", &addr, "--timeout-s", "0.3"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(err.contains("did not answer in time"), "{err}");
    assert!(
        t0.elapsed() < Duration::from_millis(1500),
        "{:?}",
        t0.elapsed()
    );
    h.join().unwrap();
    for (device, says) in [
        ("serial:/dev/ttyUSB0", "tcp://HOST:PORT"),
        ("tcp://127.0.0.1:1", "device transport"),
    ] {
        let out = sins().args(["run", "--device", device]).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{device}: {err}");
        assert!(err.contains(says), "{device}: {err}");
    }
}

/// A device of the protocol that answers every request but never turns: the session fails
/// with the controller's `DeviceNotMoving`, the log is written with the failure as its last
/// event, and the exit is non-zero.
#[test]
fn a_device_that_never_turns_fails_the_session_and_the_log_says_why() {
    let l = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = format!("tcp://{}", l.local_addr().unwrap());
    let h = std::thread::spawn(move || {
        let (s, _) = l.accept().unwrap();
        // One segment per answer, sent at once (no Nagle delay against the client's ACKs).
        s.set_nodelay(true).unwrap();
        let mut r = BufReader::new(s.try_clone().unwrap());
        let mut w = s;
        let mut k = 0u64;
        let mut line = String::new();
        while r.read_line(&mut line).is_ok_and(|n| n > 0) {
            let answer = match line.split_whitespace().next() {
                Some("HELLO") => "HELLO 1 a-stuck-table".to_string(),
                Some("TURN") => "OK".to_string(),
                Some("NEXT") => {
                    k += 1;
                    // At rest: Earth rate and gravity of the upright IMU, 100 Hz.
                    format!(
                        "SAMPLE {:?} 0.01 0 5.2e-7 5.2e-7 0 0 0.0981",
                        k as f64 * 0.01
                    )
                }
                _ => "BYE".to_string(),
            };
            if w.write_all(format!("{answer}\n").as_bytes()).is_err() || answer == "BYE" {
                break;
            }
            line.clear();
        }
    });
    let dir = temp_dir("stuck");
    let log = dir.join("stuck.mcap");
    let out = sins()
        .args([
            "run",
            "--device",
            &addr,
            "--dwell-s",
            "2",
            "--settle-s",
            "0.5",
        ])
        .args(["-o", log.to_str().unwrap()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("session failed"), "{err}");
    drop(h);
    let ev = read_controller_events(&log).unwrap();
    let last = ev.last().unwrap();
    assert_eq!(last.kind, EventKind::Failed, "{ev:?}");
    assert_eq!(
        ev.iter().filter(|r| r.kind == EventKind::Command).count(),
        2
    );
    assert!(
        ev.iter()
            .any(|r| r.kind == EventKind::TurnRejected && r.detail == "no motion"),
        "{ev:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
