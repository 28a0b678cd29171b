//! PNG figures of the tutorial (plotters, bitmap backend, embedded DejaVu Sans font).

use anyhow::{anyhow, Context, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::path::Path;

/// DejaVu Sans 2.37 (Bitstream Vera licence, see `DejaVuSans-LICENSE.txt` beside this file),
/// copied from the `dejavu` crate so that no system font library is needed.
static FONT: &[u8] = include_bytes!("DejaVuSans.ttf");

/// Registers the embedded font as plotters' "sans-serif" (once).
pub fn init_fonts() -> Result<()> {
    static ONCE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *ONCE.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT).is_ok()
            && plotters::style::register_font("sans-serif", FontStyle::Bold, FONT).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(anyhow!("could not load the embedded font"))
    }
}

/// Converts a plotters drawing error into anyhow (they are not `Send + Sync`).
fn de<E: std::fmt::Debug>(e: E) -> anyhow::Error {
    anyhow!("plotting failed: {e:?}")
}

/// Colours used throughout.
pub const BLUE_C: RGBColor = RGBColor(31, 119, 180);
/// Orange.
pub const ORANGE_C: RGBColor = RGBColor(255, 127, 14);
/// Green.
pub const GREEN_C: RGBColor = RGBColor(44, 160, 44);
/// Red.
pub const RED_C: RGBColor = RGBColor(214, 39, 40);
/// Purple.
pub const PURPLE_C: RGBColor = RGBColor(148, 103, 189);

/// A histogram to draw: bin edges `[lo, hi]`, per-bin values.
pub struct Hist<'a> {
    /// Range.
    pub lo: f64,
    /// Range.
    pub hi: f64,
    /// Per-bin values (density).
    pub values: &'a [f64],
}

impl Hist<'_> {
    fn width(&self) -> f64 {
        (self.hi - self.lo) / self.values.len() as f64
    }
    /// Outline points of the histogram as a step curve.
    fn steps(&self) -> Vec<(f64, f64)> {
        let w = self.width();
        let mut pts = vec![(self.lo, 0.0)];
        for (i, &v) in self.values.iter().enumerate() {
            let a = self.lo + w * i as f64;
            pts.push((a, v));
            pts.push((a + w, v));
        }
        pts.push((self.hi, 0.0));
        pts
    }
}

/// A curve to draw: (legend label, points, colour, dashed).
pub type Curve = (String, Vec<(f64, f64)>, RGBColor, bool);

/// One panel of histogram plots: filled bars, step outlines and exact curves.
pub struct HistPanel<'a> {
    /// Caption.
    pub title: String,
    /// x label.
    pub x_label: &'a str,
    /// y label.
    pub y_label: &'a str,
    /// Filled histogram (label, data).
    pub bars: Option<(&'a str, Hist<'a>)>,
    /// Step outlines (label, data, colour).
    pub steps: Vec<(&'a str, Hist<'a>, RGBColor)>,
    /// Curves (label, points, colour, dashed).
    pub curves: Vec<Curve>,
    /// y range top.
    pub y_max: f64,
    /// Legend position.
    pub legend: SeriesLabelPosition,
}

/// Draws a [`HistPanel`] into `area`.
pub fn draw_hist_panel(area: &DrawingArea<BitMapBackend<'_>, Shift>, p: &HistPanel<'_>) -> Result<()> {
    let (lo, hi) = p
        .bars
        .as_ref()
        .map(|b| (b.1.lo, b.1.hi))
        .or_else(|| p.steps.first().map(|s| (s.1.lo, s.1.hi)))
        .unwrap_or((0.0, 1.0));
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(lo..hi, 0.0..p.y_max)
        .map_err(de)?;
    chart
        .configure_mesh()
        .x_desc(p.x_label)
        .y_desc(p.y_label)
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .light_line_style(WHITE.mix(0.0))
        .bold_line_style(BLACK.mix(0.08))
        .draw()
        .map_err(de)?;
    if let Some((label, h)) = &p.bars {
        let w = h.width();
        let fill = BLUE_C.mix(0.35).filled();
        chart
            .draw_series(h.values.iter().enumerate().map(|(i, &v)| {
                let a = h.lo + w * i as f64;
                Rectangle::new([(a, 0.0), (a + w, v.min(p.y_max))], fill)
            }))
            .map_err(de)?
            .label(*label)
            .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 20, y + 6)], fill));
        chart
            .draw_series(LineSeries::new(h.steps(), BLUE_C.stroke_width(1)))
            .map_err(de)?;
    }
    for (label, h, color) in &p.steps {
        let c = *color;
        chart
            .draw_series(LineSeries::new(h.steps(), c.stroke_width(2)))
            .map_err(de)?
            .label(*label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
    }
    for (label, pts, color, dashed) in &p.curves {
        let c = *color;
        let style = c.stroke_width(2);
        if *dashed {
            chart
                .draw_series(DashedLineSeries::new(pts.clone(), 8, 5, style))
                .map_err(de)?
                .label(label.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
        } else {
            chart
                .draw_series(LineSeries::new(pts.clone(), style))
                .map_err(de)?
                .label(label.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
        }
    }
    chart
        .configure_series_labels()
        .position(p.legend.clone())
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.5))
        .label_font(("sans-serif", 15))
        .draw()
        .map_err(de)?;
    Ok(())
}

/// A sampled curve of `f` on `[lo, hi]`.
pub fn curve(f: impl Fn(f64) -> f64, lo: f64, hi: f64, n: usize) -> Vec<(f64, f64)> {
    (0..=n)
        .map(|i| {
            let x = lo + (hi - lo) * i as f64 / n as f64;
            (x, f(x))
        })
        .collect()
}

