//! `path`: unidirectional path tracing with next-event estimation and BSDF sampling combined by
//! multiple importance sampling (power heuristic), Russian roulette from `rr_depth`. Depth is
//! counted as Mitsuba counts it: `max_depth` = number of path segments (1 = emitters seen
//! directly, 2 = direct light, −1 = unbounded).
//!
//! A tile's paths advance together (`li_batch`): one segment for all of them, rays and shadow
//! rays in packets, which pays on camera and shadow rays, whose neighbours go the same way.
//! The batch and the one-path loop run the same steps with the same random numbers.
//!
//! ```xml
//! <integrator type="path">
//!     <integer name="max_depth" value="-1"/>       <!-- default −1 -->
//!     <integer name="rr_depth" value="5"/>         <!-- default 5 -->
//!     <boolean name="hide_emitters" value="false"/> <!-- default false; see `HideEmitters` -->
//!     <boolean name="strict_normals" value="false"/> <!-- default false (Mitsuba 0.6) -->
//! </integrator>
//! ```
//!
//! `strict_normals` (Mitsuba 0.6's `strictNormals`) ends a path, or drops a light sample,
//! wherever a direction lies on different sides of the geometric and the shading normal: the
//! arriving ray, the light sample's direction and the sampled direction must each see the
//! same side of both. It keeps interpolated normals from leaking light through a surface.
//! Without it, as in Mitsuba 3, the shading normal alone decides.

use super::lanes::{Arrival, Bounce, BounceLight, LaneLight, Lanes, Surface};
use super::transport::{light_sample, radiance_roulette};
use super::{HideEmitters, Integrator, MonteCarlo, RenderOptions, RenderResult, SampleIntegrator, render_samples};
use crate::bsdf::TransportMode;
use crate::geometry::SurfaceInteraction;
use crate::geometry::{Hit, LANES, Ray, ShapeKind};
use crate::light::Light;
use crate::math::{Rgb, Vec2, Vec3, power_heuristic};
use crate::props::{Props, SceneResult};
use crate::sampler::Sampler;
use crate::scene::Scene;

/// The path tracer's settings.
#[derive(Clone, Debug)]
pub struct PathIntegrator {
    /// `max_depth`, `rr_depth`, `hide_emitters`.
    pub mc: MonteCarlo,
    /// Directions must lie on the same side of the geometric and the shading normal.
    pub strict_normals: bool,
}

impl PathIntegrator {
    /// Reads the [`MonteCarlo`] settings and `strict_normals`.
    pub fn from_props(props: &Props) -> SceneResult<PathIntegrator> {
        let mc = MonteCarlo::from_props(props)?;
        Ok(PathIntegrator { mc, strict_normals: props.get_bool("strict_normals", false)? })
    }
}

impl Integrator for PathIntegrator {
    fn render(&self, scene: &Scene, opts: &RenderOptions) -> RenderResult {
        render_samples(scene, opts, self)
    }
}

/// One path in flight: what the loop of [`PathIntegrator::bounce`] carries from one segment to
/// the next.
#[derive(Clone, Copy, Debug)]
struct PathState {
    /// The next segment's ray.
    ray: Ray,
    /// Radiance gathered so far.
    l: Rgb,
    /// Throughput β.
    beta: Rgb,
    /// Product of the relative IORs crossed (for Russian roulette).
    eta: f32,
    /// Segments traced so far minus one: 0 at the first hit.
    depth: u32,
    /// The previous bounce: its pdf, whether it was a delta lobe, and where it started.
    prev_pdf: f32,
    prev_delta: bool,
    prev_p: Vec3,
}

impl PathState {
    fn new(camera_ray: &Ray) -> PathState {
        PathState {
            ray: *camera_ray,
            l: Rgb::ZERO,
            beta: Rgb::ONE,
            eta: 1.0,
            depth: 0,
            prev_pdf: 1.0,
            prev_delta: true,
            prev_p: camera_ray.o,
        }
    }
}

