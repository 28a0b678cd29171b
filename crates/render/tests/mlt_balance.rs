//! Detailed balance of every path-space mutation, integrated over the chains' target: with x̄
//! drawn from f* (importance-weighted BDPT candidates, each weighted by its MIS-weighted f*/p,
//! so that Σ w·h(x̄)/n estimates ∫ f* h dμ) and ȳ proposed from x̄, the accepted flow between
//! two classes of paths,
//!
//!   F(A→B) = ∫∫ f*(x̄) T(x̄→ȳ) a(x̄→ȳ) 1[x̄ ∈ A, ȳ ∈ B] dμ(x̄) dμ(ȳ),
//!
//! equals F(B→A) (thesis eq. 11.2 integrated over A × B). This checks a mutation's sampling, the
//! densities it reports and its rules together: a T that is not the density of what the
//! mutation proposes, or a rule applied one way but not the other, unbalances some pair.
//!
//! Classes: the path's signature (L, then S for a delta vertex, M for a point in a medium and D
//! for any other, then E) and
//! the 16×16-pixel quarter of the image it lands in. Error bars: each BDPT sample i gives an
//! independent term z_i = Σ over its candidates and proposals of w·a·(1[A→B] − 1[B→A]), so the
//! difference of the flows has standard error sd(z)/√n; the test asks every pair seen in at
//! least 40 samples to be within 5 standard errors (the largest of a few hundred normal
//! deviates is below 4 with probability ~0.99; the candidates' weights have heavier tails
//! than normal, hence the margin), and the omnibus statistic (Σ z² − P)/√(2P) over the P pairs
//! (Σ z² is χ²_P in balance, so the statistic is ~N(0, 1)) to be below 4. Negative control: an
//! acceptance that favours longer paths by a factor 1.5 (a wrong T ratio for length-changing
//! moves) must push the omnibus statistic above 8.

use crate::common;
use common::*;
use mcmc::Rng;
use rayon::prelude::*;
use render::film::Film;
use render::integrators::mlt::state::{MltPath, PathDomain};
use render::integrators::mlt::{bootstrap_candidates, propose, MltSettings, MutationContext, MutationKind, Proposal};
use render::path::VertexKind;
use render::scene::{LocalRayCount, Scene};
use std::collections::HashMap;

/// The class of a path: its signature and image cell (`cell` pixels square).
fn class(x: &MltPath, cell: f32) -> String {
    let cell = (x.p_raster / cell).floor();
    let sig: String = x
        .vertices()
        .iter()
        .enumerate()
        .map(|(i, v)| match () {
            _ if i == 0 => 'L',
            _ if v.kind == VertexKind::Camera => 'E',
            _ if v.kind == VertexKind::Medium => 'M',
            _ if v.delta => 'S',
            _ => 'D',
        })
        .collect();
    format!("{sig}@{},{}", cell.x, cell.y)
}

/// One pair of classes: the flows both ways and the difference in standard errors.
struct Pair {
    from: String,
    to: String,
    forward: f64,
    backward: f64,
    z: f64,
}

type Flows = HashMap<(String, String), f64>;

/// The chains' domain for the whole film, paths of 2 to `max_edges` edges.
fn whole_domain(film: &Film, max_edges: usize) -> PathDomain {
    let b = film.pixel_bounds();
    PathDomain {
        max_edges,
        min_edges: 2,
        specular_in_monte_carlo: Default::default(),
        raster: (b.min.as_vec2(), b.max.as_vec2()),
        pilot: None,
        selective: None,
    }
}

/// The chains' acceptance probability of the proposal `p` from `x` for a mutation that suits
/// both (its choice probability cancels): 0 where T(x̄→ȳ) is zero, as in a chain.
fn acceptance(x: &MltPath, p: &Proposal) -> f64 {
    let t = mcmc::Tentative::Densities {
        forward: p.forward,
        backward: p.backward,
    };
    mcmc::metropolis::acceptance_probability(x.fstar, p.y.fstar, t, mcmc::Acceptance::MetropolisHastings, "test")
        .unwrap_or(0.0)
}

/// What the tests propose from: the whole film, its domain of paths of 2 to `max_edges` edges,
/// and the chains' settings for it (seed 11).
struct Bench {
    film: Film,
    domain: PathDomain,
    settings: MltSettings,
}

impl Bench {
    fn new(scene: &Scene, max_edges: usize) -> Bench {
        let film = Film::new(scene.settings.resolution, [0.0, 1.0, 0.0, 1.0], Default::default(), 1.0);
        let domain = whole_domain(&film, max_edges);
        let mut settings = MltSettings::new(max_edges as u32 - 1, scene.settings.resolution);
        settings.seed = 11;
        Bench { film, domain, settings }
    }

    /// A bench whose film is cropped to pixel (16, 16) (the centre of a 33 × 33 image), with
    /// `settings`.
    fn centre_pixel(scene: &Scene, max_edges: usize, settings: MltSettings) -> Bench {
        let (w, h) = scene.settings.resolution;
        let crop = [16.0 / w as f32, 17.0 / w as f32, 16.0 / h as f32, 17.0 / h as f32];
        let film = Film::new(scene.settings.resolution, crop, Default::default(), 1.0);
        let domain = whole_domain(&film, max_edges);
        Bench { film, domain, settings }
    }

    /// BDPT sample `i`'s candidates, each with its weight.
    fn candidates(&self, scene: &Scene, i: usize) -> Vec<(f64, MltPath)> {
        bootstrap_candidates(scene, &self.settings, &self.domain, &self.film, i)
    }

    /// One proposal of `kind` from `x`, the lens subpath mutation's image point `u`.
    fn propose(
        &self,
        scene: &Scene,
        kind: MutationKind,
        x: &MltPath,
        (rng, rays): (&mut Rng, &mut LocalRayCount),
        u: render::geometry::Vec2,
    ) -> Option<Proposal> {
        let mut cx = MutationContext {
            scene,
            domain: &self.domain,
            rng,
            rays,
            buffers: &mut Default::default(),
        };
        propose(&mut cx, &self.settings, kind, x, u)
    }
}

