//! Parser and loader semantics: tokens, parameters, transforms, attributes, includes,
//! instancing, and a catalogue of malformed inputs with their expected locations.

use crate::common;

use std::path::Path;

use pbrt::math::{self, transform_point, Matrix4, IDENTITY};
use pbrt::{parse_bytes, parse_file, parse_str, Error, FloatParam, SceneDesc, SpectrumParam};

fn parse(text: &str) -> SceneDesc {
    parse_str(text, Path::new("/virtual/test.pbrt")).unwrap_or_else(|e| panic!("{e}"))
}

fn err(text: &str) -> Error {
    match parse_str(text, Path::new("/virtual/test.pbrt")) {
        Ok(_) => panic!("expected an error for {text:?}"),
        Err(e) => e,
    }
}

fn close(a: &Matrix4, b: &Matrix4) -> bool {
    a.iter()
        .flatten()
        .zip(b.iter().flatten())
        .all(|(x, y)| (x - y).abs() < 1e-9)
}

fn close3(a: [f64; 3], b: [f64; 3]) -> bool {
    (0..3).all(|i| (a[i] - b[i]).abs() < 1e-9)
}

fn world(body: &str) -> SceneDesc {
    parse(&format!("WorldBegin\n{body}\nWorldEnd\n"))
}

// ---------------------------------------------------------------- tokens and parameters

#[test]
fn numbers_comments_strings_and_bools() {
    let s = parse(
        "# a comment with \u{e9} and \"quotes\" [\n\
         Film \"image\" # trailing comment\n\
           \"float a\" [ 8.65485e-007 -.5 +1 2. 1E3 ]  \"integer n\" 3\n\
           \"string s\" \"tab\\there \\\"q\\\" back\\\\slash\"\n\
           \"bool b1\" \"true\" \"bool b2\" [ \"false\" ] \"bool b3\" true \"bool b4\" [ false true ]\n\
         WorldBegin WorldEnd",
    );
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    let f = s.film.unwrap();
    assert_eq!(f.name, "image");
    assert_eq!(
        f.params.floats("a").unwrap().unwrap(),
        &[8.65485e-7, -0.5, 1.0, 2.0, 1000.0]
    );
    assert_eq!(f.params.int("n", 0).unwrap(), 3);
    assert_eq!(f.params.string("s", "").unwrap(), "tab\there \"q\" back\\slash");
    assert!(f.params.bool("b1", false).unwrap());
    assert!(!f.params.bool("b2", true).unwrap());
    assert!(f.params.bool("b3", false).unwrap());
    assert_eq!(f.params.bools("b4").unwrap().unwrap(), &[false, true]);
    assert!(f.params.unused().is_empty());
    assert_eq!(f.loc.line, 2);
    assert_eq!(f.loc.col, 1);
}

#[test]
fn typed_lookups_and_unused() {
    let s = world(
        "Shape \"trianglemesh\" \"point P\" [0 0 0 1 0 0 1 1 0] \"integer indices\" [0 1 2]\n\
           \"normal N\" [0 0 1 0 0 1 0 0 1] \"float uv\" [0 0 1 0 1 1] \"float extra\" 3\n\
         Shape \"trianglemesh\" \"point3 P\" [0 0 0 1 0 0 1 1 0] \"point2 st\" [0 0 1 0 1 1]\n\
           \"vector3 dir\" [1 2 3] \"point from\" [4 5 6]",
    );
    let a = &s.shapes[0].params;
    assert_eq!(a.points3("P").unwrap().unwrap()[1], [1.0, 0.0, 0.0]);
    assert_eq!(a.ints("indices").unwrap().unwrap(), &[0, 1, 2]);
    assert_eq!(a.normals("N").unwrap().unwrap().len(), 3);
    assert_eq!(a.uvs().unwrap().unwrap(), vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]);
    let unused: Vec<&str> = a.unused().iter().map(|p| p.name.as_str()).collect();
    assert_eq!(unused, vec!["extra"]);
    let b = &s.shapes[1].params;
    assert_eq!(b.uvs().unwrap().unwrap().len(), 3);
    assert_eq!(b.vector3("dir").unwrap(), Some([1.0, 2.0, 3.0]));
    assert_eq!(b.point3("from").unwrap(), Some([4.0, 5.0, 6.0]));
    assert_eq!(b.point3("missing").unwrap(), None);
    assert_eq!(b.float("missing", 7.5).unwrap(), 7.5);
    // Asking under the wrong type is an error at the parameter.
    let e = b.normals("P").unwrap_err();
    assert!(e.message.contains("declared 'point3'"), "{e}");
    assert_eq!(e.loc.as_ref().map(|l| (l.line, l.col)), Some((4, 22)));
}

#[test]
fn wrong_type_and_count_in_lookups() {
    let s = parse(
        "Camera \"perspective\" \"string fov\" \"wide\" \"float two\" [1 2]\n\
         \"rgb c\" [1 2 3 4 5 6] \"texture t\" \"tex\"\nWorldBegin WorldEnd",
    );
    let p = &s.camera.unwrap().directive.params;
    let e = p.float("fov", 90.0).unwrap_err();
    assert_eq!(
        e.to_string(),
        "/virtual/test.pbrt:1:22: parameter 'fov' is declared 'string' but a float is expected"
    );
    let e = p.float("two", 0.0).unwrap_err();
    assert!(e.message.contains("has 2 values, expected 1"), "{e}");
    let e = p.rgb("c").unwrap_err();
    assert!(e.message.contains("has 2 values, expected 1"), "{e}");
    assert_eq!(e.loc.unwrap().line, 2);
    assert!(p.rgb("t").is_err());
    assert_eq!(p.texture("t"), Some("tex"));
    assert_eq!(p.texture("c"), None);
}

