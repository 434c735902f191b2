//! `sppm`: stochastic progressive photon mapping (Hachisuka & Jensen 2009). Each pass traces
//! one camera path per pixel to its *visible point*, the first surface with a smooth (diffuse
//! or glossy) lobe, through any chain of specular bounces; adds the emission seen on the way
//! and direct light by one light sample at the visible point; then gathers the photons of the
//! pass's own photon map that lie within the pixel's radius r. With M photons found there,
//! carrying Φ = β Σ f_r(ω_o, ω_p) Φ_p, the pixel's statistics shrink (Hachisuka & Jensen,
//! eqs. 6–8 with Knaus & Zwicker's α):
//!
//!   N ← N + αM,   r² ← r² (N + αM) / (N + M),   τ ← (τ + Φ) r²_new / r²_old,
//!
//! and after P passes of `photon_count` photons each the pixel is
//! L = (Σ direct) / P + τ / (π r² P · photon_count). As r shrinks the bias of the density
//! estimate goes to zero while its variance stays bounded: the image converges to the right
//! answer, which a photon map of any fixed size does not.
//!
//! ```xml
//! <integrator type="sppm">
//!     <integer name="photon_count" value="250000"/>  <!-- photons emitted per pass; photonCount -->
//!     <float name="initial_radius" value="0"/>       <!-- world units, 0: a pixel footprint; initialRadius -->
//!     <float name="alpha" value="0.7"/>              <!-- in (0, 1]; the share of new photons kept -->
//!     <integer name="granularity" value="0"/>        <!-- photons per parallel work item, 0: 4096 -->
//!     <integer name="max_depth" value="-1"/>         <!-- segments light → camera; maxDepth -->
//!     <integer name="rr_depth" value="5"/>           <!-- rrDepth -->
//!     <boolean name="hide_emitters" value="false"/>  <!-- hideEmitters -->
//!     <integer name="max_passes" value="-1"/>        <!-- −1: as many as --spp; maxPasses -->
//!     <string name="lookup" value="grid"/>           <!-- grid | kdtree (foton) -->
//! </integrator>
//! ```
//! Every name may also be written in Mitsuba 0.6's camelCase. A render runs one pass per sample
//! per pixel (`--spp`, or the scene's sampler), at most `max_passes`, and stops early at
//! `--time-limit` or Ctrl-C with the passes it finished.
//!
//! **Glossy surfaces** get visible points and photon estimates, as in Mitsuba 0.6 (and as in
//! `photonmapper`, which stores photons on the same surfaces); pbrt-v4 instead follows glossy
//! bounces by BSDF sampling and makes visible points on diffuse surfaces only. Both converge
//! to the same image; foton keeps one rule for where light is estimated from photons, so that
//! its photon integrators agree on every surface, and it makes caustics seen on glossy
//! surfaces (rough metal under glass) a density estimate rather than a path-traced one. The
//! price is blur on sharp glossy reflections while r is large: the estimate averages f_r over
//! the photons' directions within r, which shrinks with r.
//!
//! **Photons** are those of `photon::trace::walk`: photon i of pass j draws its random numbers
//! from (seed, j · 2³² + i); photons of one segment (direct light) are not kept, since light
//! sampling at the visible point counts it. Camera sample j of pixel p draws from (seed, p, j),
//! at a film position distributed as the film's reconstruction filter (filter importance
//! sampling, weight 1). Each pixel's statistics change only in its own pass of the loop over
//! pixels, and the photons of a pass are kept in photon order, so the image is bitwise the same
//! for any thread count and any `granularity`.
//!
//! **Lookups**: `grid` (default) hashes the photons into cubes of side 2 r_m (r_m: the pixels'
//! median radius), so a query of that radius visits at most 8 cells; `kdtree` balances them into
//! foton's left-balanced kd-tree and descends it with a fixed radius. BENCHMARKS.md compares
//! the two.

