//! Photon tracing (DESIGN.md §1.1–1.3): photons leave the lights with equal flux, bounce by BSDF
//! importance sampling in importance (adjoint) mode, survive by Russian roulette that keeps
//! their flux, and are stored at every hit whose BSDF has a smooth part. Where a mesh's
//! shading normal differs from its geometric one, the adjoint BSDF carries Veach's correction
//! factor and directions on opposite sides of the two normals end the photon (as in Mitsuba
//! 0.6's particle tracer), so that photons carry what the radiance transport of `path` does.
//!
//! Photons are traced in chunks of [`CHUNK`] in parallel; photon i draws its random numbers
//! from (seed, i) (of pass j: [`pass_photons`]) and the chunks are joined in order, so the maps are the same for any number
//! of threads. A map is full when it *stores* its target count; the number of photons *emitted*
//! until then is what its estimates divide by. Within a chunk the photons' rays go through the
//! BVH 16 at a time, and photons on flat Lambertian meshes (and, from an emitting mesh,
//! at emission) are computed 16 at a time in SIMD lanes (`photon/lanes/`), bitwise as one at
//! a time.

use super::Photon;
use super::lanes::{self, Arrival, Emitted, Emitter, PhotonLanes};
use crate::bsdf::TransportMode;
use crate::geometry::{LANES, Ray, SurfaceInteraction, offset_origin};
use crate::integrator::transport::flux_roulette;
use crate::math::{Distribution1D, Rgb, Vec3};
use crate::sampler::Sampler;
use crate::scene::Scene;
use rayon::prelude::*;
#[cfg(test)]
use std::path::Path;

/// Photons per parallel work item.
pub const CHUNK: u64 = 4096;
/// The sampler stream of photon i is (seed, `PHOTON_STREAM`, i); pixels use streams below it.
const PHOTON_STREAM: u64 = u64::MAX;
/// Photons per pass at most: photon i of pass j is photon j · 2³² + i of the stream.
pub const PASS_PHOTONS: u64 = 1 << 32;

/// The walker's indices of photons `photons` (< [`PASS_PHOTONS`]) of pass `pass`: photon i
/// of pass j draws its random numbers from (seed, j · 2³² + i), so that a pass depends only on
/// (seed, j) and no two passes share a photon. The photon mapper's maps are pass 0.
#[must_use]
pub fn pass_photons(pass: u32, photons: std::ops::Range<u64>) -> std::ops::Range<u64> {
    debug_assert!(photons.end <= PASS_PHOTONS, "a pass holds at most 2³² photons");
    let first = u64::from(pass) * PASS_PHOTONS;
    first + photons.start..first + photons.end
}
/// A photon path never has more segments than this (a closed box of perfect mirrors would
/// otherwise keep a photon forever).
pub const MAX_SEGMENTS: u32 = 1024;
/// A map that stores fewer photons than this per photon emitted is closed early, at the count
/// it has (the caustic map of a scene without glass stores none). The rate is low because an
/// environment's photons start on a disk around the whole scene and most of them miss small
/// objects: a plastic sphere of radius 1 on a floor 40 wide under an environment makes caustic
/// photons at 7 · 10⁻⁵ per photon emitted. A map closed with few photons gives estimates biased
/// low (below `min_photons` they are 0), so the rate is set where paths are all but impossible;
/// emission stops at 100 times the larger target in any case.
pub const MIN_STORE_RATE: f64 = 1e-6;

/// What to trace.
#[derive(Clone, Copy, Debug)]
pub struct TraceSettings {
    /// Photons to store in the global map.
    pub global: usize,
    /// Photons to store in the caustic map.
    pub caustic: usize,
    /// Longest light path in segments.
    pub max_segments: u32,
    /// Segments after which Russian roulette may end a photon.
    pub rr_depth: u32,
    /// Seed of the random numbers.
    pub seed: u64,
}

/// The photons of one map before balancing, and how many photons were emitted to get them.
#[derive(Clone, Debug, Default)]
pub struct TracedMap {
    /// Stored photons; their flux is Φ · N (divide by `emitted`).
    pub photons: Vec<Photon>,
    /// Photons emitted while this map was filling.
    pub emitted: u64,
    /// True when the map was closed before reaching its target.
    pub closed_early: bool,
}

