//! Partial films: the unnormalised accumulators of a render, with everything needed to check
//! and combine them. One format serves three uses:
//!
//! * **shards** (`mlt render --shard I/N`): each of N processes renders a disjoint share of the
//!   work and writes a partial film; [`merge`] sums them (`mlt merge`);
//! * **checkpoints** (`--checkpoint FILE`): the accumulators and the work done so far, read back
//!   by `--resume FILE` to continue the same render;
//! * the Metropolis integrators: a disjoint range of chains from one shared bootstrap, described
//!   by the optional [`ChainsInfo`] section (and, for checkpoints, an opaque chain state).
//!
//! # Work split
//!
//! For the sample integrators (path, BDPT) shard `I` of `N` (0-based, `0 ≤ I < N`) takes the
//! sample indices `[⌊I·spp/N⌋, ⌊(I+1)·spp/N⌋)` of every pixel ([`Shard::range`]): the shares
//! are disjoint, cover `[0, spp)` exactly and differ in size by at most one when `spp` is not
//! divisible by `N`. The sampler is a pure function of (seed, pixel, sample index, dimension),
//! so the N shards draw exactly the samples of the unsharded render. Chains are split over
//! shards by the same rule.
//!
//! # Normalisation
//!
//! A film pixel is `max(0, Σ w·L / Σ w) + s · Σ splat`, times the film scale. The partial keeps
//! the three sums apart, so the merged image is `Σ_shards(Σ w·L) / Σ_shards(Σ w)` plus the
//! summed splats scaled by `1 / total spp`, plus (Metropolis) the summed chain splats scaled by
//! `b · pixels / total mutations` — exactly the unsharded image up to the order of the
//! floating-point additions. A Metropolis partial may have both parts: its Monte Carlo pass
//! (sharded by sample index like path/BDPT, `samples`) and its chains (`chains`).
//!
//! # File layout (OpenEXR, all channels f32)
//!
//! * `R`, `G`, `B`: this partial's own normalised image, for viewers;
//! * `sum.R/G/B` + `sumlo.R/G/B`: `Σ w·L`; `weight.Y` + `weightlo.Y`: `Σ w`; `splat.R/G/B` +
//!   `splatlo.R/G/B`: the splat sums (of the sample part); with a chains section,
//!   `chain.R/G/B` + `chainlo.R/G/B`: the chains' splat sums. Each f64 sum `v` is stored as the pair
//!   `hi = f32(v)`, `lo = f32(v − hi)`, which restores it to about 48 significant bits
//!   (relative error ≤ 2⁻⁴⁸ for normal values), far below the 1e-4 the merge must keep;
//! * attribute `mlt.partial`: the [`PartialHeader`] as JSON (ASCII; other characters escaped);
//! * attribute `mlt.chainstate` (optional): opaque Metropolis chain state, base64.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::film::image::Image;
use crate::film::io::{write_atomic, ImageError};
use crate::film::{Film, PixelAccumulator};
use crate::stats::RenderStats;

/// Version of the partial-film layout; files of another version are refused.
pub const FORMAT_VERSION: u32 = 1;
/// The EXR header attribute holding the [`PartialHeader`] JSON.
pub const HEADER_ATTRIBUTE: &str = "mlt.partial";
/// The EXR header attribute holding the opaque chain state (base64).
pub const CHAIN_STATE_ATTRIBUTE: &str = "mlt.chainstate";
/// The environment variables `--shard env/N` takes the shard index from, in this order: Slurm
/// job arrays and Kubernetes Indexed Jobs.
pub const SHARD_INDEX_VARIABLES: &[&str] = &["SLURM_ARRAY_TASK_ID", "JOB_COMPLETION_INDEX"];

/// An error reading, checking or combining partial films; the message names the file(s).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct PartialError(pub String);

impl From<ImageError> for PartialError {
    fn from(e: ImageError) -> PartialError {
        PartialError(e.to_string())
    }
}

fn err<T>(m: impl Into<String>) -> Result<T, PartialError> {
    Err(PartialError(m.into()))
}

/// Shard `index` of `count` (0-based).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// Which shard, `0 ≤ index < count`.
    pub index: u32,
    /// How many shards.
    pub count: u32,
}

impl Shard {
    /// The whole render as a single shard.
    pub const WHOLE: Shard = Shard { index: 0, count: 1 };

    /// Shard `index` of `count`, or an error if `count = 0` or `index ≥ count`.
    pub fn new(index: u32, count: u32) -> Result<Shard, PartialError> {
        if count == 0 {
            return err("shard count must be at least 1");
        }
        if index >= count {
            return err(format!(
                "shard index {index} out of range for {count} shards (indices are 0-based: 0..{})",
                count - 1
            ));
        }
        Ok(Shard { index, count })
    }

