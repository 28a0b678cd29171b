//! pbrt-v3's perspective camera with a thin lens, with the importance function We and its
//! densities that bidirectional and Metropolis integrators need (pbrt-v3 §16.1; thesis §10.2).

use crate::geometry::{Ray, Transform, Vec2, Vec3};
use crate::sampling::concentric_sample_disk;
use crate::spectrum::Rgb;
use glam::Mat4;

/// A perspective (pinhole or thin-lens) camera.
#[derive(Clone, Debug)]
pub struct Camera {
    /// Camera → world.
    pub camera_to_world: Transform,
    raster_to_camera: Transform,
    camera_to_raster: Transform,
    /// Full film resolution (pixels).
    pub resolution: (u32, u32),
    /// Raster bounds a splat must fall in (the film's pixel bounds after the crop window).
    pub raster_bounds: (Vec2, Vec2),
    /// Lens radius (0: pinhole).
    pub lens_radius: f32,
    /// Distance to the plane in focus.
    pub focal_distance: f32,
    /// Area of the image rectangle at distance 1 from the lens (pbrt-v3's `A`).
    image_area: f32,
    forward: Vec3,
    /// A pixel's angular size at the image's centre ([`Camera::pixel_angle`]).
    pixel_angle: f32,
}

/// A ray leaving the camera towards a world point, for light tracing (t = 1 strategies).
#[derive(Clone, Copy, Debug)]
pub struct CameraWiSample {
    /// Direction from the reference point towards the lens point.
    pub wi: Vec3,
    /// Importance We arriving at the reference point.
    pub we: Rgb,
    /// Density of the lens point, converted to solid angle at the reference point.
    pub pdf: f32,
    /// The lens point (world).
    pub p_lens: Vec3,
    /// The raster position the reference point projects to.
    pub p_raster: Vec2,
}

/// pbrt-v3's `Perspective(fov, n, f)` matrix (camera → screen).
fn perspective(fov_deg: f32, n: f32, f: f32) -> Mat4 {
    let persp = Mat4::from_cols_array_2d(&[
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, f / (f - n), 1.0],
        [0.0, 0.0, -f * n / (f - n), 0.0],
    ]);
    let inv_tan = 1.0 / (fov_deg.to_radians() / 2.0).tan();
    Mat4::from_scale(Vec3::new(inv_tan, inv_tan, 1.0)) * persp
}

impl Camera {
    /// A camera as pbrt-v3's `PerspectiveCamera`: `fov` in degrees spans the shorter image
    /// axis (through the default screen window), `screen_window` = [x0, x1, y0, y1].
    pub fn perspective(
        camera_to_world: Transform,
        resolution: (u32, u32),
        fov_deg: f32,
        screen_window: Option<[f32; 4]>,
        lens_radius: f32,
        focal_distance: f32,
        raster_bounds: (Vec2, Vec2),
    ) -> Camera {
        let frame = resolution.0 as f32 / resolution.1 as f32;
        let sw = screen_window.unwrap_or(if frame > 1.0 {
            [-frame, frame, -1.0, 1.0]
        } else {
            [-1.0, 1.0, -1.0 / frame, 1.0 / frame]
        });
        let camera_to_screen = perspective(fov_deg, 1e-2, 1000.0);
        let screen_to_raster = Mat4::from_scale(Vec3::new(resolution.0 as f32, resolution.1 as f32, 1.0))
            * Mat4::from_scale(Vec3::new(1.0 / (sw[1] - sw[0]), 1.0 / (sw[2] - sw[3]), 1.0))
            * Mat4::from_translation(Vec3::new(-sw[0], -sw[3], 0.0));
        let camera_to_raster_m = screen_to_raster * camera_to_screen;
        let camera_to_raster = Transform {
            m: camera_to_raster_m,
            m_inv: camera_to_raster_m.inverse(),
        };
        let raster_to_camera = camera_to_raster.inverse();
        let mut p_min = raster_to_camera.point(Vec3::ZERO);
        let mut p_max = raster_to_camera.point(Vec3::new(resolution.0 as f32, resolution.1 as f32, 0.0));
        p_min /= p_min.z;
        p_max /= p_max.z;
        let image_area = ((p_max.x - p_min.x) * (p_max.y - p_min.y)).abs();
        let forward = camera_to_world.vector(Vec3::Z).normalize();
        let c = 0.5 * Vec2::new(resolution.0 as f32, resolution.1 as f32);
        let a = raster_to_camera.point(Vec3::new(c.x, c.y, 0.0)).normalize();
        let b = raster_to_camera.point(Vec3::new(c.x + 1.0, c.y, 0.0)).normalize();
        let pixel_angle = a.cross(b).length().atan2(a.dot(b));
        Camera {
            camera_to_world,
            raster_to_camera,
            camera_to_raster,
            resolution,
            raster_bounds,
            lens_radius,
            focal_distance,
            image_area,
            forward,
            pixel_angle,
        }
    }

