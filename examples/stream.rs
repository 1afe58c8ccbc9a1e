//! A skeleton driven by a live stream and segmented as the frames arrive. The example starts
//! its own sender: a thread that serves the bundled BVH take over TCP in real time (the
//! hierarchy, then a frame line per frame time), the way a mocap server would; the plugin's
//! `MotionStream` connects to it, spawns a performer with its skeleton and segments it.
//!
//! ```text
//! cargo run --release --example stream
//! ```

#[path = "shared/screenshot.rs"]
mod screenshot;

use bevy::prelude::*;
use bevy_egui::{EguiContexts, EguiPlugin, EguiPrimaryContextPass, egui};
use bevy_mocap_seg::prelude::*;
use std::io::Write;
use std::net::TcpListener;

#[derive(Resource)]
struct Source(Entity);

fn main() -> AppExit {
    let take = format!("{}/assets/test_mocapbank.bvh", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&take).expect("the bundled BVH take");
    let server = TcpListener::bind("127.0.0.1:0").expect("a local port");
    let addr = server.local_addr().expect("its address");
    std::thread::spawn(move || {
        // serve the take to whoever connects, in real time: the HIERARCHY and the MOTION
        // header at once, then one frame line per frame time, as a BVH-streaming server does
        let (head, motion) = text.split_at(text.find("MOTION").expect("a MOTION section"));
        let mut lines = motion.lines();
        let header: Vec<&str> = lines.by_ref().take(3).collect();
        let frame_time: f64 = header[2].split(':').nth(1).and_then(|t| t.trim().parse().ok()).unwrap_or(1.0 / 30.0);
        let frames: Vec<&str> = lines.filter(|l| !l.trim().is_empty()).collect();
        for conn in server.incoming().flatten() {
            let mut conn = std::io::BufWriter::new(conn);
            if writeln!(conn, "{head}{}", header.join("\n")).is_err() {
                continue;
            }
            for f in &frames {
                if writeln!(conn, "{f}").and_then(|_| conn.flush()).is_err() {
                    break;
                }
                std::thread::sleep(std::time::Duration::from_secs_f64(frame_time));
            }
        }
    });
    let mut app = App::new();
    app.add_plugins((DefaultPlugins, EguiPlugin::default(), MocapSegPlugin, screenshot::ScreenshotPlugin));
    let avatar = app.world_mut().spawn((MotionStream::connect(addr.to_string()), Segmenter::window_seconds(4.0))).id();
    app.insert_resource(Source(avatar))
        .add_systems(Startup, |mut commands: Commands| {
            commands.spawn((
                Camera3d::default(),
                Transform::from_xyz(0.0, 2.5, 7.0).looking_at(Vec3::new(0.0, 0.9, 0.0), Vec3::Y),
            ));
            commands.spawn((
                DirectionalLight::default(),
                Transform::from_xyz(3.0, 6.0, 3.0).looking_at(Vec3::ZERO, Vec3::Y),
            ));
        })
        .add_systems(Update, follow)
        .add_systems(EguiPrimaryContextPass, panel)
        .add_observer(|b: On<SegmentBoundary>| info!("live boundary at {:.2} s", b.time));
    app.run()
}

/// The camera frames the performer's skeleton, whatever its units (this take is in
/// centimetres).
fn follow(
    joints: Query<&bevy_mocap_seg::plugin::SkeletonJoints, With<Performer>>,
    globals: Query<&GlobalTransform>,
    mut cams: Query<&mut Transform, With<Camera3d>>,
) {
    let Some(sk) = joints.iter().next() else { return };
    let p: Vec<Vec3> = sk.joints.iter().filter_map(|&j| globals.get(j).ok()).map(|g| g.translation()).collect();
    if p.is_empty() {
        return;
    }
    let centre = p.iter().sum::<Vec3>() / p.len() as f32;
    let (lo, hi) = p.iter().fold((f32::MAX, f32::MIN), |(lo, hi), v| (lo.min(v.y), hi.max(v.y)));
    let h = (hi - lo).max(1e-3);
    for mut cam in &mut cams {
        *cam = Transform::from_translation(centre + Vec3::new(0.0, 0.4 * h, 2.8 * h)).looking_at(centre, Vec3::Y);
    }
}

fn panel(
    mut contexts: EguiContexts,
    source: Res<Source>,
    status: Query<&StreamStatus>,
    performer: Query<&CurrentSegment, With<Performer>>,
) -> Result {
    let ctx = contexts.ctx_mut()?;
    let Ok(status) = status.get(source.0) else { return Ok(()) };
    let current = performer.iter().next().copied().unwrap_or_default();
    let [r, g, b] = current.srgb();
    egui::Window::new("stream").default_pos([12.0, 12.0]).resizable(false).show(ctx, |ui| {
        ui.label(if status.connected { "connected" } else { "connecting" });
        ui.label(format!("{} frames, {} faults", status.frames, status.faults));
        ui.horizontal(|ui| {
            ui.colored_label(egui::Color32::from_rgb(r, g, b), "■");
            ui.label(format!("segment {}", current.index + 1));
        });
    });
    Ok(())
}
