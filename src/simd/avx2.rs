//! The AVX2 backend: each value in two 256-bit registers (lanes 0–7 and 8–15), flags as
//! all-ones or all-zeros lanes of two registers.
//!
//! Every function here runs AVX2 instructions. They are only used by kernels compiled for
//! AVX2 (`#[target_feature(enable = "avx2")]` entry points) and called where
//! [`super::level`] is [`super::Level::Avx2`] or better; that is the safety argument of each
//! `unsafe` block below.

use super::W;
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
binary!(I, BitAnd, bitand, _mm256_and_si256);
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

impl M {
    /// The flags of the set bits of `bits`.
    #[inline(always)]
    pub fn from_bits(bits: u16) -> M {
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
    /// Lane k's flag in bit k.
    #[inline(always)]
    pub fn bits(self) -> u16 {
        // SAFETY: see the module's docs.
        let [lo, hi] = unsafe { each!(_mm256_movemask_ps(self.0)) };
        (lo | hi << 8) as u16
    }
}

macro_rules! compare {
    ($method:ident, $predicate:ident) => {
        #[inline(always)]
        pub fn $method(self, o: F) -> M {
            // SAFETY: see the module's docs.
            M(unsafe {
                [_mm256_cmp_ps::<$predicate>(self.0[0], o.0[0]), _mm256_cmp_ps::<$predicate>(self.0[1], o.0[1])]
            })
        }
    };
}

impl F {
    /// `x` in every lane.
    #[inline(always)]
    pub fn splat(x: f32) -> F {
        // SAFETY: see the module's docs.
        let v = unsafe { _mm256_set1_ps(x) };
        F([v, v])
    }
    #[inline(always)]
    pub fn load(a: &[f32; W]) -> F {
        // SAFETY: see the module's docs; `a` holds 16 floats.
        F(unsafe { [_mm256_loadu_ps(a.as_ptr()), _mm256_loadu_ps(a.as_ptr().add(8))] })
    }
    #[inline(always)]
    pub fn store(self, a: &mut [f32; W]) {
        // SAFETY: see the module's docs; `a` holds 16 floats.
        unsafe {
            _mm256_storeu_ps(a.as_mut_ptr(), self.0[0]);
            _mm256_storeu_ps(a.as_mut_ptr().add(8), self.0[1]);
        }
    }
    /// The lanes as an array.
    #[inline(always)]
    pub fn array(self) -> [f32; W] {
        let mut a = [0.0; W];
        self.store(&mut a);
        a
    }
    /// Stores the lanes of `m` only.
    #[inline(always)]
    pub fn store_masked(self, a: &mut [f32; W], m: M) {
        // SAFETY: see the module's docs; `a` holds 16 floats.
        unsafe {
            _mm256_maskstore_ps(a.as_mut_ptr(), _mm256_castps_si256(m.0[0]), self.0[0]);
            _mm256_maskstore_ps(a.as_mut_ptr().add(8), _mm256_castps_si256(m.0[1]), self.0[1]);
        }
    }
    #[inline(always)]
    pub fn sqrt(self) -> F {
        // SAFETY: see the module's docs.
        F(unsafe { each!(_mm256_sqrt_ps(self.0)) })
    }
    #[inline(always)]
    pub fn abs(self) -> F {
        // SAFETY: see the module's docs.
        F(unsafe {
            let sign = _mm256_set1_ps(-0.0);
            [_mm256_andnot_ps(sign, self.0[0]), _mm256_andnot_ps(sign, self.0[1])]
        })
    }
    /// `self` with the sign of `s` (`f32::copysign`).
    #[inline(always)]
    pub fn copysign(self, s: F) -> F {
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
    pub fn min(self, o: F) -> F {
        // SAFETY: see the module's docs.
        F(unsafe { each!(_mm256_min_ps(self.0, o.0)) })
    }
    /// The instruction's maximum: `o` where the lanes compare unordered or equal.
    #[inline(always)]
    pub fn max(self, o: F) -> F {
        // SAFETY: see the module's docs.
        F(unsafe { each!(_mm256_max_ps(self.0, o.0)) })
    }
    /// `f32::max`: the other operand where one is NaN.
    #[inline(always)]
    pub fn max_num(self, o: F) -> F {
        select(o.is_nan(), self, self.max(o))
    }
    compare!(eq, _CMP_EQ_OQ);
    compare!(gt, _CMP_GT_OQ);
    compare!(le, _CMP_LE_OQ);
    compare!(ge, _CMP_GE_OQ);
    compare!(lt, _CMP_LT_OQ);
    #[inline(always)]
    pub fn is_nan(self) -> M {
        // SAFETY: see the module's docs.
        M(unsafe {
            [_mm256_cmp_ps::<_CMP_UNORD_Q>(self.0[0], self.0[0]), _mm256_cmp_ps::<_CMP_UNORD_Q>(self.0[1], self.0[1])]
        })
    }
    /// `f32::is_finite`: |x| < ∞.
    #[inline(always)]
    pub fn is_finite(self) -> M {
        self.abs().lt(F::splat(f32::INFINITY))
    }
    /// `f32::is_infinite`: |x| = ∞.
    #[inline(always)]
    pub fn is_infinite(self) -> M {
        self.abs().eq(F::splat(f32::INFINITY))
    }
    /// The least of the lanes of `m` (+∞ where `m` has none).
    #[inline(always)]
    pub fn reduce_min(self, m: M) -> f32 {
        let v = select(m, self, F::splat(f32::INFINITY)).0;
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
    pub unsafe fn gather(base: *const f32, index: I, m: M, fallback: F) -> F {
        // SAFETY: as the caller promises, and see the module's docs.
        F(unsafe {
            [
                _mm256_mask_i32gather_ps::<4>(fallback.0[0], base, index.0[0], m.0[0]),
                _mm256_mask_i32gather_ps::<4>(fallback.0[1], base, index.0[1], m.0[1]),
            ]
        })
    }
}

impl I {
    /// `x` in every lane.
    #[inline(always)]
    pub fn splat(x: i32) -> I {
        // SAFETY: see the module's docs.
        let v = unsafe { _mm256_set1_epi32(x) };
        I([v, v])
    }
    /// Lane k holds k.
    #[inline(always)]
    pub fn iota() -> I {
        // SAFETY: see the module's docs.
        I(unsafe { [_mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7), _mm256_setr_epi32(8, 9, 10, 11, 12, 13, 14, 15)] })
    }
    /// The lanes of `a`, as two's-complement bits.
    #[inline(always)]
    pub fn load(a: &[u32; W]) -> I {
        // SAFETY: see the module's docs; `a` holds 16 integers.
        I(unsafe { [_mm256_loadu_si256(a.as_ptr().cast()), _mm256_loadu_si256(a.as_ptr().add(8).cast())] })
    }
    /// Stores the lanes of `m` only.
    #[inline(always)]
    pub fn store_masked(self, a: &mut [u32; W], m: M) {
        // SAFETY: see the module's docs; `a` holds 16 integers.
        unsafe {
            _mm256_maskstore_epi32(a.as_mut_ptr().cast(), _mm256_castps_si256(m.0[0]), self.0[0]);
            _mm256_maskstore_epi32(a.as_mut_ptr().add(8).cast(), _mm256_castps_si256(m.0[1]), self.0[1]);
        }
    }
    /// Logical shift right by `N`.
    #[inline(always)]
    pub fn shr<const N: u32>(self) -> I {
        // SAFETY: see the module's docs.
        I(unsafe {
            let n = _mm_cvtsi32_si128(N as i32);
            [_mm256_srl_epi32(self.0[0], n), _mm256_srl_epi32(self.0[1], n)]
        })
    }
}

/// `if m { a } else { b }` per lane.
#[inline(always)]
pub fn select(m: M, a: F, b: F) -> F {
    // SAFETY: see the module's docs.
    F(unsafe { each!(_mm256_blendv_ps(b.0, a.0, m.0)) })
}