#[test]
fn colours_blackbody_spectrum_xyz() {
    let s = world(
        "Material \"matte\" \"color Kd\" [0.1 0.2 0.3]\n\
         Material \"matte\" \"blackbody Kd\" [6500 1]\n\
         Material \"matte\" \"blackbody Kd\" [2700 2]\n\
         Material \"matte\" \"spectrum Kd\" [300 1 800 1]\n\
         Material \"matte\" \"xyz Kd\" [0.95047 1.0 1.08883]\n\
         Material \"matte\" \"spectrum Kd\" \"metal-Cu-eta\"\n\
         Material \"matte\" \"texture Kd\" \"checks\" \"float sigma\" 10 \"texture roughness\" \"r\"",
    );
    let m = &s.materials;
    assert_eq!(m[0].params.rgb("Kd").unwrap(), Some([0.1, 0.2, 0.3]));
    let bb = m[1].params.rgb("Kd").unwrap().unwrap();
    let (mx, mn) = (
        bb.iter().cloned().fold(0.0, f64::max),
        bb.iter().cloned().fold(9.0, f64::min),
    );
    assert!(mn > 0.0 && mx / mn < 1.15, "6500 K is near white: {bb:?}");
    let warm = m[2].params.rgb("Kd").unwrap().unwrap();
    assert!(warm[0] > warm[1] && warm[1] > warm[2], "2700 K is orange: {warm:?}");
    // Scale 2 doubles the colour.
    let warm1 = pbrt::spectrum::blackbody_rgb(2700.0, 1.0);
    assert!((warm[0] - 2.0 * warm1[0]).abs() < 1e-12);
    // A constant spectrum of 1 has luminance 1.
    let e = m[3].params.rgb("Kd").unwrap().unwrap();
    let y = 0.212671 * e[0] + 0.715160 * e[1] + 0.072169 * e[2];
    assert!((y - 1.0).abs() < 0.01, "{e:?} Y = {y}");
    // D65's XYZ white maps to sRGB (1, 1, 1).
    let w = m[4].params.rgb("Kd").unwrap().unwrap();
    assert!(w.iter().all(|c| (c - 1.0).abs() < 0.01), "{w:?}");
    // A named spectrum is not supported: None, with a warning from the parser.
    assert_eq!(m[5].params.rgb("Kd").unwrap(), None);
    assert_eq!(s.warnings.len(), 1);
    assert!(s.warnings[0].message.contains("metal-Cu-eta"));
    assert_eq!(s.warnings[0].loc.line, 7);
    assert_eq!(
        m[6].params.rgb_or_texture("Kd").unwrap(),
        Some(SpectrumParam::Texture("checks"))
    );
    assert_eq!(
        m[0].params.rgb_or_texture("Kd").unwrap(),
        Some(SpectrumParam::Rgb([0.1, 0.2, 0.3]))
    );
    assert_eq!(
        m[6].params.float_or_texture("sigma").unwrap(),
        Some(FloatParam::Value(10.0))
    );
    assert_eq!(
        m[6].params.float_or_texture("roughness").unwrap(),
        Some(FloatParam::Texture("r"))
    );
}

#[test]
fn integer_params_truncate_with_warning() {
    let s = parse(
        "Sampler \"random\" \"integer pixelsamples\" [ 64.0 ]\nFilm \"image\" \"integer x\" 2.5\nWorldBegin WorldEnd",
    );
    assert_eq!(s.sampler.unwrap().params.int("pixelsamples", 0).unwrap(), 64);
    assert_eq!(s.film.unwrap().params.int("x", 0).unwrap(), 2);
    assert_eq!(s.warnings.len(), 1);
}

// ---------------------------------------------------------------- transforms

fn shape_ctm(body: &str) -> Matrix4 {
    let s = world(&format!("{body}\nShape \"sphere\""));
    s.shapes.last().unwrap().object_to_world
}

#[test]
fn transform_is_transposed_and_replaces() {
    let m = shape_ctm("Translate 9 9 9\nTransform [1 0 0 0  0 2 0 0  0 0 3 0  5 6 7 1]");
    let want = [
        [1.0, 0.0, 0.0, 5.0],
        [0.0, 2.0, 0.0, 6.0],
        [0.0, 0.0, 3.0, 7.0],
        [0.0, 0.0, 0.0, 1.0],
    ];
    assert_eq!(m, want);
}

#[test]
fn concat_transform_post_multiplies_transposed() {
    // CTM = T(1,2,3) · S(2): (1,1,1) -> (2,2,2) -> (3,4,5).
    let m = shape_ctm("Translate 1 2 3\nConcatTransform [2 0 0 0 0 2 0 0 0 0 2 0 0 0 0 1]");
    assert!(close3(transform_point(&m, [1.0, 1.0, 1.0]), [3.0, 4.0, 5.0]));
    // A translation inside ConcatTransform is in the last row as written.
    let m = shape_ctm("Scale 2 2 2\nConcatTransform [1 0 0 0 0 1 0 0 0 0 1 0 1 0 0 1]");
    assert!(close3(transform_point(&m, [0.0; 3]), [2.0, 0.0, 0.0]));
}

