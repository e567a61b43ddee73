//! Any bytes into the MCAP readers: an error or samples, never a panic or a huge allocation.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = sins_log::read_imu_bytes(data, None);
    let _ = sins_log::info_from(std::io::Cursor::new(data), data.len() as u64);
});