/// The result of tracing: the global and the caustic map.
#[derive(Clone, Debug, Default)]
pub struct Traced {
    /// L (S|D)* D.
    pub global: TracedMap,
    /// L S+ D.
    pub caustic: TracedMap,
    /// Photons emitted in all.
    pub emitted: u64,
}

/// The stored photons of one chunk, with each photon's index in the chunk.
#[derive(Default)]
struct ChunkPhotons {
    global: Vec<(Photon, u16)>,
    caustic: Vec<(Photon, u16)>,
}

/// The light-selection distribution: each light with probability ∝ its power (channel mean).
#[must_use]
pub fn light_distribution(scene: &Scene) -> Option<Distribution1D> {
    let radius = scene.bounds().bounding_sphere().1;
    Distribution1D::new(scene.lights.iter().map(|l| l.power(&scene.shapes, radius).mean().max(0.0)).collect())
}

/// Traces photons until both maps hold their targets (or are closed early).
#[must_use]
pub fn trace(scene: &Scene, settings: &TraceSettings) -> Traced {
    let mut out = Traced::default();
    let Some(dist) = light_distribution(scene) else { return out };
    let targets = [settings.global, settings.caustic];
    let mut full = [targets[0] == 0, targets[1] == 0];
    let hard_cap = (targets.iter().max().copied().unwrap_or(0) as u64).saturating_mul(100).max(CHUNK);
    let mut batch = 16 * CHUNK;
    while !(full[0] && full[1]) && out.emitted < hard_cap {
        let start = out.emitted;
        let chunks: Vec<ChunkPhotons> = (0..(batch / CHUNK) as usize)
            .into_par_iter()
            // One chunk per work item, so that a thread that runs out can take any left.
            .with_max_len(1)
            .map(|c| trace_chunk(scene, &dist, settings, start + c as u64 * CHUNK, !full[0]))
            .collect();
        for (c, chunk) in chunks.into_iter().enumerate() {
            let base = start + c as u64 * CHUNK;
            let maps = [(&mut out.global, chunk.global), (&mut out.caustic, chunk.caustic)];
            for (m, (map, photons)) in maps.into_iter().enumerate() {
                if full[m] {
                    continue;
                }
                for (photon, j) in photons {
                    map.photons.push(photon);
                    if map.photons.len() == targets[m] {
                        map.emitted = base + u64::from(j) + 1;
                        full[m] = true;
                        break;
                    }
                }
            }
        }
        out.emitted = start + batch;
        // Close a map that fills too slowly.
        for (m, map) in [&mut out.global, &mut out.caustic].into_iter().enumerate() {
            if full[m] {
                continue;
            }
            map.emitted = out.emitted;
            if (map.photons.len() as f64) < MIN_STORE_RATE * out.emitted as f64 {
                full[m] = true;
                map.closed_early = true;
            }
        }
        // The next batch: what the faster-filling map still needs at its rate so far (so that
        // the caustic-only phase starts as soon as the global map is full; doubling while no
        // filling map has a photon yet), within limits.
        let need = [&out.global, &out.caustic]
            .iter()
            .enumerate()
            .filter(|(m, map)| !full[*m] && !map.photons.is_empty())
            .map(|(m, map)| {
                let left = (targets[m] - map.photons.len()) as f64;
                (left * out.emitted as f64 / map.photons.len() as f64 * 1.1) as u64
            })
            .min()
            .unwrap_or(2 * batch);
        batch = need.clamp(16 * CHUNK, 1024 * CHUNK).div_ceil(CHUNK) * CHUNK;
    }
    for (m, map) in [&mut out.global, &mut out.caustic].into_iter().enumerate() {
        if !full[m] {
            map.closed_early = true;
            map.emitted = out.emitted;
        }
    }
    out
}

