//! Materials: pbrt-v3's `matte`, `plastic`, `metal`, `mirror`, `glass`, `uber`, `substrate`,
//! `translucent` and `mix`, turning textures at a hit into a [`Bsdf`].
//!
//! Differences from pbrt-v3, all documented where they apply: `bumpmap` is ignored (with a
//! warning); smooth glass always uses `FresnelSpecular` (pbrt-v3's integrators all pass
//! `allowMultipleLobes = true`); GGX visible normals are sampled exactly (see
//! [`crate::bsdf::TrowbridgeReitz::sample_wh`]).

use crate::bsdf::{roughness_to_alpha, Bsdf, Bxdf, Fresnel, TransportMode, TrowbridgeReitz};
use crate::error::Error;
use crate::interaction::SurfaceInteraction;
use crate::spectrum::Rgb;
use crate::texture::{
    float_param, spectrum_param, BuildContext, BuiltTexture, FloatTexture, ImageCache, SpectrumTexture, Texture,
};
use pbrt::{Loc, MaterialDesc, Warning};
use std::sync::Arc;

type FTex = Arc<FloatTexture>;
type STex = Arc<SpectrumTexture>;

/// A surface material. Texture-valued parameters are shared [`Texture`]s.
#[derive(Clone, Debug)]
pub enum Material {
    /// No surface (`""` / `"none"`): [`Material::bsdf`] returns `None` and integrators pass
    /// through the surface.
    None,
    /// Diffuse: Lambertian when σ = 0, Oren–Nayar otherwise (σ in degrees, clamped to 0–90).
    Matte {
        /// Reflectance.
        kd: STex,
        /// Roughness σ in degrees.
        sigma: FTex,
    },
    /// Lambertian base plus a GGX glossy coat with pbrt-v3's Fresnel (η_i = 1.5, η_t = 1).
    Plastic {
        /// Diffuse reflectance.
        kd: STex,
        /// Glossy reflectance.
        ks: STex,
        /// Roughness.
        roughness: FTex,
        /// Map roughness to α with `RoughnessToAlpha`.
        remap: bool,
    },
    /// A rough conductor.
    Metal {
        /// Real part of the index (per channel).
        eta: STex,
        /// Absorption coefficient.
        k: STex,
        /// Isotropic roughness (used where u/v are absent).
        roughness: FTex,
        /// Roughness along u.
        uroughness: Option<FTex>,
        /// Roughness along v.
        vroughness: Option<FTex>,
        /// Map roughness to α.
        remap: bool,
    },
    /// A perfect mirror.
    Mirror {
        /// Reflectance.
        kr: STex,
    },
    /// A dielectric, smooth (FresnelSpecular) or rough (GGX reflection + transmission).
    Glass {
        /// Reflection scale.
        kr: STex,
        /// Transmission scale.
        kt: STex,
        /// Index of refraction.
        index: FTex,
        /// Roughness along u.
        uroughness: FTex,
        /// Roughness along v.
        vroughness: FTex,
        /// Map roughness to α.
        remap: bool,
    },
    /// pbrt-v3's `uber`: diffuse, glossy, specular reflection and transmission, opacity.
    Uber {
        /// Diffuse reflectance.
        kd: STex,
        /// Glossy reflectance.
        ks: STex,
        /// Specular reflectance.
        kr: STex,
        /// Specular transmittance.
        kt: STex,
        /// Isotropic roughness.
        roughness: FTex,
        /// Roughness along u.
        uroughness: Option<FTex>,
        /// Roughness along v.
        vroughness: Option<FTex>,
        /// Opacity (1 − opacity passes straight through).
        opacity: STex,
        /// Index of refraction.
        index: FTex,
        /// Map roughness to α.
        remap: bool,
    },
    /// Ashikhmin–Shirley coated diffuse (pbrt-v3's `FresnelBlend`).
    Substrate {
        /// Diffuse reflectance.
        kd: STex,
        /// Specular reflectance at normal incidence.
        ks: STex,
        /// Roughness along u.
        uroughness: FTex,
        /// Roughness along v.
        vroughness: FTex,
        /// Map roughness to α.
        remap: bool,
    },
    /// Diffuse and glossy reflection and transmission (η = 1.5).
    Translucent {
        /// Diffuse scale.
        kd: STex,
        /// Glossy scale.
        ks: STex,
        /// Reflection fraction.
        reflect: STex,
        /// Transmission fraction.
        transmit: STex,
        /// Roughness.
        roughness: FTex,
        /// Map roughness to α.
        remap: bool,
    },
    /// `amount`·m1 + (1 − amount)·m2, by scaling the lobes (as pbrt-v3: no stochastic choice).
    Mix {
        /// First material (weighted by `amount`).
        m1: Arc<Material>,
        /// Second material (weighted by 1 − `amount`).
        m2: Arc<Material>,
        /// Weight of `m1`.
        amount: STex,
    },
}

