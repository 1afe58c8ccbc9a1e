//! The Bevy plugin in headless apps with manual time steps, on the bundled real clips.
//! (One test binary for every plugin concern: each Bevy-linking binary costs link time.)

mod common;

use bevy::animation::AnimationPlugin;
use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_mocap_seg::analysis::{AnalysisOptions, analyze};
use bevy_mocap_seg::motion::resample::resampled_len;
use bevy_mocap_seg::motion::{LoadOptions, load};
use bevy_mocap_seg::palette::segment_color;
use bevy_mocap_seg::plugin::{
    BoundaryState, ClipClock, CurrentSegment, FinishSegmentation, Footstep, LiveSegmentation, LoopSearch,
    MocapSegPlugin, MotionAsset, MotionClipRoot, MotionPlayback, PlayLoop, PlayOnce, SegmentBoundary, SegmentLive,
    SegmentLoops, SegmentMarker, Segmenter, SegmenterError, Segments, SkeletonJoints,
};
use bevy_mocap_seg::segment::{Mode, SegmentOptions};
use std::collections::HashMap;
use std::time::Duration;

const FPS: f64 = 30.0;

// loops of known clips and of exported libraries
#[path = "plugin/loops.rs"]
mod loops;

/// Live boundaries per entity, and marker events per player entity.
#[derive(Resource, Default)]
struct Seen {
    boundaries: HashMap<Entity, Vec<SegmentBoundary>>,
    markers: HashMap<Entity, Vec<SegmentMarker>>,
}

fn headless_app() -> App {
    headless_app_at(&common::asset(""))
}

/// The headless app, its assets under `root`.
fn headless_app_at(root: &std::path::Path) -> App {
    let mut app = App::new();
    app.add_plugins((
        MinimalPlugins,
        AssetPlugin { file_path: root.to_string_lossy().to_string(), ..default() },
        TransformPlugin,
        AnimationPlugin,
        MocapSegPlugin,
    ))
    .insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_secs_f64(1.0 / FPS)))
    .init_resource::<Seen>()
    .add_observer(|b: On<SegmentBoundary>, mut seen: ResMut<Seen>| {
        seen.boundaries.entry(b.entity).or_default().push(*b.event());
    })
    .add_observer(|m: On<SegmentMarker>, mut seen: ResMut<Seen>| {
        let player = m.trigger().target;
        seen.markers.entry(player).or_default().push(*m.event());
    });
    // what App::run would do before the first update
    app.finish();
    app.cleanup();
    app
}

/// Plays a clip segmented live ([`SegmentLive`]): its boundaries as the online segmenter
/// confirms them.
fn spawn(app: &mut App, file: &str, seg: Segmenter, once: bool) -> (Entity, Handle<MotionAsset>) {
    let (e, handle) = spawn_known(app, file, seg, once);
    app.world_mut().entity_mut(e).insert(SegmentLive);
    (e, handle)
}

/// Plays a clip known in advance: its boundaries are its analysis's, sent at its markers.
fn spawn_known(app: &mut App, file: &str, seg: Segmenter, once: bool) -> (Entity, Handle<MotionAsset>) {
    let handle: Handle<MotionAsset> = app.world().resource::<AssetServer>().load(file.to_string());
    let mut e = app.world_mut().spawn((MotionClipRoot(handle.clone()), seg));
    if once {
        e.insert(PlayOnce);
    }
    (e.id(), handle)
}

/// Updates until the asset is loaded and spawned, and a live clip's segmentation started (at
/// most a minute of wall time: the loader parses and poses the whole file on a background
/// thread).
fn wait_spawned(app: &mut App, entity: Entity) {
    let start = std::time::Instant::now();
    while start.elapsed().as_secs() < 60 {
        app.update();
        let w = app.world();
        let live = w.get::<SegmentLive>(entity).is_some();
        if w.get::<MotionPlayback>(entity).is_some()
            && (!live || w.get::<LiveSegmentation>(entity).is_some() || w.get::<SegmenterError>(entity).is_some())
        {
            return;
        }
        let root = app.world().get::<MotionClipRoot>(entity).unwrap().0.clone();
        if let Some(bevy::asset::LoadState::Failed(e)) = app.world().resource::<AssetServer>().get_load_state(&root) {
            panic!("loading failed: {e}");
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    panic!("the motion never spawned");
}

/// Analysis frames of a bundled clip.
fn analysis_frames(file: &str) -> usize {
    let clip = load(&common::asset(file), &LoadOptions::default()).unwrap();
    resampled_len(clip.frames, clip.fps, FPS)
}

/// The core's boundaries (analysis frames) for a bundled clip.
fn core_boundaries(file: &str, window: f64, mode: Mode) -> Vec<usize> {
    let clip = load(&common::asset(file), &LoadOptions::default()).unwrap();
    let opts = AnalysisOptions { mode, levels: vec![SegmentOptions::window_seconds(window)], ..Default::default() };
    analyze(&clip, &opts).unwrap().levels[0].boundaries.iter().map(|b| b.frame).collect()
}

fn live_frames(app: &App, e: Entity) -> Vec<usize> {
    app.world().resource::<Seen>().boundaries.get(&e).map_or(vec![], |v| v.iter().map(|b| b.frame).collect())
}

/// Every live boundary is within one analysis frame of a core boundary and vice versa.
fn assert_within_one(live: &[usize], core: &[usize], what: &str) {
    assert_eq!(live.len(), core.len(), "{what}: live {live:?} core {core:?}");
    for (a, b) in live.iter().zip(core) {
        assert!(a.abs_diff(*b) <= 1, "{what}: live {live:?} core {core:?}");
    }
}

/// Plays a clip once at the given time steps, flushes, returns live boundary frames.
fn play_once(file: &str, window: f64, steps: &[f64]) -> Vec<usize> {
    let (app, e) = play_once_with(file, Segmenter::window_seconds(window), steps);
    live_frames(&app, e)
}

/// Plays a clip once with `seg` at the given time steps and flushes.
fn play_once_with(file: &str, seg: Segmenter, steps: &[f64]) -> (App, Entity) {
    let mut app = headless_app();
    let (e, _) = spawn(&mut app, file, seg, true);
    wait_spawned(&mut app, e);
    let m = analysis_frames(file) as u64;
    let mut k = 0;
    while app.world().get::<LiveSegmentation>(e).unwrap().frames() < m {
        let dt = steps[k % steps.len()];
        k += 1;
        app.insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_secs_f64(dt)));
        app.update();
        assert!(k < 100_000, "playback does not advance");
    }
    app.world_mut().trigger(FinishSegmentation { entity: e });
    app.update();
    (app, e)
}

