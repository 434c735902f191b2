//! Command-line front end: `foton render`, `foton photons`, `foton compare`, `foton info`.

use crate::image::{Image, compare};
use crate::integrator::{self, PhotonMapper};
use crate::job::{Job, Request, is_exr, parse_value, write_image, write_result};
use crate::mitsuba;
use crate::photon::view::{self, MapChoice, ViewOptions};
use crate::props::Value;
use anyhow::{Context, Result, anyhow, bail};
use clap::{Parser, Subcommand, ValueEnum};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::Instant;

/// foton — a photon-mapping renderer for Mitsuba 3 scenes.
#[derive(Parser, Debug)]
#[command(name = "foton", version, about)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Subcommand, Debug)]
pub enum Command {
    /// Render a Mitsuba 3 XML scene.
    Render(RenderArgs),
    /// Draw the photon mapper's stored photons as dots over a dim picture of the scene
    /// (caustic photons cyan, global photons orange), like Jensen's photon-map figures.
    Photons(PhotonsArgs),
    /// Compare two EXR/PFM images: RMSE, relative MSE and the ratio of their means.
    Compare {
        /// The image to judge.
        image: PathBuf,
        /// The reference.
        reference: PathBuf,
    },
    /// Merge parts of a `pmpasses`, `bdpt` or `vcm` render (EXRs from `foton render --passes A..B`) into the
    /// image of all their passes: bitwise what one run of those passes gives.
    Merge {
        /// The parts, EXRs written by `pmpasses`, `bdpt` or `vcm`.
        #[arg(required = true)]
        parts: Vec<PathBuf>,
        /// Output image (.exr keeps the passes' sums for further merging; .pfm, .png, .jpg);
        /// repeatable.
        #[arg(short, long, required = true)]
        output: Vec<PathBuf>,
    },
    /// Load a scene and print what it holds (film, camera, integrator, shapes and triangles,
    /// BSDFs, lights with their power, bounds, memory) without rendering it.
    Info {
        /// The scene file.
        scene: PathBuf,
        /// Set a scene parameter, overriding its `<default>`: -D name=value (repeatable).
        #[arg(short = 'D', value_name = "NAME=VALUE")]
        defines: Vec<String>,
    },
}

/// Arguments of `foton render`.
#[derive(clap::Args, Debug)]
pub struct RenderArgs {
    /// The scene file.
    pub scene: PathBuf,
    /// Output image (.exr, .pfm or .png; repeatable, e.g. -o a.exr -o a.png); default: the
    /// scene's name as .exr (or the film's file_format) plus a .png beside it, in the current
    /// directory.
    #[arg(short, long)]
    pub output: Vec<PathBuf>,
    /// Set a scene parameter, overriding its `<default>`: -D name=value (repeatable).
    #[arg(short = 'D', value_name = "NAME=VALUE")]
    pub defines: Vec<String>,
    /// Samples per pixel (default: the scene's sampler).
    #[arg(long)]
    pub spp: Option<u32>,
    /// Seed of the random numbers (default: the scene's sampler seed).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Number of threads (default: all cores).
    #[arg(short = 't', long)]
    pub threads: Option<usize>,
    /// Use this integrator with its default settings instead of the scene's.
    #[arg(long)]
    pub integrator: Option<String>,
    /// Set an integrator parameter: -p name=value (repeatable); the value's type is read from
    /// its text (true/false, integer, float, else string).
    #[arg(short = 'p', long = "param", value_name = "NAME=VALUE")]
    pub params: Vec<String>,
    /// Also write each component of the image (photonmapper: direct, specular, caustic,
    /// indirect) as NAME.COMPONENT.EXT beside each output.
    #[arg(long)]
    pub components: bool,
    /// Stop after this many seconds (photon tracing included), keeping the finished passes:
    /// for equal-time comparisons, with a large --spp.
    #[arg(long, value_name = "SECONDS")]
    pub time_limit: Option<f64>,
    /// Render passes A to B (both included, counted from 1) of a `pmpasses`, `bdpt` or `vcm` render, instead
    /// of --spp passes from the first; its EXR records them for `foton merge`.
    #[arg(long, value_name = "A..B")]
    pub passes: Option<String>,
    /// Go on with a `pmpasses`, `bdpt`, `vcm` or `sppm` render from its EXR (written by an earlier run, also one that
    /// was stopped): renders the passes after the last it holds, up to --spp in all, as if it
    /// had not stopped.
    #[arg(long, value_name = "FILE.exr")]
    pub resume: Option<PathBuf>,
    /// Write the outputs every this many seconds while a render runs (and at the
    /// end, or at Ctrl-C, as always).
    #[arg(long, value_name = "SECONDS")]
    pub write_every: Option<f64>,
    /// Stop a `pmpasses`, `bdpt` or `vcm` render once its noise, estimated from the spread of its passes, is
    /// at most this RMSE (or at --spp passes, --time-limit or Ctrl-C, whichever comes first).
    #[arg(long, value_name = "RMSE")]
    pub target_error: Option<f64>,
    /// No progress bar or messages.
    #[arg(short, long)]
    pub quiet: bool,
}

