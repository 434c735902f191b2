//! `bumpmap`: a nested BSDF whose shading normal follows a height field, as Mitsuba 3 builds
//! it. With h the texture's luminance scaled by `scale`, the surface's partial derivatives get
//! the height's slopes along the normal n,
//!
//! ∂p/∂u' = ∂p/∂u + n (∂h/∂u − n·∂p/∂u), ∂p/∂v' likewise, n' = ∂p/∂u' × ∂p/∂v' / |…|,
//!
//! turned to the geometric normal's side; the nested BSDF is then seen in the frame of n'
//! (`perturbed`). The height must be a `bitmap` (its gradient is the exact derivative of the
//! bilinear lookup, as Mitsuba 3's; Mitsuba also takes no other texture here).
//!
//! ```xml
//! <bsdf type="bumpmap">
//!     <texture type="bitmap" name="height">                <!-- any name -->
//!         <string name="filename" value="bumps.png"/> <boolean name="raw" value="true"/>
//!     </texture>
//!     <float name="scale" value="1"/>                      <!-- default 1 -->
//!     <boolean name="flip_invalid_normals" value="true"/>  <!-- default true -->
//!     <boolean name="use_shadowing_function" value="true"/><!-- default true -->
//!     <bsdf type="roughplastic"/>
//! </bsdf>
//! ```

use super::perturbed::{TiltOptions, Tilted, tilted_bsdf_methods};
use super::{BsdfModel, BsdfSample, SurfacePoint, TransportMode};
use crate::math::{Rgb, Vec2, Vec3};
use crate::props::{Props, SceneError, SceneResult};
use crate::texture::{Bitmap, Texture};
use std::sync::Arc;

/// A nested BSDF under a height field.
#[derive(Clone, Debug)]
pub struct BumpMap {
    /// The height field (its luminance).
    pub height: Arc<Bitmap>,
    /// Factor on the height.
    pub scale: f32,
    /// How the tilted frame is built.
    pub options: TiltOptions,
    /// The nested BSDF, in the frame of the hit it was looked up at (before that: its own).
    pub tilted: Tilted,
}

impl BsdfModel for BumpMap {
    fn from_props(props: &Props) -> SceneResult<BumpMap> {
        let scale = props.get_float("scale", 1.0)?;
        if !scale.is_finite() {
            return Err(props.invalid("scale", "must be finite"));
        }
        let options = TiltOptions::from_props(props)?;
        let (bsdfs, textures) = (props.bsdfs(), props.textures());
        let ([(bsdf, _)], [(texture, loc)]) = (bsdfs.as_slice(), textures.as_slice()) else {
            return Err(SceneError::new(
                &props.loc,
                format!("bumpmap needs one BSDF and one texture, not {} and {}", bsdfs.len(), textures.len()),
            ));
        };
        let Texture::Bitmap(height) = texture else {
            return Err(SceneError::new(loc, "bumpmap's height must be a bitmap texture (as in Mitsuba 3)"));
        };
        Ok(BumpMap { height: height.clone(), scale, options, tilted: Tilted::untilted((*bsdf).clone()) })
    }

    fn at(&self, p: &SurfacePoint) -> Option<BumpMap> {
        // The slopes of the height along the normal: ∂p/∂u' = (∂p/∂u)_t + n ∂h/∂u (local).
        let g = self.height.grad_luminance(p.uv) * self.scale;
        let du = Vec3::new(p.dp_du.x, p.dp_du.y, g.x);
        let dv = Vec3::new(p.dp_dv.x, p.dp_dv.y, g.y);
        let mut n = du.cross(dv);
        if n.dot(p.ng) < 0.0 {
            n = -n;
        }
        let tilted = self.options.tilt(&self.tilted.bsdf, n, p);
        Some(BumpMap { tilted, ..self.clone() })
    }

    tilted_bsdf_methods!();

    fn describe(&self) -> String {
        format!("height {} × {}, [{}]", self.height.name, self.scale, self.tilted.bsdf.describe())
    }
}
