//! Textures (pbrt-v3's `constant`, `imagemap`, `scale`, `mix`, `checkerboard`), generic over
//! the value type ([`f32`] or [`Rgb`]), evaluated at a [`SurfaceInteraction`].
//!
//! Image textures are looked up **bilinearly at the finest level**. pbrt-v3 builds a MIPMap
//! (resampling non-power-of-two images up to a power of two with a Lanczos filter) and filters
//! trilinearly or with an EWA filter whose footprint comes from ray differentials. For the
//! comparisons we make (converged images of scenes whose textures are seen roughly at or above
//! texel resolution, e.g. veach-ajar's painting, table and door) the footprint is at most a
//! few texels, so the finest level gives the same mean with slightly more aliasing noise, which
//! the many samples per pixel average away; magnified regions are bilinear in both.

mod image;

pub use self::image::{Image, ImageCache, RawImage};

use crate::geometry::{Transform, Vec2, Vec3};
use crate::interaction::SurfaceInteraction;
use crate::spectrum::Rgb;
use pbrt::{Loc, TextureDesc, Warning};
use std::ops::{Add, Mul};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A texture value type: `f32` or [`Rgb`].
pub trait TexValue:
    Copy + Send + Sync + std::fmt::Debug + Add<Output = Self> + Mul<Output = Self> + Mul<f32, Output = Self> + 'static
{
    /// Zero.
    const ZERO: Self;
    /// One.
    const ONE: Self;
    /// From a linear RGB texel (floats take pbrt-v3's luminance `y()`).
    fn from_rgb(c: Rgb) -> Self;
    /// From a parameter's numbers (a float or an RGB).
    fn from_f64s(v: &[f64]) -> Self;
    /// Channel-wise map.
    fn map(self, f: impl Fn(f32) -> f32) -> Self;
    /// Looks up a parameter of this type that may name a texture (see [`float_param`] and
    /// [`spectrum_param`]).
    fn lookup(
        params: &pbrt::ParamSet,
        scope: &pbrt::TextureScope,
        name: &str,
        default: Option<Self>,
        ctx: &mut BuildContext<'_>,
        loc: &Loc,
    ) -> Result<Option<Arc<Texture<Self>>>, crate::error::Error>;
    /// The image table of this type in the cache.
    #[doc(hidden)]
    fn table(cache: &mut ImageCache) -> &mut std::collections::HashMap<image::ImageKey, Arc<Image<Self>>>;
}

impl TexValue for f32 {
    const ZERO: f32 = 0.0;
    const ONE: f32 = 1.0;
    fn from_rgb(c: Rgb) -> f32 {
        c.luminance()
    }
    fn from_f64s(v: &[f64]) -> f32 {
        v.first().copied().unwrap_or(0.0) as f32
    }
    fn map(self, f: impl Fn(f32) -> f32) -> f32 {
        f(self)
    }
    fn lookup(
        params: &pbrt::ParamSet,
        scope: &pbrt::TextureScope,
        name: &str,
        default: Option<f32>,
        ctx: &mut BuildContext<'_>,
        loc: &Loc,
    ) -> Result<Option<Arc<Texture<f32>>>, crate::error::Error> {
        float_param(params, scope, name, default, ctx, loc)
    }
    fn table(cache: &mut ImageCache) -> &mut std::collections::HashMap<image::ImageKey, Arc<Image<f32>>> {
        &mut cache.float
    }
}

impl TexValue for Rgb {
    const ZERO: Rgb = Rgb::BLACK;
    const ONE: Rgb = Rgb::WHITE;
    fn from_rgb(c: Rgb) -> Rgb {
        c
    }
    fn from_f64s(v: &[f64]) -> Rgb {
        match v {
            [r, g, b, ..] => Rgb::new(*r as f32, *g as f32, *b as f32),
            [x] => Rgb::splat(*x as f32),
            _ => Rgb::BLACK,
        }
    }
    fn map(self, f: impl Fn(f32) -> f32) -> Rgb {
        Rgb::map(self, f)
    }
    fn lookup(
        params: &pbrt::ParamSet,
        scope: &pbrt::TextureScope,
        name: &str,
        default: Option<Rgb>,
        ctx: &mut BuildContext<'_>,
        loc: &Loc,
    ) -> Result<Option<Arc<Texture<Rgb>>>, crate::error::Error> {
        spectrum_param(params, scope, name, default, ctx, loc)
    }
    fn table(cache: &mut ImageCache) -> &mut std::collections::HashMap<image::ImageKey, Arc<Image<Rgb>>> {
        &mut cache.rgb
    }
}

