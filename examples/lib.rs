//! What the examples share: where the shared real data is.
//!
//! The examples themselves are in this folder (`cargo run --release --example NAME`); the
//! tests in `tests/` run every one of them.

use std::path::PathBuf;

/// The shared data folder: `$SINS_DATA_DIR`, else `../shared/data` next to the repository.
pub fn data_dir() -> PathBuf {
    std::env::var_os("SINS_DATA_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../shared/data")))
}
