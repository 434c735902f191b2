//! `bdpt`: bidirectional path tracing (Veach 1997, ch. 10). Each sample of each pixel traces
//! a light subpath from a light and a camera subpath from the camera, and counts every way of
//! making a path of them: the camera path hitting a light, a light sample at each camera
//! vertex, every light vertex connected to every camera vertex, and every light vertex
//! connected to the camera (splatted where it projects, as `ptracer`). Each is weighted by the
//! power heuristic against all the others, with Georgiev's recursive weights ("Implementing
//! Vertex Connection and Merging", 2012; SmallVCM's BPT): each subpath carries two numbers,
//! d_VCM and d_VC, from which the weight of a connection follows in constant time, without
//! revisiting the subpaths' earlier vertices.
//!
//! ```xml
//! <integrator type="bdpt">
//!     <integer name="max_depth" value="-1"/>      <!-- segments, −1 unbounded; maxDepth -->
//!     <integer name="rr_depth" value="5"/>        <!-- segments before roulette; rrDepth -->
//!     <boolean name="hide_emitters" value="false"/>
//!     <boolean name="light_image" value="true"/>  <!-- connect light vertices to the camera; lightImage -->
//!     <boolean name="sample_direct" value="true"/> <!-- sampleDirect: only true -->
//! </integrator>
//! ```
//! Mitsuba 0.6's names, camelCase or snake_case. With `light_image` false the strategies that
//! connect a light vertex to the camera are left out (and out of the weights); `sample_direct`
//! false (Mitsuba's connections to the light subpath's first vertex instead of a light sample)
//! is refused.
//!
//! **Sampling.** Lights for light subpaths are chosen in proportion to their power (as
//! photons), for light samples uniformly (as `path`); the weights use each strategy's own
//! probability. Russian roulette (the camera path's as `path`, the light path's as the photon
//! walker's) is left out of the weights: they still sum to 1 over the strategies of a path, so
//! the estimate stays unbiased. Delta lobes (mirrors, glass, plastic's coating) are followed and
//! never connected; every vertex with a non-delta lobe is connected, rough glass included
//! (which the photon integrators follow as they follow specular surfaces), since the weights
//! count a connection wherever a non-delta lobe was sampled. Light vertices carry the adjoint
//! BSDF with Veach's shading-normal factor, as photons do.
//!
//! **Determinism.** Sample j of pixel p draws its camera subpath from (seed, p, j) and its
//! light subpath from (seed, [`LIGHT_STREAM`], j · W·H + p); the splats of a pass are added in
//! pixel order, so the image is the same for any thread count. A stopped render keeps its
//! whole passes (one sample per pixel each).

use super::transport::{emitted, environment, flux_roulette, radiance_roulette};
use super::{Integrator, MonteCarlo, PassHook, RenderOptions, RenderResult, Snapshot};
use crate::bsdf::{Bsdf, TransportMode};
use crate::film::SplatFilm;
use crate::geometry::{Ray, SurfaceInteraction, offset_origin};
use crate::image::Image;
use crate::math::{Distribution1D, Rgb, Vec2, Vec3};
use crate::photon::trace::{MAX_SEGMENTS, light_distribution, shading_correction};
use crate::props::{Props, SceneResult};
use crate::sampler::Sampler;
use crate::scene::Scene;
use rayon::prelude::*;
use std::sync::atomic::Ordering;

/// The sampler stream of light subpaths; camera subpaths use the pixels' streams, below it.
pub const LIGHT_STREAM: u64 = u64::MAX - 2;

/// A film position and the value splatted there.
type Splat = (Vec2, Rgb);

/// The power heuristic's exponent 2 (Veach 1997, eq. 9.13), applied to every ratio of
/// densities the weights are made of: w_s = p_s² / Σ_i p_i².
#[inline]
fn mis(ratio: f32) -> f32 {
    ratio * ratio
}

/// The bidirectional path tracer's settings.
#[derive(Clone, Copy, Debug)]
pub struct Bdpt {
    /// `max_depth`, `rr_depth`, `hide_emitters`.
    pub mc: MonteCarlo,
    /// Connect light vertices to the camera.
    pub light_image: bool,
}

impl Bdpt {
    /// Reads the parameters of the module docs.
    pub fn from_props(props: &Props) -> SceneResult<Bdpt> {
        let mc = MonteCarlo::from_props(props)?;
        let light_image = props.get_bool(props.either("light_image", "lightImage")?, true)?;
        let direct = props.either("sample_direct", "sampleDirect")?;
        if !props.get_bool(direct, true)? {
            return Err(props
                .invalid(direct, "false is not supported: foton's bdpt always samples the lights at camera vertices"));
        }
        Ok(Bdpt { mc, light_image })
    }
}

