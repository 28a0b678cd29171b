//! The chain render every Metropolis integrator runs after its bootstrap (Veach's MLT, PSSMLT,
//! MMLT): the shard's chains restored from a checkpoint or seeded afresh, run by the driver
//! ([`super::driver::run_chains_from`]) with the state offered to the job's `on_round` after
//! every round, and the image scale `b · pixels / mutations` (or the bootstrap's own image when
//! no mutation was made).
//!
//! What a chain is, how its state is written and read, and what the chains add to the chains
//! section is the integrator's: it says so through a [`ChainFamily`]. Everything before (the
//! bootstrap, MLT's Monte Carlo pass and pilot) and the statistics after stay in the
//! integrator.

use super::checkpoint::{decode, encode, shard_chains, ChainSnapshot, StateError, StateHeader};
use super::checkpoint::{StateReader, StateWriter};
use super::driver::{run_chains_from, Bootstrap, ChainBudget, ChainRun, MarkovChain, RoundObservers};
use crate::film::image::Image;
use crate::film::partial::{ChainsInfo, SampleRange, Shard};
use crate::film::Film;
use crate::scene::Scene;
use crate::stats::RenderStats;
use std::sync::atomic::AtomicBool;

/// The chains of one Metropolis integrator: how chain `j` (an index among all the render's
/// chains, not only the shard's) starts, and how its state is written to and read from a
/// checkpoint.
pub trait ChainFamily: Sync {
    /// A chain of the family.
    type Chain: MarkovChain;
    /// Chain `j` at its start (from its bootstrap seed). Called in parallel.
    fn fresh(&self, j: usize) -> Self::Chain;
    /// Chain `j` as a checkpoint saved it (the payload [`ChainFamily::write`] wrote).
    fn read(&self, j: usize, r: &mut StateReader) -> Result<Self::Chain, StateError>;
    /// Writes `chain`'s state for a checkpoint.
    fn write(&self, chain: &Self::Chain, w: &mut StateWriter);
    /// Adds to the chains section what the chains themselves tell (PSSMLT: the large steps'
    /// f* sums); the default adds nothing.
    fn amend_info(&self, _chains: &[Self::Chain], _info: &mut ChainsInfo) {}
}

/// What a chain render is, beyond its chains: the integrator, the whole render's chains and
/// mutations, the shard to run of them, and the bootstrap's figures that the chains section
/// and the encoded state record.
#[derive(Clone, Debug)]
pub struct ChainsSpec {
    /// The integrator's name (checked when a checkpoint is resumed).
    pub integrator: &'static str,
    /// Chains of the whole render (all shards).
    pub chains: u64,
    /// The shard whose chains to run.
    pub shard: Shard,
    /// Mutations of the whole render (an upper bound under a time budget).
    pub mutations: u64,
    /// True under a time budget (the chains section then asks for no mutation count).
    pub timed: bool,
    /// The normalisation b as the bootstrap estimates it (stored bit for bit).
    pub b: f64,
    /// Standard error of `b`.
    pub b_std_error: f64,
    /// Bootstrap candidates used.
    pub bootstrap_samples: u64,
    /// Two-stage MLT: the pilot's samples.
    pub pilot_samples: Option<u64>,
}

/// Restores the chains of `header`'s range from an encoded state (`state`), or seeds them
/// afresh in parallel without one. Returns the chains and the mutations each has made. An
/// error if the state does not belong to this render or a chain's payload is damaged.
pub fn restore_or_seed<F: ChainFamily>(
    family: &F,
    header: &StateHeader,
    state: Option<&[u8]>,
) -> Result<(Vec<F::Chain>, Vec<u64>), StateError> {
    let (first, end) = (header.first as usize, header.end as usize);
    match state {
        Some(bytes) => {
            let saved = decode(bytes, header)?;
            let mut chains = Vec::with_capacity(saved.len());
            let mut done = Vec::with_capacity(saved.len());
            for (k, (d, payload)) in saved.into_iter().enumerate() {
                let j = first + k;
                let mut r = StateReader::new(payload);
                let chain = family
                    .read(j, &mut r)
                    .map_err(|e| StateError(format!("chain {j}: {e}")))?;
                chains.push(chain);
                done.push(d);
            }
            Ok((chains, done))
        }
        None => {
            use rayon::prelude::*;
            let chains: Vec<F::Chain> = (first..end).into_par_iter().map(|j| family.fresh(j)).collect();
            let done = vec![0; chains.len()];
            Ok((chains, done))
        }
    }
}

