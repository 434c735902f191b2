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
    /// The sorted (bucket, index) keys the grid was built from, kept for the next build.
    keys: Vec<u64>,
    items: Vec<T>,
}

/// Buckets whose starts one work item finds.
const STARTS_RUN: usize = 1 << 14;

/// The cell of coordinate `x` along one axis (saturating far from the origin).
#[inline]
fn cell_of(x: f32, inv_cell: f32) -> i32 {
    (x * inv_cell).floor() as i32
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
        HashGrid { inv_cell: 1.0, mask: 0, starts: vec![0, 0], keys: Vec::new(), items: Vec::new() }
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
    /// a non-finite coordinate are left out. Built in parallel: the points' (bucket, index)
    /// keys are sorted, which gives each bucket its points in input order whatever the thread
    /// count.
    ///
    /// # Panics
    /// With 2³² points or more, or a cell that is not positive and finite.
    pub fn rebuild(&mut self, points: &[T], cell: f32)
    where
        T: Copy + Send + Sync,
    {
        assert!(cell > 0.0 && cell.is_finite(), "a grid cell must have a positive size, not {cell}");
        assert!(u32::try_from(points.len()).is_ok(), "too many points for a hashed grid: {}", points.len());
        let finite = |p: &T| p.pos().iter().all(|x| x.is_finite());
        self.inv_cell = 1.0 / cell;
        let inv_cell = self.inv_cell;
        let kept = points.par_iter().filter(|p| finite(p)).count();
        let buckets = kept.max(1).next_power_of_two();
        self.mask = (buckets - 1) as u32;
        let mask = self.mask;
        // (bucket << 32 | index) of each finite point, sorted: bucket after bucket, each in
        // input order; a point left out sorts last as u64::MAX (no index reaches 2³² − 1).
        self.keys.clear();
        self.keys.par_extend(points.par_iter().enumerate().map(|(i, p)| {
            if finite(p) {
                u64::from(hash(p.pos().map(|x| cell_of(x, inv_cell))) & mask) << 32 | i as u64
            } else {
                u64::MAX
            }
        }));
        self.keys.par_sort_unstable();
        self.keys.truncate(kept);
        // Bucket b starts after the points of the buckets before it: at the first key of a
        // bucket ≥ b, found by bisection for each run of buckets and then by walking on.
        self.starts.clear();
        self.starts.resize(buckets + 1, 0);
        let keys = &self.keys;
        self.starts.par_chunks_mut(STARTS_RUN).enumerate().for_each(|(run, starts)| {
            let first = (run * STARTS_RUN) as u64;
            let mut i = keys.partition_point(|&k| k >> 32 < first);
            for (b, start) in (first..).zip(starts) {
                while i < keys.len() && keys[i] >> 32 < b {
                    i += 1;
                }
                *start = i as u32;
            }
        });
        self.items.clear();
        self.items.par_extend(self.keys.par_iter().map(|&k| points[(k & 0xffff_ffff) as usize]));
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
