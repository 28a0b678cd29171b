//! `render`: a physically based renderer as a library.
//!
//! It reads pbrt-v3 scenes (through the `pbrt` crate), builds shapes, a BVH, pbrt-v3's
//! materials and lights, a perspective camera and a film, and runs light-transport integrators
//! over them: a path tracer, bidirectional path tracing and the Metropolis family.

// `!(x > 0.0)` is how the renderer rejects NaN together with non-positive values in one test;
// the lint's suggested `partial_cmp` spelling is harder to read for exactly that purpose.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod accel;
pub mod bsdf;
pub mod camera;
pub mod chain;
pub mod error;
pub mod film;
pub mod geometry;
pub mod integrators;
pub mod interaction;
pub mod light;
pub mod material;
pub mod medium;
pub mod path;
pub mod run;
pub mod sampler;
pub mod sampling;
pub mod scene;
pub mod shape;
pub mod spectrum;
pub mod stats;
pub mod texture;
pub mod threads;

pub use spectrum::{Rgb, Spectrum};
