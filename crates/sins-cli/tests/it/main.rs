//! The integration tests of sins-cli, one binary with a module per subject.

mod allan_cli;
mod bad_input;
mod batched_trials;
mod broken_pipe;
mod data_safety;
mod docs_examples;
mod driver_logs;
mod gap_in_dwell;
mod gaps_streaming_info;
mod hand_calibration;
mod log_roundtrip;
mod mc_align;
mod mems_joint;
mod method_disagreement;
mod pipeline;
mod plan_cli;
mod plan_mc;
mod plan_poses;
mod quantized_sigma;
mod run;
mod stamp_jitter;
mod text_records;

/// Runs the `sins` binary with `args`.
pub(crate) fn sins_output(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_sins"))
        .args(args)
        .output()
        .expect("the sins binary runs")
}

/// The JSON a successful `sins` run printed.
pub(crate) fn sins_json(args: &[&str]) -> serde_json::Value {
    let out = sins_output(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("JSON on stdout")
}

/// The JSON schema `docs/schemas/<file>`.
pub(crate) fn schema(file: &str) -> serde_json::Value {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../docs/schemas")
        .join(file);
    serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap()
}

/// The object's keys are the schema object's required ones and no others than its properties.
pub(crate) fn check_keys(v: &serde_json::Value, s: &serde_json::Value, what: &str) {
    let o = v
        .as_object()
        .unwrap_or_else(|| panic!("{what} is not an object"));
    for k in s["required"].as_array().unwrap() {
        assert!(o.contains_key(k.as_str().unwrap()), "{what}: missing {k}");
    }
    let allowed = s["properties"].as_object().unwrap();
    for k in o.keys() {
        assert!(allowed.contains_key(k), "{what}: {k} is not in the schema");
    }
}

/// How far each attitude angle of calibration report `b` lies from `a`'s, in units of `a`'s
/// predicted σ (heading, pitch, roll; angles wrapped to ±180°).
pub(crate) fn attitude_moved_sigma(a: &serde_json::Value, b: &serde_json::Value) -> [f64; 3] {
    let (ea, eb) = (&a["heading_pitch_roll_deg"], &b["heading_pitch_roll_deg"]);
    let sigma = &a["predicted_error_std_arcmin"];
    std::array::from_fn(|i| {
        let d =
            (ea[i].as_f64().unwrap() - eb[i].as_f64().unwrap() + 180.0).rem_euclid(360.0) - 180.0;
        (d * 60.0).abs() / sigma[i].as_f64().unwrap()
    })
}
