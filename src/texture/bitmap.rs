//! `bitmap`: a texture read from an image file, looked up as Mitsuba 3 does: (0, 0) is the
//! image's top-left corner, pixel (x, y) is centred at ((x + ½)/W, (y + ½)/H), and the
//! coordinates are first transformed by `to_uv`.
//!
//! ```xml
//! <texture type="bitmap">
//!     <string name="filename" value="wood.jpg"/>     <!-- PNG, JPEG, EXR, HDR or PFM -->
//!     <string name="filter_type" value="bilinear"/>  <!-- or "nearest"; default bilinear -->
//!     <string name="wrap_mode" value="repeat"/>      <!-- or "mirror", "clamp"; default repeat -->
//!     <boolean name="raw" value="false"/>             <!-- default false -->
//!     <transform name="to_uv"> <scale x="4" y="4"/> </transform>
//! </texture>
//! ```
//!
//! Integer images (8- or 16-bit PNG, JPEG) are decoded from sRGB to linear unless `raw`; EXR,
//! HDR and PFM images are linear already. The alpha channel is not used.

use crate::image::MAX_READ_PIXELS;
use crate::math::{Mat3, Rgb, Vec2};
use crate::props::{Props, SceneResult};
use std::path::Path;

/// How coordinates outside [0, 1) are brought back.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WrapMode {
    /// Periodic.
    Repeat,
    /// Reflected at every edge.
    Mirror,
    /// The edge pixels extend outwards.
    Clamp,
}

/// An image texture.
#[derive(Clone, Debug)]
pub struct Bitmap {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Linear RGB, row by row from the top.
    pub pixels: Vec<Rgb>,
    /// Bilinear (true) or nearest-pixel lookup.
    pub bilinear: bool,
    /// Outside [0, 1).
    pub wrap: WrapMode,
    /// Homogeneous 2-D transform of (u, v).
    pub to_uv: Mat3,
    /// The file, for reports.
    pub name: String,
}

/// The sRGB transfer function inverted (IEC 61966-2-1).
fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) }
}

/// Reads an image as linear RGB; `raw` keeps integer data as stored.
pub fn read_image(path: &Path, raw: bool) -> Result<(usize, usize, Vec<Rgb>), String> {
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    decode_image(&crate::file::read(path)?, &ext, raw)
}

/// Decodes the bytes of an image file: EXR or PFM by the extension `ext`, otherwise PNG,
/// JPEG or HDR by their contents.
pub fn decode_image(bytes: &[u8], ext: &str, raw: bool) -> Result<(usize, usize, Vec<Rgb>), String> {
    if ext == "exr" || ext == "pfm" {
        let img = crate::image::Image::decode(bytes, ext).map_err(|e| format!("{e:#}"))?;
        return Ok((img.width as usize, img.height as usize, img.data));
    }
    let one_line = |e: &dyn std::fmt::Display| e.to_string().trim().replace('\n', " ");
    let reader = || image::ImageReader::new(std::io::Cursor::new(bytes)).with_guessed_format();
    let (w, h) = reader().map_err(|e| one_line(&e))?.into_dimensions().map_err(|e| one_line(&e))?;
    crate::image::declared_size_fits(u64::from(w), u64::from(h), bytes.len())?;
    let mut reader = reader().map_err(|e| one_line(&e))?;
    // The decoders check the header against these before they allocate.
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(1 << 16);
    limits.max_image_height = Some(1 << 16);
    limits.max_alloc = Some(16 * MAX_READ_PIXELS as u64);
    reader.limits(limits);
    let decoded = reader.decode().map_err(|e| one_line(&e))?;
    let (w, h) = (decoded.width() as usize, decoded.height() as usize);
    let float = matches!(decoded.color(), image::ColorType::Rgb32F | image::ColorType::Rgba32F);
    let rgb = decoded.into_rgb32f();
    let linear = |c: f32| if float || raw { c } else { srgb_to_linear(c) };
    let pixels = rgb.pixels().map(|p| Rgb::new(linear(p[0]), linear(p[1]), linear(p[2]))).collect();
    Ok((w, h, pixels))
}