    /// Parses `I/N`, or `env/N` taking `I` from the first set variable of
    /// [`SHARD_INDEX_VARIABLES`] as looked up by `env` (pass `|k| std::env::var(k).ok()`).
    pub fn parse(s: &str, env: impl Fn(&str) -> Option<String>) -> Result<Shard, PartialError> {
        let (i, n) = s
            .split_once('/')
            .ok_or_else(|| PartialError(format!("bad shard \"{s}\": expected I/N or env/N")))?;
        let count: u32 = n
            .trim()
            .parse()
            .map_err(|_| PartialError(format!("bad shard count in \"{s}\"")))?;
        let (index_text, from) = if i.trim() == "env" {
            let found = SHARD_INDEX_VARIABLES.iter().find_map(|k| env(k).map(|v| (v, *k)));
            match found {
                Some((v, k)) => (v, format!(" (from {k})")),
                None => {
                    return err(format!(
                        "--shard env/{n}: none of {} is set",
                        SHARD_INDEX_VARIABLES.join(", ")
                    ))
                }
            }
        } else {
            (i.to_string(), String::new())
        };
        let index: u32 = index_text
            .trim()
            .parse()
            .map_err(|_| PartialError(format!("bad shard index \"{index_text}\"{from} in \"{s}\"")))?;
        Shard::new(index, count).map_err(|e| PartialError(format!("{e}{from}")))
    }

    /// This shard's share `[⌊I·total/N⌋, ⌊(I+1)·total/N⌋)` of `total` items (sample indices
    /// or chains).
    pub fn range(&self, total: u64) -> (u64, u64) {
        let at = |i: u32| ((total as u128 * i as u128) / self.count as u128) as u64;
        (at(self.index), at(self.index + 1))
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// Which scene a render is of: a name for messages and a content hash ([`crate::scene::scene_hash`]).
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SceneId {
    /// The scene as named on the command line.
    pub label: String,
    /// [`crate::scene::scene_hash`] of it.
    pub hash: String,
}

/// Everything that must agree between partial films for them to be combined, and between a
/// checkpoint and the render resuming it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RenderIdentity {
    /// Version of the `mlt` renderer that wrote the file.
    pub mlt_version: String,
    /// The scene as named on the command line (informative; not compared).
    pub scene: String,
    /// Content hash of the scene ([`crate::scene::scene_hash`]).
    pub scene_hash: String,
    /// Integrator name.
    pub integrator: String,
    /// Maximum path depth.
    pub max_depth: u32,
    /// Requested samples per pixel of the whole render (the sampler's count).
    pub spp: u64,
    /// Seed of every random stream.
    pub seed: u64,
    /// Full film resolution.
    pub resolution: (u32, u32),
    /// The film's pixel bounds `[x0, y0, x1, y1]` (the crop window in pixels).
    pub pixel_bounds: [i32; 4],
    /// Reconstruction filter (its parameters as text).
    pub filter: String,
    /// Film scale.
    pub film_scale: f32,
    /// Sampler name.
    pub sampler: String,
    /// Integrator-specific settings that must agree (e.g. Metropolis parameters); `null` if
    /// none.
    #[serde(default)]
    pub extra: serde_json::Value,
}

impl RenderIdentity {
    /// The first field (by name; the integrator-specific `extra` settings last, by their own
    /// names) in which `self` and `other` differ, with both values, ignoring the informative
    /// `scene` name; `None` if they agree.
    pub fn difference(&self, other: &RenderIdentity) -> Option<String> {
        let (a, b) = (serde_json::to_value(self).ok()?, serde_json::to_value(other).ok()?);
        let (a, b) = (a.as_object()?, b.as_object()?);
        let null = serde_json::Value::Null;
        let fields = a.iter().filter(|(k, _)| *k != "extra").chain(a.get_key_value("extra"));
        for (k, va) in fields {
            if k == "scene" {
                continue;
            }
            let vb = b.get(k).unwrap_or(&null);
            if let (Some(ea), Some(eb), "extra") = (va.as_object(), vb.as_object(), k.as_str()) {
                let keys = ea.keys().chain(eb.keys().filter(|k| !ea.contains_key(*k)));
                for sub in keys {
                    let (x, y) = (ea.get(sub).unwrap_or(&null), eb.get(sub).unwrap_or(&null));
                    if x != y {
                        return Some(format!("{sub}: {x} vs {y}"));
                    }
                }
                continue;
            }
            if va != vb {
                let what = if k == "scene_hash" {
                    format!(
                        "scene ({} vs {}: another scene, or its file changed)",
                        self.scene, other.scene
                    )
                } else {
                    k.clone()
                };
                return Some(format!("{what}: {va} vs {vb}"));
            }
        }
        None
    }
}

/// The sample indices a partial film covers: `[begin, end)` was asked for (`end = None` under
/// a time budget) and the first `done` of them, from `begin`, are in its sums.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SampleRange {
    /// First sample index.
    pub begin: u64,
    /// One past the last sample index asked for (`None`: as many as a time budget allows).
    pub end: Option<u64>,
    /// Samples per pixel done, `begin .. begin + done`.
    pub done: u64,
}

