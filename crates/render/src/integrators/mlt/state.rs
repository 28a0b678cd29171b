//! The state of a path-space Markov chain: a complete path x̄ with its measurement contribution
//! f(x̄), the image point it lands on and the scalar target f*(x̄) = luminance f(x̄) (divided by
//! a pilot image's brightness in two-stage MLT).

use crate::geometry::Vec2;
use crate::path::full::{EdgeMedium, FullPath, PathDensities, SelectiveSplit, SpecularScatters};
use crate::path::{SpecularScatter, Vertex, VertexKind};
use crate::scene::{LocalRayCount, Scene};
use crate::spectrum::Rgb;

/// The pilot image of two-stage MLT (thesis §11.5): a low-resolution estimate I of the chains'
/// part of the image, tile by tile, by which f* is divided (f* = luminance f / I), so that the
/// chains spend their mutations evenly over the image instead of in proportion to brightness.
/// Tiles darker than `floor` × the mean are raised to it, which bounds f* where the pilot saw
/// (almost) nothing.
#[derive(Clone, Debug)]
pub struct Pilot {
    /// Tile size, pixels.
    pub tile: u32,
    /// Tiles per row and per column.
    pub tiles: (usize, usize),
    /// The raster position of the first tile's corner (the film's pixel bounds' minimum).
    pub origin: Vec2,
    /// 1 / I for each tile, row by row.
    pub inverse: Vec<f64>,
}

impl Pilot {
    /// The pilot of the tiles' mean luminances `means` (row by row), each raised to at least
    /// `floor` × their mean. `None` if the image is black.
    pub fn from_tile_means(tile: u32, tiles: (usize, usize), origin: Vec2, means: &[f64], floor: f64) -> Option<Pilot> {
        let mean = means.iter().sum::<f64>() / means.len().max(1) as f64;
        if !(mean > 0.0) || !mean.is_finite() {
            return None;
        }
        let inverse = means.iter().map(|&m| 1.0 / m.max(floor * mean)).collect();
        Some(Pilot {
            tile,
            tiles,
            origin,
            inverse,
        })
    }

    /// The tile of a raster position (clamped to the image).
    pub fn tile_of(&self, p: Vec2) -> usize {
        let t = self.tile as f32;
        let p = p - self.origin;
        let x = ((p.x / t).floor().max(0.0) as usize).min(self.tiles.0 - 1);
        let y = ((p.y / t).floor().max(0.0) as usize).min(self.tiles.1 - 1);
        y * self.tiles.0 + x
    }

    /// 1 / I at a raster position: the factor f* gets there.
    pub fn weight(&self, p: Vec2) -> f64 {
        self.inverse[self.tile_of(p)]
    }
}

/// Which paths the chains sample. Paths outside it have f* = 0 (they are never a chain state);
/// the short ones are rendered by the ordinary Monte Carlo pass instead (thesis §11.5).
#[derive(Clone, Debug)]
pub struct PathDomain {
    /// Largest number of edges k (pbrt-v3's maxdepth + 1).
    pub max_edges: usize,
    /// Smallest number of edges: 3 when direct lighting (k ≤ 2) is computed separately.
    pub min_edges: usize,
    /// The lights whose paths with delta interior vertices only (L S⁺ E: the light seen through
    /// glass or in mirrors) are left to the Monte Carlo pass too (see [`MonteCarloLights`]).
    pub specular_in_monte_carlo: MonteCarloLights,
    /// The raster region the film records, `[min, max)`: paths landing elsewhere have f* = 0.
    pub raster: (Vec2, Vec2),
    /// Two-stage MLT's pilot, by which f* is divided (None: f* = luminance f).
    pub pilot: Option<std::sync::Arc<Pilot>>,
    /// Selective MLT: the chains take only the paths whose BDPT value exceeds a threshold
    /// ([`SelectiveSplit`]); the Monte Carlo pass (BDPT) renders the others. None: every path
    /// of the chains' lengths.
    pub selective: Option<SelectiveSplit>,
}

impl PathDomain {
    /// True if the chains sample this path: its length is theirs, and it is not an L S⁺ E path
    /// of a light the Monte Carlo pass owns.
    pub fn contains(&self, scene: &Scene, vertices: &[Vertex]) -> bool {
        let k = vertices.len().saturating_sub(1);
        k >= self.min_edges
            && k <= self.max_edges
            && !(self.specular_in_monte_carlo.owns(scene, &vertices[0]) && all_interior_delta(vertices))
    }
}

