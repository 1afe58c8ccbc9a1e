//! Novelty plots in the spirit of the paper's Figure 1: per level, the smoothed novelty over
//! time, boundaries as vertical lines (as tall as their scale), the threshold when theta > 0, segments shaded in the
//! colours the plugin and viewer use. Written as PNG with plotters.

use crate::analysis::granularity::scale_height;
use crate::analysis::{Analysis, LevelAnalysis};
use crate::palette::{ColorBy, segment_color};
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::path::Path;
use std::sync::Once;

/// The bundled font (DejaVu Sans, see `assets/fonts/DejaVu-LICENSE.txt`): plots need no
/// system fonts.
static FONT: &[u8] = include_bytes!("../assets/fonts/DejaVuSans.ttf");

pub(crate) fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // the bytes are a valid TrueType font, checked by the plot tests
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// Size of a plot: width, and height per level panel, in pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PlotSize {
    /// Width in pixels.
    pub width: u32,
    /// Height of one level's panel in pixels.
    pub panel_height: u32,
}

impl Default for PlotSize {
    fn default() -> Self {
        PlotSize { width: 1400, panel_height: 320 }
    }
}

/// Why a plot could not be drawn.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The file name does not end in `.png`, the one image format plots are written in.
    #[error("{}: plots are written as PNG: give a file name ending in .png", path.display())]
    NotPng {
        /// The file asked for.
        path: std::path::PathBuf,
    },
    /// The analysis was made without its curves.
    #[error("the analysis has no novelty curves (analyse with curves)")]
    NoCurves,
    /// Drawing or writing the image failed.
    #[error("cannot draw {}: {message}", path.display())]
    Draw {
        /// The image file.
        path: std::path::PathBuf,
        /// What went wrong.
        message: String,
    },
}

/// Checks that `path` names a PNG file (before any analysis is spent on a plot that cannot be
/// written).
pub fn check_png_path(path: &Path) -> Result<(), PlotError> {
    let png = path.extension().and_then(|e| e.to_str()).is_some_and(|e| e.eq_ignore_ascii_case("png"));
    if png { Ok(()) } else { Err(PlotError::NotPng { path: path.to_path_buf() }) }
}

/// Draws the analysis (it needs its curves: analyse with `curves: true`) to a PNG file, the
/// segment bands coloured as `color_by` says (by kind, each band is labelled with its kind
/// and a legend under the title gives each kind's colour, segments and duration).
pub fn plot_png(a: &Analysis, title: &str, path: &Path, size: PlotSize, color_by: ColorBy) -> Result<(), PlotError> {
    check_png_path(path)?;
    register_font();
    if a.levels.iter().any(|l| l.curve.is_empty()) {
        return Err(PlotError::NoCurves);
    }
    let legend = match color_by {
        ColorBy::Kind => kind_legend(&a.levels[0]),
        ColorBy::Segment => Vec::new(),
    };
    let per_row = ((size.width.saturating_sub(32)) / LEGEND_ENTRY).max(1) as usize;
    let top_height = 60 + LEGEND_ROW * legend.len().div_ceil(per_row) as u32;
    let height = top_height + size.panel_height * a.levels.len() as u32;
    let root = BitMapBackend::new(path, (size.width, height)).into_drawing_area();
    let e = |e: DrawingAreaErrorKind<_>| PlotError::Draw { path: path.to_path_buf(), message: e.to_string() };
    root.fill(&WHITE).map_err(e)?;
    let (top, body) = root.split_vertically(top_height);
    top.draw(&Text::new(title.to_string(), (16, 18), ("sans-serif", 22).into_font().color(&BLACK))).map_err(e)?;
    // the legend: a swatch per kind in its full colour (the bands are tints of it)
    for (n, (kind, count, seconds)) in legend.iter().enumerate() {
        let x = 16 + (n % per_row) as i32 * LEGEND_ENTRY as i32;
        let y = 52 + (n / per_row) as i32 * LEGEND_ROW as i32;
        let [r, g, b] = segment_color(*kind);
        top.draw(&Rectangle::new([(x, y), (x + 14, y + 14)], RGBColor(r, g, b).filled())).map_err(e)?;
        let plural = if *count == 1 { "" } else { "s" };
        let text = format!("kind {}: {count} segment{plural}, {seconds:.1} s", kind + 1);
        top.draw(&Text::new(text, (x + 20, y), ("sans-serif", 14).into_font().color(&BLACK))).map_err(e)?;
    }
    let panels = body.split_evenly((a.levels.len(), 1));
    for (panel, level) in panels.iter().zip(&a.levels) {
        draw_level(panel, a, level, color_by).map_err(e)?;
    }
    root.present().map_err(e)?;
    Ok(())
}

/// Width of a legend entry and height of a legend row, in pixels.
const LEGEND_ENTRY: u32 = 230;
const LEGEND_ROW: u32 = 22;