#[test]
fn translate_scale_rotate_identity() {
    let m = shape_ctm("Scale 2 2 2\nTranslate 1 0 0");
    assert!(close3(transform_point(&m, [0.0; 3]), [2.0, 0.0, 0.0]));
    let m = shape_ctm("Rotate 90 0 0 1");
    assert!(close3(transform_point(&m, [1.0, 0.0, 0.0]), [0.0, 1.0, 0.0]));
    let m = shape_ctm("Rotate 90 1 0 0");
    assert!(close3(transform_point(&m, [0.0, 1.0, 0.0]), [0.0, 0.0, 1.0]));
    let m = shape_ctm("Rotate 120 1 1 1");
    assert!(close3(transform_point(&m, [1.0, 0.0, 0.0]), [0.0, 1.0, 0.0]));
    let m = shape_ctm("Translate 1 2 3 Rotate 30 0 1 0 Identity");
    assert_eq!(m, IDENTITY);
}

#[test]
fn look_at_matches_hand_computed_matrix() {
    // Eye (1,2,3) looking at (4,6,3), up +z: dir = (0.6, 0.8, 0), right = up × dir =
    // (-0.8, 0.6, 0), camera up = dir × right = (0, 0, 1). Camera→world has these as columns.
    let s = parse("LookAt 1 2 3  4 6 3  0 0 1\nCamera \"perspective\"\nWorldBegin WorldEnd");
    let cam = s.camera.unwrap();
    let c2w = [
        [-0.8, 0.0, 0.6, 1.0],
        [0.6, 0.0, 0.8, 2.0],
        [0.0, 1.0, 0.0, 3.0],
        [0.0, 0.0, 0.0, 1.0],
    ];
    assert!(close(&cam.camera_to_world, &c2w), "{:?}", cam.camera_to_world);
    assert!(close3(
        transform_point(&cam.world_to_camera, [4.0, 6.0, 3.0]),
        [0.0, 0.0, 5.0]
    ));
    assert!(close(&s.named_coordinate_systems["camera"], &c2w));
    assert_eq!(s.named_coordinate_systems["world"], IDENTITY);
    // The classic: eye on +z looking at the origin, y up; x flips (left-handed camera).
    let m = math::look_at([0.0, 0.0, 5.0], [0.0; 3], [0.0, 1.0, 0.0]).unwrap();
    let want = [
        [-1.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, -1.0, 5.0],
        [0.0, 0.0, 0.0, 1.0],
    ];
    assert!(close(&m, &want));
    assert!(math::look_at([0.0; 3], [0.0, 1.0, 0.0], [0.0, 1.0, 0.0]).is_none());
}

#[test]
fn camera_stores_inverse_of_ctm_and_world_begin_resets() {
    let s = parse("Scale -1 1 1\nTranslate 0 0 -10\nCamera \"perspective\"\nWorldBegin\nShape \"sphere\"\nWorldEnd");
    let cam = s.camera.unwrap();
    // Camera at world (0,0,10): the camera-space origin maps there.
    assert!(close3(
        transform_point(&cam.camera_to_world, [0.0; 3]),
        [0.0, 0.0, 10.0]
    ));
    assert!(close(&math::mul(&cam.camera_to_world, &cam.world_to_camera), &IDENTITY));
    assert_eq!(s.shapes[0].object_to_world, IDENTITY);
}

#[test]
fn matrix_helpers() {
    let m = math::mul(
        &math::translate([1.0, 2.0, 3.0]),
        &math::rotate(33.0, [1.0, 2.0, 0.5]).unwrap(),
    );
    let inv = math::inverse(&m).unwrap();
    assert!(close(&math::mul(&m, &inv), &IDENTITY));
    assert!(math::inverse(&math::scale([1.0, 0.0, 1.0])).is_none());
    let p = math::perspective(90.0, 1.0, 11.0);
    assert!(close3(transform_point(&p, [1.0, 1.0, 1.0]), [1.0, 1.0, 0.0]));
    assert!(close3(transform_point(&p, [0.0, 0.0, 11.0]), [0.0, 0.0, 1.0]));
    assert!(math::det3(&math::scale([-1.0, 1.0, 1.0])) < 0.0);
    let n = math::transform_normal(&math::scale([2.0, 1.0, 1.0]), [1.0, 1.0, 0.0]).unwrap();
    assert!(close3(n, [0.5, 1.0, 0.0]));
}

#[test]
fn coordinate_systems() {
    let s = parse(
        "Translate 0 0 -4\nCamera \"perspective\"\nWorldBegin\nTranslate 1 0 0\nCoordinateSystem \"mine\"\n\
         Identity\nCoordSysTransform \"mine\"\nShape \"sphere\"\nCoordSysTransform \"camera\"\nShape \"sphere\"\n\
         CoordSysTransform \"nope\"\nWorldEnd",
    );
    assert_eq!(s.shapes[0].object_to_world, math::translate([1.0, 0.0, 0.0]));
    assert!(close(&s.shapes[1].object_to_world, &math::translate([0.0, 0.0, 4.0])));
    assert_eq!(s.warnings.len(), 1);
    assert!(s.warnings[0].message.contains("nope"));
}

