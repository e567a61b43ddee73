//! # sins-cli
//!
//! The `sins` command and what it drives: the paper's experiment on the simulated rig
//! ([`experiment`], one validated [`experiment::PaperConditions`]), the one Monte Carlo
//! driver ([`montecarlo`]), and the conversion of the rig's truth and scenario into the
//! records of a session log ([`records`]).
//!
//! # Feature flags
//! - `cli` (default): the command line ([`cli`]: clap, indicatif) and the `sins` binary.
//!   Without it the library links neither (the Python bindings use it so).

#[cfg(feature = "cli")]
pub mod cli;
pub mod experiment;
pub mod montecarlo;
pub mod records;
pub mod scenario_mc;

/// The README's Rust examples, compiled and run as doc-tests.
#[cfg(doctest)]
#[doc = include_str!("../../../README.md")]
pub struct ReadmeDoctests;
