//! The Bevy plugin: segment animated skeletons while they play.
//!
//! ```no_run
//! use bevy::prelude::*;
//! use bevy_mocap_seg::plugin::{MocapSegPlugin, MotionClipRoot, SegmentBoundary, Segmenter};
//!
//! App::new()
//!     .add_plugins((DefaultPlugins, MocapSegPlugin))
//!     .add_systems(Startup, |mut commands: Commands, assets: Res<AssetServer>| {
//!         // a BVH or AMC clip loads as an asset and plays with Bevy's AnimationPlayer
//!         commands.spawn((MotionClipRoot(assets.load("86_01.amc")), Segmenter::window_seconds(4.0)));
//!     })
//!     .add_observer(|b: On<SegmentBoundary>| info!("segment {} starts at {:.2} s", b.index, b.time))
//!     .run();
//! ```
//!
//! - [`asset`]: `.bvh` / `.amc` loader producing a [`MotionAsset`] and its `AnimationClip`;
//! - [`spawn`]: [`MotionClipRoot`] spawns the skeleton and plays it;
//! - [`live`]: the live segmenter system;
//! - [`stream`]: [`MotionStream`] drives and segments a skeleton from a socket;
//! - [`markers`]: offline segments and [`SegmentMarker`] events of clips known in advance;
//! - [`components`]: the plain data types;
//! - `draw` (feature `render`): skeleton gizmos and avatar tinting.
//!
//! The plugin only wires systems; every system is a plain `pub fn`.

// Bevy systems take their queries and resources as parameters: long argument lists and
// nested query types are how they are written, not a smell here.
#![allow(clippy::type_complexity, clippy::too_many_arguments)]

pub mod asset;
pub mod components;
#[cfg(feature = "render")]
pub mod draw;
pub mod live;
pub mod markers;
pub mod spawn;
pub mod stream;

pub use asset::{MotionAsset, MotionAssetLoader, MotionLoaderSettings};
pub use components::{
    BoundaryState, ColorBy, CurrentSegment, FinishSegmentation, Granularity, MocapSegSettings, SegmentBoundary,
    SegmentMarker, SegmentTrack, Segmenter, Segments, SkeletonJoints,
};
pub use live::{LiveSegmentation, SEEK_GAP_SECONDS, SegmenterError};
pub use spawn::{ClipClock, MotionClipRoot, MotionPlayback, PlayOnce};
pub use stream::{MotionStream, StreamSource, StreamStatus};

use bevy::prelude::*;
use bevy::transform::TransformSystems;

/// The plugin's system sets, in the order they run.
#[derive(SystemSet, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum MocapSegSystems {
    /// `Update`: spawn motion clips, start playback and streams, move streamed skeletons,
    /// find skinned joints.
    Setup,
    /// `PostUpdate`, after transform propagation: sample joints and segment.
    Segment,
    /// `PostUpdate`, after [`MocapSegSystems::Segment`]: current segment, drawing, tinting.
    Present,
}

/// Adds the motion asset loader and the live segmentation systems (and, with the `render`
/// feature, skeleton drawing and avatar tinting when the app renders).
#[derive(Default)]
pub struct MocapSegPlugin;

impl Plugin for MocapSegPlugin {
    fn build(&self, app: &mut App) {
        app.init_asset::<MotionAsset>()
            .register_asset_loader(MotionAssetLoader)
            .add_message::<SegmentBoundary>()
            .init_resource::<MocapSegSettings>()
            .init_resource::<spawn::KnownClips>()
            // every public component, resource and event is reflected: inspectors
            // (bevy-inspector-egui) show and edit them
            .register_type::<Segmenter>()
            .register_type::<SkeletonJoints>()
            .register_type::<Segments>()
            .register_type::<CurrentSegment>()
            .register_type::<SegmentBoundary>()
            .register_type::<BoundaryState>()
            .register_type::<SegmentMarker>()
            .register_type::<FinishSegmentation>()
            .register_type::<MocapSegSettings>()
            .register_type::<MotionClipRoot>()
            .register_type::<PlayOnce>()
            .register_type::<spawn::MotionPlayback>()
            .register_type::<spawn::ClipClock>()
            .register_type::<LiveSegmentation>()
            .register_type::<SegmenterError>()
            .register_type::<MotionStream>()
            .register_type::<StreamStatus>()
            .register_type::<stream::StreamWorker>()
            .configure_sets(
                PostUpdate,
                (MocapSegSystems::Segment, MocapSegSystems::Present).chain().after(TransformSystems::Propagate),
            )
            .add_systems(
                Update,
                (
                    spawn::forget_changed_clips,
                    live::apply_changed_segmenters,
                    ApplyDeferred,
                    stream::start_motion_streams,
                    ApplyDeferred,
                    stream::drive_motion_streams,
                    spawn::start_motion_playback,
                    spawn::spawn_motion_clips,
                    live::find_skinned_joints,
                )
                    .chain()
                    .in_set(MocapSegSystems::Setup),
            )
            .add_systems(
                PostUpdate,
                (live::start_live_segmentation, ApplyDeferred, live::sample_live_segmentation)
                    .chain()
                    .in_set(MocapSegSystems::Segment),
            )
            .add_systems(PostUpdate, live::update_current_segment.in_set(MocapSegSystems::Present))
            .add_observer(live::on_finish_segmentation);
    }

    fn finish(&self, app: &mut App) {
        #[cfg(feature = "render")]
        {
            use bevy::gizmos::{AppGizmoBuilder, GizmoPlugin};
            app.register_type::<draw::TintedMaterial>();
            if app.is_plugin_added::<GizmoPlugin>() {
                app.init_gizmo_group::<draw::SkeletonGizmos>().add_systems(
                    PostUpdate,
                    draw::draw_skeletons.after(live::update_current_segment).in_set(MocapSegSystems::Present),
                );
            }
            app.add_systems(
                PostUpdate,
                draw::tint_avatars.after(live::update_current_segment).in_set(MocapSegSystems::Present),
            );
        }
        let _ = app;
    }
}
