//! Any bytes into the PSINS text reader: an error or samples, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = sins_log::psins::parse_psins(data);
});
