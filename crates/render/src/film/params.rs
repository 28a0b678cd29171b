//! Building filters and film settings from the parser's `PixelFilter` and `Film` directives,
//! with pbrt-v3's parameter names and defaults.

use glam::Vec2;
use pbrt::{Directive, Error, Loc, ParamSet, Warning};

use crate::film::filter::Filter;

impl Filter {
    /// The filter of a `PixelFilter` directive, as pbrt-v3's `MakeFilter` / `Create*Filter`:
    /// `"box"`, `"triangle"`, `"gaussian"` (`alpha`, default 2), `"mitchell"` (`B`, `C`,
    /// default 1/3 each) and `"sinc"` (`tau`, default 3), each with `xwidth` / `ywidth` (default
    /// 0.5 for box, 2 for triangle, gaussian and mitchell, 4 for sinc).
    ///
    /// An unknown filter name is an error in pbrt-v3 (it exits); here it gives pbrt-v3's
    /// default filter, a box of radius 0.5, and a warning. A non-positive width is an error.
    /// Parameters of the wrong type are errors at their location.
    pub fn from_params(name: &str, params: &ParamSet, loc: &Loc) -> Result<(Filter, Option<Warning>), Error> {
        let Some(default_width) = Filter::default_radius(name) else {
            let warning = Warning {
                loc: loc.clone(),
                message: format!(
                    "unknown PixelFilter \"{name}\" (expected box, triangle, gaussian, \
                     mitchell or sinc); using pbrt-v3's default, a box filter of radius 0.5"
                ),
            };
            return Ok((Filter::default(), Some(warning)));
        };
        let f = |n: &str, d: f64| -> Result<f32, Error> { Ok(params.float(n, d)? as f32) };
        let radius = Vec2::new(f("xwidth", default_width as f64)?, f("ywidth", default_width as f64)?);
        if !(radius.x > 0.0 && radius.y > 0.0 && radius.is_finite()) {
            return Err(Error::at(
                loc,
                format!(
                    "PixelFilter \"{name}\": xwidth and ywidth must be positive (got {} and {})",
                    radius.x, radius.y
                ),
            ));
        }
        let filter = match name {
            "box" => Filter::box_filter(radius),
            "triangle" => Filter::triangle(radius),
            "gaussian" => Filter::gaussian(radius, f("alpha", 2.0)?),
            "mitchell" => Filter::mitchell(radius, f("B", 1.0 / 3.0)?, f("C", 1.0 / 3.0)?),
            _ => Filter::lanczos_sinc(radius, f("tau", 3.0)?),
        };
        Ok((filter, None))
    }

    /// The filter of a scene's `PixelFilter` directive, or pbrt-v3's default (box, radius
    /// 0.5) when the scene has none. See [`Filter::from_params`].
    pub fn from_directive(d: Option<&Directive>) -> Result<(Filter, Option<Warning>), Error> {
        match d {
            Some(d) => Filter::from_params(&d.name, &d.params, &d.loc),
            None => Ok((Filter::default(), None)),
        }
    }
}

/// The settings of pbrt-v3's `Film "image"` directive.
#[derive(Clone, Debug, PartialEq)]
pub struct FilmSettings {
    /// `xresolution`, `yresolution` (default 1280 × 720).
    pub full_resolution: (u32, u32),
    /// `cropwindow` as `[x0, x1, y0, y1]`, each pair ordered and clamped to `[0, 1]`
    /// (default the whole image).
    pub crop_window: [f32; 4],
    /// `scale` (default 1).
    pub scale: f32,
    /// `maxsampleluminance` (default infinity).
    pub max_sample_luminance: f32,
    /// `diagonal` in mm (default 35; used by realistic cameras only).
    pub diagonal: f32,
    /// `filename` (default `"pbrt.exr"`).
    pub filename: String,
}

impl Default for FilmSettings {
    fn default() -> FilmSettings {
        FilmSettings {
            full_resolution: (1280, 720),
            crop_window: [0.0, 1.0, 0.0, 1.0],
            scale: 1.0,
            max_sample_luminance: f32::INFINITY,
            diagonal: 35.0,
            filename: "pbrt.exr".to_string(),
        }
    }
}

impl FilmSettings {
    /// Reads a `Film` directive as pbrt-v3's `CreateFilm` (`None`: all defaults). A film name
    /// other than `"image"` and a `cropwindow` without exactly 4 values give a warning (pbrt-v3
    /// reports an error for the latter and renders the whole image, as we do); a
    /// non-positive resolution is an error.
    pub fn from_directive(d: Option<&Directive>) -> Result<(FilmSettings, Vec<Warning>), Error> {
        let mut s = FilmSettings::default();
        let mut warnings = Vec::new();
        let Some(d) = d else {
            return Ok((s, warnings));
        };
        if d.name != "image" {
            warnings.push(Warning {
                loc: d.loc.clone(),
                message: format!("Film \"{}\" unknown; treated as \"image\"", d.name),
            });
        }
        let p = &d.params;
        let xres = p.int("xresolution", 1280)?;
        let yres = p.int("yresolution", 720)?;
        if xres <= 0 || yres <= 0 || xres > u32::MAX as i64 || yres > u32::MAX as i64 {
            return Err(Error::at(
                &d.loc,
                format!("Film resolution must be positive (got {xres} × {yres})"),
            ));
        }
        s.full_resolution = (xres as u32, yres as u32);
        if let Some(cr) = p.floats("cropwindow")? {
            if cr.len() == 4 {
                let c = |v: f64| (v as f32).clamp(0.0, 1.0);
                s.crop_window = [
                    c(cr[0].min(cr[1])),
                    c(cr[0].max(cr[1])),
                    c(cr[2].min(cr[3])),
                    c(cr[2].max(cr[3])),
                ];
            } else {
                warnings.push(Warning {
                    loc: d.loc.clone(),
                    message: format!("{} values supplied for \"cropwindow\"; expected 4 (ignored)", cr.len()),
                });
            }
        }
        s.scale = p.float("scale", 1.0)? as f32;
        s.diagonal = p.float("diagonal", 35.0)? as f32;
        s.max_sample_luminance = p.float("maxsampleluminance", f64::INFINITY)? as f32;
        s.filename = p.string("filename", "pbrt.exr")?;
        Ok((s, warnings))
    }

    /// A film with these settings and `filter`.
    pub fn film(&self, filter: Filter) -> crate::film::Film {
        crate::film::Film::new(self.full_resolution, self.crop_window, filter, self.scale)
            .with_max_sample_luminance(self.max_sample_luminance)
    }
}