use super::photonmapper::{F_R_MIN_COS, f_r, sample_delta, split_lobes};
use super::transport::{direct_light, emitted, environment, radiance_roulette};
use super::{Integrator, MonteCarlo, PassHook, RenderOptions, RenderResult, Resume, Snapshot, SppmState, pass_message};
use crate::bsdf::DiffuseSides;
use crate::geometry::SurfaceInteraction;
use crate::image::Image;
use crate::math::{PI, Rgb, Vec2, Vec3};
use crate::photon::trace::{CHUNK, MAX_SEGMENTS, PASS_PHOTONS, TraceSettings, light_distribution, pass_photons, walk};
use crate::photon::{HashGrid, KdTree, Photon};
use crate::props::{Props, SceneResult};
use crate::sampler::Sampler;
use crate::scene::Scene;
use rayon::prelude::*;
use std::sync::atomic::Ordering;
use std::time::Instant;

/// The structure the photons of a pass are looked up in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PhotonLookup {
    /// A hashed grid of cells two radii wide.
    Grid,
    /// The left-balanced kd-tree.
    KdTree,
}

impl PhotonLookup {
    /// Reads the `lookup` parameter: `grid` (the default) or `kdtree`.
    pub fn from_props(props: &Props) -> SceneResult<PhotonLookup> {
        match props.get_string("lookup", "grid")?.as_str() {
            "grid" => Ok(PhotonLookup::Grid),
            "kdtree" => Ok(PhotonLookup::KdTree),
            other => Err(props.error("lookup", format!("unknown lookup '{other}' (use grid or kdtree)"))),
        }
    }
}

/// The progressive photon mapper's settings.
#[derive(Clone, Copy, Debug)]
pub struct Sppm {
    /// Photons emitted per pass.
    pub photon_count: u64,
    /// The radius every pixel starts with (world units; 0: from the scene and the film).
    pub initial_radius: f32,
    /// The share α of a pass's photons that the statistics keep.
    pub alpha: f32,
    /// Photons per parallel work item.
    pub granularity: u64,
    /// `max_depth`, `rr_depth`, `hide_emitters`.
    pub mc: MonteCarlo,
    /// Most passes (`u32::MAX`: as many as samples per pixel).
    pub max_passes: u32,
    /// Where photons are looked up.
    pub lookup: PhotonLookup,
}

impl Default for Sppm {
    fn default() -> Sppm {
        Sppm {
            photon_count: 250_000,
            initial_radius: 0.0,
            alpha: 0.7,
            granularity: CHUNK,
            mc: MonteCarlo::default(),
            max_passes: u32::MAX,
            lookup: PhotonLookup::Grid,
        }
    }
}

impl Sppm {
    /// Reads the parameters of the module docs.
    pub fn from_props(props: &Props) -> SceneResult<Sppm> {
        let d = Sppm::default();
        let photon_count =
            props.get_count(("photon_count", "photonCount"), d.photon_count as i64, 1, PASS_PHOTONS as i64)? as u64;
        let radius_name = props.either("initial_radius", "initialRadius")?;
        let initial_radius = props.get_float(radius_name, 0.0)?;
        if !(initial_radius >= 0.0 && initial_radius.is_finite()) {
            return Err(props.invalid(radius_name, format!("must be 0 (chosen) or positive, not {initial_radius}")));
        }
        let alpha = props.get_float("alpha", d.alpha)?;
        if !(alpha > 0.0 && alpha <= 1.0) {
            return Err(props.invalid("alpha", format!("must lie in (0, 1], not {alpha}")));
        }
        let granularity = props.get_int("granularity", 0)?;
        if !(0..=1 << 24).contains(&granularity) {
            return Err(props.invalid("granularity", format!("must be between 0 and {}, not {granularity}", 1 << 24)));
        }
        let granularity = granularity as u64;
        let mc = MonteCarlo::from_props(props)?;
        let max_passes = props.get_count(("max_passes", "maxPasses"), -1, -1, i64::from(u32::MAX - 1))?;
        if max_passes == 0 {
            return Err(
                props.invalid(props.either("max_passes", "maxPasses")?, "must be −1 (unbounded) or at least 1, not 0")
            );
        }
        let lookup = PhotonLookup::from_props(props)?;
        Ok(Sppm {
            photon_count,
            initial_radius,
            alpha,
            granularity: if granularity == 0 { CHUNK } else { granularity },
            mc,
            max_passes: if max_passes == -1 { u32::MAX } else { max_passes as u32 },
            lookup,
        })
    }

