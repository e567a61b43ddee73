//! The reader against bags real ROS 2 tooling wrote: rosbag2's own MCAP test bags
//! (`tests/data/rosbag2`, see its README). For each, [`info_from`] must list every channel the
//! `mcap` crate's summary declares, count every message the `mcap` crate's stream yields on
//! each channel, give each channel's first and last log time exactly, and say there is a
//! summary section exactly when the footer points at one.

use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::PathBuf;

use sins_log::info_from;

fn bags() -> Vec<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/rosbag2");
    let mut v: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "mcap"))
        .collect();
    v.sort();
    v
}

#[test]
fn rosbag2_test_bags_read_as_the_mcap_crate_reads_them() {
    let bags = bags();
    assert_eq!(bags.len(), 18, "the vendored bags");
    let mut summary_only = 0;
    for path in bags {
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let bytes = std::fs::read(&path).unwrap();
        let info = info_from(Cursor::new(&bytes), bytes.len() as u64)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        // Per channel: messages and the first/last log time, from the mcap crate's stream.
        let mut expect: BTreeMap<u16, (String, u64, u64, u64)> = BTreeMap::new();
        for m in mcap::MessageStream::new(&bytes).unwrap() {
            let m = m.unwrap_or_else(|e| panic!("{name}: {e}"));
            let e = expect
                .entry(m.channel.id)
                .or_insert((m.channel.topic.clone(), 0, u64::MAX, 0));
            e.1 += 1;
            e.2 = e.2.min(m.log_time);
            e.3 = e.3.max(m.log_time);
        }
        for (id, (topic, n, t0, t1)) in &expect {
            let c = info
                .channels
                .iter()
                .find(|c| c.channel.id == *id)
                .unwrap_or_else(|| panic!("{name}: channel {id} ({topic}) missing"));
            assert_eq!(&c.channel.topic, topic, "{name}");
            assert_eq!(c.messages, *n, "{name}: {topic}");
            assert_eq!(c.log_time_ns, Some((*t0, *t1)), "{name}: {topic}");
        }
        // Every channel the summary declares is listed, with 0 messages if it carries none.
        let summary = mcap::Summary::read(&bytes).unwrap();
        if let Some(s) = &summary {
            for (id, c) in &s.channels {
                let ours = info
                    .channels
                    .iter()
                    .find(|x| x.channel.id == *id)
                    .unwrap_or_else(|| panic!("{name}: summary channel {} missing", c.topic));
                assert_eq!(ours.channel.topic, c.topic, "{name}");
                if !expect.contains_key(id) {
                    assert_eq!(ours.messages, 0, "{name}");
                    summary_only += 1;
                }
            }
            if let Some(st) = &s.stats {
                let total: u64 = info.channels.iter().map(|c| c.messages).sum();
                assert_eq!(st.message_count, total, "{name}");
            }
        }
        // And no channel is listed that neither the data nor the summary has.
        for c in &info.channels {
            let declared = summary
                .as_ref()
                .is_some_and(|s| s.channels.contains_key(&c.channel.id));
            assert!(
                expect.contains_key(&c.channel.id) || declared,
                "{name}: {} listed from nowhere",
                c.channel.topic
            );
        }
        let footer = &bytes[bytes.len() - 8 - 29..bytes.len() - 8];
        let summary_start = u64::from_le_bytes(footer[9..17].try_into().unwrap());
        assert_eq!(info.has_summary, summary_start != 0, "{name}");
    }
    // Some of these bags declare topics no message was recorded on: the case the summary-only
    // channel listing exists for.
    assert!(summary_only > 0);
}
