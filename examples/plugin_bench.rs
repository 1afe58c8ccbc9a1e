//! Benchmark (not a test): N skeletons of 31 joints (the bundled CMU clip) playing and
//! segmented live at 30 fps in a headless app (issue 9's crowd figures).
//!
//! ```text
//! cargo run --release --example plugin_bench -- 1 100 1000
//! cargo run --release --example plugin_bench -- --frames 300 1000
//! cargo run --release --example plugin_bench -- --paper 1000
//! cargo run --release --example plugin_bench -- --f32 --paper 1000
//! cargo run --release --example plugin_bench -- --block 8 1000
//! ```
//! `--paper` uses [`Segmenter::paper`] (world velocities, 93 values per frame for 31 joints,
//! 8 s window) instead of the default segmenter (body features, 189 values, the clip's window);
//! `--f32` keeps the live windows in `f32` (`MocapSegSettings::live_store`); `--block N`
//! segments each skeleton's frames in blocks of N (`MocapSegSettings::live_block`, default
//! 4: each window is read from memory once per block).
//! For each N it prints: the time to spawn N entities of one clip (load excluded), the median
//! over the timed frames of the whole frame, of the animation systems (Bevy's
//! `AnimationSystems`: sampling the clip into the joints), of transform propagation (Bevy's:
//! the joints' world positions, which any animated skeleton needs), of the segmentation
//! systems (the plugin's `Segment` and `Present` sets: sampling the joints, features,
//! novelty, boundaries, current segment) and of its parallel part alone
//! (`sample_live_segmentation`), and the heap memory of one skeleton's live segmentation.

use bevy::animation::AnimationPlugin;
use bevy::app::AnimationSystems;
use bevy::app::TaskPoolThreadAssignmentPolicy;
use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_mocap_seg::plugin::live::{sample_live_segmentation, start_live_segmentation};
use bevy_mocap_seg::plugin::{
    LiveSegmentation, MocapSegPlugin, MocapSegSettings, MocapSegSystems, MotionAsset, MotionClipRoot, MotionPlayback,
    SegmentLive, Segmenter,
};
use bevy_mocap_seg::segment::Store;
use std::time::{Duration, Instant};

/// When each timed span of this frame started, and how long the spans took.
#[derive(Resource, Default)]
struct Spans {
    started: [Option<Instant>; 4],
    took: [Vec<f64>; 4],
    on: bool,
}

const ANIMATION: usize = 0;
const TRANSFORMS: usize = 1;
const SEGMENTATION: usize = 2;
/// The part of the segmentation that runs in parallel over entities (joints sampled, frames
/// segmented).
const SAMPLING: usize = 3;

fn start<const I: usize>(mut s: ResMut<Spans>) {
    s.started[I] = Some(Instant::now());
}

fn stop<const I: usize>(mut s: ResMut<Spans>) {
    if let Some(t) = s.started[I].take()
        && s.on
    {
        s.took[I].push(t.elapsed().as_secs_f64() * 1000.0);
    }
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() { f64::NAN } else { v[v.len() / 2] }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let value = |flag: &str| args.iter().position(|a| a == flag).and_then(|i| args.get(i + 1)?.parse().ok());
    let frames = value("--frames").unwrap_or(300);
    let block = value("--block").unwrap_or(MocapSegSettings::default().live_block);
    let counts: Vec<usize> = args
        .iter()
        .enumerate()
        .filter(|(i, _)| *i == 0 || (args[i - 1] != "--frames" && args[i - 1] != "--block"))
        .filter_map(|(_, a)| a.parse().ok())
        .collect();
    let counts = if counts.is_empty() { vec![1, 100, 1000] } else { counts };
    let paper = args.iter().any(|a| a == "--paper");
    let store = if args.iter().any(|a| a == "--f32") { Store::F32 } else { Store::F64 };
    println!(
        "{frames} frames timed at 1/30 s each; medians in ms per frame; window store {store:?}, blocks of {block}"
    );
    println!(
        "{:>6} {:>10} {:>10} {:>11} {:>11} {:>14} {:>10} {:>16} {:>13}",
        "N", "spawn s", "frame", "animation", "transforms", "segmentation", "sampling", "seg. us/skel.", "KB per skel."
    );
    for n in counts {
        run(n, frames, paper, store, block);
    }
}

