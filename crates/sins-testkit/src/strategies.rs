//! proptest strategies shared by the property tests (the same generators as before they were
//! shared, so the stored regression seeds still mean what they meant).

use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;
use sins_core::attitude::exp_so3;
use sins_core::frame::LocalFrame;
use sins_core::units::DEG;

/// `n` finite entries in `[-1, 1)`.
pub fn entries(n: usize) -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(-1.0f64..1.0, n)
}

/// `n` positive weights in `[0.1, 10)`.
pub fn weights(n: usize) -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(0.1f64..10.0, n)
}

/// One of the three local-level frames.
pub fn frame() -> impl Strategy<Value = LocalFrame> {
    prop_oneof![
        Just(LocalFrame::Onhe),
        Just(LocalFrame::Ned),
        Just(LocalFrame::Enu)
    ]
}

/// A rotation matrix `exp([φ×])` with every component of φ in `[-3, 3)` rad.
pub fn rotation() -> impl Strategy<Value = Matrix3<f64>> {
    (-3.0..3.0f64, -3.0..3.0f64, -3.0..3.0f64).prop_map(|(a, b, c)| exp_so3(&Vector3::new(a, b, c)))
}

/// A latitude within ±80° \[rad\].
pub fn latitude() -> impl Strategy<Value = f64> {
    (-80.0..80.0f64).prop_map(|d| d * DEG)
}

/// A sign pattern of the paper's nine sensor errors (bit k: parameter k positive).
pub fn signs() -> impl Strategy<Value = u32> {
    0u32..512
}
