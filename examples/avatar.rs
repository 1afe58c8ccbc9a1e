//! A window with a take playing (the bundled CMU clip, or any BVH, AMC, FBX or C3D file given),
//! its skeleton coloured live by the current segment, every boundary logged, and a panel with
//! the current segment. The README's plugin example, complete with camera and light.
//!
//! ```text
//! cargo run --release --example avatar -- [FILE]
//! ```

#[path = "shared/screenshot.rs"]
mod screenshot;

use bevy::asset::UnapprovedPathMode;
use bevy::prelude::*;
use bevy_egui::{EguiContexts, EguiPlugin, EguiPrimaryContextPass, egui};
use bevy_mocap_seg::plugin::SkeletonJoints;
use bevy_mocap_seg::prelude::*;

/// The avatar entity.
#[derive(Resource)]
struct Avatar(Entity);

fn main() -> AppExit {
    let file = std::env::args().nth(1).unwrap_or_else(|| format!("{}/assets/86_01.amc", env!("CARGO_MANIFEST_DIR")));
    let mut app = App::new();
    app.add_plugins((
        DefaultPlugins.set(AssetPlugin { unapproved_path_mode: UnapprovedPathMode::Allow, ..default() }),
        EguiPlugin::default(),
        MocapSegPlugin,
        screenshot::ScreenshotPlugin,
    ));
    let clip = app.world().resource::<AssetServer>().load::<MotionAsset>(std::path::PathBuf::from(file));
    let avatar = app.world_mut().spawn((MotionClipRoot(clip), Segmenter::default())).id();
    app.insert_resource(Avatar(avatar))
        .add_systems(Startup, setup)
        .add_systems(Update, follow)
        .add_systems(EguiPrimaryContextPass, panel)
        .add_observer(|b: On<SegmentBoundary>| {
            info!("segment {} starts at {:.2} s (strength {:.2})", b.index + 1, b.time, b.strength)
        });
    app.run()
}

fn setup(mut commands: Commands) {
    commands
        .spawn((Camera3d::default(), Transform::from_xyz(0.0, 1.6, 4.5).looking_at(Vec3::new(0.0, 0.9, 0.0), Vec3::Y)));
    commands.spawn((
        DirectionalLight { illuminance: 8000.0, ..default() },
        Transform::from_xyz(3.0, 6.0, 3.0).looking_at(Vec3::ZERO, Vec3::Y),
    ));
}

/// The camera keeps its offset from the skeleton's centre.
fn follow(
    avatar: Res<Avatar>,
    joints: Query<&SkeletonJoints>,
    globals: Query<&GlobalTransform>,
    mut cams: Query<&mut Transform, With<Camera3d>>,
) {
    let Ok(sk) = joints.get(avatar.0) else { return };
    let points: Vec<Vec3> = sk.joints.iter().filter_map(|&j| globals.get(j).ok()).map(|g| g.translation()).collect();
    if points.is_empty() {
        return;
    }
    let centre = points.iter().sum::<Vec3>() / points.len() as f32;
    for mut cam in &mut cams {
        *cam = Transform::from_translation(centre + Vec3::new(0.0, 0.7, 4.5)).looking_at(centre, Vec3::Y);
    }
}

fn panel(
    mut contexts: EguiContexts,
    avatar: Res<Avatar>,
    q: Query<(Option<&CurrentSegment>, Option<&Segments>)>,
) -> Result {
    let ctx = contexts.ctx_mut()?;
    let Ok((current, segments)) = q.get(avatar.0) else { return Ok(()) };
    let current = current.copied().unwrap_or_default();
    let [r, g, b] = current.srgb();
    let total = segments.and_then(|s| s.levels.first()).map_or(0, |l| l.segments.len());
    egui::Window::new("mocap-seg").default_pos([12.0, 12.0]).resizable(false).show(ctx, |ui| {
        ui.horizontal(|ui| {
            ui.colored_label(egui::Color32::from_rgb(r, g, b), "■");
            ui.label(format!("segment {} of {total}", current.index + 1));
        });
        if let Some(k) = current.kind {
            ui.label(format!("kind {k}"));
        }
    });
    Ok(())
}
