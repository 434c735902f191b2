//! Photon tracing throughput against the BVH's own ray rate on the same scene.
//!
//! Run: `cargo bench --bench photons`. Both run on one core. "rays" of photon tracing are the
//! rays it casts (one per segment, plus the last one that escapes); the ratio of the two rates
//! is the share of a photon's time that its rays would take as plain rays. The rest goes to
//! emission, BSDF sampling, storage, and each ray waiting on the previous hit.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use foton::geometry::Ray;
use foton::math::{Vec3, warp};
use foton::photon::TraceSettings;
use foton::photon::trace::{light_distribution, trace_photon};
use foton::sampler::Sampler;
use std::hint::black_box;
use std::path::Path;

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("photons");
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/scenes/cornell-spheres/scene.xml");
    let scene = foton::mitsuba::load(&path, &Default::default()).expect("cornell-spheres loads").scene;
    let dist = light_distribution(&scene).expect("a light");
    let sphere = scene.bounds().bounding_sphere();
    let settings = TraceSettings { global: 0, caustic: 0, max_segments: 1024, rr_depth: 5, seed: 1 };
    let n = 20_000u64;
    let rays_per_batch: u64 = (0..n)
        .map(|i| {
            let mut s = Sampler::new(1, u64::MAX, i);
            u64::from(trace_photon(&scene, &dist, sphere, &settings, true, &mut s, |_, _| {}))
        })
        .sum();
    eprintln!("{n} photons cast {rays_per_batch} rays ({:.2} per photon)", rays_per_batch as f64 / n as f64);
    group.throughput(Throughput::Elements(rays_per_batch));
    group.bench_function("cornell-spheres photon tracing (rays)", |b| {
        b.iter(|| {
            let mut stored = 0usize;
            for i in 0..n {
                let mut s = Sampler::new(1, u64::MAX, i);
                trace_photon(&scene, &dist, sphere, &settings, true, &mut s, |p, _| {
                    stored += black_box(p).segments as usize
                });
            }
            stored
        })
    });
    // Incoherent rays from inside the box, with the surface interaction photon tracing needs.
    let b = scene.bounds();
    let mut s = Sampler::new(1, 2, 3);
    let rays: Vec<Ray> = (0..rays_per_batch)
        .map(|_| {
            let u = Vec3::new(s.next_1d(), s.next_1d(), s.next_1d());
            Ray::new(b.min + (b.max - b.min) * (0.1 + 0.8 * u), warp::square_to_uniform_sphere(s.next_2d()))
        })
        .collect();
    group.bench_function("cornell-spheres closest hit + interaction (rays)", |bch| {
        bch.iter(|| rays.iter().filter(|r| scene.intersect(black_box(r)).is_some()).count())
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
