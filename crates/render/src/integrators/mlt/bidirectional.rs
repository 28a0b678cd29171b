//! The bidirectional mutation (thesis §11.4.2): delete a subpath of x̄, whose length is drawn
//! from a distribution favouring short deletions, and replace it by a new one of a length near
//! it, generated partly from its light end and partly from its eye end and joined by a
//! deterministic connection. Its tentative density T(x̄→ȳ) sums the densities of every split of
//! the new subpath between the two ends that could have produced ȳ (eq. 11.6–11.8), so T is a
//! function of the two paths alone; this is the mutation that makes the chain ergodic.
//!
//! Indices follow the thesis: the deleted subpath is the kd edges between the kept vertices
//! x_l and x_m (m = l + kd), with l = −1 standing for "the light end too" (the new subpath then
//! starts with a fresh light point). The camera vertex is always kept (m ≤ k).

use super::state::{Kept, MltPath, PathDomain};
use super::{keep_direction_at_infinity, MutationContext, Proposal};
use crate::bsdf::TransportMode;
use crate::geometry::{Ray, Vec2, Vec3};
use crate::path::full::FullPath;
use crate::path::{sample_light_origin, trace_vertex, Vertex, VertexKind};
use crate::scene::{LocalRayCount, Scene};
use crate::spectrum::Rgb;
use mcmc::Rng;

/// Unnormalised P_d(kd): deletions of 1 and 2 edges are the most likely (Veach's choice), then
/// geometrically fewer.
fn deletion_weight(kd: usize) -> f64 {
    match kd {
        1 => 0.25,
        2 => 0.5,
        j => exp2_neg(j),
    }
}

/// 2^−j by its exponent bits (exact; `powi` was a tenth of the chains' time).
fn exp2_neg(j: usize) -> f64 {
    f64::from_bits((1023 - j.min(1022) as u64) << 52)
}

/// P_d(kd | k): the probability of deleting kd edges (1 ≤ kd ≤ k + 1, the extra one being the
/// virtual edge from the light source to x₀).
pub fn deletion_probability(kd: usize, k: usize) -> f64 {
    if kd == 0 || kd > k + 1 {
        return 0.0;
    }
    deletion_weight(kd) / (1..=k + 1).map(deletion_weight).sum::<f64>()
}

/// Unnormalised P_a(ka | kd): the same length half the time, one more or one fewer 15% each.
fn addition_weight(ka: usize, kd: usize) -> f64 {
    match ka.abs_diff(kd) {
        0 => 0.5,
        1 => 0.15,
        j => 0.2 * exp2_neg(j),
    }
}

/// The edges of x̄ a deletion of kd keeps, counted so that the new path has
/// `kept + ka` edges: k − kd, which is −1 when everything but the camera is deleted (kd = k + 1:
/// the new subpath's ka − 1 real edges then make the whole path).
fn kept_edges(k: usize, kd: usize) -> isize {
    k as isize - kd as isize
}

/// The range of added lengths ka that keep the new path (kept + ka edges) in the domain.
fn addition_range(kept: isize, domain: &PathDomain) -> Option<(usize, usize)> {
    let lo = (domain.min_edges as isize - kept).max(1) as usize;
    let hi = domain.max_edges as isize - kept;
    (hi >= 1 && lo <= hi as usize).then_some((lo, hi as usize))
}

/// P_a(ka | kd, kept): the probability of adding ka edges, normalised over the lengths the
/// domain allows.
pub fn addition_probability(ka: usize, kd: usize, kept: isize, domain: &PathDomain) -> f64 {
    let Some((lo, hi)) = addition_range(kept, domain) else {
        return 0.0;
    };
    if ka < lo || ka > hi {
        return 0.0;
    }
    addition_weight(ka, kd) / (lo..=hi).map(|j| addition_weight(j, kd)).sum::<f64>()
}