#[test]
fn provisional_boundaries_settle_to_the_confirmed_ones() {
    let seg = Segmenter { provisional: true, ..Segmenter::window_seconds(4.0) };
    let (app, e) = play_once_with("86_01.amc", seg, &[1.0 / FPS]);
    let seen = &app.world().resource::<Seen>().boundaries[&e];
    let of = |s: BoundaryState| seen.iter().filter(move |b| b.state == s);
    // the confirmed boundaries are the core's, numbered 1.. as without provisional ones
    let confirmed: Vec<usize> = of(BoundaryState::Confirmed).map(|b| b.frame).collect();
    assert_eq!(confirmed, core_boundaries("86_01.amc", 4.0, Mode::Online));
    assert!(of(BoundaryState::Confirmed).enumerate().all(|(k, b)| b.index == k + 1));
    // each withdrawn one was provisional first; most confirmed ones were announced first
    for (k, w) in seen.iter().enumerate().filter(|(_, b)| b.state == BoundaryState::Withdrawn) {
        assert!(seen[..k].iter().any(|p| p.state == BoundaryState::Provisional && p.frame == w.frame), "{w:?}");
    }
    let announced =
        of(BoundaryState::Confirmed).filter(|c| of(BoundaryState::Provisional).any(|p| p.frame == c.frame)).count();
    assert!(announced * 10 >= confirmed.len() * 8, "{announced} of {}", confirmed.len());
}

#[test]
fn live_boundaries_equal_the_core_online_run() {
    let live = play_once("86_01.amc", 4.0, &[1.0 / FPS]);
    let core = core_boundaries("86_01.amc", 4.0, Mode::Online);
    assert!(core.len() > 10);
    assert!(core.len() > 5);
    // steps at the analysis rate: exactly the core's boundaries
    assert_eq!(live, core, "86_01.amc at 30 Hz");
}

#[test]
fn variable_time_steps_give_the_same_boundaries() {
    // 144 Hz rendering with hiccups: steps of 1/144, 1/60, 1/144, 1/90, 1/20 s
    let steps = [1.0 / 144.0, 1.0 / 60.0, 1.0 / 144.0, 1.0 / 90.0, 1.0 / 20.0];
    let variable = play_once("test_mocapbank.bvh", 2.0, &steps);
    let fixed = play_once("test_mocapbank.bvh", 2.0, &[1.0 / FPS]);
    let core = core_boundaries("test_mocapbank.bvh", 2.0, Mode::Online);
    assert_within_one(&fixed, &core, "bvh fixed steps");
    assert_within_one(&variable, &fixed, "bvh variable steps");
}

#[test]
fn two_skeletons_segment_independently() {
    let mut app = headless_app();
    let (a, _) = spawn(&mut app, "86_01.amc", Segmenter::window_seconds(4.0), true);
    let (b, _) = spawn(&mut app, "test_mocapbank.bvh", Segmenter::window_seconds(2.0), true);
    wait_spawned(&mut app, a);
    wait_spawned(&mut app, b);
    let (ma, mb) = (analysis_frames("86_01.amc") as u64, analysis_frames("test_mocapbank.bvh") as u64);
    let mut finished = (false, false);
    for _ in 0..5000 {
        app.update();
        for (e, m, done) in [(a, ma, &mut finished.0), (b, mb, &mut finished.1)] {
            if !*done && app.world().get::<LiveSegmentation>(e).unwrap().frames() >= m {
                app.world_mut().trigger(FinishSegmentation { entity: e });
                *done = true;
            }
        }
        if finished.0 && finished.1 {
            break;
        }
    }
    app.update();
    assert_within_one(&live_frames(&app, a), &core_boundaries("86_01.amc", 4.0, Mode::Online), "amc");
    assert_within_one(&live_frames(&app, b), &core_boundaries("test_mocapbank.bvh", 2.0, Mode::Online), "bvh");
}

