//! Three-component vectors of 16 lanes and the scalar geometry functions on them, for the
//! kernels of the path tracer and of photon tracing. This file is compiled inside each
//! backend (`avx2.rs`, `avx512.rs`); every function is `#[inline(always)]` and is the
//! arithmetic of the scalar function named in its comment in the same order, so that each
//! lane's result is bitwise that function's.

use super::super::{V3, W};
use super::{F, I, M, U64, select};
use crate::geometry::{BLOCK_FLOATS, RAY_EPSILON};
use crate::math::warp::{COS_QUARTER, SIN_QUARTER};
use crate::math::{INV_PI, PI};
use crate::sampler::PCG_MULT;

/// 16 vectors or colours.
#[derive(Clone, Copy)]
pub struct V {
    pub x: F,
    pub y: F,
    pub z: F,
}

impl V {
    #[inline(always)]
    pub fn load(v: &V3) -> V {
        V { x: F::load(&v.x), y: F::load(&v.y), z: F::load(&v.z) }
    }
    #[inline(always)]
    pub fn store(self, v: &mut V3) {
        self.x.store(&mut v.x);
        self.y.store(&mut v.y);
        self.z.store(&mut v.z);
    }
    #[inline(always)]
    pub fn zero() -> V {
        V { x: F::splat(0.0), y: F::splat(0.0), z: F::splat(0.0) }
    }
    #[inline(always)]
    pub fn dot(self, o: V) -> F {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    #[inline(always)]
    pub fn scale(self, s: F) -> V {
        V { x: self.x * s, y: self.y * s, z: self.z * s }
    }
    #[inline(always)]
    pub fn mul(self, o: V) -> V {
        V { x: self.x * o.x, y: self.y * o.y, z: self.z * o.z }
    }
    #[inline(always)]
    pub fn add(self, o: V) -> V {
        V { x: self.x + o.x, y: self.y + o.y, z: self.z + o.z }
    }
    #[inline(always)]
    pub fn sub(self, o: V) -> V {
        V { x: self.x - o.x, y: self.y - o.y, z: self.z - o.z }
    }
    #[inline(always)]
    pub fn neg(self) -> V {
        V { x: -self.x, y: -self.y, z: -self.z }
    }
    #[inline(always)]
    pub fn select(m: M, a: V, b: V) -> V {
        V { x: select(m, a.x, b.x), y: select(m, a.y, b.y), z: select(m, a.z, b.z) }
    }
    /// `Rgb::is_black`.
    #[inline(always)]
    pub fn is_black(self) -> M {
        let zero = F::splat(0.0);
        self.x.eq(zero) & self.y.eq(zero) & self.z.eq(zero)
    }
    /// `Rgb::max_component` (`f32::max`: NaN loses).
    #[inline(always)]
    pub fn max_component(self) -> F {
        self.x.max_num(self.y).max_num(self.z)
    }
    /// The barycentric combination (1 − b1 − b2) a + b1 b + b2 c, as `Accel::interaction`.
    #[inline(always)]
    pub fn barycentric([a, b, c]: [V; 3], b1: F, b2: F) -> V {
        a.scale(F::splat(1.0) - b1 - b2).add(b.scale(b1)).add(c.scale(b2))
    }
}

/// `Frame::to_local`.
#[inline(always)]
pub fn to_local(v: V, frame: &[V; 3]) -> V {
    V { x: v.dot(frame[0]), y: v.dot(frame[1]), z: v.dot(frame[2]) }
}

/// `Frame::to_world`.
#[inline(always)]
pub fn to_world(v: V, frame: &[V; 3]) -> V {
    frame[0].scale(v.x).add(frame[1].scale(v.y)).add(frame[2].scale(v.z))
}

/// `offset_origin`.
#[inline(always)]
pub fn offset_origin(p: V, n: V, d: V) -> V {
    let (x, y, z) = (p.x.abs(), p.y.abs(), p.z.abs());
    let xy = select(x.gt(y), x, y);
    let scale = F::splat(RAY_EPSILON) * (F::splat(1.0) + select(xy.gt(z), xy, z));
    let offset = n.scale(scale);
    V::select(n.dot(d).ge(F::splat(0.0)), p.add(offset), p.sub(offset))
}

/// `Vec3::normalize_or`: v/|v|, or `fallback` where 1/|v| is not a positive number.
#[inline(always)]
pub fn normalize_or(v: V, fallback: V) -> V {
    let rcp = F::splat(1.0) / v.dot(v).sqrt();
    V::select(rcp.is_finite() & rcp.gt(F::splat(0.0)), v.scale(rcp), fallback)
}

/// `Frame::from_normal` (Duff et al. 2017).
#[inline(always)]
pub fn frame_from_normal(n: V) -> [V; 3] {
    let sign = F::splat(1.0).copysign(n.z);
    let a = F::splat(-1.0) / (sign + n.z);
    let b = n.x * n.y * a;
    let s = V { x: F::splat(1.0) + sign * n.x * n.x * a, y: sign * b, z: -sign * n.x };
    let t = V { x: b, y: sign + n.y * n.y * a, z: -n.y };
    [s, t, n]
}

/// `warp::square_to_cosine_hemisphere` (the concentric map in polar form and Malley's
/// method) of the points (u0, u1).
#[inline(always)]
pub fn square_to_cosine_hemisphere(u0: F, u1: F) -> V {
    let (zero, one, two) = (F::splat(0.0), F::splat(1.0), F::splat(2.0));
    // concentric_polar: a = 2u − 1, the wedge |a_x| > |a_y| or the other.
    let (ax, ay) = (two * u0 - one, two * u1 - one);
    let centre = ax.eq(zero) & ay.eq(zero);
    let wedge = ax.abs().gt(ay.abs());
    let (r, other) = (select(wedge, ax, ay), select(wedge, ay, ax));
    // sin_cos_quarter(π/4 · other / r).
    let theta = F::splat(PI / 4.0) * (other / r);
    let (s1, s2, s3) = (F::splat(SIN_QUARTER[0]), F::splat(SIN_QUARTER[1]), F::splat(SIN_QUARTER[2]));
    let (c1, c2, c3) = (F::splat(COS_QUARTER[0]), F::splat(COS_QUARTER[1]), F::splat(COS_QUARTER[2]));
    let x2 = theta * theta;
    let sin = theta + theta * x2 * (s1 + x2 * (s2 + x2 * s3));
    let cos = one - F::splat(0.5) * x2 + x2 * x2 * (c1 + x2 * (c2 + x2 * c3));
    let r = select(centre, zero, r);
    let cos_phi = select(centre, one, select(wedge, cos, sin));
    let sin_phi = select(centre, zero, select(wedge, sin, cos));
    let z = (one - r * r).max_num(zero).sqrt();
    V { x: r * cos_phi, y: r * sin_phi, z }
}

/// `warp::cosine_hemisphere_pdf` of directions with these z.
#[inline(always)]
pub fn cosine_hemisphere_pdf(z: F) -> F {
    select(z.gt(F::splat(0.0)), z * F::splat(INV_PI), F::splat(0.0))
}

/// The vector at `floats[index + offset + stride · a]` (a = 0, 1, 2) in the `live` lanes,
/// zeros elsewhere.
///
/// # Safety
/// Those floats exist in the live lanes.
#[inline(always)]
pub unsafe fn gather_v3(floats: &[f32], offset: usize, stride: usize, index: I, live: M) -> V {
    let base = floats.as_ptr().wrapping_add(offset);
    // SAFETY: as the caller promises.
    unsafe {
        V {
            x: F::gather(base, index, live, F::splat(0.0)),
            y: F::gather(base.wrapping_add(stride), index, live, F::splat(0.0)),
            z: F::gather(base.wrapping_add(2 * stride), index, live, F::splat(0.0)),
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
pub unsafe fn gather_triangles(slot: I, (vertices, normals): (&[f32], &[f32]), live: M) -> ([V; 3], V) {
    // Slot s: block s / 4, lane s % 4.
    let packet = slot.shr::<2>() * I::splat(BLOCK_FLOATS as i32) + (slot & I::splat(3));
    let three = slot * I::splat(3);
    // SAFETY: as the caller promises; only the live lanes are read.
    unsafe {
        (
            [
                gather_v3(vertices, 0, 4, packet, live),
                gather_v3(vertices, 12, 4, packet, live),
                gather_v3(vertices, 24, 4, packet, live),
            ],
            gather_v3(normals, 0, 1, three, live),
        )
    }
}

/// Lane k: the vector of column `index[k]` of the three `rows` (x, y, z).
#[inline(always)]
pub fn picked(rows: &[[f32; W]], index: I) -> V {
    V {
        x: F::permute(F::load(&rows[0]), index),
        y: F::permute(F::load(&rows[1]), index),
        z: F::permute(F::load(&rows[2]), index),
    }
}

/// `Distribution1D::sample` on the CDF `cdf` (at most 16 bins): the number of entries ≤ u,
/// at most the last bin.
#[inline(always)]
pub fn bin(cdf: &[f32], u: F) -> I {
    let mut index = I::splat(0);
    for &c in cdf {
        index = I::select(F::splat(c).le(u), index + I::splat(1), index);
    }
    index.min(I::splat(cdf.len() as i32 - 1))
}

/// [`crate::sampler::mix64`] of each lane.
#[inline(always)]
pub fn mix64(z: U64) -> U64 {
    let z = z.xor(z.shr(30)).mul(U64::splat(0xbf58_476d_1ce4_e5b9));
    let z = z.xor(z.shr(27)).mul(U64::splat(0x94d0_49bb_1331_11eb));
    z.xor(z.shr(31))
}

/// `Sampler::new(seed, stream, index)` of each lane: the generators' states and increments.
#[inline(always)]
pub fn sampler_new(seed: u64, stream: U64, index: U64) -> (U64, U64) {
    let h1 = mix64(U64::splat(seed).xor(mix64(stream.add(U64::splat(0x9e37_79b9_7f4a_7c15)))));
    let hi = mix64(index.mul(U64::splat(0xd1b5_4a32_d192_ed03)).add(U64::splat(1)));
    let h2 = mix64(h1.xor(hi));
    let inc = mix64(h2.xor(U64::splat(0x5851_f42d_4c95_7f2d))).shl(1).or(U64::splat(1));
    // From state 0, `next_u32` leaves inc; plus h2; then `next_u32` once more.
    let state = inc.add(h2);
    (state.mul(U64::splat(PCG_MULT)).add(inc), inc)
}
