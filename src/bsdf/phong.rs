//! `phong`: Mitsuba 0.6's modified Phong BRDF (Lafortune & Willems 1994), a diffuse lobe plus a
//! normalised cosine lobe about the mirror direction R = reflect(wo):
//!
//! f cos θ_i = [ρ_s (n + 2)/(2π) cos^n α + ρ_d / π] cos θ_i, cos α = max(0, wi·R),
//!
//! one-sided (black from the back). Where the reflectances sum to more than 1 in a channel they
//! are both scaled by 0.99 / that sum, as Mitsuba 0.6 does (`ensureEnergyConservation`). Sampling
//! picks the specular lobe with probability w = ρ̄_s / (ρ̄_s + ρ̄_d) (luminances of the means) and
//! draws cos α = u^{1/(n+1)} about R; directions below the surface are rejected, and the density
//! (n + 1)/(2π) cos^n α is that of the whole lobe, as in Mitsuba 0.6. Mitsuba 3 has no phong.
//!
//! ```xml
//! <bsdf type="phong">
//!     <float name="exponent" value="30"/>                <!-- default 30; or a texture -->
//!     <rgb name="specularReflectance" value="0.2"/>      <!-- default 0.2; or a texture -->
//!     <rgb name="diffuseReflectance" value="0.5"/>       <!-- default 0.5; or a texture -->
//! </bsdf>
//! ```

use super::{BsdfModel, BsdfSample, Lobe, SurfacePoint, TransportMode, reflect};
use crate::math::{Frame, INV_PI, PI, Rgb, Vec2, Vec3, warp};

const TAU: f32 = 2.0 * PI;
use crate::props::{Props, SceneResult};
use crate::spectrum::SpectrumUse;
use crate::texture::Param;

/// Diffuse plus a cosine-power lobe about the mirror direction.
#[derive(Clone, Debug)]
pub struct Phong {
    /// The exponent n (where textured: the channels' mean at each hit).
    pub exponent: Param,
    /// ρ_s, before `scale`.
    pub specular_reflectance: Param,
    /// ρ_d, before `scale`.
    pub diffuse_reflectance: Param,
    /// 1, or 0.99 / max(ρ_s + ρ_d) where that exceeds 1.
    pub scale: f32,
    /// The probability of sampling the specular lobe.
    specular_weight: f32,
}

impl Phong {
    /// A constant Phong BRDF (reflectances already scaled).
    #[must_use]
    pub fn new(exponent: f32, specular: Rgb, diffuse: Rgb) -> Phong {
        Phong {
            exponent: Param::constant(Rgb::splat(exponent)),
            specular_reflectance: Param::constant(specular),
            diffuse_reflectance: Param::constant(diffuse),
            scale: 1.0,
            specular_weight: specular_weight(specular, diffuse),
        }
    }

    fn n(&self) -> f32 {
        self.exponent.value.r
    }

    /// cos^n α of `wi` about the mirror direction of `wo`, and the lobe's density.
    fn lobe(&self, wo: Vec3, wi: Vec3) -> (f32, f32) {
        let cos_alpha = wi.dot(reflect(wo));
        if cos_alpha <= 0.0 {
            return (0.0, 0.0);
        }
        let n = self.n();
        let p = cos_alpha.powf(n);
        // The cosine-power density about R: (n + 1)/(2π) cos^n α.
        (p, (n + 1.0) / TAU * p)
    }
}

/// The probability of sampling the specular lobe: ρ̄_s / (ρ̄_s + ρ̄_d) by luminance.
fn specular_weight(specular: Rgb, diffuse: Rgb) -> f32 {
    let (s, d) = (specular.luminance(), diffuse.luminance());
    if s + d > 0.0 { s / (s + d) } else { 0.0 }
}

