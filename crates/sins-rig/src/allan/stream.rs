//! The streaming overlapping Allan deviation: one pass over the samples, memory bounded by the
//! decimation cap (see the [module docs](super#memory-and-decimation)).

use serde::{Deserialize, Serialize};

use super::error::AllanError;
use super::taus::{placement, TauSpec};

/// Samples whose mean increment is subtracted from every increment before the cumulative sum
/// (see [`AllanAccumulator`]): 1024, or the whole record when it is shorter.
const REFERENCE_SAMPLES: usize = 1024;

/// New level-0 phase points gathered before the cluster sums are updated: the inner loops then
/// run over contiguous memory (and vectorise) for every cluster size in turn.
const BLOCK: usize = 4096;

/// Options of the Allan deviation. `Default`: octave cluster times, clusters up to 32 768
/// samples undecimated, intervals within 5 % of the first.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
#[non_exhaustive]
pub struct AllanConfig {
    /// The cluster times.
    pub taus: TauSpec,
    /// The largest cluster size (samples) evaluated on the full-rate phase series; larger ones
    /// run on the phase series decimated by a power of two (≥ 1; memory per channel and level
    /// about `2·(2 cap + 1)` numbers).
    pub max_undecimated_m: u64,
    /// The relative tolerance on each sample's interval and on the step between stamps
    /// against the first sample's interval (a missing sample is a step of 2 intervals, a
    /// repeated stamp one of 0).
    pub dt_tolerance: f64,
}

impl Default for AllanConfig {
    fn default() -> Self {
        AllanConfig {
            taus: TauSpec::Octave,
            max_undecimated_m: 1 << 15,
            dt_tolerance: 0.05,
        }
    }
}

impl AllanConfig {
    /// Checks the options: `max_undecimated_m` in 1..=2⁴⁰, `dt_tolerance` in [0, 0.5).
    pub fn validate(&self) -> Result<(), AllanError> {
        if !(1..=1 << 40).contains(&self.max_undecimated_m) {
            return Err(AllanError::InvalidConfig {
                what: "max_undecimated_m",
                value: self.max_undecimated_m as f64,
            });
        }
        if !(self.dt_tolerance >= 0.0 && self.dt_tolerance < 0.5) {
            return Err(AllanError::InvalidConfig {
                what: "dt_tolerance",
                value: self.dt_tolerance,
            });
        }
        match &self.taus {
            TauSpec::PerDecade(0) => Err(AllanError::InvalidConfig {
                what: "taus per decade",
                value: 0.0,
            }),
            TauSpec::Taus(t) if t.is_empty() => Err(AllanError::InvalidConfig {
                what: "taus (empty list)",
                value: 0.0,
            }),
            TauSpec::Taus(t) => match t.iter().find(|x| !(x.is_finite() && **x > 0.0)) {
                Some(x) => Err(AllanError::InvalidConfig {
                    what: "taus (each finite and > 0)",
                    value: *x,
                }),
                None => Ok(()),
            },
            _ => Ok(()),
        }
    }
}

/// One decimated phase series: the points `x_{j d}`, j ≥ `base`, of every channel.
#[derive(Debug, Clone)]
struct Level {
    /// Decimation step d (a power of two) \[samples\].
    stride: u64,
    /// Points of this level so far (j = 0 … count − 1; j = 0 is the phase before the first
    /// sample, 0).
    count: u64,
    /// Index j of `x[c][0]`.
    base: u64,
    /// Points per channel.
    x: Vec<Vec<f64>>,
    /// Points up to this index have had their cluster terms added.
    done: u64,
}

impl Level {
    fn push(&mut self, c: usize, v: f64) {
        self.x[c].push(v);
    }

    /// Drops the oldest points beyond `keep` once the buffers hold twice that: an amortised
    /// copy of one number per point.
    fn trim(&mut self, keep: usize) {
        let len = self.x[0].len();
        if len > 2 * keep {
            let drop = len - keep;
            for x in &mut self.x {
                x.drain(..drop);
            }
            self.base += drop as u64;
        }
    }
}

/// The running sum of one cluster size.
#[derive(Debug, Clone)]
struct Cluster {
    /// Cluster size \[samples\].
    m: u64,
    /// Its level.
    level: usize,
    /// Size in points of its level, `m / stride`.
    k: u64,
    /// Σ (x_{j+2k} − 2x_{j+k} + x_j)² per channel.
    sum: Vec<f64>,
    /// Terms in the sums.
    terms: u64,
}

