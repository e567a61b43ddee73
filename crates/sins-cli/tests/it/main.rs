//! The integration tests of sins-cli, one binary with a module per subject.

mod align;
mod bad_input;
mod batched_trials;
mod broken_pipe;
mod calibrate_log;
mod data_safety;
mod issue15;
mod log_roundtrip;
mod pipeline;
mod plan_cli;
mod plan_mc;