#[test]
fn active_transform_keeps_start_transform() {
    let s = world("ActiveTransform EndTime\nTranslate 5 0 0\nActiveTransform All\nTranslate 0 1 0\nShape \"sphere\"");
    assert_eq!(s.shapes[0].object_to_world, math::translate([0.0, 1.0, 0.0]));
    assert_eq!(s.warnings.len(), 1);
    assert!(s.warnings[0].message.contains("motion blur"));
}

// ---------------------------------------------------------------- graphics state

#[test]
fn attributes_restore_state() {
    let s = world(
        "Material \"plastic\"\n\
         AttributeBegin\n\
           Translate 1 0 0\n  Material \"matte\"\n  AreaLightSource \"diffuse\" \"rgb L\" [1 1 1]\n  ReverseOrientation\n\
           Shape \"sphere\"\n\
           TransformBegin\n    Translate 0 1 0\n    Material \"glass\"\n    Shape \"sphere\"\n  TransformEnd\n\
           Shape \"sphere\"\n\
         AttributeEnd\n\
         Shape \"sphere\"\n\
         Material \"\"\nShape \"disk\"",
    );
    let sh = &s.shapes;
    assert_eq!(sh.len(), 5);
    assert_eq!(s.materials[sh[0].material.unwrap()].ty, "matte");
    assert!(sh[0].area_light.is_some() && sh[0].reverse_orientation);
    assert_eq!(sh[1].object_to_world, math::translate([1.0, 1.0, 0.0]));
    // TransformEnd restores only the transform; the material set inside stays.
    assert_eq!(sh[2].object_to_world, math::translate([1.0, 0.0, 0.0]));
    assert_eq!(s.materials[sh[2].material.unwrap()].ty, "glass");
    assert!(sh[2].area_light.is_some());
    // AttributeEnd restores transform, material, area light and orientation.
    assert_eq!(sh[3].object_to_world, IDENTITY);
    assert_eq!(s.materials[sh[3].material.unwrap()].ty, "plastic");
    assert!(sh[3].area_light.is_none() && !sh[3].reverse_orientation);
    assert_eq!(s.materials[sh[4].material.unwrap()].ty, "");
}

#[test]
fn default_material_is_none() {
    let s = world("Shape \"sphere\"");
    assert_eq!(s.shapes[0].material, None);
}

#[test]
fn named_materials_textures_and_mix_are_scoped() {
    let s = world(
        "Texture \"t\" \"color\" \"constant\" \"rgb value\" [1 0 0]\n\
         Texture \"f\" \"float\" \"constant\" \"float value\" 0.5\n\
         MakeNamedMaterial \"a\" \"string type\" \"matte\" \"texture Kd\" \"t\"\n\
         AttributeBegin\n\
           Texture \"t\" \"spectrum\" \"constant\" \"rgb value\" [0 1 0]\n\
           MakeNamedMaterial \"a\" \"string type\" \"plastic\" \"texture Kd\" \"t\"\n\
           NamedMaterial \"a\"\n  Shape \"sphere\"\n\
         AttributeEnd\n\
         MakeNamedMaterial \"b\" \"string type\" \"glass\"\n\
         Material \"mix\" \"string namedmaterial1\" \"a\" \"string namedmaterial2\" \"b\" \"rgb amount\" [.5 .5 .5]\n\
         Shape \"sphere\"\n\
         NamedMaterial \"a\"\nShape \"sphere\"",
    );
    let (s0, s1, s2) = (&s.shapes[0], &s.shapes[1], &s.shapes[2]);
    let inner = &s.materials[s0.material.unwrap()];
    assert_eq!(inner.ty, "plastic");
    assert_eq!(
        inner.texture_scope.spectrum(inner.params.texture("Kd").unwrap()),
        Some(2)
    );
    let outer = &s.materials[s2.material.unwrap()];
    assert_eq!(outer.ty, "matte");
    assert_eq!(outer.texture_scope.spectrum("t"), Some(0));
    assert_eq!(outer.texture_scope.float("f"), Some(1));
    assert_eq!(outer.texture_scope.spectrum("f"), None);
    let mix = &s.materials[s1.material.unwrap()];
    assert_eq!(mix.ty, "mix");
    let [m1, m2] = mix.mix.unwrap();
    assert_eq!(
        (s.materials[m1].ty.as_str(), s.materials[m2].ty.as_str()),
        ("matte", "glass")
    );
    assert!(mix.params.unused().iter().all(|p| p.name == "amount"));
    assert_eq!(s.textures[0].kind, "spectrum");
    // The inner redefinitions warn (texture t, material a).
    assert_eq!(s.warnings.len(), 2, "{:?}", s.warnings);
    // The scene-wide map holds the last definition.
    assert_eq!(s.materials[s.named_materials["a"]].ty, "plastic");
}

