//! The AVX2 backend: each value in two 256-bit registers (lanes 0–7 and 8–15), flags as
//! all-ones or all-zeros lanes of two registers.
//!
//! Every function here runs AVX2 instructions. They are only used by kernels compiled for
//! AVX2 (`#[target_feature(enable = "avx2")]` entry points) and called where
//! [`super::level`] is [`super::Level::Avx2`] or better; that is the safety argument of each
//! `unsafe` block below.

use super::{W, Wide, WideInt, WideMask, WideWord};
use crate::lane::{Float, Int, Mask, Word};
use std::arch::x86_64::*;
use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

/// 16 `f32` lanes.
#[derive(Clone, Copy)]
pub struct F([__m256; 2]);

/// 16 lane flags: each lane all ones (set) or all zeros.
#[derive(Clone, Copy)]
pub struct M([__m256; 2]);

/// 16 `i32` lanes.
#[derive(Clone, Copy)]
pub struct I([__m256i; 2]);

/// `$f` on each half of the operands: `[$f(a[0], …), $f(a[1], …)]`. (No closures here: a
/// closure is compiled without the kernel's target features, and the intrinsics inside it
/// would stay calls.)
macro_rules! each {
    ($f:ident($($a:expr),*)) => {
        [$f($($a[0]),*), $f($($a[1]),*)]
    };
}

macro_rules! binary {
    ($t:ident, $trait:ident, $method:ident, $intrinsic:ident) => {
        impl $trait for $t {
            type Output = $t;
            #[inline(always)]
            fn $method(self, o: $t) -> $t {
                // SAFETY: see the module's docs.
                $t(unsafe { each!($intrinsic(self.0, o.0)) })
            }
        }
    };
}
binary!(F, Add, add, _mm256_add_ps);
binary!(F, Sub, sub, _mm256_sub_ps);
binary!(F, Mul, mul, _mm256_mul_ps);
binary!(F, Div, div, _mm256_div_ps);
binary!(I, Add, add, _mm256_add_epi32);
binary!(I, Mul, mul, _mm256_mullo_epi32);
binary!(I, Sub, sub, _mm256_sub_epi32);
binary!(I, BitAnd, bitand, _mm256_and_si256);
binary!(I, BitOr, bitor, _mm256_or_si256);
binary!(M, BitAnd, bitand, _mm256_and_ps);
binary!(M, BitOr, bitor, _mm256_or_ps);

impl Neg for F {
    type Output = F;
    /// Flips the sign bit, as scalar negation does.
    #[inline(always)]
    fn neg(self) -> F {
        // SAFETY: see the module's docs.
        // SAFETY: see the module's docs.
        F(unsafe {
            let sign = _mm256_set1_ps(-0.0);
            [_mm256_xor_ps(self.0[0], sign), _mm256_xor_ps(self.0[1], sign)]
        })
    }
}

impl Not for M {
    type Output = M;
    #[inline(always)]
    fn not(self) -> M {
        // SAFETY: see the module's docs.
        M(unsafe {
            let ones = _mm256_castsi256_ps(_mm256_set1_epi32(-1));
            [_mm256_xor_ps(self.0[0], ones), _mm256_xor_ps(self.0[1], ones)]
        })
    }
}

impl Mask for M {
    #[inline(always)]
    fn any(self) -> bool {
        self.bits() != 0
    }
}

impl WideMask for M {
    #[inline(always)]
    fn from_bits(bits: u16) -> M {
        // SAFETY: see the module's docs. Lane k tests bit k: (bits & 2^k) = 2^k.
        unsafe {
            let b = _mm256_set1_epi32(i32::from(bits));
            let lo = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
            let hi = _mm256_setr_epi32(256, 512, 1024, 2048, 4096, 8192, 16384, 32768);
            M([
                _mm256_castsi256_ps(_mm256_cmpeq_epi32(_mm256_and_si256(b, lo), lo)),
                _mm256_castsi256_ps(_mm256_cmpeq_epi32(_mm256_and_si256(b, hi), hi)),
            ])
        }
    }
    #[inline(always)]
    fn bits(self) -> u16 {
        // SAFETY: see the module's docs.
        let [lo, hi] = unsafe { each!(_mm256_movemask_ps(self.0)) };
        (lo | hi << 8) as u16
    }
}

