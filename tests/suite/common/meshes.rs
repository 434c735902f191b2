//! Meshes built in code for tests and benchmarks.

use foton::geometry::TriangleMesh;
use foton::math::Vec3;

/// A UV sphere of about `n` triangles with a radial bump, so that triangles differ in size.
pub fn bumpy_sphere(n: usize) -> TriangleMesh {
    let rings = ((n / 2) as f32).sqrt() as u32;
    let segs = rings;
    let mut m = TriangleMesh::default();
    for i in 0..=rings {
        let theta = std::f32::consts::PI * i as f32 / rings as f32;
        for j in 0..segs {
            let phi = 2.0 * std::f32::consts::PI * j as f32 / segs as f32;
            let r = 1.0 + 0.05 * (12.0 * theta).sin() * (9.0 * phi).cos();
            m.positions.push(r * Vec3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos()));
        }
    }
    for i in 0..rings {
        for j in 0..segs {
            let v = |i: u32, j: u32| i * segs + (j % segs);
            m.indices.push([v(i, j), v(i + 1, j), v(i + 1, j + 1)]);
            m.indices.push([v(i, j), v(i + 1, j + 1), v(i, j + 1)]);
        }
    }
    m
}
