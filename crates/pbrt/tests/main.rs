//! The integration tests of `pbrt`, as one test binary: each file of this folder is a module
//! of it, so the crate and its dependencies are linked once, not once per file. Run one file's
//! tests with `cargo test --release -p pbrt --test main MODULE::` (a name filter).
//! The shared helpers are modules declared here once; the files reach them with
//! `use crate::common;`.

mod common;

mod fuzz;
mod parser;
mod ply;
mod shared_scenes;
