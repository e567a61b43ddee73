//! Reference outputs of the Rust crates for fixed inputs, written as JSON for the Python tests
//! (`tests/test_reference.py`): they call the bindings on the same inputs and must get the same
//! numbers. The inputs come from a seeded generator and are written next to the outputs, so the
//! Python side needs no generator of its own and nothing is copied from an earlier run.
//!
//! The file goes to `$CARGO_TARGET_TMPDIR/sins-py-reference/core.json` (under the target
//! directory; the Python test asks `cargo metadata` where that is).

use std::path::PathBuf;

use faer::MatRef;
use nalgebra::{SMatrix, SVector, Vector3};
use serde_json::{json, Value};
use sins_core::attitude::{Attitude, Euler};
use sins_core::frame::{LocalFrame, Site};
use sins_core::lsq::{default_tolerance, dynamic, greville, LsqConfig};
use sins_core::two_vector::{two_vector, two_vector_error_model, TwoVectorConfig};
use sins_core::units::{DEG, DEG_PER_HOUR, MICRO_G};
use sins_testkit::gen::SplitMix64;

fn v3(v: &Vector3<f64>) -> Value {
    json!([v.x, v.y, v.z])
}

fn rows<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> Value {
    let r: Vec<Vec<f64>> = (0..R)
        .map(|i| (0..C).map(|j| m[(i, j)]).collect())
        .collect();
    json!(r)
}

/// Infinity has no JSON form: written as the string "inf".
fn num(x: f64) -> Value {
    if x.is_infinite() {
        json!(if x > 0.0 { "inf" } else { "-inf" })
    } else {
        json!(x)
    }
}

fn two_vector_cases(g: &mut SplitMix64) -> Value {
    let cfg = TwoVectorConfig::default();
    let mut cases = Vec::new();
    for frame in LocalFrame::ALL {
        let site = Site::new(g.uniform(-80.0, 80.0) * DEG, g.uniform(0.0, 2000.0)).unwrap();
        let mut f_s = Vec::new();
        let mut w_s = Vec::new();
        let mut dcm = Vec::new();
        let mut model = Vec::new();
        for _ in 0..20 {
            let e = Euler::new(
                g.uniform(-180.0, 180.0) * DEG,
                g.uniform(-80.0, 80.0) * DEG,
                g.uniform(-180.0, 180.0) * DEG,
            );
            let truth = Attitude::from_euler(frame, e);
            let da = g.vec3(200.0 * MICRO_G);
            let dw = g.vec3(0.01 * DEG_PER_HOUR);
            let f = truth.dcm() * site.specific_force(frame) + da;
            let w = truth.dcm() * site.earth_rate(frame) + dw;
            let est = two_vector(&f, &w, frame, &cfg).unwrap();
            let m = two_vector_error_model(&truth, &site, &da, &dw, &cfg).unwrap();
            let q = est.quaternion();
            f_s.push(v3(&f));
            w_s.push(v3(&w));
            dcm.push(rows(&est.dcm()));
            model.push(json!({
                "euler_true": [e.heading_rad, e.pitch_rad, e.roll_rad],
                "truth_dcm": rows(&truth.dcm()),
                "accel_bias_s": v3(&da),
                "gyro_bias_s": v3(&dw),
                "phi_onhe_rad": v3(&m.phi.phi_onhe_rad),
                "euler_error_rad": v3(&m.euler.to_vector()),
                "estimate_euler": v3(&est.euler().to_vector()),
                "estimate_quaternion_wxyz": [q.w, q.i, q.j, q.k],
                "error_to_truth": v3(&est.error_to(&truth).phi_onhe_rad),
            }));
        }
        cases.push(json!({
            "frame": frame.name(),
            "site": [site.latitude_rad, site.height_m, site.gravity_m_s2],
            "f_s": f_s, "w_s": w_s, "dcm": dcm, "model": model,
        }));
    }
    json!(cases)
}

fn greville_case<const M: usize, const N: usize>(a: SMatrix<f64, M, N>) -> Value {
    let gr = greville(&a, default_tolerance::<M, N>()).unwrap();
    json!({
        "a": rows(&a),
        "pinv": rows(&gr.pinv),
        "rank": gr.rank,
        "dependent": gr.dependent.to_vec(),
        "tol": default_tolerance::<M, N>(),
    })
}

fn random<const M: usize, const N: usize>(g: &mut SplitMix64) -> SMatrix<f64, M, N> {
    SMatrix::from_fn(|_, _| g.uniform(-1.0, 1.0))
}