/// A subpath as it grows: its throughput β and Georgiev's d_VCM and d_VC, the running sums
/// from which the weights of the strategies that end at its next vertex follow (every density
/// ratio in them passed through [`mis`]).
#[derive(Clone, Copy, Debug)]
struct SubPath {
    beta: Rgb,
    d_vcm: f32,
    d_vc: f32,
    /// Segments so far.
    segments: u32,
}

impl SubPath {
    /// The subpath has reached a vertex at squared distance `d2` from the last one
    /// (`far`: not a light at infinity's first segment), with shading cosine `cos` there.
    fn arrive(&mut self, d2: f32, far: bool, cos: f32) {
        if far {
            self.d_vcm *= mis(d2);
        }
        self.d_vcm /= mis(cos);
        self.d_vc /= mis(cos);
        self.segments += 1;
    }

    /// Samples the next direction at `si` (`bsdf`, `wo` local) in transport `mode`: updates β
    /// and the weights' sums, and returns the world direction, or `None` where the path ends.
    fn scatter(
        &mut self,
        si: &SurfaceInteraction,
        bsdf: &Bsdf,
        wo: Vec3,
        mode: TransportMode,
        sampler: &mut Sampler,
    ) -> Option<(Vec3, f32)> {
        let bs = bsdf.sample(wo, sampler.next_1d(), sampler.next_2d(), mode)?;
        let wi = si.frame.to_world(bs.wi);
        let correction = match mode {
            TransportMode::Importance => shading_correction(si, wo, wi, bs.wi)?,
            TransportMode::Radiance => 1.0,
        };
        let cos = bs.wi.z.abs();
        if bs.lobe.is_specular() {
            // A delta lobe's densities both ways cancel: d_VCM ← 0, d_VC ← cos · d_VC.
            self.d_vcm = 0.0;
            self.d_vc *= mis(cos);
        } else {
            // d_VC ← cos/p→ (d_VC p← + d_VCM), d_VCM ← 1/p→ (Georgiev 2012, eqs. 34–35 without merging).
            let rev = bsdf.pdf(bs.wi, wo);
            self.d_vc = mis(cos / bs.pdf) * (self.d_vc * mis(rev) + self.d_vcm);
            self.d_vcm = mis(1.0 / bs.pdf);
        }
        self.beta *= bs.weight * correction;
        Some((wi, bs.eta))
    }
}

/// A light subpath's vertex on a surface with a non-delta lobe, where connections end.
#[derive(Clone, Copy, Debug)]
struct LightVertex {
    si: SurfaceInteraction,
    path: SubPath,
}

/// What a pass needs of the scene's lights.
struct Lights {
    /// Lights in proportion to their power, for light subpaths.
    power: Distribution1D,
    /// The scene's bounding sphere, where lights at infinity start their paths.
    sphere: (Vec3, f32),
    /// Light subpaths per pass: one per pixel.
    paths: f32,
}

impl Lights {
    /// The probability of emission starting at light `l`, at the densities (p_x, p_ω).
    fn emission_pdf(&self, l: usize, (pos, dir): (f32, f32)) -> f32 {
        self.power.pmf(l) * pos * dir
    }
}

