//! The render driver: one request, one entry point, for every integrator.
//!
//! Plan (tracker issue 16, structural part), dependencies in one direction:
//! `cli → run → integrators → {chain, path} → scene → film / sampler`.
//!
//! * `run` (this module): [`RenderRequest`] and what it resolves to (integrator, film,
//!   sampler choice, identity), the dispatch (`render`, `render_with`, `render_with_preview`,
//!   `render_full`), shards and resuming, the observers (progress, previews and their time
//!   slices, [`PassReport`]s for checkpoints), the statistics of a render, `IntegratorKind`
//!   (`run/kind.rs`, was `integrators/kind.rs`) and how a Metropolis request is set up
//!   (`run/metropolis.rs`: was `render_chains` / `render_mlt_request` in `integrators/mod.rs`).
//! * `chain`: the machinery the Metropolis integrators call, so it must sit below them (an
//!   integrator never imports `run`): the Markov-chain driver (`chain/driver.rs`, was
//!   `integrators/chains.rs`), the fixed phases of a time budget (`chain/budget.rs`, was
//!   `integrators/budget.rs`) and the chain state of shards and checkpoints
//!   (`chain/checkpoint.rs`, was `integrators/chain_checkpoint.rs`).
//! * `integrators`: the integrators, the `SampleIntegrator` interface they implement and the
//!   tile pass loop that runs one (`integrators/passes.rs`). The pass loop stays with them
//!   because MLT's Monte Carlo pass runs it, and its `TileContext` names BDPT's
//!   `StrategyImages`.
