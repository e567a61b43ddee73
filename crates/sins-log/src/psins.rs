//! The PSINS compact text format of strapdown IMU recordings (the PSINS toolbox's `.imu`):
//! `%` comment lines, three header rows (initial attitude and velocity; site, start time,
//! sampling interval and gravity; gyro and accelerometer LSBs), then one row of six integers
//! per sample — gyro angle increments in gyro LSBs and accelerometer velocity increments in
//! accelerometer LSBs, sensor axes X right, Y forward, Z up.
//!
//! # Examples
//!
//! A recording of two samples at 100 Hz, parsed from memory and read from a file; the
//! increments come out in SI units, LSB times count:
//!
//! ```
//! use sins_log::psins::{parse_psins, read_psins};
//! use sins_core::units::{ARCSEC, DEG};
//!
//! let text = "% pitch roll yaw [deg], VE VN VU [m/s]\n\
//!             0 0 -90.6 0 0 0\n\
//!             34.2 108.9 380 0 10 9.78\n\
//!             0.1 0.1 0.1 125 125 125\n\
//!             0 0 2 0 0 80\n\
//!             1 -1 7 0 2 80\n";
//! let r = parse_psins(text.as_bytes())?;
//! assert_eq!(r.samples.len(), 2);
//! assert!((r.header.latitude_rad - 34.2 * DEG).abs() < 1e-15);
//! assert!((r.header.ts_s - 0.01).abs() < 1e-15); // 10 ms
//! assert!((r.samples[1].t_s - 0.02).abs() < 1e-15);
//! assert!((r.samples[1].dtheta_rad.z - 7.0 * 0.1 * ARCSEC).abs() < 1e-18); // [rad]
//! assert!((r.samples[0].dv_m_s.z - 80.0 * 125e-6 * 9.78).abs() < 1e-15); // [m/s]
//!
//! let path = std::env::temp_dir().join(format!("sins-log-doc-{}.imu", std::process::id()));
//! std::fs::write(&path, text).unwrap();
//! let from_file = read_psins(&path);
//! std::fs::remove_file(&path).unwrap();
//! assert_eq!(from_file?, r);
//! // a bad row names its line
//! let bad = text.replace("1 -1 7", "1 -1 x");
//! assert!(matches!(parse_psins(bad.as_bytes()), Err(sins_log::LogError::BadLine { line: 6, .. })));
//! # Ok::<(), sins_log::LogError>(())
//! ```

use std::fs::File;
use std::io::{BufRead, BufReader, Read};
use std::path::Path;

use nalgebra::Vector3;
use sins_core::units::{ARCSEC, DEG};

use crate::error::{try_push, LogError};
use crate::{ImuSample, MAX_TIME_S, MIN_TIME_S};

/// Longest line the reader accepts \[bytes\]: a sample row is some 60 bytes, a comment a
/// few hundred. A longer line is rejected ([`LogError::LineTooLong`]) after reading at most
/// this many bytes of it, so a file without newlines cannot make the reader grow without bound.
pub const MAX_LINE_BYTES: usize = 64 << 10;

/// Shortest sample interval accepted \[s\] (1 MHz): shorter ones are not a real IMU and
/// underflow the nanosecond stamps of a log.
pub const MIN_SAMPLE_PERIOD_S: f64 = 1e-6;
/// Longest sample interval accepted \[s\].
pub const MAX_SAMPLE_PERIOD_S: f64 = 60.0;

/// Smallest gyro LSB accepted \[arcsec\]: a zero (or negative) LSB would turn every count
/// into no angle (or a mirrored one).
pub const MIN_GYRO_LSB_ARCSEC: f64 = 1e-9;
/// Largest gyro LSB accepted \[arcsec\]: one degree per count is no gyro.
pub const MAX_GYRO_LSB_ARCSEC: f64 = 3600.0;
/// Smallest accelerometer LSB accepted \[µg·s\].
pub const MIN_ACCEL_LSB_UG_S: f64 = 1e-9;
/// Largest accelerometer LSB accepted \[µg·s\]: 1 g·s per count is no accelerometer.
pub const MAX_ACCEL_LSB_UG_S: f64 = 1e6;

/// The three header rows of a PSINS file, in SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PsinsHeader {
    /// Initial pitch, roll, yaw (PSINS: yaw counter-clockwise from north) \[rad\]; the file may
    /// call them inaccurate.
    pub pitch_roll_yaw0_rad: Vector3<f64>,
    /// Initial velocity east, north, up \[m/s\].
    pub velocity0_enu_m_s: Vector3<f64>,
    /// Latitude \[rad\].
    pub latitude_rad: f64,
    /// Longitude \[rad\].
    pub longitude_rad: f64,
    /// Height \[m\].
    pub height_m: f64,
    /// Time of the start \[s\]; sample `k` (0-based) ends at `t0_s + (k + 1) ts_s`.
    pub t0_s: f64,
    /// Sampling interval \[s\] (the file gives ms).
    pub ts_s: f64,
    /// Gravity the accelerometer LSB is scaled with \[m/s²\].
    pub g_m_s2: f64,
    /// Gyro LSB per axis \[rad\] (the file gives arcsec).
    pub gyro_lsb_rad: Vector3<f64>,
    /// Accelerometer LSB per axis \[m/s\] (the file gives µg·s).
    pub accel_lsb_m_s: Vector3<f64>,
}

