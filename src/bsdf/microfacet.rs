//! Microfacet normal distributions for the rough BSDFs: Beckmann and GGX (Trowbridge–Reitz),
//! anisotropic with roughness α_u along a tangent and α_v across it, with Smith's
//! shadowing-masking and sampling of all normals or of the visible ones only, as Mitsuba 3's
//! `MicrofacetDistribution`. The tangent is the local x axis until the distribution is looked
//! up at a hit ([`Roughness::at`]), which turns it to ∂p/∂u, the s axis of the shading frame
//! Mitsuba builds:
//!
//! ```xml
//! <string name="distribution" value="ggx"/>     <!-- or "beckmann" (the default) -->
//! <float name="alpha" value="0.1"/>              <!-- or alpha_u and alpha_v; default 0.1 -->
//!                                                 <!-- (a texture in roughconductor, roughdielectric) -->
//! <boolean name="sample_visible" value="true"/>  <!-- default true -->
//! ```
//!
//! Conventions: directions are local (z = macro-surface normal); `m` is a microfacet normal
//! with m.z > 0; D is normalised so that ∫ D(m) cos θ_m dω_m = 1 (Walter et al. 2007, eq. 4).
//! G₁ is the exact Smith term for both distributions (Mitsuba 3 uses a rational fit for
//! Beckmann's, within 0.35 % of it); G = G₁(wo) G₁(wi), the separable form Mitsuba uses.

use super::SurfacePoint;
use crate::lane::{Float, Mask, V3, select};
use crate::math::special::{erf, erfinv, exp, ln};
use crate::math::warp::sin_cos_turns;
use crate::math::{PI, Vec2, Vec3};
use crate::props::{Props, SceneResult};
use crate::texture::Texture;
use std::sync::Arc;

/// The shape of the slope distribution.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MicrofacetKind {
    /// Gaussian slopes (Beckmann 1963).
    Beckmann,
    /// GGX (Walter et al. 2007), long-tailed.
    Ggx,
}

/// A microfacet distribution.
#[derive(Clone, Copy, Debug)]
pub struct Microfacet {
    /// Beckmann or GGX.
    pub kind: MicrofacetKind,
    /// Roughness along the local x axis.
    pub alpha_u: f32,
    /// Roughness along the local y axis.
    pub alpha_v: f32,
    /// Sample the normals visible from `wo` (Heitz & d'Eon 2014) rather than all normals.
    pub sample_visible: bool,
    /// The direction of α_u in the local tangent plane, (cos φ, sin φ) from the x axis.
    pub tangent: Vec2,
}

/// The textures that give a distribution's α_u and α_v, where any do (the default: none;
/// the distribution holds the constants, and the textures' mean luminance where they vary).
#[derive(Clone, Debug, Default)]
pub struct Roughness {
    /// α_u.
    pub u: Option<Arc<Texture>>,
    /// α_v.
    pub v: Option<Arc<Texture>>,
}

impl Roughness {
    /// True where a texture gives α_u or α_v.
    #[must_use]
    pub fn is_textured(&self) -> bool {
        self.u.is_some() || self.v.is_some()
    }

    /// True where `md` differs from one hit to the next: a texture gives its roughness, or it
    /// is anisotropic (oriented along each hit's ∂p/∂u).
    #[must_use]
    pub fn varies(&self, md: &Microfacet) -> bool {
        self.is_textured() || md.alpha_u != md.alpha_v
    }

    /// The distribution's parameters in a few words, naming the textures that give them.
    #[must_use]
    pub fn describe(&self, md: &Microfacet) -> String {
        let alpha = |t: &Option<Arc<Texture>>, a: f32| t.as_ref().map_or(a.to_string(), |t| t.describe());
        match self.is_textured() {
            false => md.describe(),
            true => format!("{} alpha {} × {}", md.kind_name(), alpha(&self.u, md.alpha_u), alpha(&self.v, md.alpha_v)),
        }
    }