/// 16 `u64` lanes, in four registers.
#[derive(Clone, Copy)]
pub struct U64([__m256i; 4]);

/// `$f` on each quarter of the operands.
macro_rules! each4 {
    ($f:ident($($a:expr),*)) => {
        [$f($($a[0]),*), $f($($a[1]),*), $f($($a[2]),*), $f($($a[3]),*)]
    };
}

/// The low 64 bits of a · b per 64-bit lane, from 32-bit products (AVX2 has no 64-bit
/// multiply): lo·lo + (hi·lo + lo·hi) · 2³².
#[inline(always)]
fn mul_u64(a: __m256i, b: __m256i) -> __m256i {
    // SAFETY: see the module's docs.
    unsafe {
        let low = _mm256_mul_epu32(a, b);
        let cross = _mm256_add_epi64(
            _mm256_mul_epu32(_mm256_srli_epi64::<32>(a), b),
            _mm256_mul_epu32(a, _mm256_srli_epi64::<32>(b)),
        );
        _mm256_add_epi64(low, _mm256_slli_epi64::<32>(cross))
    }
}

/// The low 32 bits of the 64-bit lanes of `a` (lanes 0–3) and `b` (lanes 4–7), in order.
#[inline(always)]
fn low_halves(a: __m256i, b: __m256i) -> __m256i {
    // SAFETY: see the module's docs. Per 128 bits: a0 a1 b0 b1 | a2 a3 b2 b3, then reordered.
    unsafe {
        let mixed =
            _mm256_castps_si256(_mm256_shuffle_ps::<0b10_00_10_00>(_mm256_castsi256_ps(a), _mm256_castsi256_ps(b)));
        _mm256_permute4x64_epi64::<0b11_01_10_00>(mixed)
    }
}

