//! `docs/pbrt-v3-support.md` against the loader, so that the two cannot drift apart: each table
//! of the page names exactly the list of names the loader knows (`render::scene::names`,
//! `pbrt::DIRECTIVES`, `render::run::INTEGRATORS`), and a small scene using each name
//! loads (integrators: renders) as the table's status says.

use render::run::{render, RenderRequest, INTEGRATORS};
use render::scene::names::*;
use render::scene::{load_scene_str, LoadOptions, Scene};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Status {
    Supported,
    Approximated,
    Ignored,
    Error,
}

/// One table of the page: the list it names (the text of its `<!-- names: ... -->` marker) and
/// its rows (name, status).
struct Table {
    list: String,
    rows: Vec<(String, Status)>,
}

fn page() -> String {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/pbrt-v3-support.md");
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn tables(page: &str) -> Vec<Table> {
    let mut out = Vec::new();
    let mut lines = page.lines().peekable();
    while let Some(line) = lines.next() {
        let Some(list) = line.strip_prefix("<!-- names: ").and_then(|l| l.strip_suffix(" -->")) else {
            continue;
        };
        // The header row and the separator row.
        let header = lines.next().unwrap_or_default();
        let separator = lines.next().unwrap_or_default();
        assert!(
            header.starts_with('|') && separator.starts_with("|---"),
            "the table after the marker of {list} has no header"
        );
        let mut rows = Vec::new();
        while let Some(row) = lines.next_if(|l| l.starts_with('|')) {
            let cells: Vec<&str> = row.split('|').map(str::trim).collect();
            let name = cells[1].trim_matches('`');
            let name = if name == "\"\"" { "" } else { name };
            let status = match cells[2].split_whitespace().next().unwrap_or("") {
                "supported" => Status::Supported,
                "approximated" => Status::Approximated,
                "ignored" => Status::Ignored,
                "error" => Status::Error,
                other => panic!("{list}: row {name}: unknown status \"{other}\""),
            };
            rows.push((name.to_string(), status));
        }
        out.push(Table {
            list: list.to_string(),
            rows,
        });
    }
    out
}

/// The names each marker stands for.
fn list(marker: &str) -> Vec<&'static str> {
    match marker {
        "pbrt::DIRECTIVES" => pbrt::DIRECTIVES.to_vec(),
        "render::scene::names::PBRT_SHAPES" => PBRT_SHAPES.to_vec(),
        "render::scene::names::PBRT_MATERIALS" => PBRT_MATERIALS.to_vec(),
        "render::scene::names::PBRT_TEXTURES" => PBRT_TEXTURES.to_vec(),
        "render::scene::names::PBRT_LIGHTS" => PBRT_LIGHTS.to_vec(),
        "render::scene::names::PBRT_AREA_LIGHTS" => PBRT_AREA_LIGHTS.to_vec(),
        "render::scene::names::PBRT_MEDIA" => PBRT_MEDIA.to_vec(),
        "render::scene::names::PBRT_CAMERAS" => PBRT_CAMERAS.to_vec(),
        "render::scene::names::PBRT_SAMPLERS" => PBRT_SAMPLERS.to_vec(),
        "render::scene::names::PBRT_FILTERS" => PBRT_FILTERS.to_vec(),
        "render::scene::names::PBRT_FILMS" => PBRT_FILMS.to_vec(),
        "render::scene::names::PBRT_INTEGRATORS + render::run::INTEGRATORS" => {
            let mut v = PBRT_INTEGRATORS.to_vec();
            v.extend(INTEGRATORS.iter().filter(|n| !PBRT_INTEGRATORS.contains(n)));
            v
        }
        "render::scene::names::PBRT_ACCELERATORS" => PBRT_ACCELERATORS.to_vec(),
        other => panic!("the page names an unknown list \"{other}\""),
    }
}

const ALL_LISTS: &[&str] = &[
    "pbrt::DIRECTIVES",
    "render::scene::names::PBRT_SHAPES",
    "render::scene::names::PBRT_MATERIALS",
    "render::scene::names::PBRT_TEXTURES",
    "render::scene::names::PBRT_LIGHTS",
    "render::scene::names::PBRT_AREA_LIGHTS",
    "render::scene::names::PBRT_MEDIA",
    "render::scene::names::PBRT_CAMERAS",
    "render::scene::names::PBRT_SAMPLERS",
    "render::scene::names::PBRT_FILTERS",
    "render::scene::names::PBRT_FILMS",
    "render::scene::names::PBRT_INTEGRATORS + render::run::INTEGRATORS",
    "render::scene::names::PBRT_ACCELERATORS",
];

