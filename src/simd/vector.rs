//! What the kernels do with [`V3`]s of [`Wide`] floats beyond the lane math: loads and stores
//! of [`Soa3`] rows, gathers of triangles, table lookups, and the bin of a small CDF.

use super::{Soa3, W, Wide, WideMask};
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

/// Lane k: the vector of column `index[k]` of the three `rows` (x, y, z).
#[inline(always)]
pub(crate) fn picked<F: Wide>(rows: &[[f32; W]], index: F::Int) -> V3<F> {
    V3 {
        x: F::permute(F::load(&rows[0]), index),
        y: F::permute(F::load(&rows[1]), index),
        z: F::permute(F::load(&rows[2]), index),
    }
}

/// `Distribution1D::sample` on the CDF `cdf` (at most 16 bins): the number of entries ≤ u,
/// at most the last bin.
#[inline(always)]
pub(crate) fn bin<F: Wide>(cdf: &[f32], u: F) -> F::Int {
    let mut index = F::Int::splat(0);
    for &c in cdf {
        index = F::Int::select(F::splat(c).le(u), index + F::Int::splat(1), index);
    }
    index.min(F::Int::splat(cdf.len() as i32 - 1))
}

/// The flags of the first `n` lanes.
#[inline(always)]
pub(crate) fn first<M: WideMask>(n: usize) -> M {
    M::from_bits(if n >= W { u16::MAX } else { (1u16 << n) - 1 })
}
