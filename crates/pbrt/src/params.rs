//! Typed parameter lists (`"float fov" [ 45 ]`) and their lookups.
//!
//! The parser checks each parameter against its declared type (numbers vs strings, arrays of
//! points a multiple of 3 long, and so on) and fails with the parameter's [`Loc`]. The lookups
//! here return `Result`: asking for a parameter under a type it was not declared with (e.g.
//! `float("fov")` on `"string fov"`), or for one value when several were given, is an
//! [`Error`] at the parameter's location. A successful lookup marks the parameter used, so that
//! [`ParamSet::unused`] lists what nobody read.

use std::sync::atomic::{AtomicBool, Ordering};

use crate::error::{Error, Loc};
use crate::spectrum;

/// The declared type of a parameter (the first word of `"type name"`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ParamType {
    /// `integer`.
    Integer,
    /// `float`.
    Float,
    /// `point2`.
    Point2,
    /// `vector2`.
    Vector2,
    /// `point3` (also written `point`).
    Point3,
    /// `vector3` (also written `vector`).
    Vector3,
    /// `normal` (also written `normal3`).
    Normal,
    /// `rgb` (also written `color`).
    Rgb,
    /// `xyz`: CIE XYZ triples.
    Xyz,
    /// `spectrum`: wavelength (nm) / value pairs, or the name of a spectrum file.
    Spectrum,
    /// `blackbody`: `[temperature_kelvin scale]` pairs.
    Blackbody,
    /// `bool`: `"true"` / `"false"`.
    Bool,
    /// `string`.
    String,
    /// `texture`: the name of a texture.
    Texture,
}

impl ParamType {
    /// Parses a type word as pbrt-v3 (and its synonyms) write it.
    pub fn from_word(word: &str) -> Option<ParamType> {
        Some(match word {
            "integer" => ParamType::Integer,
            "float" => ParamType::Float,
            "point2" => ParamType::Point2,
            "vector2" => ParamType::Vector2,
            "point" | "point3" => ParamType::Point3,
            "vector" | "vector3" => ParamType::Vector3,
            "normal" | "normal3" => ParamType::Normal,
            "rgb" | "color" => ParamType::Rgb,
            "xyz" => ParamType::Xyz,
            "spectrum" => ParamType::Spectrum,
            "blackbody" => ParamType::Blackbody,
            "bool" => ParamType::Bool,
            "string" => ParamType::String,
            "texture" => ParamType::Texture,
            _ => return None,
        })
    }

    /// The canonical type word (`point3`, `rgb`, ...).
    pub fn name(self) -> &'static str {
        match self {
            ParamType::Integer => "integer",
            ParamType::Float => "float",
            ParamType::Point2 => "point2",
            ParamType::Vector2 => "vector2",
            ParamType::Point3 => "point3",
            ParamType::Vector3 => "vector3",
            ParamType::Normal => "normal",
            ParamType::Rgb => "rgb",
            ParamType::Xyz => "xyz",
            ParamType::Spectrum => "spectrum",
            ParamType::Blackbody => "blackbody",
            ParamType::Bool => "bool",
            ParamType::String => "string",
            ParamType::Texture => "texture",
        }
    }

    /// How many numbers make one element of this type (3 for points, 2 for blackbody pairs...).
    pub fn arity(self) -> usize {
        match self {
            ParamType::Point2 | ParamType::Vector2 | ParamType::Blackbody | ParamType::Spectrum => 2,
            ParamType::Point3 | ParamType::Vector3 | ParamType::Normal | ParamType::Rgb | ParamType::Xyz => 3,
            _ => 1,
        }
    }
}

/// The values of a parameter, stored by kind: every numeric type except `integer` is stored as
/// `Float` (flattened: a `point3` array of n points holds 3n floats), `integer` as `Int`,
/// `bool` as `Bool`, and `string`, `texture` and named `spectrum` values as `Str`.
#[derive(Debug, Clone, PartialEq)]
pub enum ParamValue {
    /// Numbers (flattened tuples for points, vectors, normals, colours, spectra).
    Float(Vec<f64>),
    /// Integers.
    Int(Vec<i64>),
    /// Booleans.
    Bool(Vec<bool>),
    /// Strings (also texture names and spectrum file names).
    Str(Vec<String>),
}

impl ParamValue {
    /// The number of scalar values (numbers, bools or strings).
    pub fn len(&self) -> usize {
        match self {
            ParamValue::Float(v) => v.len(),
            ParamValue::Int(v) => v.len(),
            ParamValue::Bool(v) => v.len(),
            ParamValue::Str(v) => v.len(),
        }
    }