impl SampleRange {
    /// True if every asked-for sample is done (always false under a time budget, where the
    /// render decides when it is done).
    pub fn is_complete(&self) -> bool {
        self.end == Some(self.begin + self.done)
    }
}

/// The Metropolis section of a partial film: which chains of a shared bootstrap it ran.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ChainsInfo {
    /// Chains of the whole render (all shards).
    pub chains: u64,
    /// This partial's chains, `[first, end)`.
    pub first: u64,
    /// One past this partial's last chain.
    pub end: u64,
    /// Mutations this partial ran (over its chains).
    pub mutations: u64,
    /// Mutations asked of this partial (`None` under a time budget).
    pub mutations_requested: Option<u64>,
    /// The bootstrap's normalisation constant `b` (identical in every shard).
    pub b: f64,
    /// Standard error of `b`.
    pub b_std_error: f64,
    /// Bootstrap candidates used to estimate `b`.
    pub bootstrap_samples: u64,
    /// Two-stage MLT: the pilot's samples (fewer than asked when a time budget cut the pilot
    /// short; a resumed render repeats exactly this pilot).
    #[serde(default)]
    pub pilot_samples: Option<u64>,
    /// PSSMLT: the large steps' f* sums of this partial's chains, which refine `b` (they are
    /// independent uniform samples like the bootstrap's: [`ChainsInfo::image_b`]); summed by
    /// [`merge`].
    #[serde(default)]
    pub large_steps: Option<LargeStepSums>,
}

/// The large-step proposals of PSSMLT chains: how many, and the sum of their f*.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LargeStepSums {
    /// Large steps proposed.
    pub proposed: u64,
    /// Σ f* over them.
    pub f_sum: f64,
}

impl ChainsInfo {
    /// The b that normalises the chain splats: the bootstrap's, or with [`Self::large_steps`]
    /// the pooled mean f* of the bootstrap candidates and the large steps,
    /// `(b·n + Σf*) / (n + large steps)`.
    pub fn image_b(&self) -> f64 {
        match self.large_steps {
            Some(l) if self.bootstrap_samples + l.proposed > 0 => {
                (self.b * self.bootstrap_samples as f64 + l.f_sum) / (self.bootstrap_samples + l.proposed) as f64
            }
            _ => self.b,
        }
    }
}

/// The header of a partial film (the `mlt.partial` attribute).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PartialHeader {
    /// [`FORMAT_VERSION`].
    pub format: u32,
    /// What must agree to combine.
    pub identity: RenderIdentity,
    /// Which shard.
    pub shard: Shard,
    /// Sample integrators: the sample indices covered.
    #[serde(default)]
    pub samples: Option<SampleRange>,
    /// Metropolis integrators: the chains covered.
    #[serde(default)]
    pub chains: Option<ChainsInfo>,
    /// What the render of this partial did (counts summed by [`merge`]).
    pub stats: RenderStats,
}

impl PartialHeader {
    /// The header of a sample-integrator (path, BDPT) partial film.
    pub fn for_samples(
        identity: RenderIdentity,
        shard: Shard,
        samples: SampleRange,
        stats: RenderStats,
    ) -> PartialHeader {
        PartialHeader {
            format: FORMAT_VERSION,
            identity,
            shard,
            samples: Some(samples),
            chains: None,
            stats,
        }
    }
}

/// A partial film: header, per-pixel sums and (Metropolis checkpoints) chain state.
///
/// Two parts, either or both present: the *sample* part (`pixels`: camera-sample sums
/// normalised by their weight sums, plus splats scaled by `1 / spp done`; path, BDPT, or a
/// Metropolis integrator's Monte Carlo pass), described by `header.samples`; and the *chain*
/// part (`chain_splats`, scaled by `b · pixels / mutations`), described by `header.chains`.
#[derive(Clone, Debug, PartialEq)]
pub struct PartialFilm {
    /// Header.
    pub header: PartialHeader,
    /// Raw sums of the sample part, row-major over the identity's pixel bounds (all zero if
    /// there is no sample part).
    pub pixels: Vec<PixelAccumulator>,
    /// Splat sums of the chain part, row-major (present exactly when `header.chains` is).
    pub chain_splats: Option<Vec<[f64; 3]>>,
    /// Opaque state of the Metropolis chains for a checkpoint (the integrator's own encoding).
    pub chain_state: Option<Vec<u8>>,
    /// The file it was read from (for messages); not stored.
    pub source: Option<PathBuf>,
}

impl PartialFilm {
    /// A partial film of `film`'s current sums with `header` (a sample part only).
    pub fn from_film(film: &Film, header: PartialHeader) -> PartialFilm {
        PartialFilm {
            header,
            pixels: film.accumulators(),
            chain_splats: None,
            chain_state: None,
            source: None,
        }
    }

