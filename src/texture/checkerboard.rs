//! `checkerboard`: `color0` and `color1` in alternating squares of half a unit of the
//! transformed texture coordinates, as Mitsuba 3 draws it: color0 where the fractional parts of
//! u and v both lie below ½ or both above.
//!
//! ```xml
//! <texture type="checkerboard">
//!     <rgb name="color0" value="0.4"/>       <!-- default 0.4 -->
//!     <rgb name="color1" value="0.2"/>       <!-- default 0.2 -->
//!     <transform name="to_uv"> <scale x="8" y="8"/> </transform>
//! </texture>
//! ```
//!
//! `to_uv` is applied to (u, v) as Mitsuba reads a 2-D transform from a 4 × 4 one: the rows
//! and columns of x, y and the translation.

use crate::math::{Mat3, Rgb, Vec2};
use crate::props::{Props, SceneResult};
use crate::spectrum::SpectrumUse;

/// Two colours in alternating squares.
#[derive(Clone, Debug)]
pub struct Checkerboard {
    /// Where both fractional parts lie on the same side of ½.
    pub color0: Rgb,
    /// Elsewhere.
    pub color1: Rgb,
    /// Homogeneous 2-D transform of (u, v).
    pub to_uv: Mat3,
}

impl Checkerboard {
    /// From the plugin's properties.
    pub fn from_props(props: &Props) -> SceneResult<Checkerboard> {
        let color0 = props.get_color("color0", Rgb::splat(0.4), SpectrumUse::Reflectance)?;
        let color1 = props.get_color("color1", Rgb::splat(0.2), SpectrumUse::Reflectance)?;
        let to_uv = super::uv_transform(props)?;
        Ok(Checkerboard { color0, color1, to_uv })
    }

    /// The colour at `uv`.
    #[must_use]
    #[inline]
    pub fn eval(&self, uv: Vec2) -> Rgb {
        let p = self.to_uv.transform_point2(uv);
        let (fu, fv) = (p.x - p.x.floor(), p.y - p.y.floor());
        if (fu > 0.5) == (fv > 0.5) { self.color0 } else { self.color1 }
    }

    /// The mean over a whole number of squares.
    #[must_use]
    pub fn mean(&self) -> Rgb {
        (self.color0 + self.color1) * 0.5
    }

    /// The parameters in a few words.
    #[must_use]
    pub fn describe(&self) -> String {
        let c = |x: Rgb| format!("({}, {}, {})", x.r, x.g, x.b);
        format!("checkerboard {} / {}", c(self.color0), c(self.color1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn squares_alternate_as_in_mitsuba() {
        let t = Checkerboard { color0: Rgb::ONE, color1: Rgb::ZERO, to_uv: Mat3::from_scale(Vec2::splat(2.0)) };
        // (0.1, 0.1) → (0.2, 0.2): both below ½ → color0; (0.3, 0.1) → (0.6, 0.2) → color1.
        assert_eq!(t.eval(Vec2::new(0.1, 0.1)), Rgb::ONE);
        assert_eq!(t.eval(Vec2::new(0.3, 0.1)), Rgb::ZERO);
        assert_eq!(t.eval(Vec2::new(0.3, 0.3)), Rgb::ONE);
        assert_eq!(t.eval(Vec2::new(-0.1, 0.1)), Rgb::ZERO);
    }
}