    /// The world-space ray through raster point `p_film`, with lens sample `u_lens`
    /// (pbrt-v3's GenerateRay; the weight is 1).
    pub fn generate_ray(&self, p_film: Vec2, u_lens: Vec2) -> Ray {
        let p_camera = self.raster_to_camera.point(Vec3::new(p_film.x, p_film.y, 0.0));
        let mut o = Vec3::ZERO;
        let mut d = p_camera.normalize();
        if self.lens_radius > 0.0 {
            let p_lens = self.lens_radius * concentric_sample_disk(u_lens);
            let ft = self.focal_distance / d.z;
            let p_focus = d * ft;
            o = Vec3::new(p_lens.x, p_lens.y, 0.0);
            d = (p_focus - o).normalize();
        }
        Ray::new(
            self.camera_to_world.point(o),
            self.camera_to_world.vector(d).normalize(),
        )
    }

    /// The world-space ray from the lens point `p_lens` (world; on the lens) through raster
    /// point `p_film`: towards the point of the plane in focus that `p_film` images (for a
    /// pinhole, `p_lens` is the camera's position and this is [`Self::generate_ray`]). The
    /// mutations that move the image point of a path keep its lens point with it; for a fixed
    /// lens point, a uniform raster point gives the ray direction the density of
    /// [`Self::pdf_we`].
    pub fn ray_through_lens_point(&self, p_film: Vec2, p_lens: Vec3) -> Ray {
        if self.lens_radius <= 0.0 {
            return self.generate_ray(p_film, Vec2::splat(0.5));
        }
        let p_camera = self.raster_to_camera.point(Vec3::new(p_film.x, p_film.y, 0.0));
        let d = p_camera.normalize();
        let p_focus = self.camera_to_world.point(d * (self.focal_distance / d.z));
        Ray::new(p_lens, (p_focus - p_lens).normalize())
    }

    /// The angle between the rays through the full image's centre and one pixel beside it
    /// (radians): a pixel's angular size there.
    pub fn pixel_angle(&self) -> f32 {
        self.pixel_angle
    }

    /// The camera's viewing direction (world).
    pub fn forward(&self) -> Vec3 {
        self.forward
    }

    fn lens_area(&self) -> f32 {
        if self.lens_radius > 0.0 {
            std::f32::consts::PI * self.lens_radius * self.lens_radius
        } else {
            1.0
        }
    }

    /// The raster position of the ray leaving the lens point `ray.o` in direction `ray.d`, if
    /// it lands on the film.
    pub fn raster_of_ray(&self, ray: &Ray) -> Option<Vec2> {
        let cos_theta = ray.d.dot(self.forward);
        if cos_theta <= 0.0 {
            return None;
        }
        let t = if self.lens_radius > 0.0 {
            self.focal_distance / cos_theta
        } else {
            1.0 / cos_theta
        };
        let p_focus = ray.at(t);
        let p_cam = self.camera_to_world.inverse().point(p_focus);
        let p_raster = self.camera_to_raster.point(p_cam);
        let p = Vec2::new(p_raster.x, p_raster.y);
        let (lo, hi) = self.raster_bounds;
        if p.x < lo.x || p.x >= hi.x || p.y < lo.y || p.y >= hi.y {
            return None;
        }
        Some(p)
    }

    /// Importance We(ray) for a ray leaving the lens (pbrt-v3 eq. 16.3), and its raster position.
    pub fn we(&self, ray: &Ray) -> Option<(Rgb, Vec2)> {
        let p = self.raster_of_ray(ray)?;
        let cos_theta = ray.d.dot(self.forward);
        let cos2 = cos_theta * cos_theta;
        Some((Rgb::splat(1.0 / (self.image_area * self.lens_area() * cos2 * cos2)), p))
    }

    /// Densities of emitting `ray` from the camera: (area density of the lens point, solid-angle
    /// density of the direction); zero outside the film.
    pub fn pdf_we(&self, ray: &Ray) -> (f32, f32) {
        if self.raster_of_ray(ray).is_none() {
            return (0.0, 0.0);
        }
        let cos_theta = ray.d.dot(self.forward);
        (
            1.0 / self.lens_area(),
            1.0 / (self.image_area * cos_theta * cos_theta * cos_theta),
        )
    }

    /// The density per unit area, at the point `p` with normal `n` that the camera ray `ray`
    /// (unit direction) meets, of the camera rays through uniform raster points (the camera
    /// strategy's area density there): p_we(ω) |cos θ| / d², zero outside the film.
    pub fn area_density(&self, ray: &Ray, p: Vec3, n: Vec3) -> f32 {
        self.pdf_we(ray).1 * n.dot(ray.d).abs() / (p - ray.o).length_squared()
    }

    /// Samples a lens point as seen from the world point `p_ref` (pbrt-v3's Sample_Wi); the
    /// caller tests visibility.
    pub fn sample_wi(&self, p_ref: Vec3, u: Vec2) -> Option<CameraWiSample> {
        let p_lens_local = self.lens_radius * concentric_sample_disk(u);
        let p_lens = self
            .camera_to_world
            .point(Vec3::new(p_lens_local.x, p_lens_local.y, 0.0));
        let to_lens = p_lens - p_ref;
        let dist = to_lens.length();
        if dist == 0.0 {
            return None;
        }
        let wi = to_lens / dist;
        let cos = self.forward.dot(wi).abs();
        if cos == 0.0 {
            return None;
        }
        let pdf = dist * dist / (cos * self.lens_area());
        let (we, p_raster) = self.we(&Ray::new(p_lens, -wi))?;
        Some(CameraWiSample {
            wi,
            we,
            pdf,
            p_lens,
            p_raster,
        })
    }
}
