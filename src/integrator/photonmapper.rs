//! `photonmapper`: Jensen's two-pass photon mapping (DESIGN.md §1.5). Photons are traced into a
//! global and a caustic map; then, from the camera, radiance splits at the first smooth
//! (diffuse) surface into
//!
//! - **direct**: `direct_samples` light samples, combined by MIS (power heuristic) with the
//!   final-gather rays that happen to hit a light;
//! - **specular**: ideal reflection and refraction are followed recursively, up to
//!   `max_specular_depth` bounces;
//! - **caustic**: the caustic map's radiance estimate at the visible point;
//! - **indirect**: final gathering: `glossy_samples` BSDF-sampled rays per camera sample, each
//!   taking the global map's estimate where it lands on a smooth surface (after at most
//!   `max_specular_depth` specular bounces). By default the estimate there is read from
//!   irradiance precomputed at every 4th global photon (Christensen 1999).
//!
//! With `final_gather` off the image is the global map's estimate at the first smooth hit: the
//! fast, blotchy preview (its `indirect` component then holds the whole estimate).
//!
//! ```xml
//! <integrator type="photonmapper">
//!     <integer name="global_photons" value="250000"/>     <!-- stored photons; 0.6: globalPhotons -->
//!     <integer name="caustic_photons" value="250000"/>    <!-- causticPhotons -->
//!     <integer name="lookup_size" value="120"/>           <!-- k; lookupSize -->
//!     <float name="global_lookup_radius" value="0.05"/>   <!-- × scene radius; globalLookupRadius -->
//!     <float name="caustic_lookup_radius" value="0.0125"/><!-- × scene radius; causticLookupRadius -->
//!     <integer name="direct_samples" value="16"/>         <!-- directSamples -->
//!     <integer name="glossy_samples" value="32"/>         <!-- final-gather rays; glossySamples -->
//!     <integer name="max_depth" value="-1"/>              <!-- segments, −1 unbounded; maxDepth -->
//!     <integer name="max_specular_depth" value="4"/>      <!-- maxSpecularDepth -->
//!     <integer name="rr_depth" value="5"/>                <!-- photon bounces before RR; rrDepth -->
//!     <boolean name="hide_emitters" value="false"/>       <!-- hideEmitters -->
//!     <integer name="min_photons" value="8"/>             <!-- fewer found → 0 (foton) -->
//!     <string name="kernel" value="box"/>                 <!-- box, cone, gaussian (foton) -->
//!     <boolean name="precompute_irradiance" value="true"/><!-- Christensen 1999 (foton) -->
//!     <boolean name="final_gather" value="true"/>         <!-- false: preview (foton) -->
//! </integrator>
//! ```
//! Every name may also be written in Mitsuba 0.6's camelCase (`globalPhotons`, …).
//! The scene radius is the radius of the bounding sphere of all geometry. `max_depth` counts
//! segments from the light to the camera as Mitsuba does; photons remember their light path's
//! length so that each lookup only takes photons whose whole path fits; with a finite
//! `max_depth` the precomputed irradiance holds one value per path length.

use super::transport::{direct_light, emitted, environment};
use super::{Integrator, MonteCarlo, RenderOptions, RenderResult, SampleIntegrator, render_samples};
use crate::bsdf::{Bsdf, BsdfSample, DiffuseSides, TransportMode};
use crate::geometry::{Ray, SurfaceInteraction};
use crate::math::{Rgb, Vec3, power_heuristic};
use crate::photon::kdtree::MAX_POINTS;
use crate::photon::{self, IrradianceCache, Kernel, Lookup, Neighbours, PhotonMap, TraceSettings};
use crate::props::{Props, SceneError, SceneResult};
use crate::sampler::Sampler;
use crate::scene::Scene;
use std::cell::RefCell;
use std::time::Instant;

/// Precomputed irradiance is stored at every this-many-th global photon.
pub const IRRADIANCE_STRIDE: usize = 4;