fn lsq_case(g: &mut SplitMix64) -> Value {
    // A series-2-like design: 15 rows, 8 unknowns, columns 6 and 7 copies of 0 and 1 scaled, so
    // rank 6; per-row weights.
    let mut h: SMatrix<f64, 15, 8> = random(g);
    for i in 0..15 {
        h[(i, 6)] = 2.0 * h[(i, 0)];
        h[(i, 7)] = -0.5 * h[(i, 1)];
    }
    let y = SVector::<f64, 15>::from_fn(|_, _| g.uniform(-1.0, 1.0));
    let w = SVector::<f64, 15>::from_fn(|_, _| g.uniform(0.5, 2.0));
    let hr: Vec<f64> = (0..15)
        .flat_map(|i| (0..8).map(move |j| (i, j)))
        .map(|(i, j)| h[(i, j)])
        .collect();
    let cfg = LsqConfig::new().with_noise_sigma(0.3);
    let s = dynamic::solve_batch(
        MatRef::from_row_major_slice(&hr, 15, 8),
        y.as_slice(),
        Some(w.as_slice()),
        &cfg,
    )
    .unwrap();
    json!({
        "h": rows(&h), "y": y.as_slice(), "weights": w.as_slice(), "noise_sigma": 0.3,
        "x": s.x, "rank": s.rank, "singular_values": s.singular_values,
        "observable": s.observable, "std_dev": s.std_dev.iter().map(|&x| num(x)).collect::<Vec<_>>(),
        "null_space_share": s.null_space_share,
        "covariance": (0..8).map(|i| (0..8).map(|j| s.covariance[(i, j)]).collect::<Vec<_>>()).collect::<Vec<_>>(),
        "rss": s.rss, "residual_rms": s.residual_rms, "rows": s.rows,
        "condition_number": num(s.condition_number),
    })
}

fn simulator_case() -> Value {
    use sins_rig::imu::ImuErrors;
    use sins_rig::schedule::PaperSchedule;
    use sins_rig::sim::{Scenario, Simulator};
    // Noise, bias instability and random constants on: the seeds matter.
    let p = PaperSchedule {
        dwell_s: 2.0,
        ..Default::default()
    };
    let mut sc = Scenario::paper(ImuErrors::navigation_grade(), p);
    sc.seed = 7;
    sc.trial = 3;
    let mut t = Vec::new();
    let mut dtheta = Vec::new();
    let mut dv = Vec::new();
    let mut dcm = Vec::new();
    let mut gyro_bias = Vec::new();
    for (s, tr) in Simulator::new(&sc).unwrap().take(700) {
        t.push(s.t_s);
        dtheta.push(v3(&s.dtheta_rad));
        dv.push(v3(&s.dv_m_s));
        dcm.push(rows(&tr.attitude.dcm()));
        gyro_bias.push(v3(&tr.gyro_bias_rad_s));
    }
    json!({
        "scenario_json": sc.to_json_string().unwrap(),
        "t_s": t, "dtheta_rad": dtheta, "dv_m_s": dv, "dcm": dcm, "gyro_bias_rad_s": gyro_bias,
    })
}

fn estimate(e: &sins_core::procedure::Estimate) -> Value {
    json!({"value": e.value, "std_dev": num(e.std_dev), "observable": e.observable})
}

/// A calibration in the layout of `Calibration.to_dict()` on the Python side.
fn calibration(c: &sins_core::procedure::Calibration) -> Value {
    let est = |t: &[sins_core::procedure::Estimate; 3]| t.iter().map(estimate).collect::<Vec<_>>();
    let e3 = |e: &Euler| json!([e.heading_rad, e.pitch_rad, e.roll_rad]);
    let series: Vec<Value> = c
        .series
        .iter()
        .flatten()
        .map(|s| {
            json!({
                "series": s.series.number(), "positions": s.positions, "rank": s.rank,
                "unknowns": s.unknowns, "condition_number": num(s.condition_number),
                "gyro_residual_rms_rad_s": s.gyro_residual_rms_rad_s,
                "accel_residual_rms_m_s2": s.accel_residual_rms_m_s2,
                "initial_attitude_error_onhe_rad": v3(&s.initial_attitude_error.phi_onhe_rad),
                "max_turn_deviation_rad": s.max_turn_deviation_rad,
            })
        })
        .collect();
    json!({
        "gyro_bias_rad_s": est(&c.gyro_bias_rad_s),
        "accel_bias_m_s2": est(&c.accel_bias_m_s2),
        "accel_scale": est(&c.accel_scale),
        "frame": c.attitude.frame().name(),
        "dcm": rows(&c.attitude.dcm()),
        "euler_rad": e3(&c.euler),
        "predicted_error_std_rad": e3(&c.predicted_error_std),
        "two_vector_dcm": rows(&c.two_vector_attitude.dcm()),
        "series": series,
    })
}

