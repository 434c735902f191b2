//! `vcm` and `bdpt`: vertex connection and merging (Georgiev, Křivánek, Davidovič & Slusallek
//! 2012) and bidirectional path tracing (Veach 1997, ch. 10), one code as SmallVCM's. Each
//! pass traces one light subpath per pixel, stores its vertices (except in `lt`), then one
//! camera subpath per pixel, and counts the ways of making a path of them that the mode uses:
//!
//! | mode | strategies |
//! |---|---|
//! | `lt` | light vertices connected to the camera (light tracing); the camera sees emitters |
//! | `ppm` | merging at the camera path's first vertex with a non-delta lobe (progressive photon mapping) |
//! | `bpm` | merging at every camera vertex (bidirectional photon mapping) |
//! | `bpt` | the camera path hitting a light, a light sample at each camera vertex, every light vertex connected to every camera vertex and to the camera |
//! | `vcm` | those of `bpt` and `bpm` |
//!
//! Merging takes the light vertices of *every* light subpath of the pass within the radius r_j
//! of a camera vertex: f_r(ω_o, ω_l) β_l / (π r_j² N) for N light subpaths (Georgiev 2012, eq.
//! 19), with r_j = r_1 · j^((α−1)/2) for pass j, the schedule of `pmpasses`. Every strategy is
//! weighted by the power heuristic against the others (except in `lt` and `ppm`, which use one
//! each), with Georgiev's recursive weights ("Implementing Vertex Connection and Merging",
//! 2012): each subpath carries d_VCM, d_VC and d_VM, from which the weight of a connection or a
//! merge follows in constant time; merging enters them through η = π r_j² N.
//!
//! ```xml
//! <integrator type="vcm">
//!     <string name="mode" value="vcm"/>            <!-- lt | ppm | bpm | bpt | vcm -->
//!     <float name="radius_factor" value="0.003"/>  <!-- r_1 over the scene's bounding radius -->
//!     <float name="radius_alpha" value="0.75"/>    <!-- α of the radius schedule, in (0, 1] -->
//!     <string name="lookup" value="grid"/>         <!-- grid | kdtree: where merges look -->
//!     <boolean name="light_image" value="true"/>   <!-- bpt, vcm: connect light vertices to the camera -->
//!     <integer name="max_depth" value="-1"/>       <!-- segments, −1 unbounded -->
//!     <integer name="rr_depth" value="5"/>         <!-- segments before roulette -->
//!     <boolean name="hide_emitters" value="false"/>
//! </integrator>
//! ```
//! The merging parameters exist in the modes that merge, `light_image` in those that connect.
//! `bdpt` is mode `bpt` with Mitsuba 0.6's names: `max_depth`/`maxDepth`, `rr_depth`/`rrDepth`,
//! `hide_emitters`, `light_image`/`lightImage` and `sample_direct`/`sampleDirect` (only true:
//! connecting to the light subpath's first vertex instead of a light sample is refused). With
//! `light_image` false the strategies that connect a light vertex to the camera are left out,
//! and out of the weights.
//!
//! **Sampling.** Lights for light subpaths are chosen in proportion to their power (as
//! photons), for light samples uniformly (as `path`); the weights use each strategy's own
//! probability. Russian roulette (the camera path's as `path`, the light path's as the photon
//! walker's) is left out of the weights: they still sum to 1 over the strategies of a path, so
//! the connections stay unbiased; merging is consistent, its bias shrinking with the radius.
//! Delta lobes (mirrors, glass, plastic's coating) are followed,
//! never connected or merged; every vertex with a non-delta lobe is, rough glass included. In
//! `ppm` the camera path merges where `sppm` gathers, and follows delta lobes and rough glass
//! as `sppm` does. Light vertices carry the adjoint BSDF with Veach's shading-normal factor, as
//! photons do.
//!
//! **Passes.** Pass j (from 1) draws pixel p's camera subpath from (seed, p, j − 1) and its
//! light subpath from (seed, [`LIGHT_STREAM`], (j − 1) · W·H + p); its merges visit light
//! vertices in an order fixed by their positions, and its light image is added in pixel
//! order. So a pass depends only on (seed, j), whatever the thread count, and passes are
//! held as exact sums (`crate::passes`): a render can be split with `--passes A..B` and merged
//! with `foton merge`, resumed, or stopped at a target noise. The pixel sampler draws each
//! pass's film position as if it were the only sample (strata would need the pass count).

use super::independent;
use super::photonmapper::{sample_delta, split_lobes};
use super::transport::{emitted, environment, flux_roulette, radiance_roulette};
use super::{Integrator, MonteCarlo, PhotonLookup, RenderOptions, RenderResult};
use crate::bsdf::{Bsdf, TransportMode};
use crate::film::SplatFilm;
use crate::geometry::{LANES, Ray, SurfaceInteraction, offset_origin};
use crate::math::{Distribution1D, PI, Rgb, Vec2, Vec3};
use crate::passes::PassSums;
use crate::photon::KdPoint;
use crate::photon::grid::HashGrid;
use crate::photon::kdtree::KdTree;
use crate::photon::trace::{MAX_SEGMENTS, light_distribution, shading_correction};
use crate::props::{Props, SceneResult};
use crate::sampler::Sampler;
use crate::scene::Scene;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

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

/// The strategies a render uses: SmallVCM's five algorithms.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Light tracing.
    Lt,
    /// Progressive photon mapping: merging at the first non-delta camera vertex.
    Ppm,
    /// Bidirectional photon mapping: merging at every camera vertex.
    Bpm,
    /// Bidirectional path tracing: connections.
    Bpt,
    /// Vertex connection and merging: connections and merging.
    Vcm,
}

