//! Ray packets: every lane gives the answer of its ray traced alone, and the path tracer that
//! traces its paths in packets gives the estimates of the one that traces them one by one.

use crate::common::*;
use foton::geometry::{
    Accel, Hit, LANES, Layout, Ray, Shape, ShapeKind, TriangleMesh, WatertightRay, intersect_triangle, simd_packets,
};
use foton::integrator::{PathIntegrator, SampleIntegrator};
use foton::math::{Rgb, Vec2, Vec3, warp};
use foton::sampler::Sampler;

/// Incoherent rays from inside `accel`'s bounds; a third of them end at a random tmax.
fn random_rays(accel: &Accel, n: usize, seed: u64) -> Vec<Ray> {
    let b = accel.bounds();
    let mut s = Sampler::new(seed, 0, 0);
    (0..n)
        .map(|_| {
            let u = Vec3::new(s.next_1d(), s.next_1d(), s.next_1d());
            let mut ray =
                Ray::new(b.min + (b.max - b.min) * (0.05 + 0.9 * u), warp::square_to_uniform_sphere(s.next_2d()));
            if s.next_1d() < 0.3 {
                ray.tmax = s.next_1d() * (b.max - b.min).length();
            }
            ray
        })
        .collect()
}

/// The distance at which `ray` meets triangle `prim` of mesh `shape` (tested alone), or `None`
/// for a miss or an analytic shape.
fn triangle_t(shapes: &[Shape], ray: &Ray, shape: u32, prim: u32) -> Option<f32> {
    let ShapeKind::Mesh(mesh) = &shapes[shape as usize].kind else { return None };
    let [p0, p1, p2] = mesh.triangle(prim as usize);
    intersect_triangle(&WatertightRay::new(ray), p0, p1, p2, ray.tmax).map(|h| h.t)
}

/// How many triangles of `shapes`, each tested alone, `ray` meets at bitwise the distance of
/// its closest hit: 2 or more is a tie (an edge two triangles share).
fn primitives_at_closest_hit(shapes: &[Shape], accel: &Accel, ray: &Ray) -> usize {
    let Some(hit) = accel.intersect(shapes, ray) else { return 0 };
    let mut count = 0;
    for (i, shape) in shapes.iter().enumerate() {
        if let ShapeKind::Mesh(mesh) = &shape.kind {
            count += (0..mesh.indices.len() as u32)
                .filter(|&k| triangle_t(shapes, ray, i as u32, k).is_some_and(|t| t.to_bits() == hit.t.to_bits()))
                .count();
        }
    }
    count
}

/// Traces `rays` in packets of 1, 2, … LANES rays (cycling) and checks each lane against the
/// ray traced alone: the same hit or miss at bitwise the same distance, and the same answer to
/// "is it blocked". Returns how many hits were on another primitive at that same distance (a
/// tie, e.g. at an edge two triangles share); each must be an exact tie: both primitives,
/// tested alone, meet the ray at that distance.
fn check_packets(shapes: &[Shape], accel: &Accel, rays: &[Ray]) -> usize {
    let (mut start, mut size, mut ties) = (0, 1, 0);
    while start < rays.len() {
        let group = &rays[start..(start + size).min(rays.len())];
        let mut hits = vec![None::<Hit>; group.len()];
        accel.intersect_packet(shapes, group, &mut hits);
        for (k, (ray, hit)) in group.iter().zip(&hits).enumerate() {
            let one = accel.intersect(shapes, ray);
            match (one, hit) {
                (None, None) => {}
                (Some(a), Some(b)) => {
                    assert_eq!(a.t.to_bits(), b.t.to_bits(), "ray {}: t {} alone, {} in a packet", start + k, a.t, b.t);
                    if a.slot == b.slot {
                        assert_eq!((a.shape, a.prim, a.b), (b.shape, b.prim, b.b), "ray {}", start + k);
                    } else {
                        ties += 1;
                        for h in [a, *b] {
                            let t = triangle_t(shapes, ray, h.shape, h.prim);
                            assert_eq!(t.map(f32::to_bits), Some(a.t.to_bits()), "ray {}: not a tie: {h:?}", start + k);
                        }
                    }
                }
                (a, b) => panic!("ray {}: {a:?} alone, {b:?} in a packet", start + k),
            }
        }
        assert_eq!(
            accel.occluded_packet(shapes, group),
            accel.occluded_one_at_a_time(shapes, group),
            "shadow rays {start}..{}",
            start + group.len()
        );
        start += group.len();
        size = size % LANES + 1;
    }
    ties
}

