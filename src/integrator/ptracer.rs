//! `ptracer`: light tracing (Mitsuba 3's particle tracer). Light paths leave the lights and
//! bounce as photons do (the photon walker, `photon::trace::walk`), and every vertex with a
//! non-delta lobe (smooth BSDFs, and rough glass, where photons are not stored) is connected
//! to the camera: a splat of Φ f(ω_o, ω_c) |cos θ| · W_e cos θ_c / d²
//! at the film position it projects to (Veach 1997, §10.2: the strategy with one camera
//! vertex). It finds what a path tracer cannot: caustics of point lights seen on diffuse
//! surfaces.
//!
//! ```xml
//! <integrator type="ptracer">
//!     <integer name="max_depth" value="-1"/>         <!-- segments, −1 unbounded -->
//!     <integer name="rr_depth" value="5"/>           <!-- photon segments before roulette -->
//!     <boolean name="hide_emitters" value="false"/>
//!     <integer name="samples_per_pass" value="1"/>   <!-- −1: every sample in one pass -->
//! </integrator>
//! ```
//!
//! A render of `spp` samples traces spp × W × H light paths, `samples_per_pass` × W × H per
//! pass (a stopped render keeps its whole passes; Mitsuba's default is one pass, foton's one
//! sample per pixel per pass). Light path n draws its random numbers from (seed, n) whatever
//! the passes, and the splats of a pass are added to the film in the order of the paths, so
//! the image does not depend on the thread count. Splats that are not finite are dropped
//! (and counted). Emitters seen directly come from one more
//! sample per light path: a light and a point on it chosen from the camera, as Mitsuba's
//! `sample_visible_emitters`; point, spot and directional lights cannot be seen. Where foton
//! differs from Mitsuba: lights are chosen in proportion to their power, and Russian roulette
//! is the photon walker's, q = min(1, max Φ′/max Φ) (Mitsuba: min(max Φ′ η², 0.95)).

use super::{Integrator, MonteCarlo, PassHook, RenderOptions, RenderResult, Snapshot};
use crate::bsdf::TransportMode;
use crate::film::SplatFilm;
use crate::geometry::{Ray, SurfaceInteraction};
use crate::math::{Rgb, Vec2};
use crate::photon::trace::{CHUNK, Stop, TraceSettings, light_distribution, shading_correction, walk};
use crate::props::{Props, SceneResult};
use crate::sampler::Sampler;
use crate::scene::Scene;
use rayon::prelude::*;
use std::sync::atomic::Ordering;

/// The sampler stream of the emitter seen from the camera for light path n is (seed, this, n);
/// photons use the stream above it, pixels the streams below.
const EMITTER_STREAM: u64 = u64::MAX - 1;

/// A film position and the value splatted there.
type Splat = (Vec2, Rgb);

/// The light tracer's settings.
#[derive(Clone, Copy, Debug)]
pub struct ParticleTracer {
    /// `max_depth`, `rr_depth`, `hide_emitters`.
    pub mc: MonteCarlo,
    /// Samples per pixel in each pass (`u32::MAX`: all in one).
    pub samples_per_pass: u32,
}

impl ParticleTracer {
    /// Reads the parameters of the module docs.
    pub fn from_props(props: &Props) -> SceneResult<ParticleTracer> {
        let mc = MonteCarlo::from_props(props)?;
        let n = props.get_count(("samples_per_pass", "samplesPerPass"), 1, -1, i64::from(u32::MAX - 1))?;
        if n == 0 {
            return Err(props.invalid("samples_per_pass", "must be −1 (one pass) or at least 1, not 0"));
        }
        Ok(ParticleTracer { mc, samples_per_pass: if n == -1 { u32::MAX } else { n as u32 } })
    }

    /// The splat of a light path's stop at `si` with flux `flux`, if the camera sees it.
    fn connect(scene: &Scene, si: &SurfaceInteraction, flux: Rgb) -> Option<Splat> {
        let camera = &scene.camera;
        let (pos, g) = camera.importance(si.p)?;
        let wc = (camera.origin - si.p).normalize();
        let bsdf = scene.bsdf(si);
        let (wo, wi) = (si.frame.to_local(si.wo), si.frame.to_local(wc));
        // f(ω_o, ω_c) |cos θ_c| of the adjoint BSDF, with the walker's shading-normal factor.
        let f = bsdf.eval(wo, wi, TransportMode::Importance);
        if f.is_black() {
            return None;
        }
        let f = f * shading_correction(si, wo, wc, wi)?;
        if scene.occluded(&si.spawn_ray_to(camera.origin, None)) {
            return None;
        }
        Some((pos, flux * f * g))
    }