macro_rules! compare {
    ($method:ident, $predicate:ident) => {
        #[inline(always)]
        fn $method(self, o: F) -> M {
            // SAFETY: see the module's docs.
            M(unsafe {
                [_mm256_cmp_ps::<$predicate>(self.0[0], o.0[0]), _mm256_cmp_ps::<$predicate>(self.0[1], o.0[1])]
            })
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
        let v = unsafe { _mm256_set1_ps(x) };
        F([v, v])
    }
    #[inline(always)]
    fn sqrt(self) -> F {
        // SAFETY: see the module's docs.
        F(unsafe { each!(_mm256_sqrt_ps(self.0)) })
    }
    #[inline(always)]
    fn abs(self) -> F {
        // SAFETY: see the module's docs.
        F(unsafe {
            let sign = _mm256_set1_ps(-0.0);
            [_mm256_andnot_ps(sign, self.0[0]), _mm256_andnot_ps(sign, self.0[1])]
        })
    }
    /// `self` with the sign of `s` (`f32::copysign`).
    #[inline(always)]
    fn copysign(self, s: F) -> F {
        // SAFETY: see the module's docs.
        F(unsafe {
            let sign = _mm256_set1_ps(-0.0);
            let (magnitude, signs) =
                (each!(_mm256_andnot_ps([sign, sign], self.0)), each!(_mm256_and_ps([sign, sign], s.0)));
            each!(_mm256_or_ps(magnitude, signs))
        })
    }
    /// The instruction's minimum: `o` where the lanes compare unordered or equal.
    #[inline(always)]
    fn min(self, o: F) -> F {
        // SAFETY: see the module's docs.
        F(unsafe { each!(_mm256_min_ps(self.0, o.0)) })
    }
    /// The instruction's maximum: `o` where the lanes compare unordered or equal.
    #[inline(always)]
    fn max(self, o: F) -> F {
        // SAFETY: see the module's docs.
        F(unsafe { each!(_mm256_max_ps(self.0, o.0)) })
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
        M(unsafe {
            [_mm256_cmp_ps::<_CMP_UNORD_Q>(self.0[0], self.0[0]), _mm256_cmp_ps::<_CMP_UNORD_Q>(self.0[1], self.0[1])]
        })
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
        F(unsafe { each!(_mm256_blendv_ps(b.0, a.0, m.0)) })
    }
    /// The lanes' bits (`f32::to_bits`).
    #[inline(always)]
    fn to_bits(self) -> I {
        // SAFETY: see the module's docs.
        I(unsafe { each!(_mm256_castps_si256(self.0)) })
    }
    /// Each lane truncated to an `i32` (as `as i32` for values within its range).
    #[inline(always)]
    fn to_i32(self) -> I {
        // SAFETY: see the module's docs.
        I(unsafe { each!(_mm256_cvttps_epi32(self.0)) })
    }
}

impl Wide for F {
    type Word = U64;
    #[inline(always)]
    fn load(a: &[f32; W]) -> F {
        // SAFETY: see the module's docs; `a` holds 16 floats.
        F(unsafe { [_mm256_loadu_ps(a.as_ptr()), _mm256_loadu_ps(a.as_ptr().add(8))] })
    }
    #[inline(always)]
    fn store(self, a: &mut [f32; W]) {
        // SAFETY: see the module's docs; `a` holds 16 floats.
        unsafe {
            _mm256_storeu_ps(a.as_mut_ptr(), self.0[0]);
            _mm256_storeu_ps(a.as_mut_ptr().add(8), self.0[1]);
        }
    }
    /// Stores the lanes of `m` only.
    #[inline(always)]
    fn store_masked(self, a: &mut [f32; W], m: M) {
        // SAFETY: see the module's docs; `a` holds 16 floats.
        unsafe {
            _mm256_maskstore_ps(a.as_mut_ptr(), _mm256_castps_si256(m.0[0]), self.0[0]);
            _mm256_maskstore_ps(a.as_mut_ptr().add(8), _mm256_castps_si256(m.0[1]), self.0[1]);
        }
    }
    /// The least of the lanes of `m` (+∞ where `m` has none).
    #[inline(always)]
    fn reduce_min(self, m: M) -> f32 {
        let v = F::select(m, self, F::splat(f32::INFINITY)).0;
        // SAFETY: see the module's docs. Halves, then pairs, then neighbours.
        unsafe {
            let x = _mm256_min_ps(v[0], v[1]);
            let x = _mm_min_ps(_mm256_castps256_ps128(x), _mm256_extractf128_ps::<1>(x));
            let x = _mm_min_ps(x, _mm_movehl_ps(x, x));
            _mm_cvtss_f32(_mm_min_ss(x, _mm_shuffle_ps::<1>(x, x)))
        }
    }
    /// Lane k: the float at `base + index[k]` where `m` is set, else `fallback`'s lane.
    ///
    /// # Safety
    /// Each index of a lane of `m` points at a float that may be read.
    #[inline(always)]
    unsafe fn gather(base: *const f32, index: I, m: M, fallback: F) -> F {
        // SAFETY: as the caller promises, and see the module's docs.
        F(unsafe {
            [
                _mm256_mask_i32gather_ps::<4>(fallback.0[0], base, index.0[0], m.0[0]),
                _mm256_mask_i32gather_ps::<4>(fallback.0[1], base, index.0[1], m.0[1]),
            ]
        })
    }
    /// Lane k: `table`'s lane `index[k]` (0 to 15).
    #[inline(always)]
    fn permute(table: F, index: I) -> F {
        // SAFETY: see the module's docs. Each half of the index looks up both halves of the
        // table (by its low three bits) and keeps the one that its fourth bit names.
        unsafe {
            let seven = _mm256_set1_epi32(7);
            let [t0, t1] = table.0;
            let [i0, i1] = index.0;
            let (high0, high1) = (_mm256_cmpgt_epi32(i0, seven), _mm256_cmpgt_epi32(i1, seven));
            F([
                _mm256_blendv_ps(
                    _mm256_permutevar8x32_ps(t0, i0),
                    _mm256_permutevar8x32_ps(t1, i0),
                    _mm256_castsi256_ps(high0),
                ),
                _mm256_blendv_ps(
                    _mm256_permutevar8x32_ps(t0, i1),
                    _mm256_permutevar8x32_ps(t1, i1),
                    _mm256_castsi256_ps(high1),
                ),
            ])
        }
    }
}

impl Int for I {
    type Mask = M;
    type Float = F;
    /// `x` in every lane.
    #[inline(always)]
    fn splat(x: i32) -> I {
        // SAFETY: see the module's docs.
        let v = unsafe { _mm256_set1_epi32(x) };
        I([v, v])
    }
    /// Logical shift right by `N`.
    #[inline(always)]
    fn shr<const N: u32>(self) -> I {
        // SAFETY: see the module's docs.
        I(unsafe {
            let n = _mm_cvtsi32_si128(N as i32);
            [_mm256_srl_epi32(self.0[0], n), _mm256_srl_epi32(self.0[1], n)]
        })
    }
    /// Shift left by `N`.
    #[inline(always)]
    fn shl<const N: u32>(self) -> I {
        // SAFETY: see the module's docs.
        I(unsafe {
            let n = _mm_cvtsi32_si128(N as i32);
            [_mm256_sll_epi32(self.0[0], n), _mm256_sll_epi32(self.0[1], n)]
        })
    }
    /// Bitwise exclusive or.
    #[inline(always)]
    fn xor(self, o: I) -> I {
        // SAFETY: see the module's docs.
        I(unsafe { each!(_mm256_xor_si256(self.0, o.0)) })
    }
    /// The lesser of each pair of lanes.
    #[inline(always)]
    fn min(self, o: I) -> I {
        // SAFETY: see the module's docs.
        I(unsafe { each!(_mm256_min_epi32(self.0, o.0)) })
    }
    /// The greater of each pair of lanes.
    #[inline(always)]
    fn max(self, o: I) -> I {
        // SAFETY: see the module's docs.
        I(unsafe { each!(_mm256_max_epi32(self.0, o.0)) })
    }
    /// x.rotate_right(r): a shift by 32 gives 0, as r = 0 needs.
    #[inline(always)]
    fn rotate_right(self, r: I) -> I {
        // SAFETY: see the module's docs.
        I(unsafe {
            let thirty_two = _mm256_set1_epi32(32);
            let left = each!(_mm256_sub_epi32([thirty_two, thirty_two], r.0));
            each!(_mm256_or_si256(each!(_mm256_srlv_epi32(self.0, r.0)), each!(_mm256_sllv_epi32(self.0, left))))
        })
    }
    /// `if m { a } else { b }` per lane.
    #[inline(always)]
    fn select(m: M, a: I, b: I) -> I {
        // SAFETY: see the module's docs.
        I(unsafe {
            let (a, b) = (each!(_mm256_castsi256_ps(a.0)), each!(_mm256_castsi256_ps(b.0)));
            each!(_mm256_castps_si256(each!(_mm256_blendv_ps(b, a, m.0))))
        })
    }
    /// Each lane converted to `f32` (rounded as `as f32` rounds).
    #[inline(always)]
    fn to_f32(self) -> F {
        // SAFETY: see the module's docs.
        F(unsafe { each!(_mm256_cvtepi32_ps(self.0)) })
    }
    /// The lanes' bits as `f32` (`f32::from_bits`).
    #[inline(always)]
    fn bits_to_f32(self) -> F {
        // SAFETY: see the module's docs.
        F(unsafe { each!(_mm256_castsi256_ps(self.0)) })
    }
}

impl WideInt for I {
    /// Lane k holds k.
    #[inline(always)]
    fn iota() -> I {
        // SAFETY: see the module's docs.
        I(unsafe { [_mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7), _mm256_setr_epi32(8, 9, 10, 11, 12, 13, 14, 15)] })
    }
    /// The lanes of `a`, as two's-complement bits.
    #[inline(always)]
    fn load(a: &[u32; W]) -> I {
        // SAFETY: see the module's docs; `a` holds 16 integers.
        I(unsafe { [_mm256_loadu_si256(a.as_ptr().cast()), _mm256_loadu_si256(a.as_ptr().add(8).cast())] })
    }
    /// Stores the lanes.
    #[inline(always)]
    fn store(self, a: &mut [u32; W]) {
        // SAFETY: see the module's docs; `a` holds 16 integers.
        unsafe {
            _mm256_storeu_si256(a.as_mut_ptr().cast(), self.0[0]);
            _mm256_storeu_si256(a.as_mut_ptr().add(8).cast(), self.0[1]);
        }
    }
    /// Stores the lanes of `m` only.
    #[inline(always)]
    fn store_masked(self, a: &mut [u32; W], m: M) {
        // SAFETY: see the module's docs; `a` holds 16 integers.
        unsafe {
            _mm256_maskstore_epi32(a.as_mut_ptr().cast(), _mm256_castps_si256(m.0[0]), self.0[0]);
            _mm256_maskstore_epi32(a.as_mut_ptr().add(8).cast(), _mm256_castps_si256(m.0[1]), self.0[1]);
        }
    }
}

