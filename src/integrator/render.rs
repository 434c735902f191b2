//! The image loop shared by the integrators that estimate radiance per camera ray: 32 × 32
//! tiles in parallel, one pass of one sample per pixel after another, filter splatting into
//! per-tile blocks merged in a fixed order. A tile's samples of one pass go to the integrator
//! as one batch ([`SampleIntegrator::li_batch`]), in 4 × 4 blocks of pixels. Sample `s` of
//! pixel `p` draws its random numbers from (seed, p, s), so the image is bitwise identical for
//! any thread count. An interrupted render keeps every finished pass.

use crate::film::{Block, Film};
use crate::geometry::Ray;
use crate::image::Image;
use crate::math::{Rgb, Vec2};
use crate::sampler::{PixelSampler, Sampler};
use crate::scene::Scene;
use rayon::prelude::*;
use std::io::IsTerminal;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::Instant;

/// How to render.
#[derive(Clone, Debug)]
pub struct RenderOptions {
    /// Samples per pixel.
    pub spp: u32,
    /// Seed of all random numbers.
    pub seed: u64,
    /// Show a progress bar on stderr (only when it is a terminal).
    pub progress: bool,
    /// Set to stop early (Ctrl-C); finished passes are kept.
    pub cancel: Arc<AtomicBool>,
    /// Also develop each component of the integrator (if it has any) as an image.
    pub components: bool,
    /// The first pass to render, from 0: integrators whose passes are independent
    /// (`pmpasses`) render passes `first_pass..first_pass + spp`; the others start at 0.
    pub first_pass: u32,
    /// A render stopped before, to go on from (`pmpasses`, `sppm`): the render adds passes
    /// after the last it holds until it holds `spp`, as if it had never stopped.
    pub resume: Option<Resume>,
    /// Called after each pass with what the render holds, e.g. to write the image now and then.
    pub on_pass: Option<PassHook>,
    /// Stop once the image's noise, estimated from the spread of the passes, is at most this
    /// RMSE (`pmpasses`).
    pub target_error: Option<f64>,
    /// When the render will be stopped (`--time-limit`), for the progress message's ETA.
    pub deadline: Option<Instant>,
}

/// The state of a stopped render, read from its EXR.
#[derive(Clone, Debug)]
pub enum Resume {
    /// `pmpasses`' passes.
    Passes(crate::passes::PassSums),
    /// `sppm`'s pixel statistics.
    Sppm(super::SppmState),
}

/// What a render holds after a pass, for a [`PassHook`].
pub struct Snapshot<'a> {
    /// Passes finished (for `sppm` and `pmpasses` with those resumed; samples per pixel for
    /// the others).
    pub passes: u32,
    /// Develops the image so far.
    pub image: &'a dyn Fn() -> Image,
    /// Writes the EXR that `--resume` (and for `pmpasses`, `foton merge`) reads, where the
    /// integrator can go on from its state.
    pub exr: Option<&'a WriteExr<'a>>,
}

/// Writes a render's state into the EXR at a path.
pub type WriteExr<'a> = dyn Fn(&std::path::Path) -> anyhow::Result<()> + 'a;

