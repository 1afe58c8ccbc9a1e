//! The top bar: playback, presets and sliders that re-segment, export and cut; and the
//! timeline panel below the avatar.

use super::scene::OrbitCamera;
use super::timeline::{TimelineModel, timeline_ui};
use super::{Granularity, Viewer};
use crate::cut::{self, Source};
use crate::document::{CutParams, LevelParams, SegmentsDocument};
use crate::export;
use crate::palette::ColorBy;
use bevy::prelude::*;
use bevy_egui::{EguiContexts, egui};
use std::path::{Path, PathBuf};

/// A file name beside `path` that does not exist yet: `<stem><suffix>.<ext>`, then `-2`, `-3`...
pub(super) fn fresh_path(path: &Path, suffix: &str, ext: &str) -> PathBuf {
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("clip");
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut k = 1;
    loop {
        let name = if k == 1 { format!("{stem}{suffix}{ext}") } else { format!("{stem}{suffix}-{k}{ext}") };
        let p = dir.join(name);
        if !p.exists() {
            return p;
        }
        k += 1;
    }
}

fn export(viewer: &Viewer, csv: bool) -> Result<PathBuf, String> {
    let l = viewer.loaded.as_ref().ok_or("nothing is open")?;
    let (text, out) = if csv {
        (export::to_csv(&l.analysis), fresh_path(&l.path, ".segments", ".csv"))
    } else {
        (
            SegmentsDocument::of(&l.path, l.clip.format, &l.analysis).to_json_text(),
            fresh_path(&l.path, ".segments", ".json"),
        )
    };
    export::write_file(&out, text.as_bytes(), false).map_err(|e| format!("cannot write {}: {e}", out.display()))?;
    Ok(out)
}

fn cut_clips(viewer: &Viewer) -> Result<PathBuf, String> {
    let l = viewer.loaded.as_ref().ok_or("nothing is open")?;
    let format = l.clip.format;
    let source = Source::read(&l.path, &viewer.load).map_err(|e| e.to_string())?;
    let level = l.analysis.levels.first().ok_or("no segmentation")?;
    let bounds: Vec<usize> = level.boundaries.iter().map(|b| b.source_frame).collect();
    let plan = cut::make_plan(
        &l.path,
        format,
        l.clip.fps,
        l.clip.frames,
        &bounds,
        0,
        0,
        &source,
        CutParams::Segmented(Box::new(LevelParams::of(&l.analysis, level))),
    );
    let out = fresh_path(&l.path, "_clips", "");
    cut::write_plan(&plan, &source, &out, false).map_err(|e| e.to_string())?;
    Ok(out)
}