impl Word for U64 {
    type Int = I;
    /// `x` in every lane.
    #[inline(always)]
    fn splat(x: u64) -> U64 {
        // SAFETY: see the module's docs.
        let v = unsafe { _mm256_set1_epi64x(x as i64) };
        U64([v, v, v, v])
    }
    /// The lanes of `i` as unsigned 32-bit numbers, widened.
    #[inline(always)]
    fn from_u32(i: I) -> U64 {
        // SAFETY: see the module's docs.
        unsafe {
            U64([
                _mm256_cvtepu32_epi64(_mm256_castsi256_si128(i.0[0])),
                _mm256_cvtepu32_epi64(_mm256_extracti128_si256::<1>(i.0[0])),
                _mm256_cvtepu32_epi64(_mm256_castsi256_si128(i.0[1])),
                _mm256_cvtepu32_epi64(_mm256_extracti128_si256::<1>(i.0[1])),
            ])
        }
    }
    /// Wrapping sum.
    #[inline(always)]
    fn add(self, o: U64) -> U64 {
        // SAFETY: see the module's docs.
        U64(unsafe { each4!(_mm256_add_epi64(self.0, o.0)) })
    }
    /// Wrapping product.
    #[inline(always)]
    fn mul(self, o: U64) -> U64 {
        U64(each4!(mul_u64(self.0, o.0)))
    }
    /// Bitwise exclusive or.
    #[inline(always)]
    fn xor(self, o: U64) -> U64 {
        // SAFETY: see the module's docs.
        U64(unsafe { each4!(_mm256_xor_si256(self.0, o.0)) })
    }
    /// Bitwise or.
    #[inline(always)]
    fn or(self, o: U64) -> U64 {
        // SAFETY: see the module's docs.
        U64(unsafe { each4!(_mm256_or_si256(self.0, o.0)) })
    }
    /// Logical shift right by `n` (< 64).
    #[inline(always)]
    fn shr(self, n: u32) -> U64 {
        // SAFETY: see the module's docs.
        unsafe {
            let n = _mm_cvtsi32_si128(n as i32);
            U64(each4!(_mm256_srl_epi64(self.0, [n, n, n, n])))
        }
    }
    /// Shift left by `n` (< 64).
    #[inline(always)]
    fn shl(self, n: u32) -> U64 {
        // SAFETY: see the module's docs.
        unsafe {
            let n = _mm_cvtsi32_si128(n as i32);
            U64(each4!(_mm256_sll_epi64(self.0, [n, n, n, n])))
        }
    }
    /// The low 32 bits of each lane.
    #[inline(always)]
    fn low32(self) -> I {
        I([low_halves(self.0[0], self.0[1]), low_halves(self.0[2], self.0[3])])
    }
}

impl WideWord for U64 {
    #[inline(always)]
    fn load(a: &[u64; W]) -> U64 {
        // SAFETY: see the module's docs; `a` holds 16 u64.
        unsafe {
            let p = a.as_ptr();
            U64([
                _mm256_loadu_si256(p.cast()),
                _mm256_loadu_si256(p.add(4).cast()),
                _mm256_loadu_si256(p.add(8).cast()),
                _mm256_loadu_si256(p.add(12).cast()),
            ])
        }
    }
    #[inline(always)]
    fn store(self, a: &mut [u64; W]) {
        // SAFETY: see the module's docs; `a` holds 16 u64.
        unsafe {
            let p = a.as_mut_ptr();
            _mm256_storeu_si256(p.cast(), self.0[0]);
            _mm256_storeu_si256(p.add(4).cast(), self.0[1]);
            _mm256_storeu_si256(p.add(8).cast(), self.0[2]);
            _mm256_storeu_si256(p.add(12).cast(), self.0[3]);
        }
    }
}
