//! Conversions of spectral parameter values to linear sRGB, as pbrt-v3 does them for its RGB
//! build: sampled spectra and blackbodies are integrated against the CIE 1931 2° colour
//! matching functions (tabulated here every 5 nm over 380–780 nm), normalised by the integral
//! of ȳ, and converted from XYZ to linear sRGB with pbrt-v3's matrix.

/// First wavelength of [`CIE_XYZ_5NM`], in nm.
pub const CIE_LAMBDA_MIN: f64 = 380.0;
/// Step of [`CIE_XYZ_5NM`], in nm.
pub const CIE_LAMBDA_STEP: f64 = 5.0;

/// The CIE 1931 2° standard observer (x̄, ȳ, z̄) from 380 nm to 780 nm in 5 nm steps
/// (CIE "Selected Colorimetric Tables").
#[rustfmt::skip]
pub const CIE_XYZ_5NM: [[f64; 3]; 81] = [
    [0.001368, 0.000039, 0.006450], [0.002236, 0.000064, 0.010550], [0.004243, 0.000120, 0.020050],
    [0.007650, 0.000217, 0.036210], [0.014310, 0.000396, 0.067850], [0.023190, 0.000640, 0.110200],
    [0.043510, 0.001210, 0.207400], [0.077630, 0.002180, 0.371300], [0.134380, 0.004000, 0.645600],
    [0.214770, 0.007300, 1.039050], [0.283900, 0.011600, 1.385600], [0.328500, 0.016840, 1.622960],
    [0.348280, 0.023000, 1.747060], [0.348060, 0.029800, 1.782600], [0.336200, 0.038000, 1.772110],
    [0.318700, 0.048000, 1.744100], [0.290800, 0.060000, 1.669200], [0.251100, 0.073900, 1.528100],
    [0.195360, 0.090980, 1.287640], [0.142100, 0.112600, 1.041900], [0.095640, 0.139020, 0.812950],
    [0.057950, 0.169300, 0.616200], [0.032010, 0.208020, 0.465180], [0.014700, 0.258600, 0.353300],
    [0.004900, 0.323000, 0.272000], [0.002400, 0.407300, 0.212300], [0.009300, 0.503000, 0.158200],
    [0.029100, 0.608200, 0.111700], [0.063270, 0.710000, 0.078250], [0.109600, 0.793200, 0.057250],
    [0.165500, 0.862000, 0.042160], [0.225750, 0.914850, 0.029840], [0.290400, 0.954000, 0.020300],
    [0.359700, 0.980300, 0.013400], [0.433450, 0.994950, 0.008750], [0.512050, 1.000000, 0.005750],
    [0.594500, 0.995000, 0.003900], [0.678400, 0.978600, 0.002750], [0.762100, 0.952000, 0.002100],
    [0.842500, 0.915400, 0.001800], [0.916300, 0.870000, 0.001650], [0.978600, 0.816300, 0.001400],
    [1.026300, 0.757000, 0.001100], [1.056700, 0.694900, 0.001000], [1.062200, 0.631000, 0.000800],
    [1.045600, 0.566800, 0.000600], [1.002600, 0.503000, 0.000340], [0.938400, 0.441200, 0.000240],
    [0.854450, 0.381000, 0.000190], [0.751400, 0.321000, 0.000100], [0.642400, 0.265000, 0.000050],
    [0.541900, 0.217000, 0.000030], [0.447900, 0.175000, 0.000020], [0.360800, 0.138200, 0.000010],
    [0.283500, 0.107000, 0.000000], [0.218700, 0.081600, 0.000000], [0.164900, 0.061000, 0.000000],
    [0.121200, 0.044580, 0.000000], [0.087400, 0.032000, 0.000000], [0.063600, 0.023200, 0.000000],
    [0.046770, 0.017000, 0.000000], [0.032900, 0.011920, 0.000000], [0.022700, 0.008210, 0.000000],
    [0.015840, 0.005723, 0.000000], [0.011359, 0.004102, 0.000000], [0.008111, 0.002929, 0.000000],
    [0.005790, 0.002091, 0.000000], [0.004109, 0.001484, 0.000000], [0.002899, 0.001047, 0.000000],
    [0.002049, 0.000740, 0.000000], [0.001440, 0.000520, 0.000000], [0.001000, 0.000361, 0.000000],
    [0.000690, 0.000249, 0.000000], [0.000476, 0.000172, 0.000000], [0.000332, 0.000120, 0.000000],
    [0.000235, 0.000085, 0.000000], [0.000166, 0.000060, 0.000000], [0.000117, 0.000042, 0.000000],
    [0.000083, 0.000030, 0.000000], [0.000059, 0.000021, 0.000000], [0.000042, 0.000015, 0.000000],
];

