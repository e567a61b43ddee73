//! The user's data is never destroyed: an output that is one of the inputs is refused (after
//! symbolic and hard links), an output is renamed into place only when complete (an error or a
//! `kill -9` half-way leaves the file that was there), and `calibrate -o` copies every channel,
//! metadata record and attachment of its input.

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use crate::sins_output as sins;

fn dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sins-safety-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A small PSINS record (a standing IMU, 100 Hz, `rows` samples).
fn psins_record(path: &Path, rows: usize, bad_row: Option<usize>) {
    // Attitude and velocity; site, start, interval [ms], g; gyro [arcsec] and accel [µg] LSBs.
    let mut t =
        String::from("0 0 -90.6 0 0 0\n34.25 108.9 380 0 10 9.79\n0.1 0.1 0.1 125 125 125\n");
    for k in 0..rows {
        if Some(k) == bad_row {
            t.push_str("1 2 three 4 5 6\n");
        } else {
            t.push_str(&format!("{} -1 2 0 0 80\n", k % 3));
        }
    }
    std::fs::write(path, t).unwrap();
}

/// Refused with exit 1 and a message that names the input; the file is byte for byte intact.
fn assert_refused(out: &Output, file: &Path, before: &[u8]) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("is the input"), "{err}");
    assert_eq!(std::fs::read(file).unwrap(), before, "the input changed");
}

fn leftovers(d: &Path) -> Vec<String> {
    std::fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect()
}

