//! `hdrfilm`, Mitsuba 0.6's `ldrfilm`, and their reconstruction filters: samples are splatted
//! into blocks with the filter's weights; a pixel is Σ w L / Σ w.
//!
//! ```xml
//! <film type="hdrfilm">
//!     <integer name="width" value="256"/>      <!-- defaults 768 × 576 -->
//!     <integer name="height" value="256"/>
//!     <string name="pixel_format" value="rgb"/>
//!     <string name="component_format" value="float32"/>   <!-- or float16 -->
//!     <string name="file_format" value="openexr"/>        <!-- or pfm: the default output -->
//!     <rfilter type="gaussian"/>               <!-- box | tent | gaussian (default) -->
//! </film>
//! <film type="ldrfilm">                        <!-- 8-bit output through a gamma curve -->
//!     <string name="file_format" value="png"/>            <!-- or jpeg -->
//!     <string name="tonemap_method" value="gamma"/>       <!-- the only one -->
//!     <float name="gamma" value="-1"/>                    <!-- −1: sRGB (default) -->
//!     <float name="exposure" value="0"/>                  <!-- stops -->
//! </film>
//! ```

use crate::image::{ComponentFormat, Image, Tonemap};
use crate::math::{Rgb, Vec2, Vec4};
use crate::props::{Object, Props, SceneResult};

/// What the film says about the output image.
#[derive(Clone, Debug)]
pub struct FilmSettings {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Reconstruction filter.
    pub filter: Filter,
    /// Precision of EXR output.
    pub component_format: ComponentFormat,
    /// Default output extension ("exr", "pfm"; "png" or "jpg" for an `ldrfilm`).
    pub file_extension: &'static str,
    /// An `ldrfilm`'s tone mapping for its 8-bit output (`None`: `hdrfilm`).
    pub ldr: Option<Tonemap>,
}

/// The largest image side foton accepts, and the largest pixel count.
const MAX_SIDE: i64 = 1 << 16;
const MAX_PIXELS: i64 = 1 << 26;

impl FilmSettings {
    /// Mitsuba's default film: 768 × 576 with a Gaussian filter.
    #[must_use]
    pub fn default_film() -> FilmSettings {
        FilmSettings {
            width: 768,
            height: 576,
            filter: Filter::Gaussian { stddev: 0.5 },
            component_format: ComponentFormat::Float32,
            file_extension: "exr",
            ldr: None,
        }
    }

    /// Builds `hdrfilm` or `ldrfilm` from its properties and nested `<rfilter>`, and checks
    /// that it used every property.
    pub fn from_props(props: &Props) -> SceneResult<FilmSettings> {
        let ldr = match props.plugin.as_str() {
            "hdrfilm" => false,
            "ldrfilm" => true,
            _ => return Err(props.unsupported()),
        };
        let width = props.get_int("width", 768)?;
        let height = props.get_int("height", 576)?;
        for (n, v) in [("width", width), ("height", height)] {
            if !(1..=MAX_SIDE).contains(&v) {
                return Err(props.invalid(n, format!("must lie in [1, {MAX_SIDE}], not {v}")));
            }
        }
        if width * height > MAX_PIXELS {
            return Err(
                props.error("width", format!("{width} × {height} pixels is more than the {MAX_PIXELS} foton accepts"))
            );
        }
        match props.get_string("pixel_format", "rgb")?.as_str() {
            "rgb" => {}
            other => {
                return Err(
                    props.error("pixel_format", format!("pixel_format '{other}' is not supported (only 'rgb')"))
                );
            }
        }
        let (component_format, file_extension, ldr) = if ldr { ldr_output(props)? } else { hdr_output(props)? };
        let filter = match props.single("rfilter")? {
            Some(Object::Filter(f)) => *f,
            _ => Filter::Gaussian { stddev: 0.5 },
        };
        props.finish()?;
        Ok(FilmSettings { width: width as u32, height: height as u32, filter, component_format, file_extension, ldr })
    }
}