#[test]
fn every_lane_finds_the_hit_of_its_ray_alone() {
    eprintln!("packets in SIMD: {} ({:?})", simd_packets(), foton::simd::level());
    // Meshes and analytic spheres (cornell-spheres), boxes of many triangles (cornell-diffuse).
    for name in ["cornell-spheres", "cornell-diffuse"] {
        let scene = load(&test_scene(name).join("scene.xml"), &[]).scene;
        let mut rays = random_rays(&scene.accel, 40_000, 1);
        // Directions along the axes and diagonals, with ±0 components: ties for the dominant
        // axis of the watertight test and zero slopes in the slab test.
        let c = std::f32::consts::FRAC_1_SQRT_2;
        let awkward = [
            Vec3::X,
            -Vec3::Y,
            Vec3::new(0.0, -0.0, 1.0),
            Vec3::new(-0.0, 0.0, -1.0),
            Vec3::new(c, -c, 0.0),
            Vec3::new(-c, 0.0, c),
            Vec3::new(0.0, c, c),
            Vec3::splat(1.0 / 3f32.sqrt()),
            Vec3::new(-1.0, 1.0, -1.0) / 3f32.sqrt(),
        ];
        for (k, r) in rays.iter_mut().enumerate().step_by(3) {
            r.d = awkward[k % awkward.len()];
        }
        let ties = check_packets(&scene.shapes, &scene.accel, &rays);
        eprintln!("{name}: {ties} of {} hits on another primitive at the same distance", rays.len());
        assert!(ties < rays.len() / 200, "{ties} ties: too many to be ties");
    }
}

#[test]
fn packets_find_the_hits_of_grazing_rays_on_spheres() {
    // Rays that pass a sphere's centre at distances just inside and just outside its radius
    // (within 10⁻⁷ to 10⁻² of it), from near and far, on spheres small, unit and large: the
    // packets (which drop, in f32, lanes that certainly miss a sphere) hit and miss exactly
    // where one ray at a time does (its test in f64).
    let mut s = Sampler::new(17, 0, 0);
    for (center, radius) in [(Vec3::new(0.3, -0.2, 0.1), 1e-3), (Vec3::ZERO, 1.0), (Vec3::new(5e3, 0.0, -2e3), 3e4)] {
        let shapes = vec![Shape::new(ShapeKind::Sphere { center, radius }, 0, None, false)];
        let accel = Accel::build(&shapes);
        let mut rays = Vec::new();
        for k in 0..4096 {
            let d = warp::square_to_uniform_sphere(s.next_2d());
            // A unit vector across d, and the ray's closest approach to the centre along it.
            let across = d.cross(warp::square_to_uniform_sphere(s.next_2d())).normalize();
            let offset = [1e-7, 1e-6, 1e-5, 1e-3, 1e-2][k % 5] * if k % 2 == 0 { 1.0 } else { -1.0 };
            let closest = center + across * (radius * (1.0 + offset));
            let back = radius * [1.5, 4.0, 50.0][k % 3];
            rays.push(Ray::new(closest - d * back, d));
        }
        check_packets(&shapes, &accel, &rays);
        let hits = rays.iter().filter(|r| accel.intersect(&shapes, r).is_some()).count();
        assert!(hits > 0 && hits < rays.len(), "radius {radius}: {hits} of {} grazing rays hit", rays.len());
    }
}

/// Two triangles over the unit square at z = 0.
fn unit_quad() -> TriangleMesh {
    TriangleMesh {
        positions: vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y],
        indices: vec![[0, 1, 2], [0, 2, 3]],
        ..Default::default()
    }
}

#[test]
fn packets_on_a_tree_of_one_leaf_and_on_a_large_mesh() {
    // Two triangles: the tree is a single leaf.
    let quad = unit_quad();
    // A bumpy sphere of 20 000 triangles, whose rays start inside and outside.
    let sphere = meshes::bumpy_sphere(20_000);
    for (mesh, scale) in [(quad, 3.0), (sphere, 1.5)] {
        let shapes = vec![Shape::new(ShapeKind::Mesh(mesh), 0, None, false)];
        for layout in [Layout::Exact, Layout::Quantised] {
            let accel = Accel::build_with(&shapes, layout);
            let mut rays = random_rays(&accel, 20_000, 2);
            for r in &mut rays {
                r.o *= scale;
            }
            let ties = check_packets(&shapes, &accel, &rays);
            assert!(ties < rays.len() / 200, "{layout:?}: {ties} ties");
        }
    }
}