/// The overlapping Allan deviation of several channels, fed one sample at a time.
///
/// Each sample carries one increment per channel (Δθ \[rad\], Δv \[m/s\], or a rate times the
/// interval); the phase is their running sum. To keep the second differences of the phase
/// free of cancellation over long records, the mean increment of the first 1024 samples is
/// subtracted from every increment first: a constant rate offset, which a second difference
/// removes exactly (the deviation is unchanged up to rounding; AllanTools subtracts the
/// record's mean for the same reason).
///
/// # Examples
///
/// White rate noise of density N has ADEV N/√τ:
///
/// ```
/// use sins_rig::allan::{AllanAccumulator, AllanConfig};
/// use sins_rig::noise::NoiseRng;
///
/// let (dt, n): (f64, u64) = (0.01, 100_000);
/// let density = 1e-3; // [rad/√s]
/// let mut acc = AllanAccumulator::new(1, AllanConfig::default()).unwrap();
/// let mut rng = NoiseRng::from_state([1, 2, 3, 4]);
/// for i in 0..n {
///     let d_theta = density * dt.sqrt() * rng.standard_normal();
///     acc.push((i + 1) as f64 * dt, dt, &[d_theta]).unwrap();
/// }
/// let curves = acc.finish().unwrap();
/// let k = curves.m.iter().position(|&m| m == 16).unwrap();
/// let expect = density / (16.0 * dt).sqrt();
/// assert!((curves.adev[0][k] / expect - 1.0).abs() < 0.05);
/// ```
#[derive(Debug, Clone)]
pub struct AllanAccumulator {
    channels: usize,
    cfg: AllanConfig,
    /// Samples accepted.
    n: u64,
    dt0: f64,
    t_prev: f64,
    /// The increments of the first samples, until the reference is known.
    pending: Vec<(f64, Vec<f64>)>,
    reference: Option<Vec<f64>>,
    phase: Vec<f64>,
    levels: Vec<Level>,
    clusters: Vec<Cluster>,
    /// The last requested size placed (requested, used), to ask the sequence for the next.
    last_requested: u64,
    last_used: u64,
    /// The next cluster to activate: (requested m, level, m used).
    next: Option<(u64, u32, u64)>,
    /// Requested sizes that collapsed onto an already placed one by decimation.
    merged: u64,
    /// The deepest level any requested size can need (an explicit list's; unbounded for the
    /// sequences, which continue as long as the record).
    max_level: u32,
}

impl AllanAccumulator {
    /// An accumulator for `channels` channels (≥ 1).
    pub fn new(channels: usize, cfg: AllanConfig) -> Result<Self, AllanError> {
        cfg.validate()?;
        if channels == 0 {
            return Err(AllanError::Shape {
                what: "no channels".into(),
            });
        }
        Ok(AllanAccumulator {
            channels,
            cfg,
            n: 0,
            dt0: f64::NAN,
            t_prev: f64::NAN,
            pending: Vec::new(),
            reference: None,
            phase: vec![0.0; channels],
            levels: Vec::new(),
            clusters: Vec::new(),
            last_requested: 0,
            last_used: 0,
            next: None,
            merged: 0,
            max_level: u32::MAX,
        })
    }

    /// The number of channels.
    pub fn channels(&self) -> usize {
        self.channels
    }

    /// Samples accepted so far.
    pub fn samples(&self) -> u64 {
        self.n
    }

    /// Phase points held per channel over all levels (the memory in use, in numbers per
    /// channel): bounded by about `(levels + 1)·2·(2 cap + 1) + 4096` whatever the record's
    /// length, see the [module docs](super#memory-and-decimation).
    pub fn buffered_points(&self) -> usize {
        self.levels.iter().map(|l| l.x[0].len()).sum::<usize>() + self.pending.len()
    }

    /// Decimation levels in use (level 0 is the full-rate phase).
    pub fn levels(&self) -> usize {
        self.levels.len()
    }

    /// Adds one sample: the stamp `t_s` of its end \[s\], its interval `dt_s` \[s\] and one
    /// increment per channel. The first sample fixes the interval τ₀; every later one must
    /// have an interval and a step from the previous stamp within
    /// [`AllanConfig::dt_tolerance`] of it, else a typed error names the sample (a gap, a
    /// repeated stamp, a changed rate), and the accumulator is left as before the call.
    pub fn push(&mut self, t_s: f64, dt_s: f64, increments: &[f64]) -> Result<(), AllanError> {
        self.check(t_s, dt_s, increments)?;
        self.accept(t_s, dt_s, increments);
        Ok(())
    }