impl Mode {
    /// The modes by name, as the `mode` parameter takes them.
    pub const ALL: [(&'static str, Mode); 5] =
        [("lt", Mode::Lt), ("ppm", Mode::Ppm), ("bpm", Mode::Bpm), ("bpt", Mode::Bpt), ("vcm", Mode::Vcm)];

    /// Whether camera vertices are connected to lights and to light vertices.
    #[must_use]
    pub fn connects(self) -> bool {
        matches!(self, Mode::Bpt | Mode::Vcm)
    }

    /// Whether camera vertices merge with light vertices.
    #[must_use]
    pub fn merges(self) -> bool {
        matches!(self, Mode::Ppm | Mode::Bpm | Mode::Vcm)
    }

    /// Whether strategies are weighted against each other (`lt` and `ppm` have one each).
    fn weighs(self) -> bool {
        !matches!(self, Mode::Lt | Mode::Ppm)
    }

    /// The mode's name.
    #[must_use]
    pub fn name(self) -> &'static str {
        Mode::ALL.iter().find(|m| m.1 == self).map_or("vcm", |m| m.0)
    }
}

/// The settings of `vcm` and `bdpt`.
#[derive(Clone, Copy, Debug)]
pub struct Vcm {
    /// `max_depth`, `rr_depth`, `hide_emitters`.
    pub mc: MonteCarlo,
    /// The strategies.
    pub mode: Mode,
    /// Connect light vertices to the camera (modes `lt`, `bpt` and `vcm`).
    pub light_image: bool,
    /// r_1 over the scene's bounding radius.
    pub radius_factor: f32,
    /// α of the radius schedule.
    pub radius_alpha: f32,
    /// Where merges find light vertices.
    pub lookup: PhotonLookup,
    /// The integrator's name, `vcm` or `bdpt`, in its settings and log.
    pub name: &'static str,
}

impl Vcm {
    /// `vcm` in `mode` with the default settings.
    #[must_use]
    pub fn new(mode: Mode) -> Vcm {
        Vcm {
            mc: MonteCarlo::default(),
            mode,
            light_image: true,
            radius_factor: 0.003,
            radius_alpha: 0.75,
            lookup: PhotonLookup::Grid,
            name: "vcm",
        }
    }

    /// Reads `vcm`'s parameters (module docs).
    pub fn from_props(props: &Props) -> SceneResult<Vcm> {
        let name = props.get_string("mode", "vcm")?;
        let Some(&(_, mode)) = Mode::ALL.iter().find(|m| m.0 == name) else {
            return Err(props.error("mode", format!("unknown mode '{name}' (use lt, ppm, bpm, bpt or vcm)")));
        };
        let mut v = Vcm { mc: MonteCarlo::from_props(props)?, ..Vcm::new(mode) };
        if mode.connects() {
            v.light_image = props.get_bool("light_image", true)?;
        }
        if mode.merges() {
            v.radius_factor = props.get_float("radius_factor", v.radius_factor)?;
            if !(v.radius_factor > 0.0 && v.radius_factor.is_finite()) {
                return Err(props.invalid("radius_factor", format!("must be positive, not {}", v.radius_factor)));
            }
            v.radius_alpha = props.get_float("radius_alpha", v.radius_alpha)?;
            if !(v.radius_alpha > 0.0 && v.radius_alpha <= 1.0) {
                return Err(props.invalid("radius_alpha", format!("must lie in (0, 1], not {}", v.radius_alpha)));
            }
            v.lookup = PhotonLookup::from_props(props)?;
        }
        Ok(v)
    }

    /// Reads `bdpt`'s parameters (module docs).
    pub fn bdpt_from_props(props: &Props) -> SceneResult<Vcm> {
        let mc = MonteCarlo::from_props(props)?;
        let light_image = props.get_bool(props.either("light_image", "lightImage")?, true)?;
        let direct = props.either("sample_direct", "sampleDirect")?;
        if !props.get_bool(direct, true)? {
            return Err(props
                .invalid(direct, "false is not supported: foton's bdpt always samples the lights at camera vertices"));
        }
        Ok(Vcm { mc, light_image, name: "bdpt", ..Vcm::new(Mode::Bpt) })
    }

    /// Reads the parameters of `props.plugin`, `vcm` or `bdpt`.
    pub fn from_named_props(props: &Props) -> SceneResult<Vcm> {
        if props.plugin == "bdpt" { Vcm::bdpt_from_props(props) } else { Vcm::from_props(props) }
    }

    /// Whether light vertices are splatted to the camera.
    fn splats(&self) -> bool {
        self.light_image && (self.mode == Mode::Lt || self.mode.connects())
    }

    /// r_j for pass `j` (from 1) with r_1 = `r1`.
    #[must_use]
    pub fn radius(&self, r1: f32, j: u32) -> f32 {
        independent::radius(r1, self.radius_alpha, j).max(1e-7)
    }

    /// The settings as the text that parts must share to merge.
    fn settings(&self, scene: &Scene, r1: f32) -> String {
        let mut s = format!(
            "{} mode={} max_depth={} rr_depth={} hide_emitters={:?} light_image={}",
            self.name,
            self.mode.name(),
            self.mc.max_depth,
            self.mc.rr_depth,
            self.mc.hide_emitters,
            self.splats(),
        );
        if self.mode.merges() {
            s += &format!(" radius={r1:e} alpha={} lookup={:?}", self.radius_alpha, self.lookup);
        }
        s + &format!(
            " film={}x{} sampler={} filter={:?}",
            scene.film.width,
            scene.film.height,
            scene.pixel_sampler.name(),
            scene.film.filter
        )
    }

    /// r_1: `radius_factor` times the scene's bounding radius.
    fn first_radius(&self, scene: &Scene) -> f32 {
        self.radius_factor * scene.bounds().bounding_sphere().1
    }

    /// The sums to start from and the first pass to render ([`independent::start`]).
    pub fn start(&self, scene: &Scene, opts: &RenderOptions) -> Result<(PassSums, u32), String> {
        let fresh = PassSums::new(
            scene.film.width,
            scene.film.height,
            opts.seed,
            self.settings(scene, self.first_radius(scene)),
        );
        independent::start(fresh, opts)
    }
}

/// What the weights of one pass share: Georgiev's factors η (merging against connections) and
/// 1/η, each 0 where the mode lacks the strategies it weighs, and the merging radius.
#[derive(Clone, Copy, Debug)]
struct PassWeights {
    /// mis(η), η = π r² N: what a merge counts against a connection.
    vm: f32,
    /// mis(1/η).
    vc: f32,
    /// r².
    r2: f32,
    /// 1 / (π r² N), the merges' density estimate.
    norm: f32,
}

impl PassWeights {
    /// The weights of a pass of `mode` with radius `r` and `paths` light subpaths.
    fn new(mode: Mode, r: f32, paths: f32) -> PassWeights {
        let eta = PI * r * r * paths;
        PassWeights {
            vm: if mode.merges() { mis(eta) } else { 0.0 },
            vc: if mode.connects() { mis(1.0 / eta) } else { 0.0 },
            r2: r * r,
            norm: 1.0 / eta,
        }
    }
}

/// A subpath as it grows: its throughput β and Georgiev's d_VCM, d_VC and d_VM, the running
/// sums from which the weights of the strategies that end at its next vertex follow (every
/// density ratio in them passed through [`mis`]).
#[derive(Clone, Copy, Debug)]
struct SubPath {
    beta: Rgb,
    d_vcm: f32,
    d_vc: f32,
    d_vm: f32,
    /// Segments so far.
    segments: u32,
    /// Whether every lobe sampled so far was a delta lobe.
    specular: bool,
}

impl SubPath {
    /// A light subpath leaving its light: p_direct is the light sample's density of the start
    /// (per area, or per solid angle at infinity), p_emit the emission's, `cos` the cosine at the
    /// start (1 at infinity); d_VCM = p_direct / p_emit, d_VC = cos / p_emit (0 for delta
    /// lights), d_VM = d_VC / mis(η) (Georgiev 2012, eqs. 31–33, 48–50).
    fn light(beta: Rgb, (direct, emission): (f32, f32), cos: f32, delta: bool, f: &PassWeights) -> SubPath {
        let d_vc = if delta { 0.0 } else { mis(cos / emission) };
        SubPath { beta, d_vcm: mis(direct / emission), d_vc, d_vm: d_vc * f.vc, segments: 0, specular: true }
    }

