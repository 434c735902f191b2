//! `twosided`: one BSDF on both sides of the surface, or two (front, then back). Seen from
//! the back, directions are mirrored to the front before the back BSDF sees them.
//!
//! ```xml
//! <bsdf type="twosided"> <bsdf type="diffuse"/> </bsdf>
//! ```

use super::{Bsdf, BsdfModel, BsdfSample, SurfacePoint, TransportMode};
use crate::math::{Rgb, Vec2, Vec3};
use crate::props::{Props, SceneError, SceneResult};

/// Two one-sided BSDFs: `sides[0]` where wo.z ≥ 0, `sides[1]` (mirrored) below.
#[derive(Clone, Debug)]
pub struct TwoSided {
    /// Front, back.
    pub sides: Box<[Bsdf; 2]>,
}

impl TwoSided {
    /// `front` on the front side, `back` on the back.
    #[must_use]
    pub fn new(front: Bsdf, back: Bsdf) -> TwoSided {
        TwoSided { sides: Box::new([front, back]) }
    }

    /// The side `wo` sees, and `wo` as that side's BSDF sees it.
    #[inline]
    fn side(&self, wo: Vec3) -> (&Bsdf, bool) {
        let back = wo.z.is_nan() || wo.z < 0.0; // NaN: the back
        (&self.sides[usize::from(back)], back)
    }
}

/// Flips a local direction to the other side of the surface.
#[inline]
fn flip(v: Vec3) -> Vec3 {
    Vec3::new(v.x, v.y, -v.z)
}

impl BsdfModel for TwoSided {
    fn from_props(props: &Props) -> SceneResult<TwoSided> {
        let sides = props.bsdfs();
        if let Some((_, loc)) = sides.iter().find(|(b, _)| matches!(b, Bsdf::TwoSided(_))) {
            return Err(SceneError::new(loc, "twosided cannot contain another twosided"));
        }
        match sides.as_slice() {
            [(b, _)] => Ok(TwoSided::new((*b).clone(), (*b).clone())),
            [(f, _), (b, _)] => Ok(TwoSided::new((*f).clone(), (*b).clone())),
            _ => Err(SceneError::new(&props.loc, format!("twosided needs one or two BSDFs, not {}", sides.len()))),
        }
    }

    fn eval(&self, wo: Vec3, wi: Vec3, mode: TransportMode) -> Rgb {
        match self.side(wo) {
            (b, false) => b.eval(wo, wi, mode),
            (b, true) => b.eval(flip(wo), flip(wi), mode),
        }
    }

    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        match self.side(wo) {
            (b, false) => b.pdf(wo, wi),
            (b, true) => b.pdf(flip(wo), flip(wi)),
        }
    }

    fn sample(&self, wo: Vec3, u_lobe: f32, u: Vec2, mode: TransportMode) -> Option<BsdfSample> {
        match self.side(wo) {
            (b, false) => b.sample(wo, u_lobe, u, mode),
            (b, true) => {
                let mut s = b.sample(flip(wo), u_lobe, u, mode)?;
                s.wi = flip(s.wi);
                Some(s)
            }
        }
    }

    fn has_smooth_lobe(&self) -> bool {
        self.sides.iter().any(Bsdf::has_smooth_lobe)
    }

    fn is_smooth_at(&self, wo: Vec3) -> bool {
        self.side(wo).0.has_smooth_lobe()
    }

    fn smooth_probability(&self, wo: Vec3) -> f32 {
        match self.side(wo) {
            (b, false) => b.smooth_probability(wo),
            (b, true) => b.smooth_probability(flip(wo)),
        }
    }

    fn at(&self, p: &SurfacePoint) -> Option<TwoSided> {
        // The back side sees directions mirrored to its front.
        let [f, b] = &*self.sides;
        match (f.at(*p), b.at(p.flipped())) {
            (None, None) => None,
            (rf, rb) => Some(TwoSided::new(rf.unwrap_or_else(|| f.clone()), rb.unwrap_or_else(|| b.clone()))),
        }
    }

    fn describe(&self) -> String {
        format!("[{}] [{}]", self.sides[0].describe(), self.sides[1].describe())
    }
}
