//! Sixteen lanes on the widest vectors the CPU has, for the kernels that run many rays, paths
//! or pixels at once (ray packets, the path tracer's Lambertian bounces, camera samples): one
//! AVX-512 register or two AVX2 registers per value of 32-bit lanes. Both backends export the
//! same types, [`W`]-lane floats `F`, lane flags `M`, 32-bit integers `I`, 64-bit integers
//! `U64` and PCG32 generators `Pcg`, so each kernel is written once and compiled for each
//! backend (a module included under both with `#[path]`, whose functions are all
//! `#[inline(always)]`, called from a `#[target_feature]` entry point per backend; no closure
//! may wrap a SIMD operation there, since closures do not inherit target features).
//!
//! Every operation is the IEEE operation of the scalar code (no fused multiply-add), so a
//! lane's result is bitwise the same on either backend and in the scalar fallback.
//!
//! The level is detected once per process. The environment variable `FOTON_SIMD` may lower
//! it (`avx512`, `avx2` or `scalar`), e.g. to check that the images do not change with it.

use crate::math::{Rgb, Vec3};
use std::sync::OnceLock;

/// Lanes per kernel value.
pub const W: usize = 16;

/// Three components of `W` vectors or colours, in structure-of-arrays form: what the
/// kernels' vectors (`vector::V` of each backend) load and store.
#[derive(Clone, Copy, Default)]
pub(crate) struct V3 {
    pub x: [f32; W],
    pub y: [f32; W],
    pub z: [f32; W],
}

impl V3 {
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