/// True if the deletion may start at `l` in a path whose first vertex is `x0`. A point or spot
/// light's position is fixed, so a fresh light point on it (l = −1) lands on x₀ again whenever
/// the same light is chosen: keeping x₀ (l = 0) would be a second way of making the same move,
/// which T would have to add up. Deleting from l = −1 instead is the one way. So for a distant
/// light, whose x₀ is its fixed direction (`FullPath::place_distant_light`). (The sky kept
/// alone is kept as its direction: `keep_direction_at_infinity`.)
fn deletion_allowed(scene: &Scene, x0: &Vertex, l: isize) -> bool {
    !(l == 0 && x0.is_fixed_light(scene))
}

/// True for a fresh light point the mutation never makes: on the sky, whose paths an escaping
/// eye walk finds (la = 0) and `sample_light_origin` would place on a disk the measure does
/// not have. (A distant light's fresh point is its direction, as a light subpath starts.)
fn never_fresh(scene: &Scene, x0: &Vertex) -> bool {
    x0.is_infinite_light(scene) && x0.can_be_hit(scene)
}

/// True if the split with `la` new vertices from the light end may be chosen: a kept light
/// vertex x₀ cannot emit a new direction by itself (no light-side extension from l = 0). (A
/// kept camera vertex is re-aimed from its own lens point, through a thin lens too.)
fn split_allowed(l: isize, la: usize) -> bool {
    !(l == 0 && la > 0)
}

/// The share of a deletion's proposals that go to the splits x̄ finds unpromising
/// ([`SplitChoice`]) when some are promising and some are not.
const UNPROMISING_SHARE: f64 = 0.25;

/// P(split | x̄, l, kd, ka): how the ka − 1 new vertices are shared between the light end and
/// the eye end. Veach draws the split uniformly (§11.4.2); but on a caustic the connection can
/// join only non-specular vertices, which the uniform choice learns only after tracing: from a
/// point light in glass, L S D E, one split in four regenerates a path. So the splits are
/// weighted by x̄ itself: a split is *promising* if x̄ could be joined where it joins ȳ
/// ([`split_promising`]), and the promising splits share 1 − [`UNPROMISING_SHARE`] of the
/// probability, the others the rest (uniform when all or none are promising). Every allowed
/// split keeps a positive probability, so the chains reach every path they reached before, and
/// T(x̄→ȳ) weights its splits by x̄'s choice and T(ȳ→x̄) by ȳ's, each a function of one path.
struct SplitChoice {
    l: isize,
    m: usize,
    ka: usize,
    /// How many of the allowed splits are promising, and how many are not.
    promising: usize,
    other: usize,
}

impl SplitChoice {
    /// Counts the allowed splits of the deletion (l, m) with ka added edges from `x`.
    fn new(scene: &Scene, x: &FullPath, l: isize, m: usize, ka: usize) -> SplitChoice {
        let mut choice = SplitChoice {
            l,
            m,
            ka,
            promising: 0,
            other: 0,
        };
        let promising = choice.allowed().filter(|&la| choice.is_promising(scene, x, la)).count();
        let allowed = choice.allowed().count();
        (choice.promising, choice.other) = (promising, allowed - promising);
        choice
    }

    /// The allowed splits, by the number la of new vertices from the light end.
    fn allowed(&self) -> impl Iterator<Item = usize> + Clone {
        let l = self.l;
        (0..self.ka).filter(move |&la| split_allowed(l, la))
    }

    /// [`split_promising`] for the split with la new vertices from the light end.
    fn is_promising(&self, scene: &Scene, x: &FullPath, la: usize) -> bool {
        split_promising(scene, x, self.l, self.m, la, self.ka - 1 - la)
    }

    /// The probability of the split la, P(la | x̄, l, kd, ka) (0 if it is not allowed).
    fn probability(&self, scene: &Scene, x: &FullPath, la: usize) -> f64 {
        let promising = self.is_promising(scene, x, la);
        let n = if promising { self.promising } else { self.other };
        if n == 0 || !split_allowed(self.l, la) {
            return 0.0;
        }
        let share = match (self.promising, self.other) {
            (0, _) | (_, 0) => 1.0,
            _ if promising => 1.0 - UNPROMISING_SHARE,
            _ => UNPROMISING_SHARE,
        };
        share / n as f64
    }

