//! Sampler determinism, sharding, ranges, parameter handling and known low-discrepancy values.

use glam::IVec2;
use pbrt::{Loc, Param, ParamSet, ParamType, ParamValue};
use render::sampler::lowdiscrepancy::{
    inverse_radical_inverse, primes, radical_inverse, scrambled_radical_inverse, SobolMatrices, NUM_SOBOL_DIMENSIONS,
};
use render::sampler::rng::{permute, Pcg32};
use render::sampler::{Sampler, SamplerConfig, SamplerKind};
use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

const RES: IVec2 = IVec2::new(37, 23);

fn configs() -> Vec<SamplerConfig> {
    vec![
        SamplerConfig::random(16),
        SamplerConfig::stratified(4, 4, true),
        SamplerConfig::stratified(3, 5, false),
        SamplerConfig::halton(16),
        SamplerConfig::sobol(16),
        SamplerConfig::zero_two(16),
    ]
}

fn make(c: &SamplerConfig, seed: u64) -> Sampler {
    Sampler::new(c, IVec2::ZERO, RES, seed)
}

/// A mixed sequence of requests, the way an integrator makes them.
fn draw(s: &mut Sampler, pixel: IVec2, index: u64, n_extra: usize) -> Vec<f32> {
    s.start_pixel_sample(pixel, index);
    let cs = s.get_camera_sample();
    let mut v = vec![cs.p_film.x, cs.p_film.y, cs.time, cs.p_lens.x, cs.p_lens.y];
    for k in 0..n_extra {
        if k % 3 == 0 {
            v.push(s.get_1d());
        } else {
            let u = s.get_2d();
            v.push(u.x);
            v.push(u.y);
        }
    }
    let p = s.get_pixel_2d();
    v.push(p.x);
    v.push(p.y);
    v
}

#[test]
fn same_inputs_give_same_values() {
    for c in configs() {
        let mut a = make(&c, 11);
        let mut b = make(&c, 11);
        for (i, p) in [
            (0u64, IVec2::new(3, 4)),
            (5, IVec2::new(36, 22)),
            (40, IVec2::new(0, 0)),
        ] {
            assert_eq!(draw(&mut a, p, i, 800), draw(&mut b, p, i, 800), "{:?}", c.kind);
        }
        a.start_pixel_sample((2, 3), 9);
        assert_eq!((a.current_pixel(), a.current_sample_index()), (IVec2::new(2, 3), 9));
        // A different seed changes the values.
        let mut d = make(&c, 12);
        assert_ne!(
            draw(&mut a, IVec2::new(3, 4), 1, 10),
            draw(&mut d, IVec2::new(3, 4), 1, 10),
            "{:?}",
            c.kind
        );
    }
}

#[test]
fn shards_by_sample_index_match_a_single_run() {
    for c in configs() {
        let n = 40u64; // more than spp: exercises the passes beyond samples_per_pixel
        let k = 13u64;
        let pixels: Vec<IVec2> = (0..RES.y)
            .step_by(5)
            .flat_map(|y| (0..RES.x).step_by(7).map(move |x| IVec2::new(x, y)))
            .collect();
        let mut whole = HashMap::new();
        let mut s = make(&c, 3);
        for &p in &pixels {
            for i in 0..n {
                whole.insert((p, i), draw(&mut s, p, i, 12));
            }
        }
        // Shard 2 first, sample-major and with pixels reversed; shard 1 from a fresh clone.
        let mut shards = HashMap::new();
        let mut s2 = make(&c, 3);
        for i in k..n {
            for &p in pixels.iter().rev() {
                shards.insert((p, i), draw(&mut s2, p, i, 12));
            }
        }
        let mut s1 = s2.clone();
        for &p in &pixels {
            for i in (0..k).rev() {
                shards.insert((p, i), draw(&mut s1, p, i, 12));
            }
        }
        assert_eq!(whole, shards, "{:?}", c.kind);
    }
}

