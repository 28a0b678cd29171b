//! Light sources (pbrt-v3 ch. 12): diffuse area lights on shapes, point, spot, distant and
//! infinite lights. Each samples incident illumination at a point (next-event estimation) and
//! emitted rays with both densities (light subpaths), and reports its power for selection.

use crate::geometry::{spherical_phi, spherical_theta, Frame, Ray, Transform, Vec2, Vec3};
use crate::sampling::{
    concentric_sample_disk, cosine_hemisphere_pdf, cosine_sample_hemisphere, uniform_cone_pdf, uniform_sample_cone,
    uniform_sample_sphere, Distribution2D, UNIFORM_SPHERE_PDF,
};
use crate::shape::{Shape, TriangleMesh};
use crate::spectrum::Rgb;
use std::f32::consts::PI;
use std::sync::Arc;

/// An environment map for an infinite light: RGB texels in latitude–longitude layout (row 0 at
/// θ = 0, the light-space +z), importance-sampled by luminance × sin θ.
#[derive(Clone, Debug)]
pub struct EnvMap {
    /// Width (φ).
    pub width: usize,
    /// Height (θ).
    pub height: usize,
    /// Texels, row by row.
    pub texels: Vec<Rgb>,
    distribution: Distribution2D,
}

impl EnvMap {
    /// From texels (row 0 = top = θ 0).
    pub fn new(width: usize, height: usize, texels: Vec<Rgb>) -> EnvMap {
        let mut w = vec![0.0f32; width * height];
        for y in 0..height {
            let sin_theta = (PI * (y as f32 + 0.5) / height as f32).sin();
            for x in 0..width {
                w[y * width + x] = texels[y * width + x].luminance().max(0.0) * sin_theta;
            }
        }
        let distribution = Distribution2D::new(&w, width, height);
        EnvMap {
            width,
            height,
            texels,
            distribution,
        }
    }
    /// Bilinear lookup at (s, t) in the unit square (s wraps).
    pub fn lookup(&self, st: Vec2) -> Rgb {
        let x = st.x * self.width as f32 - 0.5;
        let y = st.y * self.height as f32 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (dx, dy) = (x - x0, y - y0);
        let texel = |xi: i64, yi: i64| {
            let xi = xi.rem_euclid(self.width as i64) as usize;
            let yi = yi.clamp(0, self.height as i64 - 1) as usize;
            self.texels[yi * self.width + xi]
        };
        let (x0, y0) = (x0 as i64, y0 as i64);
        texel(x0, y0) * ((1.0 - dx) * (1.0 - dy))
            + texel(x0 + 1, y0) * (dx * (1.0 - dy))
            + texel(x0, y0 + 1) * ((1.0 - dx) * dy)
            + texel(x0 + 1, y0 + 1) * (dx * dy)
    }
}

/// A light source.
#[derive(Clone, Debug)]
pub enum Light {
    /// pbrt-v3's `DiffuseAreaLight` on one shape (a triangle of a mesh, a sphere, a disk).
    Area {
        /// The primitive index of the emitting shape.
        prim: u32,
        /// Its geometry.
        shape: Shape,
        /// Emitted radiance.
        l_emit: Rgb,
        /// Emits on both sides.
        two_sided: bool,
        /// Surface area.
        area: f32,
    },
    /// An isotropic point light.
    Point {
        /// Position.
        pos: Vec3,
        /// Intensity.
        intensity: Rgb,
    },
    /// A spot light (pbrt-v3's smooth quartic falloff).
    Spot {
        /// Position.
        pos: Vec3,
        /// Light frame (n = the spot axis).
        frame: Frame,
        /// Intensity on the axis.
        intensity: Rgb,
        /// cos of the total cone half-angle.
        cos_total_width: f32,
        /// cos of where the falloff starts.
        cos_falloff_start: f32,
    },
    /// A directional light arriving from direction `w` (pointing towards the light).
    Distant {
        /// Direction towards the light.
        w: Vec3,
        /// Radiance.
        l: Rgb,
        /// Scene bounding sphere (set by [`Light::preprocess`]).
        world: (Vec3, f32),
    },
    /// Light arriving from infinitely far away in every direction.
    Infinite {
        /// Light → world.
        light_to_world: Transform,
        /// Scale applied to the map (or the constant radiance if there is no map).
        l: Rgb,
        /// Optional environment map.
        map: Option<Arc<EnvMap>>,
        /// Scene bounding sphere.
        world: (Vec3, f32),
    },
}