    /// Draws a split: its kind with the shares of [`SplitChoice::probability`], then uniformly
    /// among the allowed splits of that kind.
    fn draw(&self, scene: &Scene, x: &FullPath, rng: &mut Rng) -> Option<usize> {
        let promising = match (self.promising, self.other) {
            (0, 0) => return None,
            (0, _) => false,
            (_, 0) => true,
            _ => rng.uniform_f64() >= UNPROMISING_SHARE,
        };
        let n = if promising { self.promising } else { self.other };
        let nth = rng.below(n as u32) as usize;
        self.allowed()
            .filter(|&la| self.is_promising(scene, x, la) == promising)
            .nth(nth)
    }
}

/// True if x̄ could itself be joined where the split (la from the light end, ma from the eye
/// end) of the deletion (l, m) joins ȳ: the connection's two ends stand for x̄[l + la], counted
/// from the light end, and x̄[m − ma], from the eye end (one edge apart when ka = kd, where
/// this is x̄'s own strategy s = l + la + 1), and neither is a delta vertex. With no light
/// vertex (l + la = −1) the eye subpath must reach the light: x̄'s x₀ must be a light it can hit.
fn split_promising(scene: &Scene, x: &FullPath, l: isize, m: usize, la: usize, ma: usize) -> bool {
    let i = l + la as isize;
    if i < 0 {
        return x.strategy_possible(scene, 0);
    }
    let (i, j) = ((i as usize).min(m), (m as isize - ma as isize).max(l.max(0)) as usize);
    // x₀ joins as a light point (strategy s = 1, which light sampling makes for any light).
    let joinable = |v: usize| v == 0 || !x.vertices[v].delta;
    joinable(i) && joinable(j)
}

/// True if the mutation may delete the kd edges after x_l (l = −1: the light end too) from `x`:
/// a rule on x̄ alone. The deletion must start where the kept light end keeps its measure
/// (`keeps_measure`, `deletion_allowed`) and end at the camera or at a kept x_m that can be
/// scattered from and joined (not a delta vertex, and a surface: its BSDF is sampled or
/// evaluated), and some added length must fit the domain.
fn deletion_valid(scene: &Scene, x: &FullPath, l: isize, kd: usize, domain: &PathDomain) -> bool {
    let k = x.edges();
    let m = l + kd as isize;
    if l < -1 || m > k as isize || kd == 0 {
        return false;
    }
    let m = m as usize;
    let xv = &x.vertices;
    deletion_allowed(scene, &xv[0], l)
        && (l < 0 || keeps_measure(x, l as usize))
        && (m == k || (!xv[m].delta && scatters_by_sampling(&xv[m])))
        && addition_range(kept_edges(k, kd), domain).is_some()
}

/// True if a new subpath can be scattered from kept vertex `v` and `v` joined by a
/// connection: a surface (its BSDF is sampled or evaluated) or a point in a medium (its phase
/// function).
fn scatters_by_sampling(v: &Vertex) -> bool {
    v.bsdf.is_some() || v.kind == VertexKind::Medium
}

/// The unnormalised probability of the deletion (kd, l) before the rules: Veach's P_d(kd) (up
/// to its normalisation over kd, a factor common to every deletion from a path of k edges,
/// which the conditioning on the valid deletions divides out), then a uniform position
/// l ∈ [−1, k − kd].
fn deletion_weight_at(k: usize, kd: usize) -> f64 {
    deletion_weight(kd) / (k + 2 - kd) as f64
}

