//! The rig's truth and scenario as the plain records of a session log (`sins_log::session`).

use sins_log::{ScenarioRecord, TableRecord, TruthRecord};
use sins_rig::sim::{Scenario, Truth};
use sins_rig::RigError;

/// The turntable state of a truth sample, as logged.
pub fn table_record(t: &Truth) -> TableRecord {
    TableRecord {
        t_s: t.t_s,
        angle_commanded_rad: t.table_angle_commanded_rad,
        angle_measured_rad: t.table_angle_actual_rad,
        step_index: t.step_index,
        series: t.series.get(),
        moving: t.moving,
    }
}

/// A truth sample, as logged.
pub fn truth_record(t: &Truth) -> TruthRecord {
    TruthRecord {
        t_s: t.t_s,
        attitude: t.attitude,
        rate_s: t.rate_s,
        specific_force_s: t.specific_force_s,
        gyro_bias_rad_s: t.gyro_bias_rad_s,
        accel_bias_m_s2: t.accel_bias_m_s2,
        table_angle_commanded_rad: t.table_angle_commanded_rad,
        table_angle_actual_rad: t.table_angle_actual_rad,
        step_index: t.step_index,
        series: t.series.get(),
        moving: t.moving,
    }
}

/// The scenario as the log stores it: its JSON, seed, trial and the simulated length.
pub fn scenario_record(sc: &Scenario, duration_s: Option<f64>) -> Result<ScenarioRecord, RigError> {
    Ok(ScenarioRecord {
        json: sc.to_json_string()?,
        seed: sc.seed,
        trial: sc.trial,
        duration_s,
    })
}

/// The scenario stored in a session log's metadata, if it has one that parses.
pub fn stored_scenario(info: &sins_log::LogInfo) -> Option<Scenario> {
    info.scenario_json()
        .and_then(|j| Scenario::from_json_str(j).ok())
}
