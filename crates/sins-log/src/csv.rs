//! IMU recordings as CSV text: a header row naming the columns, then one row per sample.
//!
//! The options ([`CsvOptions`]) name the file's own headers for accelerometer x, y, z and
//! gyro x, y, z, in that order, optionally preceded by a time column \[s\]; without a time
//! column the sample rate is given ([`CsvOptions::rate_hz`]). Every other column is ignored
//! (and may hold text). The units are per sensor: [`AccelUnit`] `m/s2 | g | counts:SCALE[:OFFSET]`
//! and [`GyroUnit`] `rad/s | deg/s | counts:SCALE[:OFFSET]`, SCALE being counts per SI unit
//! and OFFSET the count of zero (unsigned ADC counts): `value_SI = (counts − OFFSET) / SCALE`.
//! The values are rates and specific forces by default, increments with
//! [`CsvOptions::increments`] (then `rad/s` reads as rad, `deg/s` as deg, `m/s2` as m/s, `g`
//! as g·s).
//!
//! The defaults read imucal's sessions as they are: columns `acc_x, acc_y, acc_z, gyr_x,
//! gyr_y, gyr_z`, accelerometer in m/s², gyro in deg/s, rates (imucal's files have no time
//! column: its example session is 102.4 Hz, to be given as the rate).
//!
//! How rows become [`ImuSample`]s (Δθ, Δv over (t − dt, t]):
//! - without a time column, row k (0-based) ends at `t_s = (k + 1) / rate`, `dt_s = 1 / rate`;
//! - with one, `t_s` is the row's time and `dt_s` the interval since the previous row (the
//!   first row takes the second's interval), as the MCAP reader does for `sensor_msgs/msg/Imu`;
//! - rates: Δθ = ω·dt, Δv = f·dt; increments: taken as they are.
//!
//! Streaming and bounded: [`CsvReader`] reads one line at a time, at most
//! [`MAX_LINE_BYTES`](crate::psins::MAX_LINE_BYTES) long. A bad row is a
//! [`LogError::BadLine`] with its line number, a time that does not increase
//! [`LogError::TimeBackwards`], a blank line between rows a `BadLine` too (a lost row would
//! shift every later time when the rate gives them); blank lines at the end are skipped.
//! Fields are separated by commas; spaces around a field and double quotes around a header
//! are removed; a UTF-8 byte-order mark is skipped.
//!
//! # Examples
//!
//! ```
//! use sins_log::csv::{parse_csv, AccelUnit, CsvOptions, GyroUnit};
//! use sins_core::units::{DEG, G0};
//!
//! let text = "n,acc_x,acc_y,acc_z,gyr_x,gyr_y,gyr_z\n\
//!             0,0.0,0.0,9.81,0.0,0.0,10.0\n\
//!             1,0.0,0.0,9.81,0.0,0.0,10.0\n";
//! let opts = CsvOptions { rate_hz: Some(100.0), ..CsvOptions::default() };
//! let s = parse_csv(text.as_bytes(), &opts)?;
//! assert_eq!(s.len(), 2);
//! assert!((s[1].t_s - 0.02).abs() < 1e-15);
//! assert!((s[0].dtheta_rad.z - 10.0 * DEG * 0.01).abs() < 1e-15);
//!
//! // Raw counts of a 16-bit accelerometer at ±2 g (16384 counts per g) and a gyro at
//! // 131 counts per deg/s, with a time column:
//! let text = "t,ax,ay,az,gx,gy,gz\n0.01,0,0,16384,0,0,131\n0.02,0,0,16384,0,0,131\n";
//! let opts = CsvOptions {
//!     columns: "t,ax,ay,az,gx,gy,gz".parse()?,
//!     accel_unit: format!("counts:{}", 16384.0 / G0).parse::<AccelUnit>()?,
//!     gyro_unit: format!("counts:{}", 131.0 * DEG.recip() ).parse::<GyroUnit>()?,
//!     ..CsvOptions::default()
//! };
//! let s = parse_csv(text.as_bytes(), &opts)?;
//! assert!((s[0].specific_force_m_s2().z - G0).abs() < 1e-12);
//! assert!((s[1].rate_rad_s().z - DEG).abs() < 1e-12);
//! # Ok::<(), sins_log::LogError>(())
//! ```

