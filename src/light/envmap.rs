//! An environment map (`envmap`): radiance from every direction, read from a latitude-longitude
//! image, as Mitsuba 3 defines it.
//!
//! ```xml
//! <emitter type="envmap">
//!     <string name="filename" value="sky.exr"/>   <!-- EXR, HDR or PFM; PNG, JPEG from sRGB -->
//!     <float name="scale" value="1"/>              <!-- default 1 -->
//!     <transform name="to_world"> <rotate x="1" angle="-90"/> </transform>
//! </emitter>
//! ```
//!
//! The mapping is Mitsuba 3's: a local direction v has u = atan2(v_x, −v_z)/2π and
//! v = acos(v_y)/π. The image's rows are samples at θ = π y/(H − 1), from pole to pole, and its
//! columns at φ = 2π (x + ½)/W; radiance between them is bilinear, wrapping around in φ.
//! Directions are importance sampled from a two-level distribution over the image's cells
//! (rows, then columns within the row), each weighted by its corners' mean luminance times the
//! mean sin θ of its two rows, and uniform within the cell. A cell's CDF entry and probability
//! sit beside the radiance of its first corner ([`Texel`]), so that drawing a direction and
//! reading its density and radiance touch one row's guide table and two rows of texels.

use super::{EmissionSample, LightModel, LightSample, facing_disk_point};
use crate::geometry::Shape;
use crate::info::rgb;
use crate::math::{Cdf, Distribution1D, Mat3, PI, Rgb, Vec2, Vec3, guide_entry, guide_of, guided_search, rescale};
use crate::props::{Props, SceneResult};
use crate::simd::prefetch;
use std::path::Path;

/// A latitude-longitude environment.
#[derive(Debug)]
pub struct EnvMap {
    /// Local → world rotation.
    to_world: Mat3,
    /// World → local.
    to_local: Mat3,
    /// Columns of the image (W); the samples have one more, a copy of the first.
    width: usize,
    /// Rows (H ≥ 3).
    height: usize,
    /// (W + 1) × H radiance samples, scaled, row by row, with their cells' distribution.
    texels: Vec<Texel>,
    /// The cells' rows (H − 1 of them).
    rows: Distribution1D,
    /// Each row's guide table to its CDF ([`guide_of`]), G + 1 entries a row.
    guides: Vec<u32>,
    /// ∫ L dω over the sphere.
    integral: Rgb,
}

/// A radiance sample of the map and, for the cell of which it is the corner of least x and y
/// (none in the last row and column), the cell's CDF entry within its row and its probability
/// among all cells.
#[derive(Clone, Copy, Debug, Default)]
struct Texel {
    l: Rgb,
    cdf: f32,
    p: f32,
}

/// One row of texels read as its cells' CDF.
struct RowCdf<'a>(&'a [Texel]);

impl Cdf for RowCdf<'_> {
    fn bins(&self) -> usize {
        self.0.len()
    }

    #[inline]
    fn at(&self, i: usize) -> f32 {
        self.0[i].cdf
    }
}

