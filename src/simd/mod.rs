//! Sixteen lanes on the widest vectors the CPU has, for the kernels that run many rays, paths
//! or pixels at once (ray packets, the path tracer's Lambertian and mirror bounces, photons,
//! camera samples): one AVX-512 register or two AVX2 registers per value of 32-bit lanes.
//! Both backends implement
//! the lane traits of [`crate::lane`] (`Float`, `Int`, `Word`) and the memory operations of
//! [`Wide`] here, so that a kernel is one generic function over [`Wide`], compiled for each
//! backend by [`simd_entry`] into a `#[target_feature]` function. Every function a kernel
//! calls is `#[inline(always)]` and no closure may wrap a SIMD operation there, since
//! closures do not inherit target features.
//!
//! Every operation is the IEEE operation of the scalar code (no fused multiply-add), so a
//! lane's result is bitwise the same on either backend and in the scalar code.
//!
//! The level is detected once per process. The environment variable `FOTON_SIMD` may lower
//! it (`avx512`, `avx2` or `scalar`), e.g. to check that the images do not change with it.

use crate::lane::{Float, Int, Mask, Word};
use crate::math::{Rgb, Vec3};
use std::ops::Mul;
use std::sync::OnceLock;

/// Lanes per kernel value.
pub const W: usize = 16;

/// Three components of `W` vectors or colours, in structure-of-arrays form: what the
/// kernels' vectors (`lane::V3` of a [`Wide`] float) load and store.
#[derive(Clone, Copy, Default)]
pub(crate) struct Soa3 {
    pub x: [f32; W],
    pub y: [f32; W],
    pub z: [f32; W],
}

impl Soa3 {
    #[inline(always)]
    pub fn get(&self, k: usize) -> Vec3 {
        Vec3::new(self.x[k], self.y[k], self.z[k])
    }
    #[inline(always)]
    pub fn set(&mut self, k: usize, v: Vec3) {
        (self.x[k], self.y[k], self.z[k]) = (v.x, v.y, v.z);
    }
    #[inline(always)]
    pub fn rgb(&self, k: usize) -> Rgb {
        Rgb::new(self.x[k], self.y[k], self.z[k])
    }
    #[inline(always)]
    pub fn set_rgb(&mut self, k: usize, c: Rgb) {
        (self.x[k], self.y[k], self.z[k]) = (c.r, c.g, c.b);
    }
}

/// The 16 `f32` lanes of a backend, with the memory operations of the kernels.
pub trait Wide: Float<Mask: WideMask, Int: WideInt> {
    /// 16 `u64` lanes.
    type Word: Word<Int = Self::Int> + WideWord;
    /// The lanes of `a`.
    fn load(a: &[f32; W]) -> Self;
    /// Stores the lanes.
    fn store(self, a: &mut [f32; W]);
    /// Stores the lanes of `m` only.
    fn store_masked(self, a: &mut [f32; W], m: Self::Mask);
    /// The lanes as an array.
    #[inline(always)]
    fn array(self) -> [f32; W] {
        let mut a = [0.0; W];
        self.store(&mut a);
        a
    }
    /// The least of the lanes of `m` (+∞ where `m` has none).
    fn reduce_min(self, m: Self::Mask) -> f32;
    /// Lane k: the float at `base + index[k]` where `m` is set, else `fallback`'s lane.
    ///
    /// # Safety
    /// Each index of a lane of `m` points at a float that may be read.
    unsafe fn gather(base: *const f32, index: Self::Int, m: Self::Mask, fallback: Self) -> Self;
    /// Lane k: `table`'s lane `index[k]` (0 to 15).
    fn permute(table: Self, index: Self::Int) -> Self;
}

/// The flags of 16 lanes.
pub trait WideMask: Mask {
    /// The flags of the set bits of `bits`.
    fn from_bits(bits: u16) -> Self;
    /// Lane k's flag in bit k.
    fn bits(self) -> u16;
}

/// 16 `i32` lanes, with wrapping products.
pub trait WideInt: Int + Mul<Output = Self> {
    /// Lane k holds k.
    fn iota() -> Self;
    /// The lanes of `a`, as two's-complement bits.
    fn load(a: &[u32; W]) -> Self;
    /// Stores the lanes.
    fn store(self, a: &mut [u32; W]);
    /// Stores the lanes of `m` only.
    fn store_masked(self, a: &mut [u32; W], m: Self::Mask);
}

/// 16 `u64` lanes.
pub trait WideWord: Word {
    /// The lanes of `a`.
    fn load(a: &[u64; W]) -> Self;
    /// Stores the lanes.
    fn store(self, a: &mut [u64; W]);
}