    /// The radius every pixel starts with: `initial_radius`, or else [`FOOTPRINTS`] times the
    /// median footprint of a pixel (below), or where the camera sees no surface, 5 × the
    /// scene's bounding radius over the film's larger side (Mitsuba 0.6's choice).
    #[must_use]
    pub fn first_radius(&self, scene: &Scene) -> f32 {
        if self.initial_radius > 0.0 {
            return self.initial_radius;
        }
        median_footprint(scene).map_or_else(
            || 5.0 * scene.bounds().bounding_sphere().1 / scene.film.width.max(scene.film.height) as f32,
            |f| FOOTPRINTS * f,
        )
    }
}

/// The radius chosen for `initial_radius` 0, in pixel footprints.
pub const FOOTPRINTS: f32 = 1.0;

/// A pixel's footprint: the median, over a grid of at most 64 × 64 pixels, of the distance
/// between the first surface points that the centres of a pixel and of its right and lower
/// neighbours see (the larger of the two), over the pixels where all three see one; `None`
/// where none does. The median keeps the jumps at silhouettes out.
#[must_use]
pub fn median_footprint(scene: &Scene) -> Option<f32> {
    let (w, h) = (scene.film.width, scene.film.height);
    let point = |x: u32, y: u32| {
        let ray = scene.camera.ray(Vec2::new(x as f32 + 0.5, y as f32 + 0.5));
        scene.intersect(&ray).map(|si| si.p)
    };
    let step = |n: u32| (n / 64).max(1);
    let mut sizes: Vec<f32> = (0..h.saturating_sub(1))
        .step_by(step(h) as usize)
        .flat_map(|y| (0..w.saturating_sub(1)).step_by(step(w) as usize).map(move |x| (x, y)))
        .filter_map(|(x, y)| {
            let p = point(x, y)?;
            let d = (p - point(x + 1, y)?).length().max((p - point(x, y + 1)?).length());
            (d > 0.0 && d.is_finite()).then_some(d)
        })
        .collect();
    if sizes.is_empty() {
        return None;
    }
    let mid = sizes.len() / 2;
    Some(*sizes.select_nth_unstable_by(mid, f32::total_cmp).1)
}

/// The median of the pixels' radii (positive: a radius never reaches 0).
pub(super) fn median_radius(stats: &[PixelStats]) -> f32 {
    let mut r2: Vec<f32> = stats.iter().map(|s| s.r2).collect();
    if r2.is_empty() {
        return 1.0;
    }
    let mid = r2.len() / 2;
    r2.select_nth_unstable_by(mid, f32::total_cmp).1.sqrt().max(f32::MIN_POSITIVE)
}

/// What a pixel has gathered over the passes so far.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PixelStats {
    /// N: the photons kept.
    pub n: f32,
    /// r².
    pub r2: f32,
    /// τ: the flux gathered within r (× photons per pass).
    pub tau: [f64; 3],
    /// Σ over passes of the emission and direct light seen.
    pub direct: [f64; 3],
}

/// A pass's photons in the structure chosen for them.
pub(super) struct PassPhotons {
    lookup: PhotonLookup,
    /// The photons as traced (the grid copies them; the tree takes them).
    traced: Vec<Photon>,
    grid: HashGrid<Photon>,
    tree: KdTree<Photon>,
}

impl PassPhotons {
    pub(super) fn new(lookup: PhotonLookup) -> PassPhotons {
        PassPhotons { lookup, traced: Vec::new(), grid: HashGrid::default(), tree: KdTree::build(Vec::new()) }
    }