use std::fmt;
use std::fs::File;
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::str::FromStr;

use nalgebra::Vector3;
use sins_core::units::{DEG, G0};

use crate::error::{excerpt, num, try_push, LogError};
use crate::psins::{read_line, BOM, MAX_SAMPLE_PERIOD_S, MIN_SAMPLE_PERIOD_S};
use crate::{check_time_range, ImuSample};

/// Largest SCALE of a `counts:` unit \[counts per SI unit\]: beyond it a count is no sensor.
pub const MAX_COUNTS_SCALE: f64 = 1e12;
/// Largest |OFFSET| of a `counts:` unit \[counts\].
pub const MAX_COUNTS_OFFSET: f64 = 1e15;

fn bad_unit(option: &'static str, reason: impl Into<String>) -> LogError {
    LogError::BadOption {
        option,
        reason: reason.into(),
    }
}

/// `counts:SCALE[:OFFSET]` → (scale, offset).
fn parse_counts(option: &'static str, rest: &str) -> Result<(f64, f64), LogError> {
    let mut parts = rest.split(':');
    let num = |p: Option<&str>, what: &str, default: Option<f64>| -> Result<f64, LogError> {
        match (p.map(str::trim), default) {
            (None, Some(d)) => Ok(d),
            (None, None) => Err(bad_unit(option, format!("counts: needs a {what}"))),
            (Some(t), _) => t.parse::<f64>().map_err(|_| {
                bad_unit(
                    option,
                    format!("counts: {what} {} is not a number", excerpt(t)),
                )
            }),
        }
    };
    let scale = num(parts.next(), "SCALE (counts per SI unit)", None)?;
    let offset = num(parts.next(), "OFFSET (the count of zero)", Some(0.0))?;
    if parts.next().is_some() {
        return Err(bad_unit(
            option,
            "counts:SCALE[:OFFSET] has at most two numbers",
        ));
    }
    if !(scale.is_finite() && scale > 0.0 && scale <= MAX_COUNTS_SCALE) {
        return Err(bad_unit(
            option,
            format!(
                "counts: SCALE = {} is outside (0, {}] counts per SI unit",
                num_str(scale),
                num_str(MAX_COUNTS_SCALE)
            ),
        ));
    }
    if !(offset.is_finite() && offset.abs() <= MAX_COUNTS_OFFSET) {
        return Err(bad_unit(
            option,
            format!(
                "counts: OFFSET = {} is outside [-{m}, {m}]",
                num_str(offset),
                m = num_str(MAX_COUNTS_OFFSET)
            ),
        ));
    }
    Ok((scale, offset))
}

fn num_str(x: f64) -> String {
    num(x)
}

/// The unit of the accelerometer columns.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum AccelUnit {
    /// m/s² (`m/s2`, also `m/s^2`, `m/s²`); m/s for increments.
    #[default]
    MetersPerS2,
    /// Standard gravity, [`G0`] = 9.80665 m/s² (`g`); g·s for increments.
    G,
    /// Raw counts (`counts:SCALE[:OFFSET]`): `(counts − offset) / scale` m/s².
    Counts {
        /// Counts per m/s² (per m/s for increments).
        scale: f64,
        /// The count of zero.
        offset: f64,
    },
}

impl AccelUnit {
    /// The value in SI units (m/s², or m/s for increments).
    pub fn to_si(&self, x: f64) -> f64 {
        match *self {
            AccelUnit::MetersPerS2 => x,
            AccelUnit::G => x * G0,
            AccelUnit::Counts { scale, offset } => (x - offset) / scale,
        }
    }
}