    /// A camera subpath leaving the camera along a direction of density `pdf_dir`, with
    /// `light_paths` light subpaths connected to the camera: d_VCM = N / p_camera.
    fn camera(light_paths: f32, pdf_dir: f32) -> SubPath {
        SubPath { beta: Rgb::ONE, d_vcm: mis(light_paths / pdf_dir), d_vc: 0.0, d_vm: 0.0, segments: 0, specular: true }
    }

    /// The subpath has reached a vertex at squared distance `d2` from the last one
    /// (`far`: not a light at infinity's first segment), with shading cosine `cos` there.
    fn arrive(&mut self, d2: f32, far: bool, cos: f32) {
        if far {
            self.d_vcm *= mis(d2);
        }
        self.d_vcm /= mis(cos);
        self.d_vc /= mis(cos);
        self.d_vm /= mis(cos);
        self.segments += 1;
    }

    /// The subpath leaves its vertex along a direction of cosine `cos` sampled with density
    /// `pdf` (the reverse `rev`), from a delta lobe where `specular`.
    fn leave(&mut self, cos: f32, (pdf, rev): (f32, f32), specular: bool, f: &PassWeights) {
        if specular {
            // A delta lobe's densities both ways cancel: d_VCM ← 0, d_V· ← cos · d_V·.
            self.d_vcm = 0.0;
            self.d_vc *= mis(cos);
            self.d_vm *= mis(cos);
        } else {
            // d_VC ← cos/p→ (d_VC p← + d_VCM + η), d_VM ← cos/p→ (d_VM p← + d_VCM/η + 1),
            // d_VCM ← 1/p→ (Georgiev 2012, eqs. 34–36).
            let g = mis(cos / pdf);
            self.d_vc = g * (self.d_vc * mis(rev) + self.d_vcm + f.vm);
            self.d_vm = g * (self.d_vm * mis(rev) + self.d_vcm * f.vc + 1.0);
            self.d_vcm = mis(1.0 / pdf);
            self.specular = false;
        }
    }

    /// Samples the next direction at `si` (`bsdf`, `wo` local) in transport `mode`: updates β
    /// and the weights' sums, and returns the world direction and η, or `None` where the path
    /// ends.
    fn scatter(
        &mut self,
        si: &SurfaceInteraction,
        (bsdf, wo): (&Bsdf, Vec3),
        mode: TransportMode,
        f: &PassWeights,
        sampler: &mut Sampler,
    ) -> Option<(Vec3, f32)> {
        let bs = bsdf.sample(wo, sampler.next_1d(), sampler.next_2d(), mode)?;
        let wi = si.frame.to_world(bs.wi);
        let correction = match mode {
            TransportMode::Importance => shading_correction(si, wo, wi, bs.wi)?,
            TransportMode::Radiance => 1.0,
        };
        let specular = bs.lobe.is_specular();
        let rev = if specular { bs.pdf } else { bsdf.pdf(bs.wi, wo) };
        self.leave(bs.wi.z.abs(), (bs.pdf, rev), specular, f);
        self.beta *= bs.weight * correction;
        Some((wi, bs.eta))
    }

    /// w for the strategies that would have found this subpath's vertex from the other side
    /// with area density `pdf_area` and left it towards the subpath's previous vertex with
    /// density `rev`: mis(p_A) (η + d_VCM + d_VC mis(p←)) (Georgiev 2012, eqs. 40–41, 45–46).
    fn connection_w(&self, pdf_area: f32, rev: f32, f: &PassWeights) -> f32 {
        mis(pdf_area) * (f.vm + self.d_vcm + self.d_vc * mis(rev))
    }

    /// w for the strategies other than merging here that find this subpath's vertex, merged
    /// with the other subpath's vertex there which it would have left with density `pdf`:
    /// d_VCM/η + d_VM mis(p) (Georgiev 2012, eqs. 38–39).
    fn merge_w(&self, pdf: f32, f: &PassWeights) -> f32 {
        self.d_vcm * f.vc + self.d_vm * mis(pdf)
    }
}

/// The weight of a camera path that hit a light, whose light sample would have found the point
/// with density `direct` and whose emission starts there with density `emission`:
/// 1 / (1 + mis(p_direct) d_VCM + mis(p_emit) d_VC) (Georgiev 2012, eq. 43).
fn hit_weight(direct: f32, emission: f32, path: &SubPath) -> f32 {
    1.0 / (1.0 + mis(direct) * path.d_vcm + mis(emission) * path.d_vc)
}

/// The weight 1 / (1 + w) of a strategy whose alternatives' ratios (each through [`mis`]) add
/// up to `w` (Georgiev 2012, eq. 37).
#[inline]
fn mis_weight(w: f32) -> f32 {
    1.0 / (1.0 + w)
}

/// A light subpath's vertex on a surface with a non-delta lobe, where connections end.
#[derive(Clone, Copy, Debug)]
struct LightVertex {
    si: SurfaceInteraction,
    path: SubPath,
}

/// A light vertex as merges see it.
#[derive(Clone, Copy, Debug)]
struct MergeVertex {
    p: [f32; 3],
    /// The direction the light arrived from (world, towards the previous vertex).
    wi: Vec3,
    beta: Rgb,
    d_vcm: f32,
    d_vm: f32,
    segments: u32,
}

impl KdPoint for MergeVertex {
    #[inline]
    fn pos(&self) -> [f32; 3] {
        self.p
    }
}

impl From<&LightVertex> for MergeVertex {
    fn from(v: &LightVertex) -> MergeVertex {
        let (p, path) = (v.si.p, &v.path);
        MergeVertex {
            p: [p.x, p.y, p.z],
            wi: v.si.wo,
            beta: path.beta,
            d_vcm: path.d_vcm,
            d_vm: path.d_vm,
            segments: path.segments,
        }
    }
}

impl MergeVertex {
    /// Its subpath's sums, for [`SubPath::merge_w`].
    fn path(&self) -> SubPath {
        SubPath {
            beta: self.beta,
            d_vcm: self.d_vcm,
            d_vc: 0.0,
            d_vm: self.d_vm,
            segments: self.segments,
            specular: false,
        }
    }
}

/// The light vertices of a pass in the structure merges look them up in.
#[derive(Default)]
struct Merging {
    points: Vec<MergeVertex>,
    grid: HashGrid<MergeVertex>,
    tree: Option<KdTree<MergeVertex>>,
}

impl Merging {
    /// Holds the light vertices of `rows` for lookups within `radius`, in the memory of the
    /// pass before.
    fn build(&mut self, lookup: PhotonLookup, rows: &[Row], radius: f32) {
        if let Some(tree) = self.tree.take() {
            self.points = tree.into_points();
        }
        self.points.clear();
        self.points.extend(rows.iter().flat_map(|r| r.vertices.iter().map(MergeVertex::from)));
        match lookup {
            PhotonLookup::Grid => self.grid.rebuild(&self.points, 2.0 * radius),
            PhotonLookup::KdTree => self.tree = Some(KdTree::build(std::mem::take(&mut self.points))),
        }
    }

