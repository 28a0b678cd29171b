//! From a parsed pbrt-v3 description to a [`Scene`]: shapes into world space, materials,
//! lights, camera, film and integrator settings, with pbrt-v3's defaults and conventions.

use super::names::{PBRT_ACCELERATORS, PBRT_AREA_LIGHTS, PBRT_LIGHTS, PBRT_MATERIALS, PBRT_SHAPES, PBRT_TEXTURES};
use super::{Primitive, Scene, SceneSettings};
use crate::accel::{BruteForce, Bvh, RayCaster};
use crate::camera::Camera;
use crate::error::{Error, Result};
use crate::film::filter::Filter;
use crate::film::params::FilmSettings;
use crate::geometry::{Bounds3, Frame, Transform, Vec2, Vec3};
use crate::light::Light;
use crate::material::Material;
use crate::sampler::{SamplerConfig, SamplerKind};
use crate::sampling::Distribution1D;
use crate::shape::{Disk, Shape, Sphere, TriangleMesh};
use crate::spectrum::Rgb;
use pbrt::{Loc, ParamSet, SceneDesc};
use std::path::Path;
use std::sync::Arc;

/// The largest film side accepted (a larger one is surely a typo and would exhaust memory).
pub const MAX_RESOLUTION: u32 = 65536;

/// The largest film accepted, in pixels (16384²): the film keeps about 60 bytes per pixel
/// (sums, weights, splats and a tile copy while rendering), so this is already ~16 GB; more
/// would exhaust the memory of any machine this runs on.
pub const MAX_FILM_PIXELS: u64 = 1 << 28;

/// The largest samples-per-pixel count accepted from a scene or the command line.
pub const MAX_PIXEL_SAMPLES: u64 = 1 << 24;

/// Which ray-casting back-end to build.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum AccelKind {
    /// Our 4-wide BVH ([`crate::accel::Bvh`], default).
    #[default]
    Bvh,
    /// `obvhs`'s compressed wide BVH ([`crate::accel::Cwbvh`]), for comparisons.
    Cwbvh,
    /// Test every primitive (for tests).
    BruteForce,
    /// Intel Embree 3 ([`crate::accel::Embree`]; cargo feature `embree`, needs the system's
    /// libembree3).
    #[cfg(feature = "embree")]
    Embree,
}

/// Options of the loader.
#[derive(Clone, Debug, Default)]
pub struct LoadOptions {
    /// Film resolution override (the camera keeps its framing: fov on the shorter axis).
    pub resolution: Option<(u32, u32)>,
    /// Ray-casting back-end.
    pub accel: AccelKind,
}

/// Loads a pbrt-v3 scene file.
pub fn load_scene(path: &Path, opts: &LoadOptions) -> Result<Scene> {
    let desc = pbrt::parse_file(path)?;
    build(&desc, opts, path.display().to_string())
}

/// Loads a scene from text (e.g. the built-in scene); relative paths resolve against
/// `virtual_path`'s directory.
pub fn load_scene_str(text: &str, virtual_path: &Path, opts: &LoadOptions) -> Result<Scene> {
    let desc = pbrt::parse_str(text, virtual_path)?;
    build(&desc, opts, virtual_path.display().to_string())
}

fn transform(m: &pbrt::Matrix4, loc: &Loc) -> Result<Transform> {
    Transform::from_rows_f64(m).ok_or_else(|| Error::at(loc, "singular or non-finite transform"))
}

fn v3(p: [f64; 3]) -> Vec3 {
    Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32)
}

fn warn_unused(params: &ParamSet, what: &str, loc: &Loc, warnings: &mut Vec<String>) {
    for p in params.unused() {
        warnings.push(format!("{loc}: {what}: parameter \"{}\" unused (ignored)", p.decl()));
    }
}

fn rgb_param(params: &ParamSet, name: &str, default: Rgb) -> Result<Rgb> {
    Ok(params.rgb(name)?.map(Rgb::from_f64).unwrap_or(default))
}