fn c(v: f32) -> FTex {
    Texture::constant(v)
}
fn cs(v: Rgb) -> STex {
    Texture::constant(v)
}

/// pbrt-v3's default `metal` index: copper, `Spectrum::FromSampled` of its tabulated data.
pub fn copper_eta_k() -> (Rgb, Rgb) {
    const WL: [f64; 56] = [
        298.7570554,
        302.4004341,
        306.1337728,
        309.960445,
        313.8839949,
        317.9081487,
        322.036826,
        326.2741526,
        330.6244747,
        335.092373,
        339.6826795,
        344.4004944,
        349.2512056,
        354.2405086,
        359.374429,
        364.6593471,
        370.1020239,
        375.7096303,
        381.4897785,
        387.4505563,
        393.6005651,
        399.9489613,
        406.5055016,
        413.2805933,
        420.2853492,
        427.5316483,
        435.0322035,
        442.8006357,
        450.8515564,
        459.2006593,
        467.8648226,
        476.8622231,
        486.2124627,
        495.936712,
        506.0578694,
        516.6007417,
        527.5922468,
        539.0616435,
        551.0407911,
        563.5644455,
        576.6705953,
        590.4008476,
        604.8008683,
        619.92089,
        635.8162974,
        652.5483053,
        670.1847459,
        688.8009889,
        708.4810171,
        729.3186941,
        751.4192606,
        774.9011125,
        799.8979226,
        826.5611867,
        855.0632966,
        885.6012714,
    ];
    const N: [f64; 56] = [
        1.400313, 1.38, 1.358438, 1.34, 1.329063, 1.325, 1.3325, 1.34, 1.334375, 1.325, 1.317812, 1.31, 1.300313, 1.29,
        1.281563, 1.27, 1.249062, 1.225, 1.2, 1.18, 1.174375, 1.175, 1.1775, 1.18, 1.178125, 1.175, 1.172812, 1.17,
        1.165312, 1.16, 1.155312, 1.15, 1.142812, 1.135, 1.131562, 1.12, 1.092437, 1.04, 0.950375, 0.826, 0.645875,
        0.468, 0.35125, 0.272, 0.230813, 0.214, 0.20925, 0.213, 0.21625, 0.223, 0.2365, 0.25, 0.254188, 0.26, 0.28,
        0.3,
    ];
    const K: [f64; 56] = [
        1.662125, 1.687, 1.703313, 1.72, 1.744563, 1.77, 1.791625, 1.81, 1.822125, 1.834, 1.85175, 1.872, 1.89425,
        1.916, 1.931688, 1.95, 1.972438, 2.015, 2.121562, 2.21, 2.177188, 2.13, 2.160063, 2.21, 2.249938, 2.289, 2.326,
        2.362, 2.397625, 2.433, 2.469187, 2.504, 2.535875, 2.564, 2.589625, 2.605, 2.595562, 2.583, 2.5765, 2.599,
        2.678062, 2.809, 3.01075, 3.24, 3.458187, 3.67, 3.863125, 4.05, 4.239563, 4.43, 4.619563, 4.817, 5.034125,
        5.26, 5.485625, 5.717,
    ];
    (
        Rgb::from_f64(pbrt::spectrum::sampled_to_rgb(&WL, &N)),
        Rgb::from_f64(pbrt::spectrum::sampled_to_rgb(&WL, &K)),
    )
}

fn clamp0(c: Rgb) -> Rgb {
    c.map(|v| if v > 0.0 { v } else { 0.0 })
}

fn alpha(r: f32, remap: bool) -> f32 {
    if remap {
        roughness_to_alpha(r)
    } else {
        r
    }
}