impl FromStr for AccelUnit {
    type Err = LogError;
    fn from_str(s: &str) -> Result<Self, LogError> {
        let t = s.trim();
        match t.to_ascii_lowercase().as_str() {
            "m/s2" | "m/s^2" | "m/s²" | "m/s/s" => Ok(AccelUnit::MetersPerS2),
            "g" => Ok(AccelUnit::G),
            l if l.starts_with("counts:") => {
                let (scale, offset) = parse_counts("accel unit", &t["counts:".len()..])?;
                Ok(AccelUnit::Counts { scale, offset })
            }
            _ => Err(bad_unit(
                "accel unit",
                format!(
                    "{} is not one of m/s2, g, counts:SCALE[:OFFSET]",
                    excerpt(t)
                ),
            )),
        }
    }
}

impl fmt::Display for AccelUnit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            AccelUnit::MetersPerS2 => write!(f, "m/s2"),
            AccelUnit::G => write!(f, "g"),
            AccelUnit::Counts { scale, offset } => write!(f, "counts:{scale}:{offset}"),
        }
    }
}

/// The unit of the gyro columns.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum GyroUnit {
    /// rad/s (`rad/s`); rad for increments.
    RadPerS,
    /// deg/s (`deg/s`, also `dps`, `°/s`); deg for increments. imucal's unit, the default.
    #[default]
    DegPerS,
    /// Raw counts (`counts:SCALE[:OFFSET]`): `(counts − offset) / scale` rad/s.
    Counts {
        /// Counts per rad/s (per rad for increments).
        scale: f64,
        /// The count of zero.
        offset: f64,
    },
}

impl GyroUnit {
    /// The value in SI units (rad/s, or rad for increments).
    pub fn to_si(&self, x: f64) -> f64 {
        match *self {
            GyroUnit::RadPerS => x,
            GyroUnit::DegPerS => x * DEG,
            GyroUnit::Counts { scale, offset } => (x - offset) / scale,
        }
    }
}

impl FromStr for GyroUnit {
    type Err = LogError;
    fn from_str(s: &str) -> Result<Self, LogError> {
        let t = s.trim();
        match t.to_ascii_lowercase().as_str() {
            "rad/s" => Ok(GyroUnit::RadPerS),
            "deg/s" | "dps" | "°/s" => Ok(GyroUnit::DegPerS),
            l if l.starts_with("counts:") => {
                let (scale, offset) = parse_counts("gyro unit", &t["counts:".len()..])?;
                Ok(GyroUnit::Counts { scale, offset })
            }
            _ => Err(bad_unit(
                "gyro unit",
                format!(
                    "{} is not one of rad/s, deg/s, counts:SCALE[:OFFSET]",
                    excerpt(t)
                ),
            )),
        }
    }
}

impl fmt::Display for GyroUnit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            GyroUnit::RadPerS => write!(f, "rad/s"),
            GyroUnit::DegPerS => write!(f, "deg/s"),
            GyroUnit::Counts { scale, offset } => write!(f, "counts:{scale}:{offset}"),
        }
    }
}

/// The headers of the columns to read: accelerometer x, y, z and gyro x, y, z, optionally
/// preceded by the time \[s\]. Parsed from a comma-separated list of six or seven names.
#[derive(Debug, Clone, PartialEq)]
pub struct CsvColumns {
    /// The time column's header, if the file has one.
    pub time: Option<String>,
    /// Accelerometer x, y, z.
    pub accel: [String; 3],
    /// Gyro x, y, z.
    pub gyro: [String; 3],
}

impl Default for CsvColumns {
    /// imucal's headers, without a time column.
    fn default() -> Self {
        let s = |x: &str| x.to_string();
        CsvColumns {
            time: None,
            accel: [s("acc_x"), s("acc_y"), s("acc_z")],
            gyro: [s("gyr_x"), s("gyr_y"), s("gyr_z")],
        }
    }
}