    /// A partial film of a Metropolis render: the Monte Carlo pass's `sample_film` (if any;
    /// `header.samples` describes it) and the splats of `chain_film` (`header.chains`
    /// describes them). Both films must have the same pixel bounds.
    pub fn from_films(sample_film: Option<&Film>, chain_film: &Film, header: PartialHeader) -> PartialFilm {
        let chain = chain_film.accumulators();
        PartialFilm {
            header,
            pixels: sample_film.map_or_else(|| vec![PixelAccumulator::default(); chain.len()], |f| f.accumulators()),
            chain_splats: Some(chain.iter().map(|a| a.splat).collect()),
            chain_state: None,
            source: None,
        }
    }

    /// Width and height of the stored pixels.
    pub fn size(&self) -> (usize, usize) {
        let b = self.header.identity.pixel_bounds;
        ((b[2] - b[0]).max(0) as usize, (b[3] - b[1]).max(0) as usize)
    }

    /// How to name this partial in messages: its file, or its shard.
    pub fn label(&self) -> String {
        match &self.source {
            Some(p) => p.display().to_string(),
            None => format!("shard {}", self.header.shard),
        }
    }

    /// True if all the work asked of this partial (both parts) is in it.
    pub fn is_complete(&self) -> bool {
        let samples = self.header.samples.map(|s| s.is_complete());
        let chains = self
            .header
            .chains
            .as_ref()
            .map(|c| c.mutations_requested.is_some_and(|m| c.mutations >= m));
        match (samples, chains) {
            (None, None) => false,
            (s, c) => s.unwrap_or(true) && c.unwrap_or(true),
        }
    }

    /// The factor of the sample part's splat sums: `1 / spp done` (0 if none).
    pub fn splat_scale(&self) -> f64 {
        match &self.header.samples {
            Some(s) if s.done > 0 => 1.0 / s.done as f64,
            _ => 0.0,
        }
    }

    /// The factor of the chain splats: `b · pixels / mutations` (0 if none; b as
    /// [`ChainsInfo::image_b`]).
    pub fn chain_splat_scale(&self) -> f64 {
        match &self.header.chains {
            Some(c) if c.mutations > 0 => c.image_b() * self.pixels.len() as f64 / c.mutations as f64,
            _ => 0.0,
        }
    }

    /// The normalised image: the sample part as [`Film::image`] with
    /// [`PartialFilm::splat_scale`], plus the chain splats times
    /// [`PartialFilm::chain_splat_scale`], all times the film scale.
    pub fn image(&self) -> Image {
        let (w, h) = self.size();
        let (s, scale) = (self.splat_scale(), self.header.identity.film_scale as f64);
        let mut pixels: Vec<_> = self.pixels.iter().map(|a| a.value(s, scale)).collect();
        if let Some(chain) = &self.chain_splats {
            let k = self.chain_splat_scale() * scale;
            for (p, c) in pixels.iter_mut().zip(chain) {
                *p += crate::spectrum::Rgb::new((k * c[0]) as f32, (k * c[1]) as f32, (k * c[2]) as f32);
            }
        }
        Image::from_pixels(w, h, pixels)
    }

