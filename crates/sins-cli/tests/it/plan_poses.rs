//! `sins plan --poses`: the document against its schema (`docs/schemas/sins.pose-plan-1.schema.json`),
//! the recommended session reaching its target and being the shortest of its families, the
//! budget respected, and the options that belong to turntable plans refused.

use super::{check_keys, schema, sins_json, sins_output as sins};

/// A small search (one round, dwells up to 10 s) to keep the test short.
const SMALL: [&str; 8] = [
    "plan",
    "--poses",
    "--imu",
    "consumer",
    "--max-rounds",
    "1",
    "--max-static-s",
    "10",
];

#[test]
fn pose_plan_json_follows_its_schema_and_reaches_its_target() {
    let mut args = SMALL.to_vec();
    args.extend(["--target", "gyro_matrix=500ppm,accel_bias=100ug", "--json"]);
    let v = sins_json(&args);
    let s = schema("sins.pose-plan-1.schema.json");
    assert_eq!(v["schema"], s["properties"]["schema"]["const"]);
    check_keys(&v, &s, "document");
    let ds = &s["$defs"]["design"];
    check_keys(&v["design"], ds, "design");
    let families = v["families"].as_array().unwrap();
    assert!(!families.is_empty());
    for f in families {
        check_keys(f, ds, "family");
        assert_eq!(f["rounds"], 1);
    }
    // The recommended session is the shortest family.
    let d = v["design"]["duration_s"].as_f64().unwrap();
    assert!(families
        .iter()
        .all(|f| f["duration_s"].as_f64().unwrap() >= d - 1e-9));
    let qs = &s["properties"]["quantities"]["items"];
    let q = v["quantities"].as_array().unwrap();
    for row in q {
        check_keys(row, qs, "quantity");
    }
    let worst = |prefix: &str| {
        q.iter()
            .filter(|r| r["name"].as_str().unwrap().starts_with(prefix))
            .map(|r| r["plan"].as_f64().unwrap())
            .fold(0.0f64, f64::max)
    };
    assert!(worst("gyro_matrix_") <= 500.0, "{}", worst("gyro_matrix_"));
    assert!(worst("accel_bias_") <= 100.0, "{}", worst("accel_bias_"));
    assert!(worst("gyro_matrix_") > 0.0);
    // M_a's lower triangle is fixed by the convention: not a quantity.
    assert!(q.iter().all(|r| r["name"] != "accel_matrix_yx"));
}

#[test]
fn pose_plan_within_a_budget_fits_it() {
    let mut args = SMALL.to_vec();
    args.extend(["--budget-s", "200", "--json"]);
    let v = sins_json(&args);
    assert_eq!(v["budget_s"], 200.0);
    for f in v["families"].as_array().unwrap() {
        assert!(f["duration_s"].as_f64().unwrap() <= 200.0);
    }
    // The text form names the best session.
    let mut args = SMALL.to_vec();
    args.extend(["--budget-s", "200"]);
    let out = sins(&args);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("best: "), "{text}");
    assert!(text.contains("gyro_matrix_zz"), "{text}");
}

#[test]
fn pose_plan_refuses_what_it_cannot_plan() {
    for (extra, says) in [
        (vec![], "--target"),
        (vec!["--target", "heading=1arcmin"], "unknown quantity"),
        (vec!["--target", "gyro_matrix=500"], "without its unit"),
        (
            vec!["--target", "gyro_matrix=500ppm", "--budget-s", "100"],
            "not both",
        ),
        (vec!["--budget-s", "10"], "no session fits"),
        (
            vec!["--target", "gyro_matrix=500ppm", "--uniform"],
            "turntable",
        ),
        (vec!["--target", "accel_bias=0.01ug"], "not reached"),
    ] {
        let mut args = SMALL.to_vec();
        args.extend(extra.iter().copied());
        let out = sins(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{extra:?} succeeded");
        assert!(err.contains(says), "{extra:?}: {err}");
    }
}
