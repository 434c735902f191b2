//! Discrete distributions: sample an index in proportion to non-negative weights.

/// A piecewise-constant 1D distribution over `n` bins (an inverted CDF).
#[derive(Clone, Debug, Default)]
pub struct Distribution1D {
    cdf: Vec<f32>,
    weights: Vec<f32>,
    total: f32,
    /// A guide table (Chen & Asau 1974): `guide[k]` is the bin that `sample` gives at
    /// u = k / G, for G = `guide.len() − 1` a power of two, so that the search for any
    /// u ∈ [k/G, (k + 1)/G) only looks between `guide[k]` and `guide[k + 1]`.
    guide: Vec<u32>,
}

/// The most guide entries a distribution gets (fewer where it has fewer bins).
pub const MAX_GUIDE: usize = 1 << 12;

impl Distribution1D {
    /// A distribution ∝ `weights`. Returns `None` when the weights do not sum to a positive,
    /// finite value or one of them is negative or NaN.
    #[must_use]
    pub fn new(weights: Vec<f32>) -> Option<Distribution1D> {
        let mut cdf = Vec::with_capacity(weights.len());
        let mut acc = 0.0f64;
        for &w in &weights {
            if !(w >= 0.0 && w.is_finite()) {
                return None;
            }
            acc += f64::from(w);
            cdf.push(acc as f32);
        }
        let total = acc as f32;
        if !(total > 0.0 && total.is_finite()) {
            return None;
        }
        for c in &mut cdf {
            *c /= total;
        }
        let guide = guide_of(&cdf[..]);
        Some(Distribution1D { cdf, weights, total, guide })
    }

    /// Sum of the weights.
    #[must_use]
    pub fn total(&self) -> f32 {
        self.total
    }

    /// Number of bins.
    #[must_use]
    pub fn len(&self) -> usize {
        self.weights.len()
    }

    /// True when there are no bins.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.weights.is_empty()
    }

    /// The normalised CDF: entry i is the probability of bins 0..=i (the last is 1).
    #[must_use]
    pub fn cdf(&self) -> &[f32] {
        &self.cdf
    }

    /// Probability of bin `i`.
    #[must_use]
    pub fn pmf(&self, i: usize) -> f32 {
        self.weights[i] / self.total
    }

    /// Samples a bin from `u` ∈ [0,1).
    #[must_use]
    #[inline]
    pub fn sample(&self, u: f32) -> usize {
        guided_search(&self.cdf[..], &self.guide, u)
    }

    /// Samples a bin from `u` ∈ [0,1); returns the bin and `u` rescaled to [0,1) within it.
    #[must_use]
    pub fn sample_reuse(&self, u: f32) -> (usize, f32) {
        let i = self.sample(u);
        (i, rescale(&self.cdf[..], i, u))
    }
}

/// A normalised CDF (entry i the probability of bins 0..=i, the last 1), read through [`Cdf::at`]
/// so that its entries may sit in larger records.
pub trait Cdf {
    /// Number of bins.
    fn bins(&self) -> usize;
    /// Entry `i`.
    fn at(&self, i: usize) -> f32;
}

impl Cdf for [f32] {
    fn bins(&self) -> usize {
        <[f32]>::len(self)
    }

    #[inline]
    fn at(&self, i: usize) -> f32 {
        self[i]
    }
}

/// The guide table of `cdf` (Chen & Asau 1974): entry k is the bin that [`guided_search`] gives
/// at u = k / G, for G a power of two (at most [`MAX_GUIDE`]).
#[must_use]
pub fn guide_of<C: Cdf + ?Sized>(cdf: &C) -> Vec<u32> {
    // k / G is exact for a power of two G, and so is u · G, so ⌊u · G⌋ = k exactly for u in
    // [k/G, (k + 1)/G).
    let g = cdf.bins().next_power_of_two().min(MAX_GUIDE);
    (0..=g).map(|k| first_above(cdf, (0, cdf.bins()), k as f32 / g as f32) as u32).collect()
}

/// The bin of `u` ∈ [0, 1) in `cdf`, found with its `guide` ([`guide_of`]): the first whose CDF
/// exceeds u. A zero-weight bin has the CDF of the bin before it (or 0), so it is never chosen;
/// the last CDF is exactly 1.
#[must_use]
#[inline]
pub fn guided_search<C: Cdf + ?Sized>(cdf: &C, guide: &[u32], u: f32) -> usize {
    // The answer is monotone in u, so it lies between the guide's entries on either side.
    let k = guide_entry(guide, u);
    first_above(cdf, (guide[k] as usize, guide[k + 1] as usize), u).min(cdf.bins() - 1)
}

