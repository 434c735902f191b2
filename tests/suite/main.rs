//! foton's integration tests, in one test binary (one link of the optimised library instead
//! of one per file): each module is one subject. `cargo test --release MODULE::` runs one of
//! them, e.g. `cargo test --release photonmapper::`.

mod common;

mod analytic;
mod bad_input;
mod bsdf;
mod geometry;
mod glossy_furnace;
mod kdtree;
mod lights;
mod loader_errors;
mod packets;
mod photonmapper;
mod photons_view;
mod progressive;
mod reference;
mod render;
mod shapes;
mod textures;
mod vcm;
