//! `render`: a physically based renderer as a library.
//!
//! It reads pbrt-v3 scenes (through the `pbrt` crate), builds shapes, a BVH, pbrt-v3's
//! materials and lights, a perspective camera and a film, and runs light-transport integrators
//! over them: a path tracer, bidirectional path tracing and the Metropolis family.

pub mod accel;
pub mod bsdf;
pub mod error;
pub mod camera;
pub mod film;
pub mod geometry;
// pub mod integrators; (connected once the sampler and material APIs land)
pub mod interaction;
pub mod light;
pub mod material;
pub mod sampler;
pub mod sampling;
// pub mod scene;
pub mod shape;
pub mod spectrum;
pub mod texture;

pub use spectrum::{Rgb, Spectrum};
