//! Images in memory and on disk: OpenEXR (float RGB), PFM, and PNG (sRGB, clamped).

use crate::math::Rgb;
use anyhow::{Context, Result, bail};
use std::io::{BufRead, BufReader, Read, Write};
use std::path::Path;

/// A linear RGB image, rows from the top.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Pixels in row-major order.
    pub data: Vec<Rgb>,
}

/// Sample precision of an EXR file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ComponentFormat {
    /// 16-bit half floats.
    Float16,
    /// 32-bit floats.
    Float32,
}

impl Image {
    /// The pixel at (x, y).
    #[must_use]
    pub fn get(&self, x: u32, y: u32) -> Rgb {
        self.data[(y * self.width + x) as usize]
    }

    /// Mean of all pixels.
    #[must_use]
    pub fn mean(&self) -> Rgb {
        Rgb::average(&self.data)
    }

    /// Reads an EXR or PFM file, chosen by extension.
    pub fn read(path: &Path) -> Result<Image> {
        let ext = extension(path);
        if ext != "exr" && ext != "pfm" {
            bail!("{}: cannot read images of type '{ext}' (use .exr or .pfm)", path.display());
        }
        let bytes = crate::file::read(path).map_err(anyhow::Error::msg)?;
        Image::decode(&bytes, &ext).with_context(|| format!("reading {}", path.display()))
    }

    /// Decodes the bytes of an EXR (`ext` "exr") or PFM ("pfm") file.
    pub fn decode(bytes: &[u8], ext: &str) -> Result<Image> {
        match ext {
            "exr" => decode_exr(bytes),
            "pfm" => decode_pfm(bytes),
            other => bail!("cannot read images of type '{other}' (use .exr or .pfm)"),
        }
    }

    /// Writes the image; the format follows the extension (.exr, .pfm, .png).
    /// The file appears whole or not at all ([`crate::file::write_atomically`]).
    pub fn write(&self, path: &Path, format: ComponentFormat) -> Result<()> {
        let ext = extension(path);
        if !["exr", "pfm", "png", "jpg", "jpeg"].contains(&ext.as_str()) {
            bail!("{}: unknown image type '{ext}' (use .exr, .pfm, .png or .jpg)", path.display());
        }
        crate::file::write_atomically(path, |tmp| match ext.as_str() {
            "exr" => self.write_exr(tmp, format),
            "pfm" => self.write_pfm(tmp),
            _ => self.write_ldr_now(tmp, Tonemap::SRGB),
        })
        .with_context(|| format!("writing {}", path.display()))
    }

    fn write_exr(&self, path: &Path, format: ComponentFormat) -> Result<()> {
        use exr::prelude::*;
        let (w, h) = (self.width as usize, self.height as usize);
        let px = |x: usize, y: usize| self.data[y * w + x];
        match format {
            ComponentFormat::Float32 => write_rgb_file(path, w, h, |x, y| {
                let p = px(x, y);
                (p.r, p.g, p.b)
            })?,
            ComponentFormat::Float16 => write_rgb_file(path, w, h, |x, y| {
                let p = px(x, y);
                (f16::from_f32(p.r), f16::from_f32(p.g), f16::from_f32(p.b))
            })?,
        }
        Ok(())
    }

    fn write_pfm(&self, path: &Path) -> Result<()> {
        let mut out = std::io::BufWriter::new(std::fs::File::create(path)?);
        // PFM: header, then little-endian float rows from the *bottom* (negative scale = LE).
        write!(out, "PF\n{} {}\n-1.0\n", self.width, self.height)?;
        for y in (0..self.height).rev() {
            for x in 0..self.width {
                for c in self.get(x, y).to_array() {
                    out.write_all(&c.to_le_bytes())?;
                }
            }
        }
        out.flush()?;
        Ok(())
    }

    /// Writes 8-bit PNG or JPEG (by the extension) through `tonemap`; the file appears whole
    /// or not at all.
    pub fn write_ldr(&self, path: &Path, tonemap: Tonemap) -> Result<()> {
        crate::file::write_atomically(path, |tmp| self.write_ldr_now(tmp, tonemap))
            .with_context(|| format!("writing {}", path.display()))
    }

