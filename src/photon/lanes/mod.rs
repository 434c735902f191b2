//! Photon emission and photons' bounces on Lambertian triangles, 16 at a time. Most segments
//! of a photon path end on diffuse walls, and what photon tracing does there (the surface
//! point and frame, the record's position, direction and normal, the cosine-weighted bounce,
//! Russian roulette and the next ray) is the same few dozen operations for every photon:
//! [`PhotonLanes::run`] does them for a packet's photons in structure-of-arrays form, on
//! AVX-512 or AVX2 ([`crate::simd`], checked at run time). Each kernel line is the scalar code's arithmetic
//! (`Accel::interaction`, `trace::bounce`, `DiffuseSide::sample`) in the same order, so every
//! photon's path is bitwise the one it takes one at a time; only the branches become selects.
//! Photons on other surfaces (glass, metal, meshes with vertex normals, spheres) bounce one at
//! a time. Where the scene's only light is a mesh of at most 16 triangles, [`Emitter::emit`]
//! also emits photons 16 at a time: their generators' seeding, the light's triangle, the
//! point on it and the cosine-weighted direction, bitwise `trace::emit`.

use super::Photon;
use crate::bsdf::DiffuseSides;
use crate::geometry::{Accel, Hit, Ray, Shape, ShapeKind};
use crate::light::LaneLight;
use crate::math::{Distribution1D, PI, Rgb};
use crate::sampler::Sampler;
use crate::scene::Scene;
use crate::simd::{Soa3, can_gather, set_bit};

#[cfg(target_arch = "x86_64")]
mod kernels;

/// Lanes per kernel call.
pub const W: usize = crate::simd::W;

/// A shape whose photons bounce in the lanes: a triangle mesh without vertex normals whose
/// BSDF is Lambertian on each side that reflects.
#[derive(Clone, Copy, Debug)]
pub struct LaneShape {
    sides: DiffuseSides,
    /// −1 where the shape flips its normals, else 1.
    sign: f32,
}

/// Per shape of `scene`, whether its photons bounce in the lanes; empty where the lanes
/// cannot run here (no AVX2, or more triangles than 32-bit gathers reach).
#[must_use]
pub fn lane_shapes(scene: &Scene) -> Vec<Option<LaneShape>> {
    if !available(&scene.accel) {
        return Vec::new();
    }
    let of = |shape: &Shape| {
        let ShapeKind::Mesh(m) = &shape.kind else { return None };
        let sides = DiffuseSides::of(&scene.bsdfs[shape.bsdf as usize])?;
        m.normals.is_empty().then_some(LaneShape { sides, sign: if shape.flip_normals { -1.0 } else { 1.0 } })
    };
    scene.shapes.iter().map(of).collect()
}

/// True when [`PhotonLanes::run`] can run here: it needs AVX2 or AVX-512, and gathers the
/// triangles of `accel` with 32-bit indices.
fn available(accel: &Accel) -> bool {
    can_gather(accel.triangle_floats())
}

/// `W` photons at Lambertian triangles in structure-of-arrays form; masks hold lane k in
/// bit k.
#[derive(Clone, Copy, Default)]
pub struct PhotonLanes {
    // In: the segment's direction, its hit, the surface's BSDF and the photon.
    d: Soa3,
    b: [[f32; W]; 2],
    slot: [u32; W],
    sign: [f32; W],
    front: Soa3,
    back: Soa3,
    two_sided: u16,
    flux: Soa3,
    /// The path so far is L S+ (this hit makes it a caustic photon).
    caustic: u16,
    /// The photon may take another segment (fewer than the most).
    sample: u16,
    /// Russian roulette applies (at least `rr_depth` segments).
    roulette: u16,
    rng_state: [u64; W],
    rng_inc: [u64; W],
    // Out: the photon record's position and codes (`Photon::new`) where `stored`, and the
    // next segment and flux where `live`; `rng_state` advanced.
    p: Soa3,
    flux_code: [u32; W],
    wi_code: [u32; W],
    n_code: [u32; W],
    stored: u16,
    live: u16,
    next_o: Soa3,
    next_d: Soa3,
    next_flux: Soa3,
}

/// The first segments and generators of 16 photons emitted in the lanes
/// ([`Emitter::emit`]).
#[derive(Clone, Copy, Default)]
pub struct Emitted {
    o: Soa3,
    d: Soa3,
    rng_state: [u64; W],
    rng_inc: [u64; W],
}

impl Emitted {
    /// Lane `k`'s first segment and generator.
    #[must_use]
    #[inline]
    pub fn photon(&self, k: usize) -> (Ray, Sampler) {
        (Ray::new(self.o.get(k), self.d.get(k)), Sampler::from_raw((self.rng_state[k], self.rng_inc[k])))
    }
}