/// The entry k of `guide` (of G + 1 entries) below `u` ∈ [0, 1): ⌊u G⌋, at most G − 1.
#[must_use]
#[inline]
pub fn guide_entry(guide: &[u32], u: f32) -> usize {
    let g = guide.len() - 1;
    ((u * g as f32) as usize).min(g - 1)
}

/// The first index in `lo..hi` whose CDF entry exceeds `u` (`hi` if none), by bisection.
#[inline]
fn first_above<C: Cdf + ?Sized>(cdf: &C, (mut lo, hi): (usize, usize), u: f32) -> usize {
    let mut size = hi - lo;
    while size > 0 {
        let half = size / 2;
        if cdf.at(lo + half) <= u {
            lo += half + 1;
            size -= half + 1;
        } else {
            size = half;
        }
    }
    lo
}

/// `u` rescaled to [0, 1) within bin `i` of `cdf` (½ for a bin of zero width).
#[must_use]
#[inline]
pub fn rescale<C: Cdf + ?Sized>(cdf: &C, i: usize, u: f32) -> f32 {
    let lo = if i == 0 { 0.0 } else { cdf.at(i - 1) };
    let width = cdf.at(i) - lo;
    if width > 0.0 { ((u - lo) / width).clamp(0.0, 1.0 - f32::EPSILON) } else { 0.5 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_follow_weights() {
        let d = Distribution1D::new(vec![1.0, 0.0, 3.0]).unwrap();
        assert_eq!(d.sample_reuse(0.0).0, 0);
        assert_eq!(d.sample_reuse(0.2499).0, 0);
        assert_eq!(d.sample_reuse(0.25).0, 2);
        assert_eq!(d.sample_reuse(0.9999).0, 2);
        assert!((d.pmf(2) - 0.75).abs() < 1e-6);
        let (_, r) = d.sample_reuse(0.625);
        assert!((r - 0.5).abs() < 1e-5);
        assert!(Distribution1D::new(vec![0.0, 0.0]).is_none());
        assert!(Distribution1D::new(vec![1.0, f32::NAN]).is_none());
    }

    #[test]
    fn zero_weight_bins_are_never_chosen() {
        // Zero bins first, between, and last, beside weights 2^24 apart in size.
        let d = Distribution1D::new(vec![0.0, 1e-7, 0.0, 0.0, 1.0, 3e-8, 0.0, 2.0, 0.0]).unwrap();
        let last = 1.0 - f32::EPSILON / 2.0;
        for u in (0..=1u32 << 16).map(|k| k as f32 / 65_536.0).chain([last, 1e-8, 1e-7 / 3.0]) {
            let (i, r) = d.sample_reuse(u.min(last));
            assert!(d.pmf(i) > 0.0, "u = {u} chose the zero-weight bin {i}");
            assert!((0.0..1.0).contains(&r), "u = {u}: rescaled {r}");
        }
    }

    #[test]
    fn the_guide_table_finds_the_bins_of_a_full_search() {
        let mut s = crate::sampler::Sampler::new(11, 0, 0);
        // Sizes below, at and above the guide's cap; some weights zero, some tiny.
        for n in [1, 2, 3, 7, 64, 1000, MAX_GUIDE, 3 * MAX_GUIDE + 5] {
            let weights: Vec<f32> = (0..n)
                .map(|i| match i % 5 {
                    0 => 0.0,
                    1 => s.next_1d() * 1e-6,
                    _ => s.next_1d(),
                })
                .collect();
            let Some(d) = Distribution1D::new(weights) else { continue };
            let full = |u: f32| d.cdf.partition_point(|&c| c <= u).min(d.cdf.len() - 1);
            // Random u, every CDF value and its neighbours, and the guide's own steps.
            let mut us: Vec<f32> = (0..20_000).map(|_| s.next_1d()).collect();
            for &c in &d.cdf {
                us.extend([c, f32::from_bits(c.to_bits().saturating_sub(1)), f32::from_bits(c.to_bits() + 1)]);
            }
            let g = d.guide.len() - 1;
            us.extend((0..=g).map(|k| k as f32 / g as f32));
            for u in us.into_iter().filter(|u| (0.0..=1.0).contains(u)) {
                assert_eq!(d.sample(u), full(u), "n = {n}, u = {u}");
            }
        }
    }
}
