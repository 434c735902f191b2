//! `foton._foton`: the native part of the Python package. It loads scenes, renders them
//! through [`foton::job::Job`] (the command line's own path, so that the same scene, seed and
//! count give bitwise the CLI's image), compares, reads, writes and merges images. Images
//! cross as little-endian float32 bytes of shape (height, width, 3); `foton/__init__.py` makes
//! them NumPy arrays.

use foton::image::{ComponentFormat, Image};
use foton::job::{Job, Request, parse_value, write_result};
use foton::math::Rgb;
use foton::mitsuba;
use foton::passes::PassSums;
use foton::props::{Props, SceneError as LoadError};
use foton::scene::Scene;
use pyo3::create_exception;
use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::time::Duration;

create_exception!(
    _foton,
    SceneError,
    PyValueError,
    "A scene or render request foton cannot take; `file`, `line` and `column` say where (None when not in a file)."
);

/// A Python error for a failed load or request: [`SceneError`] with where it is, or with the
/// location `None` for errors that are not in a file.
fn error(py: Python<'_>, e: &anyhow::Error) -> PyErr {
    let err = SceneError::new_err(format!("{e:#}"));
    let loc = e.downcast_ref::<LoadError>().map(|s| &s.loc);
    let value = err.value(py);
    let fields = (|| -> PyResult<()> {
        value.setattr("file", loc.map(|l| l.file.display().to_string()))?;
        value.setattr("line", loc.map(|l| l.line))?;
        value.setattr("column", loc.map(|l| l.col))
    })();
    fields.err().unwrap_or(err)
}

/// An image as float32 bytes, row-major (height, width, 3).
fn image_bytes<'py>(py: Python<'py>, image: &Image) -> Bound<'py, PyBytes> {
    let mut bytes = Vec::with_capacity(image.data.len() * 12);
    for p in &image.data {
        for c in p.to_array() {
            bytes.extend_from_slice(&c.to_le_bytes());
        }
    }
    PyBytes::new(py, &bytes)
}

/// An image from float32 bytes of (height, width, 3).
fn image_from(data: &[u8], width: u32, height: u32) -> PyResult<Image> {
    if data.len() != width as usize * height as usize * 12 {
        return Err(PyValueError::new_err(format!(
            "{} bytes are not a {width}×{height} RGB float32 image",
            data.len()
        )));
    }
    let f = |i: usize| f32::from_le_bytes([data[i], data[i + 1], data[i + 2], data[i + 3]]);
    let pixels = data.len() / 12;
    let data = (0..pixels).map(|p| Rgb::new(f(12 * p), f(12 * p + 4), f(12 * p + 8))).collect();
    Ok(Image { width, height, data })
}

/// A loaded scene.
#[pyclass(frozen, module = "foton._foton")]
struct Scene_ {
    scene: Scene,
    /// The file's integrator, as loaded (each render checks it anew).
    integrator: Mutex<Props>,
    info: String,
}

/// A request for `integrator` (the scene's when `None`) with `params` as (name, text) pairs,
/// read as `-p name=text` is.
fn request(integrator: Option<String>, params: Vec<(String, String)>) -> Request {
    Request {
        integrator,
        params: params.into_iter().map(|(k, v)| (k, parse_value(&v))).collect(),
        ..Request::default()
    }
}

impl Scene_ {
    /// The checked job of `request` on this scene.
    fn job(&self, py: Python<'_>, request: &Request) -> PyResult<Job> {
        let props = self.integrator.lock().map_err(|_| PyRuntimeError::new_err("scene lock poisoned"))?.clone();
        Job::new(&self.scene, props, request).map_err(|e| error(py, &e))
    }
}

/// What a render gives back: the image (bytes, width, height), the passes done, the samples
/// dropped as not finite, and whether a KeyboardInterrupt stopped it.
type Rendered<'py> = (Bound<'py, PyBytes>, u32, u32, u32, u64, bool);