impl FromStr for CsvColumns {
    type Err = LogError;
    fn from_str(s: &str) -> Result<Self, LogError> {
        let names: Vec<String> = s.split(',').map(|n| unquote(n).to_string()).collect();
        if names.iter().any(String::is_empty) {
            return Err(bad_unit("columns", "an empty column name"));
        }
        let (time, rest) = match names.len() {
            6 => (None, &names[..]),
            7 => (Some(names[0].clone()), &names[1..]),
            n => {
                return Err(bad_unit(
                    "columns",
                    format!(
                        "{n} names; expected accel x,y,z and gyro x,y,z (6), optionally preceded \
                         by the time column (7)"
                    ),
                ))
            }
        };
        let c = CsvColumns {
            time,
            accel: [rest[0].clone(), rest[1].clone(), rest[2].clone()],
            gyro: [rest[3].clone(), rest[4].clone(), rest[5].clone()],
        };
        let all = c.names();
        for (i, a) in all.iter().enumerate() {
            if all[..i].contains(a) {
                return Err(bad_unit(
                    "columns",
                    format!("{} is named twice", excerpt(a)),
                ));
            }
        }
        Ok(c)
    }
}

impl fmt::Display for CsvColumns {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.names().join(","))
    }
}

impl CsvColumns {
    /// The names in order: time (if any), accel x, y, z, gyro x, y, z.
    pub fn names(&self) -> Vec<&str> {
        self.time
            .iter()
            .chain(self.accel.iter())
            .chain(self.gyro.iter())
            .map(String::as_str)
            .collect()
    }
}

/// How to read a CSV recording. The default reads imucal's files given the rate.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CsvOptions {
    /// The columns to read.
    pub columns: CsvColumns,
    /// The sample rate \[Hz\] when there is no time column (refused with one).
    pub rate_hz: Option<f64>,
    /// The unit of the accelerometer columns.
    pub accel_unit: AccelUnit,
    /// The unit of the gyro columns.
    pub gyro_unit: GyroUnit,
    /// The columns hold increments (Δv, Δθ over each row's interval), not rates.
    pub increments: bool,
}

impl CsvOptions {
    fn period_s(&self) -> Result<Option<f64>, LogError> {
        match (self.columns.time.is_some(), self.rate_hz) {
            (true, Some(_)) => Err(bad_unit(
                "rate [Hz]",
                "the file's time column gives the sample times: give either a time column or a \
                 rate, not both",
            )),
            (true, None) => Ok(None),
            (false, None) => Err(bad_unit(
                "rate [Hz]",
                "the columns name no time column: give the sample rate",
            )),
            (false, Some(r)) => {
                let (lo, hi) = (1.0 / MAX_SAMPLE_PERIOD_S, 1.0 / MIN_SAMPLE_PERIOD_S);
                if !(lo..=hi).contains(&r) {
                    return Err(bad_unit(
                        "rate [Hz]",
                        format!("{} is outside [{}, {}]", num(r), num(lo), num(hi)),
                    ));
                }
                Ok(Some(1.0 / r))
            }
        }
    }
}

/// A header cell or a column name without spaces and double quotes.
fn unquote(s: &str) -> &str {
    let t = s.trim();
    t.strip_prefix('"')
        .and_then(|u| u.strip_suffix('"'))
        .unwrap_or(t)
        .trim()
}

/// One row's values: its time (with a time column) and the accelerometer and gyro values in
/// SI units.
type Row = (Option<f64>, Vector3<f64>, Vector3<f64>);

