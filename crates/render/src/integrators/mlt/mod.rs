//! Metropolis light transport in Veach's path space (`--integrator mlt`; thesis ch. 11).
//!
//! The chains' states are whole paths x̄ = x₀ … x_k; their target is f*(x̄) = luminance of the
//! measurement contribution f(x̄) over all pixels. Each step picks a mutation among those
//! suitable for the current path (the choice probability enters T, as in Mitsuba), proposes ȳ
//! with its tentative densities T(x̄→ȳ), T(ȳ→x̄), accepts with
//! a = min(1, f*(ȳ)T(ȳ→x̄) / f*(x̄)T(x̄→ȳ)) (eq. 11.4, through `mcmc`'s acceptance), and records
//! the expected values: ȳ with weight a, x̄ with 1 − a, each splatting f/f* at its raster
//! position. The image is the splat sum × b · pixels / mutations, b = ∫f* from the start-up
//! bootstrap (§11.3), whose resampled candidates also seed the chains: no start-up bias.
//!
//! The Monte Carlo part (§11.5): direct lighting (paths of one or two edges) is rendered by a
//! path tracer of depth 1 when `direct_spp > 0` (the light seen directly by
//! [`super::emitted`]'s strategies), and with it the paths that see a light
//! through delta vertices only (L S⁺ E) for the lights not much brighter than the image
//! (`state::MonteCarloLights`: the chains would hold each of their glints as an island),
//! which it traces on through specular bounces; the chains sample the rest. Paths through
//! delta vertices (glass, mirrors) are chain states like any other, with f̃ and the densities of
//! the reduced measure (`FullPath::reduced_densities`).
//!
//! Selective MLT (`MltSettings::selective`, after Bitterli and Jarosz, "Selectively
//! Metropolised Monte Carlo light transport simulation", 2019) moves the line between the two:
//! the Monte Carlo pass is a BDPT render of every path whose BDPT value c(x̄) = f̃/Σ_s p̃_s
//! (what one BDPT sample of it adds to its pixel) is at most τ, and the chains sample the
//! others, BDPT's fireflies (`SelectiveSplit`: one function of the path decides for both).
//! The pass's own samples of those paths give b and seed the chains (`SeedReservoir`): the
//! pass has many more samples than a bootstrap, and b's estimate is then exactly the light
//! the pass left out, so the image's total is the BDPT pass's.

pub mod bidirectional;
pub mod caustic;
pub mod checkpoint;
pub mod choice;
pub mod diagnostics;
pub mod lens;
pub mod multichain;
pub mod propagation;
pub mod state;

use self::lens::LensPerturbation;
use self::state::{MltPath, MonteCarloLights, PathDomain, Pilot};
use super::bdpt::{LeftToChains, LightSplats};
use super::emitted::{EmittedIntegrator, WithEmitted};
use super::passes::{monte_carlo_pass, MonteCarloPlan, MONTE_CARLO_SHARE};
use super::path::PathIntegrator;
use super::volpath::VolPathIntegrator;
use crate::bsdf::{BsdfSample, BxdfFlags, TransportMode};
use crate::chain::budget::{run_chunks, PhaseEnd, PhaseLimit, CHUNK, START_UP_SHARE};
use crate::chain::checkpoint::{ChainJob, StateError, StateReader, StateWriter};
use crate::chain::driver::{Bootstrap, ChainBudget, MarkovChain, Splats};
use crate::chain::render::{bootstrap_image, idle_image, image_scale, ChainFamily, ChainRender, ChainsEnd, ChainsSpec};
use crate::chain::seeds::SeedReservoir;
use crate::film::partial::{ChainsInfo, SampleRange};
use crate::film::Film;
use crate::geometry::{Ray, Vec2, Vec3};
use crate::path::full::{FullPath, SelectiveSplit};
use crate::path::{camera_subpath, connect, light_subpath, strategies, trace_vertex, MisHeuristic, Vertex, VertexKind};
use crate::sampler::{Sampler, SamplerConfig};
use crate::scene::{LocalRayCount, Scene};
use crate::spectrum::Rgb;
use crate::stats::RenderStats;
use glam::IVec2;
use mcmc::metropolis::{acceptance_probability, Acceptance, Tentative};
use mcmc::Rng;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// What every mutation works with: the scene, the chains' domain, the chain's random stream
/// and its ray counter.
pub struct MutationContext<'a> {
    /// The scene.
    pub scene: &'a Scene,
    /// Which paths the chains sample.
    pub domain: &'a PathDomain,
    /// The chain's random stream.
    pub rng: &'a mut Rng,
    /// Rays traced.
    pub rays: &'a mut LocalRayCount,
    /// The chain's spare vertex buffers, for the proposal's path.
    pub buffers: &'a mut PathBuffers,
}

/// A chain's spare vertex buffers: those of its rejected proposals and replaced states, reused
/// by its next proposals. (A path's buffer holds kilobytes: allocating and freeing one per
/// proposal was a tenth of the chains' time.)
#[derive(Debug, Default)]
pub struct PathBuffers(Vec<Vec<Vertex>>);

impl PathBuffers {
    /// An empty buffer with room for `capacity` vertices.
    pub fn take(&mut self, capacity: usize) -> Vec<Vertex> {
        let mut v = self.0.pop().unwrap_or_default();
        v.reserve(capacity);
        v
    }

    /// Gives `v` back for reuse (emptied; a few are kept).
    pub fn give(&mut self, mut v: Vec<Vertex>) {
        if self.0.len() < 4 {
            v.clear();
            self.0.push(v);
        }
    }
}

/// The delta lobe of kind `want` into which `v`'s BSDF scatters `wo`, if it has one: the
/// perturbations retrace x̄'s delta chains through the same kinds of lobes.
fn delta_lobe(v: &Vertex, wo: Vec3, want: BxdfFlags, mode: TransportMode) -> Option<BsdfSample> {
    v.bsdf.as_ref()?.specular_samples(wo, mode).find(|s| s.flags == want)
}

/// Traces `ray` to its next vertex and leaves it through its delta lobe of kind `want`: the
/// vertex, flagged `delta`, and the ray leaving it. `None` if the ray is lost or the surface
/// has no such lobe.
fn retrace_delta(cx: &mut MutationContext, ray: Ray, want: BxdfFlags, mode: TransportMode) -> Option<(Vertex, Ray)> {
    let mut v = trace_vertex(cx.scene, ray, Rgb::WHITE, mode, cx.rays)?;
    let si = v.si?;
    let s = delta_lobe(&v, -ray.d, want, mode)?;
    v.delta = true;
    Some((v, Scene::spawn_ray(si.p, si.n, s.wi)))
}

/// Keeps a light at infinity, x₀, as what it is in the paths' measure, a direction, when a
/// mutation keeps x₀ and replaces x₁ (the lens subpath mutation and the lens and multi-chain
/// perturbations with j = 1, the bidirectional mutation deleting from l = 0): `y`'s x₀ is put
/// one unit from its new x₁ in the direction x̄'s x₀ had from x̄'s x₁ (`old`), as an escaping
/// ray leaves it. Kept as a point instead, x₀ would be seen from the new x₁ in another
/// direction, with a Jacobian (|x₀ − y₁|² / |x₀ − x₁|², no cosine) that no T has: under a sky
/// the flows between L D E and L D S S E were 5 standard errors apart. A vertex not at
/// infinity is left as it is.
fn keep_direction_at_infinity(scene: &Scene, old: [&Vertex; 2], y: &mut [Vertex]) {
    if y.len() < 2 || !y[0].is_infinite_light(scene) {
        return;
    }
    let d = (old[0].p - old[1].p).normalize_or_zero();
    y[0].p = y[1].p + d;
    y[0].ng = -d;
    y[0].ns = -d;
}

/// A path's vertex x_i in a medium as the perturbations keep it when they move its
/// neighbours: its distance from neighbour x_n (the lens and multi-chain perturbations: the
/// eye-side one; the caustic perturbation: the chain's last delta vertex) and its medium. The
/// moved x'_i lies at that distance along the new ray; a surface in between blocks the edge,
/// and another medium there makes the path invalid ([`crate::path::full::FullPath::edge_media`]). With the
/// distance kept, the move is one of the direction alone: the distance is a coordinate of both
/// paths' measure that it does not change, and the perturbations' T keep the form they have
/// for a surface end (the lens perturbation's `densities().rev[k − 1]` is the direction's
/// density over the squared distance, the same before and after).
#[derive(Clone, Copy, Debug)]
pub(super) struct MediumEnd {
    distance: f32,
    medium: u32,
}

