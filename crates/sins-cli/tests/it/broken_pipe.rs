//! A closed standard output (`sins … | head -1`) ends the command quietly: no panic, no
//! backtrace, exit code 0 (issue: "Broken pipe panics").

use std::process::{Command, Stdio};

#[test]
fn closed_stdout_is_not_a_panic() {
    for args in [
        &["paper", "--fast", "--trials", "20"][..],
        &["paper", "--fast", "--trials", "20", "--json"][..],
    ] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_sins"))
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // The reader goes away before the report is written.
        drop(child.stdout.take());
        let out = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
        assert!(out.status.success(), "{args:?}: {:?} {stderr}", out.status);
    }
}
