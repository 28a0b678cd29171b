//! The scene description produced by the loader: every directive's name and parameters with
//! the graphics state (transform, material, area light, orientation) in effect, resolved as
//! pbrt-v3 resolves it. Nothing here interprets shape, material or light names; that is the
//! renderer's business.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::error::{Loc, Warning};
use crate::math::Matrix4;
use crate::params::ParamSet;

/// A directive with a name and parameters, e.g. `Film "image" ...`.
#[derive(Debug, Clone, PartialEq)]
pub struct Directive {
    /// The quoted name after the keyword (`"image"`, `"perspective"`, `"diffuse"`, ...).
    pub name: String,
    /// The parameter list.
    pub params: ParamSet,
    /// Where the keyword is.
    pub loc: Loc,
}

/// The `Camera` directive and its placement.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraDesc {
    /// `Camera "perspective" ...`.
    pub directive: Directive,
    /// The inverse of the CTM at `Camera` (pbrt-v3: the CTM there is world→camera). Camera
    /// space is pbrt-v3's left-handed one: x right, y up, z forward (no handedness flip is
    /// applied; a `Scale -1 1 1` in the file stays in the matrix).
    pub camera_to_world: Matrix4,
    /// The CTM at `Camera` as written (world→camera).
    pub world_to_camera: Matrix4,
    /// The medium the camera is in: the outside medium of the `MediumInterface` in effect at
    /// `Camera` (an index into [`SceneDesc::media`]; `None` = vacuum). As in pbrt-v3, the name
    /// is resolved at the end of the file, so the medium may be defined after `Camera`.
    pub medium: Option<usize>,
}

/// Texture names visible at some point of the file, per namespace (pbrt-v3 keeps float and
/// spectrum textures apart, and `AttributeEnd` restores the set of textures).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TextureScope {
    /// Float textures: name → index into [`SceneDesc::textures`].
    pub float: HashMap<String, usize>,
    /// Spectrum textures: name → index into [`SceneDesc::textures`].
    pub spectrum: HashMap<String, usize>,
}

impl TextureScope {
    /// The float texture called `name`, as an index into [`SceneDesc::textures`].
    pub fn float(&self, name: &str) -> Option<usize> {
        self.float.get(name).copied()
    }

    /// The spectrum texture called `name`, as an index into [`SceneDesc::textures`].
    pub fn spectrum(&self, name: &str) -> Option<usize> {
        self.spectrum.get(name).copied()
    }
}

/// `Texture "name" "float|spectrum" "class" params`.
#[derive(Debug, Clone, PartialEq)]
pub struct TextureDesc {
    /// The texture's name.
    pub name: String,
    /// `"float"` or `"spectrum"` (`"color"` in the file is stored as `"spectrum"`).
    pub kind: String,
    /// The texture class (`"imagemap"`, `"constant"`, `"checkerboard"`, `"scale"`, ...).
    pub class: String,
    /// The parameters (e.g. `string filename`, as written; see [`SceneDesc::resolve`]).
    pub params: ParamSet,
    /// The CTM at the directive (texture space → world, used by 3D mappings).
    pub object_to_world: Matrix4,
    /// The textures visible when this one was defined (for `texture`-typed parameters of
    /// `scale`, `mix`, ... textures). This texture itself is not in it.
    pub texture_scope: Arc<TextureScope>,
    /// Where the directive is.
    pub loc: Loc,
}

/// A material: from `Material "type" ...` or `MakeNamedMaterial "name" "string type" ...`.
#[derive(Debug, Clone, PartialEq)]
pub struct MaterialDesc {
    /// The material type: `"matte"`, `"plastic"`, `"metal"`, `"glass"`, `"mix"`, ...; `""` or
    /// `"none"` means no material (pbrt-v3: the surface only delimits media and is skipped).
    pub ty: String,
    /// For `MakeNamedMaterial`, the name; `None` for `Material`.
    pub name: Option<String>,
    /// The parameters (for named materials, `string type` is among them, marked used).
    pub params: ParamSet,
    /// For `mix`: the materials named by `string namedmaterial1` / `namedmaterial2`, resolved
    /// when the mix was defined (indices into [`SceneDesc::materials`]).
    pub mix: Option<[usize; 2]>,
    /// The textures visible where the material was defined: resolve `texture Kd "name"` with
    /// `texture_scope.spectrum("name")` (or `.float(...)` for float parameters).
    pub texture_scope: Arc<TextureScope>,
    /// Where the directive is.
    pub loc: Loc,
}