/// The flows between classes for `kind`, from `n` BDPT samples and `r` proposals per candidate.
/// `distort` multiplies the acceptance ratio (1 for the real one).
fn flows(
    scene: &Scene,
    kind: MutationKind,
    (n, r, cell, max_edges): (usize, usize, f32, usize),
    distort: fn(&MltPath, &MltPath) -> f64,
) -> Vec<Pair> {
    flows_seen_both_ways(scene, kind, (n, r, cell, max_edges), distort, 0)
}

/// [`flows`], keeping only the pairs whose flow each way is made of at least `min_each_way`
/// BDPT samples: a flow seen in one or two samples is a heavy-tailed sum with no usable error
/// bar (its standard error comes out far too small), and a rare direction beside a common one
/// gives large |z| in balance.
fn flows_seen_both_ways(
    scene: &Scene,
    kind: MutationKind,
    (n, r, cell, max_edges): (usize, usize, f32, usize),
    distort: fn(&MltPath, &MltPath) -> f64,
    min_each_way: usize,
) -> Vec<Pair> {
    let bench = Bench::new(scene, max_edges);
    // Through a thin lens, the classes also tell the lens's inner half (by area) from its outer
    // one: a mutation that moved the lens point without counting it in T shows there.
    let lens = scene.camera.lens_radius;
    let centre = scene.camera.camera_to_world.point(render::geometry::Vec3::ZERO);
    let class = |x: &MltPath, cell: f32| {
        let c = class(x, cell);
        if lens > 0.0 {
            let inner = (x.vertices()[x.edges()].p - centre).length() < lens * std::f32::consts::FRAC_1_SQRT_2;
            format!("{c}{}", if inner { "i" } else { "o" })
        } else {
            c
        }
    };
    let per_sample: Vec<Flows> = (0..n)
        .into_par_iter()
        .map(|i| {
            let mut rng = Rng::new(5, i as u64);
            let mut rays = LocalRayCount::default();
            let mut mine = Flows::new();
            for (w, x) in bench.candidates(scene, i) {
                let cx_class = class(&x, cell);
                for _ in 0..r {
                    let u = render::geometry::Vec2::new(rng.uniform_f32(), rng.uniform_f32());
                    let Some(p) = bench.propose(scene, kind, &x, (&mut rng, &mut rays), u) else {
                        continue;
                    };
                    let ratio = p.y.fstar * p.backward / (x.fstar * p.forward) * distort(&x, &p.y);
                    let a = if ratio.is_finite() { ratio.min(1.0) } else { 0.0 };
                    let cy = class(&p.y, cell);
                    if a > 0.0 && cy != cx_class {
                        *mine.entry((cx_class.clone(), cy)).or_default() += w * a / r as f64;
                    }
                }
            }
            mine
        })
        .collect();
    let mut keys: Vec<(String, String)> = per_sample
        .iter()
        .flat_map(|m| m.keys().cloned())
        .filter(|(a, b)| a < b)
        .collect();
    // Pairs seen only the other way round count too.
    keys.extend(
        per_sample
            .iter()
            .flat_map(|m| m.keys().cloned())
            .filter(|(a, b)| a > b)
            .map(|(a, b)| (b, a)),
    );
    keys.sort();
    keys.dedup();
    let mut pairs = Vec::new();
    for (a, b) in keys {
        let ab = (a.clone(), b.clone());
        let ba = (b.clone(), a.clone());
        let z: Vec<f64> = per_sample
            .iter()
            .map(|m| m.get(&ab).copied().unwrap_or(0.0) - m.get(&ba).copied().unwrap_or(0.0))
            .collect();
        if z.iter().filter(|v| **v != 0.0).count() < 40 {
            continue;
        }
        // Both ways seen often enough for an error bar (`signatures_only`'s rule; else 0).
        let seen = |k: &(String, String)| per_sample.iter().filter(|m| m.contains_key(k)).count();
        if seen(&ab).min(seen(&ba)) < min_each_way {
            continue;
        }
        let mean = z.iter().sum::<f64>() / n as f64;
        let var = z.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        let se = (var / n as f64).sqrt();
        let total = |k: &(String, String)| per_sample.iter().filter_map(|m| m.get(k)).sum::<f64>() / n as f64;
        pairs.push(Pair {
            forward: total(&ab),
            backward: total(&ba),
            from: a,
            to: b,
            z: if se > 0.0 { mean / se } else { 0.0 },
        });
    }
    pairs.sort_by(|p, q| q.z.abs().total_cmp(&p.z.abs()));
    pairs
}

/// The largest |z| and the omnibus statistic (Σ z² − P)/√(2P), standard normal for P pairs
/// in balance (Σ z² is then χ² with P degrees of freedom).
fn report(name: &str, pairs: &[Pair]) -> (f64, f64) {
    let p = pairs.len() as f64;
    let chi = (pairs.iter().map(|q| q.z * q.z).sum::<f64>() - p) / (2.0 * p).sqrt();
    eprintln!("{name}: {} pairs of classes, omnibus {chi:.2}", pairs.len());
    for p in pairs.iter().take(4) {
        eprintln!(
            "  {:>12} ⇄ {:<12} {:.3e} vs {:.3e}  z = {:.1}",
            p.from, p.to, p.forward, p.backward, p.z
        );
    }
    (pairs.first().map_or(0.0, |p| p.z.abs()), chi)
}

fn real(_: &MltPath, _: &MltPath) -> f64 {
    1.0
}

fn favours_longer_paths(x: &MltPath, y: &MltPath) -> f64 {
    if y.edges() > x.edges() {
        1.5
    } else {
        1.0
    }
}

#[test]
fn every_mutation_balances_its_flows_between_classes_of_paths() {
    every_mutation_balances_between_cells(&cornell_glass(), "");
}

/// A flow test's (BDPT samples, proposals per candidate, cell size, longest path).
type FlowSizes = (usize, usize, f32, usize);

