//! The render loop: determinism across thread counts, interruption, and the command line.

use crate::common::*;
use foton::geometry::Ray;
use foton::integrator::{self, RenderOptions, SampleIntegrator, render_samples};
use foton::math::Rgb;
use foton::sampler::Sampler;
use foton::scene::Scene;
use std::process::Command;
use std::sync::atomic::{AtomicU64, Ordering};

fn render_with_threads(threads: usize, spp: u32) -> foton::image::Image {
    let loaded = load(&test_scene("cornell-spheres").join("scene.xml"), &[]);
    let integrator = integrator::create(&loaded.integrator).unwrap();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| integrator.render(&loaded.scene, &RenderOptions::new(spp, 5)).image)
}

#[test]
fn image_is_bitwise_identical_for_any_thread_count() {
    let one = render_with_threads(1, 3);
    let two = render_with_threads(2, 3);
    let five = render_with_threads(5, 3);
    assert!(
        one.data.iter().zip(&two.data).all(|(a, b)| a.to_array().map(f32::to_bits) == b.to_array().map(f32::to_bits))
    );
    assert!(
        one.data.iter().zip(&five.data).all(|(a, b)| a.to_array().map(f32::to_bits) == b.to_array().map(f32::to_bits))
    );
    assert!(one.mean().mean() > 0.1);
}

/// cornell-spheres (a glass and a mirror sphere, an area light seen directly) rendered by
/// `ptracer` with `params` on `threads` threads.
fn light_traced(threads: usize, spp: u32, params: &str) -> foton::integrator::RenderResult {
    let xml = std::fs::read_to_string(test_scene("cornell-spheres").join("scene.xml")).unwrap();
    let start = xml.find("<integrator").unwrap();
    let end = xml.find("</integrator>").unwrap() + "</integrator>".len();
    let xml = format!(r#"{}<integrator type="ptracer">{params}</integrator>{}"#, &xml[..start], &xml[end..]);
    let loaded = foton::mitsuba::load_str(&xml, "scene.xml", &std::collections::HashMap::new()).unwrap();
    let integrator = integrator::create(&loaded.integrator).unwrap();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| integrator.render(&loaded.scene, &RenderOptions::new(spp, 5)))
}

#[test]
fn light_tracing_is_bitwise_identical_for_any_thread_count_and_pass_size() {
    let bits = |r: &foton::integrator::RenderResult| -> Vec<[u32; 3]> {
        r.image.data.iter().map(|p| p.to_array().map(f32::to_bits)).collect()
    };
    let one = light_traced(1, 3, "");
    assert_eq!(one.spp_done, 3);
    assert!(one.image.mean().mean() > 0.1);
    assert_eq!(bits(&one), bits(&light_traced(2, 3, "")));
    assert_eq!(bits(&one), bits(&light_traced(5, 3, "")));
    // Passes of 2 and 1 samples per pixel trace the same light paths: the image differs from
    // one pass per sample by the order of the film's sums only.
    let two = light_traced(2, 3, r#"<integer name="samples_per_pass" value="2"/>"#);
    assert_eq!(two.spp_done, 3);
    let worst = one
        .image
        .data
        .iter()
        .zip(&two.image.data)
        .map(|(a, b)| (*a - *b).map(f32::abs).max_component() / (1e-3 + a.max_component()))
        .fold(0.0, f32::max);
    assert!(worst < 1e-5, "{worst}");
}

#[test]
fn light_tracing_sees_an_environment_beyond_a_far_near_plane() {
    // A constant environment of radiance 0.5 around a diffuse sphere, the near clip plane 5
    // away: where the camera sees the environment, light tracing's pixels average 0.5 within
    // 5 standard errors (pixels are independent with a box filter: se = σ/√n over them).
    let xml = r#"<scene version="3.0.0"> <integrator type="ptracer"/>
        <sensor type="perspective"> <float name="fov" value="40"/> <float name="near_clip" value="5"/>
            <transform name="to_world"> <lookat origin="0, 0, 8" target="0, 0, 0" up="0, 1, 0"/> </transform>
            <film type="hdrfilm"> <integer name="width" value="16"/> <integer name="height" value="16"/>
                <rfilter type="box"/> </film> </sensor>
        <shape type="sphere"> <bsdf type="diffuse"/> </shape>
        <emitter type="constant"> <rgb name="radiance" value="0.5"/> </emitter> </scene>"#;
    let loaded = foton::mitsuba::load_str(xml, "scene.xml", &std::collections::HashMap::new()).unwrap();
    let img = render(&loaded, 8192, 1);
    // The corners' 3 × 3 pixels see only the environment.
    let v: Vec<f64> = [(0, 0), (13, 0), (0, 13), (13, 13)]
        .iter()
        .flat_map(|&(x0, y0)| (0..9).map(move |k| (x0 + k % 3, y0 + k / 3)))
        .map(|(x, y)| f64::from(img.get(x, y).g))
        .collect();
    let (m, se) = mean_and_se(&v);
    eprintln!("environment seen by light tracing: {m:.4} ± {se:.4}");
    assert!((m - 0.5).abs() < 5.0 * se && se < 0.01, "{m} ± {se}");
}

/// Wraps an integrator and raises the cancel flag after `after` camera samples, as Ctrl-C would.
struct Interrupting<'a, I> {
    inner: &'a I,
    calls: AtomicU64,
    after: u64,
    cancel: std::sync::Arc<std::sync::atomic::AtomicBool>,
}

