//! Benchmark (not a test): N skeletons of 31 joints (the bundled CMU clip) playing and
//! segmented live at 30 fps in a headless app. Prints the mean wall time per frame.
//!
//! ```text
//! cargo run --release --example plugin_bench -- 1 100 1000
//! cargo run --release --example plugin_bench -- --animation-only 1 100 1000
//! ```
//! `--animation-only` plays the same skeletons without segmenters, for the difference.

use bevy::animation::AnimationPlugin;
use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_mocap_seg::plugin::{
    LiveSegmentation, MocapSegPlugin, MotionAsset, MotionClipRoot, MotionPlayback, Segmenter,
};
use std::time::{Duration, Instant};

fn main() {
    let segment = !std::env::args().any(|a| a == "--animation-only");
    let counts: Vec<usize> = std::env::args().skip(1).filter_map(|a| a.parse().ok()).collect();
    let counts = if counts.is_empty() { vec![1, 100, 1000] } else { counts };
    println!("{:>6} {:>14} {:>16} {:>14}", "N", "ms per frame", "us per skeleton", "frames timed");
    for n in counts {
        let (ms, frames) = run(n, segment);
        println!("{n:>6} {ms:>14.3} {:>16.1} {frames:>14}", ms * 1000.0 / n as f64);
    }
}

fn run(n: usize, segment: bool) -> (f64, usize) {
    let mut app = App::new();
    app.add_plugins((
        MinimalPlugins,
        AssetPlugin { file_path: concat!(env!("CARGO_MANIFEST_DIR"), "/assets").to_string(), ..default() },
        TransformPlugin,
        AnimationPlugin,
        MocapSegPlugin,
    ))
    .insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_secs_f64(1.0 / 30.0)));
    app.finish();
    app.cleanup();
    let handle: Handle<MotionAsset> = app.world().resource::<AssetServer>().load("86_01.amc");
    for i in 0..n {
        let mut e = app.world_mut().spawn((MotionClipRoot(handle.clone()), Transform::from_xyz(i as f32, 0.0, 0.0)));
        if segment {
            e.insert(Segmenter::default());
        }
    }
    // load, spawn, and let every segmenter start
    let start = Instant::now();
    loop {
        app.update();
        let ready = if segment {
            app.world_mut().query::<&LiveSegmentation>().iter(app.world()).count()
        } else {
            app.world_mut().query::<&MotionPlayback>().iter(app.world()).count()
        };
        if ready == n {
            break;
        }
        assert!(start.elapsed().as_secs() < 600, "skeletons did not spawn");
        std::thread::sleep(Duration::from_millis(1));
    }
    for _ in 0..30 {
        app.update();
    }
    let frames = if n >= 1000 { 60 } else { 300 };
    let t = Instant::now();
    for _ in 0..frames {
        app.update();
    }
    (t.elapsed().as_secs_f64() * 1000.0 / frames as f64, frames)
}