    /// Traces the photons of pass `pass` that have more than one segment, in photon order, in
    /// work items of `granularity` photons; false when the render was cancelled meanwhile.
    pub(super) fn trace(
        &mut self,
        chunks: &mut Vec<Chunk>,
        (sppm, scene, opts): (&Sppm, &Scene, &RenderOptions),
        pass: u32,
    ) -> bool {
        if self.lookup == PhotonLookup::KdTree {
            // The last pass's tree gives back its memory.
            self.traced = std::mem::replace(&mut self.tree, KdTree::build(Vec::new())).into_points();
        }
        let Some(dist) = light_distribution(scene) else {
            self.traced.clear();
            return true;
        };
        let settings = TraceSettings {
            global: 0,
            caustic: 0,
            // A visible point is at least one segment from the camera.
            max_segments: sppm.mc.max_depth.saturating_sub(1),
            rr_depth: sppm.mc.rr_depth,
            seed: opts.seed,
        };
        let (count, granularity) = (sppm.photon_count, sppm.granularity);
        chunks.resize_with(count.div_ceil(granularity) as usize, Chunk::default);
        // A chunk per work item, so that a thread that runs out can take any chunk left.
        let done = chunks.par_iter_mut().enumerate().with_max_len(1).all(|(c, chunk)| {
            if opts.cancel.load(Ordering::Relaxed) {
                return false;
            }
            let c = c as u64;
            let range = c * granularity..((c + 1) * granularity).min(count);
            chunk.found.clear();
            walk(scene, &dist, &settings, true, pass_photons(pass, range.clone()), true, |stop, i| {
                if let Some(photon) = stop.photon().filter(|p| p.segments >= 2) {
                    chunk.found.push(((i - range.start) as u32, photon));
                }
            });
            chunk.sort(range.end - range.start);
            true
        });
        if done {
            // The work items' photons one after the other, each item's copied in parallel
            // into the memory of the last pass's.
            let total = chunks.iter().map(|c| c.photons.len()).sum();
            self.traced.truncate(total);
            if let Some(&any) = chunks.iter().find_map(|c| c.photons.first()) {
                self.traced.resize(total, any);
            }
            let mut rest = &mut self.traced[..];
            let mut parts = Vec::with_capacity(chunks.len());
            for c in chunks.iter() {
                let (part, after) = rest.split_at_mut(c.photons.len());
                parts.push((part, &c.photons));
                rest = after;
            }
            parts.into_par_iter().for_each(|(part, photons)| part.copy_from_slice(photons));
        }
        done
    }

    /// Puts the traced photons into the lookup structure; a grid's cells are 2 `radius` wide.
    pub(super) fn build(&mut self, radius: f32) {
        match self.lookup {
            PhotonLookup::Grid => self.grid.rebuild(&self.traced, 2.0 * radius),
            PhotonLookup::KdTree => self.tree = KdTree::build(std::mem::take(&mut self.traced)),
        }
    }

    fn within(&self, x: Vec3, r2: f32, each: impl FnMut(&Photon, f32)) {
        match self.lookup {
            PhotonLookup::Grid => self.grid.within(x, r2, each),
            PhotonLookup::KdTree => self.tree.within(x, r2, each),
        }
    }
}

/// One work item's photons: as the walk found them, with their numbers from the item's first,
/// and in the order of their numbers.
#[derive(Default)]
pub(super) struct Chunk {
    found: Vec<(u32, Photon)>,
    starts: Vec<u32>,
    photons: Vec<Photon>,
}

impl Chunk {
    /// Puts the photons found by the walk of `count` photons into `photons` in the order of
    /// their numbers, each one's in the order of its segments: a counting sort by number,
    /// stable, since the walk finds each photon's stops in the order of its segments.
    fn sort(&mut self, count: u64) {
        let Chunk { found, starts, photons } = self;
        starts.clear();
        starts.resize(count as usize + 1, 0);
        for &(i, _) in found.iter() {
            starts[i as usize + 1] += 1;
        }
        for i in 0..count as usize {
            starts[i + 1] += starts[i];
        }
        photons.clear();
        let Some(&(_, any)) = found.first() else { return };
        photons.resize(found.len(), any);
        for &(i, p) in found.iter() {
            let at = &mut starts[i as usize];
            photons[*at as usize] = p;
            *at += 1;
        }
    }
}

/// The photons of the pass being gathered and of the pass after it, traced and put into their
/// lookup structure beside that gathering, so that neither thread waits for the other at the
/// end of a phase. Both are kept from pass to pass, each pass filling the memory of the one
/// two before it, so the heap holds two passes' photons however many passes run; the two
/// take turns with the work items' buffers, since one pass's photons are traced at a time.
pub(super) struct PhotonPasses {
    now: PassPhotons,
    ahead: PassPhotons,
    chunks: Vec<Chunk>,
    /// The pass (from 0) whose photons `ahead` holds, and the cell radius of their lookup
    /// structure.
    ahead_of: Option<(u32, f32)>,
    /// Seconds spent tracing photons and building their lookup structures, beside the
    /// gathering or not.
    pub(super) seconds: [f64; 2],
}

