//! Single systems and helpers on a bare `World`: no app, no schedule, no assets (the
//! headless-app tests in `tests/plugin.rs` cover the plugin as a whole).

use super::components::{CurrentSegment, MocapSegSettings, SegmentBoundary, SegmentTrack, Segments};
use super::live::update_current_segment;
use crate::analysis::{Boundary, BoundaryState};
use crate::analysis::{boundary_info, segments_from};
use crate::palette::ColorBy;
use crate::segment::SegmentParams;
use bevy::ecs::system::RunSystemOnce;
use bevy::prelude::*;

/// A live track (no clip known in advance) with boundaries at these analysis frames and the
/// given kinds per segment.
fn live_track(frames: &[usize], kinds: &[Option<usize>]) -> Segments {
    let fps = 30.0;
    let mut segments = segments_from(frames, frames.last().map_or(1, |f| f + 1), fps);
    for (s, k) in segments.iter_mut().zip(kinds) {
        s.kind = *k;
    }
    Segments {
        known_clip: false,
        fps,
        levels: vec![SegmentTrack {
            params: SegmentParams::new(8, 0, 0.0).unwrap(),
            boundaries: frames.iter().map(|&f| boundary_info(f, 1.0, fps, fps, usize::MAX)).collect(),
            segments,
            curve: Vec::new(),
        }],
    }
}

#[test]
fn the_current_segment_of_a_live_track_is_its_count_of_boundaries_coloured_as_set() {
    let mut world = World::new();
    world.insert_resource(MocapSegSettings::default());
    let by_segment = world.spawn((CurrentSegment::default(), live_track(&[30, 90, 150], &[]))).id();
    world.run_system_once(update_current_segment).unwrap();
    // three boundaries: the fourth segment (index 3) is under way, drawn in colour 3
    assert_eq!(
        *world.get::<CurrentSegment>(by_segment).unwrap(),
        CurrentSegment { index: 3, kind: None, color_index: 3 }
    );

    // by kind: segment 2 of kind 7 is drawn in kind 7's colour
    world.resource_mut::<MocapSegSettings>().color_by = ColorBy::Kind;
    let by_kind = world.spawn((CurrentSegment::default(), live_track(&[30, 90], &[Some(4), Some(5), Some(7)]))).id();
    world.run_system_once(update_current_segment).unwrap();
    assert_eq!(
        *world.get::<CurrentSegment>(by_kind).unwrap(),
        CurrentSegment { index: 2, kind: Some(7), color_index: 7 }
    );
    // the first entity has no kinds: still coloured by its index
    assert_eq!(world.get::<CurrentSegment>(by_segment).unwrap().color_index, 3);
}

#[test]
fn an_emitted_boundary_is_recorded_on_a_live_track_once_confirmed() {
    let mut segments = live_track(&[], &[]);
    let b = |frame: usize, state| Boundary {
        state,
        strength: 0.8,
        scale: 8.0 / 30.0,
        ..boundary_info(frame, 0.5, 30.0, 30.0, usize::MAX)
    };
    let e = Entity::from_raw_u32(7).unwrap();
    let ev = SegmentBoundary::emit(e, 1, b(45, BoundaryState::Provisional), 30.0, Some(&mut segments));
    assert_eq!((ev.entity, ev.index, ev.frame, ev.time, ev.state), (e, 1, 45, 1.5, BoundaryState::Provisional));
    // a provisional boundary is announced, not recorded
    assert!(segments.levels[0].boundaries.is_empty());
    SegmentBoundary::emit(e, 1, b(45, BoundaryState::Confirmed), 30.0, Some(&mut segments));
    SegmentBoundary::emit(e, 2, b(120, BoundaryState::Confirmed), 30.0, Some(&mut segments));
    let track = &segments.levels[0];
    assert_eq!(track.boundaries.iter().map(|b| (b.frame, b.strength)).collect::<Vec<_>>(), [(45, 0.8), (120, 0.8)]);
    // segments 0..45, 45..120 and the open one from 120
    assert_eq!(
        track.segments.iter().map(|s| (s.start_frame, s.end_frame)).collect::<Vec<_>>(),
        [(0, 45), (45, 120), (120, 121)]
    );
}

#[test]
fn the_parts_of_the_group_stand_alone() {
    // (with every feature Bevy registers reflected types by itself: what a part does is
    // what tells whether it is there)
    let app_with = |group: bool| {
        let mut app = App::new();
        app.add_plugins((MinimalPlugins, AssetPlugin::default(), bevy::animation::AnimationPlugin));
        if group {
            app.add_plugins(super::MocapSegPlugin.build().disable::<super::StreamInputPlugin>());
        } else {
            app.add_plugins((super::SegmentationPlugin, super::StreamInputPlugin));
        }
        let stream =
            app.world_mut().spawn((super::MotionStream::listen("127.0.0.1:0"), super::Segmenter::default())).id();
        // (the socket is bound on the stream's own thread: a moment)
        for _ in 0..400 {
            app.update();
            if app.world().get::<super::StreamStatus>(stream).is_some_and(|s| s.local_addr.is_some()) {
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        let status = app.world().get::<super::StreamStatus>(stream).cloned();
        let registered =
            app.world().resource::<AppTypeRegistry>().read().get(std::any::TypeId::of::<super::Segmenter>()).is_some();
        (registered, status)
    };
    // the core without stream input: it runs, and a stream entity is left alone
    let (registered, status) = app_with(true);
    assert!(registered && status.is_none(), "{status:?}");
    // the stream input added on its own afterwards: the stream listens
    let (registered, status) = app_with(false);
    assert!(registered && status.is_some_and(|s| s.local_addr.is_some()));
}
