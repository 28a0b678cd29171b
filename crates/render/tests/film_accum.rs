//! Film accumulation: pixel bounds, tiles, camera samples, splats, invalid values, merging.

use glam::{IVec2, Vec2};
use render::film::{Film, Filter, PixelBounds};
use render::Rgb;

/// A small deterministic generator (xorshift64*), uniform in [0, 1).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f32 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let v = self.0.wrapping_mul(0x2545_f491_4f6c_dd1d);
        ((v >> 40) as f32) / (1u64 << 24) as f32
    }
}

const FULL: [f32; 4] = [0.0, 1.0, 0.0, 1.0];

fn all_filters() -> Vec<Filter> {
    vec![
        Filter::box_filter(Vec2::splat(0.5)),
        Filter::triangle(Vec2::splat(2.0)),
        Filter::gaussian(Vec2::splat(2.0), 2.0),
        Filter::mitchell(Vec2::splat(2.0), 1.0 / 3.0, 1.0 / 3.0),
        Filter::lanczos_sinc(Vec2::splat(4.0), 3.0),
        Filter::triangle(Vec2::new(1.0, 2.5)),
    ]
}

#[test]
fn crop_window_pixel_bounds_match_pbrt_v3() {
    let pb = |res, crop| Film::new(res, crop, Filter::default(), 1.0).pixel_bounds();
    assert_eq!(pb((10, 10), FULL), PixelBounds::new(0, 0, 10, 10));
    assert_eq!(pb((100, 50), [0.25, 0.75, 0.1, 0.5]), PixelBounds::new(25, 5, 75, 25));
    // ceil(7·0.3) = 3, ceil(7·0.6) = 5, ceil(3·0.5) = 2, ceil(3·1) = 3.
    assert_eq!(pb((7, 3), [0.3, 0.6, 0.5, 1.0]), PixelBounds::new(3, 2, 5, 3));
    // pbrt-v3's CreateFilm orders each pair and clamps to [0, 1].
    assert_eq!(pb((7, 3), [0.6, 0.3, 1.5, 0.5]), PixelBounds::new(3, 2, 5, 3));
    // An empty window.
    assert!(pb((10, 10), [0.5, 0.5, 0.0, 1.0]).is_empty());
    let f = Film::new((100, 50), [0.25, 0.75, 0.1, 0.5], Filter::default(), 1.0);
    assert_eq!(f.image(1.0).width, 50);
    assert_eq!(f.image(1.0).height, 20);
}

#[test]
fn sample_and_tile_bounds_match_pbrt_v3() {
    let b = Film::new((8, 6), FULL, Filter::default(), 1.0);
    assert_eq!(b.sample_bounds(), PixelBounds::new(0, 0, 8, 6));
    let t = Film::new((8, 6), FULL, Filter::triangle(Vec2::splat(2.0)), 1.0);
    assert_eq!(t.sample_bounds(), PixelBounds::new(-2, -2, 10, 8));
    // Samples in pixels [0,4)²: ceil(0 − 0.5 − 2) = −2 → clipped to 0; floor(4 − 0.5 + 2) + 1 = 6.
    assert_eq!(
        t.tile(PixelBounds::new(0, 0, 4, 4)).pixel_bounds(),
        PixelBounds::new(0, 0, 6, 6)
    );
    assert_eq!(
        t.tile(PixelBounds::new(4, 2, 8, 6)).pixel_bounds(),
        PixelBounds::new(2, 0, 8, 6)
    );
    assert_eq!(
        b.tile(PixelBounds::new(4, 2, 8, 6)).pixel_bounds(),
        PixelBounds::new(3, 1, 8, 6)
    );
    // A sample exactly on pixel boundary x = 4 reaches pixels 3 and 4 (pbrt-v3's footprint
    // [ceil(3.5 − 0.5), floor(3.5 + 0.5) + 1) = [3, 5)).
    let mut tile = b.tile(PixelBounds::new(4, 2, 8, 6));
    tile.add_sample(Vec2::new(4.0, 3.5), Rgb::WHITE, 1.0);
    b.merge_tile(tile);
    let acc = b.accumulators();
    assert_eq!(acc[3 * 8 + 3].weight_sum, 1.0);
    assert_eq!(acc[3 * 8 + 4].weight_sum, 1.0);
    assert_eq!(acc.iter().map(|a| a.weight_sum).sum::<f64>(), 2.0);
}

