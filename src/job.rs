//! A render job: the integrator (the scene's, or one named with its defaults), parameters set
//! over its properties, how many samples or which passes, the seed, a state to resume from, a
//! time limit and a target error, all checked before anything renders, and the files a
//! render writes. The command line and the Python module build and write their renders
//! here, so that one request gives the same image and files from either.

use crate::film::FilmSettings;
use crate::image::Image;
use crate::integrator::{self, Integrator, RenderOptions, RenderResult, Resume};
use crate::passes::PassSums;
use crate::props::{Props, Value};
use crate::scene::Scene;
use anyhow::{Result, anyhow, bail};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// What to render, as a user asks for it; `None` takes the scene's own setting.
#[derive(Clone, Debug, Default)]
pub struct Request {
    /// An integrator to use, with its default settings, instead of the scene's.
    pub integrator: Option<String>,
    /// Integrator parameters (name, value), set over its properties in this order.
    pub params: Vec<(String, Value)>,
    /// Samples per pixel, or passes (default: the scene's sampler).
    pub spp: Option<u32>,
    /// Passes A to B (from 1, both included) of an integrator whose passes are independent,
    /// instead of `spp` passes from the first.
    pub passes: Option<(u32, u32)>,
    /// Seed of the random numbers (default: the scene's sampler seed).
    pub seed: Option<u64>,
    /// The EXR of an earlier render to go on from.
    pub resume: Option<PathBuf>,
    /// Stop once the noise estimated from the spread of the passes is at most this RMSE.
    pub target_error: Option<f64>,
    /// Stop after this many seconds, keeping the finished passes.
    pub time_limit: Option<f64>,
}

/// A checked [`Request`], ready to render.
pub struct Job {
    /// The integrator's name.
    pub plugin: String,
    /// The integrator, built from its checked properties.
    pub integrator: Box<dyn Integrator>,
    /// The options it renders with; setting `opts.cancel` stops it after the current pass.
    pub opts: RenderOptions,
}

impl Job {
    /// Checks `request` against `scene` and its integrator's properties `scene_integrator`
    /// (as loaded), and builds the integrator. A time limit starts counting now.
    pub fn new(scene: &Scene, scene_integrator: Props, request: &Request) -> Result<Job> {
        let mut props = match &request.integrator {
            Some(name) => {
                if !integrator::NAMES.contains(&name.as_str()) {
                    bail!("unknown integrator '{name}' (foton has: {})", integrator::NAMES.join(", "));
                }
                // No properties: the integrator's defaults.
                scene_integrator.empty_like(name)
            }
            None => scene_integrator,
        };
        for (name, value) in &request.params {
            if name.is_empty() {
                bail!("an integrator parameter needs a name");
            }
            let loc = props.loc.clone();
            props.set(name, value.clone(), loc);
        }
        let integrator = integrator::create(&props)?;
        let plugin = props.plugin.clone();
        let independent = integrator::INDEPENDENT_PASSES.contains(&plugin.as_str());
        let (first_pass, spp) = match request.passes {
            Some((a, b)) => {
                if !independent {
                    bail!(
                        "passes A..B need an integrator whose passes are independent ({}; not '{plugin}')",
                        integrator::INDEPENDENT_PASSES.join(", ")
                    );
                }
                if request.spp.is_some() {
                    bail!("passes A..B and spp both say how many passes to render; give one");
                }
                if !(a >= 1 && a <= b) {
                    bail!("passes A..B need 1 ≤ A ≤ B (passes counted from 1, both included), not {a}..{b}");
                }
                (a - 1, b - a + 1)
            }
            None => (0, request.spp.unwrap_or(scene.spp)),
        };
        if spp == 0 {
            bail!("spp must be at least 1");
        }
        let resume = match &request.resume {
            Some(path) => {
                if request.passes.is_some() {
                    bail!("resuming goes on after the passes its file holds; it takes no passes A..B");
                }
                match plugin.as_str() {
                    _ if independent => Some(Resume::Passes(PassSums::read_exr(path)?)),
                    "sppm" => Some(Resume::Sppm(integrator::SppmState::read_exr(path)?)),
                    other => bail!(
                        "resuming needs sppm or an integrator whose passes are independent ({}; not '{other}')",
                        integrator::INDEPENDENT_PASSES.join(", ")
                    ),
                }
            }
            None => None,
        };
        if let Some(e) = request.target_error
            && !(independent && e > 0.0 && e.is_finite())
        {
            bail!(
                "a target error needs an integrator whose passes are independent ({}) and a positive RMSE (not {e})",
                integrator::INDEPENDENT_PASSES.join(", ")
            );
        }
        let cancel = Arc::new(AtomicBool::new(false));
        let mut deadline = None;
        if let Some(t) = request.time_limit {
            if !(t > 0.0 && t < 1e9) {
                bail!("the time limit must be a positive number of seconds, not {t}");
            }
            let cancel = cancel.clone();
            deadline = Some(Instant::now() + Duration::from_secs_f64(t));
            std::thread::spawn(move || {
                std::thread::sleep(Duration::from_secs_f64(t));
                cancel.store(true, Ordering::SeqCst);
            });
        }
        let opts = RenderOptions {
            spp,
            seed: request.seed.unwrap_or(scene.seed),
            progress: false,
            cancel,
            components: false,
            first_pass,
            resume,
            on_pass: None,
            target_error: request.target_error,
            deadline,
        };
        // A state of other settings is refused before anything renders.
        if let Some(path) = &request.resume {
            let resumed = |e: String| anyhow!("resuming {}: {e}", path.display());
            match plugin.as_str() {
                "pmpasses" => drop(integrator::PmPasses::from_props(&props)?.start(scene, &opts).map_err(resumed)?),
                "sppm" => drop(integrator::Sppm::from_props(&props)?.start(scene, &opts).map_err(resumed)?),
                "bdpt" | "vcm" => {
                    drop(integrator::Vcm::from_named_props(&props)?.start(scene, &opts).map_err(resumed)?);
                }
                _ => {}
            }
        }
        Ok(Job { plugin, integrator, opts })
    }

