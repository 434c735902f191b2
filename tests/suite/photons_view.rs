//! `foton photons`: the photon-map view of tests/scenes/cornell-spheres (a glass and a mirror
//! sphere in a Cornell box), through the library and once through the binary.

use foton::image::Image;
use foton::integrator::{Maps, PhotonMapper};
use foton::math::{Rgb, Vec2};
use foton::mitsuba::{self, Loaded};
use foton::photon::view::{self, CAUSTIC_COLOUR, GLOBAL_COLOUR, MapChoice, ViewOptions};
use foton::scene::Scene;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

fn scene_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/scenes/cornell-spheres/scene.xml")
}

fn load() -> Loaded {
    mitsuba::load(&scene_path(), &HashMap::new()).unwrap_or_else(|e| panic!("{e}"))
}

fn mapper() -> PhotonMapper {
    PhotonMapper { global_photons: 20_000, caustic_photons: 20_000, precompute_irradiance: false, ..Default::default() }
}

/// The scene and its maps at seed 1, built once.
fn scene_and_maps() -> &'static (Scene, Maps) {
    static CELL: OnceLock<(Scene, Maps)> = OnceLock::new();
    CELL.get_or_init(|| {
        let scene = load().scene;
        let maps = mapper().build_maps(&scene, 1);
        (scene, maps)
    })
}

/// Black background and opaque dots: every pixel is black or exactly one map's colour.
fn plain(maps: MapChoice) -> ViewOptions {
    ViewOptions { maps, dot_size: 1, background: 0.0, opacity: Some(1.0) }
}

fn count_colour(img: &Image, c: Rgb) -> usize {
    img.data.iter().filter(|&&p| p == c).count()
}

#[test]
fn caustic_photons_concentrate_under_the_glass_sphere() {
    let (scene, maps) = scene_and_maps();
    let (w, h) = (scene.film.width as usize, scene.film.height as usize);
    let caustic = view::visible_photons(scene, &maps.caustic);
    assert!(caustic.len() > 1000, "only {} caustic photons visible", caustic.len());
    // Most lie on the lower half of the picture: the floor under the spheres, the lower walls.
    let lower = caustic.iter().filter(|p| p.y >= 0.5 * h as f32).count();
    assert!(lower * 2 > caustic.len(), "{lower} of {} caustic photons in the lower half", caustic.len());
    // The densest 16×16 block is the glass sphere's focus: low in the picture, right of centre.
    let blocks = |ps: &[Vec2]| {
        let mut n = vec![0usize; (w / 16) * (h / 16)];
        for p in ps {
            n[(p.y as usize / 16) * (w / 16) + p.x as usize / 16] += 1;
        }
        n
    };
    let n = blocks(&caustic);
    let (best, &most) = n.iter().enumerate().max_by_key(|&(_, c)| c).unwrap();
    let (bx, by) = (best % (w / 16), best / (w / 16));
    assert!(by * 16 >= h * 3 / 4 && bx * 16 >= w / 2, "densest caustic block at ({bx}, {by})");
    let mean = caustic.len() as f64 / n.len() as f64;
    assert!(most as f64 > 5.0 * mean, "densest block has {most} photons, mean {mean:.1}");
}

#[test]
fn global_photons_lie_on_the_walls() {
    let (scene, maps) = scene_and_maps();
    let (w, h) = (scene.film.width as f32, scene.film.height as f32);
    let global = view::visible_photons(scene, &maps.global);
    assert!(global.len() > 10_000, "only {} of {} global photons visible", global.len(), maps.global.len());
    // Left (red) wall, right (green) wall, back wall, ceiling: each gets a share.
    let count = |f: &dyn Fn(&Vec2) -> bool| global.iter().filter(|p| f(p)).count();
    let regions = [
        ("left wall", count(&|p| p.x < 0.12 * w && (0.3 * h..0.7 * h).contains(&p.y))),
        ("right wall", count(&|p| p.x > 0.88 * w && (0.3 * h..0.7 * h).contains(&p.y))),
        ("back wall", count(&|p| (0.3 * w..0.7 * w).contains(&p.x) && (0.25 * h..0.55 * h).contains(&p.y))),
        ("ceiling", count(&|p| (0.3 * w..0.7 * w).contains(&p.x) && p.y < 0.12 * h)),
    ];
    for (name, n) in regions {
        assert!(n > global.len() / 100, "{name}: {n} of {} global photons", global.len());
    }
    // And they are drawn in their colour there.
    let v = view::draw_photons(scene, maps, &plain(MapChoice::Global)).unwrap();
    let img = &v.image;
    let on_back_wall =
        (64..192).flat_map(|y| (80..176).map(move |x| (x, y))).filter(|&(x, y)| img.get(x, y) == GLOBAL_COLOUR);
    assert!(on_back_wall.count() > 500);
    assert_eq!(count_colour(img, CAUSTIC_COLOUR), 0, "--map global draws no caustic photon");
    assert_eq!((v.global_drawn, v.caustic_drawn), (global.len(), 0));
}