/// The photon mapper's settings.
#[derive(Clone, Debug)]
pub struct PhotonMapper {
    /// Photons to store in the global map.
    pub global_photons: usize,
    /// Photons to store in the caustic map.
    pub caustic_photons: usize,
    /// Photons per estimate (k).
    pub lookup_size: usize,
    /// Maximum global lookup radius, relative to the scene radius.
    pub global_lookup_radius: f32,
    /// Maximum caustic lookup radius, relative to the scene radius.
    pub caustic_lookup_radius: f32,
    /// Light samples per camera sample.
    pub direct_samples: u32,
    /// Final-gather rays per camera sample.
    pub glossy_samples: u32,
    /// `max_depth` (segments from the light to the camera), `rr_depth` (photon segments
    /// before Russian roulette), `hide_emitters`.
    pub mc: MonteCarlo,
    /// Most specular bounces followed from the camera or a gather ray.
    pub max_specular_depth: u32,
    /// Estimates from fewer photons are 0.
    pub min_photons: usize,
    /// Density-estimation kernel.
    pub kernel: Kernel,
    /// Read final-gather estimates from precomputed irradiance.
    pub precompute_irradiance: bool,
    /// Final gathering (true) or the preview (false).
    pub final_gather: bool,
}

impl Default for PhotonMapper {
    fn default() -> PhotonMapper {
        PhotonMapper {
            global_photons: 250_000,
            caustic_photons: 250_000,
            lookup_size: 120,
            global_lookup_radius: 0.05,
            caustic_lookup_radius: 0.0125,
            direct_samples: 16,
            glossy_samples: 32,
            mc: MonteCarlo::default(),
            max_specular_depth: 4,
            min_photons: 8,
            kernel: Kernel::Box,
            precompute_irradiance: true,
            final_gather: true,
        }
    }
}

fn count(props: &Props, names: (&str, &str), default: i64, min: i64) -> SceneResult<i64> {
    props.get_count(names, default, min, i64::from(u32::MAX))
}

impl PhotonMapper {
    /// Reads the parameters listed in the module docs.
    pub fn from_props(props: &Props) -> SceneResult<PhotonMapper> {
        let d = PhotonMapper::default();
        let radius = |snake: &str, camel: &str, default: f32| -> SceneResult<f32> {
            let name = props.either(snake, camel)?;
            let r = props.get_float(name, default)?;
            if !(r > 0.0 && r.is_finite()) {
                return Err(props.invalid(name, format!("must be positive, not {r}")));
            }
            Ok(r)
        };
        // A map holds at most a kd-tree's worth.
        let photons = |snake: &str, camel: &str, default: usize| -> SceneResult<usize> {
            Ok(props.get_count((snake, camel), default as i64, 0, MAX_POINTS as i64)? as usize)
        };
        let mc = MonteCarlo::from_props(props)?;
        let kernel_str = props.get_string("kernel", "box")?;
        let kernel = Kernel::from_name(&kernel_str).ok_or_else(|| {
            props.error("kernel", format!("unknown kernel '{kernel_str}' (use box, cone or gaussian)"))
        })?;
        let pm = PhotonMapper {
            global_photons: photons("global_photons", "globalPhotons", d.global_photons)?,
            caustic_photons: photons("caustic_photons", "causticPhotons", d.caustic_photons)?,
            lookup_size: count(props, ("lookup_size", "lookupSize"), d.lookup_size as i64, 1)? as usize,
            global_lookup_radius: radius("global_lookup_radius", "globalLookupRadius", d.global_lookup_radius)?,
            caustic_lookup_radius: radius("caustic_lookup_radius", "causticLookupRadius", d.caustic_lookup_radius)?,
            direct_samples: count(props, ("direct_samples", "directSamples"), i64::from(d.direct_samples), 0)? as u32,
            glossy_samples: count(props, ("glossy_samples", "glossySamples"), i64::from(d.glossy_samples), 0)? as u32,
            mc,
            max_specular_depth: count(props, ("max_specular_depth", "maxSpecularDepth"), 4, 0)? as u32,
            min_photons: count(props, ("min_photons", "minPhotons"), d.min_photons as i64, 1)? as usize,
            kernel,
            precompute_irradiance: props
                .get_bool(props.either("precompute_irradiance", "precomputeIrradiance")?, d.precompute_irradiance)?,
            final_gather: props.get_bool(props.either("final_gather", "finalGather")?, d.final_gather)?,
        };
        if pm.final_gather && pm.glossy_samples == 0 {
            let name = props.either("glossy_samples", "glossySamples")?;
            return Err(SceneError::new(
                props.loc_of(name),
                "glossy_samples must be at least 1 with final gathering (or set final_gather to false)",
            ));
        }
        Ok(pm)
    }