/// Calls `f` with each deletion (kd, l) the mutation may make from `x` and its unnormalised
/// probability: the deletions `deletion_valid` allows, with its rules on the kept light end x_l
/// and on the kept x_m evaluated once per vertex rather than once per deletion, and without
/// allocating for paths of up to 126 edges (a fifth of the chains' time went into this
/// enumeration when every deletion re-evaluated the rules).
fn for_each_deletion(scene: &Scene, x: &FullPath, domain: &PathDomain, mut f: impl FnMut((usize, isize), f64)) {
    let k = x.edges();
    let xv = &x.vertices;
    // ok[l + 1] for l = −1 … k − 1: the deletion may start after x_l (l = −1: the light end
    // too); ok[k + 1 + m] for m = 0 … k: it may end at x_m.
    let n = 2 * k + 2;
    let mut stack = [false; 256];
    let mut heap = Vec::new();
    let ok: &mut [bool] = if n <= stack.len() {
        &mut stack[..n]
    } else {
        heap.resize(n, false);
        &mut heap
    };
    for l in -1..k as isize {
        ok[(l + 1) as usize] = deletion_allowed(scene, &xv[0], l) && (l < 0 || keeps_measure(x, l as usize));
    }
    for m in 0..=k {
        ok[k + 1 + m] = m == k || (!xv[m].delta && scatters_by_sampling(&xv[m]));
    }
    for kd in (1..=k + 1).filter(|&kd| addition_range(kept_edges(k, kd), domain).is_some()) {
        let w = deletion_weight_at(k, kd);
        for l in -1..=k as isize - kd as isize {
            if ok[(l + 1) as usize] && ok[k + 1 + (l + kd as isize) as usize] {
                f((kd, l), w);
            }
        }
    }
}

/// P(kd, l | x̄): Veach's deletion distribution (P_d(kd) · a uniform position) conditioned on
/// the deletions `deletion_valid` allows from x̄. Without the conditioning, most proposals from
/// a path with delta vertices would delete a subpath the rules then refuse: a caustic from a
/// point light, L S S D E, can only be regenerated whole (kd = k + 1), which P_d alone chooses
/// for 3% of its proposals.
pub fn deletion_choice_probability(scene: &Scene, x: &FullPath, l: isize, kd: usize, domain: &PathDomain) -> f64 {
    choice_probability_given(scene, x, l, kd, domain, deletions_total(scene, x, domain))
}

/// The sum of the unnormalised probabilities of the valid deletions from `x` (the
/// conditioning's normaliser).
fn deletions_total(scene: &Scene, x: &FullPath, domain: &PathDomain) -> f64 {
    let mut total = 0.0;
    for_each_deletion(scene, x, domain, |_, w| total += w);
    total
}

/// [`deletion_choice_probability`] with the normaliser `total` of `x`'s deletions given.
fn choice_probability_given(scene: &Scene, x: &FullPath, l: isize, kd: usize, domain: &PathDomain, total: f64) -> f64 {
    if !deletion_valid(scene, x, l, kd, domain) || !(total > 0.0) {
        return 0.0;
    }
    deletion_weight_at(x.edges(), kd) / total
}

/// T restricted to one deletion: P(kd, l | x̄) · P_a · Σ_splits P(split | x̄) · p_split(ȳ), for the
/// path `y` whose new vertices are y[l+1 .. l+ka] (indices in ȳ), made from `x`.
/// `total` is the normaliser of `x`'s deletions ([`deletions_total`]).
#[allow(clippy::too_many_arguments)]
fn density_of(
    scene: &Scene,
    x: &FullPath,
    l: isize,
    kd: usize,
    ka: usize,
    y: &MltPath,
    domain: &PathDomain,
    total: f64,
) -> f64 {
    let k = x.edges();
    let m = (l + kd as isize) as usize;
    let p = choice_probability_given(scene, x, l, kd, domain, total)
        * addition_probability(ka, kd, kept_edges(k, kd), domain);
    if p == 0.0 {
        return 0.0;
    }
    let choice = SplitChoice::new(scene, x, l, m, ka);
    let first = (l + 1) as usize; // first new vertex in ȳ
    let end = first + ka - 1; // one past the last new vertex
    let mut sum = 0.0f64;
    for la in choice.allowed() {
        // The connection joins ȳ[c] and ȳ[c+1], c = l + la: strategy s = c + 1.
        let s = (l + la as isize + 1) as usize;
        if !y.path.strategy_possible(scene, s) {
            continue;
        }
        if l < 0 && la > 0 && never_fresh(scene, &y.vertices()[0]) {
            // A fresh light point is never on the sky (`propose`): its light is found only by
            // the eye end's walk escaping (la = 0).
            continue;
        }
        // (In media, each new vertex's density includes its distance sampling.)
        let mut ps = 1.0f64;
        for i in first..first + la {
            ps *= y.fwd_with_medium(i);
        }
        for i in first + la..end {
            ps *= y.rev_with_medium(i);
        }
        sum += choice.probability(scene, x, la) * ps;
    }
    p * sum
}