    /// `md` at the hit `p`: the roughness there (the textures' luminance at its uv), and α_u
    /// along its ∂p/∂u where the two differ.
    #[must_use]
    pub fn at(&self, md: &Microfacet, p: &SurfacePoint) -> Microfacet {
        let (alpha_u, alpha_v) = self.alphas_at(md, p.uv);
        let at = Microfacet::new(md.kind, alpha_u, alpha_v, md.sample_visible);
        if at.alpha_u == at.alpha_v {
            return at;
        }
        let s = super::perturbed::tangent(p);
        Microfacet { tangent: Vec2::new(s.x, s.y), ..at }
    }

    /// α_u and α_v of `md` at texture coordinates `uv`: the textures' luminance there (or
    /// `md`'s own), clamped as [`Microfacet::new`] clamps them.
    #[must_use]
    pub fn alphas_at(&self, md: &Microfacet, uv: Vec2) -> (f32, f32) {
        let alpha = |t: &Option<Arc<Texture>>, a: f32| t.as_ref().map_or(a, |t| t.eval(uv).luminance());
        let at = Microfacet::new(md.kind, alpha(&self.u, md.alpha_u), alpha(&self.v, md.alpha_v), md.sample_visible);
        (at.alpha_u, at.alpha_v)
    }

    /// The roughness α of `md` at a point of texture coordinates `uv()` (asked for only where
    /// a texture gives it), where the distribution is isotropic there and samples its visible
    /// normals: the form the SIMD lanes take.
    #[must_use]
    pub fn isotropic_at(&self, md: &Microfacet, uv: impl FnOnce() -> Vec2) -> Option<f32> {
        let (alpha_u, alpha_v) = if self.is_textured() { self.alphas_at(md, uv()) } else { (md.alpha_u, md.alpha_v) };
        (md.sample_visible && alpha_u == alpha_v).then_some(alpha_u)
    }
}

/// The smallest roughness kept (as Mitsuba 3): below it D overflows single precision.
const MIN_ALPHA: f32 = 1e-4;

impl Microfacet {
    /// A distribution with roughness `alpha_u`, `alpha_v` (clamped to 10⁻⁴ or more).
    #[must_use]
    pub fn new(kind: MicrofacetKind, alpha_u: f32, alpha_v: f32, sample_visible: bool) -> Microfacet {
        let (alpha_u, alpha_v) = (alpha_u.max(MIN_ALPHA), alpha_v.max(MIN_ALPHA));
        Microfacet { kind, alpha_u, alpha_v, sample_visible, tangent: Vec2::X }
    }

    /// `v` (local) in the distribution's own frame, whose x axis is the tangent.
    #[inline]
    pub(super) fn turn_in(&self, v: Vec3) -> Vec3 {
        let Vec2 { x: c, y: s } = self.tangent;
        if s == 0.0 && c == 1.0 {
            return v;
        }
        Vec3::new(c * v.x + s * v.y, c * v.y - s * v.x, v.z)
    }

    /// `v` from the distribution's own frame back to the local one.
    #[inline]
    pub(super) fn turn_out(&self, v: Vec3) -> Vec3 {
        let Vec2 { x: c, y: s } = self.tangent;
        if s == 0.0 && c == 1.0 {
            return v;
        }
        Vec3::new(c * v.x - s * v.y, s * v.x + c * v.y, v.z)
    }

    /// The distribution a rough plugin's properties describe (the XML above), with constant
    /// roughness.
    pub fn from_props(props: &Props) -> SceneResult<Microfacet> {
        let (md, roughness) = Microfacet::from_props_textured(props)?;
        match roughness.is_textured() {
            true => Err(props.error("alpha", "roughness cannot be a texture here (as in Mitsuba)")),
            false => Ok(md),
        }
    }

