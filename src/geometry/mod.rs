//! Geometry: rays, bounding boxes, shapes, the BVH and surface interactions.

mod aabb;
mod accel;
mod bvh;
mod interaction;
mod packet;
mod pages;
mod ray;
mod shape;
mod triangle;

pub use aabb::Aabb;
pub use accel::{Accel, BLOCK_FLOATS, Hit};
pub use bvh::{Bvh, Layout};
pub use interaction::SurfaceInteraction;
pub(crate) use interaction::shadow_ray;
pub use packet::{LANES, simd_packets};
pub use ray::{RAY_EPSILON, Ray, offset_origin, offset_origins};
pub use shape::{AreaSample, EmitterTriangle, Shape, ShapeKind, TriangleMesh};
pub(crate) use shape::{cone_density, cone_point, triangle_point};
pub use triangle::{WatertightRay, intersect_triangle};