#[test]
fn threads_with_cloned_samplers_match_one_thread() {
    for c in configs() {
        let base = make(&c, 21);
        let pixels: Vec<IVec2> = (0..RES.y)
            .flat_map(|y| (0..RES.x).map(move |x| IVec2::new(x, y)))
            .collect();
        let run = |s: &mut Sampler, ps: &[IVec2]| -> Vec<(IVec2, u64, Vec<f32>)> {
            let mut out = Vec::new();
            for &p in ps {
                for i in 0..6 {
                    out.push((p, i, draw(s, p, i, 6)));
                }
            }
            out
        };
        let mut single = run(&mut base.clone(), &pixels);
        let mut multi: Vec<_> = std::thread::scope(|scope| {
            let handles: Vec<_> = pixels
                .chunks(97)
                .map(|chunk| {
                    let mut s = base.clone();
                    scope.spawn(move || run(&mut s, chunk))
                })
                .collect();
            handles.into_iter().flat_map(|h| h.join().unwrap()).collect()
        });
        let key = |e: &(IVec2, u64, Vec<f32>)| (e.0.y, e.0.x, e.1);
        single.sort_by_key(key);
        multi.sort_by_key(key);
        assert_eq!(single, multi, "{:?}", c.kind);
    }
}

#[test]
fn values_do_not_depend_on_earlier_pixels() {
    for c in configs() {
        let target = IVec2::new(17, 9);
        let mut fresh = make(&c, 5);
        let expect: Vec<Vec<f32>> = (0..20).map(|i| draw(&mut fresh, target, i, 8)).collect();
        let mut used = make(&c, 5);
        for y in 0..RES.y {
            for x in 0..RES.x {
                draw(&mut used, IVec2::new(x, y), ((x * 7 + y) % 23) as u64, 3);
            }
        }
        for (i, e) in expect.iter().enumerate().rev() {
            assert_eq!(&draw(&mut used, target, i as u64, 8), e, "{:?}", c.kind);
            draw(&mut used, IVec2::new(1, 1), 2, 40);
        }
    }
}

#[test]
fn all_values_are_in_unit_interval() {
    for c in configs() {
        let mut s = make(&c, 9);
        for i in 0..24u64 {
            for p in [IVec2::new(0, 0), IVec2::new(36, 22), IVec2::new(20, 11)] {
                s.start_pixel_sample(p, i);
                let q = s.get_pixel_2d();
                assert!((0.0..1.0).contains(&q.x) && (0.0..1.0).contains(&q.y));
                // Enough requests to pass every sampler's structured dimensions (Sobol' 1024,
                // Halton 1000 primes, stratified/02 `dimensions`) into the uniform fallback.
                for _ in 0..560 {
                    let a = s.get_1d();
                    let u = s.get_2d();
                    for v in [a, u.x, u.y] {
                        assert!((0.0..1.0).contains(&v), "{:?}: {v}", c.kind);
                    }
                }
            }
        }
    }
}

#[test]
fn film_positions_stay_inside_their_pixel_at_large_coordinates() {
    for c in configs() {
        let mut s = Sampler::new(&c, IVec2::ZERO, IVec2::new(1 << 21, 1 << 21), 4);
        for p in [IVec2::new((1 << 20) - 1, 3), IVec2::new(-(1 << 20), (1 << 21) - 1)] {
            for i in 0..256 {
                s.start_pixel_sample(p, i);
                let f = s.get_camera_sample().p_film;
                assert_eq!(f.floor(), p.as_vec2(), "{:?} {p} {i}", c.kind);
            }
        }
    }
}

#[test]
fn samples_per_pixel_follow_pbrt_rounding() {
    let b = (IVec2::ZERO, RES);
    let spp = |c: SamplerConfig| Sampler::new(&c, b.0, b.1, 0).samples_per_pixel();
    assert_eq!(spp(SamplerConfig::random(5)), 5);
    assert_eq!(spp(SamplerConfig::stratified(3, 5, true)), 15);
    assert_eq!(spp(SamplerConfig::halton(5)), 5);
    assert_eq!(spp(SamplerConfig::sobol(5)), 8);
    assert_eq!(spp(SamplerConfig::zero_two(9)), 16);
    assert_eq!(spp(SamplerConfig::zero_two(16)), 16);
}