    /// [`Self::push`] with mean rates (one per channel) instead of increments: each is
    /// multiplied by the first sample's interval τ₀, so the phase is the rate series'
    /// cumulative sum times τ₀ (AllanTools' `frequency2phase`).
    pub fn push_rates(&mut self, t_s: f64, dt_s: f64, rates: &[f64]) -> Result<(), AllanError> {
        self.check(t_s, dt_s, rates)?;
        let dt0 = if self.n == 0 { dt_s } else { self.dt0 };
        let inc: Vec<f64> = rates.iter().map(|r| r * dt0).collect();
        self.accept(t_s, dt_s, &inc);
        Ok(())
    }

    fn check(&self, t_s: f64, dt_s: f64, v: &[f64]) -> Result<(), AllanError> {
        let sample = self.n;
        if v.len() != self.channels {
            return Err(AllanError::Shape {
                what: format!(
                    "sample {sample}: {} values, expected {} channels",
                    v.len(),
                    self.channels
                ),
            });
        }
        if !t_s.is_finite() {
            return Err(AllanError::NonFinite {
                sample,
                what: "t_s".into(),
            });
        }
        if !dt_s.is_finite() {
            return Err(AllanError::NonFinite {
                sample,
                what: "dt_s".into(),
            });
        }
        if let Some(c) = v.iter().position(|x| !x.is_finite()) {
            return Err(AllanError::NonFinite {
                sample,
                what: format!("channel {c}"),
            });
        }
        let tol = self.cfg.dt_tolerance;
        if self.n == 0 {
            if dt_s <= 0.0 {
                return Err(AllanError::NonUniformInterval {
                    sample,
                    dt_s,
                    expected_s: dt_s,
                    tolerance: tol,
                });
            }
            return Ok(());
        }
        let dt0 = self.dt0;
        if (dt_s - dt0).abs() > tol * dt0 {
            return Err(AllanError::NonUniformInterval {
                sample,
                dt_s,
                expected_s: dt0,
                tolerance: tol,
            });
        }
        let step = t_s - self.t_prev;
        if step <= 0.0 {
            return Err(AllanError::TimeNotIncreasing {
                sample,
                t_s,
                previous_t_s: self.t_prev,
            });
        }
        if (step - dt0).abs() > tol * dt0 {
            return Err(AllanError::Gap {
                sample,
                t_s,
                previous_t_s: self.t_prev,
                expected_s: dt0,
            });
        }
        Ok(())
    }

    fn accept(&mut self, t_s: f64, dt_s: f64, inc: &[f64]) {
        if self.n == 0 {
            self.dt0 = dt_s;
            self.start_levels();
        }
        self.n += 1;
        self.t_prev = t_s;
        if self.reference.is_none() {
            self.pending.push((t_s, inc.to_vec()));
            if self.pending.len() >= REFERENCE_SAMPLES {
                self.flush_pending();
            }
            return;
        }
        self.add(inc);
    }

    fn start_levels(&mut self) {
        if let TauSpec::Taus(t) = &self.cfg.taus {
            let cap = self.cfg.max_undecimated_m;
            self.max_level = t
                .iter()
                .filter_map(|x| super::taus::m_of_tau(*x, self.dt0))
                .map(|m| placement(m, cap).0)
                .max()
                .unwrap_or(0);
        }
        self.levels.push(Level {
            stride: 1,
            count: 1,
            base: 0,
            x: vec![vec![0.0]; self.channels],
            done: 1,
        });
        self.advance_sequence();
    }

    /// The mean of the buffered increments becomes the reference; they are then added.
    fn flush_pending(&mut self) {
        let pending = std::mem::take(&mut self.pending);
        let mut r = vec![0.0; self.channels];
        for (_, v) in &pending {
            for (a, x) in r.iter_mut().zip(v) {
                *a += x;
            }
        }
        let len = pending.len().max(1) as f64;
        r.iter_mut().for_each(|a| *a /= len);
        self.reference = Some(r);
        for (_, v) in &pending {
            self.add(v);
        }
    }

    #[inline]
    fn add(&mut self, inc: &[f64]) {
        let r = self.reference.as_deref().unwrap_or(&[]);
        let l0 = &mut self.levels[0];
        for c in 0..self.channels {
            self.phase[c] += inc[c] - r[c];
            l0.x[c].push(self.phase[c]);
        }
        l0.count += 1;
        if (l0.count - l0.done) as usize >= BLOCK {
            self.process();
        }
    }

