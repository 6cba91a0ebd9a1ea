//! Deterministic random streams (reproducibility support for paper section III): the
//! seeded ChaCha streams of the paper GA (`solve::ga`) and of every other optimiser
//! (`solve`), and the key of the target noise (`identify::target`). A leaf: it imports
//! nothing of the crate, and the layers above name it.
//!
//! # Scheme
//!
//! Every random decision of the GA draws from its own ChaCha8 stream
//! ([`rand_chacha::ChaCha8Rng`]), identified by the tuple
//! `(seed, purpose, generation, index)`:
//!
//! * the 256-bit ChaCha **key** is the experiment seed expanded with
//!   SplitMix64 (four consecutive outputs, little-endian);
//! * the 64-bit ChaCha **stream id** (nonce, set with
//!   [`ChaCha8Rng::set_stream`]) packs the rest injectively:
//!   `purpose` in bits 56..64, `generation` in bits 24..56 and `index` in
//!   bits 0..24. `solve::ga::GaOptions::validate` keeps population sizes
//!   and generation counts inside these widths, so two different tuples never
//!   share a stream;
//! * each stream starts at word position 0.
//!
//! `index` is the chromosome index for [`Purpose::Init`] and
//! [`Purpose::Mutation`], and the offspring-pair index for
//! [`Purpose::Selection`] and [`Purpose::Crossover`].
//!
//! Consequently the random numbers consumed for child `k` of generation `g`
//! are a pure function of `(seed, g, k)` and never depend on the rayon thread
//! count, on evaluation order or on how many numbers other operators drew.
//! Changing one operator (say, a crossover that consumes more draws) does not
//! shift the draws of the others.
//!
//! Draws go through the `rand` 0.10 API ([`rand::RngExt::random`],
//! [`rand::RngExt::random_range`], [`rand::RngExt::random_bool`]); both
//! `rand` and `rand_chacha` are pinned exactly in `Cargo.toml` because a
//! version bump may change the values drawn.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Number of bits of the stream id reserved for the index.
pub(crate) const INDEX_BITS: u32 = 24;
/// Number of bits of the stream id reserved for the generation.
pub(crate) const GENERATION_BITS: u32 = 32;
/// Largest usable index (population size and pair count stay below this).
pub(crate) const MAX_INDEX: u64 = (1 << INDEX_BITS) - 1;
/// Largest usable generation index.
pub(crate) const MAX_GENERATION: u64 = (1 << GENERATION_BITS) - 1;

/// What a stream is used for. The discriminant is part of the stream id and
/// must never change (it would change every snapshot).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Purpose {
    /// Uniform draw of initial chromosome `index` (generation 0).
    Init = 1,
    /// Roulette draws of both parents of offspring pair `index`.
    Selection = 2,
    /// Crossover decision and cut of offspring pair `index`.
    Crossover = 3,
    /// Mutation decision, allele and new value of child `index`.
    Mutation = 4,
    /// Draws of the other optimisers (`solve`): `generation` is the method's
    /// iteration (or generation) counter, `index` the individual or the draw within it.
    Method = 5,
    /// Restart decisions and restart points of the other optimisers: `generation` is
    /// the restart number.
    Restart = 6,
}

/// SplitMix64 step (Steele, Lea and Flood 2014): advances `state` and
/// returns the mixed output.
pub(crate) fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The 256-bit ChaCha key derived from the experiment seed.
pub(crate) fn key_from_seed(seed: u64) -> [u8; 32] {
    let mut state = seed;
    let mut key = [0u8; 32];
    for chunk in key.chunks_exact_mut(8) {
        chunk.copy_from_slice(&splitmix64(&mut state).to_le_bytes());
    }
    key
}

/// The 64-bit stream id of `(purpose, generation, index)`.
///
/// # Panics
/// If `generation > MAX_GENERATION` or `index > MAX_INDEX` (prevented by
/// option validation).
pub(crate) fn stream_id(purpose: Purpose, generation: u64, index: u64) -> u64 {
    assert!(
        generation <= MAX_GENERATION,
        "generation {generation} exceeds the stream-id width"
    );
    assert!(
        index <= MAX_INDEX,
        "index {index} exceeds the stream-id width"
    );
    ((purpose as u64) << (INDEX_BITS + GENERATION_BITS)) | (generation << INDEX_BITS) | index
}

/// Factory of deterministic streams for one run.
#[derive(Debug, Clone)]
pub struct Streams {
    key: [u8; 32],
}