impl Bdpt {
    /// Traces the light subpath of `sampler`: its vertices into `vertices` and, with
    /// `light_image`, their connections to the camera into `splats` (counting in `bad` those
    /// dropped as not finite).
    fn light_path(
        &self,
        scene: &Scene,
        lights: &Lights,
        sampler: &mut Sampler,
        vertices: &mut Vec<LightVertex>,
        (splats, bad): (&mut Vec<Splat>, &mut u64),
    ) {
        vertices.clear();
        let max_segments = self.mc.max_depth.min(MAX_SEGMENTS);
        if max_segments < 2 {
            return;
        }
        let (l, u_sel) = lights.power.sample_reuse(sampler.next_1d());
        let light = &scene.lights[l];
        let (u_pos, u_dir) = (sampler.next_2d(), sampler.next_2d());
        let Some(e) = light.sample_emission(&scene.shapes, lights.sphere, u_sel, u_pos, u_dir) else { return };
        let emission = lights.emission_pdf(l, (e.pdf_pos, e.pdf_dir));
        if emission.is_nan() || emission <= 0.0 {
            return;
        }
        // The density with which a light sample finds the start: foton's area lights sample
        // points uniformly by area as they emit, environments directions as they emit.
        let direct = scene.light_pmf()
            * if e.delta {
                1.0
            } else if e.at_infinity {
                e.pdf_dir
            } else {
                e.pdf_pos
            };
        let cos_light = e.n.map_or(1.0, |n| n.dot(e.d).abs());
        // d_VCM = p_direct / p_emit, d_VC = cos / p_emit (0 for delta lights).
        let mut path = SubPath {
            beta: e.weight * (1.0 / lights.power.pmf(l)),
            d_vcm: mis(direct / emission),
            d_vc: if e.delta { 0.0 } else { mis(cos_light / emission) },
            segments: 0,
        };
        let mut ray = Ray::new(e.n.map_or(e.o, |n| offset_origin(e.o, n, e.d)), e.d);
        let mut last = e.o;
        loop {
            let Some(hit) = scene.accel.intersect(&scene.shapes, &ray) else { return };
            let si = scene.accel.interaction(&scene.shapes, &ray, &hit);
            let far = path.segments > 0 || !e.at_infinity;
            let wo = si.frame.to_local(si.wo);
            path.arrive((si.p - last).length_squared(), far, wo.z.abs());
            let bsdf = scene.bsdf(&si);
            let bsdf = &*bsdf;
            if bsdf.has_smooth_lobe() {
                vertices.push(LightVertex { si, path });
                match self.camera_splat(scene, lights, &si, bsdf, wo, &path) {
                    Some(s) if s.1.is_finite() => splats.push(s),
                    Some(_) => *bad += 1,
                    None => {}
                }
            }
            // A further vertex and the camera would make more than max_depth segments.
            if path.segments + 2 > max_segments {
                return;
            }
            let old = path.beta;
            let Some((wi, _)) = path.scatter(&si, bsdf, wo, TransportMode::Importance, sampler) else { return };
            let Some(beta) = flux_roulette(old, path.beta, path.segments, self.mc.rr_depth, sampler) else { return };
            path.beta = beta;
            last = si.p;
            ray = si.spawn_ray(wi);
        }
    }

    /// The splat of light vertex `si` connected to the camera: w β f(ω_o, ω_c) |cos| W_e
    /// cos θ_c / d², weighted against the strategies with more light vertices.
    fn camera_splat(
        &self,
        scene: &Scene,
        lights: &Lights,
        si: &SurfaceInteraction,
        bsdf: &Bsdf,
        wo: Vec3,
        path: &SubPath,
    ) -> Option<Splat> {
        if !self.light_image {
            return None;
        }
        let camera = &scene.camera;
        let (pos, g) = camera.importance(si.p)?;
        let to_camera = (camera.origin - si.p).normalize();
        let wc = si.frame.to_local(to_camera);
        let f = bsdf.eval(wo, wc, TransportMode::Importance);
        if f.is_black() {
            return None;
        }
        let f = f * shading_correction(si, wo, to_camera, wc)?;
        // The camera's density of this vertex, per unit area and light path: g |cos| / N.
        let camera_pdf = g * wc.z.abs() / lights.paths;
        let w_light = mis(camera_pdf) * (path.d_vcm + path.d_vc * mis(bsdf.pdf(wc, wo)));
        if scene.occluded(&si.spawn_ray_to(camera.origin, None)) {
            return None;
        }
        Some((pos, path.beta * f * (g / (1.0 + w_light))))
    }

