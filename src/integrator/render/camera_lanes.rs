//! [`super::super::camera_sample`] for 16 pixels at once: the jitter, the ray and the sampler in SIMD
//! lanes with the scalar code's operations, so that every lane is bitwise `camera_sample`.
//! Written once for the 16-lane types of [`crate::simd`] and compiled per backend (see
//! `render.rs`); every function is `#[inline(always)]` and has no closures around SIMD
//! operations, so that all of it is compiled into its backend's `#[target_feature]` entry.

use super::super::{RenderOptions, Tile};
use super::simd::vector::{mix64, sampler_new};
use super::simd::{F, I, U64};
use crate::camera::Camera;
use crate::geometry::Ray;
use crate::math::{Vec2, Vec3};
use crate::sampler::{JITTER_KEY, Sampler, sobol};
use crate::scene::Scene;

/// The camera samples of the 16 pixels `xy`, pushed onto the three vectors: bitwise
/// `camera_sample` of each, for a scene with the `ldsampler` positions.
#[inline(always)]
pub(super) fn camera_samples(
    scene: &Scene,
    opts: &RenderOptions,
    tile: &Tile,
    xy: &[(u32, u32)],
    (rays, pos, samplers): (&mut Vec<Ray>, &mut Vec<Vec2>, &mut Vec<Sampler>),
) {
    assert_eq!(xy.len(), 16, "16 pixels");
    let (mut x, mut y) = ([0u32; 16], [0u32; 16]);
    for (k, &(px, py)) in xy.iter().enumerate() {
        (x[k], y[k]) = (px, py);
    }
    let (xi, yi) = (I::load(&x), I::load(&y));
    // The pixel index y·width + x.
    let pixel = U64::from_u32(yi).mul(U64::splat(u64::from(scene.film.width))).add(U64::from_u32(xi));
    // pixel_jitter: the pass's Sobol point XOR the pixel's key.
    let (sx, sy) = sobol(tile.sample);
    let key = mix64(U64::splat(opts.seed).xor(mix64(pixel.xor(U64::splat(JITTER_KEY)))));
    let px = xi.to_f32() + to_unit(key.low32(), sx);
    let py = yi.to_f32() + to_unit(key.shr(32).low32(), sy);
    let (o, d, tmax) = camera_rays(&scene.camera, px, py);
    let (state, inc) = sampler_new(opts.seed, pixel, U64::splat(u64::from(tile.sample)));
    let (o, d, tmax, px, py) = (
        [o[0].array(), o[1].array(), o[2].array()],
        [d[0].array(), d[1].array(), d[2].array()],
        tmax.array(),
        px.array(),
        py.array(),
    );
    let (mut states, mut incs) = ([0u64; 16], [0u64; 16]);
    state.store(&mut states);
    inc.store(&mut incs);
    for k in 0..16 {
        rays.push(Ray {
            o: Vec3::new(o[0][k], o[1][k], o[2][k]),
            d: Vec3::new(d[0][k], d[1][k], d[2][k]),
            tmax: tmax[k],
        });
        pos.push(Vec2::new(px[k], py[k]));
        samplers.push(Sampler::from_raw((states[k], incs[k])));
    }
}

/// `to_unit(b ^ s)`: the top 24 bits of b XOR s, in [0, 1).
#[inline(always)]
fn to_unit(b: I, s: u32) -> F {
    b.xor(I::splat(s as i32)).shr::<8>().to_f32() * F::splat(1.0 / 16_777_216.0)
}

/// [`Camera::ray`] at 16 film positions (x, y per lane), each lane bitwise the scalar ray:
/// its origin, direction and tmax.
#[inline(always)]
fn camera_rays(camera: &Camera, x: F, y: F) -> ([F; 3], [F; 3], F) {
    let (k, one) = (F::splat, F::splat(1.0));
    // local = ((1 − 2 ndc) tan_half, 1), normalised: its z is 1/|local|.
    let lx = (one - k(2.0) * (x * k(camera.inv_size.x))) * k(camera.tan_half.x);
    let ly = (one - k(2.0) * (y * k(camera.inv_size.y))) * k(camera.tan_half.y);
    let r = one / (lx * lx + ly * ly + one).sqrt();
    let (dx, dy, dz) = (lx * r, ly * r, r);
    // to_world.transform_vector3: x_axis dx + y_axis dy + z_axis dz, then normalised.
    let m = &camera.to_world;
    let w = [
        k(m.x_axis[0]) * dx + k(m.y_axis[0]) * dy + k(m.z_axis[0]) * dz,
        k(m.x_axis[1]) * dx + k(m.y_axis[1]) * dy + k(m.z_axis[1]) * dz,
        k(m.x_axis[2]) * dx + k(m.y_axis[2]) * dy + k(m.z_axis[2]) * dz,
    ];
    let rw = one / (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
    let d = [w[0] * rw, w[1] * rw, w[2] * rw];
    // Clip distances along the optical axis, as `ray`.
    let inv_z = one / dz;
    let (near_t, far_t) = (k(camera.near) * inv_z, k(camera.far) * inv_z);
    let o =
        [k(camera.origin.x) + d[0] * near_t, k(camera.origin.y) + d[1] * near_t, k(camera.origin.z) + d[2] * near_t];
    (o, d, far_t - near_t)
}