/// The chain render of one shard: its chains, what they have done, and what a checkpoint of
/// them records.
pub struct ChainRender<'a, F: ChainFamily> {
    scene: &'a Scene,
    film: &'a Film,
    /// The integrator's chains.
    pub family: F,
    header: StateHeader,
    /// The chains section without the mutations done and the family's own fields.
    info: ChainsInfo,
    shard_mutations: u64,
    samples: Option<SampleRange>,
    sample_stats: Option<RenderStats>,
    /// The shard's chains, `[first, end)` of the render's.
    pub chains: Vec<F::Chain>,
    /// What the chains have done, over every [`ChainRender::advance`] so far (a resumed
    /// checkpoint's mutations included).
    pub run: ChainRun,
}

/// What a [`ChainRender`] ends with.
pub struct ChainsEnd<F: ChainFamily> {
    /// The integrator's chains.
    pub family: F,
    /// The shard's chains.
    pub chains: Vec<F::Chain>,
    /// What they did (a resumed checkpoint's mutations included).
    pub run: ChainRun,
    /// The chains section of a partial film of the final state.
    pub info: ChainsInfo,
    /// The chains' final state, when asked for.
    pub state: Option<Vec<u8>>,
}

impl<'a, F: ChainFamily> ChainRender<'a, F> {
    /// The chains of `spec`'s shard (its share of the chains and mutations, as in the unsharded
    /// render), restored from `state` when a checkpoint is resumed ([`restore_or_seed`]), their
    /// splats to go on `film`.
    pub fn start(
        scene: &'a Scene,
        film: &'a Film,
        family: F,
        spec: &ChainsSpec,
        state: Option<&[u8]>,
    ) -> Result<Self, StateError> {
        let (first, end, shard_mutations) = shard_chains(spec.shard, spec.chains, spec.mutations);
        let header = StateHeader {
            integrator: spec.integrator.to_string(),
            chains: spec.chains,
            first,
            end,
            b: spec.b,
        };
        let info = ChainsInfo {
            chains: spec.chains,
            first,
            end,
            mutations: 0,
            mutations_requested: (!spec.timed).then_some(shard_mutations),
            b: spec.b,
            b_std_error: spec.b_std_error,
            bootstrap_samples: spec.bootstrap_samples,
            large_steps: None,
            pilot_samples: spec.pilot_samples,
        };
        let (chains, done) = restore_or_seed(&family, &header, state)?;
        let run = ChainRun {
            mutations: done.iter().sum(),
            per_chain: done,
            ..Default::default()
        };
        Ok(ChainRender {
            scene,
            film,
            family,
            header,
            info,
            shard_mutations,
            samples: None,
            sample_stats: None,
            chains,
            run,
        })
    }

    /// The shard's chains `[first, end)` among the render's.
    pub fn range(&self) -> (u64, u64) {
        (self.header.first, self.header.end)
    }

    /// The shard's share of the render's mutations.
    pub fn shard_mutations(&self) -> u64 {
        self.shard_mutations
    }

    /// MLT: its Monte Carlo pass (sample indices in its film, and what it did in this run),
    /// reported with every round's snapshot.
    pub fn report_samples(&mut self, samples: SampleRange, stats: Option<RenderStats>) {
        self.samples = Some(samples);
        self.sample_stats = stats;
    }

    /// The chains section of a partial film of the chains as they are.
    pub fn info(&self) -> ChainsInfo {
        info_of(&self.family, &self.info, &self.chains, &self.run)
    }

    /// The chains' state as a checkpoint stores it.
    pub fn encode(&self) -> Vec<u8> {
        encode_chains(&self.family, &self.header, &self.chains, &self.run)
    }