    /// Calls `each` with the light vertices within √`r2` of `x`.
    fn within(&self, x: Vec3, r2: f32, each: impl FnMut(&MergeVertex, f32)) {
        match &self.tree {
            Some(tree) => tree.within(x, r2, each),
            None => self.grid.within(x, r2, each),
        }
    }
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

/// Shadow rays with the values they carry, traced as packets of up to [`LANES`] rays: each
/// value is handed on where its ray is not blocked, in the order the rays came.
#[derive(Clone, Debug, Default)]
struct Shadows<T> {
    rays: Vec<Ray>,
    values: Vec<T>,
}

impl<T: Copy> Shadows<T> {
    /// Holds `value` behind `ray`, tracing the packet once it is full.
    fn push(&mut self, scene: &Scene, (ray, value): (Ray, T), each: &mut impl FnMut(T)) {
        self.rays.push(ray);
        self.values.push(value);
        if self.rays.len() == LANES {
            self.flush(scene, each);
        }
    }

    /// Traces the rays held and hands on the values of those not blocked.
    fn flush(&mut self, scene: &Scene, each: &mut impl FnMut(T)) {
        if self.rays.is_empty() {
            return;
        }
        let blocked = scene.accel.occluded_rays(&scene.shapes, &self.rays, false);
        for (i, &v) in self.values.iter().enumerate() {
            if blocked & (1 << i) == 0 {
                each(v);
            }
        }
        self.rays.clear();
        self.values.clear();
    }
}

/// One image row's light subpaths in a pass.
#[derive(Clone, Debug, Default)]
struct Row {
    /// The vertices of the row's light subpaths, one subpath after another.
    vertices: Vec<LightVertex>,
    /// Where each pixel's subpath ends in `vertices`.
    ends: Vec<u32>,
    /// The light image's splats.
    splats: Vec<Splat>,
    /// Splats dropped as not finite.
    dropped: u64,
    /// Splats whose rays to the camera are not traced yet.
    pending: Shadows<Splat>,
}

impl Row {
    /// Keeps the splat behind `ray` where the camera sees it (where it is finite; else it is
    /// counted as dropped).
    fn splat(&mut self, scene: &Scene, shadow: (Ray, Splat)) {
        let Row { pending, splats, dropped, .. } = self;
        pending.push(scene, shadow, &mut |s| keep(splats, dropped, s));
    }

    /// Traces the splats' rays still held.
    fn flush(&mut self, scene: &Scene) {
        let Row { pending, splats, dropped, .. } = self;
        pending.flush(scene, &mut |s| keep(splats, dropped, s));
    }
}

/// Adds `s` to `splats` where it is finite, else counts it in `dropped`.
fn keep(splats: &mut Vec<Splat>, dropped: &mut u64, s: Splat) {
    if s.1.is_finite() {
        splats.push(s);
    } else {
        *dropped += 1;
    }
}

/// What one pass fills, kept from pass to pass.
struct PassMemory {
    rows: Vec<Row>,
    merging: Merging,
    /// Each pixel's camera sample.
    pixels: Vec<Rgb>,
    film: SplatFilm,
    /// Seconds spent on the light subpaths, the lookup structure and the camera subpaths.
    seconds: [f64; 3],
    /// Light vertices stored, over the passes.
    vertices: u64,
}

impl Vcm {
    /// Traces the light subpath of `sampler`: its vertices into `row.vertices` and, where the
    /// mode splats, their connections to the camera into `row` (some still untraced).
    fn light_path(&self, scene: &Scene, lights: &Lights, f: &PassWeights, sampler: &mut Sampler, row: &mut Row) {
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
        let beta = e.weight * (1.0 / lights.power.pmf(l));
        let mut path = SubPath::light(beta, (direct, emission), cos_light, e.delta, f);
        let mut ray = Ray::new(e.n.map_or(e.o, |n| offset_origin(e.o, n, e.d)), e.d);
        let mut last = e.o;
        let stores = self.mode != Mode::Lt;
        loop {
            let Some(hit) = scene.accel.intersect(&scene.shapes, &ray) else { return };
            let si = scene.accel.interaction(&scene.shapes, &ray, &hit);
            let far = path.segments > 0 || !e.at_infinity;
            let wo = si.frame.to_local(si.wo);
            path.arrive((si.p - last).length_squared(), far, wo.z.abs());
            let bsdf = scene.bsdf(&si);
            let bsdf = &*bsdf;
            if bsdf.has_smooth_lobe() {
                if stores {
                    row.vertices.push(LightVertex { si, path });
                }
                if self.splats()
                    && let Some(shadow) = self.camera_splat(scene, lights, f, (&si, bsdf, wo), &path)
                {
                    row.splat(scene, shadow);
                }
            }
            // A further vertex and the camera would make more than max_depth segments.
            if path.segments + 2 > max_segments {
                return;
            }
            let old = path.beta;
            let Some((wi, _)) = path.scatter(&si, (bsdf, wo), TransportMode::Importance, f, sampler) else { return };
            let Some(beta) = flux_roulette(old, path.beta, path.segments, self.mc.rr_depth, sampler) else { return };
            path.beta = beta;
            last = si.p;
            ray = si.spawn_ray(wi);
        }
    }

