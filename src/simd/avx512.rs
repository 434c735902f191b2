//! The AVX-512 backend: each value in one 512-bit register, flags in a mask register.
//!
//! Every function here runs AVX-512 F (and, for 64-bit products, DQ) instructions. They are
//! only used by kernels compiled for AVX-512 (`#[target_feature(enable = "avx512f,avx512dq")]`
//! entry points of `simd_entry!`) and called where [`super::level`] is
//! [`super::Level::Avx512`]; that is the safety argument of each `unsafe` block below.

use super::{W, Wide, WideInt, WideMask, WideWord};
use crate::lane::{Float, Int, Mask, Word};
use std::arch::x86_64::*;
use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

/// 16 `f32` lanes.
#[derive(Clone, Copy)]
pub struct F(__m512);

/// 16 lane flags: lane k in bit k.
#[derive(Clone, Copy)]
pub struct M(__mmask16);

/// 16 `i32` lanes.
#[derive(Clone, Copy)]
pub struct I(__m512i);

macro_rules! binary {
    ($t:ident, $trait:ident, $method:ident, $intrinsic:ident) => {
        impl $trait for $t {
            type Output = $t;
            #[inline(always)]
            fn $method(self, o: $t) -> $t {
                // SAFETY: see the module's docs.
                $t(unsafe { $intrinsic(self.0, o.0) })
            }
        }
    };
}
binary!(F, Add, add, _mm512_add_ps);
binary!(F, Sub, sub, _mm512_sub_ps);
binary!(F, Mul, mul, _mm512_mul_ps);
binary!(F, Div, div, _mm512_div_ps);
binary!(I, Add, add, _mm512_add_epi32);
binary!(I, Mul, mul, _mm512_mullo_epi32);
binary!(I, Sub, sub, _mm512_sub_epi32);
binary!(I, BitAnd, bitand, _mm512_and_si512);
binary!(I, BitOr, bitor, _mm512_or_si512);

impl Neg for F {
    type Output = F;
    /// Flips the sign bit, as scalar negation does.
    #[inline(always)]
    fn neg(self) -> F {
        // SAFETY: see the module's docs.
        F(unsafe { _mm512_castsi512_ps(_mm512_xor_si512(_mm512_castps_si512(self.0), _mm512_set1_epi32(i32::MIN))) })
    }
}

impl BitAnd for M {
    type Output = M;
    #[inline(always)]
    fn bitand(self, o: M) -> M {
        M(self.0 & o.0)
    }
}

impl BitOr for M {
    type Output = M;
    #[inline(always)]
    fn bitor(self, o: M) -> M {
        M(self.0 | o.0)
    }
}

impl Not for M {
    type Output = M;
    #[inline(always)]
    fn not(self) -> M {
        M(!self.0)
    }
}

impl Mask for M {
    #[inline(always)]
    fn any(self) -> bool {
        self.0 != 0
    }
}

impl WideMask for M {
    #[inline(always)]
    fn from_bits(bits: u16) -> M {
        M(bits)
    }
    #[inline(always)]
    fn bits(self) -> u16 {
        self.0
    }
}

/// 16 `u64` lanes, in two registers (the products need AVX-512 DQ: only in kernels compiled
/// with it).
#[derive(Clone, Copy)]
pub struct U64([__m512i; 2]);

macro_rules! compare {
    ($method:ident, $predicate:ident) => {
        #[inline(always)]
        fn $method(self, o: F) -> M {
            // SAFETY: see the module's docs.
            M(unsafe { _mm512_cmp_ps_mask::<$predicate>(self.0, o.0) })
        }
    };
}