/// How a 2D texture finds its (s, t) coordinates (pbrt-v3's `TextureMapping2D`).
#[derive(Clone, Copy, Debug)]
pub enum Mapping2D {
    /// (s, t) = (su·u + du, sv·v + dv).
    Uv {
        /// u scale.
        su: f32,
        /// v scale.
        sv: f32,
        /// u offset.
        du: f32,
        /// v offset.
        dv: f32,
    },
    /// (θ/π, φ/2π) of the direction to the point in texture space.
    Spherical {
        /// World → texture space.
        world_to_texture: Transform,
    },
    /// ((π + atan2(y, x))/2π, z) in texture space.
    Cylindrical {
        /// World → texture space.
        world_to_texture: Transform,
    },
    /// (ds + p·v1, dt + p·v2) with p the world-space point (as pbrt-v3).
    Planar {
        /// s axis.
        vs: Vec3,
        /// t axis.
        vt: Vec3,
        /// s offset.
        ds: f32,
        /// t offset.
        dt: f32,
    },
}

impl Default for Mapping2D {
    fn default() -> Mapping2D {
        Mapping2D::Uv {
            su: 1.0,
            sv: 1.0,
            du: 0.0,
            dv: 0.0,
        }
    }
}

impl Mapping2D {
    /// The texture coordinates of an interaction.
    pub fn map(&self, si: &SurfaceInteraction) -> Vec2 {
        match *self {
            Mapping2D::Uv { su, sv, du, dv } => Vec2::new(su * si.uv.x + du, sv * si.uv.y + dv),
            Mapping2D::Spherical { world_to_texture } => {
                let v = world_to_texture.point(si.p).normalize_or_zero();
                Vec2::new(
                    crate::geometry::spherical_theta(v) * std::f32::consts::FRAC_1_PI,
                    crate::geometry::spherical_phi(v) * 0.5 * std::f32::consts::FRAC_1_PI,
                )
            }
            Mapping2D::Cylindrical { world_to_texture } => {
                let p = world_to_texture.point(si.p);
                Vec2::new(
                    (std::f32::consts::PI + p.y.atan2(p.x)) * 0.5 * std::f32::consts::FRAC_1_PI,
                    p.z,
                )
            }
            Mapping2D::Planar { vs, vt, ds, dt } => Vec2::new(ds + si.p.dot(vs), dt + si.p.dot(vt)),
        }
    }
}

/// What an image lookup does outside [0, 1]².
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Wrap {
    /// Tile the image.
    Repeat,
    /// Zero outside.
    Black,
    /// Extend the edge texels.
    Clamp,
}

/// A texture of values `T`.
#[derive(Clone, Debug)]
pub enum Texture<T: TexValue> {
    /// A constant.
    Constant(T),
    /// An image lookup: bilinear at the finest level (see the module documentation).
    Image {
        /// Texture coordinates.
        mapping: Mapping2D,
        /// The converted texels (gamma, scale and invert applied, as pbrt-v3 does before
        /// filtering), shared through the [`ImageCache`].
        image: Arc<Image<T>>,
        /// Behaviour outside [0, 1]².
        wrap: Wrap,
    },
    /// The product of two textures.
    Scale(Arc<Texture<T>>, Arc<Texture<T>>),
    /// (1 − amount)·tex1 + amount·tex2.
    Mix {
        /// First texture.
        tex1: Arc<Texture<T>>,
        /// Second texture.
        tex2: Arc<Texture<T>>,
        /// Blend factor.
        amount: Arc<Texture<f32>>,
    },
    /// A 2D checkerboard: tex1 where ⌊s⌋ + ⌊t⌋ is even, tex2 elsewhere (no antialiasing: with
    /// no ray differentials pbrt-v3's closed-form filter reduces to this point test).
    Checkerboard {
        /// Texture coordinates.
        mapping: Mapping2D,
        /// Even squares.
        tex1: Arc<Texture<T>>,
        /// Odd squares.
        tex2: Arc<Texture<T>>,
    },
}

