//! The four shared scenes parse, with the expected counts, cameras and meshes.

use std::path::PathBuf;
use std::time::Instant;

use pbrt::ply::read_ply;
use pbrt::{parse_file, SceneDesc};

fn shared_dir() -> Option<PathBuf> {
    let dir = match std::env::var_os("MLT_SHARED_DIR") {
        Some(d) => PathBuf::from(d),
        None => PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared")),
    };
    if dir.join("scenes").is_dir() {
        Some(dir)
    } else {
        println!("skipped: shared scenes not found (set MLT_SHARED_DIR)");
        None
    }
}

fn load(name: &str) -> Option<SceneDesc> {
    let dir = shared_dir()?;
    let path = dir.join("scenes").join(name).join("scene.pbrt");
    let t = Instant::now();
    let s = parse_file(&path).unwrap_or_else(|e| panic!("{e}"));
    println!("{name}: parsed in {:?}", t.elapsed());
    for w in &s.warnings {
        println!("  {w}");
    }
    Some(s)
}

fn summary(s: &SceneDesc) -> (usize, usize, usize, usize) {
    let area = s.shapes.iter().filter(|x| x.area_light.is_some()).count();
    let ply = s.shapes.iter().filter(|x| x.name == "plymesh").count();
    (s.shapes.len(), area, ply, s.materials.len())
}

/// Reads every plymesh of the scene; returns (distinct files, triangles over all shapes).
fn ply_totals(s: &SceneDesc) -> (usize, usize) {
    let mut files = std::collections::BTreeMap::new();
    let mut tris = 0;
    for sh in s.shapes.iter().filter(|x| x.name == "plymesh") {
        let f = sh.params.find_string("filename").unwrap().unwrap();
        let path = s.resolve(f);
        assert!(path.exists(), "{}", path.display());
        let n = *files.entry(path.clone()).or_insert_with(|| {
            let m = read_ply(&path).unwrap_or_else(|e| panic!("{e}"));
            assert!(!m.positions.is_empty());
            assert_eq!(m.indices.len() % 3, 0);
            if let Some(n) = &m.normals {
                assert_eq!(n.len(), m.positions.len());
            }
            if let Some(uv) = &m.uvs {
                assert_eq!(uv.len(), m.positions.len());
            }
            m.triangle_count()
        });
        tris += n;
    }
    (files.len(), tris)
}

fn no_unused_after_reads(s: &SceneDesc) {
    // All warnings should be understood: these scenes use nothing unsupported.
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
}

#[test]
fn cornell_box() {
    let Some(s) = load("cornell-box") else { return };
    no_unused_after_reads(&s);
    assert_eq!(summary(&s), (8, 1, 0, 8));
    let cam = s.camera.as_ref().unwrap();
    assert_eq!(cam.directive.name, "perspective");
    assert_eq!(cam.directive.params.float("fov", 90.0).unwrap(), 19.5);
    // Transform [1 -0 -0 -0 -0 1 -0 -0 -0 -0 -1 -0 -0 -1 6.8 1]: world→camera with z flipped
    // and translation (0, -1, 6.8); the camera sits at (0, 1, 6.8) looking down -z.
    let c2w = cam.camera_to_world;
    assert!((c2w[0][3] - 0.0).abs() < 1e-12);
    assert!((c2w[1][3] - 1.0).abs() < 1e-12);
    assert!((c2w[2][3] - 6.8).abs() < 1e-12);
    assert_eq!(c2w[2][2], -1.0);
    let film = s.film.as_ref().unwrap();
    assert_eq!(film.params.int("xresolution", 0).unwrap(), 1024);
    assert_eq!(film.params.int("yresolution", 0).unwrap(), 1024);
    assert_eq!(film.params.string("filename", "").unwrap(), "cornell-box.png");
    let integ = s.integrator.as_ref().unwrap();
    assert_eq!(
        (integ.name.as_str(), integ.params.int("maxdepth", 5).unwrap()),
        ("path", 65)
    );
    assert_eq!(s.sampler.as_ref().unwrap().params.int("pixelsamples", 0).unwrap(), 64);
    let f = s.filter.as_ref().unwrap();
    assert_eq!(
        (f.name.as_str(), f.params.float("xwidth", 2.0).unwrap()),
        ("triangle", 1.0)
    );
    // Every shape has a material from MakeNamedMaterial, and meshes are consistent.
    let mut tris = 0;
    for sh in &s.shapes {
        assert_eq!(sh.name, "trianglemesh");
        let m = &s.materials[sh.material.unwrap()];
        assert_eq!(m.ty, "matte");
        let p = sh.params.points3("P").unwrap().unwrap();
        let idx = sh.params.ints("indices").unwrap().unwrap();
        let n = sh.params.normals("N").unwrap().unwrap();
        let uv = sh.params.uvs().unwrap().unwrap();
        assert_eq!((n.len(), uv.len()), (p.len(), p.len()));
        assert!(idx.iter().all(|&i| (i as usize) < p.len()));
        tris += idx.len() / 3;
        assert!(sh.params.unused().is_empty());
    }
    assert_eq!(tris, 36); // 5 wall quads, 2 boxes of 12 triangles, 1 light quad
    let light = s.shapes.iter().find(|x| x.area_light.is_some()).unwrap();
    let al = light.area_light.as_ref().unwrap();
    assert_eq!(al.name, "diffuse");
    assert_eq!(al.params.rgb("L").unwrap().unwrap(), [17.0, 12.0, 4.0]);
    assert_eq!(s.materials[light.material.unwrap()].name.as_deref(), Some("Light"));
    assert_eq!(
        s.materials[s.named_materials["LeftWall"]].params.rgb("Kd").unwrap(),
        Some([0.63, 0.065, 0.05])
    );
}

