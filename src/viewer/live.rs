//! The viewer on live streams (`mocap-seg view --listen ADDR`, `--vmc ADDR` or `--connect
//! ADDR`): the plugin's [`MotionStream`] drives a solid skeleton per performer, each in the
//! colour of its current segment (paler from a provisional boundary until it is confirmed or
//! withdrawn), with a status panel. With a screenshot request, the first performer's stream
//! is played to its end, its last frame rendered to a PNG and a JSON line printed.

use super::scene::{self, OrbitCamera, SolidParts, SolidSkeleton};
use crate::analysis::AnalysisOptions;
use crate::plugin::{
    BoundaryState, CurrentSegment, MocapSegPlugin, Performer, SegmentBoundary, Segmenter, Segments, SkeletonJoints,
    StreamSource, StreamStatus, stream::MotionStream,
};
use bevy::prelude::*;
use bevy::render::view::screenshot::{Capturing, Screenshot, save_to_disk};
use bevy::window::WindowResolution;
use bevy_egui::{EguiContexts, EguiPlugin, EguiPrimaryContextPass, egui};
use std::path::PathBuf;

/// How the live viewer starts.
#[derive(Clone, Debug)]
pub struct LiveViewOptions {
    /// Where the frames come from.
    pub source: StreamSource,
    /// Frames per second of CSV rows without a time column.
    pub source_fps: Option<f64>,
    /// Segmentation settings.
    pub analysis: AnalysisOptions,
    /// Render the last frame of the first stream to this PNG and exit.
    pub screenshot: Option<PathBuf>,
    /// Window size in pixels.
    pub size: (u32, u32),
}

// live streams have no kinds yet (they are grouped once a take is known): colours follow
// the segment

/// The segment a provisional boundary has started, until the peak rule decides on it (one
/// per performer).
#[derive(Component, Clone, Copy, Debug, Default, PartialEq)]
pub struct Provisional {
    /// The provisional boundary's frame and the segment number it starts.
    pub pending: Option<(usize, usize)>,
}

impl Provisional {
    /// Follows a boundary of the stream: a provisional one starts a pale segment, its
    /// confirmation or withdrawal (or any later confirmed boundary) ends it.
    pub fn on_boundary(&mut self, level: usize, frame: usize, index: usize, state: BoundaryState) {
        if level != 0 {
            return;
        }
        match state {
            BoundaryState::Provisional => self.pending = Some((frame, index)),
            BoundaryState::Confirmed | BoundaryState::Withdrawn => {
                if self.pending.is_some_and(|(f, _)| state == BoundaryState::Confirmed || f == frame) {
                    self.pending = None;
                }
            }
        }
    }

    /// The colour to draw: the provisional segment's, paler, or the current one's.
    pub fn srgb(&self, current: &CurrentSegment) -> [u8; 3] {
        match self.pending {
            Some((_, index)) => crate::palette::pale(crate::palette::segment_color(index)),
            None => current.srgb(),
        }
    }
}

/// The stream entity (its performers are the avatars), and the screenshot's progress.
#[derive(Resource)]
struct LiveView {
    stream: Entity,
    screenshot: Option<PathBuf>,
    settled: u32,
    waited: u32,
    capturing: Option<u32>,
    said_addr: bool,
}

/// Runs the live viewer until its window closes (or the screenshot is written).
pub fn run_live(opts: LiveViewOptions) -> AppExit {
    let (w, h) = opts.size;
    let mut app = App::new();
    app.add_plugins(DefaultPlugins.set(WindowPlugin {
        primary_window: Some(Window {
            title: "bevy_mocap_seg (live)".into(),
            resolution: WindowResolution::new(w, h),
            ..default()
        }),
        ..default()
    }))
    .add_plugins((EguiPlugin::default(), MocapSegPlugin));
    scene::track_pipelines(&mut app);
    let a = &opts.analysis;
    let segmenter = Segmenter {
        options: a.clone(),
        // a paler colour from the novelty's peak on (the paper's rule decides at the peak)
        provisional: a.peaks.is_some(),
    };
    let limits = crate::serve::Limits::default();
    let stream = MotionStream { source: opts.source.clone(), source_fps: opts.source_fps, limits };
    let stream = app.world_mut().spawn((stream, segmenter)).id();
    // every performer gets a solid body, and its parts go when it goes
    app.add_observer(|add: On<Add, Performer>, mut commands: Commands| {
        commands.entity(add.entity).insert((SolidSkeleton { radius: 0.03 }, Provisional::default()));
    })
    .add_observer(|rm: On<Remove, SolidParts>, parts: Query<&SolidParts>, mut commands: Commands| {
        for e in parts.get(rm.entity).into_iter().flat_map(SolidParts::entities) {
            commands.entity(e).try_despawn();
        }
    });
    app.insert_resource(LiveView {
        stream,
        screenshot: opts.screenshot,
        settled: 0,
        waited: 0,
        capturing: None,
        said_addr: false,
    })
    .add_systems(Startup, scene::setup_scene)
    .add_systems(
        Update,
        (follow_joints, scene::orbit_controls, scene::spawn_solid_parts)
            .chain()
            .after(crate::plugin::MocapSegSystems::Setup),
    )
    .add_systems(
        PostUpdate,
        (follow_provisional, scene::update_solid_parts, tint_provisional, scene::draw_ground, screenshot_driver)
            .chain()
            .after(crate::plugin::MocapSegSystems::Present),
    )
    .add_systems(EguiPrimaryContextPass, panel);
    app.run()
}