/// (mutation, (BDPT samples, proposals per candidate, cell size, longest path), pairs expected
/// at least) on the glass Cornell box: the perturbations move paths by a few pixels, so their
/// classes are smaller cells; the paths they apply to are rarer, so they get more proposals;
/// the multi-chain perturbation's L S⁺ D S⁺ E needs six edges.
const GLASS_BOX_RUNS: [(MutationKind, FlowSizes, usize); 5] = [
    (MutationKind::Bidirectional, (60_000, 2, 16.0, 5), 60),
    (MutationKind::LensSubpath, (30_000, 2, 16.0, 5), 30),
    (MutationKind::LensPerturbation, (30_000, 2, 4.0, 5), 150),
    (MutationKind::CausticPerturbation, (200_000, 16, 4.0, 5), 40),
    (MutationKind::MultiChainPerturbation, (200_000, 16, 4.0, 7), 30),
];

/// Asserts that each of [`GLASS_BOX_RUNS`]' mutations balances its flows between cells on
/// `scene` (a glass Cornell box), with enough pairs of classes.
fn every_mutation_balances_between_cells(scene: &Scene, label: &str) {
    for (kind, sizes, min_pairs) in GLASS_BOX_RUNS {
        let name = format!("{label}{}", kind.name());
        let pairs = flows(scene, kind, sizes, real);
        let (worst, chi) = report(&name, &pairs);
        assert!(
            pairs.len() >= min_pairs,
            "{name}: only {} pairs of classes exchange paths",
            pairs.len()
        );
        assert!(worst < 5.0, "{name}: flows unbalanced by {worst:.1} standard errors");
        assert!(chi < 4.0, "{name}: the flows are unbalanced overall (omnibus {chi:.1})");
    }
}

#[test]
fn a_wrong_acceptance_ratio_unbalances_the_flows() {
    let scene = cornell_glass();
    let pairs = flows(
        &scene,
        MutationKind::Bidirectional,
        (60_000, 2, 16.0, 5),
        favours_longer_paths,
    );
    let (_, chi) = report("bidirectional, longer paths favoured 1.5×", &pairs);
    assert!(chi > 8.0, "the wrong ratio went unnoticed: omnibus {chi:.1}");
}

#[test]
fn the_mutations_balance_their_flows_on_the_shared_scenes() {
    let Some(shared) = shared_dir("mlt flow balance on the shared scenes") else {
        return;
    };
    for name in ["veach-mis"] {
        let scene = shared_scene(&shared, name, Some((64, 36)));
        for kind in [MutationKind::Bidirectional, MutationKind::LensPerturbation] {
            let cell = if kind == MutationKind::Bidirectional { 16.0 } else { 4.0 };
            let pairs = flows(&scene, kind, (60_000, 2, cell, 4), real);
            let (worst, chi) = report(&format!("{name}, {}", kind.name()), &pairs);
            assert!(worst < 5.0 && chi < 4.0, "{name}, {}: unbalanced", kind.name());
        }
    }
}

#[test]
fn the_mutations_balance_their_flows_on_caustics_from_point_and_spot_lights() {
    // Paths from a delta light are chain states since issue 15: their x₀ is never kept alone
    // by the bidirectional mutation (a fresh point on the light is x₀ again), and the
    // multi-chain perturbation is not made where its last chain would have to reach the light.
    for name in ["point", "spot"] {
        let scene = common::class_scene(name);
        for (kind, sizes, min_pairs) in [
            (MutationKind::Bidirectional, (40_000, 2, 16.0, 7), 6),
            (MutationKind::CausticPerturbation, (40_000, 8, 4.0, 7), 1),
            (MutationKind::MultiChainPerturbation, (40_000, 8, 4.0, 7), 8),
        ] {
            let pairs = flows(&scene, kind, sizes, real);
            let (worst, chi) = report(&format!("{name}, {}", kind.name()), &pairs);
            assert!(
                pairs.len() >= min_pairs,
                "{name}, {}: only {} pairs",
                kind.name(),
                pairs.len()
            );
            assert!(worst < 5.0 && chi < 4.0, "{name}, {}: unbalanced", kind.name());
        }
    }
}

/// A point light under a mirror that lights a matte floor (L S D E caustics with no focusing:
/// a turn θ at the light moves the floor point by about θ times the chain's length).
const MIRROR_CAUSTIC: &str = r#"
LookAt 0 -4 3  0 0 0.3  0 0 1
Camera "perspective" "float fov" [ 40 ]
Film "image" "integer xresolution" [ 64 ] "integer yresolution" [ 48 ]
WorldBegin
AttributeBegin
  Translate 0 0 1
  LightSource "point" "rgb I" [ 10 10 10 ]
AttributeEnd
AttributeBegin
  Material "matte" "rgb Kd" [ 0.6 0.6 0.6 ]
  Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ] "point P" [ -4 -4 0 4 -4 0 4 4 0 -4 4 0 ]
AttributeEnd
AttributeBegin
  Material "mirror"
  Shape "trianglemesh" "integer indices" [ 0 2 1 0 3 2 ] "point P" [ -0.5 -0.5 2 0.5 -0.5 2 0.5 0.5 2 -0.5 0.5 2 ]
AttributeEnd
WorldEnd
"#;

