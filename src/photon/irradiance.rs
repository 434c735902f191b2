//! Precomputed irradiance at a subset of the global photons (Christensen 1999): the expensive
//! k-nearest-photon estimate is done once per chosen photon, and a final-gather ray then only
//! looks up the nearest such point whose normal agrees. For a diffuse surface with albedo ρ the
//! radiance is ρ/π · E.
//!
//! Where lookups may ask only for the photons of short light paths (a finite `max_depth`), each
//! point holds E_s for every s up to the longest path a lookup can ask for
//! ([`PhotonMap::irradiance_by_segments`]).

use super::record::{oct_decode, oct_encode, rgbe_decode, rgbe_encode};
use super::{KdPoint, KdTree, Lookup, NORMAL_COS_MIN, Neighbours, PhotonMap};
use crate::math::{Rgb, Vec3};
use rayon::prelude::*;

/// A point with precomputed irradiance: 20 bytes (18 used).
#[derive(Clone, Copy, Debug)]
#[repr(C)]
pub struct IrradiancePoint {
    p: [f32; 3],
    e: [u8; 4],
    n: [u8; 2],
}

impl KdPoint for IrradiancePoint {
    #[inline]
    fn pos(&self) -> [f32; 3] {
        self.p
    }

    /// The position and the irradiance's four bytes behind it: one 16-byte load.
    #[inline]
    fn pos4(&self) -> [f32; 4] {
        [self.p[0], self.p[1], self.p[2], f32::from_bits(u32::from_ne_bytes(self.e))]
    }
}

/// Irradiance precomputed at every `stride`-th photon of a global map.
#[derive(Clone, Debug)]
pub struct IrradianceCache {
    tree: KdTree<IrradiancePoint>,
    r_max: f32,
    /// Rows of E_1, …, E_S (RGBE), one row per point in the tree's order; empty when every
    /// lookup takes photons of any length (then the points' own E holds).
    by_segments: Vec<[u8; 4]>,
    /// S: the length of a row.
    longest: u32,
}

impl IrradianceCache {
    /// Estimates E at photons 0, stride, 2·stride, … of `map` (in its kd-tree's in-order) with
    /// `q`, for lookups of photons of at most `max_segments` segments.
    #[must_use]
    pub fn build(map: &PhotonMap, q: &Lookup, stride: usize, max_segments: u32) -> IrradianceCache {
        let photons = map.tree().points();
        let chosen = || photons.par_iter().step_by(stride.max(1));
        let longest = photons.iter().map(|p| u32::from(p.segments)).max().unwrap_or(0);
        if max_segments >= longest {
            // Every lookup takes every photon: one E per point.
            let points: Vec<IrradiancePoint> = chosen()
                .map_init(Neighbours::default, |nb, ph| {
                    let (x, n) = (ph.position(), ph.normal());
                    let e = map.irradiance(x, n, q, nb);
                    IrradiancePoint { p: ph.p, e: rgbe_encode(e), n: oct_encode::<u8>(n) }
                })
                .collect();
            return IrradianceCache {
                tree: KdTree::build(points),
                r_max: q.r_max,
                by_segments: Vec::new(),
                longest: 0,
            };
        }
        let points: Vec<IrradiancePoint> =
            chosen().map(|ph| IrradiancePoint { p: ph.p, e: [0; 4], n: oct_encode::<u8>(ph.normal()) }).collect();
        let tree = KdTree::build(points);
        let by_segments = tree
            .points()
            .par_iter()
            .map_init(Neighbours::default, |nb, pt| {
                let (x, n) = (Vec3::from(pt.p), oct_decode(pt.n));
                map.irradiance_by_segments(x, n, q, max_segments, nb).into_iter().map(rgbe_encode).collect::<Vec<_>>()
            })
            .flatten_iter()
            .collect();
        IrradianceCache { tree, r_max: q.r_max, by_segments, longest: max_segments }
    }

    /// Points in the cache.
    #[must_use]
    pub fn len(&self) -> usize {
        self.tree.len()
    }

    /// True when empty.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.tree.is_empty()
    }

    /// E at the nearest point to `x` (within the lookup radius) whose normal agrees with `n`,
    /// from the photons of at most `max_segments` segments (at least 1).
    pub fn lookup(&self, x: Vec3, n: Vec3, max_segments: u32, nb: &mut Neighbours) -> Option<Rgb> {
        let accept = |p: &IrradiancePoint| oct_decode(p.n).dot(n) >= NORMAL_COS_MIN;
        self.tree.knn(x, 1, self.r_max * self.r_max, accept, &mut nb.found);
        let &(_, i) = nb.found.first()?;
        if self.by_segments.is_empty() {
            return Some(rgbe_decode(self.tree.point(i).e));
        }
        let s = max_segments.clamp(1, self.longest) as usize;
        Some(rgbe_decode(self.by_segments[i as usize * self.longest as usize + s - 1]))
    }
}
