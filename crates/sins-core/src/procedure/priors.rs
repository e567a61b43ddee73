//! What is known before the data: the datasheet σ of every constant sensor error
//! ([`Priors`]), the accuracy of the turntable ([`TablePrior`]) and the sensor noise
//! ([`SensorNoise`]). The joint estimator ([`super::ObservationModel::Joint`]) weights every
//! reading by the noise and adds the priors as pseudo-observations; the Cramér–Rao bound
//! ([`super::bound`]) is computed from the same numbers.
//!
//! A prior σ is an `Option<f64>`:
//! - `None`: **flat** — the parameter is estimated from the data alone (a vanishing
//!   pseudo-prior of 10³ times its [`super::ParameterScales`] size keeps the solve regular);
//! - `Some(0.0)`: **known** to be zero — the parameter is not estimated;
//! - `Some(σ)`: a zero-mean Gaussian prior with standard deviation σ.

/// Datasheet 1σ of the constant (turn-on) sensor errors. Units in the field names: gyros in
/// rad/s, accelerometers in m/s², scale factors and misalignments dimensionless \[1\] or \[rad\].
///
/// `Default`: biases and accelerometer scale factors flat (the paper's unknowns, estimated
/// from the data alone), every other term known to be zero — the model of the `Consistent`
/// estimator. [`Priors::none`] is the same.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
#[non_exhaustive]
pub struct Priors {
    /// Gyro bias, per axis \[rad/s\].
    pub gyro_bias_rad_s: Option<f64>,
    /// Gyro scale-factor error (the diagonal of K_g − I) \[1\].
    pub gyro_scale: Option<f64>,
    /// Gyro misalignment (the off-diagonal of K_g − I) \[rad\].
    pub gyro_misalignment_rad: Option<f64>,
    /// Gyro g-sensitivity, every entry of G in `ω̃ = K_g ω + b_g + G f` \[rad/s per m/s²\].
    pub gyro_g_sensitivity_rad_s_per_m_s2: Option<f64>,
    /// Accelerometer bias, per axis \[m/s²\].
    pub accel_bias_m_s2: Option<f64>,
    /// Accelerometer scale-factor error (the diagonal of K_a − I: d11, d22, d33) \[1\].
    pub accel_scale: Option<f64>,
    /// Accelerometer misalignment (the off-diagonal of K_a − I) \[rad\].
    pub accel_misalignment_rad: Option<f64>,
    /// The turntable's accuracy. `None`: not stated — commanded turns are taken as exact and
    /// gyro-measured turns are used alone. `Some`: commanded turns carry this prior, and
    /// measured turns are fused with the commanded ones under it (the gyros fix the angle, the
    /// table the axis).
    pub table: Option<TablePrior>,
}

impl Default for Priors {
    fn default() -> Self {
        Priors::none()
    }
}

impl Priors {
    /// No datasheet: biases and accelerometer scale factors flat, the rest known zero.
    pub const fn none() -> Self {
        Priors {
            gyro_bias_rad_s: None,
            gyro_scale: Some(0.0),
            gyro_misalignment_rad: Some(0.0),
            gyro_g_sensitivity_rad_s_per_m_s2: Some(0.0),
            accel_bias_m_s2: None,
            accel_scale: None,
            accel_misalignment_rad: Some(0.0),
            table: None,
        }
    }

    /// Every field finite and ≥ 0 where given: the name of the first bad one otherwise.
    pub(crate) fn check(&self) -> Result<(), (&'static str, f64)> {
        for (what, v) in [
            ("priors.gyro_bias_rad_s", self.gyro_bias_rad_s),
            ("priors.gyro_scale", self.gyro_scale),
            ("priors.gyro_misalignment_rad", self.gyro_misalignment_rad),
            (
                "priors.gyro_g_sensitivity_rad_s_per_m_s2",
                self.gyro_g_sensitivity_rad_s_per_m_s2,
            ),
            ("priors.accel_bias_m_s2", self.accel_bias_m_s2),
            ("priors.accel_scale", self.accel_scale),
            ("priors.accel_misalignment_rad", self.accel_misalignment_rad),
            (
                "priors.table.per_turn_rad",
                self.table.map(|t| t.per_turn_rad),
            ),
            (
                "priors.table.encoder_rad",
                self.table.map(|t| t.encoder_rad),
            ),
            ("priors.table.scale", self.table.map(|t| t.scale)),
            ("priors.table.axis_rad", self.table.map(|t| t.axis_rad)),
        ] {
            if let Some(v) = v {
                if !(v.is_finite() && v >= 0.0) {
                    return Err((what, v));
                }
            }
        }
        Ok(())
    }
}