#[pymethods]
impl Scene_ {
    /// Width and height of the film.
    #[getter]
    fn size(&self) -> (u32, u32) {
        (self.scene.film.width, self.scene.film.height)
    }

    /// The name of the scene's own integrator.
    #[getter]
    fn integrator(&self) -> PyResult<String> {
        Ok(self.integrator.lock().map_err(|_| PyRuntimeError::new_err("scene lock poisoned"))?.plugin.clone())
    }

    /// What `foton info` prints of the scene.
    fn info(&self) -> String {
        self.info.clone()
    }

    /// Checks a request for passes `passes` as `render` would, without rendering; returns
    /// the integrator's name.
    #[pyo3(signature = (integrator, passes, params))]
    fn check(
        &self,
        py: Python<'_>,
        integrator: Option<String>,
        passes: (u32, u32),
        params: Vec<(String, String)>,
    ) -> PyResult<String> {
        Ok(self.job(py, &Request { passes: Some(passes), ..request(integrator, params) })?.plugin)
    }

    /// Renders; see `foton.Scene.render`. `params` are (name, text) pairs read as `-p
    /// name=text` is; `state` is a path to write the render to as the CLI writes its output
    /// (an EXR holds the passes' sums or `sppm`'s statistics).
    #[pyo3(signature = (integrator, spp, passes, seed, time_limit, target_error, threads, params, progress, state))]
    #[allow(clippy::too_many_arguments)]
    fn render<'py>(
        &self,
        py: Python<'py>,
        integrator: Option<String>,
        spp: Option<u32>,
        passes: Option<(u32, u32)>,
        seed: Option<u64>,
        time_limit: Option<f64>,
        target_error: Option<f64>,
        threads: Option<usize>,
        params: Vec<(String, String)>,
        progress: Option<Py<PyAny>>,
        state: Option<PathBuf>,
    ) -> PyResult<Rendered<'py>> {
        let request = Request { spp, passes, seed, target_error, time_limit, ..request(integrator, params) };
        let mut job = self.job(py, &request)?;
        let done = std::sync::Arc::new(AtomicU32::new(0));
        {
            let done = done.clone();
            job.opts.on_pass =
                Some(foton::integrator::PassHook(std::sync::Arc::new(move |s: &foton::integrator::Snapshot<'_>| {
                    done.store(s.passes, Ordering::Relaxed);
                })));
        }
        let total = job.opts.spp;
        let finished = AtomicBool::new(false);
        let (mut interrupted, mut failed) = (false, None);
        let result = std::thread::scope(|s| {
            let worker = s.spawn(|| {
                let r = job.render(&self.scene, threads);
                finished.store(true, Ordering::Release);
                r
            });
            // The caller's thread waits without the GIL, waking to see Ctrl-C and report progress.
            let mut shown = u32::MAX;
            loop {
                py.detach(|| {
                    for _ in 0..20 {
                        if finished.load(Ordering::Acquire) {
                            break;
                        }
                        std::thread::sleep(Duration::from_millis(5));
                    }
                });
                if !interrupted && py.check_signals().is_err() {
                    interrupted = true;
                    job.opts.cancel.store(true, Ordering::SeqCst);
                }
                let d = done.load(Ordering::Relaxed);
                if let Some(callback) = progress.as_ref().filter(|_| d != shown && failed.is_none()) {
                    shown = d;
                    match callback.call1(py, (d, total)) {
                        Ok(_) => {}
                        // Ctrl-C while the callback ran: an interruption like any other.
                        Err(e) if e.is_instance_of::<PyKeyboardInterrupt>(py) => {
                            interrupted = true;
                            job.opts.cancel.store(true, Ordering::SeqCst);
                        }
                        Err(e) => {
                            job.opts.cancel.store(true, Ordering::SeqCst);
                            failed = Some(e);
                        }
                    }
                }
                if finished.load(Ordering::Acquire) {
                    break;
                }
            }
            worker.join()
        });
        if let Some(e) = failed {
            return Err(e);
        }
        let result = match result {
            Ok(r) => r.map_err(|e| error(py, &e))?,
            Err(_) => return Err(PyRuntimeError::new_err("the render panicked")),
        };
        if let Some(path) = state {
            write_result(&self.scene.film, &result, &path).map_err(|e| error(py, &e))?;
        }
        let image = image_bytes(py, &result.image);
        let (w, h) = (result.image.width, result.image.height);
        Ok((image, w, h, result.spp_done, result.invalid_samples, interrupted))
    }
}

