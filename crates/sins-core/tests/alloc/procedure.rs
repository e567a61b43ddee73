//! The two-vector method, the filters and the whole procedure — fed position by position and
//! finished, with both observation models — allocate nothing after construction.

use nalgebra::Vector3;
use sins_core::filters::{
    PositionAverager, PositionReading, StaticDetector, StaticDetectorConfig, TurnIntegrator,
};
use sins_core::prelude::*;
use sins_core::procedure::*;
use sins_testkit::alloc::allocations_of;
use sins_testkit::readings::{PaperReadings, SensorErrors};

/// Exact readings of the paper's schedule with constant biases (the testkit's generator).
fn readings(cfg: &ProcedureConfig) -> Vec<(PositionTag, PositionReading)> {
    let c0 = Attitude::from_euler(
        LocalFrame::Onhe,
        Euler::new(-90.0 * DEG, 0.1 * DEG, 0.2 * DEG),
    )
    .dcm();
    let errors = SensorErrors::new(
        Vector3::new(1.0, -1.0, 1.0) * 0.01 * DEG_PER_HOUR,
        Vector3::new(-1.0, 1.0, 1.0) * 2e-4 * G0,
        Vector3::zeros(),
    );
    PaperReadings::new(cfg, c0, errors, 60.0, |_| 0.0)
        .map(|p| (p.tag, p.reading))
        .collect()
}

#[test]
fn procedure_allocates_nothing() {
    for model in [ObservationModel::Paper, ObservationModel::Consistent] {
        let cfg = ProcedureConfig {
            model,
            series3: true,
            ..Default::default()
        };
        let input = readings(&cfg);
        let mut p = Procedure::new(cfg).unwrap();
        let n = allocations_of(|| {
            p.reset();
            for (tag, r) in &input {
                p.feed(*tag, r).unwrap();
            }
            p.finish().unwrap()
        });
        assert_eq!(n, 0, "{model:?}: {n} allocations");
    }
}

#[test]
fn two_vector_and_filters_allocate_nothing() {
    let f = Vector3::new(0.1, 0.2, 9.8);
    let w = Vector3::new(3e-5, 1e-5, 6e-5);
    let cfg = TwoVectorConfig::default();
    assert_eq!(
        allocations_of(|| two_vector(&f, &w, LocalFrame::Ned, &cfg).unwrap()),
        0
    );
    let mut avg = PositionAverager::new();
    let mut det = StaticDetector::new(StaticDetectorConfig::default()).unwrap();
    let mut tint = TurnIntegrator::new();
    let n = allocations_of(|| {
        for k in 0..2000 {
            let t = f64::from(k) * 0.01;
            avg.push(t, 0.01, &(w * 0.01), &(f * 0.01)).unwrap();
            let _ = det.push(t, 0.01, &(w * 0.01), &(f * 0.01)).unwrap();
            tint.push(0.01, &(w * 0.01)).unwrap();
        }
        (avg.reading().unwrap(), det.finish(), tint.turn())
    });
    assert_eq!(n, 0);
}
