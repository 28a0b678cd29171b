//! Materials built from parsed descriptions as veach-mis, veach-ajar and the Cornell box use
//! them, plus defaults, mix, and the warnings for unknown types/parameters. The checks are on
//! deterministic values (f32 rounding tolerances only).

use glam::{Vec2, Vec3};
use render::bsdf::{Bxdf, Fresnel, TransportMode};
use render::interaction::{Shading, SurfaceInteraction};
use render::material::{build_all, copper_eta_k, Material};
use render::texture::ImageCache;

use std::f32::consts::FRAC_1_PI;
use std::path::Path;

fn si() -> SurfaceInteraction {
    SurfaceInteraction {
        p: Vec3::ZERO,
        n: Vec3::Z,
        uv: Vec2::new(0.3, 0.6),
        dpdu: Vec3::X,
        dpdv: Vec3::Y,
        shading: Shading {
            n: Vec3::Z,
            dpdu: Vec3::X,
        },
        wo: Vec3::Z,
        t: 1.0,
        prim: 0,
    }
}

const SCENE: &str = r#"
WorldBegin
MakeNamedMaterial "Diffuse" "string type" [ "matte" ] "rgb Kd" [ 0.5 0.5 0.5 ]
MakeNamedMaterial "Rough" "string type" [ "metal" ] "rgb eta" [ 0.200438 0.924033 1.102212 ] "rgb k" [ 3.912949 2.452848 2.142188 ] "bool remaproughness" [ "false" ] "float uroughness" [ 0.100000 ] "float vroughness" [ 0.100000 ]
MakeNamedMaterial "Glass" "string type" [ "glass" ] "float index" [ 1.500000 ] "bool remaproughness" [ "false" ]
MakeNamedMaterial "Copper" "string type" [ "metal" ]
MakeNamedMaterial "Mixed" "string type" [ "mix" ] "string namedmaterial1" [ "Diffuse" ] "string namedmaterial2" [ "Rough" ] "rgb amount" [ 0.25 0.25 0.25 ]
MakeNamedMaterial "Weird" "string type" [ "velvet" ]
MakeNamedMaterial "Typo" "string type" [ "matte" ] "rgb Kdd" [ 1 0 0 ]
MakeNamedMaterial "Nothing" "string type" [ "none" ]
Texture "checks" "spectrum" "checkerboard" "float uscale" [ 2 ] "float vscale" [ 2 ] "rgb tex1" [ 1 0 0 ] "rgb tex2" [ 0 0 1 ]
MakeNamedMaterial "Checked" "string type" [ "matte" ] "texture Kd" [ "checks" ]
WorldEnd
"#;

fn build(text: &str) -> (pbrt::SceneDesc, Vec<Material>, Vec<pbrt::Warning>) {
    let desc = pbrt::parse_str(text, Path::new("/virtual/scene.pbrt")).expect("parse");
    let mut w = Vec::new();
    let mats = build_all(&desc, &mut ImageCache::new(), &mut w).expect("build");
    (desc, mats, w)
}

fn named<'a>(d: &pbrt::SceneDesc, m: &'a [Material], name: &str) -> &'a Material {
    &m[d.named_materials[name]]
}