/// True if the kept light end x₀ … x_l carries the same reduced measure in a path as in the
/// one it was mutated from: neither x_l nor the vertex after it scatters by a delta lobe. In
/// the chains' measure a delta vertex determines its light-side neighbour; were x_l or x_{l+1}
/// a delta vertex, a kept vertex would be determined in one path and free in the other (or
/// pinned to a ray by kept vertices), and no density would relate the two.
fn keeps_measure(path: &FullPath, l: usize) -> bool {
    !path.vertices[l].delta && !path.vertices[l + 1].delta
}

/// Draws an index from unnormalised weights by inversion.
fn draw(weights: impl Iterator<Item = (usize, f64)> + Clone, u: f64) -> Option<usize> {
    let total: f64 = weights.clone().map(|(_, w)| w).sum();
    if !(total > 0.0) {
        return None;
    }
    let mut acc = 0.0;
    let mut last = None;
    for (i, w) in weights {
        if w <= 0.0 {
            continue;
        }
        acc += w;
        last = Some(i);
        if u * total < acc {
            return Some(i);
        }
    }
    last
}

/// The first ray leaving the kept vertex `v` by sampling its BSDF (or, in a medium, its phase
/// function), `wo` pointing at its other neighbour, and whether the sampled lobe is a delta
/// (the vertex's new `delta` flag).
fn scatter(v: &Vertex, other: &Vertex, mode: TransportMode, u: Vec2) -> Option<(Ray, bool)> {
    let wo = (other.p - v.p).normalize_or_zero();
    if let (VertexKind::Medium, Some(phase)) = (v.kind, &v.phase) {
        return Some((Ray::new(v.p, phase.sample_p(wo, u).wi), false));
    }
    let (Some(si), Some(bsdf)) = (&v.si, &v.bsdf) else {
        return None;
    };
    let bs = bsdf.sample_f(wo, u, mode)?;
    if !(bs.pdf > 0.0) || bs.f.is_black() {
        return None;
    }
    Some((Scene::spawn_ray(si.p, si.n, bs.wi), bs.is_specular()))
}

/// Traces `n` new vertices from `ray`, which leaves its origin in `medium`, by BSDF sampling
/// in `mode` (and, in scenes with media, free-flight sampling along each ray and phase
/// sampling at the points it scatters at), appending them to `out`; a vertex that scatters by
/// a delta lobe is flagged `delta`. False if the walk ends early.
pub(super) fn walk(
    scene: &Scene,
    (mut ray, mut medium): (Ray, Option<u32>),
    n: usize,
    mode: TransportMode,
    rng: &mut Rng,
    rays: &mut LocalRayCount,
    out: &mut Vec<Vertex>,
) -> bool {
    for j in 0..n {
        let Some(v) = next_vertex(scene, ray, &mut medium, mode, rng, rays) else {
            return false;
        };
        let escaped = matches!(v.kind, VertexKind::Light { light: None });
        out.push(v);
        if j + 1 == n {
            break;
        }
        if escaped {
            return false;
        }
        if let (VertexKind::Medium, Some(phase)) = (v.kind, &v.phase) {
            ray = Ray::new(v.p, phase.sample_p(v.wo, rng_2d(rng)).wi);
            continue;
        }
        let (Some(si), Some(bsdf)) = (&v.si, &v.bsdf) else {
            return false;
        };
        let Some(bs) = bsdf.sample_f(si.wo, rng_2d(rng), mode) else {
            return false;
        };
        if !(bs.pdf > 0.0) || bs.f.is_black() {
            return false;
        }
        if let Some(last) = out.last_mut() {
            last.delta = bs.is_specular();
        }
        if scene.has_media() {
            medium = scene.medium_after(si, bs.wi, medium);
        }
        ray = Scene::spawn_ray(si.p, si.n, bs.wi);
    }
    true
}