impl Bitmap {
    /// From the plugin's properties; the file is found beside the scene file that names it.
    pub fn from_props(props: &Props) -> SceneResult<Bitmap> {
        let filename = props.get_string("filename", "")?;
        if filename.is_empty() {
            return Err(props.error("filename", "texture 'bitmap' needs the string 'filename'"));
        }
        let bilinear = match props.get_string("filter_type", "bilinear")?.as_str() {
            "bilinear" => true,
            "nearest" => false,
            other => {
                return Err(props.error("filter_type", format!("unknown filter_type '{other}' (bilinear, nearest)")));
            }
        };
        let wrap = match props.get_string("wrap_mode", "repeat")?.as_str() {
            "repeat" => WrapMode::Repeat,
            "mirror" => WrapMode::Mirror,
            "clamp" => WrapMode::Clamp,
            other => {
                return Err(props.error("wrap_mode", format!("unknown wrap_mode '{other}' (repeat, mirror, clamp)")));
            }
        };
        let raw = props.get_bool("raw", false)?;
        let to_uv = super::uv_transform(props)?;
        let dir = props.loc.file.parent().unwrap_or(Path::new("."));
        let (width, height, pixels) =
            read_image(&dir.join(&filename), raw).map_err(|e| props.error("filename", format!("{filename}: {e}")))?;
        if width == 0 || height == 0 {
            return Err(props.error("filename", format!("{filename}: the image is empty")));
        }
        if let Some(p) = pixels.iter().find(|p| !p.is_finite() || p.r < 0.0 || p.g < 0.0 || p.b < 0.0) {
            return Err(props.error(
                "filename",
                format!("{filename}: pixels must be finite and non-negative, not ({}, {}, {})", p.r, p.g, p.b),
            ));
        }
        Ok(Bitmap { width, height, pixels, bilinear, wrap, to_uv, name: filename })
    }

    /// Index `i` brought into 0..n by the wrap mode.
    fn wrap_index(&self, i: i64, n: usize) -> usize {
        let n = n as i64;
        let j = match self.wrap {
            WrapMode::Repeat => i.rem_euclid(n),
            WrapMode::Clamp => i.clamp(0, n - 1),
            WrapMode::Mirror => {
                let m = i.rem_euclid(2 * n);
                if m < n { m } else { 2 * n - 1 - m }
            }
        };
        j as usize
    }

    fn texel(&self, x: i64, y: i64) -> Rgb {
        self.pixels[self.wrap_index(y, self.height) * self.width + self.wrap_index(x, self.width)]
    }

    /// The colour at `uv`.
    #[must_use]
    pub fn eval(&self, uv: Vec2) -> Rgb {
        let p = self.to_uv.transform_point2(uv);
        if !p.is_finite() {
            return Rgb::ZERO;
        }
        // Far outside the image the wrap is periodic anyway: keep the indices in range.
        let p = p.clamp(Vec2::splat(-1e6), Vec2::splat(1e6));
        let (x, y) = (p.x * self.width as f32, p.y * self.height as f32);
        if !self.bilinear {
            return self.texel(x.floor() as i64, y.floor() as i64);
        }
        // Bilinear between the four pixel centres around the point.
        let (x, y) = (x - 0.5, y - 0.5);
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (x0, y0) = (x0 as i64, y0 as i64);
        (self.texel(x0, y0) * (1.0 - fx) + self.texel(x0 + 1, y0) * fx) * (1.0 - fy)
            + (self.texel(x0, y0 + 1) * (1.0 - fx) + self.texel(x0 + 1, y0 + 1) * fx) * fy
    }

    /// The gradient (∂h/∂u, ∂h/∂v) of the luminance h at `uv`: the exact derivative of the
    /// bilinear interpolant within its cell (zero for nearest lookup), as Mitsuba 3's
    /// `eval_1_grad`.
    #[must_use]
    pub fn grad_luminance(&self, uv: Vec2) -> Vec2 {
        let p = self.to_uv.transform_point2(uv);
        if !self.bilinear || !p.is_finite() {
            return Vec2::ZERO;
        }
        let p = p.clamp(Vec2::splat(-1e6), Vec2::splat(1e6));
        let (w, h) = (self.width as f32, self.height as f32);
        let (x, y) = (p.x * w - 0.5, p.y * h - 0.5);
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (x0, y0) = (x0 as i64, y0 as i64);
        let f = |dx: i64, dy: i64| self.texel(x0 + dx, y0 + dy).luminance();
        let (f00, f10, f01, f11) = (f(0, 0), f(1, 0), f(0, 1), f(1, 1));
        // ∂h/∂x and ∂h/∂y in pixels, then the chain rule through x = W (M uv)_x, y = H (M uv)_y.
        let dx = (1.0 - fy) * (f10 - f00) + fy * (f11 - f01);
        let dy = (1.0 - fx) * (f01 - f00) + fx * (f11 - f10);
        let m = self.to_uv;
        Vec2::new(dx * w * m.x_axis.x + dy * h * m.x_axis.y, dx * w * m.y_axis.x + dy * h * m.y_axis.y)
    }