    /// Asks the sequence for the next requested size and places it.
    fn advance_sequence(&mut self) {
        let cap = self.cfg.max_undecimated_m;
        loop {
            match self.cfg.taus.next_m(self.last_requested, self.dt0) {
                None => {
                    self.next = None;
                    return;
                }
                Some(m) => {
                    self.last_requested = m;
                    let (level, used) = placement(m, cap);
                    if used <= self.last_used {
                        self.merged += 1;
                        continue;
                    }
                    self.next = Some((m, level, used));
                    return;
                }
            }
        }
    }

    /// Feeds the new level-0 points to the decimated levels, activates the clusters whose
    /// first term the record now holds, adds every new term, and trims the buffers.
    fn process(&mut self) {
        let keep = (2 * self.cfg.max_undecimated_m + 1) as usize;
        let (from, to) = (self.levels[0].done, self.levels[0].count);
        // Decimated levels take every d-th level-0 point.
        for li in 1..self.levels.len() {
            let (lower, rest) = self.levels.split_at_mut(li);
            let l0 = &lower[0];
            let lv = &mut rest[0];
            let d = lv.stride;
            let mut i = from.div_ceil(d) * d;
            while i < to {
                let at = (i - l0.base) as usize;
                for c in 0..self.channels {
                    lv.push(c, l0.x[c][at]);
                }
                lv.count += 1;
                i += d;
            }
        }
        // A level that is about to drop points it still holds from the start hands every
        // second point to a new coarser level first, so that level starts complete.
        loop {
            let last = self.levels.last().expect("level 0 exists");
            let wanted = self.levels.len() <= self.max_level as usize;
            if !wanted || last.base > 0 || last.x[0].len() <= 2 * keep {
                break;
            }
            let stride = last.stride * 2;
            let x: Vec<Vec<f64>> = last
                .x
                .iter()
                .map(|v| v.iter().step_by(2).copied().collect())
                .collect();
            let count = x[0].len() as u64;
            self.levels.push(Level {
                stride,
                count,
                base: 0,
                x,
                done: 1,
            });
        }
        // Activate: a cluster of k points at a level has its first term at point 2k.
        while let Some((_, level, used)) = self.next {
            let level = level as usize;
            let d = 1u64 << level;
            let k = used / d;
            if level >= self.levels.len() || self.levels[level].count < 2 * k + 1 {
                break;
            }
            self.clusters.push(Cluster {
                m: used,
                level,
                k,
                sum: vec![0.0; self.channels],
                terms: 0,
            });
            self.last_used = used;
            self.advance_sequence();
        }
        // New terms of every active cluster.
        for cl in &mut self.clusters {
            let lv = &self.levels[cl.level];
            let start = first_unseen(cl, lv);
            if start >= lv.count {
                continue;
            }
            let (i0, i1) = ((start - lv.base) as usize, (lv.count - lv.base) as usize);
            let k = cl.k as usize;
            for c in 0..self.channels {
                cl.sum[c] += second_difference_sum(&lv.x[c], i0, i1, k);
            }
            cl.terms += lv.count - start;
        }
        for lv in &mut self.levels {
            lv.done = lv.count;
            lv.trim(keep);
        }
    }

    /// Adds the last terms and returns the deviations (see [`AllanCurves`]); an error if the
    /// record is too short for the smallest cluster size.
    pub fn finish(mut self) -> Result<AllanCurves, AllanError> {
        if self.reference.is_none() {
            self.flush_pending();
        }
        if self.n == 0 {
            return Err(AllanError::TooShort {
                samples: 0,
                needed: 3,
            });
        }
        self.process();
        let dt = self.dt0;
        let first_m = self.cfg.taus.next_m(0, dt).unwrap_or(1);
        let mut out = AllanCurves {
            channels: self.channels,
            dt_s: dt,
            samples: self.n,
            m: vec![],
            tau_s: vec![],
            decimation: vec![],
            terms: vec![],
            phase_points: vec![],
            adev: vec![vec![]; self.channels],
            omitted_tau_s: vec![],
            merged_by_decimation: self.merged,
        };
        for cl in &self.clusters {
            if cl.terms < 2 {
                if let TauSpec::Taus(_) = self.cfg.taus {
                    out.omitted_tau_s.push(cl.m as f64 * dt);
                }
                continue;
            }
            let lv = &self.levels[cl.level];
            out.m.push(cl.m);
            out.tau_s.push(cl.m as f64 * dt);
            out.decimation.push(lv.stride);
            out.terms.push(cl.terms);
            out.phase_points.push(lv.count);
            let tau = cl.m as f64 * dt;
            for c in 0..self.channels {
                out.adev[c].push((cl.sum[c] / (2.0 * cl.terms as f64)).sqrt() / tau);
            }
        }
        if let TauSpec::Taus(taus) = &self.cfg.taus {
            // Requested times shorter than half a sample, and sizes never activated (the
            // record is shorter than 2m + 1 samples).
            out.omitted_tau_s.extend(
                taus.iter()
                    .filter(|t| super::taus::m_of_tau(**t, dt).is_none()),
            );
            while let Some((_, _, used)) = self.next {
                out.omitted_tau_s.push(used as f64 * dt);
                self.last_used = used;
                self.advance_sequence();
            }
        }
        if out.m.is_empty() {
            return Err(AllanError::TooShort {
                samples: self.n,
                needed: 2 * first_m + 1,
            });
        }
        Ok(out)
    }
}

