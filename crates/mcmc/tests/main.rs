//! The integration tests of `mcmc`, as one test binary: each file of this folder is a module
//! of it, so the crate and its dependencies are linked once, not once per file. Run one file's
//! tests with `cargo test --release -p mcmc --test main MODULE::` (a name filter).

mod chains;
mod sampling;
