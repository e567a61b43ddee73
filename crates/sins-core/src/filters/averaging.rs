//! Averaging of one static position: running means and variances of rate and specific force.

use nalgebra::Vector3;

use super::FilterError;
use crate::math;

/// The averaged readings of one static position: the input of the procedure (eq. 4, 10).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PositionReading {
    /// Mean angular rate in sensor axes, `Σ Δθ / Σ dt` [rad/s].
    pub rate_rad_s: Vector3<f64>,
    /// Mean specific force in sensor axes, `Σ Δv / Σ dt` [m/s²].
    pub specific_force_m_s2: Vector3<f64>,
    /// Standard error of the mean rate per axis [rad/s] (sample standard deviation / √n: exact
    /// for white noise, optimistic for correlated noise).
    pub rate_std_err_rad_s: Vector3<f64>,
    /// Standard error of the mean specific force per axis [m/s²].
    pub specific_force_std_err_m_s2: Vector3<f64>,
    /// Length of the averaged interval [s].
    pub duration_s: f64,
    /// Number of samples averaged.
    pub samples: u64,
    /// Time of the end of the first sample averaged [s] (0 where unknown).
    pub t_start_s: f64,
    /// Time of the end of the last sample averaged [s].
    pub t_end_s: f64,
}

impl PositionReading {
    /// A reading from known mean values with no noise information (standard errors 0): for
    /// readings-level simulation and tests.
    pub fn from_means(
        rate_rad_s: Vector3<f64>,
        specific_force_m_s2: Vector3<f64>,
        duration_s: f64,
    ) -> Self {
        PositionReading {
            rate_rad_s,
            specific_force_m_s2,
            rate_std_err_rad_s: Vector3::zeros(),
            specific_force_std_err_m_s2: Vector3::zeros(),
            duration_s,
            samples: 1,
            t_start_s: 0.0,
            t_end_s: duration_s,
        }
    }

    /// `true` when every number in the reading is finite.
    pub fn is_finite(&self) -> bool {
        self.rate_rad_s.iter().all(|x| x.is_finite())
            && self.specific_force_m_s2.iter().all(|x| x.is_finite())
            && self.rate_std_err_rad_s.iter().all(|x| x.is_finite())
            && self
                .specific_force_std_err_m_s2
                .iter()
                .all(|x| x.is_finite())
            && self.duration_s.is_finite()
    }
}

/// Running mean and variance (Welford) of rate and specific force over one static position.
///
/// The means are ratios of sums of increments (`Σ Δθ / Σ dt`), so no angle is lost whatever the
/// sample intervals; the variances are those of the per-sample rates `Δθ/dt`, from which the
/// standard errors of the means follow.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PositionAverager {
    n: u64,
    sum_dtheta: Vector3<f64>,
    sum_dv: Vector3<f64>,
    sum_dt: f64,
    mean_w: Vector3<f64>,
    m2_w: Vector3<f64>,
    mean_f: Vector3<f64>,
    m2_f: Vector3<f64>,
    t_start_s: f64,
    t_end_s: f64,
}

impl PositionAverager {
    /// An empty averager.
    pub fn new() -> Self {
        Self::default()
    }

    /// Forgets everything.
    pub fn reset(&mut self) {
        *self = Self::default();
    }

    /// Number of samples added.
    pub fn samples(&self) -> u64 {
        self.n
    }

    /// Σ dt of the samples added [s].
    pub fn duration_s(&self) -> f64 {
        self.sum_dt
    }