/// The procedure on exact readings (the true attitudes of the paper's schedule with random
/// biases and scale-factor errors), for both models and with series 3.
fn procedure_cases(g: &mut SplitMix64) -> Value {
    use sins_core::procedure::{ObservationModel, Procedure, ProcedureConfig};
    use sins_core::units::G0;
    use sins_testkit::readings::{PaperReadings, SensorErrors};
    let mut cases = Vec::new();
    for (model, series3) in [
        (ObservationModel::Paper, false),
        (ObservationModel::Consistent, false),
        (ObservationModel::Consistent, true),
    ] {
        let cfg = {
            let mut cfg = ProcedureConfig::default();
            cfg.model = model;
            cfg.series3 = series3;
            cfg
        };
        let bias_w = g.vec3(0.01 * DEG_PER_HOUR);
        let bias_a = g.vec3(2e-4 * G0);
        let scale = g.vec3(1e-5);
        let start = Euler::new(
            -90.0 * DEG + g.uniform(-0.5, 0.5) * DEG,
            g.uniform(-0.5, 0.5) * DEG,
            g.uniform(-0.5, 0.5) * DEG,
        );
        let c0 = Attitude::from_euler(LocalFrame::Onhe, start).dcm();
        let errors = SensorErrors::new(bias_w, bias_a, scale);
        let mut p = Procedure::new(cfg).unwrap();
        let mut readings = Vec::new();
        // Series 3 starts where series 2 ended: the table does not move in between.
        for pos in PaperReadings::new(&cfg, c0, errors, 60.0, |_| 0.0) {
            p.feed(pos.tag, &pos.reading).unwrap();
            let r = &pos.reading;
            readings.push(json!([v3(&r.rate_rad_s), v3(&r.specific_force_m_s2)]));
        }
        let cal = p.finish().unwrap();
        cases.push(json!({
            "model": if model == ObservationModel::Paper { "paper" } else { "consistent" },
            "series3": series3,
            "duration_s": 60.0,
            "readings": readings,
            "calibration": calibration(&cal),
        }));
    }
    json!(cases)
}

/// The sample path with table state on a simulated noise-free run (paper errors, 2 s dwells).
fn pipeline_case() -> Value {
    use sins_core::pipeline::{calibrate_with_table, PipelineConfig, TableState};
    use sins_core::procedure::{ObservationModel, ProcedureConfig};
    use sins_rig::imu::ImuErrors;
    use sins_rig::schedule::PaperSchedule;
    use sins_rig::sim::{Scenario, Simulator};
    let p = PaperSchedule {
        dwell_s: 2.0,
        ..Default::default()
    };
    let sc = Scenario::paper(ImuErrors::paper([1, -1, 1, 1, -1, -1, 1, 1, -1]), p);
    let samples: Vec<_> = Simulator::new(&sc)
        .unwrap()
        .map(|(s, t)| (s, TableState::from(&t)))
        .collect();
    let mut out = Vec::new();
    for model in [ObservationModel::Paper, ObservationModel::Consistent] {
        let pc = PipelineConfig::new({
            let mut cfg = ProcedureConfig::default();
            cfg.model = model;
            cfg
        });
        let cal = calibrate_with_table(samples.iter().copied(), &sc.schedule.position_tags(), &pc)
            .unwrap();
        out.push(json!({
            "model": if model == ObservationModel::Paper { "paper" } else { "consistent" },
            "calibration": calibration(&cal),
        }));
    }
    json!({"scenario_json": sc.to_json_string().unwrap(), "cases": out})
}

#[test]
fn write_core_reference() {
    let mut g = SplitMix64(20180601);
    let mut dup: SMatrix<f64, 15, 8> = random(&mut g);
    for i in 0..15 {
        dup[(i, 5)] = dup[(i, 2)] - dup[(i, 3)];
    }
    let doc = json!({
        "two_vector": two_vector_cases(&mut g),
        "greville": [
            greville_case(random::<15, 4>(&mut g)),
            greville_case(random::<15, 8>(&mut g)),
            greville_case(random::<6, 3>(&mut g)),
            greville_case(random::<3, 7>(&mut g)),
            greville_case(dup),
        ],
        "lsq": lsq_case(&mut g),
        "simulator": simulator_case(),
        "procedure": procedure_cases(&mut g),
        "pipeline": pipeline_case(),
    });
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("sins-py-reference");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("core.json");
    std::fs::write(&path, serde_json::to_string(&doc).unwrap()).unwrap();
    // Read back: the file is complete and parses.
    let back: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    assert_eq!(back["greville"].as_array().unwrap().len(), 5);
    assert_eq!(back["greville"][4]["rank"], 7);
}