    /// The distribution a rough plugin's properties describe, where the roughness may be a
    /// texture (Mitsuba 3's `roughconductor` and `roughdielectric`): the distribution has the
    /// textures' mean roughness, and [`Roughness::at`] gives it at a hit.
    pub fn from_props_textured(props: &Props) -> SceneResult<(Microfacet, Roughness)> {
        let kind = match props.get_string("distribution", "beckmann")?.as_str() {
            "beckmann" => MicrofacetKind::Beckmann,
            "ggx" => MicrofacetKind::Ggx,
            other => {
                return Err(props.error("distribution", format!("unknown distribution '{other}' (beckmann, ggx)")));
            }
        };
        let (u, v) = if props.given("alpha_u") || props.given("alpha_v") {
            if props.given("alpha") {
                return Err(props.error("alpha", "give either 'alpha' or 'alpha_u' and 'alpha_v', not both"));
            }
            if !(props.given("alpha_u") && props.given("alpha_v")) {
                return Err(props.error("alpha_u", "'alpha_u' and 'alpha_v' go together"));
            }
            (props.get_float_param("alpha_u", 0.1)?, props.get_float_param("alpha_v", 0.1)?)
        } else {
            let a = props.get_float_param("alpha", 0.1)?;
            (a.clone(), a)
        };
        for (name, p) in [("alpha_u", &u), ("alpha_v", &v)] {
            let a = p.value.r;
            if !(a >= 0.0 && p.max_value().is_finite()) {
                let name = if props.given(name) { name } else { "alpha" };
                return Err(props.invalid(name, format!("must be finite and non-negative, not {a}")));
            }
        }
        let sample_visible = props.get_bool("sample_visible", true)?;
        Ok((Microfacet::new(kind, u.value.r, v.value.r, sample_visible), Roughness { u: u.texture, v: v.texture }))
    }

    /// The parameters in a few words.
    #[must_use]
    pub fn describe(&self) -> String {
        let kind = self.kind_name();
        if self.alpha_u == self.alpha_v {
            format!("{kind} alpha {}", self.alpha_u)
        } else {
            format!("{kind} alpha {} × {}", self.alpha_u, self.alpha_v)
        }
    }