    /// Runs the chains on within `budget` (whose mutations count those already done) by the
    /// driver, `on_round` getting the state after every round but the last
    /// ([`ChainSnapshot`]). Returns this call's account ([`ChainRun`], which counts the
    /// mutations before it too), and adds it to [`ChainRender::run`].
    pub fn advance(
        &mut self,
        budget: &ChainBudget,
        stop: &AtomicBool,
        progress: &(dyn Fn(u64, u64) + Sync),
        preview: &mut dyn FnMut(&Film, u64),
        on_round: &mut Option<&mut (dyn FnMut(&ChainSnapshot) + '_)>,
    ) -> ChainRun {
        let done = self.run.per_chain.clone();
        let ChainRender {
            scene,
            film,
            family,
            header,
            info,
            samples,
            sample_stats,
            chains,
            ..
        } = self;
        let mut after_round = |f: &Film, chains: &[F::Chain], r: &ChainRun| {
            if let Some(cb) = on_round.as_mut() {
                cb(&ChainSnapshot {
                    film: f,
                    samples: *samples,
                    sample_stats: sample_stats.as_ref(),
                    info: Some(info_of(family, info, chains, r)),
                    encode: &|| Some(encode_chains(family, header, chains, r)),
                });
            }
        };
        let observers = RoundObservers {
            progress,
            preview,
            after_round: &mut after_round,
        };
        let r = run_chains_from(scene, chains, film, budget, &done, stop, observers);
        add_run(&mut self.run, &r);
        r
    }

    /// Ends the render: the chains, their account and chains section, and their encoded state
    /// if `keep_state`.
    pub fn finish(self, keep_state: bool) -> ChainsEnd<F> {
        let info = self.info();
        let state = keep_state.then(|| self.encode());
        ChainsEnd {
            family: self.family,
            chains: self.chains,
            run: self.run,
            info,
            state,
        }
    }
}

fn info_of<F: ChainFamily>(family: &F, base: &ChainsInfo, chains: &[F::Chain], run: &ChainRun) -> ChainsInfo {
    let mut info = ChainsInfo {
        mutations: run.mutations,
        ..base.clone()
    };
    family.amend_info(chains, &mut info);
    info
}

fn encode_chains<F: ChainFamily>(family: &F, header: &StateHeader, chains: &[F::Chain], run: &ChainRun) -> Vec<u8> {
    encode(header, &run.per_chain, |k, w| family.write(&chains[k], w))
}

/// Adds one call's account to the total (`r` counts the mutations of earlier calls too).
fn add_run(total: &mut ChainRun, r: &ChainRun) {
    total.mutations = r.mutations;
    total.per_chain.clone_from(&r.per_chain);
    total.elapsed_seconds += r.elapsed_seconds;
    total.interrupted |= r.interrupted;
    total.bad_samples += r.bad_samples;
}

/// The scale of the chains' splats: `b · pixels / mutations` (0 without a mutation).
pub fn image_scale(b: f64, pixels: f64, mutations: u64) -> f64 {
    if mutations == 0 {
        0.0
    } else {
        b * pixels / mutations as f64
    }
}

/// The image when the chains made no mutation (`run`: they could not start, for too short a
/// budget or an interrupt) but the bootstrap found light: the bootstrap's own estimate,
/// `factor · pixels / candidates` × the candidates' splats in `film` (`factor`: MMLT's number
/// of depths, 1 otherwise). `None` once a mutation was made, or without light.
pub fn idle_image(run: &ChainRun, bootstrap: &Bootstrap, film: &Film, factor: f64, pixels: f64) -> Option<Image> {
    (run.mutations == 0).then(|| bootstrap_image(bootstrap, film, factor, pixels))?
}

/// The bootstrap's own estimate of the chains' part of the image: `factor · pixels /
/// candidates` × the candidates' splats in `film` (`None` if it found no light).
pub fn bootstrap_image(bootstrap: &Bootstrap, film: &Film, factor: f64, pixels: f64) -> Option<Image> {
    (bootstrap.b > 0.0).then(|| film.image(factor * pixels / bootstrap.weights.len().max(1) as f64))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::chain::driver::Splats;
    use crate::film::Filter;
    use crate::geometry::Vec2;
    use crate::spectrum::Rgb;
    use mcmc::Rng;

    /// A chain whose whole state is its random stream.
    struct Toy(Rng);
    impl MarkovChain for Toy {
        fn step(&mut self, _: &Scene, splats: &mut Splats) {
            let p = Vec2::new(self.0.uniform_f32() * 8.0, self.0.uniform_f32() * 8.0);
            splats.add(p, Rgb::new(self.0.uniform_f32(), 0.1, 0.2));
        }
    }
    struct Toys;
    impl ChainFamily for Toys {
        type Chain = Toy;
        fn fresh(&self, j: usize) -> Toy {
            Toy(Rng::new(3, j as u64))
        }
        fn read(&self, _: usize, r: &mut StateReader) -> Result<Toy, StateError> {
            Ok(Toy(r.rng()?))
        }
        fn write(&self, chain: &Toy, w: &mut StateWriter) {
            w.rng(&chain.0);
        }
    }

    fn scene() -> Scene {
        crate::scene::load_scene_str(
            "Camera \"perspective\" Film \"image\" \"integer xresolution\" 8 \"integer yresolution\" 8 WorldBegin WorldEnd",
            std::path::Path::new("toy.pbrt"),
            &Default::default(),
        )
        .unwrap()
    }

    fn spec(shard: Shard, mutations: u64) -> ChainsSpec {
        ChainsSpec {
            integrator: "toy",
            chains: 7,
            shard,
            mutations,
            timed: false,
            b: 0.5,
            b_std_error: 0.01,
            bootstrap_samples: 100,
            pilot_samples: None,
        }
    }

    fn budget(mutations: u64) -> ChainBudget {
        ChainBudget {
            mutations,
            ..Default::default()
        }
    }

    #[test]
    fn a_resumed_render_continues_its_chains_and_rounds_are_offered_as_snapshots() {
        let scene = scene();
        let film = Film::new((8, 8), [0.0, 1.0, 0.0, 1.0], Filter::default(), 1.0);
        let stop = AtomicBool::new(false);
        let total = 3_000_000;
        // Uninterrupted: several rounds, each but the last offered with its chains section and
        // a decodable state.
        let mut whole = ChainRender::start(&scene, &film, Toys, &spec(Shard::WHOLE, total), None).unwrap();
        let mut snapshots = Vec::new();
        let mut cb = |s: &ChainSnapshot| {
            let info = s.info.clone().unwrap();
            let state = (s.encode)().unwrap();
            snapshots.push((info, state));
        };
        let mut on_round: Option<&mut dyn FnMut(&ChainSnapshot)> = Some(&mut cb);
        let r = whole.advance(&budget(total), &stop, &|_, _| {}, &mut |_, _| {}, &mut on_round);
        assert_eq!(r.mutations, total);
        assert!(snapshots.len() >= 2, "{} snapshots", snapshots.len());
        let (info, _) = &snapshots[0];
        assert_eq!((info.chains, info.first, info.end, info.b), (7, 0, 7, 0.5));
        assert_eq!(info.mutations_requested, Some(total));
        assert!(info.mutations > 0 && info.mutations < total);
        // Resumed from the first snapshot: the same chains, on to the same final state.
        let (_, state) = &snapshots[0];
        let mut resumed = ChainRender::start(&scene, &film, Toys, &spec(Shard::WHOLE, total), Some(state)).unwrap();
        assert_eq!(resumed.run.mutations, info.mutations);
        resumed.advance(&budget(total), &stop, &|_, _| {}, &mut |_, _| {}, &mut None);
        let (a, b) = (whole.finish(true), resumed.finish(true));
        assert_eq!(a.run.per_chain, b.run.per_chain);
        assert_eq!(a.info, b.info);
        assert_eq!(a.state, b.state);
        assert_eq!(image_scale(0.5, 64.0, a.run.mutations), 0.5 * 64.0 / total as f64);
        assert_eq!(image_scale(0.5, 64.0, 0), 0.0);
    }

    #[test]
    fn a_shard_restores_its_own_chains_and_a_damaged_chain_is_named() {
        let scene = scene();
        let film = Film::new((8, 8), [0.0, 1.0, 0.0, 1.0], Filter::default(), 1.0);
        let shard = Shard::new(1, 2).unwrap();
        let render = ChainRender::start(&scene, &film, Toys, &spec(shard, 700), None).unwrap();
        let (first, end) = render.range();
        assert_eq!((first, end), shard.range(7));
        assert_eq!(render.chains.len() as u64, end - first);
        assert_eq!(render.shard_mutations(), 100 * (end - first));
        // A state whose chains have no payload: the first one fails, by its render-wide index.
        let header = StateHeader {
            integrator: "toy".into(),
            chains: 7,
            first,
            end,
            b: 0.5,
        };
        let done = vec![0; (end - first) as usize];
        let bytes = encode(&header, &done, |_, _| {});
        let err = ChainRender::start(&scene, &film, Toys, &spec(shard, 700), Some(&bytes))
            .err()
            .unwrap();
        assert!(err.0.starts_with(&format!("chain {first}: ")), "{}", err.0);
    }
}
