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
    // One chunk of noisy samples: large enough when compressed (> 1 GiB / MAX_CHUNK_RATIO)
    // for its declared size to pass the ratio check.
    let mut b = chunked(30_000, 64 << 20);
    assert!(b.len() as u64 > sins_log::MAX_CHUNK_BYTES / sins_log::records::MAX_CHUNK_RATIO);
    // The chunk's uncompressed_size (after the header record, the chunk's opcode, length and
    // two times) set to the reader's limit, 1 GiB: more than the 600-MB cap.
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

/// A session of `n` noisy samples in zstd chunks of `chunk_size`.
fn chunked(n: usize, chunk_size: u64) -> Vec<u8> {
    let mut w = SessionWriter::new(
        Cursor::new(Vec::new()),
        &WriterOptions {
            compression: Compression::Zstd,
            chunk_size,
        },
    )
    .unwrap();
    let mut x = 0x9e37_79b9_7f4a_7c15u64;
    let mut noise = || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    for k in 1..=n {
        w.write_sample(&ImuSample {
            t_s: 0.01 * k as f64,
            dt_s: 0.01,
            dtheta_rad: nalgebra::Vector3::new(noise(), noise(), noise()) * 1e-6,
            dv_m_s: nalgebra::Vector3::new(noise(), noise(), 0.098 + noise() * 1e-3),
        })
        .unwrap();
    }
    w.finish().unwrap().into_inner()
}

/// The fuzzer's finding (read_record, 2026-12-23): a chunk of a few hundred bytes declaring
/// almost 1 GiB made the decompressor allocate it. Refused by the compression-ratio check.
#[test]
fn a_small_chunk_declaring_a_huge_size_is_refused() {
    let mut b = chunked(100, 4096);
    let header_len = 9 + u64::from_le_bytes(b[9..17].try_into().unwrap()) as usize;
    let chunk = 8 + header_len;
    let at = chunk + 9 + 16;
    b[at..at + 8].copy_from_slice(&1_006_644_774u64.to_le_bytes());
    match read_imu_bytes(&b, None) {
        Err(e @ LogError::BadRecord { .. }) => {
            assert!(e.to_string().contains("4096:1"), "{e}");
        }
        other => panic!("{other:?}"),
    }
}

/// The read_mcap fuzzer (2026-12-24): a chunk index whose `message_index_offsets` map declares
/// 5 bytes — not a whole number of its 10-byte entries — made the `mcap` crate read an entry
/// past the map and take the compression string's length from the wrong bytes (4 GiB, which it
/// reserved). The layout check refuses such a map before the crate parses the record.
#[test]
fn a_map_that_is_not_a_whole_number_of_entries_is_refused_before_parsing() {
    let mut body = vec![0u8; 32]; // four times and offsets
    body.extend_from_slice(&5u32.to_le_bytes());
    body.extend_from_slice(&[0; 5]); // the map's 5 bytes
    body.extend_from_slice(&0u64.to_le_bytes()); // message_index_length
    body.extend_from_slice(&4u32.to_le_bytes());
    body.extend_from_slice(&[0xff; 4]); // the compression "string"
    body.extend_from_slice(&[0xff; 16]); // compressed and uncompressed sizes
    let e = sins_log::records::check_layout(mcap::records::op::CHUNK_INDEX, &body).unwrap_err();
    assert!(
        e.contains("not a whole number of its 10-byte entries"),
        "{e}"
    );
    let raw = sins_log::records::RawRecord {
        opcode: mcap::records::op::CHUNK_INDEX,
        body,
        offset: 100,
        index: 3,
        chunk: None,
    };
    match raw.parse() {
        Err(LogError::BadRecord { reason, offset, .. }) => {
            assert_eq!(offset, 100);
            assert!(reason.contains("message_index_offsets"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
    // A whole number of entries passes the check (and parses: one entry).
    let mut ok = vec![0u8; 32];
    ok.extend_from_slice(&10u32.to_le_bytes());
    ok.extend_from_slice(&[0; 10]);
    ok.extend_from_slice(&0u64.to_le_bytes());
    ok.extend_from_slice(&4u32.to_le_bytes());
    ok.extend_from_slice(b"zstd");
    ok.extend_from_slice(&[0; 16]);
    sins_log::records::check_layout(mcap::records::op::CHUNK_INDEX, &ok).unwrap();
    mcap::parse_record(mcap::records::op::CHUNK_INDEX, &ok).unwrap();
}