/// A shadow ray of next-event estimation and what it adds to L when nothing blocks it.
#[derive(Clone, Copy, Debug)]
struct Shadow {
    ray: Ray,
    l: Rgb,
}

/// True when the world direction `d` lies strictly on the same side of the geometric and the
/// shading normal at `si` (Mitsuba 0.6's strict-normals test).
#[inline]
fn same_side(si: &SurfaceInteraction, d: Vec3) -> bool {
    si.ng.dot(d) * si.frame.n.dot(d) > 0.0
}

/// Paths whose bounces run phase by phase in `li_batch`: each phase is a loop over this many
/// independent paths, so the processor overlaps their long chains of dependent arithmetic.
const GROUP: usize = 64;

impl PathIntegrator {
    /// The path's current segment ends at `si` (`None`: it escaped): adds the emission seen
    /// there (or the environment's), MIS-weighted against next-event estimation. Returns
    /// whether the path scatters at `si`.
    fn arrive(&self, scene: &Scene, st: &mut PathState, si: Option<&SurfaceInteraction>) -> bool {
        let pmf = scene.light_pmf();
        let Some(si) = si else {
            // Escaped: the environment, weighted against the light sampler's density.
            if let Some(env) = scene.environment
                && !(self.mc.hide_emitters.hides() && st.depth == 0)
            {
                let light = &scene.lights[env as usize];
                let d = st.ray.d.normalize();
                let (le, pdf) = light.environment_and_pdf(d);
                let w = if st.prev_delta { 1.0 } else { power_heuristic(st.prev_pdf, pmf * pdf) };
                st.l += st.beta * le * w;
            }
            return false;
        };
        // Emission seen along the ray (front side only), MIS-weighted against NEE.
        if let Some(li) = scene.shapes[si.shape as usize].light
            && !(self.mc.hide_emitters.hides() && st.depth == 0)
            && let light = &scene.lights[li as usize]
            && let radiance = light.emitted(si.frame.n, si.wo)
            && !radiance.is_black()
        {
            let w = if st.prev_delta {
                1.0
            } else {
                power_heuristic(st.prev_pdf, pmf * light.pdf_li(&scene.shapes, st.prev_p, si.p, si.frame.n))
            };
            st.l += st.beta * radiance * w;
        }
        // With strict normals the arriving ray must see one side of both normals.
        st.depth + 1 < self.mc.max_depth && (!self.strict_normals || same_side(si, si.wo))
    }

    /// Next-event estimation at `si`: one light sample, as a shadow ray and what it adds to L
    /// when nothing blocks it.
    fn next_event(
        &self,
        scene: &Scene,
        st: &PathState,
        si: &SurfaceInteraction,
        sampler: &mut Sampler,
    ) -> Option<Shadow> {
        let bsdf = scene.bsdf(si);
        let bsdf = &*bsdf;
        if !bsdf.has_smooth_lobe() {
            return None;
        }
        let wo = si.frame.to_local(si.wo);
        let (ray, l) = light_sample(scene, si, bsdf, wo, sampler, (1.0, 1.0))?;
        if self.strict_normals && !same_side(si, ray.d) {
            return None;
        }
        Some(Shadow { ray, l: st.beta * l })
    }

    /// BSDF sampling of the next segment from `si`, and Russian roulette. Returns whether the
    /// path goes on.
    fn scatter(&self, scene: &Scene, st: &mut PathState, si: &SurfaceInteraction, sampler: &mut Sampler) -> bool {
        let bsdf = scene.bsdf(si);
        let bsdf = &*bsdf;
        let wo = si.frame.to_local(si.wo);
        // BSDF sampling: β ← β f cos / p.
        let u_lobe = sampler.next_1d();
        let Some(bs) = bsdf.sample(wo, u_lobe, sampler.next_2d(), TransportMode::Radiance) else { return false };
        let wi = si.frame.to_world(bs.wi);
        if self.strict_normals && !same_side(si, wi) {
            return false;
        }
        st.beta *= bs.weight;
        st.eta *= bs.eta;
        st.prev_pdf = bs.pdf;
        st.prev_delta = bs.lobe.is_specular();
        st.prev_p = si.p;
        st.ray = si.spawn_ray(wi);
        st.depth += 1;
        self.roulette(st, sampler)
    }

