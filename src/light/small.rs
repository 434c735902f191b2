//! A scene's only light as rows of SIMD lanes, for the kernels that sample it 16 paths or
//! photons at a time (the path tracer's Lambertian bounces, photon emission).

use crate::math::{Rgb, Vec3};
use crate::simd::W;

/// A scene's only light when it is an emitting mesh of at most 16 triangles: its triangles
/// as rows of 16 lanes, so that the kernels draw the light sample's random numbers and pick
/// its triangle themselves (`Scene::pick_light` or the photons' light distribution, then
/// `Shape::emitter_triangle`, with the PCG32 generators advanced in the lanes).
pub(crate) struct SmallLight {
    /// The triangles' CDF, padded with +∞ (never below u).
    pub(crate) cdf: [f32; W],
    /// Triangles.
    pub(crate) n: usize,
    /// Row 3v + a: coordinate a of vertex v (v = 3: the unit normal), per triangle.
    pub(crate) v: [[f32; W]; 12],
    /// Row 3v + a: coordinate a of vertex normal v, per triangle (where `smooth`).
    pub(crate) normals: [[f32; W]; 9],
    pub(crate) smooth: bool,
    pub(crate) sign: f32,
    pub(crate) pdf: f32,
    pub(crate) radiance: Rgb,
}

impl SmallLight {
    /// The light of `scene`, if it is the only one and a small emitting mesh.
    #[must_use]
    pub(crate) fn of(scene: &crate::scene::Scene) -> Option<SmallLight> {
        let [crate::light::Light::Area(super::Area { shape, radiance })] = scene.lights.as_slice() else { return None };
        let (cdf, tris) = scene.shapes[*shape as usize].emitter_triangles()?;
        if tris.len() > W || cdf.len() != tris.len() {
            return None;
        }
        let mut light = SmallLight {
            cdf: [f32::INFINITY; W],
            n: tris.len(),
            v: [[0.0; W]; 12],
            normals: [[0.0; W]; 9],
            smooth: tris[0].normals.is_some(),
            sign: tris[0].sign,
            pdf: tris[0].pdf,
            radiance: *radiance,
        };
        light.cdf[..cdf.len()].copy_from_slice(&cdf);
        for (k, t) in tris.iter().enumerate() {
            for (v, p) in t.v.iter().enumerate() {
                (light.v[3 * v][k], light.v[3 * v + 1][k], light.v[3 * v + 2][k]) = (p.x, p.y, p.z);
            }
            for (v, n) in t.normals.unwrap_or([Vec3::ZERO; 3]).iter().enumerate() {
                (light.normals[3 * v][k], light.normals[3 * v + 1][k], light.normals[3 * v + 2][k]) = (n.x, n.y, n.z);
            }
        }
        Some(light)
    }
}
