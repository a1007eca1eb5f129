//! A small, fixed pseudo-random generator (xoshiro256** seeded by SplitMix64).
//!
//! Written out here rather than taken from `rand` on purpose: scene generation must give
//! bit-identical powders for a given seed forever, and `rand`'s distributions are allowed to
//! change between versions. The algorithm is Blackman & Vigna's xoshiro256**.

/// SplitMix64 (Steele, Lea & Flood 2014): it seeds [`Rng`]'s four words, and it is the
/// generator of the renderer's synthetic frames (render/synthetic.rs, render/lattice.rs),
/// whose golden images pin its stream.
#[derive(Clone, Debug)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A generator whose first output is the mix of `state` + the golden-ratio increment.
    pub fn new(state: u64) -> Self {
        SplitMix64(state)
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut x = self.0;
        x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        x ^ (x >> 31)
    }

    /// Uniform in [0, 1) with 53 random bits.
    pub fn uniform(&mut self) -> f64 {
        unit_interval(self.next_u64())
    }
}

/// The top 53 bits of `bits` as a float in [0, 1) (exact: the scale is a power of two).
fn unit_interval(bits: u64) -> f64 {
    (bits >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// Deterministic generator; the same seed gives the same stream on every platform.
#[derive(Clone, Debug)]
pub struct Rng {
    s: [u64; 4],
}

impl Rng {
    /// Seeds the four words of state from `seed` with SplitMix64.
    pub fn new(seed: u64) -> Self {
        let mut z = SplitMix64::new(seed);
        Rng {
            s: [z.next_u64(), z.next_u64(), z.next_u64(), z.next_u64()],
        }
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let result = self.s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
        let t = self.s[1] << 17;
        self.s[2] ^= self.s[0];
        self.s[3] ^= self.s[1];
        self.s[1] ^= self.s[2];
        self.s[0] ^= self.s[3];
        self.s[2] ^= t;
        self.s[3] = self.s[3].rotate_left(45);
        result
    }

    /// Uniform in [0, 1) with 53 random bits.
    pub fn uniform(&mut self) -> f64 {
        unit_interval(self.next_u64())
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    /// A unit vector uniform on the sphere (Archimedes: z uniform, azimuth uniform).
    pub fn unit_vector(&mut self) -> glam::DVec3 {
        let z = self.range(-1.0, 1.0);
        let phi = self.range(0.0, std::f64::consts::TAU);
        let r = (1.0 - z * z).max(0.0).sqrt();
        glam::DVec3::new(r * phi.cos(), r * phi.sin(), z)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix64_reference_stream_and_the_seeding_of_rng() {
        // SplitMix64 from state 0 (the reference implementation's first outputs).
        let mut z = SplitMix64::new(0);
        assert_eq!(z.next_u64(), 0xE220_A839_7B1D_CDAF);
        assert_eq!(z.next_u64(), 0x6E78_9E6A_A1B9_65F4);
        // Rng's state is SplitMix64's first four words of the seed.
        let mut z = SplitMix64::new(42);
        let words = [z.next_u64(), z.next_u64(), z.next_u64(), z.next_u64()];
        assert_eq!(Rng::new(42).s, words);
    }

    #[test]
    fn same_seed_same_stream_and_unit_interval() {
        let mut a = Rng::new(7);
        let mut b = Rng::new(7);
        for _ in 0..1000 {
            let x = a.uniform();
            assert_eq!(x.to_bits(), b.uniform().to_bits());
            assert!((0.0..1.0).contains(&x));
        }
    }
}
