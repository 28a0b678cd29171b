//! Image comparison metrics on hand-computed examples.

use render::film::compare::CompareError;
use render::film::{block_means, compare, CompareOptions, Image};
use render::Rgb;

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-6 * (1.0 + b.abs())
}

#[test]
fn rmse_relmse_and_means_by_hand() {
    let a = Image::from_pixels(2, 1, vec![Rgb::new(1.0, 2.0, 3.0), Rgb::new(0.0, 0.0, 0.0)]);
    let b = Image::from_pixels(2, 1, vec![Rgb::new(1.0, 1.0, 1.0), Rgb::new(0.0, 0.0, 1.0)]);
    let opts = CompareOptions {
        block: None,
        ..Default::default()
    };
    let c = compare(&a, &b, &opts).unwrap();
    // Squared differences 0, 1, 4, 0, 0, 1: mean 1.
    assert!(close(c.rmse, 1.0));
    // (1 + 4 + 1) / (1 + 0.01) over 6 values.
    assert!(close(c.relmse, 1.0 / 1.01), "{}", c.relmse);
    assert_eq!(c.mean, [0.5, 1.0, 1.5]);
    assert_eq!(c.reference_mean, [0.5, 0.5, 1.0]);
    assert!(close(c.luminance, 0.212671 * 0.5 + 0.715160 + 0.072169 * 1.5));
    assert!(close(c.reference_luminance, 0.212671 * 0.5 + 0.715160 * 0.5 + 0.072169));
    assert_eq!((c.width, c.height, c.nonfinite), (2, 1, 0));
    assert!(c.blocks.is_none());
    // relMSE against a black reference uses the 0.01 offset.
    let z = Image::new(2, 1);
    let c = compare(&a, &z, &opts).unwrap();
    assert!(close(c.relmse, (1.0 + 4.0 + 9.0) / 0.01 / 6.0));
    // Identical images.
    let c = compare(&a, &a, &CompareOptions::default()).unwrap();
    assert_eq!((c.rmse, c.relmse), (0.0, 0.0));
}

#[test]
fn size_mismatch_and_bad_crop_are_errors() {
    let a = Image::new(2, 2);
    let b = Image::new(2, 3);
    assert_eq!(
        compare(&a, &b, &CompareOptions::default()).unwrap_err(),
        CompareError::SizeMismatch(2, 2, 2, 3)
    );
    let opts = CompareOptions {
        crop: Some([1, 0, 3, 1]),
        ..Default::default()
    };
    assert!(matches!(compare(&a, &a, &opts), Err(CompareError::BadCrop(..))));
    let opts = CompareOptions {
        block: Some(0),
        ..Default::default()
    };
    assert_eq!(compare(&a, &a, &opts).unwrap_err(), CompareError::ZeroBlock);
}

#[test]
fn crop_restricts_every_metric() {
    let mut a = Image::new(4, 4);
    let b = Image::new(4, 4);
    a.set(3, 3, Rgb::splat(100.0)); // outside the crop
    a.set(1, 2, Rgb::new(0.3, 0.0, 0.0)); // inside
    let opts = CompareOptions {
        crop: Some([0, 1, 2, 3]), // x in [0, 2), y in [1, 3): 4 pixels
        block: None,
        ..Default::default()
    };
    let c = compare(&a, &b, &opts).unwrap();
    assert_eq!((c.width, c.height, c.crop), (2, 2, Some([0, 1, 2, 3])));
    assert!(close(c.rmse, (0.09f64 / 12.0).sqrt()));
    assert!(close(c.mean[0], 0.3 / 4.0));
}

#[test]
fn block_means_with_partial_blocks() {
    // 3×3 image, blocks of 2: 2×2 blocks of 4, 2, 2 and 1 pixels.
    let mut img = Image::new(3, 3);
    for y in 0..3 {
        for x in 0..3 {
            img.set(x, y, Rgb::splat((y * 3 + x) as f32));
        }
    }
    let m = block_means(&img, 2);
    assert_eq!(m.len(), 4);
    assert_eq!(m[0], Rgb::splat((0.0 + 1.0 + 3.0 + 4.0) / 4.0));
    assert_eq!(m[1], Rgb::splat((2.0 + 5.0) / 2.0));
    assert_eq!(m[2], Rgb::splat((6.0 + 7.0) / 2.0));
    assert_eq!(m[3], Rgb::splat(8.0));
}

#[test]
fn block_comparison_by_hand() {
    // 4×2 reference in 2×2 blocks: left block luminance 1, right block 0.01 (dim).
    let mut b = Image::new(4, 2);
    let mut a = Image::new(4, 2);
    for y in 0..2 {
        for x in 0..2 {
            b.set(x, y, Rgb::splat(1.0));
            a.set(x, y, Rgb::splat(1.1));
            b.set(x + 2, y, Rgb::splat(0.01));
            a.set(x + 2, y, Rgb::splat(0.05));
        }
    }
    let opts = CompareOptions {
        block: Some(2),
        min_block_luminance_fraction: 0.1,
        ..Default::default()
    };
    let c = compare(&a, &b, &opts).unwrap();
    let bc = c.blocks.clone().unwrap();
    assert_eq!((bc.blocks_x, bc.blocks_y, bc.block), (2, 1, 2));
    // Reference mean luminance 0.505 (white luminance weights sum to 1): threshold 0.0505.
    assert!(close(bc.threshold, 0.0505));
    assert_eq!(bc.compared, 1);
    assert!((bc.max_rel_diff - 0.1).abs() < 1e-5, "{}", bc.max_rel_diff);
    assert!((bc.mean_rel_diff - 0.1).abs() < 1e-5);
    assert_eq!(bc.worst_block, Some((0, 0)));
    // With no threshold the dim block (relative difference 4) dominates.
    let opts = CompareOptions {
        min_block_luminance_fraction: 0.0,
        ..opts
    };
    let bc = compare(&a, &b, &opts).unwrap().blocks.unwrap();
    assert_eq!(bc.compared, 2);
    assert!((bc.max_rel_diff - 4.0).abs() < 1e-4);
    assert_eq!(bc.worst_block, Some((1, 0)));
    // The result serialises for --json.
    let json = serde_json::to_string(&c).unwrap();
    assert!(
        json.contains("\"relmse\"") && json.contains("\"max_rel_diff\""),
        "{json}"
    );
}