impl EnvMap {
    /// The map of a W × H image (row-major) times `scale`, turned by the rotation `to_world`.
    /// `Err` names what is wrong with the image.
    pub fn new(width: usize, height: usize, pixels: &[Rgb], scale: f32, to_world: Mat3) -> Result<EnvMap, String> {
        if width < 2 || height < 3 {
            return Err(format!("an environment map needs at least 2 × 3 pixels, not {width} × {height}"));
        }
        if pixels.len() != width * height {
            return Err("the image's size and its pixels disagree".into());
        }
        if let Some(p) = pixels.iter().find(|p| !p.is_finite() || p.r < 0.0 || p.g < 0.0 || p.b < 0.0) {
            return Err(format!("pixels must be finite and non-negative, not ({}, {}, {})", p.r, p.g, p.b));
        }
        let stride = width + 1;
        let mut data = Vec::with_capacity(stride * height);
        for row in pixels.chunks(width) {
            data.extend(row.iter().map(|&p| p * scale));
            data.push(row[0] * scale);
        }
        let sin_row = |y: usize| (PI * y as f32 / (height - 1) as f32).sin().max(0.0);
        let lum = |x: usize, y: usize| data[y * stride + x].luminance().max(0.0);
        // Each cell's weight, row by row.
        let mut cells = Vec::with_capacity(width * (height - 1));
        for y in 0..height - 1 {
            let sin = 0.5 * (sin_row(y) + sin_row(y + 1));
            cells.extend(
                (0..width).map(|x| 0.25 * (lum(x, y) + lum(x + 1, y) + lum(x, y + 1) + lum(x + 1, y + 1)) * sin),
            );
        }
        let row_totals: Vec<f64> = cells.chunks(width).map(|w| w.iter().map(|&v| f64::from(v)).sum()).collect();
        let rows = Distribution1D::new(row_totals.iter().map(|&t| t as f32).collect())
            .ok_or("the environment map is black")?;
        let integral = Self::integral_of(&data, width, height);
        let mut texels: Vec<Texel> = data.iter().map(|&l| Texel { l, ..Texel::default() }).collect();
        let mut guides = Vec::new();
        let total: f64 = row_totals.iter().sum();
        for (y, (row, &row_total)) in cells.chunks(width).zip(&row_totals).enumerate() {
            let texels = &mut texels[y * stride..y * stride + width];
            // A black row is never chosen; a uniform CDF stands in for it.
            let mut acc = 0.0f64;
            for (x, (t, &w)) in texels.iter_mut().zip(row).enumerate() {
                acc += f64::from(w);
                t.cdf = if row_total > 0.0 { (acc / row_total) as f32 } else { (x + 1) as f32 / width as f32 };
                t.p = (f64::from(w) / total) as f32;
            }
            texels[width - 1].cdf = 1.0;
            guides.extend(guide_of(&RowCdf(texels)));
        }
        Ok(EnvMap { to_world, to_local: to_world.transpose(), width, height, texels, rows, guides, integral })
    }

    /// ∫ L dω of the bilinear radiance, exactly: dω = 2π² sin(πv) du dv; over u each row
    /// contributes its mean R_y, and between rows y and y + 1 (v₀ to v₁, t = (v − v₀)/h) the
    /// weights are I₁ = ∫ (1 − t) sin πv dv and I₂ = ∫ t sin πv dv.
    fn integral_of(data: &[Rgb], width: usize, height: usize) -> Rgb {
        let stride = width + 1;
        let mean = |y: usize| {
            let mut s = [0.0f64; 3];
            for p in &data[y * stride..y * stride + width] {
                s[0] += f64::from(p.r);
                s[1] += f64::from(p.g);
                s[2] += f64::from(p.b);
            }
            s.map(|c| c / width as f64)
        };
        let pi = std::f64::consts::PI;
        let h = 1.0 / (height - 1) as f64;
        let mut total = [0.0f64; 3];
        for y in 0..height - 1 {
            let (v0, v1) = (y as f64 * h, (y + 1) as f64 * h);
            let s = ((pi * v0).cos() - (pi * v1).cos()) / pi;
            let i2 = -(pi * v1).cos() / pi + ((pi * v1).sin() - (pi * v0).sin()) / (pi * pi * h);
            let i1 = s - i2;
            let (a, b) = (mean(y), mean(y + 1));
            for c in 0..3 {
                total[c] += 2.0 * pi * pi * (a[c] * i1 + b[c] * i2);
            }
        }
        Rgb::new(total[0] as f32, total[1] as f32, total[2] as f32)
    }

    /// ∫ L dω over the sphere of directions.
    #[must_use]
    pub fn integral(&self) -> Rgb {
        self.integral
    }

    /// (u, v) of a local direction, u shifted by half a column so that samples sit at whole
    /// grid coordinates, and wrapped to [0, 1).
    fn grid_uv(&self, v: Vec3) -> (f32, f32) {
        let u = v.x.atan2(-v.z) * (0.5 / PI) - 0.5 / self.width as f32;
        (u - u.floor(), v.y.clamp(-1.0, 1.0).acos() / PI)
    }

    /// The cell (column, row) of grid coordinates and the position within it.
    fn cell(&self, u: f32, v: f32) -> (usize, usize, f32, f32) {
        let (x, y) = (u * self.width as f32, v * (self.height - 1) as f32);
        let ix = (x as usize).min(self.width - 1);
        let iy = (y as usize).min(self.height - 2);
        (ix, iy, (x - ix as f32).clamp(0.0, 1.0), (y - iy as f32).clamp(0.0, 1.0))
    }

    /// Radiance arriving from the world direction `w` (pointing away from the scene).
    #[must_use]
    pub fn eval(&self, w: Vec3) -> Rgb {
        let (ix, iy, fx, fy, _) = self.locate(w);
        self.bilinear(ix, iy, fx, fy)
    }

