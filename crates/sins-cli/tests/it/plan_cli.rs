//! `sins plan --json` against its schema (`docs/schemas/sins.plan-2.schema.json`): the keys the
//! schema requires and allows, per-series turns and per-position dwells, and the schedule `-o`
//! writes — read back, it has the planned shape and the planned duration.

use std::process::Command;

use serde_json::Value;
use sins_rig::schedule::Schedule;

use super::{check_keys, schema};

#[test]
fn plan_json_follows_its_schema_and_the_schedule_is_the_plan() {
    let dir = std::env::temp_dir().join(format!("sins-plan-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let sched = dir.join("schedule.toml");
    let out = Command::new(env!("CARGO_BIN_EXE_sins"))
        .args([
            "plan",
            "--imu",
            "tactical",
            "--budget-s",
            "900",
            "--json",
            "-o",
        ])
        .arg(&sched)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let s = schema("sins.plan-2.schema.json");
    assert_eq!(v["schema"], s["properties"]["schema"]["const"]);
    check_keys(&v, &s, "document");
    let design_schema = &s["$defs"]["design"];
    for key in ["design", "paper"] {
        let d = &v[key];
        check_keys(d, design_schema, key);
        let series = d["series"].as_u64().unwrap() as usize;
        let n: Vec<usize> = d["n_turns"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_u64().unwrap() as usize)
            .collect();
        assert_eq!(n.len(), series);
        assert_eq!(d["delta_deg"].as_array().unwrap().len(), series);
        let dwells = d["dwell_s"].as_array().unwrap();
        assert_eq!(dwells.len(), series);
        for (k, row) in dwells.iter().enumerate() {
            let row = row.as_array().unwrap();
            assert_eq!(row.len(), n[k] + 1, "{key} series {}", k + 1);
            assert!(row.iter().all(|x| x.as_f64().unwrap() > 0.0));
        }
        assert!((d["duration_s"].as_f64().unwrap() - 900.0).abs() < 1e-6);
    }
    // The written schedule: each series' turns and dwells as planned, the budget spent.
    let back = Schedule::from_path(&sched).unwrap();
    let shape = back.procedure_shape();
    let d = &v["design"];
    for k in 0..d["series"].as_u64().unwrap() as usize {
        let t = shape.series_turns[k].unwrap();
        assert_eq!(t.n_turns as u64, d["n_turns"][k].as_u64().unwrap());
        let delta = d["delta_deg"][k].as_f64().unwrap();
        assert!((t.delta_rad.to_degrees() - delta).abs() < 1e-9);
    }
    let dwell_total: f64 = back
        .steps
        .iter()
        .filter_map(|s| match s {
            sins_rig::schedule::Step::Dwell { duration_s, .. } => Some(*duration_s),
            _ => None,
        })
        .sum();
    let planned: f64 = d["dwell_s"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|r| r.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()))
        .sum();
    assert!(
        (dwell_total - planned).abs() < 1e-6,
        "{dwell_total} vs {planned}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