    /// Refuses to resume from this partial (a checkpoint) unless it was written by a render
    /// identical to `identity`, for the same shard: the message names what differs.
    pub fn check_resumable(&self, identity: &RenderIdentity, shard: Shard) -> Result<(), PartialError> {
        if let Some(d) = self.header.identity.difference(identity) {
            return err(format!(
                "cannot resume from {}: it differs from this render in {d}",
                self.label()
            ));
        }
        if self.header.shard != shard {
            return err(format!(
                "cannot resume from {}: it is shard {}, this render is shard {shard}",
                self.label(),
                self.header.shard
            ));
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------
// Writing and reading

/// The stored channels: name, and how to get/set the hi part of each f64 sum.
const SUM_CHANNELS: [(&str, usize); 7] = [
    ("sum.R", 0),
    ("sum.G", 1),
    ("sum.B", 2),
    ("weight.Y", 3),
    ("splat.R", 4),
    ("splat.G", 5),
    ("splat.B", 6),
];

/// The chain-splat channels (with `chainlo.R`, ... for the low parts).
const CHAIN_CHANNELS: [&str; 3] = ["chain.R", "chain.G", "chain.B"];

fn component(a: &PixelAccumulator, k: usize) -> f64 {
    match k {
        0..=2 => a.rgb_sum[k],
        3 => a.weight_sum,
        _ => a.splat[k - 4],
    }
}

fn component_mut(a: &mut PixelAccumulator, k: usize) -> &mut f64 {
    match k {
        0..=2 => &mut a.rgb_sum[k],
        3 => &mut a.weight_sum,
        _ => &mut a.splat[k - 4],
    }
}

/// The low-part channel name of `sum.R` is `sumlo.R`, and so on.
fn lo_name(hi: &str) -> String {
    let (layer, c) = hi.split_once('.').unwrap_or((hi, ""));
    format!("{layer}lo.{c}")
}

/// Splits `v` into `hi + lo` f32s (`hi = f32(v)`, `lo = f32(v − hi)`).
fn split_f64(v: f64) -> (f32, f32) {
    let hi = v as f32;
    (hi, (v - hi as f64) as f32)
}

/// The hi and lo f32 channels of the f64 values `vs` (an error if one exceeds the f32 range).
fn split_channel(name: &str, vs: impl Iterator<Item = f64>) -> Result<(Vec<f32>, Vec<f32>), PartialError> {
    let (mut hi, mut lo) = (Vec::new(), Vec::new());
    for v in vs {
        let (vh, vl) = split_f64(v);
        if v.is_finite() && !vh.is_finite() {
            return err(format!(
                "{name} = {v:e} exceeds the f32 range of the partial-film format"
            ));
        }
        hi.push(vh);
        lo.push(vl);
    }
    Ok((hi, lo))
}

/// JSON with every non-ASCII character escaped (EXR text attributes are 8-bit).
fn ascii_json(v: &impl Serialize) -> String {
    let s = serde_json::to_string(v).unwrap_or_default();
    let mut out = String::with_capacity(s.len());
    for ch in s.chars() {
        if ch.is_ascii() {
            out.push(ch);
        } else {
            let mut buf = [0u16; 2];
            for u in ch.encode_utf16(&mut buf) {
                out.push_str(&format!("\\u{u:04x}"));
            }
        }
    }
    out
}

/// Encodes a partial film as OpenEXR bytes (see the module documentation for the layout).
pub fn encode_partial(p: &PartialFilm) -> Result<Vec<u8>, PartialError> {
    use exr::prelude::*;
    let (w, h) = p.size();
    if p.pixels.len() != w * h {
        return err(format!("{} pixels for a {w}×{h} partial film", p.pixels.len()));
    }
    if w == 0 || h == 0 {
        return err("cannot write an empty partial film");
    }
    let mut channels: Vec<AnyChannel<FlatSamples>> = Vec::new();
    let preview = p.image();
    for (c, name) in ["R", "G", "B"].iter().enumerate() {
        let v = preview.pixels.iter().map(|px| [px.r, px.g, px.b][c]).collect();
        channels.push(AnyChannel::new(*name, FlatSamples::F32(v)));
    }
    for (name, k) in SUM_CHANNELS {
        let (hi, lo) = split_channel(name, p.pixels.iter().map(|a| component(a, k)))?;
        channels.push(AnyChannel::new(name, FlatSamples::F32(hi)));
        channels.push(AnyChannel::new(lo_name(name).as_str(), FlatSamples::F32(lo)));
    }
    if let Some(chain) = &p.chain_splats {
        if chain.len() != w * h || p.header.chains.is_none() {
            return err("chain splats without a chains section, or of the wrong size");
        }
        for (c, name) in CHAIN_CHANNELS.iter().enumerate() {
            let (hi, lo) = split_channel(name, chain.iter().map(|v| v[c]))?;
            channels.push(AnyChannel::new(*name, FlatSamples::F32(hi)));
            channels.push(AnyChannel::new(lo_name(name).as_str(), FlatSamples::F32(lo)));
        }
    } else if p.header.chains.is_some() {
        return err("a chains section without chain splats");
    }
    let mut attrs = LayerAttributes::named("mlt-partial");
    attrs.software_name = Some(Text::from("mlt"));
    attrs.other.insert(
        Text::from(HEADER_ATTRIBUTE),
        AttributeValue::Text(Text::from(ascii_json(&p.header).as_str())),
    );
    if let Some(state) = &p.chain_state {
        attrs.other.insert(
            Text::from(CHAIN_STATE_ATTRIBUTE),
            AttributeValue::Text(Text::from(base64_encode(state).as_str())),
        );
    }
    let layer = Layer::new(
        (w, h),
        attrs,
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(channels.into()),
    );
    let mut buf = std::io::Cursor::new(Vec::new());
    Image::from_layer(layer)
        .write()
        .to_buffered(&mut buf)
        .map_err(|e| PartialError(format!("EXR encoding failed: {e}")))?;
    Ok(buf.into_inner())
}

/// Writes a partial film to `path` (an `.exr`), atomically (temporary file and rename).
pub fn write_partial(path: impl AsRef<Path>, p: &PartialFilm) -> Result<(), PartialError> {
    let path = path.as_ref();
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    if !ext.eq_ignore_ascii_case("exr") {
        return err(format!("{}: a partial film must be an .exr file", path.display()));
    }
    let bytes = encode_partial(p).map_err(|e| PartialError(format!("{}: {e}", path.display())))?;
    write_atomic(path, &bytes)?;
    Ok(())
}

/// Reads a partial film written by [`write_partial`]; a plain image, another format version or
/// a damaged file is a clear error naming `path`.
pub fn read_partial(path: impl AsRef<Path>) -> Result<PartialFilm, PartialError> {
    let path = path.as_ref();
    use exr::prelude::{ReadChannels, ReadLayers};
    let fail = |m: String| PartialError(format!("{}: {m}", path.display()));
    let image = exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .map_err(|e| fail(format!("cannot read EXR: {e}")))?;
    let layer = &image.layer_data;
    let text = |name: &str| -> Option<String> {
        match layer.attributes.other.get(&exr::prelude::Text::from(name))? {
            exr::prelude::AttributeValue::Text(t) => Some(t.to_string()),
            _ => None,
        }
    };
    let json = text(HEADER_ATTRIBUTE).ok_or_else(|| {
        fail(format!(
            "not a partial film (no \"{HEADER_ATTRIBUTE}\" attribute; written by `mlt render --shard` or --checkpoint?)"
        ))
    })?;
    let value: serde_json::Value =
        serde_json::from_str(&json).map_err(|e| fail(format!("malformed {HEADER_ATTRIBUTE} header: {e}")))?;
    let format = value.get("format").and_then(|f| f.as_u64());
    if format != Some(FORMAT_VERSION as u64) {
        return Err(fail(format!(
            "partial-film format {} is not supported (this mlt reads format {FORMAT_VERSION})",
            format.map_or("unknown".to_string(), |f| f.to_string())
        )));
    }
    let header: PartialHeader =
        serde_json::from_value(value).map_err(|e| fail(format!("malformed {HEADER_ATTRIBUTE} header: {e}")))?;
    let size = layer.size;
    let (w, h) = {
        let b = header.identity.pixel_bounds;
        ((b[2] - b[0]).max(0) as usize, (b[3] - b[1]).max(0) as usize)
    };
    if (size.0, size.1) != (w, h) {
        return Err(fail(format!(
            "pixel data is {}×{} but the header says {w}×{h}",
            size.0, size.1
        )));
    }
    let mut pixels = vec![PixelAccumulator::default(); w * h];
    let channel = |name: &str| -> Result<Vec<f32>, PartialError> {
        let c = layer
            .channel_data
            .list
            .iter()
            .find(|c| c.name == *name)
            .ok_or_else(|| fail(format!("channel {name} missing")))?;
        Ok(c.sample_data.values_as_f32().collect())
    };
    for (name, k) in SUM_CHANNELS {
        let hi = channel(name)?;
        let lo = channel(&lo_name(name))?;
        for (a, (vh, vl)) in pixels.iter_mut().zip(hi.iter().zip(&lo)) {
            *component_mut(a, k) = *vh as f64 + *vl as f64;
        }
    }
    let chain_splats = if header.chains.is_some() {
        let mut v = vec![[0.0f64; 3]; w * h];
        for (c, name) in CHAIN_CHANNELS.iter().enumerate() {
            let (hi, lo) = (channel(name)?, channel(&lo_name(name))?);
            for (px, (vh, vl)) in v.iter_mut().zip(hi.iter().zip(&lo)) {
                px[c] = *vh as f64 + *vl as f64;
            }
        }
        Some(v)
    } else {
        None
    };
    let chain_state = match text(CHAIN_STATE_ATTRIBUTE) {
        Some(t) => Some(base64_decode(&t).ok_or_else(|| fail(format!("malformed {CHAIN_STATE_ATTRIBUTE}")))?),
        None => None,
    };
    Ok(PartialFilm {
        header,
        pixels,
        chain_splats,
        chain_state,
        source: Some(path.to_path_buf()),
    })
}

// ---------------------------------------------------------------------------------------
// Merging

/// Sums disjoint shards of one render into a whole (shard `0/1`).
///
/// Checks, with an error naming the file(s): the same identity (scene, settings, seed,
/// version); the same shard count; every shard index present exactly once (a missing or
/// duplicated shard is named); each complete (not an interrupted checkpoint); and their sample
/// ranges (or chain ranges, with the same `b`) disjoint and covering the whole.
pub fn merge(parts: &[PartialFilm]) -> Result<PartialFilm, PartialError> {
    let first = parts
        .first()
        .ok_or_else(|| PartialError("no partial films to merge".into()))?;
    let n = first.header.shard.count;
    for p in parts {
        if let Some(d) = p.header.identity.difference(&first.header.identity) {
            return err(format!(
                "{} and {} are not shards of the same render: they differ in {d}",
                p.label(),
                first.label()
            ));
        }
        if p.header.shard.count != n {
            return err(format!(
                "{} is shard {} but {} is shard {}: different shard counts",
                p.label(),
                p.header.shard,
                first.label(),
                first.header.shard
            ));
        }
        if !p.is_complete() {
            return err(format!(
                "{} (shard {}) is incomplete: {}",
                p.label(),
                p.header.shard,
                match (&p.header.samples, &p.header.chains) {
                    (Some(s), _) => format!(
                        "{} of {} samples per pixel done (an interrupted render or a checkpoint: resume it first)",
                        s.done,
                        s.end.map_or("?".to_string(), |e| (e - s.begin).to_string())
                    ),
                    (None, Some(c)) => format!("{} of {:?} mutations done", c.mutations, c.mutations_requested),
                    _ => "it records no work".to_string(),
                }
            ));
        }
        if p.pixels.len() != first.pixels.len() {
            return err(format!(
                "{}: {} pixels, {} has {}",
                p.label(),
                p.pixels.len(),
                first.label(),
                first.pixels.len()
            ));
        }
    }
    let mut by_index: Vec<Option<&PartialFilm>> = vec![None; n as usize];
    for p in parts {
        let slot = &mut by_index[p.header.shard.index as usize];
        if let Some(prev) = slot {
            return err(format!(
                "shard {} given twice: {} and {}",
                p.header.shard,
                prev.label(),
                p.label()
            ));
        }
        *slot = Some(p);
    }
    let missing: Vec<String> = (0..n)
        .filter(|&i| by_index[i as usize].is_none())
        .map(|i| format!("{i}/{n}"))
        .collect();
    if !missing.is_empty() {
        return err(format!(
            "missing shard{} {} (have {} of {n})",
            if missing.len() > 1 { "s" } else { "" },
            missing.join(", "),
            parts.len()
        ));
    }
    let ordered: Vec<&PartialFilm> = by_index.into_iter().flatten().collect();
    let header = merged_header(&ordered)?;
    let mut pixels = ordered[0].pixels.clone();
    let mut chain_splats = ordered[0].chain_splats.clone();
    for p in &ordered[1..] {
        for (a, b) in pixels.iter_mut().zip(&p.pixels) {
            for c in 0..3 {
                a.rgb_sum[c] += b.rgb_sum[c];
                a.splat[c] += b.splat[c];
            }
            a.weight_sum += b.weight_sum;
        }
        match (&mut chain_splats, &p.chain_splats) {
            (Some(acc), Some(more)) if acc.len() == more.len() => {
                for (a, b) in acc.iter_mut().zip(more) {
                    for c in 0..3 {
                        a[c] += b[c];
                    }
                }
            }
            (None, None) => {}
            _ => return err(format!("{}: chain splats missing or of another size", p.label())),
        }
    }
    Ok(PartialFilm {
        header,
        pixels,
        chain_splats,
        chain_state: None,
        source: None,
    })
}

/// The header of the merge of `parts` (in shard order), checking that their work is disjoint
/// and covers the whole.
fn merged_header(parts: &[&PartialFilm]) -> Result<PartialHeader, PartialError> {
    let first = &parts[0].header;
    let samples = match first.samples {
        None => None,
        Some(_) => {
            let mut next = 0u64;
            for p in parts {
                let s = p
                    .header
                    .samples
                    .ok_or_else(|| PartialError(format!("{} has no sample range", p.label())))?;
                if s.begin != next {
                    return err(format!(
                        "{} covers samples [{}, {}) but the shards before it end at {next}: overlapping or missing samples",
                        p.label(),
                        s.begin,
                        s.begin + s.done
                    ));
                }
                next = s.begin + s.done;
            }
            if next != first.identity.spp {
                return err(format!(
                    "the shards cover samples [0, {next}) of {} per pixel",
                    first.identity.spp
                ));
            }
            Some(SampleRange {
                begin: 0,
                end: Some(next),
                done: next,
            })
        }
    };
    let chains = match &first.chains {
        None => None,
        Some(c0) => {
            let mut next = 0u64;
            let mut merged = c0.clone();
            merged.mutations = 0;
            merged.mutations_requested = Some(0);
            merged.large_steps = c0.large_steps.map(|_| LargeStepSums::default());
            for p in parts {
                let c = p
                    .header
                    .chains
                    .as_ref()
                    .ok_or_else(|| PartialError(format!("{} has no chains section", p.label())))?;
                if c.b.to_bits() != c0.b.to_bits() || c.chains != c0.chains {
                    return err(format!(
                        "{} has b = {} over {} chains but {} has b = {} over {}: not the same bootstrap",
                        p.label(),
                        c.b,
                        c.chains,
                        parts[0].label(),
                        c0.b,
                        c0.chains
                    ));
                }
                if c.first != next {
                    return err(format!(
                        "{} runs chains [{}, {}) but the shards before it end at {next}: overlapping or missing chains",
                        p.label(),
                        c.first,
                        c.end
                    ));
                }
                next = c.end;
                merged.mutations += c.mutations;
                merged.large_steps = match (merged.large_steps, c.large_steps) {
                    (Some(a), Some(b)) => Some(LargeStepSums {
                        proposed: a.proposed + b.proposed,
                        f_sum: a.f_sum + b.f_sum,
                    }),
                    (None, None) => None,
                    _ => {
                        return err(format!(
                            "{} and {} disagree on whether large steps refine b",
                            p.label(),
                            parts[0].label()
                        ))
                    }
                };
                merged.mutations_requested = merged
                    .mutations_requested
                    .zip(c.mutations_requested)
                    .map(|(a, b)| a + b);
            }
            if next != c0.chains {
                return err(format!("the shards cover chains [0, {next}) of {}", c0.chains));
            }
            merged.first = 0;
            merged.end = next;
            Some(merged)
        }
    };
    let stats: Vec<RenderStats> = parts.iter().map(|p| p.header.stats.clone()).collect();
    Ok(PartialHeader {
        format: FORMAT_VERSION,
        identity: first.identity.clone(),
        shard: Shard::WHOLE,
        samples,
        chains,
        stats: merge_stats(&stats),
    })
}

/// The sum of several renders' statistics (`+=` on each: [`RenderStats`]).
pub fn merge_stats(all: &[RenderStats]) -> RenderStats {
    let mut out = RenderStats::default();
    for s in all {
        out += s;
    }
    out
}

// ---------------------------------------------------------------------------------------
// base64 (RFC 4648, with padding) for the chain state

const B64: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

fn base64_encode(bytes: &[u8]) -> String {
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [chunk[0], *chunk.get(1).unwrap_or(&0), *chunk.get(2).unwrap_or(&0)];
        let n = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        for i in 0..4 {
            if i <= chunk.len() {
                out.push(B64[(n >> (18 - 6 * i)) as usize & 63] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

fn base64_decode(text: &str) -> Option<Vec<u8>> {
    let t = text.trim_end_matches('=').as_bytes();
    let mut out = Vec::with_capacity(t.len() * 3 / 4);
    let (mut acc, mut bits) = (0u32, 0u32);
    for &c in t {
        let v = B64.iter().position(|&b| b == c)? as u32;
        acc = acc << 6 | v;
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_round_trips() {
        for n in 0..10 {
            let v: Vec<u8> = (0..n).map(|i| (i * 37 + 11) as u8).collect();
            assert_eq!(base64_decode(&base64_encode(&v)).unwrap(), v);
        }
        assert_eq!(base64_encode(b"foobar"), "Zm9vYmFy");
        assert_eq!(base64_encode(b"fo"), "Zm8=");
    }

    #[test]
    fn shard_ranges_partition_the_samples() {
        for total in [0u64, 1, 3, 7, 8, 16, 1001] {
            for n in 1..=9 {
                let mut next = 0;
                for i in 0..n {
                    let (a, b) = Shard::new(i, n).unwrap().range(total);
                    assert_eq!(a, next);
                    assert!(b - a <= total / n as u64 + 1);
                    next = b;
                }
                assert_eq!(next, total);
            }
        }
    }

    #[test]
    fn shard_parse() {
        let none = |_: &str| None;
        assert_eq!(Shard::parse("2/4", none).unwrap(), Shard { index: 2, count: 4 });
        assert!(Shard::parse("4/4", none).is_err());
        assert!(Shard::parse("1/0", none).is_err());
        assert!(Shard::parse("x/4", none).is_err());
        assert!(Shard::parse("env/4", none)
            .unwrap_err()
            .0
            .contains("SLURM_ARRAY_TASK_ID"));
        let k8s = |k: &str| (k == "JOB_COMPLETION_INDEX").then(|| "3".to_string());
        assert_eq!(Shard::parse("env/4", k8s).unwrap(), Shard { index: 3, count: 4 });
        let slurm = |k: &str| (k == "SLURM_ARRAY_TASK_ID").then(|| "4".to_string());
        let e = Shard::parse("env/4", slurm).unwrap_err().0;
        assert!(e.contains("SLURM_ARRAY_TASK_ID") && e.contains("0-based"), "{e}");
    }

    #[test]
    fn f64_split_keeps_48_bits() {
        for v in [0.0, 1.0, 1.0 / 3.0, 12_345.678_901_234_5, 1e-20, 3.0e30] {
            let (h, l) = split_f64(v);
            let r = h as f64 + l as f64;
            assert!((r - v).abs() <= v.abs() * 2f64.powi(-47), "{v} -> {r}");
        }
    }

    #[test]
    fn ascii_json_escapes() {
        let s = ascii_json(&"scène ☃");
        assert!(s.is_ascii());
        assert_eq!(serde_json::from_str::<String>(&s).unwrap(), "scène ☃");
    }
}