    /// [`EnvMap::eval`] and [`EnvMap::pdf`] of `w`, mapped once.
    #[must_use]
    pub fn eval_pdf(&self, w: Vec3) -> (Rgb, f32) {
        let (ix, iy, fx, fy, sin) = self.locate(w);
        (self.bilinear(ix, iy, fx, fy), self.cell_pdf(ix, iy, sin))
    }

    /// The cell of the world direction `w`, its position within it (as `cell`) and sin θ.
    fn locate(&self, w: Vec3) -> (usize, usize, f32, f32, f32) {
        let local = self.to_local * w;
        let (u, v) = self.grid_uv(local);
        let (ix, iy, fx, fy) = self.cell(u, v);
        (ix, iy, fx, fy, (local.x * local.x + local.z * local.z).sqrt())
    }

    /// Radiance at (`fx`, `fy`) within cell (`ix`, `iy`): bilinear between its four samples.
    fn bilinear(&self, ix: usize, iy: usize, fx: f32, fy: f32) -> Rgb {
        let s = self.width + 1;
        let at = |x: usize, y: usize| self.texels[y * s + x].l;
        (at(ix, iy) * (1.0 - fx) + at(ix + 1, iy) * fx) * (1.0 - fy)
            + (at(ix, iy + 1) * (1.0 - fx) + at(ix + 1, iy + 1) * fx) * fy
    }

    /// Solid-angle density with which [`EnvMap::sample`] picks the world direction `w`.
    #[must_use]
    pub fn pdf(&self, w: Vec3) -> f32 {
        let (ix, iy, _, _, sin) = self.locate(w);
        self.cell_pdf(ix, iy, sin)
    }

    /// The solid-angle density of a direction in cell (`ix`, `iy`) at sin θ = `sin`:
    /// p(u, v) = p_cell W (H − 1), and dω = 2π² sin θ du dv.
    fn cell_pdf(&self, ix: usize, iy: usize, sin: f32) -> f32 {
        if sin <= 0.0 {
            return 0.0;
        }
        let p_cell = self.texels[iy * (self.width + 1) + ix].p;
        let p_uv = p_cell * (self.width * (self.height - 1)) as f32;
        p_uv / (2.0 * PI * PI * sin)
    }

    /// The row that [`EnvMap::sample`] draws from `u` and its guide table.
    fn row_guide(&self, u: Vec2) -> (usize, &[u32]) {
        let iy = self.rows.sample(u.y);
        let g = self.guides.len() / (self.height - 1);
        (iy, &self.guides[iy * g..][..g])
    }

    /// Asks the cache for the first thing [`EnvMap::sample`] reads for `u` that may miss it,
    /// the guide entry of its row, without waiting; [`EnvMap::prefetch_texels`] asks for the
    /// next. Drawing many samples in these stages lets their loads overlap.
    pub fn prefetch_guide(&self, u: Vec2) {
        let (_, guide) = self.row_guide(u);
        prefetch(&guide[guide_entry(guide, u.x)]);
    }

    /// Asks the cache for the texels of the two rows of the cell that [`EnvMap::sample`]
    /// finds for `u`, where its search starts (after [`EnvMap::prefetch_guide`]).
    pub fn prefetch_texels(&self, u: Vec2) {
        let (iy, guide) = self.row_guide(u);
        let at = iy * (self.width + 1) + guide[guide_entry(guide, u.x)] as usize;
        prefetch(&self.texels[at]);
        prefetch(&self.texels[at + self.width + 1]);
    }

    /// A world direction towards the environment, its radiance and density; `None` where the
    /// density vanishes (a pole). The cell and the position within it are those drawn, so
    /// neither the mapping nor its inverse is evaluated again.
    #[must_use]
    pub fn sample(&self, u: Vec2) -> Option<(Vec3, Rgb, f32)> {
        let (iy, fy) = self.rows.sample_reuse(u.y);
        let row = RowCdf(&self.texels[iy * (self.width + 1)..][..self.width]);
        let g = self.guides.len() / (self.height - 1);
        let ix = guided_search(&row, &self.guides[iy * g..][..g], u.x);
        let fx = rescale(&row, ix, u.x);
        // Grid coordinates (ix + fx, iy + fy): u shifted back by the half column of `grid_uv`.
        let gu = (ix as f32 + fx) / self.width as f32 + 0.5 / self.width as f32;
        let gv = (iy as f32 + fy) / (self.height - 1) as f32;
        let (theta, phi) = (gv * PI, gu * 2.0 * PI);
        let (st, ct) = theta.sin_cos();
        let (sp, cp) = phi.sin_cos();
        let w = (self.to_world * Vec3::new(st * sp, ct, -st * cp)).normalize();
        let pdf = self.cell_pdf(ix, iy, st);
        (pdf > 0.0 && pdf.is_finite()).then(|| (w, self.bilinear(ix, iy, fx, fy), pdf))
    }
}