/// Builds the scene from a description.
pub fn build(desc: &SceneDesc, opts: &LoadOptions, name: String) -> Result<Scene> {
    let mut warnings: Vec<String> = desc.warnings.iter().map(|w| w.to_string()).collect();

    // --- Film, filter, sampler, integrator.
    let (film, film_warnings) = FilmSettings::from_directive(desc.film.as_ref())?;
    warnings.extend(film_warnings.iter().map(|w| w.to_string()));
    let mut resolution = film.full_resolution;
    if let Some(r) = opts.resolution {
        resolution = r;
    }
    if resolution.0 > MAX_RESOLUTION || resolution.1 > MAX_RESOLUTION {
        let at = desc.film.as_ref().map(|f| format!("{}: ", f.loc)).unwrap_or_default();
        return Err(Error::msg(format!(
            "{at}film resolution {}x{} is larger than the limit {MAX_RESOLUTION}x{MAX_RESOLUTION}",
            resolution.0, resolution.1
        )));
    }
    let pixels = resolution.0 as u64 * resolution.1 as u64;
    if pixels > MAX_FILM_PIXELS {
        let at = desc.film.as_ref().map(|f| format!("{}: ", f.loc)).unwrap_or_default();
        return Err(Error::msg(format!(
            "{at}film resolution {}x{} is {pixels} pixels, more than the limit {MAX_FILM_PIXELS} (the film would need about {} GB)",
            resolution.0,
            resolution.1,
            pixels * std::mem::size_of::<crate::film::PixelAccumulator>() as u64 / 1_000_000_000
        )));
    }
    let (crop_window, film_scale, filename) = (film.crop_window, film.scale, Some(film.filename.clone()));
    let (filter, filter_warning) = Filter::from_directive(desc.filter.as_ref())?;
    warnings.extend(filter_warning.map(|w| w.to_string()));
    let (integrator, max_depth) = match &desc.integrator {
        Some(d) => {
            let md = d.params.int("maxdepth", 5)?;
            if !(0..=100_000).contains(&md) {
                return Err(Error::at(&d.loc, format!("maxdepth {md} out of range")));
            }
            (d.name.clone(), md as u32)
        }
        None => ("path".to_string(), 5),
    };
    let sampler_config = match &desc.sampler {
        Some(d) => match SamplerConfig::from_params(&d.name, &d.params) {
            Ok((cfg, w)) => {
                warnings.extend(w.into_iter().map(|w| format!("{}: {w}", d.loc)));
                cfg
            }
            Err(e) if SamplerKind::from_name(&d.name).is_none() => {
                warnings.push(format!("{}: {}: using \"sobol\"", d.loc, e.message));
                let mut cfg = SamplerConfig::new(SamplerKind::Sobol);
                cfg.pixel_samples = d.params.int("pixelsamples", 16)?.max(1) as u64;
                cfg
            }
            Err(e) => return Err(e.into()),
        },
        None => SamplerConfig::new(SamplerKind::Halton),
    };
    let pixel_samples = match sampler_config.kind {
        SamplerKind::Stratified => sampler_config.x_samples as u64 * sampler_config.y_samples as u64,
        _ => sampler_config.pixel_samples,
    };
    if pixel_samples > MAX_PIXEL_SAMPLES {
        let at = desc
            .sampler
            .as_ref()
            .map(|d| format!("{}: ", d.loc))
            .unwrap_or_default();
        return Err(Error::msg(format!(
            "{at}{pixel_samples} samples per pixel is more than the limit {MAX_PIXEL_SAMPLES}"
        )));
    }
    let pixel_samples = pixel_samples as u32;
    if let Some(f) = &desc.film {
        if f.params.find_float("maxsampleluminance")?.is_some() {
            warnings.push(format!(
                "{}: Film: \"maxsampleluminance\" is not applied (samples are not clamped)",
                f.loc
            ));
        }
    }
    for (d, what) in [
        (&desc.film, "Film"),
        (&desc.filter, "PixelFilter"),
        (&desc.sampler, "Sampler"),
        (&desc.integrator, "Integrator"),
    ] {
        if let Some(d) = d {
            warn_unused(&d.params, what, &d.loc, &mut warnings);
        }
    }
    if let Some(d) = &desc.accelerator {
        // The ray-casting back-end is ours (`LoadOptions::accel`); pbrt-v3's BVH is the closest.
        if d.name != "bvh" {
            let what = if PBRT_ACCELERATORS.contains(&d.name.as_str()) {
                "not supported"
            } else {
                "unknown"
            };
            warnings.push(format!("{}: Accelerator \"{}\" {what}: using the BVH", d.loc, d.name));
        }
        warn_unused(&d.params, "Accelerator", &d.loc, &mut warnings);
    }

    // --- Materials.
    check_names_and_references(desc)?;
    let (materials, default_material) = build_materials(desc, &mut warnings)?;

    // --- Shapes.
    let mut meshes: Vec<TriangleMesh> = Vec::new();
    let mut prims: Vec<Primitive> = Vec::new();
    let mut lights: Vec<Light> = Vec::new();
    let mut light_media: Vec<Option<u32>> = Vec::new();
    let mut medium_interfaces: Vec<Option<crate::medium::MediumInterface>> = Vec::new();
    // --- Media.
    let media = desc
        .media
        .iter()
        .map(|m| super::media::build_medium(m, &mut warnings))
        .collect::<Result<Vec<_>>>()?;
    for (shape, o2w) in desc.world_shapes() {
        let loc = &shape.loc;
        let t = transform(&o2w, loc)?;
        let flip = shape.reverse_orientation ^ t.swaps_handedness();
        let mi = shape.medium_interface;
        let medium_interface = mi.is_transition().then(|| crate::medium::MediumInterface {
            inside: mi.inside.map(|i| i as u32),
            outside: mi.outside.map(|i| i as u32),
        });
        let material = match shape.material {
            Some(i) => {
                let m = &desc.materials[i];
                if m.ty.is_empty() || m.ty == "none" || m.ty == "interface" {
                    None
                } else {
                    Some(i as u32)
                }
            }
            None => Some(default_material),
        };
        let area = match &shape.area_light {
            Some(al) => {
                let l_emit = emission(&al.params, "L", &al.loc)?;
                let two_sided = al.params.bool("twosided", false)?;
                al.params.find_int("samples")?;
                al.params.find_int("nsamples")?;
                warn_unused(&al.params, "AreaLightSource", &al.loc, &mut warnings);
                Some((l_emit, two_sided))
            }
            None => None,
        };
        let mut new_shapes: Vec<Shape> = Vec::new();
        match shape.name.as_str() {
            "trianglemesh" | "plymesh" => {
                let mesh = if shape.name == "trianglemesh" {
                    triangle_mesh_from_params(&shape.params, loc)?
                } else {
                    let file = shape
                        .params
                        .find_string("filename")?
                        .ok_or_else(|| Error::at(loc, "plymesh without \"filename\""))?;
                    let path = desc.resolve_at(file, loc);
                    let ply = pbrt::ply::read_ply(&path).map_err(|e| Error::msg(format!("{loc}: {e}")))?;
                    TriangleMesh {
                        p: ply.positions.iter().map(|p| Vec3::from(*p)).collect(),
                        n: ply.normals.map(|n| n.iter().map(|n| Vec3::from(*n)).collect()),
                        uv: ply.uvs.map(|uv| uv.iter().map(|uv| Vec2::from(*uv)).collect()),
                        indices: ply.indices,
                        flip_normals: false,
                        cache: Default::default(),
                    }
                };
                for name in ["alpha", "shadowalpha"] {
                    if let Some(p) = shape.params.get(name) {
                        p.mark_used();
                        warnings.push(format!(
                            "{loc}: \"{name}\" masks are not supported: the shape is opaque"
                        ));
                    }
                }
                if let Some(p) = shape.params.get("discarddegenerateUVs") {
                    p.mark_used();
                }
                warn_unused(&shape.params, "Shape", loc, &mut warnings);
                let mut mesh = mesh;
                mesh.p.iter_mut().for_each(|p| *p = t.point(*p));
                if let Some(n) = &mut mesh.n {
                    let mut bad = 0usize;
                    n.iter_mut().for_each(|n| {
                        let w = t.normal(*n);
                        *n = w.normalize_or_zero();
                        if *n == Vec3::ZERO {
                            bad += 1;
                        }
                    });
                    if bad > 0 {
                        warnings.push(format!(
                            "{loc}: {bad} zero-length normals (the geometric normal is used there)"
                        ));
                    }
                }
                mesh.flip_normals = flip;
                let mesh_idx = meshes.len() as u32;
                let mut degenerate = 0usize;
                for tri in 0..mesh.triangle_count() {
                    if !(mesh.area(tri) > 0.0) {
                        degenerate += 1;
                        continue;
                    }
                    new_shapes.push(Shape::Triangle {
                        mesh: mesh_idx,
                        tri: tri as u32,
                    });
                }
                if degenerate > 0 {
                    warnings.push(format!("{loc}: {degenerate} degenerate (zero-area) triangles skipped"));
                }
                meshes.push(mesh);
            }
            "sphere" => {
                let radius = shape.params.float("radius", 1.0)? as f32;
                let zmin = shape.params.float("zmin", -(radius as f64))?;
                let zmax = shape.params.float("zmax", radius as f64)?;
                let phimax = shape.params.float("phimax", 360.0)?;
                if zmin > -(radius as f64) || zmax < radius as f64 || phimax < 360.0 {
                    warnings.push(format!(
                        "{loc}: partial spheres are not supported: rendering the full sphere"
                    ));
                }
                warn_unused(&shape.params, "Shape", loc, &mut warnings);
                if radius < 0.0 {
                    return Err(Error::at(loc, format!("sphere with negative radius {radius}")));
                }
                if radius > 0.0 {
                    new_shapes.push(Shape::Sphere(Sphere::new(t, radius, flip)));
                } else {
                    warnings.push(format!("{loc}: sphere with radius {radius} skipped"));
                }
            }
            "disk" => {
                let height = shape.params.float("height", 0.0)? as f32;
                let radius = shape.params.float("radius", 1.0)? as f32;
                let inner_radius = shape.params.float("innerradius", 0.0)? as f32;
                if shape.params.float("phimax", 360.0)? < 360.0 {
                    warnings.push(format!(
                        "{loc}: partial disks are not supported: rendering the full disk"
                    ));
                }
                if radius < 0.0 || inner_radius < 0.0 || inner_radius > radius {
                    return Err(Error::at(
                        loc,
                        format!("disk radii must satisfy 0 <= innerradius <= radius (innerradius {inner_radius}, radius {radius})"),
                    ));
                }
                warn_unused(&shape.params, "Shape", loc, &mut warnings);
                new_shapes.push(Shape::Disk(Disk {
                    object_to_world: t,
                    height,
                    radius,
                    inner_radius,
                    flip_normals: flip,
                }));
            }
            other => {
                warnings.push(format!("{loc}: unsupported shape \"{other}\" skipped"));
                shape.params.mark_all_used();
            }
        }
        let mut unusable = 0usize;
        for s in new_shapes {
            if !usable_geometry(&s, &meshes) {
                unusable += 1;
                continue;
            }
            let area_light = area.map(|(l_emit, two_sided)| {
                let a = s.area(&meshes);
                light_media.push(mi.outside.map(|i| i as u32));
                lights.push(Light::Area {
                    prim: prims.len() as u32,
                    shape: s.clone(),
                    l_emit,
                    two_sided,
                    area: a,
                });
                (lights.len() - 1) as u32
            });
            prims.push(Primitive {
                shape: s,
                material,
                area_light,
            });
            medium_interfaces.push(medium_interface);
        }
        if unusable > 0 {
            warnings.push(format!(
                "{loc}: {unusable} primitives with non-finite, huge (beyond {MAX_COORDINATE:e}) or zero-area geometry skipped"
            ));
        }
    }
    let meshes = Arc::new(meshes);
    let bounds = prims
        .iter()
        .fold(Bounds3::EMPTY, |b, p| b.union(p.shape.bounds(&meshes)));

    // --- Light sources.
    for ld in &desc.lights {
        let d = &ld.directive;
        let t = transform(&ld.light_to_world, &d.loc)?;
        let light = match d.name.as_str() {
            "point" => {
                let from = d.params.point3("from")?.map(v3).unwrap_or(Vec3::ZERO);
                Some(Light::Point {
                    pos: t.point(from),
                    intensity: emission(&d.params, "I", &d.loc)?,
                })
            }
            "spot" => {
                let from = d.params.point3("from")?.map(v3).unwrap_or(Vec3::ZERO);
                let to = d.params.point3("to")?.map(v3).unwrap_or(Vec3::Z);
                let cone = d.params.float("coneangle", 30.0)? as f32;
                let delta = d.params.float("conedelta", 5.0)? as f32;
                let axis = t.vector(to - from).normalize_or_zero();
                if axis == Vec3::ZERO {
                    return Err(Error::at(&d.loc, "spot light with from == to"));
                }
                Some(Light::Spot {
                    pos: t.point(from),
                    frame: Frame::from_normal(axis),
                    intensity: emission(&d.params, "I", &d.loc)?,
                    cos_total_width: cone.to_radians().cos(),
                    cos_falloff_start: (cone - delta).to_radians().cos(),
                })
            }
            "distant" => {
                let from = d.params.point3("from")?.map(v3).unwrap_or(Vec3::ZERO);
                let to = d.params.point3("to")?.map(v3).unwrap_or(Vec3::Z);
                let w = t.vector(from - to).normalize_or_zero();
                if w == Vec3::ZERO {
                    return Err(Error::at(&d.loc, "distant light with from == to"));
                }
                Some(Light::Distant {
                    w,
                    l: emission(&d.params, "L", &d.loc)?,
                    world: (Vec3::ZERO, 1.0),
                })
            }
            "infinite" | "exinfinite" => {
                let l = emission(&d.params, "L", &d.loc)?;
                d.params.find_int("samples")?;
                d.params.find_int("nsamples")?;
                let map = match d.params.find_string("mapname")? {
                    Some(file) => {
                        let path = desc.resolve_at(file, &d.loc);
                        check_regular_file(&path, &d.loc)?;
                        let img =
                            crate::film::io::read_image(&path).map_err(|e| Error::msg(format!("{}: {e}", d.loc)))?;
                        let mut pixels = img.pixels;
                        let mut bad = 0usize;
                        for p in &mut pixels {
                            if !(p.r >= 0.0
                                && p.g >= 0.0
                                && p.b >= 0.0
                                && p.r.is_finite()
                                && p.g.is_finite()
                                && p.b.is_finite())
                            {
                                *p = Rgb::BLACK;
                                bad += 1;
                            }
                        }
                        if bad > 0 {
                            warnings.push(format!(
                                "{}: {bad} NaN, infinite or negative texels of \"{file}\" set to black",
                                d.loc
                            ));
                        }
                        Some(Arc::new(crate::light::EnvMap::new(img.width, img.height, pixels)))
                    }
                    None => None,
                };
                Some(Light::Infinite {
                    light_to_world: t,
                    l,
                    map,
                    world: (Vec3::ZERO, 1.0),
                })
            }
            other => {
                warnings.push(format!("{}: unsupported light \"{other}\" skipped", d.loc));
                d.params.mark_all_used();
                None
            }
        };
        warn_unused(&d.params, "LightSource", &d.loc, &mut warnings);
        if let Some(l) = light {
            lights.push(l);
            light_media.push(ld.medium.map(|i| i as u32));
        }
    }
    // --- Camera (before the lights at infinity, whose disk in a medium depends on it).
    let camera = build_camera(desc, resolution, crop_window, &mut warnings)?;
    let (center, radius) = bounds.bounding_sphere();
    let media_sphere = super::media_sphere_of(&bounds, radius.max(1e-3), &camera);
    // A light at infinity in a medium lights all of it, out to where media end: then every
    // light at infinity emits through the media sphere's disk (escaped rays stand for them all).
    let in_medium = lights
        .iter()
        .zip(&light_media)
        .any(|(l, m)| m.is_some() && l.is_at_infinity());
    let disk = if in_medium {
        media_sphere
    } else {
        (center, radius.max(1e-3))
    };
    for l in &mut lights {
        l.preprocess(disk.0, disk.1);
    }
    let powers: Vec<f32> = lights.iter().map(|l| l.power().luminance()).collect();
    if lights.is_empty() {
        warnings.push("the scene has no lights: the image will be black".to_string());
    } else if powers.iter().all(|&p| !(p > 0.0)) {
        warnings.push("every light has zero power: the image will be black".to_string());
    } else if let n @ 1.. = powers.iter().filter(|&&p| !(p > 0.0)).count() {
        warnings.push(format!(
            "{n} of the {} lights have zero power (never sampled)",
            lights.len()
        ));
    }
    if powers.iter().any(|p| !p.is_finite()) {
        return Err(Error::msg(
            "a light's total power overflows single precision (huge emission times a huge area or scene)",
        ));
    }
    let light_distribution = Distribution1D::new(&powers);
    let infinite_lights = lights
        .iter()
        .enumerate()
        .filter(|(_, l)| l.is_infinite())
        .map(|(i, _)| i as u32)
        .collect();

    let accel: Box<dyn RayCaster> = match opts.accel {
        AccelKind::Bvh => Box::new(Bvh::build(
            &prims.iter().map(|p| p.shape.clone()).collect::<Vec<_>>(),
            meshes.clone(),
        )),
        AccelKind::Cwbvh => Box::new(crate::accel::Cwbvh::build(
            &prims.iter().map(|p| p.shape.clone()).collect::<Vec<_>>(),
            meshes.clone(),
        )),
        AccelKind::BruteForce => Box::new(BruteForce::new(
            &prims.iter().map(|p| p.shape.clone()).collect::<Vec<_>>(),
            meshes.clone(),
        )),
        #[cfg(feature = "embree")]
        AccelKind::Embree => Box::new(crate::accel::Embree::build(
            &prims.iter().map(|p| p.shape.clone()).collect::<Vec<_>>(),
            meshes.clone(),
        )?),
    };

    let pass_through = prims.iter().any(|p| p.material.is_none());
    let light_pixels = Light::pixels_covered_by_emitters(&lights, &meshes, &camera);
    Ok(Scene {
        light_pixels,
        meshes,
        pass_through,
        prims,
        materials,
        lights,
        infinite_lights,
        light_distribution,
        camera,
        accel,
        bounds,
        world_radius: radius.max(1e-3),
        infinity_disk_radius: disk.1,
        media_end: media_sphere,
        settings: SceneSettings {
            integrator,
            max_depth,
            sampler_config,
            pixel_samples,
            resolution,
            crop_window,
            film_scale,
            filename,
            filter,
            integrator_directive: desc.integrator.clone(),
        },
        warnings,
        name,
        media,
        medium_interfaces: if medium_interfaces.iter().any(Option::is_some) {
            medium_interfaces
        } else {
            Vec::new()
        },
        camera_medium: desc.camera.as_ref().and_then(|c| c.medium).map(|i| i as u32),
        light_media,
        media_locs: desc.media.iter().map(|m| m.loc.to_string()).collect(),
    })
}