    /// True if there are no values (`[ ]`).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// One parameter of a directive: `"type name" value(s)`.
#[derive(Debug)]
pub struct Param {
    /// The parameter name (`fov`, `Kd`, ...).
    pub name: String,
    /// The declared type.
    pub ty: ParamType,
    /// The values, already checked against the type.
    pub value: ParamValue,
    /// Where the `"type name"` declaration is.
    pub loc: Loc,
    /// Set by any successful lookup (atomic so that scene descriptions are `Sync`).
    pub used: AtomicBool,
}

impl Clone for Param {
    fn clone(&self) -> Param {
        Param {
            name: self.name.clone(),
            ty: self.ty,
            value: self.value.clone(),
            loc: self.loc.clone(),
            used: AtomicBool::new(self.used.load(Ordering::Relaxed)),
        }
    }
}

impl PartialEq for Param {
    fn eq(&self, o: &Param) -> bool {
        self.name == o.name && self.ty == o.ty && self.value == o.value && self.loc == o.loc
    }
}

impl Param {
    /// The declaration as written canonically, e.g. `float fov`.
    pub fn decl(&self) -> String {
        format!("{} {}", self.ty.name(), self.name)
    }

    /// Marks the parameter as read.
    pub fn mark_used(&self) {
        self.used.store(true, Ordering::Relaxed);
    }

    /// Whether a lookup has read the parameter.
    pub fn is_used(&self) -> bool {
        self.used.load(Ordering::Relaxed)
    }

    fn type_error(&self, wanted: &str) -> Error {
        Error::at(
            &self.loc,
            format!(
                "parameter '{}' is declared '{}' but {wanted} is expected",
                self.name,
                self.ty.name()
            ),
        )
    }

    fn count_error(&self, wanted: usize) -> Error {
        let n = self.value.len() / self.ty.arity().max(1);
        Error::at(
            &self.loc,
            format!(
                "parameter '{}' has {n} value{}, expected {wanted}",
                self.decl(),
                if n == 1 { "" } else { "s" }
            ),
        )
    }

    fn floats(&self) -> &[f64] {
        match &self.value {
            ParamValue::Float(v) => v,
            _ => &[],
        }
    }

    fn strs(&self) -> &[String] {
        match &self.value {
            ParamValue::Str(v) => v,
            _ => &[],
        }
    }

    /// Converts the `i`-th colour-like element (rgb, xyz, blackbody, sampled spectrum) to
    /// linear sRGB. Returns `None` for named spectra (already warned about by the parser) and
    /// for non-colour types.
    fn color_at(&self, i: usize) -> Option<[f64; 3]> {
        let v = self.floats();
        match self.ty {
            ParamType::Rgb => v.get(3 * i..3 * i + 3).map(|s| [s[0], s[1], s[2]]),
            ParamType::Xyz => v
                .get(3 * i..3 * i + 3)
                .map(|s| spectrum::xyz_to_rgb([s[0], s[1], s[2]])),
            ParamType::Blackbody => v.get(2 * i..2 * i + 2).map(|s| spectrum::blackbody_rgb(s[0], s[1])),
            ParamType::Spectrum => {
                if v.is_empty() {
                    None
                } else {
                    let lambda: Vec<f64> = v.iter().step_by(2).copied().collect();
                    let vals: Vec<f64> = v.iter().skip(1).step_by(2).copied().collect();
                    Some(spectrum::sampled_to_rgb(&lambda, &vals))
                }
            }
            _ => None,
        }
    }
}

/// A spectrum-valued material parameter: a constant colour or a texture reference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SpectrumParam<'a> {
    /// A constant linear-sRGB colour.
    Rgb([f64; 3]),
    /// The name of a texture (look it up in the directive's texture scope).
    Texture(&'a str),
}

/// A float-valued material parameter: a constant or a texture reference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FloatParam<'a> {
    /// A constant.
    Value(f64),
    /// The name of a float texture.
    Texture(&'a str),
}

/// The parameters of one directive, in the order written. A later parameter with the same name
/// replaces an earlier one (as in pbrt-v3).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ParamSet {
    /// The parameters.
    pub params: Vec<Param>,
}

impl ParamSet {
    /// An empty parameter set.
    pub fn new() -> ParamSet {
        ParamSet::default()
    }

    /// Adds a parameter, replacing any earlier one with the same name.
    pub fn add(&mut self, p: Param) {
        self.params.retain(|q| q.name != p.name);
        self.params.push(p);
    }

    /// The parameter called `name`, without marking it used.
    pub fn get(&self, name: &str) -> Option<&Param> {
        self.params.iter().find(|p| p.name == name)
    }

    /// Whether a parameter called `name` exists (any type; does not mark it used).
    pub fn has(&self, name: &str) -> bool {
        self.get(name).is_some()
    }

    /// The number of parameters.
    pub fn len(&self) -> usize {
        self.params.len()
    }

    /// True if there are no parameters.
    pub fn is_empty(&self) -> bool {
        self.params.is_empty()
    }