/// The first point of `lv` whose term `cl` has not yet added (a cluster activated in this
/// block starts at its first term, 2k; an older one where the level's last update stopped).
fn first_unseen(cl: &Cluster, lv: &Level) -> u64 {
    if cl.terms == 0 {
        2 * cl.k
    } else {
        lv.done
    }
}

/// Σ_{i0 ≤ i < i1} (x_i − 2x_{i−k} + x_{i−2k})², in eight interleaved partial sums (so the
/// loop vectorises; the block's sum is then added to the running total).
fn second_difference_sum(x: &[f64], i0: usize, i1: usize, k: usize) -> f64 {
    const L: usize = 8;
    let a = &x[i0..i1];
    let b = &x[i0 - k..i1 - k];
    let c = &x[i0 - 2 * k..i1 - 2 * k];
    let mut acc = [0.0f64; L];
    let (ac, bc, cc) = (a.chunks_exact(L), b.chunks_exact(L), c.chunks_exact(L));
    let (ar, br, cr) = (ac.remainder(), bc.remainder(), cc.remainder());
    for ((a8, b8), c8) in ac.zip(bc).zip(cc) {
        // Fixed-size views: no bounds checks, one vector lane per partial sum.
        let (a8, b8, c8): (&[f64; L], &[f64; L], &[f64; L]) = (
            a8.try_into().expect("chunk of L"),
            b8.try_into().expect("chunk of L"),
            c8.try_into().expect("chunk of L"),
        );
        for l in 0..L {
            let d = a8[l] - 2.0 * b8[l] + c8[l];
            acc[l] += d * d;
        }
    }
    let mut s = acc.iter().sum::<f64>();
    for ((a, b), c) in ar.iter().zip(br).zip(cr) {
        let d = a - 2.0 * b + c;
        s += d * d;
    }
    s
}

/// The overlapping Allan deviations of a record, per channel, at the cluster sizes the record
/// holds two terms for.
///
/// Point `p` is the cluster size `m[p]` (τ = `tau_s[p]`), evaluated on the phase decimated by
/// `decimation[p]` (1: the full-rate overlapping estimator, NIST SP 1065 eq. 11, equal to
/// AllanTools' `oadev`; `d > 1`: the same estimator on every d-th phase point, see the
/// [module docs](super#memory-and-decimation)).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AllanCurves {
    /// Channels.
    pub channels: usize,
    /// Sample interval τ₀ \[s\] (the first sample's).
    pub dt_s: f64,
    /// Samples in the record (N increments; N + 1 phase points).
    pub samples: u64,
    /// Cluster sizes \[samples\].
    pub m: Vec<u64>,
    /// Cluster times `m·τ₀` \[s\].
    pub tau_s: Vec<f64>,
    /// Decimation step of the phase series each point was computed on \[samples\].
    pub decimation: Vec<u64>,
    /// Terms of each point's overlapping sum (AllanTools' `ns`).
    pub terms: Vec<u64>,
    /// Phase points of the (decimated) series each point was computed on (the `N` of its
    /// equivalent degrees of freedom).
    pub phase_points: Vec<u64>,
    /// `adev[c][p]`: the deviation of channel c at point p, in the channel's rate unit
    /// (increment unit per second: rad/s for Δθ, m/s² for Δv).
    pub adev: Vec<Vec<f64>>,
    /// Requested cluster times \[s\] the record is too short for (an explicit list only; the
    /// automatic sequences end where the record does).
    pub omitted_tau_s: Vec<f64>,
    /// Requested sizes that decimation rounded onto an already evaluated one (dropped).
    pub merged_by_decimation: u64,
}
