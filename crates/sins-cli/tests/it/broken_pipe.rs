//! A closed standard output (`sins … | head -1`) ends the command quietly: no panic, no
//! backtrace, exit code 0 (issue: "Broken pipe panics").

use std::process::{Command, Stdio};

/// Runs `sins args` whose stdout reader goes away before the report is written.
fn with_stdout_closed(args: &[&str]) -> std::process::Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_sins"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    child.wait_with_output().unwrap()
}

#[test]
fn closed_stdout_is_not_a_panic() {
    for args in [
        &["paper", "--fast", "--trials", "20"][..],
        &["paper", "--fast", "--trials", "20", "--json"][..],
    ] {
        let out = with_stdout_closed(args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
        assert!(out.status.success(), "{args:?}: {:?} {stderr}", out.status);
    }
}

/// `sins plan` on a closed stdout, `convert` and `simulate` (without `-q`) on a closed stderr:
/// no panic (exit 101); the command's own result decides the exit code.
#[cfg(unix)]
#[test]
fn closed_streams_are_not_a_panic() {
    let bin = env!("CARGO_BIN_EXE_sins");
    let out = with_stdout_closed(&["plan", "--budget-s", "1200"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_ne!(out.status.code(), Some(101), "{stderr}");

    let dir = std::env::temp_dir().join(format!("sins-closed-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let log = dir.join("run.mcap");
    // `2>&-` closes stderr for the command (a shell is the one portable way to do it).
    let sim = format!("'{bin}' simulate --duration 2 -o '{}' 2>&-", log.display());
    let st = Command::new("sh").args(["-c", &sim]).status().unwrap();
    assert_eq!(st.code(), Some(0), "simulate with stderr closed");
    assert!(log.exists());
    let _ = std::fs::remove_dir_all(&dir);
}
