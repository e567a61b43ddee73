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

use std::path::Path;

use nalgebra::Vector3;
use sins_core::units::{ARCSEC, DEG};

use crate::error::LogError;
use crate::ImuSample;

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

/// Reads a PSINS `.imu` file.
pub fn read_psins(path: impl AsRef<Path>) -> Result<PsinsRecording, LogError> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|e| LogError::io(path, &e))?;
    parse_psins(&bytes)
}

/// Parses the text of a PSINS `.imu` file.
pub fn parse_psins(bytes: &[u8]) -> Result<PsinsRecording, LogError> {
    if bytes.is_empty() {
        return Err(LogError::Empty);
    }
    let mut header_rows: Vec<Vec<f64>> = Vec::with_capacity(3);
    let mut header: Option<PsinsHeader> = None;
    let mut samples = Vec::new();
    for (i, raw) in bytes.split(|&b| b == b'\n').enumerate() {
        let lineno = i + 1;
        let line = std::str::from_utf8(raw)
            .map_err(|e| LogError::BadLine {
                line: lineno,
                reason: format!("not UTF-8 text: {e}"),
            })?
            .trim();
        if line.is_empty() || line.starts_with('%') {
            continue;
        }
        let Some(h) = header else {
            let (n, what) = match header_rows.len() {
                0 => (6, "header row 1 (pitch roll yaw [deg], VE VN VU [m/s])"),
                1 => (
                    6,
                    "header row 2 (lat lon [deg], h [m], t0 [s], ts [ms], g [m/s²])",
                ),
                _ => (
                    6,
                    "header row 3 (gyro LSB x3 [arcsec], accelerometer LSB x3 [µg·s])",
                ),
            };
            header_rows.push(numbers(line, n, lineno, what)?);
            if header_rows.len() == 3 {
                let (a, b, c) = (&header_rows[0], &header_rows[1], &header_rows[2]);
                if !(b[4] > 0.0) || !(b[5] > 0.0) {
                    return Err(LogError::BadLine {
                        line: lineno - 1,
                        reason: format!("ts = {} ms and g = {} must be positive", b[4], b[5]),
                    });
                }
                let g = b[5];
                header = Some(PsinsHeader {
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
                });
            }
            continue;
        };
        let v = numbers(line, 6, lineno, "sample row (dtheta x3, dv x3)")?;
        let k = samples.len() as f64;
        samples.push(ImuSample {
            t_s: h.t0_s + (k + 1.0) * h.ts_s,
            dt_s: h.ts_s,
            dtheta_rad: Vector3::new(v[0], v[1], v[2]).component_mul(&h.gyro_lsb_rad),
            dv_m_s: Vector3::new(v[3], v[4], v[5]).component_mul(&h.accel_lsb_m_s),
        });
    }
    let header = header.ok_or_else(|| LogError::BadLine {
        line: bytes.split(|&b| b == b'\n').count(),
        reason: format!(
            "the file ends after {} of the 3 header rows",
            header_rows.len()
        ),
    })?;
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