/// The caustic perturbation's turns are matched to the image: on L S D E paths by a
/// mirror, the image point moves by a median within 2.5× of the lens perturbation's median
/// offset √(r₁ r₂) (r log-uniform on [r₁, r₂]; the factor allows for the floor seen at a slant
/// and the chain's directions). Negative control: the fixed angles (0.0001 to 0.1 radians)
/// move it by a median more than 2.5× smaller.
#[test]
fn the_caustic_perturbation_moves_the_image_point_as_the_lens_perturbation_does() {
    use render::integrators::mlt::caustic::CausticPerturbation;
    let scene = scene_from_str(MIRROR_CAUSTIC);
    let film = Film::new(scene.settings.resolution, [0.0, 1.0, 0.0, 1.0], Default::default(), 1.0);
    let domain = whole_domain(&film, 4);
    let matched = MltSettings::new(3, scene.settings.resolution);
    let fixed = MltSettings {
        caustic: CausticPerturbation {
            image_steps: None,
            ..matched.caustic
        },
        ..matched.clone()
    };
    let expected = (matched.lens.r1 as f64 * matched.lens.r2 as f64).sqrt();
    let median_move = |settings: &MltSettings| -> f64 {
        let mut moves: Vec<f64> = (0..20_000)
            .into_par_iter()
            .flat_map_iter(|i| {
                let mut rng = Rng::new(9, i as u64);
                let mut rays = LocalRayCount::default();
                let mut out = Vec::new();
                for (_, x) in bootstrap_candidates(&scene, settings, &domain, &film, i) {
                    if class(&x, 1e9) != "LSDE@0,0" {
                        continue;
                    }
                    let mut cx = MutationContext {
                        scene: &scene,
                        domain: &domain,
                        rng: &mut rng,
                        rays: &mut rays,
                        buffers: &mut Default::default(),
                    };
                    let u = render::geometry::Vec2::new(0.5, 0.5);
                    if let Some(p) = propose(&mut cx, settings, MutationKind::CausticPerturbation, &x, u) {
                        out.push((p.y.p_raster - x.p_raster).length() as f64);
                    }
                }
                out
            })
            .collect();
        assert!(moves.len() > 1000, "only {} caustic proposals", moves.len());
        moves.sort_by(f64::total_cmp);
        moves[moves.len() / 2]
    };
    let (m, f) = (median_move(&matched), median_move(&fixed));
    eprintln!("median image move: matched {m:.3} px, fixed angles {f:.3} px, lens perturbation {expected:.3} px");
    assert!(
        m > expected / 2.5 && m < expected * 2.5,
        "the matched turns move the image point by a median {m:.3} px, the lens perturbation {expected:.3} px"
    );
    assert!(f < expected / 2.5, "the fixed angles were not told apart: {f:.3} px");
}

/// The caustic perturbation's T with angles that follow the path (x̄'s for T(x̄→ȳ), ȳ's for
/// T(ȳ→x̄)): its flows between 2-pixel cells balance on the mirror caustic, where it moves
/// almost every path. This checks the turn densities and their conversions to area at the
/// turns' new sizes. It does not tell x̄'s angles from ȳ's: the two ranges differ by a few
/// percent, so only turns at the very edges of a range see the difference (taking x̄'s for
/// both gave the same flows, by hand).
#[test]
fn the_caustic_perturbation_balances_its_flows_on_a_mirror_caustic() {
    let scene = scene_from_str(MIRROR_CAUSTIC);
    let pairs = flows(&scene, MutationKind::CausticPerturbation, (200_000, 8, 2.0, 4), real);
    let (worst, chi) = report("mirror caustic, caustic_perturbation", &pairs);
    assert!(pairs.len() >= 100, "only {} pairs", pairs.len());
    assert!(
        worst < 5.0 && chi < 4.0,
        "unbalanced: worst {worst:.1}, omnibus {chi:.1}"
    );
}

/// A mirror ball lit by a sphere light 1 cm across behind the camera: the light's image in the
/// ball is a glint 0.02 px in radius at the image's centre, and the film is cropped to that
/// pixel, so every path the bootstrap finds is that glint (L S E).
const GLINT: &str = r#"
LookAt 0 -3 0  0 0 0  0 0 1
Camera "perspective" "float fov" [ 20 ]
Film "image" "integer xresolution" [ 33 ] "integer yresolution" [ 33 ]
WorldBegin
AttributeBegin
  AreaLightSource "diffuse" "rgb L" [ 1000 1000 1000 ]
  Translate 0 -4 0
  Shape "sphere" "float radius" [ 0.005 ]
AttributeEnd
Material "mirror" "rgb Kr" [ 1 1 1 ]
Shape "sphere" "float radius" [ 0.5 ]
WorldEnd
"#;

/// A chain seeded on a glint far smaller than a pixel moves within it: the lens perturbation
/// draws a glint's offsets from r₁/1000 on (`LensPerturbation::glint_r1`) and accepts a third
/// of its proposals or more there. Negative control: from Veach's r₁ = 0.1 px, every offset
/// leaves the glint, and nothing is accepted (the chains of issue 15's runs of 9 472 steps).
#[test]
fn the_lens_perturbation_moves_a_path_within_a_glint_far_smaller_than_a_pixel() {
    use render::integrators::mlt::lens::LensPerturbation;
    let scene = scene_from_str(GLINT);
    let settings = MltSettings {
        seed: 11,
        ..MltSettings::new(2, scene.settings.resolution)
    };
    let veach = MltSettings {
        lens: LensPerturbation {
            glint_r1: settings.lens.r1,
            ..settings.lens
        },
        ..settings.clone()
    };
    let glints = Bench::centre_pixel(&scene, 3, settings);
    let veach = Bench::centre_pixel(&scene, 3, veach);
    let acceptance = |bench: &Bench| -> (usize, f64) {
        (0..300_000)
            .into_par_iter()
            .map(|i| {
                let mut rng = Rng::new(7, i as u64);
                let mut rays = LocalRayCount::default();
                let mut found = (0, 0.0);
                for (_, x) in bench.candidates(&scene, i) {
                    assert_eq!(class(&x, 1e9), "LSE@0,0", "a path other than the glint");
                    for _ in 0..8 {
                        let u = render::geometry::Vec2::ZERO;
                        let a = bench
                            .propose(&scene, MutationKind::LensPerturbation, &x, (&mut rng, &mut rays), u)
                            .map_or(0.0, |p| acceptance(&x, &p));
                        found = (found.0 + 1, found.1 + a);
                    }
                }
                found
            })
            .reduce(|| (0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1))
    };
    let (n, sum) = acceptance(&glints);
    eprintln!("glint: {} proposals, acceptance {:.3}", n, sum / n as f64);
    assert!(n >= 600, "only {n} proposals from glints");
    assert!(
        sum / n as f64 > 0.33,
        "acceptance {:.3} within the glint",
        sum / n as f64
    );
    let (n, sum) = acceptance(&veach);
    eprintln!("from r1 = 0.1 px: {} proposals, acceptance {:.4}", n, sum / n as f64);
    let rate = sum / n as f64;
    assert!(rate < 0.001, "the negative control accepted {rate:.4}");
}

