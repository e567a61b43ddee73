//! Any bytes into the format-detecting front door `sins_log::read_record`: as one file (any
//! format: MCAP, PSINS, CSV or none), or — when the first byte is odd — as a rosbag2 folder
//! whose `metadata.yaml` is the bytes up to the first NUL and whose `bag_0.mcap` is the rest.
//! An error or a record, never a panic.
#![no_main]

use std::path::PathBuf;

use libfuzzer_sys::fuzz_target;
use sins_log::{read_record, RecordOptions};

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("sins-fuzz-record-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fuzz_target!(|data: &[u8]| {
    let Some((&pick, rest)) = data.split_first() else {
        return;
    };
    let d = dir();
    let mut opts = RecordOptions::default();
    opts.csv.rate_hz = Some(100.0);
    opts.strict_timing = pick & 2 != 0;
    if pick & 1 == 1 {
        let bag = d.join("bag");
        let _ = std::fs::remove_dir_all(&bag);
        std::fs::create_dir_all(&bag).unwrap();
        let (yaml, mcap) = match rest.iter().position(|&b| b == 0) {
            Some(i) => (&rest[..i], &rest[i + 1..]),
            None => (rest, &[][..]),
        };
        std::fs::write(bag.join("metadata.yaml"), yaml).unwrap();
        std::fs::write(bag.join("bag_0.mcap"), mcap).unwrap();
        if let Ok(text) = std::str::from_utf8(yaml) {
            let _ = sins_log::recording::parse_rosbag2_metadata(text);
        }
        let _ = read_record(&bag, &opts);
    } else {
        let f = d.join("record");
        std::fs::write(&f, rest).unwrap();
        let _ = read_record(&f, &opts);
    }
});