impl Material {
    /// pbrt-v3's default material: `matte` with Kd = 0.5 and σ = 0.
    pub fn default_matte() -> Material {
        Material::Matte {
            kd: cs(Rgb::splat(0.5)),
            sigma: c(0.0),
        }
    }

    /// True if the material may scatter by a delta lobe: a mirror, glass of zero roughness
    /// (pbrt-v3's smooth dielectric), a metal of zero roughness, `uber`'s specular reflection or
    /// transmission, either side of a mix. Conservative: a texture counts as possibly zero, or
    /// possibly not black.
    pub fn may_be_specular(&self) -> bool {
        let smooth = |t: &FTex| !matches!(**t, Texture::Constant(v) if v > 0.0);
        let black = |t: &STex| matches!(**t, Texture::Constant(v) if v.is_black());
        match self {
            Material::Mirror { .. } => true,
            Material::Glass {
                uroughness, vroughness, ..
            } => smooth(uroughness) && smooth(vroughness),
            Material::Metal {
                roughness,
                uroughness,
                vroughness,
                ..
            } => match (uroughness, vroughness) {
                (Some(u), Some(v)) => smooth(u) && smooth(v),
                _ => smooth(roughness),
            },
            Material::Uber { kr, kt, .. } => !black(kr) || !black(kt),
            Material::Mix { m1, m2, .. } => m1.may_be_specular() || m2.may_be_specular(),
            _ => false,
        }
    }

    /// True for the "no surface" material.
    pub fn is_none(&self) -> bool {
        matches!(self, Material::None)
    }

    /// True unless this is [`Material::None`]: exactly when [`Self::bsdf`] returns a BSDF.
    #[inline]
    pub fn has_surface(&self) -> bool {
        !matches!(self, Material::None)
    }

    /// The BSDF at the interaction, or `None` for [`Material::None`] (the integrator then
    /// continues the ray through the surface). A material whose lobes are all black gives a
    /// BSDF without lobes. `mode` is accepted for pbrt-v3 parity; the lobes take the mode per
    /// call ([`Bsdf::f`], [`Bsdf::sample_f`]), which is what decides the transmission scaling.
    pub fn bsdf(&self, si: &SurfaceInteraction, mode: TransportMode) -> Option<Bsdf> {
        let mut out = None;
        self.bsdf_into(si, mode, &mut out);
        out
    }

