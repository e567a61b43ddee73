//! The shared real data, outside the repository (`$SINS_DATA_DIR`).

/// The shared real recording `psins-lasergyro/lasergyro.imu` ([`shared_file`]).
pub fn lasergyro_file() -> Option<std::path::PathBuf> {
    shared_file("psins-lasergyro/lasergyro.imu")
}

/// A file of the shared real data, `relative` to its folder.
///
/// The data lives outside the repository: `$SINS_DATA_DIR` (default `../shared/data` from the
/// repository root). Without it the test notes that and passes (`None`), unless `CI=true`,
/// where a missing file is a failure.
pub fn shared_file(relative: &str) -> Option<std::path::PathBuf> {
    let dir = std::env::var("SINS_DATA_DIR")
        .unwrap_or_else(|_| concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data").into());
    // CARGO_MANIFEST_DIR is this crate's (crates/sins-testkit): the same depth as the crates
    // whose tests call it, so the default still resolves to `../shared/data` from the root.
    let p = std::path::PathBuf::from(dir).join(relative);
    if p.exists() {
        return Some(p);
    }
    assert!(
        std::env::var("CI").as_deref() != Ok("true"),
        "{} is missing (CI=true)",
        p.display()
    );
    eprintln!(
        "note: {} not found; set SINS_DATA_DIR to run this test",
        p.display()
    );
    None
}