#[test]
fn object_instancing() {
    let s = world(
        "ObjectBegin \"thing\"\n  Translate 0 0 1\n  Material \"metal\"\n  Shape \"sphere\"\n\
           AreaLightSource \"diffuse\"\n  Shape \"disk\"\nObjectEnd\n\
         Shape \"cylinder\"\n\
         Translate 10 0 0\nObjectInstance \"thing\"\nTranslate 10 0 0\nObjectInstance \"thing\"",
    );
    assert_eq!(s.shapes.len(), 1);
    assert_eq!(s.shapes[0].material, None, "ObjectEnd restores the material");
    assert_eq!(
        s.shapes[0].object_to_world, IDENTITY,
        "ObjectEnd restores the transform"
    );
    let obj = &s.objects["thing"];
    assert_eq!(obj.len(), 2);
    assert!(obj.iter().all(|x| x.area_light.is_none()));
    assert_eq!(s.warnings.len(), 1);
    assert_eq!(s.instances.len(), 2);
    assert_eq!(s.instances[1].instance_to_world, math::translate([20.0, 0.0, 0.0]));
    let all = s.world_shapes();
    assert_eq!(all.len(), 5);
    assert_eq!(all[4].1, math::translate([20.0, 0.0, 1.0]));
    assert_eq!(s.materials[all[4].0.material.unwrap()].ty, "metal");
}

#[test]
fn lights_textures_and_options() {
    let s = parse(
        "Accelerator \"bvh\"\nIntegrator \"sppm\"\nPixelFilter \"gaussian\"\nColorSpace \"srgb\"\n\
         MakeNamedMedium \"fog\" \"string type\" \"homogeneous\"\nWorldBegin\n\
         AttributeBegin\nTranslate 0 5 0\nLightSource \"spot\" \"blackbody I\" [3000 10] \"point from\" [0 0 0]\nAttributeEnd\n\
         LightSource \"infinite\" \"rgb L\" [.1 .1 .1]\nMediumInterface \"fog\" \"\"\nMediumInterface \"fog\"\n\
         Texture \"img\" \"spectrum\" \"imagemap\" \"string filename\" \"a b.tga\"\nWorldEnd",
    );
    assert_eq!(s.accelerator.as_ref().unwrap().name, "bvh");
    assert_eq!(s.integrator.as_ref().unwrap().name, "sppm");
    assert_eq!(s.filter.as_ref().unwrap().name, "gaussian");
    assert_eq!(s.lights.len(), 2);
    assert_eq!(s.lights[0].light_to_world, math::translate([0.0, 5.0, 0.0]));
    assert!(s.lights[0].directive.params.rgb("I").unwrap().unwrap()[0] > 0.0);
    assert_eq!(s.lights[1].directive.name, "infinite");
    assert_eq!(s.textures[0].class, "imagemap");
    assert_eq!(s.resolve("a b.tga"), Path::new("/virtual/a b.tga"));
    assert_eq!(s.resolve("/abs/x.ply"), Path::new("/abs/x.ply"));
    assert_eq!(s.warnings.len(), 1, "{:?}", s.warnings); // ColorSpace
    assert_eq!(s.media.len(), 1);
    assert_eq!(s.lights[1].medium, None, "the light precedes the MediumInterface");
}

#[test]
fn end_of_input_warnings() {
    let s = parse("WorldBegin\nAttributeBegin\n");
    let msgs: Vec<&str> = s.warnings.iter().map(|w| w.message.as_str()).collect();
    assert_eq!(msgs.len(), 2, "{msgs:?}");
    assert!(msgs[0].contains("AttributeBegin is never closed"));
    assert!(msgs[1].contains("missing WorldEnd"));
    let s = parse("WorldBegin WorldEnd Shape \"sphere\"");
    assert!(s.shapes.is_empty());
    assert!(s.warnings[0].message.contains("after WorldEnd"));
}

// ---------------------------------------------------------------- includes

#[test]
fn include_relative_to_main_file_and_loops() {
    let dir = common::temp_dir("include");
    common::write(
        &dir,
        "sub/geom.pbrt",
        b"Shape \"plymesh\" \"string filename\" \"models/m.ply\"\nInclude \"sub/more.pbrt\"\n",
    );
    common::write(
        &dir,
        "sub/more.pbrt",
        b"Import \"local.pbrt\" # relative to sub/ as a fallback\n",
    );
    common::write(&dir, "sub/local.pbrt", b"Shape \"sphere\"\n");
    let main = common::write(
        &dir,
        "scene.pbrt",
        b"WorldBegin\nInclude \"sub/geom.pbrt\"\nShape \"disk\"\nWorldEnd\n",
    );
    let s = parse_file(&main).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.shapes.len(), 3);
    assert_eq!(s.shapes[0].loc.file.file_name().unwrap(), "geom.pbrt");
    assert_eq!((s.shapes[0].loc.line, s.shapes[0].loc.col), (1, 1));
    assert_eq!(s.shapes[1].loc.file.file_name().unwrap(), "local.pbrt");
    assert_eq!(s.shapes[2].loc.line, 3);
    assert_eq!(s.files.len(), 4);
    // pbrt-v3 resolves paths against the main file's directory.
    assert_eq!(s.resolve("models/m.ply"), dir.join("models/m.ply"));

    common::write(&dir, "a.pbrt", b"WorldBegin\nInclude \"b.pbrt\"\n");
    common::write(&dir, "b.pbrt", b"\n  Include \"a.pbrt\"\n");
    let e = parse_file(&dir.join("a.pbrt")).unwrap_err();
    assert!(e.message.contains("include loop"), "{e}");
    let l = e.loc.unwrap();
    assert_eq!(
        (l.file.file_name().unwrap().to_str().unwrap(), l.line, l.col),
        ("b.pbrt", 2, 11)
    );

    let e = parse_file(&dir.join("nope.pbrt")).unwrap_err();
    assert!(e.to_string().contains("nope.pbrt"), "{e}");
    let m2 = common::write(&dir, "c.pbrt", b"Include \"missing.pbrt\"");
    let e = parse_file(&m2).unwrap_err();
    assert!(e.message.contains("missing.pbrt"), "{e}");
    assert_eq!(e.loc.unwrap().col, 9);
}