impl MediumEnd {
    /// x_i's, measured from x_n, if x_i is a medium vertex.
    pub(super) fn of(x: &MltPath, i: usize, n: usize) -> Option<MediumEnd> {
        let v = x.vertices();
        match (v[i].kind, v[i].medium) {
            (VertexKind::Medium, Some(medium)) => Some(MediumEnd {
                distance: (v[i].p - v[n].p).length(),
                medium,
            }),
            _ => None,
        }
    }

    /// The vertex at the kept distance from `from` along the unit direction `d`.
    pub(super) fn place(&self, scene: &Scene, from: Vec3, d: Vec3) -> Vertex {
        let phase = scene.media[self.medium as usize].phase;
        Vertex::in_medium(from + d * self.distance, self.medium, phase, -d, Rgb::WHITE)
    }
}

/// A proposal with its tentative densities (mutation choice not included).
pub struct Proposal {
    /// The proposed path ȳ.
    pub y: MltPath,
    /// T(x̄→ȳ).
    pub forward: f64,
    /// T(ȳ→x̄).
    pub backward: f64,
}

/// The mutation families of thesis §11.4.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MutationKind {
    /// §11.4.2.
    Bidirectional,
    /// §11.4.4.
    LensSubpath,
    /// §11.4.3.
    LensPerturbation,
    /// §11.4.3, paths …(L|D) S⁺ D E.
    CausticPerturbation,
    /// §11.4.3, paths … D S⁺ D S⁺ E.
    MultiChainPerturbation,
    /// Pauly, Kollig and Keller's: a point in a medium moved ([`propagation`]).
    PropagationPerturbation,
}

/// The number of mutation families ([`MutationKind::ALL`]).
pub const MUTATION_KINDS: usize = 6;

/// Selection weights of the mutations, in [`MutationKind::ALL`] order.
pub type MutationWeights = [f64; MUTATION_KINDS];

impl MutationKind {
    /// All of them, in the order of [`MltSettings::weights`].
    pub const ALL: [MutationKind; MUTATION_KINDS] = [
        MutationKind::Bidirectional,
        MutationKind::LensSubpath,
        MutationKind::LensPerturbation,
        MutationKind::CausticPerturbation,
        MutationKind::MultiChainPerturbation,
        MutationKind::PropagationPerturbation,
    ];
    /// The name used in `--stats` and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            MutationKind::Bidirectional => "bidirectional",
            MutationKind::LensSubpath => "lens_subpath",
            MutationKind::LensPerturbation => "lens_perturbation",
            MutationKind::CausticPerturbation => "caustic_perturbation",
            MutationKind::MultiChainPerturbation => "multi_chain_perturbation",
            MutationKind::PropagationPerturbation => "propagation_perturbation",
        }
    }
}

/// Settings of the MLT integrator.
#[derive(Clone, Debug)]
pub struct MltSettings {
    /// pbrt-v3's maxdepth (scattering vertices).
    pub max_depth: u32,
    /// Relative selection weights of the mutations, in [`MutationKind::ALL`] order. Defaults:
    /// bidirectional 0.4, lens subpath 0.1, lens perturbation 0.3, caustic 0.1, multi-chain 0.1
    /// (Veach's mix: mostly small perturbations, enough large moves for ergodicity), and
    /// propagation 0.1 (it suits paths with points in a medium only; where no path has one, the
    /// others' shares and the chains' random numbers are as without it).
    pub weights: MutationWeights,
    /// Lens perturbation offsets.
    pub lens: LensPerturbation,
    /// Caustic perturbation angles.
    pub caustic: caustic::CausticPerturbation,
    /// Propagation perturbation offsets.
    pub propagation: propagation::PropagationPerturbation,
    /// Bootstrap candidates (BDPT samples).
    pub bootstrap: usize,
    /// Number of chains (default 4096). A chain seeded on, or caught in, a spike of f* that
    /// its mutations rarely leave puts its whole share b/M of the image into a few pixels, so
    /// those fireflies' squared error falls as 1/M (up to M ~ the bootstrap's size). On
    /// veach-ajar at 60 s (two-stage), 1024 chains gave relMSE 0.04–0.11, the worst run with
    /// 60% of its error in 0.1% of the pixels (one of them holding a whole chain's share);
    /// 4096 chains 0.03–0.09 and 16384 chains 0.057–0.058 on a machine whose load varied
    /// (bench/README.md). Chains have no burn-in to pay for (the start-up is unbiased), so more
    /// of them cost only their states' memory.
    pub chains: usize,
    /// Mutations per pixel.
    pub mpp: f64,
    /// Samples per pixel of the Monte Carlo pass for direct lighting and L S⁺ E; 0 hands them to
    /// the chains.
    pub direct_spp: u32,
    /// Splat through the reconstruction filter.
    pub filtered: bool,
    /// The acceptance rule (`IgnoreTransitionDensities` only as a negative control).
    pub acceptance: Acceptance,
    /// Seed.
    pub seed: u64,
    /// Selective MLT (Bitterli and Jarosz 2019): the chains take only the paths one BDPT
    /// sample would add more than κ × the image's mean luminance to their pixel at the Monte
    /// Carlo pass's samples per pixel (c(x̄) > τ = κ · spp · mean, [`SelectiveSplit`]); the
    /// pass is a full BDPT render of the others, given [`SELECTIVE_SHARE`] of a time budget
    /// first and then what the chains do not need of the rest ([`FULL_SHARE_OF_LIGHT`]). None
    /// (the default): the chains take every path but direct lighting.
    pub selective: Option<f64>,
    /// Two-stage MLT: divide f* by a pilot image's brightness (None: plain f*). On by default:
    /// at 60 s it lowered relMSE on veach-ajar, veach-bidir and veach-mis and changed
    /// cornell-box within noise (bench/README.md).
    pub two_stage: Option<TwoStage>,
}

/// Two-stage MLT's settings (thesis §11.5): the pilot is an independent bootstrap-like pass of
/// BDPT samples whose contributions are summed into tiles.
#[derive(Clone, Copy, Debug)]
pub struct TwoStage {
    /// BDPT samples of the pilot pass.
    pub samples: usize,
    /// Tile size in pixels (0: 1/32 of the image's larger side, at least 4).
    pub tile: u32,
    /// Tiles darker than this fraction of the mean are raised to it.
    pub floor: f64,
}

impl Default for TwoStage {
    fn default() -> TwoStage {
        TwoStage {
            samples: 100_000,
            tile: 0,
            floor: 0.1,
        }
    }
}

impl MltSettings {
    /// Defaults for an image of `resolution` (r₂ = 10% of its larger side).
    pub fn new(max_depth: u32, resolution: (u32, u32)) -> MltSettings {
        let lens = LensPerturbation::new(0.1 * resolution.0.max(resolution.1) as f32);
        let (r1, r2) = (lens.r1, lens.r2);
        MltSettings {
            max_depth,
            weights: [0.4, 0.1, 0.3, 0.1, 0.1, 0.1],
            lens,
            caustic: caustic::CausticPerturbation {
                theta1: 1e-4,
                theta2: 0.1,
                image_steps: Some((r1, r2)),
            },
            propagation: Default::default(),
            bootstrap: 100_000,
            chains: 4096,
            mpp: 16.0,
            direct_spp: 16,
            filtered: false,
            acceptance: Acceptance::MetropolisHastings,
            seed: 0,
            selective: None,
            two_stage: Some(TwoStage::default()),
        }
    }

    /// The multi-chain perturbation: the lens perturbation's offsets, the caustic
    /// perturbation's angles.
    pub fn multi_chain(&self) -> multichain::MultiChainPerturbation {
        multichain::MultiChainPerturbation {
            lens: self.lens,
            turn: caustic::CausticPerturbation {
                image_steps: None,
                ..self.caustic
            },
        }
    }