impl LightModel for EnvMap {
    /// The image, its `scale` and a rotation `to_world`; the file is found beside the scene
    /// file that names it.
    fn from_props(props: &Props) -> SceneResult<EnvMap> {
        let filename = props.get_string("filename", "")?;
        if filename.is_empty() {
            return Err(props.error("filename", "emitter 'envmap' needs the string 'filename'"));
        }
        let scale = props.get_float("scale", 1.0)?;
        if !(scale >= 0.0 && scale.is_finite()) {
            return Err(props.invalid("scale", format!("must be finite and non-negative, not {scale}")));
        }
        let m = props.get_transform("to_world")?;
        let r = Mat3::from_mat4(m);
        // Directions only: the translation does not matter, a scale or shear would.
        if !((r.transpose() * r - Mat3::IDENTITY).abs().to_cols_array().iter().all(|&x| x < 1e-3)) {
            return Err(props.error("to_world", "an environment map's to_world must be a rotation"));
        }
        let dir = props.loc.file.parent().unwrap_or(Path::new("."));
        let (w, h, pixels) = crate::texture::read_image(&dir.join(&filename), false)
            .map_err(|err| props.error("filename", format!("{filename}: {err}")))?;
        EnvMap::new(w, h, &pixels, scale, r).map_err(|msg| props.error("filename", format!("{filename}: {msg}")))
    }

    /// Φ = π R² ∫ L dω.
    fn power(&self, _shapes: &[Shape], scene_radius: f32) -> Rgb {
        self.integral() * (PI * scene_radius * scene_radius)
    }

    /// A photon: a direction from the map's distribution, a start on the disk of the bounding
    /// sphere (`center`, R) facing it, and the flux L π R² / p_ω.
    fn sample_emission(
        &self,
        _: &[Shape],
        (center, radius): (Vec3, f32),
        _u_sel: f32,
        u_pos: Vec2,
        u_dir: Vec2,
    ) -> Option<EmissionSample> {
        let (w, l, pdf) = self.sample(u_dir)?;
        let o = facing_disk_point((center, radius), w, u_pos);
        Some(EmissionSample {
            o,
            n: None,
            d: -w,
            weight: l * (PI * radius * radius / pdf),
            pdf_pos: 1.0 / (PI * radius * radius),
            pdf_dir: pdf,
            delta: false,
            at_infinity: true,
        })
    }

    /// A point of the disk facing the direction, the direction −d as the image is sampled.
    fn pdf_emission(&self, _: &[Shape], (_, radius): (Vec3, f32), _p: Vec3, _n: Vec3, d: Vec3) -> (f32, f32) {
        (1.0 / (PI * radius * radius), self.pdf(-d))
    }

    /// The light from the environment at a point: a sampled direction and its radiance.
    fn sample_li(&self, _shapes: &[Shape], p: Vec3, _u_sel: f32, u: Vec2) -> Option<LightSample> {
        let (wi, li, pdf) = self.sample(u)?;
        Some(LightSample::at_infinity(p, wi, li, pdf, false))
    }

    fn pdf_li(&self, _shapes: &[Shape], p: Vec3, p_light: Vec3, _n_light: Vec3) -> f32 {
        self.pdf((p_light - p).normalize())
    }

    fn is_environment(&self) -> bool {
        true
    }

    fn environment(&self, d: Vec3) -> Rgb {
        self.eval(d)
    }

    fn environment_pdf(&self, d: Vec3) -> f32 {
        self.pdf(d)
    }

    fn environment_and_pdf(&self, d: Vec3) -> (Rgb, f32) {
        self.eval_pdf(d)
    }