#[test]
fn picture_shows_both_maps() {
    let (scene, maps) = scene_and_maps();
    let v = view::draw_photons(scene, maps, &plain(MapChoice::Both)).unwrap();
    let (g, c) = (count_colour(&v.image, GLOBAL_COLOUR), count_colour(&v.image, CAUSTIC_COLOUR));
    let black = count_colour(&v.image, Rgb::ZERO);
    assert!(g > 2000 && c > 2000, "{g} global-coloured and {c} caustic-coloured pixels");
    assert_eq!(g + c + black, v.image.data.len(), "black background, opaque dots: nothing else");
    assert!(v.global_drawn > 0 && v.caustic_drawn > 0);
    // The default look: a dim scene underneath, nothing beyond [0, 1].
    let d = view::draw_photons(scene, maps, &ViewOptions::default()).unwrap();
    assert!(d.image.data.iter().all(|p| p.to_array().iter().all(|c| (0.0..=1.0).contains(c))));
    assert!(d.image.mean().luminance() > 0.05, "mean {:?}", d.image.mean());
    // A bigger dot covers more pixels.
    let big = view::draw_photons(scene, maps, &ViewOptions { dot_size: 3, ..plain(MapChoice::Both) }).unwrap();
    assert!(count_colour(&big.image, Rgb::ZERO) < black);
}

#[test]
fn projection_inverts_the_scene_camera() {
    let cam = &scene_and_maps().0.camera;
    for y in [0.5, 17.25, 128.0, 255.5] {
        for x in [0.5, 99.75, 200.0, 255.5] {
            let pos = Vec2::new(x, y);
            let ray = cam.ray(pos);
            for t in [1.0, 3.9, 6.0] {
                let q = cam.project(ray.at(t)).unwrap_or_else(|| panic!("{pos} t={t}: not projected"));
                assert!((q - pos).length() < 2e-3, "t={t}: {q} != {pos}");
            }
        }
    }
}

#[test]
fn deterministic_for_a_seed() {
    let scene = load().scene;
    let draw = |seed| {
        let maps = mapper().build_maps(&scene, seed);
        view::draw_photons(&scene, &maps, &ViewOptions::default()).unwrap().image
    };
    let a = draw(7);
    assert_eq!(a, draw(7), "same seed, same picture");
    assert_ne!(a, draw(8), "another seed, other photons");
}

#[test]
fn bad_view_options_are_errors() {
    let (scene, maps) = scene_and_maps();
    for opts in [
        ViewOptions { dot_size: 0, ..ViewOptions::default() },
        ViewOptions { background: -1.0, ..ViewOptions::default() },
        ViewOptions { opacity: Some(0.0), ..ViewOptions::default() },
        ViewOptions { opacity: Some(f32::NAN), ..ViewOptions::default() },
    ] {
        assert!(view::draw_photons(scene, maps, &opts).is_err(), "{opts:?}");
    }
}

fn foton(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_foton")).args(args).output().expect("running foton")
}

#[test]
fn binary_writes_the_picture() {
    let dir = std::env::temp_dir().join(format!("foton-photons-view-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("view.png");
    let scene = scene_path();
    let scene = scene.to_str().unwrap();
    let o = out.to_str().unwrap();
    let run = foton(&["photons", scene, "-o", o, "-p", "global_photons=5000", "-p", "caustic_photons=5000", "-t", "2"]);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stderr}");
    assert!(stderr.contains("global photons") && stderr.contains("caustic photons"), "{stderr}");
    let bytes = std::fs::read(&out).unwrap();
    assert!(bytes.starts_with(b"\x89PNG"), "not a PNG");
    // Bad input: an unknown parameter, a bad map name, a missing scene, a bad output type.
    for args in [
        vec!["photons", scene, "-o", o, "-p", "no_such_param=1"],
        vec!["photons", scene, "-o", o, "--map", "neither"],
        vec!["photons", "/nonexistent/scene.xml", "-o", o],
        vec!["photons", scene, "-o", "view.jpg"],
        vec!["photons", scene, "-o", o, "--dot-size", "0"],
    ] {
        let r = foton(&args);
        assert!(!r.status.success(), "{args:?} succeeded");
        assert!(!String::from_utf8_lossy(&r.stderr).contains("panicked"), "{args:?} panicked");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
