//! Precomputed irradiance at a subset of the global photons (Christensen 1999): the expensive
//! k-nearest-photon estimate is done once per chosen photon, and a final-gather ray then only
//! looks up the nearest such point whose normal agrees. For a diffuse surface with albedo ρ the
//! radiance is ρ/π · E.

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
}

impl IrradianceCache {
    /// Estimates E at photons 0, stride, 2·stride, … of `map` (in its kd-tree's in-order) with `q`.
    #[must_use]
    pub fn build(map: &PhotonMap, q: &Lookup, stride: usize) -> IrradianceCache {
        let photons = map.tree().points();
        let points: Vec<IrradiancePoint> = photons
            .par_iter()
            .step_by(stride.max(1))
            .map_init(Neighbours::default, |nb, ph| {
                let (x, n) = (ph.position(), ph.normal());
                let e = map.irradiance(x, n, q, nb);
                IrradiancePoint { p: ph.p, e: rgbe_encode(e), n: oct_encode::<u8>(n) }
            })
            .collect();
        IrradianceCache { tree: KdTree::build(points), r_max: q.r_max }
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

    /// E at the nearest point to `x` (within the lookup radius) whose normal agrees with `n`.
    pub fn lookup(&self, x: Vec3, n: Vec3, nb: &mut Neighbours) -> Option<Rgb> {
        let accept = |p: &IrradiancePoint| oct_decode(p.n).dot(n) >= NORMAL_COS_MIN;
        self.tree.knn(x, 1, self.r_max * self.r_max, accept, &mut nb.found);
        let &(_, i) = nb.found.first()?;
        Some(rgbe_decode(self.tree.point(i).e))
    }
}
