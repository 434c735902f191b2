//! Ray throughput of the BVH: incoherent rays against (a) the Cornell box of the tests, whose
//! paths look like a renderer's, and (b) a 1 M-triangle bumpy sphere.
//!
//! Run: `cargo bench --bench accel`. Throughput is reported per second of one core. The
//! "packets" cases trace the same rays sixteen at a time (`Accel::intersect_packet`), and the
//! camera cases trace a 256² image's primary rays in 4 × 4 pixel blocks, one packet each.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use foton::geometry::{Accel, Hit, LANES, Ray, Shape, ShapeKind};
use foton::math::{Vec2, Vec3, warp};
use foton::sampler::Sampler;
use std::hint::black_box;
use std::path::Path;

#[path = "../tests/suite/common/meshes.rs"]
mod meshes;
use meshes::bumpy_sphere;

/// Rays from random points inside the bounds in uniformly random directions.
fn incoherent_rays(accel: &Accel, n: usize) -> Vec<Ray> {
    let b = accel.bounds();
    let mut s = Sampler::new(1, 2, 3);
    (0..n)
        .map(|_| {
            let u = Vec3::new(s.next_1d(), s.next_1d(), s.next_1d());
            let o = b.min + (b.max - b.min) * (0.1 + 0.8 * u);
            Ray::new(o, warp::square_to_uniform_sphere(s.next_2d()))
        })
        .collect()
}

/// Closest hits of `rays` in packets; returns how many hit.
fn packet_hits(accel: &Accel, shapes: &[Shape], rays: &[Ray]) -> usize {
    let mut hits = [None::<Hit>; LANES];
    let mut n = 0;
    for c in rays.chunks(LANES) {
        accel.intersect_packet(shapes, black_box(c), &mut hits[..c.len()]);
        n += hits[..c.len()].iter().filter(|h| h.is_some()).count();
    }
    n
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("accel");
    let cornell = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/scenes/cornell-diffuse/scene.xml");
    let loaded = foton::mitsuba::load(&cornell, &Default::default()).expect("cornell-diffuse loads");
    let scene = loaded.scene;
    let rays = incoherent_rays(&scene.accel, 100_000);
    group.throughput(Throughput::Elements(rays.len() as u64));
    group.bench_function("cornell closest hit", |b| {
        b.iter(|| rays.iter().filter(|r| scene.accel.intersect(&scene.shapes, black_box(r)).is_some()).count())
    });
    group.bench_function("cornell any hit", |b| {
        b.iter(|| rays.iter().filter(|r| scene.accel.occluded(&scene.shapes, black_box(r))).count())
    });
    group
        .bench_function("cornell closest hit, packets", |b| b.iter(|| packet_hits(&scene.accel, &scene.shapes, &rays)));
    group.bench_function("cornell any hit, packets", |b| {
        b.iter(|| rays.chunks(LANES).map(|c| scene.accel.occluded_packet(&scene.shapes, c).count_ones()).sum::<u32>())
    });
    let camera: Vec<Ray> = (0..64 * 64 * 16)
        .map(|i| {
            let (block, j) = (i / 16, i % 16);
            let (x, y) = ((block % 64) * 4 + j % 4, (block / 64) * 4 + j / 4);
            scene.camera.ray(Vec2::new(x as f32 + 0.5, y as f32 + 0.5))
        })
        .collect();
    group.throughput(Throughput::Elements(camera.len() as u64));
    group.bench_function("cornell camera rays", |b| {
        b.iter(|| camera.iter().filter(|r| scene.accel.intersect(&scene.shapes, black_box(r)).is_some()).count())
    });
    group.bench_function("cornell camera rays, packets", |b| {
        b.iter(|| packet_hits(&scene.accel, &scene.shapes, &camera))
    });
    group.throughput(Throughput::Elements(rays.len() as u64));
    let shapes = vec![Shape::new(ShapeKind::Mesh(bumpy_sphere(1_000_000)), 0, None, false)];
    let accel = Accel::build(&shapes);
    let rays = incoherent_rays(&accel, 100_000);
    group.bench_function("1M triangles closest hit", |b| {
        b.iter(|| rays.iter().filter(|r| accel.intersect(&shapes, black_box(r)).is_some()).count())
    });
    group.bench_function("1M triangles closest hit, packets", |b| b.iter(|| packet_hits(&accel, &shapes, &rays)));
    group.finish();
    let mut build = c.benchmark_group("accel build");
    build.sample_size(10);
    build.bench_function("1M triangles", |b| b.iter(|| Accel::build(black_box(&shapes))));
    build.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