/// An `hdrfilm`'s output: `component_format` and `file_format`.
fn hdr_output(props: &Props) -> SceneResult<(ComponentFormat, &'static str, Option<Tonemap>)> {
    let component_format = match props.get_string("component_format", "float32")?.as_str() {
        "float32" => ComponentFormat::Float32,
        "float16" => ComponentFormat::Float16,
        other => {
            return Err(
                props.error("component_format", format!("unknown component_format '{other}' (float16, float32)"))
            );
        }
    };
    let ext = match props.get_string("file_format", "openexr")?.as_str() {
        "openexr" | "exr" => "exr",
        "pfm" => "pfm",
        other => return Err(props.error("file_format", format!("unsupported file_format '{other}' (openexr, pfm)"))),
    };
    Ok((component_format, ext, None))
}

/// An `ldrfilm`'s output: `file_format` and its gamma tone mapping.
fn ldr_output(props: &Props) -> SceneResult<(ComponentFormat, &'static str, Option<Tonemap>)> {
    let ext = match props.get_string("file_format", "png")?.as_str() {
        "png" => "png",
        "jpeg" | "jpg" => "jpg",
        other => return Err(props.error("file_format", format!("unsupported file_format '{other}' (png, jpeg)"))),
    };
    match props.get_string("tonemap_method", "gamma")?.as_str() {
        "gamma" => {}
        other => {
            return Err(props.error("tonemap_method", format!("tonemap_method '{other}' is not supported (gamma)")));
        }
    }
    // γ = −1 (the default) is the sRGB curve.
    let gamma = props.get_float("gamma", -1.0)?;
    let gamma = if gamma == -1.0 {
        None
    } else if gamma > 0.0 && gamma.is_finite() {
        Some(gamma)
    } else {
        return Err(props.invalid("gamma", format!("must be positive or −1 (sRGB), not {gamma}")));
    };
    let exposure = props.get_float("exposure", 0.0)?;
    if !exposure.is_finite() {
        return Err(props.invalid("exposure", "must be finite"));
    }
    // Mitsuba 0.6 draws its banner by default; foton draws none, and has no other edges.
    for (name, default) in [("banner", true), ("high_quality_edges", false)] {
        if props.has(name) && props.get_bool(name, default)? {
            return Err(props.invalid(name, "is not drawn by foton (set it to false)"));
        }
    }
    Ok((ComponentFormat::Float32, ext, Some(Tonemap { gamma, exposure })))
}

/// A separable reconstruction filter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Filter {
    /// 1 inside the pixel (radius 0.5): each sample lands in its own pixel.
    Box,
    /// max(0, 1 − |x|/r).
    Tent {
        /// Radius in pixels (default 1).
        radius: f32,
    },
    /// exp(−x²/(2σ²)) − exp(−r²/(2σ²)), clamped at 0, with r = 4σ (Mitsuba's default σ = 0.5).
    Gaussian {
        /// Standard deviation in pixels.
        stddev: f32,
    },
}

impl Filter {
    /// Builds `box`, `tent` (`radius`, default 1) or `gaussian` (`stddev`, default 0.5) and
    /// checks that it used every property.
    pub fn from_props(props: &Props) -> SceneResult<Filter> {
        let size = |name: &str, default: f32| {
            let v = props.get_float(name, default)?;
            if v > 0.0 && v <= 64.0 { Ok(v) } else { Err(props.invalid(name, format!("must lie in (0, 64], not {v}"))) }
        };
        let filter = match props.plugin.as_str() {
            "box" => Filter::Box,
            "tent" => Filter::Tent { radius: size("radius", 1.0)? },
            "gaussian" => Filter::Gaussian { stddev: size("stddev", 0.5)? },
            _ => return Err(props.unsupported()),
        };
        props.finish()?;
        Ok(filter)
    }

    /// Support radius in pixels.
    #[must_use]
    pub fn radius(&self) -> f32 {
        match *self {
            Filter::Box => 0.5,
            Filter::Tent { radius } => radius,
            Filter::Gaussian { stddev } => 4.0 * stddev,
        }
    }