/// True if every interior vertex x₁ … x_{k−1} of a path x₀ … x_k (light to eye, at least one
/// of them) is a delta vertex: the class L S⁺ E.
pub fn all_interior_delta(vertices: &[Vertex]) -> bool {
    let k = vertices.len().saturating_sub(1);
    k >= 2 && vertices[1..k].iter().all(|v| v.delta)
}

/// Which lights' L S⁺ E paths the Monte Carlo pass renders instead of the chains. Such a path
/// is made by BDPT's s = 0 strategy alone, so a chain leaves its class only by hitting the
/// light anew: every glint is an island, holding the chains seeded on it (b/M each). Per-pixel
/// sampling estimates a glint of area a (pixels) with N·a samples at N spp; the chains hand it
/// about M·(share of the image) = M·a·L/(L̄·P) chains, L its radiance, L̄ the image's mean,
/// P the pixels. So the pass takes a light when L/L̄ < N·P/M: the glints of ordinary lights
/// (coffee's glass pot: 4 800 chains' steps in 30 s went nowhere) but not of a 4 mm light
/// 10⁵ times brighter than the image, whose sub-pixel glints per-pixel sampling turns into
/// fireflies. The choice changes the variance only: every path is counted by exactly one side.
#[derive(Clone, Debug, Default)]
pub struct MonteCarloLights {
    /// Per light of [`Scene::lights`], then one entry for rays that escape (every infinite
    /// light at once). Empty: none.
    pub owned: std::sync::Arc<[bool]>,
}

impl MonteCarloLights {
    /// True if the pass renders the L S⁺ E paths that start on `x0` (a light vertex, a surface
    /// on an area light, or an escaped ray's end).
    pub fn owns(&self, scene: &Scene, x0: &Vertex) -> bool {
        if self.owned.is_empty() {
            return false;
        }
        let index = match x0.kind {
            VertexKind::Light { light: None } => Some(scene.lights.len()),
            _ => x0.light_index(scene).map(|l| l as usize),
        };
        index.is_some_and(|i| self.owned.get(i).copied().unwrap_or(false))
    }

    /// True if it owns no light.
    pub fn is_empty(&self) -> bool {
        !self.owned.iter().any(|&o| o)
    }

    /// The rule above for a render of `pixels` pixels, `spp` samples per pixel in the Monte
    /// Carlo pass and `chains` chains, the image's mean luminance estimated as `mean`.
    pub fn choose(scene: &Scene, mean: f64, spp: f64, pixels: f64, chains: f64) -> MonteCarloLights {
        let limit = spp * pixels / chains.max(1.0);
        let takes = |peak: f64| peak > 0.0 && (!(mean > 0.0) || peak / mean < limit);
        let infinite = scene
            .infinite_lights
            .iter()
            .map(|&l| scene.lights[l as usize].peak_radiance() as f64)
            .fold(0.0, f64::max);
        let owned: Vec<bool> = scene
            .lights
            .iter()
            .map(|l| takes(l.peak_radiance() as f64))
            .chain(std::iter::once(takes(infinite)))
            .collect();
        MonteCarloLights { owned: owned.into() }
    }
}

/// A path's signature, the class of paths it belongs to in Heckbert's notation (thesis §8.3):
/// `L`, then `S` for each vertex that scatters by a delta lobe, `M` for a scattering point in
/// a medium and `D` for any other, then `E` (e.g. `LSSDE` for a caustic seen directly,
/// `LSSME` for a volumetric one). The first 128 scattering vertices are recorded.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Signature {
    /// Number of edges k.
    pub edges: u16,
    /// Bit i − 1 set if x_i is a delta vertex (1 ≤ i < k, i ≤ 128).
    pub delta: u128,
    /// Bit i − 1 set if x_i is a medium vertex.
    pub medium: u128,
}

impl Signature {
    /// The signature of the vertices x₀ … x_k.
    pub fn of(vertices: &[Vertex]) -> Signature {
        let k = vertices.len().saturating_sub(1);
        let (mut delta, mut medium) = (0u128, 0u128);
        for (i, v) in vertices.iter().enumerate().take(k).skip(1).take(128) {
            if v.delta {
                delta |= 1 << (i - 1);
            }
            if v.kind == VertexKind::Medium {
                medium |= 1 << (i - 1);
            }
        }
        Signature {
            edges: k.min(u16::MAX as usize) as u16,
            delta,
            medium,
        }
    }
}

