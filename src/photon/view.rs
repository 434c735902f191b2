//! `foton photons`: the stored photons drawn as dots over a dim picture of the scene, like
//! Jensen's figure of the photon maps of a Cornell box (Jensen 2001, fig. 9.4): caustic photons
//! in [`CAUSTIC_COLOUR`], global photons in [`GLOBAL_COLOUR`].
//!
//! A photon is drawn when the camera sees it: it projects into the image, the surface it lies on
//! faces the camera, and nothing blocks the segment from the camera to it. Each drawn photon
//! covers a square dot; where `n` photons of one map cover a pixel, that map's colour covers it
//! with opacity 1 − (1 − s)ⁿ for the per-photon opacity s (by default [`auto_opacity`]), so
//! dense regions read brighter. The
//! caustic map is composited over the global map, which is composited over the background.

use crate::bsdf::TransportMode;
use crate::geometry::Ray;
use crate::image::Image;
use crate::integrator::Maps;
use crate::math::{PI, Rgb, Vec2, Vec3};
use crate::photon::PhotonMap;
use crate::scene::Scene;
use anyhow::{Result, bail};
use rayon::prelude::*;

/// Colour of caustic photons (linear RGB): cyan-blue.
pub const CAUSTIC_COLOUR: Rgb = Rgb::new(0.08, 0.55, 1.0);
/// Colour of global photons (linear RGB): orange-yellow.
pub const GLOBAL_COLOUR: Rgb = Rgb::new(1.0, 0.42, 0.04);

/// Which photon maps to draw.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MapChoice {
    /// The global map only.
    Global,
    /// The caustic map only.
    Caustic,
    /// Both maps.
    Both,
}

impl MapChoice {
    /// True when the global map is drawn.
    #[must_use]
    pub fn global(self) -> bool {
        matches!(self, MapChoice::Global | MapChoice::Both)
    }

    /// True when the caustic map is drawn.
    #[must_use]
    pub fn caustic(self) -> bool {
        matches!(self, MapChoice::Caustic | MapChoice::Both)
    }
}

/// How to draw the photons.
#[derive(Clone, Copy, Debug)]
pub struct ViewOptions {
    /// The maps to draw.
    pub maps: MapChoice,
    /// Side of the square dot of one photon, in pixels (at least 1).
    pub dot_size: u32,
    /// Brightness of the scene under the dots, in [0, 1]; 0 is black.
    pub background: f32,
    /// Opacity of one photon's dot, in (0, 1]; `None`: [`auto_opacity`].
    pub opacity: Option<f32>,
}

impl Default for ViewOptions {
    fn default() -> ViewOptions {
        ViewOptions { maps: MapChoice::Both, dot_size: 1, background: 0.05, opacity: None }
    }
}

impl ViewOptions {
    /// Checks that every setting lies in its range.
    pub fn validate(&self) -> Result<()> {
        if !(1..=64).contains(&self.dot_size) {
            bail!("the dot size must be between 1 and 64 pixels, not {}", self.dot_size);
        }
        if !(0.0..=1.0).contains(&self.background) {
            bail!("the background brightness must lie in [0, 1], not {}", self.background);
        }
        if let Some(o) = self.opacity
            && !(o > 0.0 && o <= 1.0)
        {
            bail!("the photon opacity must lie in (0, 1], not {o}");
        }
        Ok(())
    }
}

/// The picture and what went into it.
#[derive(Clone, Debug)]
pub struct PhotonView {
    /// The picture.
    pub image: Image,
    /// Global photons drawn (0 when the global map is not drawn).
    pub global_drawn: usize,
    /// Caustic photons drawn (0 when the caustic map is not drawn).
    pub caustic_drawn: usize,
    /// The opacity of one dot that was used.
    pub opacity: f32,
}

/// The film positions (pixels) of the photons of `map` that the camera sees, in map order.
#[must_use]
pub fn visible_photons(scene: &Scene, map: &PhotonMap) -> Vec<Vec2> {
    map.tree().points().par_iter().filter_map(|ph| visible(scene, ph.position(), ph.normal())).collect()
}

/// Where the camera sees the point `p` on a surface with normal `n` (on the lit side), if it does.
fn visible(scene: &Scene, p: Vec3, n: Vec3) -> Option<Vec2> {
    let pos = scene.camera.project(p)?;
    // The camera ray through `pos` starts on the near plane, where the visibility ray starts too.
    let o = scene.camera.ray(pos).o;
    let to = p - o;
    let dist = to.length();
    // The lit side must face the camera.
    if dist.is_nan() || dist <= 0.0 || n.dot(to) >= 0.0 {
        return None;
    }
    // Stop short of the photon's own surface by a small relative epsilon.
    let shadow = Ray { o, d: to / dist, tmax: dist * (1.0 - 1e-3) };
    (!scene.occluded(&shadow)).then_some(pos)
}