impl PhotonPasses {
    pub(super) fn new(lookup: PhotonLookup) -> PhotonPasses {
        PhotonPasses {
            now: PassPhotons::new(lookup),
            ahead: PassPhotons::new(lookup),
            chunks: Vec::new(),
            ahead_of: None,
            seconds: [0.0; 2],
        }
    }

    /// Readies pass `pass`'s photons (from 0) in a lookup structure of cells 2 `radius` wide:
    /// those readied beside the last gathering, or traced now; false when cancelled.
    pub(super) fn ready(&mut self, sppm: &Sppm, scene: &Scene, opts: &RenderOptions, pass: u32, radius: f32) -> bool {
        let built = match self.ahead_of.take() {
            Some((p, built)) if p == pass => {
                std::mem::swap(&mut self.now, &mut self.ahead);
                Some(built)
            }
            _ => {
                let t0 = Instant::now();
                let traced = self.now.trace(&mut self.chunks, (sppm, scene, opts), pass);
                self.seconds[0] += t0.elapsed().as_secs_f64();
                if !traced {
                    return false;
                }
                None
            }
        };
        if built != Some(radius) {
            let t0 = Instant::now();
            self.now.build(radius);
            self.seconds[1] += t0.elapsed().as_secs_f64();
        }
        true
    }

    /// Runs `gather` on the photons readied and, where `ahead` is given, beside it traces the
    /// photons of pass `pass + 1` and puts them into a lookup structure of cells 2 r wide,
    /// r = `ahead()`. Returns what `gather` gave, and r where the next pass's photons were
    /// readied (not where cancelled).
    pub(super) fn gather_beside<R: Send>(
        &mut self,
        (sppm, scene, opts): (&Sppm, &Scene, &RenderOptions),
        pass: u32,
        ahead: Option<impl FnOnce() -> f32 + Send>,
        gather: impl FnOnce(&PassPhotons) -> R + Send,
    ) -> (R, Option<f32>) {
        let PhotonPasses { now, ahead: next, chunks, seconds, .. } = self;
        let (r, readied) = rayon::join(
            || gather(now),
            || {
                let radius = ahead?;
                let t0 = Instant::now();
                let traced = next.trace(chunks, (sppm, scene, opts), pass + 1);
                let t1 = Instant::now();
                seconds[0] += (t1 - t0).as_secs_f64();
                if !traced {
                    return None;
                }
                let r = radius();
                next.build(r);
                seconds[1] += t1.elapsed().as_secs_f64();
                Some(r)
            },
        );
        self.ahead_of = readied.map(|r| (pass + 1, r));
        (r, readied)
    }
}

/// What one camera sample found: the emission and direct light it saw (× β), and where it
/// found a visible point, the photons there (M) and their Φ = β Σ f_r Φ_p.
pub(super) struct Gathered {
    pub(super) direct: Rgb,
    pub(super) m: u32,
    pub(super) phi: Rgb,
}