/// Draws histogram panels into one PNG with `rows × cols` panels.
pub fn hist_figure(path: &Path, size: (u32, u32), grid: (usize, usize), panels: &[HistPanel<'_>]) -> Result<()> {
    init_fonts()?;
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(de)?;
    let areas = root.split_evenly(grid);
    for (area, p) in areas.iter().zip(panels) {
        draw_hist_panel(area, p)?;
    }
    root.present()
        .map_err(de)
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// The sleep figure: distribution against days (exact and 2000 simulated sleepers), and one
/// trajectory's running late-night frequency against days (log x).
pub fn sleep_figure(path: &Path, ex: &mcmc::examples::SleepExample) -> Result<()> {
    init_fonts()?;
    let root = BitMapBackend::new(path, (1400, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(de)?;
    let (left, right) = root.split_horizontally(700);
    let days = ex.days.len() as f64;
    let mut chart = ChartBuilder::on(&left)
        .caption("Sleep chain: distribution on day d (start: early)", ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(0.5..days + 0.5, 0.0..1.0)
        .map_err(de)?;
    chart
        .configure_mesh()
        .x_desc("day d")
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_desc("probability")
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .light_line_style(WHITE.mix(0.0))
        .bold_line_style(BLACK.mix(0.08))
        .draw()
        .map_err(de)?;
    for (k, name, color) in [(0usize, "early", BLUE_C), (1, "late", RED_C)] {
        let exact: Vec<(f64, f64)> = ex
            .days
            .iter()
            .enumerate()
            .map(|(d, p)| ((d + 1) as f64, p[k]))
            .collect();
        chart
            .draw_series(LineSeries::new(exact, color.stroke_width(2)))
            .map_err(de)?
            .label(format!("P({name}) exact, [1,0]·P^(d-1)"))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
        chart
            .draw_series(
                ex.ensemble
                    .iter()
                    .enumerate()
                    .map(|(d, p)| Circle::new(((d + 1) as f64, p[k]), 4, color.stroke_width(1))),
            )
            .map_err(de)?
            .label(format!("P({name}) simulated, {} sleepers", ex.ensemble_chains))
            .legend(move |(x, y)| Circle::new((x + 10, y), 4, color.stroke_width(1)));
        let pi = ex.stationary[k];
        chart
            .draw_series(DashedLineSeries::new(
                vec![(0.5, pi), (days + 0.5, pi)],
                6,
                4,
                color.mix(0.6).stroke_width(1),
            ))
            .map_err(de)?
            .label(format!("stationary π({name}) = {pi:.2}"))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.mix(0.6)));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::MiddleRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.5))
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(de)?;

    let n = ex.running_late.len() as f64;
    let mut chart = ChartBuilder::on(&right)
        .caption("One trajectory: fraction of late nights", ("sans-serif", 22))
        .margin(12)
        .margin_right(60)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d((1.0..n).log_scale(), 0.0..1.0)
        .map_err(de)?;
    chart
        .configure_mesh()
        .x_desc("days simulated (log scale)")
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_desc("fraction of days late")
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .light_line_style(WHITE.mix(0.0))
        .bold_line_style(BLACK.mix(0.08))
        .draw()
        .map_err(de)?;
    // Subsample the running frequency geometrically for drawing.
    let mut pts = Vec::new();
    let mut t = 1.0f64;
    while (t as usize) <= ex.running_late.len() {
        pts.push((t, ex.running_late[t as usize - 1]));
        t = (t * 1.01).max(t + 1.0);
    }
    chart
        .draw_series(LineSeries::new(pts, RED_C.stroke_width(2)))
        .map_err(de)?
        .label("running frequency of 'late'")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED_C.stroke_width(2)));
    let pi = ex.stationary[1];
    chart
        .draw_series(DashedLineSeries::new(
            vec![(1.0, pi), (n, pi)],
            6,
            4,
            BLACK.stroke_width(1),
        ))
        .map_err(de)?
        .label(format!("stationary π(late) = {pi:.2}"))
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.5))
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(de)?;
    root.present()
        .map_err(de)
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// The grid figure: total-variation distance to the uniform p* against steps (log y).
pub fn grid_figure(path: &Path, ex: &mcmc::examples::GridExample) -> Result<()> {
    init_fonts()?;
    let root = BitMapBackend::new(path, (900, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(de)?;
    let steps = ex.sizes.iter().map(|s| s.tv.len()).max().unwrap_or(1) - 1;
    let floor = 1e-8;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "Torus walk (stay or move to a neighbour, 1/5 each): convergence to p*",
            ("sans-serif", 22),
        )
        .margin(15)
        .margin_right(30)
        .x_label_area_size(45)
        .y_label_area_size(75)
        .build_cartesian_2d(0.0..steps as f64, (floor..1.0).log_scale())
        .map_err(de)?;
    chart
        .configure_mesh()
        .x_desc("step i")
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_desc("total variation ||p_i - p*||")
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .light_line_style(WHITE.mix(0.0))
        .bold_line_style(BLACK.mix(0.08))
        .draw()
        .map_err(de)?;
    let colors = [BLUE_C, ORANGE_C, GREEN_C, RED_C, PURPLE_C];
    for (k, s) in ex.sizes.iter().enumerate() {
        let c = colors[k % colors.len()];
        let pts: Vec<(f64, f64)> =
            s.tv.iter()
                .enumerate()
                .filter(|(_, &t)| t >= floor)
                .map(|(i, &t)| (i as f64, t))
                .collect();
        chart
            .draw_series(LineSeries::new(pts, c.stroke_width(2)))
            .map_err(de)?
            .label(format!("{0}×{0} grid ({1} states)", s.n, s.n * s.n))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.5))
        .label_font(("sans-serif", 15))
        .draw()
        .map_err(de)?;
    root.present()
        .map_err(de)
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}