/// CIE XYZ to linear sRGB (pbrt-v3's `XYZToRGB`).
pub fn xyz_to_rgb(xyz: [f64; 3]) -> [f64; 3] {
    [
        3.240479 * xyz[0] - 1.537150 * xyz[1] - 0.498535 * xyz[2],
        -0.969256 * xyz[0] + 1.875991 * xyz[1] + 0.041556 * xyz[2],
        0.055648 * xyz[0] - 0.204043 * xyz[1] + 1.057311 * xyz[2],
    ]
}

/// Integrates `f(λ)` against the matching functions: XYZ = ∫ f x̄ dλ / ∫ ȳ dλ, so that a
/// constant spectrum of 1 has Y = 1.
pub fn spectrum_to_xyz(f: impl Fn(f64) -> f64) -> [f64; 3] {
    let mut xyz = [0.0; 3];
    let mut y_int = 0.0;
    for (i, cmf) in CIE_XYZ_5NM.iter().enumerate() {
        let v = f(CIE_LAMBDA_MIN + CIE_LAMBDA_STEP * i as f64);
        for c in 0..3 {
            xyz[c] += v * cmf[c];
        }
        y_int += cmf[1];
    }
    [xyz[0] / y_int, xyz[1] / y_int, xyz[2] / y_int]
}

/// Piecewise-linear interpolation of samples `(lambda[i], v[i])` (sorted by wavelength), held
/// constant beyond the first and last sample, as pbrt-v3's `InterpolateSpectrumSamples`.
pub fn interpolate_samples(lambda: &[f64], v: &[f64], l: f64) -> f64 {
    let n = lambda.len().min(v.len());
    if n == 0 {
        return 0.0;
    }
    if l <= lambda[0] {
        return v[0];
    }
    if l >= lambda[n - 1] {
        return v[n - 1];
    }
    let i = lambda[..n].partition_point(|&x| x <= l).clamp(1, n - 1) - 1;
    let (l0, l1) = (lambda[i], lambda[i + 1]);
    if l1 <= l0 {
        return v[i];
    }
    let t = (l - l0) / (l1 - l0);
    v[i] * (1.0 - t) + v[i + 1] * t
}

/// A sampled spectrum (wavelengths in nm with their values) to linear sRGB, as pbrt-v3's
/// `RGBSpectrum::FromSampled`. The samples are sorted by wavelength first.
pub fn sampled_to_rgb(lambda: &[f64], values: &[f64]) -> [f64; 3] {
    let mut pairs: Vec<(f64, f64)> = lambda.iter().copied().zip(values.iter().copied()).collect();
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let l: Vec<f64> = pairs.iter().map(|p| p.0).collect();
    let v: Vec<f64> = pairs.iter().map(|p| p.1).collect();
    xyz_to_rgb(spectrum_to_xyz(|x| interpolate_samples(&l, &v, x)))
}

/// Planck's law: emitted radiance of a blackbody at temperature `t` (K) and wavelength
/// `lambda_nm`, in W/(m²·sr·m). Zero for `t <= 0`.
pub fn blackbody(lambda_nm: f64, t: f64) -> f64 {
    if t <= 0.0 || !t.is_finite() {
        return 0.0;
    }
    const C: f64 = 299_792_458.0;
    const H: f64 = 6.626_069_57e-34;
    const KB: f64 = 1.380_648_8e-23;
    let l = lambda_nm * 1e-9;
    (2.0 * H * C * C) / (l.powi(5) * (((H * C) / (l * KB * t)).exp() - 1.0))
}

/// pbrt-v3's `blackbody [T scale]`: the blackbody spectrum normalised so that its maximum
/// (at Wien's wavelength) is 1, converted to linear sRGB, times `scale`.
pub fn blackbody_rgb(t: f64, scale: f64) -> [f64; 3] {
    if t <= 0.0 || !t.is_finite() {
        return [0.0; 3];
    }
    let lambda_max_nm = 2.897_772_1e-3 / t * 1e9;
    let max = blackbody(lambda_max_nm, t);
    if max <= 0.0 || !max.is_finite() {
        return [0.0; 3];
    }
    let rgb = xyz_to_rgb(spectrum_to_xyz(|l| blackbody(l, t) / max));
    [rgb[0] * scale, rgb[1] * scale, rgb[2] * scale]
}
