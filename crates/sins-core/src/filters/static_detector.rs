//! A static-interval detector for logs that carry no turntable state.
//!
//! The stream is cut into blocks of [`StaticDetectorConfig::block_s`]. A block is *static* when
//! its mean rate is below an absolute limit (on a fixed base only the Earth rate, 15 deg/h, is
//! seen; a turn at constant rate is not static) and its mean rate and specific force differ from
//! the previous block's by less than the thresholds (a turn about a horizontal axis changes the
//! specific force). A block goes into the current interval only when it and both its neighbours
//! are static, so the blocks at the edges of a turn — which may hold part of the motion — are
//! left out. An interval ends at the first moving block and is handed on as one
//! [`PositionReading`] when it lasted at least `min_duration_s`.
//!
//! Thresholds act on block means, so white noise and a slightly disturbed base (a vehicle
//! rocking on its suspension) average down before they are compared.

use nalgebra::Vector3;

use super::{FilterError, PositionAverager, PositionReading};
use crate::units::DEG;

/// Options of [`StaticDetector`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StaticDetectorConfig {
    /// Block length \[s\]. Default 1 s.
    pub block_s: f64,
    /// Largest block-mean angular rate magnitude of a static block \[rad/s\]. Default 0.2 deg/s
    /// (80 times the Earth rate; a turntable turning slower than this is not seen as moving).
    pub max_rate_rad_s: f64,
    /// Largest change of the block-mean rate between neighbouring static blocks \[rad/s\].
    /// Default 0.05 deg/s.
    pub rate_change_rad_s: f64,
    /// Largest change of the block-mean specific force between neighbouring static blocks
    /// \[m/s²\]. Default 0.05 m/s² (a tilt of 0.3°).
    pub force_change_m_s2: f64,
    /// Shortest interval handed on \[s\]. Default 5 s.
    pub min_duration_s: f64,
}

impl Default for StaticDetectorConfig {
    fn default() -> Self {
        StaticDetectorConfig {
            block_s: 1.0,
            max_rate_rad_s: 0.2 * DEG,
            rate_change_rad_s: 0.05 * DEG,
            force_change_m_s2: 0.05,
            min_duration_s: 5.0,
        }
    }
}

impl StaticDetectorConfig {
    fn validate(&self) -> Result<(), FilterError> {
        let check = |what, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(FilterError::InvalidConfig { what, value: v })
            }
        };
        check("block_s", self.block_s)?;
        check("max_rate_rad_s", self.max_rate_rad_s)?;
        check("rate_change_rad_s", self.rate_change_rad_s)?;
        check("force_change_m_s2", self.force_change_m_s2)?;
        if !(self.min_duration_s.is_finite() && self.min_duration_s >= 0.0) {
            return Err(FilterError::InvalidConfig {
                what: "min_duration_s",
                value: self.min_duration_s,
            });
        }
        Ok(())
    }
}

/// Streaming static-interval detector: feed samples, get one [`PositionReading`] per static
/// interval. Fixed-size state, no allocation.
#[derive(Debug, Clone)]
pub struct StaticDetector {
    cfg: StaticDetectorConfig,
    block: PositionAverager,
    prev: Option<PositionAverager>,
    prev_static: bool,
    prevprev_static: bool,
    interval: PositionAverager,
    samples: u64,
}

impl StaticDetector {
    /// A detector with the given options. Errors: [`FilterError::InvalidConfig`].
    pub fn new(cfg: StaticDetectorConfig) -> Result<Self, FilterError> {
        cfg.validate()?;
        Ok(StaticDetector {
            cfg,
            block: PositionAverager::new(),
            prev: None,
            prev_static: false,
            prevprev_static: false,
            interval: PositionAverager::new(),
            samples: 0,
        })
    }

    /// Adds one sample; returns the reading of a static interval when this sample closed one.
    ///
    /// Errors (the sample is not used): [`FilterError::NonFinite`], [`FilterError::BadInterval`],
    /// [`FilterError::Implausible`],
    /// with the index of the sample in the whole stream.
    pub fn push(
        &mut self,
        t_s: f64,
        dt_s: f64,
        dtheta_rad: &Vector3<f64>,
        dv_m_s: &Vector3<f64>,
    ) -> Result<Option<PositionReading>, FilterError> {
        let index = self.samples;
        self.block
            .push(t_s, dt_s, dtheta_rad, dv_m_s)
            .map_err(|e| match e {
                FilterError::NonFinite { .. } => FilterError::NonFinite { sample: index },
                FilterError::BadInterval { dt_s, .. } => FilterError::BadInterval {
                    sample: index,
                    dt_s,
                },
                FilterError::Implausible { what, value, .. } => FilterError::Implausible {
                    sample: index,
                    what,
                    value,
                },
                other => other,
            })?;
        self.samples += 1;
        if self.block.duration_s() + 1e-9 * self.cfg.block_s < self.cfg.block_s {
            return Ok(None);
        }
        let block = core::mem::take(&mut self.block);
        Ok(self.end_block(block))
    }