impl Float for F {
    type Mask = M;
    type Int = I;
    /// `x` in every lane.
    #[inline(always)]
    fn splat(x: f32) -> F {
        // SAFETY: see the module's docs.
        F(unsafe { _mm512_set1_ps(x) })
    }
    #[inline(always)]
    fn sqrt(self) -> F {
        // SAFETY: see the module's docs.
        F(unsafe { _mm512_sqrt_ps(self.0) })
    }
    #[inline(always)]
    fn abs(self) -> F {
        // SAFETY: see the module's docs.
        F(unsafe { _mm512_castsi512_ps(_mm512_and_si512(_mm512_castps_si512(self.0), _mm512_set1_epi32(i32::MAX))) })
    }
    /// `self` with the sign of `s` (`f32::copysign`).
    #[inline(always)]
    fn copysign(self, s: F) -> F {
        // SAFETY: see the module's docs.
        F(unsafe {
            let sign = _mm512_set1_epi32(i32::MIN);
            _mm512_castsi512_ps(_mm512_or_si512(
                _mm512_andnot_si512(sign, _mm512_castps_si512(self.0)),
                _mm512_and_si512(sign, _mm512_castps_si512(s.0)),
            ))
        })
    }
    /// The instruction's minimum: `o` where the lanes compare unordered or equal.
    #[inline(always)]
    fn min(self, o: F) -> F {
        // SAFETY: see the module's docs.
        F(unsafe { _mm512_min_ps(self.0, o.0) })
    }
    /// The instruction's maximum: `o` where the lanes compare unordered or equal.
    #[inline(always)]
    fn max(self, o: F) -> F {
        // SAFETY: see the module's docs.
        F(unsafe { _mm512_max_ps(self.0, o.0) })
    }
    /// `f32::max`: the other operand where one is NaN.
    #[inline(always)]
    fn max_num(self, o: F) -> F {
        F::select(o.is_nan(), self, self.max(o))
    }
    compare!(eq, _CMP_EQ_OQ);
    compare!(lt, _CMP_LT_OQ);
    compare!(le, _CMP_LE_OQ);
    compare!(gt, _CMP_GT_OQ);
    compare!(ge, _CMP_GE_OQ);
    #[inline(always)]
    fn is_nan(self) -> M {
        // SAFETY: see the module's docs.
        M(unsafe { _mm512_cmp_ps_mask::<_CMP_UNORD_Q>(self.0, self.0) })
    }
    /// `f32::is_finite`: |x| < ∞.
    #[inline(always)]
    fn is_finite(self) -> M {
        self.abs().lt(F::splat(f32::INFINITY))
    }
    /// `f32::is_infinite`: |x| = ∞.
    #[inline(always)]
    fn is_infinite(self) -> M {
        self.abs().eq(F::splat(f32::INFINITY))
    }
    #[inline(always)]
    fn select(m: M, a: F, b: F) -> F {
        // SAFETY: see the module's docs.
        F(unsafe { _mm512_mask_blend_ps(m.0, b.0, a.0) })
    }
    /// The lanes' bits (`f32::to_bits`).
    #[inline(always)]
    fn to_bits(self) -> I {
        // SAFETY: see the module's docs.
        I(unsafe { _mm512_castps_si512(self.0) })
    }
    /// Each lane truncated to an `i32` (as `as i32` for values within its range).
    #[inline(always)]
    fn to_i32(self) -> I {
        // SAFETY: see the module's docs.
        I(unsafe { _mm512_cvttps_epi32(self.0) })
    }
}

impl Wide for F {
    type Word = U64;
    #[inline(always)]
    fn load(a: &[f32; W]) -> F {
        // SAFETY: see the module's docs; `a` holds 16 floats.
        F(unsafe { _mm512_loadu_ps(a.as_ptr()) })
    }
    #[inline(always)]
    fn store(self, a: &mut [f32; W]) {
        // SAFETY: see the module's docs; `a` holds 16 floats.
        unsafe { _mm512_storeu_ps(a.as_mut_ptr(), self.0) }
    }
    /// Stores the lanes of `m` only.
    #[inline(always)]
    fn store_masked(self, a: &mut [f32; W], m: M) {
        // SAFETY: see the module's docs; `a` holds 16 floats.
        unsafe { _mm512_mask_storeu_ps(a.as_mut_ptr(), m.0, self.0) }
    }
    /// The least of the lanes of `m` (+∞ where `m` has none).
    #[inline(always)]
    fn reduce_min(self, m: M) -> f32 {
        // SAFETY: see the module's docs.
        unsafe { _mm512_mask_reduce_min_ps(m.0, self.0) }
    }
    /// Lane k: the float at `base + index[k]` where `m` is set, else `fallback`'s lane.
    ///
    /// # Safety
    /// Each index of a lane of `m` points at a float that may be read.
    #[inline(always)]
    unsafe fn gather(base: *const f32, index: I, m: M, fallback: F) -> F {
        // SAFETY: as the caller promises, and see the module's docs.
        F(unsafe { _mm512_mask_i32gather_ps::<4>(fallback.0, m.0, index.0, base) })
    }
    /// Lane k: `table`'s lane `index[k]` (0 to 15).
    #[inline(always)]
    fn permute(table: F, index: I) -> F {
        // SAFETY: see the module's docs.
        F(unsafe { _mm512_permutexvar_ps(index.0, table.0) })
    }
}

