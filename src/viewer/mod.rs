//! The viewer: plays a clip, colours the avatar by segment, shows the segments on an egui
//! timeline, re-segments live from sliders, exports and cuts. `mocap-seg view` and
//! `cargo run` open it; `--screenshot` renders one frame to a PNG and exits.
//!
//! - [`timeline`]: the timeline lanes (plain egui, tested without a window);
//! - [`scene`]: camera, orbit controls, ground, solid skeleton bodies;
//! - [`live`]: the viewer on a live stream instead of a file;
//! - this module: the viewer state, file loading, playback, the control panel, screenshots.

// Bevy systems take their queries and resources as parameters: long argument lists and
// nested query types are how they are written, not a smell here.
#![allow(clippy::type_complexity, clippy::too_many_arguments)]

mod controls;
pub mod live;
mod loops;
mod open;
pub mod scene;
mod shot;
mod stats;
pub mod tags;
pub mod timeline;

use crate::analysis::{self, Analysis, AnalysisOptions};
use crate::motion::{Clip, LoadOptions};
use crate::plugin::{ClipClock, Granularity, MocapSegPlugin, Segments};
use crate::segment::{SegmentOptions, Width};
use bevy::animation::RepeatAnimation;
use bevy::asset::UnapprovedPathMode;
use bevy::prelude::*;
use bevy::window::WindowResolution;
use bevy_egui::input::EguiWantsInput;
use bevy_egui::{EguiPlugin, EguiPrimaryContextPass};
use scene::OrbitCamera;
use shot::ShotState;
use std::path::PathBuf;

/// Render one frame at a clip time to a PNG, print a JSON line, exit.
#[derive(Clone, Debug, PartialEq)]
pub struct ScreenshotRequest {
    /// PNG file to write.
    pub path: PathBuf,
    /// Clip time in seconds.
    pub at: f64,
}

/// How the viewer starts.
#[derive(Clone, Debug)]
pub struct ViewerOptions {
    /// File to open.
    pub file: Option<PathBuf>,
    /// How to read it.
    pub load: LoadOptions,
    /// Segmentation settings (the same defaults as `mocap-seg segment`).
    pub analysis: AnalysisOptions,
    /// Screenshot mode.
    pub screenshot: Option<ScreenshotRequest>,
    /// Window size in pixels.
    pub size: (u32, u32),
    /// What the colours follow at the start (the top bar switches it).
    pub color_by: crate::palette::ColorBy,
    /// Play for this many seconds, then print the frame times as JSON and exit.
    pub frame_stats: Option<f64>,
    /// Start with the "loop" toggle on.
    pub play_loop: bool,
    /// The `batch` library the tag field writes into.
    pub library: Option<PathBuf>,
    /// Tag the library segment at the screenshot's time (with `true`: every segment of its
    /// kind) before the screenshot is taken.
    pub tag: Option<(String, bool)>,
}

/// Runs the viewer until its window closes (or the screenshot is written).
pub fn run(opts: ViewerOptions) -> AppExit {
    let mut analysis = opts.analysis.clone();
    analysis.curves = true;
    let (w, h) = opts.size;
    let mut app = App::new();
    app.add_plugins(
        DefaultPlugins
            .set(WindowPlugin {
                primary_window: Some(Window {
                    title: "bevy_mocap_seg".into(),
                    resolution: WindowResolution::new(w, h),
                    ..default()
                }),
                ..default()
            })
            .set(AssetPlugin {
                // files are opened from anywhere on disk, by argument or drag and drop
                unapproved_path_mode: UnapprovedPathMode::Allow,
                ..default()
            }),
    )
    .add_plugins((EguiPlugin::default(), MocapSegPlugin, ViewerPlugin))
    .insert_resource(Viewer {
        play_loop: opts.play_loop,
        library: opts.library,
        tag_request: opts.tag,
        ..Viewer::new(opts.file, opts.load, analysis, opts.screenshot)
    })
    .insert_resource(crate::plugin::MocapSegSettings { color_by: opts.color_by, ..default() });
    if let Some(seconds) = opts.frame_stats {
        app.insert_resource(stats::FrameStats::new(seconds)).add_systems(Update, stats::gather);
    }
    app.run()
}