    /// Sets the mutation weights from `name=weight,…` (e.g. `bidirectional=1,lens_perturbation=0.5`):
    /// the named mutations get their weights and the unnamed ones 0, so that naming some
    /// mutations runs only those. The bidirectional mutation must have a positive weight (it
    /// makes the chains ergodic); a name given twice is an error.
    pub fn set_weights(&mut self, spec: &str) -> Result<(), String> {
        let mut weights = [0.0; MUTATION_KINDS];
        let mut named = [false; MUTATION_KINDS];
        for item in spec.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            let (name, w) = item
                .split_once('=')
                .ok_or_else(|| format!("--mutations: expected name=weight, got \"{item}\""))?;
            let name = name.trim();
            let kind = MutationKind::ALL.iter().find(|k| k.name() == name).ok_or_else(|| {
                let names: Vec<&str> = MutationKind::ALL.iter().map(|k| k.name()).collect();
                format!("--mutations: unknown mutation \"{name}\" (known: {})", names.join(", "))
            })?;
            let w: f64 = w
                .trim()
                .parse()
                .ok()
                .filter(|w: &f64| w.is_finite() && *w >= 0.0)
                .ok_or_else(|| format!("--mutations: weight of {name} must be a number ≥ 0, got \"{w}\""))?;
            if std::mem::replace(&mut named[*kind as usize], true) {
                return Err(format!("--mutations: {name} is named twice"));
            }
            weights[*kind as usize] = w;
        }
        if !named.contains(&true) {
            return Err("--mutations: no mutation named (expected name=weight,…)".into());
        }
        let bidirectional = MutationKind::Bidirectional as usize;
        if weights[bidirectional] <= 0.0 {
            return Err(if named[bidirectional] {
                "--mutations: the bidirectional mutation needs a positive weight (it makes the chain ergodic)".into()
            } else {
                "--mutations: the mutations not named get weight 0, and the bidirectional mutation needs a \
                 positive weight (it makes the chain ergodic): add bidirectional=W"
                    .into()
            });
        }
        self.weights = weights;
        Ok(())
    }

    fn domain(&self, film: &Film) -> PathDomain {
        let b = film.pixel_bounds();
        PathDomain {
            max_edges: self.max_depth as usize + 1,
            min_edges: if self.direct_spp > 0 { 3 } else { 1 },
            specular_in_monte_carlo: Default::default(),
            raster: (b.min.as_vec2(), b.max.as_vec2()),
            pilot: None,
            selective: None,
        }
    }
}

/// Proposal and acceptance counts of one mutation (the project's one step counter).
pub type MutationCounts = mcmc::StepCounts;

/// True if `kind` can mutate `x` (its suitability, which enters T).
fn suitable(scene: &Scene, kind: MutationKind, x: &MltPath) -> bool {
    match kind {
        MutationKind::Bidirectional => true,
        MutationKind::LensSubpath => lens::lens_subpath_suitable(x),
        MutationKind::LensPerturbation => LensPerturbation::suitable(x),
        MutationKind::CausticPerturbation => caustic::CausticPerturbation::suitable(scene, x),
        MutationKind::MultiChainPerturbation => multichain::MultiChainPerturbation::suitable(scene, x),
        MutationKind::PropagationPerturbation => propagation::PropagationPerturbation::suitable(scene, x),
    }
}

/// The mutations' selection weights at `x`, in [`MutationKind::ALL`] order: the settings'
/// weights, zero for the mutations that cannot mutate `x`.
fn suitable_weights(scene: &Scene, settings: &MltSettings, x: &MltPath) -> MutationWeights {
    std::array::from_fn(|i| match suitable(scene, MutationKind::ALL[i], x) {
        true => settings.weights[i],
        false => 0.0,
    })
}

/// The probability of choosing `kind` from the weights `suitable_weights` gives at a path.
fn choice_probability(weights: &MutationWeights, kind: MutationKind) -> f64 {
    let total: f64 = weights.iter().sum();
    if total > 0.0 {
        weights[kind as usize] / total
    } else {
        0.0
    }
}

/// Proposes with one mutation (`u_image`: the lens subpath mutation's next image point).
pub fn propose(
    cx: &mut MutationContext,
    settings: &MltSettings,
    kind: MutationKind,
    x: &MltPath,
    u_image: Vec2,
) -> Option<Proposal> {
    match kind {
        MutationKind::Bidirectional => bidirectional::propose(cx, x),
        MutationKind::LensSubpath => lens::propose_lens_subpath(cx, x, u_image),
        MutationKind::LensPerturbation => settings.lens.propose(cx, x),
        MutationKind::CausticPerturbation => settings.caustic.propose(cx, x),
        MutationKind::MultiChainPerturbation => settings.multi_chain().propose(cx, x),
        MutationKind::PropagationPerturbation => settings.propagation.propose(cx, x),
    }
}

/// One path-space Markov chain.
pub struct MltChain<'a> {
    settings: &'a MltSettings,
    domain: PathDomain,
    /// The current path.
    pub state: MltPath,
    rng: Rng,
    /// Per-mutation counts, in [`MutationKind::ALL`] order.
    pub counts: [MutationCounts; MUTATION_KINDS],
    /// Mutations spent at each path length (edges).
    pub lengths: Vec<u64>,
    /// Per class of paths and stuck-run figures (since the chain started or was resumed).
    pub diagnostics: diagnostics::ChainDiagnostics,
    /// Rays traced.
    pub rays: LocalRayCount,
    buffers: PathBuffers,
    /// The mutation weights suitable for `state` (kept while it stays the state).
    weights: Option<MutationWeights>,
}

impl<'a> MltChain<'a> {
    /// A chain starting at `state` with random stream `stream`.
    pub fn new(settings: &'a MltSettings, domain: PathDomain, state: MltPath, stream: u64) -> MltChain<'a> {
        let rng = Rng::new(settings.seed, 0x4D4C_5400_0000 + stream);
        MltChain {
            settings,
            domain,
            state,
            rng,
            counts: Default::default(),
            lengths: Vec::new(),
            diagnostics: Default::default(),
            rays: LocalRayCount::default(),
            buffers: PathBuffers::default(),
            weights: None,
        }
    }
}

impl MarkovChain for MltChain<'_> {
    fn step(&mut self, scene: &Scene, splats: &mut Splats) {
        let s = self.settings;
        let x = &self.state;
        let weights = *self.weights.get_or_insert_with(|| suitable_weights(scene, s, x));
        let total: f64 = weights.iter().sum();
        let mut u = self.rng.uniform_f64() * total;
        let mut kind = MutationKind::Bidirectional;
        for (k, w) in MutationKind::ALL.iter().zip(&weights) {
            if *w > 0.0 {
                kind = *k;
                if u < *w {
                    break;
                }
                u -= w;
            }
        }
        // The lens subpath mutation's image point: uniform and independent (a stratified
        // sequence, as the thesis suggests, makes the chain depend on time and biased the
        // image measurably in our tests).
        let u_image = if kind == MutationKind::LensSubpath {
            Vec2::new(self.rng.uniform_f32(), self.rng.uniform_f32())
        } else {
            Vec2::ZERO
        };
        let mut cx = MutationContext {
            scene,
            domain: &self.domain,
            rng: &mut self.rng,
            rays: &mut self.rays,
            buffers: &mut self.buffers,
        };
        let proposal = propose(&mut cx, s, kind, x, u_image);
        let counts = &mut self.counts[kind as usize];
        counts.proposed += 1;
        let mut weights_y = [0.0; MUTATION_KINDS];
        let a = match &proposal {
            None => 0.0,
            Some(p) => {
                weights_y = suitable_weights(scene, s, &p.y);
                let forward = choice_probability(&weights, kind) * p.forward;
                let backward = choice_probability(&weights_y, kind) * p.backward;
                let t = Tentative::Densities { forward, backward };
                acceptance_probability(x.fstar, p.y.fstar, t, s.acceptance, kind.name()).unwrap_or(0.0)
            }
        };
        counts.acceptance_sum += a;
        if let Some(p) = &proposal {
            if a > 0.0 {
                splats.add(p.y.p_raster, p.y.splat_value(a));
            }
        }
        if a < 1.0 {
            splats.add(x.p_raster, x.splat_value(1.0 - a));
        }
        let moved = proposal.is_some() && self.rng.uniform_f64() < a;
        self.diagnostics.record(x, kind, a, moved);
        if let Some(p) = proposal {
            if moved {
                let old = std::mem::replace(&mut self.state, p.y);
                self.weights = Some(weights_y);
                self.buffers.give(old.path.vertices);
                counts.accepted += 1;
            } else {
                self.buffers.give(p.y.path.vertices);
            }
        }
        let k = self.state.edges();
        if self.lengths.len() <= k {
            self.lengths.resize(k + 1, 0);
        }
        self.lengths[k] += 1;
    }
}