#[test]
fn single_samples_by_hand() {
    // Box 0.5: a sample reaches only the pixel containing it.
    let film = Film::new((4, 4), FULL, Filter::default(), 1.0);
    let mut tile = film.tile(film.sample_bounds());
    tile.add_sample(Vec2::new(2.25, 3.75), Rgb::new(1.0, 2.0, 3.0), 0.5);
    film.merge_tile(tile);
    let acc = film.accumulators();
    for (i, a) in acc.iter().enumerate() {
        if i == 3 * 4 + 2 {
            assert_eq!(a.rgb_sum, [0.5, 1.0, 1.5]);
            // The sample weight does not enter the weight sum (pbrt-v3).
            assert_eq!(a.weight_sum, 1.0);
        } else {
            assert_eq!(a.weight_sum, 0.0);
        }
    }
    // Σ w·s·L / Σ w: the sample weight scales the estimate.
    assert_eq!(film.image(1.0).get(2, 3), Rgb::new(0.5, 1.0, 1.5));

    // Triangle of radius 1 at a pixel centre: pixels one away are reached, and pbrt-v3's table
    // gives them the weight of its last cell, 1/32, not the filter's 0.
    let film = Film::new((5, 5), FULL, Filter::triangle(Vec2::ONE), 1.0);
    let mut tile = film.tile(film.sample_bounds());
    tile.add_sample(Vec2::new(2.5, 2.5), Rgb::WHITE, 1.0);
    film.merge_tile(tile);
    let acc = film.accumulators();
    let w = |x: usize, y: usize| acc[y * 5 + x].weight_sum;
    let (near, far) = (1.0 - 1.0 / 32.0, 1.0 / 32.0);
    assert_eq!(w(2, 2), (near * near) as f32 as f64);
    assert_eq!(w(1, 2), (far * near) as f32 as f64);
    assert_eq!(w(3, 3), (far * far) as f32 as f64);
    assert_eq!(w(0, 2), 0.0);
    assert_eq!(w(4, 2), 0.0);
}

#[test]
fn constant_radiance_is_reconstructed_exactly_with_every_filter() {
    let l = Rgb::new(0.25, 1.5, 3.0);
    for filter in all_filters() {
        let film = Film::new((12, 9), FULL, filter, 1.0);
        let sb = film.sample_bounds();
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        // Tiles of 4×4 sample pixels, 48 random samples per pixel.
        for ty in (sb.min.y..sb.max.y).step_by(4) {
            for tx in (sb.min.x..sb.max.x).step_by(4) {
                let tb = PixelBounds::new(tx, ty, (tx + 4).min(sb.max.x), (ty + 4).min(sb.max.y));
                let mut tile = film.tile(tb);
                for y in tb.min.y..tb.max.y {
                    for x in tb.min.x..tb.max.x {
                        for _ in 0..48 {
                            let p = Vec2::new(x as f32 + rng.next(), y as f32 + rng.next());
                            tile.add_sample(p, l, 1.0);
                        }
                    }
                }
                film.merge_tile(tile);
            }
        }
        let img = film.image(1.0);
        for p in &img.pixels {
            for c in 0..3 {
                assert!((p[c] - l[c]).abs() <= 1e-4 * l[c], "{}: {p:?} vs {l:?}", filter.name());
            }
        }
        assert_eq!(film.nan_or_inf_samples(), 0);
    }
}

#[test]
fn filtered_splats_conserve_energy() {
    for filter in all_filters() {
        let film = Film::new((32, 24), FULL, filter, 1.0);
        let mut rng = Rng(12345);
        let mut total = [0.0f64; 3];
        for _ in 0..500 {
            // Keep the footprint inside the film (radius ≤ 4).
            let p = Vec2::new(5.0 + 22.0 * rng.next(), 5.0 + 14.0 * rng.next());
            let v = Rgb::new(rng.next(), 2.0 * rng.next(), 0.5);
            total[0] += v.r as f64;
            total[1] += v.g as f64;
            total[2] += v.b as f64;
            film.add_splat_filtered(p, v);
        }
        let mut sum = [0.0f64; 3];
        for a in film.accumulators() {
            for (s, v) in sum.iter_mut().zip(a.splat) {
                *s += v;
            }
            assert_eq!(a.weight_sum, 0.0);
        }
        for c in 0..3 {
            assert!(
                (sum[c] - total[c]).abs() <= 1e-9 * total[c],
                "{}: {sum:?} vs {total:?}",
                filter.name()
            );
        }
    }
    // The box filter's filtered splat is the unfiltered one.
    let a = Film::new((4, 4), FULL, Filter::default(), 1.0);
    a.add_splat_filtered(Vec2::new(1.3, 2.7), Rgb::new(1.0, 2.0, 4.0));
    let b = Film::new((4, 4), FULL, Filter::default(), 1.0);
    b.add_splat(Vec2::new(1.3, 2.7), Rgb::new(1.0, 2.0, 4.0));
    assert_eq!(a.accumulators(), b.accumulators());
}