    /// Russian roulette after a bounce ([`radiance_roulette`]); returns whether the path goes on.
    fn roulette(&self, st: &mut PathState, sampler: &mut Sampler) -> bool {
        match radiance_roulette(st.beta, st.eta, st.depth, self.mc.rr_depth, sampler) {
            Some(inv_q) => {
                st.beta *= inv_q;
                true
            }
            None => false,
        }
    }
}

impl PathIntegrator {
    /// The path `st` arriving at `hit` on a triangle whose BSDF the lanes compute ([`Surface`]:
    /// Lambertian, also textured, plastic, rough plastic, rough metal, rough glass, mirror or
    /// glass), for [`Lanes`]; `None` where the hit is another kind of surface.
    fn lane_arrival<'s>(&self, scene: &'s Scene, st: &PathState, hit: &Hit) -> Option<Arrival<'s>> {
        let normals = scene.accel.mesh_vertex_normals(&scene.shapes, hit)?;
        let shape = &scene.shapes[hit.shape as usize];
        let ShapeKind::Mesh(mesh) = &shape.kind else { return None };
        let uv = || mesh.uv_at(hit.prim as usize, hit.b.x, hit.b.y);
        let surface = Surface::at(&scene.bsdfs[shape.bsdf as usize], uv)?;
        // As `arrive`: the shape's area light, unless hidden from the camera.
        let emitter = shape
            .light
            .and_then(|li| scene.lights[li as usize].area())
            .filter(|_| !(self.mc.hide_emitters.hides() && st.depth == 0))
            .map(|a| (a.radiance, shape.area()));
        let sign = if shape.flip_normals { -1.0 } else { 1.0 };
        Some(Arrival {
            d: st.ray.d,
            b: hit.b,
            slot: hit.slot,
            normals,
            sign,
            surface,
            emitter,
            beta: st.beta,
            prev_pdf: st.prev_pdf,
            prev_delta: st.prev_delta,
            prev_p: st.prev_p,
        })
    }

    /// The random numbers of a bounce off a smooth lobe (Lambertian, plastic, rough plastic,
    /// rough metal or rough glass) at `hit` for [`Lanes`], drawn in the order in which `next_event` and
    /// `scatter` draw them, and its light: a triangle of an emitting mesh or a sphere light
    /// seen from outside for the lanes to sample; for other lights the light sample is left
    /// to [`Deferred`], which the lanes weigh and aim their shadow ray at.
    fn smooth_bounce(scene: &Scene, hit: &Hit, sampler: &mut Sampler) -> (Bounce, Option<Deferred>) {
        let Some((index, u_sel)) = scene.pick_light_index(sampler.next_1d()) else {
            unreachable!("lanes need a light")
        };
        let light = &scene.lights[index];
        let u_light = sampler.next_2d();
        let u_lobe = sampler.next_1d(); // the plastics' and rough glass's lobe choice
        let u_bsdf = sampler.next_2d();
        let p = scene.accel.mesh_hit_point(hit);
        let in_lanes = light.area().and_then(|a| {
            let shape = &scene.shapes[a.shape as usize];
            if let Some(tri) = shape.emitter_triangle(u_sel) {
                return Some(BounceLight::Triangle(tri, a.radiance));
            }
            // As `Area::sample_li`: over the cone where the hit point is outside the sphere.
            match shape.kind {
                ShapeKind::Sphere { center, radius } if shape.cone_pdf(p).is_some() => {
                    Some(BounceLight::Sphere { center, radius, radiance: a.radiance })
                }
                _ => None,
            }
        });
        let deferred = in_lanes.is_none().then(|| {
            if let Light::EnvMap(env) = light {
                env.prefetch_guide(u_light);
            }
            Deferred { light: index, u_sel, u: u_light, p }
        });
        (Bounce { light: in_lanes.unwrap_or(BounceLight::None), u_light, u_lobe, u_bsdf }, deferred)
    }
}