/// The largest world-space coordinate accepted: farther geometry (surely a mistake, or an
/// overflow of a huge transform) would overflow the ray-casting arithmetic (the BVH builder's
/// surface areas, extent², overflowed f32 and made it index out of bounds at 1e30).
const MAX_COORDINATE: f32 = 1e12;

/// Whether a shape can be put in the acceleration structure and sampled: finite bounds within
/// [`MAX_COORDINATE`] and a finite, positive area (the BVH builder indexes by centroid and
/// light sampling divides by the area: a NaN or infinity there would panic or poison the image).
fn usable_geometry(s: &Shape, meshes: &[TriangleMesh]) -> bool {
    let b = s.bounds(meshes);
    let inside = |v: Vec3| v.is_finite() && v.abs().max_element() <= MAX_COORDINATE;
    let area = s.area(meshes);
    inside(b.min) && inside(b.max) && area.is_finite() && area > 0.0
}

/// An emission or intensity: every channel finite (as f32) and non-negative, else an error at
/// the directive.
fn emission(params: &ParamSet, name: &str, loc: &Loc) -> Result<Rgb> {
    let v = rgb_param(params, name, Rgb::WHITE)? * rgb_param(params, "scale", Rgb::WHITE)?;
    if !(v.r.is_finite() && v.g.is_finite() && v.b.is_finite()) {
        return Err(Error::at(
            loc,
            format!("\"{name}\" (times \"scale\") is not finite in single precision"),
        ));
    }
    if v.r < 0.0 || v.g < 0.0 || v.b < 0.0 {
        return Err(Error::at(loc, format!("\"{name}\" (times \"scale\") is negative")));
    }
    Ok(v)
}