/// The accuracy of the turntable's turns, as the rig's error model states it: the realised
/// angle of a turn by α about platform axis a is `α (1 + s) + p + e_new − e_old`, with `p` a
/// per-turn error, `e` the absolute (encoder) error of the axis at each stop (independent per
/// stop, 0 at the start) and `s` the angle-scale error of the axis. All 1σ; 0 = exact.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
#[non_exhaustive]
pub struct TablePrior {
    /// 1σ of the accumulating error of every turn \[rad\].
    pub per_turn_rad: f64,
    /// 1σ of the absolute position error at every stop of an axis \[rad\].
    pub encoder_rad: f64,
    /// 1σ of the angle-scale error of an axis \[1\].
    pub scale: f64,
    /// 1σ of the rotation of a turn about the axes across the turn axis (axis misalignment,
    /// wobble) \[rad\]; it bounds what a gyro-measured turn can be corrected by.
    pub axis_rad: f64,
}

impl TablePrior {
    /// A perfect table: commanded turns are exact.
    pub const EXACT: TablePrior = TablePrior {
        per_turn_rad: 0.0,
        encoder_rad: 0.0,
        scale: 0.0,
        axis_rad: 0.0,
    };

    /// A table with the given per-turn, encoder and scale 1σ (exact axes).
    pub const fn new(per_turn_rad: f64, encoder_rad: f64, scale: f64) -> Self {
        TablePrior {
            per_turn_rad,
            encoder_rad,
            scale,
            axis_rad: 0.0,
        }
    }

    /// Whether the turn angles are exact (every angle term 0).
    pub fn is_exact(&self) -> bool {
        self.per_turn_rad == 0.0 && self.encoder_rad == 0.0 && self.scale == 0.0
    }

    /// The marginal 1σ of a turn by `angle_rad` about its axis (two encoder stops).
    pub fn angle_sigma(&self, angle_rad: f64) -> f64 {
        let s = self.scale * angle_rad;
        crate::math::sqrt(
            self.per_turn_rad * self.per_turn_rad
                + 2.0 * self.encoder_rad * self.encoder_rad
                + s * s,
        )
    }
}

/// The noise of one sensor triad. Units per triad as in the field names: the first is the
/// gyros', the second the accelerometers'. `Default`: no noise model (the readings' own
/// standard errors are used).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
#[non_exhaustive]
pub struct TriadNoise {
    /// White-noise density: angle random walk \[rad/√s\] | velocity random walk \[m/s/√s\]. The
    /// mean of a dwell of length T has σ = density/√T. 0: take the reading's standard error.
    pub white_density: f64,
    /// Bias instability as a first-order Gauss–Markov process: stationary σ \[rad/s | m/s²\].
    pub gauss_markov_sigma: f64,
    /// Its correlation time τ \[s\].
    pub gauss_markov_tau_s: f64,
    /// Rate / acceleration random walk \[rad/s/√s | m/s²/√s\], from 0 at the first reading.
    pub random_walk: f64,
}

impl TriadNoise {
    /// A white-noise density only.
    pub const fn white(density: f64) -> Self {
        TriadNoise {
            white_density: density,
            gauss_markov_sigma: 0.0,
            gauss_markov_tau_s: 0.0,
            random_walk: 0.0,
        }
    }

    /// Whether a slowly varying term (Gauss–Markov, random walk) is on.
    pub fn has_slow_terms(&self) -> bool {
        self.gauss_markov_sigma > 0.0 || self.random_walk > 0.0
    }

    /// The covariance of the slowly varying bias terms averaged over `[a0, a1]` and over
    /// `[b0, b1]` (times from the random walk's origin, s ≥ 0) \[rad²/s² | m²/s⁴\].
    ///
    /// Gauss–Markov: `σ²/(T_a T_b) ∬ e^(−|t−s|/τ)`; random walk: `q²/(T_a T_b) ∬ min(t, s)`;
    /// both in closed form through the second antiderivative of the kernel, so overlapping,
    /// adjacent and distant intervals are all exact.
    pub fn slow_covariance(&self, a0: f64, a1: f64, b0: f64, b1: f64) -> f64 {
        let tau = self.gauss_markov_tau_s;
        let e = |u: f64| crate::math::exp(-crate::math::abs(u) / tau);
        self.slow_covariance_with(
            a0,
            a1,
            b0,
            b1,
            [e(a1 - b0), e(a0 - b0), e(a1 - b1), e(a0 - b1)],
        )
    }