// ---------------------------------------------------------------- malformed inputs

#[test]
fn malformed_input_catalogue() {
    let cases: &[(&str, (u32, u32), &str)] = &[
        (
            "WorldBegin\nShape \"sphere\" \"float radius\" [ 1 ",
            (2, 31),
            "unterminated array",
        ),
        (
            "WorldBegin\nShape \"sphere\" \"float radius\" [ 1 \nShape \"disk\"",
            (3, 1),
            "expected a number, a string or ']'",
        ),
        (
            "Film \"image\" \"integer xresolution\" [ 10 \"a\" ]",
            (1, 41),
            "mixed numbers and strings",
        ),
        ("Camera \"perspective\" \"float\" 45", (1, 22), "has no name"),
        (
            "Camera \"perspective\" \"floaty fov\" 45",
            (1, 22),
            "unknown parameter type 'floaty'",
        ),
        (
            "Camera \"perspective\" \"float fov\" \"abc\"",
            (1, 22),
            "expects numbers",
        ),
        (
            "Camera \"perspective\" \"string s\" 1",
            (1, 22),
            "expects quoted strings",
        ),
        (
            "Camera \"perspective\" \"float fov\"",
            (1, 33),
            "expected a value for parameter 'float fov'",
        ),
        ("Camera \"perspective\" \"float fov\" ]", (1, 34), "expected a value"),
        (
            "Camera \"perspective\" \"bool b\" \"maybe\"",
            (1, 22),
            "expected \"true\" or \"false\"",
        ),
        (
            "WorldBegin\nAttributeEnd",
            (2, 1),
            "AttributeEnd without a matching AttributeBegin",
        ),
        (
            "WorldBegin\nAttributeBegin\nTransformEnd",
            (3, 1),
            "does not match the open AttributeBegin at 2:1",
        ),
        (
            "WorldBegin\nObjectEnd",
            (2, 1),
            "ObjectEnd without a matching ObjectBegin",
        ),
        (
            "WorldBegin\nNamedMaterial \"nope\"",
            (2, 1),
            "NamedMaterial \"nope\" is not defined",
        ),
        ("Film \"image", (1, 6), "unterminated string"),
        ("Film \"ima\nge\"", (1, 6), "newline"),
        (
            "Film \"image\" \"string filename\" \"a\\qb\"",
            (1, 34),
            "unknown escape",
        ),
        ("Translate 1 2", (1, 14), "end of the file"),
        (
            "Translate 1 x 3",
            (1, 13),
            "expected a number (argument of 'Translate') but found 'x'",
        ),
        ("Transform [ 1 2 3 ]", (1, 19), "expected a number"),
        (
            "Transform [ 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1 1 ]",
            (1, 45),
            "expected ']'",
        ),
        (
            "Film \"image\" \"integer xresolution\" [ 1.5e ]",
            (1, 38),
            "invalid number",
        ),
        ("\"float fov\" 1", (1, 1), "expected a directive"),
        ("[ 1 ]", (1, 1), "expected a directive"),
        (
            "WorldBegin\nShape \"trianglemesh\" \"point3 P\" [ 1 2 3 4 ]",
            (2, 22),
            "not a multiple of 3",
        ),
        (
            "WorldBegin\nMaterial \"matte\" \"rgb Kd\" [ 1 2 ]",
            (2, 18),
            "not a multiple of 3",
        ),
        (
            "WorldBegin\nLightSource \"spot\" \"blackbody I\" [ 3000 ]",
            (2, 20),
            "(temperature, scale) pairs",
        ),
        (
            "WorldBegin\nMaterial \"matte\" \"texture Kd\" [ \"a\" \"b\" ]",
            (2, 18),
            "exactly one texture name",
        ),
        (
            "WorldBegin\nCamera \"perspective\"",
            (2, 1),
            "only allowed before WorldBegin",
        ),
        ("Shape \"sphere\"", (1, 1), "only allowed inside the world block"),
        ("WorldBegin\nWorldBegin", (2, 1), "second WorldBegin"),
        ("WorldBegin\nObjectInstance \"x\"", (2, 1), "no object named \"x\""),
        (
            "WorldBegin\nObjectBegin \"a\"\nObjectBegin \"b\"",
            (3, 1),
            "inside the definition of object \"a\"",
        ),
        (
            "WorldBegin\nMakeNamedMaterial \"a\" \"float x\" 1",
            (2, 1),
            "has no \"string type\"",
        ),
        (
            "WorldBegin\nMaterial \"mix\" \"string namedmaterial1\" \"q\" \"string namedmaterial2\" \"q\"",
            (2, 1),
            "\"q\"",
        ),
        (
            "WorldBegin\nTexture \"t\" \"colour\" \"imagemap\"",
            (2, 13),
            "unknown texture type \"colour\"",
        ),
        ("WorldBegin\nTexture \"t\" \"float\"", (2, 20), "texture class"),
        (
            "Shape 1",
            (1, 7),
            "expected a quoted string (the shape type) after 'Shape'",
        ),
        ("Rotate 10 0 0 0", (1, 1), "axis is zero"),
        ("LookAt 0 0 0 0 0 0 0 1 0", (1, 1), "LookAt"),
        ("Scale 0 1 1 Camera \"perspective\"", (1, 13), "singular"),
        (
            "ActiveTransform Sometimes",
            (1, 17),
            "expected StartTime, EndTime or All",
        ),
        (
            "Film \"\u{e9}\u{e9}\" \"floaty x\" 1",
            (1, 11),
            "unknown parameter type",
        ),
        ("# caf\u{e9}\nFilm \"\u{e9}\" \"float\" 1", (2, 10), "has no name"),
        ("Film \"image\" \"float x\" [ 1 2 \"3\" ]", (1, 30), "mixed"),
        ("Film \"image\" \"float x\" 1e999", (1, 24), "invalid number"),
        ("Film \"image\" \"float x\" nan", (1, 24), "expected a value"),
    ];
    for (text, (line, col), needle) in cases {
        let e = err(text);
        let loc = e
            .loc
            .as_ref()
            .unwrap_or_else(|| panic!("no location for {text:?}: {e}"));
        assert_eq!((loc.line, loc.col), (*line, *col), "{text:?}: {e}");
        assert!(e.message.contains(needle), "{text:?}: {e} (wanted {needle:?})");
        assert!(
            e.to_string().starts_with(&format!("/virtual/test.pbrt:{line}:{col}: ")),
            "{e}"
        );
    }
}