/// Arguments of `foton photons`.
#[derive(clap::Args, Debug)]
pub struct PhotonsArgs {
    /// The scene file.
    pub scene: PathBuf,
    /// Output image (.png, .exr or .pfm); default: the scene's name plus .photons.png, in the
    /// current directory.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Set a scene parameter, overriding its `<default>`: -D name=value (repeatable).
    #[arg(short = 'D', value_name = "NAME=VALUE")]
    pub defines: Vec<String>,
    /// Set a photonmapper parameter, e.g. -p global_photons=20000 (repeatable). The settings
    /// are the scene's own when its integrator is a photonmapper, else the defaults.
    #[arg(short = 'p', long = "param", value_name = "NAME=VALUE")]
    pub params: Vec<String>,
    /// Seed of the photon tracing (default: the scene's sampler seed).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Number of threads (default: all cores).
    #[arg(short = 't', long)]
    pub threads: Option<usize>,
    /// Which photon map to draw.
    #[arg(long, value_enum, default_value_t = MapArg::Both)]
    pub map: MapArg,
    /// Side of each photon's square dot, in pixels.
    #[arg(long, default_value_t = 1, value_name = "PIXELS")]
    pub dot_size: u32,
    /// Brightness of the scene under the dots, from 0 (black) to 1.
    #[arg(long, default_value_t = ViewOptions::default().background, value_name = "BRIGHTNESS")]
    pub background: f32,
    /// Opacity of one photon's dot, in (0, 1]: overlapping dots add up towards full colour
    /// (default: 0.6 √(pixels / photons drawn), within [0.1, 1]).
    #[arg(long)]
    pub opacity: Option<f32>,
    /// No messages.
    #[arg(short, long)]
    pub quiet: bool,
}

/// The photon maps `foton photons` can draw.
#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum MapArg {
    /// The global map.
    Global,
    /// The caustic map.
    Caustic,
    /// Both maps.
    Both,
}

impl From<MapArg> for MapChoice {
    fn from(m: MapArg) -> MapChoice {
        match m {
            MapArg::Global => MapChoice::Global,
            MapArg::Caustic => MapChoice::Caustic,
            MapArg::Both => MapChoice::Both,
        }
    }
}

/// Runs the command line; returns the process exit status.
#[must_use]
pub fn main() -> i32 {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(args) => render(&args),
        Command::Photons(args) => photons(&args),
        Command::Compare { image, reference } => compare_cmd(&image, &reference),
        Command::Info { scene, defines } => info(&scene, &defines),
        Command::Merge { parts, output } => merge(&parts, &output),
    };
    match result {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("error: {e:#}");
            1
        }
    }
}