/// The control panel and the timeline.
pub(super) fn ui(
    mut contexts: EguiContexts,
    mut viewer: ResMut<Viewer>,
    mut settings: ResMut<crate::plugin::MocapSegSettings>,
    mut cams: Query<&mut OrbitCamera>,
) -> Result {
    let ctx = contexts.ctx_mut()?;
    let mut root = egui::Ui::new(
        ctx.clone(),
        "root".into(),
        egui::UiBuilder::new().layer_id(egui::LayerId::background()).max_rect(ctx.viewport_rect()),
    );
    let v = &mut *viewer;
    egui::Panel::top("controls").show(&mut root, |ui| {
        ui.horizontal_wrapped(|ui| {
            let name = v.loaded.as_ref().and_then(|l| l.path.file_name()).map(|n| n.to_string_lossy().to_string());
            ui.strong(name.unwrap_or_else(|| "drop a motion file on the window".into()));
            if ui.button(if v.playing { "⏸ pause" } else { "▶ play" }).clicked() {
                v.playing = !v.playing;
            }
            ui.label("speed");
            ui.add(egui::Slider::new(&mut v.speed, 0.1..=3.0).step_by(0.05));
            ui.checkbox(&mut v.looping, "repeat");
            ui.checkbox(&mut v.play_loop, "loop").on_hover_text("play the loop of the segment under the playhead");
            if ui.button("reset view (R)").clicked() {
                cams.iter_mut().for_each(|mut c| *c = OrbitCamera::default());
            }
            ui.separator();
            let before = (v.auto, v.window_s, v.filter_s, v.theta, v.min_strength, v.all_levels);
            ui.label("preset");
            for g in [Granularity::Coarse, Granularity::Medium, Granularity::Fine] {
                if ui.selectable_label(v.auto == Some(g.factor()), g.name()).clicked() {
                    v.auto = Some(g.factor());
                }
            }
            ui.label(v.window_text());
            let w_changed = ui.add(egui::Slider::new(&mut v.window_s, 0.2..=20.0).logarithmic(true)).changed();
            if w_changed {
                v.auto = None;
                v.filter_s = v.window_s / 4.0;
            }
            ui.label("filter s");
            if ui.add(egui::Slider::new(&mut v.filter_s, 0.0..=10.0)).changed() {
                v.auto = None;
            }
            if v.opts.peaks.is_some() {
                ui.label("min strength");
                ui.add(egui::Slider::new(&mut v.min_strength, 0.0..=0.95));
            } else {
                ui.label("theta");
                ui.add(egui::Slider::new(&mut v.theta, 0.0..=50.0).logarithmic(true));
            }
            ui.checkbox(&mut v.all_levels, "coarse and fine lanes");
            // the same action in the same colour wherever it occurs
            let mut by_kind = settings.color_by == ColorBy::Kind;
            if ui.checkbox(&mut by_kind, "colour by kind").changed() {
                settings.color_by = if by_kind { ColorBy::Kind } else { ColorBy::Segment };
            }
            if before != (v.auto, v.window_s, v.filter_s, v.theta, v.min_strength, v.all_levels) {
                v.dirty = true;
            }
            ui.separator();
            if ui.button("export JSON").clicked() {
                v.message = Some(export(v, false).map_or_else(|e| e, |p| format!("wrote {}", p.display())));
            }
            if ui.button("export CSV").clicked() {
                v.message = Some(export(v, true).map_or_else(|e| e, |p| format!("wrote {}", p.display())));
            }
            if ui.button("cut clips").clicked() {
                v.message = Some(cut_clips(v).map_or_else(|e| e, |p| format!("wrote clips to {}", p.display())));
            }
            if let Some(lib) = v.library.clone() {
                ui.separator();
                ui.add(egui::TextEdit::singleline(&mut v.tag_text).hint_text("tag").desired_width(90.0));
                for (label, kind) in [("tag segment", false), ("tag kind", true)] {
                    if ui.button(label).clicked()
                        && let Some(l) = v.loaded.as_ref()
                    {
                        let tag = v.tag_text.trim().to_string();
                        let done = super::tags::tag_at(&lib, &l.path, v.time, &tag, kind);
                        v.message = Some(done.unwrap_or_else(|e| e));
                    }
                }
            }
        });
        if let Some(e) = &v.error {
            ui.colored_label(egui::Color32::from_rgb(255, 110, 110), e);
        } else if let Some(m) = &v.message {
            ui.label(m);
        }
    });
    egui::Panel::bottom("timeline").show(&mut root, |ui| {
        let Some(l) = v.loaded.as_ref() else {
            ui.label("no clip");
            return;
        };
        let model = TimelineModel::from_analysis(&l.analysis, v.time, settings.color_by);
        let lanes = model.lanes.len().max(1) as f32;
        let lane_height = (150.0 / lanes).clamp(60.0, 130.0);
        let first = &l.analysis.levels[0];
        let current = first.boundaries.partition_point(|b| b.time <= v.time + 0.5 / l.analysis.fps);
        ui.horizontal(|ui| {
            ui.label(format!("{:.2} s / {:.2} s", v.time, l.duration));
            let kind = first.segments.get(current).and_then(|s| s.kind);
            let [r, g, b] = crate::palette::segment_color(settings.color_by.index(current, kind));
            let kinds = first.segments.iter().filter_map(|s| s.kind).max().map(|m| m + 1);
            let label = match (kind, kinds) {
                (Some(k), Some(n)) => {
                    let times = first.segments.iter().filter(|s| s.kind == Some(k)).count();
                    // on screen people count from 1 (the JSON keeps 0-based numbers)
                    format!("segment {} of {}, kind {} of {n} ({times}x in the take)", current + 1, first.segments.len(), k + 1)
                }
                _ => format!("segment {} of {}", current + 1, first.segments.len()),
            };
            ui.colored_label(egui::Color32::from_rgb(r, g, b), label);
            // what the segment is as locomotion
            if let Some(m) = first.segments.get(current).and_then(|s| s.locomotion) {
                ui.label(crate::method::locomotion::describe(&m));
            }
            // every kind, in its colour: a click steps to its next occurrence
            if let Some(n) = kinds {
                ui.label("kinds:");
                for k in 0..n {
                    let times = first.segments.iter().filter(|s| s.kind == Some(k)).count();
                    let [r, g, b] = crate::palette::segment_color(k);
                    let text = egui::RichText::new(format!("{} x{times}", k + 1)).color(egui::Color32::from_rgb(r, g, b));
                    if ui.button(text).on_hover_text("go to its next occurrence (K: the current kind's)").clicked() {
                        v.seek = super::timeline::next_of_kind(&first.segments, k, v.time);
                    }
                }
            }
            ui.label(
                "Space: play/pause   Left/Right: previous/next boundary   K: next of this kind   drag: orbit   wheel: zoom   R: reset view",
            );
        });
        let out = timeline_ui(ui, &model, lane_height);
        if let Some(t) = out.seek {
            v.seek = Some(t);
        }
    });
    Ok(())
}