    /// Adds one sample: increments `dtheta_rad`, `dv_m_s` over `dt_s`, ending at `t_s`.
    ///
    /// Errors (the state is unchanged): [`FilterError::NonFinite`], [`FilterError::BadInterval`]
    /// (the sample index is the number of samples added so far).
    pub fn push(
        &mut self,
        t_s: f64,
        dt_s: f64,
        dtheta_rad: &Vector3<f64>,
        dv_m_s: &Vector3<f64>,
    ) -> Result<(), FilterError> {
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(FilterError::BadInterval {
                sample: self.n,
                dt_s,
            });
        }
        if !(t_s.is_finite()
            && dtheta_rad.iter().all(|x| x.is_finite())
            && dv_m_s.iter().all(|x| x.is_finite()))
        {
            return Err(FilterError::NonFinite { sample: self.n });
        }
        if self.n == 0 {
            self.t_start_s = t_s;
        }
        self.t_end_s = t_s;
        self.n += 1;
        self.sum_dtheta += dtheta_rad;
        self.sum_dv += dv_m_s;
        self.sum_dt += dt_s;
        let inv_n = 1.0 / self.n as f64;
        let w = dtheta_rad / dt_s;
        let f = dv_m_s / dt_s;
        let dw = w - self.mean_w;
        self.mean_w += dw * inv_n;
        self.m2_w += dw.component_mul(&(w - self.mean_w));
        let df = f - self.mean_f;
        self.mean_f += df * inv_n;
        self.m2_f += df.component_mul(&(f - self.mean_f));
        Ok(())
    }

    /// Merges another averager (Chan's parallel formula) as if its samples had been pushed after
    /// those of `self`.
    pub fn merge(&mut self, other: &PositionAverager) {
        if other.n == 0 {
            return;
        }
        if self.n == 0 {
            *self = *other;
            return;
        }
        let (na, nb) = (self.n as f64, other.n as f64);
        let n = na + nb;
        let dw = other.mean_w - self.mean_w;
        let df = other.mean_f - self.mean_f;
        self.m2_w += other.m2_w + dw.component_mul(&dw) * (na * nb / n);
        self.m2_f += other.m2_f + df.component_mul(&df) * (na * nb / n);
        self.mean_w += dw * (nb / n);
        self.mean_f += df * (nb / n);
        self.n += other.n;
        self.sum_dtheta += other.sum_dtheta;
        self.sum_dv += other.sum_dv;
        self.sum_dt += other.sum_dt;
        self.t_end_s = other.t_end_s;
    }

    /// The reading so far. Errors: [`FilterError::Empty`] before the first sample.
    pub fn reading(&self) -> Result<PositionReading, FilterError> {
        if self.n == 0 {
            return Err(FilterError::Empty);
        }
        let n = self.n as f64;
        let se = |m2: &Vector3<f64>| {
            if self.n < 2 {
                Vector3::zeros()
            } else {
                m2.map(|v| math::sqrt(v.max(0.0) / ((n - 1.0) * n)))
            }
        };
        Ok(PositionReading {
            rate_rad_s: self.sum_dtheta / self.sum_dt,
            specific_force_m_s2: self.sum_dv / self.sum_dt,
            rate_std_err_rad_s: se(&self.m2_w),
            specific_force_std_err_m_s2: se(&self.m2_f),
            duration_s: self.sum_dt,
            samples: self.n,
            t_start_s: self.t_start_s,
            t_end_s: self.t_end_s,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_variance_and_merge() {
        let mut a = PositionAverager::new();
        let mut b = PositionAverager::new();
        let mut whole = PositionAverager::new();
        let dt = 0.01;
        for k in 0..1000u32 {
            let x = f64::from(k % 7) - 3.0; // deterministic spread, mean 0 over whole periods
            let dth = Vector3::new(1e-6 + 1e-7 * x, -2e-6, 3e-6 * x) * dt;
            let dv = Vector3::new(0.01 * x, 9.8, -0.02 * x) * dt;
            let t = f64::from(k + 1) * dt;
            whole.push(t, dt, &dth, &dv).unwrap();
            if k < 400 {
                a.push(t, dt, &dth, &dv).unwrap()
            } else {
                b.push(t, dt, &dth, &dv).unwrap()
            }
        }
        a.merge(&b);
        let (r1, r2) = (whole.reading().unwrap(), a.reading().unwrap());
        assert!((r1.rate_rad_s - r2.rate_rad_s).norm() < 1e-18);
        assert!((r1.rate_std_err_rad_s - r2.rate_std_err_rad_s).norm() < 1e-15);
        assert!((r1.specific_force_m_s2.y - 9.8).abs() < 1e-12);
        assert!((r1.duration_s - 10.0).abs() < 1e-9);
        // population variance of x over the cycle (−3..3) is 4; sample std err ≈ √(4·0.01²·1000/999/1000)
        let expect = (4.0f64 * 1e-4 * 1000.0 / 999.0).sqrt() / 1000f64.sqrt();
        assert!(
            (r1.specific_force_std_err_m_s2.x - expect).abs() / expect < 0.01,
            "{}",
            r1.specific_force_std_err_m_s2.x
        );
    }

    #[test]
    fn bad_samples() {
        let mut a = PositionAverager::new();
        let z = Vector3::zeros();
        assert_eq!(a.reading(), Err(FilterError::Empty));
        assert!(matches!(
            a.push(0.0, 0.0, &z, &z),
            Err(FilterError::BadInterval { .. })
        ));
        assert!(matches!(
            a.push(0.0, -1.0, &z, &z),
            Err(FilterError::BadInterval { .. })
        ));
        let nan = Vector3::new(f64::NAN, 0.0, 0.0);
        assert!(matches!(
            a.push(0.0, 0.01, &nan, &z),
            Err(FilterError::NonFinite { sample: 0 })
        ));
        assert_eq!(a.samples(), 0);
    }
}