impl<I: SampleIntegrator> SampleIntegrator for Interrupting<'_, I> {
    fn li(&self, scene: &Scene, ray: &Ray, sampler: &mut Sampler) -> Rgb {
        if self.calls.fetch_add(1, Ordering::Relaxed) == self.after {
            self.cancel.store(true, Ordering::SeqCst);
        }
        self.inner.li(scene, ray, sampler)
    }
}

#[test]
fn an_interrupted_render_keeps_whole_passes() {
    let loaded = load(&test_scene("cornell-diffuse").join("scene.xml"), &[]);
    let path = integrator::PathIntegrator::from_props(&loaded.integrator).unwrap();
    let opts = RenderOptions::new(64, 1);
    let pixels = 256 * 256;
    // 64 spp run in 64 passes of one sample per pixel; stop during the eleventh pass.
    let wrapped = Interrupting {
        inner: &path,
        calls: AtomicU64::new(0),
        after: 10 * pixels + pixels / 2,
        cancel: opts.cancel.clone(),
    };
    let r = render_samples(&loaded.scene, &opts, &wrapped);
    assert_eq!(r.spp_done, 10, "the ten finished passes are kept, the eleventh dropped");
    assert!(r.image.data.iter().all(|p| p.is_finite()));
    // The same as an uninterrupted 10 spp render with the same seed: whole passes, same samples.
    let full = render_samples(&loaded.scene, &RenderOptions::new(10, 1), &path);
    let c = cmp(&r.image, &full.image);
    // Equal up to float rounding (the passes group the same samples differently).
    assert!(c.rmse < 1e-5, "the interrupted image is not the 10 spp image: rmse {}", c.rmse);
    assert!(r.image.mean().mean() > 0.1);
}

fn foton() -> Command {
    Command::new(env!("CARGO_BIN_EXE_foton"))
}