/// Which stream of BDPT samples a bootstrap-like pass draws.
#[derive(Clone, Copy)]
enum Pass {
    /// The start-up (b and the seeds).
    Bootstrap,
    /// Two-stage MLT's pilot, independent of the start-up.
    Pilot,
    /// The image-brightness estimate that parts L S⁺ E between the Monte Carlo pass and the
    /// chains, independent of both.
    Brightness,
}

/// BDPT samples of [`image_mean_estimate`].
const BRIGHTNESS_SAMPLES: usize = 8192;

/// A quick estimate of the image's mean luminance, every path length counted (k = 1 …
/// `domain.max_edges`): [`BRIGHTNESS_SAMPLES`] BDPT samples, summed in index order (the same
/// whatever the threads). It sets which lights' L S⁺ E paths the Monte Carlo pass takes,
/// selective MLT's τ, and with [`light_estimate`] plain MLT's pass's share of a time budget.
fn image_mean_estimate(scene: &Scene, settings: &MltSettings, domain: &PathDomain, film: &Film) -> f64 {
    let all = PathDomain {
        min_edges: 1,
        specular_in_monte_carlo: Default::default(),
        ..domain.clone()
    };
    light_estimate(scene, settings, &all, film)
}

/// The mean luminance of the paths of `domain` (the chains' paths, or with
/// [`image_mean_estimate`]'s domain every path) over the image, from the same
/// [`BRIGHTNESS_SAMPLES`] BDPT samples as [`image_mean_estimate`] (so that the two are
/// compared sample by sample), summed in index order.
fn light_estimate(scene: &Scene, settings: &MltSettings, domain: &PathDomain, film: &Film) -> f64 {
    use rayon::prelude::*;
    let all = PathDomain {
        pilot: None,
        selective: None,
        ..domain.clone()
    };
    let sums: Vec<f64> = (0..BRIGHTNESS_SAMPLES)
        .into_par_iter()
        .map(|i| {
            let mut rays = LocalRayCount::default();
            bootstrap_sample(scene, settings, &all, film, i, false, None, Pass::Brightness, &mut rays)
                .iter()
                .map(|c| c.0)
                .sum()
        })
        .collect();
    sums.iter().sum::<f64>() / BRIGHTNESS_SAMPLES as f64
}

/// The share of a time budget selective MLT gives its Monte Carlo pass (BDPT), the split's
/// threshold estimate included.
pub const SELECTIVE_SHARE: f64 = 0.5;

/// Selective MLT's split for `kappa` ([`MltSettings::selective`]): τ = κ · N · L̄, the image's
/// mean luminance L̄ from [`image_mean_estimate`], N the pass's samples per pixel — with a time
/// budget, those its share of it is expected to give, at the rate the estimate's BDPT samples
/// ran at. Returns the split and L̄. (The split's c(x̄) counts homogeneous media through
/// [`crate::path::full::PathDensities::with_media`]; the render refuses selective MLT with a
/// grid medium, and without the pass.)
fn selective_split(
    scene: &Scene,
    settings: &MltSettings,
    domain: &PathDomain,
    film: &Film,
    kappa: f64,
    time: Option<f64>,
) -> (SelectiveSplit, f64) {
    let started = std::time::Instant::now();
    let mean = image_mean_estimate(scene, settings, domain, film);
    let pixels = film.pixel_bounds().area().max(1) as f64;
    let spp = match time {
        Some(t) => {
            let rate = BRIGHTNESS_SAMPLES as f64 / started.elapsed().as_secs_f64().max(1e-6);
            (rate * t * SELECTIVE_SHARE / pixels).max(1.0)
        }
        None => settings.direct_spp as f64,
    };
    let split = SelectiveSplit {
        tau: kappa * spp * mean,
        min_edges: domain.min_edges,
    };
    (split, mean)
}

/// A part of the image gets its whole share of a time budget once it holds this share of the
/// light, less in proportion below it: selective MLT's chains (b over the image's mean) the rest
/// after the pass's share, plain MLT's Monte Carlo pass its [`MONTE_CARLO_SHARE`] (its paths'
/// share of the light from the same 8192 BDPT samples that estimate the image's mean).
pub const FULL_SHARE_OF_LIGHT: f64 = 0.1;

/// Selective MLT's start-up, from its Monte Carlo pass of `samples` pixel samples: b = the
/// Σ w of the paths they left to the chains over `samples` (the estimate the bootstrap makes
/// from its own samples, from the pass's many more), and the chains' seeds, drawn ∝ w from
/// those paths ([`SeedReservoir`]). Returns the bootstrap (without per-candidate weights),
/// the chain states and the seeds that failed to become one.
fn selective_start_up(
    scene: &Scene,
    domain: &PathDomain,
    side: &LeftToChains,
    samples: u64,
    stats: &mut MltStats,
) -> (Bootstrap, Vec<MltPath>, u64) {
    let seeds = side.seeds.lock().unwrap_or_else(|e| e.into_inner());
    let (b, b_std_error) = seeds.b(samples);
    let paths = seeds.seeds();
    drop(seeds);
    use rayon::prelude::*;
    let states: Vec<Option<MltPath>> = paths
        .into_par_iter()
        .map(|p| MltPath::evaluate(scene, p, domain, &[], &mut LocalRayCount::default()))
        .collect();
    let failures = states.iter().filter(|s| s.is_none()).count() as u64;
    stats.b = b;
    stats.b_std_error = b_std_error;
    stats.bootstrap_samples = samples as usize;
    stats.bootstrap_requested = samples as usize;
    stats.seed_failures = failures;
    let boot = Bootstrap {
        b,
        b_std_error,
        ..Default::default()
    };
    (boot, states.into_iter().flatten().collect(), failures)
}

/// One bootstrap candidate: the BDPT sample with index `i` through a uniformly chosen point of
/// the film, and for each of its (s, t) paths inside the chains' domain the MIS-weighted
/// f*/p, the raster position, the MIS-weighted value (its contribution to the image estimate
/// of the BDPT sample) and (with `keep_paths`) the path itself; `keep_only = Some(k)` keeps
/// the path of the k-th entry only (the entries are the same whatever is kept).
#[allow(clippy::too_many_arguments)]
fn bootstrap_sample(
    scene: &Scene,
    settings: &MltSettings,
    domain: &PathDomain,
    film: &Film,
    i: usize,
    keep_paths: bool,
    keep_only: Option<usize>,
    pass: Pass,
    rays: &mut LocalRayCount,
) -> Vec<(f64, Vec2, Rgb, Option<FullPath>)> {
    let max_depth = settings.max_depth as usize;
    let stream = match pass {
        Pass::Bootstrap => settings.seed ^ 0xB0075,
        Pass::Pilot => settings.seed ^ 0x9170_7000,
        Pass::Brightness => settings.seed ^ 0xB216_4700,
    };
    let mut sampler = Sampler::new(&SamplerConfig::random(1), IVec2::ZERO, IVec2::ONE, stream);
    sampler.start_pixel_sample((0, 0), i as u64);
    let b = film.pixel_bounds();
    let u = sampler.get_2d();
    let p_film = b.min.as_vec2() + u * (b.max - b.min).as_vec2();
    let ray = scene.camera.generate_ray(p_film, sampler.get_2d());
    let (mut camera, mut light) = (Vec::new(), Vec::new());
    camera_subpath(scene, ray, &mut sampler, max_depth + 2, &mut camera, rays);
    light_subpath(scene, &mut sampler, max_depth + 1, &mut light, rays);
    let mut out = Vec::new();
    let light_splats = super::bdpt::LightSplats::of(film);
    // Paths of k edges have depth k − 1.
    let depths = domain.min_edges.saturating_sub(1)..=domain.max_edges - 1;
    for (s, t) in strategies(light.len(), camera.len(), depths) {
        let Some(c) = connect(
            scene,
            &mut light,
            &mut camera,
            s,
            t,
            &mut sampler,
            MisHeuristic::Power,
            rays,
        ) else {
            continue;
        };
        // s = 0 is the one strategy that can make a path with delta vertices only inside
        // (L S⁺ E, which the Monte Carlo pass may own): ask the domain then.
        if s == 0
            && state::all_interior_delta(&camera[..t])
            && domain.specular_in_monte_carlo.owns(scene, &camera[t - 1])
        {
            continue;
        }
        // Selective MLT: the paths BDPT samples well are the pass's. (Its render seeds the
        // chains from the pass, not from here; this keeps `start_up` and `bootstrap_candidates`
        // right for a selective domain.)
        if let Some(split) = &domain.selective {
            if split
                .owned_path(scene, (&light, &camera), (s, t), c.sampled.as_ref(), c.l, rays)
                .is_none()
            {
                continue;
            }
        }
        let p_raster = c.p_raster.unwrap_or(p_film);
        // Light tracing (t = 1): weighed as BDPT's splats (on the film's pixels only).
        let v = match c.p_raster {
            Some(p) if t == 1 => match light_splats.weigh(p, c.l * c.weight) {
                Some(v) => v,
                None => continue,
            },
            _ => c.l * c.weight,
        };
        let pilot = domain.pilot.as_ref().map_or(1.0, |p| p.weight(p_raster));
        let w = v.luminance() as f64 * pilot;
        if !(w > 0.0) || !w.is_finite() {
            continue;
        }
        let keep = keep_paths && keep_only.is_none_or(|k| k == out.len());
        let path = keep.then(|| FullPath::from_connection(&light, &camera, s, t, c.sampled));
        out.push((w, p_raster, v, path));
    }
    out
}

