//! A hashed uniform grid over points, for queries of every point within a fixed radius (spatial
//! hashing, Teschner et al. 2003, as in pbrt-v4's SPPM and SmallVCM). Cells are cubes of side
//! `cell`; cell (i, j, k) goes to bucket hash(i, j, k) mod 2^m, with 2^m ≥ the number of
//! points, and the points are stored bucket after bucket in one array, each bucket in the
//! order the points came in (a counting sort), so the grid, and the order in which a query
//! visits points, depend only on its input. A query visits the buckets of the cells its sphere
//! overlaps (at most 8 when the radius is at most half a cell), each bucket once even where two
//! of its cells share one.

use super::KdPoint;
use crate::math::Vec3;
use rayon::prelude::*;

/// Points in a hashed grid.
#[derive(Clone, Debug)]
pub struct HashGrid<T> {
    /// 1 / the cell's side.
    inv_cell: f32,
    /// 2^m − 1.
    mask: u32,
    /// Bucket b holds `items[starts[b]..starts[b + 1]]`.
    starts: Vec<u32>,
    /// Each input point's bucket (`LEFT_OUT` for points with a non-finite coordinate), kept
    /// for the next build.
    bucket: Vec<u32>,
    items: Vec<T>,
}

/// The bucket of a point that the grid leaves out (no mask of at most 2³¹ buckets gives it).
const LEFT_OUT: u32 = u32::MAX;

/// The cell of coordinate `x` along one axis, ⌊x / cell⌋ (saturating far from the origin; 0
/// for NaN): truncated towards zero, then one less where that rounded up.
#[inline]
fn cell_of(x: f32, inv_cell: f32) -> i32 {
    let t = x * inv_cell;
    let i = t as i32;
    if i as f32 > t { i.saturating_sub(1) } else { i }
}

/// Teschner et al.'s hash of a cell, with their three primes.
#[inline]
fn hash([i, j, k]: [i32; 3]) -> u32 {
    (i as u32).wrapping_mul(73_856_093) ^ (j as u32).wrapping_mul(19_349_663) ^ (k as u32).wrapping_mul(83_492_791)
}

/// Calls `each(point, d²)` for the points of `items` closer to `x` than √`r2`.
#[inline(always)]
fn scan<T: KdPoint>(items: &[T], x: [f32; 3], r2: f32, each: &mut impl FnMut(&T, f32)) {
    for p in items {
        let q = p.pos();
        let d2 = (q[0] - x[0]).powi(2) + (q[1] - x[1]).powi(2) + (q[2] - x[2]).powi(2);
        if d2 < r2 {
            each(p, d2);
        }
    }
}

impl<T> Default for HashGrid<T> {
    fn default() -> HashGrid<T> {
        HashGrid { inv_cell: 1.0, mask: 0, starts: vec![0, 0], bucket: Vec::new(), items: Vec::new() }
    }
}

impl<T: KdPoint> HashGrid<T> {
    /// A grid of cubes of side `cell` (> 0) over `points`; see [`HashGrid::rebuild`].
    ///
    /// # Panics
    /// With 2³² points or more, or a cell that is not positive and finite.
    #[must_use]
    pub fn build(points: &[T], cell: f32) -> HashGrid<T>
    where
        T: Copy + Send + Sync,
    {
        let mut grid = HashGrid::default();
        grid.rebuild(points, cell);
        grid
    }