    /// Camera sample `pass` of pixel (x, y): the radiance of every strategy that ends on its
    /// camera subpath, with `vertices` the pixel's light subpath.
    fn camera_path(
        &self,
        scene: &Scene,
        lights: &Lights,
        opts: &RenderOptions,
        (x, y): (u32, u32),
        pass: u32,
        vertices: &[LightVertex],
    ) -> Rgb {
        let mc = &self.mc;
        let max_segments = mc.max_depth.min(MAX_SEGMENTS);
        if max_segments == 0 {
            return Rgb::ZERO;
        }
        let pixel = u64::from(y) * u64::from(scene.film.width) + u64::from(x);
        let mut sampler = Sampler::new(opts.seed, pixel, u64::from(pass));
        let u = scene.pixel_sampler.position(opts.seed, pixel, pass, opts.spp);
        let filter = scene.film.filter;
        let pos = Vec2::new(x as f32 + 0.5 + filter.sample(u.x), y as f32 + 0.5 + filter.sample(u.y));
        let camera = &scene.camera;
        let mut ray = camera.ray(pos);
        // d_VCM = N / p_camera: the light tracer's strategy (none without a light image).
        let light_tracing = if self.light_image { lights.paths } else { 0.0 };
        let mut path =
            SubPath { beta: Rgb::ONE, d_vcm: mis(light_tracing / camera.pdf_dir(ray.d)), d_vc: 0.0, segments: 0 };
        let (mut l, mut eta, mut last) = (Rgb::ZERO, 1.0f32, camera.origin);
        let hides = mc.hide_emitters.hides();
        loop {
            let hit = scene.accel.intersect(&scene.shapes, &ray);
            let hit = if path.segments == 0 {
                let (r, h) = mc.hide_emitters.camera_hit(scene, ray, hit);
                ray = r;
                h
            } else {
                hit
            };
            let Some(si) = hit.map(|h| scene.accel.interaction(&scene.shapes, &ray, &h)) else {
                if !(hides && path.segments == 0) {
                    l += path.beta * self.environment_weighted(scene, lights, ray.d, &path);
                }
                return l;
            };
            let wo = si.frame.to_local(si.wo);
            path.arrive((si.p - last).length_squared(), true, wo.z.abs());
            if !(hides && path.segments == 1) {
                l += path.beta * self.emitted_weighted(scene, lights, &si, last, &path);
            }
            if path.segments >= max_segments {
                return l;
            }
            let bsdf = scene.bsdf(&si);
            let bsdf = &*bsdf;
            if bsdf.has_smooth_lobe() {
                l += path.beta * self.light_sample(scene, lights, &si, bsdf, wo, &path, &mut sampler);
                for v in vertices {
                    if v.path.segments + 1 + path.segments > max_segments {
                        break;
                    }
                    l += path.beta * v.path.beta * connect(scene, (&si, bsdf, wo, &path), v);
                }
            }
            let Some((wi, bs_eta)) = path.scatter(&si, bsdf, wo, TransportMode::Radiance, &mut sampler) else {
                return l;
            };
            eta *= bs_eta;
            match radiance_roulette(path.beta, eta, path.segments, mc.rr_depth, &mut sampler) {
                Some(inv_q) => path.beta *= inv_q,
                None => return l,
            }
            last = si.p;
            ray = si.spawn_ray(wi);
        }
    }

    /// The emission of `si` seen from `last`, weighted against the light sample and the
    /// connections that find the same path (1 when the camera sees it directly).
    fn emitted_weighted(
        &self,
        scene: &Scene,
        lights: &Lights,
        si: &SurfaceInteraction,
        last: Vec3,
        path: &SubPath,
    ) -> Rgb {
        let le = emitted(scene, si);
        if le.is_black() || path.segments == 1 {
            return le;
        }
        let Some(l) = scene.shapes[si.shape as usize].light.map(|l| l as usize) else { return le };
        let light = &scene.lights[l];
        let n = si.frame.n;
        // The light sample's density of this point per unit area: p_ω |cos θ_l| / d².
        let to = si.p - last;
        let d2 = to.length_squared();
        let direct =
            scene.light_pmf() * light.pdf_li(&scene.shapes, last, si.p, si.ng) * si.ng.dot(to).abs() / (d2.sqrt() * d2);
        let emission = lights.emission_pdf(l, light.pdf_emission(&scene.shapes, lights.sphere, si.p, n, si.wo));
        le * hit_weight(direct, emission, path)
    }

    /// The environment's radiance along `d`, weighted as [`Bdpt::emitted_weighted`].
    fn environment_weighted(&self, scene: &Scene, lights: &Lights, d: Vec3, path: &SubPath) -> Rgb {
        let le = environment(scene, d);
        let Some(l) = scene.environment.map(|l| l as usize) else { return le };
        if le.is_black() || path.segments == 0 {
            return le;
        }
        let light = &scene.lights[l];
        let d = d.normalize();
        let direct = scene.light_pmf() * light.environment_pdf(d);
        let emission = lights.emission_pdf(l, light.pdf_emission(&scene.shapes, lights.sphere, Vec3::ZERO, -d, -d));
        le * hit_weight(direct, emission, path)
    }