/// The chain states the BDPT sample with index `i` offers (see [`start_up`]), each with its
/// MIS-weighted f*/p: averaged over `i`, Σ w·h(x̄) estimates ∫ f* h dμ for any h. The tests
/// use them as draws from the chains' target distribution (importance-weighted).
pub fn bootstrap_candidates(
    scene: &Scene,
    settings: &MltSettings,
    domain: &PathDomain,
    film: &Film,
    i: usize,
) -> Vec<(f64, MltPath)> {
    let mut rays = LocalRayCount::default();
    bootstrap_sample(scene, settings, domain, film, i, true, None, Pass::Bootstrap, &mut rays)
        .into_iter()
        .filter_map(|(w, _, _, p)| Some((w, MltPath::evaluate(scene, p?, domain, &[], &mut rays)?)))
        .collect()
}

/// Two-stage MLT's pilot (thesis §11.5): `two.samples` BDPT samples, independent of the
/// start-up's, summed tile by tile into the mean luminance of the chains' part of the image.
/// `None` if they found no light.
pub fn pilot(scene: &Scene, settings: &MltSettings, two: &TwoStage, domain: &PathDomain, film: &Film) -> Option<Pilot> {
    let never = AtomicBool::new(false);
    pilot_limited(
        scene,
        settings,
        two,
        domain,
        film,
        &PhaseLimit::unlimited(&never),
        |_: &[(Vec2, Rgb)]| {},
    )
    .0
}

/// [`pilot`] as a fixed phase of a render: its samples in chunks, ending early (with the
/// samples done, a prefix of the pilot's) when `limit`'s deadline passes or its stop flag is
/// set (an interrupted pilot gives `None`). Its samples are BDPT samples of the chains' part
/// of the image like the bootstrap's: each kept chunk's (raster position, value) go to
/// `on_splats`, in chunk order (`pixels / samples` × their sum estimates that part).
pub fn pilot_limited(
    scene: &Scene,
    settings: &MltSettings,
    two: &TwoStage,
    domain: &PathDomain,
    film: &Film,
    limit: &PhaseLimit,
    mut on_splats: impl FnMut(&[(Vec2, Rgb)]),
) -> (Option<Pilot>, PhaseEnd) {
    let b = film.pixel_bounds();
    let (w, h) = (b.width(), b.height());
    let tile = if two.tile > 0 {
        two.tile
    } else {
        (w.max(h) as u32 / 32).max(4)
    };
    let tiles = (w.div_ceil(tile as usize), h.div_ceil(tile as usize));
    let plain = PathDomain {
        pilot: None,
        ..domain.clone()
    };
    let origin = b.min.as_vec2();
    let grid = Pilot {
        tile,
        tiles,
        origin,
        inverse: vec![1.0; tiles.0 * tiles.1],
    };
    // Fixed chunks summed in order, so that the sums (and b, which divides by them) do not
    // depend on how the threads split the work: every shard of a render gets the same pilot.
    let mut sums = vec![0.0f64; tiles.0 * tiles.1];
    let end = run_chunks(
        two.samples,
        CHUNK,
        limit,
        |range| {
            let mut acc = vec![0.0f64; tiles.0 * tiles.1];
            let mut splats = Vec::new();
            let mut rays = LocalRayCount::default();
            for i in range {
                if limit.stopped() {
                    return None;
                }
                for (wt, p, v, _) in
                    bootstrap_sample(scene, settings, &plain, film, i, false, None, Pass::Pilot, &mut rays)
                {
                    acc[grid.tile_of(p)] += wt;
                    splats.push((p, v));
                }
            }
            Some((acc, splats))
        },
        |chunks| {
            for (chunk, splats) in &chunks {
                sums.iter_mut().zip(chunk).for_each(|(x, y)| *x += y);
                on_splats(splats);
            }
        },
    );
    if end.interrupted {
        return (None, end);
    }
    // Σ w / n is the image's mean luminance; a tile's share of it, over its share of the
    // pixels, is the tile's mean.
    let pixels = (w * h) as f64;
    let means: Vec<f64> = sums
        .iter()
        .enumerate()
        .map(|(t, s)| {
            let (tx, ty) = (t % tiles.0, t / tiles.0);
            let tw = (w - tx * tile as usize).min(tile as usize);
            let th = (h - ty * tile as usize).min(tile as usize);
            s / end.done.max(1) as f64 * pixels / (tw * th) as f64
        })
        .collect();
    // A 3×3 box blur over the tiles: a pilot that errs low in a tile gives the bootstrap's and
    // the chains' paths there large weights, so it is smoothed rather than trusted tile by tile.
    let (cols, rows) = (tiles.0 as isize, tiles.1 as isize);
    let blurred: Vec<f64> = (0..means.len() as isize)
        .map(|t| {
            let (tx, ty) = (t % cols, t / cols);
            let (mut sum, mut n) = (0.0, 0.0);
            for y in (ty - 1).max(0)..=(ty + 1).min(rows - 1) {
                for x in (tx - 1).max(0)..=(tx + 1).min(cols - 1) {
                    sum += means[(y * cols + x) as usize];
                    n += 1.0;
                }
            }
            sum / n
        })
        .collect();
    (Pilot::from_tile_means(tile, tiles, origin, &blurred, two.floor), end)
}

/// The start-up (thesis §11.3): `settings.bootstrap` BDPT samples estimate b, and
/// `settings.chains` of their paths, resampled ∝ their MIS-weighted f*/p, are the chains'
/// first states. Returns the bootstrap, the states and the number of seeds that could not be
/// rebuilt (0 unless the candidate's path fails its own re-evaluation).
pub fn start_up(
    scene: &Scene,
    settings: &MltSettings,
    domain: &PathDomain,
    film: &Film,
) -> (Bootstrap, Vec<MltPath>, u64) {
    let never = AtomicBool::new(false);
    let (boot, states, failures, _) = start_up_limited(
        scene,
        settings,
        domain,
        film,
        settings.bootstrap,
        &PhaseLimit::unlimited(&never),
        |_| {},
    );
    (boot, states, failures)
}