#[test]
fn an_output_that_is_an_input_is_refused() {
    let d = dir("same");
    let imu = d.join("a.imu");
    psins_record(&imu, 2000, None);
    let before = std::fs::read(&imu).unwrap();
    // Same spelling, another spelling, a hard link, a symbolic link.
    assert_refused(&sins(&["convert", s(&imu), "-o", s(&imu)]), &imu, &before);
    let other_spelling = d.join(".").join("a.imu");
    assert_refused(
        &sins(&["convert", s(&imu), "-o", s(&other_spelling)]),
        &imu,
        &before,
    );
    let hard = d.join("hard.mcap");
    std::fs::hard_link(&imu, &hard).unwrap();
    assert_refused(&sins(&["convert", s(&imu), "-o", s(&hard)]), &imu, &before);
    #[cfg(unix)]
    {
        let soft = d.join("soft.mcap");
        std::os::unix::fs::symlink(&imu, &soft).unwrap();
        assert_refused(&sins(&["convert", s(&imu), "-o", s(&soft)]), &imu, &before);
    }
    // A PSINS record named .mcap: its default output is itself.
    let named_mcap = d.join("rec.mcap");
    std::fs::copy(&imu, &named_mcap).unwrap();
    assert_refused(&sins(&["convert", s(&named_mcap)]), &named_mcap, &before);

    // calibrate -o onto its input.
    let log = d.join("in.mcap");
    let conv = sins(&["convert", s(&imu), "-o", s(&log), "-q"]);
    assert!(conv.status.success(), "{conv:?}");
    let log_before = std::fs::read(&log).unwrap();
    assert_refused(
        &sins(&["calibrate", s(&log), "--latitude-deg", "34", "-o", s(&log)]),
        &log,
        &log_before,
    );

    // simulate over its scenario, plan over its IMU file.
    let sc = d.join("sc.toml");
    std::fs::write(
        &sc,
        sins_rig::prelude::Scenario::paper(
            sins_rig::prelude::ImuErrors::navigation_grade(),
            Default::default(),
        )
        .to_toml_string()
        .unwrap(),
    )
    .unwrap();
    let sc_before = std::fs::read(&sc).unwrap();
    assert_refused(
        &sins(&["simulate", "--scenario", s(&sc), "-o", s(&sc), "-q"]),
        &sc,
        &sc_before,
    );
    // Refused before the file is even parsed.
    let imu_toml = d.join("imu.toml");
    std::fs::write(&imu_toml, "# an IMU file\n").unwrap();
    let imu_before = std::fs::read(&imu_toml).unwrap();
    assert_refused(
        &sins(&[
            "plan",
            "--imu",
            s(&imu_toml),
            "--budget-s",
            "1200",
            "-o",
            s(&imu_toml),
        ]),
        &imu_toml,
        &imu_before,
    );
    assert!(leftovers(&d).is_empty(), "{:?}", leftovers(&d));
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn a_failed_run_keeps_the_file_that_was_there() {
    let d = dir("fail");
    let bad = d.join("bad.imu");
    // The bad row comes after several chunks have been written.
    psins_record(&bad, 300_000, Some(250_000));
    let out = d.join("out.mcap");
    std::fs::write(&out, b"a good file").unwrap();
    let r = sins(&["convert", s(&bad), "-o", s(&out), "-q"]);
    assert_eq!(r.status.code(), Some(1), "{r:?}");
    assert!(String::from_utf8_lossy(&r.stderr).contains("line"), "{r:?}");
    assert_eq!(std::fs::read(&out).unwrap(), b"a good file");
    assert!(leftovers(&d).is_empty(), "{:?}", leftovers(&d));
    // A good run replaces it, whole.
    let good = d.join("good.imu");
    psins_record(&good, 1000, None);
    let r = sins(&["convert", s(&good), "-o", s(&out), "-q"]);
    assert!(r.status.success(), "{r:?}");
    assert_eq!(sins_log::read_imu(&out, None).unwrap().len(), 1000);
    std::fs::remove_dir_all(&d).ok();
}

/// `kill -9` while `sins simulate` writes: the old file is intact (the new log was a temporary
/// file beside it).
#[cfg(unix)]
#[test]
fn a_killed_run_keeps_the_file_that_was_there() {
    let d = dir("kill");
    let out = d.join("run.mcap");
    std::fs::write(&out, b"yesterday's session").unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_sins"))
        .args(["simulate", "-o", s(&out), "-q", "--rate", "2000"])
        .spawn()
        .unwrap();
    // Wait until the temporary file has data in it, then kill.
    let t0 = std::time::Instant::now();
    loop {
        let growing = std::fs::read_dir(&d).unwrap().any(|e| {
            let e = e.unwrap();
            e.file_name().to_string_lossy().ends_with(".tmp")
                && e.metadata().is_ok_and(|m| m.len() > (1 << 20))
        });
        if growing || t0.elapsed().as_secs() > 60 {
            break;
        }
        if let Some(st) = child.try_wait().unwrap() {
            panic!("simulate ended before it could be killed: {st}");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert_eq!(std::fs::read(&out).unwrap(), b"yesterday's session");
    std::fs::remove_dir_all(&d).ok();
}

/// `calibrate -o` keeps what it did not write: another topic, a foreign metadata record, an
/// attachment (a PDF certificate), beside the IMU, table and truth channels and the scenario.
#[test]
fn calibrate_output_copies_every_channel_metadata_and_attachment() {
    use sins_lab::records::{scenario_record, table_record, truth_record};
    use sins_log::{SessionWriter, WriterOptions};
    use sins_rig::prelude::*;
    let d = dir("copy");
    let sc = Scenario::paper(
        ImuErrors::navigation_grade(),
        PaperSchedule {
            dwell_s: 10.0,
            ..Default::default()
        },
    );
    let session = d.join("session.mcap");
    let mut w = SessionWriter::create_with(&session, &WriterOptions::default()).unwrap();
    let mut n = 0;
    for (smp, t) in Simulator::new(&sc).unwrap() {
        w.write_sample(&smp).unwrap();
        w.write_table_state(&table_record(&t)).unwrap();
        w.write_truth(&truth_record(&t)).unwrap();
        n += 1;
    }
    w.set_scenario(&scenario_record(&sc, None).unwrap())
        .unwrap();
    w.finish().unwrap();

    // The same log with what an operator's tools add.
    let bytes = std::fs::read(&session).unwrap();
    let input = d.join("with_notes.mcap");
    {
        let mut out = mcap::Writer::new(std::io::BufWriter::new(
            std::fs::File::create(&input).unwrap(),
        ))
        .unwrap();
        let mut last = 0;
        for m in mcap::MessageStream::new(&bytes).unwrap() {
            let m = m.unwrap();
            last = m.log_time;
            out.write(&m).unwrap();
        }
        let notes = out
            .add_channel(0, "/operator/notes", "json", &BTreeMap::new())
            .unwrap();
        for k in 0..3u32 {
            out.write_to_known_channel(
                &mcap::records::MessageHeader {
                    channel_id: notes,
                    sequence: k,
                    log_time: last + u64::from(k),
                    publish_time: last + u64::from(k),
                },
                format!("{{\"note\": {k}}}").as_bytes(),
            )
            .unwrap();
        }
        for meta in mcap_metadata(&bytes) {
            out.write_metadata(&meta).unwrap();
        }
        out.write_metadata(&mcap::records::Metadata {
            name: "operator".into(),
            metadata: BTreeMap::from([("name".to_string(), "A. Tester".to_string())]),
        })
        .unwrap();
        out.attach(&mcap::Attachment {
            log_time: 0,
            create_time: 0,
            name: "certificate.pdf".into(),
            media_type: "application/pdf".into(),
            data: Cow::Borrowed(b"%PDF-1.4 a calibration certificate"),
        })
        .unwrap();
        out.finish().unwrap();
    }

    let out = d.join("calibrated.mcap");
    let r = sins(&["calibrate", s(&input), "-o", s(&out), "--json"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));

    let info = sins_log::info(&out).unwrap();
    let topics: Vec<&str> = info
        .channels
        .iter()
        .map(|c| c.channel.topic.as_str())
        .collect();
    for t in [
        "/imu/data",
        "/imu/increments",
        "/rig/table",
        "/sim/truth",
        "/operator/notes",
    ] {
        assert!(topics.contains(&t), "{t} missing: {topics:?}");
    }
    let notes = info
        .channels
        .iter()
        .find(|c| c.channel.topic == "/operator/notes")
        .unwrap();
    assert_eq!(notes.messages, 3);
    let names: Vec<&str> = info.metadata.iter().map(|(n, _)| n.as_str()).collect();
    assert!(
        names.contains(&"operator") && names.contains(&"sins.scenario"),
        "{names:?}"
    );
    let att: Vec<&str> = info.attachments.iter().map(|a| a.name.as_str()).collect();
    assert!(att.contains(&"certificate.pdf"), "{att:?}");
    assert!(att.contains(&"results/calibration.json"), "{att:?}");
    // The samples, table and truth are those of the input, bit for bit.
    assert_eq!(
        sins_log::read_imu(&out, None).unwrap(),
        sins_log::read_imu(&session, None).unwrap()
    );
    assert_eq!(sins_log::read_table(&out).unwrap().len(), n);
    assert_eq!(sins_log::read_truth(&out).unwrap().len(), n);

    // Calibrating the output again replaces its result, keeps one.
    let again = d.join("again.mcap");
    let r = sins(&["calibrate", s(&out), "-o", s(&again)]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let info = sins_log::info(&again).unwrap();
    let results = info
        .attachments
        .iter()
        .filter(|a| a.name == "results/calibration.json")
        .count();
    assert_eq!(results, 1);
    assert!(leftovers(&d).is_empty(), "{:?}", leftovers(&d));
    std::fs::remove_dir_all(&d).ok();
}

/// The metadata records of an in-memory MCAP file.
fn mcap_metadata(bytes: &[u8]) -> Vec<mcap::records::Metadata> {
    let mut v = Vec::new();
    for r in mcap::read::LinearReader::new(bytes).unwrap() {
        if let mcap::records::Record::Metadata(m) = r.unwrap() {
            v.push(m);
        }
    }
    v
}