fn check_name(kind: &str, name: &str, known: &[&str], loc: &Loc) -> Result<()> {
    if known.contains(&name) {
        return Ok(());
    }
    Err(Error::at(
        loc,
        format!(
            "unknown {kind} \"{name}\" (pbrt-v3 has: {})",
            known
                .iter()
                .filter(|k| !k.is_empty())
                .copied()
                .collect::<Vec<_>>()
                .join(", ")
        ),
    ))
}

/// Every `texture` parameter names a texture defined before it (in either namespace).
fn check_texture_refs(params: &ParamSet, scope: &pbrt::TextureScope) -> Result<()> {
    for p in &params.params {
        if let (pbrt::ParamType::Texture, pbrt::ParamValue::Str(names)) = (p.ty, &p.value) {
            for n in names {
                if scope.float(n).is_none() && scope.spectrum(n).is_none() {
                    return Err(Error::at(
                        &p.loc,
                        format!("parameter '{}': no texture named \"{n}\" is defined here", p.decl()),
                    ));
                }
            }
        }
    }
    Ok(())
}

/// Names that pbrt-v3 does not know (shapes, lights, materials, texture classes, area lights)
/// and references to undefined textures are errors at their directive; image files that
/// textures and lights read must be regular files.
fn check_names_and_references(desc: &SceneDesc) -> Result<()> {
    for t in &desc.textures {
        check_name("texture class", &t.class, PBRT_TEXTURES, &t.loc)?;
        check_texture_refs(&t.params, &t.texture_scope)?;
        if let Some(p) = t.params.get("filename") {
            if let pbrt::ParamValue::Str(v) = &p.value {
                for f in v {
                    check_regular_file(&desc.resolve_at(f, &t.loc), &p.loc)?;
                }
            }
        }
    }
    for m in &desc.materials {
        check_name("material type", &m.ty, PBRT_MATERIALS, &m.loc)?;
        check_texture_refs(&m.params, &m.texture_scope)?;
    }
    for (s, _) in desc.world_shapes() {
        check_name("shape", &s.name, PBRT_SHAPES, &s.loc)?;
        check_texture_refs(&s.params, &s.texture_scope)?;
        if let Some(al) = &s.area_light {
            check_name("area light", &al.name, PBRT_AREA_LIGHTS, &al.loc)?;
        }
    }
    for l in &desc.lights {
        check_name("light", &l.directive.name, PBRT_LIGHTS, &l.directive.loc)?;
    }
    Ok(())
}

