//! The document against `docs/schemas/sins.imu-calibration-1.schema.json`, with a validator
//! of the schema keywords that file uses (type, const, enum, required, additionalProperties,
//! properties, items, min/maxItems, minimum, anyOf, $ref); tests/test_ferraris.py validates
//! with the jsonschema package too.

use serde_json::Value;

use super::*;

fn schema() -> Value {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../docs/schemas/sins.imu-calibration-1.schema.json");
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// The violations of `v` against `s` (`root` resolves `$ref`), each with its path.
fn violations(v: &Value, s: &Value, root: &Value, path: &str, out: &mut Vec<String>) {
    if let Some(r) = s.get("$ref").and_then(Value::as_str) {
        let name = r.trim_start_matches("#/$defs/");
        return violations(v, &root["$defs"][name], root, path, out);
    }
    if let Some(any) = s.get("anyOf").and_then(Value::as_array) {
        let ok = any.iter().any(|alt| {
            let mut o = Vec::new();
            violations(v, alt, root, path, &mut o);
            o.is_empty()
        });
        if !ok {
            out.push(format!("{path}: matches no alternative"));
        }
        return;
    }
    if let Some(c) = s.get("const") {
        if v != c {
            out.push(format!("{path}: {v} is not {c}"));
        }
    }
    if let Some(e) = s.get("enum").and_then(Value::as_array) {
        if !e.contains(v) {
            out.push(format!("{path}: {v} not in {e:?}"));
        }
    }
    let ty_ok = match s.get("type").and_then(Value::as_str) {
        None => true,
        Some("object") => v.is_object(),
        Some("array") => v.is_array(),
        Some("string") => v.is_string(),
        Some("number") => v.is_number(),
        Some("integer") => v.is_u64() || v.is_i64(),
        Some("null") => v.is_null(),
        Some(t) => panic!("type {t} not handled"),
    };
    if !ty_ok {
        out.push(format!("{path}: {v} is not of type {}", s["type"]));
        return;
    }
    if let (Some(min), Some(x)) = (s.get("minimum").and_then(Value::as_f64), v.as_f64()) {
        if x < min {
            out.push(format!("{path}: {x} < {min}"));
        }
    }
    if let Some(o) = v.as_object() {
        for r in s
            .get("required")
            .and_then(Value::as_array)
            .into_iter()
            .flatten()
        {
            if !o.contains_key(r.as_str().unwrap()) {
                out.push(format!("{path}: {r} missing"));
            }
        }
        let props = s.get("properties").and_then(Value::as_object);
        for (k, x) in o {
            match props.and_then(|p| p.get(k)) {
                Some(ps) => violations(x, ps, root, &format!("{path}.{k}"), out),
                None if s.get("additionalProperties") == Some(&Value::Bool(false)) => {
                    out.push(format!("{path}: {k} not allowed"))
                }
                None => {}
            }
        }
    }
    if let Some(a) = v.as_array() {
        let n = a.len() as u64;
        if s.get("minItems")
            .and_then(Value::as_u64)
            .is_some_and(|m| n < m)
            || s.get("maxItems")
                .and_then(Value::as_u64)
                .is_some_and(|m| n > m)
        {
            out.push(format!("{path}: {n} items"));
        }
        if let Some(items) = s.get("items") {
            for (i, x) in a.iter().enumerate() {
                violations(x, items, root, &format!("{path}[{i}]"), out);
            }
        }
    }
}

fn check(doc: &ImuCalibrationDoc) -> Vec<String> {
    let s = schema();
    let v: Value = serde_json::from_str(&doc.to_json().unwrap()).unwrap();
    let mut out = Vec::new();
    violations(&v, &s, &s, "$", &mut out);
    out
}

#[test]
fn documents_follow_the_schema() {
    let s = schema();
    assert_eq!(s["properties"]["schema"]["const"], SCHEMA);
    // A bare document, and one with everything a Ferraris run fills.
    let bare = ImuCalibrationDoc::new("imucal", &Default::default(), 9.81);
    assert_eq!(check(&bare), Vec::<String>::new());
    let mut full = bare.clone();
    full.method = "ferraris".into();
    full.set_covariance(&nalgebra::SMatrix::identity(), "noise");
    full.site.latitude_rad = Some(0.8);
    full.static_intervals.push(IntervalDoc {
        label: Some("x_p".into()),
        start_s: 1.0,
        end_s: 2.0,
        samples: 100,
        mean_specific_force_m_s2: [9.8, 0.0, 0.0],
        norm_residual_m_s2: 1e-3,
    });
    full.rotations.push(RotationDoc {
        label: None,
        start_s: 2.0,
        end_s: 3.0,
        samples: 100,
        integrated_angle_rad: -6.2,
        stated_angle_rad: None,
    });
    full.quality.pose_norm_rms_m_s2 = Some(1e-3);
    full.quality.accel_bias_spread_m_s2 = Some([1e-3; 3]);
    full.warnings.push("w".into());
    assert_eq!(check(&full), Vec::<String>::new());
    // The validator sees a wrong document.
    let mut wrong = full;
    wrong.method = "table".into();
    assert_eq!(check(&wrong).len(), 1, "{:?}", check(&wrong));
}
