//! Textures: colours that vary over a surface with its texture coordinates (u, v). A BSDF
//! parameter that Mitsuba lets be a texture is a [`Texture`]; a plain colour is
//! [`Texture::Constant`].
//!
//! ```xml
//! <texture type="checkerboard" id="checks"> ... </texture>
//! <bsdf type="diffuse"> <ref name="reflectance" id="checks"/> </bsdf>
//! ```

mod checkerboard;

pub use checkerboard::Checkerboard;

use crate::math::{Rgb, Vec2};
use crate::props::{Props, SceneResult};

/// A colour over texture coordinates.
#[derive(Clone, Debug)]
pub enum Texture {
    /// The same colour everywhere.
    Constant(Rgb),
    /// Two colours in a checkerboard (`checkerboard`).
    Checkerboard(Checkerboard),
}

impl Texture {
    /// Builds the plugin that `props` names and checks that it used every property.
    pub fn from_props(props: &Props) -> SceneResult<Texture> {
        let t = match props.plugin.as_str() {
            "checkerboard" => Texture::Checkerboard(Checkerboard::from_props(props)?),
            _ => return Err(props.unsupported()),
        };
        props.finish()?;
        Ok(t)
    }

    /// The colour at `uv`.
    #[must_use]
    #[inline]
    pub fn eval(&self, uv: Vec2) -> Rgb {
        match self {
            Texture::Constant(c) => *c,
            Texture::Checkerboard(t) => t.eval(uv),
        }
    }

    /// The colour, where it is the same everywhere.
    #[must_use]
    pub fn constant(&self) -> Option<Rgb> {
        match self {
            Texture::Constant(c) => Some(*c),
            Texture::Checkerboard(_) => None,
        }
    }

    /// The mean colour over the unit square of texture coordinates.
    #[must_use]
    pub fn mean(&self) -> Rgb {
        match self {
            Texture::Constant(c) => *c,
            Texture::Checkerboard(t) => t.mean(),
        }
    }

    /// The plugin's name and parameters in a few words.
    #[must_use]
    pub fn describe(&self) -> String {
        match self {
            Texture::Constant(c) => format!("({}, {}, {})", c.r, c.g, c.b),
            Texture::Checkerboard(t) => t.describe(),
        }
    }

    /// The largest value of any channel anywhere.
    #[must_use]
    pub fn max_value(&self) -> f32 {
        match self {
            Texture::Constant(c) => c.max_component(),
            Texture::Checkerboard(t) => t.color0.max_component().max(t.color1.max_component()),
        }
    }
}
