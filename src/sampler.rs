//! Random numbers derived from (seed, stream, index): never from thread ids or entropy, so the
//! image is bitwise the same for any thread count or schedule.
//!
//! The generator is PCG32 (O'Neill 2014, XSH-RR output); each (seed, pixel, sample) or
//! (seed, photon) triple picks its own stream by hashing the triple into the initial state and
//! the increment.
//!
//! One difference from Mitsuba's `independent`: the position of a sample inside its pixel
//! follows a randomly shifted Sobol (0,2)-sequence (see `integrator::render`), which is still
//! unbiased and makes the edges of bright emitters far less noisy; every other dimension is
//! independent.
//!
//! ```xml
//! <sampler type="independent">
//!     <integer name="sample_count" value="64"/>  <!-- default 4; --spp overrides -->
//!     <integer name="seed" value="0"/>           <!-- default 0; --seed overrides -->
//! </sampler>
//! ```

use glam::Vec2;

/// The `independent` sampler: uniform, independent random numbers for each dimension.
#[derive(Clone, Debug)]
pub struct Sampler {
    state: u64,
    inc: u64,
}

/// SplitMix64 finaliser: a bijective 64-bit mix (Steele et al. 2014).
#[must_use]
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The PCG32 multiplier.
pub(crate) const PCG_MULT: u64 = 6_364_136_223_846_793_005;

impl Sampler {
    /// A generator for one (seed, stream, index) triple, e.g. (seed, pixel, sample index).
    #[must_use]
    pub fn new(seed: u64, stream: u64, index: u64) -> Sampler {
        let h1 = mix64(seed ^ mix64(stream.wrapping_add(0x9e37_79b9_7f4a_7c15)));
        let h2 = mix64(h1 ^ mix64(index.wrapping_mul(0xd1b5_4a32_d192_ed03).wrapping_add(1)));
        let mut s = Sampler { state: 0, inc: (mix64(h2 ^ 0x5851_f42d_4c95_7f2d) << 1) | 1 };
        s.next_u32();
        s.state = s.state.wrapping_add(h2);
        s.next_u32();
        s
    }

    /// The generator's state and increment, for code that advances it elsewhere (the SIMD
    /// lanes of the path tracer), and back.
    #[must_use]
    pub(crate) fn to_raw(&self) -> (u64, u64) {
        (self.state, self.inc)
    }

    /// See [`Sampler::to_raw`].
    #[must_use]
    pub(crate) fn from_raw((state, inc): (u64, u64)) -> Sampler {
        Sampler { state, inc }
    }

    /// The next 32 random bits.
    pub fn next_u32(&mut self) -> u32 {
        let old = self.state;
        self.state = old.wrapping_mul(PCG_MULT).wrapping_add(self.inc);
        let xorshifted = (((old >> 18) ^ old) >> 27) as u32;
        let rot = (old >> 59) as u32;
        xorshifted.rotate_right(rot)
    }

    /// A uniform number in [0, 1).
    pub fn next_1d(&mut self) -> f32 {
        // 24 random mantissa bits: exactly representable, never 1.0.
        (self.next_u32() >> 8) as f32 * (1.0 / 16_777_216.0)
    }

    /// A uniform point in [0, 1)².
    pub fn next_2d(&mut self) -> Vec2 {
        let x = self.next_1d();
        Vec2::new(x, self.next_1d())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let a: Vec<u32> = (0..8)
            .map({
                let mut s = Sampler::new(1, 2, 3);
                move |_| s.next_u32()
            })
            .collect();
        let b: Vec<u32> = (0..8)
            .map({
                let mut s = Sampler::new(1, 2, 3);
                move |_| s.next_u32()
            })
            .collect();
        let c: Vec<u32> = (0..8)
            .map({
                let mut s = Sampler::new(1, 2, 4);
                move |_| s.next_u32()
            })
            .collect();
        assert_eq!(a, b);
        assert_ne!(a, c);
    }

    #[test]
    fn uniform_mean_and_range() {
        let mut s = Sampler::new(7, 0, 0);
        let n = 200_000;
        let mut sum = 0.0f64;
        for _ in 0..n {
            let x = s.next_1d();
            assert!((0.0..1.0).contains(&x));
            sum += f64::from(x);
        }
        // Mean of U(0,1) is 1/2 with standard error 1/sqrt(12 n) ≈ 6.5e-4; allow 5σ.
        assert!((sum / f64::from(n) - 0.5).abs() < 5.0 * (1.0 / (12.0 * f64::from(n))).sqrt());
    }
}
