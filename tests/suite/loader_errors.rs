//! Malformed scenes: each is refused with a message naming file, line and column. The messages
//! are pinned here so that changing one is a decision, not an accident.

use foton::integrator;
use foton::mitsuba;
use std::collections::HashMap;
use std::path::PathBuf;

/// Writes `files` into a fresh directory and returns it.
fn write_files(files: &[(&str, &str)]) -> PathBuf {
    static N: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
    let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let dir: PathBuf = std::env::temp_dir().join(format!("foton-errors-{}-{n}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (name, text) in files {
        std::fs::write(dir.join(name), text).unwrap();
    }
    dir
}

/// `-D` pairs as the loader takes them.
fn defines_map(defines: &[(&str, &str)]) -> HashMap<String, String> {
    defines.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect()
}

/// Writes `files` into a fresh directory, loads the first one as the scene, builds its
/// integrator, and returns the error text with the directory removed.
fn error_of(files: &[(&str, &str)], defines: &[(&str, &str)]) -> String {
    let dir = write_files(files);
    let msg = match mitsuba::load(&dir.join(files[0].0), &defines_map(defines)) {
        Err(e) => e.to_string(),
        Ok(l) => match integrator::create(&l.integrator) {
            Err(e) => e.to_string(),
            Ok(_) => "loaded without error".into(),
        },
    };
    std::fs::remove_dir_all(&dir).unwrap();
    msg.replace(&format!("{}/", dir.display()), "")
}

/// Writes `files` into a fresh directory and loads the first one as the scene, which must load.
fn load_files(files: &[(&str, &str)], defines: &[(&str, &str)]) -> mitsuba::Loaded {
    let dir = write_files(files);
    let loaded = mitsuba::load(&dir.join(files[0].0), &defines_map(defines));
    std::fs::remove_dir_all(&dir).unwrap();
    loaded.unwrap_or_else(|e| panic!("{e}"))
}

fn scene(body: &str) -> String {
    format!("<scene version=\"3.0.0\">\n{body}\n</scene>\n")
}

/// The error of a scene.xml holding `body` and nothing else.
fn error_in(body: &str) -> String {
    error_of(&[("scene.xml", &scene(body))], &[])
}

#[test]
fn malformed_xml() {
    let e = error_of(&[("scene.xml", "<scene version=\"3.0.0\">\n  <bsdf type=\"diffuse\">\n</scene>\n")], &[]);
    assert_eq!(e, "scene.xml:3:1: malformed XML: expected 'bsdf' tag, not 'scene'");
}

#[test]
fn unknown_plugin() {
    let e = error_in("  <bsdf type=\"velvet\"/>");
    assert_eq!(e, "scene.xml:2:3: bsdf plugin 'velvet' is not supported");
}

#[test]
fn misspelled_parameter() {
    let e = error_in("  <bsdf type=\"diffuse\">\n    <rgb name=\"reflectanse\" value=\"0.5\"/>\n  </bsdf>");
    assert_eq!(e, "scene.xml:3:5: unused parameter 'reflectanse' (rgb) in bsdf 'diffuse'");
}

#[test]
fn wrong_type() {
    let e = error_in("  <shape type=\"sphere\">\n    <string name=\"radius\" value=\"big\"/>\n  </shape>");
    assert_eq!(e, "scene.xml:3:5: property 'radius' of shape 'sphere' must be a float, not string");
}

#[test]
fn unparsable_number() {
    let e = error_in("  <shape type=\"sphere\">\n    <float name=\"radius\" value=\"1.0.0\"/>\n  </shape>");
    assert_eq!(e, "scene.xml:3:5: <float>: cannot parse '1.0.0' as a number");
}

#[test]
fn missing_mesh_file() {
    let e = error_of(
        &[(
            "scene.xml",
            &scene("  <shape type=\"obj\">\n    <string name=\"filename\" value=\"nope.obj\"/>\n  </shape>"),
        )],
        &[],
    );
    assert!(e.starts_with("scene.xml:3:5: shape 'obj': nope.obj: cannot read '"), "{e}");
}

#[test]
fn nan_vertex() {
    let obj = "v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n";
    let e = error_of(
        &[
            (
                "scene.xml",
                &scene("  <shape type=\"obj\">\n    <string name=\"filename\" value=\"bad.obj\"/>\n  </shape>"),
            ),
            ("bad.obj", obj),
        ],
        &[],
    );
    assert_eq!(e, "scene.xml:3:5: shape 'obj': bad.obj: vertex 3 has a non-finite position Vec3(NaN, 1.0, 0.0)");
}

#[test]
fn duplicate_id() {
    let e = error_in("  <bsdf type=\"diffuse\" id=\"a\"/>\n  <shape type=\"sphere\" id=\"a\"/>");
    assert_eq!(e, "scene.xml:3:3: duplicate id 'a' (first used at scene.xml:2:3)");
}

#[test]
fn unknown_reference() {
    let e = error_in("  <shape type=\"sphere\">\n    <ref id=\"gold\"/>\n  </shape>");
    assert_eq!(e, "scene.xml:3:5: unknown id 'gold' (objects must be declared before they are referenced)");
}

#[test]
fn undefined_variable() {
    let e = error_of(
        &[(
            "scene.xml",
            &scene("  <integrator type=\"path\">\n    <integer name=\"max_depth\" value=\"$depth\"/>\n  </integrator>"),
        )],
        &[],
    );
    assert_eq!(e, "scene.xml:3:5: '$depth' is not defined (give it with -D depth=... or a <default>)");
}

#[test]
fn absurd_resolution() {
    let body = "  <sensor type=\"perspective\">\n    <float name=\"fov\" value=\"40\"/>\n    <film type=\"hdrfilm\">\n      <integer name=\"width\" value=\"1000000\"/>\n    </film>\n  </sensor>";
    let e = error_in(body);
    assert_eq!(e, "scene.xml:5:7: film 'hdrfilm': 'width' must lie in [1, 65536], not 1000000");
}

#[test]
fn unknown_integrator_parameter() {
    let e = error_of(
        &[(
            "scene.xml",
            &scene("  <integrator type=\"path\">\n    <integer name=\"maxdepth\" value=\"3\"/>\n  </integrator>"),
        )],
        &[],
    );
    assert_eq!(e, "scene.xml:3:5: unused parameter 'maxdepth' (integer) in integrator 'path'");
}

#[test]
fn unknown_integrator() {
    let e = error_in("  <integrator type=\"vcmx\"/>");
    assert_eq!(
        e,
        "scene.xml:2:3: unknown integrator 'vcmx' (foton has: bdpt, path, photonmapper, pmpasses, ptracer, sppm, vcm; `--integrator NAME` renders \
         the scene with one of them)"
    );
}

#[test]
fn photonmapper_parameters_are_checked() {
    let e = error_in(
        "  <integrator type=\"photonmapper\">\n    <string name=\"kernel\" value=\"epanechnikov\"/>\n  </integrator>",
    );
    assert_eq!(
        e,
        "scene.xml:3:5: integrator 'photonmapper': unknown kernel 'epanechnikov' (use box, cone or gaussian)"
    );
    let e = error_in(
        "  <integrator type=\"photonmapper\">\n    <integer name=\"globalPhotons\" value=\"10\"/>\n    \
         <integer name=\"global_photons\" value=\"10\"/>\n  </integrator>",
    );
    assert_eq!(
        e,
        "scene.xml:3:5: integrator 'photonmapper': 'globalPhotons' and 'global_photons' are the same parameter; give one"
    );
    let e = error_in(
        "  <integrator type=\"photonmapper\">\n    <integer name=\"glossySamples\" value=\"0\"/>\n  </integrator>",
    );
    assert_eq!(
        e,
        "scene.xml:3:5: glossy_samples must be at least 1 with final gathering (or set final_gather to false)"
    );
    let e = error_in(
        "  <integrator type=\"photonmapper\">\n    <float name=\"globalLookupRadius\" value=\"-1\"/>\n  </integrator>",
    );
    assert_eq!(e, "scene.xml:3:5: integrator 'photonmapper': 'globalLookupRadius' must be positive, not -1");
    // A map holds at most a kd-tree's worth of photons (2^30 − 1).
    let e = error_in(
        "  <integrator type=\"photonmapper\">\n    <integer name=\"causticPhotons\" value=\"2000000000\"/>\n  </integrator>",
    );
    assert_eq!(
        e,
        "scene.xml:3:5: integrator 'photonmapper': 'causticPhotons' must be between 0 and 1073741823, not 2000000000"
    );
    let e = error_in(
        "  <integrator type=\"photonmapper\">\n    <integer name=\"volumePhotons\" value=\"10\"/>\n  </integrator>",
    );
    assert_eq!(e, "scene.xml:3:5: unused parameter 'volumePhotons' (integer) in integrator 'photonmapper'");
}

#[test]
fn unknown_element() {
    let e = error_of(
        &[(
            "scene.xml",
            &scene("  <bsdf type=\"diffuse\">\n    <colour name=\"reflectance\" value=\"1\"/>\n  </bsdf>"),
        )],
        &[],
    );
    assert_eq!(e, "scene.xml:3:5: unknown element <colour>");
}

#[test]
fn missing_include() {
    let e = error_in("  <include filename=\"other.xml\"/>");
    assert!(e.starts_with("scene.xml:2:3: cannot read '"), "{e}");
}

#[test]
fn reflectance_above_one() {
    let e = error_of(
        &[(
            "scene.xml",
            &scene("  <bsdf type=\"diffuse\">\n    <rgb name=\"reflectance\" value=\"1.5, 0.5, 0.5\"/>\n  </bsdf>"),
        )],
        &[],
    );
    assert_eq!(e, "scene.xml:3:5: reflectance 'reflectance' must lie in [0, 1], not (1.5, 0.5, 0.5)");
}

#[test]
fn defines_and_includes_work() {
    let main = scene("  <default name=\"r\" value=\"0.25\"/>\n  <include filename=\"part.xml\"/>");
    // $r reaches the included sphere: -D r=2 wins over the <default>, which holds without it.
    let part = scene("  <shape type=\"sphere\">\n    <float name=\"radius\" value=\"$r\"/>\n  </shape>");
    for (defines, r) in [(&[("r", "2")][..], 2.0), (&[], 0.25)] {
        let loaded = load_files(&[("scene.xml", &main), ("part.xml", &part)], defines);
        // The sphere's bounds are the cube [−r, r]³.
        let b = loaded.scene.bounds();
        assert!((b.max - r).abs().max_element() < 1e-4 && (b.min + r).abs().max_element() < 1e-4, "{defines:?}: {b:?}");
    }
    // The include is parsed, $r resolves, and the error points into the included file.
    let part = scene(
        "  <shape type=\"sphere\">\n    <float name=\"radius\" value=\"$r\"/>\n    <boolean name=\"bogus\" value=\"true\"/>\n  </shape>",
    );
    let e = error_of(&[("scene.xml", &main), ("part.xml", &part)], &[("r", "2")]);
    assert_eq!(e, "part.xml:4:5: unused parameter 'bogus' (boolean) in shape 'sphere'");
}

/// The public scenes that need features foton does not have yet are refused by name and place.
#[test]
fn public_scenes_with_unsupported_features_are_refused_clearly() {
    let Some(root) = crate::common::shared_root() else { return };
    let cases = [(
        "bitterli-veach-mis/scene.xml",
        "unknown integrator 'path_guiding_integrator' (foton has: bdpt, path, photonmapper, pmpasses, ptracer, sppm, vcm; \
             `--integrator NAME` renders the scene with one of them)",
    )];
    for (file, expect) in cases {
        let d = HashMap::new();
        let msg = match mitsuba::load(&root.join(file), &d) {
            Err(e) => e.to_string(),
            Ok(l) => integrator::create(&l.integrator).err().map_or("loaded".into(), |e| e.to_string()),
        };
        assert!(msg.ends_with(expect), "{file}: {msg}");
        assert!(msg.starts_with(&root.join(file).display().to_string()), "{file}: {msg}");
    }
}

#[test]
fn deeply_nested_elements_are_an_error_not_a_stack_overflow() {
    // 20 000 nested BSDFs: refused at the first element past the depth limit.
    let n = 20_000;
    let body = format!(
        "  <shape type=\"rectangle\">{}<bsdf type=\"diffuse\"/>{}</shape>",
        "<bsdf type=\"twosided\">".repeat(n),
        "</bsdf>".repeat(n)
    );
    let e = error_in(&body);
    assert!(e.contains("elements are nested more than 256 deep"), "{e}");
}

#[test]
fn files_that_never_end_are_not_read() {
    // A mesh, a texture and an include that name a directory or a device.
    for (body, what) in [
        ("  <shape type=\"ply\">\n    <string name=\"filename\" value=\"/dev/zero\"/>\n  </shape>", "'/dev/zero'"),
        ("  <shape type=\"obj\">\n    <string name=\"filename\" value=\".\"/>\n  </shape>", "'"),
        ("  <include filename=\"/dev/zero\"/>", "'/dev/zero'"),
    ] {
        let e = error_in(body);
        assert!(e.contains(what) && e.contains("not a regular file"), "{e}");
        assert!(e.starts_with("scene.xml:2:") || e.starts_with("scene.xml:3:"), "{e}");
    }
}

#[test]
fn defaults_that_double_are_refused() {
    // Each default is two copies of the previous one: 2⁴⁰ bytes by the end.
    let mut body = String::from("  <default name=\"d0\" value=\"xxxxxxxx\"/>\n");
    for i in 1..=40 {
        body += &format!("  <default name=\"d{i}\" value=\"$d{}$d{}\"/>\n", i - 1, i - 1);
    }
    let e = error_in(&body);
    assert!(e.contains("makes the attribute longer than 1048576 bytes"), "{e}");
}

#[test]
fn includes_that_multiply_are_refused() {
    // Each file includes the next one eight times: 8¹⁰ copies of the last.
    let mut files: Vec<(String, String)> = Vec::new();
    files.push(("scene.xml".into(), scene("  <include filename=\"f0.xml\"/>")));
    for i in 0..10 {
        let next =
            if i < 9 { format!("<include filename=\"f{}.xml\"/>", i + 1) } else { "<bsdf type=\"diffuse\"/>".into() };
        files.push((format!("f{i}.xml"), format!("<scene version=\"3.0.0\">{}</scene>", next.repeat(8))));
    }
    let refs: Vec<(&str, &str)> = files.iter().map(|(a, b)| (a.as_str(), b.as_str())).collect();
    let e = error_of(&refs, &[]);
    assert!(e.contains("the scene has more than 2097152 elements"), "{e}");
}

#[test]
fn ldrfilm_tone_maps_its_8_bit_output() {
    let film = |params: &str| {
        format!(
            r#"<scene version="0.6.0"><sensor type="perspective"><float name="fov" value="40"/><film type="ldrfilm">
            <integer name="width" value="4"/><integer name="height" value="2"/>{params}</film></sensor></scene>"#
        )
    };
    let loaded = load_files(
        &[("scene.xml", &film(r#"<float name="gamma" value="2.2"/><float name="exposure" value="1"/>"#))],
        &[],
    );
    let t = loaded.scene.film.ldr.expect("an ldrfilm");
    assert_eq!(loaded.scene.film.file_extension, "png");
    // 2^1 · 0.25 = 0.5, then 0.5^(1/2.2).
    assert!((t.apply(0.25) - 0.5f32.powf(1.0 / 2.2)).abs() < 1e-6);
    let srgb = load_files(&[("scene.xml", &film(r#"<string name="fileFormat" value="jpeg"/>"#))], &[]);
    assert_eq!(srgb.scene.film.file_extension, "jpg");
    assert_eq!(srgb.scene.film.ldr.unwrap().apply(0.5), foton::image::linear_to_srgb(0.5));
    for (params, want) in [
        (r#"<string name="tonemapMethod" value="reinhard"/>"#, "tonemap_method 'reinhard' is not supported"),
        (r#"<boolean name="banner" value="true"/>"#, "'banner' is not drawn by foton (set it to false)"),
        (r#"<float name="gamma" value="0"/>"#, "must be positive or −1 (sRGB), not 0"),
        (r#"<string name="fileFormat" value="tga"/>"#, "unsupported file_format 'tga'"),
    ] {
        let e = error_of(&[("scene.xml", &film(params))], &[]);
        assert!(e.contains(want), "{params}: {e}");
    }
}

#[test]
fn samplers_by_name() {
    let scene = |ty: &str| {
        format!(
            r#"<scene version="3.0.0"><sensor type="perspective"><float name="fov" value="40"/><sampler type="{ty}"><integer name="sample_count" value="9"/></sampler></sensor></scene>"#
        )
    };
    for (ty, name) in [
        ("independent", "independent"),
        ("stratified", "stratified"),
        ("ldsampler", "ldsampler"),
        ("sobol", "ldsampler"),
        ("halton", "halton"),
    ] {
        let loaded = load_files(&[("scene.xml", &scene(ty))], &[]);
        assert_eq!((loaded.scene.pixel_sampler.name(), loaded.scene.spp), (name, 9), "{ty}");
    }
    let none = load_files(
        &[(
            "scene.xml",
            r#"<scene version="3.0.0"><sensor type="perspective"><float name="fov" value="40"/></sensor></scene>"#,
        )],
        &[],
    );
    assert_eq!(none.scene.pixel_sampler.name(), "independent", "Mitsuba's default");
    let e = error_of(&[("scene.xml", &scene("multijitter"))], &[]);
    assert_eq!(e, "scene.xml:1:81: sampler plugin 'multijitter' is not supported");
}

#[test]
fn a_sensor_has_one_film_and_sampler_and_a_film_one_filter() {
    let sensor =
        |inner: &str| format!("  <sensor type=\"perspective\"><float name=\"fov\" value=\"40\"/>{inner}</sensor>");
    let e = error_in(&sensor("<film type=\"hdrfilm\"/>\n<film type=\"hdrfilm\"/>"));
    assert_eq!(e, "scene.xml:3:1: a sensor has one <film>");
    let e = error_in(&sensor("<sampler type=\"independent\"/>\n<sampler type=\"halton\"/>"));
    assert_eq!(e, "scene.xml:3:1: a sensor has one <sampler>");
    let e = error_in(&sensor("<film type=\"hdrfilm\"><rfilter type=\"box\"/>\n<rfilter type=\"tent\"/></film>"));
    assert_eq!(e, "scene.xml:3:1: a film has one <rfilter>");
    let e = error_in(&sensor("<film type=\"hdrfilm\"><rfilter type=\"mitchell\"/></film>"));
    assert!(e.ends_with("rfilter plugin 'mitchell' is not supported"), "{e}");
    let e = error_in(&sensor("<rfilter type=\"box\"/>"));
    assert!(e.ends_with("sensor 'perspective' cannot contain a <rfilter>"), "{e}");
}

/// `load_str` writes its text to a temporary file named after the name's last component only:
/// a name with directories, even an existing file's absolute path, leaves that file alone, and
/// messages still name it as given.
#[test]
fn load_str_never_writes_outside_its_temporary_directory() {
    let dir = std::env::temp_dir().join(format!("foton-load-str-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let victim = dir.join("scene.xml");
    std::fs::write(&victim, "keep me").unwrap();
    let name = victim.to_string_lossy().into_owned();
    let teapot = "<scene version=\"3.0.0\"><shape type=\"teapot\"/></scene>";
    let Err(e) = foton::mitsuba::load_str(teapot, &name, &HashMap::new()) else { panic!("a teapot is refused") };
    assert!(e.to_string().starts_with(&name), "{e}");
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "keep me");
    for odd in ["..", "/", "a/../.."] {
        assert!(foton::mitsuba::load_str("<scene version=\"3.0.0\"/>", odd, &HashMap::new()).is_ok(), "{odd}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