#[test]
fn markers_fire_once_per_boundary_per_loop_and_colours_change_at_boundaries() {
    let mut app = headless_app();
    let (e, _) = spawn_known(&mut app, "test_mocapbank.bvh", Segmenter::window_seconds(2.0), false);
    wait_spawned(&mut app, e);
    let segments = app.world().get::<Segments>(e).unwrap().clone();
    assert!(segments.known_clip);
    let bounds: Vec<f64> = segments.levels[0].boundaries.iter().map(|b| b.time).collect();
    let offline = core_boundaries("test_mocapbank.bvh", 2.0, Mode::Offline);
    assert_eq!(segments.levels[0].boundaries.iter().map(|b| b.frame).collect::<Vec<_>>(), offline);
    assert!(bounds.len() >= 3);
    let mut seen_index_at = Vec::new();
    // two full loops, then up to just before the first boundary of the third
    loop {
        app.update();
        let player = app.world().get::<AnimationPlayer>(e).unwrap();
        let clock = app.world().get::<ClipClock>(e).unwrap();
        let t = clock.clip_time(player).unwrap() as f64;
        let loops = player.animation(clock.node).unwrap().completions();
        let current = *app.world().get::<CurrentSegment>(e).unwrap();
        seen_index_at.push((t, current.index));
        // the colour is the palette colour of the segment holding the frame shown
        let frame = (t * FPS).round() as usize;
        let expected = segments.levels[0].boundaries.iter().filter(|b| b.frame <= frame).count();
        assert_eq!(current.index, expected, "clip time {t}");
        assert_eq!(current.srgb(), segment_color(expected));
        if loops >= 2 && t + 1.0 / FPS < bounds[0] - 1e-6 && t > 0.0 {
            break;
        }
        assert!(seen_index_at.len() < 10_000);
    }
    // the index changed at every boundary of the clip (a boundary on the last frame cannot
    // show: looping playback wraps to frame 0 there)
    let duration = app.world().get::<ClipClock>(e).unwrap().duration as f64;
    let changes: Vec<f64> = seen_index_at.windows(2).filter(|w| w[1].1 > w[0].1).map(|w| w[1].0).collect();
    for b in bounds.iter().filter(|&&b| b < duration - 1e-3) {
        assert!(changes.iter().any(|c| (c - b).abs() < 1e-3), "no colour change at {b}: {changes:?}");
    }
    let markers = &app.world().resource::<Seen>().markers[&e];
    assert_eq!(markers.len(), 2 * bounds.len(), "markers: {:?}", markers.iter().map(|m| m.time).collect::<Vec<_>>());
    for (k, m) in markers.iter().enumerate() {
        assert_eq!(m.index, k % bounds.len() + 1);
        assert!((m.time as f64 - bounds[k % bounds.len()]).abs() < 1e-4);
    }
}

/// A renderer-less app with the full asset stack (the glTF loader needs meshes, images and
/// materials registered), no window, no logger. (Bevy's default app: the `viewer` feature.)
#[cfg(feature = "viewer")]
fn gltf_app(dir: &std::path::Path) -> App {
    use bevy::render::{RenderPlugin, settings::WgpuSettings};
    let mut app = App::new();
    app.add_plugins(
        DefaultPlugins
            .set(RenderPlugin { render_creation: WgpuSettings { backends: None, ..default() }.into(), ..default() })
            .set(AssetPlugin { file_path: dir.to_string_lossy().to_string(), ..default() })
            .set(WindowPlugin {
                primary_window: None,
                exit_condition: bevy::window::ExitCondition::DontExit,
                ..default()
            })
            .disable::<bevy::winit::WinitPlugin>()
            .disable::<bevy::log::LogPlugin>(),
    )
    .add_plugins(MocapSegPlugin)
    .insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_secs_f64(1.0 / FPS)))
    .init_resource::<Seen>()
    .add_observer(|b: On<SegmentBoundary>, mut seen: ResMut<Seen>| {
        seen.boundaries.entry(b.entity).or_default().push(*b.event());
    });
    app.finish();
    app.cleanup();
    app
}

