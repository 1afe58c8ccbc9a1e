//! The timeline panel: one lane per level (coarse above fine) with the smoothed novelty,
//! the threshold, boundaries (as tall as their scale, the finer scales' pale), segment bands
//! in the avatar's colours and the playhead. A
//! click or drag seeks; hovering names the segment. Plain egui: testable without a window.

use crate::analysis::Analysis;
use crate::palette::{ColorBy, segment_color};
use bevy_egui::egui;
use egui_plot::{HLine, Line, Plot, PlotPoints, Polygon, VLine};

/// One level's lane.
#[derive(Clone, Debug, PartialEq)]
pub struct Lane {
    /// Label (window and filter).
    pub label: String,
    /// Smoothed novelty as `(seconds, value)`.
    pub curve: Vec<[f64; 2]>,
    /// Boundary times in seconds.
    pub boundaries: Vec<f64>,
    /// Each boundary's strength in 0..1 (drawn as the line's width).
    pub strengths: Vec<f64>,
    /// Each boundary's height, 0..1 of the lane: the rank of its scale among the scales.
    pub heights: Vec<f64>,
    /// The finer scales' boundaries that are not this level's: `(seconds, height)`.
    pub finer: Vec<(f64, f64)>,
    /// Segments as `(index, start s, end s)`.
    pub segments: Vec<(usize, f64, f64)>,
    /// Each segment's palette index (its number, or its kind).
    pub colors: Vec<usize>,
    /// Threshold (drawn when positive).
    pub theta: f64,
}

/// What the timeline shows.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TimelineModel {
    /// Clip duration in seconds.
    pub duration: f64,
    /// Playhead in seconds.
    pub time: f64,
    /// Lanes, coarse (longest window) first.
    pub lanes: Vec<Lane>,
}

impl TimelineModel {
    /// The lanes of an analysis (it needs its curves), sorted coarse first, the bands
    /// coloured as `color_by` says.
    pub fn from_analysis(a: &Analysis, time: f64, color_by: ColorBy) -> Self {
        let fps = a.fps;
        // the coarsest scale reaches the top of the lane
        let height = |scale: f64| crate::analysis::granularity::scale_height(a.window_choice.as_ref(), scale);
        let mut levels: Vec<_> = a.levels.iter().collect();
        levels.sort_by_key(|l| std::cmp::Reverse(l.params.n_nov));
        TimelineModel {
            duration: a.frames.saturating_sub(1) as f64 / fps,
            time,
            lanes: levels
                .into_iter()
                .map(|l| Lane {
                    label: match &a.peaks {
                        Some(r) => format!(
                            "window {:.2} s, filter {:.2} s, {} features, prominent peaks (min strength {})",
                            l.params.n_nov as f64 / fps,
                            l.params.n_filt as f64 / fps,
                            a.features.name(),
                            r.min_strength
                        ),
                        None => format!(
                            "window {:.2} s, filter {:.2} s, theta {}",
                            l.params.n_nov as f64 / fps,
                            l.params.n_filt as f64 / fps,
                            l.params.theta
                        ),
                    },
                    curve: l.curve.iter().enumerate().filter_map(|(c, v)| v.map(|v| [c as f64 / fps, v])).collect(),
                    boundaries: l.boundaries.iter().map(|b| b.time).collect(),
                    strengths: l.boundaries.iter().map(|b| b.strength).collect(),
                    heights: l.boundaries.iter().map(|b| height(b.scale)).collect(),
                    finer: l
                        .nested
                        .iter()
                        .filter(|b| b.scale < l.params.n_nov as f64 / fps - 1e-6)
                        .map(|b| (b.time, height(b.scale)))
                        .collect(),
                    segments: l.segments.iter().map(|s| (s.index, s.start_time, s.end_time)).collect(),
                    colors: l.segments.iter().map(|s| color_by.index(s.index, s.kind)).collect(),
                    theta: l.params.theta,
                })
                .collect(),
        }
    }
}

/// The start of the next segment of `kind` after `time` (seconds), wrapping round to the
/// first one: stepping through every occurrence of an action.
pub fn next_of_kind(segments: &[crate::analysis::Segment], kind: usize, time: f64) -> Option<f64> {
    let of_kind = || segments.iter().filter(move |s| s.kind == Some(kind));
    of_kind().find(|s| s.start_time > time + 1e-6).or_else(|| of_kind().next()).map(|s| s.start_time)
}