    /// Makes this the grid of cubes of side `cell` (> 0) over `points`, in the memory of the
    /// grid it was, so that a grid rebuilt over as many points allocates nothing; points with
    /// a non-finite coordinate are left out. The points' buckets are hashed in parallel, then
    /// a counting sort gives each bucket its points in input order.
    ///
    /// # Panics
    /// With 2³² points or more, or a cell that is not positive and finite.
    pub fn rebuild(&mut self, points: &[T], cell: f32)
    where
        T: Copy + Send + Sync,
    {
        assert!(cell > 0.0 && cell.is_finite(), "a grid cell must have a positive size, not {cell}");
        assert!(u32::try_from(points.len()).is_ok(), "too many points for a hashed grid: {}", points.len());
        self.inv_cell = 1.0 / cell;
        let inv_cell = self.inv_cell;
        let finite = |p: &T| p.pos().iter().all(|x| x.is_finite());
        let kept = points.par_iter().filter(|p| finite(p)).count();
        // At most 2³¹ buckets, so that no bucket is LEFT_OUT.
        let buckets = kept.max(1).next_power_of_two().min(1 << 31);
        self.mask = (buckets - 1) as u32;
        let mask = self.mask;
        self.bucket.clear();
        self.bucket.par_extend(
            points
                .par_iter()
                .map(|p| if finite(p) { hash(p.pos().map(|x| cell_of(x, inv_cell))) & mask } else { LEFT_OUT }),
        );
        // Counting sort: starts[b] counts bucket b's points, then (exclusive prefix sums)
        // says where they begin; each point goes there in turn, which leaves starts[b] at the
        // end of bucket b, the start of b + 1.
        self.starts.clear();
        self.starts.resize(buckets + 1, 0);
        for &b in &self.bucket {
            if b != LEFT_OUT {
                self.starts[b as usize] += 1;
            }
        }
        let mut sum = 0u32;
        for start in &mut self.starts[..buckets] {
            (*start, sum) = (sum, sum + *start);
        }
        self.items.clear();
        let Some(first) = points.iter().zip(&self.bucket).find(|&(_, &b)| b != LEFT_OUT) else {
            return;
        };
        self.items.resize(kept, *first.0);
        for (p, &b) in points.iter().zip(&self.bucket) {
            if b != LEFT_OUT {
                let start = &mut self.starts[b as usize];
                self.items[*start as usize] = *p;
                *start += 1;
            }
        }
        self.starts.copy_within(0..buckets, 1);
        self.starts[0] = 0;
    }

    /// Points held.
    #[must_use]
    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// True when the grid holds no point.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// Calls `each(point, d²)` for every point closer to `x` than √`r2`, in an order that
    /// depends only on the grid and `x`.
    pub fn within(&self, x: Vec3, r2: f32, mut each: impl FnMut(&T, f32)) {
        if self.items.is_empty() || r2.is_nan() || r2 <= 0.0 {
            return;
        }
        let r = r2.sqrt();
        let x = x.to_array();
        let lo = x.map(|c| cell_of(c - r, self.inv_cell));
        let hi = x.map(|c| cell_of(c + r, self.inv_cell));
        let extent = |a: usize| i64::from(hi[a]) - i64::from(lo[a]) + 1;
        let cells = extent(0) * extent(1) * extent(2);
        if extent(0).max(extent(1)).max(extent(2)) > 64 || cells > self.items.len() as i64 {
            // A sphere over more cells than there are points: every point.
            scan(&self.items, x, r2, &mut each);
            return;
        }
        // The buckets of the cells, each once, in ascending order.
        let (mut small, mut large) = ([0u32; 64], Vec::new());
        let buckets: &mut [u32] = if cells <= 64 {
            &mut small[..cells as usize]
        } else {
            large.resize(cells as usize, 0);
            &mut large
        };
        let mut n = 0;
        for i in lo[0]..=hi[0] {
            for j in lo[1]..=hi[1] {
                for k in lo[2]..=hi[2] {
                    buckets[n] = hash([i, j, k]) & self.mask;
                    n += 1;
                }
            }
        }
        buckets.sort_unstable();
        for (m, &b) in buckets.iter().enumerate() {
            if m > 0 && buckets[m - 1] == b {
                continue;
            }
            let run = self.starts[b as usize] as usize..self.starts[b as usize + 1] as usize;
            scan(&self.items[run], x, r2, &mut each);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::cell_of;

    #[test]
    fn cell_of_is_the_floor_of_x_over_the_cell() {
        let xs = [0.0f32, -0.0, 0.5, -0.5, 1.0, -1.0, 2.999_999_8, -2.999_999_8, 1e-30, -1e-30];
        let far =
            [8_388_607.5f32, -8_388_607.5, 2.1e9, -2.1e9, 3e9, -3e9, 1e30, -1e30, f32::INFINITY, f32::NEG_INFINITY];
        for &x in xs.iter().chain(&far) {
            for inv_cell in [1.0f32, 3.0, 0.1, 1e7] {
                assert_eq!(cell_of(x, inv_cell), (x * inv_cell).floor() as i32, "x {x}, 1/cell {inv_cell}");
            }
        }
        assert_eq!(cell_of(f32::NAN, 1.0), 0);
        let mut s = crate::sampler::Sampler::new(7, 0, 0);
        for _ in 0..100_000 {
            let x = (s.next_1d() - 0.5) * 10f32.powf(s.next_1d() * 12.0 - 4.0);
            assert_eq!(cell_of(x, 7.3), (x * 7.3).floor() as i32, "x {x}");
        }
    }
}
