//! The machinery the Metropolis integrators (MLT, PSSMLT, MMLT) share, below them: they call
//! it, and [`crate::run`] (above them) sets it up, so it belongs to neither.
//!
//! * [`driver`]: the Markov-chain driver, the bootstrap and the rounds of chains.
//! * [`budget`]: the fixed phases of a time budget (bootstraps, two-stage MLT's pilot).
//! * [`checkpoint`]: which chains a shard runs and the chains' state that checkpoints store.
//! * [`seeds`]: chain seeds drawn from a stream of candidates too many to keep.
//! * [`render`]: the chain render every one of them runs after its bootstrap: the shard's
//!   chains restored or seeded, run with a snapshot after every round, and the image scale.

pub mod budget;
pub mod checkpoint;
pub mod driver;
pub mod render;
pub mod seeds;
