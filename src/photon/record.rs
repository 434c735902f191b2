//! The compact photon record and the encodings it uses.
//!
//! A [`Photon`] takes **24 bytes** (22 used), after Jensen's 20-byte record (2001, §6.3):
//!
//! | field | bytes | encoding | error |
//! |---|---|---|---|
//! | position | 12 | three `f32` | none |
//! | flux Φ | 4 | RGBE (Ward 1991): shared exponent, 8-bit mantissas | ≤ 2⁻⁸ of the largest channel (2⁻⁷ for a channel that rounds to 0, which stays exactly 0) |
//! | incoming direction ω_p | 4 | octahedral (Cigolle et al. 2014), 16 + 16 bits | < 0.01° (measured 0.004°) |
//! | surface normal n | 2 | octahedral, 8 + 8 bits | < 1.3° (measured 0.95°); the axes exact |
//! | segments | 1 | light-path segments to this hit, saturating at 255 | — |
//!
//! 10 M records take 229 MiB. A balanced map adds one byte per split node of its kd-tree (a
//! sixteenth of the photons) for the split axes: 230 MiB for 10 M photons.

use super::NORMAL_COS_MIN;
use crate::lane::{Float, Int, V3, select};
use crate::math::{Rgb, Vec3, Vec4};

/// A stored photon.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct Photon {
    /// Position.
    pub p: [f32; 3],
    flux: [u8; 4],
    wi: [u16; 2],
    n: [u8; 2],
    /// Segments of the light path that ends here (1 = direct from the light).
    pub segments: u8,
}

impl super::KdPoint for Photon {
    #[inline]
    fn pos(&self) -> [f32; 3] {
        self.p
    }

    /// The position and the flux's four bytes behind it: one 16-byte load.
    #[inline]
    fn pos4(&self) -> [f32; 4] {
        [self.p[0], self.p[1], self.p[2], f32::from_bits(u32::from_ne_bytes(self.flux))]
    }
}

impl Photon {
    /// A photon at `p` that arrived from direction `wi` (pointing away from the surface) with
    /// flux `flux`, on a surface with normal `n` (oriented towards `wi`'s side).
    #[must_use]
    pub fn new(p: Vec3, wi: Vec3, n: Vec3, flux: Rgb, segments: u32) -> Photon {
        let (oct16, oct8) = oct_encode_pair(wi, n);
        Photon { p: p.to_array(), flux: rgbe_encode(flux), wi: oct16, n: oct8, segments: segments.min(255) as u8 }
    }

    /// The photon of [`Photon::new`] from its position and the codes of its flux
    /// ([`rgbe_encode`]), direction and normal ([`oct_encode`]), which the SIMD lanes of photon
    /// tracing compute for many photons at once.
    #[must_use]
    #[inline]
    pub(crate) fn from_codes(p: Vec3, flux: [u8; 4], wi: [u16; 2], n: [u8; 2], segments: u32) -> Photon {
        Photon { p: p.to_array(), flux, wi, n, segments: segments.min(255) as u8 }
    }

    /// Position.
    #[must_use]
    #[inline]
    pub fn position(&self) -> Vec3 {
        Vec3::from_array(self.p)
    }

    /// Flux Φ.
    #[must_use]
    #[inline]
    pub fn flux(&self) -> Rgb {
        rgbe_decode(self.flux)
    }

    /// Direction the photon came from (unit, away from the surface).
    #[must_use]
    #[inline]
    pub fn wi(&self) -> Vec3 {
        oct_decode(self.wi)
    }

    /// Normal of the surface it was stored on, on the side it arrived from.
    #[must_use]
    #[inline]
    pub fn normal(&self) -> Vec3 {
        oct_decode(self.n)
    }

    /// True where the photon counts in an estimate on a surface of unit normal `n` (on the side
    /// the estimate looks from): of at most `max_segments` segments, stored on a surface whose
    /// normal is within acos([`NORMAL_COS_MIN`]) of `n`, and arriving from `n`'s side.
    #[must_use]
    #[inline]
    pub fn counts_at(&self, n: Vec3, max_segments: u32) -> bool {
        u32::from(self.segments) <= max_segments && self.normal().dot(n) >= NORMAL_COS_MIN && self.wi().dot(n) > 0.0
    }
}

/// RGBE: the largest channel's binary exponent shared by three 8-bit mantissas (Ward 1991).
/// Negative and non-finite channels encode as 0.
#[must_use]
pub fn rgbe_encode(c: Rgb) -> [u8; 4] {
    (rgbe_code(c.into()) as u32).to_le_bytes()
}