    /// The distribution's name in scene files.
    #[must_use]
    pub fn kind_name(&self) -> &'static str {
        match self.kind {
            MicrofacetKind::Beckmann => "beckmann",
            MicrofacetKind::Ggx => "ggx",
        }
    }

    /// The distribution in its own frame, for the functions written once for any lanes.
    #[must_use]
    #[inline]
    pub fn facets(&self) -> Facets<f32> {
        Facets {
            ggx: self.kind == MicrofacetKind::Ggx,
            alpha_u: self.alpha_u,
            alpha_v: self.alpha_v,
            visible: self.sample_visible,
        }
    }

    /// D(m).
    #[must_use]
    pub fn d(&self, m: Vec3) -> f32 {
        self.facets().d(self.turn_in(m).into())
    }

    /// Smith's G₁(v, m) = χ⁺(v·m / v·n) / (1 + Λ(v)).
    #[must_use]
    pub fn g1(&self, v: Vec3, m: Vec3) -> f32 {
        self.facets().g1(self.turn_in(v).into(), self.turn_in(m).into())
    }

    /// G(wo, wi, m) = G₁(wo, m) G₁(wi, m).
    #[must_use]
    pub fn g(&self, wo: Vec3, wi: Vec3, m: Vec3) -> f32 {
        self.g1(wo, m) * self.g1(wi, m)
    }

    /// Samples a microfacet normal for `wo` (wo.z > 0): from D_wo(m) = G₁(wo, m) max(0, wo·m)
    /// D(m) / cos θ_o when `sample_visible`, else from D(m) cos θ_m.
    #[must_use]
    pub fn sample(&self, wo: Vec3, u: Vec2) -> Vec3 {
        let wo = self.turn_in(wo);
        let m = if self.sample_visible {
            self.facets().sample_visible(wo.into(), u.x, u.y).into()
        } else {
            self.sample_all(u)
        };
        self.turn_out(m)
    }

    /// The density of [`Microfacet::sample`]'s normal `m` for `wo`.
    #[must_use]
    pub fn pdf(&self, wo: Vec3, m: Vec3) -> f32 {
        self.facets().pdf(self.turn_in(wo).into(), self.turn_in(m).into())
    }

    /// The rough dielectric interface's directional reflectance and transmittance at
    /// cos θ = `cos_theta` > 0 for the relative IOR `eta` (η_t/η_i; < 1 from the denser side),
    /// the single-scattering energy of each lobe: R = E[F(wi·m) G₁(w_r, m)] and
    /// T = E[(1 − F) G₁(w_t, m)] over the visible normals m ~ D_wi (the D's and Jacobians
    /// cancel), by a 128 × 128 midpoint rule over the visible-normal sampling's square.
    #[must_use]
    pub fn dielectric_energy(&self, cos_theta: f32, eta: f32) -> (f32, f32) {
        const N: usize = 128;
        let visible = Microfacet { sample_visible: true, ..*self };
        let wi = Vec3::new((1.0 - cos_theta * cos_theta).max(0.0).sqrt(), 0.0, cos_theta);
        let (mut r, mut t) = (0.0f64, 0.0f64);
        for a in 0..N {
            for b in 0..N {
                let u = Vec2::new((a as f32 + 0.5) / N as f32, (b as f32 + 0.5) / N as f32);
                let m = visible.sample(wi, u);
                let c = wi.dot(m);
                if c <= 0.0 {
                    continue;
                }
                let f = super::fresnel::fresnel_dielectric(c, eta);
                // Reflected and refracted about m (the refracted one by Snell's law at m).
                let wr = 2.0 * c * m - wi;
                r += f64::from(f.r * self.g1(wr, m));
                if f.r < 1.0 {
                    let wt = (-f.eta_ti * wi + (f.eta_ti * c + f.cos_theta_t) * m).normalize();
                    t += f64::from((1.0 - f.r) * self.g1(wt, m));
                }
            }
        }
        let n = (N * N) as f64;
        ((r / n) as f32, (t / n) as f32)
    }

    /// All normals, from D(m) cos θ_m: φ from the elliptical azimuth, then tan²θ_m.
    fn sample_all(&self, u: Vec2) -> Vec3 {
        let (phi, alpha2) = if self.alpha_u == self.alpha_v {
            (2.0 * PI * u.y, self.alpha_u * self.alpha_u)
        } else {
            // φ = atan(α_v/α_u tan(2π u)), moved to the quadrant of 2π u.
            let phi = (self.alpha_v / self.alpha_u * (2.0 * PI * u.y).tan()).atan() + PI * (2.0 * u.y + 0.5).floor();
            let (s, c) = phi.sin_cos();
            (phi, 1.0 / ((c / self.alpha_u).powi(2) + (s / self.alpha_v).powi(2)))
        };
        let tan2 = match self.kind {
            // Beckmann: tan²θ = −α² ln(1 − u).
            MicrofacetKind::Beckmann => -alpha2 * (1.0 - u.x).ln(),
            // GGX: tan²θ = α² u / (1 − u).
            MicrofacetKind::Ggx => alpha2 * u.x / (1.0 - u.x),
        };
        let cos = 1.0 / (1.0 + tan2).sqrt();
        let sin = (1.0 - cos * cos).max(0.0).sqrt();
        let (sp, cp) = phi.sin_cos();
        Vec3::new(sin * cp, sin * sp, cos)
    }
}

/// A distribution in any lanes, in its own frame (α_u along x): GGX where `ggx`, else
/// Beckmann; `visible` where it samples the visible normals. [`Microfacet`] turns its
/// directions into this frame and calls these functions, as the SIMD kernels do.
#[derive(Clone, Copy, Debug)]
pub struct Facets<F: Float> {
    /// GGX, else Beckmann.
    pub ggx: F::Mask,
    /// Roughness along x.
    pub alpha_u: F,
    /// Roughness along y.
    pub alpha_v: F,
    /// Visible normals sampled, else all normals.
    pub visible: F::Mask,
}

