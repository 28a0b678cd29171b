//! The names pbrt-v3's scene format has for each kind of directive, as the loader knows them.
//!
//! The loader treats a name in these lists that it does not implement as pbrt-v3 does an
//! unavailable feature (skipped or substituted, with a warning); a shape, light, area light,
//! material or texture name outside them is an error at its directive. `docs/pbrt-v3-support.md`
//! says what happens to each name and parameter; a test checks that its tables name exactly
//! these lists.

/// `Shape` types.
pub const PBRT_SHAPES: &[&str] = &[
    "sphere",
    "cylinder",
    "disk",
    "cone",
    "paraboloid",
    "hyperboloid",
    "curve",
    "trianglemesh",
    "plymesh",
    "heightfield",
    "loopsubdiv",
    "nurbs",
];

/// `LightSource` types (`exinfinite` is pbrt-v3's other name of `infinite`).
pub const PBRT_LIGHTS: &[&str] = &[
    "point",
    "spot",
    "goniometric",
    "projection",
    "distant",
    "infinite",
    "exinfinite",
];

/// `AreaLightSource` types (`area` is pbrt-v3's other name of `diffuse`).
pub const PBRT_AREA_LIGHTS: &[&str] = &["diffuse", "area"];

/// `Material` / `MakeNamedMaterial` types (`""`, `none` and `interface` mean no material).
pub const PBRT_MATERIALS: &[&str] = &[
    "",
    "none",
    "interface",
    "matte",
    "plastic",
    "translucent",
    "glass",
    "mirror",
    "hair",
    "disney",
    "mix",
    "metal",
    "substrate",
    "uber",
    "subsurface",
    "kdsubsurface",
    "fourier",
];

/// `Texture` classes.
pub const PBRT_TEXTURES: &[&str] = &[
    "constant",
    "scale",
    "mix",
    "bilerp",
    "imagemap",
    "uv",
    "checkerboard",
    "dots",
    "fbm",
    "wrinkled",
    "windy",
    "marble",
    "ptex",
];

/// `Camera` types (all but `perspective` render as `perspective`, with a warning).
pub const PBRT_CAMERAS: &[&str] = &["perspective", "orthographic", "realistic", "environment"];

/// `Sampler` types (`lowdiscrepancy` is pbrt-v3's other name of `02sequence`).
pub const PBRT_SAMPLERS: &[&str] = &[
    "halton",
    "sobol",
    "random",
    "stratified",
    "02sequence",
    "lowdiscrepancy",
    "maxmindist",
];

/// `PixelFilter` types.
pub const PBRT_FILTERS: &[&str] = &["box", "gaussian", "mitchell", "sinc", "triangle"];

/// `Film` types.
pub const PBRT_FILMS: &[&str] = &["image"];

/// `Integrator` types of pbrt-v3 (the renderer's own are
/// [`crate::run::INTEGRATORS`]; the scene's name is resolved when rendering).
pub const PBRT_INTEGRATORS: &[&str] = &[
    "whitted",
    "directlighting",
    "path",
    "volpath",
    "bdpt",
    "mlt",
    "ambientocclusion",
    "sppm",
];

/// `Accelerator` types (the renderer always builds its own BVH; see `--accel`).
pub const PBRT_ACCELERATORS: &[&str] = &["bvh", "kdtree"];

/// `MakeNamedMedium` types (both supported; see [`crate::medium`]).
pub const PBRT_MEDIA: &[&str] = &["homogeneous", "heterogeneous"];
