//! Exact Fresnel reflectance of dielectric and conductor interfaces.

/// Fresnel reflectance of a dielectric interface and the refracted cosine.
#[derive(Clone, Copy, Debug)]
pub struct DielectricFresnel {
    /// Unpolarised reflectance R.
    pub r: f32,
    /// cos θ_t of the refracted direction, with the sign of the side it lies on (−sign cos θ_i).
    pub cos_theta_t: f32,
    /// η_t/η_i for this crossing.
    pub eta_it: f32,
    /// η_i/η_t for this crossing.
    pub eta_ti: f32,
}

/// Fresnel equations for a dielectric with relative IOR `eta` = η_int/η_ext, light arriving at
/// cos θ_i (positive on the exterior side). Total internal reflection gives R = 1.
#[must_use]
pub fn fresnel_dielectric(cos_theta_i: f32, eta: f32) -> DielectricFresnel {
    let outside = cos_theta_i >= 0.0;
    let (eta_it, eta_ti) = if outside { (eta, 1.0 / eta) } else { (1.0 / eta, eta) };
    let cos_i = cos_theta_i.abs();
    // Snell: sin²θ_t = (η_i/η_t)² sin²θ_i.
    let cos_t2 = 1.0 - eta_ti * eta_ti * (1.0 - cos_i * cos_i);
    if cos_t2 <= 0.0 || eta == 1.0 {
        let r = if eta == 1.0 { 0.0 } else { 1.0 };
        let cos_t = if eta == 1.0 { -cos_theta_i } else { 0.0 };
        return DielectricFresnel { r, cos_theta_t: cos_t, eta_it, eta_ti };
    }
    let cos_t = cos_t2.sqrt();
    // Amplitudes for s- and p-polarised light (Born & Wolf).
    let rs = (cos_i - eta_it * cos_t) / (cos_i + eta_it * cos_t);
    let rp = (eta_it * cos_i - cos_t) / (eta_it * cos_i + cos_t);
    let r = 0.5 * (rs * rs + rp * rp);
    DielectricFresnel { r, cos_theta_t: if outside { -cos_t } else { cos_t }, eta_it, eta_ti }
}

/// Fresnel reflectance of a conductor with complex IOR η + i k (relative to the exterior),
/// at cos θ_i ≥ 0 (pbrt-v3 `FrConductor`, the exact unpolarised form).
#[must_use]
pub fn fresnel_conductor(cos_theta_i: f32, eta: f32, k: f32) -> f32 {
    let cos2 = cos_theta_i * cos_theta_i;
    let sin2 = 1.0 - cos2;
    let (eta2, k2) = (eta * eta, k * k);
    let t0 = eta2 - k2 - sin2;
    let a2b2 = (t0 * t0 + 4.0 * eta2 * k2).sqrt();
    let t1 = a2b2 + cos2;
    let a = (0.5 * (a2b2 + t0)).max(0.0).sqrt();
    let t2 = 2.0 * cos_theta_i * a;
    let rs = (t1 - t2) / (t1 + t2);
    let t3 = cos2 * a2b2 + sin2 * sin2;
    let t4 = t2 * sin2;
    let rp = rs * (t3 - t4) / (t3 + t4);
    0.5 * (rp + rs)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dielectric_at_normal_incidence_and_tir() {
        // R(0) = ((η−1)/(η+1))² = 0.04 for η = 1.5, from either side.
        assert!((fresnel_dielectric(1.0, 1.5).r - 0.04).abs() < 1e-6);
        assert!((fresnel_dielectric(-1.0, 1.5).r - 0.04).abs() < 1e-6);
        // Inside glass beyond the critical angle asin(1/1.5) = 41.8°.
        assert_eq!(fresnel_dielectric(-(50f32.to_radians().cos()), 1.5).r, 1.0);
        // Grazing incidence reflects everything.
        assert!(fresnel_dielectric(1e-6, 1.5).r > 0.999);
    }

    #[test]
    fn conductor_closed_forms() {
        // Normal incidence: ((η−1)² + k²)/((η+1)² + k²).
        let (eta, k) = (0.143, 3.983);
        let expect = ((eta - 1.0) * (eta - 1.0) + k * k) / ((eta + 1.0) * (eta + 1.0) + k * k);
        assert!((fresnel_conductor(1.0, eta, k) - expect).abs() < 1e-5);
        // η = 0, k = 1 is a perfect mirror at every angle.
        for c in [1.0, 0.5, 0.1] {
            assert!((fresnel_conductor(c, 0.0, 1.0) - 1.0).abs() < 1e-6);
        }
        // k = 0 reduces to the dielectric formula.
        let c = 0.7;
        assert!((fresnel_conductor(c, 1.5, 0.0) - fresnel_dielectric(c, 1.5).r).abs() < 1e-5);
    }
}