/// A light sample of a lane's bounce that `smooth_bounce` leaves for after the group's
/// arrivals: the light, its u and the hit point. Drawn then, the environment map's samples
/// find the rows they need in the cache, asked for in stages ([`Deferred::prefetch`]) so that
/// the loads of the group's samples overlap.
#[derive(Clone, Copy, Debug)]
struct Deferred {
    light: usize,
    u_sel: f32,
    u: Vec2,
    p: Vec3,
}

impl Deferred {
    /// The second of the environment map's stages (`smooth_bounce` asks for the first).
    fn prefetch(&self, scene: &Scene) {
        if let Light::EnvMap(env) = &scene.lights[self.light] {
            env.prefetch_texels(self.u);
        }
    }

    /// The light sample (`Light::sample_li` at the hit point).
    fn draw(&self, scene: &Scene) -> BounceLight {
        let light = &scene.lights[self.light];
        light.sample_li(&scene.shapes, self.p, self.u_sel, self.u).map_or(BounceLight::None, BounceLight::Drawn)
    }
}

impl SampleIntegrator for PathIntegrator {
    fn li(&self, scene: &Scene, camera_ray: &Ray, sampler: &mut Sampler) -> Rgb {
        let mut st = PathState::new(camera_ray);
        if self.mc.max_depth == 0 {
            return st.l;
        }
        loop {
            let si = if st.depth == 0 {
                let first = scene.accel.intersect(&scene.shapes, &st.ray);
                let (ray, hit) = self.mc.hide_emitters.camera_hit(scene, st.ray, first);
                st.ray = ray;
                hit.map(|h| scene.accel.interaction(&scene.shapes, &st.ray, &h))
            } else {
                scene.intersect(&st.ray)
            };
            if !self.arrive(scene, &mut st, si.as_ref()) {
                return st.l;
            }
            let Some(si) = si else { return st.l };
            if let Some(s) = self.next_event(scene, &st, &si, sampler)
                && !scene.occluded(&s.ray)
            {
                st.l += s.l;
            }
            if !self.scatter(scene, &mut st, &si, sampler) {
                return st.l;
            }
        }
    }

    /// The paths of all `rays` advance together, one segment at a time, in groups of
    /// `GROUP` (64): their rays are traced in packets of [`LANES`]; then each step of the bounce
    /// (arrival, next-event estimation, scattering) runs for the whole group before the next;
    /// then the group's shadow rays are traced in packets. The same estimator as `li`, with
    /// the same random numbers in the same order for each path.
    fn li_batch(&self, scene: &Scene, rays: &[Ray], samplers: &mut [Sampler], out: &mut [Rgb]) {
        // The buffers live on in the thread: allocating them per tile and pass made the kernel
        // map and zero fresh pages all the time (a tenth of the render in system time).
        thread_local! {
            static SCRATCH: std::cell::RefCell<Scratch> = std::cell::RefCell::default();
        }
        SCRATCH.with_borrow_mut(|scratch| self.trace_batch(scene, rays, samplers, out, scratch));
    }
}

/// Where a ray starts and where it goes, coarsely: the octant of its direction (the signs of
/// its components) and the octant of the scene around `centre` that holds its origin.
/// Grouping rays by it before they are cut into packets makes a packet's rays start near each
/// other and head the same way, as production renderers sort their rays (Eisenacher et al.
/// 2013, "Sorted deferred shading for production path tracing"): on cornell-diffuse, 27 %
/// fewer triangle tests per packet.
#[inline]
fn coherence_key(ray: &Ray, centre: Vec3) -> u8 {
    let bit = |on: bool, k: u8| u8::from(on) << k;
    bit(ray.d.x < 0.0, 0)
        | bit(ray.d.y < 0.0, 1)
        | bit(ray.d.z < 0.0, 2)
        | bit(ray.o.x < centre.x, 3)
        | bit(ray.o.y < centre.y, 4)
        | bit(ray.o.z < centre.z, 5)
}