#[test]
fn unfiltered_splats_land_in_the_containing_pixel() {
    let film = Film::new((4, 3), FULL, Filter::triangle(Vec2::splat(2.0)), 1.0);
    film.add_splat(Vec2::new(0.0, 0.0), Rgb::splat(1.0));
    film.add_splat(Vec2::new(3.999, 2.5), Rgb::splat(2.0));
    film.add_splat(Vec2::new(3.999, 2.5), Rgb::splat(2.0));
    // Outside: ignored (and not counted as invalid).
    film.add_splat(Vec2::new(-0.5, 1.0), Rgb::splat(8.0));
    film.add_splat(Vec2::new(4.0, 1.0), Rgb::splat(8.0));
    film.add_splat(Vec2::new(1.0, 3.0), Rgb::splat(8.0));
    let img = film.image(0.5);
    assert_eq!(img.get(0, 0), Rgb::splat(0.5));
    assert_eq!(img.get(3, 2), Rgb::splat(2.0));
    let total: f32 = img.pixels.iter().map(|p| p.r).sum();
    assert_eq!(total, 2.5);
    assert_eq!(film.nan_or_inf_samples(), 0);
}

#[test]
fn image_combines_samples_splats_and_scale_like_pbrt_v3() {
    let film = Film::new((2, 1), FULL, Filter::default(), 2.0);
    let mut tile = film.tile(film.sample_bounds());
    tile.add_sample(Vec2::new(0.5, 0.5), Rgb::new(1.0, 2.0, 3.0), 1.0);
    tile.add_sample(Vec2::new(0.5, 0.5), Rgb::new(3.0, 2.0, 1.0), 1.0);
    film.merge_tile(tile);
    film.add_splat(Vec2::new(0.5, 0.5), Rgb::new(4.0, 0.0, 0.0));
    film.add_splat(Vec2::new(1.5, 0.5), Rgb::new(0.0, 4.0, 0.0));
    let img = film.image(0.25);
    // ((2,2,2) + 0.25·(4,0,0)) · 2
    assert_eq!(img.get(0, 0), Rgb::new(6.0, 4.0, 4.0));
    // No camera sample: only the splat.
    assert_eq!(img.get(1, 0), Rgb::new(0.0, 2.0, 0.0));
}

#[test]
fn invalid_samples_are_counted_and_not_accumulated() {
    let film = Film::new((3, 3), FULL, Filter::default(), 1.0);
    let mut tile = film.tile(film.sample_bounds());
    let p = Vec2::new(1.5, 1.5);
    tile.add_sample(p, Rgb::new(1.0, 1.0, 1.0), 1.0);
    tile.add_sample(p, Rgb::new(f32::NAN, 1.0, 1.0), 1.0);
    tile.add_sample(p, Rgb::new(1.0, f32::INFINITY, 1.0), 1.0);
    tile.add_sample(p, Rgb::new(1.0, 1.0, -1.0), 1.0);
    tile.add_sample(p, Rgb::new(1.0, 1.0, 1.0), f32::NAN);
    tile.add_sample(Vec2::new(f32::NAN, 1.0), Rgb::WHITE, 1.0);
    assert_eq!(tile.nan_or_inf_samples(), 5);
    film.merge_tile(tile);
    film.add_splat(p, Rgb::new(f32::NAN, 0.0, 0.0));
    film.add_splat(p, Rgb::splat(f32::INFINITY));
    film.add_splat_filtered(p, Rgb::new(0.0, -2.0, 0.0));
    film.add_splat_filtered(p, Rgb::new(0.0, f32::NEG_INFINITY, 0.0));
    assert_eq!(film.nan_or_inf_samples(), 9);
    let acc = film.accumulators()[4];
    // One valid sample of radiance 1; the 4 invalid radiance values count as black with their
    // filter weight (pbrt-v3's SamplerIntegrator), the NaN position not at all.
    assert_eq!(acc.rgb_sum, [1.0, 1.0, 1.0]);
    assert_eq!(acc.weight_sum, 5.0);
    assert_eq!(acc.splat, [0.0; 3]);
    let img = film.image(1.0);
    assert!(img.pixels.iter().all(|p| p.is_finite()));
    assert_eq!(img.get(1, 1), Rgb::splat(0.2));
}

