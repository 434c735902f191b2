//! Renders made of independent passes held as exact sums ([`crate::passes`]): `pmpasses`,
//! `bdpt` and `vcm`. Pass j (from 1) depends only on (seed, j), so a render can start after
//! any pass (`--passes A..B`), go on from a stopped render's sums (`--resume`), or be split
//! over machines and merged (`foton merge`). Here is what they share: where a render starts,
//! and the loop over its passes with the progress bar, the snapshots and the target error.

use super::{PassHook, RenderOptions, RenderResult, Resume, Snapshot, pass_message};
use crate::passes::PassSums;
use std::sync::atomic::Ordering;
use std::time::Instant;

/// The sums to start from and the first pass to render (from 1): `opts.resume`'s, going on
/// after its last pass, or none before `opts.first_pass`. `Err` where the passes to resume
/// were rendered with other settings than `fresh`'s.
pub fn start(fresh: PassSums, opts: &RenderOptions) -> Result<(PassSums, u32), String> {
    let prev = match &opts.resume {
        None => return Ok((fresh, opts.first_pass + 1)),
        Some(Resume::Passes(prev)) => prev,
        Some(Resume::Sppm(_)) => return Err("the file holds an sppm render, not independent passes".to_string()),
    };
    if (prev.width, prev.height, prev.seed, &prev.settings) != (fresh.width, fresh.height, fresh.seed, &fresh.settings)
    {
        return Err(format!(
            "the passes to resume were rendered with seed {} and\n  {}\nnot seed {} and\n  {}",
            prev.seed, prev.settings, fresh.seed, fresh.settings
        ));
    }
    let last = prev.passes.last().map_or(0, |p| p.1);
    Ok((prev.clone(), last + 1))
}

/// What a run of passes left.
pub struct Run {
    /// The sums of every pass held, those resumed included.
    pub sums: PassSums,
    /// The first pass this run rendered (from 1).
    pub first: u32,
    /// Passes this run rendered.
    pub done: u32,
    /// Pixel values dropped as not finite.
    pub invalid: u64,
    /// Whether the run stopped at `opts.target_error`.
    pub reached: bool,
}

impl Run {
    /// The render's result: the sums' image, with `head` and, where the run stopped at the
    /// target error, a line saying so as its log.
    pub fn into_result(self, opts: &RenderOptions, head: String) -> RenderResult {
        let mut log = vec![head];
        if self.reached {
            log.push(format!("reached the target error {:e}", opts.target_error.unwrap_or(0.0)));
        }
        RenderResult {
            image: self.sums.image(),
            spp_done: self.done,
            invalid_samples: self.invalid,
            log,
            components: Vec::new(),
            passes: Some(self.sums),
            sppm: None,
        }
    }
}

/// The passes' global radius r_j = r_1 · j^((α−1)/2) for pass `j` (from 1): one schedule for
/// every pixel, so that a pass depends only on its number (Knaus & Zwicker 2011, eq. 20).
#[must_use]
pub fn radius(r1: f32, alpha: f32, j: u32) -> f32 {
    r1 * (j as f32).powf((alpha - 1.0) / 2.0)
}

/// The passes `sums` holds as text ("none", or ranges such as `1..16,33..48`).
pub fn held_text(sums: &PassSums) -> String {
    if sums.passes.is_empty() { "none".to_string() } else { sums.passes_text() }
}

/// The noise RMSE of `sums` as text ("–" before two passes).
pub fn noise_text(sums: &PassSums) -> String {
    sums.noise().map_or("–".to_string(), |n| format!("{n:.3e}"))
}

/// Renders passes `first`, `first + 1`, … into `sums` until there are `opts.spp` of them (held
/// in all when resuming, else rendered now), `max_passes` is reached, or the render is
/// cancelled or reaches its target error. `pass(j, ahead, sums)` adds pass j and returns the
/// pixel values it dropped, or `None` when cancelled (with `sums` unchanged); `ahead` says
/// that pass j + 1 is to follow (unless the render stops first), so that its work may start
/// beside pass j's. `message(j, done, sums)` is the progress bar's text after it.
pub fn run(
    opts: &RenderOptions,
    (sums, first): (PassSums, u32),
    max_passes: u32,
    mut pass: impl FnMut(u32, bool, &mut PassSums) -> Option<u64>,
    message: impl Fn(u32, u32, &PassSums) -> String,
) -> Run {
    let t0 = Instant::now();
    let held = u32::try_from(sums.count()).unwrap_or(u32::MAX);
    let wanted = if opts.resume.is_some() { opts.spp.saturating_sub(held) } else { opts.spp };
    let passes = wanted.min(max_passes.saturating_sub(first - 1));
    let bar = super::render::progress_bar(opts.progress, u64::from(passes));
    let mut run = Run { sums, first, done: 0, invalid: 0, reached: false };
    while run.done < passes && !opts.cancel.load(Ordering::Relaxed) {
        let j = first + run.done;
        let Some(bad) = pass(j, run.done + 1 < passes, &mut run.sums) else { break };
        run.invalid += bad;
        run.done += 1;
        let sums = &run.sums;
        let exr = |path: &std::path::Path| sums.write_exr(path);
        PassHook::call(
            opts.on_pass.as_ref(),
            &Snapshot { passes: sums.count() as u32, image: &|| sums.image(), exr: Some(&exr) },
        );
        if let Some(b) = &bar {
            b.set_message(pass_message(opts, t0, (j, run.done, passes), &message(j, run.done, sums)));
            b.inc(1);
        }
        if let Some(target) = opts.target_error
            && sums.noise().is_some_and(|n| n <= target)
        {
            run.reached = true;
            break;
        }
    }
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    run
}