/// Streams the samples of a CSV recording from any [`BufRead`]: the header row is read by
/// [`CsvReader::new`], then each `next()` reads one row. Memory: one line. After an error the
/// iterator ends.
pub struct CsvReader<R: BufRead> {
    src: R,
    /// Field index of time (if any), accel x, y, z, gyro x, y, z.
    index: Vec<usize>,
    has_time: bool,
    period_s: Option<f64>,
    opts: CsvOptions,
    line_buf: Vec<u8>,
    line: usize,
    rows: u64,
    bytes_read: u64,
    /// With a time column: the previous row's time and SI values, waiting for the next row
    /// to give its interval (the first row).
    pending: Option<(f64, Vector3<f64>, Vector3<f64>)>,
    last_t_s: Option<f64>,
    /// The second row's sample, handed out after the first's.
    queued: Option<ImuSample>,
    /// Samples handed out (and checked) so far.
    checked: u64,
    blank_line: Option<usize>,
    done: bool,
}

impl CsvReader<BufReader<File>> {
    /// Opens `path` and reads its header row.
    pub fn open(path: impl AsRef<Path>, opts: &CsvOptions) -> Result<Self, LogError> {
        let path = path.as_ref();
        let f = File::open(path).map_err(|e| LogError::io(path, &e))?;
        Self::new(BufReader::with_capacity(1 << 16, f), opts)
    }
}

impl<R: BufRead> CsvReader<R> {
    /// Reads the header row of `src` and finds the columns of `opts`.
    pub fn new(mut src: R, opts: &CsvOptions) -> Result<Self, LogError> {
        let period_s = opts.period_s()?;
        let mut buf = Vec::new();
        let mut bytes_read = 0;
        if !read_line(&mut src, &mut buf, 1, &mut bytes_read)? {
            return Err(LogError::Empty);
        }
        let raw = buf.strip_prefix(BOM).unwrap_or(&buf);
        let header = std::str::from_utf8(raw).map_err(|e| LogError::BadLine {
            line: 1,
            reason: format!("the header row is not UTF-8 text: {e}"),
        })?;
        let cells: Vec<&str> = header.split(',').map(unquote).collect();
        let mut index = Vec::with_capacity(7);
        for name in opts.columns.names() {
            match cells.iter().position(|c| *c == name) {
                Some(i) => index.push(i),
                None => {
                    let shown: Vec<String> = cells.iter().take(12).map(|c| excerpt(c)).collect();
                    return Err(LogError::BadLine {
                        line: 1,
                        reason: format!(
                            "the header row has no column {} (it has {}{}); name the file's \
                             columns for accel x,y,z and gyro x,y,z, optionally preceded by time",
                            excerpt(name),
                            shown.join(", "),
                            if cells.len() > 12 { ", …" } else { "" }
                        ),
                    });
                }
            }
        }
        Ok(CsvReader {
            src,
            index,
            has_time: opts.columns.time.is_some(),
            period_s,
            opts: opts.clone(),
            line_buf: buf,
            line: 1,
            rows: 0,
            bytes_read,
            pending: None,
            last_t_s: None,
            queued: None,
            checked: 0,
            blank_line: None,
            done: false,
        })
    }

    /// Bytes of the input consumed so far (for progress).
    pub fn bytes_read(&self) -> u64 {
        self.bytes_read
    }