#[test]
fn invalid_utf8_is_an_error_with_location() {
    let p = Path::new("/virtual/bin.pbrt");
    let e = parse_bytes(b"Film \"\xff\"", p).unwrap_err();
    assert_eq!(e.loc.as_ref().map(|l| (l.line, l.col)), Some((1, 6)));
    assert!(e.message.contains("UTF-8"));
    let e = parse_bytes(b"WorldBegin\n  \xc3\x28", p).unwrap_err();
    assert_eq!(e.loc.as_ref().map(|l| (l.line, l.col)), Some((2, 3)));
    // Non-UTF-8 bytes in comments are fine.
    let s = parse_bytes(b"# \xff\xfe latin-1 comment\nWorldBegin WorldEnd", p).unwrap();
    assert!(s.warnings.is_empty());
    // A UTF-8 byte-order mark is skipped.
    assert!(parse_bytes(b"\xef\xbb\xbfWorldBegin WorldEnd", p).is_ok());
}

#[test]
fn unknown_directive_is_a_located_error_naming_the_nearest_known_one() {
    // A typo: the error is at the directive and suggests what was meant.
    let text = "WorldBegin\n  AreaLightSourc \"diffuse\" \"rgb L\" [ 1 1 1 ]\n  Shape \"sphere\"\nWorldEnd\n";
    let e = parse_str(text, Path::new("/virtual/w.pbrt")).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("/virtual/w.pbrt:2:3: unknown directive 'AreaLightSourc'"),
        "{e}"
    );
    assert!(e.message.contains("did you mean 'AreaLightSource'?"), "{e}");
    // Case is ignored when looking for the nearest one.
    let e = err("worldbegin\nWorldEnd");
    assert_eq!(e.loc.as_ref().map(|l| (l.line, l.col)), Some((1, 1)));
    assert!(e.message.contains("did you mean 'WorldBegin'?"), "{e}");
    // Something far from every directive still names the nearest one, without "did you mean".
    let e = err("WorldBegin\n  Foo \"bar\" \"float x\" [ 1 2 ] true\n  Shape \"sphere\"\nWorldEnd\n");
    assert_eq!(e.loc.as_ref().map(|l| (l.line, l.col)), Some((2, 3)));
    assert!(
        e.message.contains("unknown directive 'Foo'") && e.message.contains("nearest known directive is '"),
        "{e}"
    );
    // In an included file, the error names that file.
    let dir = common::temp_dir("unknown-directive");
    common::write(&dir, "inc.pbrt", b"\n  Shpe \"sphere\"\n");
    let main = common::write(&dir, "main.pbrt", b"WorldBegin\nInclude \"inc.pbrt\"\nWorldEnd\n");
    let e = parse_file(&main).unwrap_err();
    let l = e.loc.as_ref().unwrap();
    assert_eq!(
        (l.file.file_name().unwrap().to_str().unwrap(), l.line, l.col),
        ("inc.pbrt", 2, 3),
        "{e}"
    );
    assert!(e.message.contains("did you mean 'Shape'?"), "{e}");
}