impl Streams {
    /// Streams of the experiment `seed`.
    pub fn new(seed: u64) -> Self {
        Self {
            key: key_from_seed(seed),
        }
    }

    /// A fresh stream for `(purpose, generation, index)`.
    pub fn stream(&self, purpose: Purpose, generation: usize, index: usize) -> GaRng {
        let mut rng = ChaCha8Rng::from_seed(self.key);
        rng.set_stream(stream_id(purpose, generation as u64, index as u64));
        GaRng { rng }
    }
}

/// One random stream with the few draws the GA needs.
#[derive(Debug, Clone)]
pub struct GaRng {
    rng: ChaCha8Rng,
}

impl GaRng {
    /// Uniform in `[0, 1)` with 53 random bits.
    pub fn unit(&mut self) -> f64 {
        self.rng.random::<f64>()
    }

    /// `true` with probability `p` (`p` in `[0, 1]`; 0 and 1 consume nothing).
    pub fn chance(&mut self, p: f64) -> bool {
        self.rng.random_bool(p)
    }

    /// Uniform integer in `range` (must be non-empty).
    pub fn index(&mut self, range: std::ops::Range<usize>) -> usize {
        self.rng.random_range(range)
    }

    /// Standard normal draw (Box and Muller 1958, the cosine branch; two uniforms per
    /// draw, the first mapped into (0, 1] so the logarithm is finite).
    pub fn gaussian(&mut self) -> f64 {
        let u1 = 1.0 - self.unit();
        let u2 = self.unit();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// Uniform in `[lower, upper]`, never outside it (also when rounding).
    pub fn within(&mut self, lower: f64, upper: f64) -> f64 {
        let x = lower + self.unit() * (upper - lower);
        x.clamp(lower, upper)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stream_ids_are_injective_on_fields() {
        let a = stream_id(Purpose::Selection, 3, 7);
        assert_ne!(a, stream_id(Purpose::Crossover, 3, 7));
        assert_ne!(a, stream_id(Purpose::Selection, 4, 7));
        assert_ne!(a, stream_id(Purpose::Selection, 3, 8));
        assert_eq!(
            stream_id(Purpose::Mutation, MAX_GENERATION, MAX_INDEX) >> 56,
            Purpose::Mutation as u64
        );
    }

    #[test]
    fn same_tuple_same_numbers_different_tuple_different_numbers() {
        let s = Streams::new(42);
        let draw = |p, g, i| {
            let mut r = s.stream(p, g, i);
            (0..4).map(|_| r.unit().to_bits()).collect::<Vec<_>>()
        };
        assert_eq!(draw(Purpose::Init, 0, 1), draw(Purpose::Init, 0, 1));
        assert_ne!(draw(Purpose::Init, 0, 1), draw(Purpose::Init, 0, 2));
        assert_ne!(draw(Purpose::Init, 0, 1), draw(Purpose::Mutation, 0, 1));
        let other = Streams::new(43);
        let mut r = other.stream(Purpose::Init, 0, 1);
        let o: Vec<u64> = (0..4).map(|_| r.unit().to_bits()).collect();
        assert_ne!(o, draw(Purpose::Init, 0, 1));
    }

    #[test]
    fn splitmix_reference_value() {
        // First output of SplitMix64 seeded with 0 (reference implementation).
        let mut s = 0;
        assert_eq!(splitmix64(&mut s), 0xE220_A839_7B1D_CDAF);
    }

    #[test]
    fn within_stays_in_bounds() {
        let s = Streams::new(1);
        let mut r = s.stream(Purpose::Init, 0, 0);
        for _ in 0..10_000 {
            let x = r.within(-1.0, 2.0);
            assert!((-1.0..=2.0).contains(&x));
        }
        assert_eq!(r.within(5.0, 5.0), 5.0);
    }
}

#[cfg(test)]
mod golden {
    use super::*;

    /// Pins the stream scheme and the `rand`/`rand_chacha` output: if this
    /// fails, every GA snapshot changes (a version bump or a scheme edit).
    #[test]
    fn first_draws_are_pinned() {
        let s = Streams::new(0);
        let mut r = s.stream(Purpose::Init, 0, 0);
        let got = [
            r.unit().to_bits(),
            r.index(0..1000) as u64,
            r.chance(0.5) as u64,
        ];
        assert_eq!(got, [4607020774421569942, 758, 1]);
    }
}
