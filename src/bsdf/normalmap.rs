//! `normalmap`: a nested BSDF whose shading normal is read from a texture, as Mitsuba 3 does:
//! the colour c gives n = 2c − 1 in the tangent frame of the surface (x along ∂p/∂u, z the
//! shading normal), and the nested BSDF is seen in the frame of n (`perturbed`). Normal maps
//! are usually stored as 8-bit images; give them `raw` so that they are not decoded from sRGB.
//!
//! ```xml
//! <bsdf type="normalmap">
//!     <texture type="bitmap" name="normalmap">
//!         <string name="filename" value="normals.png"/> <boolean name="raw" value="true"/>
//!     </texture>
//!     <boolean name="flip_invalid_normals" value="true"/>  <!-- default true -->
//!     <boolean name="use_shadowing_function" value="true"/><!-- default true -->
//!     <bsdf type="roughplastic"/>
//! </bsdf>
//! ```

use super::perturbed::{TiltOptions, Tilted, tangent, tilted_bsdf_methods};
use super::{BsdfModel, BsdfSample, SurfacePoint, TransportMode};
use crate::math::{Rgb, Vec2, Vec3};
use crate::props::{Props, SceneError, SceneResult};
use crate::spectrum::SpectrumUse;
use crate::texture::Texture;
use std::sync::Arc;

/// A nested BSDF under a normal map.
#[derive(Clone, Debug)]
pub struct NormalMap {
    /// The normals, as colours 0.5 (n + 1).
    pub normals: Arc<Texture>,
    /// How the tilted frame is built.
    pub options: TiltOptions,
    /// The nested BSDF, in the frame of the hit it was looked up at (before that: its own).
    pub tilted: Tilted,
}

impl BsdfModel for NormalMap {
    fn from_props(props: &Props) -> SceneResult<NormalMap> {
        let options = TiltOptions::from_props(props)?;
        if !props.given("normalmap") {
            return Err(SceneError::new(&props.loc, "normalmap needs a texture named 'normalmap'"));
        }
        let normals = props.get_texture("normalmap", Rgb::ZERO, SpectrumUse::Reflectance)?;
        let bsdfs = props.bsdfs();
        let [(bsdf, _)] = bsdfs.as_slice() else {
            return Err(SceneError::new(&props.loc, format!("normalmap needs one BSDF, not {}", bsdfs.len())));
        };
        Ok(NormalMap { normals: Arc::new(normals), options, tilted: Tilted::untilted((*bsdf).clone()) })
    }

    fn at(&self, p: &SurfacePoint) -> Option<NormalMap> {
        // n = 2c − 1 in the tangent frame (s along ∂p/∂u, t = z × s, z).
        let c = self.normals.eval(p.uv);
        let (s, z) = (tangent(p), Vec3::Z);
        let t = z.cross(s);
        let n = s * (2.0 * c.r - 1.0) + t * (2.0 * c.g - 1.0) + z * (2.0 * c.b - 1.0);
        let tilted = self.options.tilt(&self.tilted.bsdf, n, p);
        Some(NormalMap { tilted, ..self.clone() })
    }

    tilted_bsdf_methods!();

    fn describe(&self) -> String {
        format!("normals {}, [{}]", self.normals.describe(), self.tilted.bsdf.describe())
    }
}
