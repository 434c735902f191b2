//! `path`: unidirectional path tracing with next-event estimation and BSDF sampling combined by
//! multiple importance sampling (power heuristic), Russian roulette from `rr_depth`. Depth is
//! counted as Mitsuba counts it: `max_depth` = number of path segments (1 = emitters seen
//! directly, 2 = direct light, −1 = unbounded).
//!
//! ```xml
//! <integrator type="path">
//!     <integer name="max_depth" value="-1"/>       <!-- default −1 -->
//!     <integer name="rr_depth" value="5"/>         <!-- default 5 -->
//!     <boolean name="hide_emitters" value="false"/> <!-- default false -->
//! </integrator>
//! ```

use super::{Integrator, RenderOptions, RenderResult, SampleIntegrator, render_samples};
use crate::bsdf::Bsdf;
use crate::bsdf::TransportMode;
use crate::geometry::Ray;
use crate::geometry::SurfaceInteraction;
use crate::light::Light;
use crate::math::{Rgb, Vec3, power_heuristic};
use crate::props::{Props, SceneResult};
use crate::sampler::Sampler;
use crate::scene::Scene;

/// The path tracer's settings.
#[derive(Clone, Debug)]
pub struct PathIntegrator {
    /// Longest path in segments (`u32::MAX` for unbounded).
    pub max_depth: u32,
    /// Depth from which Russian roulette may end paths.
    pub rr_depth: u32,
    /// Do not show emitters seen directly by the camera.
    pub hide_emitters: bool,
}

impl PathIntegrator {
    /// Reads `max_depth`, `rr_depth`, `hide_emitters`.
    pub fn from_props(props: &Props) -> SceneResult<PathIntegrator> {
        let max_depth = props.get_int("max_depth", -1)?;
        let rr_depth = props.get_int("rr_depth", 5)?;
        let hide_emitters = props.get_bool("hide_emitters", false)?;
        if max_depth < -1 {
            return Err(props.invalid("max_depth", format!("must be −1 (unbounded) or ≥ 0, not {max_depth}")));
        }
        if !(1..=i64::from(u32::MAX)).contains(&rr_depth) {
            return Err(props.invalid("rr_depth", format!("must be positive, not {rr_depth}")));
        }
        let max_depth = if max_depth == -1 { u32::MAX } else { max_depth.min(i64::from(u32::MAX)) as u32 };
        Ok(PathIntegrator { max_depth, rr_depth: rr_depth as u32, hide_emitters })
    }
}

impl Integrator for PathIntegrator {
    fn render(&self, scene: &Scene, opts: &RenderOptions) -> RenderResult {
        render_samples(scene, opts, self)
    }
}

impl SampleIntegrator for PathIntegrator {
    fn li(&self, scene: &Scene, camera_ray: &Ray, sampler: &mut Sampler) -> Rgb {
        let mut l = Rgb::ZERO;
        if self.max_depth == 0 {
            return l;
        }
        let mut beta = Rgb::ONE;
        let mut eta = 1.0f32;
        let mut ray = *camera_ray;
        // Segments traced so far minus one: 0 at the first hit.
        let mut depth = 0u32;
        // The previous bounce: its pdf, whether it was a delta lobe, and where it started.
        let mut prev_pdf = 1.0f32;
        let mut prev_delta = true;
        let mut prev_p = ray.o;
        let pmf = scene.light_pmf();
        loop {
            let Some(si) = scene.intersect(&ray) else {
                // Escaped: the environment, weighted against the light sampler's density.
                if let Some(env) = scene.environment
                    && let Light::Constant { radiance } = &scene.lights[env as usize]
                    && !(self.hide_emitters && depth == 0)
                {
                    let w = if prev_delta { 1.0 } else { power_heuristic(prev_pdf, pmf * crate::math::INV_FOUR_PI) };
                    l += beta * *radiance * w;
                }
                break;
            };
            // Emission seen along the ray (front side only), MIS-weighted against NEE.
            if let Some(li) = scene.shapes[si.shape as usize].light
                && let light @ Light::Area { radiance, .. } = &scene.lights[li as usize]
                && si.frame.n.dot(si.wo) > 0.0
                && !(self.hide_emitters && depth == 0)
            {
                let w = if prev_delta {
                    1.0
                } else {
                    power_heuristic(prev_pdf, pmf * light.pdf_li(&scene.shapes, prev_p, si.p, si.frame.n))
                };
                l += beta * *radiance * w;
            }
            if depth + 1 >= self.max_depth {
                break;
            }
            let bsdf = scene.bsdf(&si);
            let wo = si.frame.to_local(si.wo);
            if bsdf.has_smooth_lobe() {
                l += beta * direct_light(scene, &si, bsdf, wo, sampler, (1.0, 1.0));
            }
            // BSDF sampling: β ← β f cos / p.
            let u_lobe = sampler.next_1d();
            let Some(bs) = bsdf.sample(wo, u_lobe, sampler.next_2d(), TransportMode::Radiance) else { break };
            let wi = si.frame.to_world(bs.wi);
            beta *= bs.weight;
            eta *= bs.eta;
            prev_pdf = bs.pdf;
            prev_delta = bs.lobe.is_specular();
            prev_p = si.p;
            ray = si.spawn_ray(wi);
            depth += 1;
            // Russian roulette: continue with q = min(max β · η², 0.95), as Mitsuba.
            let beta_max = beta.max_component();
            if beta_max <= 0.0 {
                break;
            }
            if depth >= self.rr_depth {
                let q = (beta_max * eta * eta).min(0.95);
                if sampler.next_1d() >= q {
                    break;
                }
                beta *= 1.0 / q;
            }
        }
        l
    }
}

/// Next-event estimation at `si`: one light sample, L_d = f cos L_e / p_light, weighted by the
/// power heuristic against BSDF sampling (delta lights get weight 1). `(n_l, n_b)` are the
/// numbers of light and BSDF samples taken at this point (Veach 1997, eq. 9.13 with counts):
/// (1, 1) for the path tracer.
pub(super) fn direct_light(
    scene: &Scene,
    si: &SurfaceInteraction,
    bsdf: &Bsdf,
    wo: Vec3,
    sampler: &mut Sampler,
    (n_l, n_b): (f32, f32),
) -> Rgb {
    let Some((light, u)) = scene.pick_light(sampler.next_1d()) else { return Rgb::ZERO };
    let u2 = sampler.next_2d();
    let Some(ls) = light.sample_li(&scene.shapes, si.p, u, u2) else { return Rgb::ZERO };
    let wi = si.frame.to_local(ls.wi);
    let f = bsdf.eval(wo, wi, TransportMode::Radiance);
    if f.is_black() || ls.pdf <= 0.0 || ls.li.is_black() {
        return Rgb::ZERO;
    }
    let shadow = if ls.distance.is_finite() { si.spawn_ray_to(ls.p, ls.n) } else { si.spawn_ray(ls.wi) };
    if scene.occluded(&shadow) {
        return Rgb::ZERO;
    }
    let p_light = scene.light_pmf() * ls.pdf;
    let w = if ls.is_delta { 1.0 } else { power_heuristic(n_l * p_light, n_b * bsdf.pdf(wo, wi)) };
    f * ls.li * (w / p_light)
}
