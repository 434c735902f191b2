//! The scene: shapes, materials, lights, the BVH over them, the camera and the film settings.
//! Built by the loader (`mitsuba`), shared read-only by the integrators.

use crate::bsdf::{Bsdf, SurfacePoint};
use crate::camera::Camera;
pub use crate::film::FilmSettings;
use crate::geometry::{Aabb, Accel, Ray, Shape, SurfaceInteraction};
use crate::light::Light;
use crate::sampler::{PixelSampler, SamplerSettings};
use std::borrow::Cow;

/// A renderable scene.
#[derive(Clone, Debug)]
pub struct Scene {
    /// Shapes; the BVH refers to them by index.
    pub shapes: Vec<Shape>,
    /// Materials, referenced by [`Shape::bsdf`].
    pub bsdfs: Vec<Bsdf>,
    /// For each of `bsdfs`, whether it varies over the surface (a texture or a perturbed
    /// frame: [`Bsdf::at`] gives `Some` at every point then, and `None` at none).
    varies: Vec<bool>,
    /// Lights; area lights refer to their shape and back.
    pub lights: Vec<Light>,
    /// The environment light (`constant`), if any, as an index into `lights`.
    pub environment: Option<u32>,
    /// Acceleration structure over all shapes.
    pub accel: Accel,
    /// The camera.
    pub camera: Camera,
    /// The film.
    pub film: FilmSettings,
    /// Samples per pixel the scene asks for.
    pub spp: u32,
    /// Sampler seed the scene asks for.
    pub seed: u64,
    /// Where samples fall in their pixels.
    pub pixel_sampler: PixelSampler,
}

impl Scene {
    /// Assembles a scene and builds its BVH.
    #[must_use]
    pub fn new(
        shapes: Vec<Shape>,
        bsdfs: Vec<Bsdf>,
        lights: Vec<Light>,
        camera: Camera,
        film: FilmSettings,
        sampler: SamplerSettings,
    ) -> Scene {
        let SamplerSettings { spp, seed, kind: pixel_sampler } = sampler;
        let accel = Accel::build(&shapes);
        let environment = lights.iter().position(Light::is_environment).map(|i| i as u32);
        let varies = bsdfs.iter().map(|b| b.at(crate::math::Vec2::ZERO).is_some()).collect();
        Scene { shapes, bsdfs, varies, lights, environment, accel, camera, film, spp, seed, pixel_sampler }
    }

    /// Bounds of all geometry.
    #[must_use]
    pub fn bounds(&self) -> Aabb {
        self.accel.bounds()
    }

    /// The closest surface along `ray`.
    #[must_use]
    pub fn intersect(&self, ray: &Ray) -> Option<SurfaceInteraction> {
        let hit = self.accel.intersect(&self.shapes, ray)?;
        Some(self.accel.interaction(&self.shapes, ray, &hit))
    }

    /// True when something blocks `ray` before `ray.tmax`.
    #[must_use]
    pub fn occluded(&self, ray: &Ray) -> bool {
        self.accel.occluded(&self.shapes, ray)
    }

    /// The BSDF at an interaction.
    #[must_use]
    pub fn bsdf(&self, si: &SurfaceInteraction) -> Cow<'_, Bsdf> {
        let i = self.shapes[si.shape as usize].bsdf as usize;
        let b = &self.bsdfs[i];
        if !self.varies[i] {
            return Cow::Borrowed(b);
        }
        // Textured parameters are looked up at the hit's texture coordinates, perturbed frames
        // built from its partial derivatives.
        let f = &si.frame;
        let p = SurfacePoint {
            uv: si.uv,
            dp_du: f.to_local(si.dp_du),
            dp_dv: f.to_local(si.dp_dv),
            ng: f.to_local(si.ng),
            wo: f.to_local(si.wo),
        };
        match b.at(p) {
            Some(resolved) => Cow::Owned(resolved),
            None => Cow::Borrowed(b),
        }
    }

    /// Probability that next-event estimation picks any one light (uniform choice, as Mitsuba).
    #[must_use]
    pub fn light_pmf(&self) -> f32 {
        1.0 / self.lights.len() as f32
    }

    /// Picks a light for next-event estimation from `u` ∈ [0,1); returns it and `u` rescaled.
    #[must_use]
    pub fn pick_light(&self, u: f32) -> Option<(&Light, f32)> {
        self.pick_light_index(u).map(|(i, u)| (&self.lights[i], u))
    }

    /// [`Scene::pick_light`], giving the light's index.
    #[must_use]
    pub fn pick_light_index(&self, u: f32) -> Option<(usize, f32)> {
        let n = self.lights.len();
        if n == 0 {
            return None;
        }
        let x = u * n as f32;
        let i = (x as usize).min(n - 1);
        Some((i, (x - i as f32).min(1.0 - f32::EPSILON)))
    }
}
