//! Output files that cannot destroy the user's data.
//!
//! Every file the toolkit writes (session logs, JSON reports, TOML schedules) follows one
//! convention:
//!
//! 1. **An output that is one of the inputs is refused** before anything is written
//!    ([`check_not_input`]): the same file after symbolic and hard links (device and inode on
//!    Unix), not merely the same spelling.
//! 2. **The output is written to a temporary file beside it** ([`TempOutput`]: `.NAME.PID.N.tmp`
//!    in the same folder, so the final rename stays on one file system) and **renamed into
//!    place only when it is complete** (flushed and synced). An interrupted run (Ctrl-C,
//!    `kill -9`, a full disk, an error half-way) leaves the file that was there untouched, or
//!    no file; at worst a stale `.NAME.*.tmp` beside it, which may be deleted.
//! 3. **An existing output is replaced**, as that last rename, as `cp` and `gcc -o` do.
//!
//! # Examples
//!
//! ```
//! use std::io::Write;
//! use sins_log::output::{check_not_input, write_atomic, OutputError, TempOutput};
//!
//! let dir = std::env::temp_dir().join(format!("sins-output-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir)?;
//! let input = dir.join("in.txt");
//! std::fs::write(&input, "the only copy")?;
//! // Writing over the input is refused, whatever the spelling.
//! let same = dir.join(".").join("in.txt");
//! assert!(matches!(check_not_input(&same, &[&input]), Err(OutputError::IsInput { .. })));
//!
//! // A write that is dropped before `commit` leaves no file behind.
//! let out = dir.join("out.txt");
//! let mut t = TempOutput::create(&out)?;
//! t.file().write_all(b"half")?;
//! drop(t);
//! assert!(!out.exists());
//! write_atomic(&out, b"whole")?;
//! assert_eq!(std::fs::read(&out)?, b"whole");
//! std::fs::remove_dir_all(&dir)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::fmt;
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Why an output file could not be written.
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum OutputError {
    /// The output names one of the inputs (after links): writing it would destroy the input.
    IsInput {
        /// The output path as given.
        output: PathBuf,
        /// The input it is.
        input: PathBuf,
    },
    /// The operating system refused (create, write, sync or rename).
    Io {
        /// The path concerned.
        path: PathBuf,
        /// What was being done.
        what: &'static str,
        /// The operating system's message.
        message: String,
    },
}

impl fmt::Display for OutputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            OutputError::IsInput { output, input } => write!(
                f,
                "the output {} is the input {}: writing it would destroy the input; \
                 write to another path",
                output.display(),
                input.display()
            ),
            OutputError::Io {
                path,
                what,
                message,
            } => write!(f, "cannot {what} {}: {message}", path.display()),
        }
    }
}

impl std::error::Error for OutputError {}

impl From<OutputError> for crate::LogError {
    fn from(e: OutputError) -> Self {
        let path = match &e {
            OutputError::IsInput { output, .. } => output,
            OutputError::Io { path, .. } => path,
        };
        crate::LogError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        }
    }
}

fn io_err(path: &Path, what: &'static str, e: &std::io::Error) -> OutputError {
    OutputError::Io {
        path: path.to_path_buf(),
        what,
        message: e.to_string(),
    }
}

/// Whether two existing paths are the same file (after symbolic and hard links).
fn same_file(a: &Path, b: &Path) -> bool {
    let (Ok(ma), Ok(mb)) = (std::fs::metadata(a), std::fs::metadata(b)) else {
        return false;
    };
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        ma.dev() == mb.dev() && ma.ino() == mb.ino()
    }
    #[cfg(not(unix))]
    {
        let _ = (ma, mb);
        match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
            (Ok(ca), Ok(cb)) => ca == cb,
            _ => false,
        }
    }
}

/// [`OutputError::IsInput`] if `output` is (after links) one of `inputs`. An output that does
/// not exist yet is none of them; inputs that do not exist are ignored (their readers report
/// them).
pub fn check_not_input(output: &Path, inputs: &[&Path]) -> Result<(), OutputError> {
    for input in inputs {
        if same_file(output, input) {
            return Err(OutputError::IsInput {
                output: output.to_path_buf(),
                input: input.to_path_buf(),
            });
        }
    }
    // A folder is not a file to replace: say so now rather than after the whole run.
    if output.is_dir() {
        return Err(OutputError::Io {
            path: output.to_path_buf(),
            what: "write",
            message: "it is a directory".into(),
        });
    }
    Ok(())
}