/// [`start_up`] as a fixed phase of a render: the first `candidates` bootstrap samples in
/// chunks, ending early (a prefix of them) when `limit`'s deadline passes or its stop flag is
/// set (then no chain is seeded), with each kept chunk's image contributions (raster
/// position, MIS-weighted value: the bootstrap's own estimate of the chains' part of the
/// image, `pixels / candidates` × their sum) given to `on_splats` in chunk order.
pub fn start_up_limited(
    scene: &Scene,
    settings: &MltSettings,
    domain: &PathDomain,
    film: &Film,
    candidates: usize,
    limit: &PhaseLimit,
    on_splats: impl FnMut(&[(Vec2, Rgb)]),
) -> (Bootstrap, Vec<MltPath>, u64, PhaseEnd) {
    // The start-up's BDPT sample `i`: its candidates, without their paths.
    let sample = |i: usize, rays: &mut LocalRayCount| {
        bootstrap_sample(scene, settings, domain, film, i, false, None, Pass::Bootstrap, rays)
    };
    let (boot, end) = Bootstrap::run_limited(
        candidates,
        CHUNK,
        limit,
        |i, splats| {
            let mut rays = LocalRayCount::default();
            let cands = sample(i, &mut rays);
            splats.extend(cands.iter().map(|&(_, p, v, _)| (p, v)));
            cands.iter().map(|(w, _, _, _)| w).sum()
        },
        on_splats,
    );
    if end.interrupted {
        return (boot, Vec::new(), 0, end);
    }
    let seeds = boot.select(settings.chains, settings.seed);
    // The seeds' paths, rebuilt in parallel (each from its own candidate and stream, kept in
    // seed order: the result does not depend on the threads).
    use rayon::prelude::*;
    let rebuilt: Vec<Option<Option<MltPath>>> = seeds
        .par_iter()
        .enumerate()
        .map(|(c, &i)| {
            if limit.stopped() {
                return None;
            }
            let mut rays = LocalRayCount::default();
            // The entry is chosen from the weights, then only its path is built (building
            // every entry's path costs more than drawing the sample twice).
            let cands = sample(i, &mut rays);
            let total: f64 = cands.iter().map(|(w, _, _, _)| w).sum();
            let mut rng = Rng::new(settings.seed, 0x5EED_0000 + c as u64);
            let mut u = rng.uniform_f64() * total;
            let mut chosen = None;
            for (k, (w, _, _, _)) in cands.iter().enumerate() {
                chosen = Some(k);
                if u < *w {
                    break;
                }
                u -= w;
            }
            let path = chosen.and_then(|k| {
                let mut kept = bootstrap_sample(
                    scene,
                    settings,
                    domain,
                    film,
                    i,
                    true,
                    Some(k),
                    Pass::Bootstrap,
                    &mut rays,
                );
                kept.get_mut(k).and_then(|e| e.3.take())
            });
            Some(path.and_then(|p| MltPath::evaluate(scene, p, domain, &[], &mut rays)))
        })
        .collect();
    if rebuilt.iter().any(Option::is_none) {
        let end = PhaseEnd {
            interrupted: true,
            ..end
        };
        return (boot, Vec::new(), 0, end);
    }
    let mut states = Vec::with_capacity(seeds.len());
    let mut failures = 0;
    for state in rebuilt.into_iter().flatten() {
        match state {
            Some(state) => states.push(state),
            None => failures += 1,
        }
    }
    (boot, states, failures, end)
}

/// The chains' first states for `settings` (see [`start_up`]).
pub fn seed_states(scene: &Scene, settings: &MltSettings, domain: &PathDomain, film: &Film) -> Vec<MltPath> {
    start_up(scene, settings, domain, film).1
}

/// What an MLT render did (for `--stats`).
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct MltStats {
    /// b = ∫f* (mean image luminance of the chains' part, from the bootstrap).
    pub b: f64,
    /// Selective MLT's threshold τ on the paths' BDPT value (None: not selective).
    pub selective_tau: Option<f64>,
    /// Plain MLT with a time budget: the Monte Carlo pass's estimated share of the light and
    /// the share of the budget it got for it ([`FULL_SHARE_OF_LIGHT`]; None: not measured).
    pub monte_carlo_share: Option<(f64, f64)>,
    /// Standard error of b.
    pub b_std_error: f64,
    /// Bootstrap candidates (BDPT samples) used.
    pub bootstrap_samples: usize,
    /// Bootstrap candidates asked for (more than used when a time budget cut it short).
    pub bootstrap_requested: usize,
    /// True if a time budget cut the bootstrap short.
    pub bootstrap_truncated: bool,
    /// Two-stage MLT: the pilot's samples used.
    pub pilot_samples: Option<usize>,
    /// True if the chains made no mutation and the chains' part of the image is the
    /// bootstrap's estimate.
    pub image_from_bootstrap: bool,
    /// Chains run.
    pub chains: usize,
    /// Mutations made.
    pub mutations: u64,
    /// Seeds whose path could not be rebuilt from its bootstrap sample (should be 0).
    pub seed_failures: u64,
    /// Per mutation: proposed, accepted.
    pub mutation_counts: Vec<(String, MutationCounts)>,
    /// Mutations spent at each path length (index = edges).
    pub path_lengths: Vec<u64>,
    /// Splats dropped for being NaN, infinite or negative.
    pub nan_or_inf_samples: u64,
    /// The Monte Carlo pass.
    pub direct: Option<RenderStats>,
    /// Wall time of the chains, seconds.
    pub chain_seconds: f64,
    /// True if stopped early.
    pub interrupted: bool,
    /// A message when no bootstrap path carried light.
    pub message: Option<String>,
    /// Two-stage MLT: the pilot's tiles (columns, rows).
    pub pilot_tiles: Option<(usize, usize)>,
    /// Chains of a resumed checkpoint whose saved path failed its re-evaluation and that
    /// restarted from their bootstrap seed ([`checkpoint`]; should be 0).
    pub resume_reseeded: u64,
    /// Per class of paths (signature): the share of the chains' steps and each mutation's
    /// proposals and acceptances from there, largest share first (a resumed render counts
    /// from its resumption).
    pub path_classes: Vec<diagnostics::PathClassStats>,
    /// How long the chains stood still (a resumed render counts from its resumption).
    pub stuck: diagnostics::StuckStats,
}

/// Renders with MLT: the Monte Carlo pass into `direct_film`, the chains into `film`; the
/// caller adds `direct_film.image(1/spp)` and `film.image(scale)` with the returned scale.
/// `time` is the wall-clock budget of the whole: a quarter for the Monte Carlo pass, at most
/// [`START_UP_SHARE`] for the pilot and the bootstrap together (fewer samples when they must),
/// the chains the rest. (Chains that could not run leave the bootstrap's estimate in
/// [`MltRun::bootstrap_image`], which this function does not return: see
/// [`render_mlt_job`].)
#[allow(clippy::too_many_arguments)]
pub fn render_mlt(
    scene: &Scene,
    settings: &MltSettings,
    film: &Film,
    direct_film: &Film,
    time: Option<f64>,
    preview_every: Option<f64>,
    stop: &AtomicBool,
    progress: &(dyn Fn(u64, u64) + Sync),
    preview: &mut dyn FnMut(&Film, f64),
) -> (MltStats, f64, u64) {
    let mut job = ChainJob::whole();
    let r = render_mlt_job(
        scene,
        settings,
        film,
        direct_film,
        time,
        preview_every,
        &mut job,
        stop,
        progress,
        preview,
    );
    match r {
        Ok(run) => (run.stats, run.scale, run.samples.done),
        // Only a resumed chain state can fail to decode, and there is none.
        Err(e) => (
            MltStats {
                message: Some(e.0),
                ..Default::default()
            },
            0.0,
            0,
        ),
    }
}

/// What [`render_mlt_job`] did, with what a partial film of it needs.
#[derive(Clone, Debug, Default)]
pub struct MltRun {
    /// Statistics (the chains' counts include a resumed checkpoint's).
    pub stats: MltStats,
    /// The chains' splat scale b · pixels / mutations.
    pub scale: f64,
    /// The Monte Carlo pass's sample indices in `direct_film` (a resumed checkpoint's
    /// included).
    pub samples: SampleRange,
    /// The chains section (`None` if the chains did not start: interrupted before).
    pub info: Option<ChainsInfo>,
    /// The chains' final state, when the job asked to keep it.
    pub chain_state: Option<Vec<u8>>,
    /// The bootstrap's estimate of the chains' part of the image (scaled), when the chains
    /// made no mutation: the caller uses it instead of `film.image(scale)`.
    pub bootstrap_image: Option<crate::film::image::Image>,
}