/// The next vertex a random walk finds along `ray`, leaving its origin in `medium` (updated to
/// the medium the vertex is in): [`trace_in_media`] in a scene with media, else the first
/// surface with a material ([`trace_vertex`]).
pub(super) fn next_vertex(
    scene: &Scene,
    ray: Ray,
    medium: &mut Option<u32>,
    mode: TransportMode,
    rng: &mut Rng,
    rays: &mut LocalRayCount,
) -> Option<Vertex> {
    if scene.has_media() {
        trace_in_media(scene, ray, medium, mode, rng, rays)
    } else {
        trace_vertex(scene, ray, Rgb::WHITE, mode, rays)
    }
}

/// The next vertex along `ray` in a scene with media, the ray leaving its origin in `medium`
/// (updated to the medium the vertex is in): a scattering point drawn by the media's
/// free-flight sampling ([`crate::medium::Medium::sample`], whose densities
/// [`crate::path::full::EdgeMedium`] gives), else the first surface with a material (those
/// without are passed through, changing the medium), else in radiance mode the escaped ray's
/// end. A surface vertex keeps the medium of the ray that reached it.
fn trace_in_media(
    scene: &Scene,
    mut ray: Ray,
    medium: &mut Option<u32>,
    mode: TransportMode,
    rng: &mut Rng,
    rays: &mut LocalRayCount,
) -> Option<Vertex> {
    loop {
        rays.intersect += 1;
        let hit = scene.intersect(&ray);
        if let Some(m) = *medium {
            let t_hit = hit.as_ref().map_or_else(|| scene.media_exit(&ray), |si| si.t);
            let medium_m = &scene.media[m as usize];
            let ms = medium_m.sample(&ray, t_hit, &mut || rng.uniform_f32());
            if ms.scattered {
                return Some(Vertex::in_medium(ray.at(ms.t), m, medium_m.phase, -ray.d, Rgb::WHITE));
            }
        }
        match hit {
            None if mode == TransportMode::Radiance => {
                return Some(Vertex::light(None, ray.o + ray.d, -ray.d, Rgb::WHITE, 0.0));
            }
            None => return None,
            Some(si) => match scene.primitive(&si).material {
                Some(mat) if scene.materials[mat as usize].has_surface() => {
                    let bsdf = scene.materials[mat as usize].bsdf(&si, mode)?;
                    let mut v = Vertex::surface(si, bsdf, Rgb::WHITE, 0.0);
                    v.medium = *medium;
                    return Some(v);
                }
                _ => {
                    *medium = scene.medium_after(&si, ray.d, *medium);
                    ray = Scene::spawn_ray(si.p, si.n, ray.d);
                }
            },
        }
    }
}

/// Two uniform numbers in [0, 1).
pub(super) fn rng_2d(rng: &mut Rng) -> Vec2 {
    Vec2::new(rng.uniform_f32(), rng.uniform_f32())
}

/// The camera ray from the lens point `p_lens` through a uniformly chosen point of the whole
/// raster (the density the path densities assume for the vertex the camera sees).
fn camera_ray(scene: &Scene, p_lens: Vec3, rng: &mut Rng) -> Ray {
    let (w, h) = scene.camera.resolution;
    let p = Vec2::new(rng.uniform_f32() * w as f32, rng.uniform_f32() * h as f32);
    scene.camera.ray_through_lens_point(p, p_lens)
}