impl Sppm {
    /// Camera sample `pass` of pixel (x, y), of `spp` (for stratified positions): its path to
    /// the visible point and the photons within √`r2` of it.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn gather(
        &self,
        scene: &Scene,
        photons: &PassPhotons,
        opts: &RenderOptions,
        (x, y): (u32, u32),
        (pass, spp): (u32, u32),
        r2: f32,
    ) -> Gathered {
        let mut out = Gathered { direct: Rgb::ZERO, m: 0, phi: Rgb::ZERO };
        let pixel = u64::from(y) * u64::from(scene.film.width) + u64::from(x);
        let mut sampler = Sampler::new(opts.seed, pixel, u64::from(pass));
        let u = scene.pixel_sampler.position(opts.seed, pixel, pass, spp);
        let filter = scene.film.filter;
        let pos = Vec2::new(x as f32 + 0.5 + filter.sample(u.x), y as f32 + 0.5 + filter.sample(u.y));
        let mc = &self.mc;
        if mc.max_depth == 0 {
            return out;
        }
        let (mut ray, mut beta, mut eta) = (scene.camera.ray(pos), Rgb::ONE, 1.0f32);
        let mut segments = 0u32;
        loop {
            let hit = scene.accel.intersect(&scene.shapes, &ray);
            let (ray_in, hit) = if segments == 0 { mc.hide_emitters.camera_hit(scene, ray, hit) } else { (ray, hit) };
            ray = ray_in;
            let Some(si) = hit.map(|h| scene.accel.interaction(&scene.shapes, &ray, &h)) else {
                if !(mc.hide_emitters.hides() && segments == 0) {
                    out.direct += beta * environment(scene, ray.d);
                }
                return out;
            };
            segments += 1;
            if !(mc.hide_emitters.hides() && segments == 1) {
                out.direct += beta * emitted(scene, &si);
            }
            if segments >= mc.max_depth {
                return out;
            }
            let bsdf = scene.bsdf(&si);
            let bsdf = &*bsdf;
            let wo = si.frame.to_local(si.wo);
            // The smooth lobes are estimated here with probability p_s (weight 1/p_s), else
            // the delta sample is followed (plastic's coating).
            let (smooth, delta) = split_lobes(bsdf, wo, &mut sampler);
            if let Some(p_s) = smooth {
                let beta = beta * (1.0 / p_s);
                out.direct += beta * direct_light(scene, &si, bsdf, wo, &mut sampler, (1.0, 0.0));
                let (m, phi) = self.density(photons, &si, bsdf, wo, mc.max_depth - segments, r2);
                out.m = m;
                out.phi = beta * phi;
                return out;
            }
            if segments >= MAX_SEGMENTS {
                return out;
            }
            let Some(bs) = delta.or_else(|| sample_delta(bsdf, wo, &mut sampler)) else { return out };
            beta *= bs.weight;
            eta *= bs.eta;
            match radiance_roulette(beta, eta, segments, mc.rr_depth, &mut sampler) {
                Some(inv_q) => beta *= inv_q,
                None => return out,
            }
            ray = si.spawn_ray(si.frame.to_world(bs.wi));
        }
    }

    /// The photons within √`r2` of the visible point `si` that the estimate takes (of at most
    /// `max_segments` segments, stored on a surface facing the same way, arriving from its
    /// side): their number M and Σ f_r(ω_o, ω_p) Φ_p.
    fn density(
        &self,
        photons: &PassPhotons,
        si: &SurfaceInteraction,
        bsdf: &crate::bsdf::Bsdf,
        wo: Vec3,
        max_segments: u32,
        r2: f32,
    ) -> (u32, Rgb) {
        let n = si.facing_normal();
        let (mut m, mut phi) = (0u32, Rgb::ZERO);
        // A Lambertian side has the same f_r = ρ/π towards every direction it reflects: the
        // sum is ρ/π Σ Φ_p over the photons on that side (of the shading normal), as
        // `f_r` would weigh them.
        // (ρ, the side's sign along the shading normal, whether wo is on that side).
        let lambert = DiffuseSides::of(bsdf).map(|sides| {
            let side = sides.side(wo);
            let sign = if side.back { -1.0 } else { 1.0 };
            (side.reflectance, sign, sign * wo.z > 0.0)
        });
        let mut photon = |p: &Photon, _: f32| {
            if !p.counts_at(n, max_segments) {
                return;
            }
            m += 1;
            match lambert {
                Some((_, sign, lit)) => {
                    if lit && sign * p.wi().dot(si.frame.n) >= F_R_MIN_COS {
                        phi += p.flux();
                    }
                }
                None => phi += f_r(bsdf, si, wo, p.wi()) * p.flux(),
            }
        };
        photons.within(si.p, r2, &mut photon);
        match lambert {
            Some((rho, _, _)) => (m, rho * (1.0 / PI) * phi),
            None => (m, phi),
        }
    }

    /// One pass over the pixels: `next` becomes their statistics after it (in its own memory;
    /// `None` when cancelled, with `next` unspecified), with the photons' lookup cells 2 `cell`
    /// wide. Where `ahead`, the next pass's photons are traced and put into their lookup
    /// structure beside the gathering, with the median radius of `stats`. Returns that radius,
    /// the cell of the next pass, and adds the seconds spent on the camera paths and the
    /// gathering to `seconds`.
    #[allow(clippy::too_many_arguments)]
    fn pass(
        &self,
        scene: &Scene,
        opts: &RenderOptions,
        (pass, cell, ahead): (u32, f32, bool),
        photons: &mut PhotonPasses,
        (stats, next): (&[PixelStats], &mut Vec<PixelStats>),
        seconds: &mut f64,
    ) -> Option<f32> {
        if !photons.ready(self, scene, opts, pass, cell) {
            return None;
        }
        let w = scene.film.width as usize;
        let alpha = self.alpha;
        // Each row starts from its statistics before the pass, copied in parallel.
        if next.len() != stats.len() {
            next.clear();
            next.extend_from_slice(stats);
        }
        let ahead = ahead.then_some(|| median_radius(stats));
        let (done, next_cell) = photons.gather_beside((self, scene, opts), pass, ahead, |photons| {
            let t0 = Instant::now();
            // A row per work item: the thread that readies the next pass's photons takes
            // rows left when it is done.
            let rows = next.par_chunks_mut(w).zip(stats.par_chunks(w)).enumerate().with_max_len(1);
            let done = rows.all(|(y, (row, before))| {
                if opts.cancel.load(Ordering::Relaxed) {
                    return false;
                }
                row.copy_from_slice(before);
                for (x, s) in row.iter_mut().enumerate() {
                    let g = self.gather(scene, photons, opts, (x as u32, y as u32), (pass, opts.spp), s.r2);
                    if g.direct.is_finite() {
                        for (d, c) in s.direct.iter_mut().zip([g.direct.r, g.direct.g, g.direct.b]) {
                            *d += f64::from(c);
                        }
                    }
                    if g.m > 0 && g.phi.is_finite() {
                        // N ← N + αM, r² ← r² (N + αM)/(N + M), τ ← (τ + Φ) r²_new/r²_old.
                        let m = g.m as f32;
                        let n_new = s.n + alpha * m;
                        let shrink = n_new / (s.n + m);
                        for (t, c) in s.tau.iter_mut().zip([g.phi.r, g.phi.g, g.phi.b]) {
                            *t = (*t + f64::from(c)) * f64::from(shrink);
                        }
                        s.n = n_new;
                        s.r2 *= shrink;
                    }
                }
                true
            });
            *seconds += t0.elapsed().as_secs_f64();
            done
        });
        done.then(|| next_cell.unwrap_or_else(|| median_radius(stats)))
    }

    /// The image after `passes` passes with these statistics.
    #[must_use]
    pub fn develop(&self, scene: &Scene, stats: &[PixelStats], passes: u32) -> Image {
        let (width, height) = (scene.film.width, scene.film.height);
        let (p, photons) = (f64::from(passes), f64::from(passes) * self.photon_count as f64);
        let data = stats
            .iter()
            .map(|s| {
                if passes == 0 {
                    return Rgb::ZERO;
                }
                // L = Σ direct / P + τ / (π r² P N_p).
                let density = 1.0 / (f64::from(PI) * f64::from(s.r2) * photons);
                let l = |c: usize| (s.direct[c] / p + s.tau[c] * density) as f32;
                Rgb::new(l(0), l(1), l(2))
            })
            .collect();
        Image { width, height, data }
    }
}

