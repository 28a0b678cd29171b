//! A reader of the pbrt-v3 scene format and of PLY meshes.
//!
//! [`parse_file`] / [`parse_str`] tokenize and parse a scene, run the pbrt-v3 graphics-state
//! machine (transforms, attributes, materials, area lights, object instancing, includes) and
//! return a [`SceneDesc`]: every camera/film/shape/light/material/texture directive with its
//! typed [`ParamSet`] and the transform and state in effect. Shape, material and light types
//! are not interpreted. [`ply::read_ply`] reads the meshes of `plymesh` shapes.
//!
//! Matrices ([`Matrix4`]) are row-major and act on column vectors, as pbrt-v3's.
//!
//! Errors ([`Error`]) name `file:line:col` and what was expected; nothing panics on bad input.

#![deny(missing_docs)]

pub mod error;
pub mod lexer;
pub mod math;
pub mod params;
mod parser;
pub mod ply;
pub mod scene;
pub mod spectrum;

use std::path::Path;

pub use error::{Error, Loc, Warning};
pub use math::Matrix4;
pub use params::{FloatParam, Param, ParamSet, ParamType, ParamValue, SpectrumParam};
pub use parser::DIRECTIVES;
pub use scene::{
    CameraDesc, Directive, InstanceDesc, LightDesc, MaterialDesc, MediumDesc, MediumInterfaceDesc, SceneDesc,
    ShapeDesc, TextureDesc, TextureScope,
};

/// Reads and parses the scene file at `path` (and the files it includes).
///
/// Relative paths in the scene (includes, meshes, textures) are relative to the directory of
/// `path`, as in pbrt-v3; see [`SceneDesc::resolve`].
pub fn parse_file(path: &Path) -> Result<SceneDesc, Error> {
    parser::parse_file(path)
}

/// Parses scene text as if it were the file `virtual_path` (which need not exist): locations
/// name that path, and `Include`s are relative to its directory.
pub fn parse_str(text: &str, virtual_path: &Path) -> Result<SceneDesc, Error> {
    parser::parse_bytes(text.as_bytes(), virtual_path)
}

/// As [`parse_str`], for raw bytes (which need not be UTF-8: invalid bytes in tokens are
/// reported as errors with their location).
pub fn parse_bytes(bytes: &[u8], virtual_path: &Path) -> Result<SceneDesc, Error> {
    parser::parse_bytes(bytes, virtual_path)
}
