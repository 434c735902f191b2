//! One body of math for one lane and for sixteen: the shading math (warps, frames, ray
//! origins, the Lambertian, plastic, rough-plastic, rough-conductor and rough-dielectric lobes
//! and the microfacet distributions, Fresnel terms, exp, ln and erf, PCG32, the photon
//! record's encodings) is written once against the traits here and called with `f32` by the
//! scalar code and with the 16-lane floats of [`crate::simd`] by the SIMD kernels, as
//! Mitsuba 3 writes one templated body for `Float = float` and for its vector types.
//!
//! A lane's result is bitwise the same in both: every trait operation is the IEEE operation on
//! `f32` (no fused multiply-add), the comparisons are ordered (false where a lane is NaN), and
//! the minimum and maximum are the SSE instructions' (`o` where the lanes are unordered or
//! equal), which is what the `f32` implementation below writes out. Branches become
//! [`Float::select`] on a [`Float::Mask`]: `bool` for one lane, lane flags for sixteen.
//!
//! Every function generic over these traits is `#[inline(always)]` and no closure wraps a lane
//! operation, so that a kernel compiled for a backend's target features (see
//! [`crate::simd`]) has all of it inlined.

mod vector;

pub use vector::V3;

use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

/// Lane flags: `bool` for one lane.
pub trait Mask: Copy + BitAnd<Output = Self> + BitOr<Output = Self> + Not<Output = Self> {
    /// Some lane is set: for work that only some lanes need, skipped where none does.
    fn any(self) -> bool;
    /// Every lane is set.
    #[inline(always)]
    fn all(self) -> bool {
        !(!self).any()
    }
}

impl Mask for bool {
    #[inline(always)]
    fn any(self) -> bool {
        self
    }
}

/// `f32` lanes, with their flags and their 32-bit integers.
pub trait Float:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self> + Neg<Output = Self>
{
    /// One flag per lane.
    type Mask: Mask;
    /// One `i32` per lane.
    type Int: Int<Mask = Self::Mask, Float = Self>;
    /// `x` in every lane.
    fn splat(x: f32) -> Self;
    /// √x (IEEE, correctly rounded).
    fn sqrt(self) -> Self;
    /// |x| (the sign bit cleared).
    fn abs(self) -> Self;
    /// The magnitude of `self` with the sign bit of `sign`.
    fn copysign(self, sign: Self) -> Self;
    /// `self < o ? self : o` (the SSE minimum).
    fn min(self, o: Self) -> Self;
    /// `self > o ? self : o` (the SSE maximum).
    fn max(self, o: Self) -> Self;
    /// `f32::max`: the other operand where one is NaN.
    fn max_num(self, o: Self) -> Self;
    /// self = o (false for NaN).
    fn eq(self, o: Self) -> Self::Mask;
    /// self < o (false for NaN).
    fn lt(self, o: Self) -> Self::Mask;
    /// self ≤ o (false for NaN).
    fn le(self, o: Self) -> Self::Mask;
    /// self > o (false for NaN).
    fn gt(self, o: Self) -> Self::Mask;
    /// self ≥ o (false for NaN).
    fn ge(self, o: Self) -> Self::Mask;
    /// `f32::is_nan`.
    fn is_nan(self) -> Self::Mask;
    /// `f32::is_finite`: |x| < ∞.
    fn is_finite(self) -> Self::Mask;
    /// `f32::is_infinite`: |x| = ∞.
    fn is_infinite(self) -> Self::Mask;
    /// `if m { a } else { b }` per lane.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    /// The lanes' bits (`f32::to_bits`).
    fn to_bits(self) -> Self::Int;
    /// Each lane truncated to an `i32` (`as i32` for values within its range).
    fn to_i32(self) -> Self::Int;
}

/// `i32` lanes (shifts are logical, as on `u32`).
pub trait Int: Copy + Add<Output = Self> + Sub<Output = Self> + BitAnd<Output = Self> + BitOr<Output = Self> {
    /// One flag per lane.
    type Mask: Mask;
    /// One `f32` per lane.
    type Float: Float<Mask = Self::Mask, Int = Self>;
    /// `x` in every lane.
    fn splat(x: i32) -> Self;
    /// Logical shift right by `N` (< 32).
    fn shr<const N: u32>(self) -> Self;
    /// Shift left by `N` (< 32).
    fn shl<const N: u32>(self) -> Self;
    /// Bitwise exclusive or.
    fn xor(self, o: Self) -> Self;
    /// The lesser of the signed lanes.
    fn min(self, o: Self) -> Self;
    /// The greater of the signed lanes.
    fn max(self, o: Self) -> Self;
    /// `u32::rotate_right` by `r` (0 to 31) per lane.
    fn rotate_right(self, r: Self) -> Self;
    /// `if m { a } else { b }` per lane.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    /// Each lane converted to `f32` (as `as f32` rounds).
    fn to_f32(self) -> Self::Float;
    /// The lanes' bits as `f32` (`f32::from_bits`).
    fn bits_to_f32(self) -> Self::Float;
}

