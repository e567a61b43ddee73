//! The integration tests of sins-rig, one binary with a module per subject.

mod bad_config;
mod error_model;
mod files;
mod noise_consistency;
mod noise_stats;
mod paper_schedule;
mod plan;
mod quantization;
mod static_and_turns;