/// Parses `--passes A..B`: 1 ≤ A ≤ B.
fn parse_passes(text: &str) -> Result<(u32, u32)> {
    let parsed =
        text.split_once("..").and_then(|(a, b)| Some((a.trim().parse::<u32>().ok()?, b.trim().parse::<u32>().ok()?)));
    match parsed {
        Some((a, b)) if a >= 1 && a <= b => Ok((a, b)),
        _ => bail!("--passes needs A..B with 1 ≤ A ≤ B (passes counted from 1, both included), not '{text}'"),
    }
}

/// `foton merge`: the union of the parts' passes.
fn merge(parts: &[PathBuf], outputs: &[PathBuf]) -> Result<()> {
    let sums: Vec<crate::passes::PassSums> =
        parts.iter().map(|p| crate::passes::PassSums::read_exr(p)).collect::<Result<_>>()?;
    let merged = crate::passes::PassSums::merge(&sums)?;
    for o in outputs {
        if is_exr(o) {
            merged.write_exr(o)?;
        } else {
            merged.image().write(o, crate::image::ComponentFormat::Float32)?;
        }
    }
    eprintln!(
        "merged passes {} from {} parts → {}",
        merged.passes_text(),
        parts.len(),
        outputs.iter().map(|o| o.display().to_string()).collect::<Vec<_>>().join(", ")
    );
    Ok(())
}

/// Parses `-D name=value` pairs.
pub fn parse_defines(defines: &[String]) -> Result<HashMap<String, String>> {
    defines
        .iter()
        .map(|d| {
            let (k, v) = d.split_once('=').ok_or_else(|| anyhow!("-D needs name=value, not '{d}'"))?;
            if k.is_empty() || !k.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
                bail!("-D: bad parameter name '{k}'");
            }
            Ok((k.to_string(), v.to_string()))
        })
        .collect()
}