    /// The mean of the pixels.
    #[must_use]
    pub fn mean(&self) -> Rgb {
        Rgb::average(&self.pixels)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bitmap(wrap: WrapMode, bilinear: bool) -> Bitmap {
        // 2 × 2: black, white / red, green.
        let pixels = vec![Rgb::ZERO, Rgb::ONE, Rgb::new(1.0, 0.0, 0.0), Rgb::new(0.0, 1.0, 0.0)];
        Bitmap { width: 2, height: 2, pixels, bilinear, wrap, to_uv: Mat3::IDENTITY, name: "t".into() }
    }

    #[test]
    fn lookups_follow_mitsubas_layout_and_wrap_modes() {
        let b = bitmap(WrapMode::Repeat, false);
        // Top-left pixel at (0.25, 0.25), the row below at v = 0.75.
        assert_eq!(b.eval(Vec2::new(0.25, 0.25)), Rgb::ZERO);
        assert_eq!(b.eval(Vec2::new(0.75, 0.25)), Rgb::ONE);
        assert_eq!(b.eval(Vec2::new(0.25, 0.75)), Rgb::new(1.0, 0.0, 0.0));
        assert_eq!(b.eval(Vec2::new(1.25, -0.75)), Rgb::ZERO, "repeat");
        assert_eq!(bitmap(WrapMode::Clamp, false).eval(Vec2::new(3.0, 0.1)), Rgb::ONE, "clamp");
        assert_eq!(bitmap(WrapMode::Mirror, false).eval(Vec2::new(1.25, 0.25)), Rgb::ONE, "mirror");
        // Bilinear: halfway between the two top pixel centres.
        let l = bitmap(WrapMode::Clamp, true).eval(Vec2::new(0.5, 0.25));
        assert!((l.g - 0.5).abs() < 1e-6, "{l:?}");
        assert_eq!(srgb_to_linear(1.0), 1.0);
        assert!((srgb_to_linear(0.5) - 0.214_041).abs() < 1e-5);
    }

    #[test]
    fn the_gradient_is_the_derivative_of_the_bilinear_lookup() {
        // A 5 × 3 image under a rotated, scaled `to_uv`: central differences of the luminance
        // at points inside cells agree with the gradient.
        let pixels = (0..15).map(|i| Rgb::new((i * 7 % 11) as f32 / 10.0, (i % 4) as f32 / 3.0, 0.2)).collect();
        let to_uv = Mat3::from_cols(
            glam::Vec3::new(1.3, 0.4, 0.0),
            glam::Vec3::new(-0.2, 0.9, 0.0),
            glam::Vec3::new(0.1, 0.3, 1.0),
        );
        let b = Bitmap { width: 5, height: 3, pixels, bilinear: true, wrap: WrapMode::Repeat, to_uv, name: "t".into() };
        let h = 1e-4;
        for &(u, v) in &[(0.13, 0.27), (0.41, 0.66), (0.77, 0.52), (0.9, 0.05)] {
            let g = b.grad_luminance(Vec2::new(u, v));
            let l = |u: f32, v: f32| b.eval(Vec2::new(u, v)).luminance();
            let fd = Vec2::new((l(u + h, v) - l(u - h, v)) / (2.0 * h), (l(u, v + h) - l(u, v - h)) / (2.0 * h));
            assert!((g - fd).length() < 2e-2 * (1.0 + fd.length()), "at ({u}, {v}): {g} vs {fd}");
        }
        let nearest = Bitmap { bilinear: false, ..b };
        assert_eq!(nearest.grad_luminance(Vec2::new(0.3, 0.3)), Vec2::ZERO);
    }
}
