//! Random numbers derived from (seed, stream, index): never from thread ids or entropy, so the
//! image is bitwise the same for any thread count or schedule.
//!
//! The generator is PCG32 (O'Neill 2014, XSH-RR output); each (seed, pixel, sample) or
//! (seed, photon) triple picks its own stream by hashing the triple into the initial state and
//! the increment.
//!
//! The sensor's `<sampler>` chooses where a sample falls inside its pixel ([`PixelSampler`]);
//! every other dimension (lights, BSDFs, roulette) takes independent numbers from PCG32 with
//! every sampler. Each position is uniform over the pixel on its own, so every sampler gives
//! an unbiased image; they differ in how evenly a pixel's samples cover it.
//!
//! ```xml
//! <sampler type="ldsampler">                     <!-- or independent, stratified, sobol, halton -->
//!     <integer name="sample_count" value="64"/>  <!-- default 4; --spp overrides -->
//!     <integer name="seed" value="0"/>           <!-- default 0; --seed overrides -->
//! </sampler>
//! ```

use crate::lane::{Float, Int, Word};
use glam::Vec2;

/// Where the samples of a pixel fall in it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PixelSampler {
    /// `independent`: uniform, independent positions (Mitsuba's `independent`).
    Independent,
    /// `stratified`: the pixel cut into k × k strata, k = ⌊√spp⌋; each round of k² samples
    /// visits every stratum once, in a random order per pixel and round, at a uniform point
    /// within it (Mitsuba's `stratified`, which rounds the sample count up to a square).
    Stratified,
    /// `ldsampler` and Mitsuba 0.6's `sobol`: the first two dimensions of the Sobol sequence,
    /// a (0,2)-sequence (every prefix of 2^m points puts one point in each of 2^m equal boxes
    /// of any shape 2^a × 2^b), with a random digital shift (XOR) per pixel. Mitsuba's samplers
    /// of these names also draw the other dimensions from such sequences; foton's do not.
    LowDiscrepancy,
    /// `halton` (Mitsuba 0.6): the Halton points in bases 2 and 3, shifted by a random
    /// toroidal offset per pixel (Mitsuba 0.6 enumerates one sequence over the whole film).
    Halton,
}

/// What a `<sampler>` says: samples per pixel, seed, and where samples fall in their pixels.
///
/// ```xml
/// <sampler type="independent">                   <!-- stratified | ldsampler | sobol | halton -->
///     <integer name="sample_count" value="64"/>   <!-- default 4 -->
///     <integer name="seed" value="0"/>            <!-- default 0 -->
/// </sampler>
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SamplerSettings {
    /// Samples per pixel.
    pub spp: u32,
    /// Seed of the random numbers.
    pub seed: u64,
    /// Where samples fall in their pixels.
    pub kind: PixelSampler,
}

impl SamplerSettings {
    /// Mitsuba's default sampler: `independent` with 4 samples.
    pub const DEFAULT: SamplerSettings = SamplerSettings { spp: 4, seed: 0, kind: PixelSampler::Independent };

    /// Builds the plugin that `props` names and checks that it used every property.
    pub fn from_props(props: &crate::props::Props) -> crate::props::SceneResult<SamplerSettings> {
        let Some(kind) = PixelSampler::from_name(&props.plugin) else { return Err(props.unsupported()) };
        let spp = props.get_int("sample_count", 4)?;
        if !(1..=(1 << 24)).contains(&spp) {
            return Err(props.invalid("sample_count", format!("must lie in [1, 16777216], not {spp}")));
        }
        let seed = props.get_int("seed", 0)?;
        if seed < 0 {
            return Err(props.invalid("seed", "must not be negative"));
        }
        props.finish()?;
        Ok(SamplerSettings { spp: spp as u32, seed: seed as u64, kind })
    }
}

impl PixelSampler {
    /// The sampler that a `<sampler type="…">` names.
    #[must_use]
    pub fn from_name(name: &str) -> Option<PixelSampler> {
        Some(match name {
            "independent" => PixelSampler::Independent,
            "stratified" => PixelSampler::Stratified,
            "ldsampler" | "sobol" => PixelSampler::LowDiscrepancy,
            "halton" => PixelSampler::Halton,
            _ => return None,
        })
    }

