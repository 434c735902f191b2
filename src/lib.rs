//! foton: a physically based photon-mapping renderer that reads Mitsuba 3 scenes.
//!
//! Data flows one way: scene file → [`mitsuba::load`] → [`scene::Scene`] →
//! [`integrator::Integrator::render`] → [`image::Image`] → EXR/PFM/PNG.
#![warn(missing_docs)]

pub mod bsdf;
pub mod camera;
pub mod cli;
pub mod file;
pub mod film;
pub mod geometry;
pub mod image;
pub mod info;
pub mod integrator;
pub mod job;
pub mod lane;
pub mod light;
pub mod math;
pub mod mitsuba;
pub mod passes;
pub mod photon;
pub mod props;
pub mod sampler;
pub mod scene;
pub mod shape;
pub mod simd;
pub mod spectrum;
mod spectrum_data;
pub mod state_exr;
pub mod texture;