/// A dim picture of the scene: each surface's albedo (mid grey for mirrors and glass), shaded by
/// the cosine towards the camera and scaled by `brightness`; lights are white. 2×2 samples per pixel.
#[must_use]
pub fn background(scene: &Scene, brightness: f32) -> Image {
    let (w, h) = (scene.film.width, scene.film.height);
    let mut data = vec![Rgb::ZERO; (w as usize) * (h as usize)];
    if brightness > 0.0 {
        data.par_chunks_mut(w as usize).enumerate().for_each(|(y, row)| {
            for (x, px) in row.iter_mut().enumerate() {
                let mut sum = Rgb::ZERO;
                for (dx, dy) in [(0.25, 0.25), (0.75, 0.25), (0.25, 0.75), (0.75, 0.75)] {
                    sum += shade(scene, Vec2::new(x as f32 + dx, y as f32 + dy));
                }
                *px = sum * (0.25 * brightness);
            }
        });
    }
    Image { width: w, height: h, data }
}

/// The background's value for the camera ray through `pos`, before scaling.
fn shade(scene: &Scene, pos: Vec2) -> Rgb {
    let Some(si) = scene.intersect(&scene.camera.ray(pos)) else { return Rgb::ZERO };
    if scene.shapes[si.shape as usize].light.is_some() && si.frame.n.dot(si.wo) > 0.0 {
        return Rgb::ONE;
    }
    let bsdf = scene.bsdf(&si);
    let bsdf = &*bsdf;
    let wo = si.frame.to_local(si.wo);
    let albedo = if bsdf.is_smooth_at(wo) {
        // f cos θ at the normal is ρ/π for a diffuse surface.
        let normal = Vec3::new(0.0, 0.0, wo.z.signum());
        // (Clamped: a glossy lobe's peak may lie far above 1.)
        (bsdf.eval(wo, normal, TransportMode::Radiance) * PI).map(|x| x.min(1.0))
    } else {
        Rgb::splat(0.5)
    };
    // Headlight shading: ambient plus the cosine towards the camera.
    albedo * (0.35 + 0.65 * wo.z.abs())
}

/// Opacity of one dot when `drawn` photons are drawn over `pixels` pixels: 0.6 √(pixels / drawn),
/// within [0.1, 1], so that sparse photons show as full dots and dense ones as a density.
#[must_use]
pub fn auto_opacity(pixels: usize, drawn: usize) -> f32 {
    // √ keeps the mean coverage growing, slowly, with the number of photons.
    (0.6 * (pixels as f32 / drawn.max(1) as f32).sqrt()).clamp(0.1, 1.0)
}

/// Draws the visible photons of `maps` over [`background`] of the scene.
pub fn draw_photons(scene: &Scene, maps: &Maps, opts: &ViewOptions) -> Result<PhotonView> {
    opts.validate()?;
    let mut image = background(scene, opts.background);
    let (w, h) = (scene.film.width as usize, scene.film.height as usize);
    let global = if opts.maps.global() { visible_photons(scene, &maps.global) } else { Vec::new() };
    let caustic = if opts.maps.caustic() { visible_photons(scene, &maps.caustic) } else { Vec::new() };
    let opacity = opts.opacity.unwrap_or_else(|| auto_opacity(w * h, global.len() + caustic.len()));
    let s = i64::from(opts.dot_size);
    // The dot spans pixels ⌊p⌋ − ⌊(s−1)/2⌋ … ⌊p⌋ + ⌊s/2⌋ on each axis.
    let (lo, hi) = (-(s - 1) / 2, s / 2);
    for (positions, colour) in [(&global, GLOBAL_COLOUR), (&caustic, CAUSTIC_COLOUR)] {
        let mut count = vec![0u32; w * h];
        for pos in positions {
            let (px, py) = (pos.x.floor() as i64, pos.y.floor() as i64);
            for y in (py + lo).max(0)..=(py + hi).min(h as i64 - 1) {
                for x in (px + lo).max(0)..=(px + hi).min(w as i64 - 1) {
                    count[y as usize * w + x as usize] += 1;
                }
            }
        }
        for (px, &n) in image.data.iter_mut().zip(&count) {
            if n > 0 {
                // n dots of opacity s cover 1 − (1 − s)ⁿ.
                let a = 1.0 - (1.0 - opacity).powi(n.min(1 << 16) as i32);
                *px = *px * (1.0 - a) + colour * a;
            }
        }
    }
    Ok(PhotonView { image, global_drawn: global.len(), caustic_drawn: caustic.len(), opacity })
}
