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
//! - [`MocapSegPlugin`]: the group of [`SegmentationPlugin`], [`StreamInputPlugin`] and
//!   (feature `render`) `DrawPlugin`;
//! - [`asset`]: the loader of every motion format but glTF, producing a [`MotionAsset`] and
//!   its `AnimationClip`;
//! - [`spawn`]: [`MotionClipRoot`] spawns the skeleton and plays it;
//! - [`live`]: the live segmenter system;
//! - [`stream`]: [`MotionStream`] drives and segments skeletons from the network, one [`Performer`] per connection or VMC sender;
//! - [`known`]: the segments of clips known in advance, their [`SegmentMarker`] events and
//!   the [`SegmentBoundary`] sent at each;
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
pub mod known;
pub mod library;
pub mod live;
pub mod loops;
pub mod spawn;
pub mod stream;
#[cfg(test)]
mod tests;

pub use asset::{MotionAsset, MotionAssetLoader, MotionLoaderSettings};
pub use components::{
    BoundaryState, ColorBy, CurrentSegment, FinishSegmentation, Footstep, Granularity, MocapSegSettings,
    SegmentBoundary, SegmentLive, SegmentMarker, SegmentTrack, Segmenter, Segments, SkeletonJoints,
};
pub use library::{LibraryClip, MotionLibrary, MotionLibraryLoader, PlayLibraryClip, PlayingLibraryClip};
pub use live::{LiveSegmentation, SEEK_GAP_SECONDS, SegmenterError};
pub use loops::{LoopMotion, LoopSearch, PlayLoop, RootMotion, SegmentLoop, SegmentLoops};
pub use spawn::{ClipClock, MotionClipRoot, MotionPlayback, PlayOnce};
pub use stream::{MotionStream, Performer, StreamSource, StreamStatus};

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

/// Everything: [`SegmentationPlugin`] (motion assets, playback, live segmentation, current
/// segments), [`StreamInputPlugin`] ([`MotionStream`] skeletons) and, with the `render`
/// feature, [`DrawPlugin`] (skeleton gizmos and avatar tints). An app that needs less adds
/// the parts it wants, or disables one: `MocapSegPlugin.build().disable::<StreamInputPlugin>()`.
#[derive(Default)]
pub struct MocapSegPlugin;

impl PluginGroup for MocapSegPlugin {
    fn build(self) -> bevy::app::PluginGroupBuilder {
        let group = bevy::app::PluginGroupBuilder::start::<Self>().add(SegmentationPlugin).add(StreamInputPlugin);
        #[cfg(feature = "render")]
        let group = group.add(DrawPlugin);
        group
    }
}

/// The core: the motion asset loader, the types (reflected for inspectors), the system sets,
/// clip spawning and playback, live segmentation and the current segment of each entity.
#[derive(Default)]
pub struct SegmentationPlugin;

impl Plugin for SegmentationPlugin {
    fn build(&self, app: &mut App) {
        app.init_asset::<MotionAsset>()
            .register_asset_loader(MotionAssetLoader)
            .init_asset::<MotionLibrary>()
            .register_asset_loader(MotionLibraryLoader)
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
            .register_type::<Footstep>()
            .register_type::<FinishSegmentation>()
            .register_type::<MocapSegSettings>()
            .register_type::<MotionClipRoot>()
            .register_type::<PlayOnce>()
            .register_type::<SegmentLive>()
            .register_type::<spawn::MotionPlayback>()
            .register_type::<spawn::ClipClock>()
            .register_type::<LiveSegmentation>()
            .register_type::<SegmenterError>()
            .register_type::<SegmentLoops>()
            .register_type::<PlayLoop>()
            .register_type::<RootMotion>()
            .add_systems(
                PostUpdate,
                loops::apply_root_motion.after(bevy::app::AnimationSystems).before(TransformSystems::Propagate),
            )
            .configure_sets(
                PostUpdate,
                (MocapSegSystems::Segment, MocapSegSystems::Present).chain().after(TransformSystems::Propagate),
            )
            .add_systems(
                Update,
                (
                    (spawn::forget_changed_clips, live::apply_changed_segmenters).chain(),
                    (
                        spawn::respawn_broken_clips,
                        spawn::start_motion_playback,
                        spawn::spawn_motion_clips,
                        loops::play_segment_loops,
                        library::play_library_clips,
                        live::find_skinned_joints,
                    )
                        .chain()
                        .in_set(SetupAfterStreams),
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
            .add_observer(live::on_finish_segmentation)
            .add_observer(known::boundary_at_marker);
    }
}

/// The part of [`MocapSegSystems::Setup`] that runs after the streams have moved their
/// skeletons (so a streamed skeleton's joints are found the frame it appears).
#[derive(SystemSet, Clone, Copy, Debug, PartialEq, Eq, Hash)]
struct SetupAfterStreams;

/// [`MotionStream`]: skeletons driven and segmented from a socket, in
/// [`MocapSegSystems::Setup`] after changed segmenters apply and before playback starts.
#[derive(Default)]
pub struct StreamInputPlugin;

impl Plugin for StreamInputPlugin {
    fn build(&self, app: &mut App) {
        app.register_type::<MotionStream>()
            .register_type::<StreamStatus>()
            .register_type::<Performer>()
            .register_type::<stream::StreamWorker>()
            .add_systems(
                Update,
                (stream::start_motion_streams, ApplyDeferred, stream::drive_motion_streams)
                    .chain()
                    .after(live::apply_changed_segmenters)
                    .before(SetupAfterStreams)
                    .in_set(MocapSegSystems::Setup),
            );
    }
}

/// Skeleton gizmos (when the app has gizmos) and avatar tints by current segment, in
/// [`MocapSegSystems::Present`].
#[cfg(feature = "render")]
#[derive(Default)]
pub struct DrawPlugin;

#[cfg(feature = "render")]
impl Plugin for DrawPlugin {
    fn build(&self, app: &mut App) {
        app.register_type::<draw::TintedMaterial>();
    }

    fn finish(&self, app: &mut App) {
        use bevy::gizmos::{AppGizmoBuilder, GizmoPlugin};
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
}