    /// An offset from the pixel's centre (pixels, 1D: the filter is separable) distributed
    /// in proportion to the filter, for `u` ∈ [0, 1): the inverse of the filter's CDF. A
    /// camera sample at this offset stands for the filtered pixel with weight 1 (filter
    /// importance sampling). The Gaussian's CDF, σ √(π/2) erf(x / (σ √2)) − g(r) x on each
    /// half, is inverted by Newton's method kept inside a shrinking bracket.
    #[must_use]
    pub fn sample(&self, u: f32) -> f32 {
        match *self {
            Filter::Box => u - 0.5,
            // F(x) = (x + r)² / (2r²) left of 0, 1 − (r − x)² / (2r²) right of it.
            Filter::Tent { radius } => {
                if u < 0.5 {
                    radius * ((2.0 * u).sqrt() - 1.0)
                } else {
                    radius * (1.0 - (2.0 * (1.0 - u)).sqrt())
                }
            }
            Filter::Gaussian { stddev } => {
                let (r, s2) = (4.0 * stddev, std::f32::consts::SQRT_2 * stddev);
                let g_r = (-8.0f32).exp();
                // ∫₀ᵗ (g − g(r)) and the target share of the half, |2u − 1|.
                let area =
                    |t: f32| stddev * (std::f32::consts::PI / 2.0).sqrt() * crate::math::special::erf(t / s2) - g_r * t;
                let target = (2.0 * u - 1.0).abs() * area(r);
                let (mut lo, mut hi) = (0.0f32, r);
                let mut t =
                    s2 * crate::math::special::erfinv((2.0 * u - 1.0).abs() * crate::math::special::erf(r / s2));
                for _ in 0..12 {
                    let f = area(t) - target;
                    if f > 0.0 {
                        hi = t;
                    } else {
                        lo = t;
                    }
                    let density = (-(t * t) / (2.0 * stddev * stddev)).exp() - g_r;
                    let step = t - f / density;
                    t = if density > 0.0 && step > lo && step < hi { step } else { 0.5 * (lo + hi) };
                }
                if u < 0.5 { -t } else { t }
            }
        }
    }

    /// The 1D filter at offset `x` (pixels).
    #[must_use]
    pub fn eval(&self, x: f32) -> f32 {
        Weights::of(*self).eval(x)
    }
}

/// A filter with the constants of its formula computed once, for the many evaluations of a
/// block (the Gaussian's value at the radius was half the exponentials of a splat).
#[derive(Clone, Copy, Debug)]
struct Weights {
    filter: Filter,
    /// The Gaussian's −1/(2σ²) and its value at the radius, exp(−r²/(2σ²)).
    alpha: f32,
    at_radius: f32,
}

impl Weights {
    fn of(filter: Filter) -> Weights {
        let (alpha, at_radius) = match filter {
            Filter::Gaussian { stddev } => {
                let alpha = -1.0 / (2.0 * stddev * stddev);
                let r = 4.0 * stddev;
                (alpha, (alpha * r * r).exp())
            }
            _ => (0.0, 0.0),
        };
        Weights { filter, alpha, at_radius }
    }

    /// See [`Filter::eval`].
    #[inline]
    fn eval(&self, x: f32) -> f32 {
        match self.filter {
            Filter::Box => {
                if x.abs() <= 0.5 {
                    1.0
                } else {
                    0.0
                }
            }
            Filter::Tent { radius } => (1.0 - x.abs() / radius).max(0.0),
            Filter::Gaussian { .. } => ((self.alpha * x * x).exp() - self.at_radius).max(0.0),
        }
    }
}

/// `x.floor() as i32` without the call to libm's `floorf` that `f32::floor` is on baseline
/// x86-64 (the same for every f32: truncation saturates, and NaN gives 0 either way).
#[inline]
fn floor(x: f32) -> i32 {
    let t = x as i32;
    if (t as f32) > x { t.saturating_sub(1) } else { t }
}