fn param(name: &str, value: ParamValue) -> Param {
    let ty = match value {
        ParamValue::Int(_) => ParamType::Integer,
        ParamValue::Bool(_) => ParamType::Bool,
        ParamValue::Float(_) => ParamType::Float,
        ParamValue::Str(_) => ParamType::String,
    };
    Param {
        name: name.to_string(),
        ty,
        value,
        loc: Loc::new(Arc::new(PathBuf::from("test.pbrt")), 1, 1),
        used: AtomicBool::new(false),
    }
}

fn params(list: Vec<Param>) -> ParamSet {
    let mut ps = ParamSet::new();
    for p in list {
        ps.add(p);
    }
    ps
}

#[test]
fn from_desc_reads_pbrt_parameters() {
    let (lo, hi) = (IVec2::ZERO, RES);
    let ps = params(vec![
        param("xsamples", ParamValue::Int(vec![3])),
        param("ysamples", ParamValue::Int(vec![5])),
        param("jitter", ParamValue::Bool(vec![false])),
    ]);
    let (s, w) = Sampler::from_desc("stratified", &ps, lo, hi, 1).unwrap();
    assert_eq!(s.kind(), SamplerKind::Stratified);
    assert_eq!(s.samples_per_pixel(), 15);
    assert!(w.is_empty());
    assert!(ps.unused().is_empty());

    let ps = params(vec![param("pixelsamples", ParamValue::Int(vec![12]))]);
    let (s, w) = Sampler::from_desc("sobol", &ps, lo, hi, 1).unwrap();
    assert_eq!(s.samples_per_pixel(), 16);
    assert_eq!(w.len(), 1, "{w:?}");
    let (s, w) = Sampler::from_desc("lowdiscrepancy", &ps, lo, hi, 1).unwrap();
    assert_eq!(s.kind(), SamplerKind::ZeroTwoSequence);
    assert_eq!((s.samples_per_pixel(), w.len()), (16, 1));
    let (s, w) = Sampler::from_desc("halton", &ps, lo, hi, 1).unwrap();
    assert_eq!((s.samples_per_pixel(), w.len()), (12, 0));
    let (s, _) = Sampler::from_desc("random", &ParamSet::new(), lo, hi, 1).unwrap();
    assert_eq!(s.samples_per_pixel(), 4);
    let (s, _) = Sampler::from_desc("02sequence", &ParamSet::new(), lo, hi, 1).unwrap();
    assert_eq!(s.samples_per_pixel(), 16);
    let (_, w) = Sampler::from_desc("maxmindist", &ParamSet::new(), lo, hi, 1).unwrap();
    assert_eq!(w.len(), 1);
    assert!(Sampler::from_desc("nosuchsampler", &ParamSet::new(), lo, hi, 1).is_err());
    let bad = params(vec![param("pixelsamples", ParamValue::Float(vec![4.0]))]);
    assert!(Sampler::from_desc("random", &bad, lo, hi, 1).is_err());

    // samplepixelcenter puts every film sample at the pixel centre.
    let ps = params(vec![param("samplepixelcenter", ParamValue::Bool(vec![true]))]);
    let (mut s, _) = Sampler::from_desc("halton", &ps, lo, hi, 1).unwrap();
    for i in 0..16 {
        s.start_pixel_sample((4, 7), i);
        let cs = s.get_camera_sample();
        assert_eq!(cs.p_film, glam::Vec2::new(4.5, 7.5));
        assert!(cs.time != 0.5 || cs.p_lens.x != 0.5);
    }

    // A directive seed changes the random sampler's values deterministically.
    let seeded = params(vec![param("seed", ParamValue::Int(vec![42]))]);
    let (mut a, _) = Sampler::from_desc("random", &seeded, lo, hi, 1).unwrap();
    let (mut b, _) = Sampler::from_desc("random", &seeded, lo, hi, 1).unwrap();
    let (mut c, _) = Sampler::from_desc("random", &ParamSet::new(), lo, hi, 1).unwrap();
    a.start_pixel_sample((1, 1), 0);
    b.start_pixel_sample((1, 1), 0);
    c.start_pixel_sample((1, 1), 0);
    let (x, y, z) = (a.get_1d(), b.get_1d(), c.get_1d());
    assert_eq!(x, y);
    assert_ne!(x, z);
}