impl<F: Float> Facets<F> {
    /// D(m).
    #[inline(always)]
    pub fn d(&self, m: V3<F>) -> F {
        let (zero, one) = (F::splat(0.0), F::splat(1.0));
        let cos2 = m.z * m.z;
        // Squared slope in roughness units: tan²θ_m (cos²φ/α_u² + sin²φ/α_v²).
        let (sx, sy) = (m.x / self.alpha_u, m.y / self.alpha_v);
        let e = (sx * sx + sy * sy) / cos2;
        let norm = F::splat(PI) * self.alpha_u * self.alpha_v * cos2 * cos2;
        // Beckmann: e^{−e} / (π α_u α_v cos⁴θ_m); GGX: 1 / (π α_u α_v cos⁴θ_m (1 + e)²).
        let beckmann = if (!self.ggx).any() { exp(-e) / norm } else { zero };
        let ggx = if self.ggx.any() { one / (norm * (one + e) * (one + e)) } else { zero };
        let d = select(self.ggx, ggx, beckmann);
        // Far in the tail the product underflows; Mitsuba also flushes it to zero.
        select(m.z.gt(zero) & (d * m.z).gt(F::splat(1e-20)), d, zero)
    }

    /// Smith's Λ(v): the masked share of microfacet area seen from v.
    #[inline(always)]
    fn lambda(&self, v: V3<F>) -> F {
        let (zero, one, half) = (F::splat(0.0), F::splat(1.0), F::splat(0.5));
        // α² tan²θ along v's azimuth.
        let (ax, ay) = (self.alpha_u * v.x, self.alpha_v * v.y);
        let xy = ax * ax + ay * ay;
        let a2_tan2 = xy / (v.z * v.z);
        // GGX: (√(1 + α² tan²θ) − 1) / 2.
        let ggx = if self.ggx.any() { half * ((one + a2_tan2).sqrt() - one) } else { zero };
        // Beckmann, a = 1/(α tan θ): ((erf(a) − 1) + e^{−a²} / (a √π)) / 2, 0 beyond a = 8.
        let beckmann = if (!self.ggx).any() {
            let a = one / a2_tan2.sqrt();
            let l = half * (erf(a) - one + exp(-(a * a)) / (a * F::splat(PI.sqrt())));
            select(a.gt(F::splat(8.0)), zero, l)
        } else {
            zero
        };
        select(xy.le(zero), zero, select(self.ggx, ggx, beckmann))
    }

    /// Smith's G₁(v, m) = χ⁺(v·m / v·n) / (1 + Λ(v)).
    #[inline(always)]
    pub fn g1(&self, v: V3<F>, m: V3<F>) -> F {
        let (zero, one) = (F::splat(0.0), F::splat(1.0));
        select((v.dot(m) * v.z).le(zero), zero, one / (one + self.lambda(v)))
    }

    /// The density of the sampled normal `m` for `wo`: D_wo(m) where `visible`, else
    /// D(m) cos θ_m.
    #[inline(always)]
    pub fn pdf(&self, wo: V3<F>, m: V3<F>) -> F {
        let zero = F::splat(0.0);
        let visible = if self.visible.any() {
            select(wo.z.le(zero), zero, self.g1(wo, m) * wo.dot(m).max_num(zero) * self.d(m) / wo.z)
        } else {
            zero
        };
        let all = if (!self.visible).any() { self.d(m) * m.z.max_num(zero) } else { zero };
        select(self.visible, visible, all)
    }

    /// A normal from D_wo(m), for `wo` above the surface.
    #[inline(always)]
    pub fn sample_visible(&self, wo: V3<F>, u0: F, u1: F) -> V3<F> {
        let ggx = if self.ggx.any() { self.visible_ggx(wo, u0, u1) } else { V3::zero() };
        let beckmann = if (!self.ggx).any() { self.visible_beckmann(wo, u0, u1) } else { V3::zero() };
        V3::select(self.ggx, ggx, beckmann)
    }