/// Each kind of a level with its number of segments and their total duration.
fn kind_legend(l: &LevelAnalysis) -> Vec<(usize, usize, f64)> {
    let mut out: Vec<(usize, usize, f64)> = Vec::new();
    for s in &l.segments {
        let Some(k) = s.kind else { continue };
        match out.iter_mut().find(|e| e.0 == k) {
            Some(e) => {
                e.1 += 1;
                e.2 += s.end_time - s.start_time;
            }
            None => out.push((k, 1, s.end_time - s.start_time)),
        }
    }
    out.sort_by_key(|e| e.0);
    out
}

fn draw_level<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    a: &Analysis,
    l: &LevelAnalysis,
    color_by: ColorBy,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let fps = a.fps;
    let duration = (a.frames.max(2) - 1) as f64 / fps;
    let points: Vec<(f64, f64)> = l
        .curve
        .iter()
        .enumerate()
        .filter_map(|(c, v)| v.filter(|x| x.is_finite()).map(|v| (c as f64 / fps, v)))
        .collect();
    let (mut lo, mut hi) = points.iter().fold((0.0f64, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p.1), hi.max(p.1)));
    if l.params.theta > 0.0 {
        hi = hi.max(l.params.theta);
    }
    if !hi.is_finite() || hi <= lo {
        hi = lo + 1.0;
    }
    let pad = 0.05 * (hi - lo);
    lo -= if lo < 0.0 { pad } else { 0.0 };
    hi += pad;
    let rule = match &a.peaks {
        Some(r) => format!("{} features, prominent peaks (min strength {})", a.features.name(), r.min_strength),
        None => format!("{} features, theta {}", a.features.name(), l.params.theta),
    };
    let auto = match &a.window_choice {
        Some(c) if c.scales.len() > 1 => {
            let s: Vec<String> = c.scales.iter().map(|s| format!("{s:.1}")).collect();
            format!(" (auto; scales {} s)", s.join(" / "))
        }
        Some(_) => " (auto)".to_string(),
        None => String::new(),
    };
    let caption = format!(
        "window {:.2} s{auto} ({} frames), filter {:.2} s ({} frames), {rule}: {} boundaries",
        l.params.n_nov as f64 / fps,
        l.params.n_nov,
        l.params.n_filt as f64 / fps,
        l.params.n_filt,
        l.boundaries.len()
    );
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 17))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..duration, lo..hi)?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc("smoothed novelty")
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 15))
        .light_line_style(TRANSPARENT)
        .bold_line_style(RGBColor(225, 225, 225))
        .draw()?;
    // segments shaded over the grid, under the curve and the boundaries
    for s in &l.segments {
        let [r, g, b] = segment_color(color_by.index(s.index, s.kind));
        let x1 = (s.end_frame as f64 / fps).min(duration);
        chart.draw_series(std::iter::once(Rectangle::new(
            [(s.start_time, lo), (x1, hi)],
            RGBColor(r, g, b).mix(0.28).filled(),
        )))?;
        if let (ColorBy::Kind, Some(k)) = (color_by, s.kind) {
            // the legend is on the bands: which kind each one is
            let at = (s.start_time + 0.004 * duration, hi);
            let label = Text::new(format!("kind {}", k + 1), at, ("sans-serif", 13).into_font());
            chart.draw_series(std::iter::once(label))?;
        }
    }
    // a boundary's height shows its scale (full height at the coarsest), its width its
    // strength (1 px for a ripple, 5 px when it stands alone); the finer scales' boundaries,
    // not this level's, are the pale short lines
    let height = |scale: f64| lo + (hi - lo) * scale_height(a.window_choice.as_ref(), scale);
    let own = l.params.n_nov as f64 / fps;
    for b in l.nested.iter().filter(|b| b.scale < own - 1e-6) {
        chart.draw_series(LineSeries::new(
            [(b.time, lo), (b.time, height(b.scale))],
            RGBColor(170, 170, 170).stroke_width(1),
        ))?;
    }
    for b in &l.boundaries {
        let width = 1 + (4.0 * b.strength.clamp(0.0, 1.0)).round() as u32;
        let top = height(b.scale);
        chart.draw_series(LineSeries::new([(b.time, lo), (b.time, top)], RGBColor(90, 90, 90).stroke_width(width)))?;
        if a.window_choice.as_ref().is_some_and(|c| c.scales.len() > 1) {
            let label = Text::new(
                format!("{:.1} s", b.scale),
                (b.time + 0.003 * duration, top),
                ("sans-serif", 12).into_font(),
            );
            chart.draw_series(std::iter::once(label))?;
        }
    }
    if l.params.theta > 0.0 {
        let t = l.params.theta;
        // dashed: 100 dashes across the panel
        let xs: Vec<f64> = (0..200).map(|k| k as f64 * duration / 200.0).collect();
        for pair in xs.chunks_exact(2) {
            chart.draw_series(LineSeries::new([(pair[0], t), (pair[1], t)], RED.stroke_width(2)))?;
        }
    }
    chart.draw_series(LineSeries::new(points, BLACK.stroke_width(2)))?;
    Ok(())
}