#[test]
fn from_directive_attaches_the_location() {
    let loc = Loc::new(Arc::new(PathBuf::from("scene.pbrt")), 12, 3);
    let d = pbrt::scene::Directive {
        name: "02sequence".to_string(),
        params: params(vec![param("pixelsamples", ParamValue::Int(vec![6]))]),
        loc: loc.clone(),
    };
    let (s, w) = Sampler::from_directive(&d, IVec2::ZERO, RES, 0).unwrap();
    assert_eq!(s.samples_per_pixel(), 8);
    assert_eq!(w.len(), 1);
    assert_eq!(w[0].loc, loc);
    let bad = pbrt::scene::Directive {
        name: "bogus".to_string(),
        ..d
    };
    let e = Sampler::from_directive(&bad, IVec2::ZERO, RES, 0).unwrap_err();
    assert_eq!(e.loc, Some(loc));
}

#[test]
fn samplers_are_send_sync_and_cheap_to_clone() {
    fn check<T: Send + Sync + Clone>() {}
    check::<Sampler>();
    // Cloning shares the large tables (Halton's digit permutations) instead of copying them.
    assert!(
        std::mem::size_of::<Sampler>() <= 128,
        "{}",
        std::mem::size_of::<Sampler>()
    );
}

#[test]
fn radical_inverse_known_values() {
    let base2 = [0.0, 0.5, 0.25, 0.75, 0.125, 0.625, 0.375, 0.875, 0.0625];
    for (a, &e) in base2.iter().enumerate() {
        assert_eq!(radical_inverse(0, a as u64), e);
    }
    let base3 = [0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0 / 9.0, 4.0 / 9.0, 7.0 / 9.0, 2.0 / 9.0];
    for (a, &e) in base3.iter().enumerate() {
        assert!((radical_inverse(1, a as u64) - e as f32).abs() < 1e-7, "{a}");
    }
    // Base 5 (index 2) and a run-time base (index 40, prime 179).
    assert!((radical_inverse(2, 7) - (2.0 / 5.0 + 1.0 / 25.0)).abs() < 1e-7);
    let p = primes()[40] as u64;
    assert_eq!(p, 179);
    assert!((radical_inverse(40, p + 3) - (3.0 / 179.0 + 1.0 / (179.0 * 179.0)) as f32).abs() < 1e-7);
    assert_eq!(primes()[999], 7919);
    // The inverse radical inverse undoes the first n digits.
    for base_index in [0usize, 1, 2, 5] {
        let b = primes()[base_index] as u64;
        let n = 4u32;
        let bn = b.pow(n);
        for a in 0..bn {
            let ri = radical_inverse(base_index, a) as f64;
            let leading = (ri * bn as f64).round() as u64; // exact for a < b^n
            assert_eq!(inverse_radical_inverse(b, leading, n), a, "base {b}, a {a}");
        }
    }
    // With the identity permutation the scrambled radical inverse is the plain one.
    for base_index in [0usize, 1, 3, 35, 200] {
        let b = primes()[base_index] as u16;
        let perm: Vec<u16> = (0..b).collect();
        for a in [0u64, 1, 2, 17, 1000, 123_456] {
            let d = scrambled_radical_inverse(base_index, &perm, a) - radical_inverse(base_index, a);
            assert!(d.abs() < 1e-6, "{base_index} {a}");
        }
    }
}