/// The camera looks at the performers' centre (at a standing height), the way the file
/// viewer follows its avatar.
fn follow_joints(
    joints: Query<&SkeletonJoints, With<Performer>>,
    globals: Query<&GlobalTransform>,
    mut cams: Query<&mut OrbitCamera>,
) {
    let (mut sum, mut n) = (Vec3::ZERO, 0.0);
    for g in joints.iter().flat_map(|sk| sk.joints.iter()).filter_map(|&j| globals.get(j).ok()) {
        sum += g.translation();
        n += 1.0;
    }
    if n == 0.0 {
        return;
    }
    let goal = Vec3::new(sum.x / n, 0.9, sum.z / n);
    for mut cam in &mut cams {
        if cam.target.distance(goal) > 1e-3 {
            let t = cam.target;
            cam.target = t + (goal - t) * 0.15;
        }
    }
}

/// Follows each performer's provisional boundaries.
fn follow_provisional(mut q: Query<&mut Provisional>, mut boundaries: MessageReader<SegmentBoundary>) {
    for b in boundaries.read() {
        if let Ok(mut p) = q.get_mut(b.entity) {
            p.on_boundary(b.level, b.frame, b.index, b.state);
        }
    }
}

/// Draws each avatar paler while a provisional boundary is pending (after the segment colour
/// is applied, so it wins).
fn tint_provisional(
    q: Query<(&SolidParts, &CurrentSegment, &Provisional)>,
    mut materials: ResMut<Assets<StandardMaterial>>,
) {
    for (parts, current, provisional) in &q {
        let [r, g, b] = provisional.srgb(current);
        let want = Color::srgb_u8(r, g, b);
        // (only a real change touches the material, so its change detection stays quiet)
        if materials.get(&parts.material).is_some_and(|m| m.base_color != want)
            && let Some(mut m) = materials.get_mut(&parts.material)
        {
            m.base_color = want;
        }
    }
}

/// The first performer's entity (the one a screenshot shows), if it has come.
fn first_performer<'a>(performers: impl Iterator<Item = (Entity, &'a Performer)>) -> Option<Entity> {
    performers.min_by_key(|(_, p)| p.id).map(|(e, _)| e)
}

/// Where the stream comes from, how it is going, and each performer's segment.
fn panel(
    mut contexts: EguiContexts,
    view: Res<LiveView>,
    status: Query<&StreamStatus>,
    performers: Query<(&Performer, Option<&Segments>, &CurrentSegment, &Provisional)>,
) -> Result {
    let ctx = contexts.ctx_mut()?;
    let Ok(status) = status.get(view.stream) else { return Ok(()) };
    egui::Window::new("stream").default_pos([12.0, 12.0]).resizable(false).show(ctx, |ui| {
        match status.local_addr {
            Some(a) => ui.label(format!("listening on {a}")),
            None => ui.label("connecting"),
        };
        ui.label(format!(
            "{} performers streaming, {} frames, {} faults, {} streams ended",
            status.performers, status.frames, status.faults, status.ended
        ));
        if let Some(f) = &status.last_fault {
            ui.label(format!("last fault: {f}"));
        }
        let mut list: Vec<_> = performers.iter().collect();
        list.sort_by_key(|(p, ..)| p.id);
        for (p, segments, current, provisional) in list {
            let found = segments.and_then(|s| s.levels.first()).map_or(0, |l| l.boundaries.len());
            let [r, g, b] = provisional.srgb(current);
            ui.horizontal(|ui| {
                ui.colored_label(egui::Color32::from_rgb(r, g, b), "■");
                let state = if p.connected { "" } else { " (ended)" };
                ui.label(format!("{} {}: segment {} ({found} boundaries){state}", p.id, p.peer, current.index + 1));
            });
            if let Some((_, next)) = provisional.pending {
                ui.label(format!("   segment {} begins? (provisional: the novelty has peaked)", next + 1));
            }
        }
    });
    Ok(())
}