    /// Ends the stream: the reading of the interval still open, if long enough.
    pub fn finish(&mut self) -> Option<PositionReading> {
        // The last full block counts if it and the one before were static (no motion follows).
        if let Some(prev) = self.prev.take() {
            if self.prev_static && self.prevprev_static {
                self.interval.merge(&prev);
            }
        }
        self.prev_static = false;
        self.prevprev_static = false;
        self.block.reset();
        self.close()
    }

    fn end_block(&mut self, block: PositionAverager) -> Option<PositionReading> {
        let Ok(b) = block.reading() else { return None };
        let is_static = b.rate_rad_s.norm() <= self.cfg.max_rate_rad_s
            // Only a static neighbour is a reference: right after a turn the first quiet block
            // is judged by the absolute limit alone.
            && match self.prev.as_ref().filter(|_| self.prev_static).and_then(|p| p.reading().ok()) {
                Some(p) => {
                    (b.rate_rad_s - p.rate_rad_s).norm() <= self.cfg.rate_change_rad_s
                        && (b.specific_force_m_s2 - p.specific_force_m_s2).norm() <= self.cfg.force_change_m_s2
                }
                None => true,
            };
        let mut out = None;
        if let Some(prev) = self.prev {
            if self.prevprev_static && self.prev_static && is_static {
                self.interval.merge(&prev);
            } else if !is_static {
                out = self.close();
            }
        }
        // The very first block has no left neighbour: treat the start of the record as static
        // so that a record beginning at rest keeps its first second.
        self.prevprev_static = if self.prev.is_none() {
            true
        } else {
            self.prev_static
        };
        self.prev_static = is_static;
        self.prev = Some(block);
        out
    }

    fn close(&mut self) -> Option<PositionReading> {
        let r = self.interval.reading().ok();
        self.interval.reset();
        r.filter(|r| r.duration_s >= self.cfg.min_duration_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Static 20 s, a 90° turn about z at 10 deg/s, static 20 s: two readings, edges excluded.
    #[test]
    fn finds_two_positions_around_a_turn() {
        let mut d = StaticDetector::new(StaticDetectorConfig::default()).unwrap();
        let dt = 0.01;
        let g = Vector3::new(0.0, 0.0, 9.8);
        let mut out = [None, None, None];
        let mut k = 0;
        let mut t = 0.0;
        let mut emit = |r: Option<PositionReading>, out: &mut [Option<PositionReading>; 3]| {
            if let Some(r) = r {
                out[k] = Some(r);
                k += 1;
            }
        };
        for i in 0..5000 {
            t += dt;
            let moving = (2000..2900).contains(&i);
            let w = if moving {
                Vector3::new(0.0, 0.0, 10.0 * DEG)
            } else {
                Vector3::new(1e-5, 0.0, 5e-5)
            };
            emit(d.push(t, dt, &(w * dt), &(g * dt)).unwrap(), &mut out);
        }
        emit(d.finish(), &mut out);
        let a = out[0].unwrap();
        let b = out[1].unwrap();
        assert!(out[2].is_none());
        assert!(
            (a.rate_rad_s - Vector3::new(1e-5, 0.0, 5e-5)).norm() < 1e-15,
            "{a:?}"
        );
        assert!((b.rate_rad_s - Vector3::new(1e-5, 0.0, 5e-5)).norm() < 1e-15);
        assert!(a.t_end_s <= 20.0 + 1e-9 && a.duration_s >= 17.9, "{a:?}");
        assert!(b.t_start_s >= 30.0 && b.duration_s >= 19.9, "{b:?}");
    }

    #[test]
    fn bad_config_and_samples() {
        let cfg = StaticDetectorConfig {
            block_s: -1.0,
            ..Default::default()
        };
        assert!(matches!(
            StaticDetector::new(cfg),
            Err(FilterError::InvalidConfig {
                what: "block_s",
                ..
            })
        ));
        let mut d = StaticDetector::new(StaticDetectorConfig::default()).unwrap();
        let z = Vector3::zeros();
        d.push(0.01, 0.01, &z, &z).unwrap();
        let nan = Vector3::new(0.0, f64::NAN, 0.0);
        assert_eq!(
            d.push(0.02, 0.01, &nan, &z),
            Err(FilterError::NonFinite { sample: 1 })
        );
    }
}