    /// The splat of light vertex `si` connected to the camera, w β f(ω_o, ω_c) |cos| W_e
    /// cos θ_c / d² weighted against the strategies with more camera vertices, behind its
    /// shadow ray.
    fn camera_splat(
        &self,
        scene: &Scene,
        lights: &Lights,
        f: &PassWeights,
        (si, bsdf, wo): (&SurfaceInteraction, &Bsdf, Vec3),
        path: &SubPath,
    ) -> Option<(Ray, Splat)> {
        let camera = &scene.camera;
        let (pos, g) = camera.importance(si.p)?;
        let to_camera = (camera.origin - si.p).normalize();
        let wc = si.frame.to_local(to_camera);
        let fc = bsdf.eval(wo, wc, TransportMode::Importance);
        if fc.is_black() {
            return None;
        }
        let fc = fc * shading_correction(si, wo, to_camera, wc)?;
        let weight = if self.mode.weighs() {
            // The camera's density of this vertex, per unit area and light path: g |cos| / N.
            let camera_pdf = g * wc.z.abs() / lights.paths;
            mis_weight(path.connection_w(camera_pdf, bsdf.pdf(wc, wo), f))
        } else {
            1.0
        };
        Some((si.spawn_ray_to(camera.origin, None), (pos, path.beta * fc * (g * weight))))
    }

    /// Camera sample j − 1 of pixel (x, y): the radiance of every strategy of the mode that ends
    /// on its camera subpath, with `vertices` the pixel's light subpath and `merging` the pass's.
    #[allow(clippy::too_many_arguments)]
    fn camera_path(
        &self,
        scene: &Scene,
        lights: &Lights,
        (f, merging): (&PassWeights, &Merging),
        opts: &RenderOptions,
        (x, y): (u32, u32),
        pass: u32,
        (vertices, shadows): (&[LightVertex], &mut Shadows<Rgb>),
    ) -> Rgb {
        let mc = &self.mc;
        let max_segments = mc.max_depth.min(MAX_SEGMENTS);
        if max_segments == 0 {
            return Rgb::ZERO;
        }
        let pixel = u64::from(y) * u64::from(scene.film.width) + u64::from(x);
        let mut sampler = Sampler::new(opts.seed, pixel, u64::from(pass));
        let u = scene.pixel_sampler.position(opts.seed, pixel, pass, 1);
        let filter = scene.film.filter;
        let pos = Vec2::new(x as f32 + 0.5 + filter.sample(u.x), y as f32 + 0.5 + filter.sample(u.y));
        let camera = &scene.camera;
        let mut ray = camera.ray(pos);
        // The light tracer's strategy, where light vertices are splatted.
        let light_tracing = if self.splats() { lights.paths } else { 0.0 };
        let mut path = SubPath::camera(light_tracing, camera.pdf_dir(ray.d));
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
            if path.segments >= max_segments || self.mode == Mode::Lt {
                return l;
            }
            let bsdf = scene.bsdf(&si);
            let bsdf = &*bsdf;
            let next = if self.mode == Mode::Ppm {
                // Merging where sppm gathers, with probability p_s where a delta lobe is the other choice.
                let (smooth, delta) = split_lobes(bsdf, wo, &mut sampler);
                if let Some(p_s) = smooth {
                    let merged = self.merge(merging, f, (&si, bsdf, wo), &path, max_segments);
                    return l + path.beta * merged * (1.0 / p_s);
                }
                delta.or_else(|| sample_delta(bsdf, wo, &mut sampler)).map(|bs| {
                    path.beta *= bs.weight;
                    (si.frame.to_world(bs.wi), bs.eta)
                })
            } else {
                if bsdf.has_smooth_lobe() {
                    if self.mode.connects() {
                        // The light sample and the connections, their shadow rays in packets.
                        let mut add = |c: Rgb| l += c;
                        let light = self.light_sample(scene, lights, f, (&si, bsdf, wo), &path, &mut sampler);
                        if let Some((ray, c)) = light {
                            shadows.push(scene, (ray, path.beta * c), &mut add);
                        }
                        for v in vertices {
                            if v.path.segments + 1 + path.segments > max_segments {
                                break;
                            }
                            if let Some((ray, c)) = connect(scene, f, (&si, bsdf, wo, &path), v) {
                                shadows.push(scene, (ray, path.beta * v.path.beta * c), &mut add);
                            }
                        }
                        shadows.flush(scene, &mut add);
                    }
                    if self.mode.merges() {
                        l += path.beta * self.merge(merging, f, (&si, bsdf, wo), &path, max_segments);
                    }
                }
                path.scatter(&si, (bsdf, wo), TransportMode::Radiance, f, &mut sampler)
            };
            let Some((wi, bs_eta)) = next else { return l };
            eta *= bs_eta;
            match radiance_roulette(path.beta, eta, path.segments, mc.rr_depth, &mut sampler) {
                Some(inv_q) => path.beta *= inv_q,
                None => return l,
            }
            last = si.p;
            ray = si.spawn_ray(wi);
        }
    }

    /// The weight of a camera path of `path.segments` segments that hit an emitter: 1 when
    /// the camera sees it directly; else 0 where merging finds the path (merging without
    /// connections, unless every lobe sampled was a delta lobe), else [`hit_weight`] of
    /// `densities()`, (p_direct, p_emit).
    fn hit(&self, path: &SubPath, densities: impl FnOnce() -> (f32, f32)) -> f32 {
        match self.mode {
            _ if path.segments <= 1 => 1.0,
            Mode::Lt | Mode::Ppm => 1.0,
            Mode::Bpm => f32::from(u8::from(path.specular)),
            Mode::Bpt | Mode::Vcm => {
                let (direct, emission) = densities();
                hit_weight(direct, emission, path)
            }
        }
    }

    /// The emission of `si` seen from `last`, weighted against the other strategies that find
    /// the same path.
    fn emitted_weighted(
        &self,
        scene: &Scene,
        lights: &Lights,
        si: &SurfaceInteraction,
        last: Vec3,
        path: &SubPath,
    ) -> Rgb {
        let le = emitted(scene, si);
        if le.is_black() {
            return le;
        }
        let Some(l) = scene.shapes[si.shape as usize].light.map(|l| l as usize) else { return le };
        let light = &scene.lights[l];
        le * self.hit(path, || {
            // The light sample's density of this point per unit area: p_ω |cos θ_l| / d².
            let to = si.p - last;
            let d2 = to.length_squared();
            let direct = scene.light_pmf() * light.pdf_li(&scene.shapes, last, si.p, si.ng) * si.ng.dot(to).abs()
                / (d2.sqrt() * d2);
            let emission =
                lights.emission_pdf(l, light.pdf_emission(&scene.shapes, lights.sphere, si.p, si.frame.n, si.wo));
            (direct, emission)
        })
    }

    /// The environment's radiance along `d`, weighted as [`Vcm::emitted_weighted`].
    fn environment_weighted(&self, scene: &Scene, lights: &Lights, d: Vec3, path: &SubPath) -> Rgb {
        let le = environment(scene, d);
        let Some(l) = scene.environment.map(|l| l as usize) else { return le };
        if le.is_black() {
            return le;
        }
        let light = &scene.lights[l];
        // The camera sees the environment after `segments` segments and one more.
        let seen = SubPath { segments: path.segments + 1, ..*path };
        le * self.hit(&seen, || {
            let d = d.normalize();
            let direct = scene.light_pmf() * light.environment_pdf(d);
            let emission = lights.emission_pdf(l, light.pdf_emission(&scene.shapes, lights.sphere, Vec3::ZERO, -d, -d));
            (direct, emission)
        })
    }