/// Incident illumination sampled at a reference point.
#[derive(Clone, Copy, Debug)]
pub struct LightLiSample {
    /// Unit direction from the reference point towards the light.
    pub wi: Vec3,
    /// Incident radiance (before visibility).
    pub li: Rgb,
    /// Density with respect to solid angle at the reference point (1 for delta lights).
    pub pdf: f32,
    /// The sampled point on the light (far away for distant/infinite lights).
    pub p: Vec3,
    /// The light's surface normal there (zero for lights without a surface).
    pub n: Vec3,
}

/// An emitted ray sampled from a light, for light subpaths.
#[derive(Clone, Copy, Debug)]
pub struct LightLeSample {
    /// The ray (origin on the light).
    pub ray: Ray,
    /// Surface normal at the origin (zero for point lights; the direction for distant ones).
    pub n: Vec3,
    /// Emitted radiance along the ray.
    pub le: Rgb,
    /// Density of the origin with respect to area (1 for delta positions).
    pub pdf_pos: f32,
    /// Density of the direction with respect to solid angle (1 for delta directions).
    pub pdf_dir: f32,
}

/// Points per side of the grid on which [`Light::pixels_covered`] evaluates the camera's density.
const COVERAGE_GRID: usize = 8;

impl Light {
    /// About how many of `camera`'s pixels an area light covers, occlusion aside: P · ∫ p dA
    /// over the light, p being the camera strategy's density per unit area there (the
    /// direction density of a uniform raster point, p_we(ω) |cos θ| / d², seen from the lens
    /// centre, on the side the light emits from; P the image's pixels), integrated from the
    /// shape's own area sampling on a fixed 8 × 8 grid of points. 0 for other lights.
    pub fn pixels_covered(&self, meshes: &[TriangleMesh], camera: &crate::camera::Camera) -> f32 {
        let Light::Area { shape, two_sided, .. } = self else {
            return 0.0;
        };
        let eye = camera.camera_to_world.point(Vec3::ZERO);
        let n = COVERAGE_GRID;
        let mut sum = 0.0f64;
        for i in 0..n * n {
            let u = Vec2::new(((i % n) as f32 + 0.5) / n as f32, ((i / n) as f32 + 0.5) / n as f32);
            let ss = shape.sample_area(meshes, u);
            let w = (ss.p - eye).normalize_or_zero();
            // Emission towards the camera: the normal faces it (or either side emits).
            let emits = *two_sided || ss.n.dot(w) < 0.0;
            if !(ss.pdf_area > 0.0) || w == Vec3::ZERO || !emits {
                continue;
            }
            sum += camera.area_density(&Ray::new(eye, w), ss.p, ss.n) as f64 / ss.pdf_area as f64;
        }
        let (w, h) = camera.resolution;
        (sum / (n * n) as f64 * w as f64 * h as f64) as f32
    }

    /// [`Self::pixels_covered`] of every light in `lights`, except that the triangles of one
    /// mesh light each get the mesh's total: they are one emitter on the image, and a camera
    /// ray inside its silhouette sees it whatever triangle it meets.
    pub fn pixels_covered_by_emitters(
        lights: &[Light],
        meshes: &[TriangleMesh],
        camera: &crate::camera::Camera,
    ) -> Vec<f32> {
        let mesh_of = |l: &Light| match l {
            Light::Area {
                shape: Shape::Triangle { mesh, .. },
                ..
            } => Some(*mesh),
            _ => None,
        };
        let own: Vec<f32> = lights.iter().map(|l| l.pixels_covered(meshes, camera)).collect();
        let mut per_mesh = std::collections::HashMap::new();
        for (l, px) in lights.iter().zip(&own) {
            if let Some(m) = mesh_of(l) {
                *per_mesh.entry(m).or_insert(0.0f32) += px;
            }
        }
        lights
            .iter()
            .zip(own)
            .map(|(l, px)| mesh_of(l).map_or(px, |m| per_mesh[&m]))
            .collect()
    }

