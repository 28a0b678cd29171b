//! The four shared scenes against pbrt-v3's own renders (`../shared/references`), with the path
//! tracer and BDPT at the references' resolutions and short budgets.
//!
//! Criteria (issue #3/#4): the image mean within 2% of the reference's; and 16×16 block means
//! (blocks of at least a tenth of the mean luminance) close to the reference's up to our own
//! noise. Two independent renders A and A' of the same budget estimate that noise: for an
//! unbiased A, E|A_b − R_b| ≈ σ_b (plus the reference's own noise) while E|A_b − A'_b| ≈ √2 σ_b.
//! So the median over blocks of |A_b − R_b| / R_b must stay below 1.5 × the median of
//! |A_b − A'_b| / (√2 R_b) plus 1% (the reference is a Monte Carlo estimate too, and its
//! fireflies in veach-bidir's caustic and veach-ajar's indirect light are not ours). A wrong
//! material, light or camera convention moves most blocks by far more than the noise; a
//! converged scene (cornell-box) leaves only the 1%.
//!
//! volumetric-caustic (a Cornell box full of gas, `bdpt` in BDPT's shared path core with medium
//! vertices) is compared without the 7 pixels of its directly visible 5 × 4 mm light (reference
//! luminance above 50, up to 3308): they hold ~17% of the image's total, and no estimate at a
//! few hundred samples per pixel knows them to 2% (the reference's 512 sobol samples give them
//! 4798 in all; pbrt-v3's volpath at 4096 samples 6225; ours at 8192, 6058). They are zeroed
//! in the three images, as the rest of the test's logic asks nothing else of them.
//! The rest of its reference is 1.5% too bright (our BDPT comes out at 0.985 of it): pbrt-v3's
//! BDPT scales its light-tracing splats as if it traced light subpaths for the image's samples
//! alone, where it traces them for the sample bounds widened by the Gaussian filter's radius.
//! A pbrt-v3 BDPT render with a box filter of half a pixel has 0.9854 of the reference's mean
//! there, and ours 0.9999 of that (bench/README.md).
//! Skipped when ../shared is absent.

use crate::common;
use common::*;
use render::film::compare::block_means;
use render::film::io::read_image;

fn check(name: &str, res: (u32, u32), integrator: &str, spp: u32) {
    check_masked(name, res, integrator, spp, f64::INFINITY);
}

/// [`check`] on the pixels whose reference luminance is at most `mask_above` (the others are
/// set to black in all three images).
fn check_masked(name: &str, res: (u32, u32), integrator: &str, spp: u32, mask_above: f64) {
    let Some(shared) = shared_dir(&format!("reference {name} {integrator}")) else {
        return;
    };
    let scene = shared_scene(&shared, name, Some(res));
    let mut img = render_image(&scene, integrator, spp, 1, None);
    let mut img2 = render_image(&scene, integrator, spp, 2, None);
    let mut reference = read_image(
        shared
            .join("references")
            .join(format!("{name}-{}x{}.pfm", res.0, res.1)),
    )
    .unwrap();
    for i in 0..reference.pixels.len() {
        if reference.pixels[i].luminance() as f64 > mask_above {
            for image in [&mut img, &mut img2, &mut reference] {
                image.pixels[i] = render::Rgb::BLACK;
            }
        }
    }
    let (m, r) = (img.mean_luminance(), reference.mean_luminance());
    let ratio = m / r;
    let (a, a2, b) = (
        block_means(&img, 16),
        block_means(&img2, 16),
        block_means(&reference, 16),
    );
    let threshold = 0.1 * r;
    let median = |mut v: Vec<f64>| {
        v.sort_by(|x, y| x.partial_cmp(y).unwrap());
        v[v.len() / 2]
    };
    let bright: Vec<usize> = (0..b.len()).filter(|&i| b[i].luminance() as f64 > threshold).collect();
    let lum = |c: &render::Rgb| c.luminance() as f64;
    let to_ref = median(
        bright
            .iter()
            .map(|&i| ((lum(&a[i]) - lum(&b[i])) / lum(&b[i])).abs())
            .collect(),
    );
    let noise = median(
        bright
            .iter()
            .map(|&i| ((lum(&a[i]) - lum(&a2[i])) / lum(&b[i])).abs() / 2f64.sqrt())
            .collect(),
    );
    eprintln!(
        "{name} {integrator} {spp} spp: mean ratio {ratio:.4} (second run {:.4}); {} blocks: median |A−R|/R {to_ref:.4}, noise {noise:.4}",
        img2.mean_luminance() / r,
        bright.len()
    );
    assert!(
        (ratio - 1.0).abs() < 0.02,
        "{name} {integrator}: mean {m} vs reference {r} (ratio {ratio})"
    );
    assert!(
        to_ref < 1.5 * noise + 0.01,
        "{name} {integrator}: median block difference {to_ref} is more than our noise {noise} explains"
    );
}

#[test]
fn cornell_box_path() {
    check("cornell-box", (256, 256), "path", 32);
}
#[test]
fn cornell_box_bdpt() {
    check("cornell-box", (256, 256), "bdpt", 8);
}
#[test]
fn veach_mis_path() {
    check("veach-mis", (320, 180), "path", 64);
}
#[test]
fn veach_mis_bdpt() {
    check("veach-mis", (320, 180), "bdpt", 16);
}
#[test]
fn veach_ajar_path() {
    check("veach-ajar", (320, 180), "path", 32);
}
#[test]
fn veach_ajar_bdpt() {
    check("veach-ajar", (320, 180), "bdpt", 8);
}
#[test]
fn veach_bidir_path() {
    check("veach-bidir", (256, 256), "path", 64);
}
#[test]
fn veach_bidir_bdpt() {
    check("veach-bidir", (256, 256), "bdpt", 16);
}
#[test]
fn volumetric_caustic_bdpt() {
    check_masked("volumetric-caustic", (256, 256), "bdpt", 8, 50.0);
}
