//! The photon kd-tree against kiddo 6 (`ImmutableKdTree`) and the `kd-tree` crate, on photons
//! lying on surfaces: the six faces of the unit box plus a sphere inside it, like a Cornell box.
//!
//! Run: `cargo bench --bench kdtree`. Queries run on one thread, so their throughput is per
//! core; builds are timed on one thread and, where the crate can, on rayon's pool. kd-tree also
//! builds over foton's 24-byte photons, to separate the algorithms from the payload.
//! `KDTREE_SKIP_10M=1` leaves out the 10 M-point case (which takes a few minutes).
//! `KDTREE_TURNS=5 cargo bench --bench kdtree` skips criterion and times the two 1-thread
//! builds on 1 M photons in turns instead (see [`turns`]), for the build goal on a noisy machine.

use criterion::{BatchSize, Criterion, Throughput, criterion_group};
use foton::math::{Rgb, Vec3, warp};
use foton::photon::{HashGrid, KdTree, Photon};
use foton::sampler::Sampler;
use std::hint::black_box;
use std::num::NonZero;
use std::time::Instant;

/// Queries per timed batch.
const QUERIES: usize = 10_000;

/// `n` points on the faces of [0, 1]³ (about 6/7 of them, uniform in area) and on a sphere of
/// radius 0.25 at (0.5, 0.3, 0.5), from the random stream `stream`.
fn surface_points(n: usize, stream: u64) -> Vec<[f32; 3]> {
    let mut s = Sampler::new(7, stream, 0);
    (0..n)
        .map(|_| {
            let u = s.next_2d();
            let face = s.next_u32() % 7;
            if face == 6 {
                let d = warp::square_to_uniform_sphere(u);
                (Vec3::new(0.5, 0.3, 0.5) + 0.25 * d).to_array()
            } else {
                // Face `face`: axis face % 3 held at 0 or 1, the other two uniform.
                let a = (face % 3) as usize;
                let mut p = [0.0; 3];
                p[a] = if face < 3 { 0.0 } else { 1.0 };
                p[(a + 1) % 3] = u.x;
                p[(a + 2) % 3] = u.y;
                p
            }
        })
        .collect()
}

fn photons(pts: &[[f32; 3]]) -> Vec<Photon> {
    pts.iter().map(|&p| Photon::new(Vec3::from_array(p), Vec3::Z, Vec3::Z, Rgb::ONE, 1)).collect()
}

/// kd-tree's comparison for photons, on axis `k`.
fn by_axis(x: &Photon, y: &Photon, k: usize) -> std::cmp::Ordering {
    x.p[k].partial_cmp(&y.p[k]).unwrap_or(std::cmp::Ordering::Equal)
}

fn one_thread() -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("a 1-thread pool")
}

