//! The subcommands of the `sins` tool that handle session logs; `main.rs` wires them into its
//! command line. Each takes its clap `Args` struct and returns an error to print.

pub mod align;
pub mod calibrate;
pub mod convert;
pub mod info;
pub mod mc;
pub mod paper;
pub mod plan;
pub mod simulate;

use indicatif::{ProgressBar, ProgressStyle};

use sins_log::Compression;

/// Chunk compression, as a command-line value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum CompressionArg {
    /// Zstandard.
    Zstd,
    /// LZ4.
    Lz4,
    /// No compression.
    None,
}

impl From<CompressionArg> for Compression {
    fn from(c: CompressionArg) -> Self {
        match c {
            CompressionArg::Zstd => Compression::Zstd,
            CompressionArg::Lz4 => Compression::Lz4,
            CompressionArg::None => Compression::None,
        }
    }
}

/// A progress bar on stderr (indicatif hides it when stderr is not a terminal).
pub(crate) fn progress(len: u64, quiet: bool, what: &str) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new(len);
    let style = ProgressStyle::with_template(
        "{msg} [{elapsed_precise}] {wide_bar} {pos}/{len} samples ({eta} left)",
    )
    .unwrap_or_else(|_| ProgressStyle::default_bar());
    pb.set_style(style);
    pb.set_message(what.to_string());
    pb
}

/// How many samples between progress-bar updates (drawing per sample costs more than a sample).
pub(crate) const PROGRESS_STEP: u64 = 4096;
