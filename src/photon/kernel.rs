//! Density-estimation kernels for the radiance estimate, each normalised so that a uniform
//! photon density is estimated without bias.
//!
//! A kernel weighs a photon at distance d from the query by w(s), s = d/r ∈ [0, 1]. The
//! estimate divides by π r² · C with C = (1/πr²) ∫_disk w = ∫₀¹ w(s) 2s ds, so that a uniform
//! density of photons is returned unchanged:
//!
//! | kernel | w(s) | C |
//! |---|---|---|
//! | box (default) | 1 | 1 |
//! | cone (Jensen 2001, eq. 7.8) | 1 − s/k, k ≥ 1 (default 1) | 1 − 2/(3k) |
//! | Gaussian (Pavicic 1990; Jensen eq. 7.9, β = 1.953) | 1 − (1 − e^(−βs²/2)) / (1 − e^(−β)) | 1 − (1 − 2(1 − e^(−β/2))/β) / (1 − e^(−β)) ≈ 0.5786 |
//!
//! (Jensen's α = 0.918 of eq. 7.9 is left out: C already normalises the Gaussian.)

/// A radiance-estimate kernel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Kernel {
    /// Every photon in the disk counts fully.
    Box,
    /// Weight falling linearly with distance; the parameter k ≥ 1 sets the weight 1 − 1/k at
    /// the rim.
    Cone(f32),
    /// Pavicic's truncated Gaussian.
    Gaussian,
}

/// β of the Gaussian kernel.
const BETA: f32 = 1.953;

impl Kernel {
    /// w(s) for s = d/r ∈ [0, 1].
    #[must_use]
    #[inline]
    pub fn weight(self, s: f32) -> f32 {
        match self {
            Kernel::Box => 1.0,
            Kernel::Cone(k) => 1.0 - s / k,
            Kernel::Gaussian => 1.0 - (1.0 - (-BETA * s * s * 0.5).exp()) / (1.0 - (-BETA).exp()),
        }
    }

    /// C = ∫₀¹ w(s) 2s ds, the kernel's mean over the disk.
    #[must_use]
    pub fn normalisation(self) -> f32 {
        match self {
            Kernel::Box => 1.0,
            Kernel::Cone(k) => 1.0 - 2.0 / (3.0 * k),
            Kernel::Gaussian => {
                let int_gauss = 2.0 * (1.0 - (-BETA * 0.5).exp()) / BETA;
                1.0 - (1.0 - int_gauss) / (1.0 - (-BETA).exp())
            }
        }
    }

    /// Parses `box`, `cone` or `gaussian`.
    #[must_use]
    pub fn from_name(name: &str) -> Option<Kernel> {
        match name {
            "box" => Some(Kernel::Box),
            "cone" => Some(Kernel::Cone(1.0)),
            "gaussian" => Some(Kernel::Gaussian),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalisations_are_the_mean_weight_over_the_disk() {
        for kernel in [Kernel::Box, Kernel::Cone(1.0), Kernel::Cone(2.5), Kernel::Gaussian] {
            // ∫₀¹ w(s) 2s ds by the midpoint rule.
            let n = 100_000;
            let sum: f64 = (0..n)
                .map(|i| {
                    let s = (i as f64 + 0.5) / n as f64;
                    f64::from(kernel.weight(s as f32)) * 2.0 * s / n as f64
                })
                .sum();
            let c = f64::from(kernel.normalisation());
            assert!((sum / c - 1.0).abs() < 1e-5, "{kernel:?}: {sum} vs {c}");
        }
        assert!((Kernel::Gaussian.normalisation() - 0.5786).abs() < 1e-4);
        assert!((Kernel::Cone(1.0).normalisation() - 1.0 / 3.0).abs() < 1e-6);
    }
}