    /// Sets the scene's bounding sphere (distant and infinite lights need it).
    pub fn preprocess(&mut self, center: Vec3, radius: f32) {
        match self {
            Light::Distant { world, .. } | Light::Infinite { world, .. } => *world = (center, radius.max(1e-3)),
            _ => {}
        }
    }
    /// True if the light's position is a delta distribution (point, spot).
    pub fn is_delta_position(&self) -> bool {
        matches!(self, Light::Point { .. } | Light::Spot { .. })
    }
    /// True if the light's direction is a delta distribution (distant).
    pub fn is_delta_direction(&self) -> bool {
        matches!(self, Light::Distant { .. })
    }
    /// A distant light's direction towards the light and its radiance (pbrt-v3's `L`, the
    /// irradiance it gives a surface facing it); None for other lights.
    pub fn distant(&self) -> Option<(Vec3, Rgb)> {
        match self {
            Light::Distant { w, l, .. } => Some((*w, *l)),
            _ => None,
        }
    }
    /// True for lights that cannot be hit by rays (point, spot, distant).
    pub fn is_delta(&self) -> bool {
        self.is_delta_position() || self.is_delta_direction()
    }
    /// True for the infinite light (seen by escaping rays).
    pub fn is_infinite(&self) -> bool {
        matches!(self, Light::Infinite { .. })
    }
    /// True for the lights at infinity, infinite and distant (pbrt-v3's `IsInfiniteLight`):
    /// they emit through the disk of [`Light::preprocess`].
    pub fn is_at_infinity(&self) -> bool {
        matches!(self, Light::Infinite { .. } | Light::Distant { .. })
    }

    /// The largest luminance of the radiance this light sends along a ray (an area light's
    /// emitted radiance, an infinite light's brightest texel; 0 for point, spot and distant
    /// lights, which no ray meets): the brightness of its image seen through delta vertices.
    pub fn peak_radiance(&self) -> f32 {
        match self {
            Light::Area { l_emit, .. } => l_emit.luminance(),
            Light::Infinite { l, map, .. } => {
                let peak = map
                    .as_ref()
                    .map_or(1.0, |m| m.texels.iter().map(|t| t.luminance()).fold(0.0, f32::max));
                peak * l.luminance()
            }
            _ => 0.0,
        }
    }

    /// Radiance emitted by an area light from a point with surface normal `n` in direction `w`.
    #[inline]
    pub fn l(&self, n: Vec3, w: Vec3) -> Rgb {
        match self {
            Light::Area { l_emit, two_sided, .. } => {
                if *two_sided || n.dot(w) > 0.0 {
                    *l_emit
                } else {
                    Rgb::BLACK
                }
            }
            _ => Rgb::BLACK,
        }
    }

    /// Radiance arriving along an escaping ray (infinite lights).
    pub fn le(&self, ray: &Ray) -> Rgb {
        match self {
            Light::Infinite {
                light_to_world, l, map, ..
            } => match map {
                None => *l,
                Some(m) => {
                    let w = light_to_world.inverse().vector(ray.d).normalize();
                    let st = Vec2::new(spherical_phi(w) / (2.0 * PI), spherical_theta(w) / PI);
                    m.lookup(st) * *l
                }
            },
            _ => Rgb::BLACK,
        }
    }

    /// Total emitted power (pbrt-v3's `Power()`), for light selection.
    pub fn power(&self) -> Rgb {
        match self {
            Light::Area {
                l_emit,
                two_sided,
                area,
                ..
            } => *l_emit * (area * PI * if *two_sided { 2.0 } else { 1.0 }),
            Light::Point { intensity, .. } => *intensity * (4.0 * PI),
            Light::Spot {
                intensity,
                cos_total_width,
                cos_falloff_start,
                ..
            } => *intensity * (2.0 * PI * (1.0 - 0.5 * (cos_falloff_start + cos_total_width))),
            Light::Distant { l, world, .. } => *l * (PI * world.1 * world.1),
            Light::Infinite { l, map, world, .. } => {
                let avg = match map {
                    None => Rgb::WHITE,
                    Some(m) => {
                        let mut s = Rgb::BLACK;
                        for t in &m.texels {
                            s += *t;
                        }
                        s / m.texels.len().max(1) as f32
                    }
                };
                *l * avg * (PI * world.1 * world.1)
            }
        }
    }

    /// Radiant intensity of a point or spot light in direction `w` (unit, away from the
    /// light); black for the other lights. It is the emission of a path from the light in the
    /// path measure where the light's position is fixed (its Dirac distribution taken out), as
    /// light subpaths sample it (thesis §8.3.2's "reduced" f for delta lights).
    pub fn intensity(&self, w: Vec3) -> Rgb {
        match self {
            Light::Point { intensity, .. } => *intensity,
            Light::Spot {
                frame,
                intensity,
                cos_total_width,
                cos_falloff_start,
                ..
            } => *intensity * Self::spot_falloff(frame, *cos_total_width, *cos_falloff_start, w),
            _ => Rgb::BLACK,
        }
    }

    fn spot_falloff(frame: &Frame, cos_total: f32, cos_start: f32, w: Vec3) -> f32 {
        let cos_theta = frame.n.dot(w);
        if cos_theta < cos_total {
            return 0.0;
        }
        if cos_theta >= cos_start {
            return 1.0;
        }
        let delta = (cos_theta - cos_total) / (cos_start - cos_total);
        (delta * delta) * (delta * delta)
    }