    /// The splat of an emitter seen from the camera, for light path `n`: L_e W_e cos θ_c /
    /// (p_light p_ω) for a light and a direction sampled from the camera.
    fn visible_emitter(scene: &Scene, seed: u64, n: u64) -> Option<Splat> {
        let camera = &scene.camera;
        let mut sampler = Sampler::new(seed, EMITTER_STREAM, n);
        let (light, u_sel) = scene.pick_light(sampler.next_1d())?;
        let ls = light.sample_li(&scene.shapes, camera.origin, u_sel, sampler.next_2d())?;
        if ls.is_delta || ls.pdf.is_nan() || ls.pdf <= 0.0 || ls.li.is_black() {
            return None;
        }
        // A point on the light, or one along the direction to an environment, between the
        // clip planes (their geometric mean: within them for any direction in the view).
        let d = if ls.distance.is_finite() { ls.distance } else { (camera.near * camera.far).sqrt() };
        let (pos, g) = camera.importance(camera.origin + ls.wi * d)?;
        let ray = Ray {
            o: camera.origin,
            d: ls.wi,
            tmax: if ls.distance.is_finite() { d * (1.0 - 1e-4) } else { f32::INFINITY },
        };
        if scene.occluded(&ray) {
            return None;
        }
        // g holds W_e cos θ_c / d²; the sample's density is per solid angle.
        Some((pos, ls.li * (g * d * d / (scene.light_pmf() * ls.pdf))))
    }
}

impl Integrator for ParticleTracer {
    fn render(&self, scene: &Scene, opts: &RenderOptions) -> RenderResult {
        let (w, h) = (scene.film.width, scene.film.height);
        let pixels = u64::from(w) * u64::from(h);
        let mut film = SplatFilm::new(w, h, scene.film.filter);
        let dist = light_distribution(scene);
        let settings = TraceSettings {
            global: 0,
            caustic: 0,
            max_segments: self.mc.max_depth.saturating_sub(1),
            rr_depth: self.mc.rr_depth,
            seed: opts.seed,
        };
        let see_emitters = self.mc.max_depth > 0 && !self.mc.hide_emitters.hides();
        let (mut spp_done, mut paths, mut invalid) = (0u32, 0u64, 0u64);
        let bar = super::render::progress_bar(opts.progress, u64::from(opts.spp));
        while spp_done < opts.spp && !opts.cancel.load(Ordering::Relaxed) {
            let spp = self.samples_per_pass.min(opts.spp - spp_done);
            let (first, n) = (paths, pixels * u64::from(spp));
            let chunks: Option<Vec<(Vec<Splat>, u64)>> = (0..n.div_ceil(CHUNK) as usize)
                .into_par_iter()
                // One chunk per work item, so that a thread that runs out can take any left.
                .with_max_len(1)
                .map(|c| {
                    if opts.cancel.load(Ordering::Relaxed) {
                        return None;
                    }
                    let c = c as u64;
                    let range = first + c * CHUNK..first + ((c + 1) * CHUNK).min(n);
                    let (mut out, mut bad) = (Vec::new(), 0);
                    let mut keep = |splat: Option<Splat>| match splat {
                        Some(s) if s.1.is_finite() => out.push(s),
                        Some(_) => bad += 1,
                        None => {}
                    };
                    if see_emitters {
                        range.clone().for_each(|i| keep(Self::visible_emitter(scene, opts.seed, i)));
                    }
                    if let Some(dist) = &dist {
                        walk(scene, dist, &settings, true, range, false, |stop, _| {
                            if let Stop::Surface { si, flux, .. } | Stop::Glossy { si, flux } = stop {
                                keep(Self::connect(scene, si, flux));
                            }
                        });
                    }
                    Some((out, bad))
                })
                .collect();
            let Some(chunks) = chunks else { break };
            invalid += chunks.iter().map(|c| c.1).sum::<u64>();
            let splats: Vec<Vec<Splat>> = chunks.into_iter().map(|c| c.0).collect();
            film.add_all(&splats);
            spp_done += spp;
            paths += n;
            let image = || film.develop(1.0 / paths as f64);
            PassHook::call(opts.on_pass.as_ref(), &Snapshot { passes: spp_done, image: &image, exr: None });
            if let Some(b) = &bar {
                b.inc(u64::from(spp));
            }
        }
        if let Some(b) = bar {
            b.finish_and_clear();
        }
        let scale = if paths > 0 { 1.0 / paths as f64 } else { 0.0 };
        RenderResult {
            image: film.develop(scale),
            spp_done,
            invalid_samples: invalid,
            log: vec![format!("light paths: {paths}")],
            components: Vec::new(),
            passes: None,
            sppm: None,
        }
    }
}
