//! The methods compared, and sets of them.

use serde::Serialize;
use sins_core::procedure::{ObservationModel, ProcedureConfig, TurnSource};

/// An alignment / calibration method compared.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// The known two-vector method (eq. 1) on the raw readings of the last position.
    TwoVector,
    /// The proposed method, `Paper` observation model (eqs. 7, 13), commanded turns.
    Paper,
    /// The proposed method, physically consistent model, commanded turns.
    Consistent,
    /// The consistent model with the turns measured by the gyros.
    ConsistentGyroTurns,
}

impl Method {
    /// All four.
    pub const ALL: [Method; 4] = [
        Method::TwoVector,
        Method::Paper,
        Method::Consistent,
        Method::ConsistentGyroTurns,
    ];

    /// The position in [`Self::ALL`] (and in the per-method arrays of a trial's errors,
    /// [`crate::montecarlo::TrialResult`]).
    pub const fn index(self) -> usize {
        match self {
            Method::TwoVector => 0,
            Method::Paper => 1,
            Method::Consistent => 2,
            Method::ConsistentGyroTurns => 3,
        }
    }

    /// Whether the readings-level Monte Carlo runs it for a chunk of trials at once: the
    /// `Paper` model in SIMD lanes gives the paper method and, with it, the two-vector
    /// attitude.
    pub const fn batched(self) -> bool {
        matches!(self, Method::TwoVector | Method::Paper)
    }

    /// A short name.
    pub fn name(self) -> &'static str {
        match self {
            Method::TwoVector => "two-vector",
            Method::Paper => "paper model",
            Method::Consistent => "consistent model",
            Method::ConsistentGyroTurns => "consistent + gyro turns",
        }
    }

    pub(crate) fn procedure(self, base: &ProcedureConfig) -> ProcedureConfig {
        match self {
            Method::TwoVector | Method::Paper => {
                let mut cfg = *base;
                cfg.model = ObservationModel::Paper;
                cfg
            }
            Method::Consistent => {
                let mut cfg = *base;
                cfg.model = ObservationModel::Consistent;
                cfg
            }
            Method::ConsistentGyroTurns => {
                let mut cfg = *base;
                cfg.model = ObservationModel::Consistent;
                cfg.turns = TurnSource::Measured;
                cfg
            }
        }
    }
}

/// A set of [`Method`]s: which of them a run computes (a method left out costs nothing).
///
/// ```
/// use sins_lab::experiment::{Method, MethodSet};
///
/// let mut s = MethodSet::of(&[Method::Consistent, Method::TwoVector]);
/// assert!(s.contains(Method::TwoVector) && !s.contains(Method::Paper));
/// s.insert(Method::Paper);
/// // Iteration is in `Method::ALL` order, whatever the order of insertion.
/// let all: Vec<Method> = s.iter().collect();
/// assert_eq!(all, [Method::TwoVector, Method::Paper, Method::Consistent]);
/// assert_eq!(MethodSet::ALL.len(), 4);
/// assert_eq!(Method::ALL.into_iter().collect::<MethodSet>(), MethodSet::ALL);
/// assert!(MethodSet::EMPTY.is_empty());
/// ```
#[derive(Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct MethodSet(u8);

impl MethodSet {
    /// No method.
    pub const EMPTY: MethodSet = MethodSet(0);

    /// Every method of [`Method::ALL`].
    pub const ALL: MethodSet = MethodSet::of(&Method::ALL);

    /// The set of `methods`.
    pub const fn of(methods: &[Method]) -> MethodSet {
        let mut s = MethodSet::EMPTY;
        let mut i = 0;
        while i < methods.len() {
            s = s.with(methods[i]);
            i += 1;
        }
        s
    }

    const fn bit(m: Method) -> u8 {
        1 << m.index()
    }

    /// This set and `m`.
    pub const fn with(self, m: Method) -> MethodSet {
        MethodSet(self.0 | Self::bit(m))
    }

    /// Adds `m`.
    pub fn insert(&mut self, m: Method) {
        *self = self.with(m);
    }

    /// Whether `m` is in the set.
    pub const fn contains(self, m: Method) -> bool {
        self.0 & Self::bit(m) != 0
    }

    /// The number of methods in the set.
    pub const fn len(self) -> usize {
        self.0.count_ones() as usize
    }

    /// Whether the set has no method.
    pub const fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// The methods of the set, in [`Method::ALL`] order.
    pub fn iter(self) -> Methods {
        Methods { set: self, next: 0 }
    }
}

impl From<Method> for MethodSet {
    fn from(m: Method) -> Self {
        MethodSet::EMPTY.with(m)
    }
}

impl FromIterator<Method> for MethodSet {
    fn from_iter<I: IntoIterator<Item = Method>>(methods: I) -> Self {
        let mut s = MethodSet::EMPTY;
        for m in methods {
            s.insert(m);
        }
        s
    }
}

impl IntoIterator for MethodSet {
    type Item = Method;
    type IntoIter = Methods;

    fn into_iter(self) -> Methods {
        self.iter()
    }
}

/// The methods of a [`MethodSet`], in [`Method::ALL`] order ([`MethodSet::iter`]).
#[derive(Debug, Clone)]
pub struct Methods {
    set: MethodSet,
    next: usize,
}

impl Iterator for Methods {
    type Item = Method;

    fn next(&mut self) -> Option<Method> {
        while let Some(&m) = Method::ALL.get(self.next) {
            self.next += 1;
            if self.set.contains(m) {
                return Some(m);
            }
        }
        None
    }
}

impl std::fmt::Debug for MethodSet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_set().entries(self.iter()).finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn index_is_the_place_in_all() {
        for (k, m) in Method::ALL.iter().enumerate() {
            assert_eq!(m.index(), k);
        }
    }

    #[test]
    fn a_set_holds_what_was_put_in_it() {
        // Every one of the 16 subsets, built by insertion, contains exactly its members.
        for bits in 0u8..16 {
            let members: Vec<Method> = Method::ALL
                .into_iter()
                .enumerate()
                .filter(|(k, _)| bits >> k & 1 == 1)
                .map(|(_, m)| m)
                .collect();
            let mut s = MethodSet::EMPTY;
            for m in members.iter().rev() {
                s.insert(*m);
            }
            assert_eq!(s, MethodSet::of(&members));
            assert_eq!(s.len(), members.len());
            assert_eq!(s.is_empty(), members.is_empty());
            assert_eq!(s.iter().collect::<Vec<_>>(), members);
            assert_eq!(s.into_iter().collect::<Vec<_>>(), members);
            for m in Method::ALL {
                assert_eq!(s.contains(m), members.contains(&m), "{s:?} {m:?}");
            }
        }
        assert_eq!(format!("{:?}", MethodSet::from(Method::Paper)), "{Paper}");
    }
}