    /// Renders `scene` on `threads` threads (default: all cores).
    pub fn render(&self, scene: &Scene, threads: Option<usize>) -> Result<RenderResult> {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads.unwrap_or(0)).build()?;
        Ok(pool.install(|| self.integrator.render(scene, &self.opts)))
    }
}

/// Whether `path` names an EXR file.
#[must_use]
pub fn is_exr(path: &Path) -> bool {
    path.extension().and_then(|e| e.to_str()).is_some_and(|e| e.eq_ignore_ascii_case("exr"))
}

/// Writes `image` to `path` in the type its extension names; 8-bit outputs go through an
/// `ldrfilm`'s tone mapping, where the scene has one.
pub fn write_image(film: &FilmSettings, image: &Image, path: &Path) -> Result<()> {
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    match film.ldr {
        Some(t) if ["png", "jpg", "jpeg"].contains(&ext.as_str()) => image.write_ldr(path, t),
        _ => image.write(path, film.component_format),
    }
}

/// Writes a render's image to `path`; an EXR also holds the state that merging and resuming
/// read, where the integrator has one (independent passes' sums, `sppm`'s statistics).
pub fn write_result(film: &FilmSettings, result: &RenderResult, path: &Path) -> Result<()> {
    match (&result.passes, &result.sppm) {
        (Some(sums), _) if is_exr(path) => sums.write_exr(path),
        (_, Some(state)) if is_exr(path) => state.write_exr(&result.image, path),
        _ => write_image(film, &result.image, path),
    }
}

/// An integrator parameter's value read from its text: boolean, integer, float or string.
#[must_use]
pub fn parse_value(text: &str) -> Value {
    match text {
        "true" => Value::Boolean(true),
        "false" => Value::Boolean(false),
        _ => text
            .parse::<i64>()
            .map(Value::Integer)
            .or_else(|_| text.parse::<f64>().map(Value::Float))
            .unwrap_or_else(|_| Value::String(text.to_string())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene() -> (Scene, Props) {
        let text = r#"<scene version="3.0.0">
            <sensor type="perspective"><float name="fov" value="45"/><film type="hdrfilm"><integer name="width" value="4"/><integer name="height" value="4"/></film></sensor>
            <shape type="sphere"><emitter type="area"><rgb name="radiance" value="1"/></emitter></shape>
        </scene>"#;
        let loaded = crate::mitsuba::load_str(text, "job.xml", &Default::default()).unwrap();
        (loaded.scene, loaded.integrator)
    }

    #[test]
    fn requests_that_cannot_render_are_refused_with_what_is_wrong() {
        let (scene, props) = scene();
        let ask = |r: Request| Job::new(&scene, props.clone(), &r).err().map(|e| format!("{e:#}")).unwrap_or_default();
        let named = |n: &str| Some(n.to_string());
        for (request, says) in [
            (Request { integrator: named("pathx"), ..Request::default() }, "unknown integrator 'pathx'"),
            (Request { passes: Some((1, 2)), ..Request::default() }, "not 'path'"),
            (Request { integrator: named("vcm"), passes: Some((0, 2)), ..Request::default() }, "1 ≤ A ≤ B"),
            (Request { integrator: named("vcm"), passes: Some((3, 2)), ..Request::default() }, "1 ≤ A ≤ B"),
            (
                Request { integrator: named("vcm"), passes: Some((1, 2)), spp: Some(2), ..Request::default() },
                "give one",
            ),
            (Request { spp: Some(0), ..Request::default() }, "at least 1"),
            (Request { target_error: Some(0.1), ..Request::default() }, "target error"),
            (Request { time_limit: Some(-1.0), ..Request::default() }, "time limit"),
            (Request { params: vec![("max_dpth".into(), Value::Integer(3))], ..Request::default() }, "max_dpth"),
        ] {
            let text = ask(request.clone());
            assert!(text.contains(says), "{request:?}: '{text}'");
        }
        let job =
            Job::new(&scene, props.clone(), &Request { spp: Some(3), seed: Some(9), ..Request::default() }).unwrap();
        assert_eq!((job.plugin.as_str(), job.opts.spp, job.opts.seed), ("path", 3, 9));
    }

    #[test]
    fn parameter_text_is_read_as_its_type() {
        assert_eq!(parse_value("true"), Value::Boolean(true));
        assert_eq!(parse_value("12"), Value::Integer(12));
        assert_eq!(parse_value("0.5"), Value::Float(0.5));
        assert_eq!(parse_value("grid"), Value::String("grid".into()));
    }
}
