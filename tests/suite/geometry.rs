//! Geometry: the watertight triangle test and the BVH on shared edges, vertices and closed meshes.

use foton::geometry::{Accel, Layout, Ray, Shape, ShapeKind, TriangleMesh};
use foton::math::{Vec3, warp};
use foton::sampler::Sampler;

/// An n × n grid of quads over [0,1]², each split into two triangles with alternating diagonals,
/// lifted to a bumpy height field so that neighbouring triangles are not coplanar.
fn height_field(n: u32, bump: f32) -> TriangleMesh {
    let mut mesh = TriangleMesh::default();
    for j in 0..=n {
        for i in 0..=n {
            let (x, y) = (i as f32 / n as f32, j as f32 / n as f32);
            let z = bump * ((7.0 * x).sin() * (5.0 * y).cos());
            mesh.positions.push(Vec3::new(x, y, z));
        }
    }
    let v = |i: u32, j: u32| j * (n + 1) + i;
    for j in 0..n {
        for i in 0..n {
            let (a, b, c, d) = (v(i, j), v(i + 1, j), v(i + 1, j + 1), v(i, j + 1));
            if (i + j) % 2 == 0 {
                mesh.indices.extend([[a, b, c], [a, c, d]]);
            } else {
                mesh.indices.extend([[a, b, d], [b, c, d]]);
            }
        }
    }
    mesh
}

/// Both node layouts of the BVH (exact and quantised boxes).
const LAYOUTS: [Layout; 2] = [Layout::Exact, Layout::Quantised];

fn accel_of(mesh: TriangleMesh, layout: Layout) -> (Vec<Shape>, Accel) {
    let shapes = vec![Shape::new(ShapeKind::Mesh(mesh), 0, None, false)];
    let accel = Accel::build_with(&shapes, layout);
    (shapes, accel)
}

#[test]
fn rays_through_shared_vertices_and_edges_never_slip_through() {
    // Bumpy (no two neighbours coplanar) and flat (every box has zero thickness in z).
    for bump in [0.05, 0.0] {
        for layout in LAYOUTS {
            shared_edges_and_vertices(bump, layout);
        }
    }
}

fn shared_edges_and_vertices(bump: f32, layout: Layout) {
    let n = 64;
    let mesh = height_field(n, bump);
    let positions = mesh.positions.clone();
    let edges: Vec<(Vec3, Vec3)> = mesh
        .indices
        .iter()
        .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
        .map(|(a, b)| (positions[a as usize], positions[b as usize]))
        .collect();
    let (shapes, accel) = accel_of(mesh, layout);
    let mut s = Sampler::new(42, 0, 0);
    let interior = |p: Vec3| p.x > 1e-3 && p.x < 1.0 - 1e-3 && p.y > 1e-3 && p.y < 1.0 - 1e-3;
    let (mut fired, mut missed) = (0u32, 0u32);
    // Targets: every interior vertex, and points along every interior edge.
    let mut targets: Vec<Vec3> = positions.iter().copied().filter(|&p| interior(p)).collect();
    for (a, b) in &edges {
        for k in 1..4 {
            let p = a.lerp(*b, k as f32 / 4.0);
            if interior(p) {
                targets.push(p);
            }
        }
    }
    for p in targets {
        // From above, at random directions within 60° of the vertical.
        for _ in 0..4 {
            let d = warp::square_to_uniform_cone(s.next_2d(), 0.5);
            let o = p + d * 3.0;
            let ray = Ray::new(o, -d);
            fired += 1;
            if accel.intersect(&shapes, &ray).is_none() {
                missed += 1;
            }
        }
    }
    eprintln!("bump {bump}, {layout:?}: {fired} rays at shared vertices and edges, {missed} missed");
    assert_eq!(missed, 0);
}