#[test]
fn veach_mis() {
    let Some(s) = load("veach-mis") else { return };
    no_unused_after_reads(&s);
    assert_eq!(summary(&s), (9, 3, 0, 6));
    let spheres: Vec<_> = s.shapes.iter().filter(|x| x.name == "sphere").collect();
    assert_eq!(spheres.len(), 3);
    let radii: Vec<f64> = spheres.iter().map(|x| x.params.float("radius", 1.0).unwrap()).collect();
    assert_eq!(radii, vec![1.0, 0.5, 0.05]);
    // Sphere centres come from Transform (column-major): translation (0, 6.5, -2.8) etc.
    let c: Vec<[f64; 3]> = spheres
        .iter()
        .map(|x| {
            [
                x.object_to_world[0][3],
                x.object_to_world[1][3],
                x.object_to_world[2][3],
            ]
        })
        .collect();
    assert_eq!(c, vec![[0.0, 6.5, -2.8], [0.0, 6.5, 0.0], [0.0, 6.5, 2.7]]);
    for sp in &spheres {
        assert!(sp.area_light.is_some());
        assert_eq!(s.materials[sp.material.unwrap()].name.as_deref(), Some("Null"));
    }
    let film = s.film.as_ref().unwrap();
    assert_eq!(film.params.int("xresolution", 0).unwrap(), 1280);
    assert_eq!(film.params.int("yresolution", 0).unwrap(), 720);
    assert_eq!(s.integrator.as_ref().unwrap().params.int("maxdepth", 5).unwrap(), 3);
    assert!((s.camera.as_ref().unwrap().directive.params.float("fov", 0.0).unwrap() - 20.114292).abs() < 1e-12);
    let smooth = &s.materials[s.named_materials["Smooth"]];
    assert_eq!(smooth.ty, "metal");
    assert!(!smooth.params.bool("remaproughness", true).unwrap());
    assert_eq!(smooth.params.float("uroughness", 0.0).unwrap(), 0.01);
}

#[test]
fn veach_ajar() {
    let Some(s) = load("veach-ajar") else { return };
    no_unused_after_reads(&s);
    assert_eq!(summary(&s), (22, 1, 21, 13));
    assert_eq!(s.textures.len(), 3);
    let t2 = &s.textures[1];
    assert_eq!(
        (t2.name.as_str(), t2.kind.as_str(), t2.class.as_str()),
        ("Texture02", "spectrum", "imagemap")
    );
    let f = t2.params.find_string("filename").unwrap().unwrap();
    assert_eq!(f, "textures/Good Textures_005844.tga");
    assert!(s.resolve(f).exists());
    assert!(t2.params.bool("trilinear", false).unwrap());
    let table = &s.materials[s.named_materials["Table"]];
    let tex = table.params.texture("Kd").unwrap();
    assert_eq!(table.texture_scope.spectrum(tex), Some(1));
    let (files, tris) = ply_totals(&s);
    println!("veach-ajar: {files} PLY files, {tris} triangles over the plymesh shapes");
    assert_eq!(files, 17);
    assert_eq!(tris, EXPECTED_AJAR_TRIANGLES);
    let film = s.film.as_ref().unwrap();
    assert_eq!(film.params.int("xresolution", 0).unwrap(), 1280);
    assert_eq!(s.integrator.as_ref().unwrap().params.int("maxdepth", 5).unwrap(), 13);
    // The floor is scaled by 1.8 in x and moved by 2.3.
    let floor = s
        .shapes
        .iter()
        .find(|x| x.params.find_string("filename").ok().flatten() == Some("models/Mesh011.ply"))
        .unwrap();
    assert_eq!(floor.object_to_world[0], [1.8, 0.0, 0.0, 2.3]);
    // TransformEnd restores the identity for the next shape.
    let handle = s
        .shapes
        .iter()
        .find(|x| x.params.find_string("filename").ok().flatten() == Some("models/Mesh015.ply"))
        .unwrap();
    assert_eq!(handle.object_to_world, pbrt::math::IDENTITY);
}

/// Sum of the face counts of the 21 plymesh shapes (Mesh000 and Mesh009 are used 3 times).
const EXPECTED_AJAR_TRIANGLES: usize = 382_688;

#[test]
fn veach_bidir() {
    let Some(s) = load("veach-bidir") else { return };
    no_unused_after_reads(&s);
    assert_eq!(summary(&s), (14, 2, 12, 4));
    assert_eq!(s.integrator.as_ref().unwrap().name, "bdpt");
    assert_eq!(s.integrator.as_ref().unwrap().params.int("maxdepth", 5).unwrap(), 7);
    assert_eq!(s.sampler.as_ref().unwrap().name, "random");
    // The two light quads inherit the current material "Diffuse".
    for l in s.shapes.iter().filter(|x| x.area_light.is_some()) {
        assert_eq!(s.materials[l.material.unwrap()].name.as_deref(), Some("Diffuse"));
    }
    let (files, tris) = ply_totals(&s);
    println!("veach-bidir: {files} PLY files, {tris} triangles");
    assert_eq!(files, 12);
    assert_eq!(tris, EXPECTED_BIDIR_TRIANGLES);
}

/// Sum of the face counts in the headers of the 12 PLYs (all triangles).
const EXPECTED_BIDIR_TRIANGLES: usize = 11_540;