    /// Traces and balances the photon maps for `scene`.
    #[must_use]
    pub fn build_maps(&self, scene: &Scene, seed: u64) -> Maps {
        let settings = TraceSettings {
            global: self.global_photons,
            caustic: self.caustic_photons,
            max_segments: self.mc.max_depth.saturating_sub(1),
            rr_depth: self.mc.rr_depth,
            seed,
        };
        let t0 = Instant::now();
        let traced = photon::trace(scene, &settings);
        let t_trace = t0.elapsed().as_secs_f64();
        let global_closed = traced.global.closed_early;
        let caustic_closed = traced.caustic.closed_early;
        let emitted = traced.emitted;
        let (global, caustic) = rayon::join(|| PhotonMap::new(traced.global), || PhotonMap::new(traced.caustic));
        let t_balance = t0.elapsed().as_secs_f64() - t_trace;
        let radius = scene.bounds().bounding_sphere().1;
        let global_lookup = Lookup {
            k: self.lookup_size,
            r_max: self.global_lookup_radius * radius,
            min_photons: self.min_photons,
            kernel: self.kernel,
            max_segments: u32::MAX,
        };
        let caustic_lookup = Lookup { r_max: self.caustic_lookup_radius * radius, ..global_lookup };
        // A gather ray's hit is at least 2 segments from the camera: its lookups take photons of
        // at most max_depth − 2 segments.
        let irradiance = (self.precompute_irradiance && self.final_gather && self.mc.max_depth > 2).then(|| {
            IrradianceCache::build(&global, &global_lookup, IRRADIANCE_STRIDE, self.mc.max_depth.saturating_sub(2))
        });
        let seconds = [t_trace, t_balance, t0.elapsed().as_secs_f64() - t_trace - t_balance];
        Maps {
            global,
            caustic,
            irradiance,
            global_lookup,
            caustic_lookup,
            emitted,
            global_closed,
            caustic_closed,
            seconds,
        }
    }
}

/// The photon maps of one render, with their lookup settings.
#[derive(Debug)]
pub struct Maps {
    /// The global map.
    pub global: PhotonMap,
    /// The caustic map.
    pub caustic: PhotonMap,
    /// Precomputed irradiance over the global map, if used.
    pub irradiance: Option<IrradianceCache>,
    /// Global lookups.
    pub global_lookup: Lookup,
    /// Caustic lookups.
    pub caustic_lookup: Lookup,
    /// Photons emitted in all.
    pub emitted: u64,
    /// The global map was closed before its target.
    pub global_closed: bool,
    /// The caustic map was closed before its target.
    pub caustic_closed: bool,
    /// Seconds spent tracing, balancing and precomputing irradiance.
    pub seconds: [f64; 3],
}

impl Integrator for PhotonMapper {
    fn render(&self, scene: &Scene, opts: &RenderOptions) -> RenderResult {
        let t0 = Instant::now();
        let maps = self.build_maps(scene, opts.seed);
        let mut log = vec![format!(
            "photons: {} global, {} caustic from {} emitted in {:.2} s (trace {:.2}, balance {:.2}, irradiance {:.2}){}",
            maps.global.len(),
            maps.caustic.len(),
            maps.emitted,
            t0.elapsed().as_secs_f64(),
            maps.seconds[0],
            maps.seconds[1],
            maps.seconds[2],
            maps.irradiance.as_ref().map_or(String::new(), |c| format!(", irradiance at {} photons", c.len())),
        )];
        for (closed, name, n) in
            [(maps.global_closed, "global", maps.global.len()), (maps.caustic_closed, "caustic", maps.caustic.len())]
        {
            if closed && n > 0 {
                log.push(format!("note: the {name} map was closed at {n} photons: few paths reach it"));
            }
        }
        let renderer = Renderer { pm: self, maps: &maps };
        let mut result = render_samples(scene, opts, &renderer);
        log.append(&mut result.log);
        result.log = log;
        result
    }
}

