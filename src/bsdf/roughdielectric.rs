//! `roughdielectric`: rough glass, microfacet reflection and refraction at an interface between
//! two indices of refraction (Walter et al. 2007), as Mitsuba 3 defines it. With η the IOR of
//! `wi`'s side over that of `wo`'s side and the generalized half vector m ∝ wo + η wi (m·n > 0):
//!
//! - reflection: f = F(wo·m) D(m) G(wo, wi, m) / (4 |cos θ_o| |cos θ_i|);
//! - transmission: f = (1 − F) D G η² |wo·m| |wi·m| / (|cos θ_o| |cos θ_i| (wo·m + η wi·m)²)
//!   for importance (photons); radiance takes f / η² (Walter et al., eq. 21; Veach 1997, §5.2).
//!
//! Both sides are rough glass (`wo` below the surface sees the inverse interface). Sampling
//! picks a visible normal of the side `wo` lies on, then reflection with probability F.
//!
//! In the photon mapper a rough dielectric scatters as specular surfaces do (S in the path
//! grammar): photons are not stored on it, and camera, gather and photon paths pass through it
//! by sampling its BSDF. Its transmission reaches light that no estimate on the glass itself
//! could gather (photons arrive on both sides), and paths behind it land in the caustic map.
//!
//! ```xml
//! <bsdf type="roughdielectric">
//!     <string name="distribution" value="ggx"/>  <!-- or "beckmann" (the default) -->
//!     <float name="alpha" value="0.1"/>           <!-- or alpha_u, alpha_v; default 0.1; or textures -->
//!     <float name="int_ior" value="1.5"/>         <!-- or a name such as "bk7" (default) -->
//!     <string name="ext_ior" value="air"/>        <!-- default "air" -->
//!     <rgb name="specular_reflectance" value="1"/>    <!-- default 1; or a texture -->
//!     <rgb name="specular_transmittance" value="1"/>  <!-- default 1; or a texture -->
//! </bsdf>
//! ```

use super::dielectric::{Factors, interface};
use super::fresnel::fresnel_dielectric;
use super::microfacet::{Microfacet, Roughness};
use super::{BsdfModel, BsdfSample, Lobe, SurfacePoint, TransportMode};
use crate::math::{Rgb, Vec2, Vec3};
use crate::props::{Props, SceneResult};

/// Microfacet dielectric interface.
#[derive(Clone, Debug)]
pub struct RoughDielectric {
    /// The microfacet distribution.
    pub distribution: Microfacet,
    /// η_int / η_ext.
    pub eta: f32,
    /// Factors on reflection and transmission.
    pub factors: Factors,
    /// The roughness, where textures give it.
    pub roughness: Roughness,
}

/// The microfacet normal of a pair and what it takes to evaluate them.
struct Pair {
    /// The generalized half vector, m·n > 0.
    m: Vec3,
    /// Reflection (both on one side) or transmission.
    reflect: bool,
    /// IOR of `wi`'s side over that of `wo`'s side (1 for reflection).
    eta: f32,
}

impl RoughDielectric {
    fn pair(&self, wo: Vec3, wi: Vec3) -> Option<Pair> {
        if wo.z == 0.0 || wi.z == 0.0 {
            return None;
        }
        let reflect = wo.z * wi.z > 0.0;
        let eta = if reflect {
            1.0
        } else if wo.z > 0.0 {
            self.eta
        } else {
            1.0 / self.eta
        };
        let h = wo + eta * wi;
        let len = h.length();
        if !(len > 0.0 && len.is_finite()) {
            return None;
        }
        let m = h * (h.z.signum() / len);
        // Each direction must see the side of the microfacet that faces its own side of the
        // surface (for transmission: they lie on opposite sides of the facet too).
        if wo.dot(m) * wo.z <= 0.0 || wi.dot(m) * wi.z <= 0.0 {
            return None;
        }
        Some(Pair { m, reflect, eta })
    }

    /// The visible-normal density of m from `wo`'s side.
    fn pdf_m(&self, wo: Vec3, m: Vec3) -> f32 {
        self.distribution.pdf(wo * wo.z.signum(), m)
    }
}

impl BsdfModel for RoughDielectric {
    fn from_props(props: &Props) -> SceneResult<RoughDielectric> {
        let (distribution, roughness) = Microfacet::from_props_textured(props)?;
        let (eta, factors) = interface(props)?;
        Ok(RoughDielectric { distribution, eta, factors, roughness })
    }