/// A file the scene names must exist and be a regular file (not a directory or a device).
fn check_regular_file(path: &Path, loc: &Loc) -> Result<()> {
    match std::fs::metadata(path) {
        Ok(m) if m.is_file() => Ok(()),
        Ok(_) => Err(Error::at(loc, format!("'{}' is not a regular file", path.display()))),
        Err(e) => Err(Error::at(loc, format!("cannot read '{}': {e}", path.display()))),
    }
}

fn triangle_mesh_from_params(params: &ParamSet, loc: &Loc) -> Result<TriangleMesh> {
    let p = params
        .points3("P")?
        .ok_or_else(|| Error::at(loc, "trianglemesh without \"P\""))?;
    let indices = match params.ints("indices")? {
        Some(i) => i.to_vec(),
        None if p.len() == 3 => vec![0, 1, 2],
        None => return Err(Error::at(loc, "trianglemesh without \"indices\"")),
    };
    if indices.len() % 3 != 0 {
        return Err(Error::at(
            loc,
            format!(
                "trianglemesh \"indices\" has {} values, not a multiple of 3",
                indices.len()
            ),
        ));
    }
    if let Some(bad) = indices.iter().find(|&&i| i < 0 || i as usize >= p.len()) {
        return Err(Error::at(
            loc,
            format!("trianglemesh index {bad} out of range ({} points)", p.len()),
        ));
    }
    let n = params.normals("N")?;
    if let Some(n) = &n {
        if n.len() != p.len() {
            return Err(Error::at(
                loc,
                format!("trianglemesh has {} \"N\" for {} \"P\"", n.len(), p.len()),
            ));
        }
    }
    let uv = params.uvs()?;
    if let Some(uv) = &uv {
        if uv.len() < p.len() {
            return Err(Error::at(
                loc,
                format!("trianglemesh has {} uvs for {} \"P\"", uv.len(), p.len()),
            ));
        }
    }
    if let Some(s) = params.get("S") {
        s.mark_used();
    }
    Ok(TriangleMesh {
        p: p.into_iter().map(v3).collect(),
        n: n.map(|n| n.into_iter().map(v3).collect()),
        uv: uv.map(|uv| uv.into_iter().map(|u| Vec2::new(u[0] as f32, u[1] as f32)).collect()),
        indices: indices.into_iter().map(|i| i as u32).collect(),
        flip_normals: false,
        cache: Default::default(),
    })
}

