//! The random streams of a trial: ChaCha8 keyed per `(seed, trial)`, one stream per purpose.
//!
//! # Examples
//!
//! A trial's streams are reproducible from `(seed, trial)`, and different trials or purposes
//! draw different numbers:
//!
//! ```
//! use rand::RngCore;
//! use sins_rig::sim::{noise_rng, seed_for_trial, trial_rng, RngStream};
//!
//! assert_eq!(seed_for_trial(7, 3), seed_for_trial(7, 3));
//! assert_ne!(seed_for_trial(7, 3), seed_for_trial(7, 4));
//! let draw = |trial, stream| trial_rng(7, trial, stream).next_u64();
//! assert_eq!(draw(3, RngStream::Noise), draw(3, RngStream::Noise));
//! assert_ne!(draw(3, RngStream::Noise), draw(4, RngStream::Noise));
//! assert_ne!(draw(3, RngStream::Noise), draw(3, RngStream::ImuConstants));
//! assert_eq!(noise_rng(7, 3).next_bits(), noise_rng(7, 3).next_bits());
//! ```

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::noise::NoiseRng;

/// The random streams of a trial.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum RngStream {
    /// Turntable errors.
    Turntable = 0,
    /// The IMU's per-trial constants (turn-on bias, scale factor, misalignment).
    ImuConstants = 1,
    /// The IMU noise (white, Gauss–Markov, random walk).
    Noise = 2,
    /// The phases (and random frequencies) of the base's motion ([`super::base`]).
    Base = 3,
}

fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The 256-bit ChaCha key of trial `trial` of a run seeded with `seed`. Distinct
/// `(seed, trial)` pairs give distinct keys (the first two words are bijections of `seed` and
/// `trial`), so trials are independent streams.
pub fn seed_for_trial(seed: u64, trial: u64) -> [u8; 32] {
    let w0 = splitmix64(seed);
    let w1 = splitmix64(trial ^ 0x5EED_0F71_21A1);
    let w2 = splitmix64(w0 ^ w1.rotate_left(17));
    let w3 = splitmix64(w2.wrapping_add(trial));
    let mut key = [0u8; 32];
    for (i, w) in [w0, w1, w2, w3].iter().enumerate() {
        key[8 * i..8 * i + 8].copy_from_slice(&w.to_le_bytes());
    }
    key
}

/// The generator of one stream of one trial.
pub fn trial_rng(seed: u64, trial: u64, stream: RngStream) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::from_seed(seed_for_trial(seed, trial));
    rng.set_stream(stream as u64);
    rng
}

/// The noise generator of trial `trial` of a run seeded with `seed`: xoshiro256++ keyed by
/// the trial's ChaCha8 [`RngStream::Noise`] stream (ChaCha8 is too slow for 18 normals per
/// sample; it still derives the key, so trials are independent streams).
pub fn noise_rng(seed: u64, trial: u64) -> NoiseRng {
    NoiseRng::from_rng(&mut trial_rng(seed, trial, RngStream::Noise))
}
#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trial_keys_differ() {
        assert_ne!(seed_for_trial(0, 0), seed_for_trial(0, 1));
        assert_ne!(seed_for_trial(0, 1), seed_for_trial(1, 0));
    }
}