impl Sppm {
    /// The settings as the text that a resumed render must share: all that the next pass
    /// depends on besides the seed (with `stratified` positions, also the number of passes).
    fn settings(&self, scene: &Scene, r0: f32, spp: u32) -> String {
        let strata = if scene.pixel_sampler == crate::sampler::PixelSampler::Stratified {
            format!(" passes={spp}")
        } else {
            String::new()
        };
        format!(
            "sppm photon_count={} radius={r0:e} alpha={} max_depth={} rr_depth={} hide_emitters={:?} lookup={:?} film={}x{} sampler={} filter={:?}{strata}",
            self.photon_count,
            self.alpha,
            self.mc.max_depth,
            self.mc.rr_depth,
            self.mc.hide_emitters,
            self.lookup,
            scene.film.width,
            scene.film.height,
            scene.pixel_sampler.name(),
            scene.film.filter,
        )
    }

    /// The state to start from: `opts.resume`'s, or no passes with every pixel at the initial
    /// radius. `Err` where the state to resume was rendered otherwise.
    pub fn start(&self, scene: &Scene, opts: &RenderOptions) -> Result<SppmState, String> {
        let r0 = self.first_radius(scene);
        let (width, height) = (scene.film.width, scene.film.height);
        let settings = self.settings(scene, r0, opts.spp);
        let fresh = PixelStats { n: 0.0, r2: r0 * r0, tau: [0.0; 3], direct: [0.0; 3] };
        match &opts.resume {
            None => {
                let stats = vec![fresh; width as usize * height as usize];
                Ok(SppmState {
                    width,
                    height,
                    passes: 0,
                    seed: opts.seed,
                    cell: median_radius(&stats),
                    stats,
                    settings,
                })
            }
            Some(Resume::Sppm(prev)) => {
                if (prev.width, prev.height, prev.seed, &prev.settings) != (width, height, opts.seed, &settings) {
                    return Err(format!(
                        "the render to resume was made with seed {} and\n  {}\nnot seed {} and\n  {}",
                        prev.seed, prev.settings, opts.seed, settings
                    ));
                }
                Ok(prev.clone())
            }
            Some(Resume::Passes(_)) => Err("the file holds pmpasses' passes, not an sppm render".to_string()),
        }
    }
}