/// The four parts of the image, in the order of [`COMPONENTS`].
pub const COMPONENTS: [&str; 4] = ["direct", "specular", "caustic", "indirect"];

/// Renders from the camera with built maps.
pub struct Renderer<'a> {
    /// Settings.
    pub pm: &'a PhotonMapper,
    /// The maps.
    pub maps: &'a Maps,
}

thread_local! {
    static NEIGHBOURS: RefCell<Neighbours> = RefCell::new(Neighbours::default());
}

impl SampleIntegrator for Renderer<'_> {
    fn li(&self, scene: &Scene, ray: &Ray, sampler: &mut Sampler) -> Rgb {
        let c = self.li_components(scene, ray, sampler);
        c[0] + c[1] + c[2] + c[3]
    }

    fn component_names(&self) -> &'static [&'static str] {
        &COMPONENTS
    }

    fn li_components(&self, scene: &Scene, camera_ray: &Ray, sampler: &mut Sampler) -> [Rgb; 4] {
        let mut out = [Rgb::ZERO; 4];
        let pm = self.pm;
        if pm.mc.max_depth == 0 {
            return out;
        }
        let mut beta = Rgb::ONE;
        let mut ray = *camera_ray;
        let mut segments = 0u32;
        let mut specular = 0u32;
        loop {
            // Anything reached through a specular bounce is the specular component.
            let slot = if specular == 0 { 0 } else { 1 };
            let hit = scene.accel.intersect(&scene.shapes, &ray);
            let (ray_in, hit) =
                if segments == 0 { pm.mc.hide_emitters.camera_hit(scene, ray, hit) } else { (ray, hit) };
            ray = ray_in;
            let Some(si) = hit.map(|h| scene.accel.interaction(&scene.shapes, &ray, &h)) else {
                if !(pm.mc.hide_emitters.hides() && segments == 0) {
                    out[slot] += beta * environment(scene, ray.d);
                }
                break;
            };
            segments += 1;
            if !(pm.mc.hide_emitters.hides() && segments == 1) {
                out[slot] += beta * emitted(scene, &si);
            }
            if segments >= pm.mc.max_depth {
                break;
            }
            let bsdf = scene.bsdf(&si);
            let bsdf = &*bsdf;
            let wo = si.frame.to_local(si.wo);
            // A surface with smooth and delta lobes (plastic): the smooth ones are estimated
            // here with probability p_s (weighted 1/p_s), else the delta sample is followed.
            let (smooth, delta) = split_lobes(bsdf, wo, sampler);
            if let Some(p_s) = smooth {
                let parts = self.smooth_point(scene, &si, bsdf, wo, segments, sampler);
                let beta = beta * (1.0 / p_s);
                if specular == 0 {
                    for (o, p) in out.iter_mut().zip(parts) {
                        *o += beta * p;
                    }
                    // parts[1] is always zero: specular paths start at a specular surface.
                } else {
                    out[1] += beta * (parts[0] + parts[2] + parts[3]);
                }
                break;
            }
            if specular >= pm.max_specular_depth {
                break;
            }
            let Some(bs) = delta.or_else(|| sample_delta(bsdf, wo, sampler)) else { break };
            beta *= bs.weight;
            specular += 1;
            ray = si.spawn_ray(si.frame.to_world(bs.wi));
        }
        out
    }
}

/// At a surface the camera or a gather ray reaches: `(Some(p_s), None)` where its smooth lobes
/// are to be estimated, with p_s the probability of that choice; `(None, Some(sample))` where a
/// delta lobe was sampled instead; `(None, None)` at a purely specular surface (sampled later,
/// once the specular depth allows it) or when sampling failed. Purely smooth surfaces draw no
/// random numbers here.
pub(super) fn split_lobes(bsdf: &Bsdf, wo: Vec3, sampler: &mut Sampler) -> (Option<f32>, Option<BsdfSample>) {
    if !bsdf.is_smooth_at(wo) {
        return (None, None);
    }
    let p_s = bsdf.smooth_probability(wo);
    if p_s >= 1.0 {
        return (Some(1.0), None);
    }
    let u_lobe = sampler.next_1d();
    match bsdf.sample(wo, u_lobe, sampler.next_2d(), TransportMode::Radiance) {
        Some(bs) if bs.lobe.is_specular() => (None, Some(bs)),
        Some(_) if p_s > 0.0 => (Some(p_s), None),
        _ => (None, None),
    }
}

