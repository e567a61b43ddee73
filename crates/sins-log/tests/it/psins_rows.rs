//! Issue 29 (PSINS): a byte-order mark, blank rows, LSBs out of range, long lines and
//! records larger than the memory — each read or refused with a typed error naming the line.

use std::io::{BufRead, Read};

use sins_log::psins::{parse_psins, read_psins_from, MAX_LINE_BYTES};
use sins_log::LogError;

const HEAD: &str = "% a PSINS record\n\n0 0 -90.6 0 0 0\n34.2 108.9 380 0 10 9.78\n\
                    0.1 0.1 0.1 125 125 125\n";

fn rows(n: usize) -> String {
    (0..n).map(|k| format!("{} -1 7 0 2 80\n", k % 5)).collect()
}

#[test]
fn a_byte_order_mark_is_skipped() {
    let text = format!("{HEAD}{}", rows(3));
    let plain = parse_psins(text.as_bytes()).unwrap();
    let with_bom = parse_psins(format!("\u{feff}{text}").as_bytes()).unwrap();
    assert_eq!(with_bom, plain);
    // Also when the first line is a header row, not a comment.
    let bare = text.trim_start_matches("% a PSINS record\n\n");
    assert_eq!(
        parse_psins(format!("\u{feff}{bare}").as_bytes()).unwrap(),
        plain
    );
    // A mark anywhere else is not skipped.
    let late = format!("{HEAD}\u{feff}{}", rows(1));
    assert!(matches!(
        parse_psins(late.as_bytes()),
        Err(LogError::BadLine { line: 6, .. })
    ));
}

#[test]
fn a_blank_line_between_rows_names_its_line() {
    // Lines: 1 comment, 2 blank, 3-5 header, 6-7 rows, 8 blank, 9 row.
    let text = format!("{HEAD}{}\n{}", rows(2), rows(1));
    match parse_psins(text.as_bytes()) {
        Err(e @ LogError::BadLine { line: 8, .. }) => {
            assert!(e.to_string().contains("blank line"), "{e}");
        }
        other => panic!("{other:?}"),
    }
    // Whitespace only, CRLF: the same.
    let text = format!("{HEAD}{} \r\n{}", rows(2), rows(1));
    assert!(matches!(
        parse_psins(text.as_bytes()),
        Err(LogError::BadLine { line: 8, .. })
    ));
}

#[test]
fn blank_lines_before_the_rows_and_at_the_end_are_allowed() {
    let text = format!("{HEAD}\n\n{}\n\n \n", rows(4));
    assert_eq!(parse_psins(text.as_bytes()).unwrap().samples.len(), 4);
    // A comment between rows is not a row.
    let text = format!("{HEAD}{}% pause\n{}", rows(2), rows(2));
    assert_eq!(parse_psins(text.as_bytes()).unwrap().samples.len(), 4);
}

#[test]
fn lsbs_out_of_range_are_refused_naming_the_axis() {
    for (bad, field) in [
        ("0 0.1 0.1 125 125 125", "gyro LSB x"),
        ("0.1 -0.1 0.1 125 125 125", "gyro LSB y"),
        ("0.1 0.1 1e300 125 125 125", "gyro LSB z"),
        ("0.1 0.1 0.1 0 125 125", "accelerometer LSB x"),
        ("0.1 0.1 0.1 125 -3 125", "accelerometer LSB y"),
        ("0.1 0.1 0.1 125 125 1e300", "accelerometer LSB z"),
    ] {
        let text = HEAD.replace("0.1 0.1 0.1 125 125 125", bad) + &rows(1);
        let e = parse_psins(text.as_bytes()).unwrap_err();
        match &e {
            LogError::OutOfRange {
                field: f,
                line: Some(5),
                ..
            } => assert!(f.starts_with(field), "{f}"),
            other => panic!("{bad}: {other:?}"),
        }
        // No 300-digit number in the message.
        let msg = e.to_string();
        assert!(msg.len() < 160, "{msg}");
    }
}

#[test]
fn a_long_line_is_not_echoed() {
    let long = "7 ".repeat(200_000); // 400 KB
    let text = format!("{HEAD}{long}\n");
    let e = parse_psins(text.as_bytes()).unwrap_err();
    assert_eq!(
        e,
        LogError::LineTooLong {
            line: 6,
            limit: MAX_LINE_BYTES
        }
    );
    assert!(e.to_string().len() < 100);
    // A long row within the limit but with the wrong count of numbers: a short message too.
    let text = format!("{HEAD}{}\n", "7 ".repeat(30_000));
    let msg = parse_psins(text.as_bytes()).unwrap_err().to_string();
    assert!(msg.len() < 160, "{msg}");
}

/// An endless PSINS record: the header, then rows forever.
struct Endless {
    head: Vec<u8>,
    at: usize,
    row: &'static [u8],
}

impl Read for Endless {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.fill_buf()?.len().min(buf.len());
        buf[..n].copy_from_slice(&self.fill_buf()?[..n]);
        self.consume(n);
        Ok(n)
    }
}

impl BufRead for Endless {
    fn fill_buf(&mut self) -> std::io::Result<&[u8]> {
        if self.at < self.head.len() {
            Ok(&self.head[self.at..])
        } else {
            let k = (self.at - self.head.len()) % self.row.len();
            Ok(&self.row[k..])
        }
    }
    fn consume(&mut self, n: usize) {
        self.at += n;
    }
}

/// Runs the test `name` of this binary again under an address-space cap of `cap_kb`
/// (`ulimit -v`), with `SINS_LOG_UNDER_CAP` set; true when that run passed.
#[cfg(target_os = "linux")]
pub(crate) fn passes_under_cap(name: &str, cap_kb: u64) -> bool {
    let exe = std::env::current_exe().unwrap();
    let out = std::process::Command::new("sh")
        .arg("-c")
        .arg(format!("ulimit -v {cap_kb} && exec \"$0\" \"$@\""))
        .arg(exe)
        .args(["--exact", name, "--test-threads=1", "--nocapture"])
        .env("SINS_LOG_UNDER_CAP", "1")
        .output()
        .unwrap();
    let text =
        String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    assert!(text.contains("1 passed"), "under the cap: {text}");
    out.status.success()
}

#[cfg(target_os = "linux")]
#[test]
fn a_record_larger_than_the_memory_is_a_typed_error() {
    if std::env::var_os("SINS_LOG_UNDER_CAP").is_none() {
        assert!(passes_under_cap(
            "psins_rows::a_record_larger_than_the_memory_is_a_typed_error",
            600_000
        ));
        return;
    }
    // Under a 600-MB cap: the samples (56 bytes each) outgrow the memory after some millions.
    let src = Endless {
        head: HEAD.as_bytes().to_vec(),
        at: 0,
        row: b"1 -1 7 0 2 80\n",
    };
    match read_psins_from(src) {
        Err(LogError::OutOfMemory { what, bytes }) => {
            assert!(what.contains("PSINS"));
            assert!(bytes > 100 << 20, "{bytes}");
        }
        other => panic!("{:?}", other.map(|r| r.samples.len())),
    }
}