impl Integrator for Sppm {
    fn render(&self, scene: &Scene, opts: &RenderOptions) -> RenderResult {
        let t0 = Instant::now();
        let r0 = self.first_radius(scene);
        let mut state = match self.start(scene, opts) {
            Ok(s) => s,
            Err(e) => return RenderResult::refused(scene.film.width, scene.film.height, &e),
        };
        let first = state.passes;
        let passes = opts.spp.min(self.max_passes).saturating_sub(first);
        let bar = super::render::progress_bar(opts.progress, u64::from(passes));
        let (mut done, mut gathering) = (0, 0.0);
        let (mut photons, mut next) = (PhotonPasses::new(self.lookup), Vec::new());
        while done < passes && !opts.cancel.load(Ordering::Relaxed) {
            let pass = (first + done, state.cell, done + 1 < passes);
            let Some(cell) = self.pass(scene, opts, pass, &mut photons, (&state.stats, &mut next), &mut gathering)
            else {
                break;
            };
            state.cell = cell;
            std::mem::swap(&mut state.stats, &mut next);
            state.passes += 1;
            done += 1;
            let image = || self.develop(scene, &state.stats, state.passes);
            let exr = |path: &std::path::Path| state.write_exr(&image(), path);
            PassHook::call(opts.on_pass.as_ref(), &Snapshot { passes: state.passes, image: &image, exr: Some(&exr) });
            if let Some(b) = &bar {
                let secs = t0.elapsed().as_secs_f64();
                let extra = format!(
                    "{:.2} M photons/s, median radius {:.4}",
                    f64::from(done) * self.photon_count as f64 / secs * 1e-6,
                    median_radius(&state.stats),
                );
                b.set_message(pass_message(opts, t0, (state.passes, done, passes), &extra));
                b.inc(1);
            }
        }
        if let Some(b) = bar {
            b.finish_and_clear();
        }
        let pixels = state.stats.len();
        let mean_r = state.stats.iter().map(|s| f64::from(s.r2.sqrt())).sum::<f64>() / pixels.max(1) as f64;
        let log = vec![format!(
            "sppm: {} passes of {} photons ({done} now, in {:.2} s: photons {:.2} and their lookup structures {:.2}, mostly beside the camera paths and gathering {:.2}); radius {r0:.4} → mean {mean_r:.4}",
            state.passes,
            self.photon_count,
            t0.elapsed().as_secs_f64(),
            photons.seconds[0],
            photons.seconds[1],
            gathering,
        )];
        RenderResult {
            image: self.develop(scene, &state.stats, state.passes),
            spp_done: done,
            invalid_samples: 0,
            log,
            components: Vec::new(),
            passes: None,
            sppm: Some(state),
        }
    }
}