/// `items` ordered by their `keys` (< 64) into `out`: a counting sort, stable, so the order
/// is the same on every run. Each path keeps its own random numbers, so the order changes
/// which paths share a packet, never what a path computes.
fn sort_by_key(items: &[u32], keys: &[u8], out: &mut Vec<u32>) {
    let mut start = [0u32; 64];
    for &k in keys {
        start[k as usize] += 1;
    }
    let mut sum = 0;
    for s in &mut start {
        (*s, sum) = (sum, sum + *s);
    }
    out.clear();
    out.resize(items.len(), 0);
    for (&i, &k) in items.iter().zip(keys) {
        out[start[k as usize] as usize] = i;
        start[k as usize] += 1;
    }
}

/// The reusable buffers of [`PathIntegrator::trace_batch`].
#[derive(Default)]
struct Scratch {
    paths: Vec<PathState>,
    alive: Vec<u32>,
    next: Vec<u32>,
    /// The [`coherence_key`] of each path in `next`.
    keys: Vec<u8>,
    scattering: Vec<(u32, SurfaceInteraction)>,
    /// The paths in `lanes`, and whether each goes on after its arrival.
    diffuse: Vec<(u32, bool)>,
    /// The light samples left to draw after the group's arrivals, and the lane of each.
    deferred_lights: Vec<(usize, Deferred)>,
    lanes: Lanes<{ GROUP / 16 }>,
    /// The group's shadow rays, traced straight from here in packets, and for each its path
    /// and what it adds to L when unblocked.
    shadow_rays: Vec<Ray>,
    shadow_l: Vec<(u32, Rgb)>,
}

