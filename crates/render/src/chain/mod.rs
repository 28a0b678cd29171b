//! The machinery the Metropolis integrators (MLT, PSSMLT, MMLT) share, below them: they call
//! it, and [`crate::run`] (above them) sets it up, so it belongs to neither.
//!
//! * [`driver`]: the Markov-chain driver, the bootstrap and the rounds of chains.
//! * [`budget`]: the fixed phases of a time budget (bootstraps, two-stage MLT's pilot).
//! * [`checkpoint`]: which chains a shard runs and the chains' state that checkpoints store.

pub mod budget;
pub mod checkpoint;
pub mod driver;
