//! Shape plugins build themselves here from their properties ([`from_props`]): the mesh files
//! (`obj`, `ply`, `serialized`, one reader each), the built-in `rectangle` and `cube`, and the
//! analytic `sphere`, `disk` and `cylinder`; [`transformed`] moves them for an `instance`.
//! Every reader parses bytes, so that bad files are found by its tests and fuzz targets without
//! touching the disk, and every mesh is checked by [`validate`] before it reaches the scene.

mod analytic;
pub mod obj;
pub mod ply;
pub mod serialized;

use crate::geometry::{ShapeKind, TriangleMesh};
use crate::math::{Mat4, Vec2, Vec3};
use crate::props::{Props, SceneResult};
use std::path::Path;

/// Builds the shape that `props` names, in world space (its `to_world` applied). Every mesh
/// shape takes `to_world`; the files also `filename` and `face_normals`, OBJ
/// `flip_tex_coords`, `serialized` its `shape_index`.
pub fn from_props(props: &Props) -> SceneResult<ShapeKind> {
    let to_world = props.get_transform("to_world")?;
    match props.plugin.as_str() {
        "obj" | "ply" | "serialized" => mesh_file(props, &to_world),
        "rectangle" | "cube" => {
            let mut m = if props.plugin == "cube" { cube() } else { rectangle() };
            m.transform(&to_world);
            Ok(ShapeKind::Mesh(m))
        }
        "sphere" => analytic::sphere(props, &to_world),
        "cylinder" => analytic::cylinder(props, &to_world),
        "disk" => Ok(analytic::disk(&to_world)),
        _ => Err(props.unsupported()),
    }
}

/// A shape of a `shapegroup` moved by an `instance`'s `to_world`, or why it cannot be.
pub fn transformed(kind: &ShapeKind, m: &Mat4) -> Result<ShapeKind, String> {
    Ok(match kind {
        ShapeKind::Mesh(mesh) => {
            let mut mesh = mesh.clone();
            mesh.transform(m);
            validate(&mesh)?;
            ShapeKind::Mesh(mesh)
        }
        ShapeKind::Sphere { center, radius } => {
            let (center, radius) = analytic::sphere_in_world(m, *center, *radius)
                .ok_or("an instance of a sphere may only translate, rotate and scale it uniformly")?;
            ShapeKind::Sphere { center, radius }
        }
        ShapeKind::Disk { to_world, .. } => analytic::disk(&(*m * *to_world)),
        ShapeKind::Cylinder { to_world, .. } => {
            analytic::right_circular(*m * *to_world).ok_or(analytic::CYLINDER_TRANSFORM)?
        }
    })
}

/// A mesh read from its file, with normals as the shape asks, in world space.
fn mesh_file(props: &Props, to_world: &Mat4) -> SceneResult<ShapeKind> {
    let filename = props.get_string("filename", "")?;
    if filename.is_empty() {
        return Err(props.error("filename", format!("shape '{}' needs the string 'filename'", props.plugin)));
    }
    let face_normals = props.get_bool("face_normals", false)?;
    let path = props.loc.file.parent().unwrap_or(Path::new(".")).join(&filename);
    let read = match props.plugin.as_str() {
        "obj" => obj::read_obj(&path, props.get_bool("flip_tex_coords", true)?).map(|m| (m, false)),
        "ply" => ply::read_ply(&path).map(|m| (m, false)),
        _ => {
            let index = props.get_int("shape_index", 0)?;
            let index = usize::try_from(index)
                .map_err(|_| props.invalid("shape_index", format!("must be 0 or more, not {index}")))?;
            serialized::read_serialized(&path, index).map(|s| (s.mesh, s.face_normals))
        }
    };
    let (mut m, file_face_normals) = read.map_err(|msg| props.error("filename", format!("{filename}: {msg}")))?;
    if face_normals || file_face_normals {
        m.normals.clear();
    } else if m.normals.is_empty() {
        m.recompute_vertex_normals();
    }
    m.transform(to_world);
    validate(&m).map_err(|msg| props.error("to_world", format!("{filename}: {msg}")))?;
    Ok(ShapeKind::Mesh(m))
}

/// Rejects meshes with non-finite data or out-of-range indices.
pub fn validate(mesh: &TriangleMesh) -> Result<(), String> {
    if let Some(i) = mesh.positions.iter().position(|p| !p.is_finite()) {
        return Err(format!("vertex {} has a non-finite position {:?}", i + 1, mesh.positions[i]));
    }
    if let Some(i) = mesh.normals.iter().position(|n| !n.is_finite()) {
        return Err(format!("vertex {} has a non-finite normal", i + 1));
    }
    let n = mesh.positions.len() as u32;
    if let Some(t) = mesh.indices.iter().position(|t| t.iter().any(|&i| i >= n)) {
        return Err(format!("face {} refers to a missing vertex", t + 1));
    }
    if mesh.indices.is_empty() {
        return Err("the mesh has no faces".into());
    }
    Ok(())
}

/// Mitsuba's `rectangle`: [−1, 1]² in the local xy plane, normal +z.
#[must_use]
pub fn rectangle() -> TriangleMesh {
    TriangleMesh {
        positions: vec![
            Vec3::new(-1.0, -1.0, 0.0),
            Vec3::new(1.0, -1.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(-1.0, 1.0, 0.0),
        ],
        normals: Vec::new(),
        uvs: vec![Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0), Vec2::new(1.0, 1.0), Vec2::new(0.0, 1.0)],
        indices: vec![[0, 1, 2], [0, 2, 3]],
    }
}

/// Mitsuba's `cube`: [−1, 1]³, 12 triangles with outward normals, flat faces.
#[must_use]
pub fn cube() -> TriangleMesh {
    let mut mesh = TriangleMesh::default();
    // Each face: normal axis k with sign s; two tangent axes chosen so that u × v = s e_k.
    for k in 0..3 {
        for s in [1.0f32, -1.0] {
            let (a, b) = ((k + 1) % 3, (k + 2) % 3);
            let corner = |u: f32, v: f32| {
                let mut p = Vec3::ZERO;
                p[k] = s;
                p[a] = u;
                p[b] = v * s;
                p
            };
            let base = mesh.positions.len() as u32;
            mesh.positions.extend([corner(-1.0, -1.0), corner(1.0, -1.0), corner(1.0, 1.0), corner(-1.0, 1.0)]);
            mesh.uvs.extend([Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0), Vec2::new(1.0, 1.0), Vec2::new(0.0, 1.0)]);
            mesh.indices.extend([[base, base + 1, base + 2], [base, base + 2, base + 3]]);
        }
    }
    mesh
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn built_in_normals_point_outwards() {
        let r = rectangle();
        for i in 0..2 {
            let [a, b, c] = r.triangle(i);
            assert!((b - a).cross(c - a).normalize().abs_diff_eq(Vec3::Z, 1e-6));
        }
        let c = cube();
        assert_eq!(c.indices.len(), 12);
        for i in 0..12 {
            let [p0, p1, p2] = c.triangle(i);
            let n = (p1 - p0).cross(p2 - p0);
            let centre = (p0 + p1 + p2) / 3.0;
            assert!(n.dot(centre) > 0.0, "face {i} points inwards");
        }
    }
}
