//! A grid of skeletons playing the bundled CMU take, each with its own segmenter (and its own
//! colour as its segments change), the frame time shown: how the plugin holds up with a crowd.
//!
//! ```text
//! cargo run --release --example many -- [COUNT]      # default 25
//! ```

#[path = "shared/screenshot.rs"]
mod screenshot;

use bevy::diagnostic::{DiagnosticsStore, FrameTimeDiagnosticsPlugin};
use bevy::prelude::*;
use bevy_egui::{EguiContexts, EguiPlugin, EguiPrimaryContextPass, egui};
use bevy_mocap_seg::prelude::*;

fn main() -> AppExit {
    let count: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(25).clamp(1, 10_000);
    let mut app = App::new();
    app.add_plugins((
        DefaultPlugins.set(AssetPlugin { file_path: format!("{}/assets", env!("CARGO_MANIFEST_DIR")), ..default() }),
        FrameTimeDiagnosticsPlugin::default(),
        EguiPlugin::default(),
        MocapSegPlugin,
        screenshot::ScreenshotPlugin,
    ));
    let clip = app.world().resource::<AssetServer>().load::<MotionAsset>("86_01.amc");
    let side = (count as f32).sqrt().ceil() as usize;
    for k in 0..count {
        let (x, z) = ((k % side) as f32, (k / side) as f32);
        // the take walks about 4 m: 3 m apart, and each avatar with its own window length
        let window = 2.5 + (k % 5) as f64;
        app.world_mut().spawn((
            MotionClipRoot(clip.clone()),
            Segmenter::window_seconds(window),
            Transform::from_xyz(3.0 * x, 0.0, -3.0 * z),
        ));
    }
    let span = 3.0 * (side as f32 - 1.0);
    app.add_systems(Startup, move |mut commands: Commands| {
        let centre = Vec3::new(span / 2.0, 0.5, -span / 2.0);
        commands.spawn((
            Camera3d::default(),
            Transform::from_translation(centre + Vec3::new(0.0, 3.0 + 0.6 * span, 5.0 + 0.9 * span))
                .looking_at(centre, Vec3::Y),
        ));
        commands
            .spawn((DirectionalLight::default(), Transform::from_xyz(3.0, 8.0, 3.0).looking_at(Vec3::ZERO, Vec3::Y)));
    })
    .add_systems(
        EguiPrimaryContextPass,
        move |mut contexts: EguiContexts, diag: Res<DiagnosticsStore>| -> Result {
            let ms = diag.get(&FrameTimeDiagnosticsPlugin::FRAME_TIME).and_then(|d| d.smoothed()).unwrap_or(0.0);
            egui::Window::new("crowd").default_pos([12.0, 12.0]).resizable(false).show(contexts.ctx_mut()?, |ui| {
                ui.label(format!("{count} skeletons, each its own segmenter"));
                ui.label(format!("frame time {ms:.1} ms"));
            });
            Ok(())
        },
    );
    app.run()
}