/// A PSINS recording.
#[derive(Debug, Clone, PartialEq)]
pub struct PsinsRecording {
    /// The header.
    pub header: PsinsHeader,
    /// The samples, in the file's sensor axes.
    pub samples: Vec<ImuSample>,
}

fn numbers(line: &str, n: usize, lineno: usize, what: &str) -> Result<Vec<f64>, LogError> {
    let v: Result<Vec<f64>, _> = line.split_whitespace().map(str::parse::<f64>).collect();
    let v = v.map_err(|e| LogError::BadLine {
        line: lineno,
        reason: format!("{what}: {e}"),
    })?;
    if v.len() != n {
        return Err(LogError::BadLine {
            line: lineno,
            reason: format!("{what}: expected {n} numbers, found {}", v.len()),
        });
    }
    if let Some(x) = v.iter().find(|x| !x.is_finite()) {
        return Err(LogError::BadLine {
            line: lineno,
            reason: format!("{what}: {x} is not finite"),
        });
    }
    Ok(v)
}

/// `value` within `[min, max]`, or [`LogError::OutOfRange`] naming `field` and the line.
fn in_range(field: &str, value: f64, min: f64, max: f64, line: usize) -> Result<(), LogError> {
    if (min..=max).contains(&value) {
        Ok(())
    } else {
        Err(LogError::OutOfRange {
            field: field.into(),
            value,
            min,
            max,
            line: Some(line),
        })
    }
}

/// Checks the second header row (site, start time, interval, gravity), read on `line`:
/// values a log cannot hold (times past a ROS stamp's range, negative log times) or no place
/// on Earth has are refused here, naming the field, rather than clamped downstream.
fn check_site_row(b: &[f64], line: usize) -> Result<(), LogError> {
    in_range("latitude [deg]", b[0], -90.0, 90.0, line)?;
    in_range("longitude [deg]", b[1], -360.0, 360.0, line)?;
    in_range("height [m]", b[2], -12e3, 1e5, line)?;
    in_range("t0 [s]", b[3], MIN_TIME_S, MAX_TIME_S, line)?;
    in_range(
        "ts [ms]",
        b[4],
        MIN_SAMPLE_PERIOD_S * 1e3,
        MAX_SAMPLE_PERIOD_S * 1e3,
        line,
    )?;
    in_range("g [m/s²]", b[5], 1.0, 30.0, line)?;
    Ok(())
}

/// Checks the third header row (the LSBs), read on `line`: a zero, negative or absurd LSB
/// gives increments that are no IMU's, so it is refused naming the axis.
fn check_lsb_row(c: &[f64], line: usize) -> Result<(), LogError> {
    for (k, axis) in ["x", "y", "z"].iter().enumerate() {
        in_range(
            &format!("gyro LSB {axis} [arcsec]"),
            c[k],
            MIN_GYRO_LSB_ARCSEC,
            MAX_GYRO_LSB_ARCSEC,
            line,
        )?;
    }
    for (k, axis) in ["x", "y", "z"].iter().enumerate() {
        in_range(
            &format!("accelerometer LSB {axis} [µg·s]"),
            c[3 + k],
            MIN_ACCEL_LSB_UG_S,
            MAX_ACCEL_LSB_UG_S,
            line,
        )?;
    }
    Ok(())
}

/// Streams the samples of a PSINS file from any [`BufRead`]: the header is read by
/// [`PsinsReader::new`], then each [`next`](Iterator::next) reads one row. Memory: one line
/// (at most [`MAX_LINE_BYTES`]), whatever the file's size. After an error the iterator ends.
///
/// PSINS rows carry no time: sample `k` ends at `t0_s + (k + 1) ts_s`, so a PSINS stream
/// cannot have a time gap; a sample time past [`MAX_TIME_S`] is a
/// [`LogError::OutOfRange`]. For the same reason a blank line *between* sample rows is a
/// [`LogError::BadLine`] naming it (a lost row would shift every later sample's time without
/// a word); blank lines before the first sample row (the real record has one after its
/// comment block) and after the last one are skipped, as are `%` comment lines anywhere. A
/// UTF-8 byte-order mark at the start of the file is skipped.
pub struct PsinsReader<R: BufRead> {
    src: R,
    header: PsinsHeader,
    line_buf: Vec<u8>,
    /// 1-based number of the last line read.
    line: usize,
    samples: u64,
    bytes_read: u64,
    done: bool,
    /// A blank line met after the first sample row: an error if another row follows.
    blank_line: Option<usize>,
}

