//! # sins-lab
//!
//! The evaluation harness of the toolkit — what the `sins` command, the Python bindings, the
//! benches and the examples share, with no command line in it:
//!
//! - [`experiment`]: the paper's experiment on the simulated rig (one validated
//!   [`experiment::PaperConditions`]);
//! - [`montecarlo`]: the one Monte Carlo driver of the paper's trials;
//! - [`scenario_mc`]: the Monte Carlo of a scenario with noise (errors, σ, Cramér–Rao bound);
//! - [`align_mc`]: the Monte Carlo of the initial alignment on a (disturbed) base, every
//!   method's heading, pitch and roll errors against its σ;
//! - [`records`]: the rig's truth and scenario as the records of a session log, and a record
//!   file read with what it states about itself;
//! - [`limits`]: the sizes every front end accepts (trials, threads);
//! - [`noise_from_record`]: the noise of a record without a datasheet, from its dwells' Allan
//!   variance;
//! - [`fit_checks`]: the χ² test of a calibration's fit and the Earth rate against the stated
//!   latitude;
//! - [`log_calibration`]: a record's calibration on detected positions with its noise's
//!   origin and the checks (what `sins calibrate` runs);
//! - [`robust`]: outlier increments of the dwells found and replaced (`--robust`);
//! - [`span`]: a span of a record read without the rest of it (bounded memory), its gaps,
//!   duplicates and short intervals judged;
//! - [`gaps`]: time gaps of a record bridged or refused by where they fall;
//! - [`standing`]: whether a record stands still (turns, a disturbed base, clipped channels),
//!   before an Allan analysis;
//! - [`report`]: the report types of the JSON documents (`sins.calibration/1`, …), so every
//!   front end writes the same document.
//!
//! The data path it drives is the library's: samples (`sins_rig`'s simulator or a log read by
//! `sins_log`) → filters → per-position readings → estimator (`sins_core::procedure`) →
//! calibration and attitude → the report types here.

pub mod align_mc;
pub mod experiment;
pub mod fit_checks;
pub mod gaps;
pub mod grid;
pub mod imu_calibration;
pub mod limits;
pub mod log_calibration;
pub mod montecarlo;
pub mod noise_from_record;
pub mod records;
pub mod report;
pub mod robust;
pub mod scenario_mc;
pub mod span;
pub mod standing;

/// The README's Rust examples, compiled and run as doc-tests.
#[cfg(doctest)]
#[doc = include_str!("../../../README.md")]
pub struct ReadmeDoctests;
