//! Filters and film settings from parsed `PixelFilter` and `Film` directives.

use std::path::Path;

use glam::Vec2;
use render::film::{FilmSettings, Filter, PixelBounds};

fn scene(text: &str) -> pbrt::SceneDesc {
    pbrt::parse_str(text, Path::new("test.pbrt")).expect("scene parses")
}

fn filter_of(text: &str) -> (Filter, Option<pbrt::Warning>) {
    let s = scene(&format!("{text}\nWorldBegin\nWorldEnd\n"));
    Filter::from_directive(s.filter.as_ref()).unwrap()
}

#[test]
fn filters_from_directives_with_pbrt_v3_defaults() {
    assert_eq!(filter_of(""), (Filter::default(), None));
    assert_eq!(filter_of("PixelFilter \"box\"").0, Filter::box_filter(Vec2::splat(0.5)));
    assert_eq!(
        filter_of("PixelFilter \"triangle\"").0,
        Filter::triangle(Vec2::splat(2.0))
    );
    assert_eq!(
        filter_of("PixelFilter \"gaussian\"").0,
        Filter::gaussian(Vec2::splat(2.0), 2.0)
    );
    assert_eq!(
        filter_of("PixelFilter \"mitchell\"").0,
        Filter::mitchell(Vec2::splat(2.0), 1.0 / 3.0, 1.0 / 3.0)
    );
    assert_eq!(
        filter_of("PixelFilter \"sinc\"").0,
        Filter::lanczos_sinc(Vec2::splat(4.0), 3.0)
    );
    assert_eq!(
        filter_of("PixelFilter \"gaussian\" \"float alpha\" 3 \"float xwidth\" 1.5").0,
        Filter::gaussian(Vec2::new(1.5, 2.0), 3.0)
    );
    assert_eq!(
        filter_of("PixelFilter \"mitchell\" \"float B\" 0 \"float C\" 0.5 \"float ywidth\" 1").0,
        Filter::mitchell(Vec2::new(2.0, 1.0), 0.0, 0.5)
    );
    assert_eq!(
        filter_of("PixelFilter \"sinc\" \"float tau\" 2").0,
        Filter::lanczos_sinc(Vec2::splat(4.0), 2.0)
    );
}

#[test]
fn unknown_filter_warns_and_uses_the_box() {
    let (f, w) = filter_of("PixelFilter \"lanczos\"");
    assert_eq!(f, Filter::default());
    let w = w.expect("a warning");
    assert!(w.message.contains("lanczos"), "{}", w.message);
    assert_eq!(w.loc.line, 1);
}

#[test]
fn bad_filter_parameters_are_errors() {
    let s = scene("PixelFilter \"box\" \"float xwidth\" -1\nWorldBegin\nWorldEnd\n");
    assert!(Filter::from_directive(s.filter.as_ref()).is_err());
    let s = scene("PixelFilter \"box\" \"string xwidth\" \"wide\"\nWorldBegin\nWorldEnd\n");
    assert!(Filter::from_directive(s.filter.as_ref()).is_err());
}

#[test]
fn film_settings_from_directives() {
    let (s, w) = FilmSettings::from_directive(None).unwrap();
    assert_eq!(s, FilmSettings::default());
    assert!(w.is_empty());
    let sc = scene(
        "Film \"image\" \"integer xresolution\" 100 \"integer yresolution\" 50 \
         \"float cropwindow\" [0.75 0.25 0.1 0.5] \"float scale\" 2 \"string filename\" \"a.pfm\"\n\
         WorldBegin\nWorldEnd\n",
    );
    let (s, w) = FilmSettings::from_directive(sc.film.as_ref()).unwrap();
    assert!(w.is_empty());
    assert_eq!(s.full_resolution, (100, 50));
    assert_eq!(s.crop_window, [0.25, 0.75, 0.1, 0.5]);
    assert_eq!(s.scale, 2.0);
    assert_eq!(s.filename, "a.pfm");
    let film = s.film(Filter::default());
    assert_eq!(film.pixel_bounds(), PixelBounds::new(25, 5, 75, 25));
    assert_eq!(film.scale(), 2.0);

    let sc = scene("Film \"image\" \"float cropwindow\" [0 1 0]\nWorldBegin\nWorldEnd\n");
    let (s, w) = FilmSettings::from_directive(sc.film.as_ref()).unwrap();
    assert_eq!(s.crop_window, [0.0, 1.0, 0.0, 1.0]);
    assert_eq!(w.len(), 1);
    let sc = scene("Film \"image\" \"integer xresolution\" 0\nWorldBegin\nWorldEnd\n");
    assert!(FilmSettings::from_directive(sc.film.as_ref()).is_err());
}