#[cfg(feature = "viewer")]
#[test]
fn a_gltf_avatar_is_segmented_from_its_skinned_meshes() {
    use bevy::gltf::{Gltf, GltfAssetLabel};
    use bevy::world_serialization::WorldAssetRoot;
    let Some(data) = common::shared_data("plugin_gltf") else { return };
    let mut app = gltf_app(&data.join("gltf"));
    let gltf: Handle<Gltf> = app.world().resource::<AssetServer>().load("Fox.glb");
    let scene = app.world().resource::<AssetServer>().load(GltfAssetLabel::Scene(0).from_asset("Fox.glb"));
    let avatar = app.world_mut().spawn((WorldAssetRoot(scene), Transform::from_scale(Vec3::splat(0.01)))).id();
    // wait for the scene and its AnimationPlayer to settle (the instance is respawned once
    // while the file's assets finish loading)
    let start = std::time::Instant::now();
    let mut stable = (Entity::PLACEHOLDER, 0);
    let player = loop {
        app.update();
        let mut q = app.world_mut().query_filtered::<Entity, With<AnimationPlayer>>();
        if let Some(p) = q.iter(app.world()).next() {
            stable = if p == stable.0 { (p, stable.1 + 1) } else { (p, 0) };
            if stable.1 > 30 && app.world().resource::<AssetServer>().is_loaded_with_dependencies(&gltf) {
                break p;
            }
        }
        if let Some(bevy::asset::LoadState::Failed(e)) = app.world().resource::<AssetServer>().get_load_state(&gltf) {
            panic!("Fox.glb: {e}");
        }
        assert!(start.elapsed().as_secs() < 60, "Fox.glb never spawned");
        std::thread::sleep(Duration::from_millis(2));
    };
    // start the segmenter with the animation shown at time 0 (paused for that one frame,
    // as MotionClipRoot does), so the live stream and the file start together
    let clip = app.world().resource::<Assets<Gltf>>().get(&gltf).unwrap().named_animations["Survey"].clone();
    let (graph, node) = AnimationGraph::from_clip(clip);
    let graph = app.world_mut().resource_mut::<Assets<AnimationGraph>>().add(graph);
    app.world_mut().entity_mut(player).insert(AnimationGraphHandle(graph));
    app.world_mut().get_mut::<AnimationPlayer>(player).unwrap().play(node).pause();
    // one frame for the new graph to take effect, so the first sample shows the clip's pose
    app.update();
    app.world_mut().entity_mut(avatar).insert(Segmenter::window_seconds(0.8));
    app.update();
    app.world_mut().get_mut::<AnimationPlayer>(player).unwrap().resume_all();
    let core_clip = load(
        &data.join("gltf/Fox.glb"),
        &LoadOptions { animation: Some("Survey".parse().unwrap()), ..Default::default() },
    )
    .unwrap();
    let m = core_clip.frames as u64;
    for i in 0..10_000 {
        app.update();
        assert!(app.world().get::<AnimationPlayer>(player).is_some(), "the scene was respawned at update {i}");
        if app.world().get::<LiveSegmentation>(avatar).is_some_and(|l| l.frames() >= m) {
            break;
        }
    }
    let joints = app.world().get::<bevy_mocap_seg::plugin::SkeletonJoints>(avatar).unwrap();
    assert_eq!(joints.joints.len(), core_clip.points(), "joints found from SkinnedMesh");
    app.world_mut().trigger(FinishSegmentation { entity: avatar });
    app.update();
    let live = live_frames(&app, avatar);
    let opts =
        AnalysisOptions { mode: Mode::Online, levels: vec![SegmentOptions::window_seconds(0.8)], ..Default::default() };
    let core: Vec<usize> = analyze(&core_clip, &opts).unwrap().levels[0].boundaries.iter().map(|b| b.frame).collect();
    assert!(!core.is_empty());
    // the scene is scaled by 0.01 and may be turned: positions relative to the avatar keep
    // the file's own frame, so the boundaries are the core's
    assert_within_one(&live, &core, "Fox Survey");
    assert!(app.world().get::<CurrentSegment>(avatar).is_some());
}

/// Updates `n` times at 30 Hz steps, returning the boundary events seen in them.
fn run_frames(app: &mut App, e: Entity, n: usize) -> Vec<SegmentBoundary> {
    let before = app.world().resource::<Seen>().boundaries.get(&e).map_or(0, |v| v.len());
    for _ in 0..n {
        app.update();
    }
    app.world().resource::<Seen>().boundaries.get(&e).map_or(vec![], |v| v[before..].to_vec())
}

fn seek(app: &mut App, e: Entity, t: f32) {
    let node = app.world().get::<ClipClock>(e).unwrap().node;
    let mut player = app.world_mut().get_mut::<AnimationPlayer>(e).unwrap();
    player.animation_mut(node).unwrap().seek_to(t);
}

#[test]
fn seeks_either_way_and_finishing_start_new_streams() {
    let mut app = headless_app();
    let (e, _) = spawn(&mut app, "86_01.amc", Segmenter::window_seconds(4.0), true);
    wait_spawned(&mut app, e);
    // 20 s of the take, then back to the start: the same stream again, numbered from 1
    let first = run_frames(&mut app, e, 600);
    assert!(first.len() >= 3, "{first:?}");
    seek(&mut app, e, 0.0);
    let again = run_frames(&mut app, e, 600);
    // a new stream counts its frames from its first sample (here one frame into the clip)
    let start = |app: &App| (app.world().get::<LiveSegmentation>(e).unwrap().stream_start() * FPS).round() as usize;
    let shift = start(&app);
    assert!(shift <= 1, "{shift}");
    let frames = |v: &[SegmentBoundary], shift: usize| v.iter().map(|b| (b.index, b.frame + shift)).collect::<Vec<_>>();
    let n = first.len() - 1;
    assert_eq!(frames(&again, shift)[..n], frames(&first, 0)[..n], "after seeking back");
    // a jump forward is not motion: a new stream starts at the new time
    let before = app.world().get::<LiveSegmentation>(e).unwrap().frames();
    seek(&mut app, e, 30.0);
    let after_jump = run_frames(&mut app, e, 2);
    assert!(after_jump.is_empty(), "no boundary from interpolating across the jump: {after_jump:?}");
    let fed = app.world().get::<LiveSegmentation>(e).unwrap().frames();
    assert!(fed < 5 && before > 500, "stream restarted: {before} -> {fed}");
    // finishing flushes, and the next stream counts from 1 again
    app.world_mut().trigger(FinishSegmentation { entity: e });
    seek(&mut app, e, 0.0);
    let fresh = run_frames(&mut app, e, 600);
    assert_eq!(fresh.first().map(|b| b.index), Some(1));
    let shift = start(&app);
    assert_eq!(frames(&fresh, shift)[..n], frames(&first, 0)[..n], "after finishing");
}