    /// One light sample at camera vertex `si`: f L_e / p_light, weighted against the camera
    /// path hitting the light (w_light) and the strategies with more light vertices (w_camera).
    #[allow(clippy::too_many_arguments)]
    fn light_sample(
        &self,
        scene: &Scene,
        lights: &Lights,
        si: &SurfaceInteraction,
        bsdf: &Bsdf,
        wo: Vec3,
        path: &SubPath,
        sampler: &mut Sampler,
    ) -> Rgb {
        let (u_light, u_sel, u) = (sampler.next_1d(), sampler.next_1d(), sampler.next_2d());
        if path.segments + 1 > self.mc.max_depth {
            return Rgb::ZERO;
        }
        let Some((l, _)) = scene.pick_light_index(u_light) else { return Rgb::ZERO };
        let light = &scene.lights[l];
        let Some(ls) = light.sample_li(&scene.shapes, si.p, u_sel, u) else { return Rgb::ZERO };
        if ls.pdf.is_nan() || ls.pdf <= 0.0 || ls.li.is_black() {
            return Rgb::ZERO;
        }
        let wi = si.frame.to_local(ls.wi);
        let f = bsdf.eval(wo, wi, TransportMode::Radiance);
        if f.is_black() {
            return Rgb::ZERO;
        }
        let pick = scene.light_pmf();
        let n_light = ls.n.unwrap_or(-ls.wi);
        let emission = lights.emission_pdf(l, light.pdf_emission(&scene.shapes, lights.sphere, ls.p, n_light, -ls.wi));
        let cos_light = ls.n.map_or(1.0, |n| n.dot(ls.wi).abs());
        // The sample's solid-angle density (a point light's area density 1 is d² per sr).
        let direct = if ls.is_delta && ls.distance.is_finite() { ls.distance * ls.distance } else { ls.pdf };
        let bsdf_pdf = if ls.is_delta { 0.0 } else { bsdf.pdf(wo, wi) };
        // w_light = p_bsdf / p_direct, w_camera = p_emit cos θ / (p_direct cos θ_l) (d_VCM + d_VC p←).
        let w_light = mis(bsdf_pdf / (pick * direct));
        let w_camera =
            mis(emission * wi.z.abs() / (pick * direct * cos_light)) * (path.d_vcm + path.d_vc * mis(bsdf.pdf(wi, wo)));
        let shadow = if ls.distance.is_finite() { si.spawn_ray_to(ls.p, ls.n) } else { si.spawn_ray(ls.wi) };
        if scene.occluded(&shadow) {
            return Rgb::ZERO;
        }
        f * ls.li * (1.0 / ((1.0 + w_light + w_camera) * pick * ls.pdf))
    }

    /// One pass: each pixel's camera sample into `pixels` and the light image's splats per
    /// row into `splats`; false when cancelled. Returns the samples dropped as not finite.
    fn pass(
        &self,
        scene: &Scene,
        lights: &Lights,
        opts: &RenderOptions,
        pass: u32,
        (pixels, splats): (&mut [Rgb], &mut [Vec<Splat>]),
    ) -> Option<u64> {
        let w = scene.film.width as usize;
        let n = u64::from(scene.film.width) * u64::from(scene.film.height);
        let bad = std::sync::atomic::AtomicU64::new(0);
        let done = pixels.par_chunks_mut(w).zip(splats.par_iter_mut()).enumerate().all(|(y, (row, splats))| {
            if opts.cancel.load(Ordering::Relaxed) {
                return false;
            }
            splats.clear();
            let (mut vertices, mut dropped) = (Vec::new(), 0);
            for (x, out) in row.iter_mut().enumerate() {
                let pixel = (y * w + x) as u64;
                let mut sampler = Sampler::new(opts.seed, LIGHT_STREAM, u64::from(pass) * n + pixel);
                self.light_path(scene, lights, &mut sampler, &mut vertices, (splats, &mut dropped));
                let l = self.camera_path(scene, lights, opts, (x as u32, y as u32), pass, &vertices);
                // Samples that are not finite are dropped (and counted).
                *out = if l.is_finite() {
                    l
                } else {
                    dropped += 1;
                    Rgb::ZERO
                };
            }
            bad.fetch_add(dropped, Ordering::Relaxed);
            true
        });
        done.then(|| bad.into_inner())
    }
}

/// The weight of a camera path that hit a light, whose light sample would have found the point
/// with density `direct` and whose emission starts there with density `emission`:
/// 1 / (1 + w_camera), w_camera = p_direct d_VCM + p_emit d_VC.
fn hit_weight(direct: f32, emission: f32, path: &SubPath) -> f32 {
    1.0 / (1.0 + mis(direct) * path.d_vcm + mis(emission) * path.d_vc)
}