#[test]
fn packets_are_watertight_at_shared_edges() {
    // A flat 32 × 32 grid of quads; rays aimed at its vertices and edge midpoints from above,
    // sixteen to a packet: none may slip through.
    let n = 32u32;
    let mut mesh = TriangleMesh::default();
    for j in 0..=n {
        for i in 0..=n {
            mesh.positions.push(Vec3::new(i as f32 / n as f32, j as f32 / n as f32, 0.0));
        }
    }
    let v = |i: u32, j: u32| j * (n + 1) + i;
    for j in 0..n {
        for i in 0..n {
            mesh.indices.extend([[v(i, j), v(i + 1, j), v(i + 1, j + 1)], [v(i, j), v(i + 1, j + 1), v(i, j + 1)]]);
        }
    }
    let shapes = vec![Shape::new(ShapeKind::Mesh(mesh), 0, None, false)];
    let mut s = Sampler::new(3, 0, 0);
    let mut rays = Vec::new();
    for j in 1..2 * n {
        for i in 1..2 * n {
            let target = Vec3::new(i as f32 / (2 * n) as f32, j as f32 / (2 * n) as f32, 0.0);
            let d = warp::square_to_uniform_cone(s.next_2d(), 0.5);
            rays.push(Ray::new(target + d * 2.0, -d));
        }
    }
    for layout in [Layout::Exact, Layout::Quantised] {
        let accel = Accel::build_with(&shapes, layout);
        let mut missed = 0;
        for group in rays.chunks(LANES) {
            let mut hits = vec![None; group.len()];
            accel.intersect_packet(&shapes, group, &mut hits);
            missed += hits.iter().filter(|h| h.is_none()).count();
            missed += (accel.occluded_packet(&shapes, group) ^ ((1u32 << group.len()) - 1)).count_ones() as usize;
        }
        assert_eq!(missed, 0, "{layout:?}: {missed} of {} rays slipped through shared edges or vertices", rays.len());
    }
}

/// cornell-diffuse with textured walls written to `dir`: the white BSDF a checkerboard, the
/// green one two-sided with a 4 × 2 bitmap on its front, so that the lanes look textures up.
fn textured_box_scene(dir: &std::path::Path) -> std::path::PathBuf {
    let img = image::RgbImage::from_fn(4, 2, |x, y| image::Rgb([40 + 50 * x as u8, 200 - 90 * y as u8, 120]));
    img.save(dir.join("wall.png")).unwrap();
    let xml = std::fs::read_to_string(test_scene("cornell-diffuse").join("scene.xml")).unwrap();
    let white = r#"<bsdf type="diffuse" id="white">
        <rgb name="reflectance" value="0.75, 0.75, 0.75"/>
    </bsdf>"#;
    let green = r#"<bsdf type="diffuse" id="green">
        <rgb name="reflectance" value="0.15, 0.75, 0.15"/>
    </bsdf>"#;
    assert!(xml.contains(white) && xml.contains(green), "cornell-diffuse's BSDFs");
    let checker = r#"<bsdf type="diffuse" id="white"><texture type="checkerboard" name="reflectance">
        <rgb name="color0" value="0.8, 0.7, 0.6"/><rgb name="color1" value="0.1, 0.2, 0.3"/>
        <transform name="to_uv"><scale x="5" y="3"/></transform></texture></bsdf>"#;
    let bitmap = r#"<bsdf type="twosided" id="green"><bsdf type="diffuse">
        <texture type="bitmap" name="reflectance"><string name="filename" value="wall.png"/></texture>
        </bsdf><bsdf type="diffuse"><rgb name="reflectance" value="0.15, 0.75, 0.15"/></bsdf></bsdf>"#;
    let path = dir.join("textured-box.xml");
    std::fs::write(&path, xml.replace(white, checker).replace(green, bitmap)).unwrap();
    path
}

/// The `<shape>` element of `xml` that starts with `opening`, through its `</shape>`.
fn shape_block<'a>(xml: &'a str, opening: &str) -> &'a str {
    let start = xml.find(opening).unwrap_or_else(|| panic!("no {opening}"));
    let end = "</shape>";
    &xml[start..start + xml[start..].find(end).unwrap() + end.len()]
}