    /// [`Self::slow_covariance`] with `e^(−|u|/τ)` of the four endpoint differences
    /// (a1−b0, a0−b0, a1−b1, a0−b1) given: a covariance matrix over many intervals computes
    /// them from one exponential per endpoint.
    pub(crate) fn slow_covariance_with(
        &self,
        a0: f64,
        a1: f64,
        b0: f64,
        b1: f64,
        exps: [f64; 4],
    ) -> f64 {
        let (ta, tb) = (a1 - a0, b1 - b0);
        if !(ta > 0.0 && tb > 0.0) {
            return 0.0;
        }
        // ∬_{[a0,a1]×[b0,b1]} k(t − s) = K(a1−b0) − K(a0−b0) − K(a1−b1) + K(a0−b1), K'' = k.
        let double = |k: &dyn Fn(f64) -> f64| k(a1 - b0) - k(a0 - b0) - k(a1 - b1) + k(a0 - b1);
        let mut c = 0.0;
        let (s, tau) = (self.gauss_markov_sigma, self.gauss_markov_tau_s);
        if s > 0.0 && tau > 0.0 {
            let us = [a1 - b0, a0 - b0, a1 - b1, a0 - b1];
            let k = |i: usize| {
                let x = crate::math::abs(us[i]) / tau;
                // τ|u| − τ²(1 − e^(−|u|/τ)), with the series for small x (no cancellation).
                if x < 1e-4 {
                    tau * tau * (x * x / 2.0 - x * x * x / 6.0)
                } else {
                    tau * tau * (x - 1.0 + exps[i])
                }
            };
            c += s * s * (k(0) - k(1) - k(2) + k(3));
        }
        let q = self.random_walk;
        if q > 0.0 {
            // min(t, s) = (t + s − |t − s|)/2.
            let lin = 0.5 * (tb * (a1 * a1 - a0 * a0) / 2.0 + ta * (b1 * b1 - b0 * b0) / 2.0);
            let k3 = |u: f64| {
                let a = crate::math::abs(u);
                a * a * a / 6.0
            };
            c += q * q * (lin - 0.5 * double(&k3));
        }
        c / (ta * tb)
    }
}

/// The sensor noise of both triads.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
#[non_exhaustive]
pub struct SensorNoise {
    /// Gyros (rad/s units).
    pub gyro: TriadNoise,
    /// Accelerometers (m/s² units).
    pub accel: TriadNoise,
}

impl SensorNoise {
    /// Every field finite and ≥ 0 (τ > 0 where the Gauss–Markov term is on).
    pub(crate) fn check(&self) -> Result<(), (&'static str, f64)> {
        for (name, t) in [("noise.gyro", &self.gyro), ("noise.accel", &self.accel)] {
            for (what, v) in [
                ("white_density", t.white_density),
                ("gauss_markov_sigma", t.gauss_markov_sigma),
                ("gauss_markov_tau_s", t.gauss_markov_tau_s),
                ("random_walk", t.random_walk),
            ] {
                if !(v.is_finite() && v >= 0.0) {
                    let _ = name;
                    return Err((what, v));
                }
            }
            if t.gauss_markov_sigma > 0.0 && t.gauss_markov_tau_s <= 0.0 {
                return Err(("gauss_markov_tau_s", t.gauss_markov_tau_s));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The closed forms against a midpoint double sum.
    #[test]
    fn slow_covariance_matches_numerical_integration() {
        let t = TriadNoise {
            white_density: 0.0,
            gauss_markov_sigma: 2.0,
            gauss_markov_tau_s: 30.0,
            random_walk: 0.5,
        };
        let numeric = |a0: f64, a1: f64, b0: f64, b1: f64| {
            let n = 400;
            let (ha, hb) = ((a1 - a0) / n as f64, (b1 - b0) / n as f64);
            let mut s = 0.0;
            for i in 0..n {
                let ti = a0 + (i as f64 + 0.5) * ha;
                for j in 0..n {
                    let sj = b0 + (j as f64 + 0.5) * hb;
                    s += 4.0 * (-(ti - sj).abs() / 30.0).exp() + 0.25 * ti.min(sj);
                }
            }
            s / (n * n) as f64
        };
        for (a0, a1, b0, b1) in [
            (0.0, 10.0, 0.0, 10.0),
            (0.0, 10.0, 15.0, 40.0),
            (5.0, 20.0, 10.0, 12.0),
            (100.0, 160.0, 0.0, 60.0),
        ] {
            let c = t.slow_covariance(a0, a1, b0, b1);
            let n = numeric(a0, a1, b0, b1);
            assert!((c - n).abs() < 1e-3 * n.abs(), "{c} vs {n}");
            let sym = t.slow_covariance(b0, b1, a0, a1);
            assert!((c - sym).abs() < 1e-12 * c.abs());
        }
    }
}