/// Traces photons `first..first + CHUNK`; with `global` false only caustic paths are followed.
fn trace_chunk(
    scene: &Scene,
    dist: &Distribution1D,
    settings: &TraceSettings,
    first: u64,
    global: bool,
) -> ChunkPhotons {
    let mut out = ChunkPhotons::default();
    trace_photons(scene, dist, settings, global, first..first + CHUNK, |photon, caustic, j| {
        let j = (j - first) as u16;
        if global {
            out.global.push((photon, j));
        }
        if caustic {
            out.caustic.push((photon, j));
        }
    });
    // The photons came in the order in which their paths advanced together: put each map in
    // the order of one photon after another (each photon's in the order of its segments).
    out.global.sort_by_key(|&(_, j)| j);
    out.caustic.sort_by_key(|&(_, j)| j);
    out
}

/// A photon in flight.
#[derive(Clone, Copy, Debug)]
struct PhotonPath {
    /// The next segment.
    ray: Ray,
    /// Flux Φ (× N).
    flux: Rgb,
    /// True while every bounce so far was specular (L S* so far).
    specular_only: bool,
    /// Segments that ended at a surface.
    segments: u32,
}

/// A photon's stop at a surface with a smooth BSDF, as the walker hands it on.
#[derive(Clone, Copy, Debug)]
pub enum Stop<'a> {
    /// A photon that arrived one at a time: the whole interaction and the flux it brings.
    Surface {
        /// Where it arrived (`si.wo` points back along its path).
        si: &'a SurfaceInteraction,
        /// Its flux Φ (× N).
        flux: Rgb,
        /// Segments of its path so far.
        segments: u32,
        /// L S+ D: a caustic photon.
        caustic: bool,
    },
    /// A photon that arrived in a SIMD lane: its record.
    Record {
        /// The photon as a map stores it.
        photon: Photon,
        /// L S+ D: a caustic photon.
        caustic: bool,
    },
    /// A photon passing a surface with a non-delta lobe that stores no photons (rough glass,
    /// which photon mapping follows as if it were specular): no photon, but a light tracer
    /// connects it to the camera.
    Glossy {
        /// Where it arrived (`si.wo` points back along its path).
        si: &'a SurfaceInteraction,
        /// Its flux Φ (× N).
        flux: Rgb,
    },
}

impl Stop<'_> {
    /// The photon as a map stores it (`None` at a [`Stop::Glossy`]).
    #[must_use]
    pub fn photon(&self) -> Option<Photon> {
        match *self {
            Stop::Surface { si, flux, segments, .. } => {
                Some(Photon::new(si.p, si.wo, si.facing_normal(), flux, segments))
            }
            Stop::Record { photon, .. } => Some(photon),
            Stop::Glossy { .. } => None,
        }
    }

    /// Whether it is a caustic photon (L S+ D).
    #[must_use]
    pub fn caustic(&self) -> bool {
        match *self {
            Stop::Surface { caustic, .. } | Stop::Record { caustic, .. } => caustic,
            Stop::Glossy { .. } => false,
        }
    }
}

/// Photons `photons` (indices of their random-number streams): their rays advance together,
/// 16 at a time through the BVH (in packets where that pays,
/// [`crate::geometry::Accel::intersect_rays`]), each photon
/// bouncing with its own random numbers, so each traces the path it traces alone.
/// `store(photon, is_caustic, i)` is called at each smooth hit of photon i, in the order in
/// which the paths advance. Returns the number of rays cast.
pub fn trace_photons(
    scene: &Scene,
    dist: &Distribution1D,
    settings: &TraceSettings,
    global: bool,
    photons: std::ops::Range<u64>,
    mut store: impl FnMut(Photon, bool, u64),
) -> u64 {
    walk(scene, dist, settings, global, photons, true, |stop, i| {
        if let Some(photon) = stop.photon() {
            store(photon, stop.caustic(), i);
        }
    })
}

