//! proptest strategies shared by the property tests.

use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;
use sins_core::attitude::exp_so3;

/// `n` finite entries in `[-1, 1]`.
pub fn entries(n: usize) -> impl Strategy<Value = Vec<f64>> {
    proptest::collection::vec(-1.0f64..1.0, n)
}

/// `n` positive weights in `[0.1, 10]`.
pub fn weights(n: usize) -> impl Strategy<Value = Vec<f64>> {
    proptest::collection::vec(0.1f64..10.0, n)
}

/// A vector with components in `[-bound, bound]`.
pub fn vector3(bound: f64) -> impl Strategy<Value = Vector3<f64>> {
    [-bound..=bound, -bound..=bound, -bound..=bound].prop_map(|[x, y, z]| Vector3::new(x, y, z))
}

/// A rotation matrix `exp([φ×])` with `|φ_i| ≤ π`.
pub fn rotation() -> impl Strategy<Value = Matrix3<f64>> {
    vector3(core::f64::consts::PI).prop_map(|phi| exp_so3(&phi))
}

/// A sign pattern of the paper's nine sensor errors (bit k: parameter k positive).
pub fn signs() -> impl Strategy<Value = u32> {
    0u32..512
}