/// The viewer's systems.
pub struct ViewerPlugin;

impl Plugin for ViewerPlugin {
    fn build(&self, app: &mut App) {
        scene::track_pipelines(app);
        app.add_systems(Startup, scene::setup_scene)
            .add_systems(
                Update,
                (
                    open::file_drops,
                    open::open_pending,
                    open::finish_gltf_avatar,
                    resegment,
                    keyboard,
                    loops::follow_loop_toggle,
                    apply_playback,
                    follow_avatar,
                    scene::orbit_controls,
                    scene::spawn_solid_parts,
                )
                    .chain()
                    .after(crate::plugin::MocapSegSystems::Setup),
            )
            .add_systems(
                PostUpdate,
                (scene::update_solid_parts, scene::draw_ground, follow_time, shot::screenshot_driver)
                    .chain()
                    .after(crate::plugin::MocapSegSystems::Present),
            )
            .add_systems(EguiPrimaryContextPass, controls::ui);
    }
}

/// What is loaded.
struct Loaded {
    path: PathBuf,
    clip: Clip,
    analysis: Analysis,
    avatar: Entity,
    duration: f64,
    /// The glTF animation playing (glTF avatars).
    gltf_animation: Option<usize>,
}

/// The viewer state.
#[derive(Resource)]
pub struct Viewer {
    load: LoadOptions,
    opts: AnalysisOptions,
    pending_open: Option<PathBuf>,
    loaded: Option<Loaded>,
    error: Option<String>,
    message: Option<String>,
    playing: bool,
    speed: f32,
    looping: bool,
    /// Play the loop of the segment under the playhead over and over.
    play_loop: bool,
    /// The library the tag field writes into, the tag typed, and a tag to apply at once.
    library: Option<PathBuf>,
    tag_text: String,
    tag_request: Option<(String, bool)>,
    time: f64,
    seek: Option<f64>,
    /// Automatic window at this factor (a preset), or `None` for the slider's window.
    auto: Option<f64>,
    window_s: f64,
    filter_s: f64,
    theta: f64,
    min_strength: f64,
    all_levels: bool,
    dirty: bool,
    shot: Option<ShotState>,
}

impl Viewer {
    fn new(file: Option<PathBuf>, load: LoadOptions, opts: AnalysisOptions, shot: Option<ScreenshotRequest>) -> Self {
        let first = opts.levels.first().cloned().unwrap_or_default();
        let secs = |w: Width| match w {
            Width::Seconds(s) => s,
            Width::Frames(n) => n as f64 / opts.fps,
            Width::Auto(f) => crate::analysis::granularity::CENTRE_SECONDS * f,
        };
        let window_s = secs(first.window);
        Viewer {
            auto: match first.window {
                Width::Auto(f) => Some(f),
                _ => None,
            },
            filter_s: first.filter.map_or(window_s / 4.0, secs),
            window_s,
            theta: first.theta,
            min_strength: opts.peaks.map_or(0.0, |p| p.min_strength),
            all_levels: opts.levels.len() > 1,
            load,
            opts,
            pending_open: file,
            loaded: None,
            error: None,
            message: None,
            playing: shot.is_none(),
            speed: 1.0,
            looping: true,
            play_loop: false,
            library: None,
            tag_text: String::new(),
            tag_request: None,
            time: 0.0,
            seek: None,
            dirty: false,
            shot: shot.map(|request| ShotState { request, settled: 0, capturing: None, frames: 0 }),
        }
    }