/// Photon emission in the lanes: where the scene's only light is an emitting mesh
/// ([`LaneLight`]) with a positive density, every photon starts with the same flux and its
/// ray and generator come from [`Emitter::emit`].
pub struct Emitter {
    light: LaneLight,
    /// The width of the light's bin in the light distribution (the only bin, from 0).
    width: f32,
    /// The flux every photon starts with (`trace::emit`'s Φ × N).
    pub flux: Rgb,
}

impl Emitter {
    /// The emitter of `scene`, whose light distribution is `dist`, if the lanes can run here
    /// and the light is an emitting mesh of positive area.
    #[must_use]
    pub fn of(scene: &Scene, dist: &Distribution1D) -> Option<Emitter> {
        if !available(&scene.accel) {
            return None;
        }
        let light = LaneLight::of(scene)?;
        let width = *dist.cdf().first()?;
        if !(light.pdf > 0.0 && width > 0.0 && dist.len() == 1) {
            return None;
        }
        // Light::sample_emission's weight π L / p_x, divided by the light's probability.
        let flux = light.radiance * (PI / light.pdf) * (1.0 / dist.pmf(0));
        Some(Emitter { light, width, flux })
    }

    /// Emits the photons `first..first + 16`, with the generators `Sampler::new(seed, stream,
    /// i)`, into `out`.
    pub fn emit(&self, out: &mut Emitted, seed: u64, stream: u64, first: u64) {
        #[cfg(target_arch = "x86_64")]
        kernels::emit(out, &self.light, (seed, stream, first), self.width);
    }
}

/// What a photon arriving at a Lambertian triangle brings to its lane.
#[derive(Clone, Copy, Debug)]
pub struct Arrival<'a> {
    pub ray: &'a Ray,
    pub hit: &'a Hit,
    pub shape: &'a LaneShape,
    pub flux: Rgb,
    /// Segments including this one.
    pub segments: u32,
    pub specular_only: bool,
    pub sampler: &'a Sampler,
}

/// What became of a lane's photon.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// The photon to store here and whether it is a caustic photon.
    pub stored: Option<(Photon, bool)>,
    /// The next segment and flux, and the generator after the bounce, if the photon goes on.
    pub next: Option<(Ray, Rgb, Sampler)>,
}

impl PhotonLanes {
    /// Puts the photon `a` into lane `k`; `max_segments` and `rr_depth` as in
    /// `TraceSettings`.
    #[inline]
    pub fn arrive(&mut self, k: usize, a: &Arrival, max_segments: u32, rr_depth: u32) {
        self.d.set(k, a.ray.d);
        [self.b[0][k], self.b[1][k]] = a.hit.b.to_array();
        self.slot[k] = a.hit.slot;
        self.sign[k] = a.shape.sign;
        self.front.set_rgb(k, a.shape.sides.front);
        self.back.set_rgb(k, a.shape.sides.back);
        set_bit(&mut self.two_sided, k, a.shape.sides.two_sided);
        self.flux.set_rgb(k, a.flux);
        set_bit(&mut self.caustic, k, a.segments > 1 && a.specular_only);
        set_bit(&mut self.sample, k, a.segments < max_segments);
        set_bit(&mut self.roulette, k, a.segments >= rr_depth);
        (self.rng_state[k], self.rng_inc[k]) = a.sampler.to_raw();
    }

    /// Lane `k` after [`PhotonLanes::run`], whose photon has taken `segments` segments.
    #[must_use]
    #[inline]
    pub fn outcome(&self, k: usize, segments: u32) -> Outcome {
        let on = |mask: u16| mask >> k & 1 != 0;
        let photon = || {
            let (flux, wi, n) = (self.flux_code[k], self.wi_code[k], self.n_code[k]);
            Photon::from_codes(
                self.p.get(k),
                flux.to_le_bytes(),
                [wi as u16, (wi >> 16) as u16],
                [n as u8, (n >> 8) as u8],
                segments,
            )
        };
        Outcome {
            stored: on(self.stored).then(|| (photon(), on(self.caustic))),
            next: on(self.live).then(|| {
                let ray = Ray::new(self.next_o.get(k), self.next_d.get(k));
                (ray, self.next_flux.rgb(k), Sampler::from_raw((self.rng_state[k], self.rng_inc[k])))
            }),
        }
    }

    /// Bounces the first `n` lanes; with `global` false only caustic photons are stored and
    /// every photon ends here (as `trace::bounce`). `triangles` are the scene's
    /// `Accel::triangle_floats`.
    ///
    /// # Panics
    /// Where the lanes cannot run here ([`lane_shapes`] is empty).
    pub fn run(&mut self, n: usize, global: bool, triangles: (&[f32], &[f32])) {
        assert!(can_gather(triangles), "PhotonLanes::run needs AVX2 or AVX-512 and triangles it can index");
        // SAFETY: the first `n` lanes hold slots of `triangles`, which 32-bit indices reach
        // (`can_gather`).
        #[cfg(target_arch = "x86_64")]
        unsafe {
            kernels::bounce(self, n, global, triangles)
        };
    }
}