/// [`rgbe_encode`] of the colours of any lanes: the four bytes as a little-endian `u32`.
#[inline(always)]
pub(crate) fn rgbe_code<F: Float>(c: V3<F>) -> F::Int {
    let (r, g, b) = (clean(c.x), clean(c.y), clean(c.z));
    let m = select(r.gt(g), r, g);
    let m = select(b.gt(m), b, m);
    // m = f · 2^e with f ∈ [0.5, 1): mantissas are channel · 256 / 2^e, in [0, 256). For a
    // normal float, e is its biased exponent − 126, read from the bits (m ≥ 1e-32 is normal).
    let e = (m.to_bits().shr::<23>() & F::Int::splat(0xff)) - F::Int::splat(126);
    // 2^(8 − e), built from its bits (the exponent stays within the normal range here).
    let scale = (F::Int::splat(127 + 8) - e).max(F::Int::splat(1)).min(F::Int::splat(254)).shl::<23>().bits_to_f32();
    let exponent = (e + F::Int::splat(128)).max(F::Int::splat(0)).min(F::Int::splat(255));
    let code = byte(r * scale) | byte(g * scale).shl::<8>() | byte(b * scale).shl::<16>() | exponent.shl::<24>();
    F::Int::select(m.lt(F::splat(1e-32)), F::Int::splat(0), code)
}

/// `x` where it is positive and finite, else 0 (comparisons are false for NaN).
#[inline(always)]
fn clean<F: Float>(x: F) -> F {
    let zero = F::splat(0.0);
    select(x.gt(zero) & x.lt(F::splat(f32::INFINITY)), x, zero)
}

/// `x as u8` for x in [0, 256).
#[inline(always)]
fn byte<F: Float>(x: F) -> F::Int {
    x.to_i32().max(F::Int::splat(0)).min(F::Int::splat(255))
}

/// Inverse of [`rgbe_encode`], reconstructing at the centre of each mantissa step.
#[must_use]
pub fn rgbe_decode(v: [u8; 4]) -> Rgb {
    if v[3] == 0 {
        return Rgb::ZERO;
    }
    // Mantissa m stands for m · 2^(e − 8).
    let scale = pow2(i32::from(v[3]) - 128 - 8);
    let d = |m: u8| if m == 0 { 0.0 } else { (f32::from(m) + 0.5) * scale };
    Rgb::new(d(v[0]), d(v[1]), d(v[2]))
}

/// 2^k for −149 ≤ k ≤ 127, built from its bits (normal or subnormal): `exp2` exactly, without
/// its library call.
#[inline]
fn pow2(k: i32) -> f32 {
    debug_assert!((-149..=127).contains(&k), "2^{k} is not a finite f32 above 0");
    if k >= -126 { f32::from_bits(((k + 127) as u32) << 23) } else { f32::from_bits(1 << (k + 149)) }
}

/// An unsigned integer type an octahedral coordinate is quantised to.
pub trait OctBits: Copy {
    /// Largest code.
    const MAX: f32;
    /// The code `c` (0 to MAX).
    fn from_code(c: i32) -> Self;
    /// To a code.
    fn to_f32(self) -> f32;
}

// The largest codes are even so that 0 (the axes) is exactly representable.
impl OctBits for u8 {
    const MAX: f32 = 254.0;
    #[inline]
    fn from_code(c: i32) -> u8 {
        c as u8
    }
    fn to_f32(self) -> f32 {
        f32::from(self)
    }
}

impl OctBits for u16 {
    const MAX: f32 = 65534.0;
    #[inline]
    fn from_code(c: i32) -> u16 {
        c as u16
    }
    fn to_f32(self) -> f32 {
        f32::from(self)
    }
}

/// Octahedral map of a unit vector to [−1,1]² (Cigolle et al. 2014), rounded to `B`'s codes.
/// Branch-free: photon directions fall on either hemisphere at random. (`v` is a unit vector;
/// a zero vector gets some code, never a panic.)
#[must_use]
pub fn oct_encode<B: OctBits>(v: Vec3) -> [B; 2] {
    let (c0, c1) = oct_codes(v.into(), B::MAX);
    [B::from_code(c0), B::from_code(c1)]
}

