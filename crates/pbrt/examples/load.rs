//! Loads a pbrt-v3 scene and all its PLY meshes, printing counts and timings.
//!
//! `cargo run --release -p pbrt --example load -- path/to/scene.pbrt`

use std::time::Instant;

fn main() {
    let Some(path) = std::env::args_os().nth(1) else {
        eprintln!("usage: load <scene.pbrt>");
        std::process::exit(2);
    };
    let t = Instant::now();
    let scene = match pbrt::parse_file(path.as_ref()) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
    };
    let parse = t.elapsed();
    for w in &scene.warnings {
        eprintln!("{w}");
    }
    let t = Instant::now();
    let mut tris = 0;
    let mut files = 0;
    for (shape, _) in scene.world_shapes() {
        if shape.name == "plymesh" {
            let f = shape.params.find_string("filename").ok().flatten().unwrap_or("");
            match pbrt::ply::read_ply(&scene.resolve_at(f, &shape.loc)) {
                Ok(m) => {
                    tris += m.triangle_count();
                    files += 1;
                }
                Err(e) => {
                    eprintln!("error: {e}");
                    std::process::exit(1);
                }
            }
        }
    }
    println!(
        "{} shapes ({} plymesh reads, {tris} triangles), {} materials, {} textures, {} lights; parse {parse:?}, PLY {:?}",
        scene.shapes.len(),
        files,
        scene.materials.len(),
        scene.textures.len(),
        scene.lights.len(),
        t.elapsed()
    );
}