    /// GGX visible normals: a point on the projected hemisphere of the stretched
    /// configuration (Heitz 2018, "Sampling the GGX distribution of visible normals").
    #[inline(always)]
    fn visible_ggx(&self, wo: V3<F>, u0: F, u1: F) -> V3<F> {
        let (zero, one, half) = (F::splat(0.0), F::splat(1.0), F::splat(0.5));
        let vh = V3::new(self.alpha_u * wo.x, self.alpha_v * wo.y, wo.z).normalize();
        let len2 = vh.x * vh.x + vh.y * vh.y;
        let len = len2.sqrt();
        let t1 = V3::select(len2.gt(zero), V3::new(-vh.y / len, vh.x / len, zero), V3::new(one, zero, zero));
        let t2 = vh.cross(t1);
        // A uniform disk point, squeezed onto the part of it the half-sphere projects to.
        let r = u0.sqrt();
        let (s, c) = sin_cos_turns(u1);
        let (p1, p2) = (r * c, r * s);
        let h = half * (one + vh.z);
        let p2 = (one - h) * (one - p1 * p1).max_num(zero).sqrt() + h * p2;
        let nh = t1.scale(p1) + t2.scale(p2) + vh.scale((one - p1 * p1 - p2 * p2).max_num(zero).sqrt());
        // Unstretch.
        V3::new(self.alpha_u * nh.x, self.alpha_v * nh.y, nh.z.max_num(F::splat(1e-6))).normalize()
    }

    /// Beckmann visible normals: the slopes of the stretched configuration (α = 1) with wo
    /// in the x–z plane, sampled by inverting their marginal and conditional CDFs (Heitz &
    /// d'Eon 2014; the x slope's CDF inverted by safeguarded Newton steps in the erf domain
    /// from Jakob's initial fit), then rotated and unstretched.
    #[inline(always)]
    fn visible_beckmann(&self, wo: V3<F>, u0: F, u1: F) -> V3<F> {
        let (zero, one) = (F::splat(0.0), F::splat(1.0));
        let w = V3::new(self.alpha_u * wo.x, self.alpha_v * wo.y, wo.z).normalize();
        let sin_t = (one - w.z * w.z).max_num(zero).sqrt();
        let tilted = sin_t.gt(F::splat(1e-7));
        let (cos_p, sin_p) = (select(tilted, w.x / sin_t, one), select(tilted, w.y / sin_t, zero));
        let (sx, sy) = beckmann_slopes(w.z, u0, u1);
        // Rotate to wo's azimuth and stretch back by the roughness.
        let (x, y) = (cos_p * sx - sin_p * sy, sin_p * sx + cos_p * sy);
        let (x, y) = (self.alpha_u * x, self.alpha_v * y);
        V3::new(-x, -y, one).normalize()
    }
}