impl PsinsReader<BufReader<File>> {
    /// Opens `path` and reads its header.
    pub fn open(path: impl AsRef<Path>) -> Result<Self, LogError> {
        let path = path.as_ref();
        let f = File::open(path).map_err(|e| LogError::io(path, &e))?;
        Self::new(BufReader::with_capacity(1 << 16, f)).map_err(|e| match e {
            LogError::Io { message, .. } => LogError::Io {
                path: path.display().to_string(),
                message,
            },
            e => e,
        })
    }
}

/// One line from `src` into `buf` (without the newline), at most [`MAX_LINE_BYTES`]; `false`
/// at the end of the input.
pub(crate) fn read_line<R: BufRead>(
    src: &mut R,
    buf: &mut Vec<u8>,
    lineno: usize,
    bytes_read: &mut u64,
) -> Result<bool, LogError> {
    buf.clear();
    let limit = MAX_LINE_BYTES as u64 + 1;
    let n = src
        .by_ref()
        .take(limit)
        .read_until(b'\n', buf)
        .map_err(|e| LogError::Io {
            path: format!("line {lineno}"),
            message: e.to_string(),
        })?;
    *bytes_read += n as u64;
    if n == 0 {
        return Ok(false);
    }
    if buf.last() == Some(&b'\n') {
        buf.pop();
    } else if buf.len() > MAX_LINE_BYTES {
        return Err(LogError::LineTooLong {
            line: lineno,
            limit: MAX_LINE_BYTES,
        });
    }
    Ok(true)
}

/// The UTF-8 byte-order mark some editors put at the start of a text file.
pub(crate) const BOM: &[u8] = b"\xEF\xBB\xBF";

/// The trimmed text of a line, or `None` for a blank or comment line.
fn content(raw: &[u8], lineno: usize) -> Result<Option<&str>, LogError> {
    let raw = if lineno == 1 {
        raw.strip_prefix(BOM).unwrap_or(raw)
    } else {
        raw
    };
    let line = std::str::from_utf8(raw)
        .map_err(|e| LogError::BadLine {
            line: lineno,
            reason: format!("not UTF-8 text: {e}"),
        })?
        .trim();
    Ok((!line.is_empty() && !line.starts_with('%')).then_some(line))
}

impl<R: BufRead> PsinsReader<R> {
    /// Reads the header rows from `src`.
    pub fn new(mut src: R) -> Result<Self, LogError> {
        let mut rows: Vec<Vec<f64>> = Vec::with_capacity(3);
        let mut buf = Vec::new();
        let (mut line, mut bytes_read) = (0usize, 0u64);
        while rows.len() < 3 {
            line += 1;
            if !read_line(&mut src, &mut buf, line, &mut bytes_read)? {
                if bytes_read == 0 {
                    return Err(LogError::Empty);
                }
                return Err(LogError::BadLine {
                    line,
                    reason: format!("the file ends after {} of the 3 header rows", rows.len()),
                });
            }
            let Some(text) = content(&buf, line)? else {
                continue;
            };
            let what = match rows.len() {
                0 => "header row 1 (pitch roll yaw [deg], VE VN VU [m/s])",
                1 => "header row 2 (lat lon [deg], h [m], t0 [s], ts [ms], g [m/s²])",
                _ => "header row 3 (gyro LSB x3 [arcsec], accelerometer LSB x3 [µg·s])",
            };
            let v = numbers(text, 6, line, what)?;
            if rows.len() == 1 {
                check_site_row(&v, line)?;
            }
            if rows.len() == 2 {
                check_lsb_row(&v, line)?;
            }
            rows.push(v);
        }
        let (a, b, c) = (&rows[0], &rows[1], &rows[2]);
        let g = b[5];
        let header = PsinsHeader {
            pitch_roll_yaw0_rad: Vector3::new(a[0], a[1], a[2]) * DEG,
            velocity0_enu_m_s: Vector3::new(a[3], a[4], a[5]),
            latitude_rad: b[0] * DEG,
            longitude_rad: b[1] * DEG,
            height_m: b[2],
            t0_s: b[3],
            ts_s: b[4] * 1e-3,
            g_m_s2: g,
            gyro_lsb_rad: Vector3::new(c[0], c[1], c[2]) * ARCSEC,
            accel_lsb_m_s: Vector3::new(c[3], c[4], c[5]) * (1e-6 * g),
        };
        Ok(PsinsReader {
            src,
            header,
            line_buf: buf,
            line,
            samples: 0,
            bytes_read,
            done: false,
            blank_line: None,
        })
    }