    fn at(&self, p: &SurfacePoint) -> Option<RoughDielectric> {
        let uv = p.uv;
        let r = &self.roughness;
        (self.factors.is_textured() || r.varies(&self.distribution)).then(|| RoughDielectric {
            distribution: r.at(&self.distribution, p),
            eta: self.eta,
            factors: self.factors.at(uv),
            roughness: Roughness::default(),
        })
    }

    fn eval(&self, wo: Vec3, wi: Vec3, mode: TransportMode) -> Rgb {
        let Some(Pair { m, reflect, eta }) = self.pair(wo, wi) else { return Rgb::ZERO };
        let md = &self.distribution;
        let (d, g) = (md.d(m), md.g(wo, wi, m));
        let f = fresnel_dielectric(wo.dot(m), self.eta).r;
        let value = if reflect {
            // f cos θ_i = F D G / (4 |cos θ_o|).
            f * d * g / (4.0 * wo.z.abs())
        } else {
            // f cos θ_i = (1 − F) D G η² |wo·m| |wi·m| / (|cos θ_o| (wo·m + η wi·m)²), / η² for radiance.
            let denom = wo.dot(m) + eta * wi.dot(m);
            let scale = if mode == TransportMode::Radiance { 1.0 } else { eta * eta };
            (1.0 - f) * d * g * scale * (wo.dot(m) * wi.dot(m)).abs() / (wo.z.abs() * denom * denom)
        };
        if !(value > 0.0 && value.is_finite()) {
            return Rgb::ZERO;
        }
        value * if reflect { self.factors.r.value } else { self.factors.t.value }
    }

    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        let Some(Pair { m, reflect, eta }) = self.pair(wo, wi) else { return 0.0 };
        let f = fresnel_dielectric(wo.dot(m), self.eta).r;
        let p_m = self.pdf_m(wo, m);
        let p = if reflect {
            // The Jacobian of reflection, 1 / (4 |wo·m|) (Walter et al. 2007, eq. 14).
            f * p_m / (4.0 * wo.dot(m).abs())
        } else {
            // The Jacobian of refraction, η² |wi·m| / (wo·m + η wi·m)² (eq. 17).
            let denom = wo.dot(m) + eta * wi.dot(m);
            (1.0 - f) * p_m * eta * eta * wi.dot(m).abs() / (denom * denom)
        };
        if p.is_finite() { p } else { 0.0 }
    }

    fn sample(&self, wo: Vec3, u_lobe: f32, u: Vec2, mode: TransportMode) -> Option<BsdfSample> {
        if wo.z == 0.0 {
            return None;
        }
        let md = &self.distribution;
        let side = wo.z.signum();
        let m = md.sample(wo * side, u);
        let c = wo.dot(m);
        if c * side <= 0.0 {
            return None;
        }
        let f = fresnel_dielectric(c, self.eta);
        let (wi, lobe, factor) = if u_lobe < f.r {
            (2.0 * c * m - wo, Lobe::GlossyReflection, self.factors.r.value)
        } else {
            // Snell's law about m: wt = −(η_i/η_t) wo + ((η_i/η_t)(wo·m) + cos θ_t) m.
            let wt = (-f.eta_ti * wo + (f.eta_ti * c + f.cos_theta_t) * m).normalize();
            (wt, Lobe::GlossyTransmission, self.factors.t.value)
        };
        let reflect = lobe == Lobe::GlossyReflection;
        if (wi.z * wo.z > 0.0) != reflect || wi.z == 0.0 {
            return None;
        }
        let pdf = self.pdf(wo, wi);
        if !(pdf > 0.0 && pdf.is_finite()) {
            return None;
        }
        let weight = if md.sample_visible {
            // F (or 1 − F) and D_wo cancel against the pdf: G₁(wi, m), and (η_i/η_t)² on
            // radiance through the interface.
            let scale = if !reflect && mode == TransportMode::Radiance { f.eta_ti * f.eta_ti } else { 1.0 };
            factor * (md.g1(wi, m) * scale)
        } else {
            self.eval(wo, wi, mode) * (1.0 / pdf)
        };
        let eta = if reflect { 1.0 } else { f.eta_it };
        Some(BsdfSample { wi, weight, pdf, lobe, eta })
    }

    fn has_smooth_lobe(&self) -> bool {
        true
    }

    /// Never: photon mapping follows rough glass as it follows specular surfaces (above).
    fn is_smooth_at(&self, _wo: Vec3) -> bool {
        false
    }

    fn describe(&self) -> String {
        format!("{}, eta {}{}", self.roughness.describe(&self.distribution), self.eta, self.factors.describe())
    }
}
