//! An EXR that holds a render's state beside its image: the channels R, G, B (what every
//! viewer shows), further channels of f32 or u32 per pixel, and text attributes. `pmpasses`
//! keeps its passes' exact sums in one (`crate::passes`), `sppm` its pixels' statistics
//! (`integrator::SppmState`), so that a render can be merged with others or resumed.

use crate::image::Image;
use anyhow::{Context, Result, bail};
use std::path::Path;

/// The state's channels and attributes, for an image of `width` × `height`.
#[derive(Clone, Debug, Default)]
pub struct StateExr {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Text attributes (name, value).
    pub attributes: Vec<(String, String)>,
    /// Channels of f32, one value per pixel in row order.
    pub f32s: Vec<(String, Vec<f32>)>,
    /// Channels of u32, one value per pixel in row order.
    pub u32s: Vec<(String, Vec<u32>)>,
}

impl StateExr {
    /// Writes `image` as R, G, B with the state's channels and attributes; the file appears
    /// whole or not at all.
    pub fn write(&self, image: &Image, path: &Path) -> Result<()> {
        use exr::prelude::{
            AnyChannel, AnyChannels, AttributeValue, Encoding, FlatSamples, Layer, LayerAttributes, SmallVec, Text,
            WritableImage,
        };
        let mut list: SmallVec<[AnyChannel<FlatSamples>; 4]> = SmallVec::new();
        for (c, name) in ["R", "G", "B"].iter().enumerate() {
            list.push(AnyChannel::new(*name, FlatSamples::F32(image.data.iter().map(|p| p.to_array()[c]).collect())));
        }
        for (name, values) in &self.f32s {
            list.push(AnyChannel::new(name.as_str(), FlatSamples::F32(values.clone())));
        }
        for (name, values) in &self.u32s {
            list.push(AnyChannel::new(name.as_str(), FlatSamples::U32(values.clone())));
        }
        let mut attributes = LayerAttributes::default();
        let text = |s: &str| Text::new_or_none(s).with_context(|| format!("'{s}' cannot be an EXR attribute"));
        for (key, value) in &self.attributes {
            attributes.other.insert(text(key)?, AttributeValue::Text(text(value)?));
        }
        let layer = Layer::new(
            (self.width as usize, self.height as usize),
            attributes,
            Encoding::FAST_LOSSLESS,
            AnyChannels::sort(list),
        );
        crate::file::write_atomically(path, |tmp| Ok(exr::prelude::Image::from_layer(layer).write().to_file(tmp)?))
            .with_context(|| format!("writing {}", path.display()))
    }

    /// Reads every channel and text attribute of the EXR's first layer (its declared size
    /// checked against the file's length before anything is allocated).
    pub fn read(path: &Path) -> Result<StateExr> {
        use exr::prelude::{AttributeValue, FlatSamples, ReadChannels, ReadLayers, read};
        let bytes = crate::file::read(path).map_err(anyhow::Error::msg)?;
        let meta = exr::meta::MetaData::read_from_buffered(std::io::Cursor::new(&bytes), false)
            .with_context(|| format!("reading {}", path.display()))?;
        for h in &meta.headers {
            crate::image::declared_size_fits(h.layer_size.width() as u64, h.layer_size.height() as u64, bytes.len())
                .map_err(anyhow::Error::msg)?;
        }
        let image = read()
            .no_deep_data()
            .largest_resolution_level()
            .all_channels()
            .first_valid_layer()
            .all_attributes()
            .from_buffered(std::io::Cursor::new(&bytes))
            .with_context(|| format!("reading {}", path.display()))?;
        let layer = image.layer_data;
        let mut out =
            StateExr { width: layer.size.width() as u32, height: layer.size.height() as u32, ..StateExr::default() };
        for (key, value) in &layer.attributes.other {
            if let AttributeValue::Text(t) = value {
                out.attributes.push((key.to_string(), t.to_string()));
            }
        }
        for ch in layer.channel_data.list {
            let name = ch.name.to_string();
            match ch.sample_data {
                FlatSamples::F32(v) => out.f32s.push((name, v)),
                FlatSamples::U32(v) => out.u32s.push((name, v)),
                FlatSamples::F16(_) => {}
            }
        }
        Ok(out)
    }

    /// The attribute `key`, if the file has it.
    #[must_use]
    pub fn attribute(&self, key: &str) -> Option<&str> {
        self.attributes.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str())
    }

    /// The u32 channel `name`, which must hold one value per pixel.
    pub fn u32_channel(&self, name: &str, path: &Path) -> Result<&[u32]> {
        let Some((_, v)) = self.u32s.iter().find(|(n, _)| n == name) else {
            bail!("{}: channel {name} is missing or not u32", path.display());
        };
        self.check_len(name, v.len(), path)?;
        Ok(v)
    }

    /// The f32 channel `name`, which must hold one value per pixel.
    pub fn f32_channel(&self, name: &str, path: &Path) -> Result<&[f32]> {
        let Some((_, v)) = self.f32s.iter().find(|(n, _)| n == name) else {
            bail!("{}: channel {name} is missing or not f32", path.display());
        };
        self.check_len(name, v.len(), path)?;
        Ok(v)
    }

    fn check_len(&self, name: &str, len: usize, path: &Path) -> Result<()> {
        let pixels = self.width as usize * self.height as usize;
        if len != pixels {
            bail!("{}: channel {name} has {len} samples for {pixels} pixels", path.display());
        }
        Ok(())
    }
}