#[test]
fn empty_scene_and_scene_without_world_block_are_errors() {
    for text in ["", "   \n\n", "# only a comment\n"] {
        let e = err(text);
        assert!(e.message.contains("the scene is empty"), "{text:?}: {e}");
        assert!(e.to_string().starts_with("/virtual/test.pbrt:"), "{e}");
    }
    let e = err("LookAt 0 0 -5 0 0 0 0 1 0\nCamera \"perspective\"\nFilm \"image\"\n");
    assert!(e.message.contains("no WorldBegin"), "{e}");
    assert_eq!(e.loc.as_ref().map(|l| l.line), Some(4), "{e}");
    // A world block without WorldEnd is still read, with a warning.
    let s = parse("WorldBegin\nShape \"sphere\"\n");
    assert_eq!(s.shapes.len(), 1);
    assert!(s.warnings.iter().any(|w| w.message.contains("missing WorldEnd")));
}

#[test]
fn warnings_display_their_location_and_message_once() {
    let s = parse("WorldBegin\nAttributeBegin\n");
    let w = s.warnings[0].to_string();
    assert_eq!(
        w,
        "/virtual/test.pbrt:2:1: AttributeBegin is never closed by AttributeEnd"
    );
    assert!(!w.contains("warning"), "the caller says it is a warning: {w}");
}

// ---------------------------------------------------------------- participating media

#[test]
fn named_media_and_medium_interfaces_follow_the_graphics_state() {
    let s = parse(
        "MediumInterface \"\" \"air\"\nCamera \"perspective\"\n\
         Translate 1 2 3\nMakeNamedMedium \"fog\" \"string type\" \"homogeneous\" \"float g\" 0.3\nWorldBegin\n\
         MakeNamedMedium \"air\" \"string type\" \"heterogeneous\" \"integer nx\" 1 \"float density\" [2]\n\
         Shape \"sphere\"\n\
         AttributeBegin\nMediumInterface \"fog\" \"\"\nShape \"sphere\"\nLightSource \"point\"\nAttributeEnd\n\
         Shape \"sphere\"\nMediumInterface \"fog\"\nShape \"sphere\"\nLightSource \"point\"\nWorldEnd\n",
    );
    assert_eq!(s.media.len(), 2);
    assert_eq!(
        (s.media[0].name.as_str(), s.media[0].ty.as_str()),
        ("fog", "homogeneous")
    );
    assert_eq!(
        s.media[0].medium_to_world,
        math::translate([1.0, 2.0, 3.0]),
        "the CTM at MakeNamedMedium"
    );
    assert_eq!((s.media[0].loc.line, s.media[0].loc.col), (4, 1));
    assert_eq!(s.media[1].ty, "heterogeneous");
    assert_eq!(s.named_media["air"], 1);
    // The camera's medium is named before it is defined: resolved at the end, as pbrt-v3.
    assert_eq!(s.camera.as_ref().unwrap().medium, Some(1));
    let mi: Vec<(Option<usize>, Option<usize>)> = s
        .shapes
        .iter()
        .map(|x| (x.medium_interface.inside, x.medium_interface.outside))
        .collect();
    // Before WorldBegin's MediumInterface "" "air" is still in effect (graphics state is not
    // reset by WorldBegin); AttributeEnd restores it; one name means both sides.
    assert_eq!(
        mi,
        [(None, Some(1)), (Some(0), None), (None, Some(1)), (Some(0), Some(0))]
    );
    assert!(!s.shapes[3].medium_interface.is_transition());
    assert!(s.shapes[1].medium_interface.is_transition());
    let lights: Vec<Option<usize>> = s.lights.iter().map(|l| l.medium).collect();
    assert_eq!(lights, [None, Some(0)], "lights take the outside medium");
}

#[test]
fn medium_errors_name_their_location() {
    let e = err("WorldBegin\nMakeNamedMedium \"fog\" \"float g\" 0.5\nWorldEnd\n");
    assert_eq!(e.loc.as_ref().map(|l| (l.line, l.col)), Some((2, 1)), "{e}");
    assert!(e.message.contains("no \"string type\""), "{e}");
    // A shape naming a medium that is not (yet) defined.
    let e = err("WorldBegin\nMediumInterface \"fog\" \"\"\n  Shape \"sphere\"\nWorldEnd\n");
    assert_eq!(e.loc.as_ref().map(|l| (l.line, l.col)), Some((3, 3)), "{e}");
    assert!(e.message.contains("no medium named \"fog\""), "{e}");
    assert!(e.message.contains("MediumInterface at 2:1"), "{e}");
    // The camera's medium is never defined.
    let e = err("MediumInterface \"mist\"\n Camera \"perspective\"\nWorldBegin\nWorldEnd\n");
    assert_eq!(e.loc.as_ref().map(|l| (l.line, l.col)), Some((2, 2)), "{e}");
    assert!(e.message.contains("\"mist\""), "{e}");
    // A light naming an undefined medium.
    let e = err("WorldBegin\nMediumInterface \"a\" \"b\"\nLightSource \"point\"\nWorldEnd\n");
    assert_eq!(e.loc.as_ref().map(|l| l.line), Some(3), "{e}");
    // A redefinition warns.
    let s = world(
        "MakeNamedMedium \"m\" \"string type\" \"homogeneous\"\nMakeNamedMedium \"m\" \"string type\" \"homogeneous\"",
    );
    assert_eq!(s.named_media["m"], 1);
    assert!(
        s.warnings.iter().any(|w| w.message.contains("redefined")),
        "{:?}",
        s.warnings
    );
}