#[test]
fn sobol_matrices_match_known_values() {
    let m = SobolMatrices::get();
    // First points of the 2D Sobol' sequence (natural, non-Gray-code order).
    let pts = [
        (0.0, 0.0),
        (0.5, 0.5),
        (0.25, 0.75),
        (0.75, 0.25),
        (0.125, 0.625),
        (0.625, 0.125),
        (0.375, 0.375),
        (0.875, 0.875),
    ];
    for (i, &(x, y)) in pts.iter().enumerate() {
        let px = m.sample_u32(i as u64, 0) as f64 / 4294967296.0;
        let py = m.sample_u32(i as u64, 1) as f64 / 4294967296.0;
        assert_eq!((px, py), (x, y), "point {i}");
    }
    // Dimension 1 is the Pascal matrix mod 2; columns beyond 32 keep its top bits.
    let c1 = m.columns(1);
    assert_eq!(
        &c1[..8],
        &[
            0x8000_0000,
            0xc000_0000,
            0xa000_0000,
            0xf000_0000,
            0x8800_0000,
            0xcc00_0000,
            0xaa00_0000,
            0xff00_0000
        ]
    );
    assert_eq!(c1[31], 0xffff_ffff);
    assert_eq!(c1[32], 0x8000_0000);
    // Dimensions 2 and 3 (Joe & Kuo lines d = 3 and d = 4), as tabulated elsewhere
    // (e.g. pbrt-v3's SobolMatrices32, generated from the same data).
    assert_eq!(
        &m.columns(2)[..12],
        &[
            0x8000_0000,
            0xc000_0000,
            0x6000_0000,
            0x9000_0000,
            0xe800_0000,
            0x5c00_0000,
            0x8e00_0000,
            0xc500_0000,
            0x6880_0000,
            0x9cc0_0000,
            0xee60_0000,
            0x5590_0000
        ]
    );
    assert_eq!(
        &m.columns(3)[..12],
        &[
            0x8000_0000,
            0xc000_0000,
            0x2000_0000,
            0x5000_0000,
            0xf800_0000,
            0x7400_0000,
            0xa200_0000,
            0x9300_0000,
            0xd880_0000,
            0x2540_0000,
            0x59e0_0000,
            0xe6d0_0000
        ]
    );
    // Every dimension is a (0,1)-sequence: the first 2^k points hit each 2^-k interval once.
    let k = 10;
    for d in 0..NUM_SOBOL_DIMENSIONS {
        let mut seen = vec![false; 1 << k];
        for i in 0..1u64 << k {
            let cell = (m.sample_u32(i, d) >> (32 - k)) as usize;
            assert!(!seen[cell], "dimension {d}");
            seen[cell] = true;
        }
    }
}

#[test]
fn pcg_and_permutation_basics() {
    let mut a = Pcg32::new(42, 54);
    let mut b = Pcg32::new(42, 54);
    let mut c = Pcg32::new(42, 55);
    let va: Vec<u32> = (0..8).map(|_| a.next_u32()).collect();
    let vb: Vec<u32> = (0..8).map(|_| b.next_u32()).collect();
    let vc: Vec<u32> = (0..8).map(|_| c.next_u32()).collect();
    assert_eq!(va, vb);
    assert_ne!(va, vc);
    for n in [1u32, 2, 3, 7, 16, 100, 1000, 4097] {
        for key in [0u64, 1, 0xdead_beef_1234_5678] {
            let mut seen = vec![false; n as usize];
            for i in 0..n {
                let j = permute(i, n, key) as usize;
                assert!(!seen[j]);
                seen[j] = true;
            }
        }
    }
    // Different keys give different permutations.
    let p1: Vec<u32> = (0..64).map(|i| permute(i, 64, 1)).collect();
    let p2: Vec<u32> = (0..64).map(|i| permute(i, 64, 2)).collect();
    assert_ne!(p1, p2);
}

/// `cargo test --release -p render --test main sampler_determinism:: -- --ignored --nocapture`
#[test]
#[ignore]
fn bench_ns_per_sample() {
    for c in configs() {
        let mut s = Sampler::new(&c, IVec2::ZERO, IVec2::new(1920, 1080), 1);
        let n_pixels = 20_000;
        let spp = 16u64;
        let mut acc = 0.0f32;
        let mut best = f64::INFINITY;
        for _ in 0..3 {
            let t = std::time::Instant::now();
            for p in 0..n_pixels {
                let pixel = IVec2::new(p % 1920, p / 1920);
                for i in 0..spp {
                    s.start_pixel_sample(pixel, i);
                    let cs = s.get_camera_sample();
                    acc += cs.p_film.x + cs.time + cs.p_lens.y;
                    for _ in 0..8 {
                        acc += s.get_2d().x + s.get_1d();
                    }
                }
            }
            best = best.min(t.elapsed().as_nanos() as f64);
        }
        let samples = n_pixels as f64 * spp as f64;
        let ns = best / samples;
        println!(
            "{:?}: {ns:.1} ns per pixel sample (camera sample + 8 × (2D + 1D) = 29 dims) [{acc}]",
            c.kind
        );
    }
}