/// Proposes ȳ from x̄ by a bidirectional mutation, with T(x̄→ȳ) and T(ȳ→x̄).
pub fn propose(cx: &mut MutationContext, x: &MltPath) -> Option<Proposal> {
    let (scene, domain) = (cx.scene, cx.domain);
    let (rng, rays, buffers) = (&mut *cx.rng, &mut *cx.rays, &mut *cx.buffers);
    let xv = x.vertices();
    let k = x.edges();
    // Deletion: kd edges after x_l, among those the rules allow from x̄.
    // (Two passes over the deletions instead of collecting them: no allocation.)
    let total_x = x.deletions_total(|| deletions_total(scene, &x.path, domain));
    if !(total_x > 0.0) {
        return None;
    }
    let target = rng.uniform_f64() * total_x;
    let (mut acc, mut chosen, mut last) = (0.0, None, None);
    for_each_deletion(scene, &x.path, domain, |d, w| {
        if chosen.is_none() && w > 0.0 {
            acc += w;
            last = Some(d);
            if target < acc {
                chosen = Some(d);
            }
        }
    });
    let (kd, l) = chosen.or(last)?;
    let m = (l + kd as isize) as usize;
    // Addition: ka edges (ka − 1 new vertices), split la from the light end, ma from the eye.
    let (lo, hi) = addition_range(kept_edges(k, kd), domain)?;
    let ka = draw((lo..=hi).map(|j| (j, addition_weight(j, kd))), rng.uniform_f64())?;
    if kd == 1 && ka == 1 {
        // Deleting one edge and adding it back is the null move: ȳ = x̄.
        return None;
    }
    let la = SplitChoice::new(scene, &x.path, l, m, ka).draw(scene, &x.path, rng)?;
    let ma = ka - 1 - la;

    // The light end: kept x₀ … x_l, then la new vertices. A kept end vertex that is joined
    // by the connection scatters through its BSDF's non-delta part.
    // (`deletion_valid`: a kept x_m is not a delta vertex. A delta x_m with its kept neighbour
    // x_{m+1} fixes the direction to x_{m−1}: the "new" x_{m−1} would be the old one again as
    // often as the same lobe is chosen, a second decomposition of the move that T does not
    // count.)
    // ȳ has (l + 1) + (ka − 1) + (k + 1 − m) vertices: built in one buffer of that size.
    let mut light: Vec<Vertex> = buffers.take((l + 1) as usize + ka + k - m);
    if l >= 0 {
        light.extend_from_slice(&xv[..=l as usize]);
    }
    if let Some(end) = light.last_mut() {
        end.delta = false;
    }
    if la > 0 {
        let ray = if l < 0 {
            let (origin, ray, _) = sample_light_origin(scene, rng.uniform_f32(), rng_2d(rng), rng_2d(rng))?;
            if never_fresh(scene, &origin) {
                return None;
            }
            let medium = origin.medium;
            light.push(origin);
            (ray, medium)
        } else {
            let l = l as usize;
            let (ray, delta) = scatter(&xv[l], &xv[l - 1], TransportMode::Importance, rng_2d(rng))?;
            if delta {
                // (See `keeps_measure`.)
                return None;
            }
            light[l].delta = delta;
            (ray, xv[l].medium_towards(scene, ray.d))
        };
        let n = if l < 0 { la - 1 } else { la };
        if !walk(scene, ray, n, TransportMode::Importance, rng, rays, &mut light) {
            return None;
        }
    }
    // The eye end: ma new vertices from x_m, in order of generation (towards the light).
    let mut eye: Vec<Vertex> = buffers.take(ma);
    let mut m_delta = false;
    if ma > 0 {
        let ray = if m == k {
            // The kept camera vertex re-aimed from its lens point.
            (camera_ray(scene, xv[k].p, rng), scene.camera_medium)
        } else {
            let (ray, delta) = scatter(&xv[m], &xv[m + 1], TransportMode::Radiance, rng_2d(rng))?;
            m_delta = delta;
            (ray, xv[m].medium_towards(scene, ray.d))
        };
        if !walk(scene, ray, ma, TransportMode::Radiance, rng, rays, &mut eye) {
            return None;
        }
    }
    let mut vertices = light;
    vertices.extend(eye.drain(..).rev());
    buffers.give(eye);
    let x_m = vertices.len();
    vertices.extend_from_slice(&xv[m..]);
    if m_delta {
        // (And ȳ's x_m must not be a delta vertex either, whichever split made it.)
        return None;
    }
    vertices[x_m].delta = false;
    if l == 0 {
        // The sky's x₀ kept alone is kept as a direction.
        keep_direction_at_infinity(scene, [&xv[0], &xv[1]], &mut vertices);
    }
    let y = FullPath { vertices };
    if l >= 0 && !keeps_measure(&y, l as usize) {
        return None;
    }
    // Only the connection edge is untested: traced edges and kept edges are unblocked.
    let c = l + la as isize;
    let join = [c.max(0) as usize];
    let test: &[usize] = if c >= 0 { &join } else { &[] };
    if !y.strategy_possible(scene, (c + 1) as usize) {
        return None;
    }
    // Kept: x̄'s edges before x_l and from x_m on.
    let kept = Kept {
        from: Some(x),
        runs: [(0, 0, l.max(0) as usize), (x_m, m, k - m)],
    };
    let y = MltPath::evaluate_keeping(scene, y, domain, test, rays, kept)?;
    let forward = density_of(scene, &x.path, l, kd, ka, &y, domain, total_x);
    let total_y = y.deletions_total(|| deletions_total(scene, &y.path, domain));
    let backward = density_of(scene, &y.path, l, ka, kd, x, domain, total_y);
    Some(Proposal { y, forward, backward })
}

