//! Integrators: the one open set in foton, chosen by name from the scene file or `--integrator`.
//! Each is built from the `<integrator>`'s [`Props`] and rejects properties it does not know.

mod hide;
mod independent;
mod lanes;
mod montecarlo;
mod path;
mod photonmapper;
mod pmpasses;
mod ptracer;
mod render;
mod sppm;
mod sppm_state;
pub mod transport;
mod vcm;

pub use hide::HideEmitters;
pub use montecarlo::MonteCarlo;
pub use path::PathIntegrator;
pub use photonmapper::{COMPONENTS, Maps, PhotonMapper, Renderer};
pub use pmpasses::PmPasses;
pub use ptracer::ParticleTracer;
pub use render::{
    PassHook, RenderOptions, RenderResult, Resume, SampleIntegrator, Snapshot, pass_message, render_samples,
};
pub use sppm::{PhotonLookup, PixelStats, Sppm};
pub use sppm_state::SppmState;
pub use vcm::{Mode, Vcm};

use crate::props::{Props, SceneError, SceneResult};
use crate::scene::Scene;

/// A light-transport algorithm that turns a scene into an image.
pub trait Integrator: Send + Sync {
    /// Renders `scene`.
    fn render(&self, scene: &Scene, opts: &RenderOptions) -> RenderResult;
}

/// The names the registry knows.
pub const NAMES: [&str; 7] = ["bdpt", "path", "photonmapper", "pmpasses", "ptracer", "sppm", "vcm"];

/// The integrators whose passes are independent, held as exact sums (`crate::passes`): they
/// render `--passes A..B`, resume, merge and stop at a target error.
pub const INDEPENDENT_PASSES: [&str; 3] = ["bdpt", "pmpasses", "vcm"];

/// Builds the integrator that `props` names (its `plugin`), checking every property.
pub fn create(props: &Props) -> SceneResult<Box<dyn Integrator>> {
    let integrator: Box<dyn Integrator> = match props.plugin.as_str() {
        "bdpt" => Box::new(Vcm::bdpt_from_props(props)?),
        "path" => Box::new(PathIntegrator::from_props(props)?),
        "photonmapper" => Box::new(PhotonMapper::from_props(props)?),
        "pmpasses" => Box::new(PmPasses::from_props(props)?),
        "ptracer" => Box::new(ParticleTracer::from_props(props)?),
        "sppm" => Box::new(Sppm::from_props(props)?),
        "vcm" => Box::new(Vcm::from_props(props)?),
        other => {
            return Err(SceneError::new(
                &props.loc,
                format!(
                    "unknown integrator '{other}' (foton has: {}; `--integrator NAME` renders the scene with one of them)",
                    NAMES.join(", ")
                ),
            ));
        }
    };
    props.finish()?;
    Ok(integrator)
}
