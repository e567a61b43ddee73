//! Issue 29 item 10: a size from the input that the machine cannot give is
//! [`LogError::OutOfMemory`], not an abort — checked under an address-space cap.

use std::io::Cursor;

use sins_core::sample::ImuSample;
use sins_log::{read_imu_bytes, Compression, LogError, SessionWriter, WriterOptions};

#[cfg(target_os = "linux")]
#[test]
fn a_chunk_declaring_more_than_the_memory_is_a_typed_error() {
    if std::env::var_os("SINS_LOG_UNDER_CAP").is_none() {
        assert!(crate::psins_rows::passes_under_cap(
            "memory::a_chunk_declaring_more_than_the_memory_is_a_typed_error",
            600_000
        ));
        return;
    }
    let mut w = SessionWriter::new(
        Cursor::new(Vec::new()),
        &WriterOptions {
            compression: Compression::Zstd,
            chunk_size: 4096,
        },
    )
    .unwrap();
    for k in 1..=100 {
        w.write_sample(&ImuSample {
            t_s: 0.01 * k as f64,
            dt_s: 0.01,
            ..Default::default()
        })
        .unwrap();
    }
    let mut b = w.finish().unwrap().into_inner();
    // The first chunk's uncompressed_size (after the header record, the chunk's opcode,
    // length and two times) set to the reader's limit, 1 GiB: more than the 600-MB cap.
    let header_len = 9 + u64::from_le_bytes(b[9..17].try_into().unwrap()) as usize;
    let chunk = 8 + header_len;
    assert_eq!(b[chunk], 0x06);
    let at = chunk + 9 + 16;
    b[at..at + 8].copy_from_slice(&sins_log::MAX_CHUNK_BYTES.to_le_bytes());
    match read_imu_bytes(&b, None) {
        Err(LogError::OutOfMemory { what, bytes }) => {
            assert_eq!(bytes, sins_log::MAX_CHUNK_BYTES);
            assert!(what.contains("chunk"), "{what}");
        }
        other => panic!("{other:?}"),
    }
}
