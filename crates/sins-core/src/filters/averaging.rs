//! Averaging of one static position: running means and variances of rate and specific force.

use nalgebra::Vector3;

use super::FilterError;
use crate::math;

/// The averaged readings of one static position: the input of the procedure (eq. 4, 10).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PositionReading {
    /// Mean angular rate in sensor axes, `Σ Δθ / Σ dt` \[rad/s\].
    pub rate_rad_s: Vector3<f64>,
    /// Mean specific force in sensor axes, `Σ Δv / Σ dt` \[m/s²\].
    pub specific_force_m_s2: Vector3<f64>,
    /// Standard error of the mean rate per axis \[rad/s\] (sample standard deviation / √n: exact
    /// for white noise, optimistic for correlated noise).
    pub rate_std_err_rad_s: Vector3<f64>,
    /// Standard error of the mean specific force per axis \[m/s²\].
    pub specific_force_std_err_m_s2: Vector3<f64>,
    /// Length of the averaged interval \[s\].
    pub duration_s: f64,
    /// Number of samples averaged.
    pub samples: u64,
    /// Time of the end of the first sample averaged \[s\] (0 where unknown).
    pub t_start_s: f64,
    /// Time of the end of the last sample averaged \[s\].
    pub t_end_s: f64,
}

impl PositionReading {
    /// A reading from known mean values with no noise information (standard errors 0): for
    /// readings-level simulation and tests.
    ///
    /// `const` (the procedure's empty storage is built from it in a `static` initialiser:
    /// [`crate::controller::Controller::unconfigured`]).
    pub const fn from_means(
        rate_rad_s: Vector3<f64>,
        specific_force_m_s2: Vector3<f64>,
        duration_s: f64,
    ) -> Self {
        PositionReading {
            rate_rad_s,
            specific_force_m_s2,
            rate_std_err_rad_s: super::ZERO_3,
            specific_force_std_err_m_s2: super::ZERO_3,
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

/// Length of the batches whose means give the standard errors \[s\].
pub const BATCH_S: f64 = 1.0;

/// Batches needed before the standard errors come from batch means rather than from samples.
pub const MIN_BATCHES: u64 = 10;

/// Running mean and variance (Welford, merged by Chan's formula) of pairs of vectors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Moments {
    pub(crate) n: u64,
    pub(crate) mean_w: Vector3<f64>,
    pub(crate) m2_w: Vector3<f64>,
    pub(crate) mean_f: Vector3<f64>,
    pub(crate) m2_f: Vector3<f64>,
}

impl Default for Moments {
    fn default() -> Self {
        Self::EMPTY
    }
}

impl Moments {
    /// No pairs (`const`: see [`PositionAverager::new`]).
    const EMPTY: Moments = Moments {
        n: 0,
        mean_w: super::ZERO_3,
        m2_w: super::ZERO_3,
        mean_f: super::ZERO_3,
        m2_f: super::ZERO_3,
    };

    fn push(&mut self, w: &Vector3<f64>, f: &Vector3<f64>) {
        self.n += 1;
        let inv_n = 1.0 / self.n as f64;
        let dw = w - self.mean_w;
        self.mean_w += dw * inv_n;
        self.m2_w += dw.component_mul(&(w - self.mean_w));
        let df = f - self.mean_f;
        self.mean_f += df * inv_n;
        self.m2_f += df.component_mul(&(f - self.mean_f));
    }

    fn merge(&mut self, other: &Moments) {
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
    }

    /// Standard errors of the means: sample standard deviation / √n.
    fn std_err(&self) -> (Vector3<f64>, Vector3<f64>) {
        if self.n < 2 {
            return (Vector3::zeros(), Vector3::zeros());
        }
        let n = self.n as f64;
        let se = |m2: &Vector3<f64>| m2.map(|v| math::sqrt(v.max(0.0) / ((n - 1.0) * n)));
        (se(&self.m2_w), se(&self.m2_f))
    }
}

/// Running means of rate and specific force over one static position, with their standard
/// errors.
///
/// The means are ratios of sums of increments (`Σ Δθ / Σ dt`), so no angle is lost whatever the
/// sample intervals. The standard errors come from the spread of the means of consecutive
/// batches of `BATCH_S` (the method of batch means) once there are `MIN_BATCHES` of them,
/// else from the spread of the samples. Batch means are right for white noise and, unlike the
/// per-sample spread, stay honest for quantized increments (whose per-sample spread is a whole
/// LSB/dt although the carried remainder keeps the mean to LSB/T) and for noise correlated over
/// less than a batch.
#[derive(Debug, Clone, Copy, PartialEq)]
// The fields are the crate's for the controller's byte snapshot (`controller::snapshot`).
pub struct PositionAverager {
    pub(crate) sum_dtheta: Vector3<f64>,
    pub(crate) sum_dv: Vector3<f64>,
    pub(crate) sum_dt: f64,
    /// The samples' moments; only the count once there are [`MIN_BATCHES`] batches (see
    /// [`Self::push`]).
    pub(crate) samples: Moments,
    pub(crate) batches: Moments,
    pub(crate) batch_dtheta: Vector3<f64>,
    pub(crate) batch_dv: Vector3<f64>,
    pub(crate) batch_dt: f64,
    pub(crate) t_start_s: f64,
    pub(crate) t_end_s: f64,
}

impl Default for PositionAverager {
    fn default() -> Self {
        Self::new()
    }
}

impl PositionAverager {
    /// An empty averager.
    ///
    /// `const`, so that a controller can be built in a `static` initialiser
    /// ([`crate::controller::Controller::unconfigured`]) rather than on a microcontroller's
    /// stack.
    pub const fn new() -> Self {
        PositionAverager {
            sum_dtheta: super::ZERO_3,
            sum_dv: super::ZERO_3,
            sum_dt: 0.0,
            samples: Moments::EMPTY,
            batches: Moments::EMPTY,
            batch_dtheta: super::ZERO_3,
            batch_dv: super::ZERO_3,
            batch_dt: 0.0,
            t_start_s: 0.0,
            t_end_s: 0.0,
        }
    }

    /// Forgets everything.
    pub fn reset(&mut self) {
        *self = Self::default();
    }

    /// Number of samples added.
    pub fn samples(&self) -> u64 {
        self.samples.n
    }

    /// Σ dt of the samples added \[s\].
    pub fn duration_s(&self) -> f64 {
        self.sum_dt
    }

    /// Adds one sample: increments `dtheta_rad`, `dv_m_s` over `dt_s`, ending at `t_s`.
    ///
    /// Errors (the state is unchanged): [`FilterError::NonFinite`], [`FilterError::BadInterval`],
    /// [`FilterError::Implausible`] (the sample index is the number of samples added so far).
    pub fn push(
        &mut self,
        t_s: f64,
        dt_s: f64,
        dtheta_rad: &Vector3<f64>,
        dv_m_s: &Vector3<f64>,
    ) -> Result<(), FilterError> {
        let n = self.samples.n;
        super::check_sample(n, dt_s, dtheta_rad, dv_m_s)?;
        if !t_s.is_finite() {
            return Err(FilterError::NonFinite { sample: n });
        }
        if n == 0 {
            self.t_start_s = t_s;
        }
        self.t_end_s = t_s;
        self.sum_dtheta += dtheta_rad;
        self.sum_dv += dv_m_s;
        self.sum_dt += dt_s;
        // The samples' moments serve the standard errors only while there are fewer than
        // MIN_BATCHES batches (`reading`); the batches only ever grow (by `push` and `merge`),
        // so once there are that many the samples' means and spreads are never read again and
        // stop updating, and the count alone goes on: the readings are the same bit for bit,
        // without the seven divisions of a sample's moments (all but the first 10 s of a
        // dwell).
        if self.batches.n < MIN_BATCHES {
            self.samples.push(&(dtheta_rad / dt_s), &(dv_m_s / dt_s));
        } else {
            self.samples.n += 1;
        }
        self.batch_dtheta += dtheta_rad;
        self.batch_dv += dv_m_s;
        self.batch_dt += dt_s;
        if self.batch_dt >= BATCH_S * (1.0 - 1e-9) {
            self.end_batch();
        }
        Ok(())
    }

    fn end_batch(&mut self) {
        let t = self.batch_dt;
        self.batches
            .push(&(self.batch_dtheta / t), &(self.batch_dv / t));
        self.batch_dtheta = Vector3::zeros();
        self.batch_dv = Vector3::zeros();
        self.batch_dt = 0.0;
    }

    /// Merges another averager as if its samples had been pushed after those of `self` (the
    /// open batch of `self` is closed first, that of `other` continues).
    pub fn merge(&mut self, other: &PositionAverager) {
        if other.samples.n == 0 {
            return;
        }
        if self.samples.n == 0 {
            *self = *other;
            return;
        }
        if self.batch_dt > 0.0 {
            self.end_batch();
        }
        self.samples.merge(&other.samples);
        self.batches.merge(&other.batches);
        self.batch_dtheta = other.batch_dtheta;
        self.batch_dv = other.batch_dv;
        self.batch_dt = other.batch_dt;
        self.sum_dtheta += other.sum_dtheta;
        self.sum_dv += other.sum_dv;
        self.sum_dt += other.sum_dt;
        self.t_end_s = other.t_end_s;
    }

    /// The reading so far. Errors: [`FilterError::Empty`] before the first sample.
    pub fn reading(&self) -> Result<PositionReading, FilterError> {
        if self.samples.n == 0 {
            return Err(FilterError::Empty);
        }
        let (rate_se, force_se) = if self.batches.n >= MIN_BATCHES {
            self.batches.std_err()
        } else {
            self.samples.std_err()
        };
        Ok(PositionReading {
            rate_rad_s: self.sum_dtheta / self.sum_dt,
            specific_force_m_s2: self.sum_dv / self.sum_dt,
            rate_std_err_rad_s: rate_se,
            specific_force_std_err_m_s2: force_se,
            duration_s: self.sum_dt,
            samples: self.samples.n,
            t_start_s: self.t_start_s,
            t_end_s: self.t_end_s,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Fewer than MIN_BATCHES batches: standard errors from the samples, checked against a
    /// two-pass computation; merging equals pushing in order.
    #[test]
    fn mean_variance_and_merge() {
        let mut a = PositionAverager::new();
        let mut b = PositionAverager::new();
        let mut whole = PositionAverager::new();
        let dt = 0.01;
        let mut xs = Vec::new();
        for k in 0..900u32 {
            let x = f64::from(k % 7) - 3.0;
            xs.push(x);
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
        assert!((r1.duration_s - 9.0).abs() < 1e-9);
        let n = xs.len() as f64;
        let mean = xs.iter().sum::<f64>() / n;
        let var = xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1.0);
        let expect = 0.01 * (var / n).sqrt();
        let got = r1.specific_force_std_err_m_s2.x;
        assert!((got - expect).abs() / expect < 1e-9, "{got} vs {expect}");
    }

    /// Quantized increments with the remainder carried: the per-sample spread is an LSB per
    /// sample although the mean is good to LSB/T. Batch means of 1 s shrink the reported error
    /// by about √(1 s/dt) = 10 at 100 Hz (they still over-state it: each batch mean is good to
    /// LSB/1 s only).
    #[test]
    fn batch_means_for_quantized_increments() {
        let (lsb, dt, rate): (f64, f64, f64) = (4.848e-6, 0.01, 7.3e-5 * 0.5);
        let mut avg = PositionAverager::new();
        let mut carried: f64 = 0.0;
        let mut per_sample = Moments::default();
        for k in 0..6000u32 {
            let want = rate * dt + carried;
            let q = (want / lsb).round() * lsb;
            carried = want - q;
            let v = Vector3::new(q, 0.0, 0.0);
            per_sample.push(&(v / dt), &Vector3::zeros());
            avg.push(f64::from(k + 1) * dt, dt, &v, &Vector3::zeros())
                .unwrap();
        }
        let r = avg.reading().unwrap();
        let err = (r.rate_rad_s.x - rate).abs();
        let (sample_se, _) = per_sample.std_err();
        assert!(err <= lsb / 60.0, "{err}");
        assert!(
            r.rate_std_err_rad_s.x < 0.25 * sample_se.x,
            "{} vs {}",
            r.rate_std_err_rad_s.x,
            sample_se.x
        );
        assert!(err < 3.0 * r.rate_std_err_rad_s.x + 1e-12);
    }

    /// Past MIN_BATCHES batches the samples' moments stop updating (never read again): the
    /// standard errors are those of the batch means (against a two-pass computation), the
    /// count and the means go on, and merging long and short averagers (either order) equals
    /// pushing in order.
    #[test]
    fn long_dwells_use_the_batch_means_whatever_the_merges() {
        let dt = 0.01;
        let sample = |k: u32| {
            // A deterministic spread: a multiplicative congruence in [−1, 1).
            let x = f64::from(k.wrapping_mul(2_654_435_761) >> 8) / f64::from(1u32 << 23) - 1.0;
            (
                f64::from(k + 1) * dt,
                Vector3::new(1e-6 * x, 2e-6, -3e-6 * x) * dt,
                Vector3::new(0.01 * x, 9.8, 0.02 * x * x) * dt,
            )
        };
        let n = 2500u32; // 25 batches of 100 samples
        let mut whole = PositionAverager::new();
        let mut batch_means = Vec::new();
        let mut sum = 0.0;
        for k in 0..n {
            let (t, dth, dv) = sample(k);
            whole.push(t, dt, &dth, &dv).unwrap();
            sum += dv.x;
            if (k + 1) % 100 == 0 {
                batch_means.push(sum / 1.0);
                sum = 0.0;
            }
        }
        assert!(whole.batches.n >= MIN_BATCHES);
        let r = whole.reading().unwrap();
        assert_eq!(r.samples, u64::from(n));
        assert!((r.duration_s - 25.0).abs() < 1e-9);
        let m = batch_means.len() as f64;
        let mean = batch_means.iter().sum::<f64>() / m;
        let var = batch_means.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (m - 1.0);
        let expect = (var / m).sqrt();
        let got = r.specific_force_std_err_m_s2.x;
        assert!((got - expect).abs() / expect < 1e-9, "{got} vs {expect}");
        // Splits at 300 (a short first part), 1800 (a long one, frozen), 2450 (short last).
        for split in [300, 1800, 2450] {
            let (mut a, mut b) = (PositionAverager::new(), PositionAverager::new());
            for k in 0..n {
                let (t, dth, dv) = sample(k);
                let part = if k < split { &mut a } else { &mut b };
                part.push(t, dt, &dth, &dv).unwrap();
            }
            a.merge(&b);
            let ra = a.reading().unwrap();
            assert_eq!(ra.samples, r.samples);
            assert!((ra.rate_rad_s - r.rate_rad_s).norm() < 1e-18);
            let d = ra.specific_force_std_err_m_s2 - r.specific_force_std_err_m_s2;
            // The merge closes a's open batch early: one batch differs at most.
            assert!(d.norm() < 0.2 * expect, "split {split}: {d}");
        }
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
