//! Issue 15: `sins simulate` of an absurd scenario or a run beyond the sample budget is a
//! clear error before anything is written, not a run until killed.

use std::process::Command;

fn sins(args: &[&str]) -> (bool, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_sins"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn simulate_refuses_a_run_beyond_max_samples() {
    let dir = std::env::temp_dir().join(format!("sins-bad-input-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("run.mcap");
    let out = out.to_str().unwrap();
    // The paper's schedule is about 64 000 samples at 100 Hz.
    let (ok, err) = sins(&["simulate", "-q", "-o", out, "--max-samples", "1000"]);
    assert!(!ok, "{err}");
    assert!(err.contains("budget of 1000"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    // A --duration within the budget is fine.
    let (ok, err) = sins(&[
        "simulate",
        "-q",
        "-o",
        out,
        "--max-samples",
        "1000",
        "--duration",
        "5",
    ]);
    assert!(ok, "{err}");
    // A rate far beyond the budget's reach is refused by validation, in a short message.
    let (ok, err) = sins(&["simulate", "-q", "-o", out, "--rate", "1e300"]);
    assert!(
        !ok && err.contains("sample_rate_hz") && err.len() < 300,
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Negative numbers are values (the southern hemisphere without `=`); thread and trial counts
/// follow one rule with the Python bindings (`sins_lab::limits`).
#[test]
fn negative_values_and_one_rule_for_sizes() {
    let doc = crate::sins_json(&[
        "plan",
        "--budget-s",
        "1200",
        "--latitude-deg",
        "-33",
        "--json",
    ]);
    let text = doc.to_string();
    assert!(text.contains("\"latitude_deg\":-33.0"), "{text}");
    for bad in [
        &["mc", "--threads", "0", "--trials", "10"][..],
        &["mc", "--threads", "100000", "--trials", "10"][..],
        &["mc", "--trials", "1000000000000"][..],
        &["paper", "--trials", "1000000000"][..],
    ] {
        let (ok, err) = sins(bad);
        assert!(!ok, "{bad:?} accepted");
        assert!(
            err.contains("expected 1..=") || err.contains("expected 0..="),
            "{bad:?}: {err}"
        );
        assert!(!err.contains("panicked"), "{err}");
    }
}