#[test]
fn concurrent_splats_sum_exactly_as_sequential() {
    let positions = |seed: u64| {
        let mut rng = Rng(seed);
        (0..20_000)
            .map(|i| {
                (
                    Vec2::new(16.0 * rng.next(), 8.0 * rng.next()),
                    Rgb::new((i % 7) as f32, (i % 3) as f32, 1.0),
                )
            })
            .collect::<Vec<_>>()
    };
    let work: Vec<_> = (1..=4).map(|t| positions(t * 7919)).collect();
    let parallel = Film::new((16, 8), FULL, Filter::triangle(Vec2::splat(2.0)), 1.0);
    std::thread::scope(|s| {
        for w in &work {
            let film = &parallel;
            s.spawn(move || {
                for &(p, v) in w {
                    film.add_splat(p, v);
                }
            });
        }
    });
    let sequential = Film::new((16, 8), FULL, Filter::triangle(Vec2::splat(2.0)), 1.0);
    for w in &work {
        for &(p, v) in w {
            sequential.add_splat(p, v);
        }
    }
    assert_eq!(parallel.accumulators(), sequential.accumulators());
    let total: f64 = parallel.accumulators().iter().map(|a| a.splat[2]).sum();
    assert_eq!(total, 80_000.0);
}

#[test]
fn concurrent_tile_merges_and_film_addition() {
    // Box filter and integer radiance: every sum is exact whatever the merge order.
    let make = || Film::new((16, 16), FULL, Filter::default(), 1.0);
    let render = |film: &Film| {
        std::thread::scope(|s| {
            for ty in 0..4 {
                s.spawn(move || {
                    for tx in 0..4 {
                        let tb = PixelBounds::new(4 * tx, 4 * ty, 4 * tx + 4, 4 * ty + 4);
                        let mut tile = film.tile(tb);
                        for y in tb.min.y..tb.max.y {
                            for x in tb.min.x..tb.max.x {
                                let p = IVec2::new(x, y).as_vec2() + Vec2::splat(0.5);
                                tile.add_sample(p, Rgb::splat((x + y) as f32), 1.0);
                            }
                        }
                        film.merge_tile(tile);
                    }
                });
            }
        });
    };
    let a = make();
    render(&a);
    let b = make();
    render(&b);
    b.add_splat(Vec2::new(0.5, 0.5), Rgb::splat(f32::NAN));
    a.add_film(&b).unwrap();
    assert_eq!(a.nan_or_inf_samples(), 1);
    let acc = a.accumulators();
    assert_eq!(acc[3 * 16 + 5].rgb_sum, [16.0; 3]);
    assert_eq!(acc[3 * 16 + 5].weight_sum, 2.0);
    assert_eq!(a.image(1.0).get(5, 3), Rgb::splat(8.0));

    // Raw accumulators round-trip into a fresh film.
    let c = make();
    c.add_accumulators(&acc).unwrap();
    assert_eq!(c.accumulators(), acc);
    assert!(c.add_accumulators(&acc[1..]).is_err());
    let other = Film::new((16, 16), [0.0, 0.5, 0.0, 1.0], Filter::default(), 1.0);
    assert!(a.add_film(&other).is_err());
    c.clear();
    assert!(c.accumulators().iter().all(|p| *p == Default::default()));
}

#[test]
fn crop_window_film_uses_full_resolution_raster_coordinates() {
    let film = Film::new((10, 10), [0.5, 1.0, 0.5, 1.0], Filter::default(), 1.0);
    assert_eq!(film.pixel_bounds(), PixelBounds::new(5, 5, 10, 10));
    let mut tile = film.tile(film.sample_bounds());
    tile.add_sample(Vec2::new(5.5, 9.5), Rgb::WHITE, 1.0);
    tile.add_sample(Vec2::new(2.5, 2.5), Rgb::WHITE, 1.0); // outside the crop: no effect
    film.merge_tile(tile);
    film.add_splat(Vec2::new(9.5, 5.5), Rgb::splat(3.0));
    let img = film.image(1.0);
    assert_eq!((img.width, img.height), (5, 5));
    assert_eq!(img.get(0, 4), Rgb::WHITE);
    assert_eq!(img.get(4, 0), Rgb::splat(3.0));
}

#[test]
fn max_sample_luminance_clamps() {
    let film = Film::new((1, 1), FULL, Filter::default(), 1.0).with_max_sample_luminance(1.0);
    let mut tile = film.tile(film.sample_bounds());
    tile.add_sample(Vec2::splat(0.5), Rgb::splat(10.0), 1.0);
    film.merge_tile(tile);
    let v = film.image(1.0).get(0, 0);
    assert!((v.luminance() - 1.0).abs() < 1e-5, "{v:?}");
}
