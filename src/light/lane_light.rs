//! A scene's only light as the SIMD kernels sample it, 16 paths or photons at a time (the path
//! tracer's Lambertian bounces, photon emission).

use crate::lane::V3;
use crate::math::{Rgb, Vec3};
use crate::simd::vector::picked;
use crate::simd::{W, Wide};

/// A scene's only light when it is an emitting triangle mesh, with its triangles in
/// structure-of-arrays form, so that the kernels draw the light sample's random numbers and
/// pick its triangle themselves (`Scene::pick_light` or the photons' light distribution, then
/// `Shape::emitter_triangle`, with the PCG32 generators advanced in the lanes) and gather
/// the triangle's vertices.
pub(crate) struct LaneLight {
    /// The triangles' CDF (`Distribution1D::cdf`).
    pub(crate) cdf: Vec<f32>,
    /// Triangles.
    pub(crate) n: usize,
    /// Row 3v + a, column k: coordinate a of vertex v of triangle k (v = 3: its unit normal);
    /// each row padded with zeros to at least `W` columns.
    pub(crate) v: [Vec<f32>; 12],
    /// Row 3v + a, column k: coordinate a of vertex normal v of triangle k (where `smooth`),
    /// padded as `v`.
    pub(crate) normals: [Vec<f32>; 9],
    pub(crate) smooth: bool,
    pub(crate) sign: f32,
    pub(crate) pdf: f32,
    pub(crate) radiance: Rgb,
}

impl LaneLight {
    /// The light of `scene`, if it is the only one and an emitting mesh of fewer than 2²⁴
    /// triangles (the kernels' triangle indices are exact in `f32`).
    #[must_use]
    pub(crate) fn of(scene: &crate::scene::Scene) -> Option<LaneLight> {
        let [crate::light::Light::Area(super::Area { shape, radiance })] = scene.lights.as_slice() else { return None };
        let (cdf, tris) = scene.shapes[*shape as usize].emitter_triangles()?;
        if tris.is_empty() || tris.len() >= 1 << 24 || cdf.len() != tris.len() {
            return None;
        }
        let pad = W.saturating_sub(tris.len());
        let column = |f: &dyn Fn(&crate::geometry::EmitterTriangle) -> f32| {
            tris.iter().map(f).chain(std::iter::repeat_n(0.0, pad)).collect::<Vec<f32>>()
        };
        let v = std::array::from_fn(|r| column(&|t| t.v[r / 3][r % 3]));
        let normals = std::array::from_fn(|r| column(&|t| t.normals.unwrap_or([Vec3::ZERO; 3])[r / 3][r % 3]));
        Some(LaneLight {
            cdf,
            n: tris.len(),
            v,
            normals,
            smooth: tris[0].normals.is_some(),
            sign: tris[0].sign,
            pdf: tris[0].pdf,
            radiance: *radiance,
        })
    }

    /// The triangles `index` of the lanes (`Shape::emitter_triangle`): their vertices and unit
    /// normals (as `EmitterTriangle::v`), and their vertex normals (zeros where not `smooth`).
    #[inline(always)]
    pub(crate) fn triangles<F: Wide>(&self, index: F::Int) -> ([V3<F>; 4], [V3<F>; 3]) {
        let (v, normals, n) = (&self.v, &self.normals, self.n);
        (
            [
                picked(&v[0..3], n, index),
                picked(&v[3..6], n, index),
                picked(&v[6..9], n, index),
                picked(&v[9..12], n, index),
            ],
            [picked(&normals[0..3], n, index), picked(&normals[3..6], n, index), picked(&normals[6..9], n, index)],
        )
    }
}
