//! The integration tests of sins-rig, one binary with a module per subject.

mod align_disturbed;
mod allan;
mod bad_config;
mod base_motion;
mod error_model;
mod files;
mod golden_fingerprint;
mod noise_consistency;
mod noise_stats;
mod paper_schedule;
mod plan;
mod quantization;
mod static_and_turns;
