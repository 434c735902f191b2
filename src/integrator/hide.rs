//! `hide_emitters`: what the camera sees where an area light is hidden from it. Mitsuba's two
//! versions differ, and foton follows the version of the scene file:
//!
//! - **Mitsuba 3** (`skip_area_emitters`): the camera ray passes through every emitting shape
//!   to the first surface that does not emit, so a light in front of a wall shows the wall.
//! - **Mitsuba 0.x** (`hideEmitters`): the emitting surface stays where it is and reflects
//!   light by its BSDF; only its own emission is left out.
//!
//! Either way an environment the camera sees directly is black, and an emitter seen after a
//! bounce (in a mirror, through glass) is shown.

use crate::geometry::{Hit, Ray};
use crate::props::{Props, SceneResult};
use crate::scene::Scene;

/// What `hide_emitters` does to an emitter the camera sees directly.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum HideEmitters {
    /// Shown (the default).
    #[default]
    No,
    /// Mitsuba 0.x: the surface without its emission.
    Emission,
    /// Mitsuba 3: the surface is passed through.
    Shape,
}

/// Emitting surfaces a camera ray passes through at most: a guard against a ray that makes no
/// progress in degenerate geometry (it then stops at the last one, which shows as `Emission`).
const MAX_SKIPPED: u32 = 1024;

impl HideEmitters {
    /// Reads the boolean `name` (`hide_emitters`), with its meaning from the file's version.
    pub fn from_props(props: &Props, name: &str) -> SceneResult<HideEmitters> {
        Ok(match props.get_bool(name, false)? {
            false => HideEmitters::No,
            true if props.is_v0() => HideEmitters::Emission,
            true => HideEmitters::Shape,
        })
    }

    /// True when the emission (and the environment) seen directly is left out.
    #[must_use]
    pub fn hides(self) -> bool {
        self != HideEmitters::No
    }

    /// The first hit of the camera ray `ray` whose hit is `hit`, past every emitting shape
    /// where they are passed through; returns the ray that reaches it.
    #[must_use]
    pub fn camera_hit(self, scene: &Scene, ray: Ray, hit: Option<Hit>) -> (Ray, Option<Hit>) {
        let (mut ray, mut hit) = (ray, hit);
        if self != HideEmitters::Shape {
            return (ray, hit);
        }
        for _ in 0..MAX_SKIPPED {
            let Some(h) = hit.filter(|h| scene.shapes[h.shape as usize].light.is_some()) else { break };
            let si = scene.accel.interaction(&scene.shapes, &ray, &h);
            ray = si.spawn_ray(ray.d);
            hit = scene.accel.intersect(&scene.shapes, &ray);
        }
        (ray, hit)
    }
}
