//! The one seeded noise source of synthetic trials.

/// A xorshift64* generator (Marsaglia's xorshift with Vigna's multiplier 0x2545F4914F6CDD1D)
/// with Box-Muller normals: a fixed, platform-independent stream for a given seed, so that a
/// synthetic trial is the same on every machine and in every run.
///
/// Not for cryptography; its 64-bit state has period 2^64 - 1.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Rng(u64);

impl Rng {
    /// The state used for seed 0 (xorshift's state must not be zero): 2^64 over the golden
    /// ratio.
    pub const ZERO_SEED_STATE: u64 = 0x9E37_79B9_7F4A_7C15;

    /// A generator seeded with `seed` (any value; 0 is replaced by [`Rng::ZERO_SEED_STATE`]).
    pub fn new(seed: u64) -> Rng {
        Rng(if seed == 0 {
            Self::ZERO_SEED_STATE
        } else {
            seed
        })
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    /// Uniform in (0, 1]: the top 53 bits of [`Rng::next_u64`] plus one, times 2^-53 (never 0,
    /// so that its logarithm is finite).
    pub fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 1.0) / (1u64 << 53) as f64
    }

    /// A standard normal deviate (mean 0, SD 1): the cosine branch of Box-Muller on two
    /// consecutive [`Rng::uniform`] draws.
    pub fn normal(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}