impl<T: TexValue> Texture<T> {
    /// A constant texture.
    pub fn constant(v: T) -> Arc<Texture<T>> {
        Arc::new(Texture::Constant(v))
    }

    /// The texture's value at the interaction.
    pub fn evaluate(&self, si: &SurfaceInteraction) -> T {
        match self {
            Texture::Constant(v) => *v,
            Texture::Image { mapping, image, wrap } => image.bilerp(mapping.map(si), *wrap),
            Texture::Scale(a, b) => a.evaluate(si) * b.evaluate(si),
            Texture::Mix { tex1, tex2, amount } => {
                let t = amount.evaluate(si);
                // pbrt-v3 skips the evaluation of a texture whose weight is zero.
                let a = if t != 1.0 {
                    tex1.evaluate(si) * (1.0 - t)
                } else {
                    T::ZERO
                };
                let b = if t != 0.0 { tex2.evaluate(si) * t } else { T::ZERO };
                a + b
            }
            Texture::Checkerboard { mapping, tex1, tex2 } => {
                let st = mapping.map(si);
                let k = st.x.floor() as i64 + st.y.floor() as i64;
                if k.rem_euclid(2) == 0 {
                    tex1.evaluate(si)
                } else {
                    tex2.evaluate(si)
                }
            }
        }
    }

    /// The constant value, if the texture is a constant.
    pub fn as_constant(&self) -> Option<T> {
        match self {
            Texture::Constant(v) => Some(*v),
            _ => None,
        }
    }
}

/// A float texture.
pub type FloatTexture = Texture<f32>;
/// A spectrum (RGB) texture.
pub type SpectrumTexture = Texture<Rgb>;

/// A texture built from a `Texture` directive, in the namespace it was declared in.
#[derive(Clone, Debug)]
pub enum BuiltTexture {
    /// A `"float"` texture.
    Float(Arc<FloatTexture>),
    /// A `"spectrum"` (or `"color"`) texture.
    Spectrum(Arc<SpectrumTexture>),
    /// A texture whose class is not supported (a warning was issued; references to it fall
    /// back to the parameter's default, as pbrt-v3 does for undefined textures).
    Unsupported,
}

/// Scene-level context for building textures and materials: previously built textures
/// (indexed as [`pbrt::SceneDesc::textures`]), the image cache and the path resolver.
pub struct BuildContext<'a> {
    /// Textures built so far, indexed as `SceneDesc::textures`.
    pub textures: &'a [BuiltTexture],
    /// Resolves a path written at a location to a file (e.g. `SceneDesc::resolve_at`).
    pub resolve: &'a dyn Fn(&str, &Loc) -> PathBuf,
    /// Collected warnings.
    pub warnings: &'a mut Vec<Warning>,
}

fn warn(warnings: &mut Vec<Warning>, loc: &Loc, message: impl Into<String>) {
    warnings.push(Warning {
        loc: loc.clone(),
        message: message.into(),
    });
}

/// Looks up a float parameter that may be a texture reference (`"texture name" "tex"`), with
/// a default; used by materials and by textures that take textures.
pub fn float_param(
    params: &pbrt::ParamSet,
    scope: &pbrt::TextureScope,
    name: &str,
    default: Option<f32>,
    ctx: &mut BuildContext<'_>,
    loc: &Loc,
) -> Result<Option<Arc<FloatTexture>>, crate::error::Error> {
    let fallback = || default.map(Texture::constant);
    match params.float_or_texture(name)? {
        None => Ok(fallback()),
        Some(pbrt::FloatParam::Value(v)) => Ok(Some(Texture::constant(v as f32))),
        Some(pbrt::FloatParam::Texture(t)) => match scope.float(t).and_then(|i| ctx.textures.get(i)) {
            Some(BuiltTexture::Float(tex)) => Ok(Some(tex.clone())),
            _ => {
                let loc = params.get(name).map(|p| p.loc.clone()).unwrap_or_else(|| loc.clone());
                warn(
                    ctx.warnings,
                    &loc,
                    format!("float texture '{t}' for '{name}' is not defined; using the default"),
                );
                Ok(fallback())
            }
        },
    }
}