/// A `Shape` with the graphics state in effect.
#[derive(Debug, Clone, PartialEq)]
pub struct ShapeDesc {
    /// The shape type (`"trianglemesh"`, `"plymesh"`, `"sphere"`, `"disk"`, ...).
    pub name: String,
    /// The parameters (paths such as `string filename` as written; see [`SceneDesc::resolve`]).
    pub params: ParamSet,
    /// The CTM at the directive (object → world). For shapes of an object (ObjectBegin), this
    /// is object-definition space; see [`InstanceDesc`].
    pub object_to_world: Matrix4,
    /// Whether `ReverseOrientation` was in effect (an odd number of times). As in pbrt-v3, the
    /// renderer should also flip normals if `object_to_world` swaps handedness
    /// ([`crate::math::det3`] < 0): the two flips combine by XOR.
    pub reverse_orientation: bool,
    /// The current material: an index into [`SceneDesc::materials`]; `None` = pbrt-v3's
    /// default material (`matte` with `Kd` 0.5).
    pub material: Option<usize>,
    /// The `MediumInterface` in effect (indices into [`SceneDesc::media`]).
    pub medium_interface: MediumInterfaceDesc,
    /// The current `AreaLightSource`, if any (never set for shapes inside ObjectBegin/End,
    /// which pbrt-v3 does not support; a warning is issued).
    pub area_light: Option<Directive>,
    /// The textures visible at the shape (e.g. for an `alpha` texture parameter).
    pub texture_scope: Arc<TextureScope>,
    /// Where the directive is.
    pub loc: Loc,
}

/// A `LightSource` with its transform.
#[derive(Debug, Clone, PartialEq)]
pub struct LightDesc {
    /// `LightSource "point" ...`.
    pub directive: Directive,
    /// The CTM at the directive (light → world).
    pub light_to_world: Matrix4,
    /// The medium the light is in: the outside medium of the `MediumInterface` in effect (an
    /// index into [`SceneDesc::media`]; `None` = vacuum).
    pub medium: Option<usize>,
}

/// `MakeNamedMedium "name" "string type" "homogeneous" ...`.
#[derive(Debug, Clone, PartialEq)]
pub struct MediumDesc {
    /// The medium's name.
    pub name: String,
    /// The value of `string type` (`"homogeneous"`, `"heterogeneous"`, ...), marked used.
    pub ty: String,
    /// The parameters (`sigma_a`, `sigma_s`, `scale`, `g`, `preset`, `density`, ...).
    pub params: ParamSet,
    /// The CTM at the directive (medium → world; pbrt-v3 places grids with it).
    pub medium_to_world: Matrix4,
    /// Where the directive is.
    pub loc: Loc,
}

/// The media on the two sides of a surface (pbrt-v3's `MediumInterface`): indices into
/// [`SceneDesc::media`], `None` = vacuum. `inside` is on the side opposite the surface normal.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct MediumInterfaceDesc {
    /// The medium on the inside (against the normal).
    pub inside: Option<usize>,
    /// The medium on the outside (along the normal).
    pub outside: Option<usize>,
}

impl MediumInterfaceDesc {
    /// True if the two sides differ (pbrt-v3: only such surfaces change a ray's medium).
    pub fn is_transition(&self) -> bool {
        self.inside != self.outside
    }
}

/// An `ObjectInstance "name"`.
#[derive(Debug, Clone, PartialEq)]
pub struct InstanceDesc {
    /// The object's name (a key of [`SceneDesc::objects`]).
    pub name: String,
    /// The CTM at `ObjectInstance`. A point of an instanced shape lands in the world at
    /// `instance_to_world · shape.object_to_world · p`.
    pub instance_to_world: Matrix4,
    /// Where the directive is.
    pub loc: Loc,
}

