//! The subcommands of the `sins` tool that handle session logs; `main.rs` wires them into its
//! command line. Each takes its clap `Args` struct and returns an error to print.

/// `println!` that returns the write error (a closed pipe: `sins info run.mcap | head -1`)
/// instead of panicking; `main` ends quietly on a broken pipe.
macro_rules! outln {
    () => {{
        use std::io::Write as _;
        writeln!(std::io::stdout().lock())?
    }};
    ($($t:tt)*) => {{
        use std::io::Write as _;
        writeln!(std::io::stdout().lock(), $($t)*)?
    }};
}

/// `eprintln!` that ignores a closed stderr (`sins convert … 2>&-`) instead of panicking: the
/// line is a courtesy, the exit code says whether the command worked.
macro_rules! errln {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr().lock(), $($t)*);
    }};
}

/// `print!` that returns the write error (see `outln!`).
macro_rules! out {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        write!(std::io::stdout().lock(), $($t)*)?
    }};
}

pub mod align;
pub mod allan;
pub mod apply;
pub mod calibrate;
pub mod calibrate_hand;
pub mod convert;
pub mod gap_args;
pub mod info;
pub mod mc;
pub mod paper;
pub mod plan;
pub mod plan_poses;
pub mod run;
pub mod simulate;
pub mod table_server;

#[cfg(test)]
mod tests;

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

/// A progress bar of samples on stderr (indicatif hides it when stderr is not a terminal).
pub(crate) fn progress(len: u64, quiet: bool, what: &str) -> ProgressBar {
    progress_of(len, quiet, what, "samples")
}

/// A progress bar counting `unit` on stderr; hidden with `quiet` and when stderr is not a
/// terminal (so piped output stays clean).
pub(crate) fn progress_of(len: u64, quiet: bool, what: &str, unit: &str) -> ProgressBar {
    if quiet || !std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new(len);
    let style = ProgressStyle::with_template(&format!(
        "{{msg}} [{{elapsed_precise}}] {{wide_bar}} {{pos}}/{{len}} {unit} ({{eta}} left)"
    ))
    .unwrap_or_else(|_| ProgressStyle::default_bar());
    pb.set_style(style);
    pb.set_message(what.to_string());
    pb
}

/// How many samples between progress-bar updates (drawing per sample costs more than a sample).
pub(crate) const PROGRESS_STEP: u64 = 4096;

/// Whether an error is a closed standard output (the reader of a pipe went away): not worth a
/// message, the output was not wanted any more.
pub fn is_broken_pipe(e: &(dyn std::error::Error + 'static)) -> bool {
    e.downcast_ref::<std::io::Error>()
        .is_some_and(|e| e.kind() == std::io::ErrorKind::BrokenPipe)
}

pub use sins_lab::report::significant;
