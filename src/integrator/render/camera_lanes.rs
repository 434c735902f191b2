//! [`super::camera_sample`] for 16 pixels at once: the jitter, the ray ([`Camera::rays`]) and
//! the sampler ([`Sampler::seeded`]) in SIMD lanes with the scalar code's lane math, so that
//! every lane is bitwise `camera_sample`. Generic over the 16-lane floats of [`crate::simd`]
//! and compiled per backend by [`simd_entry`].

use super::{RenderOptions, Tile};
use crate::geometry::Ray;
use crate::lane::{Int, Word};
use crate::math::{Vec2, Vec3};
use crate::sampler::{JITTER_KEY, PixelSampler, Sampler, mix, sobol, unit};
use crate::scene::Scene;
use crate::simd::{Wide, WideInt, WideWord, simd_entry};

simd_entry! {
    /// The camera samples of the 16 pixels `xy` at `level` (AVX2 or AVX-512), pushed onto the
    /// three vectors: bitwise `camera_sample` of each, for a scene with the `ldsampler` or the
    /// `independent` positions.
    ///
    /// # Panics
    /// With other positions (their samples take the scalar `camera_sample`).
    ///
    /// # Safety
    /// The CPU has `level`'s features.
    pub(super) unsafe fn camera_samples_16(
        level: Level;
        scene: &Scene,
        opts: &RenderOptions,
        tile: &Tile,
        xy: &[(u32, u32)],
        out: (&mut Vec<Ray>, &mut Vec<Vec2>, &mut Vec<Sampler>),
    ) = camera_samples;
}

/// [`camera_samples_16`] on the lanes of `F`.
#[inline(always)]
fn camera_samples<F: Wide>(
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
    let (xi, yi) = (F::Int::load(&x), F::Int::load(&y));
    // The pixel index y·width + x.
    let width = F::Word::splat(u64::from(scene.film.width));
    let pixel = F::Word::from_u32(yi).mul(width).add(F::Word::from_u32(xi));
    // PixelSampler::position: the pixel's key, then the pass's Sobol point XOR the key, or the
    // first two numbers of the key's own generator.
    let seed = F::Word::splat(opts.seed);
    let sample = F::Word::splat(u64::from(tile.sample));
    let key = mix(seed.xor(mix(pixel.xor(F::Word::splat(JITTER_KEY)))));
    let (ux, uy): (F, F) = match scene.pixel_sampler {
        PixelSampler::LowDiscrepancy => {
            let (sx, sy) = sobol(tile.sample);
            (unit(key.low32().xor(F::Int::splat(sx as i32))), unit(key.shr(32).low32().xor(F::Int::splat(sy as i32))))
        }
        PixelSampler::Independent => {
            let mut jitter = Sampler::seeded(key, pixel, sample);
            let ux = jitter.next_unit();
            (ux, jitter.next_unit())
        }
        other => panic!("no lanes for the {} positions", other.name()),
    };
    let (px, py) = (xi.to_f32() + ux, yi.to_f32() + uy);
    let (o, d, tmax) = scene.camera.rays(px, py);
    let rng = Sampler::seeded(seed, pixel, sample);
    let [o, d] = [[o.x.array(), o.y.array(), o.z.array()], [d.x.array(), d.y.array(), d.z.array()]];
    let (tmax, px, py) = (tmax.array(), px.array(), py.array());
    let (mut states, mut incs) = ([0u64; 16], [0u64; 16]);
    let (state, inc) = rng.lanes();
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