    fn write_ldr_now(&self, path: &Path, tonemap: Tonemap) -> Result<()> {
        let mut buf = Vec::with_capacity(self.data.len() * 3);
        for p in &self.data {
            for c in p.to_array() {
                buf.push((tonemap.apply(c) * 255.0 + 0.5) as u8);
            }
        }
        match extension(path).as_str() {
            "png" => image::save_buffer(path, &buf, self.width, self.height, image::ExtendedColorType::Rgb8)?,
            "jpg" | "jpeg" => {
                let file = std::io::BufWriter::new(std::fs::File::create(path)?);
                image::codecs::jpeg::JpegEncoder::new_with_quality(file, 95).encode(
                    &buf,
                    self.width,
                    self.height,
                    image::ExtendedColorType::Rgb8,
                )?;
            }
            other => bail!("{}: '{other}' is not an 8-bit image type (use .png or .jpg)", path.display()),
        }
        Ok(())
    }
}

/// How linear values become 8-bit ones: scaled by 2^exposure, then the sRGB curve or a power
/// 1/γ, clamped to [0, 1] (Mitsuba 0.6's `ldrfilm` with `tonemap_method` "gamma").
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tonemap {
    /// γ, or `None` for the sRGB curve.
    pub gamma: Option<f32>,
    /// Exposure in stops.
    pub exposure: f32,
}

impl Tonemap {
    /// The sRGB curve at exposure 0 (what PNG output uses unless a film says otherwise).
    pub const SRGB: Tonemap = Tonemap { gamma: None, exposure: 0.0 };

    /// The display value in [0, 1] of a linear value.
    #[must_use]
    pub fn apply(self, c: f32) -> f32 {
        let c = c * self.exposure.exp2();
        match self.gamma {
            None => linear_to_srgb(c),
            Some(g) => {
                let c = if c.is_nan() { 0.0 } else { c.clamp(0.0, 1.0) };
                c.powf(1.0 / g)
            }
        }
    }
}

/// The sRGB transfer curve (IEC 61966-2-1) of a linear value, clamped to [0, 1].
#[must_use]
pub fn linear_to_srgb(c: f32) -> f32 {
    let c = if c.is_nan() { 0.0 } else { c.clamp(0.0, 1.0) };
    if c <= 0.003_130_8 { 12.92 * c } else { 1.055 * c.powf(1.0 / 2.4) - 0.055 }
}

fn extension(path: &Path) -> String {
    path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase()
}

/// The most pixels foton reads from one image (2²⁶, 768 MiB as RGB floats).
pub const MAX_READ_PIXELS: usize = 1 << 26;

/// Checks an image header's size before a decoder allocates for it: at most
/// [`MAX_READ_PIXELS`], and no more than a file of `file_bytes` could hold. (Deflate, JPEG's
/// entropy coding and EXR's compressions all stay well under 1024 pixels per byte, so a header
/// claiming more is a lie, or a file cut short.)
pub fn declared_size_fits(w: u64, h: u64, file_bytes: usize) -> Result<(), String> {
    let n = w.saturating_mul(h);
    if n > MAX_READ_PIXELS as u64 {
        return Err(format!("{w} × {h} pixels is more than the {MAX_READ_PIXELS} foton reads"));
    }
    if n > 1024 * file_bytes as u64 + (1 << 20) {
        return Err(format!("the header declares {w} × {h} pixels, more than a file of {file_bytes} bytes can hold"));
    }
    Ok(())
}

fn decode_exr(bytes: &[u8]) -> Result<Image> {
    use exr::prelude::{ReadChannels, ReadLayers, read};
    // The header first: a file that declares an absurd size is refused before any allocation.
    let meta = exr::meta::MetaData::read_from_buffered(std::io::Cursor::new(bytes), false)?;
    for h in &meta.headers {
        let (w, h) = (h.layer_size.width(), h.layer_size.height());
        declared_size_fits(w as u64, h as u64, bytes.len()).map_err(anyhow::Error::msg)?;
    }
    let img = read()
        .no_deep_data()
        .largest_resolution_level()
        .rgba_channels(
            |res, _| {
                let (w, h) = (res.width(), res.height());
                (w, vec![Rgb::ZERO; w * h])
            },
            |(w, data): &mut (usize, Vec<Rgb>), pos, (r, g, b, _a): (f32, f32, f32, f32)| {
                data[pos.y() * *w + pos.x()] = Rgb::new(r, g, b);
            },
        )
        .first_valid_layer()
        .all_attributes()
        .from_buffered(std::io::Cursor::new(bytes))?;
    let size = img.layer_data.size;
    let (_, data) = img.layer_data.channel_data.pixels;
    Ok(Image { width: size.width() as u32, height: size.height() as u32, data })
}