fn run(n: usize, frames: usize, paper: bool, store: Store, block: usize) {
    let mut app = App::new();
    // Bevy's default task pools give a 2-core machine one compute thread (a quarter each to
    // IO and async first): a crowd's systems get every core, as on a bigger machine
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let pools = TaskPoolOptions {
        compute: TaskPoolThreadAssignmentPolicy {
            min_threads: cores,
            max_threads: usize::MAX,
            percent: 1.0,
            on_thread_spawn: None,
            on_thread_destroy: None,
        },
        ..default()
    };
    app.add_plugins((
        MinimalPlugins.set(TaskPoolPlugin { task_pool_options: pools }),
        AssetPlugin { file_path: concat!(env!("CARGO_MANIFEST_DIR"), "/assets").to_string(), ..default() },
        TransformPlugin,
        AnimationPlugin,
        MocapSegPlugin,
    ))
    .insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_secs_f64(1.0 / 30.0)))
    .insert_resource(MocapSegSettings { live_store: store, live_block: block, ..default() })
    .init_resource::<Spans>()
    .add_systems(PostUpdate, (start::<ANIMATION>.before(AnimationSystems), stop::<ANIMATION>.after(AnimationSystems)))
    .add_systems(
        PostUpdate,
        (
            start::<TRANSFORMS>.before(TransformSystems::Propagate).after(AnimationSystems),
            stop::<TRANSFORMS>.after(TransformSystems::Propagate).before(MocapSegSystems::Segment),
            start::<SEGMENTATION>.before(MocapSegSystems::Segment).after(stop::<TRANSFORMS>),
            stop::<SEGMENTATION>.after(MocapSegSystems::Present),
            start::<SAMPLING>.before(sample_live_segmentation).after(start_live_segmentation),
            stop::<SAMPLING>.after(sample_live_segmentation),
        ),
    );
    app.finish();
    app.cleanup();
    let handle: Handle<MotionAsset> = app.world().resource::<AssetServer>().load("86_01.amc");
    // the asset loads first, so the spawn time is the plugin's alone
    let t = Instant::now();
    while app.world().resource::<Assets<MotionAsset>>().get(&handle).is_none() {
        app.update();
        assert!(t.elapsed().as_secs() < 120, "the clip did not load");
        std::thread::sleep(Duration::from_millis(1));
    }
    for i in 0..n {
        app.world_mut().spawn((
            MotionClipRoot(handle.clone()),
            // segmented live as it plays, not from the clip's analysis: what is measured
            SegmentLive,
            Transform::from_xyz(i as f32, 0.0, 0.0),
            if paper { Segmenter::paper() } else { Segmenter::default() },
        ));
    }
    let t = Instant::now();
    loop {
        app.update();
        let spawned = app.world_mut().query::<&MotionPlayback>().iter(app.world()).count();
        let live = app.world_mut().query::<&LiveSegmentation>().iter(app.world()).count();
        if spawned == n && live == n {
            break;
        }
        assert!(t.elapsed().as_secs() < 600, "skeletons did not spawn");
    }
    let spawn = t.elapsed().as_secs_f64();
    // fill the windows, so every frame does a full window's work
    for _ in 0..300 {
        app.update();
    }
    app.world_mut().resource_mut::<Spans>().on = true;
    let mut whole = Vec::with_capacity(frames);
    for _ in 0..frames {
        let t = Instant::now();
        app.update();
        whole.push(t.elapsed().as_secs_f64() * 1000.0);
    }
    let bytes = app.world_mut().query::<&LiveSegmentation>().iter(app.world()).next().map_or(0, |l| l.heap_bytes());
    let mut spans = std::mem::take(&mut app.world_mut().resource_mut::<Spans>().took);
    let seg = median(&mut spans[SEGMENTATION]);
    println!(
        "{n:>6} {spawn:>10.2} {:>10.3} {:>11.3} {:>11.3} {seg:>14.3} {:>10.3} {:>16.2} {:>13.1}",
        median(&mut whole),
        median(&mut spans[ANIMATION]),
        median(&mut spans[TRANSFORMS]),
        median(&mut spans[SAMPLING]),
        seg * 1000.0 / n as f64,
        bytes as f64 / 1024.0
    );
}