/// Looks up a spectrum parameter that may be a texture reference, with a default.
pub fn spectrum_param(
    params: &pbrt::ParamSet,
    scope: &pbrt::TextureScope,
    name: &str,
    default: Option<Rgb>,
    ctx: &mut BuildContext<'_>,
    loc: &Loc,
) -> Result<Option<Arc<SpectrumTexture>>, crate::error::Error> {
    let fallback = || default.map(Texture::constant);
    match params.rgb_or_texture(name)? {
        None => Ok(fallback()),
        Some(pbrt::SpectrumParam::Rgb(v)) => Ok(Some(Texture::constant(Rgb::from_f64(v)))),
        Some(pbrt::SpectrumParam::Texture(t)) => match scope.spectrum(t).and_then(|i| ctx.textures.get(i)) {
            Some(BuiltTexture::Spectrum(tex)) => Ok(Some(tex.clone())),
            _ => {
                let loc = params.get(name).map(|p| p.loc.clone()).unwrap_or_else(|| loc.clone());
                warn(
                    ctx.warnings,
                    &loc,
                    format!("spectrum texture '{t}' for '{name}' is not defined; using the default"),
                );
                Ok(fallback())
            }
        },
    }
}

/// A `T`-valued parameter of a texture directive (float or spectrum namespace by `T`).
fn tex_param<T: TexValue>(
    d: &TextureDesc,
    name: &str,
    default: T,
    ctx: &mut BuildContext<'_>,
) -> Result<Arc<Texture<T>>, crate::error::Error> {
    let t = T::lookup(&d.params, &d.texture_scope, name, Some(default), ctx, &d.loc)?;
    Ok(t.unwrap_or_else(|| Texture::constant(default)))
}

fn mapping_from(d: &TextureDesc, ctx: &mut BuildContext<'_>) -> Result<Mapping2D, crate::error::Error> {
    let p = &d.params;
    let f = |n: &str, def: f64| -> Result<f32, crate::error::Error> { Ok(p.float(n, def)? as f32) };
    let ty = p.string("mapping", "uv")?;
    let to_tex = || {
        crate::geometry::Transform::from_rows_f64(&d.object_to_world)
            .map(|t| t.inverse())
            .unwrap_or(Transform::IDENTITY)
    };
    Ok(match ty.as_str() {
        "uv" => Mapping2D::Uv {
            su: f("uscale", 1.0)?,
            sv: f("vscale", 1.0)?,
            du: f("udelta", 0.0)?,
            dv: f("vdelta", 0.0)?,
        },
        "spherical" => Mapping2D::Spherical {
            world_to_texture: to_tex(),
        },
        "cylindrical" => Mapping2D::Cylindrical {
            world_to_texture: to_tex(),
        },
        "planar" => {
            let v = |n: &str, def: [f64; 3]| -> Result<Vec3, crate::error::Error> {
                let a = p.vector3(n)?.unwrap_or(def);
                Ok(Vec3::new(a[0] as f32, a[1] as f32, a[2] as f32))
            };
            Mapping2D::Planar {
                vs: v("v1", [1.0, 0.0, 0.0])?,
                vt: v("v2", [0.0, 1.0, 0.0])?,
                ds: f("udelta", 0.0)?,
                dt: f("vdelta", 0.0)?,
            }
        }
        other => {
            warn(
                ctx.warnings,
                &d.loc,
                format!("2D texture mapping '{other}' unknown; using uv"),
            );
            Mapping2D::default()
        }
    })
}