fn render(args: &RenderArgs) -> Result<()> {
    let defines = parse_defines(&args.defines)?;
    let t0 = Instant::now();
    let loaded = mitsuba::load(&args.scene, &defines)?;
    let scene = loaded.scene;
    let request = Request {
        integrator: args.integrator.clone(),
        params: parse_params(&args.params)?,
        spp: args.spp,
        passes: args.passes.as_deref().map(parse_passes).transpose()?,
        seed: args.seed,
        resume: args.resume.clone(),
        target_error: args.target_error,
        time_limit: args.time_limit,
    };
    if let Some(t) = args.write_every
        && !(t > 0.0 && t < 1e9)
    {
        bail!("--write-every needs a positive number of seconds (not {t})");
    }
    let outputs = if args.output.is_empty() {
        let stem = args.scene.file_stem().map_or("render".into(), |s| s.to_string_lossy().into_owned());
        match scene.film.ldr {
            // An `ldrfilm` writes its 8-bit file only, as Mitsuba 0.6 does.
            Some(_) => vec![PathBuf::from(format!("{stem}.{}", scene.film.file_extension))],
            None => vec![
                PathBuf::from(format!("{stem}.{}", scene.film.file_extension)),
                PathBuf::from(format!("{stem}.png")),
            ],
        }
    } else {
        args.output.clone()
    };
    for o in &outputs {
        let ext = o.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
        if !["exr", "pfm", "png", "jpg", "jpeg"].contains(&ext.as_str()) {
            bail!("{}: unknown image type '{ext}' (use .exr, .pfm, .png or .jpg)", o.display());
        }
    }
    let mut job = Job::new(&scene, loaded.integrator, &request)?;
    job.opts.progress = !args.quiet;
    job.opts.components = args.components;
    let spp = job.opts.spp;
    {
        let cancel = job.opts.cancel.clone();
        let quiet = args.quiet;
        // A second Ctrl-C falls through to the default action only after the flag is set.
        let _ = ctrlc::set_handler(move || {
            if !quiet {
                eprintln!("\ninterrupted: finishing with the passes done so far");
            }
            cancel.store(true, Ordering::SeqCst);
        });
    }
    if let Some(every) = args.write_every {
        let outputs = outputs.clone();
        let last = std::sync::Mutex::new(Instant::now());
        let film = scene.film.clone();
        job.opts.on_pass = Some(integrator::PassHook(Arc::new(move |snapshot: &integrator::Snapshot<'_>| {
            let Ok(mut last) = last.lock() else { return };
            if last.elapsed().as_secs_f64() < every {
                return;
            }
            *last = Instant::now();
            // Developed once, and only for outputs that do not hold the integrator's state.
            let image = std::cell::OnceCell::new();
            for o in &outputs {
                let written = match snapshot.exr {
                    Some(exr) if is_exr(o) => exr(o),
                    _ => write_image(&film, image.get_or_init(|| (snapshot.image)()), o),
                };
                if let Err(e) = written {
                    eprintln!("warning: {e:#}");
                }
            }
        })));
    }
    if !args.quiet {
        eprintln!(
            "loaded {} in {:.2} s: {} shapes, {} lights, {}×{} pixels, {} spp; SIMD: {}",
            args.scene.display(),
            t0.elapsed().as_secs_f64(),
            scene.shapes.len(),
            scene.lights.len(),
            scene.film.width,
            scene.film.height,
            spp,
            crate::simd::level().name()
        );
    }
    let t1 = Instant::now();
    let result = job.render(&scene, args.threads)?;
    let secs = t1.elapsed().as_secs_f64();
    let memory = memory_mib();
    for o in &outputs {
        write_result(&scene.film, &result, o)?;
        for (name, image) in &result.components {
            write_image(&scene.film, image, &component_path(o, name))?;
        }
    }
    if args.components && result.components.is_empty() {
        eprintln!("note: this integrator has no components to write");
    }
    if !args.quiet {
        for line in &result.log {
            eprintln!("{line}");
        }
        let names: Vec<String> = outputs.iter().map(|o| o.display().to_string()).collect();
        eprintln!("rendered {} spp in {secs:.2} s → {}", result.spp_done, names.join(", "));
        if let Some((now, peak)) = memory {
            eprintln!("memory: {now:.1} MiB resident after the last pass, at most {peak:.1} MiB");
        }
        if result.invalid_samples > 0 {
            eprintln!("warning: {} samples were NaN or infinite and were dropped", result.invalid_samples);
        }
    }
    if result.spp_done < spp {
        eprintln!("stopped early at {} of {spp} spp", result.spp_done);
    }
    Ok(())
}

/// The process's resident memory now and at its highest, in MiB (Linux: `VmRSS` and `VmHWM`
/// of /proc/self/status).
fn memory_mib() -> Option<(f64, f64)> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let kib = |key: &str| -> Option<f64> {
        let line = status.lines().find(|l| l.starts_with(key))?;
        line[key.len()..].trim().trim_end_matches("kB").trim().parse::<f64>().ok()
    };
    Some((kib("VmRSS:")? / 1024.0, kib("VmHWM:")? / 1024.0))
}

/// Reads `-p name=value` pairs.
fn parse_params(params: &[String]) -> Result<Vec<(String, Value)>> {
    params
        .iter()
        .map(|p| {
            let (k, v) = p.split_once('=').ok_or_else(|| anyhow!("-p needs name=value, not '{p}'"))?;
            if k.is_empty() {
                bail!("-p needs a parameter name, not '{p}'");
            }
            Ok((k.to_string(), parse_value(v)))
        })
        .collect()
}

