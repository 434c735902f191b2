//! What the kernels do with [`V3`]s of [`Wide`] floats beyond the lane math: loads and stores
//! of [`Soa3`] rows, gathers of triangles, table lookups, the bin of a CDF, and per-lane
//! choices between generator states.

use super::{Soa3, W, Wide, WideMask, WideWord};
use crate::geometry::BLOCK_FLOATS;
use crate::lane::{Int, V3};

impl<F: Wide> V3<F> {
    /// The 16 vectors of `v`.
    #[inline(always)]
    pub(crate) fn load(v: &Soa3) -> V3<F> {
        V3 { x: F::load(&v.x), y: F::load(&v.y), z: F::load(&v.z) }
    }
    /// Stores the 16 vectors into `v`.
    #[inline(always)]
    pub(crate) fn store(self, v: &mut Soa3) {
        self.x.store(&mut v.x);
        self.y.store(&mut v.y);
        self.z.store(&mut v.z);
    }
}

/// The vector at `floats[index + offset + stride · a]` (a = 0, 1, 2) in the `live` lanes,
/// zeros elsewhere.
///
/// # Safety
/// Those floats exist in the live lanes.
#[inline(always)]
pub(crate) unsafe fn gather_v3<F: Wide>(
    floats: &[f32],
    offset: usize,
    stride: usize,
    index: F::Int,
    live: F::Mask,
) -> V3<F> {
    let base = floats.as_ptr().wrapping_add(offset);
    let zero = F::splat(0.0);
    // SAFETY: as the caller promises.
    unsafe {
        V3 {
            x: F::gather(base, index, live, zero),
            y: F::gather(base.wrapping_add(stride), index, live, zero),
            z: F::gather(base.wrapping_add(2 * stride), index, live, zero),
        }
    }
}

/// The triangles' vertices and geometric normals at the leaf slots `slot` of the `live` lanes,
/// gathered from `Accel::triangle_floats` (other lanes get zeros).
///
/// # Safety
/// The live lanes' slots index `vertices` and `normals` (`Accel::triangle_floats`), whose
/// lengths are at most `i32::MAX`.
#[inline(always)]
pub(crate) unsafe fn gather_triangles<F: Wide>(
    slot: F::Int,
    (vertices, normals): (&[f32], &[f32]),
    live: F::Mask,
) -> ([V3<F>; 3], V3<F>) {
    // Slot s: block s / 4, lane s % 4.
    let block = slot.shr::<2>() * F::Int::splat(BLOCK_FLOATS as i32) + (slot & F::Int::splat(3));
    let three = slot * F::Int::splat(3);
    // SAFETY: as the caller promises; only the live lanes are read.
    unsafe {
        (
            [
                gather_v3(vertices, 0, 4, block, live),
                gather_v3(vertices, 12, 4, block, live),
                gather_v3(vertices, 24, 4, block, live),
            ],
            gather_v3(normals, 0, 1, three, live),
        )
    }
}

/// Lane k: the vector of column `index[k]` of the three `rows` (x, y, z), each of n columns
/// and padded to at least `W`; indices outside [0, n) are clamped to it. Up to `W` columns
/// are looked up in registers, more are gathered.
#[inline(always)]
pub(crate) fn picked<F: Wide>(rows: &[Vec<f32>], n: usize, index: F::Int) -> V3<F> {
    assert!(rows.len() == 3 && rows.iter().all(|r| r.len() >= n.max(W)) && (1..=i32::MAX as usize).contains(&n));
    let index = index.max(F::Int::splat(0)).min(F::Int::splat(n as i32 - 1));
    if n <= W {
        let (x, y, z) = (table::<F>(&rows[0]), table::<F>(&rows[1]), table::<F>(&rows[2]));
        return V3 { x: F::permute(x, index), y: F::permute(y, index), z: F::permute(z, index) };
    }
    let (all, zero) = (first(W), F::splat(0.0));
    // SAFETY: every lane's index lies in [0, n), within each row.
    unsafe {
        V3 {
            x: F::gather(rows[0].as_ptr(), index, all, zero),
            y: F::gather(rows[1].as_ptr(), index, all, zero),
            z: F::gather(rows[2].as_ptr(), index, all, zero),
        }
    }
}

/// The first `W` floats of `row`.
#[inline(always)]
fn table<F: Wide>(row: &[f32]) -> F {
    F::load(row[..W].try_into().expect("W floats"))
}

/// `Distribution1D::sample` on the CDF `cdf` (fewer than 2²⁴ bins): the number of entries
/// ≤ u, at most the last bin; up to `W` entries counted in registers, more by a binary search
/// over the bits of the count.
#[inline(always)]
pub(crate) fn bin<F: Wide>(cdf: &[f32], u: F) -> F::Int {
    let n = cdf.len();
    assert!((1..1 << 24).contains(&n), "a CDF of 1 to 2^24 - 1 bins");
    if n <= W {
        let mut count = F::Int::splat(0);
        for &c in cdf {
            count = F::Int::select(F::splat(c).le(u), count + F::Int::splat(1), count);
        }
        return count.min(F::Int::splat(n as i32 - 1));
    }
    let (all, zero) = (first(W), F::splat(0.0));
    // count: entries known to be ≤ u (the CDF does not decrease); each step adds `step` where
    // entry count + step − 1 exists and is ≤ u.
    let mut count = F::Int::splat(0);
    let mut step: i32 = 1 << n.ilog2();
    while step > 0 {
        let probe = count + F::Int::splat(step);
        let exists = probe.to_f32().le(F::splat(n as f32));
        let at = (probe - F::Int::splat(1)).min(F::Int::splat(n as i32 - 1));
        // SAFETY: every lane's index lies in [0, n).
        let c = unsafe { F::gather(cdf.as_ptr(), at, all, zero) };
        count = F::Int::select(exists & c.le(u), probe, count);
        step >>= 1;
    }
    count.min(F::Int::splat(n as i32 - 1))
}

/// The generator states of `a` in the lanes of the bits of `take_a`, of `b` elsewhere, into
/// `out` (64-bit lanes have no flags of their own).
#[inline(always)]
pub(crate) fn choose_states<F: Wide>(take_a: u16, a: F::Word, b: F::Word, out: &mut [u64; W]) {
    let (mut sa, mut sb) = ([0u64; W], [0u64; W]);
    a.store(&mut sa);
    b.store(&mut sb);
    for (k, state) in out.iter_mut().enumerate() {
        *state = if take_a >> k & 1 != 0 { sa[k] } else { sb[k] };
    }
}

/// The flags of the first `n` lanes.
#[inline(always)]
pub(crate) fn first<M: WideMask>(n: usize) -> M {
    M::from_bits(if n >= W { u16::MAX } else { (1u16 << n) - 1 })
}
