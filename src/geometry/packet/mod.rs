//! Ray packets: up to [`LANES`] rays traced through the BVH together, one ray per SIMD lane
//! (AVX-512 or AVX2 where the CPU has it, checked at run time). Every node and triangle is tested
//! against all the packet's rays at once, so the fixed work of a ray query (its set-up, the
//! node loads, the branches) is shared among them: this is the packet traversal of Wald et al.
//! 2001 ("Interactive rendering with coherent ray tracing"). It pays most for coherent rays
//! (camera rays, shadow rays towards a small light), and even for incoherent ones when the
//! tree is small enough that they visit the same nodes; in bigger trees incoherent rays go
//! faster one at a time ([`Accel::intersect_rays`] chooses; `BENCHMARKS.md`).
//!
//! Each lane gives the closest hit of its ray: the same distance as [`Accel::intersect`], with
//! the same watertight triangle test lane for lane. Only where a ray meets two primitives at
//! exactly the same distance (an edge shared by two triangles) may the packet report the other
//! one, since it visits leaves in another order. The traversal (`traverse.rs`) is generic over
//! the 16 lanes of [`crate::simd`] and compiled for AVX-512 and for AVX2; without either,
//! the packet functions trace the rays one at a time.

use super::accel::{ANALYTIC, Hit, PACKET};
use super::{Accel, Ray, Shape};
use crate::simd::Level;

#[cfg(target_arch = "x86_64")]
mod traverse;

/// Rays per packet.
pub const LANES: usize = 16;

/// Trees of at most this many leaf slots trace incoherent rays in packets (whose rays then
/// meet nearly the same nodes); bigger ones trace them one at a time. Path tracing, one
/// thread: packets 1.5× as fast on the Cornell boxes (≤ 64 slots), 1.2× on bitterli-veach-mis,
/// 1.05× on a bumpy sphere of 450 triangles seen from inside; one at a time 1.1–1.5× as fast
/// on that sphere at 4 000 triangles and 1.2–1.7× at 20 000 to 1 M (`BENCHMARKS.md`).
const INCOHERENT_PACKETS_UP_TO: usize = 1024;

impl Accel {
    /// The closest hit of each of `rays` (at most [`LANES`]) into `hits`, as
    /// [`Accel::intersect_packet`] where packets pay: always for `coherent` rays (from the
    /// camera), otherwise in small trees only; one at a time elsewhere.
    pub fn intersect_rays(&self, shapes: &[Shape], rays: &[Ray], hits: &mut [Option<Hit>], coherent: bool) {
        if coherent || self.packs_incoherent_rays() {
            self.intersect_packet(shapes, rays, hits);
        } else {
            for (ray, hit) in rays.iter().zip(hits) {
                *hit = self.intersect(shapes, ray);
            }
        }
    }

    /// Which of `rays` (at most [`LANES`]) are blocked, as [`Accel::occluded_packet`] where
    /// packets pay (see [`Accel::intersect_rays`]).
    #[must_use]
    pub fn occluded_rays(&self, shapes: &[Shape], rays: &[Ray], coherent: bool) -> u32 {
        if coherent || self.packs_incoherent_rays() {
            self.occluded_packet(shapes, rays)
        } else {
            self.occluded_one_at_a_time(shapes, rays)
        }
    }

    /// True where the tree is small enough for incoherent rays to pay in packets.
    fn packs_incoherent_rays(&self) -> bool {
        self.bvh.prim_order.len() <= INCOHERENT_PACKETS_UP_TO
    }

    /// The closest hit of each of `rays` (at most [`LANES`]) within (0, tmax), into `hits`.
    pub fn intersect_packet(&self, shapes: &[Shape], rays: &[Ray], hits: &mut [Option<Hit>]) {
        assert!(rays.len() <= LANES && hits.len() == rays.len(), "a packet holds at most {LANES} rays");
        #[cfg(target_arch = "x86_64")]
        match crate::simd::level() {
            Level::Avx512 | Level::Avx2 => return traverse::intersect(self, shapes, rays, hits),
            Level::Scalar => {}
        }
        for (ray, hit) in rays.iter().zip(hits) {
            *hit = self.intersect(shapes, ray);
        }
    }

    /// Which of `rays` (at most [`LANES`]) are blocked within (0, tmax): bit i for ray i.
    #[must_use]
    pub fn occluded_packet(&self, shapes: &[Shape], rays: &[Ray]) -> u32 {
        assert!(rays.len() <= LANES, "a packet holds at most {LANES} rays");
        #[cfg(target_arch = "x86_64")]
        match crate::simd::level() {
            Level::Avx512 | Level::Avx2 => return traverse::occluded(self, shapes, rays),
            Level::Scalar => {}
        }
        self.occluded_one_at_a_time(shapes, rays)
    }

    /// [`Accel::occluded_packet`] without SIMD (the fallback, and the reference for tests).
    #[must_use]
    pub fn occluded_one_at_a_time(&self, shapes: &[Shape], rays: &[Ray]) -> u32 {
        rays.iter().enumerate().filter(|(_, r)| self.occluded(shapes, r)).fold(0, |m, (i, _)| m | 1 << i)
    }
}

/// True when packets run in SIMD here, on AVX-512 or AVX2 ([`crate::simd::level`]);
/// otherwise they trace one ray at a time.
#[must_use]
pub fn simd_packets() -> bool {
    crate::simd::level() >= Level::Avx2
}