    /// The header.
    pub fn header(&self) -> &PsinsHeader {
        &self.header
    }

    /// Bytes of the input consumed so far (for progress).
    pub fn bytes_read(&self) -> u64 {
        self.bytes_read
    }

    fn next_sample(&mut self) -> Result<Option<ImuSample>, LogError> {
        loop {
            self.line += 1;
            let lineno = self.line;
            if !read_line(
                &mut self.src,
                &mut self.line_buf,
                lineno,
                &mut self.bytes_read,
            )? {
                return Ok(None);
            }
            let Some(text) = content(&self.line_buf, lineno)? else {
                let blank = self.line_buf.iter().all(u8::is_ascii_whitespace);
                if blank && self.samples > 0 && self.blank_line.is_none() {
                    self.blank_line = Some(lineno);
                }
                continue;
            };
            if let Some(blank) = self.blank_line {
                return Err(LogError::BadLine {
                    line: blank,
                    reason: "a blank line between sample rows: PSINS rows carry no time, so a \
                             lost row would shift every later sample; remove the line if no \
                             sample is missing there, else split the record at it"
                        .into(),
                });
            }
            let v = numbers(text, 6, lineno, "sample row (dtheta x3, dv x3)")?;
            let h = &self.header;
            let t_s = h.t0_s + (self.samples as f64 + 1.0) * h.ts_s;
            if t_s > MAX_TIME_S {
                return Err(LogError::OutOfRange {
                    field: format!("time [s] of sample {}", self.samples),
                    value: t_s,
                    min: MIN_TIME_S,
                    max: MAX_TIME_S,
                    line: Some(lineno),
                });
            }
            let s = ImuSample {
                t_s,
                dt_s: h.ts_s,
                dtheta_rad: Vector3::new(v[0], v[1], v[2]).component_mul(&h.gyro_lsb_rad),
                dv_m_s: Vector3::new(v[3], v[4], v[5]).component_mul(&h.accel_lsb_m_s),
            };
            // Refused here, not by the command that later reads a converted log.
            crate::recording::check_read_sample(&s, self.samples, lineno as u64)?;
            self.samples += 1;
            return Ok(Some(s));
        }
    }
}

impl<R: BufRead> Iterator for PsinsReader<R> {
    type Item = Result<ImuSample, LogError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.done {
            return None;
        }
        let r = self.next_sample().transpose();
        if !matches!(r, Some(Ok(_))) {
            self.done = true;
        }
        r
    }
}

/// Reads a PSINS `.imu` file whole (the samples are kept; [`PsinsReader`] streams them).
pub fn read_psins(path: impl AsRef<Path>) -> Result<PsinsRecording, LogError> {
    collect(PsinsReader::open(path)?)
}

/// Parses the text of a PSINS `.imu` file.
pub fn parse_psins(bytes: &[u8]) -> Result<PsinsRecording, LogError> {
    collect(PsinsReader::new(bytes)?)
}

/// Reads a PSINS recording whole from any [`BufRead`]. The samples are kept in a vector
/// grown fallibly: a record larger than the memory is [`LogError::OutOfMemory`], not an
/// abort.
pub fn read_psins_from<R: BufRead>(src: R) -> Result<PsinsRecording, LogError> {
    collect(PsinsReader::new(src)?)
}

fn collect<R: BufRead>(r: PsinsReader<R>) -> Result<PsinsRecording, LogError> {
    let header = *r.header();
    let mut samples = Vec::new();
    for s in r {
        try_push(&mut samples, s?, "the samples of a PSINS record")?;
    }
    Ok(PsinsRecording { header, samples })
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "% comment\n\n0 0 -90.6 0 0 0\n34.2 108.9 380 0 10 9.78\n\
0.1 0.1 0.1 125 125 125\n0 0 2 0 0 80\n1 -1 7 0 2 80\n";

    #[test]
    fn parses_header_and_rows() {
        let r = parse_psins(TEXT.as_bytes()).unwrap();
        assert_eq!(r.samples.len(), 2);
        assert!((r.header.ts_s - 0.01).abs() < 1e-15);
        assert!((r.samples[1].t_s - 0.02).abs() < 1e-15);
        let f = r.samples[0].dv_m_s.z / r.samples[0].dt_s;
        assert!((f - 80.0 * 125e-6 * 9.78 / 0.01).abs() < 1e-12);
    }

    #[test]
    fn bad_row_names_its_line() {
        let text = TEXT.replace("1 -1 7 0 2 80", "1 -1 x 0 2 80");
        match parse_psins(text.as_bytes()) {
            Err(LogError::BadLine { line: 7, .. }) => {}
            other => panic!("{other:?}"),
        }
        match parse_psins(b"0 0 0\n") {
            Err(LogError::BadLine { line: 1, .. }) => {}
            other => panic!("{other:?}"),
        }
    }
}