#[test]
fn a_changed_segmenter_applies_and_a_bad_one_is_kept_with_its_error() {
    let mut app = headless_app();
    let (e, _) = spawn_known(&mut app, "test_mocapbank.bvh", Segmenter::window_seconds(2.0), false);
    wait_spawned(&mut app, e);
    run_frames(&mut app, e, 30);
    let old_joint = app.world().get::<bevy_mocap_seg::plugin::SkeletonJoints>(e).unwrap().joints[0];
    // a new window: the clip is spawned again, segmented with it
    app.world_mut().entity_mut(e).insert(Segmenter::window_seconds(1.0));
    wait_spawned(&mut app, e);
    let segs = app.world().get::<Segments>(e).unwrap();
    assert_eq!(segs.levels[0].params.n_nov, 30);
    assert_eq!(
        segs.levels[0].boundaries.iter().map(|b| b.frame).collect::<Vec<_>>(),
        core_boundaries("test_mocapbank.bvh", 1.0, Mode::Offline)
    );
    assert!(app.world().get_entity(old_joint).is_err(), "the old skeleton is gone");
    // an impossible window: the error is recorded, the user's component stays
    app.world_mut().entity_mut(e).insert(Segmenter::window_seconds(-1.0));
    for _ in 0..5 {
        app.update();
    }
    assert!(app.world().get::<Segmenter>(e).is_some());
    let err = app.world().get::<bevy_mocap_seg::plugin::SegmenterError>(e).expect("an error recorded");
    assert!(err.0.contains("window must be a positive number"), "{}", err.0);
    assert!(app.world().get::<Segments>(e).is_none() && app.world().get::<LiveSegmentation>(e).is_none());
    // fixed again: segmentation resumes
    app.world_mut().entity_mut(e).insert(Segmenter::window_seconds(2.0));
    wait_spawned(&mut app, e);
    assert!(app.world().get::<bevy_mocap_seg::plugin::SegmenterError>(e).is_none());
    assert!(app.world().get::<Segments>(e).is_some_and(|s| s.known_clip));
}

#[test]
fn a_despawned_joint_of_a_motion_clip_is_spawned_again() {
    // a clip known in advance and one segmented live: each notices on its own road
    for live in [false, true] {
        let mut app = headless_app();
        let spawner = if live { spawn } else { spawn_known };
        let (e, _) = spawner(&mut app, "test_mocapbank.bvh", Segmenter::window_seconds(2.0), false);
        wait_spawned(&mut app, e);
        run_frames(&mut app, e, 10);
        let joints = app.world().get::<bevy_mocap_seg::plugin::SkeletonJoints>(e).unwrap().joints.clone();
        app.world_mut().entity_mut(*joints.last().unwrap()).despawn();
        app.update();
        wait_spawned(&mut app, e);
        let now = app.world().get::<bevy_mocap_seg::plugin::SkeletonJoints>(e).unwrap().joints.clone();
        assert_eq!(now.len(), joints.len());
        assert!(now.iter().all(|j| !joints.contains(j)), "live {live}: a new skeleton");
        assert!(now.iter().all(|&j| app.world().get_entity(j).is_ok()));
        run_frames(&mut app, e, 90);
        if live {
            assert!(app.world().get::<LiveSegmentation>(e).unwrap().frames() >= 85);
        } else {
            let clock = *app.world().get::<ClipClock>(e).unwrap();
            let t = clock.clip_time(app.world().get::<AnimationPlayer>(e).unwrap()).unwrap();
            assert!(t > 2.5, "playing again from the start: {t}");
        }
    }
}

/// For three clips known in advance, played through once: the boundary events are the
/// markers, one for one, and both are the clip's analysis (the offline run of the core), with
/// no event of a second, live run.
#[test]
fn a_known_clips_markers_and_boundary_events_are_one_list() {
    let Some(data) = common::shared_data("plugin_markers_events") else { return };
    for file in ["bvh/test_mocapbank.bvh", "cmu/86_01.amc", "mendoza/man_heaven_six.tsv"] {
        let mut app = headless_app_at(&data);
        let (e, handle) = spawn_known(&mut app, file, Segmenter::window_seconds(2.0), true);
        wait_spawned(&mut app, e);
        let duration = app.world().resource::<Assets<MotionAsset>>().get(&handle).unwrap().duration as f64;
        for _ in 0..(duration * FPS) as usize + 10 {
            app.update();
        }
        let track = app.world().get::<Segments>(e).unwrap().levels[0].clone();
        let clip = load(&data.join(file), &LoadOptions::default()).unwrap();
        let opts = AnalysisOptions { levels: vec![SegmentOptions::window_seconds(2.0)], ..Default::default() };
        let core: Vec<usize> = analyze(&clip, &opts).unwrap().levels[0].boundaries.iter().map(|b| b.frame).collect();
        assert_eq!(track.boundaries.iter().map(|b| b.frame).collect::<Vec<_>>(), core, "{file}");
        let seen = app.world().resource::<Seen>();
        let markers = seen.markers.get(&e).cloned().unwrap_or_default();
        let events = seen.boundaries.get(&e).cloned().unwrap_or_default();
        // every boundary inside the clip fires once (one on the very last frame may not)
        let inside = track.boundaries.iter().filter(|b| b.time < duration - 1e-3).count();
        assert!(inside >= 2 && markers.len() >= inside, "{file}: {} markers of {inside}", markers.len());
        assert_eq!(markers.len(), events.len(), "{file}");
        for (k, (m, b)) in markers.iter().zip(&events).enumerate() {
            let want = &track.boundaries[k];
            assert_eq!((m.level, m.index, b.level, b.index), (0, k + 1, 0, k + 1), "{file}");
            assert_eq!((m.time, m.scale), (want.time as f32, want.scale as f32), "{file}");
            // the marker says what the segment it starts is as locomotion
            assert!(m.locomotion.is_some(), "{file}");
            assert_eq!(m.locomotion, track.segments[k + 1].locomotion, "{file}");
            assert_eq!((b.frame, b.time, b.novelty, b.strength), (want.frame, want.time, want.novelty, want.strength));
            assert_eq!((b.state, b.entity), (BoundaryState::Confirmed, e), "{file}");
        }
    }
}