    /// The levels the controls describe: the slider level (or the preset's automatic
    /// window) first, as it colours the avatar; then, with "all levels", coarse and fine.
    fn slider_levels(&self) -> Vec<SegmentOptions> {
        let base = self.opts.levels.first().cloned().unwrap_or_default();
        let level = |window: Width, filter: Option<f64>| SegmentOptions {
            window,
            filter: filter.map(Width::Seconds),
            theta: self.theta,
            ..base.clone()
        };
        let mut levels = vec![match self.auto {
            Some(f) => level(Width::Auto(f), None),
            None => level(Width::Seconds(self.window_s), Some(self.filter_s)),
        }];
        if self.all_levels {
            for g in [Granularity::Coarse, Granularity::Fine] {
                levels.push(level(g.width(), None));
            }
        }
        levels
    }

    /// After an analysis: the sliders show the windows it used (an automatic one included).
    fn show_params(&mut self) {
        if let Some(l) = self.loaded.as_ref() {
            let p = l.analysis.levels[0].params;
            self.window_s = p.n_nov as f64 / l.analysis.fps;
            self.filter_s = p.n_filt as f64 / l.analysis.fps;
        }
    }

    /// Text describing the first level's window, e.g. "window 8.0 s (auto)".
    fn window_text(&self) -> String {
        let note = self.loaded.as_ref().and_then(|l| l.analysis.window_choice.as_ref()).and_then(|c| c.note.clone());
        match (self.auto, note) {
            (Some(f), Some(n)) => format!("window {:.1} s (auto x{f}; {n})", self.window_s),
            (Some(f), None) => format!("window {:.1} s (auto x{f})", self.window_s),
            (None, _) => format!("window {:.1} s", self.window_s),
        }
    }
}

/// Re-segments the clip when the sliders change (offline: the whole clip at once).
fn resegment(mut commands: Commands, mut viewer: ResMut<Viewer>) {
    if !viewer.dirty {
        return;
    }
    viewer.dirty = false;
    let levels = viewer.slider_levels();
    let mut opts = viewer.opts.clone();
    opts.levels = levels;
    if let Some(p) = opts.peaks.as_mut() {
        p.min_strength = viewer.min_strength;
    }
    let Some(loaded) = viewer.loaded.as_ref() else {
        viewer.opts = opts;
        return;
    };
    match analysis::analyze(&loaded.clip, &opts) {
        Ok(a) => {
            // the loops were found in the old segments
            commands
                .entity(loaded.avatar)
                .insert(Segments::from_analysis(&a))
                .remove::<(crate::plugin::SegmentLoops, crate::plugin::PlayLoop)>();
            if let Some(l) = viewer.loaded.as_mut() {
                l.analysis = a;
            }
            viewer.opts = opts;
            viewer.error = None;
            viewer.show_params();
        }
        Err(e) => viewer.error = Some(e.to_string()),
    }
}

/// Space plays or pauses, the arrows step to the previous / next boundary.
fn keyboard(keys: Res<ButtonInput<KeyCode>>, mut viewer: ResMut<Viewer>, egui: Option<Res<EguiWantsInput>>) {
    if egui.is_some_and(|e| e.wants_keyboard_input()) || viewer.shot.is_some() {
        return;
    }
    if keys.just_pressed(KeyCode::Space) {
        viewer.playing = !viewer.playing;
    }
    let step = if keys.just_pressed(KeyCode::ArrowRight) {
        1
    } else if keys.just_pressed(KeyCode::ArrowLeft) {
        -1
    } else {
        0
    };
    if step != 0
        && let Some(t) = viewer.loaded.as_ref().and_then(|l| neighbour_boundary(&l.analysis, viewer.time, step))
    {
        viewer.seek = Some(t);
    }
    // K: the next occurrence of the current segment's kind
    if keys.just_pressed(KeyCode::KeyK)
        && let Some(segs) = viewer.loaded.as_ref().and_then(|l| l.analysis.levels.first()).map(|l| &l.segments)
        && let Some(kind) =
            segs.iter().find(|s| viewer.time >= s.start_time && viewer.time < s.end_time).and_then(|s| s.kind)
    {
        viewer.seek = timeline::next_of_kind(segs, kind, viewer.time);
    }
}