    /// One light sample at camera vertex `si`, f L_e / p_light weighted against the camera path
    /// hitting the light (w_light) and the strategies with more light vertices (w_camera),
    /// behind its shadow ray.
    fn light_sample(
        &self,
        scene: &Scene,
        lights: &Lights,
        f: &PassWeights,
        (si, bsdf, wo): (&SurfaceInteraction, &Bsdf, Vec3),
        path: &SubPath,
        sampler: &mut Sampler,
    ) -> Option<(Ray, Rgb)> {
        let (u_light, u_sel, u) = (sampler.next_1d(), sampler.next_1d(), sampler.next_2d());
        if path.segments + 1 > self.mc.max_depth {
            return None;
        }
        let (l, _) = scene.pick_light_index(u_light)?;
        let light = &scene.lights[l];
        let ls = light.sample_li(&scene.shapes, si.p, u_sel, u)?;
        if ls.pdf.is_nan() || ls.pdf <= 0.0 || ls.li.is_black() {
            return None;
        }
        let wi = si.frame.to_local(ls.wi);
        let fc = bsdf.eval(wo, wi, TransportMode::Radiance);
        if fc.is_black() {
            return None;
        }
        let pick = scene.light_pmf();
        let n_light = ls.n.unwrap_or(-ls.wi);
        let emission = lights.emission_pdf(l, light.pdf_emission(&scene.shapes, lights.sphere, ls.p, n_light, -ls.wi));
        let cos_light = ls.n.map_or(1.0, |n| n.dot(ls.wi).abs());
        // The sample's solid-angle density (a point light's area density 1 is d² per sr).
        let direct = if ls.is_delta && ls.distance.is_finite() { ls.distance * ls.distance } else { ls.pdf };
        let bsdf_pdf = if ls.is_delta { 0.0 } else { bsdf.pdf(wo, wi) };
        // w_light = p_bsdf / p_direct; w_camera as a connection with p_emit cos θ / (p_direct cos θ_l).
        let w_light = mis(bsdf_pdf / (pick * direct));
        let w_camera = path.connection_w(emission * wi.z.abs() / (pick * direct * cos_light), bsdf.pdf(wi, wo), f);
        let shadow = if ls.distance.is_finite() { si.spawn_ray_to(ls.p, ls.n) } else { si.spawn_ray(ls.wi) };
        Some((shadow, fc * ls.li * (mis_weight(w_light + w_camera) / (pick * ls.pdf))))
    }

    /// The light vertices within r of camera vertex `si` merged with it: Σ w f_r(ω_o, ω_l) β_l
    /// / (π r² N) over those that make at most `max_segments` segments with the camera path.
    fn merge(
        &self,
        merging: &Merging,
        f: &PassWeights,
        (si, bsdf, wo): (&SurfaceInteraction, &Bsdf, Vec3),
        path: &SubPath,
        max_segments: u32,
    ) -> Rgb {
        let mut sum = Rgb::ZERO;
        let weighs = self.mode.weighs();
        merging.within(si.p, f.r2, |v, _| {
            if v.segments + path.segments > max_segments {
                return;
            }
            let wi = si.frame.to_local(v.wi);
            if wi.z.abs() < 1e-6 {
                return;
            }
            let fr = bsdf.eval(wo, wi, TransportMode::Radiance) * (1.0 / wi.z.abs());
            if fr.is_black() {
                return;
            }
            let weight = if weighs {
                mis_weight(v.path().merge_w(bsdf.pdf(wo, wi), f) + path.merge_w(bsdf.pdf(wi, wo), f))
            } else {
                1.0
            };
            sum += fr * v.beta * weight;
        });
        sum * f.norm
    }

