//! Serde helpers: 3×3 matrices as rows (`[[a, b, c], [d, e, f], [g, h, i]]`), which is how a
//! person writes them in a TOML or JSON file (nalgebra's own serde form is column-major and flat).

use nalgebra::Matrix3;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// `#[serde(with = "crate::serde_util::mat3_rows")]`.
pub(crate) mod mat3_rows {
    use super::*;

    pub(crate) fn serialize<S: Serializer>(m: &Matrix3<f64>, s: S) -> Result<S::Ok, S::Error> {
        let rows: [[f64; 3]; 3] = std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]));
        rows.serialize(s)
    }

    pub(crate) fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Matrix3<f64>, D::Error> {
        let rows = <[[f64; 3]; 3]>::deserialize(d)?;
        Ok(Matrix3::from_fn(|i, j| rows[i][j]))
    }
}