/// A sample of a surface that photon mapping follows rather than estimates (delta lobes, rough glass).
pub(super) fn sample_delta(bsdf: &Bsdf, wo: Vec3, sampler: &mut Sampler) -> Option<BsdfSample> {
    let u_lobe = sampler.next_1d();
    bsdf.sample(wo, u_lobe, sampler.next_2d(), TransportMode::Radiance)
}

/// f_r(ω_o, ω_p) without the cosine, for a photon direction `wp` (world): 0 within
/// `F_R_MIN_COS` of the tangent plane, where dividing by the cosine would not be safe.
pub(super) fn f_r(bsdf: &Bsdf, si: &SurfaceInteraction, wo: Vec3, wp: Vec3) -> Rgb {
    let wi = si.frame.to_local(wp);
    if wi.z.abs() < F_R_MIN_COS { Rgb::ZERO } else { bsdf.eval(wo, wi, TransportMode::Radiance) * (1.0 / wi.z.abs()) }
}

/// The least |cos θ| of a photon direction that [`f_r`] weighs.
pub(super) const F_R_MIN_COS: f32 = 1e-6;

impl Renderer<'_> {
    /// [direct, 0, caustic, indirect] at a smooth surface reached after `segments` segments.
    fn smooth_point(
        &self,
        scene: &Scene,
        si: &SurfaceInteraction,
        bsdf: &Bsdf,
        wo: Vec3,
        segments: u32,
        sampler: &mut Sampler,
    ) -> [Rgb; 4] {
        let pm = self.pm;
        let maps = self.maps;
        let n = si.facing_normal();
        let budget = pm.mc.max_depth.saturating_sub(segments);
        NEIGHBOURS.with_borrow_mut(|nb| {
            if !pm.final_gather {
                let q = Lookup { max_segments: budget, ..maps.global_lookup };
                let l = maps.global.radiance(si.p, n, &q, nb, |wp| f_r(bsdf, si, wo, wp));
                return [Rgb::ZERO, Rgb::ZERO, Rgb::ZERO, l];
            }
            let direct = self.direct(scene, si, bsdf, wo, sampler);
            let q = Lookup { max_segments: budget, ..maps.caustic_lookup };
            let caustic = maps.caustic.radiance(si.p, n, &q, nb, |wp| f_r(bsdf, si, wo, wp));
            let (indirect, direct_bsdf) = self.gather(scene, si, bsdf, wo, segments, sampler, nb);
            [direct + direct_bsdf, Rgb::ZERO, caustic, indirect]
        })
    }

    /// Light sampling: `direct_samples` samples, each weighted by the power heuristic against
    /// the `glossy_samples` gather rays (Veach 1997, eq. 9.13 with sample counts).
    fn direct(&self, scene: &Scene, si: &SurfaceInteraction, bsdf: &Bsdf, wo: Vec3, sampler: &mut Sampler) -> Rgb {
        let counts = (self.pm.direct_samples as f32, self.pm.glossy_samples as f32);
        let mut sum = Rgb::ZERO;
        for _ in 0..self.pm.direct_samples {
            sum += direct_light(scene, si, bsdf, wo, sampler, counts);
        }
        sum * (1.0 / counts.0.max(1.0))
    }

    /// Final gathering: returns (indirect, the gather rays' MIS share of direct light).
    #[allow(clippy::too_many_arguments)]
    fn gather(
        &self,
        scene: &Scene,
        si: &SurfaceInteraction,
        bsdf: &Bsdf,
        wo: Vec3,
        segments: u32,
        sampler: &mut Sampler,
        nb: &mut Neighbours,
    ) -> (Rgb, Rgb) {
        let pm = self.pm;
        let (n_l, n_b) = (pm.direct_samples as f32, pm.glossy_samples as f32);
        let (mut indirect, mut direct) = (Rgb::ZERO, Rgb::ZERO);
        let pmf = scene.light_pmf();
        for _ in 0..pm.glossy_samples {
            let u_lobe = sampler.next_1d();
            let Some(bs) = bsdf.sample(wo, u_lobe, sampler.next_2d(), TransportMode::Radiance) else { continue };
            // Gathering estimates the smooth lobes only (the caller follows the delta ones):
            // a delta sample counts 0, which keeps the estimate of the smooth part unbiased.
            if bs.lobe.is_specular() {
                continue;
            }
            let mut beta = bs.weight;
            let mut ray = si.spawn_ray(si.frame.to_world(bs.wi));
            let mut seg = segments + 1;
            let mut specular = 0u32;
            loop {
                let Some(y) = scene.intersect(&ray) else {
                    // Environment light seen by the first gather segment: direct, MIS-weighted.
                    if specular == 0
                        && let Some(env) = scene.environment
                    {
                        let d = ray.d.normalize();
                        let light = &scene.lights[env as usize];
                        let (le, pdf) = light.environment_and_pdf(d);
                        let w = power_heuristic(n_b * bs.pdf, n_l * pmf * pdf);
                        direct += beta * le * w;
                    }
                    break;
                };
                if specular == 0
                    && let Some(li) = scene.shapes[y.shape as usize].light
                {
                    let le = emitted(scene, &y);
                    if !le.is_black() {
                        let p_l = pmf * scene.lights[li as usize].pdf_li(&scene.shapes, si.p, y.p, y.frame.n);
                        direct += beta * le * power_heuristic(n_b * bs.pdf, n_l * p_l);
                    }
                }
                let b = scene.bsdf(&y);
                let b = &*b;
                let wo_y = y.frame.to_local(y.wo);
                let (smooth, delta) = split_lobes(b, wo_y, sampler);
                if let Some(p_s) = smooth {
                    let l = self.global_radiance(&y, b, wo_y, pm.mc.max_depth.saturating_sub(seg), nb);
                    indirect += beta * l * (1.0 / p_s);
                    break;
                }
                if specular >= pm.max_specular_depth || seg + 1 >= pm.mc.max_depth {
                    break;
                }
                let Some(bs2) = delta.or_else(|| sample_delta(b, wo_y, sampler)) else { break };
                beta *= bs2.weight;
                specular += 1;
                seg += 1;
                ray = y.spawn_ray(y.frame.to_world(bs2.wi));
            }
        }
        let inv = 1.0 / n_b;
        (indirect * inv, direct * inv)
    }

    /// The global map's radiance estimate at a gather hit `y`, from photons of at most
    /// `max_segments` segments: from the precomputed irradiance (L = ρ/π E) where a point
    /// nearby agrees, else by the full k-nearest estimate.
    fn global_radiance(
        &self,
        y: &SurfaceInteraction,
        bsdf: &Bsdf,
        wo: Vec3,
        max_segments: u32,
        nb: &mut Neighbours,
    ) -> Rgb {
        if max_segments == 0 {
            return Rgb::ZERO;
        }
        let n = y.facing_normal();
        // The precomputed irradiance stands for the photons only where f_r is constant
        // (Lambertian); glossy surfaces take the full estimate with their f_r(ω_o, ω_p).
        if let Some(cache) = &self.maps.irradiance
            && DiffuseSides::of(bsdf).is_some()
            && let Some(e) = cache.lookup(y.p, n, max_segments, nb)
        {
            // f_r · E, with f_r = eval(ω_o, normal) (the cosine there is 1).
            let normal = Vec3::new(0.0, 0.0, if wo.z >= 0.0 { 1.0 } else { -1.0 });
            return bsdf.eval(wo, normal, TransportMode::Radiance) * e;
        }
        let q = Lookup { max_segments, ..self.maps.global_lookup };
        self.maps.global.radiance(y.p, n, &q, nb, |wp| f_r(bsdf, y, wo, wp))
    }
}