    /// Pass `j` (from 1) added to `sums`, in `mem`; `None` when cancelled (with `sums`
    /// unchanged). Returns the pixel values and splats dropped as not finite; adds the seconds
    /// spent on the light subpaths, the merges' lookup structure and the camera subpaths to
    /// `mem.seconds`.
    fn pass(
        &self,
        scene: &Scene,
        (lights, r1): (&Lights, f32),
        opts: &RenderOptions,
        j: u32,
        mem: &mut PassMemory,
        sums: &mut PassSums,
    ) -> Option<u64> {
        let pass = j - 1;
        let w = scene.film.width as usize;
        let n = u64::from(scene.film.width) * u64::from(scene.film.height);
        let r = self.radius(r1, j);
        let f = PassWeights::new(self.mode, r, lights.paths);
        let cancelled = || opts.cancel.load(Ordering::Relaxed);
        let t0 = Instant::now();
        // The light subpaths, one per pixel; a row per work item, so that a thread that runs
        // out can take any row left.
        let traced = mem.rows.par_iter_mut().enumerate().with_max_len(1).all(|(y, row)| {
            if cancelled() {
                return false;
            }
            row.vertices.clear();
            row.ends.clear();
            row.splats.clear();
            row.dropped = 0;
            for x in 0..w {
                let pixel = (y * w + x) as u64;
                let mut sampler = Sampler::new(opts.seed, LIGHT_STREAM, u64::from(pass) * n + pixel);
                self.light_path(scene, lights, &f, &mut sampler, row);
                row.ends.push(row.vertices.len() as u32);
            }
            row.flush(scene);
            true
        });
        if !traced {
            return None;
        }
        let t1 = Instant::now();
        mem.vertices += mem.rows.iter().map(|r| r.vertices.len() as u64).sum::<u64>();
        if self.mode.merges() {
            mem.merging.build(self.lookup, &mem.rows, r);
        }
        let t2 = Instant::now();
        // The camera subpaths.
        let (rows, merging) = (&mem.rows, &mem.merging);
        let bad = AtomicU64::new(rows.iter().map(|r| r.dropped).sum());
        // A row per work item, so that a thread that runs out can take any row left.
        let done =
            mem.pixels.par_chunks_mut(w).zip(rows.par_iter()).enumerate().with_max_len(1).all(|(y, (pixels, row))| {
                if cancelled() {
                    return false;
                }
                let (mut dropped, mut shadows) = (0, Shadows::default());
                for (x, out) in pixels.iter_mut().enumerate() {
                    let start = if x == 0 { 0 } else { row.ends[x - 1] as usize };
                    let vertices = &row.vertices[start..row.ends[x] as usize];
                    let at = (x as u32, y as u32);
                    let l = self.camera_path(scene, lights, (&f, merging), opts, at, pass, (vertices, &mut shadows));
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
        if !done {
            return None;
        }
        let t3 = Instant::now();
        for (s, (a, b)) in mem.seconds.iter_mut().zip([(t0, t1), (t1, t2), (t2, t3)]) {
            *s += (b - a).as_secs_f64();
        }
        // The pass's pixel values: the camera sample and the light image.
        mem.film.clear();
        if self.splats() {
            let splats: Vec<&[Splat]> = rows.iter().map(|r| r.splats.as_slice()).collect();
            mem.film.add_all(&splats);
        }
        let light = mem.film.develop(1.0 / f64::from(lights.paths));
        let bad = bad.into_inner()
            + sums
                .sums
                .par_iter_mut()
                .zip(mem.pixels.par_iter().zip(&light.data))
                .map(|(s, (c, l))| u64::from(!PassSums::add(s, *c + *l)))
                .sum::<u64>();
        sums.record(j, j);
        Some(bad)
    }
}

/// Camera vertex `si` (with its BSDF, local ω_o and subpath) connected to light vertex `v`,
/// f_c f_l / d² (each f with its cosine) weighted against every other strategy, behind its
/// shadow ray.
fn connect(
    scene: &Scene,
    f: &PassWeights,
    (si, bsdf, wo, path): (&SurfaceInteraction, &Bsdf, Vec3, &SubPath),
    v: &LightVertex,
) -> Option<(Ray, Rgb)> {
    let to = v.si.p - si.p;
    let d2 = to.length_squared();
    let dir = to * (1.0 / d2.sqrt());
    let wc = si.frame.to_local(dir);
    let f_c = bsdf.eval(wo, wc, TransportMode::Radiance);
    if f_c.is_black() || d2.is_nan() || d2 <= 0.0 {
        return None;
    }
    let light_bsdf = scene.bsdf(&v.si);
    let light_bsdf = &*light_bsdf;
    let (wo_l, wl) = (v.si.frame.to_local(v.si.wo), v.si.frame.to_local(-dir));
    let f_l = light_bsdf.eval(wo_l, wl, TransportMode::Importance);
    if f_l.is_black() {
        return None;
    }
    let correction = shading_correction(&v.si, wo_l, -dir, wl)?;
    // Each side's density of the other's vertex per unit area: p_ω |cos| / d².
    let camera_pdf = bsdf.pdf(wo, wc) * wl.z.abs() / d2;
    let light_pdf = light_bsdf.pdf(wo_l, wl) * wc.z.abs() / d2;
    let w_light = v.path.connection_w(camera_pdf, light_bsdf.pdf(wl, wo_l), f);
    let w_camera = path.connection_w(light_pdf, bsdf.pdf(wc, wo), f);
    let shadow = si.spawn_ray_to(v.si.p, Some(v.si.ng));
    Some((shadow, f_c * f_l * (correction * mis_weight(w_light + w_camera) / d2)))
}

impl Integrator for Vcm {
    fn render(&self, scene: &Scene, opts: &RenderOptions) -> RenderResult {
        let t0 = Instant::now();
        let (w, h) = (scene.film.width, scene.film.height);
        let start = match self.start(scene, opts) {
            Ok(s) => s,
            Err(e) => return RenderResult::refused(w, h, &e),
        };
        let r1 = self.first_radius(scene);
        let count = w as usize * h as usize;
        let mut mem = PassMemory {
            rows: vec![Row::default(); h as usize],
            merging: Merging::default(),
            pixels: vec![Rgb::ZERO; count],
            film: SplatFilm::new(w, h, scene.film.filter),
            seconds: [0.0; 3],
            vertices: 0,
        };
        let power = light_distribution(scene);
        let lights = power.map(|power| Lights { power, sphere: scene.bounds().bounding_sphere(), paths: count as f32 });
        let run = independent::run(
            opts,
            start,
            u32::MAX,
            |j, _, sums| match &lights {
                Some(lights) => self.pass(scene, (lights, r1), opts, j, &mut mem, sums),
                // Without a light that emits, every pass is black.
                None => {
                    sums.record(j, j);
                    Some(0)
                }
            },
            |j, _, sums| {
                let radius =
                    if self.mode.merges() { format!("radius {:.4}, ", self.radius(r1, j)) } else { String::new() };
                format!("{radius}noise RMSE {}", independent::noise_text(sums))
            },
        );
        let sums = &run.sums;
        let radius = if self.mode.merges() {
            let last = self.radius(r1, (run.first + run.done).saturating_sub(1).max(1));
            format!("; radius {r1:.4} → {last:.4}")
        } else {
            String::new()
        };
        let [light, lookup, camera] = mem.seconds;
        let head = format!(
            "{} ({}): passes {} ({} now, in {:.2} s: light subpaths {light:.2}, lookup structure {lookup:.2}, camera subpaths {camera:.2}); {} light vertices ({:.2} M/s){radius}; noise RMSE {}",
            self.name,
            self.mode.name(),
            independent::held_text(sums),
            run.done,
            t0.elapsed().as_secs_f64(),
            mem.vertices,
            mem.vertices as f64 / light.max(1e-9) * 1e-6,
            independent::noise_text(sums),
        );
        run.into_result(opts, head)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The light's area (one light, emitting with a cosine density).
    const AREA: f32 = 0.7;
    /// The camera's solid-angle density of the direction to the path's last inner vertex.
    const CAMERA_PDF: f32 = 1.7;
    /// Light subpaths per pass.
    const PATHS: f32 = 1000.0;
    /// A delta lobe's density both ways (it cancels).
    const DELTA_PDF: f32 = 3.0;

    /// A path x_0 (on the light) … x_k (the camera) and which of its inner vertices are mirrors
    /// (the others are diffuse).
    struct Path {
        x: Vec<Vec3>,
        n: Vec<Vec3>,
        specular: Vec<bool>,
    }

    impl Path {
        /// A random path of `k` segments, no cosine below 0.1.
        fn random(k: usize, sampler: &mut Sampler) -> Path {
            let mut point = || Vec3::new(sampler.next_1d(), sampler.next_1d(), sampler.next_1d()) * 2.0;
            let x: Vec<Vec3> = (0..=k).map(|_| point()).collect();
            let (mut n, mut specular) = (Vec::new(), Vec::new());
            for i in 0..=k {
                loop {
                    let d = Vec3::new(sampler.next_1d(), sampler.next_1d(), sampler.next_1d()) - Vec3::splat(0.5);
                    let ni = d.normalize();
                    let ok = [i.checked_sub(1), Some(i + 1).filter(|&j| j <= k)]
                        .into_iter()
                        .flatten()
                        .all(|j| ni.dot((x[j] - x[i]).normalize()).abs() > 0.1);
                    if d.length() > 0.05 && ok {
                        n.push(ni);
                        break;
                    }
                }
                specular.push(i > 0 && i < k && sampler.next_1d() < 0.3);
            }
            Path { x, n, specular }
        }

        fn k(&self) -> usize {
            self.x.len() - 1
        }

        fn d2(&self, i: usize, j: usize) -> f32 {
            (self.x[j] - self.x[i]).length_squared()
        }

        /// |cos| at x_i towards x_j.
        fn cos(&self, i: usize, j: usize) -> f32 {
            self.n[i].dot((self.x[j] - self.x[i]).normalize()).abs()
        }

        /// The density of leaving x_i towards x_j (per solid angle; diffuse: cos/π).
        fn pdf(&self, i: usize, j: usize) -> f32 {
            if self.specular[i] { DELTA_PDF } else { self.cos(i, j) / PI }
        }

        /// The emission's density of x_0 → x_1: (1/A) cos/π.
        fn emission(&self) -> f32 {
            self.cos(0, 1) / (PI * AREA)
        }

        /// The light subpath x_0 … x_s, arrived at x_s.
        fn light(&self, s: usize, f: &PassWeights) -> SubPath {
            let mut p = SubPath::light(Rgb::ONE, (1.0 / AREA, self.emission()), self.cos(0, 1), false, f);
            for i in 1..=s {
                p.arrive(self.d2(i - 1, i), true, self.cos(i, i - 1));
                if i < s {
                    p.leave(self.cos(i, i + 1), (self.pdf(i, i + 1), self.pdf(i, i - 1)), self.specular[i], f);
                }
            }
            p
        }

        /// The camera subpath x_k … x_t, arrived at x_t.
        fn camera(&self, t: usize, light_paths: f32, f: &PassWeights) -> SubPath {
            let mut p = SubPath::camera(light_paths, CAMERA_PDF);
            for i in (t..self.k()).rev() {
                p.arrive(self.d2(i + 1, i), true, self.cos(i, i + 1));
                if i > t {
                    p.leave(self.cos(i, i - 1), (self.pdf(i, i - 1), self.pdf(i, i + 1)), self.specular[i], f);
                }
            }
            p
        }

        /// The weights `vcm` gives this path in each of the strategies it samples it with.
        fn weights(&self, vcm: &Vcm, f: &PassWeights) -> Vec<f32> {
            let k = self.k();
            let light_paths = if vcm.splats() { PATHS } else { 0.0 };
            let mut w = Vec::new();
            // The camera path hits the light.
            let c = self.camera(0, light_paths, f);
            w.push(vcm.hit(&c, || (1.0 / AREA, self.emission())));
            if vcm.mode.connects() {
                // A light sample at x_1 (solid-angle density (1/A) d²/cos θ_l).
                if !self.specular[1] {
                    let c = self.camera(1, light_paths, f);
                    let direct = self.d2(0, 1) / (AREA * self.cos(0, 1));
                    let w_light = mis(self.pdf(1, 0) / direct);
                    let ratio = self.emission() * self.cos(1, 0) / (direct * self.cos(0, 1));
                    w.push(mis_weight(w_light + c.connection_w(ratio, self.pdf(1, 2), f)));
                }
                // Light vertex x_{s−1} connected to camera vertex x_s.
                for s in 2..k {
                    if self.specular[s - 1] || self.specular[s] {
                        continue;
                    }
                    let (l, c) = (self.light(s - 1, f), self.camera(s, light_paths, f));
                    let d2 = self.d2(s - 1, s);
                    let camera_pdf = self.pdf(s, s - 1) * self.cos(s - 1, s) / d2;
                    let light_pdf = self.pdf(s - 1, s) * self.cos(s, s - 1) / d2;
                    let w_light = l.connection_w(camera_pdf, self.pdf(s - 1, s - 2), f);
                    let w_camera = c.connection_w(light_pdf, self.pdf(s, s + 1), f);
                    w.push(mis_weight(w_light + w_camera));
                }
                // Light vertex x_{k−1} connected to the camera.
                if vcm.splats() && !self.specular[k - 1] {
                    let l = self.light(k - 1, f);
                    let camera_pdf = CAMERA_PDF * self.cos(k - 1, k) / (self.d2(k - 1, k) * PATHS);
                    w.push(mis_weight(l.connection_w(camera_pdf, self.pdf(k - 1, k - 2), f)));
                }
            }
            if vcm.mode.merges() {
                for i in (1..k).filter(|&i| !self.specular[i]) {
                    let (l, c) = (self.light(i, f), self.camera(i, light_paths, f));
                    let v = MergeVertex { segments: l.segments, d_vcm: l.d_vcm, d_vm: l.d_vm, ..merge_vertex() };
                    w.push(mis_weight(v.path().merge_w(self.pdf(i, i - 1), f) + c.merge_w(self.pdf(i, i + 1), f)));
                }
            }
            w
        }
    }

    fn merge_vertex() -> MergeVertex {
        MergeVertex { p: [0.0; 3], wi: Vec3::Z, beta: Rgb::ONE, d_vcm: 0.0, d_vm: 0.0, segments: 0 }
    }

    #[test]
    fn the_weights_of_a_path_sum_to_one_over_its_strategies() {
        // Random paths of 2 to 8 segments through diffuse and mirror vertices: whatever
        // strategies a mode has for a path, their weights lie in [0, 1] and sum to 1. A
        // recursion that drops a term (a cosine, a distance, η) breaks the sum.
        let mut sampler = Sampler::new(7, 0, 0);
        let modes = [
            (Vcm::new(Mode::Vcm), 0.02),
            (Vcm::new(Mode::Vcm), 0.2),
            (Vcm::new(Mode::Bpm), 0.02),
            (Vcm::new(Mode::Bpt), 0.02),
            (Vcm { light_image: false, ..Vcm::new(Mode::Bpt) }, 0.02),
        ];
        let mut several = 0;
        for trial in 0..4000 {
            let path = Path::random(2 + trial % 7, &mut sampler);
            for (vcm, r) in &modes {
                let f = PassWeights::new(vcm.mode, *r, PATHS);
                let w = path.weights(vcm, &f);
                let sum: f32 = w.iter().sum();
                assert!(w.iter().all(|w| (0.0..=1.0 + 1e-6).contains(w)), "{:?}: weights {w:?}", vcm.mode);
                assert!((sum - 1.0).abs() < 2e-4, "{:?} r {r}: weights {w:?} sum to {sum}", vcm.mode);
                if vcm.mode == Mode::Vcm && w.len() > 4 && w.iter().filter(|&&w| w > 0.01).count() > 2 {
                    several += 1;
                }
            }
        }
        // Most paths have several strategies that count.
        assert!(several > 1000, "{several}");
    }
}