fn bench_size(c: &mut Criterion, n: usize, label: &str) {
    let pts = surface_points(n, 1);
    let queries = surface_points(QUERIES, 2);
    let ph = photons(&pts);

    let foton = KdTree::build(ph.clone());
    let kiddo: kiddo::ImmutableKdTree<f32, 3> = kiddo::ImmutableKdTree::new_from_slice(&pts).expect("kiddo builds");
    let kdt = kd_tree::KdTree::<[f32; 3]>::par_build_by_ordered_float(pts.clone());

    let mut q = c.benchmark_group(format!("kdtree query {label}"));
    q.throughput(Throughput::Elements(QUERIES as u64));
    for k in [50usize, 100] {
        let mut out = Vec::with_capacity(k);
        q.bench_function(format!("foton k={k}"), |b| {
            b.iter(|| {
                let mut sum = 0.0f32;
                for x in &queries {
                    sum += foton.knn(Vec3::from_array(*x), k, f32::INFINITY, |_| true, &mut out);
                }
                sum
            })
        });
        let kk = NonZero::new(k).expect("k > 0");
        q.bench_function(format!("kiddo k={k}"), |b| {
            b.iter(|| {
                let mut sum = 0.0f32;
                for x in &queries {
                    let r = kiddo.query(x).nearest_n::<kiddo::SquaredEuclidean<f32>>(kk).execute();
                    sum += r.last().map_or(0.0, |r| r.distance);
                }
                sum
            })
        });
        q.bench_function(format!("kd-tree k={k}"), |b| {
            b.iter(|| {
                let mut sum = 0.0f32;
                for x in &queries {
                    let r = kdt.nearests(x, k);
                    sum += r.last().map_or(0.0, |r| r.squared_distance);
                }
                sum
            })
        });
    }
    q.finish();
    // Every point within a fixed radius, as progressive photon mapping asks: the kd-tree's
    // descent against a hashed grid of cells two radii wide, at radii that find about 50 and
    // 100 points (the points cover an area of about 6.8).
    let mut f = c.benchmark_group(format!("fixed radius {label}"));
    f.throughput(Throughput::Elements(QUERIES as u64));
    for found in [50.0f32, 100.0] {
        let r = (found / (n as f32 / 6.8) / std::f32::consts::PI).sqrt();
        let grid = HashGrid::build(&ph, 2.0 * r);
        f.bench_function(format!("foton kd-tree ~{found}"), |b| {
            b.iter(|| {
                let mut sum = 0.0f32;
                for x in &queries {
                    foton.within(Vec3::from_array(*x), r * r, |_, d2| sum += d2);
                }
                sum
            })
        });
        f.bench_function(format!("hashed grid ~{found}"), |b| {
            b.iter(|| {
                let mut sum = 0.0f32;
                for x in &queries {
                    grid.within(Vec3::from_array(*x), r * r, |_, d2| sum += d2);
                }
                sum
            })
        });
    }
    f.finish();
    drop((foton, kiddo, kdt));

    let pool = one_thread();
    let mut b = c.benchmark_group(format!("kdtree build {label}"));
    b.sample_size(10);
    b.throughput(Throughput::Elements(n as u64));
    b.bench_function("foton 1 thread", |bch| {
        bch.iter_batched(|| ph.clone(), |v| pool.install(|| KdTree::build(v)), BatchSize::LargeInput)
    });
    b.bench_function("foton rayon", |bch| bch.iter_batched(|| ph.clone(), KdTree::build, BatchSize::LargeInput));
    let cell = 2.0 * (50.0 / (n as f32 / 6.8) / std::f32::consts::PI).sqrt();
    // Rebuilt in the memory of the last build, as a progressive render's passes do.
    let mut grid = HashGrid::build(&ph, cell);
    b.bench_function("hashed grid 1 thread", |bch| bch.iter(|| pool.install(|| grid.rebuild(&ph, cell))));
    b.bench_function("hashed grid rayon", |bch| bch.iter(|| grid.rebuild(&ph, cell)));

    b.bench_function("kiddo 1 thread", |bch| {
        bch.iter(|| kiddo::ImmutableKdTree::<f32, 3>::new_from_slice(black_box(&pts)).expect("kiddo builds"))
    });
    b.bench_function("kiddo rayon", |bch| {
        bch.iter(|| kiddo::ImmutableKdTree::<f32, 3>::new_from_slice_parallel(black_box(&pts)).expect("kiddo builds"))
    });
    b.bench_function("kd-tree 1 thread", |bch| {
        bch.iter_batched(|| pts.clone(), kd_tree::KdTree::<[f32; 3]>::build_by_ordered_float, BatchSize::LargeInput)
    });
    // The same 24-byte photons that foton's tree holds, so that only the algorithms differ.
    b.bench_function("kd-tree 1 thread, foton's photons", |bch| {
        bch.iter_batched(|| ph.clone(), |v| kd_tree::KdTree3::build_by(v, by_axis), BatchSize::LargeInput)
    });
    b.bench_function("kd-tree rayon", |bch| {
        bch.iter_batched(|| pts.clone(), kd_tree::KdTree::<[f32; 3]>::par_build_by_ordered_float, BatchSize::LargeInput)
    });
    b.finish();
}

fn bench(c: &mut Criterion) {
    bench_size(c, 1_000_000, "1M");
    if std::env::var_os("KDTREE_SKIP_10M").is_none_or(|v| v != "1") {
        bench_size(c, 10_000_000, "10M");
    }
}

/// `rounds` rounds on 1 M points, each timing foton's build and kd-tree's on the same photons
/// in turns, 10 apiece on one thread, and printing the minimum of each. Builds in turns in one
/// process share the machine's load, which criterion's groups, run minutes apart, do not on a
/// shared VM.
fn turns(rounds: usize) {
    let ph = photons(&surface_points(1_000_000, 1));
    let pool = one_thread();
    for r in 1..=rounds {
        let (mut foton, mut kdt) = (f64::INFINITY, f64::INFINITY);
        for _ in 0..10 {
            let v = ph.clone();
            let t = Instant::now();
            let tree = pool.install(|| KdTree::build(v));
            foton = foton.min(t.elapsed().as_secs_f64());
            drop(black_box(tree));
            let v = ph.clone();
            let t = Instant::now();
            let tree = kd_tree::KdTree3::build_by(v, by_axis);
            kdt = kdt.min(t.elapsed().as_secs_f64());
            drop(black_box(tree));
        }
        println!("round {r}: foton {foton:.4} s, kd-tree on the same photons {kdt:.4} s, ratio {:.2}", foton / kdt);
    }
}

criterion_group!(benches, bench);

fn main() {
    match std::env::var("KDTREE_TURNS") {
        Ok(r) => turns(r.parse().expect("KDTREE_TURNS is a number of rounds")),
        Err(_) => {
            benches();
            Criterion::default().configure_from_args().final_summary();
        }
    }
}