/// In media: the gas box of `medium` (homogeneous gas, a clear glass sphere in it) and the same
/// with its gas a grid. The bidirectional mutation (free-flight densities in T), the lens and
/// multi-chain perturbations, which keep a medium vertex's distance (for the multi-chain
/// perturbation: L S S M E, the gas lit through the sphere, and L D D S S M E, 2-pixel
/// classes), the propagation perturbation (a medium vertex moved) and the lens subpath
/// mutation (the camera ray's free flight drawn; also in the fog box, whose camera is inside a
/// chromatic medium, and in the smoke-filled glass sphere) balance their flows, and each
/// exchanges paths between classes with medium vertices. (The caustic perturbation's
/// paths are too rare here for 40 samples per pair.)
#[test]
fn the_mutations_balance_their_flows_in_media() {
    let all = [
        (MutationKind::Bidirectional, (20_000, 2, 8.0, 6), 20),
        (MutationKind::LensSubpath, (20_000, 2, 8.0, 6), 20),
        (MutationKind::LensPerturbation, (10_000, 2, 4.0, 6), 40),
        (MutationKind::MultiChainPerturbation, (80_000, 8, 2.0, 6), 2),
        (MutationKind::PropagationPerturbation, (10_000, 2, 4.0, 6), 40),
    ];
    // The lens subpath mutation's free flights also from a camera inside a chromatic medium,
    // and through glass between smoke and gas (a delta surface between two media).
    let lens_subpath = &all[1..2];
    for (name, scene, kinds) in [
        ("gas box", crate::medium::gas_box_scene(16, false, 1.0), &all[..]),
        ("grid gas box", crate::medium::grid_gas_box_scene(16, 1.0), &all[..]),
        ("fog box", crate::medium::fog_box_scene(16, 1.0), lens_subpath),
        (
            "smoke in glass",
            crate::medium::gas_box_scene(16, true, 1.0),
            lens_subpath,
        ),
    ] {
        for &(kind, sizes, min_pairs) in kinds {
            let pairs = flows(&scene, kind, sizes, real);
            let (worst, chi) = report(&format!("{name}, {}", kind.name()), &pairs);
            let in_media = pairs
                .iter()
                .filter(|p| p.from.contains('M') && p.to.contains('M'))
                .count();
            assert!(
                pairs.len() >= min_pairs && in_media * 2 >= min_pairs,
                "{name}, {}: only {} pairs, {in_media} between classes with medium vertices",
                kind.name(),
                pairs.len()
            );
            assert!(worst < 5.0 && chi < 4.0, "{name}, {}: unbalanced", kind.name());
        }
    }
}

/// The bidirectional mutation's split is weighted by the path it mutates (`SplitChoice`): the
/// weights of x̄ and ȳ differ only where the two paths differ in signature, so only moves
/// between signatures can show a T that does not weight its splits as the proposal draws them
/// (the cell tests above, with their 16-pixel cells, see too few such moves). Here the classes
/// are signatures alone, on scenes where caustics (L S⁺ D E), paths lit by the sky and diffuse
/// paths exchange often: a point light in a glass ball under a dim sky (lamp) and a spot light
/// over glass (spot); pairs count when each way is made of at least 10 samples. Tried by hand:
/// a T with Veach's uniform split instead of the proposal's weights fails here (lamp's omnibus
/// 26), and so does the mutation before two fixes to paths lit from infinity (omnibus 3.5,
/// L D E ⇄ L D S S E at z = −5.2: T counted fresh light points on the sky, which `propose`
/// never makes, and a kept x₀ on the sky, a direction, was kept as a point; it is now kept as
/// its direction, and deletions from l = 0 keep it).
#[test]
fn the_bidirectional_split_balances_its_flows_between_signatures() {
    for name in ["lamp", "spot"] {
        let scene = common::class_scene(name);
        let sizes = (400_000, 4, 1.0e6, 7);
        let pairs = flows_seen_both_ways(&scene, MutationKind::Bidirectional, sizes, real, 10);
        let (worst, chi) = report(&format!("{name}, bidirectional, by signature"), &pairs);
        assert!(pairs.len() >= 6, "{name}: only {} pairs", pairs.len());
        assert!(worst < 5.0 && chi < 4.0, "{name}: unbalanced");
    }
}

/// The lens subpath mutation between signatures under a sky (lamp): with j = 1 it keeps x₀,
/// and the sky's x₀ is a direction in the paths' measure. Kept as a point (before
/// `keep_direction_at_infinity`), it was seen from the new x'₁ in another direction, with a
/// Jacobian T lacked: the flows came out at omnibus 14, L D E ⇄ L D S S E at z = 5.1 (on spot,
/// whose L D E paths are lit by the spot, they balanced, omnibus −0.7).
#[test]
fn the_lens_subpath_mutation_balances_its_flows_between_signatures_under_a_sky() {
    let scene = common::class_scene("lamp");
    let sizes = (200_000, 4, 1.0e6, 7);
    let pairs = flows_seen_both_ways(&scene, MutationKind::LensSubpath, sizes, real, 10);
    let (worst, chi) = report("lamp, lens_subpath, by signature", &pairs);
    assert!(pairs.len() >= 6, "lamp: only {} pairs", pairs.len());
    assert!(worst < 5.0 && chi < 4.0, "lamp, lens subpath: unbalanced");
}

/// Through a thin lens (`cornell_glass_thin_lens`): the lens point is a vertex of its own,
/// which the perturbations and the bidirectional mutation's re-aimed camera keep
/// (`Camera::ray_through_lens_point`) and the lens subpath mutation draws anew. Every mutation
/// balances between cells, as on the pinhole box (`every_mutation_balances_…`), the classes
/// here telling the lens's inner half from its outer half too (a lens perturbation that
/// retraced from the lens's centre instead of the path's lens point failed, omnibus 991).
#[test]
fn the_mutations_balance_their_flows_through_a_thin_lens() {
    let scene = cornell_glass_thin_lens();
    every_mutation_balances_between_cells(&scene, "thin lens, ");
    let pairs = flows_seen_both_ways(&scene, MutationKind::LensSubpath, (30_000, 2, 1.0e6, 5), real, 10);
    let (worst, chi) = report("thin lens, lens_subpath, by signature", &pairs);
    assert!(pairs.len() >= 4, "only {} signature pairs", pairs.len());
    assert!(
        worst < 5.0 && chi < 4.0,
        "thin lens, lens subpath: unbalanced by signature"
    );
}