    /// The values of one row: time (if any) and the six sensor values in SI units.
    fn parse_row(&self, text: &str) -> Result<Row, LogError> {
        let line = self.line;
        let names = self.opts.columns.names();
        let mut v = [0.0f64; 7];
        let fields: Vec<&str> = text.split(',').collect();
        for (k, &i) in self.index.iter().enumerate() {
            let Some(cell) = fields.get(i) else {
                return Err(LogError::BadLine {
                    line,
                    reason: format!(
                        "{} fields, so no column {} (field {})",
                        fields.len(),
                        excerpt(names[k]),
                        i + 1
                    ),
                });
            };
            let cell = cell.trim();
            let x = cell.parse::<f64>().map_err(|_| LogError::BadLine {
                line,
                reason: format!(
                    "column {}: {} is not a number",
                    excerpt(names[k]),
                    excerpt(cell)
                ),
            })?;
            if !x.is_finite() {
                return Err(LogError::BadLine {
                    line,
                    reason: format!("column {}: {} is not finite", excerpt(names[k]), num(x)),
                });
            }
            v[k] = x;
        }
        let (t, s) = if self.has_time {
            (Some(v[0]), &v[1..7])
        } else {
            (None, &v[..6])
        };
        let a = Vector3::new(
            self.opts.accel_unit.to_si(s[0]),
            self.opts.accel_unit.to_si(s[1]),
            self.opts.accel_unit.to_si(s[2]),
        );
        let w = Vector3::new(
            self.opts.gyro_unit.to_si(s[3]),
            self.opts.gyro_unit.to_si(s[4]),
            self.opts.gyro_unit.to_si(s[5]),
        );
        if let Some(bad) = a.iter().chain(w.iter()).find(|x| !x.is_finite()) {
            return Err(LogError::BadLine {
                line,
                reason: format!("a value overflows in SI units ({})", num(*bad)),
            });
        }
        Ok((t, a, w))
    }

    fn sample(&self, t_s: f64, dt_s: f64, a: Vector3<f64>, w: Vector3<f64>) -> ImuSample {
        let (dv_m_s, dtheta_rad) = if self.opts.increments {
            (a, w)
        } else {
            (a * dt_s, w * dt_s)
        };
        ImuSample {
            t_s,
            dt_s,
            dtheta_rad,
            dv_m_s,
        }
    }

    fn next_sample(&mut self) -> Result<Option<ImuSample>, LogError> {
        if let Some(s) = self.queued.take() {
            return Ok(Some(s));
        }
        loop {
            self.line += 1;
            let lineno = self.line;
            if !read_line(
                &mut self.src,
                &mut self.line_buf,
                lineno,
                &mut self.bytes_read,
            )? {
                if let Some((t, _, _)) = self.pending.take() {
                    return Err(LogError::BadLine {
                        line: lineno - 1,
                        reason: format!(
                            "one row alone (at {} s) does not give a sample interval",
                            num(t)
                        ),
                    });
                }
                return Ok(None);
            }
            let text = std::str::from_utf8(&self.line_buf).map_err(|e| LogError::BadLine {
                line: lineno,
                reason: format!("not UTF-8 text: {e}"),
            })?;
            let text = text.trim();
            if text.is_empty() {
                if self.blank_line.is_none() {
                    self.blank_line = Some(lineno);
                }
                continue;
            }
            if let Some(blank) = self.blank_line {
                return Err(LogError::BadLine {
                    line: blank,
                    reason: "a blank line between rows (a lost row?); remove it, or split the \
                             file there if samples are missing"
                        .into(),
                });
            }
            let (t, a, w) = self.parse_row(text)?;
            self.rows += 1;
            let t_s = match (t, self.period_s) {
                (Some(t), _) => t,
                (None, Some(p)) => self.rows as f64 * p,
                (None, None) => unreachable!("checked by period_s"),
            };
            check_time_range(
                t_s,
                || format!("time [s] of row {}", self.rows),
                Some(lineno),
            )?;
            if let Some(prev) = self.last_t_s {
                if t_s <= prev {
                    return Err(LogError::TimeBackwards {
                        line: lineno,
                        previous_s: prev,
                        t_s,
                    });
                }
            }
            let prev = self.last_t_s.replace(t_s);
            match (self.period_s, prev) {
                (Some(p), _) => return Ok(Some(self.sample(t_s, p, a, w))),
                // The first row's interval is unknown: it waits for the second's.
                (None, None) => self.pending = Some((t_s, a, w)),
                (None, Some(prev)) => {
                    let dt = t_s - prev;
                    let s = self.sample(t_s, dt, a, w);
                    if let Some((t0, a0, w0)) = self.pending.take() {
                        self.queued = Some(s);
                        return Ok(Some(self.sample(t0, dt, a0, w0)));
                    }
                    return Ok(Some(s));
                }
            }
        }
    }
}

