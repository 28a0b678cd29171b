//! From `MakeNamedMedium` descriptions to [`Medium`]s, with pbrt-v3's parameters and defaults
//! (`MakeMedium` in its api.cpp): `sigma_a` (.0011, .0024, .014) and `sigma_s` (2.55, 3.21,
//! 3.77) per unit of world distance (pbrt-v3's whole milk in mm⁻¹), a `preset` from the
//! measured table replacing those defaults, `scale` multiplying both, `g` the
//! Henyey–Greenstein asymmetry; `heterogeneous` adds `nx ny nz`, `density` and `p0 p1`.
//! Every problem is an error at the directive; unknown parameters are warned about.

use super::names::PBRT_MEDIA;
use crate::error::{Error, Result};
use crate::geometry::{Mat4, Transform, Vec3};
use crate::medium::{measured_medium, GridDensityMedium, HenyeyGreenstein, Medium, MediumKind, MEASURED_MEDIA};
use crate::spectrum::Rgb;
use pbrt::{MediumDesc, ParamSet};

/// pbrt-v3's default absorption coefficient.
pub const DEFAULT_SIGMA_A: Rgb = Rgb::new(0.0011, 0.0024, 0.014);
/// pbrt-v3's default scattering coefficient.
pub const DEFAULT_SIGMA_S: Rgb = Rgb::new(2.55, 3.21, 3.77);

fn finite_non_negative(v: Rgb) -> bool {
    v.is_finite() && !v.has_negative()
}