/// A file being written beside its final path, renamed into place by [`commit`](Self::commit)
/// and removed if dropped before it (see the [module docs](self)).
#[derive(Debug)]
pub struct TempOutput {
    file: Option<File>,
    tmp: PathBuf,
    dest: PathBuf,
}

impl TempOutput {
    /// Creates the temporary file for `dest` in `dest`'s folder (which must exist).
    pub fn create(dest: &Path) -> Result<Self, OutputError> {
        static COUNTER: AtomicU64 = AtomicU64::new(0);
        let name = dest
            .file_name()
            .ok_or_else(|| OutputError::Io {
                path: dest.to_path_buf(),
                what: "write",
                message: "the path names no file".into(),
            })?
            .to_string_lossy()
            .into_owned();
        let dir = match dest.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let tmp = dir.join(format!(".{name}.{}.{n}.tmp", std::process::id()));
        let file = OpenOptions::new()
            .write(true)
            .read(true)
            .create_new(true)
            .open(&tmp)
            .map_err(|e| io_err(&tmp, "create", &e))?;
        Ok(TempOutput {
            file: Some(file),
            tmp,
            dest: dest.to_path_buf(),
        })
    }

    /// The temporary file, to write into.
    pub fn file(&mut self) -> &mut File {
        self.file
            .as_mut()
            .expect("the file is present until commit or drop")
    }

    /// The final path.
    pub fn dest(&self) -> &Path {
        &self.dest
    }

    /// The temporary path.
    pub fn tmp_path(&self) -> &Path {
        &self.tmp
    }

    /// Syncs the file to disk and renames it to its final path (replacing a file there).
    pub fn commit(mut self) -> Result<(), OutputError> {
        let file = self.file.take().expect("present until commit");
        file.sync_all().map_err(|e| io_err(&self.tmp, "sync", &e))?;
        drop(file);
        std::fs::rename(&self.tmp, &self.dest).map_err(|e| io_err(&self.dest, "replace", &e))?;
        // Renamed: nothing left for `drop` to remove.
        self.tmp = PathBuf::new();
        Ok(())
    }
}

impl Drop for TempOutput {
    fn drop(&mut self) {
        if !self.tmp.as_os_str().is_empty() {
            self.file.take();
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// Writes `bytes` to `dest` through a [`TempOutput`]: the whole content or nothing.
pub fn write_atomic(dest: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    let mut t = TempOutput::create(dest)?;
    t.file()
        .write_all(bytes)
        .map_err(|e| io_err(dest, "write", &e))?;
    t.commit()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("sins-output-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn links_to_the_input_are_refused() {
        let d = dir("links");
        let input = d.join("a.imu");
        std::fs::write(&input, "data").unwrap();
        let hard = d.join("hard.mcap");
        std::fs::hard_link(&input, &hard).unwrap();
        assert!(matches!(
            check_not_input(&hard, &[&input]),
            Err(OutputError::IsInput { .. })
        ));
        #[cfg(unix)]
        {
            let soft = d.join("soft.mcap");
            std::os::unix::fs::symlink(&input, &soft).unwrap();
            assert!(check_not_input(&soft, &[&input]).is_err());
        }
        // Another file, or one not there yet, is fine.
        let other = d.join("b.mcap");
        assert!(check_not_input(&other, &[&input]).is_ok());
        std::fs::write(&other, "x").unwrap();
        assert!(check_not_input(&other, &[&input]).is_ok());
        assert!(check_not_input(&d, &[&input]).is_err());
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn an_unfinished_write_keeps_the_old_file() {
        let d = dir("keep");
        let out = d.join("out.json");
        std::fs::write(&out, "good").unwrap();
        let mut t = TempOutput::create(&out).unwrap();
        t.file().write_all(b"partial").unwrap();
        let tmp = t.tmp_path().to_path_buf();
        assert!(tmp.exists());
        drop(t);
        assert!(!tmp.exists());
        assert_eq!(std::fs::read_to_string(&out).unwrap(), "good");
        write_atomic(&out, b"new").unwrap();
        assert_eq!(std::fs::read_to_string(&out).unwrap(), "new");
        // Nothing is left beside it.
        assert_eq!(std::fs::read_dir(&d).unwrap().count(), 1);
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_missing_folder_is_an_error() {
        let e = write_atomic(Path::new("/nonexistent-sins-dir/x.json"), b"x").unwrap_err();
        assert!(e.to_string().contains("cannot create"), "{e}");
    }
}