/// The photon walker: photons `photons` leave the lights and bounce as [`trace_photons`]
/// says, and `visit(stop, i)` gets each stop of photon i at a smooth surface (every one where
/// `global`, else those of caustic paths), and where `global` each pass of rough glass
/// ([`Stop::Glossy`]). With `simd` the photons on flat Lambertian meshes bounce in SIMD lanes,
/// which hand on records only ([`Stop::Record`]); without it every photon is emitted and
/// bounces one at a time and every stop that holds a photon is a [`Stop::Surface`]. The
/// paths are the same either way. Returns the number of rays cast.
pub fn walk(
    scene: &Scene,
    dist: &Distribution1D,
    settings: &TraceSettings,
    global: bool,
    photons: std::ops::Range<u64>,
    simd: bool,
    mut visit: impl FnMut(Stop<'_>, u64),
) -> u64 {
    let max_segments = settings.max_segments.min(MAX_SEGMENTS);
    let emitted = photons.end.saturating_sub(photons.start).min(1 << 20);
    let mut alive: Vec<(u64, PhotonPath, Sampler)> = Vec::with_capacity(emitted as usize);
    if max_segments > 0 {
        emit_all(scene, dist, settings.seed, photons, simd, &mut alive);
    }
    // Photons at Lambertian triangles bounce in SIMD lanes, the others one at a time.
    let lane_shapes = if simd { lanes::lane_shapes(scene) } else { Vec::new() };
    let triangles = scene.accel.triangle_floats();
    let mut lanes = PhotonLanes::default();
    let mut in_lane = [(0u64, 0u32); LANES];
    let mut rays = 0;
    let mut packet = [Ray::new(Vec3::ZERO, Vec3::Z); LANES];
    let mut hits = [None; LANES];
    while !alive.is_empty() {
        let mut next = 0;
        for part in (0..alive.len()).step_by(LANES) {
            let n = (alive.len() - part).min(LANES);
            for (r, (_, p, _)) in packet.iter_mut().zip(&alive[part..part + n]) {
                *r = p.ray;
            }
            scene.accel.intersect_rays(&scene.shapes, &packet[..n], &mut hits[..n], false);
            rays += n as u64;
            let mut m = 0;
            for (k, hit) in hits[..n].iter().enumerate() {
                let Some(hit) = hit else { continue };
                let (i, p, sampler) = &alive[part + k];
                if let Some(Some(shape)) = lane_shapes.get(hit.shape as usize) {
                    let segments = p.segments + 1;
                    let a = Arrival {
                        ray: &p.ray,
                        hit,
                        shape,
                        flux: p.flux,
                        segments,
                        specular_only: p.specular_only,
                        sampler,
                    };
                    lanes.arrive(m, &a, max_segments, settings.rr_depth);
                    in_lane[m] = (*i, segments);
                    m += 1;
                    continue;
                }
                let (i, mut p, mut sampler) = (*i, *p, sampler.clone());
                let si = scene.accel.interaction(&scene.shapes, &p.ray, hit);
                if bounce(scene, settings, global, &mut p, &si, &mut sampler, |stop| visit(stop, i)) {
                    alive[next] = (i, p, sampler);
                    next += 1;
                }
            }
            if m == 0 {
                continue;
            }
            lanes.run(m, global, triangles);
            for (k, &(i, segments)) in in_lane[..m].iter().enumerate() {
                let out = lanes.outcome(k, segments);
                if let Some((photon, caustic)) = out.stored {
                    visit(Stop::Record { photon, caustic }, i);
                }
                if let Some((ray, flux, sampler)) = out.next {
                    alive[next] = (i, PhotonPath { ray, flux, specular_only: false, segments }, sampler);
                    next += 1;
                }
            }
        }
        alive.truncate(next);
    }
    rays
}

/// The photons `photons` as they leave the light, in order: 16 at a time in SIMD lanes where
/// `simd` and the scene's only light is an emitting mesh ([`Emitter`]), else one at a
/// time.
fn emit_all(
    scene: &Scene,
    dist: &Distribution1D,
    seed: u64,
    mut photons: std::ops::Range<u64>,
    simd: bool,
    alive: &mut Vec<(u64, PhotonPath, Sampler)>,
) {
    if let Some(emitter) = Emitter::of(scene, dist).filter(|_| simd) {
        let mut out = Emitted::default();
        while !photons.is_empty() {
            let (first, n) = (photons.start, (photons.end - photons.start).min(LANES as u64));
            emitter.emit(&mut out, seed, PHOTON_STREAM, first);
            for k in 0..n as usize {
                let (ray, sampler) = out.photon(k);
                let p = PhotonPath { ray, flux: emitter.flux, specular_only: true, segments: 0 };
                alive.push((first + k as u64, p, sampler));
            }
            photons.start += n;
        }
        return;
    }
    let sphere = scene.bounds().bounding_sphere();
    for i in photons {
        let mut sampler = Sampler::new(seed, PHOTON_STREAM, i);
        alive.extend(emit(scene, dist, sphere, &mut sampler).map(|p| (i, p, sampler)));
    }
}

/// A photon's start: light ∝ power, then a point and a direction, with the flux
/// Φ = L_e |cos θ| / (p_light p_x p_ω) (× N).
fn emit(scene: &Scene, dist: &Distribution1D, sphere: (Vec3, f32), sampler: &mut Sampler) -> Option<PhotonPath> {
    let (li, u_sel) = dist.sample_reuse(sampler.next_1d());
    let light = &scene.lights[li];
    let u_pos = sampler.next_2d();
    let e = light.sample_emission(&scene.shapes, sphere, u_sel, u_pos, sampler.next_2d())?;
    let o = e.n.map_or(e.o, |n| offset_origin(e.o, n, e.d));
    Some(PhotonPath { ray: Ray::new(o, e.d), flux: e.weight * (1.0 / dist.pmf(li)), specular_only: true, segments: 0 })
}

/// The factor of the adjoint BSDF at `si` for light arriving from `wo` and leaving along `wi`
/// (world; `wo_local`, `wi_local` in the shading frame): 1 where the shading normal is the
/// geometric one, else |wo·ns| |wi·ng| / (|wo·ng| |wi·ns|) (Veach 1997, eq. 5.19). `None`
/// where a direction lies on different sides of the two normals: that would leak light
/// through the surface, so the path ends (Mitsuba 0.6 does both).
#[must_use]
pub fn shading_correction(si: &SurfaceInteraction, wo_local: Vec3, wi: Vec3, wi_local: Vec3) -> Option<f32> {
    if si.frame.n == si.ng {
        return Some(1.0);
    }
    let (wo_ng, wi_ng) = (si.wo.dot(si.ng), wi.dot(si.ng));
    if wo_ng * wo_local.z <= 0.0 || wi_ng * wi_local.z <= 0.0 {
        return None;
    }
    Some(((wo_local.z * wi_ng) / (wo_ng * wi_local.z)).abs())
}

/// The photon's segment ended at `si`: hands the stop to `store` if the BSDF is smooth (with
/// `global`, also a [`Stop::Glossy`] where it has a non-delta lobe but stores no photons), then
/// samples the next segment. Returns whether the photon goes on. With
/// `global` false the photon ends where it can no longer be a caustic photon (L S+ D): at its
/// first smooth hit, unless it leaves that surface by a delta lobe.
fn bounce(
    scene: &Scene,
    settings: &TraceSettings,
    global: bool,
    p: &mut PhotonPath,
    si: &SurfaceInteraction,
    sampler: &mut Sampler,
    mut store: impl FnMut(Stop<'_>),
) -> bool {
    p.segments += 1;
    let bsdf = scene.bsdf(si);
    let bsdf = &*bsdf;
    let wo = si.frame.to_local(si.wo);
    if bsdf.is_smooth_at(wo) {
        // Global: L (S|D)* D; caustic: L S+ D. (Encoded only when some map takes it.)
        let caustic = p.segments > 1 && p.specular_only;
        if global || caustic {
            store(Stop::Surface { si, flux: p.flux, segments: p.segments, caustic });
        }
        // A caustic photon may still leave by a delta lobe of the same surface (plastic's
        // coating); where there is none it ends here.
        if !global && bsdf.smooth_probability(wo) >= 1.0 {
            return false;
        }
    } else if global && bsdf.has_smooth_lobe() {
        store(Stop::Glossy { si, flux: p.flux });
    }
    if p.segments >= settings.max_segments.min(MAX_SEGMENTS) {
        return false;
    }
    let u_lobe = sampler.next_1d();
    let Some(bs) = bsdf.sample(wo, u_lobe, sampler.next_2d(), TransportMode::Importance) else { return false };
    // S in the path grammar: a delta lobe, or any lobe of a surface without estimates.
    let specular = bs.lobe.is_specular() || !bsdf.is_smooth_at(wo);
    if !global && !specular {
        return false;
    }
    let wi = si.frame.to_world(bs.wi);
    let Some(correction) = shading_correction(si, wo, wi, bs.wi) else { return false };
    let f_new = p.flux * bs.weight * correction;
    p.specular_only &= specular;
    // Russian roulette: q = min(1, max F′ / max F), F ← F′/q keeps the flux.
    let Some(flux) = flux_roulette(p.flux, f_new, p.segments, settings.rr_depth, sampler) else { return false };
    p.flux = flux;
    p.ray = si.spawn_ray(wi);
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::simd::Level;
    use std::collections::HashMap;

    /// Every photon that photons 0..4000 store in `scene`, as (photon index, record, is
    /// caustic), in the order of the photons and of their segments; and the rays cast.
    fn stored(scene: &Scene, global: bool, simd: bool) -> (Vec<(u64, Photon, bool)>, u64) {
        let dist = light_distribution(scene).expect("a light");
        let settings = TraceSettings { global: 0, caustic: 0, max_segments: 64, rr_depth: 2, seed: 7 };
        let mut out = Vec::new();
        let rays = walk(scene, &dist, &settings, global, 0..4000, simd, |stop, i| {
            if let Some(photon) = stop.photon() {
                out.push((i, photon, stop.caustic()));
            }
        });
        out.sort_by_key(|&(i, p, _)| (i, p.segments));
        (out, rays)
    }

    /// A box of two-sided diffuse walls with a black green channel, a one-sided floor with
    /// flipped normals, a glass sphere and a small area light facing down.
    const BOX: &str = r#"<scene version="3.0.0">
        <shape type="cube"> <transform name="to_world"> <scale value="2"/> </transform>
            <bsdf type="twosided"> <bsdf type="diffuse"> <rgb name="reflectance" value="0.8, 0, 0.5"/> </bsdf> </bsdf> </shape>
        <shape type="rectangle"> <boolean name="flip_normals" value="true"/>
            <transform name="to_world"> <rotate x="1" angle="180"/> <translate z="-1.5"/> </transform>
            <bsdf type="diffuse"> <rgb name="reflectance" value="0.6"/> </bsdf> </shape>
        <shape type="sphere"> <float name="radius" value="0.5"/> <bsdf type="dielectric"/> </shape>
        <shape type="rectangle"> <boolean name="flip_normals" value="true"/>
            <transform name="to_world"> <scale value="0.3"/> <translate z="1.9"/> </transform>
            <bsdf type="diffuse"/> <emitter type="area"> <rgb name="radiance" value="5, 4, 3"/> </emitter> </shape>
    </scene>"#;

    #[test]
    fn photons_in_simd_lanes_take_the_paths_they_take_one_at_a_time() {
        if crate::simd::level() < Level::Avx2 {
            eprintln!("skipped: this CPU runs no SIMD lanes (level {})", crate::simd::level().name());
            return;
        }
        let cornell = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/scenes/cornell-spheres/scene.xml");
        let scenes = [
            crate::mitsuba::load(&cornell, &HashMap::new()).expect("cornell-spheres loads").scene,
            crate::mitsuba::load_str(BOX, "box.xml", &HashMap::new()).expect("the box loads").scene,
        ];
        for scene in &scenes {
            let dist = light_distribution(scene).expect("a light");
            assert!(Emitter::of(scene, &dist).is_some(), "the photons are emitted in the lanes");
            assert!(lanes::lane_shapes(scene).iter().flatten().count() >= 2, "the walls bounce in the lanes");
            for global in [true, false] {
                let (lanes, one_at_a_time) = (stored(scene, global, true), stored(scene, global, false));
                assert!(lanes.0.len() > 100, "{} photons stored", lanes.0.len());
                assert_eq!(lanes.1, one_at_a_time.1, "rays cast");
                assert!(lanes.0 == one_at_a_time.0, "the photons stored differ (global: {global})");
            }
        }
    }
}