#[test]
fn cli_renders_the_shipped_scene_and_compares() {
    let dir = std::env::temp_dir().join(format!("foton-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell-box.xml");
    let out = foton().args(["render", "-q", "--spp", "1", "-t", "2"]).arg(&scene).current_dir(&dir).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(dir.join("cornell-box.exr").is_file() && dir.join("cornell-box.png").is_file());
    let out =
        foton().args(["render", "-q", "--spp", "1", "-o", "x.pfm"]).arg(&scene).current_dir(&dir).output().unwrap();
    assert!(out.status.success());
    let out = foton().args(["compare", "x.pfm", "cornell-box.exr"]).current_dir(&dir).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success() && text.starts_with("rmse 0.000000\nrel_mse 0.000000\nmean_ratio 1.000000"), "{text}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn cli_info_describes_a_scene_without_rendering_it() {
    let dir = std::env::temp_dir().join(format!("foton-cli-info-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell-box.xml");
    let out = foton().arg("info").arg(&scene).current_dir(&dir).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    // The light: 0.5 × 0.5 at radiance 20, Φ = π L A = 15.708 W.
    for expect in ["shapes      8, 12 triangles", "lights      1, total power (15.708, 15.708, 15.708) W", "memory"] {
        assert!(text.contains(expect), "missing {expect:?} in\n{text}");
    }
    assert!(std::fs::read_dir(&dir).unwrap().next().is_none(), "info writes no file");
    std::fs::write(dir.join("bad.xml"), "<scene version=\"3.0.0\">\n  <shape type=\"teapot\"/>\n</scene>\n").unwrap();
    let out = foton().args(["info", "bad.xml"]).current_dir(&dir).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(String::from_utf8_lossy(&out.stderr), "error: bad.xml:2:3: shape plugin 'teapot' is not supported\n");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn cli_reports_errors_with_a_nonzero_status() {
    let dir = std::env::temp_dir().join(format!("foton-cli-err-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("bad.xml"), "<scene version=\"3.0.0\">\n  <shape type=\"teapot\"/>\n</scene>\n").unwrap();
    let out = foton().args(["render", "bad.xml"]).current_dir(&dir).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(String::from_utf8_lossy(&out.stderr), "error: bad.xml:2:3: shape plugin 'teapot' is not supported\n");
    let out = foton().args(["render", "missing.xml"]).current_dir(&dir).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    let tiny = "<scene version=\"3.0.0\"><sensor type=\"perspective\"><float name=\"fov\" value=\"40\"/><film type=\"hdrfilm\"><integer name=\"width\" value=\"4\"/><integer name=\"height\" value=\"2\"/></film></sensor></scene>";
    std::fs::write(dir.join("tiny.xml"), tiny).unwrap();
    assert!(foton().args(["render", "-q", "tiny.xml", "-o", "tiny.exr"]).current_dir(&dir).status().unwrap().success());
    let scene = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/scenes/cornell-diffuse/ref.exr");
    let out = foton().args(["compare", "tiny.exr"]).arg(&scene).current_dir(&dir).output().unwrap();
    assert!(!out.status.success(), "images of different sizes");
    assert!(String::from_utf8_lossy(&out.stderr).contains("is 4×2 but"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn ctrl_c_stops_a_long_render_and_writes_the_finished_passes() {
    use std::io::{BufRead, BufReader};
    let dir = std::env::temp_dir().join(format!("foton-sigint-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell-box.xml");
    // 100 000 spp would take about an hour here.
    let mut child = foton()
        .args(["render", "--spp", "100000", "-o", "long.exr"])
        .arg(&scene)
        .current_dir(&dir)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    // The "loaded" line comes after the Ctrl-C handler is installed, just before rendering.
    while stderr.read_line(&mut line).unwrap() > 0 && !line.starts_with("loaded") {
        line.clear();
    }
    assert!(line.starts_with("loaded"), "no 'loaded' line");
    let killed = Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(killed.success());
    let mut rest = String::new();
    std::io::Read::read_to_string(&mut stderr, &mut rest).unwrap();
    let status = child.wait().unwrap();
    assert!(status.success(), "exit status {status}: {rest}");
    assert!(rest.contains("stopped early at"), "{rest}");
    let image = foton::image::Image::read(&dir.join("long.exr")).unwrap();
    assert!(image.data.iter().all(|p| p.is_finite()));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A floor (z = 0, winding up) whose vertex normals lean 63° towards +x, seen from above and
/// lit by a point light at `light`, rendered by `path` with `strict_normals`.
fn leaning_floor(light: &str, strict: bool) -> foton::image::Image {
    let d = std::env::temp_dir().join(format!("foton-strict-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let obj = "v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nvn 2 0 1\nf 1//1 2//1 3//1\nf 1//1 3//1 4//1\n";
    std::fs::write(d.join("floor.obj"), obj).unwrap();
    let xml = format!(
        r#"<scene version="3.0.0">
    <integrator type="path"><boolean name="strict_normals" value="{strict}"/></integrator>
    <sensor type="perspective"><float name="fov" value="30"/>
        <transform name="to_world"><lookat origin="0, 0, 3" target="0, 0, 0" up="0, 1, 0"/></transform>
        <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="16"/></film>
    </sensor>
    <shape type="obj"><string name="filename" value="floor.obj"/></shape>
    <emitter type="point"><point name="position" value="{light}"/><rgb name="intensity" value="10"/></emitter>
</scene>"#
    );
    std::fs::write(d.join("scene.xml"), xml).unwrap();
    render(&load(&d.join("scene.xml"), &[]), 4, 1)
}

#[test]
fn strict_normals_stop_light_leaking_through_a_surface() {
    // Below the floor the light is in front of the shading normals only: without strict
    // normals it leaks through, with them it does not (and there is nothing else to see).
    let leak = leaning_floor("3, 0, -1", false);
    let strict = leaning_floor("3, 0, -1", true);
    eprintln!("light below: {} without strict normals, {} with", leak.mean().g, strict.mean().g);
    assert!(leak.mean().g > 0.1);
    assert!(strict.data.iter().all(|c| *c == Rgb::ZERO));
    // Above the floor both normals face the light: strict normals change nothing.
    let (a, b) = (leaning_floor("3, 0, 1", false), leaning_floor("3, 0, 1", true));
    assert!(a.mean().g > 0.1);
    assert!(a.data.iter().zip(&b.data).all(|(x, y)| (*x - *y).map(f32::abs).max_component() < 1e-6 * (1.0 + x.g)));
}

/// A diffuse wall lit by a point light, and between it and the camera a small emitting square
/// (radiance 3, black BSDF) that faces the camera, rendered at `version` with `integrator`
/// and `hide_emitters`; returns the mean of the 4 × 4 pixels at the centre, all on the square.
fn light_in_front_of_a_wall(version: &str, integrator: &str, hide: bool) -> f64 {
    let xml = format!(
        r#"<scene version="{version}">
    <integrator type="{integrator}"><boolean name="hide_emitters" value="{hide}"/></integrator>
    <sensor type="perspective"><float name="fov" value="40"/>
        <transform name="to_world"><lookat origin="0, 0, 5" target="0, 0, 0" up="0, 1, 0"/></transform>
        <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="16"/>
            <rfilter type="box"/></film>
    </sensor>
    <shape type="rectangle"><transform name="to_world"><scale value="4"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.5"/></bsdf></shape>
    <shape type="rectangle"><transform name="to_world"><scale value="0.5"/><translate z="2"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf>
        <emitter type="area"><rgb name="radiance" value="3"/></emitter></shape>
    <emitter type="point"><point name="position" value="0, 0, 1"/><rgb name="intensity" value="1"/></emitter>
</scene>"#
    );
    let loaded = foton::mitsuba::load_str(&xml, "scene.xml", &std::collections::HashMap::new()).unwrap();
    let img = render(&loaded, 256, 3);
    let centre: Vec<f64> =
        (6..10).flat_map(|y| (6..10).map(move |x| (x, y))).map(|(x, y)| f64::from(img.get(x, y).g)).collect();
    centre.iter().sum::<f64>() / centre.len() as f64
}

#[test]
fn hide_emitters_follows_the_version_of_the_file() {
    // The square's emission faces the camera, away from the wall, and the point light lies
    // between them, so the wall behind the square is lit as if the square were not there:
    // L = ρ/π · I cos θ/d² = 0.5/π · (1 + x² + y²)^(−3/2), averaged over the part of the wall
    // the centre pixels see, |x|, |y| ≤ a = 5 tan 20° / 4. Next-event estimation picks the
    // square half the time and gets nothing from it, so `path`'s samples are 0 or 2L: σ = L
    // per sample, over 16 × 256 samples a standard error of 1.6 %; bound 5 se.
    let a = 5.0 * 20f64.to_radians().tan() / 4.0;
    let steps = 200;
    let falloff = (0..steps * steps)
        .map(|i| {
            let (x, y) = ((i % steps) as f64 + 0.5, (i / steps) as f64 + 0.5);
            let (x, y) = (a * (2.0 * x / steps as f64 - 1.0), a * (2.0 * y / steps as f64 - 1.0));
            (1.0 + x * x + y * y).powf(-1.5)
        })
        .sum::<f64>()
        / f64::from(steps * steps);
    let wall = 0.5 / std::f64::consts::PI * falloff;
    for integrator in ["path", "photonmapper"] {
        for version in ["3.0.0", "0.6.0"] {
            let shown = light_in_front_of_a_wall(version, integrator, false);
            assert!((shown - 3.0).abs() < 1e-5, "{integrator} {version}: the square without hiding: {shown}");
        }
        // Mitsuba 3: the camera sees the wall through the square.
        let through = light_in_front_of_a_wall("3.0.0", integrator, true);
        eprintln!("{integrator}: hidden in a 3.x file {through:.4}, the wall {wall:.4}");
        assert!(
            (through / wall - 1.0).abs() < 5.0 * 0.016,
            "{integrator}: {through} through the square, the wall is {wall}"
        );
        // Mitsuba 0.6: the square stays, without its emission, and its BSDF is black.
        assert_eq!(light_in_front_of_a_wall("0.6.0", integrator, true), 0.0, "{integrator}: hidden in a 0.6 file");
    }
}

/// `sppm` from the command line: a render of 2 passes resumed to 4 holds bitwise the state of
/// one run of 4; `--write-every` works with any integrator; misuse is refused.
#[test]
fn cli_resumes_sppm_and_writes_every_few_seconds() {
    let dir = std::env::temp_dir().join(format!("foton-cli-sppm-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/scenes/mirror-caustic/scene.xml");
    let run = |integrator: &str, args: &[&str]| {
        let out = foton()
            .args(["render", "-q", "--integrator", integrator])
            .args(if integrator == "path" { &[][..] } else { &["-p", "photon_count=20000"] })
            .args(args)
            .arg(&scene)
            .current_dir(&dir)
            .output()
            .unwrap();
        (out.status.success(), String::from_utf8_lossy(&out.stderr).into_owned())
    };
    for args in [
        &["--spp", "4", "-o", "all.exr"][..],
        &["--spp", "2", "-o", "a.exr"],
        &["--spp", "4", "--resume", "a.exr", "--write-every", "0.001", "-o", "r.exr", "-o", "r.png"],
    ] {
        let (ok, err) = run("sppm", args);
        assert!(ok, "{args:?}: {err}");
    }
    let state = |f: &str| foton::integrator::SppmState::read_exr(&dir.join(f)).unwrap();
    assert_eq!(state("a.exr").passes, 2);
    assert!(state("r.exr") == state("all.exr"), "the resumed render differs from one run");
    assert!(dir.join("r.png").is_file());
    let out = foton()
        .args(["render", "-q", "--integrator", "path", "--spp", "2", "--write-every", "0.001", "-o", "p.exr"])
        .arg(&scene)
        .current_dir(&dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for (integrator, args, says) in [
        ("sppm", &["--spp", "4", "-p", "alpha=0.5", "--resume", "a.exr", "-o", "x.exr"][..], "made with"),
        ("sppm", &["--spp", "4", "--resume", "p.exr", "-o", "x.exr"], "no state of foton's sppm"),
        ("pmpasses", &["--spp", "4", "--resume", "a.exr", "-o", "x.exr"], "no passes"),
        (
            "path",
            &["--spp", "4", "--resume", "a.exr", "-o", "x.exr"],
            "needs sppm or an integrator whose passes are independent",
        ),
        ("path", &["--spp", "4", "--write-every", "0", "-o", "x.exr"], "positive number of seconds"),
    ] {
        let (ok, err) = run(integrator, args);
        assert!(!ok && err.contains(says), "{integrator} {args:?}: {err}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// `pmpasses` from the command line: two parts rendered with `--passes` merge into the EXR of
/// one run (its pixels and sums bitwise; the files' attribute order may differ), a render
/// resumed from a part's EXR gives the same, and the options' misuse is refused.
#[test]
fn cli_renders_passes_merges_and_resumes_them() {
    let dir = std::env::temp_dir().join(format!("foton-cli-passes-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/scenes/mirror-caustic/scene.xml");
    let run = |args: &[&str]| {
        let out = foton()
            .args(["render", "-q", "--integrator", "pmpasses", "-p", "photon_count=20000"])
            .args(args)
            .arg(&scene)
            .current_dir(&dir)
            .output()
            .unwrap();
        (out.status.success(), String::from_utf8_lossy(&out.stderr).into_owned())
    };
    for args in [
        &["--spp", "4", "-o", "all.exr"][..],
        &["--passes", "1..1", "-o", "a.exr"],
        &["--passes", "2..4", "-o", "b.exr"],
    ] {
        let (ok, err) = run(args);
        assert!(ok, "{args:?}: {err}");
    }
    let merge =
        foton().args(["merge", "b.exr", "a.exr", "-o", "m.exr", "-o", "m.png"]).current_dir(&dir).output().unwrap();
    assert!(merge.status.success(), "{}", String::from_utf8_lossy(&merge.stderr));
    let sums = |f: &str| foton::passes::PassSums::read_exr(&dir.join(f)).unwrap();
    assert!(sums("m.exr") == sums("all.exr"), "the merged parts differ from one run");
    assert!(dir.join("m.png").is_file());
    let (ok, err) = run(&["--spp", "4", "--resume", "a.exr", "-o", "r.exr"]);
    assert!(ok, "{err}");
    assert!(sums("r.exr") == sums("all.exr"), "the resumed render differs from one run");
    for (args, says) in [
        (&["--passes", "0..3", "-o", "x.exr"][..], "1 ≤ A ≤ B"),
        (&["--passes", "3..2", "-o", "x.exr"], "1 ≤ A ≤ B"),
        (&["--passes", "1..2", "--spp", "2", "-o", "x.exr"], "give one"),
        (&["--resume", "a.exr", "--passes", "2..3", "-o", "x.exr"], "no passes"),
        (&["--spp", "4", "--resume", "m.png", "-o", "x.exr"], "m.png"),
        (&["--spp", "4", "-p", "photon_count=30000", "--resume", "a.exr", "-o", "x.exr"], "rendered with"),
    ] {
        let (ok, err) = run(args);
        assert!(!ok && err.contains(says), "{args:?}: {err}");
    }
    let merge = foton().args(["merge", "a.exr", "all.exr", "-o", "x.exr"]).current_dir(&dir).output().unwrap();
    assert!(!merge.status.success() && String::from_utf8_lossy(&merge.stderr).contains("overlap"));
    let path = foton()
        .args(["render", "-q", "--integrator", "path", "--passes", "1..2", "-o", "x.exr"])
        .arg(&scene)
        .current_dir(&dir)
        .output()
        .unwrap();
    assert!(!path.status.success() && String::from_utf8_lossy(&path.stderr).contains("pmpasses"));
    std::fs::remove_dir_all(&dir).ok();
}