/// A known clip fires one [`Footstep`] per Foot Strike of its foot contacts, at its time and
/// on its side, as playback crosses it.
#[test]
fn a_known_clip_fires_its_footsteps() {
    let mut app = headless_app();
    app.init_resource::<Steps>().add_observer(|f: On<Footstep>, mut steps: ResMut<Steps>| steps.0.push(*f.event()));
    let (e, handle) = spawn_known(&mut app, "86_01.amc", Segmenter::default(), true);
    wait_spawned(&mut app, e);
    let duration = app.world().resource::<Assets<MotionAsset>>().get(&handle).unwrap().duration as f64;
    for _ in 0..(duration * FPS) as usize + 10 {
        app.update();
    }
    let clip = load(&common::asset("86_01.amc"), &LoadOptions::default()).unwrap();
    let feet = bevy_mocap_seg::analysis::feet::foot_contacts(&clip, None, &Default::default()).unwrap();
    let strikes: Vec<_> = feet
        .events
        .iter()
        .filter(|e| e.kind == bevy_mocap_seg::method::contacts::FootEventKind::Strike && e.time < duration - 1e-3)
        .collect();
    let steps = &app.world().resource::<Steps>().0;
    assert!(strikes.len() >= 10, "{} strikes", strikes.len());
    assert_eq!(steps.len(), strikes.len());
    for (s, want) in steps.iter().zip(&strikes) {
        assert_eq!((s.side, s.time), (want.side, want.time as f32));
    }
}

/// The footsteps a test saw.
#[derive(Resource, Default)]
struct Steps(Vec<Footstep>);