/// The slopes (x, y) of the visible normals of the α = 1 Beckmann surface seen at cos θ,
/// with the viewer in the x–z plane: x from its marginal, y from the Gaussian conditional.
#[inline(always)]
fn beckmann_slopes<F: Float>(cos_theta: F, u0: F, u1: F) -> (F, F) {
    let (zero, one, two, half) = (F::splat(0.0), F::splat(1.0), F::splat(2.0), F::splat(0.5));
    let clamp = |b: F, e: f32| b.max(F::splat(-e)).min(F::splat(e));
    // y | x: a standard Gaussian slope, erf⁻¹(2u − 1) (slopes have variance 1/2).
    let y = erfinv(clamp(two * u1 - one, 0.999_999));
    // Seen from above, every normal is visible: radial slope √(−ln(1 − u)).
    let above = cos_theta.gt(F::splat(0.9999));
    let radial = if above.any() {
        let r = (-ln((one - u0).max_num(F::splat(1e-12)))).sqrt();
        let (s, c) = sin_cos_turns(u1);
        (r * c, r * s)
    } else {
        (zero, zero)
    };
    let sin_theta = (one - cos_theta * cos_theta).max_num(zero).sqrt();
    let tan_theta = sin_theta / cos_theta;
    let cot_theta = one / tan_theta;
    let inv_sqrt_pi = F::splat(1.0 / PI.sqrt());
    // In b = erf(x): the marginal CDF is (1 + b + tan θ e^{−x²}/√π) / (1 + erf(cot θ) + tan θ e^{−cot²θ}/√π),
    // for b in [−1, erf(cot θ)].
    let (mut lo, mut hi) = (F::splat(-1.0), erf(cot_theta));
    let norm = one / (one + hi + inv_sqrt_pi * tan_theta * exp(-(cot_theta * cot_theta)));
    // Jakob's fit of the inverse as the starting point, in θ (Abramowitz & Stegun 4.4.45's
    // arccosine, within 10⁻⁴: a starting point needs no more).
    let theta = (one - cos_theta).max_num(zero).sqrt()
        * (F::splat(1.570_728_8)
            + cos_theta
                * (F::splat(-0.212_114_4) + cos_theta * (F::splat(0.074_261) - F::splat(0.018_729_3) * cos_theta)));
    let fit = one + theta * (F::splat(-0.876) + theta * (F::splat(0.4265) - F::splat(0.0594) * theta));
    // (1 − u)^fit.
    let mut b = hi - (one + hi) * exp(fit * ln(one - u0));
    // Newton steps, each lane until its CDF is within 10⁻⁶ of u (or after ten).
    let mut active = !above;
    for _ in 0..10 {
        let outside = !(b.ge(lo) & b.le(hi));
        b = select(active & outside, half * (lo + hi), b);
        let x = erfinv(clamp(b, 0.999_999_9));
        let value = norm * (one + b + inv_sqrt_pi * tan_theta * exp(-(x * x))) - u0;
        active = active & !value.abs().lt(F::splat(1e-6));
        if !active.any() {
            break;
        }
        let positive = value.gt(zero);
        hi = select(active & positive, b, hi);
        lo = select(active & !positive, b, lo);
        let derivative = norm * (one - x * tan_theta);
        b = select(active, b - value / derivative, b);
    }
    let x = erfinv(clamp(b, 0.999_999_9));
    (select(above, radial.0, x), select(above, radial.1, y))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(theta_deg: f32, phi_deg: f32) -> Vec3 {
        let (t, p) = (theta_deg.to_radians(), phi_deg.to_radians());
        Vec3::new(t.sin() * p.cos(), t.sin() * p.sin(), t.cos())
    }

    /// ∫ f(m) dω_m over the hemisphere by a midpoint rule in (θ, φ).
    fn integrate(f: impl Fn(Vec3) -> f32) -> f64 {
        let (nt, np) = (2000, 400);
        let mut sum = 0.0f64;
        for i in 0..nt {
            let theta = (i as f64 + 0.5) / nt as f64 * std::f64::consts::FRAC_PI_2;
            for j in 0..np {
                let phi = (j as f64 + 0.5) / np as f64 * std::f64::consts::TAU;
                let m =
                    Vec3::new((theta.sin() * phi.cos()) as f32, (theta.sin() * phi.sin()) as f32, theta.cos() as f32);
                sum += f64::from(f(m)) * theta.sin();
            }
        }
        sum * std::f64::consts::FRAC_PI_2 / nt as f64 * std::f64::consts::TAU / np as f64
    }

    #[test]
    fn d_projects_to_unit_area_and_visible_normals_to_one() {
        for kind in [MicrofacetKind::Beckmann, MicrofacetKind::Ggx] {
            for (au, av) in [(0.3, 0.3), (0.5, 0.2), (0.8, 0.8)] {
                let md = Microfacet::new(kind, au, av, true);
                // ∫ D cos θ_m dω = 1.
                let a = integrate(|m| md.d(m) * m.z);
                assert!((a - 1.0).abs() < 2e-3, "{kind:?} {au}×{av}: ∫ D cos = {a}");
                // ∫ D_wo(m) dω = 1: G₁ is the exact Smith term of D (Heitz 2014, eq. 17).
                for wo in [dir(0.0, 0.0), dir(45.0, 30.0), dir(80.0, 100.0)] {
                    let v = integrate(|m| md.pdf(wo, m));
                    assert!((v - 1.0).abs() < 3e-3, "{kind:?} {au}×{av} at {wo}: ∫ D_wo = {v}");
                }
            }
        }
    }
}