/// [`oct_encode`] of the unit vectors of any lanes, to the codes 0 to `max` (an even integer).
#[inline(always)]
pub(crate) fn oct_codes<F: Float>(v: V3<F>, max: f32) -> (F::Int, F::Int) {
    let (zero, one, half) = (F::splat(0.0), F::splat(1.0), F::splat(0.5));
    // Project onto the octahedron |x| + |y| + |z| = 1.
    let inv_l1 = one / (v.x.abs() + v.y.abs() + v.z.abs());
    let (x, y) = (v.x * inv_l1, v.y * inv_l1);
    // The lower hemisphere folds over the diagonals: (x, y) → ((1 − |y|) sgn x, (1 − |x|) sgn y).
    let lower = v.z.lt(zero);
    let fx = select(lower, (one - y.abs()).copysign(x), x);
    let fy = select(lower, (one - x.abs()).copysign(y), y);
    let scale = F::splat(max);
    (round_small((fx * half + half) * scale, max), round_small((fy * half + half) * scale, max))
}

/// round(x) for x < 2²² (negative and NaN give 0), at most `max`: after adding 2²³ the sum's
/// mantissa bits are the integer, rounded to nearest (ties to even) by the addition itself.
/// Cheaper than a saturating float-to-integer cast.
#[inline(always)]
fn round_small<F: Float>(x: F, max: f32) -> F::Int {
    let bits = (x.max(F::splat(0.0)) + F::splat(8_388_608.0)).to_bits() & F::Int::splat(0x7f_ffff);
    bits.min(F::Int::splat(max as i32))
}

/// [`oct_encode`] of `a` to 16-bit and of `b` to 8-bit codes at once, in the four lanes of one
/// SIMD vector, with the same operations in the same order: the codes are bitwise the same.
#[must_use]
pub fn oct_encode_pair(a: Vec3, b: Vec3) -> ([u16; 2], [u8; 2]) {
    use glam::Vec4Swizzles;
    let xy = Vec4::new(a.x, a.y, b.x, b.y);
    let z = Vec4::new(a.z, a.z, b.z, b.z);
    // Onto the octahedron: (x, y) / (|x| + |y| + |z|), each lane summing as `oct_encode` does.
    let l1 = xy.abs() + xy.abs().yxwz() + z.abs();
    let xy = xy * (Vec4::ONE / l1);
    // The lower hemisphere folds over the diagonals.
    let folded = (Vec4::ONE - xy.abs().yxwz()).copysign(xy);
    let f = Vec4::select(z.cmplt(Vec4::ZERO), folded, xy);
    let codes = (f * 0.5 + 0.5)
        * Vec4::new(<u16 as OctBits>::MAX, <u16 as OctBits>::MAX, <u8 as OctBits>::MAX, <u8 as OctBits>::MAX);
    // round_small, lane by lane: NaN and negatives to 0 (maxps gives its second operand for NaN).
    let r = (codes.max(Vec4::ZERO) + 8_388_608.0).to_array().map(|x| x.to_bits() & 0x7f_ffff);
    ([r[0].min(65534) as u16, r[1].min(65534) as u16], [r[2].min(254) as u8, r[3].min(254) as u8])
}

