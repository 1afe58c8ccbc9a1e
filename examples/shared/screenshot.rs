//! Shared by the windowed examples: with `MOCAP_SEG_EXAMPLE_SCREENSHOT=PATH` set, the example
//! saves a screenshot of its window after `MOCAP_SEG_EXAMPLE_AFTER` seconds (default 3) and
//! exits: how CI runs them under Xvfb.

use bevy::prelude::*;
use bevy::render::view::screenshot::{Capturing, Screenshot, save_to_disk};
use std::path::PathBuf;

/// Adds the screenshot-and-exit driver when the environment asks for it.
pub struct ScreenshotPlugin;

#[derive(Resource)]
struct Shot {
    path: PathBuf,
    after: f32,
    frames: u32,
}

impl Plugin for ScreenshotPlugin {
    fn build(&self, app: &mut App) {
        let Some(path) = std::env::var_os("MOCAP_SEG_EXAMPLE_SCREENSHOT") else { return };
        let after = std::env::var("MOCAP_SEG_EXAMPLE_AFTER").ok().and_then(|s| s.parse().ok()).unwrap_or(3.0);
        let _ = std::fs::remove_file(&path);
        app.insert_resource(Shot { path: path.into(), after, frames: 0 }).add_systems(Last, drive);
    }
}

fn drive(
    time: Res<Time<Real>>,
    mut shot: ResMut<Shot>,
    mut commands: Commands,
    capturing: Query<(), With<Capturing>>,
    mut exit: MessageWriter<AppExit>,
) {
    if time.elapsed_secs() < shot.after {
        return;
    }
    shot.frames += 1;
    if shot.frames == 1 {
        commands.spawn(Screenshot::primary_window()).observe(save_to_disk(shot.path.clone()));
    } else if shot.frames > 3 && capturing.is_empty() && std::fs::metadata(&shot.path).is_ok_and(|m| m.len() > 0) {
        println!("screenshot {}", shot.path.display());
        exit.write(AppExit::Success);
    }
}