/// The medium `d` describes (its warnings pushed to `warnings`).
pub fn build_medium(d: &MediumDesc, warnings: &mut Vec<String>) -> Result<Medium> {
    let loc = &d.loc;
    let p: &ParamSet = &d.params;
    if !PBRT_MEDIA.contains(&d.ty.as_str()) {
        return Err(Error::at(
            loc,
            format!(
                "MakeNamedMedium \"{}\": unknown medium type \"{}\" (pbrt-v3 has: {})",
                d.name,
                d.ty,
                PBRT_MEDIA.join(", ")
            ),
        ));
    }
    let (mut sigma_a, mut sigma_s) = (DEFAULT_SIGMA_A, DEFAULT_SIGMA_S);
    if let Some(name) = p.find_string("preset")? {
        match measured_medium(name) {
            Some((a, s)) => (sigma_a, sigma_s) = (a, s),
            None => {
                let close: Vec<&str> = MEASURED_MEDIA
                    .iter()
                    .map(|m| m.0)
                    .filter(|m| m.to_lowercase().contains(&name.to_lowercase()))
                    .collect();
                return Err(Error::at(
                    loc,
                    format!(
                        "MakeNamedMedium \"{}\": unknown preset \"{name}\"{}",
                        d.name,
                        if close.is_empty() {
                            format!(
                                " (presets: {}, ...)",
                                MEASURED_MEDIA[..6].iter().map(|m| m.0).collect::<Vec<_>>().join(", ")
                            )
                        } else {
                            format!(" (did you mean {}?)", close.join(", "))
                        }
                    ),
                ));
            }
        }
    }
    let scale = p.float("scale", 1.0)? as f32;
    let g = p.float("g", 0.0)? as f32;
    for (name, default) in [("sigma_a", &mut sigma_a), ("sigma_s", &mut sigma_s)] {
        if p.has(name) && p.rgb(name)?.is_none() {
            return Err(Error::at(
                loc,
                format!(
                    "MakeNamedMedium \"{}\": \"{name}\" must be an rgb, xyz, blackbody or sampled spectrum",
                    d.name
                ),
            ));
        }
        if let Some(v) = p.rgb(name)? {
            *default = Rgb::from_f64(v);
        }
    }
    let (sigma_a, sigma_s) = (sigma_a * scale, sigma_s * scale);
    for (name, v) in [("sigma_a", sigma_a), ("sigma_s", sigma_s)] {
        if !finite_non_negative(v) {
            return Err(Error::at(
                loc,
                format!(
                    "MakeNamedMedium \"{}\": \"{name}\" (times \"scale\") is {v:?}: coefficients must be finite and non-negative",
                    d.name
                ),
            ));
        }
    }
    if !(g > -1.0 && g < 1.0) {
        return Err(Error::at(
            loc,
            format!(
                "MakeNamedMedium \"{}\": \"g\" is {g}: the Henyey–Greenstein asymmetry must be in (-1, 1)",
                d.name
            ),
        ));
    }
    let kind = if d.ty == "homogeneous" {
        MediumKind::Homogeneous(crate::medium::HomogeneousMedium::new(sigma_a, sigma_s))
    } else {
        let mut dims = [0usize; 3];
        for (i, k) in ["nx", "ny", "nz"].iter().enumerate() {
            let v = p.int(k, 1)?;
            if !(1..=1 << 12).contains(&v) {
                return Err(Error::at(
                    loc,
                    format!(
                        "MakeNamedMedium \"{}\": \"{k}\" is {v} (at least 1, at most 4096)",
                        d.name
                    ),
                ));
            }
            dims[i] = v as usize;
        }
        let count = dims[0] * dims[1] * dims[2];
        let density = p.floats("density")?.ok_or_else(|| {
            Error::at(
                loc,
                format!(
                    "MakeNamedMedium \"{}\": a heterogeneous medium needs \"float density\" ({count} values)",
                    d.name
                ),
            )
        })?;
        if density.len() != count {
            return Err(Error::at(
                loc,
                format!(
                    "MakeNamedMedium \"{}\": \"density\" has {} values, nx·ny·nz = {}·{}·{} = {count}",
                    d.name,
                    density.len(),
                    dims[0],
                    dims[1],
                    dims[2]
                ),
            ));
        }
        if let Some(i) = density
            .iter()
            .position(|v| !(v.is_finite() && *v >= 0.0 && *v <= f32::MAX as f64))
        {
            return Err(Error::at(
                loc,
                format!(
                    "MakeNamedMedium \"{}\": density value {i} is {}: densities must be finite and non-negative",
                    d.name, density[i]
                ),
            ));
        }
        let p0 = p.point3("p0")?.unwrap_or([0.0; 3]);
        let p1 = p.point3("p1")?.unwrap_or([1.0; 3]);
        let (p0, p1) = (
            Vec3::new(p0[0] as f32, p0[1] as f32, p0[2] as f32),
            Vec3::new(p1[0] as f32, p1[1] as f32, p1[2] as f32),
        );
        let medium_to_world = Transform::from_rows_f64(&d.medium_to_world)
            .ok_or_else(|| Error::at(loc, "MakeNamedMedium: singular or non-finite transform"))?;
        let grid_to_medium =
            Transform::new(Mat4::from_translation(p0) * Mat4::from_scale(p1 - p0)).ok_or_else(|| {
                Error::at(
                    loc,
                    format!(
                        "MakeNamedMedium \"{}\": the grid's box p0 = {p0} to p1 = {p1} is empty",
                        d.name
                    ),
                )
            })?;
        let values = density.iter().map(|&v| v as f32).collect();
        let grid = GridDensityMedium::new(sigma_a, sigma_s, dims, values, medium_to_world.compose(&grid_to_medium))
            .ok_or_else(|| Error::at(loc, format!("MakeNamedMedium \"{}\": invalid density grid", d.name)))?;
        MediumKind::Grid(grid)
    };
    for q in p.unused() {
        if q.name == "type" {
            continue;
        }
        warnings.push(format!(
            "{loc}: MakeNamedMedium \"{}\": parameter \"{}\" unused (ignored)",
            d.name,
            q.decl()
        ));
    }
    Ok(Medium {
        kind,
        phase: HenyeyGreenstein::new(g),
    })
}