/// A function called after each pass with the render's [`Snapshot`].
#[derive(Clone)]
pub struct PassHook(pub Arc<dyn Fn(&Snapshot<'_>) + Send + Sync>);

impl PassHook {
    /// Calls the hook, if there is one.
    pub fn call(hook: Option<&PassHook>, snapshot: &Snapshot<'_>) {
        if let Some(h) = hook {
            (h.0)(snapshot);
        }
    }
}

impl std::fmt::Debug for PassHook {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("PassHook")
    }
}

/// The progress message of a render in passes: pass `j`, `done` of `total` passes in this run
/// since `t0`, with an ETA bounded by the deadline; `extra` follows.
#[must_use]
pub fn pass_message(opts: &RenderOptions, t0: Instant, (j, done, total): (u32, u32, u32), extra: &str) -> String {
    let secs = t0.elapsed().as_secs_f64();
    let rate = f64::from(done) / secs.max(1e-9);
    let mut eta = f64::from(total.saturating_sub(done)) / rate.max(1e-300);
    if let Some(d) = opts.deadline {
        eta = eta.min(d.saturating_duration_since(Instant::now()).as_secs_f64());
    }
    format!("pass {j}: {rate:.2} passes/s, ETA {}, {extra}", seconds_text(eta))
}

/// Seconds as "42 s", "3 min 5 s" or "2 h 10 min".
fn seconds_text(s: f64) -> String {
    let s = s.clamp(0.0, 1e9).round() as u64;
    match s {
        0..60 => format!("{s} s"),
        60..3600 => format!("{} min {} s", s / 60, s % 60),
        _ => format!("{} h {} min", s / 3600, s % 3600 / 60),
    }
}

impl RenderOptions {
    /// Options for a quiet render that runs to the end.
    #[must_use]
    pub fn new(spp: u32, seed: u64) -> RenderOptions {
        RenderOptions {
            spp,
            seed,
            progress: false,
            cancel: Arc::new(AtomicBool::new(false)),
            components: false,
            first_pass: 0,
            resume: None,
            on_pass: None,
            target_error: None,
            deadline: None,
        }
    }
}

/// A rendered image.
#[derive(Clone, Debug)]
pub struct RenderResult {
    /// The image.
    pub image: Image,
    /// Samples per pixel actually taken (less than asked when interrupted).
    pub spp_done: u32,
    /// Samples whose estimate was NaN or infinite and was dropped.
    pub invalid_samples: u64,
    /// The integrator's messages for the user (photon counts, timings).
    pub log: Vec<String>,
    /// Component images (name, image) when [`RenderOptions::components`] asked for them.
    pub components: Vec<(&'static str, Image)>,
    /// The exact sums of the passes rendered, from integrators whose passes merge (`pmpasses`).
    pub passes: Option<crate::passes::PassSums>,
    /// `sppm`'s state after its last pass, to resume from.
    pub sppm: Option<super::SppmState>,
}

impl RenderResult {
    /// A render that did not start: a black `width` × `height` image and `error` in the log.
    #[must_use]
    pub fn refused(width: u32, height: u32, error: &str) -> RenderResult {
        RenderResult {
            image: Image { width, height, data: vec![Rgb::ZERO; width as usize * height as usize] },
            spp_done: 0,
            invalid_samples: 0,
            log: vec![format!("error: {error}")],
            components: Vec::new(),
            passes: None,
            sppm: None,
        }
    }
}

/// Estimates the radiance arriving along one camera ray.
pub trait SampleIntegrator: Sync {
    /// L(ray), drawing random numbers from `sampler`.
    fn li(&self, scene: &Scene, ray: &Ray, sampler: &mut Sampler) -> Rgb;

    /// L for each of `rays`, ray i drawing from `samplers[i]`, into `out[i]`: the same
    /// estimates as [`SampleIntegrator::li`] (the default calls it), for integrators that
    /// trace many paths at once.
    fn li_batch(&self, scene: &Scene, rays: &[Ray], samplers: &mut [Sampler], out: &mut [Rgb]) {
        for ((ray, sampler), o) in rays.iter().zip(samplers).zip(out) {
            *o = self.li(scene, ray, sampler);
        }
    }

    /// Names of the parts L splits into (at most 4), or none.
    fn component_names(&self) -> &'static [&'static str] {
        &[]
    }

    /// L(ray) split into the parts that [`SampleIntegrator::component_names`] names; they sum
    /// to [`SampleIntegrator::li`] for the same random numbers.
    fn li_components(&self, scene: &Scene, ray: &Ray, sampler: &mut Sampler) -> [Rgb; 4] {
        [self.li(scene, ray, sampler), Rgb::ZERO, Rgb::ZERO, Rgb::ZERO]
    }
}

const TILE: u32 = 32;

/// The per-thread buffers of a tile's batch of samples (in the batch's order, and the
/// position in the batch of each pixel in row order).
#[derive(Default)]
struct TileScratch {
    order: Vec<(u32, u32)>,
    pos: Vec<Vec2>,
    rays: Vec<Ray>,
    samplers: Vec<Sampler>,
    l: Vec<Rgb>,
    at: Vec<usize>,
}

/// Renders `scene` with `integrator` at `opts.spp` samples per pixel.
pub fn render_samples(scene: &Scene, opts: &RenderOptions, integrator: &impl SampleIntegrator) -> RenderResult {
    let (w, h) = (scene.film.width, scene.film.height);
    let filter = scene.film.filter;
    let tiles: Vec<(u32, u32, u32, u32)> = (0..h.div_ceil(TILE))
        .flat_map(|ty| (0..w.div_ceil(TILE)).map(move |tx| (tx * TILE, ty * TILE)))
        .map(|(x, y)| (x, y, TILE.min(w - x), TILE.min(h - y)))
        .collect();
    // One sample per pixel per pass: a render stopped by Ctrl-C or --time-limit loses at most
    // one pass, and cheap passes cost only a merge of the tiles.
    let passes = opts.spp;
    let bar = progress_bar(opts.progress, u64::from(passes) * tiles.len() as u64);
    let names = if opts.components { integrator.component_names() } else { &[] };
    let invalid = AtomicU64::new(0);
    // The image and then one film per component.
    let mut films: Vec<Film> = (0..=names.len()).map(|_| Film::new(w, h)).collect();
    let mut spp_done = 0;
    // Each thread's buffers, kept over the passes.
    let scratch: Vec<Mutex<TileScratch>> = (0..rayon::current_num_threads()).map(|_| Mutex::default()).collect();
    for pass in 0..passes {
        let blocks: Vec<Option<Vec<Block>>> = tiles
            .par_iter()
            // A work item of one tile: a thread that runs out takes any tile not yet begun
            // (rayon's own split would leave runs of tiles that a thread cannot share).
            .with_max_len(1)
            .map(|&(x0, y0, tw, th)| {
                if opts.cancel.load(Ordering::Relaxed) {
                    return None;
                }
                let thread = rayon::current_thread_index().unwrap_or(0) % scratch.len();
                let scratch = &mut *scratch[thread].lock().unwrap_or_else(PoisonError::into_inner);
                let mut blocks: Vec<Block> = films.iter().map(|_| Block::new(x0, y0, tw, th, filter)).collect();
                let tile = Tile { x0, y0, w: tw, h: th, sample: pass };
                let bad = if names.is_empty() {
                    batch_tile(scene, opts, integrator, &tile, scratch, &mut blocks[0])
                } else {
                    component_tile(scene, opts, integrator, &tile, &mut blocks)
                };
                invalid.fetch_add(bad, Ordering::Relaxed);
                if let Some(b) = &bar {
                    b.inc(1);
                }
                Some(blocks)
            })
            .collect();
        if blocks.iter().any(Option::is_none) {
            break;
        }
        for (f, film) in films.iter_mut().enumerate() {
            let of_film: Vec<&Block> = blocks.iter().flatten().map(|tile| &tile[f]).collect();
            film.merge_all(&of_film);
        }
        spp_done = pass + 1;
        PassHook::call(opts.on_pass.as_ref(), &Snapshot { passes: spp_done, image: &|| films[0].develop(), exr: None });
    }
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let components = names.iter().zip(&films[1..]).map(|(&n, f)| (n, f.develop())).collect();
    RenderResult {
        image: films[0].develop(),
        spp_done,
        invalid_samples: invalid.into_inner(),
        log: Vec::new(),
        components,
        passes: None,
        sppm: None,
    }
}

/// One pass over one tile: its pixels and the sample index they take.
struct Tile {
    x0: u32,
    y0: u32,
    w: u32,
    h: u32,
    sample: u32,
}

/// The camera ray of `tile.sample` at pixel (x, y), its film position and its sampler.
fn camera_sample(scene: &Scene, opts: &RenderOptions, tile: &Tile, (x, y): (u32, u32)) -> (Ray, Vec2, Sampler) {
    let pixel = u64::from(y) * u64::from(scene.film.width) + u64::from(x);
    let pos = Vec2::new(x as f32, y as f32) + scene.pixel_sampler.position(opts.seed, pixel, tile.sample, opts.spp);
    (scene.camera.ray(pos), pos, Sampler::new(opts.seed, pixel, u64::from(tile.sample)))
}

/// Renders a tile's samples as one batch, in 4 × 4 blocks of pixels so that neighbouring rays
/// travel together, and splats them in row order; returns how many were not finite.
fn batch_tile(
    scene: &Scene,
    opts: &RenderOptions,
    integrator: &impl SampleIntegrator,
    tile: &Tile,
    scratch: &mut TileScratch,
    block: &mut Block,
) -> u64 {
    let blocks_of_4 = |lo: u32, n: u32| (lo..lo + n).step_by(4).map(move |b| b..(b + 4).min(lo + n));
    let TileScratch { order, pos, rays, samplers, l, at } = scratch;
    order.clear();
    order.extend(
        blocks_of_4(tile.y0, tile.h)
            .flat_map(|ys| blocks_of_4(tile.x0, tile.w).map(move |xs| (ys.clone(), xs)))
            .flat_map(|(ys, xs)| ys.flat_map(move |y| xs.clone().map(move |x| (x, y)))),
    );
    pos.clear();
    rays.clear();
    samplers.clear();
    let mut rest = &order[..];
    #[cfg(target_arch = "x86_64")]
    if let level @ (crate::simd::Level::Avx2 | crate::simd::Level::Avx512) = crate::simd::level()
        && matches!(scene.pixel_sampler, PixelSampler::LowDiscrepancy | PixelSampler::Independent)
    {
        let mut blocks = order.chunks_exact(16);
        for xy in blocks.by_ref() {
            // SAFETY: the CPU has the level's features.
            unsafe { camera_samples_16(level, scene, opts, tile, xy, (rays, pos, samplers)) };
        }
        rest = blocks.remainder();
    }
    for &xy in rest {
        let (ray, p, sampler) = camera_sample(scene, opts, tile, xy);
        rays.push(ray);
        pos.push(p);
        samplers.push(sampler);
    }
    l.clear();
    l.resize(order.len(), Rgb::ZERO);
    integrator.li_batch(scene, rays, samplers, l);
    at.clear();
    at.resize(order.len(), 0);
    for (k, &(x, y)) in order.iter().enumerate() {
        at[((y - tile.y0) * tile.w + (x - tile.x0)) as usize] = k;
    }
    let mut bad = 0;
    for &k in at.iter() {
        if l[k].is_finite() {
            block.put(pos[k], l[k]);
        } else {
            bad += 1;
        }
    }
    bad
}

/// Renders a tile's samples one by one, split into the integrator's components (the image in
/// `blocks[0]`, then one block per component); returns how many were not finite.
fn component_tile(
    scene: &Scene,
    opts: &RenderOptions,
    integrator: &impl SampleIntegrator,
    tile: &Tile,
    blocks: &mut [Block],
) -> u64 {
    let mut bad = 0;
    for y in tile.y0..tile.y0 + tile.h {
        for x in tile.x0..tile.x0 + tile.w {
            let (ray, pos, mut sampler) = camera_sample(scene, opts, tile, (x, y));
            let parts = integrator.li_components(scene, &ray, &mut sampler);
            let l = parts.iter().fold(Rgb::ZERO, |a, &b| a + b);
            if l.is_finite() {
                blocks[0].put(pos, l);
                for (b, &p) in blocks[1..].iter_mut().zip(&parts) {
                    b.put(pos, p);
                }
            } else {
                bad += 1;
            }
        }
    }
    bad
}

#[cfg(target_arch = "x86_64")]
mod camera_lanes;
#[cfg(target_arch = "x86_64")]
use camera_lanes::camera_samples_16;

pub(super) fn progress_bar(wanted: bool, len: u64) -> Option<indicatif::ProgressBar> {
    if !wanted || !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = indicatif::ProgressBar::new(len);
    let style =
        indicatif::ProgressStyle::with_template("{spinner} [{elapsed_precise}] {wide_bar} {percent}% ETA {eta} {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
    bar.set_style(style);
    Some(bar)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 16-lane camera samples are bitwise those of `camera_sample`, for both pixel
    /// samplers the lanes take, several passes, seeds and an image whose width is not a
    /// multiple of 16 or of the tile, at each SIMD level this CPU has.
    #[test]
    fn camera_samples_in_lanes_are_bitwise_the_scalar_ones() {
        #[cfg(target_arch = "x86_64")]
        for (level, sampler) in [crate::simd::Level::Avx2, crate::simd::Level::Avx512]
            .into_iter()
            .flat_map(|level| ["ldsampler", "independent"].map(|sampler| (level, sampler)))
        {
            if level > crate::simd::detected() {
                eprintln!("skipped at {level:?}: not on this CPU");
                continue;
            }
            let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/scenes/cornell-spheres/scene.xml");
            let xml = std::fs::read_to_string(&path).expect("the test scene is there");
            let xml = xml.replace(r#"name="width" value="256""#, r#"name="width" value="250""#);
            let xml = xml.replace(r#"name="height" value="256""#, r#"name="height" value="190""#);
            let xml = xml.replace(r#"<sampler type="ldsampler">"#, &format!(r#"<sampler type="{sampler}">"#));
            let scene = crate::mitsuba::load_str(&xml, "cornell-spheres", &Default::default()).expect("it loads").scene;
            assert_eq!((scene.film.width, scene.film.height), (250, 190));
            assert_eq!(scene.pixel_sampler.name(), sampler);
            let xy: Vec<(u32, u32)> =
                (0..48).map(|k| ((k * 37) % scene.film.width, (k * 11) % scene.film.height)).collect();
            for (seed, sample) in [(0, 0), (0, 1), (7, 63), (u64::MAX, 1000)] {
                let opts = RenderOptions::new(1, seed);
                let tile = Tile { x0: 0, y0: 0, w: scene.film.width, h: scene.film.height, sample };
                let (mut rays, mut pos, mut samplers) = (Vec::new(), Vec::new(), Vec::new());
                for block in xy.chunks(16) {
                    // SAFETY: the CPU has the level's features (checked above).
                    unsafe {
                        camera_samples_16(level, &scene, &opts, &tile, block, (&mut rays, &mut pos, &mut samplers));
                    }
                }
                for (k, &p) in xy.iter().enumerate() {
                    let (ray, at, mut sampler) = camera_sample(&scene, &opts, &tile, p);
                    let bits = |r: &Ray| {
                        [r.o.to_array(), r.d.to_array()].concat().iter().map(|x| x.to_bits()).collect::<Vec<_>>()
                    };
                    assert_eq!(
                        bits(&rays[k]),
                        bits(&ray),
                        "ray of pixel {p:?}, seed {seed}, sample {sample}, {level:?}"
                    );
                    assert_eq!(rays[k].tmax.to_bits(), ray.tmax.to_bits());
                    assert_eq!((pos[k].x.to_bits(), pos[k].y.to_bits()), (at.x.to_bits(), at.y.to_bits()));
                    assert_eq!(samplers[k].next_u32(), sampler.next_u32(), "sampler of pixel {p:?}");
                    assert_eq!(samplers[k].to_raw(), sampler.to_raw());
                }
            }
        }
    }
}
