//! Photon maps (DESIGN.md §1.1–1.4): the photon record, tracing, the left-balanced kd-tree, and
//! the radiance estimate.
//!
//! The radiance estimate at x with normal n (Jensen 2001, eq. 7.7, with a kernel w):
//!
//!   L(x, ω_o) ≈ 1/(N π r² C) Σ_p w(d_p/r) f_r(x, ω_o, ω_p) Φ_p
//!
//! over the k nearest photons within the maximum radius whose stored normal agrees with n
//! (cos ≥ [`NORMAL_COS_MIN`]: no light from the other side of a thin wall or around a corner)
//! and that arrive from n's side; N is the number of photons emitted, Φ_p is stored × N.
//! Fewer than `min_photons` → 0.
//!
//! The radius: when k photons are found, r is the distance of the k-th, and the k-th itself is
//! left out of the sum. Given r, the other k − 1 photons of a uniform density λ lie uniformly in
//! the disk and E[(k − 1)/(π r²)] = λ, so the estimate is unbiased for a uniform density (with
//! the k-th included it would be k/(k − 1) too high). When fewer than k are found, r is the
//! maximum radius and every photon found counts.

pub mod grid;
pub mod irradiance;
pub mod kdtree;
pub mod kernel;
mod lanes;
pub mod record;
pub mod trace;
pub mod view;

pub use grid::HashGrid;
pub use irradiance::IrradianceCache;
pub use kdtree::{KdPoint, KdTree};
pub use kernel::Kernel;
pub use record::Photon;
pub use trace::{TraceSettings, Traced, TracedMap, trace};

use crate::math::{PI, Rgb, Vec3};

/// Least cosine between a photon's stored normal and the query's normal.
pub const NORMAL_COS_MIN: f32 = 0.9;

/// A balanced photon map.
#[derive(Clone, Debug)]
pub struct PhotonMap {
    tree: KdTree<Photon>,
    emitted: u64,
}

/// How to look photons up.
#[derive(Clone, Copy, Debug)]
pub struct Lookup {
    /// Photons to gather (k).
    pub k: usize,
    /// Maximum radius.
    pub r_max: f32,
    /// Fewer photons than this give 0.
    pub min_photons: usize,
    /// The kernel.
    pub kernel: Kernel,
    /// Photons of longer light paths (in segments) are ignored.
    pub max_segments: u32,
}

/// The photons an estimate found, reused between lookups to avoid allocating.
#[derive(Debug, Default)]
pub struct Neighbours {
    /// (squared distance, heap index), a max-heap on distance.
    pub found: Vec<(f32, u32)>,
}

impl PhotonMap {
    /// Balances traced photons into a map.
    #[must_use]
    pub fn new(traced: TracedMap) -> PhotonMap {
        PhotonMap { tree: KdTree::build(traced.photons), emitted: traced.emitted }
    }

    /// Stored photons.
    #[must_use]
    pub fn len(&self) -> usize {
        self.tree.len()
    }

    /// True when the map holds no photon.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.tree.is_empty()
    }

    /// Photons emitted to fill the map (N).
    #[must_use]
    pub fn emitted(&self) -> u64 {
        self.emitted
    }

    /// The kd-tree.
    #[must_use]
    pub fn tree(&self) -> &KdTree<Photon> {
        &self.tree
    }

    /// Finds the photons for an estimate at `x` (Jensen's `locate_photons`) on a surface with normal `n` (on the side the
    /// query looks from) into `nb.found`; returns the squared radius r² and `skip`, the number
    /// of leading entries to leave out of the sum (1 when the k-th photon, at the heap's root,
    /// set the radius), or `None` below `min_photons`.
    pub fn locate(&self, x: Vec3, n: Vec3, q: &Lookup, nb: &mut Neighbours) -> Option<(f32, usize)> {
        let accept = |p: &Photon| p.counts_at(n, q.max_segments);
        let r2_max = q.r_max * q.r_max;
        let r2 = self.tree.knn(x, q.k, r2_max, accept, &mut nb.found);
        if nb.found.len() < q.min_photons.max(1) {
            return None;
        }
        // k found: the k-th (the heap's root) set the radius and is left out.
        let skip = usize::from(nb.found.len() == q.k && q.k > 1);
        Some((if skip == 1 { r2 } else { r2_max }, skip))
    }

    /// L(x, ω_o) by the estimate of the module docs; `f(ω_p)` is f_r(x, ω_o, ω_p) for a world
    /// direction ω_p.
    pub fn radiance(&self, x: Vec3, n: Vec3, q: &Lookup, nb: &mut Neighbours, f: impl Fn(Vec3) -> Rgb) -> Rgb {
        let Some((r2, skip)) = self.locate(x, n, q, nb) else { return Rgb::ZERO };
        let mut sum = Rgb::ZERO;
        let inv_r = 1.0 / r2.sqrt();
        for &(d2, i) in &nb.found[skip..] {
            let p = self.tree.point(i);
            let w = if q.kernel == Kernel::Box { 1.0 } else { q.kernel.weight(d2.sqrt() * inv_r) };
            sum += f(p.wi()) * p.flux() * w;
        }
        // 1/(N π r² C) Σ w f Φ.
        sum * (1.0 / (self.emitted as f32 * PI * r2 * q.kernel.normalisation()))
    }

    /// Irradiance E(x) = 1/(N π r² C) Σ w Φ_p (the estimate with f_r = 1).
    pub fn irradiance(&self, x: Vec3, n: Vec3, q: &Lookup, nb: &mut Neighbours) -> Rgb {
        self.radiance(x, n, q, nb, |_| Rgb::ONE)
    }

    /// E_s(x) for s = 1, …, `longest`: the irradiance from the photons of at most s segments,
    /// all from one search for the k nearest photons of any length (`q.max_segments` is not
    /// used): E_s = 1/(N π r² C) Σ_{segments ≤ s} w Φ_p with r set by all of them, 0 where
    /// fewer than `min_photons` of the found photons are that short.
    pub fn irradiance_by_segments(&self, x: Vec3, n: Vec3, q: &Lookup, longest: u32, nb: &mut Neighbours) -> Vec<Rgb> {
        let q = Lookup { max_segments: u32::MAX, ..*q };
        let mut out = vec![Rgb::ZERO; longest as usize];
        let Some((r2, skip)) = self.locate(x, n, &q, nb) else { return out };
        let mut count = vec![0usize; longest as usize];
        let inv_r = 1.0 / r2.sqrt();
        for &(d2, i) in &nb.found[skip..] {
            let p = self.tree.point(i);
            let s = (usize::from(p.segments).max(1) - 1).min(out.len());
            if s < out.len() {
                let w = if q.kernel == Kernel::Box { 1.0 } else { q.kernel.weight(d2.sqrt() * inv_r) };
                out[s] += p.flux() * w;
                count[s] += 1;
            }
        }
        // Σ over segments ≤ s, then 1/(N π r² C).
        let norm = 1.0 / (self.emitted as f32 * PI * r2 * q.kernel.normalisation());
        let (mut sum, mut found) = (Rgb::ZERO, 0);
        for (e, c) in out.iter_mut().zip(count) {
            sum += *e;
            found += c;
            *e = if found + skip < q.min_photons.max(1) { Rgb::ZERO } else { sum * norm };
        }
        out
    }
}