fn photons(args: &PhotonsArgs) -> Result<()> {
    let defines = parse_defines(&args.defines)?;
    let output = match &args.output {
        Some(o) => o.clone(),
        None => {
            let stem = args.scene.file_stem().map_or("render".into(), |s| s.to_string_lossy().into_owned());
            PathBuf::from(format!("{stem}.photons.png"))
        }
    };
    let ext = output.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    if !["exr", "pfm", "png"].contains(&ext.as_str()) {
        bail!("{}: unknown image type '{ext}' (use .png, .exr or .pfm)", output.display());
    }
    let opts = ViewOptions {
        maps: args.map.into(),
        dot_size: args.dot_size,
        background: args.background,
        opacity: args.opacity,
    };
    opts.validate().map_err(|e| anyhow!("--dot-size, --background or --opacity: {e}"))?;
    let t0 = Instant::now();
    let loaded = mitsuba::load(&args.scene, &defines)?;
    let scene = loaded.scene;
    let mut props = if loaded.integrator.plugin == "photonmapper" {
        loaded.integrator
    } else {
        loaded.integrator.empty_like("photonmapper")
    };
    for (k, v) in parse_params(&args.params)? {
        let loc = props.loc.clone();
        props.set(&k, v, loc);
    }
    let mut pm = PhotonMapper::from_props(&props)?;
    props.finish()?;
    // Only the photons are drawn: no irradiance to precompute.
    pm.precompute_irradiance = false;
    let seed = args.seed.unwrap_or(scene.seed);
    if !args.quiet {
        eprintln!(
            "loaded {} in {:.2} s; tracing {} global and {} caustic photons",
            args.scene.display(),
            t0.elapsed().as_secs_f64(),
            pm.global_photons,
            pm.caustic_photons
        );
    }
    let pool = rayon::ThreadPoolBuilder::new().num_threads(args.threads.unwrap_or(0)).build()?;
    let t1 = Instant::now();
    let (maps, view) = pool.install(|| {
        let maps = pm.build_maps(&scene, seed);
        let view = view::draw_photons(&scene, &maps, &opts);
        (maps, view)
    });
    let view = view?;
    view.image.write(&output, scene.film.component_format)?;
    if !args.quiet {
        let line = |name: &str, colour: &str, drawn: usize, stored: usize, shown: bool| {
            if shown {
                format!("{drawn} of {stored} {name} photons ({colour})")
            } else {
                format!("no {name} photons (of {stored})")
            }
        };
        eprintln!(
            "drew {} and {} visible from the camera (dot opacity {:.2}) in {:.2} s → {}",
            line("global", "orange", view.global_drawn, maps.global.len(), opts.maps.global()),
            line("caustic", "cyan", view.caustic_drawn, maps.caustic.len(), opts.maps.caustic()),
            view.opacity,
            t1.elapsed().as_secs_f64(),
            output.display()
        );
    }
    Ok(())
}

/// `out/cbox.exr` with component `direct` → `out/cbox.direct.exr`.
fn component_path(o: &Path, name: &str) -> PathBuf {
    let stem = o.file_stem().map_or("render".into(), |s| s.to_string_lossy().into_owned());
    let ext = o.extension().map_or("exr".into(), |e| e.to_string_lossy().into_owned());
    o.with_file_name(format!("{stem}.{name}.{ext}"))
}

fn info(scene: &Path, defines: &[String]) -> Result<()> {
    let loaded = mitsuba::load(scene, &parse_defines(defines)?)?;
    print_out(&format!("scene       {}\n{}\n", scene.display(), crate::info::SceneInfo(&loaded)))
}

/// Writes to stdout; a reader that went away (`foton info … | head`) ends the output quietly.
fn print_out(text: &str) -> Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(e.into()),
        _ => Ok(()),
    }
}

fn compare_cmd(image: &Path, reference: &Path) -> Result<()> {
    let a = Image::read(image)?;
    let b = Image::read(reference)?;
    let c = compare(&a, &b).with_context(|| {
        format!(
            "{} is {}×{} but {} is {}×{}",
            image.display(),
            a.width,
            a.height,
            reference.display(),
            b.width,
            b.height
        )
    })?;
    print_out(&format!("rmse {:.6}\nrel_mse {:.6}\nmean_ratio {:.6}\n", c.rmse, c.rel_mse, c.mean_ratio))
}