/// Defines a function that runs the kernel `$kernel`, a function generic over [`Wide`], at the
/// level [`level`] (or at the level of its first parameter, written `level: Level;`):
/// `$kernel::<avx512::F>` compiled with AVX-512 F and DQ, or `$kernel::<avx2::F>` compiled
/// with AVX2 (the kernel and all it calls are inlined there). The caller makes sure that the
/// level is at least AVX2 and that the CPU has it; the function panics at the scalar level.
/// `unsafe fn` where the kernel is unsafe or the level is a parameter, with the kernel's
/// contract.
macro_rules! simd_entry {
    ($(#[$doc:meta])* $vis:vis unsafe fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? = $kernel:ident;) => {
        $(#[$doc])*
        #[cfg(target_arch = "x86_64")]
        $vis unsafe fn $name($($arg: $ty),*) $(-> $ret)? {
            $crate::simd::simd_entry!(@body $kernel, $crate::simd::level(); ($($arg: $ty),*) $(-> $ret)?)
        }
    };
    ($(#[$doc:meta])* $vis:vis unsafe fn $name:ident($level:ident: Level; $($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? = $kernel:ident;) => {
        $(#[$doc])*
        #[cfg(target_arch = "x86_64")]
        $vis unsafe fn $name($level: $crate::simd::Level, $($arg: $ty),*) $(-> $ret)? {
            $crate::simd::simd_entry!(@body $kernel, $level; ($($arg: $ty),*) $(-> $ret)?)
        }
    };
    ($(#[$doc:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? = $kernel:ident;) => {
        $(#[$doc])*
        #[cfg(target_arch = "x86_64")]
        $vis fn $name($($arg: $ty),*) $(-> $ret)? {
            $crate::simd::simd_entry!(@body $kernel, $crate::simd::level(); ($($arg: $ty),*) $(-> $ret)?)
        }
    };
    (@body $kernel:ident, $level:expr; ($($arg:ident: $ty:ty),*) $(-> $ret:ty)?) => {{
        #[target_feature(enable = "avx512f,avx512dq")]
        #[allow(unused_unsafe, reason = "one macro for safe and unsafe kernels")]
        unsafe fn avx512($($arg: $ty),*) $(-> $ret)? {
            // SAFETY: as the entry's caller promises.
            unsafe { $kernel::<$crate::simd::avx512::F>($($arg),*) }
        }
        #[target_feature(enable = "avx2")]
        #[allow(unused_unsafe, reason = "one macro for safe and unsafe kernels")]
        unsafe fn avx2($($arg: $ty),*) $(-> $ret)? {
            // SAFETY: as the entry's caller promises.
            unsafe { $kernel::<$crate::simd::avx2::F>($($arg),*) }
        }
        match $level {
            // SAFETY: the CPU has the level's features, and as the entry's caller promises.
            $crate::simd::Level::Avx512 => unsafe { avx512($($arg),*) },
            // SAFETY: as above.
            $crate::simd::Level::Avx2 => unsafe { avx2($($arg),*) },
            $crate::simd::Level::Scalar => panic!("a SIMD kernel called where the CPU has no AVX2"),
        }
    }};
}
pub(crate) use simd_entry;

/// Sets or clears bit `k` of the lane mask `mask`.
#[inline(always)]
pub(crate) fn set_bit(mask: &mut u16, k: usize, on: bool) {
    *mask = (*mask & !(1 << k)) | u16::from(on) << k;
}

/// True when kernels that gather triangles (`Accel::triangle_floats`: `vertices`, `normals`)
/// can run here: AVX2 or AVX-512 ([`level`]), and 32-bit gather indices that reach them all.
#[must_use]
pub(crate) fn can_gather((vertices, normals): (&[f32], &[f32])) -> bool {
    let indexable = vertices.len().max(normals.len()) <= i32::MAX as usize;
    indexable && level() >= Level::Avx2
}

/// Which kernels run here.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Level {
    /// No SIMD kernels: rays and paths one at a time.
    Scalar,
    /// AVX2: each value in two 256-bit registers.
    Avx2,
    /// AVX-512 F and DQ: each value in one 512-bit register.
    Avx512,
}

impl Level {
    /// The name `FOTON_SIMD` takes.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Level::Scalar => "scalar",
            Level::Avx2 => "avx2",
            Level::Avx512 => "avx512",
        }
    }

    /// The level named `name` (`scalar`, `avx2` or `avx512`).
    #[must_use]
    pub fn from_name(name: &str) -> Option<Level> {
        match name {
            "scalar" => Some(Level::Scalar),
            "avx2" => Some(Level::Avx2),
            "avx512" => Some(Level::Avx512),
            _ => None,
        }
    }
}

/// The best level this CPU has.
#[must_use]
pub fn detected() -> Level {
    #[cfg(target_arch = "x86_64")]
    {
        if is_x86_feature_detected!("avx512f") && is_x86_feature_detected!("avx512dq") {
            return Level::Avx512;
        }
        if is_x86_feature_detected!("avx2") {
            return Level::Avx2;
        }
    }
    Level::Scalar
}

/// The level the kernels run at: [`detected`], lowered by `FOTON_SIMD` where it names a lower
/// one. An unknown name is reported once on stderr and changes nothing.
#[must_use]
pub fn level() -> Level {
    static LEVEL: OnceLock<Level> = OnceLock::new();
    *LEVEL.get_or_init(|| {
        let best = detected();
        match std::env::var("FOTON_SIMD") {
            Err(_) => best,
            Ok(name) => match Level::from_name(&name) {
                Some(cap) => cap.min(best),
                None => {
                    eprintln!("foton: FOTON_SIMD={name:?} is not one of scalar, avx2, avx512; using {}", best.name());
                    best
                }
            },
        }
    })
}

#[cfg(target_arch = "x86_64")]
pub(crate) mod avx2;
#[cfg(target_arch = "x86_64")]
pub(crate) mod avx512;
pub(crate) mod vector;

/// Asks the cache for the lines of `value` without waiting for them.
#[inline(always)]
pub(crate) fn prefetch<T>(value: &T) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        let p = std::ptr::from_ref(value).cast::<i8>();
        for line in (0..size_of::<T>()).step_by(64) {
            // SAFETY: prefetching reads nothing; every line lies within `value`.
            unsafe { _mm_prefetch::<_MM_HINT_T0>(p.add(line)) };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levels_are_ordered_and_named() {
        assert!(Level::Scalar < Level::Avx2 && Level::Avx2 < Level::Avx512);
        for level in [Level::Scalar, Level::Avx2, Level::Avx512] {
            assert_eq!(Level::from_name(level.name()), Some(level));
        }
        assert_eq!(Level::from_name("sse"), None);
        assert!(level() <= detected());
    }
}
