//! An `sppm` render between two passes: every pixel's statistics (N, r², τ, Σ direct) and the
//! passes done, written beside the image into an EXR so that `--resume` goes on from them
//! exactly as if the render had not stopped (the next pass's photons and camera samples depend
//! only on the seed and the pass's index).
//!
//! Channels: R, G, B the image; `foton.sppm.N` and `foton.sppm.r2` (f32, the statistics' own
//! type); `foton.sppm.tau.C.W` and `foton.sppm.direct.C.W` (u32: C one of R, G, B, W = 0, 1 the
//! f64's low and high words). Attributes: `foton.sppm.passes` (the number done),
//! `foton.sppm.cell` (the radius by which the next pass's photons are put into their lookup
//! structure: the order in which a pixel adds up its photons depends on it), `foton.seed` and
//! `foton.settings` (a render resumes only with the same seed and settings).

use super::sppm::PixelStats;
use crate::image::Image;
use crate::state_exr::StateExr;
use anyhow::{Context, Result, bail};
use std::path::Path;

/// What an `sppm` render holds after some passes.
#[derive(Clone, Debug, PartialEq)]
pub struct SppmState {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Passes done.
    pub passes: u32,
    /// The cell radius of the next pass's photon lookup structure: the median radius of the
    /// pixels before the last pass (so that it could be built beside that pass's gathering).
    pub cell: f32,
    /// The seed of the render's random numbers.
    pub seed: u64,
    /// The integrator's settings, as text.
    pub settings: String,
    /// Each pixel's statistics, in row order.
    pub stats: Vec<PixelStats>,
}

const CHANNELS: [&str; 3] = ["R", "G", "B"];

impl SppmState {
    /// Writes `image` and the state into an EXR (module docs).
    pub fn write_exr(&self, image: &Image, path: &Path) -> Result<()> {
        let f32s = vec![
            ("foton.sppm.N".to_string(), self.stats.iter().map(|s| s.n).collect()),
            ("foton.sppm.r2".to_string(), self.stats.iter().map(|s| s.r2).collect()),
        ];
        let mut u32s = Vec::new();
        for (what, get) in [("tau", (|s: &PixelStats| s.tau) as fn(&PixelStats) -> [f64; 3]), ("direct", |s| s.direct)]
        {
            for (c, name) in CHANNELS.iter().enumerate() {
                for word in 0..2 {
                    let words = self.stats.iter().map(|s| (get(s)[c].to_bits() >> (32 * word)) as u32).collect();
                    u32s.push((format!("foton.sppm.{what}.{name}.{word}"), words));
                }
            }
        }
        let attributes = vec![
            ("foton.sppm.passes".to_string(), self.passes.to_string()),
            ("foton.sppm.cell".to_string(), self.cell.to_string()),
            ("foton.seed".to_string(), self.seed.to_string()),
            ("foton.settings".to_string(), self.settings.clone()),
        ];
        StateExr { width: self.width, height: self.height, attributes, f32s, u32s }.write(image, path)
    }

    /// Reads the state from an EXR that [`SppmState::write_exr`] wrote (one without
    /// `foton.sppm.cell` takes the median radius of its statistics).
    pub fn read_exr(path: &Path) -> Result<SppmState> {
        let file = StateExr::read(path)?;
        let not_state = || format!("{} holds no state of foton's sppm (no foton.sppm.passes in it)", path.display());
        let attr = |key: &str| file.attribute(key).map(str::to_string).with_context(not_state);
        let passes = attr("foton.sppm.passes")?.parse().with_context(not_state)?;
        let pixels = file.width as usize * file.height as usize;
        let mut stats = vec![PixelStats { n: 0.0, r2: 0.0, tau: [0.0; 3], direct: [0.0; 3] }; pixels];
        for (s, (&n, &r2)) in stats
            .iter_mut()
            .zip(file.f32_channel("foton.sppm.N", path)?.iter().zip(file.f32_channel("foton.sppm.r2", path)?))
        {
            (s.n, s.r2) = (n, r2);
        }
        for what in ["tau", "direct"] {
            for (c, name) in CHANNELS.iter().enumerate() {
                let lo = file.u32_channel(&format!("foton.sppm.{what}.{name}.0"), path)?;
                let hi = file.u32_channel(&format!("foton.sppm.{what}.{name}.1"), path)?;
                for (s, (&lo, &hi)) in stats.iter_mut().zip(lo.iter().zip(hi)) {
                    let v = f64::from_bits(u64::from(lo) | u64::from(hi) << 32);
                    match what {
                        "tau" => s.tau[c] = v,
                        _ => s.direct[c] = v,
                    }
                }
            }
        }
        let cell = match file.attribute("foton.sppm.cell") {
            Some(text) => match text.parse::<f32>() {
                Ok(r) if r > 0.0 && r.is_finite() => r,
                _ => bail!("{}: foton.sppm.cell is '{text}', not a positive radius", path.display()),
            },
            None => super::sppm::median_radius(&stats),
        };
        Ok(SppmState {
            width: file.width,
            height: file.height,
            passes,
            cell,
            seed: attr("foton.seed")?.parse().with_context(not_state)?,
            settings: attr("foton.settings")?,
            stats,
        })
    }
}