    /// All parameters that no lookup has read yet.
    pub fn unused(&self) -> Vec<&Param> {
        self.params.iter().filter(|p| !p.is_used()).collect()
    }

    /// Marks every parameter as used.
    pub fn mark_all_used(&self) {
        for p in &self.params {
            p.mark_used();
        }
    }

    fn typed(&self, name: &str, types: &[ParamType], wanted: &str) -> Result<Option<&Param>, Error> {
        match self.get(name) {
            None => Ok(None),
            Some(p) if types.contains(&p.ty) => {
                p.mark_used();
                Ok(Some(p))
            }
            Some(p) => Err(p.type_error(wanted)),
        }
    }

    fn one<'a>(&'a self, name: &str, ty: ParamType, wanted: &str) -> Result<Option<&'a Param>, Error> {
        match self.typed(name, &[ty], wanted)? {
            Some(p) if p.value.len() != ty.arity() => Err(p.count_error(1)),
            r => Ok(r),
        }
    }

    /// A single `float` (`Ok(None)` if absent).
    pub fn find_float(&self, name: &str) -> Result<Option<f64>, Error> {
        Ok(self.one(name, ParamType::Float, "a float")?.map(|p| p.floats()[0]))
    }

    /// A single `float`, or `default` if absent.
    pub fn float(&self, name: &str, default: f64) -> Result<f64, Error> {
        Ok(self.find_float(name)?.unwrap_or(default))
    }

    /// A single `integer` (`Ok(None)` if absent).
    pub fn find_int(&self, name: &str) -> Result<Option<i64>, Error> {
        Ok(self
            .one(name, ParamType::Integer, "an integer")?
            .and_then(|p| match &p.value {
                ParamValue::Int(v) => v.first().copied(),
                _ => None,
            }))
    }

    /// A single `integer`, or `default` if absent.
    pub fn int(&self, name: &str, default: i64) -> Result<i64, Error> {
        Ok(self.find_int(name)?.unwrap_or(default))
    }

    /// A single `bool` (`Ok(None)` if absent).
    pub fn find_bool(&self, name: &str) -> Result<Option<bool>, Error> {
        Ok(self.one(name, ParamType::Bool, "a bool")?.and_then(|p| match &p.value {
            ParamValue::Bool(v) => v.first().copied(),
            _ => None,
        }))
    }

    /// A single `bool`, or `default` if absent.
    pub fn bool(&self, name: &str, default: bool) -> Result<bool, Error> {
        Ok(self.find_bool(name)?.unwrap_or(default))
    }

    /// A single `string` (`Ok(None)` if absent).
    pub fn find_string(&self, name: &str) -> Result<Option<&str>, Error> {
        Ok(self
            .one(name, ParamType::String, "a string")?
            .map(|p| p.strs()[0].as_str()))
    }

    /// A single `string`, or `default` if absent.
    pub fn string(&self, name: &str, default: &str) -> Result<String, Error> {
        Ok(self.find_string(name)?.unwrap_or(default).to_string())
    }

    /// All values of a `float` parameter.
    pub fn floats(&self, name: &str) -> Result<Option<&[f64]>, Error> {
        Ok(self.typed(name, &[ParamType::Float], "floats")?.map(|p| p.floats()))
    }

    /// All values of an `integer` parameter.
    pub fn ints(&self, name: &str) -> Result<Option<&[i64]>, Error> {
        Ok(self
            .typed(name, &[ParamType::Integer], "integers")?
            .map(|p| match &p.value {
                ParamValue::Int(v) => v.as_slice(),
                _ => &[],
            }))
    }

    /// All values of a `bool` parameter.
    pub fn bools(&self, name: &str) -> Result<Option<&[bool]>, Error> {
        Ok(self.typed(name, &[ParamType::Bool], "bools")?.map(|p| match &p.value {
            ParamValue::Bool(v) => v.as_slice(),
            _ => &[],
        }))
    }

    /// All values of a `string` parameter.
    pub fn strings(&self, name: &str) -> Result<Option<&[String]>, Error> {
        Ok(self.typed(name, &[ParamType::String], "strings")?.map(|p| p.strs()))
    }

    fn triples(&self, name: &str, ty: ParamType, wanted: &str) -> Result<Option<Vec<[f64; 3]>>, Error> {
        Ok(self
            .typed(name, &[ty], wanted)?
            .map(|p| p.floats().chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()))
    }

    fn single_triple(&self, name: &str, ty: ParamType, wanted: &str) -> Result<Option<[f64; 3]>, Error> {
        Ok(self.one(name, ty, wanted)?.map(|p| {
            let v = p.floats();
            [v[0], v[1], v[2]]
        }))
    }

    /// All points of a `point3` (`point`) parameter.
    pub fn points3(&self, name: &str) -> Result<Option<Vec<[f64; 3]>>, Error> {
        self.triples(name, ParamType::Point3, "point3 values")
    }

    /// A single `point3` (e.g. a spotlight's `from`).
    pub fn point3(&self, name: &str) -> Result<Option<[f64; 3]>, Error> {
        self.single_triple(name, ParamType::Point3, "a point3")
    }

    /// All vectors of a `vector3` (`vector`) parameter.
    pub fn vectors3(&self, name: &str) -> Result<Option<Vec<[f64; 3]>>, Error> {
        self.triples(name, ParamType::Vector3, "vector3 values")
    }

    /// A single `vector3`.
    pub fn vector3(&self, name: &str) -> Result<Option<[f64; 3]>, Error> {
        self.single_triple(name, ParamType::Vector3, "a vector3")
    }

    /// All normals of a `normal` parameter.
    pub fn normals(&self, name: &str) -> Result<Option<Vec<[f64; 3]>>, Error> {
        self.triples(name, ParamType::Normal, "normal values")
    }

    /// All pairs of a `point2` parameter, or of a `float` parameter read as pairs (the old
    /// pbrt-v3 spelling `"float uv"`); a `float` array of odd length is an error.
    pub fn points2(&self, name: &str) -> Result<Option<Vec<[f64; 2]>>, Error> {
        let p = match self.typed(name, &[ParamType::Point2, ParamType::Float], "point2 values")? {
            None => return Ok(None),
            Some(p) => p,
        };
        let v = p.floats();
        if v.len() % 2 != 0 {
            return Err(Error::at(
                &p.loc,
                format!(
                    "parameter '{}' has {} values, which is not a whole number of (u, v) pairs",
                    p.decl(),
                    v.len()
                ),
            ));
        }
        Ok(Some(v.chunks_exact(2).map(|c| [c[0], c[1]]).collect()))
    }

    /// Texture coordinates of a mesh: `uv`, else `st` (each `point2` or `float`), as
    /// [`points2`](Self::points2).
    pub fn uvs(&self) -> Result<Option<Vec<[f64; 2]>>, Error> {
        match self.points2("uv")? {
            Some(v) => Ok(Some(v)),
            None => self.points2("st"),
        }
    }

    /// A single colour as linear sRGB, from `rgb`/`color` directly, `xyz` (converted with
    /// pbrt-v3's XYZ→sRGB matrix), `blackbody [T scale]` (pbrt-v3's normalised blackbody:
    /// spectrum divided by its maximum, to XYZ, to RGB, times `scale`) or a sampled `spectrum`
    /// of wavelength/value pairs (through the CIE 1931 matching functions).
    ///
    /// A named spectrum (`"spectrum Kd" "file.spd"`) yields `Ok(None)`; the parser has already
    /// warned about it. A `texture` parameter of this name is an error here; use
    /// [`rgb_or_texture`](Self::rgb_or_texture) where textures are allowed.
    pub fn rgb(&self, name: &str) -> Result<Option<[f64; 3]>, Error> {
        let types = [
            ParamType::Rgb,
            ParamType::Xyz,
            ParamType::Blackbody,
            ParamType::Spectrum,
        ];
        let p = match self.typed(name, &types, "a colour (rgb, xyz, blackbody or spectrum)")? {
            None => return Ok(None),
            Some(p) => p,
        };
        if let ParamValue::Str(_) = p.value {
            return Ok(None);
        }
        if p.value.len() != p.ty.arity() && p.ty != ParamType::Spectrum {
            return Err(p.count_error(1));
        }
        Ok(p.color_at(0))
    }

    /// The texture name of a `texture`-typed parameter. Absent, or of another type: `None`
    /// (and the parameter is not marked used).
    pub fn texture(&self, name: &str) -> Option<&str> {
        let p = self.get(name)?;
        if p.ty != ParamType::Texture {
            return None;
        }
        p.mark_used();
        p.strs().first().map(|s| s.as_str())
    }

    /// A spectrum material parameter: a texture reference or a colour (see [`rgb`](Self::rgb)).
    pub fn rgb_or_texture(&self, name: &str) -> Result<Option<SpectrumParam<'_>>, Error> {
        if let Some(t) = self.texture(name) {
            return Ok(Some(SpectrumParam::Texture(t)));
        }
        Ok(self.rgb(name)?.map(SpectrumParam::Rgb))
    }

    /// A float material parameter: a texture reference or a single `float`.
    pub fn float_or_texture(&self, name: &str) -> Result<Option<FloatParam<'_>>, Error> {
        if let Some(t) = self.texture(name) {
            return Ok(Some(FloatParam::Texture(t)));
        }
        Ok(self.find_float(name)?.map(FloatParam::Value))
    }
}