/// A rectangle of the image with a border of the filter's radius, accumulating Σ wL and Σ w.
#[derive(Clone, Debug)]
pub struct Block {
    /// Top-left pixel of the block including the border (may be negative).
    x0: i32,
    y0: i32,
    w: u32,
    h: u32,
    sums: Vec<[f32; 4]>,
    filter: Filter,
    weights: Weights,
    /// The filter's weights of one sample's columns (scratch for `put`).
    wx: Vec<f32>,
}

impl Block {
    /// A block for the pixels [x, x+w) × [y, y+h) plus the filter's border.
    #[must_use]
    pub fn new(x: u32, y: u32, w: u32, h: u32, filter: Filter) -> Block {
        let border = if filter == Filter::Box { 0 } else { (filter.radius() - 0.5).ceil().max(0.0) as u32 };
        let (bw, bh) = (w + 2 * border, h + 2 * border);
        Block {
            x0: x as i32 - border as i32,
            y0: y as i32 - border as i32,
            w: bw,
            h: bh,
            sums: vec![[0.0; 4]; (bw * bh) as usize],
            filter,
            weights: Weights::of(filter),
            wx: Vec::new(),
        }
    }

    /// Adds a sample of value `l` at film position `pos` (pixels).
    pub fn put(&mut self, pos: Vec2, l: Rgb) {
        if self.filter == Filter::Box {
            let (px, py) = (floor(pos.x) - self.x0, floor(pos.y) - self.y0);
            if px >= 0 && py >= 0 && (px as u32) < self.w && (py as u32) < self.h {
                let s = &mut self.sums[(py as u32 * self.w + px as u32) as usize];
                s[0] += l.r;
                s[1] += l.g;
                s[2] += l.b;
                s[3] += 1.0;
            }
            return;
        }
        let r = self.filter.radius();
        // Pixels whose centres (i + 0.5) lie within the radius.
        // ⌈x⌉ = −⌊−x⌋.
        let lo_x = floor(-(pos.x - r - 0.5)).saturating_neg().max(self.x0);
        let hi_x = floor(pos.x + r - 0.5).min(self.x0 + self.w as i32 - 1);
        let lo_y = floor(-(pos.y - r - 0.5)).saturating_neg().max(self.y0);
        let hi_y = floor(pos.y + r - 0.5).min(self.y0 + self.h as i32 - 1);
        // The filter is separable: each column's weight once, then one product per pixel.
        self.wx.clear();
        self.wx.extend((lo_x..=hi_x).map(|x| self.weights.eval(x as f32 + 0.5 - pos.x)));
        let value = Vec4::new(l.r, l.g, l.b, 1.0);
        for y in lo_y..=hi_y {
            let wy = self.weights.eval(y as f32 + 0.5 - pos.y);
            if wy == 0.0 {
                continue;
            }
            let row = &mut self.sums[((y - self.y0) as u32 * self.w) as usize..][..self.w as usize];
            for (x, &wx) in (lo_x..=hi_x).zip(&self.wx) {
                let w = wy * wx;
                if w == 0.0 {
                    continue;
                }
                // Σ wL and Σ w in one vector operation (w · 1 = w exactly).
                let s = &mut row[(x - self.x0) as usize];
                *s = (Vec4::from_array(*s) + value * w).to_array();
            }
        }
    }
}

/// The whole image's accumulated sums.
#[derive(Clone, Debug)]
pub struct Film {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    sums: Vec<[f64; 4]>,
}

impl Film {
    /// An empty film.
    #[must_use]
    pub fn new(width: u32, height: u32) -> Film {
        Film { width, height, sums: vec![[0.0; 4]; (width * height) as usize] }
    }

    /// Adds a block's sums (the part inside the image).
    pub fn merge(&mut self, b: &Block) {
        self.merge_all(&[b]);
    }