impl Int for I {
    type Mask = M;
    type Float = F;
    /// `x` in every lane.
    #[inline(always)]
    fn splat(x: i32) -> I {
        // SAFETY: see the module's docs.
        I(unsafe { _mm512_set1_epi32(x) })
    }
    /// Logical shift right by `N`.
    #[inline(always)]
    fn shr<const N: u32>(self) -> I {
        // SAFETY: see the module's docs.
        I(unsafe { _mm512_srli_epi32::<N>(self.0) })
    }
    /// Shift left by `N`.
    #[inline(always)]
    fn shl<const N: u32>(self) -> I {
        // SAFETY: see the module's docs.
        I(unsafe { _mm512_slli_epi32::<N>(self.0) })
    }
    /// Bitwise exclusive or.
    #[inline(always)]
    fn xor(self, o: I) -> I {
        // SAFETY: see the module's docs.
        I(unsafe { _mm512_xor_si512(self.0, o.0) })
    }
    /// The lesser of each pair of lanes.
    #[inline(always)]
    fn min(self, o: I) -> I {
        // SAFETY: see the module's docs.
        I(unsafe { _mm512_min_epi32(self.0, o.0) })
    }
    /// The greater of each pair of lanes.
    #[inline(always)]
    fn max(self, o: I) -> I {
        // SAFETY: see the module's docs.
        I(unsafe { _mm512_max_epi32(self.0, o.0) })
    }
    #[inline(always)]
    fn rotate_right(self, r: I) -> I {
        // SAFETY: see the module's docs.
        I(unsafe { _mm512_rorv_epi32(self.0, r.0) })
    }
    /// `if m { a } else { b }` per lane.
    #[inline(always)]
    fn select(m: M, a: I, b: I) -> I {
        // SAFETY: see the module's docs.
        I(unsafe { _mm512_mask_blend_epi32(m.0, b.0, a.0) })
    }
    /// Each lane converted to `f32` (rounded as `as f32` rounds).
    #[inline(always)]
    fn to_f32(self) -> F {
        // SAFETY: see the module's docs.
        F(unsafe { _mm512_cvtepi32_ps(self.0) })
    }
    /// The lanes' bits as `f32` (`f32::from_bits`).
    #[inline(always)]
    fn bits_to_f32(self) -> F {
        // SAFETY: see the module's docs.
        F(unsafe { _mm512_castsi512_ps(self.0) })
    }
}

impl WideInt for I {
    /// Lane k holds k.
    #[inline(always)]
    fn iota() -> I {
        // SAFETY: see the module's docs.
        I(unsafe { _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15) })
    }
    /// The lanes of `a`, as two's-complement bits.
    #[inline(always)]
    fn load(a: &[u32; W]) -> I {
        // SAFETY: see the module's docs; `a` holds 16 integers.
        I(unsafe { _mm512_loadu_si512(a.as_ptr().cast()) })
    }
    /// Stores the lanes.
    #[inline(always)]
    fn store(self, a: &mut [u32; W]) {
        // SAFETY: see the module's docs; `a` holds 16 integers.
        unsafe { _mm512_storeu_si512(a.as_mut_ptr().cast(), self.0) }
    }
    /// Stores the lanes of `m` only.
    #[inline(always)]
    fn store_masked(self, a: &mut [u32; W], m: M) {
        // SAFETY: see the module's docs; `a` holds 16 integers.
        unsafe { _mm512_mask_storeu_epi32(a.as_mut_ptr().cast(), m.0, self.0) }
    }
}

