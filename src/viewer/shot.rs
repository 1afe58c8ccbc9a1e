//! Screenshot mode of the file viewer (`view --screenshot PNG --at SECONDS`): the clip posed
//! at the time asked, every render pipeline compiled and a few frames drawn, then the window
//! captured and one JSON line printed.

use super::{Viewer, loops, scene, tags};
use crate::plugin::{ClipClock, CurrentSegment, SkeletonJoints};
use bevy::prelude::*;
use bevy::render::view::screenshot::{Capturing, Screenshot, save_to_disk};
use scene::SolidParts;

/// Screenshot progress.
#[derive(Clone, Debug)]
pub(super) struct ShotState {
    pub(super) request: super::ScreenshotRequest,
    /// Frames since the avatar was posed at the requested time.
    pub(super) settled: u32,
    /// Frames since the capture was requested.
    pub(super) capturing: Option<u32>,
    /// Frames waited overall (for the timeout).
    pub(super) frames: u32,
}

/// Screenshot mode: once the clip is posed at the requested time and has rendered a few
/// frames, capture the window, print one JSON line and exit.
pub(super) fn screenshot_driver(
    mut commands: Commands,
    mut viewer: ResMut<Viewer>,
    avatars: Query<(&CurrentSegment, &ClipClock, Option<&SkeletonJoints>, Option<&SolidParts>)>,
    loops: Query<loops::LoopView>,
    capturing: Query<(), With<Capturing>>,
    ready: Res<scene::PipelinesReady>,
    mut exit: MessageWriter<AppExit>,
) {
    let v = &mut *viewer;
    let Some(shot) = v.shot.as_mut() else { return };
    shot.frames += 1;
    if shot.frames > 3000 {
        eprintln!("error: timed out before the screenshot could be taken");
        exit.write(AppExit::from_code(2));
        return;
    }
    if let Some(e) = &v.error
        && (v.loaded.is_none() || v.pending_open.is_none())
    {
        eprintln!("error: {e}");
        exit.write(AppExit::from_code(2));
        return;
    }
    let Some(loaded) = v.loaded.as_ref() else { return };
    let Ok((current, _, joints, parts)) = avatars.get(loaded.avatar) else { return };
    if joints.is_some() && parts.is_none() {
        return; // the solid body is not spawned yet
    }
    let at = shot.request.at.clamp(0.0, loaded.duration);
    if !ready.0 && shot.capturing.is_none() {
        shot.settled = 0; // the avatar may not be drawn yet: start settling again
        return;
    }
    if shot.settled == 0 {
        v.playing = false;
        v.seek = Some(at);
    }
    let looping = loops.get(loaded.avatar).ok().and_then(|l| loops::playing(&l, &loaded.analysis, at));
    if v.play_loop && looping.is_none() {
        shot.settled = 1; // sought already: the loop is found and starts playing first
        return;
    }
    shot.settled += 1;
    if let (Some((tag, kind)), Some(lib)) = (v.tag_request.take(), v.library.as_ref()) {
        v.message = Some(tags::tag_at(lib, &loaded.path, at, &tag, kind).unwrap_or_else(|e| e));
    }
    // a few frames with every pipeline compiled, for the pose, the colour and the render to
    // catch up
    if shot.settled < 12 {
        return;
    }
    match shot.capturing {
        None => {
            commands.spawn(Screenshot::primary_window()).observe(save_to_disk(shot.request.path.clone()));
            shot.capturing = Some(0);
        }
        Some(k) => {
            shot.capturing = Some(k + 1);
            let written = std::fs::metadata(&shot.request.path).is_ok_and(|m| m.len() > 0);
            if k > 2 && capturing.is_empty() && written {
                println!(
                    "{}",
                    serde_json::json!({
                        "screenshot": shot.request.path.display().to_string(),
                        "time": at,
                        "segment": current.index,
                        "segment_color": current.srgb(),
                        "loop": looping.flatten(),
                        "message": v.message,
                    })
                );
                exit.write(AppExit::Success);
            }
        }
    }
}
