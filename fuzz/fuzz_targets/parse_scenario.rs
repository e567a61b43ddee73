//! Any bytes as a scenario or a schedule file (TOML, then JSON): an error or a value, never a
//! panic; a scenario that parses is validated and its derived quantities (duration, the
//! procedure's shape and configuration) computed, as `sins simulate` and `sins mc` do before
//! simulating.
#![no_main]

use libfuzzer_sys::fuzz_target;
use sins_rig::schedule::Schedule;
use sins_rig::sim::Scenario;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    for sc in [Scenario::from_toml_str(text), Scenario::from_json_str(text)]
        .into_iter()
        .flatten()
    {
        if sc.validate().is_ok() {
            let _ = sc.duration_s();
            let _ = sc.schedule.procedure_shape();
            let _ = sc.procedure_config(Default::default());
        }
    }
    for s in [Schedule::from_toml_str(text), Schedule::from_json_str(text)]
        .into_iter()
        .flatten()
    {
        let _ = s.procedure_shape();
        let _ = s.position_tags();
        let _ = s.to_toml_string();
    }
});
