//! Plays a motion clip in a headless Bevy app (no window) at a fixed time step equal to the
//! analysis rate, segments it live with the plugin, and prints one JSON line per boundary
//! (`{"frame": N, "time": T, "novelty": V, "strength": S}`, analysis frames), then a summary line.
//!
//! ```text
//! cargo run --example headless_live -- [FILE.bvh|FILE.amc] [--window S] [--filter S] [--theta X]
//! ```
//! With the same flags, its boundaries are those of `mocap-seg segment FILE --mode online`.

use bevy::animation::AnimationPlugin;
use bevy::asset::{AssetPlugin, LoadState};
use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_mocap_seg::analysis::DEFAULT_FPS;
use bevy_mocap_seg::motion::resample::resampled_len;
use bevy_mocap_seg::plugin::{
    FinishSegmentation, LiveSegmentation, MocapSegPlugin, MotionAsset, MotionClipRoot, PlayOnce, SegmentBoundary,
    SegmentLive, Segmenter,
};
use bevy_mocap_seg::segment::{SegmentOptions, Width};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

/// Boundaries printed so far.
#[derive(Resource, Default)]
struct Found(usize);

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

fn run() -> Result<(), String> {
    let mut file = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/86_01.amc");
    let mut level = SegmentOptions::default();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = |name: &str| -> Result<f64, String> {
            let v = args.next().ok_or_else(|| format!("{name} needs a value"))?;
            v.parse().map_err(|_| format!("{name}: '{v}' is not a number"))
        };
        match a.as_str() {
            "--window" => level.window = Width::Seconds(value("--window")?),
            "--filter" => level.filter = Some(Width::Seconds(value("--filter")?)),
            "--theta" => level.theta = value("--theta")?,
            _ if a.starts_with("--") => return Err(format!("unknown option {a}")),
            _ => file = PathBuf::from(a),
        }
    }
    let file = file.canonicalize().map_err(|e| format!("{}: {e}", file.display()))?;
    let dir = file.parent().ok_or("no folder")?.to_path_buf();
    let name = file.file_name().ok_or("no file name")?.to_string_lossy().to_string();
    let segmenter = Segmenter::levels([level]);
    segmenter.params().map_err(|e| e.to_string())?;

    let mut app = App::new();
    app.add_plugins((
        MinimalPlugins,
        AssetPlugin { file_path: dir.to_string_lossy().to_string(), ..default() },
        TransformPlugin,
        AnimationPlugin,
        MocapSegPlugin,
    ))
    .insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_secs_f64(1.0 / DEFAULT_FPS)))
    .init_resource::<Found>()
    .add_observer(|b: On<SegmentBoundary>, mut found: ResMut<Found>| {
        found.0 += 1;
        println!(
            "{}",
            serde_json::json!({"frame": b.frame, "time": b.time, "novelty": b.novelty, "strength": b.strength})
        );
    });
    let handle: Handle<MotionAsset> = app.world().resource::<AssetServer>().load(name.clone());
    let entity = app.world_mut().spawn((MotionClipRoot(handle.clone()), segmenter, SegmentLive, PlayOnce)).id();

    let mut expected = None;
    for _ in 0..10_000_000 {
        app.update();
        let server = app.world().resource::<AssetServer>();
        if let Some(LoadState::Failed(e)) = server.get_load_state(&handle) {
            return Err(format!("{name}: {e}"));
        }
        if expected.is_none()
            && let Some(m) = app.world().resource::<Assets<MotionAsset>>().get(&handle)
        {
            let s = &m.skeleton;
            expected = Some(resampled_len(s.frames, s.fps, DEFAULT_FPS) as u64);
        }
        let fed = app.world().get::<LiveSegmentation>(entity).map(|l| l.frames());
        if let (Some(m), Some(fed)) = (expected, fed)
            && fed >= m
        {
            app.world_mut().trigger(FinishSegmentation { entity });
            app.update();
            break;
        }
    }
    let boundaries = app.world().resource::<Found>().0;
    println!(
        "{}",
        serde_json::json!({"summary": {"file": file.display().to_string(), "analysis_frames": expected, "boundaries": boundaries}})
    );
    Ok(())
}
