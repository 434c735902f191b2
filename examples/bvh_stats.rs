use foton::geometry::{Aabb, Bvh, Ray};
use foton::math::{Vec3, warp};
use foton::sampler::Sampler;
fn main() {
    // 1M random small triangles' boxes on a sphere
    let mut s = Sampler::new(1,1,1);
    let n = 1_000_000;
    let boxes: Vec<Aabb> = (0..n).map(|_| { let p = warp::square_to_uniform_sphere(s.next_2d()); Aabb{min: p - Vec3::splat(0.002), max: p + Vec3::splat(0.002)} }).collect();
    let t = std::time::Instant::now();
    let bvh = Bvh::build(&boxes);
    println!("build {:?}", t.elapsed());
    let mut visits = 0u64; let mut rays = 0u64;
    let t = std::time::Instant::now();
    for _ in 0..100000 {
        let o = Vec3::new(s.next_1d(), s.next_1d(), s.next_1d()) * 1.6 - Vec3::splat(0.8);
        let d = warp::square_to_uniform_sphere(s.next_2d());
        let ray = Ray::new(o, d);
        bvh.traverse(&ray, false, |_slot, _t| { visits += 1; None });
        rays += 1;
    }
    println!("prims visited per ray (no hits): {} in {:?} per ray", visits / rays, t.elapsed() / rays as u32);
}