impl std::fmt::Display for Signature {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        let k = self.edges as usize;
        let mut s = String::with_capacity(k + 2);
        s.push('L');
        for i in 1..k {
            s.push(match i {
                129.. => '?',
                _ if self.delta >> (i - 1) & 1 == 1 => 'S',
                _ if self.medium >> (i - 1) & 1 == 1 => 'M',
                _ => 'D',
            });
        }
        s.push('E');
        f.write_str(&s)
    }
}

/// The edges a proposal ȳ copied from the path x̄ it was mutated from (both ends kept):
/// `runs` of (first edge in ȳ, the same edge in x̄, number of edges).
#[derive(Clone, Copy, Debug)]
pub struct Kept<'a> {
    /// x̄.
    pub from: Option<&'a MltPath>,
    /// The runs of copied edges.
    pub runs: [(usize, usize, usize); 2],
}

impl<'a> Kept<'a> {
    /// Nothing copied.
    pub const NONE: Kept<'static> = Kept {
        from: None,
        runs: [(0, 0, 0); 2],
    };

    /// x̄'s media along ȳ's edge `i`, if ȳ copied it.
    fn edge(&self, i: usize) -> Option<EdgeMedium> {
        let from = self.from?;
        let &(y0, x0, _) = self.runs.iter().find(|&&(y0, _, n)| i >= y0 && i < y0 + n)?;
        from.media.get(x0 + i - y0).copied()
    }
}

/// A chain state: the path, f(x̄), its raster position and f*(x̄) > 0.
#[derive(Clone, Debug)]
pub struct MltPath {
    /// The path x₀ … x_k, light to eye.
    pub path: FullPath,
    /// Its measurement contribution per unit of the target, f(x̄)/f*(x̄) (f: thesis eq. 8.7;
    /// the reduced f̃ with delta vertices), what a step records with its weight. f itself
    /// can pass f32's range; this ratio cannot.
    pub f: Rgb,
    /// Where it meets the image.
    pub p_raster: Vec2,
    /// f*(x̄) = luminance of f(x̄) (over the pilot's I in two-stage MLT), the chain's target
    /// density (unnormalised).
    pub fstar: f64,
    /// Its class of paths.
    pub signature: Signature,
    /// The per-vertex densities in the reduced measure of [`FullPath::reduced_densities`],
    /// computed once with f: every mutation's T(x̄→ȳ) and T(ȳ→x̄) reads them.
    densities: PathDensities,
    /// Its delta vertices' lobes, found once with f.
    scatters: SpecularScatters,
    /// The normaliser of its bidirectional deletions, once a proposal needed it (the chain's
    /// state keeps it across its rejected proposals).
    deletions_total: std::sync::OnceLock<f64>,
    /// In a scene with media, what the media along each edge do (empty otherwise): f
    /// includes their transmittance, and the bidirectional and lens subpath mutations' T their
    /// distance sampling ([`Self::medium_fwd`], [`Self::medium_rev`]).
    media: Vec<EdgeMedium>,
}

impl MltPath {
    /// Number of edges k.
    pub fn edges(&self) -> usize {
        self.path.edges()
    }
    /// The vertices.
    pub fn vertices(&self) -> &[Vertex] {
        &self.path.vertices
    }
    /// The per-vertex densities (both directions) of the path, in the reduced measure of
    /// [`FullPath::reduced_densities`] in which its f is f̃.
    pub fn densities(&self) -> &PathDensities {
        &self.densities
    }
    /// The delta scattering at vertex i (`None` if x_i is no delta vertex).
    pub fn scatter(&self, i: usize) -> Option<&SpecularScatter> {
        self.scatters.at(i)
    }
    /// The normaliser of the bidirectional mutation's deletions from this path, `compute`d
    /// the first time it is asked for.
    pub fn deletions_total(&self, compute: impl FnOnce() -> f64) -> f64 {
        *self.deletions_total.get_or_init(compute)
    }
    /// The factor free-flight sampling puts into the density of x_i sampled from x_{i−1}
    /// (`densities().fwd[i]` leaves it out): 1 without media and for x₀.
    pub fn medium_fwd(&self, i: usize) -> f32 {
        EdgeMedium::fwd_factor(&self.media, i)
    }
    /// The same for x_i sampled from x_{i+1} (`densities().rev[i]`).
    pub fn medium_rev(&self, i: usize) -> f32 {
        EdgeMedium::rev_factor(&self.media, i)
    }
    /// The density of x_i sampled from x_{i−1}, its free flight included:
    /// `densities().fwd[i]` × [`Self::medium_fwd`].
    pub fn fwd_with_medium(&self, i: usize) -> f64 {
        self.densities.fwd[i] as f64 * self.medium_fwd(i) as f64
    }
    /// The density of x_i sampled from x_{i+1}, its free flight included:
    /// `densities().rev[i]` × [`Self::medium_rev`].
    pub fn rev_with_medium(&self, i: usize) -> f64 {
        self.densities.rev[i] as f64 * self.medium_rev(i) as f64
    }
    /// True if a vertex of the path scatters in a medium.
    pub fn has_medium_vertex(&self) -> bool {
        self.vertices().iter().any(|v| v.kind == VertexKind::Medium)
    }
    /// dν_E/dν_L of [`FullPath::light_measure_factor`].
    pub fn light_measure_factor(&self, scene: &Scene) -> f64 {
        self.path.light_measure_factor_with(scene, &self.scatters)
    }