/// A test scene with its glass sphere turned into a tilted glass cube (a mesh, so that its
/// bounces run in the lanes) whose transmission is tinted, and a thin glass pane with a tinted
/// reflection beside it, written to `dir`: cornell-spheres
/// (lit by one emitting mesh, the lanes draw) or caustic-point-floor (a point light, sampled
/// beside the lanes; the camera sees the cube only through the floor's bounces). With `rough`
/// the cube is rough glass (GGX, α 0.2) with a tinted reflection too.
fn glass_cube_scene(dir: &std::path::Path, name: &str, rough: bool) -> std::path::PathBuf {
    let xml = std::fs::read_to_string(test_scene(name).join("scene.xml")).unwrap();
    let sphere = shape_block(&xml, r#"<shape type="sphere" id="glasssphere">"#);
    let center = if name == "cornell-spheres" { r#"x="0.42" y="0.4" z="0.3""# } else { r#"x="0" y="1" z="0""# };
    let glass = if rough {
        r#"<bsdf type="roughdielectric">
            <string name="distribution" value="ggx"/><float name="alpha" value="0.2"/>
            <float name="int_ior" value="1.5"/>
            <rgb name="specular_reflectance" value="1, 0.9, 0.8"/>
            <rgb name="specular_transmittance" value="0.9, 0.95, 1"/>
        </bsdf>"#
    } else {
        r#"<bsdf type="dielectric">
            <float name="int_ior" value="1.5"/>
            <rgb name="specular_transmittance" value="0.9, 0.95, 1"/>
        </bsdf>"#
    };
    let cube = format!(
        r#"<shape type="cube" id="glasscube">
        <transform name="to_world">
            <scale value="0.3"/><rotate y="1" angle="35"/><rotate x="1" angle="20"/>
            <translate {center}/>
        </transform>
        {glass}
    </shape>
    <shape type="rectangle" id="pane">
        <transform name="to_world">
            <scale value="0.3"/><rotate y="1" angle="-30"/><translate x="-0.4" y="0.5" z="0.3"/>
        </transform>
        <bsdf type="thindielectric">
            <float name="int_ior" value="1.6"/>
            <rgb name="specular_reflectance" value="1, 0.8, 0.6"/>
        </bsdf>
    </shape>"#
    );
    let path = dir.join(format!("{}-cube-{name}.xml", if rough { "rough-glass" } else { "glass" }));
    std::fs::write(&path, xml.replace(sphere, &cube)).unwrap();
    path
}

/// cornell-diffuse lit by two sphere lights instead of its square one, written to `dir`: a
/// small one near the ceiling and a larger one that the floor and walls see from near.
fn sphere_lights_scene(dir: &std::path::Path) -> std::path::PathBuf {
    let xml = std::fs::read_to_string(test_scene("cornell-diffuse").join("scene.xml")).unwrap();
    let square = shape_block(&xml, r#"<shape type="rectangle" id="light">"#);
    let spheres = r#"<shape type="sphere" id="small">
        <point name="center" x="-0.3" y="1.8" z="0"/><float name="radius" value="0.08"/>
        <ref id="black"/><emitter type="area"><rgb name="radiance" value="40, 35, 30"/></emitter>
    </shape>
    <shape type="sphere" id="large">
        <point name="center" x="0.5" y="0.5" z="-0.4"/><float name="radius" value="0.3"/>
        <ref id="black"/><emitter type="area"><rgb name="radiance" value="2, 3, 4"/></emitter>
    </shape>"#;
    let path = dir.join("sphere-lights.xml");
    std::fs::write(&path, xml.replace(square, spheres)).unwrap();
    path
}

/// cornell-diffuse with rough metals and plastics, written to `dir`: the tall box a two-sided
/// Beckmann gold, the short box a one-sided GGX conductor of given η and k with a checkered
/// specular reflectance and a checkered roughness (black from inside), the back wall a nearly smooth two-sided GGX mirror whose normal is flipped (the
/// room sees its back side), the floor a checkered two-sided plastic, flipped as well, the
/// left wall a red one-sided one, the right wall a checkered Beckmann rough plastic and the
/// ceiling a two-sided GGX one, flipped; with
/// `point`, lit by a point light instead of the square (sampled beside the lanes).
fn rough_metal_scene(dir: &std::path::Path, point: bool) -> std::path::PathBuf {
    let xml = std::fs::read_to_string(test_scene("cornell-diffuse").join("scene.xml")).unwrap();
    let mut out = xml.clone();
    for (id, bsdf) in [
        (
            "tallbox",
            r#"<bsdf type="twosided"><bsdf type="roughconductor">
            <float name="alpha" value="0.15"/><string name="material" value="Au"/>
        </bsdf></bsdf>"#,
        ),
        (
            "shortbox",
            r#"<bsdf type="roughconductor">
            <string name="distribution" value="ggx"/>
            <texture type="checkerboard" name="alpha">
                <rgb name="color0" value="0.3"/><rgb name="color1" value="0.08"/>
            </texture>
            <rgb name="eta" value="0.2, 0.9, 1.1"/><rgb name="k" value="3.9, 2.4, 2.1"/>
            <texture type="checkerboard" name="specular_reflectance">
                <rgb name="color0" value="0.9, 0.8, 0.7"/><rgb name="color1" value="0.5, 0.6, 0.9"/>
            </texture>
        </bsdf>"#,
        ),
        (
            "back",
            r#"<bsdf type="twosided"><bsdf type="roughconductor">
            <string name="distribution" value="ggx"/><float name="alpha" value="0.02"/>
        </bsdf></bsdf>"#,
        ),
        (
            "floor",
            r#"<bsdf type="twosided"><bsdf type="plastic">
            <texture type="checkerboard" name="diffuse_reflectance">
                <rgb name="color0" value="0.7, 0.7, 0.65"/><rgb name="color1" value="0.2, 0.3, 0.4"/>
            </texture>
        </bsdf></bsdf>"#,
        ),
        (
            "right",
            r#"<bsdf type="roughplastic">
            <float name="alpha" value="0.2"/>
            <texture type="checkerboard" name="diffuse_reflectance">
                <rgb name="color0" value="0.1, 0.6, 0.1"/><rgb name="color1" value="0.6, 0.6, 0.5"/>
            </texture>
        </bsdf>"#,
        ),
        (
            "ceiling",
            r#"<bsdf type="twosided"><bsdf type="roughplastic">
            <string name="distribution" value="ggx"/><float name="alpha" value="0.1"/>
            <rgb name="diffuse_reflectance" value="0.7"/><float name="int_ior" value="1.6"/>
        </bsdf></bsdf>"#,
        ),
        (
            "left",
            r#"<bsdf type="plastic">
            <rgb name="diffuse_reflectance" value="0.8, 0.1, 0.1"/><float name="int_ior" value="1.9"/>
            <boolean name="nonlinear" value="true"/>
        </bsdf>"#,
        ),
    ] {
        let kind = if ["tallbox", "shortbox"].contains(&id) { "cube" } else { "rectangle" };
        let block = shape_block(&xml, &format!(r#"<shape type="{kind}" id="{id}">"#));
        let flip = if ["back", "floor", "ceiling"].contains(&id) {
            r#"<boolean name="flip_normals" value="true"/>"#
        } else {
            ""
        };
        let bsdf = format!("{bsdf}{flip}");
        let replaced = block
            .replace(r#"<ref id="white"/>"#, &bsdf)
            .replace(r#"<ref id="red"/>"#, &bsdf)
            .replace(r#"<ref id="green"/>"#, &bsdf);
        assert_ne!(replaced, block, "{id}'s BSDF");
        out = out.replace(block, &replaced);
    }
    if point {
        let light = r#"<emitter type="point">
        <point name="position" x="0.1" y="1.8" z="0.2"/><rgb name="intensity" value="4, 4, 3.5"/>
    </emitter>"#;
        out = out.replace(shape_block(&xml, r#"<shape type="rectangle" id="light">"#), light);
    }
    let path = dir.join(if point { "rough-metal-point.xml" } else { "rough-metal.xml" });
    std::fs::write(&path, out).unwrap();
    path
}

/// `li` and `li_batch` on the same camera rays (every 4th pixel) and random numbers: how many
/// estimates differ in any bit, how many of those differ without a tie at the camera ray's
/// first hit, and the sums of both.
fn batch_against_alone(scene: &foton::scene::Scene, path: &PathIntegrator) -> (usize, usize, usize, f64, f64) {
    let (w, h) = (scene.film.width, scene.film.height);
    let mut rays = Vec::new();
    let mut samplers = Vec::new();
    for y in (0..h).step_by(4) {
        for x in (0..w).step_by(4) {
            let pixel = u64::from(y) * u64::from(w) + u64::from(x);
            rays.push(scene.camera.ray(Vec2::new(x as f32 + 0.5, y as f32 + 0.5)));
            samplers.push(Sampler::new(9, pixel, 0));
        }
    }
    let alone: Vec<Rgb> = rays.iter().zip(samplers.clone()).map(|(r, mut s)| path.li(scene, r, &mut s)).collect();
    let mut batch = vec![Rgb::ZERO; rays.len()];
    path.li_batch(scene, &rays, &mut samplers, &mut batch);
    let differing: Vec<usize> = (0..rays.len())
        .filter(|&k| alone[k].to_array().map(f32::to_bits) != batch[k].to_array().map(f32::to_bits))
        .collect();
    let untied =
        differing.iter().filter(|&&k| primitives_at_closest_hit(&scene.shapes, &scene.accel, &rays[k]) < 2).count();
    let sum = |l: &[Rgb]| l.iter().map(|l| f64::from(l.mean())).sum::<f64>();
    (differing.len(), untied, rays.len(), sum(&alone), sum(&batch))
}

#[test]
fn the_path_tracer_in_packets_gives_the_estimates_of_one_path_at_a_time() {
    // The same estimator, so bitwise the same radiance except where a tie between two
    // primitives at the same distance (see above) shades the other one. Between them the
    // scenes have Lambertian bounces (in the lanes of `integrator::lanes`) on flat meshes and
    // on meshes with vertex normals (shading-normals; mitsuba-cbox, whose light has them too),
    // textured Lambertian walls (textured-box: a checkerboard, and a bitmap on the front of a
    // two-sided BSDF) lit by emitting meshes (with flipped normals in furnace-cube; each the only light, so the
    // lanes draw the random numbers and pick the triangle themselves) and by point lights
    // (sampled one path at a time beside the lanes), mirror meshes (in the lanes too, in
    // mirror-caustic), glass meshes (in the lanes, glass-cube lit by an emitting mesh and
    // glass-cube-point by a point light: reflected and refracted, inside and out, with a
    // tinted transmission; a thin pane beside it; rough in rough-glass and rough-glass-point),
    // glass spheres (one path at a time), rough
    // conductors and plastics (in the lanes: rough-metal, Beckmann and GGX, one- and two-sided,
    // lit by an emitting mesh or, in rough-metal-point, by a point light;
    // the plates of bitterli-veach-mis; mitsuba-matpreview's plastic under an environment
    // map, sampled beside the lanes), and sphere lights (sphere-lights, bitterli-veach-mis: drawn over
    // their cones in the lanes).
    let mut scenes: Vec<_> = [
        "cornell-spheres",
        "cornell-diffuse",
        "furnace-cube",
        "caustic-point-floor",
        "shading-normals",
        "mirror-caustic",
    ]
    .map(|name| (name, test_scene(name).join("scene.xml")))
    .into();
    scenes.extend(shared_scene("mitsuba-cbox").map(|dir| ("mitsuba-cbox", dir.join("cbox.xml"))));
    let dir = std::env::temp_dir().join(format!("foton-batch-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    scenes.push(("textured-box", textured_box_scene(&dir)));
    scenes.push(("glass-cube", glass_cube_scene(&dir, "cornell-spheres", false)));
    scenes.push(("glass-cube-point", glass_cube_scene(&dir, "caustic-point-floor", false)));
    scenes.push(("rough-glass", glass_cube_scene(&dir, "cornell-spheres", true)));
    scenes.push(("rough-glass-point", glass_cube_scene(&dir, "caustic-point-floor", true)));
    scenes.push(("sphere-lights", sphere_lights_scene(&dir)));
    scenes.push(("rough-metal", rough_metal_scene(&dir, false)));
    scenes.push(("rough-metal-point", rough_metal_scene(&dir, true)));
    scenes.extend(shared_scene("bitterli-veach-mis").map(|dir| ("bitterli-veach-mis", dir.join("scene.xml"))));
    scenes.extend(shared_scene("mitsuba-matpreview").map(|dir| ("mitsuba-matpreview", dir.join("matpreview.xml"))));
    // Once more after the others: the lanes' buffers live on in the thread, and nothing the
    // scenes before left in them may leak into one whose light the kernels draw themselves.
    scenes.push(("cornell-diffuse again", test_scene("cornell-diffuse").join("scene.xml")));
    for (name, file) in scenes {
        let loaded = load(&file, &[]);
        // shading-normals is a photonmapper scene: the path tracer with its defaults there.
        let path = if loaded.integrator.plugin == "path" {
            PathIntegrator::from_props(&loaded.integrator).unwrap()
        } else {
            PathIntegrator { mc: foton::integrator::MonteCarlo::default(), strict_normals: false }
        };
        let (differ, untied, n, sa, sb) = batch_against_alone(&loaded.scene, &path);
        eprintln!(
            "{name}: {differ} of {n} estimates differ ({untied} without a tie at the first hit); sums {sa} and {sb}"
        );
        assert!(differ * 200 < n, "{name}: {differ} estimates differ");
        assert_eq!(untied, 0, "{name}: {untied} estimates differ where the camera ray's first hit is no tie");
        assert!(sa > 0.0 && (sa - sb).abs() < 1e-3 * sa, "{name}");
    }
}

/// The SIMD kernels (ray packets, the path tracer's Lambertian lanes, the camera samples,
/// photon emission and photons' Lambertian bounces) give bitwise the images of the scalar code
/// at every level this CPU has: each scene is rendered by the binary at each level
/// (`FOTON_SIMD`), each run must report the level it was asked for, and the PFM files must be
/// the same bytes. With one level only there is nothing to compare, and the test says so.
#[test]
fn every_simd_level_renders_the_same_image() {
    use foton::simd::{Level, detected};
    let levels: Vec<&str> =
        [Level::Scalar, Level::Avx2, Level::Avx512].into_iter().filter(|&l| l <= detected()).map(Level::name).collect();
    eprintln!("levels here: {levels:?}");
    if levels.len() < 2 {
        skip(&format!("every_simd_level_renders_the_same_image: this CPU has only {levels:?}"));
        return;
    }
    let dir = std::env::temp_dir().join(format!("foton-simd-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let big_light = big_light_scene(&dir);
    let textured = textured_box_scene(&dir);
    let glass = glass_cube_scene(&dir, "cornell-spheres", false);
    let rough_glass = glass_cube_scene(&dir, "cornell-spheres", true);
    let spheres = sphere_lights_scene(&dir);
    let rough = rough_metal_scene(&dir, false);
    let renders: [(&str, &[&str]); 13] = [
        ("cornell-diffuse", &["--spp", "4"]),
        ("mirror-caustic", &["--spp", "4", "--integrator", "path"]),
        ("cornell-spheres", &["--spp", "1", "--integrator", "photonmapper", "-p", "globalPhotons=50000"]),
        ("shading-normals", &["--spp", "2", "--integrator", "path"]),
        ("furnace-cube", &["--spp", "2"]),
        ("caustic-point-floor", &["--spp", "1", "--integrator", "photonmapper"]),
        ("big-light", &["--spp", "4", "--integrator", "path"]),
        ("big-light", &["--spp", "1", "--integrator", "photonmapper", "-p", "globalPhotons=50000"]),
        ("textured-box", &["--spp", "4", "--integrator", "path"]),
        ("glass-cube", &["--spp", "4", "--integrator", "path"]),
        ("rough-glass", &["--spp", "4", "--integrator", "path"]),
        ("sphere-lights", &["--spp", "4", "--integrator", "path"]),
        ("rough-metal", &["--spp", "4"]),
    ];
    for (name, args) in renders {
        let scene = match name {
            "big-light" => big_light.clone(),
            "textured-box" => textured.clone(),
            "glass-cube" => glass.clone(),
            "rough-glass" => rough_glass.clone(),
            "sphere-lights" => spheres.clone(),
            "rough-metal" => rough.clone(),
            _ => test_scene(name).join("scene.xml"),
        };
        let mut images = Vec::new();
        for level in &levels {
            let out = dir.join(format!("{name}-{level}.pfm"));
            // Not quiet: `render` names the SIMD level it runs at (stderr is not a terminal here,
            // so no progress bar is drawn).
            let run = std::process::Command::new(env!("CARGO_BIN_EXE_foton"))
                .arg("render")
                .args(args)
                .arg(&scene)
                .arg("-o")
                .arg(&out)
                .env("FOTON_SIMD", level)
                .output()
                .unwrap();
            let stderr = String::from_utf8_lossy(&run.stderr);
            assert!(run.status.success(), "{name} at {level}: {stderr}");
            assert!(stderr.contains(&format!("; SIMD: {level}\n")), "{name}: asked for {level}, ran at: {stderr}");
            images.push(std::fs::read(&out).unwrap());
        }
        for (level, image) in levels.iter().zip(&images) {
            assert!(image == &images[0], "{name}: the image at {level} differs from the one at {}", levels[0]);
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// cornell-diffuse with its light made an emitting mesh of 128 triangles of unequal areas
/// whose vertex normals lean away from the geometric normal (written into `dir`): the light
/// the lanes sample by a binary search of its CDF and gathers of its triangles.
fn big_light_scene(dir: &std::path::Path) -> std::path::PathBuf {
    let (n, mut obj) = (8, String::new());
    // An 8 × 8 grid over the light's square (y = 1.98, |x|, |z| ≤ 0.25), its columns spaced
    // unevenly, facing down.
    let coord = |i: usize| -0.25 + 0.5 * (i as f32 / n as f32).powf(1.3);
    for j in 0..=n {
        for i in 0..=n {
            obj += &format!("v {} 1.98 {}\n", coord(i), coord(j));
            obj += &format!("vn {} -1 {}\n", 0.3 * coord(i), -0.2 * coord(j));
        }
    }
    for j in 0..n {
        for i in 0..n {
            let k = |a: usize, b: usize| 1 + b * (n + 1) + a;
            let (v0, v1, v2, v3) = (k(i, j), k(i + 1, j), k(i + 1, j + 1), k(i, j + 1));
            obj += &format!("f {v0}//{v0} {v1}//{v1} {v2}//{v2}\nf {v0}//{v0} {v2}//{v2} {v3}//{v3}\n");
        }
    }
    std::fs::write(dir.join("light.obj"), obj).unwrap();
    let xml = std::fs::read_to_string(test_scene("cornell-diffuse").join("scene.xml")).unwrap();
    let start = xml.find(r#"<shape type="rectangle" id="light">"#).expect("the scene's light");
    let end = start + xml[start..].find("</shape>").unwrap() + "</shape>".len();
    let light = r#"<shape type="obj"><string name="filename" value="light.obj"/><ref id="black"/>
        <emitter type="area"><rgb name="radiance" value="20, 20, 20"/></emitter></shape>"#;
    let path = dir.join("big-light.xml");
    std::fs::write(&path, format!("{}{light}{}", &xml[..start], &xml[end..])).unwrap();
    path
}

#[test]
fn integrators_trace_incoherent_rays_of_big_trees_one_at_a_time() {
    // A 20 000-triangle sphere (beyond the packets' size for incoherent rays) and two
    // triangles (within it): incoherent rays give the hits of one ray at a time in the first,
    // of packets in the second; coherent rays those of packets in both. The rays aim at
    // vertices, where several triangles meet the ray at the same distance and packets, which
    // visit leaves in another order, report some of them on other triangles than single rays.
    let quad = unit_quad();
    for (mesh, big) in [(meshes::bumpy_sphere(20_000), true), (quad, false)] {
        let shapes = vec![Shape::new(ShapeKind::Mesh(mesh), 0, None, false)];
        let accel = Accel::build(&shapes);
        let ShapeKind::Mesh(mesh) = &shapes[0].kind else { unreachable!() };
        let mut s = Sampler::new(5, 0, 0);
        let rays: Vec<Ray> = (0..4096)
            .map(|k| {
                let o = (Vec3::new(s.next_1d(), s.next_1d(), s.next_1d()) - 0.5) * 0.8;
                Ray::new(o, (mesh.positions[k % mesh.positions.len()] - o).normalize())
            })
            .collect();
        let mut differ = 0;
        for group in rays.chunks(LANES) {
            let (mut packet, mut chosen) = (vec![None::<Hit>; group.len()], vec![None::<Hit>; group.len()]);
            accel.intersect_packet(&shapes, group, &mut packet);
            let alone: Vec<Option<Hit>> = group.iter().map(|r| accel.intersect(&shapes, r)).collect();
            let key = |h: &Option<Hit>| h.map(|h| (h.t.to_bits(), h.slot));
            differ += packet.iter().zip(&alone).filter(|(p, a)| key(p) != key(a)).count();
            for coherent in [false, true] {
                accel.intersect_rays(&shapes, group, &mut chosen, coherent);
                let expected = if big && !coherent { &alone } else { &packet };
                assert_eq!(chosen.iter().map(key).collect::<Vec<_>>(), expected.iter().map(key).collect::<Vec<_>>());
                assert_eq!(accel.occluded_rays(&shapes, group, coherent), accel.occluded_packet(&shapes, group));
            }
        }
        assert!(!big || differ > 0, "no ray's packet hit differs from its single one: the test cannot tell them apart");
    }
}