/// Camera vertex `si` (with its BSDF, local ω_o and subpath) connected to light vertex `v`:
/// f_c f_l / d² (each f with its cosine), weighted against every other strategy.
fn connect(scene: &Scene, (si, bsdf, wo, path): (&SurfaceInteraction, &Bsdf, Vec3, &SubPath), v: &LightVertex) -> Rgb {
    let to = v.si.p - si.p;
    let d2 = to.length_squared();
    let dir = to * (1.0 / d2.sqrt());
    let wc = si.frame.to_local(dir);
    let f_c = bsdf.eval(wo, wc, TransportMode::Radiance);
    if f_c.is_black() || d2.is_nan() || d2 <= 0.0 {
        return Rgb::ZERO;
    }
    let light_bsdf = scene.bsdf(&v.si);
    let light_bsdf = &*light_bsdf;
    let (wo_l, wl) = (v.si.frame.to_local(v.si.wo), v.si.frame.to_local(-dir));
    let f_l = light_bsdf.eval(wo_l, wl, TransportMode::Importance);
    if f_l.is_black() {
        return Rgb::ZERO;
    }
    let Some(correction) = shading_correction(&v.si, wo_l, -dir, wl) else { return Rgb::ZERO };
    // Each side's density of the other's vertex per unit area: p_ω |cos| / d².
    let camera_pdf = bsdf.pdf(wo, wc) * wl.z.abs() / d2;
    let light_pdf = light_bsdf.pdf(wo_l, wl) * wc.z.abs() / d2;
    let w_light = mis(camera_pdf) * (v.path.d_vcm + v.path.d_vc * mis(light_bsdf.pdf(wl, wo_l)));
    let w_camera = mis(light_pdf) * (path.d_vcm + path.d_vc * mis(bsdf.pdf(wc, wo)));
    if scene.occluded(&si.spawn_ray_to(v.si.p, Some(v.si.ng))) {
        return Rgb::ZERO;
    }
    f_c * f_l * (correction / (d2 * (1.0 + w_light + w_camera)))
}

impl Integrator for Bdpt {
    fn render(&self, scene: &Scene, opts: &RenderOptions) -> RenderResult {
        let (w, h) = (scene.film.width, scene.film.height);
        let count = w as usize * h as usize;
        let mut film = SplatFilm::new(w, h, scene.film.filter);
        let mut sums = vec![[0.0f64; 3]; count];
        let (mut pixels, mut splats) = (vec![Rgb::ZERO; count], vec![Vec::new(); h as usize]);
        let power = light_distribution(scene);
        let bar = super::render::progress_bar(opts.progress, u64::from(opts.spp));
        let (mut done, mut invalid) = (0u32, 0u64);
        let develop = |sums: &[[f64; 3]], film: &SplatFilm, done: u32| -> Image {
            let light = film.develop(if done > 0 { 1.0 / (count as f64 * f64::from(done)) } else { 0.0 });
            let scale = if done > 0 { 1.0 / f64::from(done) } else { 0.0 };
            let data = sums
                .iter()
                .zip(&light.data)
                .map(|(s, l)| Rgb::new((s[0] * scale) as f32, (s[1] * scale) as f32, (s[2] * scale) as f32) + *l)
                .collect();
            Image { width: w, height: h, data }
        };
        // Without a light that emits, the image is black.
        if let Some(power) = power {
            let lights = Lights { power, sphere: scene.bounds().bounding_sphere(), paths: count as f32 };
            while done < opts.spp && !opts.cancel.load(Ordering::Relaxed) {
                let Some(bad) = self.pass(scene, &lights, opts, done, (&mut pixels, &mut splats)) else { break };
                invalid += bad;
                for (s, l) in sums.iter_mut().zip(&pixels) {
                    for (c, v) in s.iter_mut().zip([l.r, l.g, l.b]) {
                        *c += f64::from(v);
                    }
                }
                film.add_all(&splats);
                done += 1;
                let image = || develop(&sums, &film, done);
                PassHook::call(opts.on_pass.as_ref(), &Snapshot { passes: done, image: &image, exr: None });
                if let Some(b) = &bar {
                    b.inc(1);
                }
            }
        } else {
            done = opts.spp;
        }
        if let Some(b) = bar {
            b.finish_and_clear();
        }
        RenderResult {
            image: develop(&sums, &film, done),
            spp_done: done,
            invalid_samples: invalid,
            log: Vec::new(),
            components: Vec::new(),
            passes: None,
            sppm: None,
        }
    }
}
