//! The one interface through which the render driver runs every integrator ([`Integrator`]),
//! and what it hands each one: the request resolved on the scene ([`Job`]).
//!
//! [`super::render_full`] resolves the request, looks the integrator up by its kind
//! ([`IntegratorKind::integrator`]) and calls [`Integrator::render`]; what is common to the
//! sample integrators ([`super::samples`]) or to the chain integrators ([`super::metropolis`])
//! is shared there, and each implementation keeps only what is its own.

use super::{IntegratorKind, PassReport, RenderOutput, RenderRequest};
use crate::film::partial::{RenderIdentity, Shard};
use crate::film::Film;
use crate::integrators::Observers;
use crate::sampler::Sampler;
use crate::scene::Scene;

/// A request resolved on a scene: what an integrator renders.
pub struct Job<'a> {
    /// The scene.
    pub scene: &'a Scene,
    /// The request, for the integrator's own settings (`--mpp`, `--chains`, …).
    pub req: &'a RenderRequest,
    /// The maximum path depth.
    pub max_depth: u32,
    /// The film to render into.
    pub film: Film,
    /// The scene's sampler, with the requested samples per pixel.
    pub sampler: Sampler,
    /// Samples per pixel (the request's, else the scene's).
    pub spp: u32,
    /// What must agree for the render to be merged with others or resumed.
    pub identity: RenderIdentity,
    /// The shard to render ([`Shard::WHOLE`] unless sharded).
    pub shard: Shard,
}

/// An integrator as the render driver runs it. Every [`IntegratorKind`] has one
/// ([`IntegratorKind::integrator`]).
pub trait Integrator: Sync {
    /// Which integrator this is.
    fn kind(&self) -> IntegratorKind;

    /// Renders `job`: continues its checkpoint, runs the shard within the request's budget
    /// under `obs`, and calls `on_pass` with the state a checkpoint stores after every
    /// completed pass (sample integrators) or round (chain integrators, when the request asks
    /// for checkpoints).
    fn render(
        &self,
        job: Job,
        obs: Observers,
        on_pass: &mut dyn FnMut(&PassReport),
    ) -> crate::error::Result<RenderOutput>;
}
