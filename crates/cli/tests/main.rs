//! The integration tests of `mlt-cli`, as one test binary: each file of this folder is a module
//! of it, so the crate and its dependencies are linked once, not once per file. Run one file's
//! tests with `cargo test --release -p mlt-cli --test main MODULE::` (a name filter).

/// Bitterli's Cornell box (CC0), the scene `mlt render` rendered without a scene argument before
/// the built-in door-ajar scene: small, and quick for every integrator.
const CORNELL: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cornell-box/scene.pbrt");

mod cli;
mod compare;
mod robust_fuzz;
mod robust_malformed;
mod robust_signals;
mod shard;
mod tev;
mod time_budget;