/// What the user did with the timeline, and where its lanes are.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TimelineOutput {
    /// The screen rectangle of each lane's plot.
    pub lane_rects: Vec<egui::Rect>,
    /// A time clicked or dragged to.
    pub seek: Option<f64>,
    /// Hovered `(lane, segment index, start s, end s)`.
    pub hovered: Option<(usize, usize, f64, f64)>,
}

fn color32(index: usize, alpha: u8) -> egui::Color32 {
    let [r, g, b] = segment_color(index);
    egui::Color32::from_rgba_unmultiplied(r, g, b, alpha)
}

/// Draws the lanes into `ui`, each `lane_height` points tall.
pub fn timeline_ui(ui: &mut egui::Ui, model: &TimelineModel, lane_height: f32) -> TimelineOutput {
    let mut out = TimelineOutput::default();
    let duration = model.duration.max(1e-3);
    for (k, lane) in model.lanes.iter().enumerate() {
        ui.label(&lane.label);
        let (lo, hi) =
            lane.curve.iter().fold((0.0f64, lane.theta.max(1e-9)), |(lo, hi), p| (lo.min(p[1]), hi.max(p[1])));
        let hi = hi + 0.05 * (hi - lo);
        let resp = Plot::new(("timeline_lane", k))
            .height(lane_height)
            .allow_drag(false)
            .allow_zoom(false)
            .allow_scroll(false)
            .allow_boxed_zoom(false)
            .allow_double_click_reset(false)
            .show_y(false)
            .y_axis_min_width(40.0)
            .link_axis("timeline_x", [true, false])
            .show(ui, |p| {
                p.set_plot_bounds_x(0.0..=duration);
                p.set_plot_bounds_y(lo..=hi);
                for (k, &(index, a, b)) in lane.segments.iter().enumerate() {
                    let color = lane.colors.get(k).copied().unwrap_or(index);
                    p.polygon(
                        Polygon::new(
                            format!("segment {}", index + 1),
                            PlotPoints::new(vec![[a, lo], [b, lo], [b, hi], [a, hi]]),
                        )
                        .fill_color(color32(color, 90))
                        .stroke(egui::Stroke::NONE),
                    );
                }
                if lane.theta > 0.0 {
                    p.add(HLine::new("theta", lane.theta).color(egui::Color32::from_rgb(220, 40, 40)).width(1.5));
                }
                let top = |h: f64| lo + (hi - lo) * h;
                for &(b, h) in &lane.finer {
                    let line = Line::new("a finer scale's boundary", PlotPoints::new(vec![[b, lo], [b, top(h)]]))
                        .color(egui::Color32::from_gray(110))
                        .width(1.0);
                    p.line(line);
                }
                for (i, &b) in lane.boundaries.iter().enumerate() {
                    // stronger boundaries are drawn wider and brighter, coarser ones taller
                    let s = lane.strengths.get(i).copied().unwrap_or(0.0).clamp(0.0, 1.0);
                    let h = lane.heights.get(i).copied().unwrap_or(1.0);
                    let line = Line::new(
                        format!("boundary {} (strength {s:.2})", i + 1),
                        PlotPoints::new(vec![[b, lo], [b, top(h)]]),
                    )
                    .color(egui::Color32::from_gray(130 + (100.0 * s) as u8))
                    .width(1.0 + 3.0 * s as f32);
                    p.line(line);
                }
                p.line(
                    Line::new("novelty", PlotPoints::new(lane.curve.clone()))
                        .color(egui::Color32::from_gray(235))
                        .width(1.5),
                );
                p.add(VLine::new("playhead", model.time).color(egui::Color32::from_rgb(255, 220, 60)).width(2.5));
            });
        let r = &resp.response;
        out.lane_rects.push(r.rect);
        let to_time = |pos: egui::Pos2| resp.transform.value_from_position(pos).x.clamp(0.0, duration);
        if (r.clicked() || r.dragged())
            && let Some(pos) = r.interact_pointer_pos()
        {
            out.seek = Some(to_time(pos));
        }
        if let Some(pos) = r.hover_pos() {
            let t = to_time(pos);
            if let Some(&(index, a, b)) = lane.segments.iter().find(|s| s.1 <= t && t < s.2) {
                out.hovered = Some((k, index, a, b));
                r.clone().on_hover_text_at_pointer(format!(
                    "segment {}: {a:.2} s to {b:.2} s ({:.2} s)",
                    index + 1,
                    b - a
                ));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> TimelineModel {
        TimelineModel {
            duration: 10.0,
            time: 2.0,
            lanes: vec![
                Lane {
                    label: "coarse".into(),
                    curve: (0..=100).map(|i| [i as f64 * 0.1, (i as f64 * 0.2).sin().abs()]).collect(),
                    boundaries: vec![4.0],
                    strengths: vec![0.5],
                    heights: vec![1.0],
                    finer: vec![(7.0, 0.5)],
                    segments: vec![(0, 0.0, 4.0), (1, 4.0, 10.0)],
                    colors: vec![0, 1],
                    theta: 0.0,
                },
                Lane {
                    label: "fine".into(),
                    curve: (0..=100).map(|i| [i as f64 * 0.1, 0.5]).collect(),
                    boundaries: vec![2.0, 4.0, 7.0],
                    strengths: vec![0.2, 0.9, 0.5],
                    heights: vec![0.5, 1.0, 0.5],
                    finer: vec![],
                    segments: vec![(0, 0.0, 2.0), (1, 2.0, 4.0), (2, 4.0, 7.0), (3, 7.0, 10.0)],
                    colors: vec![0, 1, 2, 3],
                    theta: 0.3,
                },
            ],
        }
    }

    #[test]
    fn stepping_through_a_kind_visits_each_occurrence_and_wraps() {
        let mut segs = crate::analysis::segments_from(&[10, 20, 30], 40, 10.0);
        for (s, k) in segs.iter_mut().zip([0, 1, 0, 1]) {
            s.kind = Some(k);
        }
        assert_eq!(next_of_kind(&segs, 0, 0.5), Some(2.0));
        assert_eq!(next_of_kind(&segs, 0, 2.0), Some(0.0), "wraps to the first");
        assert_eq!(next_of_kind(&segs, 1, 1.5), Some(3.0));
        assert_eq!(next_of_kind(&segs, 2, 0.0), None);
    }

    /// Runs one frame of the timeline in a 1000 x 600 screen with the given input events.
    fn frame(ctx: &egui::Context, events: Vec<egui::Event>) -> TimelineOutput {
        let input = egui::RawInput {
            screen_rect: Some(egui::Rect::from_min_size(egui::Pos2::ZERO, egui::vec2(1000.0, 600.0))),
            events,
            ..Default::default()
        };
        let mut out = TimelineOutput::default();
        let mut full = ctx.run_ui(input, |ui| {
            egui::CentralPanel::default().show(ui, |ui| out = timeline_ui(ui, &model(), 120.0));
        });
        // no renderer here to take the font textures
        full.textures_delta.clear();
        out
    }

    #[test]
    fn lanes_are_stacked_and_a_click_seeks_to_its_time() {
        let ctx = egui::Context::default();
        let first = frame(&ctx, vec![]);
        assert_eq!(first.lane_rects.len(), 2);
        let (a, b) = (first.lane_rects[0], first.lane_rects[1]);
        assert!(a.bottom() <= b.top(), "coarse lane above the fine one: {a:?} {b:?}");
        // the plot area: the lane's height less its time axis
        assert!(a.height() > 80.0 && a.height() <= 120.0, "{a:?}");
        assert!((a.left() - b.left()).abs() < 1.0 && (a.right() - b.right()).abs() < 1.0, "same time axis");
        assert_eq!(first.seek, None);
        // click 3/4 of the way along the fine lane's plot area
        let pos = egui::pos2(b.left() + 0.75 * b.width(), b.center().y);
        let press = |pressed| egui::Event::PointerButton {
            pos,
            button: egui::PointerButton::Primary,
            pressed,
            modifiers: Default::default(),
        };
        frame(&ctx, vec![egui::Event::PointerMoved(pos)]);
        frame(&ctx, vec![press(true)]);
        let out = frame(&ctx, vec![press(false)]);
        let t = out.seek.expect("a click seeks");
        // the rectangle is the plot area (0 to 10 s, small margins): about 7.5 s
        assert!((t - 7.5).abs() < 0.6, "seek to {t}");
        let hovered = out.hovered.expect("hovering names the segment");
        assert_eq!(hovered.0, 1);
        assert_eq!(hovered.1, if t >= 7.0 { 3 } else { 2 });
    }
}