/// Inverse of [`oct_encode`].
#[must_use]
pub fn oct_decode<B: OctBits>(c: [B; 2]) -> Vec3 {
    let x = c[0].to_f32() / B::MAX * 2.0 - 1.0;
    let y = c[1].to_f32() / B::MAX * 2.0 - 1.0;
    let z = 1.0 - x.abs() - y.abs();
    // Unfold: points with z < 0 were folded over the diagonals.
    let t = (-z).max(0.0);
    let v = Vec3::new(x - t * x.signum(), y - t * y.signum(), z);
    v.normalize()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::warp::square_to_uniform_sphere;
    use crate::sampler::Sampler;

    #[test]
    fn a_photon_takes_24_bytes() {
        assert_eq!(std::mem::size_of::<Photon>(), 24);
    }

    #[test]
    fn pow2_is_exp2_over_the_exponents_of_rgbe() {
        for k in -149..=127 {
            assert_eq!(pow2(k).to_bits(), (k as f32).exp2().to_bits(), "2^{k}");
        }
        // Every code's scale: e − 136 for e in 1..=255.
        assert_eq!(pow2(1 - 136), 2f32.powi(-135));
    }

    #[test]
    fn the_four_lane_position_starts_with_the_position() {
        use crate::photon::KdPoint;
        let p = Photon::new(Vec3::new(1.5, -2.0, 3.25), Vec3::Z, Vec3::Z, Rgb::new(1.0, 2.0, 3.0), 2);
        assert_eq!(p.pos4()[..3], p.pos());
    }

    #[test]
    fn rgbe_error_is_below_one_mantissa_step_of_the_largest_channel() {
        let mut s = Sampler::new(1, 2, 3);
        for _ in 0..100_000 {
            // Colours over 60 orders of magnitude, with channels of very different sizes.
            let e = (s.next_1d() - 0.5) * 120.0;
            let c = Rgb::new(s.next_1d(), s.next_1d() * s.next_1d(), s.next_1d().powi(8)) * e.exp2();
            let d = rgbe_decode(rgbe_encode(c));
            let m = c.max_component();
            for (a, b) in [(c.r, d.r), (c.g, d.g), (c.b, d.b)] {
                // A step is at most 2m/256 (m = f 2^e, f ≥ 0.5); reconstructing at the step's
                // centre halves that, except for code 0, which stays exactly 0.
                let bound = if b == 0.0 { m / 128.0 } else { m / 256.0 };
                assert!((a - b).abs() <= bound * 1.0001, "{c:?} → {d:?}");
            }
        }
        assert_eq!(rgbe_decode(rgbe_encode(Rgb::ZERO)), Rgb::ZERO);
        assert_eq!(rgbe_decode(rgbe_encode(Rgb::new(f32::NAN, -1.0, 0.0))), Rgb::ZERO);
    }

    #[test]
    fn octahedral_error_is_bounded() {
        let mut s = Sampler::new(4, 5, 6);
        let (mut worst16, mut worst8) = (0f32, 0f32);
        let mut check = |v: Vec3| {
            // The angle between unit vectors a and b is 2 asin(|a − b|/2), accurate near 0
            // (unlike acos of the dot product in f32).
            let angle = |a: Vec3| 2.0 * ((a - v).length() * 0.5).min(1.0).asin();
            let a16 = angle(oct_decode(oct_encode::<u16>(v)));
            let a8 = angle(oct_decode(oct_encode::<u8>(v)));
            worst16 = worst16.max(a16);
            worst8 = worst8.max(a8);
        };
        for _ in 0..200_000 {
            check(square_to_uniform_sphere(s.next_2d()));
        }
        for v in
            [Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z, -Vec3::Z, Vec3::ONE.normalize(), -Vec3::ONE.normalize()]
        {
            check(v);
        }
        // Rounding moves a point at most half a code step (1/MAX) along each axis of the
        // octahedron; the map stretches that by at most ~2.2 on the sphere. The bounds are the
        // ones the module docs state.
        assert!(worst16.to_degrees() < 0.01, "16-bit: {}°", worst16.to_degrees());
        assert!(worst8.to_degrees() < 1.3, "8-bit: {}°", worst8.to_degrees());
    }

    #[test]
    fn a_photon_round_trips() {
        let wi = Vec3::new(0.3, -0.5, 0.8).normalize();
        let p = Photon::new(Vec3::new(1.0, 2.0, 3.0), wi, Vec3::Z, Rgb::new(0.5, 0.25, 0.125), 300);
        assert_eq!(p.position(), Vec3::new(1.0, 2.0, 3.0));
        assert!((p.wi() - wi).length() < 1e-4);
        assert!((p.normal() - Vec3::Z).length() < 1e-6);
        assert!((p.flux().r - 0.5).abs() <= 0.5 / 256.0 * 1.0001);
        assert_eq!(p.segments, 255);
    }

    #[test]
    fn the_simd_pair_encodes_bitwise_as_one_at_a_time() {
        let mut s = Sampler::new(4, 5, 6);
        // Random unit vectors, then the axes, the diagonals and vectors with zero or tiny
        // components (the folds' edges), with both signs of zero.
        let mut vs: Vec<Vec3> = (0..200_000).map(|_| square_to_uniform_sphere(s.next_2d())).collect();
        for x in [-1.0f32, -0.0, 0.0, 1e-30, -1e-30, 0.5, -0.5, 1.0] {
            for y in [-1.0f32, -0.0, 0.0, 1e-30, 0.5, 1.0] {
                for z in [-1.0f32, -0.0, 0.0, 1e-30, -0.5, 1.0] {
                    vs.push(Vec3::new(x, y, z).normalize_or_zero());
                }
            }
        }
        for w in vs.windows(2) {
            let (a, b) = (w[0], w[1]);
            assert_eq!(oct_encode_pair(a, b), (oct_encode::<u16>(a), oct_encode::<u8>(b)), "{a:?} {b:?}");
        }
    }
}