impl Word for U64 {
    type Int = I;
    /// `x` in every lane.
    #[inline(always)]
    fn splat(x: u64) -> U64 {
        // SAFETY: see the module's docs.
        let v = unsafe { _mm512_set1_epi64(x as i64) };
        U64([v, v])
    }
    /// The lanes of `i` as unsigned 32-bit numbers, widened.
    #[inline(always)]
    fn from_u32(i: I) -> U64 {
        // SAFETY: see the module's docs.
        unsafe {
            U64([
                _mm512_cvtepu32_epi64(_mm512_castsi512_si256(i.0)),
                _mm512_cvtepu32_epi64(_mm512_extracti64x4_epi64::<1>(i.0)),
            ])
        }
    }
    /// Wrapping sum.
    #[inline(always)]
    fn add(self, o: U64) -> U64 {
        // SAFETY: see the module's docs.
        unsafe { U64([_mm512_add_epi64(self.0[0], o.0[0]), _mm512_add_epi64(self.0[1], o.0[1])]) }
    }
    /// Wrapping product.
    #[inline(always)]
    fn mul(self, o: U64) -> U64 {
        // SAFETY: see the module's docs and the type's.
        unsafe { U64([_mm512_mullo_epi64(self.0[0], o.0[0]), _mm512_mullo_epi64(self.0[1], o.0[1])]) }
    }
    /// Bitwise exclusive or.
    #[inline(always)]
    fn xor(self, o: U64) -> U64 {
        // SAFETY: see the module's docs.
        unsafe { U64([_mm512_xor_si512(self.0[0], o.0[0]), _mm512_xor_si512(self.0[1], o.0[1])]) }
    }
    /// Bitwise or.
    #[inline(always)]
    fn or(self, o: U64) -> U64 {
        // SAFETY: see the module's docs.
        unsafe { U64([_mm512_or_si512(self.0[0], o.0[0]), _mm512_or_si512(self.0[1], o.0[1])]) }
    }
    /// Logical shift right by `n` (< 64).
    #[inline(always)]
    fn shr(self, n: u32) -> U64 {
        // SAFETY: see the module's docs.
        unsafe {
            let n = _mm_cvtsi32_si128(n as i32);
            U64([_mm512_srl_epi64(self.0[0], n), _mm512_srl_epi64(self.0[1], n)])
        }
    }
    /// Shift left by `n` (< 64).
    #[inline(always)]
    fn shl(self, n: u32) -> U64 {
        // SAFETY: see the module's docs.
        unsafe {
            let n = _mm_cvtsi32_si128(n as i32);
            U64([_mm512_sll_epi64(self.0[0], n), _mm512_sll_epi64(self.0[1], n)])
        }
    }
    /// The low 32 bits of each lane.
    #[inline(always)]
    fn low32(self) -> I {
        // SAFETY: see the module's docs.
        unsafe {
            let (lo, hi) = (_mm512_cvtepi64_epi32(self.0[0]), _mm512_cvtepi64_epi32(self.0[1]));
            I(_mm512_inserti64x4::<1>(_mm512_castsi256_si512(lo), hi))
        }
    }
}

impl WideWord for U64 {
    #[inline(always)]
    fn load(a: &[u64; W]) -> U64 {
        // SAFETY: see the module's docs; `a` holds 16 u64.
        unsafe { U64([_mm512_loadu_si512(a.as_ptr().cast()), _mm512_loadu_si512(a.as_ptr().add(8).cast())]) }
    }
    #[inline(always)]
    fn store(self, a: &mut [u64; W]) {
        // SAFETY: see the module's docs; `a` holds 16 u64.
        unsafe {
            _mm512_storeu_si512(a.as_mut_ptr().cast(), self.0[0]);
            _mm512_storeu_si512(a.as_mut_ptr().add(8).cast(), self.0[1]);
        }
    }
}