    /// Samples incident illumination at `p_ref` (pbrt-v3's Sample_Li). Visibility is the
    /// caller's: test the segment from `p_ref` to the returned `p`.
    pub fn sample_li(&self, meshes: &[TriangleMesh], p_ref: Vec3, u: Vec2) -> Option<LightLiSample> {
        match self {
            Light::Area { shape, .. } => {
                let (s, pdf) = shape.sample_from(meshes, p_ref, u)?;
                let d = s.p - p_ref;
                let dist2 = d.length_squared();
                if dist2 == 0.0 || pdf == 0.0 {
                    return None;
                }
                let wi = d / dist2.sqrt();
                let li = self.l(s.n, -wi);
                Some(LightLiSample {
                    wi,
                    li,
                    pdf,
                    p: s.p,
                    n: s.n,
                })
            }
            Light::Point { pos, intensity } => {
                let d = *pos - p_ref;
                let dist2 = d.length_squared();
                Some(LightLiSample {
                    wi: d / dist2.sqrt(),
                    li: *intensity / dist2,
                    pdf: 1.0,
                    p: *pos,
                    n: Vec3::ZERO,
                })
            }
            Light::Spot {
                pos,
                frame,
                intensity,
                cos_total_width,
                cos_falloff_start,
            } => {
                let d = *pos - p_ref;
                let dist2 = d.length_squared();
                let wi = d / dist2.sqrt();
                let f = Self::spot_falloff(frame, *cos_total_width, *cos_falloff_start, -wi);
                Some(LightLiSample {
                    wi,
                    li: *intensity * (f / dist2),
                    pdf: 1.0,
                    p: *pos,
                    n: Vec3::ZERO,
                })
            }
            Light::Distant { w, l, world } => {
                let p = p_ref + *w * (2.0 * world.1);
                Some(LightLiSample {
                    wi: *w,
                    li: *l,
                    pdf: 1.0,
                    p,
                    n: Vec3::ZERO,
                })
            }
            Light::Infinite {
                light_to_world,
                l,
                map,
                world,
            } => {
                let (wi, pdf, li) = match map {
                    None => {
                        let wi = uniform_sample_sphere(u);
                        (wi, UNIFORM_SPHERE_PDF, *l)
                    }
                    Some(m) => {
                        let (uv, map_pdf) = m.distribution.sample(u);
                        if map_pdf == 0.0 {
                            return None;
                        }
                        let theta = uv.y * PI;
                        let phi = uv.x * 2.0 * PI;
                        let (sin_t, cos_t) = theta.sin_cos();
                        let local = Vec3::new(sin_t * phi.cos(), sin_t * phi.sin(), cos_t);
                        if sin_t == 0.0 {
                            return None;
                        }
                        let wi = light_to_world.vector(local).normalize();
                        (wi, map_pdf / (2.0 * PI * PI * sin_t), m.lookup(uv) * *l)
                    }
                };
                let p = p_ref + wi * (2.0 * world.1);
                Some(LightLiSample {
                    wi,
                    li,
                    pdf,
                    p,
                    n: Vec3::ZERO,
                })
            }
        }
    }

    /// The solid-angle density with which [`Self::sample_li`] at `p_ref` produces direction
    /// `wi`, which reaches the light at point `p` with normal `n` (area lights; ignored otherwise).
    pub fn pdf_li(&self, meshes: &[TriangleMesh], p_ref: Vec3, wi: Vec3, p: Vec3, n: Vec3) -> f32 {
        match self {
            Light::Area { shape, .. } => shape.pdf_from(meshes, p_ref, p, n),
            Light::Infinite {
                light_to_world, map, ..
            } => match map {
                None => UNIFORM_SPHERE_PDF,
                Some(m) => {
                    let w = light_to_world.inverse().vector(wi).normalize();
                    let theta = spherical_theta(w);
                    let sin_t = theta.sin();
                    if sin_t == 0.0 {
                        return 0.0;
                    }
                    let uv = Vec2::new(spherical_phi(w) / (2.0 * PI), theta / PI);
                    m.distribution.pdf(uv) / (2.0 * PI * PI * sin_t)
                }
            },
            _ => 0.0,
        }
    }

