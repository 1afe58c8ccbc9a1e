//! The README's plugin example, whole: the bundled take plays, its skeleton drawn in the
//! colour of its current segment, every boundary logged. `cargo run --example quickstart`
use bevy::prelude::*;
use bevy_mocap_seg::prelude::*;

fn main() {
    App::new()
        .add_plugins((DefaultPlugins, MocapSegPlugin))
        .add_systems(Startup, |mut commands: Commands, assets: Res<AssetServer>| {
            commands.spawn((Camera3d::default(), Transform::from_xyz(0.0, 1.6, 6.0).looking_at(Vec3::Y, Vec3::Y)));
            commands.spawn((
                DirectionalLight::default(),
                Transform::from_xyz(3.0, 6.0, 3.0).looking_at(Vec3::ZERO, Vec3::Y),
            ));
            // a BVH, AMC or FBX clip (or a C3D capture, its markers as joints) loads like a
            // glTF: skeleton entities + an AnimationClip; `assets/` holds the bundled take
            commands.spawn((MotionClipRoot(assets.load("86_01.amc")), Segmenter::default()));
        })
        // the clip's boundaries, sent as playback crosses each, on every loop (with
        // `SegmentLive` on the entity they are found live instead, half a window late)
        .add_observer(|b: On<SegmentBoundary>| info!("segment {} starts at {:.2} s", b.index, b.time))
        // the same boundaries as markers on the clip's timeline, fired by the AnimationPlayer
        .add_observer(|m: On<SegmentMarker>| info!("playback crossed boundary {}", m.index))
        .run();
}
