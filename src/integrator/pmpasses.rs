//! `pmpasses`: progressive photon mapping as independent passes (Knaus & Zwicker 2011). Pass j
//! (from 1) is a whole photon-mapping image: each pixel's camera sample j finds its visible
//! point and direct light as in `sppm`, and the photons of pass j within the global radius
//!
//!   r_j = r_1 · j^((α − 1)/2)
//!
//! give the rest, L_j = direct + Φ / (π r_j² · photon_count). The image is the mean of the
//! passes' images. Each pass depends only on (seed, j), so passes can be rendered anywhere,
//! in any groups, and merged: `foton render --passes A..B` renders passes A to B, and
//! `foton merge` adds parts exactly (`crate::passes`: bitwise one run of all their passes).
//! The variance of the mean falls as P^(−α) and the bias with r_P², as in `sppm`.
//!
//! It takes `sppm`'s parameters (`photon_count`, `initial_radius`, `alpha`, `granularity`,
//! `max_depth`, `rr_depth`, `hide_emitters`, `max_passes`, `lookup`). r_1 is `initial_radius`,
//! or one pixel footprint (`sppm::median_footprint`), which depends on the scene alone. With
//! the `stratified` pixel sampler a pass's film position is drawn as if it were the only
//! sample (strata need the total number of passes, which a part does not know).

use super::independent;
use super::sppm::{PassPhotons, PhotonPasses, Sppm};
use super::{Integrator, RenderOptions, RenderResult};
use crate::math::PI;
use crate::passes::PassSums;
use crate::props::{Props, SceneResult};
use crate::scene::Scene;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

/// The settings: those of `sppm`.
#[derive(Clone, Copy, Debug)]
pub struct PmPasses {
    /// Photons per pass, radius, α, and the rest.
    pub sppm: Sppm,
}

impl PmPasses {
    /// Reads `sppm`'s parameters.
    pub fn from_props(props: &Props) -> SceneResult<PmPasses> {
        Ok(PmPasses { sppm: Sppm::from_props(props)? })
    }

    /// r_j for pass `j` (from 1) and r_1 = `r1`.
    #[must_use]
    pub fn radius(&self, r1: f32, j: u32) -> f32 {
        independent::radius(r1, self.sppm.alpha, j)
    }

    /// The settings as the text that parts must share to merge.
    fn settings(&self, scene: &Scene, r1: f32) -> String {
        let s = &self.sppm;
        format!(
            "pmpasses photon_count={} radius={r1:e} alpha={} max_depth={} rr_depth={} hide_emitters={:?} lookup={:?} film={}x{} sampler={} filter={:?}",
            s.photon_count,
            s.alpha,
            s.mc.max_depth,
            s.mc.rr_depth,
            s.mc.hide_emitters,
            s.lookup,
            scene.film.width,
            scene.film.height,
            scene.pixel_sampler.name(),
            scene.film.filter,
        )
    }

    /// Adds pass `j` (from 1) to `sums`, with `photons` and `rows` (each pixel's sums) as the
    /// pass's memory, and where `ahead`, readies pass j + 1's photons beside the gathering;
    /// `None` when cancelled (with `sums` unchanged). Returns the number of pixel values
    /// dropped as not finite.
    fn pass(
        &self,
        scene: &Scene,
        opts: &RenderOptions,
        (j, r1, ahead): (u32, f32, bool),
        (photons, rows): (&mut PhotonPasses, &mut Vec<[i128; 6]>),
        sums: &mut PassSums,
    ) -> Option<u64> {
        let r = self.radius(r1, j);
        if !photons.ready(&self.sppm, scene, opts, j - 1, r) {
            return None;
        }
        let ahead = ahead.then_some(|| self.radius(r1, j + 1));
        let (added, _) = photons.gather_beside((&self.sppm, scene, opts), j - 1, ahead, |photons| {
            self.gather(scene, opts, (j, r), photons, rows, sums)
        });
        added
    }

    /// Gathers pass `j`'s `photons` within its radius `r` at every pixel's visible point into
    /// `rows` (each pixel's sums), then adds them to `sums`; `None` when cancelled (with `sums`
    /// unchanged).
    fn gather(
        &self,
        scene: &Scene,
        opts: &RenderOptions,
        (j, r): (u32, f32),
        photons: &PassPhotons,
        rows: &mut Vec<[i128; 6]>,
        sums: &mut PassSums,
    ) -> Option<u64> {
        let w = scene.film.width as usize;
        let norm = 1.0 / (PI * r * r * self.sppm.photon_count as f32);
        let bad = AtomicU64::new(0);
        rows.resize(sums.sums.len(), [0; 6]);
        // A row per work item: the thread that readies the next pass's photons takes rows
        // left when it is done.
        let done = rows.par_chunks_mut(w).enumerate().with_max_len(1).all(|(y, row)| {
            if opts.cancel.load(Ordering::Relaxed) {
                return false;
            }
            row.fill([0; 6]);
            for (x, s) in row.iter_mut().enumerate() {
                let g = self.sppm.gather(scene, photons, opts, (x as u32, y as u32), (j - 1, 1), r * r);
                // L_j = direct + Φ / (π r_j² N_p).
                if !PassSums::add(s, g.direct + g.phi * norm) {
                    bad.fetch_add(1, Ordering::Relaxed);
                }
            }
            true
        });
        if !done {
            return None;
        }
        sums.sums.par_iter_mut().zip(rows.par_iter()).for_each(|(sum, add)| PassSums::add_sums(sum, add));
        sums.record(j, j);
        Some(bad.into_inner())
    }
}

impl PmPasses {
    /// The sums to start from and the first pass to render ([`independent::start`]).
    pub fn start(&self, scene: &Scene, opts: &RenderOptions) -> Result<(PassSums, u32), String> {
        let r1 = self.sppm.first_radius(scene);
        independent::start(
            PassSums::new(scene.film.width, scene.film.height, opts.seed, self.settings(scene, r1)),
            opts,
        )
    }
}

impl Integrator for PmPasses {
    fn render(&self, scene: &Scene, opts: &RenderOptions) -> RenderResult {
        let t0 = Instant::now();
        let r1 = self.sppm.first_radius(scene);
        let start = match self.start(scene, opts) {
            Ok(s) => s,
            Err(e) => return RenderResult::refused(scene.film.width, scene.film.height, &e),
        };
        let (mut photons, mut rows) = (PhotonPasses::new(self.sppm.lookup), Vec::new());
        let photon_count = self.sppm.photon_count as f64;
        let run = independent::run(
            opts,
            start,
            self.sppm.max_passes,
            |j, ahead, sums| self.pass(scene, opts, (j, r1, ahead), (&mut photons, &mut rows), sums),
            |j, done, sums| {
                format!(
                    "{:.2} M photons/s, radius {:.4}, noise RMSE {}",
                    f64::from(done) * photon_count / t0.elapsed().as_secs_f64() * 1e-6,
                    self.radius(r1, j),
                    independent::noise_text(sums),
                )
            },
        );
        let (sums, done) = (&run.sums, run.done);
        let last = self.radius(r1, (run.first + done).saturating_sub(1).max(1));
        let head = format!(
            "pmpasses: passes {} of {} photons ({done} now, in {:.2} s); radius {r1:.4} → {last:.4}; noise RMSE {}",
            independent::held_text(sums),
            self.sppm.photon_count,
            t0.elapsed().as_secs_f64(),
            independent::noise_text(sums),
        );
        run.into_result(opts, head)
    }
}