/// True if the bidirectional proposal `y` regenerated all of `x` but its camera vertex (the
/// deletion l = −1, m = k): it shares no other vertex with x̄. A point or spot light's x₀ is
/// the same point in every path, and a distant light's the same direction, and neither is
/// ever kept alone (`deletion_allowed`); the sky's x₀ kept alone is kept as its direction from
/// x₁ (`keep_direction_at_infinity`).
fn regenerated(scene: &Scene, x: &MltPath, y: &MltPath) -> bool {
    let (xv, yv) = (x.vertices(), y.vertices());
    let dir = |v: &[render::path::Vertex]| (v[0].p - v[1].p).normalize_or_zero();
    let fixed = xv[0].is_fixed_light(scene);
    let keeps_x0 = if fixed {
        false
    } else if xv[0].is_infinite_light(scene) && yv[0].is_infinite_light(scene) {
        dir(xv).cross(dir(yv)).length() < 1e-5
    } else {
        xv[0].p == yv[0].p
    };
    !keeps_x0 && yv[1].p != xv[1].p && yv[yv.len() - 2].p != xv[xv.len() - 2].p
}

/// One signature's ∫ f* estimated two ways: (mean, standard error, samples that saw it).
struct Integral {
    signature: String,
    bdpt: (f64, f64, usize),
    mutation: (f64, f64, usize),
}

/// ∫ f* 1[signature] dμ over the domain, for each signature, two ways: from `n` BDPT samples
/// (Σ w·1[sig]/n over their candidates), and from the bidirectional mutation's whole
/// regenerations ([`regenerated`]), `r` proposals from the first candidate of each sample.
/// That component of the mutation's kernel has density T(x̄→ȳ) over the whole domain for any
/// x̄ (every length and every split can make any path of the domain), so
/// E[1[regenerated] f*(ȳ)/T(x̄→ȳ)] = ∫ f* dμ: this tests T as the density of what the
/// mutation makes, split weights, length choice and light-end rules included, against an
/// estimator that shares none of them. `distort` multiplies T (1 for the real one).
fn regeneration_integrals(
    scene: &Scene,
    (n, r, max_edges): (usize, usize, usize),
    distort: fn(&MltPath, &MltPath) -> f64,
) -> Vec<Integral> {
    let bench = Bench::new(scene, max_edges);
    let sig = |x: &MltPath| class(x, 1.0e6).split('@').next().unwrap_or_default().to_string();
    // Per BDPT sample: its candidates' weights by signature, and (if it has a candidate) the
    // mutation's estimate by signature. Each is an independent term.
    type BySignature = HashMap<String, f64>;
    let per_sample: Vec<(BySignature, Option<BySignature>)> = (0..n)
        .into_par_iter()
        .map(|i| {
            let mut rng = Rng::new(7, i as u64);
            let mut rays = LocalRayCount::default();
            let candidates = bench.candidates(scene, i);
            let mut bdpt = BySignature::new();
            for (w, x) in &candidates {
                *bdpt.entry(sig(x)).or_default() += *w;
            }
            let mutation = candidates.first().map(|(_, x)| {
                let mut mine = BySignature::new();
                for _ in 0..r {
                    let (kind, u) = (MutationKind::Bidirectional, render::geometry::Vec2::ZERO);
                    let Some(p) = bench.propose(scene, kind, x, (&mut rng, &mut rays), u) else {
                        continue;
                    };
                    let t = p.forward * distort(x, &p.y);
                    if t > 0.0 && regenerated(scene, x, &p.y) {
                        *mine.entry(sig(&p.y)).or_default() += p.y.fstar / t / r as f64;
                    }
                }
                mine
            });
            (bdpt, mutation)
        })
        .collect();
    let mut keys: Vec<String> = per_sample
        .iter()
        .flat_map(|(b, m)| b.keys().chain(m.iter().flat_map(|m| m.keys())).cloned())
        .collect();
    keys.sort();
    keys.dedup();
    let stats = |xs: Vec<f64>| {
        let n = xs.len() as f64;
        let mean = xs.iter().sum::<f64>() / n;
        let var = xs.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
        (mean, (var / n).sqrt(), xs.iter().filter(|v| **v != 0.0).count())
    };
    let mut rows: Vec<Integral> = keys
        .into_iter()
        .map(|k| {
            let of = |m: &BySignature| m.get(&k).copied().unwrap_or(0.0);
            Integral {
                bdpt: stats(per_sample.iter().map(|(b, _)| of(b)).collect()),
                mutation: stats(per_sample.iter().filter_map(|(_, m)| m.as_ref().map(of)).collect()),
                signature: k,
            }
        })
        .collect();
    rows.sort_by(|a, b| b.bdpt.0.total_cmp(&a.bdpt.0));
    rows
}

/// The signatures both estimates saw in at least 100 samples, each with z = (mutation − BDPT)
/// / √(se² + se²); prints them and returns the largest |z| and the omnibus statistic
/// ((Σ z² − P)/√(2P), ~N(0, 1) when the two agree), as [`report`] does for flows.
fn compare_integrals(name: &str, rows: &[Integral]) -> (usize, f64, f64) {
    let z: Vec<(&Integral, f64)> = rows
        .iter()
        .filter(|r| r.bdpt.2 >= 100 && r.mutation.2 >= 100)
        .map(|r| (r, (r.mutation.0 - r.bdpt.0) / r.bdpt.1.hypot(r.mutation.1)))
        .collect();
    let p = z.len() as f64;
    let chi = (z.iter().map(|(_, z)| z * z).sum::<f64>() - p) / (2.0 * p).sqrt();
    eprintln!("{name}: {} signatures, omnibus {chi:.2}", z.len());
    for (r, z) in z.iter().take(8) {
        eprintln!(
            "  {:>10}: BDPT {:.4e} ± {:.1e}, regenerations {:.4e} ± {:.1e}, ratio {:.3}, z = {z:.1}",
            r.signature,
            r.bdpt.0,
            r.bdpt.1,
            r.mutation.0,
            r.mutation.1,
            r.mutation.0 / r.bdpt.0
        );
    }
    let worst = z.iter().map(|(_, z)| z.abs()).fold(0.0, f64::max);
    (z.len(), worst, chi)
}