    /// [`Self::bsdf`] written into `out` (which it overwrites), built in place: a BSDF is large
    /// to move, and path vertices hold one.
    #[inline]
    pub fn bsdf_into(&self, si: &SurfaceInteraction, mode: TransportMode, out: &mut Option<Bsdf>) {
        // Keep in step with `has_surface`.
        let _ = mode;
        match self {
            Material::None => *out = None,
            Material::Matte { kd, sigma } => {
                let b = Bsdf::init_in(out, si, 1.0);
                let r = clamp0(kd.evaluate(si));
                let sig = sigma.evaluate(si).clamp(0.0, 90.0);
                if !r.is_black() {
                    if sig == 0.0 {
                        b.add(Bxdf::Lambertian { r });
                    } else {
                        b.add(Bxdf::oren_nayar(r, sig));
                    }
                }
            }
            Material::Plastic {
                kd,
                ks,
                roughness,
                remap,
            } => {
                let b = Bsdf::init_in(out, si, 1.0);
                let d = clamp0(kd.evaluate(si));
                if !d.is_black() {
                    b.add(Bxdf::Lambertian { r: d });
                }
                let s = clamp0(ks.evaluate(si));
                if !s.is_black() {
                    let a = alpha(roughness.evaluate(si), *remap);
                    b.add(Bxdf::MicrofacetReflection {
                        r: s,
                        distrib: TrowbridgeReitz::new(a, a),
                        fresnel: Fresnel::Dielectric { eta_i: 1.5, eta_t: 1.0 },
                    });
                }
            }
            Material::Metal {
                eta,
                k,
                roughness,
                uroughness,
                vroughness,
                remap,
            } => {
                let b = Bsdf::init_in(out, si, 1.0);
                let ur = uroughness.as_ref().unwrap_or(roughness).evaluate(si);
                let vr = vroughness.as_ref().unwrap_or(roughness).evaluate(si);
                b.add(Bxdf::MicrofacetReflection {
                    r: Rgb::WHITE,
                    distrib: TrowbridgeReitz::new(alpha(ur, *remap), alpha(vr, *remap)),
                    fresnel: Fresnel::Conductor {
                        eta_i: Rgb::WHITE,
                        eta_t: eta.evaluate(si),
                        k: k.evaluate(si),
                    },
                });
            }
            Material::Mirror { kr } => {
                let b = Bsdf::init_in(out, si, 1.0);
                let r = clamp0(kr.evaluate(si));
                if !r.is_black() {
                    b.add(Bxdf::SpecularReflection {
                        r,
                        fresnel: Fresnel::NoOp,
                    });
                }
            }
            Material::Glass {
                kr,
                kt,
                index,
                uroughness,
                vroughness,
                remap,
            } => {
                let eta = index.evaluate(si);
                let b = Bsdf::init_in(out, si, eta);
                let r = clamp0(kr.evaluate(si));
                let t = clamp0(kt.evaluate(si));
                if r.is_black() && t.is_black() {
                    return;
                }
                let (ur, vr) = (uroughness.evaluate(si), vroughness.evaluate(si));
                if ur == 0.0 && vr == 0.0 {
                    b.add(Bxdf::FresnelSpecular {
                        r,
                        t,
                        eta_a: 1.0,
                        eta_b: eta,
                    });
                } else {
                    let distrib = TrowbridgeReitz::new(alpha(ur, *remap), alpha(vr, *remap));
                    if !r.is_black() {
                        b.add(Bxdf::MicrofacetReflection {
                            r,
                            distrib,
                            fresnel: Fresnel::Dielectric { eta_i: 1.0, eta_t: eta },
                        });
                    }
                    if !t.is_black() {
                        b.add(Bxdf::MicrofacetTransmission {
                            t,
                            distrib,
                            eta_a: 1.0,
                            eta_b: eta,
                        });
                    }
                }
            }
            Material::Uber {
                kd,
                ks,
                kr,
                kt,
                roughness,
                uroughness,
                vroughness,
                opacity,
                index,
                remap,
            } => {
                let e = index.evaluate(si);
                let op = clamp0(opacity.evaluate(si));
                let tr = clamp0(Rgb::WHITE - op);
                let b;
                if !tr.is_black() {
                    b = Bsdf::init_in(out, si, 1.0);
                    b.add(Bxdf::SpecularTransmission {
                        t: tr,
                        eta_a: 1.0,
                        eta_b: 1.0,
                    });
                } else {
                    b = Bsdf::init_in(out, si, e);
                }
                let d = op * clamp0(kd.evaluate(si));
                if !d.is_black() {
                    b.add(Bxdf::Lambertian { r: d });
                }
                let s = op * clamp0(ks.evaluate(si));
                if !s.is_black() {
                    let ur = uroughness.as_ref().unwrap_or(roughness).evaluate(si);
                    let vr = match vroughness {
                        Some(v) => v.evaluate(si),
                        None => ur,
                    };
                    b.add(Bxdf::MicrofacetReflection {
                        r: s,
                        distrib: TrowbridgeReitz::new(alpha(ur, *remap), alpha(vr, *remap)),
                        fresnel: Fresnel::Dielectric { eta_i: 1.0, eta_t: e },
                    });
                }
                let r = op * clamp0(kr.evaluate(si));
                if !r.is_black() {
                    b.add(Bxdf::SpecularReflection {
                        r,
                        fresnel: Fresnel::Dielectric { eta_i: 1.0, eta_t: e },
                    });
                }
                let t = op * clamp0(kt.evaluate(si));
                if !t.is_black() {
                    b.add(Bxdf::SpecularTransmission {
                        t,
                        eta_a: 1.0,
                        eta_b: e,
                    });
                }
            }
            Material::Substrate {
                kd,
                ks,
                uroughness,
                vroughness,
                remap,
            } => {
                let b = Bsdf::init_in(out, si, 1.0);
                let d = clamp0(kd.evaluate(si));
                let s = clamp0(ks.evaluate(si));
                if !d.is_black() || !s.is_black() {
                    let (ur, vr) = (uroughness.evaluate(si), vroughness.evaluate(si));
                    b.add(Bxdf::FresnelBlend {
                        rd: d,
                        rs: s,
                        distrib: TrowbridgeReitz::new(alpha(ur, *remap), alpha(vr, *remap)),
                    });
                }
            }
            Material::Translucent {
                kd,
                ks,
                reflect,
                transmit,
                roughness,
                remap,
            } => {
                let eta = 1.5;
                let b = Bsdf::init_in(out, si, eta);
                let r = clamp0(reflect.evaluate(si));
                let t = clamp0(transmit.evaluate(si));
                if r.is_black() && t.is_black() {
                    return;
                }
                let d = clamp0(kd.evaluate(si));
                if !d.is_black() {
                    if !r.is_black() {
                        b.add(Bxdf::Lambertian { r: r * d });
                    }
                    if !t.is_black() {
                        b.add(Bxdf::LambertianTransmission { t: t * d });
                    }
                }
                let s = clamp0(ks.evaluate(si));
                if !s.is_black() {
                    let a = alpha(roughness.evaluate(si), *remap);
                    let distrib = TrowbridgeReitz::new(a, a);
                    if !r.is_black() {
                        b.add(Bxdf::MicrofacetReflection {
                            r: r * s,
                            distrib,
                            fresnel: Fresnel::Dielectric { eta_i: 1.0, eta_t: eta },
                        });
                    }
                    if !t.is_black() {
                        b.add(Bxdf::MicrofacetTransmission {
                            t: t * s,
                            distrib,
                            eta_a: 1.0,
                            eta_b: eta,
                        });
                    }
                }
            }
            Material::Mix { m1, m2, amount } => {
                let s1 = clamp0(amount.evaluate(si));
                let s2 = clamp0(Rgb::WHITE - s1);
                m1.bsdf_into(si, mode, out);
                let b = out.get_or_insert_with(|| Bsdf::new(si, 1.0));
                b.scale_all(s1);
                if let Some(b2) = m2.bsdf(si, mode) {
                    for (l, s) in b2.lobes() {
                        b.add_scaled(*l, s * s2);
                    }
                }
            }
        }
    }
}

