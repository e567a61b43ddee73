//! `sins mc --align` (the alignment Monte Carlo): the JSON document validates against its
//! schema (`docs/schemas/sins.align-mc-1.schema.json`, checked by a small validator of the
//! keywords the schema uses), the text table names every method, and what does not apply to
//! an alignment is refused.

use serde_json::Value;

use super::{schema, sins_json, sins_output};

/// `v` against the schema node `s` (the keywords of draft 2020-12 the schema uses: `$ref`
/// into `$defs`, `type`, `const`, `enum`, `required`, `properties`, `additionalProperties:
/// false`, `items`, `minItems`, `maxItems`, `minimum`, `maximum`, `exclusiveMinimum`); any
/// other keyword fails the check, so the validator cannot silently skip one.
fn validate(v: &Value, s: &Value, root: &Value, at: &str) {
    let s = match s.get("$ref").and_then(Value::as_str) {
        Some(r) => &root["$defs"][r.trim_start_matches("#/$defs/")],
        None => s,
    };
    assert!(s.is_object(), "{at}: unresolved schema node");
    for (k, want) in s.as_object().unwrap() {
        match k.as_str() {
            "$schema" | "$id" | "title" | "description" | "$defs" | "$ref" => {}
            "type" => {
                let ok = |t: &str| match t {
                    "object" => v.is_object(),
                    "array" => v.is_array(),
                    "string" => v.is_string(),
                    "boolean" => v.is_boolean(),
                    "integer" => v.is_u64() || v.is_i64(),
                    "number" => v.is_number(),
                    "null" => v.is_null(),
                    other => panic!("{at}: type {other} not handled"),
                };
                let fits = match want {
                    Value::String(t) => ok(t),
                    Value::Array(ts) => ts.iter().any(|t| ok(t.as_str().unwrap())),
                    _ => panic!("{at}: bad type"),
                };
                assert!(fits, "{at}: {v} is not {want}");
            }
            "const" => assert_eq!(v, want, "{at}"),
            "enum" => assert!(
                want.as_array().unwrap().contains(v),
                "{at}: {v} not in {want}"
            ),
            "required" => {
                for r in want.as_array().unwrap() {
                    assert!(v.get(r.as_str().unwrap()).is_some(), "{at}: missing {r}");
                }
            }
            "properties" => {
                let props = want.as_object().unwrap();
                for (name, x) in v.as_object().unwrap() {
                    match props.get(name) {
                        Some(ps) => validate(x, ps, root, &format!("{at}.{name}")),
                        None => assert!(
                            s.get("additionalProperties") != Some(&Value::Bool(false)),
                            "{at}: {name} is not in the schema"
                        ),
                    }
                }
            }
            "additionalProperties" => assert_eq!(want, &Value::Bool(false), "{at}"),
            "items" => {
                for (i, x) in v.as_array().unwrap().iter().enumerate() {
                    validate(x, want, root, &format!("{at}[{i}]"));
                }
            }
            "minItems" => assert!(v.as_array().unwrap().len() as u64 >= want.as_u64().unwrap()),
            "maxItems" => assert!(v.as_array().unwrap().len() as u64 <= want.as_u64().unwrap()),
            "minimum" => assert!(v.as_f64().unwrap() >= want.as_f64().unwrap(), "{at}: {v}"),
            "maximum" => assert!(v.as_f64().unwrap() <= want.as_f64().unwrap(), "{at}: {v}"),
            "exclusiveMinimum" => {
                assert!(v.as_f64().unwrap() > want.as_f64().unwrap(), "{at}: {v}")
            }
            other => panic!("{at}: schema keyword {other} not handled by the test's validator"),
        }
    }
}

#[test]
fn mc_align_json_follows_its_schema() {
    let v = sins_json(&[
        "mc", "--align", "--trials", "3", "--span-s", "60,100", "--seed", "5", "--json", "--quiet",
    ]);
    let s = schema("sins.align-mc-1.schema.json");
    validate(&v, &s, &s, "document");
    // What the schema cannot say: the spans as asked, the methods the spans are long enough
    // for (the Kalman method needs 90 s), every σ finite and positive.
    let spans = v["spans"].as_array().unwrap();
    assert_eq!(spans.len(), 2);
    assert_eq!(
        (spans[0]["span_s"].as_f64(), spans[1]["span_s"].as_f64()),
        (Some(60.0), Some(100.0))
    );
    let names = |k: usize| -> Vec<&str> {
        spans[k]["methods"]
            .as_array()
            .unwrap()
            .iter()
            .map(|m| m["method"].as_str().unwrap())
            .collect()
    };
    assert_eq!(names(0), ["two-vector", "inertial"]);
    assert_eq!(names(1), ["two-vector", "inertial", "kalman"]);
    assert_eq!(
        (v["trials"].as_u64(), v["seed"].as_u64()),
        (Some(3), Some(5))
    );
    assert_eq!(v["disturbed_base"], Value::Bool(true));
    // A corrupted document fails the validator (it checks something).
    let mut bad = v.clone();
    bad["spans"][0]["methods"][0]["attitude"][0]["unit"] = Value::from("deg");
    assert!(std::panic::catch_unwind(|| validate(&bad, &s, &s, "bad")).is_err());
    // The document read back and written again is the same (numbers round-trip).
    let again: Value = serde_json::from_str(&serde_json::to_string(&v).unwrap()).unwrap();
    assert_eq!(again, v);
}

#[test]
fn mc_align_text_names_every_method_and_flags_the_two_vector_sigma() {
    let out = sins_output(&[
        "mc", "--align", "--trials", "2", "--span-s", "100", "--quiet",
    ]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for m in ["two-vector", "inertial", "kalman"] {
        assert!(
            text.lines().any(|l| l.contains(m) && l.contains("heading")),
            "{m}: {text}"
        );
    }
    // On the disturbed base the two-vector heading is off by more than a degree against a σ
    // of minutes: flagged, with the reason.
    let tv = text
        .lines()
        .find(|l| l.contains("two-vector") && l.contains("heading"))
        .unwrap();
    assert!(tv.ends_with('!'), "{tv}");
    assert!(text.contains("not the base's motion"), "{text}");
}

#[test]
fn mc_align_refuses_what_does_not_apply() {
    for args in [
        &["mc", "--align", "--samples"][..],
        &["mc", "--align", "--model", "paper"][..],
        &["mc", "--span-s", "100"][..],
        &["mc", "--align", "--span-s", "700", "--trials", "2"][..],
        &["mc", "--align", "--trials", "0"][..],
    ] {
        let out = sins_output(args);
        assert!(!out.status.success(), "{args:?}");
        assert!(!out.stderr.is_empty(), "{args:?}");
    }
    let out = sins_output(&["mc", "--align", "--span-s", "700", "--trials", "2"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("within the scenario's 600 s"), "{err}");
}