impl PathIntegrator {
    /// [`SampleIntegrator::li_batch`] with its buffers.
    fn trace_batch(
        &self,
        scene: &Scene,
        rays: &[Ray],
        samplers: &mut [Sampler],
        out: &mut [Rgb],
        scratch: &mut Scratch,
    ) {
        let Scratch { paths, alive, next, keys, scattering, diffuse, deferred_lights, lanes, shadow_rays, shadow_l } =
            scratch;
        let centre = scene.accel.bounds().center();
        // Bounces off the lanes' BSDFs go to `lanes`, whose light samples need a light to pick
        // (and which know one normal only).
        let lanes_on = !scene.lights.is_empty() && super::lanes::available(&scene.accel) && !self.strict_normals;
        // An emitting mesh as the only light: the lanes draw and pick the light samples themselves.
        let lane_light = if lanes_on { LaneLight::of(scene) } else { None };
        paths.clear();
        paths.extend(rays.iter().map(PathState::new));
        alive.clear();
        if self.mc.max_depth > 0 {
            alive.extend(0..rays.len() as u32);
        }
        let mut packet = [Ray::new(Vec3::ZERO, Vec3::Z); LANES];
        let mut hits = [None; GROUP];
        // The first round traces the camera rays, and its shadow rays start where they hit.
        let mut camera_rays = true;
        while !alive.is_empty() {
            next.clear();
            keys.clear();
            for group in alive.chunks(GROUP) {
                for (part, hits) in group.chunks(LANES).zip(hits.chunks_mut(LANES)) {
                    for (r, &i) in packet.iter_mut().zip(part) {
                        *r = paths[i as usize].ray;
                    }
                    let n = part.len();
                    scene.accel.intersect_rays(&scene.shapes, &packet[..n], &mut hits[..n], camera_rays);
                }
                if self.mc.hide_emitters == HideEmitters::Shape {
                    for (&i, hit) in group.iter().zip(hits.iter_mut()) {
                        let st = &mut paths[i as usize];
                        if st.depth == 0 {
                            (st.ray, *hit) = self.mc.hide_emitters.camera_hit(scene, st.ray, *hit);
                        }
                    }
                }
                scattering.clear();
                diffuse.clear();
                deferred_lights.clear();
                shadow_rays.clear();
                shadow_l.clear();
                for (&i, hit) in group.iter().zip(&hits) {
                    let st = &mut paths[i as usize];
                    if lanes_on
                        && let Some(h) = hit
                        && let Some(arrival) = self.lane_arrival(scene, st, h)
                    {
                        let j = diffuse.len();
                        lanes.arrive(j, &arrival);
                        // As `arrive`: the path scatters if it may have another segment.
                        let goes_on = st.depth + 1 < self.mc.max_depth;
                        if goes_on && lane_light.is_some() {
                            lanes.sampler(j, &samplers[i as usize]);
                        } else if goes_on && arrival.surface.is_delta() {
                            // `scatter` draws the lobe choice (which glass reads) and a 2D sample.
                            let sampler = &mut samplers[i as usize];
                            let (u_lobe, _u) = (sampler.next_1d(), sampler.next_2d());
                            lanes.bounce(j, &Bounce::delta(u_lobe));
                        } else if goes_on {
                            let (bounce, deferred) = Self::smooth_bounce(scene, h, &mut samplers[i as usize]);
                            lanes.bounce(j, &bounce);
                            if let Some(d) = deferred {
                                deferred_lights.push((j, d));
                            }
                        }
                        diffuse.push((i, goes_on));
                        continue;
                    }
                    let si = hit.as_ref().map(|h| scene.accel.interaction(&scene.shapes, &st.ray, h));
                    if self.arrive(scene, st, si.as_ref())
                        && let Some(si) = si
                    {
                        scattering.push((i, si));
                    }
                }
                for (_, d) in deferred_lights.iter() {
                    d.prefetch(scene);
                }
                for (j, d) in deferred_lights.iter() {
                    lanes.light(*j, &d.draw(scene));
                }
                if !diffuse.is_empty() {
                    lanes.run(diffuse.len(), scene.light_pmf(), lane_light.as_ref(), scene.accel.triangle_floats());
                }
                for (j, &(i, goes_on)) in diffuse.iter().enumerate() {
                    let out = lanes.outcome(j);
                    let (st, sampler) = (&mut paths[i as usize], &mut samplers[i as usize]);
                    if let Some(le) = out.emitted {
                        st.l += le;
                    }
                    if !goes_on {
                        continue;
                    }
                    if lane_light.is_some() {
                        *sampler = lanes.sampler_after(j);
                    }
                    if let Some((ray, l)) = out.shadow {
                        shadow_rays.push(ray);
                        shadow_l.push((i, l));
                    }
                    if let Some(bs) = out.next {
                        // As `scatter` does.
                        st.beta = bs.beta;
                        st.eta *= bs.eta;
                        st.prev_pdf = bs.pdf;
                        st.prev_delta = bs.delta;
                        st.prev_p = out.p;
                        st.ray = bs.ray;
                        st.depth += 1;
                        if self.roulette(st, sampler) {
                            next.push(i);
                            keys.push(coherence_key(&st.ray, centre));
                        }
                    }
                }
                for (i, si) in scattering.iter() {
                    let (st, sampler) = (&paths[*i as usize], &mut samplers[*i as usize]);
                    if let Some(s) = self.next_event(scene, st, si, sampler) {
                        shadow_rays.push(s.ray);
                        shadow_l.push((*i, s.l));
                    }
                }
                for (i, si) in scattering.iter() {
                    let st = &mut paths[*i as usize];
                    if self.scatter(scene, st, si, &mut samplers[*i as usize]) {
                        next.push(*i);
                        keys.push(coherence_key(&st.ray, centre));
                    }
                }
                for (rays, part) in shadow_rays.chunks(LANES).zip(shadow_l.chunks(LANES)) {
                    let blocked = scene.accel.occluded_rays(&scene.shapes, rays, camera_rays);
                    for (k, (i, l)) in part.iter().enumerate() {
                        if blocked & (1 << k) == 0 {
                            paths[*i as usize].l += *l;
                        }
                    }
                }
            }
            sort_by_key(next, keys, alive);
            camera_rays = false;
        }
        for (o, p) in out.iter_mut().zip(paths.iter()) {
            *o = p.l;
        }
    }
}