/// The bidirectional mutation's T is the density of what it proposes, for every signature
/// ([`regeneration_integrals`]): on the glass Cornell box (caustics L S S D E, paths seen in
/// the mirror and through the glass) and on lamp (a point light inside a glass ball, and the
/// sky, whose paths only an escaping eye walk finds). Each signature's z is a difference of two
/// independent means over ≥ 10⁵ samples each, so near normal: |z| < 5 for every signature and
/// the omnibus statistic below 4, as for the flow tests. Negative control: a T 1.5 times too
/// large for proposals longer than their x̄ (a wrong P_a) pushes the omnibus above 8.
///
/// This settled an open question of the flow test by signature on the glass box: there the
/// flow out of L S S D E into L D E came out at a third of the flow in (z = 6.8 at 1.6 M
/// samples). The flow out is carried by rare samples: caustic paths at the glass ball's foot,
/// which BDPT finds only by its s = 0 strategy (weight ≈ 8.9 each, the 100 largest holding 60%
/// of L S S D E's f*), and with a different proposal stream and 4 M samples the two flows
/// agree (1.91e-6 ± 0.07e-6 in, 2.05e-6 ± 0.67e-6 out). Drawing x̄ from the mutation's own
/// regenerations instead of BDPT gives 1.62e-6 ± 0.20e-6 and 2.08e-6 ± 0.33e-6. Here L S S D E's
/// integral agrees within 2%.
#[test]
fn the_bidirectional_mutations_regenerations_integrate_f_star_by_signature() {
    for (name, scene, sizes, min) in [
        ("glass box", cornell_glass(), (1_000_000, 8, 5), 10),
        ("lamp", common::class_scene("lamp"), (400_000, 8, 7), 6),
    ] {
        let rows = regeneration_integrals(&scene, sizes, real);
        let (count, worst, chi) = compare_integrals(&format!("{name}, bidirectional regenerations"), &rows);
        assert!(count >= min, "{name}: only {count} signatures");
        assert!(
            worst < 5.0,
            "{name}: a signature's integral is off by {worst:.1} standard errors"
        );
        assert!(chi < 4.0, "{name}: the integrals disagree overall (omnibus {chi:.1})");
    }
    let rows = regeneration_integrals(&cornell_glass(), (200_000, 8, 5), favours_longer_paths);
    let (_, _, chi) = compare_integrals("glass box, T 1.5× for longer proposals", &rows);
    assert!(chi > 8.0, "the wrong T went unnoticed: omnibus {chi:.1}");
}

/// Under a sun (class scene (f): a distant light, glass solids, a dim sky): a distant light's
/// x₀ is its direction, fixed as a point light's position is (`FullPath::place_distant_light`):
/// the bidirectional mutation regenerates it with the light end (never keeps it alone), and
/// the mutations that keep x₀ and move x₁ keep it as that direction. Every mutation balances
/// between cells, the bidirectional and lens subpath mutations between signatures too, and
/// the bidirectional mutation's regenerations integrate f* by signature.
#[test]
fn the_mutations_balance_their_flows_under_a_sun() {
    let scene = common::class_scene("sun");
    for (kind, sizes, min_pairs) in [
        (MutationKind::Bidirectional, (60_000, 2, 16.0, 7), 6),
        (MutationKind::LensSubpath, (30_000, 2, 16.0, 7), 6),
        (MutationKind::LensPerturbation, (30_000, 2, 4.0, 7), 30),
        (MutationKind::MultiChainPerturbation, (60_000, 8, 4.0, 7), 4),
    ] {
        let name = format!("sun, {}", kind.name());
        let pairs = flows(&scene, kind, sizes, real);
        let (worst, chi) = report(&name, &pairs);
        assert!(pairs.len() >= min_pairs, "{name}: only {} pairs", pairs.len());

        assert!(worst < 5.0 && chi < 4.0, "{name}: unbalanced");
    }
    // The caustic perturbation shifts the sun's beam across itself (its x₀ is a direction:
    // there is no direction to turn): on the glass ball under a sun (`sun_scene`), whose
    // caustic covers a few pixels, with cells of one pixel. (Like every flow test, this one sees
    // a T whose ratio is wrong by g(ȳ)/g(x̄) for a smooth g only as a change of target, small
    // over moves of a few pixels: a |cos θ'₁| taken as its square root passed.)
    let ball = common::sun_scene();
    let pairs = flows(&ball, MutationKind::CausticPerturbation, (200_000, 8, 1.0, 7), real);
    let (worst, chi) = report("sun on a ball, caustic_perturbation", &pairs);
    let sunlit = pairs.iter().filter(|p| p.from.starts_with("LS")).count();
    eprintln!("  of which {sunlit} between the sun's caustics L S⁺ D E");
    assert!(
        sunlit >= 6,
        "caustic perturbation: only {sunlit} pairs of the sun's caustics"
    );
    assert!(
        worst < 5.0 && chi < 4.0,
        "sun on a ball, caustic perturbation: unbalanced"
    );
    for kind in [MutationKind::Bidirectional, MutationKind::LensSubpath] {
        let name = format!("sun, {}, by signature", kind.name());
        let pairs = flows_seen_both_ways(&scene, kind, (200_000, 4, 1.0e6, 7), real, 10);
        let (worst, chi) = report(&name, &pairs);
        assert!(pairs.len() >= 4, "{name}: only {} pairs", pairs.len());
        assert!(worst < 5.0 && chi < 4.0, "{name}: unbalanced");
    }
    let rows = regeneration_integrals(&scene, (400_000, 8, 7), real);
    let (count, worst, chi) = compare_integrals("sun, bidirectional regenerations", &rows);
    assert!(count >= 4, "sun: only {count} signatures");
    assert!(
        worst < 5.0 && chi < 4.0,
        "sun: the regenerations' integrals disagree with BDPT's"
    );
}

