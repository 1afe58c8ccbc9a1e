//! A library's coverage as locomotion (issue 40, `mocap-seg library coverage`): what its
//! segments are (gait, which way, how they turn, how fast), counted in the cells a game's
//! locomotion needs, the empty ones listed, and drawn as speed against travel angle and
//! against turn rate, one dot per segment coloured by gait.

use crate::library::Library;
use crate::method::locomotion::{Gait, Locomotion, turning, way};
use plotters::prelude::*;
use serde::Serialize;
use std::path::Path;

/// Which way a segment goes relative to its facing, in quarters.
pub const WAYS: [&str; 4] = ["forward", "left", "backward", "right"];
/// How its facing turns.
pub const TURNS: [&str; 3] = ["turn-left", "straight", "turn-right"];

/// One segment as the coverage counts it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Dot {
    /// The take's file.
    pub file: String,
    /// Its number in its take.
    pub segment: usize,
    /// Seconds.
    pub duration: f64,
    /// What it is as locomotion.
    pub locomotion: Locomotion,
}

/// One cell of the coverage: a gait that travels, a way and a turn.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Cell {
    /// `walk` or `run`.
    pub gait: &'static str,
    /// One of [`WAYS`].
    pub way: &'static str,
    /// One of [`TURNS`].
    pub turn: &'static str,
    /// Segments in it.
    pub segments: usize,
    /// Their total time, seconds.
    pub seconds: f64,
}

/// A library's coverage.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Coverage {
    /// Segments with locomotion (those of libraries made before it have none).
    pub dots: Vec<Dot>,
    /// Segments per gait (`still`, `walk`, `run`, `other`).
    pub gaits: Vec<(&'static str, usize)>,
    /// Every cell of walks and runs, filled or not.
    pub cells: Vec<Cell>,
    /// The cells with no segment, as `gait way turn`.
    pub missing: Vec<String>,
}

/// The turn of a segment: at least 45 degrees over it (as the automatic tags count it).
fn turn(l: &Locomotion, duration: f64) -> &'static str {
    turning(l.turn_deg_s.unwrap_or(0.0) * duration).unwrap_or("straight")
}

/// The coverage of `lib`'s segments.
pub fn coverage(lib: &Library) -> Coverage {
    let dots: Vec<Dot> = lib
        .takes
        .iter()
        .flat_map(|t| {
            t.segments.iter().filter_map(|e| {
                Some(Dot {
                    file: t.file.clone(),
                    segment: e.segment,
                    duration: e.end_time - e.start_time,
                    locomotion: e.locomotion?,
                })
            })
        })
        .collect();
    let gaits = [Gait::Still, Gait::Walk, Gait::Run, Gait::Other]
        .map(|g| (g.name(), dots.iter().filter(|d| d.locomotion.gait == g).count()))
        .to_vec();
    let mut cells = Vec::new();
    for gait in [Gait::Walk, Gait::Run] {
        for w in WAYS {
            for tn in TURNS {
                let inside: Vec<&Dot> = dots
                    .iter()
                    .filter(|d| {
                        d.locomotion.gait == gait
                            && d.locomotion.travel_angle_deg.is_some_and(|a| way(a) == w)
                            && turn(&d.locomotion, d.duration) == tn
                    })
                    .collect();
                cells.push(Cell {
                    gait: gait.name(),
                    way: w,
                    turn: tn,
                    segments: inside.len(),
                    seconds: inside.iter().map(|d| d.duration).sum::<f64>() + 0.0,
                });
            }
        }
    }
    let missing =
        cells.iter().filter(|c| c.segments == 0).map(|c| format!("{} {} {}", c.gait, c.way, c.turn)).collect();
    Coverage { dots, gaits, cells, missing }
}

/// The colour of a gait's dots.
pub fn gait_color(g: Gait) -> RGBColor {
    match g {
        Gait::Still => RGBColor(130, 130, 130),
        Gait::Walk => RGBColor(31, 119, 180),
        Gait::Run => RGBColor(214, 39, 40),
        Gait::Other => RGBColor(44, 160, 44),
    }
}

/// Draws the coverage as a PNG: speed (body heights a second) against travel angle, and
/// against turn rate, one dot per segment coloured by gait (still segments, which have no
/// travel angle, at the left edge of the first panel).
pub fn coverage_png(c: &Coverage, title: &str, path: &Path) -> Result<(), crate::plot::PlotError> {
    crate::plot::check_png_path(path)?;
    crate::plot::register_font();
    let e =
        |e: DrawingAreaErrorKind<_>| crate::plot::PlotError::Draw { path: path.to_path_buf(), message: e.to_string() };
    let root = BitMapBackend::new(path, (1400, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let (top, body) = root.split_vertically(50);
    top.draw(&Text::new(title.to_string(), (16, 14), ("sans-serif", 22).into_font().color(&BLACK))).map_err(e)?;
    let mut x = 760;
    for g in [Gait::Still, Gait::Walk, Gait::Run, Gait::Other] {
        top.draw(&Circle::new((x, 24), 6, gait_color(g).filled())).map_err(e)?;
        let n = c.dots.iter().filter(|d| d.locomotion.gait == g).count();
        top.draw(&Text::new(format!("{} ({n})", g.name()), (x + 12, 15), ("sans-serif", 16).into_font().color(&BLACK)))
            .map_err(e)?;
        x += 150;
    }
    let top_speed = c.dots.iter().map(|d| d.locomotion.speed_bh).fold(0.5, f64::max) * 1.1;
    let max_turn = c.dots.iter().filter_map(|d| d.locomotion.turn_deg_s).map(f64::abs).fold(45.0, f64::max) * 1.1;
    let panels = body.split_evenly((1, 2));
    let axes =
        [("travel angle (degrees, + left)", -180.0, 180.0), ("turn rate (degrees/s, + left)", -max_turn, max_turn)];
    for (k, (panel, (label, lo, hi))) in panels.iter().zip(axes).enumerate() {
        let mut chart = ChartBuilder::on(panel)
            .margin(16)
            .x_label_area_size(40)
            .y_label_area_size(56)
            .build_cartesian_2d(lo..hi, 0.0..top_speed)
            .map_err(e)?;
        chart.configure_mesh().x_desc(label).y_desc("speed (body heights/s)").draw().map_err(e)?;
        let points = c.dots.iter().map(|d| {
            let l = &d.locomotion;
            let xv = if k == 0 { l.travel_angle_deg.unwrap_or(lo) } else { l.turn_deg_s.unwrap_or(0.0) };
            Circle::new((xv, l.speed_bh), 5, gait_color(l.gait).filled())
        });
        chart.draw_series(points).map_err(e)?;
    }
    root.present().map_err(e)?;
    Ok(())
}