impl<R: BufRead> Iterator for CsvReader<R> {
    type Item = Result<ImuSample, LogError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.done {
            return None;
        }
        let r = self.next_sample().transpose().map(|r| {
            let s = r?;
            // Refused where it is read, not by the command that later reads a converted log.
            crate::recording::check_read_sample(&s, self.checked, self.line as u64)?;
            self.checked += 1;
            Ok(s)
        });
        if !matches!(r, Some(Ok(_))) {
            self.done = true;
        }
        r
    }
}

/// Reads every sample of a CSV file (see the [module](self) for the format). The samples are
/// kept in a vector grown fallibly ([`LogError::OutOfMemory`] beyond the memory).
pub fn read_csv(path: impl AsRef<Path>, opts: &CsvOptions) -> Result<Vec<ImuSample>, LogError> {
    collect(CsvReader::open(path, opts)?)
}

/// [`read_csv`] on text in memory.
pub fn parse_csv(bytes: &[u8], opts: &CsvOptions) -> Result<Vec<ImuSample>, LogError> {
    collect(CsvReader::new(bytes, opts)?)
}

fn collect<R: BufRead>(r: CsvReader<R>) -> Result<Vec<ImuSample>, LogError> {
    let mut out = Vec::new();
    for s in r {
        try_push(&mut out, s?, "the samples of a CSV record")?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_parse_and_print() {
        assert_eq!("m/s2".parse::<AccelUnit>().unwrap(), AccelUnit::MetersPerS2);
        assert_eq!(" G ".parse::<AccelUnit>().unwrap(), AccelUnit::G);
        assert_eq!(
            "counts:16384:0".parse::<AccelUnit>().unwrap(),
            AccelUnit::Counts {
                scale: 16384.0,
                offset: 0.0
            }
        );
        assert_eq!(
            "counts:131:32768".parse::<GyroUnit>().unwrap(),
            GyroUnit::Counts {
                scale: 131.0,
                offset: 32768.0
            }
        );
        for u in ["m/s2", "g", "counts:2.5:-3"] {
            let a: AccelUnit = u.parse().unwrap();
            assert_eq!(a.to_string().parse::<AccelUnit>().unwrap(), a);
        }
        for bad in [
            "counts:0",
            "counts:-1",
            "counts:1e300",
            "counts:x",
            "counts:1:2:3",
            "ft/s2",
            "counts:",
            "counts:1:inf",
        ] {
            assert!(
                matches!(
                    bad.parse::<AccelUnit>(),
                    Err(LogError::BadOption {
                        option: "accel unit",
                        ..
                    })
                ),
                "{bad}"
            );
        }
        assert!("rad/h".parse::<GyroUnit>().is_err());
        let long = "x".repeat(5000);
        let msg = long.parse::<GyroUnit>().unwrap_err().to_string();
        assert!(msg.len() < 200, "{msg}");
        assert!(
            (GyroUnit::Counts {
                scale: 2.0,
                offset: 10.0
            }
            .to_si(14.0)
                - 2.0)
                .abs()
                < 1e-15
        );
    }

    #[test]
    fn columns_parse() {
        let c: CsvColumns = "t, ax,ay,az,gx,gy,gz".parse().unwrap();
        assert_eq!(c.time.as_deref(), Some("t"));
        assert_eq!(c.gyro[2], "gz");
        assert_eq!(c.to_string(), "t,ax,ay,az,gx,gy,gz");
        assert!("a,b,c".parse::<CsvColumns>().is_err());
        assert!("a,b,c,d,e,a".parse::<CsvColumns>().is_err());
        assert!("a,b,,d,e,f".parse::<CsvColumns>().is_err());
    }
}