fn build_typed<T: TexValue>(
    d: &TextureDesc,
    ctx: &mut BuildContext<'_>,
    cache: &mut ImageCache,
) -> Result<Option<Arc<Texture<T>>>, crate::error::Error> {
    let p = &d.params;
    let tex = match d.class.as_str() {
        "constant" => return Ok(Some(tex_param::<T>(d, "value", T::ONE, ctx)?)),
        "scale" => Texture::Scale(tex_param(d, "tex1", T::ONE, ctx)?, tex_param(d, "tex2", T::ONE, ctx)?),
        "mix" => Texture::Mix {
            tex1: tex_param(d, "tex1", T::ZERO, ctx)?,
            tex2: tex_param(d, "tex2", T::ONE, ctx)?,
            amount: tex_param::<f32>(d, "amount", 0.5, ctx)?,
        },
        "checkerboard" => {
            let dim = p.int("dimension", 2)?;
            if dim != 2 {
                warn(
                    ctx.warnings,
                    &d.loc,
                    format!("{dim}D checkerboard texture not supported"),
                );
                return Ok(None);
            }
            let _ = p.string("aamode", "closedform")?;
            Texture::Checkerboard {
                mapping: mapping_from(d, ctx)?,
                tex1: tex_param(d, "tex1", T::ONE, ctx)?,
                tex2: tex_param(d, "tex2", T::ZERO, ctx)?,
            }
        }
        "imagemap" => {
            let mapping = mapping_from(d, ctx)?;
            let _ = p.float("maxanisotropy", 8.0)?;
            let _ = p.bool("trilinear", false)?;
            let wrap = match p.string("wrap", "repeat")?.as_str() {
                "black" => Wrap::Black,
                "clamp" => Wrap::Clamp,
                "repeat" => Wrap::Repeat,
                other => {
                    warn(
                        ctx.warnings,
                        &d.loc,
                        format!("unknown wrap mode '{other}'; using repeat"),
                    );
                    Wrap::Repeat
                }
            };
            let scale = p.float("scale", 1.0)? as f32;
            let invert = p.bool("invert", false)?;
            let Some(filename) = p.find_string("filename")? else {
                return Err(crate::error::Error::at(
                    &d.loc,
                    "imagemap texture needs a 'string filename'",
                ));
            };
            let filename = filename.to_string();
            let path = (ctx.resolve)(&filename, &d.loc);
            let gamma = p.bool("gamma", is_8bit_ext(&path))?;
            let image = cache
                .get::<T>(&path, gamma, scale, invert)
                .map_err(|e| crate::error::Error::at(&d.loc, e))?;
            Texture::Image { mapping, image, wrap }
        }
        other => {
            warn(
                ctx.warnings,
                &d.loc,
                format!(
                    "texture class '{other}' is not supported; references to '{}' use the parameter defaults",
                    d.name
                ),
            );
            return Ok(None);
        }
    };
    Ok(Some(Arc::new(tex)))
}

fn is_8bit_ext(path: &Path) -> bool {
    matches!(
        path.extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase())
            .as_deref(),
        Some("tga") | Some("png")
    )
}

/// Builds the texture of one `Texture` directive. `ctx.textures` must hold the textures
/// defined before it (indexed as `SceneDesc::textures`). Unsupported classes give
/// [`BuiltTexture::Unsupported`] and a warning; unused parameters are warned about; a missing
/// or undecodable image is an error naming the path and the directive's file:line.
pub fn from_desc(
    d: &TextureDesc,
    ctx: &mut BuildContext<'_>,
    cache: &mut ImageCache,
) -> Result<BuiltTexture, crate::error::Error> {
    let built = match d.kind.as_str() {
        "float" => build_typed::<f32>(d, ctx, cache)?.map(BuiltTexture::Float),
        "spectrum" | "color" | "rgb" => build_typed::<Rgb>(d, ctx, cache)?.map(BuiltTexture::Spectrum),
        other => {
            warn(
                ctx.warnings,
                &d.loc,
                format!("texture type '{other}' unknown (expected float or spectrum)"),
            );
            None
        }
    };
    let Some(b) = built else {
        d.params.mark_all_used();
        return Ok(BuiltTexture::Unsupported);
    };
    for p in d.params.unused() {
        warn(
            ctx.warnings,
            &p.loc,
            format!("texture '{}': parameter '{}' is unused", d.name, p.decl()),
        );
    }
    Ok(b)
}

/// Builds every texture of a scene, in order (later textures may reference earlier ones).
pub fn build_all(
    scene: &pbrt::SceneDesc,
    cache: &mut ImageCache,
    warnings: &mut Vec<Warning>,
) -> Result<Vec<BuiltTexture>, crate::error::Error> {
    let resolve = |rel: &str, loc: &Loc| scene.resolve_at(rel, loc);
    let mut out: Vec<BuiltTexture> = Vec::with_capacity(scene.textures.len());
    for d in &scene.textures {
        let b = {
            let mut ctx = BuildContext {
                textures: &out,
                resolve: &resolve,
                warnings,
            };
            from_desc(d, &mut ctx, cache)?
        };
        out.push(b);
    }
    Ok(out)
}