/// Prints the listening address once; with a screenshot request, waits for the first
/// performer's stream to end, renders its last frame and exits.
#[allow(clippy::too_many_arguments)]
fn screenshot_driver(
    mut commands: Commands,
    mut view: ResMut<LiveView>,
    status: Query<&StreamStatus>,
    performers: Query<(Entity, &Performer)>,
    q: Query<(&Performer, &CurrentSegment, &Segments, Option<&SolidParts>, &Provisional)>,
    capturing: Query<(), With<Capturing>>,
    ready: Res<scene::PipelinesReady>,
    mut exit: MessageWriter<AppExit>,
) {
    let Ok(status) = status.get(view.stream) else { return };
    if !view.said_addr && status.local_addr.is_some() {
        view.said_addr = true;
        if let Some(a) = status.local_addr {
            eprintln!("listening on {a}");
        }
    }
    let Some(path) = view.screenshot.clone() else { return };
    let Some(first) = first_performer(performers.iter()) else { return };
    let Ok((performer, current, segments, parts, provisional)) = q.get(first) else { return };
    if performer.connected || parts.is_none() {
        return;
    }
    view.waited += 1;
    if view.waited > 3000 {
        eprintln!("error: timed out before the screenshot could be taken");
        exit.write(AppExit::from_code(2));
        return;
    }
    if !ready.0 && view.capturing.is_none() {
        view.settled = 0; // the avatar may not be drawn yet: start settling again
        return;
    }
    view.settled += 1;
    // a few frames for the pose, the colour and the render to catch up, and the stream's last
    // decisions (a provisional boundary confirmed or withdrawn by its flush) to arrive
    // (bounded: a busy machine renders slowly, but does not stop)
    if view.settled < 12 || (provisional.pending.is_some() && view.settled < 240) {
        return;
    }
    match view.capturing {
        None => {
            commands.spawn(Screenshot::primary_window()).observe(save_to_disk(path));
            view.capturing = Some(0);
        }
        Some(k) => {
            view.capturing = Some(k + 1);
            let written = std::fs::metadata(&path).is_ok_and(|m| m.len() > 0);
            if k > 2 && capturing.is_empty() && written {
                let boundaries: Vec<usize> =
                    segments.levels.first().map_or_else(Vec::new, |l| l.boundaries.iter().map(|b| b.frame).collect());
                println!(
                    "{}",
                    serde_json::json!({
                        "screenshot": path.display().to_string(),
                        "frames": performer.frames,
                        "faults": performer.faults,
                        "boundaries": boundaries,
                        "segment": current.index,
                        "segment_color": current.srgb(),
                    })
                );
                exit.write(AppExit::Success);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_provisional_segment_is_pale_until_confirmed_or_withdrawn() {
        let current = CurrentSegment { index: 2, kind: None, color_index: 2 };
        let mut p = Provisional::default();
        assert_eq!(p.srgb(&current), crate::palette::segment_color(2));
        // segment 3 provisionally begins at frame 100: its colour, paler
        p.on_boundary(0, 100, 3, BoundaryState::Provisional);
        assert_eq!(p.srgb(&current), crate::palette::pale(crate::palette::segment_color(3)));
        // another level's events do not touch it; a withdrawal of another frame neither
        p.on_boundary(1, 100, 3, BoundaryState::Confirmed);
        p.on_boundary(0, 90, 3, BoundaryState::Withdrawn);
        assert!(p.pending.is_some());
        // withdrawn: back to the current segment
        p.on_boundary(0, 100, 3, BoundaryState::Withdrawn);
        assert_eq!(p.srgb(&current), crate::palette::segment_color(2));
        // confirmed: the plugin's current segment takes over
        p.on_boundary(0, 200, 3, BoundaryState::Provisional);
        p.on_boundary(0, 200, 3, BoundaryState::Confirmed);
        assert_eq!(p.pending, None);
    }
}