    /// The name scene files use (`ldsampler` for `sobol` too).
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            PixelSampler::Independent => "independent",
            PixelSampler::Stratified => "stratified",
            PixelSampler::LowDiscrepancy => "ldsampler",
            PixelSampler::Halton => "halton",
        }
    }

    /// The position in [0, 1)² of sample `s` of `spp` in pixel `pixel`, for the render's `seed`.
    #[must_use]
    pub fn position(self, seed: u64, pixel: u64, s: u32, spp: u32) -> Vec2 {
        let key = mix64(seed ^ mix64(pixel ^ JITTER_KEY));
        match self {
            PixelSampler::Independent => {
                // Its own stream, apart from the sample's other dimensions.
                let mut r = Sampler::new(key, pixel, u64::from(s));
                r.next_2d()
            }
            PixelSampler::Stratified => {
                let k = (f64::from(spp.max(1)).sqrt().floor() as u32).max(1);
                let m = k * k;
                let (round, j) = (s / m, s % m);
                let mut r = Sampler::new(key, pixel, u64::from(round) << 32 | u64::from(j));
                let stratum = permute(j, m, mix64(key ^ u64::from(round)) as u32);
                let u = r.next_2d();
                Vec2::new(((stratum % k) as f32 + u.x) / k as f32, ((stratum / k) as f32 + u.y) / k as f32)
                    .min(Vec2::splat(ONE_MINUS_EPSILON))
            }
            PixelSampler::LowDiscrepancy => {
                let (x, y) = sobol(s);
                Vec2::new(to_unit(x ^ key as u32), to_unit(y ^ (key >> 32) as u32))
            }
            PixelSampler::Halton => {
                // Cranley–Patterson rotation of (Φ₂(s), Φ₃(s)) by 24 random bits per axis.
                let shift = Vec2::new(to_unit(key as u32), to_unit((key >> 32) as u32));
                let h = Vec2::new(radical_inverse(s, 2), radical_inverse(s, 3)) + shift;
                (h - h.floor()).min(Vec2::splat(ONE_MINUS_EPSILON))
            }
        }
    }
}

/// The largest f32 below 1.
const ONE_MINUS_EPSILON: f32 = 1.0 - f32::EPSILON / 2.0;

/// Mixed into the pixel index for the pixel's random key.
pub(crate) const JITTER_KEY: u64 = 0x005e_ed0f_b1e5;

/// A uniform number in [0, 1) from the top 24 of 32 random bits.
#[inline]
pub(crate) fn to_unit(b: u32) -> f32 {
    unit(b as i32)
}

/// [`to_unit`] of each lane: 24 random mantissa bits, exactly representable, never 1.0.
#[inline(always)]
pub(crate) fn unit<I: Int>(b: I) -> I::Float {
    b.shr::<8>().to_f32() * I::Float::splat(1.0 / 16_777_216.0)
}

/// Point `s` of the first two dimensions of the Sobol sequence, as 32-bit fractions.
pub(crate) fn sobol(s: u32) -> (u32, u32) {
    // Dimension 1: van der Corput (bit reversal); dimension 2: Sobol's matrix v_{k+1} = v_k ^ (v_k >> 1).
    let x = s.reverse_bits();
    let (mut y, mut v, mut i) = (0u32, 1u32 << 31, s);
    while i != 0 {
        if i & 1 != 0 {
            y ^= v;
        }
        i >>= 1;
        v ^= v >> 1;
    }
    (x, y)
}

/// The radical inverse Φ_b(s): the digits of s in base b mirrored about the point.
fn radical_inverse(mut s: u32, base: u32) -> f32 {
    let (mut inv, mut f) = (0.0f64, 1.0 / f64::from(base));
    while s > 0 {
        inv += f64::from(s % base) * f;
        s /= base;
        f /= f64::from(base);
    }
    inv as f32
}