/// `u64` lanes, for the generators and hashes of [`crate::sampler`]; arithmetic wraps.
pub trait Word: Copy {
    /// One `i32` per lane.
    type Int: Int;
    /// `x` in every lane.
    fn splat(x: u64) -> Self;
    /// The lanes of `i` as unsigned 32-bit numbers, widened.
    fn from_u32(i: Self::Int) -> Self;
    /// Wrapping sum.
    fn add(self, o: Self) -> Self;
    /// Wrapping product.
    fn mul(self, o: Self) -> Self;
    /// Bitwise exclusive or.
    fn xor(self, o: Self) -> Self;
    /// Bitwise or.
    fn or(self, o: Self) -> Self;
    /// Logical shift right by `n` (< 64).
    fn shr(self, n: u32) -> Self;
    /// Shift left by `n` (< 64).
    fn shl(self, n: u32) -> Self;
    /// The low 32 bits of each lane.
    fn low32(self) -> Self::Int;
}

/// `if m { a } else { b }` per lane.
#[inline(always)]
pub fn select<F: Float>(m: F::Mask, a: F, b: F) -> F {
    F::select(m, a, b)
}

impl Float for f32 {
    type Mask = bool;
    type Int = i32;
    #[inline(always)]
    fn splat(x: f32) -> f32 {
        x
    }
    #[inline(always)]
    fn sqrt(self) -> f32 {
        f32::sqrt(self)
    }
    #[inline(always)]
    fn abs(self) -> f32 {
        f32::abs(self)
    }
    #[inline(always)]
    fn copysign(self, sign: f32) -> f32 {
        f32::copysign(self, sign)
    }
    #[inline(always)]
    fn min(self, o: f32) -> f32 {
        if self < o { self } else { o }
    }
    #[inline(always)]
    fn max(self, o: f32) -> f32 {
        if self > o { self } else { o }
    }
    #[inline(always)]
    fn max_num(self, o: f32) -> f32 {
        f32::max(self, o)
    }
    #[inline(always)]
    fn eq(self, o: f32) -> bool {
        self == o
    }
    #[inline(always)]
    fn lt(self, o: f32) -> bool {
        self < o
    }
    #[inline(always)]
    fn le(self, o: f32) -> bool {
        self <= o
    }
    #[inline(always)]
    fn gt(self, o: f32) -> bool {
        self > o
    }
    #[inline(always)]
    fn ge(self, o: f32) -> bool {
        self >= o
    }
    #[inline(always)]
    fn is_nan(self) -> bool {
        f32::is_nan(self)
    }
    #[inline(always)]
    fn is_finite(self) -> bool {
        f32::is_finite(self)
    }
    #[inline(always)]
    fn is_infinite(self) -> bool {
        f32::is_infinite(self)
    }
    #[inline(always)]
    fn select(m: bool, a: f32, b: f32) -> f32 {
        // Without a branch: the conditions of shading math are often unpredictable.
        let mask = 0u32.wrapping_sub(u32::from(m));
        f32::from_bits((a.to_bits() & mask) | (b.to_bits() & !mask))
    }
    #[inline(always)]
    fn to_bits(self) -> i32 {
        f32::to_bits(self) as i32
    }
    #[inline(always)]
    fn to_i32(self) -> i32 {
        self as i32
    }
}

impl Int for i32 {
    type Mask = bool;
    type Float = f32;
    #[inline(always)]
    fn splat(x: i32) -> i32 {
        x
    }
    #[inline(always)]
    fn shr<const N: u32>(self) -> i32 {
        ((self as u32) >> N) as i32
    }
    #[inline(always)]
    fn shl<const N: u32>(self) -> i32 {
        ((self as u32) << N) as i32
    }
    #[inline(always)]
    fn xor(self, o: i32) -> i32 {
        self ^ o
    }
    #[inline(always)]
    fn min(self, o: i32) -> i32 {
        Ord::min(self, o)
    }
    #[inline(always)]
    fn max(self, o: i32) -> i32 {
        Ord::max(self, o)
    }
    #[inline(always)]
    fn rotate_right(self, r: i32) -> i32 {
        (self as u32).rotate_right(r as u32) as i32
    }
    #[inline(always)]
    fn select(m: bool, a: i32, b: i32) -> i32 {
        if m { a } else { b }
    }
    #[inline(always)]
    fn to_f32(self) -> f32 {
        self as f32
    }
    #[inline(always)]
    fn bits_to_f32(self) -> f32 {
        f32::from_bits(self as u32)
    }
}

impl Word for u64 {
    type Int = i32;
    #[inline(always)]
    fn splat(x: u64) -> u64 {
        x
    }
    #[inline(always)]
    fn from_u32(i: i32) -> u64 {
        u64::from(i as u32)
    }
    #[inline(always)]
    fn add(self, o: u64) -> u64 {
        self.wrapping_add(o)
    }
    #[inline(always)]
    fn mul(self, o: u64) -> u64 {
        self.wrapping_mul(o)
    }
    #[inline(always)]
    fn xor(self, o: u64) -> u64 {
        self ^ o
    }
    #[inline(always)]
    fn or(self, o: u64) -> u64 {
        self | o
    }
    #[inline(always)]
    fn shr(self, n: u32) -> u64 {
        self >> n
    }
    #[inline(always)]
    fn shl(self, n: u32) -> u64 {
        self << n
    }
    #[inline(always)]
    fn low32(self) -> i32 {
        self as u32 as i32
    }
}