    fn describe(&self, _shapes: &[Shape]) -> String {
        format!("envmap    ∫ L dω {} (power through the bounding sphere's disk)", rgb(self.integral()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A map with a bright patch and a gradient, turned about x.
    fn map() -> EnvMap {
        let (w, h) = (24, 12);
        let pixels: Vec<Rgb> = (0..w * h)
            .map(|i| {
                let (x, y) = (i % w, i / w);
                let patch = if (5..8).contains(&x) && (3..5).contains(&y) { 40.0 } else { 0.0 };
                Rgb::new(0.2 + 0.05 * x as f32, 0.5, 0.1 * y as f32) + Rgb::splat(patch)
            })
            .collect();
        EnvMap::new(w, h, &pixels, 2.0, Mat3::from_rotation_x(0.7)).unwrap()
    }

    #[test]
    fn the_integral_and_the_sampling_agree_with_quadrature() {
        let m = map();
        // ∫ L dω and ∫ p dω by a fine midpoint rule over the sphere.
        let (nt, np) = (1200, 2400);
        let (mut l, mut p) = (0.0f64, 0.0f64);
        for i in 0..nt {
            let theta = (i as f64 + 0.5) / nt as f64 * std::f64::consts::PI;
            for j in 0..np {
                let phi = (j as f64 + 0.5) / np as f64 * std::f64::consts::TAU;
                let w =
                    Vec3::new((theta.sin() * phi.cos()) as f32, (theta.sin() * phi.sin()) as f32, theta.cos() as f32);
                let dw = theta.sin() * (std::f64::consts::PI / nt as f64) * (std::f64::consts::TAU / np as f64);
                l += f64::from(m.eval(w).g) * dw;
                p += f64::from(m.pdf(w)) * dw;
                assert_eq!(m.eval_pdf(w), (m.eval(w), m.pdf(w)));
            }
        }
        let exact = f64::from(m.integral().g);
        assert!((l / exact - 1.0).abs() < 1e-3, "∫ L dω: {l} by quadrature, {exact} in closed form");
        assert!((p - 1.0).abs() < 2e-3, "∫ p dω = {p}");
        // Sampling: E[L/p] = ∫ L dω.
        let mut s = crate::sampler::Sampler::new(5, 0, 0);
        let n = 400_000;
        let (mut sum, mut sum2) = (0.0f64, 0.0f64);
        for _ in 0..n {
            let (w, li, pdf) = m.sample(s.next_2d()).unwrap();
            // The sample's own cell and position against the mapping of its direction: the
            // round trip through sin/cos and atan2/acos moves it by about 10⁻⁶ of a cell,
            // which the patch's steps of 80 between neighbouring samples make up to ~10⁻⁴.
            assert!((pdf / m.pdf(w) - 1.0).abs() < 1e-3, "{pdf} against {} at {w:?}", m.pdf(w));
            assert!((li.g - m.eval(w).g).abs() < 1e-3, "{} against {} at {w:?}", li.g, m.eval(w).g);
            let x = f64::from(li.g / pdf);
            sum += x;
            sum2 += x * x;
        }
        let mean = sum / f64::from(n);
        let se = ((sum2 / f64::from(n) - mean * mean) / f64::from(n)).sqrt();
        assert!((mean - exact).abs() < 4.0 * se, "E[L/p] = {mean} ± {se}, ∫ L dω = {exact}");
    }

    #[test]
    fn the_mapping_is_mitsubas() {
        // The first column's sample sits at φ = π/W from −z towards +x; the top row at +y.
        let (w, h) = (8, 5);
        let mut pixels = vec![Rgb::ZERO; w * h];
        pixels[2 * w] = Rgb::ONE; // row 2 (θ = π/2), column 0
        let m = EnvMap::new(w, h, &pixels, 1.0, Mat3::IDENTITY).unwrap();
        let phi = PI / w as f32;
        let d = Vec3::new(phi.sin(), 0.0, -phi.cos());
        assert!((m.eval(d).g - 1.0).abs() < 1e-5, "{:?}", m.eval(d));
        assert_eq!(m.eval(Vec3::Y).g, 0.0);
        // Rows 0 and 3 of the cells are black: samples fall only where the pixel lights the
        // map, with the density that `pdf` gives them.
        let mut s = crate::sampler::Sampler::new(3, 0, 0);
        for _ in 0..10_000 {
            let (d, l, pdf) = m.sample(s.next_2d()).unwrap();
            assert!(l.g > 0.0 && d.y.abs() < 0.71, "{d:?} with radiance {l:?}");
            assert!((pdf / m.pdf(d) - 1.0).abs() < 1e-3, "{pdf} against {}", m.pdf(d));
        }
        assert!(EnvMap::new(1, 5, &[Rgb::ONE; 5], 1.0, Mat3::IDENTITY).is_err());
        assert!(EnvMap::new(2, 3, &[Rgb::ZERO; 6], 1.0, Mat3::IDENTITY).is_err());
    }
}