/// The first level's boundary after (`step > 0`) or before `time`, or the clip's start.
fn neighbour_boundary(a: &Analysis, time: f64, step: i32) -> Option<f64> {
    let bounds: Vec<f64> = a.levels.first()?.boundaries.iter().map(|b| b.time).collect();
    let eps = 0.5 / a.fps;
    if step > 0 {
        bounds.into_iter().find(|&b| b > time + eps)
    } else {
        Some(bounds.into_iter().rev().find(|&b| b < time - eps).unwrap_or(0.0))
    }
}

/// Applies play / pause, speed, looping and seeks to the avatar's animation.
fn apply_playback(
    mut viewer: ResMut<Viewer>,
    clocks: Query<(&ClipClock, Option<&crate::plugin::MotionPlayback>)>,
    mut players: Query<&mut AnimationPlayer>,
) {
    let Some(avatar) = viewer.loaded.as_ref().map(|l| l.avatar) else { return };
    let Ok((clock, playback)) = clocks.get(avatar) else { return };
    let Ok(mut player) = players.get_mut(clock.player) else { return };
    let Some(anim) = player.animation_mut(clock.node) else { return };
    // a loop plays: a seek waits until the take plays again (the loop toggle stops it)
    let in_loop = playback.is_some_and(|p| p.take_node != clock.node);
    if !in_loop && let Some(t) = viewer.seek.take() {
        anim.seek_to(t as f32 - clock.offset);
        viewer.time = t;
    }
    let repeat = if viewer.looping || in_loop { RepeatAnimation::Forever } else { RepeatAnimation::Never };
    if anim.repeat_mode() != repeat {
        anim.set_repeat(repeat);
    }
    if anim.is_finished() && viewer.playing {
        if viewer.looping {
            anim.replay();
        } else {
            viewer.playing = false;
        }
    }
    if viewer.playing && anim.is_paused() {
        anim.resume();
    } else if !viewer.playing && !anim.is_paused() {
        anim.pause();
    }
    if (anim.speed() - viewer.speed).abs() > 1e-6 {
        anim.set_speed(viewer.speed);
    }
}

/// Keeps the camera's target on the avatar (the centroid of its points at the playhead),
/// easing towards it so the view does not jitter.
fn follow_avatar(
    viewer: Res<Viewer>,
    avatars: Query<&Transform, Without<OrbitCamera>>,
    mut cams: Query<&mut OrbitCamera>,
) {
    let Some(l) = viewer.loaded.as_ref() else { return };
    let Ok(frame) = avatars.get(l.avatar) else { return };
    let clip = &l.clip;
    if clip.frames == 0 {
        return;
    }
    let f = ((viewer.time * clip.fps).round() as usize).min(clip.frames - 1);
    let (mut sum, mut count) = (Vec3::ZERO, 0.0);
    for p in 0..clip.points() {
        let v = clip.point(f, p);
        if v.iter().all(|x| x.is_finite()) && v.iter().any(|x| *x != 0.0) {
            sum += frame.transform_point(Vec3::new(v[0] as f32, v[1] as f32, v[2] as f32));
            count += 1.0;
        }
    }
    if count == 0.0 {
        return;
    }
    let c = sum / count;
    let goal = Vec3::new(c.x, 0.9, c.z);
    for mut cam in &mut cams {
        if cam.target.distance(goal) > 1e-3 {
            let t = cam.target;
            cam.target = t + (goal - t) * 0.15;
        }
    }
}

/// Reads the playhead from the animation.
fn follow_time(mut viewer: ResMut<Viewer>, clocks: Query<&ClipClock>, players: Query<&AnimationPlayer>) {
    let Some(avatar) = viewer.loaded.as_ref().map(|l| l.avatar) else { return };
    let Ok(clock) = clocks.get(avatar) else { return };
    if let Some(t) = players.get(clock.player).ok().and_then(|p| clock.take_time(p)) {
        viewer.time = t as f64;
    }
}
