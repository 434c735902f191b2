//! Photon tracing throughput against the BVH's own ray rate on the same scene.
//!
//! Run: `cargo bench --bench photons`. All run on one core. "rays" of photon tracing are the
//! rays it casts (one per segment, plus the last one that escapes); the ratio of the rates is
//! the share of a photon's time that its rays would take as plain rays. The rest goes to
//! emission, BSDF sampling and storage. Photon tracing casts its rays in packets of 16
//! (`Accel::intersect_packet`), so the plain rays are timed both one at a time
//! (`Scene::intersect`) and in packets of 16 with their interactions.
//! `PHOTONS_TURNS=5 cargo bench --bench photons` skips criterion and times the three in turns
//! instead (see [`turns`]), which keeps the ratio steady on a shared machine.

use criterion::{Criterion, Throughput, criterion_group};
use foton::geometry::{LANES, Ray};
use foton::math::{Distribution1D, Vec3, warp};
use foton::photon::TraceSettings;
use foton::photon::trace::{light_distribution, trace_photons};
use foton::sampler::Sampler;
use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

/// Photons traced per batch.
const PHOTONS: u64 = 20_000;

/// The scene, its light distribution and the settings both measurements use.
struct Setup {
    scene: foton::scene::Scene,
    dist: Distribution1D,
    settings: TraceSettings,
    /// Rays that `PHOTONS` photons cast.
    rays_per_batch: u64,
    /// As many incoherent rays from inside the box.
    rays: Vec<Ray>,
}

fn setup() -> Setup {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/scenes/cornell-spheres/scene.xml");
    let scene = foton::mitsuba::load(&path, &Default::default()).expect("cornell-spheres loads").scene;
    let dist = light_distribution(&scene).expect("a light");
    let settings = TraceSettings { global: 0, caustic: 0, max_segments: 1024, rr_depth: 5, seed: 1 };
    let rays_per_batch = trace_photons(&scene, &dist, &settings, true, 0..PHOTONS, |_, _, _| {});
    eprintln!(
        "{PHOTONS} photons cast {rays_per_batch} rays ({:.2} per photon)",
        rays_per_batch as f64 / PHOTONS as f64
    );
    // Incoherent rays from inside the box, with the surface interaction photon tracing needs.
    let b = scene.bounds();
    let mut s = Sampler::new(1, 2, 3);
    let rays = (0..rays_per_batch)
        .map(|_| {
            let u = Vec3::new(s.next_1d(), s.next_1d(), s.next_1d());
            Ray::new(b.min + (b.max - b.min) * (0.1 + 0.8 * u), warp::square_to_uniform_sphere(s.next_2d()))
        })
        .collect();
    Setup { scene, dist, settings, rays_per_batch, rays }
}

/// One batch of photon tracing; returns a sum of the stored photons' segments.
fn trace_batch(st: &Setup) -> usize {
    let mut stored = 0usize;
    trace_photons(&st.scene, &st.dist, &st.settings, true, 0..PHOTONS, |p, _, _| {
        stored += black_box(p).segments as usize
    });
    stored
}

/// One batch of plain rays, one at a time; returns how many hit.
fn ray_batch(st: &Setup) -> usize {
    st.rays.iter().filter(|r| st.scene.intersect(black_box(r)).is_some()).count()
}

/// One batch of plain rays in packets of 16, each hit with its interaction; returns how many hit.
fn packet_batch(st: &Setup) -> usize {
    let (accel, shapes) = (&st.scene.accel, &st.scene.shapes);
    let mut hits = [None; LANES];
    let mut found = 0;
    for rays in st.rays.chunks(LANES) {
        accel.intersect_packet(shapes, black_box(rays), &mut hits[..rays.len()]);
        for (ray, hit) in rays.iter().zip(&hits) {
            found += usize::from(hit.as_ref().map(|h| black_box(accel.interaction(shapes, ray, h))).is_some());
        }
    }
    found
}

fn bench(c: &mut Criterion) {
    let st = setup();
    let mut group = c.benchmark_group("photons");
    group.throughput(Throughput::Elements(st.rays_per_batch));
    group.bench_function("cornell-spheres photon tracing (rays)", |b| b.iter(|| trace_batch(&st)));
    group.bench_function("cornell-spheres closest hit + interaction (rays)", |b| b.iter(|| ray_batch(&st)));
    group.bench_function("cornell-spheres closest hit + interaction, packets (rays)", |b| b.iter(|| packet_batch(&st)));
    group.finish();
}

/// `rounds` rounds, each timing 20 batches of photon tracing and 20 of plain rays in turns and
/// printing the best rate of each and their ratio: in turns, both see the same machine load.
fn turns(rounds: usize) {
    let st = setup();
    let rate = |f: &dyn Fn(&Setup) -> usize| {
        let t = Instant::now();
        black_box(f(&st));
        st.rays_per_batch as f64 / t.elapsed().as_secs_f64() * 1e-6
    };
    for r in 1..=rounds {
        let (mut photons, mut rays, mut packets) = (0.0f64, 0.0f64, 0.0f64);
        for _ in 0..20 {
            photons = photons.max(rate(&trace_batch));
            rays = rays.max(rate(&ray_batch));
            packets = packets.max(rate(&packet_batch));
        }
        println!(
            "round {r}: photon tracing {photons:.2} Mrays/s; plain rays {rays:.2} Mrays/s one at a time \
             ({:.1} %), {packets:.2} in packets ({:.1} %)",
            100.0 * photons / rays,
            100.0 * photons / packets
        );
    }
}

criterion_group!(benches, bench);

fn main() {
    match std::env::var("PHOTONS_TURNS") {
        Ok(r) => turns(r.parse().expect("PHOTONS_TURNS is a number of rounds")),
        Err(_) => {
            benches();
            Criterion::default().configure_from_args().final_summary();
        }
    }
}