/// PFM: "PF" (RGB) or "Pf" (grey), the size, the scale (negative: little endian), then rows
/// of 32-bit floats from the bottom.
fn decode_pfm(bytes: &[u8]) -> Result<Image> {
    let mut r = BufReader::new(bytes);
    let mut line = || -> Result<String> {
        let mut s = Vec::new();
        r.read_until(b'\n', &mut s)?;
        Ok(String::from_utf8_lossy(&s).trim().to_string())
    };
    let channels = match line()?.as_str() {
        "PF" => 3,
        "Pf" => 1,
        _ => bail!("not a PFM file"),
    };
    let dims = line()?;
    let mut it = dims.split_whitespace().map(str::parse::<usize>);
    let (Some(Ok(w)), Some(Ok(h))) = (it.next(), it.next()) else { bail!("bad PFM size '{dims}'") };
    if w.checked_mul(h).is_none_or(|n| n > MAX_READ_PIXELS) || w == 0 || h == 0 {
        bail!("{w} × {h} pixels: a PFM must have between 1 and {MAX_READ_PIXELS} pixels");
    }
    let scale: f32 = line()?.parse().context("bad PFM scale")?;
    let mut data_bytes = Vec::new();
    r.read_to_end(&mut data_bytes)?;
    if data_bytes.len() < w * h * channels * 4 {
        bail!("PFM data is truncated");
    }
    let val = |i: usize| {
        let b = [data_bytes[4 * i], data_bytes[4 * i + 1], data_bytes[4 * i + 2], data_bytes[4 * i + 3]];
        if scale < 0.0 { f32::from_le_bytes(b) } else { f32::from_be_bytes(b) }
    };
    let mut data = vec![Rgb::ZERO; w * h];
    for y in 0..h {
        for x in 0..w {
            let i = ((h - 1 - y) * w + x) * channels;
            data[y * w + x] = if channels == 3 { Rgb::new(val(i), val(i + 1), val(i + 2)) } else { Rgb::splat(val(i)) };
        }
    }
    Ok(Image { width: w as u32, height: h as u32, data })
}

/// Error measures between an image and a reference of the same size.
#[derive(Clone, Copy, Debug)]
pub struct Comparison {
    /// sqrt(mean over pixels and channels of (a − b)²).
    pub rmse: f64,
    /// mean over pixels and channels of (a − b)² / (b² + 0.01) (Rousselle et al. 2011).
    pub rel_mse: f64,
    /// mean(a) / mean(b), all channels together.
    pub mean_ratio: f64,
}

/// Compares `a` against the reference `b`; `None` if the sizes differ.
#[must_use]
pub fn compare(a: &Image, b: &Image) -> Option<Comparison> {
    if a.width != b.width || a.height != b.height {
        return None;
    }
    let (mut se, mut rel, mut sa, mut sb) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for (p, q) in a.data.iter().zip(&b.data) {
        for (x, y) in p.to_array().into_iter().zip(q.to_array()) {
            let (x, y) = (f64::from(x), f64::from(y));
            se += (x - y) * (x - y);
            rel += (x - y) * (x - y) / (y * y + 0.01);
            sa += x;
            sb += y;
        }
    }
    let n = (a.data.len() * 3).max(1) as f64;
    Some(Comparison { rmse: (se / n).sqrt(), rel_mse: rel / n, mean_ratio: if sb != 0.0 { sa / sb } else { f64::NAN } })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exr_and_pfm_round_trip() {
        let dir = std::env::temp_dir().join(format!("foton-image-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let img = Image {
            width: 3,
            height: 2,
            data: (0..6).map(|i| Rgb::new(i as f32, 0.5 * i as f32, 100.0 + i as f32)).collect(),
        };
        for name in ["a.exr", "a.pfm"] {
            let p = dir.join(name);
            img.write(&p, ComponentFormat::Float32).unwrap();
            assert_eq!(Image::read(&p).unwrap(), img, "{name}");
        }
        img.write(&dir.join("a.png"), ComponentFormat::Float32).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn comparison_measures() {
        let a = Image { width: 1, height: 1, data: vec![Rgb::splat(2.0)] };
        let b = Image { width: 1, height: 1, data: vec![Rgb::splat(1.0)] };
        let c = compare(&a, &b).unwrap();
        assert!((c.rmse - 1.0).abs() < 1e-12 && (c.mean_ratio - 2.0).abs() < 1e-12);
        assert!((c.rel_mse - 1.0 / 1.01).abs() < 1e-12);
        assert!(compare(&a, &Image { width: 2, height: 1, data: vec![Rgb::ZERO; 2] }).is_none());
    }
}