/// The chains of an MLT render ([`ChainFamily`]): chain `j` starts at the bootstrap's seed
/// path `states[j]` with random stream `j`; a resumed chain whose saved path fails its
/// re-evaluation restarts from that seed ([`checkpoint::read_chain`]), counted in `reseeded`.
struct MltFamily<'a> {
    scene: &'a Scene,
    settings: &'a MltSettings,
    domain: &'a PathDomain,
    states: &'a [MltPath],
    reseeded: AtomicU64,
}

impl<'a> ChainFamily for MltFamily<'a> {
    type Chain = MltChain<'a>;

    fn fresh(&self, j: usize) -> MltChain<'a> {
        MltChain::new(self.settings, self.domain.clone(), self.states[j].clone(), j as u64)
    }

    fn read(&self, j: usize, r: &mut StateReader) -> Result<MltChain<'a>, StateError> {
        let (chain, rebuilt) = checkpoint::read_chain(self.scene, self.fresh(j), &self.states[j], r)?;
        self.reseeded.fetch_add(u64::from(!rebuilt), Ordering::Relaxed);
        Ok(chain)
    }

    fn write(&self, chain: &MltChain<'a>, w: &mut StateWriter) {
        checkpoint::write_chain(chain, w);
    }
}

/// [`render_mlt`] for a [`ChainJob`]: the shard's share of the Monte Carlo pass's sample
/// indices and of the chains (every shard runs the whole bootstrap), continuing a checkpoint
/// whose sums the caller has put in `film` and `direct_film`. `job.on_round` gets the state
/// after every pass of the Monte Carlo pass and every round of the chains. An error if the
/// checkpoint's chain state does not belong to this render.
#[allow(clippy::too_many_arguments)]
pub fn render_mlt_job(
    scene: &Scene,
    settings: &MltSettings,
    film: &Film,
    direct_film: &Film,
    time: Option<f64>,
    preview_every: Option<f64>,
    job: &mut ChainJob,
    stop: &AtomicBool,
    progress: &(dyn Fn(u64, u64) + Sync),
    preview: &mut dyn FnMut(&Film, f64),
) -> Result<MltRun, StateError> {
    let mut stats = MltStats::default();
    let mut domain = settings.domain(film);
    let start = std::time::Instant::now();
    let mut image_mean = 0.0;
    // Plain MLT: the Monte Carlo pass's share of a time budget, less than a quarter when its
    // paths hold under `FULL_SHARE_OF_LIGHT` of the light: where they hold none, as with a
    // light inside glass, a quarter of the budget would go to an image of nothing.
    let mut pass_share = MONTE_CARLO_SHARE;
    if let Some(kappa) = settings.selective {
        let (split, mean) = selective_split(scene, settings, &domain, film, kappa, time);
        domain.selective = Some(split);
        image_mean = mean;
        stats.selective_tau = domain.selective.map(|s| s.tau);
    } else if settings.direct_spp > 0 && !scene.has_media() {
        // (In media the pass is the volumetric path tracer, which has no specular tail: the
        // chains keep every L S⁺ E path.)
        let mean = image_mean_estimate(scene, settings, &domain, film);
        domain.specular_in_monte_carlo = MonteCarloLights::choose(
            scene,
            mean,
            settings.direct_spp as f64,
            film.pixel_bounds().area() as f64,
            settings.chains as f64,
        );
        if time.is_some() && mean > 0.0 {
            let light = (1.0 - light_estimate(scene, settings, &domain, film) / mean).clamp(0.0, 1.0);
            pass_share = MONTE_CARLO_SHARE * (light / FULL_SHARE_OF_LIGHT).min(1.0);
            stats.monte_carlo_share = Some((light, pass_share));
        }
    }
    // The Monte Carlo pass: direct lighting (paths of at most two edges) and L S⁺ E by a depth-1 path
    // tracer. With a time budget, it gets a quarter of it (whole passes; less when its paths
    // hold little of the light, below), the pilot and the
    // bootstrap at most `START_UP_SHARE`, the chains the rest. Selective MLT's pass is BDPT,
    // with `SELECTIVE_SHARE` of the budget first (below).
    // Depth 1, and on through specular bounces: the paths outside the chains' domain.
    let owned = &domain.specular_in_monte_carlo;
    // The light seen directly (depth 0) by camera rays and light points joined to the lens,
    // the transmittance evaluated (`emitted`): the path tracers' camera rays alone miss a light
    // smaller than a pixel, and through a medium meet it only with probability Tr.
    let pt = PathIntegrator {
        specular_tail: if owned.is_empty() { 0 } else { settings.max_depth },
        specular_tail_lights: owned.owned.clone(),
        skip_emitted: true,
        ..PathIntegrator::new(1)
    };
    // Depth 1 through media: a scattering point in a medium is a vertex as a surface is.
    let volumetric = VolPathIntegrator {
        skip_emitted: true,
        ..VolPathIntegrator::new(1)
    };
    let with_emitted = WithEmitted {
        emitted: EmittedIntegrator {
            light: LightSplats::of(direct_film),
        },
        rest: if scene.has_media() { &volumetric } else { &pt },
    };
    // The start-up's own estimate of the chains' part of the image, the image when the chains
    // cannot start: the bootstrap's splats (`pixels / candidates` × them), or selective MLT's
    // pass's estimates of the paths it left (over its samples per pixel).
    let boot_film = std::sync::Arc::new(film.blank());
    // Selective MLT: the pass's BDPT samples are the chains' start-up too.
    let left = domain.selective.map(|split| LeftToChains {
        split,
        seeds: std::sync::Arc::new(std::sync::Mutex::new(SeedReservoir::new(
            settings.chains,
            settings.seed,
        ))),
        film: boot_film.clone(),
        filtered: settings.filtered,
    });
    let bdpt = super::bdpt::BdptIntegrator {
        light: LightSplats::of(direct_film),
        leave_to_chains: left.clone(),
        ..super::bdpt::BdptIntegrator::new(settings.max_depth)
    };
    // (At least one pass whatever its share: `monte_carlo_pass`.)
    let (integrator, share): (&dyn super::SampleIntegrator, f64) = match domain.selective {
        Some(_) => (&bdpt, SELECTIVE_SHARE),
        None => (&with_emitted, pass_share),
    };
    let plan = MonteCarloPlan {
        spp: settings.direct_spp,
        seed: settings.seed,
        time: time.map(|t| (t * share - start.elapsed().as_secs_f64()).max(0.0)),
        at_most_spp: false,
        scene_sampler: left.is_some(),
        done: 0,
    };
    let (mut dstats, mut samples) = monte_carlo_pass(scene, integrator, plan, (direct_film, film), job, stop);
    // Selective MLT with a time budget: the chains get the rest of it in proportion to their
    // share of the light, all of it from `FULL_SHARE_OF_LIGHT` on, at least 1%; the pass
    // continues for the remainder. If it left no path to them so far, it continues as plain
    // BDPT (its film then holds BDPT samples only, and the chains get nothing).
    if let (Some(side), Some(t)) = (&left, time) {
        let total = side.seeds.lock().map_or(0.0, |s| s.total());
        let b = total / dstats.samples.max(1) as f64;
        let share = if image_mean > 0.0 { b / image_mean } else { 1.0 };
        // (At least 1% when they have paths: chains that make no mutation leave their part
        // of the image out.)
        let chains = match total > 0.0 {
            true => (share / FULL_SHARE_OF_LIGHT).clamp(0.01, 1.0),
            false => 0.0,
        };
        let rest = (t - start.elapsed().as_secs_f64()) * (1.0 - chains);
        if rest > 0.0 && !stop.load(Ordering::Relaxed) {
            let more = MonteCarloPlan {
                time: Some(rest),
                done: samples.done - job.resume.and_then(|r| r.samples).map_or(0, |s| s.done),
                ..plan
            };
            let all = super::bdpt::BdptIntegrator {
                leave_to_chains: None,
                ..bdpt.clone()
            };
            let continued: &dyn super::SampleIntegrator = if total > 0.0 { &bdpt } else { &all };
            let (st, s) = monte_carlo_pass(scene, continued, more, (direct_film, film), job, stop);
            dstats += &st;
            samples = s;
        }
    }
    let mut on_round = job.on_round.take();
    stats.direct = Some(dstats);
    let mut run = MltRun {
        samples,
        ..Default::default()
    };
    let pixels = film.pixel_bounds().area() as f64;
    // `bootstrap_image`'s factor: selective MLT's estimate is its pass's, over the pass's
    // pixel samples (it has no bootstrap candidates).
    let boot_factor = match &left {
        Some(_) => 1.0 / stats.direct.as_ref().map_or(0, |d| d.samples).max(1) as f64,
        None => 1.0,
    };
    if stop.load(std::sync::atomic::Ordering::Relaxed) {
        // Interrupted in the Monte Carlo pass: the chains have not started (selective MLT's
        // part of them is the pass's estimate).
        stats.interrupted = true;
        if let Some(side) = &left {
            let left = Bootstrap {
                b: side.seeds.lock().map_or(0.0, |s| s.total()),
                ..Default::default()
            };
            run.bootstrap_image = bootstrap_image(&left, &boot_film, boot_factor, pixels);
            stats.image_from_bootstrap = run.bootstrap_image.is_some();
        }
        run.stats = stats;
        return Ok(run);
    }

    let (boot, states, failures) = match &left {
        Some(side) => {
            let samples = stats.direct.as_ref().map_or(0, |d| d.samples);
            selective_start_up(scene, &domain, side, samples, &mut stats)
        }
        None => {
            // The fixed start-up phases, the pilot and the bootstrap, take at most
            // `START_UP_SHARE` of a time budget together (the pilot half of it, the bootstrap
            // the rest), with fewer samples when they must. A resumed render repeats its
            // checkpoint's exactly: its b and its chains' seeds depend on them.
            let resumed = job.resume.and_then(|r| r.info);
            let phase_start = std::time::Instant::now();
            let limit = |share: f64| PhaseLimit {
                deadline: time
                    .filter(|_| resumed.is_none())
                    .map(|t| phase_start + std::time::Duration::from_secs_f64((t * share).clamp(0.0, 1e9))),
                stop,
            };
            // Two-stage MLT: the pilot image divides f* (and the bootstrap's weights with it).
            if let Some(two) = &settings.two_stage {
                let two = TwoStage {
                    samples: resumed
                        .and_then(|c| c.pilot_samples)
                        .map_or(two.samples, |n| n as usize),
                    ..*two
                };
                // The pilot's own estimate of the chains' part: the image if it is interrupted.
                let pilot_film = film.blank();
                let (p, end) = pilot_limited(
                    scene,
                    settings,
                    &two,
                    &domain,
                    film,
                    &limit(START_UP_SHARE / 2.0),
                    |splats: &[(Vec2, Rgb)]| {
                        for &(p, v) in splats {
                            if settings.filtered {
                                pilot_film.add_splat_filtered(p, v);
                            } else {
                                pilot_film.add_splat(p, v);
                            }
                        }
                    },
                );
                stats.pilot_samples = Some(end.done);
                match p {
                    _ if end.interrupted => {
                        stats.interrupted = true;
                        if end.done > 0 {
                            run.bootstrap_image = Some(pilot_film.image(pixels / end.done as f64));
                            stats.image_from_bootstrap = true;
                        }
                        stats.message =
                            Some("interrupted before the chains started: the image is the pilot's estimate".into());
                        run.stats = stats;
                        return Ok(run);
                    }
                    Some(p) => {
                        stats.pilot_tiles = Some(p.tiles);
                        domain.pilot = Some(std::sync::Arc::new(p));
                    }
                    None => {
                        stats.message = Some("the two-stage pilot found no light: plain f* used".into());
                    }
                }
            }
            // Start-up: the bootstrap estimates b and seeds the chains (every shard the same).
            let candidates = resumed.map_or(settings.bootstrap, |c| c.bootstrap_samples as usize);
            let (boot, states, failures, boot_end) = start_up_limited(
                scene,
                settings,
                &domain,
                film,
                candidates,
                &limit(START_UP_SHARE),
                |splats| {
                    for &(p, v) in splats {
                        if settings.filtered {
                            boot_film.add_splat_filtered(p, v);
                        } else {
                            boot_film.add_splat(p, v);
                        }
                    }
                },
            );
            stats.b = boot.b;
            stats.b_std_error = boot.b_std_error;
            stats.bootstrap_samples = boot.weights.len();
            stats.bootstrap_requested = candidates;
            stats.bootstrap_truncated = boot_end.truncated;
            stats.seed_failures = failures;
            if boot_end.interrupted {
                stats.interrupted = true;
                run.bootstrap_image = bootstrap_image(&boot, &boot_film, 1.0, pixels);
                stats.image_from_bootstrap = run.bootstrap_image.is_some();
                stats.message =
                    Some("interrupted before the chains started: the image is the bootstrap's estimate".into());
                run.stats = stats;
                return Ok(run);
            }
            (boot, states, failures)
        }
    };
    if failures > 0 {
        // A bootstrap path the chains cannot hold: b counts it, no chain can stand on it.
        stats.message = Some(format!(
            "{failures} of {} chain seeds could not be rebuilt as chain states: the chains miss paths that b counts",
            settings.chains
        ));
    }
    if states.is_empty() {
        stats.message = Some(match left {
            Some(_) => "selective: the Monte Carlo pass left no path above the threshold to the chains, and \
                        rendered the whole image (BDPT)"
                .into(),
            None => {
                "no bootstrap path outside the Monte Carlo pass carried light: the chains' part of the image is black"
                    .into()
            }
        });
        run.stats = stats;
        return Ok(run);
    }
    let family = MltFamily {
        scene,
        settings,
        domain: &domain,
        states: &states,
        reseeded: AtomicU64::new(0),
    };
    let spec = ChainsSpec {
        integrator: "mlt",
        chains: states.len() as u64,
        shard: job.shard,
        mutations: (settings.mpp * pixels).round() as u64,
        timed: time.is_some(),
        b: boot.b,
        b_std_error: boot.b_std_error,
        bootstrap_samples: boot.weights.len() as u64,
        pilot_samples: stats.pilot_samples.map(|n| n as u64),
    };
    let mut render = ChainRender::start(scene, film, family, &spec, job.resume.and_then(|r| r.state))?;
    if let Some((range, st)) = job.sample_part.clone() {
        render.report_samples(range, Some(st));
    }
    let time = time.map(|t| (t - start.elapsed().as_secs_f64()).max(0.0));
    let budget = ChainBudget {
        // With a time budget the mutations are an upper bound (`settings.mpp` infinite when
        // only the time decides).
        mutations: render.shard_mutations().min(u64::MAX / 2),
        time,
        preview_every,
        filtered: settings.filtered,
    };
    let b = boot.b;
    render.advance(
        &budget,
        stop,
        progress,
        &mut |f, done| preview(f, b * pixels / done.max(1) as f64),
        &mut on_round,
    );
    let ChainsEnd {
        family,
        chains,
        run: chain_run,
        info,
        state,
    } = render.finish(job.keep_state);
    stats.resume_reseeded = family.reseeded.into_inner();
    stats.chains = chains.len();
    stats.mutations = chain_run.mutations;
    stats.chain_seconds = chain_run.elapsed_seconds;
    stats.interrupted = chain_run.interrupted;
    stats.nan_or_inf_samples = chain_run.bad_samples;
    let mut counts = [MutationCounts::default(); MUTATION_KINDS];
    let mut lengths: Vec<u64> = Vec::new();
    for ch in &chains {
        for (t, c) in counts.iter_mut().zip(&ch.counts) {
            *t += c;
        }
        if lengths.len() < ch.lengths.len() {
            lengths.resize(ch.lengths.len(), 0);
        }
        for (t, l) in lengths.iter_mut().zip(&ch.lengths) {
            *t += l;
        }
    }
    stats.mutation_counts = MutationKind::ALL
        .iter()
        .zip(counts)
        .map(|(k, c)| (k.name().to_string(), c))
        .collect();
    stats.path_lengths = lengths;
    (stats.path_classes, stats.stuck) = diagnostics::summarise(chains.iter().map(|c| &c.diagnostics));
    run.scale = image_scale(b, pixels, chain_run.mutations);
    // When the chains could not run (the budget ended, or an interrupt came, first), the
    // image is the bootstrap's estimate.
    run.bootstrap_image = idle_image(&chain_run, &boot, &boot_film, boot_factor, pixels);
    stats.image_from_bootstrap = run.bootstrap_image.is_some();
    run.info = Some(info);
    run.chain_state = state;
    run.stats = stats;
    Ok(run)
}