    /// [`Film::merge`] of each of `blocks` in turn, the film's rows in parallel: each pixel
    /// gets the blocks' sums in the order of `blocks`, so the result is bitwise that of
    /// merging them one after the other on one thread.
    pub fn merge_all(&mut self, blocks: &[&Block]) {
        use rayon::prelude::*;
        if self.width == 0 {
            return;
        }
        let w = self.width as i32;
        self.sums.par_chunks_mut(self.width as usize).enumerate().for_each(|(y, row)| {
            let y = y as i32;
            for b in blocks.iter().filter(|b| (b.y0..b.y0 + b.h as i32).contains(&y)) {
                let from = &b.sums[((y - b.y0) as u32 * b.w) as usize..][..b.w as usize];
                for (bx, s) in from.iter().enumerate() {
                    let x = b.x0 + bx as i32;
                    if (0..w).contains(&x) {
                        let d = &mut row[x as usize];
                        for k in 0..4 {
                            d[k] += f64::from(s[k]);
                        }
                    }
                }
            }
        });
    }

    /// The image Σ w L / Σ w (black where no sample landed).
    #[must_use]
    pub fn develop(&self) -> Image {
        let data = self
            .sums
            .iter()
            .map(|s| {
                if s[3] > 0.0 {
                    Rgb::new((s[0] / s[3]) as f32, (s[1] / s[3]) as f32, (s[2] / s[3]) as f32)
                } else {
                    Rgb::ZERO
                }
            })
            .collect();
        Image { width: self.width, height: self.height, data }
    }
}

/// Splats of light paths anywhere in the image (light tracing): each splat's value is shared
/// among the pixels its filter reaches in proportion to the filter's weights there, which sum
/// to 1 over the whole footprint (the part beyond the image's edge is lost). No division by
/// accumulated weights: a splat is already a pixel's share of an estimate.
#[derive(Clone, Debug)]
pub struct SplatFilm {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    filter: Filter,
    sums: Vec<[f64; 3]>,
}

/// Rows of a [`SplatFilm`] that one thread adds splats to.
const SPLAT_BAND: u32 = 16;

impl SplatFilm {
    /// An empty film.
    #[must_use]
    pub fn new(width: u32, height: u32, filter: Filter) -> SplatFilm {
        SplatFilm { width, height, filter, sums: vec![[0.0; 3]; (width * height) as usize] }
    }

    /// Adds the splats (film position, value) of `lists` in their order, bands of rows in
    /// parallel: each pixel gets its splats in the order of the lists and within each list,
    /// so the result is bitwise that of adding them one after the other on one thread. The
    /// splats are first put in order by the bands their filter reaches (a stable counting
    /// sort), so that each band reads its own.
    pub fn add_all<L: AsRef<[(Vec2, Rgb)]> + Sync>(&mut self, lists: &[L]) {
        use rayon::prelude::*;
        let (w, h) = (self.width as usize, self.height as i32);
        if w == 0 || h == 0 {
            return;
        }
        let weights = Weights::of(self.filter);
        let r = self.filter.radius();
        // Pixels whose centres (i + 0.5) lie within the radius (⌈x⌉ = −⌊−x⌋), and the sum of
        // the filter's weights over them.
        let span = |p: f32| (floor(-(p - r - 0.5)).saturating_neg(), floor(p + r - 0.5));
        let total =
            |(lo, hi): (i32, i32), p: f32| (lo..=hi).map(|i| f64::from(weights.eval(i as f32 + 0.5 - p))).sum::<f64>();
        // The bands of rows that a splat's filter reaches, first to last (none: an empty range).
        let band = SPLAT_BAND as i32;
        let bands_of = |y: f32| {
            let (lo, hi) = span(y);
            let (lo, hi) = (lo.max(0), hi.min(h - 1));
            if lo > hi { (1, 0) } else { ((lo / band) as usize, (hi / band) as usize) }
        };
        let all = || lists.iter().flat_map(|l| l.as_ref());
        let mut start = vec![0usize; (h as usize).div_ceil(SPLAT_BAND as usize) + 1];
        for &(pos, _) in all() {
            let (b0, b1) = bands_of(pos.y);
            for b in b0..=b1 {
                start[b + 1] += 1;
            }
        }
        for b in 1..start.len() {
            start[b] += start[b - 1];
        }
        let mut sorted = vec![(Vec2::ZERO, Rgb::ZERO); start[start.len() - 1]];
        let mut next = start.clone();
        for &splat in all() {
            let (b0, b1) = bands_of(splat.0.y);
            for b in b0..=b1 {
                sorted[next[b]] = splat;
                next[b] += 1;
            }
        }
        let band_len = SPLAT_BAND as usize * w;
        self.sums.par_chunks_mut(band_len).enumerate().for_each(|(band, sums)| {
            let y0 = band as i32 * SPLAT_BAND as i32;
            let y1 = (y0 + SPLAT_BAND as i32).min(h);
            for &(pos, v) in &sorted[start[band]..start[band + 1]] {
                let (sy, sx) = (span(pos.y), span(pos.x));
                let (lo_y, hi_y) = (sy.0.max(y0), sy.1.min(y1 - 1));
                if lo_y > hi_y {
                    continue;
                }
                let norm = total(sx, pos.x) * total(sy, pos.y);
                if norm <= 0.0 {
                    continue;
                }
                let (lo_x, hi_x) = (sx.0.max(0), sx.1.min(w as i32 - 1));
                for y in lo_y..=hi_y {
                    let wy = f64::from(weights.eval(y as f32 + 0.5 - pos.y)) / norm;
                    let row = &mut sums[(y - y0) as usize * w..][..w];
                    for x in lo_x..=hi_x {
                        let wt = wy * f64::from(weights.eval(x as f32 + 0.5 - pos.x));
                        if wt == 0.0 {
                            continue;
                        }
                        let s = &mut row[x as usize];
                        for (k, c) in v.to_array().into_iter().enumerate() {
                            s[k] += wt * f64::from(c);
                        }
                    }
                }
            }
        });
    }