/// Element `i` of a pseudo-random permutation of 0..l chosen by `p` (Kensler 2013,
/// "Correlated Multi-Jittered Sampling"): an invertible hash on the smallest power-of-two
/// domain holding l, applied again while the result falls outside 0..l (cycle walking).
fn permute(mut i: u32, l: u32, p: u32) -> u32 {
    if l <= 1 {
        return 0;
    }
    let w = u32::MAX >> (l - 1).leading_zeros();
    loop {
        // Each step is a bijection of the masked domain: xor with a constant, multiplication
        // by an odd constant, and xor-shifts of the masked value to the right.
        i ^= p;
        i = i.wrapping_mul(0xe170_893d);
        i ^= p >> 16;
        i ^= (i & w) >> 4;
        i ^= p >> 8;
        i = i.wrapping_mul(0x0929_eb3f);
        i ^= p >> 23;
        i ^= (i & w) >> 1;
        i = i.wrapping_mul(1 | p >> 27);
        i = i.wrapping_mul(0x6935_fa69);
        i ^= (i & w) >> 11;
        i = i.wrapping_mul(0x74dc_b303);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0x9e50_1cc3);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0xc860_a3df);
        i &= w;
        i ^= i >> 5;
        if i < l {
            return (i + p) % l;
        }
    }
}

/// The `independent` sampler: uniform, independent random numbers for each dimension. One
/// PCG32 generator per lane of `U`: `u64` for one, the 64-bit lanes of [`crate::simd`] for
/// sixteen, with the same arithmetic.
#[derive(Clone, Debug)]
pub struct Sampler<U = u64> {
    state: U,
    inc: U,
}

/// SplitMix64 finaliser: a bijective 64-bit mix (Steele et al. 2014).
#[must_use]
pub fn mix64(z: u64) -> u64 {
    mix(z)
}

/// [`mix64`] of each lane.
#[inline(always)]
pub(crate) fn mix<U: Word>(z: U) -> U {
    let z = z.xor(z.shr(30)).mul(U::splat(0xbf58_476d_1ce4_e5b9));
    let z = z.xor(z.shr(27)).mul(U::splat(0x94d0_49bb_1331_11eb));
    z.xor(z.shr(31))
}

/// The PCG32 multiplier.
const PCG_MULT: u64 = 6_364_136_223_846_793_005;

impl Sampler {
    /// A generator for one (seed, stream, index) triple, e.g. (seed, pixel, sample index).
    #[must_use]
    pub fn new(seed: u64, stream: u64, index: u64) -> Sampler {
        Sampler::seeded(seed, stream, index)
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
        self.next_bits() as u32
    }

    /// A uniform number in [0, 1).
    pub fn next_1d(&mut self) -> f32 {
        self.next_unit()
    }
    /// A uniform point in [0, 1)².
    pub fn next_2d(&mut self) -> Vec2 {
        let x = self.next_1d();
        Vec2::new(x, self.next_1d())
    }
}

impl<U: Word> Sampler<U> {
    /// The generators of the (seed, stream, index) triples of the lanes.
    #[inline(always)]
    pub(crate) fn seeded(seed: U, stream: U, index: U) -> Sampler<U> {
        let h1 = mix(seed.xor(mix(stream.add(U::splat(0x9e37_79b9_7f4a_7c15)))));
        let h2 = mix(h1.xor(mix(index.mul(U::splat(0xd1b5_4a32_d192_ed03)).add(U::splat(1)))));
        let mut s =
            Sampler { state: U::splat(0), inc: mix(h2.xor(U::splat(0x5851_f42d_4c95_7f2d))).shl(1).or(U::splat(1)) };
        s.next_bits();
        s.state = s.state.add(h2);
        s.next_bits();
        s
    }

    /// The generators of the lanes' `(state, inc)` ([`Sampler::to_raw`]), and back.
    #[inline(always)]
    pub(crate) fn from_lanes(state: U, inc: U) -> Sampler<U> {
        Sampler { state, inc }
    }

    /// See [`Sampler::from_lanes`].
    #[inline(always)]
    pub(crate) fn lanes(&self) -> (U, U) {
        (self.state, self.inc)
    }

