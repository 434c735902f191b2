//! The analytic shapes: `sphere`, `disk` and `cylinder`, intersected in closed form.
//!
//! ```xml
//! <shape type="sphere"> <point name="center" x="0" y="1" z="0"/> <float name="radius" value="0.5"/> </shape>
//! <shape type="disk"/>       <!-- unit disk in local xy, normal +z -->
//! <shape type="cylinder"> <point name="p0" x="0" y="0" z="0"/> <point name="p1" x="0" y="0" z="1"/>
//!     <float name="radius" value="1"/> </shape>   <!-- an open tube, as Mitsuba 3 -->
//! ```

use crate::geometry::ShapeKind;
use crate::math::{Mat4, Vec3};
use crate::props::{Props, SceneResult};

/// `sphere`: a centre and a radius, moved by a `to_world` that may translate, rotate and scale
/// uniformly.
pub fn sphere(props: &Props, to_world: &Mat4) -> SceneResult<ShapeKind> {
    let c = props.get_point("center", Vec3::ZERO)?;
    let r = props.get_float("radius", 1.0)?;
    let (center, radius) = sphere_in_world(to_world, c, r)
        .ok_or_else(|| props.error("to_world", "a sphere's to_world may only translate, rotate and scale uniformly"))?;
    if radius.is_nan() || radius <= 0.0 {
        return Err(props.error("radius", format!("the radius must be positive, not {r}")));
    }
    Ok(ShapeKind::Sphere { center, radius })
}

/// `cylinder`: radius r around the axis from p0 to p1 (Mitsuba 3), kept right circular.
pub fn cylinder(props: &Props, to_world: &Mat4) -> SceneResult<ShapeKind> {
    let p0 = props.get_point("p0", Vec3::ZERO)?;
    let p1 = props.get_point("p1", Vec3::Z)?;
    let r = props.get_float("radius", 1.0)?;
    if !(r > 0.0 && r.is_finite()) {
        return Err(props.invalid("radius", format!("must be positive, not {r}")));
    }
    let axis = p1 - p0;
    if !(axis.length() > 0.0 && axis.is_finite()) {
        return Err(props.error("p1", "p0 and p1 must be distinct, finite points"));
    }
    let frame = crate::math::Frame::from_normal(axis.normalize());
    let local = Mat4::from_cols((frame.s * r).extend(0.0), (frame.t * r).extend(0.0), axis.extend(0.0), p0.extend(1.0));
    right_circular(*to_world * local).ok_or_else(|| props.error("to_world", CYLINDER_TRANSFORM))
}

/// What a cylinder's transform must keep.
pub(super) const CYLINDER_TRANSFORM: &str =
    "a cylinder's to_world must keep it a right circular cylinder (scale its cross-section uniformly)";

/// The cylinder that the unit tube becomes under `m`, if `m` keeps it right circular.
pub(super) fn right_circular(m: Mat4) -> Option<ShapeKind> {
    let (ex, ey, ez) = (m.transform_vector3(Vec3::X), m.transform_vector3(Vec3::Y), m.transform_vector3(Vec3::Z));
    let (lx, tol) = (ex.length(), 1e-4 * ex.length().max(ez.length()));
    let round = (ey.length() - lx).abs() <= 1e-4 * lx
        && ex.dot(ey).abs() <= tol * lx
        && ex.dot(ez).abs() <= tol * ez.length()
        && ey.dot(ez).abs() <= tol * ez.length();
    (round && m.is_finite() && m.determinant() != 0.0)
        .then(|| ShapeKind::Cylinder { to_world: m, to_local: m.inverse() })
}

/// `disk`: the unit disk in the local xy plane, normal +z.
pub fn disk(to_world: &Mat4) -> ShapeKind {
    let normal = to_world.inverse().transpose().transform_vector3(Vec3::Z).normalize();
    ShapeKind::Disk { to_world: *to_world, to_local: to_world.inverse(), normal }
}

/// Decomposes translate · rotate · uniform scale applied to a sphere.
pub(super) fn sphere_in_world(m: &Mat4, c: Vec3, r: f32) -> Option<(Vec3, f32)> {
    let cols = [m.x_axis.truncate(), m.y_axis.truncate(), m.z_axis.truncate()];
    let s = cols[0].length();
    let uniform = cols.iter().all(|a| (a.length() - s).abs() <= 1e-4 * s)
        && cols[0].dot(cols[1]).abs() <= 1e-4 * s * s
        && cols[1].dot(cols[2]).abs() <= 1e-4 * s * s
        && cols[0].dot(cols[2]).abs() <= 1e-4 * s * s;
    uniform.then(|| (m.transform_point3(c), r * s))
}