    /// Takes every splat away.
    pub fn clear(&mut self) {
        self.sums.fill([0.0; 3]);
    }

    /// The image: the accumulated splats times `scale`.
    #[must_use]
    pub fn develop(&self, scale: f64) -> Image {
        let data = self
            .sums
            .iter()
            .map(|s| Rgb::new((s[0] * scale) as f32, (s[1] * scale) as f32, (s[2] * scale) as f32))
            .collect();
        Image { width: self.width, height: self.height, data }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_splat_adds_its_value_once() {
        // With every filter, a splat's weights over the pixels sum to 1 wherever it lands
        // (away from the edges), and the image does not depend on how splats are grouped.
        // Near an edge the part beyond it is lost.
        for f in
            [Filter::Box, Filter::Tent { radius: 1.0 }, Filter::Tent { radius: 2.5 }, Filter::Gaussian { stddev: 0.5 }]
        {
            let mut s = crate::sampler::Sampler::new(1, 0, 0);
            let splats: Vec<(Vec2, Rgb)> =
                (0..200).map(|_| (Vec2::new(8.0, 20.0) + s.next_2d() * 16.0, Rgb::splat(1.0))).collect();
            let mut one = SplatFilm::new(32, 40, f);
            one.add_all(std::slice::from_ref(&splats));
            let total: f64 = one.develop(1.0).data.iter().map(|p| f64::from(p.g)).sum();
            assert!((total - 200.0).abs() < 1e-6 * 200.0, "{f:?}: {total}");
            let mut parts = SplatFilm::new(32, 40, f);
            parts.add_all(&[splats[..70].to_vec(), splats[70..].to_vec()]);
            assert_eq!(one.sums, parts.sums, "{f:?}");
            // Splats over several bands, of values far apart in magnitude so that the order
            // of their sums shows in the bits: as if added one at a time.
            let many: Vec<(Vec2, Rgb)> =
                (0..600).map(|i| (s.next_2d() * Vec2::new(32.0, 40.0), Rgb::splat(10f32.powi(i % 17 - 8)))).collect();
            let (mut whole, mut alone) = (SplatFilm::new(32, 40, f), SplatFilm::new(32, 40, f));
            whole.add_all(&[many[..250].to_vec(), many[250..].to_vec()]);
            for &splat in &many {
                alone.add_all(&[[splat]]);
            }
            assert!(whole.sums == alone.sums, "{f:?}: splats added out of order");
            let mut edge = SplatFilm::new(32, 40, f);
            edge.add_all(&[vec![(Vec2::new(0.3, 20.3), Rgb::splat(1.0))]]);
            let kept: f64 = edge.develop(1.0).data.iter().map(|p| f64::from(p.g)).sum();
            let inside = if f == Filter::Box { (kept - 1.0).abs() < 1e-6 } else { kept > 0.0 && kept < 0.9 };
            assert!(inside, "{f:?}: {kept} of a splat at the edge");
        }
    }

    /// `Filter::sample` inverts the filter's CDF: at stratified u the offsets' CDF, read at 40
    /// points across the support, is the filter's own (integrated by the midpoint rule on
    /// 20 000 steps) within 2 · 10⁻³, and the offsets are monotone in u and within the radius.
    #[test]
    fn filter_samples_follow_the_filter() {
        for f in [
            Filter::Box,
            Filter::Tent { radius: 1.0 },
            Filter::Tent { radius: 2.5 },
            Filter::Gaussian { stddev: 0.5 },
            Filter::Gaussian { stddev: 1.3 },
        ] {
            let r = f.radius();
            let n = 20_000;
            let xs: Vec<f32> = (0..n).map(|i| f.sample((i as f32 + 0.5) / n as f32)).collect();
            assert!(xs.windows(2).all(|w| w[0] <= w[1]), "{f:?}: not monotone");
            assert!(xs.iter().all(|x| x.abs() <= r), "{f:?}: beyond the radius");
            // The filter's CDF by the midpoint rule.
            let dx = 2.0 * f64::from(r) / f64::from(n);
            let density: Vec<f64> =
                (0..n).map(|i| f64::from(f.eval((-f64::from(r) + (f64::from(i) + 0.5) * dx) as f32))).collect();
            let total: f64 = density.iter().sum();
            for k in 1..40 {
                let at = -f64::from(r) + 2.0 * f64::from(r) * f64::from(k) / 40.0;
                let want: f64 = density.iter().take(((at + f64::from(r)) / dx).round() as usize).sum::<f64>() / total;
                let got = xs.iter().filter(|&&x| f64::from(x) < at).count() as f64 / f64::from(n);
                assert!(
                    (got - want).abs() < 2e-3,
                    "{f:?} at {at:.3}: {got:.5} of the samples below, the filter's CDF {want:.5}"
                );
            }
        }
    }

    #[test]
    fn floor_is_that_of_f32() {
        let edges = [-2.5e9, -3.0, -2.5, -1.0, -0.5, -0.0, 0.0, 0.3, 1.0, 255.999, 2.5e9, f32::NAN, f32::INFINITY];
        for x in edges.into_iter().chain((0..1000).map(|k| (k as f32 - 500.0) * 0.37)) {
            assert_eq!(floor(x), x.floor() as i32, "{x}");
        }
    }

    #[test]
    fn filters_vanish_at_their_radius() {
        for f in [Filter::Tent { radius: 1.0 }, Filter::Gaussian { stddev: 0.5 }] {
            assert!(f.eval(0.0) > 0.0);
            assert!(f.eval(f.radius()).abs() < 1e-6);
            assert_eq!(f.eval(f.radius() + 0.1), 0.0);
        }
    }

    #[test]
    fn constant_signal_develops_to_itself() {
        for f in [Filter::Box, Filter::Tent { radius: 1.0 }, Filter::Gaussian { stddev: 0.5 }] {
            let mut film = Film::new(4, 3);
            let mut b = Block::new(0, 0, 4, 3, f);
            let mut s = crate::sampler::Sampler::new(0, 0, 0);
            for y in 0..3 {
                for x in 0..4 {
                    for _ in 0..8 {
                        b.put(Vec2::new(x as f32, y as f32) + s.next_2d(), Rgb::splat(2.0));
                    }
                }
            }
            film.merge(&b);
            for p in film.develop().data {
                assert!((p.r - 2.0).abs() < 1e-5, "{f:?}: {p:?}");
            }
        }
    }
}