    /// The next 32 random bits of each lane (O'Neill's XSH-RR output of the old state).
    #[inline(always)]
    pub(crate) fn next_bits(&mut self) -> U::Int {
        let old = self.state;
        self.state = old.mul(U::splat(PCG_MULT)).add(self.inc);
        let xorshifted = old.shr(18).xor(old).shr(27).low32();
        let rot = old.shr(59).low32();
        xorshifted.rotate_right(rot)
    }

    /// A uniform number in [0, 1) per lane ([`unit`]).
    #[inline(always)]
    pub(crate) fn next_unit(&mut self) -> <U::Int as Int>::Float {
        unit(self.next_bits())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn permute_is_a_permutation() {
        for l in [1u32, 2, 3, 7, 16, 25, 100, 1000] {
            for p in [0u32, 1, 0xdead_beef, 12345] {
                let mut seen = vec![false; l as usize];
                for i in 0..l {
                    let j = permute(i, l, p);
                    assert!(j < l && !seen[j as usize], "l {l} p {p}: {i} → {j}");
                    seen[j as usize] = true;
                }
            }
        }
    }

    /// χ² p-value of `n` counts against equal expected counts over `bins` bins (normal
    /// approximation of the χ² tail, good for hundreds of degrees of freedom).
    fn uniform_p(counts: &[u32]) -> f64 {
        let n: u32 = counts.iter().sum();
        let e = f64::from(n) / counts.len() as f64;
        let chi2: f64 = counts.iter().map(|&c| (f64::from(c) - e).powi(2) / e).sum();
        let k = (counts.len() - 1) as f64;
        // Wilson–Hilferty: (χ²/k)^(1/3) is nearly normal with mean 1 − 2/(9k), variance 2/(9k).
        let z = ((chi2 / k).cbrt() - (1.0 - 2.0 / (9.0 * k))) / (2.0 / (9.0 * k)).sqrt();
        0.5 * libm_erfc(z / std::f64::consts::SQRT_2)
    }

    fn libm_erfc(x: f64) -> f64 {
        1.0 - f64::from(crate::math::special::erf(x as f32))
    }

    #[test]
    fn every_sampler_is_uniform_over_the_pixel_and_stays_in_it() {
        // Each sample on its own is uniform over the pixel: positions of sample s (for every
        // s of 16) over 4096 pixels, in 16 × 16 bins; the Bonferroni bound makes the whole
        // test fail by chance with probability 10⁻³.
        let spp = 16;
        for sampler in
            [PixelSampler::Independent, PixelSampler::Stratified, PixelSampler::LowDiscrepancy, PixelSampler::Halton]
        {
            for s in 0..spp {
                let mut counts = vec![0u32; 256];
                for pixel in 0..4096u64 {
                    let p = sampler.position(7, pixel, s, spp);
                    assert!((0.0..1.0).contains(&p.x) && (0.0..1.0).contains(&p.y), "{sampler:?}: {p}");
                    counts[(p.y * 16.0) as usize * 16 + (p.x * 16.0) as usize] += 1;
                }
                let p = uniform_p(&counts);
                assert!(p > 1e-3 / f64::from(4 * spp), "{sampler:?} sample {s}: χ² p = {p}");
            }
        }
    }

    #[test]
    fn stratified_and_low_discrepancy_cover_the_pixel_evenly() {
        // 16 samples of one pixel: one in each of the 4 × 4 strata (stratified, and the
        // (0,2)-sequence's prefix of 16); independent positions leave strata empty.
        let empty = |sampler: PixelSampler, pixel: u64| {
            let mut hit = [false; 16];
            for s in 0..16 {
                let p = sampler.position(3, pixel, s, 16);
                hit[(p.y * 4.0) as usize * 4 + (p.x * 4.0) as usize] = true;
            }
            hit.iter().filter(|h| !**h).count()
        };
        for pixel in 0..100 {
            assert_eq!(empty(PixelSampler::Stratified, pixel), 0);
            assert_eq!(empty(PixelSampler::LowDiscrepancy, pixel), 0);
        }
        let empty_independent: usize = (0..100).map(|p| empty(PixelSampler::Independent, p)).sum();
        // E = 100 · 16 · (15/16)¹⁶ ≈ 570.
        assert!(empty_independent > 400, "{empty_independent}");
    }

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