/// A mirror standing on a diffuse floor, a sphere light in front of it, and a telephoto camera
/// looking at the mirror's foot: in the pixel on the line where they meet, the camera sees in
/// the mirror floor points a fraction of a millimetre from it, lit by the light's image in the
/// same mirror (L S D S E), whose floor-to-mirror edge is a few ray offsets long.
const MIRROR_FOOT: &str = r#"
LookAt 100 -1 0.3  100 0 0  0 0 1
Camera "perspective" "float fov" [ 8 ]
Film "image" "integer xresolution" [ 33 ] "integer yresolution" [ 33 ]
WorldBegin
Translate 100 0 0
AttributeBegin
  AreaLightSource "diffuse" "rgb L" [ 50 50 50 ]
  Translate 0 -0.8 1.2
  Shape "sphere" "float radius" [ 0.15 ]
AttributeEnd
AttributeBegin
  Material "matte" "rgb Kd" [ 0.5 0.5 0.5 ]
  Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ] "point P" [ -4 -4 0 4 -4 0 4 4 0 -4 4 0 ]
AttributeEnd
AttributeBegin
  Material "mirror" "rgb Kr" [ 0.9 0.9 0.9 ]
  Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ] "point P" [ -2 0 0 2 0 0 2 0 2 -2 0 2 ]
AttributeEnd
WorldEnd
"#;

/// The multi-chain perturbation's acceptance on [`MIRROR_FOOT`]'s L S D S E paths in the pixel
/// at the mirror's foot, 8 proposals from each bootstrap path (`samples` BDPT samples), with
/// `settings`: (proposals, acceptance sum) for floor-to-mirror edges under 1.5e-3 m and over
/// 5e-3 m.
fn mirror_foot_acceptance(settings: MltSettings, samples: usize) -> [(usize, f64); 2] {
    let scene = scene_from_str(MIRROR_FOOT);
    let bench = Bench::centre_pixel(&scene, 4, settings);
    (0..samples)
        .into_par_iter()
        .map(|i| {
            let mut rng = Rng::new(7, i as u64);
            let mut rays = LocalRayCount::default();
            let mut found = [(0usize, 0.0f64); 2];
            for (_, x) in bench.candidates(&scene, i) {
                if x.signature.to_string() != "LSDSE" {
                    continue;
                }
                let v = x.vertices();
                let bin = match (v[2].p - v[1].p).length() {
                    e if e < 1.5e-3 => 0,
                    e if e > 5e-3 => 1,
                    _ => continue,
                };
                for _ in 0..8 {
                    let u = render::geometry::Vec2::ZERO;
                    let kind = MutationKind::MultiChainPerturbation;
                    let a = bench
                        .propose(&scene, kind, &x, (&mut rng, &mut rays), u)
                        .map_or(0.0, |p| acceptance(&x, &p));
                    found[bin] = (found[bin].0 + 1, found[bin].1 + a);
                }
            }
            found
        })
        .reduce(
            || [(0, 0.0); 2],
            |a, b| [(a[0].0 + b[0].0, a[0].1 + b[0].1), (a[1].0 + b[1].0, a[1].1 + b[1].1)],
        )
}

/// The acceptance rate of (proposals, acceptance sum).
fn rate((n, sum): (usize, f64)) -> f64 {
    sum / n.max(1) as f64
}

/// The multi-chain perturbation moves a path whose floor-to-mirror edge is a few ray offsets
/// long (a floor point at a mirror's foot, lit by the light's image in it: L S D S E) as well
/// as the same class elsewhere. The scene stands 100 m from the origin, where a ray leaves a
/// surface 4e-4 m off it (`geometry::ray_offset`), so such edges are common in one pixel. The
/// perturbation turns the direction the path's ray left along, from that offset origin
/// (`Vertex::ray_direction_to`). Negative control, run by hand: turning the direction between
/// the vertex positions instead (0.3 rad or more away on an edge under 1.5e-3 m, against the
/// light's 0.09 rad radius) accepted 0.016 there (0.61 on edges over 5e-3 m); selective MLT's
/// chains of 9 883 rejections on the mirrored class scene sat on such edges (1e-4 m, at 1.6 m
/// from the origin). Acceptance, 8 proposals from each bootstrap path: asserted above 0.3 on
/// both kinds of edge, and at the foot above half of that away from it.
#[test]
fn the_multi_chain_perturbation_moves_paths_at_a_mirrors_foot() {
    let settings = MltSettings {
        seed: 11,
        ..MltSettings::new(3, (33, 33))
    };
    let [near, far] = mirror_foot_acceptance(settings, 1_200_000);
    eprintln!(
        "edges < 1.5e-3 m: {} proposals, acceptance {:.3}; > 5e-3 m: {} proposals, acceptance {:.3}",
        near.0,
        rate(near),
        far.0,
        rate(far)
    );
    assert!(near.0 >= 400 && far.0 >= 400, "too few paths: {} and {}", near.0, far.0);
    assert!(rate(far) > 0.3, "acceptance {:.3} away from the foot", rate(far));
    assert!(rate(near) > 0.3, "acceptance {:.3} at the foot", rate(near));
    let (near, far) = (rate(near), rate(far));
    assert!(near > far / 2.0, "at the foot {near:.3}, away {far:.3}");
}

/// The multi-chain perturbation counts its smallest turns in T: with every turn between 1e-5
/// and 2e-4 rad (`MltSettings::caustic`'s θ₁ and θ₂, which it takes), it moves [`MIRROR_FOOT`]'s
/// L S D S E paths (acceptance 0.31, asserted above 0.15, on edges over 5e-3 m). Negative control (the
/// old rule, run by hand): T's angle taken as acos of the directions' f32 dot product, which
/// rounds to 1 below 2.4e-4 rad, made T(x̄→ȳ) zero and rejected every such proposal
/// (acceptance 0), whatever the light's size.
#[test]
fn the_multi_chain_perturbation_counts_turns_below_a_milliradian() {
    let mut settings = MltSettings {
        seed: 11,
        ..MltSettings::new(3, (33, 33))
    };
    settings.caustic.theta1 = 1e-5;
    settings.caustic.theta2 = 2e-4;
    let [_, far] = mirror_foot_acceptance(settings, 300_000);
    eprintln!(
        "turns of 1e-5 to 2e-4 rad: {} proposals, acceptance {:.3}",
        far.0,
        rate(far)
    );
    assert!(far.0 >= 400, "too few paths: {}", far.0);
    assert!(rate(far) > 0.15, "acceptance {:.3}", rate(far));
}
