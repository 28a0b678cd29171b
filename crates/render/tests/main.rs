//! The integration tests of `render`, as one test binary: each file of this folder is a module
//! of it, so the crate and its dependencies are linked once, not once per file. Run one file's
//! tests with `cargo test --release -p render --test main MODULE::` (a name filter).
//! The shared helpers are modules declared here once; the files reach them with
//! `use crate::common;`.

mod bsdf_common;
mod common;

mod accel_bvh;
mod accel_embree;
mod accel_shared_scenes;
mod bsdf_lobes;
mod camera_light;
mod chain_partial;
mod film_accum;
mod film_compare;
mod film_filter;
mod film_io;
mod film_params;
mod film_partial;
mod integrator_agreement;
mod integrator_furnace;
mod integrator_mlt;
mod light_camera_chi2;
mod material_desc;
mod medium;
mod metropolis_shared_scenes;
mod mlt_balance;
mod mlt_classes;
mod path_core;
mod pbrt_support;
mod primary_sample;
mod pssmlt_agreement;
mod reference_scenes;
mod sampler_determinism;
mod sampler_properties;
mod texture_images;