    /// Samples an emitted ray (pbrt-v3's Sample_Le).
    pub fn sample_le(&self, meshes: &[TriangleMesh], u1: Vec2, u2: Vec2) -> Option<LightLeSample> {
        match self {
            Light::Area { shape, two_sided, .. } => {
                let s = shape.sample_area(meshes, u1);
                let mut w = cosine_sample_hemisphere(u2);
                let mut pdf_dir = cosine_hemisphere_pdf(w.z);
                let mut u2 = u2;
                let mut flip = false;
                if *two_sided {
                    // Pick a side with u2.x, as pbrt-v3 does.
                    if u2.x < 0.5 {
                        u2.x = (u2.x * 2.0).min(crate::sampling::ONE_MINUS_EPSILON);
                    } else {
                        u2.x = ((u2.x - 0.5) * 2.0).min(crate::sampling::ONE_MINUS_EPSILON);
                        flip = true;
                    }
                    w = cosine_sample_hemisphere(u2);
                    pdf_dir = 0.5 * cosine_hemisphere_pdf(w.z);
                    if flip {
                        w.z = -w.z;
                    }
                }
                let frame = Frame::from_normal(s.n);
                let d = frame.to_world(w);
                if pdf_dir == 0.0 || s.pdf_area == 0.0 {
                    return None;
                }
                let le = self.l(s.n, d);
                Some(LightLeSample {
                    ray: Ray::new(s.p, d),
                    n: s.n,
                    le,
                    pdf_pos: s.pdf_area,
                    pdf_dir,
                })
            }
            Light::Point { pos, intensity } => {
                let d = uniform_sample_sphere(u1);
                Some(LightLeSample {
                    ray: Ray::new(*pos, d),
                    n: d,
                    le: *intensity,
                    pdf_pos: 1.0,
                    pdf_dir: UNIFORM_SPHERE_PDF,
                })
            }
            Light::Spot {
                pos,
                frame,
                intensity,
                cos_total_width,
                cos_falloff_start,
            } => {
                let local = uniform_sample_cone(u1, *cos_total_width);
                let d = frame.to_world(local);
                let f = Self::spot_falloff(frame, *cos_total_width, *cos_falloff_start, d);
                Some(LightLeSample {
                    ray: Ray::new(*pos, d),
                    n: d,
                    le: *intensity * f,
                    pdf_pos: 1.0,
                    pdf_dir: uniform_cone_pdf(*cos_total_width),
                })
            }
            Light::Distant { w, l, world } => {
                let frame = Frame::from_normal(*w);
                let cd = concentric_sample_disk(u1);
                let p_disk = world.0 + world.1 * (cd.x * frame.s + cd.y * frame.t);
                let o = p_disk + *w * world.1;
                Some(LightLeSample {
                    ray: Ray::new(o, -*w),
                    n: -*w,
                    le: *l,
                    pdf_pos: 1.0 / (PI * world.1 * world.1),
                    pdf_dir: 1.0,
                })
            }
            Light::Infinite { world, .. } => {
                // Direction as for Li, then a point on the disk facing it.
                let li = self.sample_li(meshes, world.0, u1)?;
                let d = -li.wi;
                let frame = Frame::from_normal(d);
                let cd = concentric_sample_disk(u2);
                let p_disk = world.0 + world.1 * (cd.x * frame.s + cd.y * frame.t);
                Some(LightLeSample {
                    ray: Ray::new(p_disk - d * world.1, d),
                    n: d,
                    le: li.li,
                    pdf_pos: 1.0 / (PI * world.1 * world.1),
                    pdf_dir: li.pdf,
                })
            }
        }
    }

    /// Densities of emitting `ray` from a point with normal `n` (pbrt-v3's Pdf_Le):
    /// (area density of the origin, solid-angle density of the direction).
    pub fn pdf_le(&self, meshes: &[TriangleMesh], ray: &Ray, n: Vec3) -> (f32, f32) {
        match self {
            Light::Area { two_sided, area, .. } => {
                let cos = n.dot(ray.d);
                let pdf_dir = if *two_sided {
                    0.5 * cos.abs() / PI
                } else {
                    cosine_hemisphere_pdf(cos)
                };
                (1.0 / area, pdf_dir)
            }
            Light::Point { .. } => (0.0, UNIFORM_SPHERE_PDF),
            Light::Spot {
                frame, cos_total_width, ..
            } => {
                let pdf_dir = if frame.n.dot(ray.d) >= *cos_total_width {
                    uniform_cone_pdf(*cos_total_width)
                } else {
                    0.0
                };
                (0.0, pdf_dir)
            }
            Light::Distant { world, .. } => (1.0 / (PI * world.1 * world.1), 0.0),
            Light::Infinite { world, .. } => {
                let pdf_dir = self.pdf_li(meshes, world.0, -ray.d, Vec3::ZERO, Vec3::ZERO);
                (1.0 / (PI * world.1 * world.1), pdf_dir)
            }
        }
    }
}