fn warn(w: &mut Vec<Warning>, loc: &Loc, m: impl Into<String>) {
    w.push(Warning {
        loc: loc.clone(),
        message: m.into(),
    });
}

/// Builds one material. `materials` holds the materials built before it (indexed as
/// `SceneDesc::materials`, for `mix`). Unknown types fall back to [`Material::default_matte`]
/// with a warning (pbrt-v3 errors and uses its default material); unused parameters are
/// warned about; warnings and errors carry the directive's file:line.
pub fn from_desc(d: &MaterialDesc, materials: &[Material], ctx: &mut BuildContext<'_>) -> Result<Material, Error> {
    let p = &d.params;
    let scope = d.texture_scope.clone();
    let loc = d.loc.clone();
    macro_rules! st {
        ($name:expr, $def:expr) => {
            spectrum_param(p, &scope, $name, Some($def), ctx, &loc)?.expect("default")
        };
    }
    macro_rules! ft {
        ($name:expr, $def:expr) => {
            float_param(p, &scope, $name, Some($def), ctx, &loc)?.expect("default")
        };
    }
    macro_rules! ft_opt {
        ($name:expr) => {
            float_param(p, &scope, $name, None, ctx, &loc)?
        };
    }
    let remap = || -> Result<bool, Error> { Ok(p.bool("remaproughness", true)?) };
    if p.has("bumpmap") {
        if let Some(q) = p.get("bumpmap") {
            q.mark_used();
        }
        warn(ctx.warnings, &loc, "bump mapping is not supported; 'bumpmap' ignored");
    }
    let m = match d.ty.as_str() {
        // `interface` only delimits participating media in pbrt-v3: no surface either (the
        // shape's `MediumInterface` says which media it separates).
        "" | "none" | "interface" => Material::None,
        "matte" => Material::Matte {
            kd: st!("Kd", Rgb::splat(0.5)),
            sigma: ft!("sigma", 0.0),
        },
        "plastic" => Material::Plastic {
            kd: st!("Kd", Rgb::splat(0.25)),
            ks: st!("Ks", Rgb::splat(0.25)),
            roughness: ft!("roughness", 0.1),
            remap: remap()?,
        },
        "metal" => {
            let (ce, ck) = copper_eta_k();
            Material::Metal {
                eta: st!("eta", ce),
                k: st!("k", ck),
                roughness: ft!("roughness", 0.01),
                uroughness: ft_opt!("uroughness"),
                vroughness: ft_opt!("vroughness"),
                remap: remap()?,
            }
        }
        "mirror" => Material::Mirror {
            kr: st!("Kr", Rgb::splat(0.9)),
        },
        "glass" => {
            let index = match ft_opt!("eta") {
                Some(e) => e,
                None => ft!("index", 1.5),
            };
            Material::Glass {
                kr: st!("Kr", Rgb::WHITE),
                kt: st!("Kt", Rgb::WHITE),
                index,
                uroughness: ft!("uroughness", 0.0),
                vroughness: ft!("vroughness", 0.0),
                remap: remap()?,
            }
        }
        "uber" => {
            let index = match ft_opt!("eta") {
                Some(e) => e,
                None => ft!("index", 1.5),
            };
            Material::Uber {
                kd: st!("Kd", Rgb::splat(0.25)),
                ks: st!("Ks", Rgb::splat(0.25)),
                kr: st!("Kr", Rgb::BLACK),
                kt: st!("Kt", Rgb::BLACK),
                roughness: ft!("roughness", 0.1),
                uroughness: ft_opt!("uroughness"),
                vroughness: ft_opt!("vroughness"),
                opacity: st!("opacity", Rgb::WHITE),
                index,
                remap: remap()?,
            }
        }
        "substrate" => Material::Substrate {
            kd: st!("Kd", Rgb::splat(0.5)),
            ks: st!("Ks", Rgb::splat(0.5)),
            uroughness: ft!("uroughness", 0.1),
            vroughness: ft!("vroughness", 0.1),
            remap: remap()?,
        },
        "translucent" => Material::Translucent {
            kd: st!("Kd", Rgb::splat(0.25)),
            ks: st!("Ks", Rgb::splat(0.25)),
            reflect: st!("reflect", Rgb::splat(0.5)),
            transmit: st!("transmit", Rgb::splat(0.5)),
            roughness: ft!("roughness", 0.1),
            remap: remap()?,
        },
        "mix" => {
            let _ = p.find_string("namedmaterial1")?;
            let _ = p.find_string("namedmaterial2")?;
            let amount = st!("amount", Rgb::splat(0.5));
            let get = |i: usize| materials.get(i).cloned();
            match d.mix.and_then(|[a, b]| Some((get(a)?, get(b)?))) {
                Some((m1, m2)) => Material::Mix {
                    m1: Arc::new(m1),
                    m2: Arc::new(m2),
                    amount,
                },
                None => {
                    warn(
                        ctx.warnings,
                        &loc,
                        "mix material: namedmaterial1/namedmaterial2 not found; using matte Kd 0.5",
                    );
                    Material::default_matte()
                }
            }
        }
        other => {
            warn(
                ctx.warnings,
                &loc,
                format!("material type '{other}' is not supported; using matte Kd 0.5"),
            );
            p.mark_all_used();
            Material::default_matte()
        }
    };
    for q in p.unused() {
        warn(
            ctx.warnings,
            &q.loc,
            format!("material '{}': parameter '{}' is unused", d.ty, q.decl()),
        );
    }
    Ok(m)
}

/// Builds every texture and material of a scene: the result is indexed as
/// `SceneDesc::materials` (shapes with `material: None` use [`Material::default_matte`]).
pub fn build_all(
    scene: &pbrt::SceneDesc,
    cache: &mut ImageCache,
    warnings: &mut Vec<Warning>,
) -> Result<Vec<Material>, Error> {
    let textures = crate::texture::build_all(scene, cache, warnings)?;
    build_materials(scene, &textures, warnings)
}

/// Builds the materials of a scene from already-built textures.
pub fn build_materials(
    scene: &pbrt::SceneDesc,
    textures: &[BuiltTexture],
    warnings: &mut Vec<Warning>,
) -> Result<Vec<Material>, Error> {
    let resolve = |rel: &str, loc: &Loc| scene.resolve_at(rel, loc);
    let mut out = Vec::with_capacity(scene.materials.len());
    for d in &scene.materials {
        let m = {
            let mut ctx = BuildContext {
                textures,
                resolve: &resolve,
                warnings,
            };
            from_desc(d, &out, &mut ctx)?
        };
        out.push(m);
    }
    Ok(out)
}
