//! Textures: colours that vary over a surface with its texture coordinates (u, v). A BSDF
//! parameter that Mitsuba lets be a texture is a [`Texture`]; a plain colour is
//! [`Texture::Constant`].
//!
//! ```xml
//! <texture type="checkerboard" id="checks"> ... </texture>
//! <texture type="bitmap" id="wood"> <string name="filename" value="wood.jpg"/> </texture>
//! <bsdf type="diffuse"> <ref name="reflectance" id="checks"/> </bsdf>
//! ```

mod bitmap;
mod checkerboard;

pub use bitmap::{Bitmap, WrapMode, decode_image, read_image};
pub use checkerboard::Checkerboard;

use crate::math::{Mat3, Rgb, Vec2, Vec3};
use crate::props::{Props, SceneResult};
use std::sync::Arc;

/// `to_uv` as Mitsuba reads a 2-D transform from a 4 × 4 one: rows and columns 0, 1 and 3.
pub(crate) fn uv_transform(props: &Props) -> SceneResult<Mat3> {
    let m = props.get_transform("to_uv")?;
    let c = |j: usize| {
        let col = m.col(j);
        Vec3::new(col.x, col.y, col.w)
    };
    let t = Mat3::from_cols(c(0), c(1), c(3));
    if t.is_finite() { Ok(t) } else { Err(props.invalid("to_uv", "must be finite")) }
}

/// A parameter of a plugin as the scene gives it: `value` where it is a constant (a texture's
/// mean otherwise, standing for it wherever one number is needed: sampling weights, reports),
/// and the texture, where there is one, that replaces it at each hit.
#[derive(Clone, Debug)]
pub struct Param {
    /// The constant, or the texture's mean.
    pub value: Rgb,
    /// The texture.
    pub texture: Option<Arc<Texture>>,
}

impl Param {
    /// The same value everywhere.
    #[must_use]
    pub fn constant(value: Rgb) -> Param {
        Param { value, texture: None }
    }

    /// A texture (or the constant it is).
    #[must_use]
    pub fn new(texture: Texture) -> Param {
        match texture.constant() {
            Some(c) => Param::constant(c),
            None => Param { value: texture.mean(), texture: Some(Arc::new(texture)) },
        }
    }

    /// True where a texture gives the value.
    #[must_use]
    pub fn is_textured(&self) -> bool {
        self.texture.is_some()
    }

    /// The colour at `uv`.
    #[must_use]
    #[inline]
    pub fn eval(&self, uv: Vec2) -> Rgb {
        self.texture.as_ref().map_or(self.value, |t| t.eval(uv))
    }

    /// A scalar parameter at `uv`: the colour's luminance, as Mitsuba 3 reads a float from a
    /// colour texture.
    #[must_use]
    #[inline]
    pub fn eval_1(&self, uv: Vec2) -> f32 {
        self.texture.as_ref().map_or(self.value.r, |t| t.eval(uv).luminance())
    }

    /// The largest value of each channel anywhere.
    #[must_use]
    pub fn max_rgb(&self) -> Rgb {
        self.texture.as_ref().map_or(self.value, |t| t.max_rgb())
    }

    /// The largest value of any channel anywhere.
    #[must_use]
    pub fn max_value(&self) -> f32 {
        self.max_rgb().max_component()
    }

    /// The parameter in a few words.
    #[must_use]
    pub fn describe(&self) -> String {
        match &self.texture {
            Some(t) => t.describe(),
            None => crate::bsdf::short_rgb(self.value),
        }
    }
}

/// A colour over texture coordinates.
#[derive(Clone, Debug)]
pub enum Texture {
    /// The same colour everywhere.
    Constant(Rgb),
    /// Two colours in a checkerboard (`checkerboard`).
    Checkerboard(Checkerboard),
    /// An image (`bitmap`).
    Bitmap(Arc<Bitmap>),
}

impl Texture {
    /// Builds the plugin that `props` names and checks that it used every property.
    pub fn from_props(props: &Props) -> SceneResult<Texture> {
        let t = match props.plugin.as_str() {
            "checkerboard" => Texture::Checkerboard(Checkerboard::from_props(props)?),
            "bitmap" => Texture::Bitmap(Arc::new(Bitmap::from_props(props)?)),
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
            Texture::Bitmap(t) => t.eval(uv),
        }
    }

    /// The colour, where it is the same everywhere.
    #[must_use]
    pub fn constant(&self) -> Option<Rgb> {
        match self {
            Texture::Constant(c) => Some(*c),
            Texture::Checkerboard(_) | Texture::Bitmap(_) => None,
        }
    }

    /// The mean colour over the unit square of texture coordinates.
    #[must_use]
    pub fn mean(&self) -> Rgb {
        match self {
            Texture::Constant(c) => *c,
            Texture::Checkerboard(t) => t.mean(),
            Texture::Bitmap(t) => t.mean(),
        }
    }

    /// The plugin's name and parameters in a few words.
    #[must_use]
    pub fn describe(&self) -> String {
        match self {
            Texture::Constant(c) => format!("({}, {}, {})", c.r, c.g, c.b),
            Texture::Checkerboard(t) => t.describe(),
            Texture::Bitmap(t) => format!("bitmap {} ({} × {})", t.name, t.width, t.height),
        }
    }

    /// The largest value of each channel anywhere.
    #[must_use]
    pub fn max_rgb(&self) -> Rgb {
        let max = |a: Rgb, b: Rgb| Rgb::new(a.r.max(b.r), a.g.max(b.g), a.b.max(b.b));
        match self {
            Texture::Constant(c) => *c,
            Texture::Checkerboard(t) => max(t.color0, t.color1),
            Texture::Bitmap(t) => t.pixels.iter().fold(Rgb::ZERO, |m, p| max(m, *p)),
        }
    }

    /// The largest value of any channel anywhere.
    #[must_use]
    pub fn max_value(&self) -> f32 {
        self.max_rgb().max_component()
    }
}