fn build_camera(
    desc: &SceneDesc,
    resolution: (u32, u32),
    crop: [f32; 4],
    warnings: &mut Vec<String>,
) -> Result<Camera> {
    let raster_bounds = {
        let x0 = (resolution.0 as f32 * crop[0]).ceil();
        let x1 = (resolution.0 as f32 * crop[1]).ceil();
        let y0 = (resolution.1 as f32 * crop[2]).ceil();
        let y1 = (resolution.1 as f32 * crop[3]).ceil();
        (Vec2::new(x0, y0), Vec2::new(x1, y1))
    };
    let Some(cd) = &desc.camera else {
        warnings.push("no Camera: using pbrt-v3's default (perspective, fov 90, at the origin looking down +z)".into());
        return Ok(Camera::perspective(
            Transform::IDENTITY,
            resolution,
            90.0,
            None,
            0.0,
            1e6,
            raster_bounds,
        ));
    };
    let d = &cd.directive;
    if d.name != "perspective" {
        warnings.push(format!(
            "{}: camera \"{}\" is not supported: using \"perspective\"",
            d.loc, d.name
        ));
    }
    let t = transform(&cd.camera_to_world, &d.loc)?;
    let mut fov = d.params.float("fov", 90.0)? as f32;
    let halffov = d.params.float("halffov", -1.0)? as f32;
    if halffov > 0.0 {
        fov = 2.0 * halffov;
    }
    if !(fov > 0.0 && fov < 180.0) {
        return Err(Error::at(&d.loc, format!("fov {fov} out of range (0, 180)")));
    }
    let lens_radius = d.params.float("lensradius", 0.0)? as f32;
    let focal_distance = d.params.float("focaldistance", 1e6)? as f32;
    let screen_window = match d.params.floats("screenwindow")? {
        Some(sw) if sw.len() == 4 => Some([sw[0] as f32, sw[1] as f32, sw[2] as f32, sw[3] as f32]),
        Some(_) => return Err(Error::at(&d.loc, "\"screenwindow\" needs 4 values")),
        None => None,
    };
    let frame = d.params.find_float("frameaspectratio")?;
    let screen_window = screen_window.or_else(|| {
        frame.map(|f| {
            let f = f as f32;
            if f > 1.0 {
                [-f, f, -1.0, 1.0]
            } else {
                [-1.0, 1.0, -1.0 / f, 1.0 / f]
            }
        })
    });
    for n in ["shutteropen", "shutterclose", "lensradius"] {
        if let Some(p) = d.params.get(n) {
            p.mark_used();
        }
    }
    warn_unused(&d.params, "Camera", &d.loc, warnings);
    Ok(Camera::perspective(
        t,
        resolution,
        fov,
        screen_window,
        lens_radius,
        focal_distance,
        raster_bounds,
    ))
}

/// Builds every material of the description plus pbrt-v3's default (matte, Kd 0.5); returns
/// them and the index of the default.
fn build_materials(desc: &SceneDesc, warnings: &mut Vec<String>) -> Result<(Vec<Material>, u32)> {
    let mut cache = crate::texture::ImageCache::new();
    let mut w = Vec::new();
    let mut materials = crate::material::build_all(desc, &mut cache, &mut w)?;
    warnings.extend(w.iter().map(|w| w.to_string()));
    materials.push(Material::default_matte());
    let default = (materials.len() - 1) as u32;
    Ok((materials, default))
}