/// T(x̄→ȳ) for any two paths, with the deletion recovered from the paths themselves: the kept
/// vertices are the longest common prefix and suffix of x̄ and ȳ (a proposal keeps vertices
/// exactly and its new ones differ from the deleted ones almost surely, so a deletion that keeps
/// fewer — x₀ resampled onto an area light's same point, say — is a different, singular
/// component of the kernel and contributes nothing to the density). The exception is a point or
/// spot light's x₀, which every fresh light point on that light equals: it is never kept alone
/// (`deletion_allowed`). A light at infinity is the same in both when its direction from x₁ is.
/// Used by the tests to check the proposal's bookkeeping.
pub fn density(scene: &Scene, x: &MltPath, y: &MltPath, domain: &PathDomain) -> f64 {
    let (xv, yv) = (x.vertices(), y.vertices());
    let (k, ky) = (x.edges(), y.edges());
    let same = |a: &Vertex, b: &Vertex| a.p == b.p && a.kind == b.kind;
    // A light at infinity is kept as its direction from x₁ (`keep_direction_at_infinity`).
    let same_x0 = || {
        let dir = |v: &[Vertex]| (v[0].p - v[1].p).normalize_or_zero();
        if xv[0].is_infinite_light(scene) && yv[0].kind == xv[0].kind {
            dir(xv).cross(dir(yv)).length() < 1e-5
        } else {
            same(&xv[0], &yv[0])
        }
    };
    let n = (k + 1).min(ky + 1);
    let prefix = if same_x0() {
        1 + (1..n).take_while(|&i| same(&xv[i], &yv[i])).count()
    } else {
        0
    };
    let suffix = (0..n - prefix.min(n))
        .take_while(|&i| same(&xv[k - i], &yv[ky - i]))
        .count();
    if suffix == 0 || prefix + suffix > n {
        return 0.0;
    }
    // A fresh light point on a point, spot or distant light is x₀ again (see
    // `deletion_allowed`).
    let prefix = if prefix == 1 && !deletion_allowed(scene, &xv[0], 0) {
        0
    } else {
        prefix
    };
    let l = prefix as isize - 1;
    let m = k + 1 - suffix;
    let kd = (m as isize - l) as usize;
    let ka = ky + 1 - prefix - suffix + 1;
    if kd == 1 && ka == 1 {
        return 0.0;
    }
    density_of(
        scene,
        &x.path,
        l,
        kd,
        ka,
        y,
        domain,
        deletions_total(scene, &x.path, domain),
    )
}