/// A whole scene description.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SceneDesc {
    /// The camera (absent if the file has none).
    pub camera: Option<CameraDesc>,
    /// `Film`.
    pub film: Option<Directive>,
    /// `Sampler`.
    pub sampler: Option<Directive>,
    /// `PixelFilter`.
    pub filter: Option<Directive>,
    /// `Integrator`.
    pub integrator: Option<Directive>,
    /// `Accelerator`.
    pub accelerator: Option<Directive>,
    /// All textures, in file order.
    pub textures: Vec<TextureDesc>,
    /// All materials (named and unnamed), in file order.
    pub materials: Vec<MaterialDesc>,
    /// Named materials: name → index into `materials`. pbrt-v3 scopes named materials by
    /// AttributeBegin/End; the loader resolves `NamedMaterial` with that scoping, and this map
    /// holds the last definition of each name, whatever its scope.
    pub named_materials: HashMap<String, usize>,
    /// Shapes outside ObjectBegin/End, in file order.
    pub shapes: Vec<ShapeDesc>,
    /// `LightSource`s, in file order.
    pub lights: Vec<LightDesc>,
    /// Objects defined with ObjectBegin/End: name → their shapes.
    pub objects: HashMap<String, Vec<ShapeDesc>>,
    /// `ObjectInstance`s, in file order.
    pub instances: Vec<InstanceDesc>,
    /// Every `MakeNamedMedium`, in file order.
    pub media: Vec<MediumDesc>,
    /// Named media: name → index into `media` (the last definition of each name; pbrt-v3's
    /// named media are global, not scoped by AttributeBegin/End).
    pub named_media: HashMap<String, usize>,
    /// Named coordinate systems (`CoordinateSystem`, plus `"camera"` = camera→world set by
    /// `Camera` and `"world"` = identity set by `WorldBegin`).
    pub named_coordinate_systems: HashMap<String, Matrix4>,
    /// Non-fatal remarks (ignored directives, motion blur, unclosed blocks, ...).
    pub warnings: Vec<Warning>,
    /// The directory of the main scene file (for `parse_str`, of the virtual path).
    pub base_dir: PathBuf,
    /// Every file read (the main file first, then includes in order).
    pub files: Vec<PathBuf>,
}

impl SceneDesc {
    /// Resolves a path written in the scene the way pbrt-v3 does: absolute paths stay as they
    /// are, relative ones are relative to the directory of the **main** scene file
    /// ([`base_dir`](Self::base_dir)), even inside included files.
    pub fn resolve(&self, rel: &str) -> PathBuf {
        let p = Path::new(rel);
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            self.base_dir.join(p)
        }
    }

    /// As [`resolve`](Self::resolve), but if that file does not exist and one relative to the
    /// directory of the file containing `loc` does, returns the latter (convenient for
    /// included files written to be self-contained).
    pub fn resolve_at(&self, rel: &str, loc: &Loc) -> PathBuf {
        let main = self.resolve(rel);
        if main.exists() || Path::new(rel).is_absolute() {
            return main;
        }
        let local = loc.dir().join(rel);
        if local.exists() {
            local
        } else {
            main
        }
    }

    /// All shapes that end up in the world, with their final object→world matrix: the
    /// top-level shapes, then each instance's shapes (instance_to_world · object_to_world).
    pub fn world_shapes(&self) -> Vec<(&ShapeDesc, Matrix4)> {
        let mut out: Vec<(&ShapeDesc, Matrix4)> = self.shapes.iter().map(|s| (s, s.object_to_world)).collect();
        for inst in &self.instances {
            if let Some(shapes) = self.objects.get(&inst.name) {
                for s in shapes {
                    out.push((s, crate::math::mul(&inst.instance_to_world, &s.object_to_world)));
                }
            }
        }
        out
    }
}