#[test]
fn a_closed_mesh_holds_every_ray_from_inside() {
    // A cube made of 16 × 16 height-field-free grids per face: every ray from inside must hit.
    let mut mesh = TriangleMesh::default();
    let n = 16u32;
    for axis in 0..3 {
        for side in [-1.0f32, 1.0] {
            let base = mesh.positions.len() as u32;
            for j in 0..=n {
                for i in 0..=n {
                    let (u, v) = (2.0 * i as f32 / n as f32 - 1.0, 2.0 * j as f32 / n as f32 - 1.0);
                    let mut p = Vec3::ZERO;
                    p[axis] = side;
                    p[(axis + 1) % 3] = u;
                    p[(axis + 2) % 3] = v;
                    mesh.positions.push(p);
                }
            }
            for j in 0..n {
                for i in 0..n {
                    let v = |i: u32, j: u32| base + j * (n + 1) + i;
                    mesh.indices
                        .extend([[v(i, j), v(i + 1, j), v(i + 1, j + 1)], [v(i, j), v(i + 1, j + 1), v(i, j + 1)]]);
                }
            }
        }
    }
    for layout in LAYOUTS {
        let (shapes, accel) = accel_of(mesh.clone(), layout);
        let mut s = Sampler::new(7, 0, 0);
        let mut missed = 0;
        let n_rays = 200_000;
        for k in 0..n_rays {
            // Origins at the centre and at grid-aligned points, where rays graze shared edges.
            let o = if k % 2 == 0 { Vec3::ZERO } else { Vec3::new(0.5, 0.25, -0.125) };
            let d = warp::square_to_uniform_sphere(s.next_2d());
            if accel.intersect(&shapes, &Ray::new(o, d)).is_none() {
                missed += 1;
            }
        }
        assert_eq!(missed, 0, "{layout:?}: {missed} of {n_rays} rays escaped a closed mesh");
    }
}

#[test]
fn degenerate_triangles_are_harmless() {
    let mesh = TriangleMesh {
        positions: vec![Vec3::ZERO, Vec3::X, Vec3::X * 2.0, Vec3::Y],
        normals: vec![],
        uvs: vec![],
        // A zero-area line and a point, then one proper triangle.
        indices: vec![[0, 1, 2], [3, 3, 3], [0, 1, 3]],
    };
    let (shapes, accel) = accel_of(mesh, Layout::Auto);
    let hit =
        accel.intersect(&shapes, &Ray::new(Vec3::new(0.2, 0.2, 1.0), Vec3::NEG_Z)).expect("hits the real triangle");
    assert_eq!(hit.prim, 2);
    assert!((hit.t - 1.0).abs() < 1e-6);
    assert!(accel.intersect(&shapes, &Ray::new(Vec3::new(1.5, 0.0, 1.0), Vec3::NEG_Z)).is_none());
}

#[test]
fn analytic_sphere_and_disk() {
    let shapes = vec![
        Shape::new(ShapeKind::Sphere { center: Vec3::new(0.0, 0.0, -5.0), radius: 1.0 }, 0, None, false),
        Shape::new(
            ShapeKind::Disk {
                to_world: foton::math::Mat4::from_translation(Vec3::new(3.0, 0.0, -5.0)),
                to_local: foton::math::Mat4::from_translation(Vec3::new(-3.0, 0.0, 5.0)),
                normal: Vec3::Z,
            },
            0,
            None,
            false,
        ),
    ];
    let accel = Accel::build(&shapes);
    let h = accel.intersect(&shapes, &Ray::new(Vec3::ZERO, Vec3::NEG_Z)).unwrap();
    assert_eq!(h.shape, 0);
    assert!((h.t - 4.0).abs() < 1e-5);
    // From inside the sphere: the far side.
    let h = accel.intersect(&shapes, &Ray::new(Vec3::new(0.0, 0.0, -5.0), Vec3::X)).unwrap();
    assert!((h.t - 1.0).abs() < 1e-5);
    let h = accel.intersect(&shapes, &Ray::new(Vec3::new(3.5, 0.5, 0.0), Vec3::NEG_Z)).unwrap();
    assert_eq!(h.shape, 1);
    assert!((h.t - 5.0).abs() < 1e-5);
    assert!(
        accel.intersect(&shapes, &Ray::new(Vec3::new(3.9, 0.9, 0.0), Vec3::NEG_Z)).is_none(),
        "outside the unit disk"
    );
    assert!(
        (shapes[0].area() - 4.0 * std::f32::consts::PI).abs() < 1e-5
            && (shapes[1].area() - std::f32::consts::PI).abs() < 1e-5
    );
}