#[test]
fn veach_materials() {
    let (d, m, w) = build(SCENE);
    let s = si();
    let wo = Vec3::new(0.3, 0.1, 0.9).normalize();
    let wi = Vec3::new(-0.4, 0.2, 0.8).normalize();

    // matte Kd 0.5: Lambert 0.5/π.
    let b = named(&d, &m, "Diffuse").bsdf(&s, TransportMode::Radiance).unwrap();
    assert_eq!(b.num_components(), 1);
    assert!((b.f(wo, wi, TransportMode::Radiance).g - 0.5 * FRAC_1_PI).abs() < 1e-6);

    // metal as veach-mis: α = 0.1 unremapped, the given η and k.
    let b = named(&d, &m, "Rough").bsdf(&s, TransportMode::Radiance).unwrap();
    match b.lobes().next().unwrap().0 {
        Bxdf::MicrofacetReflection {
            distrib,
            fresnel: Fresnel::Conductor { eta_t, k, .. },
            ..
        } => {
            assert!((distrib.alpha_x - 0.1).abs() < 1e-7 && (distrib.alpha_y - 0.1).abs() < 1e-7);
            assert!((eta_t.r - 0.200438).abs() < 1e-6 && (k.b - 2.142188).abs() < 1e-6);
        }
        other => panic!("unexpected lobe {other:?}"),
    }

    // smooth glass: one FresnelSpecular lobe with η = 1.5; BSDF eta 1.5.
    let b = named(&d, &m, "Glass").bsdf(&s, TransportMode::Radiance).unwrap();
    assert!(b.is_specular() && (b.eta - 1.5).abs() < 1e-7);
    assert!(matches!(
        b.lobes().next().unwrap().0,
        Bxdf::FresnelSpecular { eta_b, .. } if (*eta_b - 1.5).abs() < 1e-7
    ));

    // Default metal: pbrt-v3's copper (the values veach-mis's exporter wrote, which are
    // pbrt-v3's copper in RGB), roughness 0.01 remapped.
    let (ce, ck) = copper_eta_k();
    assert!(
        (ce.r - 0.200438).abs() < 2e-3 && (ce.g - 0.924033).abs() < 2e-3,
        "{ce:?}"
    );
    assert!(
        (ck.r - 3.912949).abs() < 2e-3 && (ck.b - 2.142188).abs() < 2e-3,
        "{ck:?}"
    );
    assert!(matches!(named(&d, &m, "Copper"), Material::Metal { .. }));

    // mix: amount · m1 + (1 − amount) · m2.
    let f1 = named(&d, &m, "Diffuse")
        .bsdf(&s, TransportMode::Radiance)
        .unwrap()
        .f(wo, wi, TransportMode::Radiance);
    let f2 = named(&d, &m, "Rough")
        .bsdf(&s, TransportMode::Radiance)
        .unwrap()
        .f(wo, wi, TransportMode::Radiance);
    let fm = named(&d, &m, "Mixed")
        .bsdf(&s, TransportMode::Radiance)
        .unwrap()
        .f(wo, wi, TransportMode::Radiance);
    let e = f1 * 0.25 + f2 * 0.75;
    assert!((fm.r - e.r).abs() < 1e-5 * e.r.max(1.0) && (fm.b - e.b).abs() < 1e-5 * e.b.max(1.0));

    // none: no BSDF.
    assert!(named(&d, &m, "Nothing").bsdf(&s, TransportMode::Radiance).is_none());

    // Checkerboard texture on matte: uv (0.3, 0.6) × 2 → ⌊0.6⌋ + ⌊1.2⌋ = 1: tex2 (blue).
    let f = named(&d, &m, "Checked")
        .bsdf(&s, TransportMode::Radiance)
        .unwrap()
        .f(wo, wi, TransportMode::Radiance);
    assert!(f.r == 0.0 && (f.b - FRAC_1_PI).abs() < 1e-6, "{f:?}");

    // Warnings: unknown type (fallback matte 0.5) and unused parameter, with file:line.
    assert!(matches!(named(&d, &m, "Weird"), Material::Matte { .. }));
    let text: Vec<String> = w.iter().map(|w| w.to_string()).collect();
    assert!(
        text.iter()
            .any(|t| t.contains("velvet") && t.contains("/virtual/scene.pbrt:8")),
        "{text:?}"
    );
    assert!(
        text.iter()
            .any(|t| t.contains("Kdd") && t.contains("/virtual/scene.pbrt:9")),
        "{text:?}"
    );
}

#[test]
fn missing_image_is_error_with_location_and_path() {
    let text =
        "WorldBegin\nTexture \"t\" \"spectrum\" \"imagemap\" \"string filename\" [ \"textures/nope.png\" ]\nWorldEnd\n";
    let desc = pbrt::parse_str(text, Path::new("/virtual/s.pbrt")).unwrap();
    let mut w = Vec::new();
    let e = build_all(&desc, &mut ImageCache::new(), &mut w)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("/virtual/s.pbrt:2") && e.contains("textures/nope.png"),
        "{e}"
    );
}

/// veach-ajar's own material block (skipped if the scene is absent): the image textures load
/// once each, the door handle metal has α = 0.25.
#[test]
fn veach_ajar_scene_materials() {
    let path = Path::new("/work/shared/scenes/veach-ajar/scene.pbrt");
    if !path.exists() {
        return;
    }
    let desc = pbrt::parse_file(path).expect("parse veach-ajar");
    let mut w = Vec::new();
    let mut cache = ImageCache::new();
    let m = build_all(&desc, &mut cache, &mut w).expect("build");
    assert_eq!(cache.files_read, 3);
    let s = si();
    let b = m[desc.named_materials["DoorHandle"]]
        .bsdf(&s, TransportMode::Radiance)
        .unwrap();
    assert!(matches!(b.lobes().next().unwrap().0,
        Bxdf::MicrofacetReflection { distrib, .. } if (distrib.alpha_x - 0.25).abs() < 1e-7));
    let b = m[desc.named_materials["Landscape"]]
        .bsdf(&s, TransportMode::Radiance)
        .unwrap();
    let f = b.f(Vec3::Z, Vec3::new(0.0, 0.6, 0.8), TransportMode::Radiance);
    assert!(f.is_finite() && !f.is_black() && f.max_component() <= FRAC_1_PI);
    // Material warnings are about unused 'trilinear'? No: it is read. Nothing else expected.
    assert!(w.iter().all(|w| !w.message.contains("unused")), "{w:?}");
}
