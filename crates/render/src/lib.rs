//! `render`: a physically based renderer as a library.
//!
//! It reads pbrt-v3 scenes (through the `pbrt` crate), builds shapes, a BVH, pbrt-v3's
//! materials and lights, a perspective camera and a film, and runs light-transport integrators
//! over them: a path tracer, bidirectional path tracing and the Metropolis family.

pub mod bsdf;
pub mod film;
pub mod geometry;
pub mod interaction;
pub mod material;
pub mod sampling;
pub mod spectrum;
pub mod texture;

pub use spectrum::{Rgb, Spectrum};
