//! # sins-cli
//!
//! The `sins` command: argument parsing (clap), progress bars (indicatif) and printing, over
//! the harness of [`sins_lab`] and the library crates. The subcommands are in [`cli`]; the
//! binary (`src/main.rs`) wires them into one command line.

pub mod cli;