/// Loads a Mitsuba scene file with `defines` (`-D name=value`) over its `<default>`s.
#[pyfunction]
fn load(py: Python<'_>, path: PathBuf, defines: HashMap<String, String>) -> PyResult<Scene_> {
    let loaded = py.detach(|| mitsuba::load(&path, &defines)).map_err(|e| error(py, &e.into()))?;
    let info = format!("scene       {}\n{}\n", path.display(), foton::info::SceneInfo(&loaded));
    Ok(Scene_ { scene: loaded.scene, integrator: Mutex::new(loaded.integrator), info })
}

/// (RMSE, relative MSE, mean ratio) of image `a` against reference `b`, as `foton compare`.
#[pyfunction]
fn compare(a: &[u8], b: &[u8], width: u32, height: u32) -> PyResult<(f64, f64, f64)> {
    let (a, b) = (image_from(a, width, height)?, image_from(b, width, height)?);
    let c = foton::image::compare(&a, &b).ok_or_else(|| PyValueError::new_err("the images differ in size"))?;
    Ok((c.rmse, c.rel_mse, c.mean_ratio))
}

/// An EXR, PFM, PNG or HDR image as (bytes, width, height).
#[pyfunction]
fn read_image<'py>(py: Python<'py>, path: PathBuf) -> PyResult<(Bound<'py, PyBytes>, u32, u32)> {
    let image = Image::read(&path).map_err(|e| error(py, &e))?;
    Ok((image_bytes(py, &image), image.width, image.height))
}

/// Writes an image of float32 bytes as EXR, PFM or PNG, by the path's extension.
#[pyfunction]
fn write_image(py: Python<'_>, path: PathBuf, data: &[u8], width: u32, height: u32) -> PyResult<()> {
    image_from(data, width, height)?.write(&path, ComponentFormat::Float32).map_err(|e| error(py, &e))
}

/// Merges parts (EXRs of passes) as `foton merge`: writes `output` (an EXR that merges on)
/// and returns the image and the passes it holds, as text.
#[pyfunction]
fn merge<'py>(
    py: Python<'py>,
    parts: Vec<PathBuf>,
    output: Option<PathBuf>,
) -> PyResult<(Bound<'py, PyBytes>, u32, u32, String)> {
    let sums: Vec<PassSums> =
        parts.iter().map(|p| PassSums::read_exr(p)).collect::<anyhow::Result<_>>().map_err(|e| error(py, &e))?;
    let merged = PassSums::merge(&sums).map_err(|e| error(py, &e))?;
    if let Some(o) = output {
        merged.write_exr(&o).map_err(|e| error(py, &e))?;
    }
    let image = merged.image();
    Ok((image_bytes(py, &image), image.width, image.height, merged.passes_text()))
}

/// The native module.
#[pymodule]
fn _foton(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("SceneError", m.py().get_type::<SceneError>())?;
    m.add("INTEGRATORS", foton::integrator::NAMES.to_vec())?;
    m.add("INDEPENDENT_PASSES", foton::integrator::INDEPENDENT_PASSES.to_vec())?;
    m.add_class::<Scene_>()?;
    m.add_function(wrap_pyfunction!(load, m)?)?;
    m.add_function(wrap_pyfunction!(compare, m)?)?;
    m.add_function(wrap_pyfunction!(read_image, m)?)?;
    m.add_function(wrap_pyfunction!(write_image, m)?)?;
    m.add_function(wrap_pyfunction!(merge, m)?)?;
    Ok(())
}