impl BsdfModel for Phong {
    fn from_props(props: &Props) -> SceneResult<Phong> {
        let exponent = props.get_float_param("exponent", 30.0)?;
        let s = props.get_param("specular_reflectance", Rgb::splat(0.2), SpectrumUse::Reflectance)?;
        let d = props.get_param("diffuse_reflectance", Rgb::splat(0.5), SpectrumUse::Reflectance)?;
        if !(exponent.value.r > 0.0 && exponent.max_value().is_finite()) {
            return Err(props.invalid("exponent", format!("must be finite and positive, not {}", exponent.value.r)));
        }
        // Mitsuba 0.6's energy conservation: scale both where ρ_s + ρ_d exceeds 1.
        let max = (s.max_rgb() + d.max_rgb()).max_component();
        let scale = if max > 1.0 {
            if !props.get_bool("ensure_energy_conservation", true)? {
                return Err(
                    props.invalid("specular_reflectance", format!("with the diffuse, sums to {max}, more than 1"))
                );
            }
            0.99 / max
        } else {
            props.get_bool("ensure_energy_conservation", true)?;
            1.0
        };
        // An exponent texture counts by its channels' mean, as Mitsuba 0.6 reads it.
        let mut exponent = exponent;
        if let Some(t) = &exponent.texture {
            exponent.value = Rgb::splat(t.mean().mean());
        }
        let specular_weight = specular_weight(s.value, d.value);
        Ok(Phong { exponent, specular_reflectance: s, diffuse_reflectance: d, scale, specular_weight })
    }

    fn at(&self, p: &SurfacePoint) -> Option<Phong> {
        let uv = p.uv;
        let (n, s, d) = (&self.exponent, &self.specular_reflectance, &self.diffuse_reflectance);
        (n.is_textured() || s.is_textured() || d.is_textured()).then(|| Phong {
            exponent: Param::constant(Rgb::splat(n.eval(uv).mean())),
            specular_reflectance: Param::constant(s.eval(uv)),
            diffuse_reflectance: Param::constant(d.eval(uv)),
            ..self.clone()
        })
    }

    fn eval(&self, wo: Vec3, wi: Vec3, _mode: TransportMode) -> Rgb {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return Rgb::ZERO;
        }
        let (p, _) = self.lobe(wo, wi);
        let n = self.n();
        // [ρ_s (n + 2)/(2π) cos^n α + ρ_d/π] cos θ_i.
        let specular = self.specular_reflectance.value * ((n + 2.0) / TAU * p);
        (specular + self.diffuse_reflectance.value * INV_PI) * (self.scale * wi.z)
    }

    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        let w = self.specular_weight;
        w * self.lobe(wo, wi).1 + (1.0 - w) * warp::cosine_hemisphere_pdf(wi)
    }

    fn sample(&self, wo: Vec3, u_lobe: f32, u: Vec2, mode: TransportMode) -> Option<BsdfSample> {
        if wo.z <= 0.0 {
            return None;
        }
        let (wi, lobe) = if u_lobe < self.specular_weight {
            // cos α = u^{1/(n+1)} about R, φ = 2π u₀.
            let cos_alpha = u.y.powf(1.0 / (self.n() + 1.0));
            let sin_alpha = (1.0 - cos_alpha * cos_alpha).max(0.0).sqrt();
            let (sin_phi, cos_phi) = (TAU * u.x).sin_cos();
            let local = Vec3::new(sin_alpha * cos_phi, sin_alpha * sin_phi, cos_alpha);
            (Frame::from_normal(reflect(wo)).to_world(local), Lobe::GlossyReflection)
        } else {
            (warp::square_to_cosine_hemisphere(u), Lobe::DiffuseReflection)
        };
        if wi.z <= 0.0 {
            return None;
        }
        // The mixture's density and value (both lobes reach wi).
        let pdf = self.pdf(wo, wi);
        if !(pdf > 0.0 && pdf.is_finite()) {
            return None;
        }
        Some(BsdfSample { wi, weight: self.eval(wo, wi, mode) / pdf, pdf, lobe, eta: 1.0 })
    }

    fn has_smooth_lobe(&self) -> bool {
        true
    }

    fn describe(&self) -> String {
        format!(
            "exponent {}, specular {}, diffuse {}{}",
            self.exponent.describe(),
            self.specular_reflectance.describe(),
            self.diffuse_reflectance.describe(),
            if self.scale == 1.0 { String::new() } else { format!(", scaled by {}", self.scale) }
        )
    }
}
