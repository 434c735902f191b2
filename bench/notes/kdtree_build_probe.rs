// A measurement probe, kept as the record of a BENCHMARKS.md figure; it is not built. It
// times foton's kd-tree build against the kd-tree crate's, on bare points and on the same 24-byte photons (BENCHMARKS.md, kd-tree section).
// To run it: copy it to benches/, add to Cargo.toml
//     [[bench]]
//     name = "kdtree_build_probe"
//     harness = false
// and run `cargo bench --bench kdtree_build_probe`. It prints its figures to stderr.
use foton::math::{Rgb, Vec3, warp};
use foton::photon::{KdTree, Photon};
use foton::sampler::Sampler;
use std::time::Instant;
fn surface_points(n: usize, stream: u64) -> Vec<[f32; 3]> {
    let mut s = Sampler::new(7, stream, 0);
    (0..n)
        .map(|_| {
            let u = s.next_2d();
            let face = s.next_u32() % 7;
            if face == 6 {
                (Vec3::new(0.5, 0.3, 0.5) + 0.25 * warp::square_to_uniform_sphere(u)).to_array()
            } else {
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
fn main() {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let pts = surface_points(1_000_000, 1);
    let ph: Vec<Photon> =
        pts.iter().map(|&p| Photon::new(Vec3::from_array(p), Vec3::Z, Vec3::Z, Rgb::ONE, 1)).collect();
    if std::env::var_os("ONLY_FOTON").is_some() {
        for _ in 0..40 {
            let v = ph.clone();
            std::hint::black_box(pool.install(|| KdTree::build(v)));
        }
        return;
    }
    for round in 0..2 {
        let (mut a, mut b, mut c, mut d) = (f64::MAX, f64::MAX, f64::MAX, f64::MAX);
        for _ in 0..10 {
            let v = ph.clone();
            let t = Instant::now();
            let tr = pool.install(|| KdTree::build(v));
            a = a.min(t.elapsed().as_secs_f64());
            drop(tr);
            let v = pts.clone();
            let t = Instant::now();
            let tr = kd_tree::KdTree::<[f32; 3]>::build_by_ordered_float(v);
            b = b.min(t.elapsed().as_secs_f64());
            drop(tr);
            let v = ph.clone();
            let t = Instant::now();
            let tr = kd_tree::KdTree3::build_by(v, |x: &Photon, y: &Photon, k| {
                x.p[k].partial_cmp(&y.p[k]).unwrap_or(std::cmp::Ordering::Equal)
            });
            c = c.min(t.elapsed().as_secs_f64());
            drop(tr);
            let v = pts.clone();
            let t = Instant::now();
            let tr = kd_tree::KdTree3::build_by(v, |x: &[f32; 3], y: &[f32; 3], k| {
                x[k].partial_cmp(&y[k]).unwrap_or(std::cmp::Ordering::Equal)
            });
            d = d.min(t.elapsed().as_secs_f64());
            drop(tr);
        }
        eprintln!(
            "round {round}: foton {a:.4}  kd-tree points (ordered_float) {b:.4}  kd-tree photons (partial_cmp) {c:.4}  kd-tree points (partial_cmp) {d:.4}"
        );
    }
}