/// The bundled take at 30 fps as CSV rows (times and positions at full precision, so the
/// stream reads exactly these values), and its online boundaries as a CSV file.
fn stream_csv_and_file_boundaries(window: f64) -> (String, Vec<usize>, Vec<String>, Vec<f64>) {
    let clip = load(&common::asset("86_01.amc"), &LoadOptions::default()).unwrap().try_resampled(FPS).unwrap();
    let mut text = String::from("time");
    for n in &clip.names {
        text.push_str(&format!(",{n}.x,{n}.y,{n}.z"));
    }
    text.push('\n');
    for f in 0..clip.frames {
        text.push_str(&format!("{}", f as f64 / FPS));
        for v in clip.frame(f) {
            text.push_str(&format!(",{v}"));
        }
        text.push('\n');
    }
    let dir = std::env::temp_dir().join(format!("mocap-seg-plugin-stream-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("take.csv");
    std::fs::write(&path, &text).unwrap();
    let file = load(&path, &LoadOptions::default()).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    let mut opts = AnalysisOptions { mode: Mode::Online, ..AnalysisOptions::default() };
    opts.levels = vec![SegmentOptions::window_seconds(window)];
    let want = analyze(&file, &opts).unwrap().levels[0].boundaries.iter().map(|b| b.frame).collect();
    (text, want, clip.names.clone(), clip.frame(clip.frames - 1).to_vec())
}

/// Updates (with short sleeps: the stream thread works meanwhile) until `done`, at most a minute.
fn update_until(app: &mut App, mut done: impl FnMut(&App) -> bool) {
    let start = std::time::Instant::now();
    while !done(app) {
        assert!(start.elapsed().as_secs() < 60, "timed out");
        app.update();
        std::thread::sleep(Duration::from_millis(1));
    }
}

/// The performer entity of `stream` with this id.
fn performer_of(app: &mut App, stream: Entity, id: usize) -> Option<Entity> {
    use bevy_mocap_seg::plugin::Performer;
    let mut q = app.world_mut().query::<(Entity, &Performer, &ChildOf)>();
    q.iter(app.world()).find(|(_, p, c)| p.id == id && c.parent() == stream).map(|(e, _, _)| e)
}

#[test]
fn a_socket_stream_drives_a_skeleton_per_performer_and_gives_the_files_online_boundaries() {
    use bevy_mocap_seg::plugin::{MotionStream, Performer, SkeletonJoints, StreamStatus};
    use std::io::Write;
    let (csv, want, names, last) = stream_csv_and_file_boundaries(4.0);
    assert!(want.len() > 3);
    let mut app = headless_app();
    // placed away from the origin: the performers and their joints are its children
    let origin = Vec3::new(2.0, 0.0, -1.0);
    let listen = app
        .world_mut()
        .spawn((
            MotionStream::listen("127.0.0.1:0"),
            Segmenter::window_seconds(4.0),
            Transform::from_translation(origin),
        ))
        .id();
    // a server the plugin connects to
    let server = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let connect = app
        .world_mut()
        .spawn((MotionStream::connect(server.local_addr().unwrap().to_string()), Segmenter::window_seconds(4.0)))
        .id();
    let status = |app: &App, e: Entity| app.world().get::<StreamStatus>(e).cloned().unwrap_or_default();
    update_until(&mut app, |app| status(app, listen).local_addr.is_some());
    let addr = status(&app, listen).local_addr.unwrap();
    let sender = {
        let csv = csv.clone();
        std::thread::spawn(move || {
            let (mut conn, _) = server.accept().unwrap();
            conn.write_all(csv.as_bytes()).unwrap();
        })
    };
    // with a garbage line: reported, and the boundaries stay
    let mut lines: Vec<&str> = csv.lines().collect();
    lines.insert(30, "not,a,row");
    let sent = lines.join("\n") + "\n";
    // one connection, then another after it, then two at once: each a performer of its own
    for (round, ids) in [(1, vec![1]), (2, vec![2]), (3, vec![3, 4])] {
        let socks: Vec<_> = ids.iter().map(|_| std::net::TcpStream::connect(addr).unwrap()).collect();
        for mut s in socks {
            s.write_all(sent.as_bytes()).unwrap();
        }
        update_until(&mut app, |app| status(app, listen).ended == *ids.last().unwrap());
        for &id in &ids {
            let p = performer_of(&mut app, listen, id).unwrap_or_else(|| panic!("performer {id}"));
            let seen = app.world().resource::<Seen>().boundaries.get(&p).cloned().unwrap_or_default();
            assert_eq!(seen.iter().map(|b| b.frame).collect::<Vec<_>>(), want, "round {round}, performer {id}");
            assert!(seen.iter().enumerate().all(|(k, b)| b.index == k + 1));
            // its live track holds its boundaries, and its colour follows them
            let segs = app.world().get::<Segments>(p).unwrap();
            assert_eq!(segs.levels[0].boundaries.iter().map(|b| b.frame).collect::<Vec<_>>(), want);
            assert_eq!(app.world().get::<CurrentSegment>(p).unwrap().index, want.len());
            let perf = app.world().get::<Performer>(p).unwrap();
            assert_eq!((perf.faults, perf.connected), (1, false), "one garbage line each: {perf:?}");
            assert_eq!(perf.ended.as_deref(), Some("closed by the peer"));
        }
        // the performers that had ended made room when the next one came
        if round > 1 {
            assert!(performer_of(&mut app, listen, ids[0] - 1).is_none(), "round {round}");
        }
        assert_eq!(status(&app, listen).faults, *ids.last().unwrap());
    }
    // each skeleton: one joint per point, named, at the last frame's positions in the world
    app.update();
    for id in [3, 4] {
        let p = performer_of(&mut app, listen, id).unwrap();
        let sk = app.world().get::<SkeletonJoints>(p).unwrap().clone();
        assert_eq!(sk.names, names);
        for (k, &j) in sk.joints.iter().enumerate() {
            let t = app.world().get::<GlobalTransform>(j).unwrap().translation();
            let want = origin + Vec3::new(last[3 * k] as f32, last[3 * k + 1] as f32, last[3 * k + 2] as f32);
            assert!((t - want).length() < 1e-5, "performer {id}, joint {k}: {t} vs {want}");
        }
    }
    // the connecting one got the same boundaries from its server
    sender.join().unwrap();
    update_until(&mut app, |app| status(app, connect).ended == 1);
    let p = performer_of(&mut app, connect, 1).unwrap();
    let seen = app.world().resource::<Seen>().boundaries.get(&p).cloned().unwrap_or_default();
    assert_eq!(seen.iter().map(|b| b.frame).collect::<Vec<_>>(), want);
    // despawning the entity stops its threads: the port is free again
    app.world_mut().despawn(listen);
    app.update();
    let start = std::time::Instant::now();
    while std::net::TcpListener::bind(addr).is_err() {
        assert!(start.elapsed().as_secs() < 10, "the stream thread kept its port");
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// VMC from python-osc (the independent sender of tests/osc.rs) drives a performer whose
/// boundaries are those of the frames it sent, read as a file.
#[test]
fn a_vmc_sender_is_a_performer_with_the_boundaries_of_its_frames() {
    use bevy_mocap_seg::plugin::{MotionStream, Performer, SkeletonJoints, StreamStatus};
    if !common::python_osc_or_skip("plugin vmc") {
        return;
    }
    let mut app = headless_app();
    let mut ms = MotionStream::vmc("127.0.0.1:0");
    ms.limits.idle = Duration::from_secs(1);
    let stream = app.world_mut().spawn((ms, Segmenter::window_seconds(4.0))).id();
    let status = |app: &App| app.world().get::<StreamStatus>(stream).cloned().unwrap_or_default();
    update_until(&mut app, |app| status(app).local_addr.is_some());
    let port = status(&app).local_addr.unwrap().port().to_string();
    let dir = std::env::temp_dir().join(format!("mocap-seg-plugin-vmc-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let sent = dir.join("sent.bvh");
    let mut sender = common::vmc_sender(&port, &sent, &["--pace", "0.001"]).spawn().unwrap();
    // the app updates meanwhile, as a game does
    update_until(&mut app, |app| status(app).ended == 1);
    assert!(sender.wait().unwrap().success());
    let p = performer_of(&mut app, stream, 1).unwrap();
    let perf = app.world().get::<Performer>(p).unwrap().clone();
    assert_eq!((perf.frames, perf.faults), (455, 0), "{perf:?}");
    let names = &app.world().get::<SkeletonJoints>(p).unwrap().names;
    assert_eq!(names.len(), 19);
    assert!(names.iter().any(|n| n == "LeftUpperLeg"));
    let file = load(&sent, &LoadOptions::default()).unwrap();
    let mut opts = AnalysisOptions { mode: Mode::Online, ..AnalysisOptions::default() };
    opts.levels = vec![SegmentOptions::window_seconds(4.0)];
    let want: Vec<usize> = analyze(&file, &opts).unwrap().levels[0].boundaries.iter().map(|b| b.frame).collect();
    let seen = app.world().resource::<Seen>().boundaries.get(&p).cloned().unwrap_or_default();
    assert!(!want.is_empty());
    assert_eq!(seen.iter().map(|b| b.frame).collect::<Vec<_>>(), want);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// FBX takes and C3D captures load as motion assets like BVH: every C3D sample as its
/// markers (parentless joints), both Mixamo FBX takes as their skeletons, all spawned and
/// segmented live; the FBX's hips follow the file.
#[test]
fn every_format_loads_as_an_asset_spawns_and_segments() {
    let Some(data) = common::shared_data("plugin_formats") else { return };
    let mut files: Vec<String> = std::fs::read_dir(data.join("c3d"))
        .unwrap()
        .map(|e| format!("c3d/{}", e.unwrap().file_name().to_string_lossy()))
        .collect();
    files.extend(["mendoza/man_heaven_six.tsv", "cmu/86_09.amc", "bvh/test_mocapbank.bvh"].map(String::from));
    if cfg!(feature = "fbx") {
        files.extend(["fbx/samba_dancing.fbx".to_string(), "fbx/breakdance_1990.fbx".to_string()]);
    }
    files.sort();
    assert!(files.len() >= 12, "{files:?}");
    for file in &files {
        let file = file.as_str();
        // the asset loader and the CLI read through one reader: the same skeleton
        let read = bevy_mocap_seg::motion::Motion::read(&data.join(file), &LoadOptions::default()).unwrap();
        let points = read.clip().points();
        let mut app = headless_app_at(&data);
        let (e, handle) = spawn(&mut app, file, Segmenter::window_seconds(1.0), true);
        wait_spawned(&mut app, e);
        let asset = app.world().resource::<Assets<MotionAsset>>().get(&handle).unwrap();
        assert_eq!(asset.skeleton.points(), points, "{file}");
        assert_eq!(asset.skeleton, read.posed(), "{file}: the asset's skeleton is the reader's");
        let skeleton = asset.skeleton.clone();
        for _ in 0..40 {
            app.update();
        }
        let live = app.world().get::<LiveSegmentation>(e).unwrap().frames();
        assert!(live >= 30, "{file}: {live} frames segmented");
        if file.ends_with(".fbx") {
            // the hips joint entity is where the file puts the hips at the player's time
            let hips = skeleton.names.iter().position(|n| n == "mixamorig:Hips").unwrap();
            let mut q = app.world_mut().query::<(&Name, &GlobalTransform)>();
            let (_, g) = q.iter(app.world()).find(|(n, _)| n.as_str() == "mixamorig:Hips").unwrap();
            let p = g.translation().as_dvec3();
            let best = (0..skeleton.frames)
                .map(|f| (skeleton.positions[f * skeleton.points() + hips] - p).length())
                .fold(f64::MAX, f64::min);
            assert!(best < 0.01, "{file}: the hips entity at {p} is on no frame of the take ({best} m off)");
        }
    }
}

/// Every public component, resource and event is registered for reflection, so inspectors
/// (bevy-inspector-egui) list and edit them: a `Segmenter` field read and written through the
/// registry changes the component.
#[test]
fn the_plugin_types_are_reflected_for_inspectors() {
    use bevy::ecs::reflect::{ReflectComponent, ReflectResource};
    use bevy::reflect::GetPath;
    let mut app = headless_app();
    let registry = app.world().resource::<AppTypeRegistry>().clone();
    let reg = registry.read();
    let components = [
        std::any::type_name::<Segmenter>(),
        std::any::type_name::<CurrentSegment>(),
        std::any::type_name::<Segments>(),
        std::any::type_name::<bevy_mocap_seg::plugin::SkeletonJoints>(),
        std::any::type_name::<MotionClipRoot>(),
        std::any::type_name::<LiveSegmentation>(),
        std::any::type_name::<bevy_mocap_seg::plugin::MotionStream>(),
        std::any::type_name::<bevy_mocap_seg::plugin::StreamStatus>(),
    ];
    for name in components {
        let r = reg.get_with_type_path(name).unwrap_or_else(|| panic!("{name} is not registered"));
        assert!(r.data::<ReflectComponent>().is_some(), "{name} is not reflected as a component");
    }
    assert!(
        reg.get(std::any::TypeId::of::<bevy_mocap_seg::plugin::MocapSegSettings>())
            .unwrap()
            .data::<ReflectResource>()
            .is_some()
    );
    for t in [std::any::TypeId::of::<SegmentBoundary>(), std::any::TypeId::of::<SegmentMarker>()] {
        assert!(reg.get(t).is_some(), "an event type is not registered");
    }
    let reflect_segmenter =
        reg.get(std::any::TypeId::of::<Segmenter>()).unwrap().data::<ReflectComponent>().unwrap().clone();
    drop(reg);
    let e = app.world_mut().spawn(Segmenter::window_seconds(4.0)).id();
    {
        let mut entity = app.world_mut().entity_mut(e);
        let mut r = reflect_segmenter.reflect_mut(&mut entity).unwrap();
        assert_eq!(*r.path::<f64>("options.fps").unwrap(), 30.0);
        *r.path_mut::<f64>("options.fps").unwrap() = 60.0;
        *r.path_mut::<f64>("options.kinds.factor").unwrap() = 2.0;
    }
    let seg = app.world().get::<Segmenter>(e).unwrap();
    assert_eq!((seg.options.fps, seg.options.kinds.factor), (60.0, 2.0));
}