#[test]
fn every_table_names_exactly_the_loaders_list() {
    let tables = tables(&page());
    let markers: Vec<&str> = tables.iter().map(|t| t.list.as_str()).collect();
    assert_eq!(markers, ALL_LISTS, "the page's tables and the lists they name");
    for t in &tables {
        let in_page: Vec<&str> = t.rows.iter().map(|r| r.0.as_str()).collect();
        let unique: BTreeSet<&str> = in_page.iter().copied().collect();
        assert_eq!(unique.len(), in_page.len(), "{}: a name appears twice", t.list);
        let known: BTreeSet<&str> = list(&t.list).into_iter().collect();
        let missing: Vec<_> = known.difference(&unique).collect();
        let extra: Vec<_> = unique.difference(&known).collect();
        assert!(
            missing.is_empty() && extra.is_empty(),
            "{}: the page lacks {missing:?} and has {extra:?}, which the loader does not know",
            t.list
        );
    }
}

/// What a scene that uses a name did: `Err(message)`, or `Ok(warnings about its line)`.
type Outcome = Result<Vec<String>, String>;

/// The line of the scene that carries the directive under test, for each kind of table.
struct Probe {
    dir: PathBuf,
}

const VIRTUAL: &str = "support.pbrt";

impl Probe {
    fn new() -> Probe {
        let dir = std::env::temp_dir().join(format!("mlt-pbrt-support-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(
            dir.join("tri.ply"),
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
             property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n\
             0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
        )
        .unwrap();
        let tex = render::film::image::Image {
            width: 2,
            height: 2,
            pixels: vec![render::Rgb::new(0.5, 0.5, 0.5); 4],
        };
        render::film::io::write_image(dir.join("tex.pfm"), &tex).unwrap();
        Probe { dir }
    }

    /// The scene with line `n` (1-based) of the template replaced by `line`; lines 9 and 10 may
    /// be given too (definitions the directive under test needs).
    fn scene(&self, replace: &[(usize, String)]) -> (String, Result<Scene, String>) {
        let mut lines: Vec<String> = [
            "LookAt 0 0 -5 0 0 0 0 1 0",
            "Camera \"perspective\"",
            "Film \"image\" \"integer xresolution\" 4 \"integer yresolution\" 4",
            "",
            "",
            "",
            "WorldBegin",
            "LightSource \"point\" \"point from\" [0 0 -4]",
            "",
            "",
            "",
            "Shape \"sphere\"",
            "WorldEnd",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        for (n, l) in replace {
            lines[n - 1] = l.clone();
        }
        let text = lines.join("\n") + "\n";
        let scene = load_scene_str(
            &text,
            &self.dir.join(VIRTUAL),
            &LoadOptions {
                resolution: Some((4, 4)),
                ..Default::default()
            },
        )
        .map_err(|e| e.to_string());
        (text, scene)
    }

    /// Loads the scene and keeps the warnings about line `line`.
    fn load(&self, line: usize, replace: &[(usize, String)]) -> Outcome {
        let (_, scene) = self.scene(replace);
        let at = format!("{VIRTUAL}:{line}:");
        scene.map(|s| s.warnings.into_iter().filter(|w| w.contains(&at)).collect())
    }

    fn outcome(&self, list: &str, name: &str) -> Outcome {
        let q = |s: &str| format!("\"{s}\"");
        match list {
            "render::scene::names::PBRT_SHAPES" => {
                let params = match name {
                    "trianglemesh" => " \"point P\" [0 0 0 1 0 0 0 1 0]",
                    "plymesh" => " \"string filename\" \"tri.ply\"",
                    _ => "",
                };
                self.load(12, &[(12, format!("Shape {}{params}", q(name)))])
            }
            "render::scene::names::PBRT_MATERIALS" => {
                let (defs, params) = match name {
                    "mix" => (
                        "MakeNamedMaterial \"a\" \"string type\" \"matte\" \
                         MakeNamedMaterial \"b\" \"string type\" \"mirror\"",
                        " \"string namedmaterial1\" \"a\" \"string namedmaterial2\" \"b\"",
                    ),
                    _ => ("", ""),
                };
                self.load(
                    10,
                    &[(9, defs.to_string()), (10, format!("Material {}{params}", q(name)))],
                )
            }
            "render::scene::names::PBRT_TEXTURES" => {
                let params = match name {
                    "imagemap" => " \"string filename\" \"tex.pfm\"",
                    _ => "",
                };
                self.load(
                    9,
                    &[
                        (9, format!("Texture \"t\" \"spectrum\" {}{params}", q(name))),
                        (10, "Material \"matte\" \"texture Kd\" \"t\"".to_string()),
                    ],
                )
            }
            "render::scene::names::PBRT_LIGHTS" => self.load(8, &[(8, format!("LightSource {}", q(name)))]),
            "render::scene::names::PBRT_AREA_LIGHTS" => {
                self.load(11, &[(11, format!("AreaLightSource {} \"rgb L\" [1 1 1]", q(name)))])
            }
            "render::scene::names::PBRT_MEDIA" => {
                let grid = if name == "heterogeneous" {
                    " \"integer nx\" 2 \"float density\" [0.5 1]"
                } else {
                    ""
                };
                self.load(
                    9,
                    &[(9, format!("MakeNamedMedium \"m\" \"string type\" {}{grid}", q(name)))],
                )
            }
            "render::scene::names::PBRT_CAMERAS" => self.load(2, &[(2, format!("Camera {}", q(name)))]),
            "render::scene::names::PBRT_SAMPLERS" => self.load(4, &[(4, format!("Sampler {}", q(name)))]),
            "render::scene::names::PBRT_FILTERS" => self.load(5, &[(5, format!("PixelFilter {}", q(name)))]),
            "render::scene::names::PBRT_FILMS" => self.load(
                3,
                &[(
                    3,
                    format!("Film {} \"integer xresolution\" 4 \"integer yresolution\" 4", q(name)),
                )],
            ),
            "render::scene::names::PBRT_ACCELERATORS" => self.load(6, &[(6, format!("Accelerator {}", q(name)))]),
            "render::scene::names::PBRT_INTEGRATORS + render::run::INTEGRATORS" => {
                let line = (6, format!("Integrator {} \"integer maxdepth\" 3", q(name)));
                let (_, scene) = self.scene(std::slice::from_ref(&line));
                let scene = scene?;
                let at = format!("{VIRTUAL}:6:");
                let warnings = scene.warnings.iter().filter(|w| w.contains(&at)).cloned().collect();
                // A tiny render: the scene's integrator name is resolved here.
                let req = RenderRequest {
                    spp: Some(1),
                    mpp: Some(1),
                    bootstrap: Some(64),
                    chains: Some(2),
                    direct_spp: Some(1),
                    ..Default::default()
                };
                render(&scene, &req, &AtomicBool::new(false), &|_, _| {})
                    .map(|_| warnings)
                    .map_err(|e| e.to_string())
            }
            other => panic!("no probe for {other}"),
        }
    }
}

#[test]
fn each_names_status_is_what_the_loader_does() {
    let probe = Probe::new();
    let mut wrong = Vec::new();
    for t in tables(&page()) {
        if t.list == "pbrt::DIRECTIVES" {
            continue;
        }
        for (name, status) in &t.rows {
            let outcome = probe.outcome(&t.list, name);
            let ok = match (status, &outcome) {
                (Status::Supported, Ok(w)) => w.is_empty(),
                (Status::Approximated, Ok(_)) => true,
                (Status::Ignored, Ok(w)) => !w.is_empty(),
                (Status::Error, Err(_)) => true,
                _ => false,
            };
            if !ok {
                wrong.push(format!(
                    "{}: \"{name}\" is {status:?} on the page, but: {outcome:?}",
                    t.list
                ));
            }
        }
    }
    let _ = std::fs::remove_dir_all(&probe.dir);
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

/// Every name of `pbrt::DIRECTIVES` is one the parser knows (an unknown word is an "unknown
/// directive" error; a known one parses, or fails on its missing arguments), and a name outside
/// it is not.
#[test]
fn the_parser_knows_every_directive_of_the_list() {
    let unknown = |d: &str| -> bool {
        [format!("{d}\n"), format!("WorldBegin\n{d}\nWorldEnd\n")]
            .iter()
            .any(|text| match pbrt::parse_str(text, Path::new("d.pbrt")) {
                Err(e) => e.to_string().contains("unknown directive"),
                Ok(_) => false,
            })
    };
    for d in pbrt::DIRECTIVES {
        assert!(
            !unknown(d),
            "{d} is in pbrt::DIRECTIVES but the parser does not know it"
        );
    }
    assert!(unknown("MakeNamedCamera"));
}