    /// Evaluates a candidate path: `None` unless it lies in the domain, ends at the camera,
    /// has f* > 0 and the edges in `test_edges` (those not already known to be unblocked) are
    /// visible. In a scene with media every edge is traced, for its transmittance.
    pub fn evaluate(
        scene: &Scene,
        path: FullPath,
        domain: &PathDomain,
        test_edges: &[usize],
        rays: &mut LocalRayCount,
    ) -> Option<MltPath> {
        MltPath::evaluate_keeping(scene, path, domain, test_edges, rays, Kept::NONE)
    }

    /// [`Self::evaluate`] for a proposal that copied the edges `kept` names from the path it
    /// was mutated from: in a scene with media, their transmittance and densities are taken
    /// from that path instead of tracing them again.
    pub fn evaluate_keeping(
        scene: &Scene,
        path: FullPath,
        domain: &PathDomain,
        test_edges: &[usize],
        rays: &mut LocalRayCount,
        kept: Kept,
    ) -> Option<MltPath> {
        let mut path = path;
        path.place_distant_light(scene);
        let x = &path.vertices;
        if x.len() < 2 || !domain.contains(scene, x) || x[x.len() - 1].kind != VertexKind::Camera {
            return None;
        }
        let scatters = SpecularScatters::of(&path)?;
        // f in double precision (it can pass f32's range on long glossy paths; see
        // `unoccluded_contribution_f64`), kept as f/f*, which is bounded.
        let (unoccluded, p_raster) = path.unoccluded_contribution_f64(scene, &scatters)?;
        let (lo, hi) = domain.raster;
        let inside = p_raster.x >= lo.x && p_raster.y >= lo.y && p_raster.x < hi.x && p_raster.y < hi.y;
        if !inside {
            return None;
        }
        let media = if scene.has_media() {
            path.edge_media_keeping(scene, rays, |i| kept.edge(i))?
        } else {
            Vec::new()
        };
        let [r, g, b] = EdgeMedium::times_transmittance(unoccluded, &media);
        let luminance = crate::film::image::luminance64([r, g, b]);
        let fstar = luminance * domain.pilot.as_ref().map_or(1.0, |p| p.weight(p_raster));
        let valid = [r, g, b].iter().all(|v| v.is_finite() && *v >= 0.0);
        if !(fstar > 0.0) || !fstar.is_finite() || !valid {
            return None;
        }
        let f = Rgb::new((r / fstar) as f32, (g / fstar) as f32, (b / fstar) as f32);
        // Selective MLT: the split is decided before any shadow ray (most proposals outside the
        // chains' part of path space fail it); otherwise the densities wait for visibility.
        let mut densities = None;
        if let Some(split) = &domain.selective {
            let d = path.reduced_densities_with(scene, &scatters);
            let owned = if media.is_empty() {
                split.owns(scene, &path, &d, luminance)
            } else {
                split.owns(scene, &path, &d.with_media(&media), luminance)
            };
            if !owned {
                return None;
            }
            densities = Some(d);
        }
        if !scene.has_media() {
            for &e in test_edges {
                if !path.edges_visible(scene, e..e + 1, rays) {
                    return None;
                }
            }
        }
        let densities = densities.unwrap_or_else(|| path.reduced_densities_with(scene, &scatters));
        Some(MltPath {
            scatters,
            deletions_total: Default::default(),
            media,
            signature: Signature::of(&path.vertices),
            densities,
            path,
            f,
            p_raster,
            fstar,
        })
    }

    /// The value to splat for this path recorded with weight `w`: w · f(x̄)/f*(x̄).
    pub fn splat_value(&self, w: f64) -> Rgb {
        self.f * w as f32
    }
}
