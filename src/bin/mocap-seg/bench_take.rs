//! `mocap-seg bench --take FILE`: what the defaults and the paper's method spend on a real
//! take, measured in this one process (the README's speed table): the analysis of the file
//! on every core and on one, and the take streamed frame by frame through the live
//! segmenter, on one core. Loading the file is left out; each figure is the median of
//! `repeat` runs, so a busy moment of a shared machine moves it less.

use anyhow::{Context, Result};
use bevy_mocap_seg::analysis::live::{LiveAnalyzer, live_params};
use bevy_mocap_seg::analysis::{AnalysisOptions, Prepared, analyze_prepared, prepare};
use bevy_mocap_seg::motion::{LoadOptions, load};
use bevy_mocap_seg::segment::set_threads;
use std::path::Path;
use std::time::Instant;

/// Times `take` with the defaults and with the paper's method, `repeat` runs each.
pub fn bench_take(take: &Path, repeat: usize) -> Result<()> {
    let clip = load(take, &LoadOptions::default()).map_err(anyhow::Error::msg)?;
    if cfg!(debug_assertions) {
        eprintln!("note: this is a debug build; run `cargo run --release -- bench --take FILE` for real figures");
    }
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let repeat = repeat.max(1);
    println!(
        "{}: {} frames at {} fps ({:.1} s), {} points; medians of {repeat} runs in one process, ms (x real time)",
        take.display(),
        clip.frames,
        clip.fps,
        clip.duration(),
        clip.points()
    );
    println!(
        "{:<9} {:>22} {:>22} {:>30}",
        "method",
        format!("file, {cores} threads"),
        "file, 1 thread",
        "live, 1 thread (us a frame)"
    );
    for (name, opts) in [("default", AnalysisOptions::default()), ("paper", AnalysisOptions::paper())] {
        let prepared = prepare(&clip, None, opts.fps).with_context(|| take.display().to_string())?;
        let seconds = prepared.source_frames as f64 / prepared.source_fps;
        let cell = |ms: Result<f64>| match ms {
            Ok(ms) => format!("{ms:.2} ({:.0}x)", seconds / (ms / 1000.0)),
            Err(e) => format!("n/a: {e}"),
        };
        set_threads(cores);
        let all = file_ms(&prepared, &opts, repeat);
        set_threads(1);
        let one = file_ms(&prepared, &opts, repeat);
        let live = live_ms(&prepared, &opts, repeat);
        let per_frame =
            live.as_ref().map_or(String::new(), |ms| format!(" {:.1}", ms * 1000.0 / prepared.clip.frames as f64));
        println!("{name:<9} {:>22} {:>22} {:>30}", cell(all), cell(one), cell(live) + &per_frame);
    }
    set_threads(1);
    Ok(())
}

/// The median of `values`.
fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    values[values.len() / 2]
}

/// The analysis of the prepared take, as `segment` runs it (features, novelty, peaks, kinds).
fn file_ms(prepared: &Prepared, opts: &AnalysisOptions, repeat: usize) -> Result<f64> {
    let mut times = Vec::with_capacity(repeat);
    for _ in 0..repeat {
        let t = Instant::now();
        std::hint::black_box(analyze_prepared(prepared, opts)?);
        times.push(t.elapsed().as_secs_f64() * 1000.0);
    }
    Ok(median(times))
}

/// The prepared take's frames pushed one by one through a live segmenter, then flushed.
fn live_ms(prepared: &Prepared, opts: &AnalysisOptions, repeat: usize) -> Result<f64> {
    let clip = &prepared.clip;
    let parents = (!clip.format.is_markers()).then(|| clip.parents.clone());
    let mut live = LiveAnalyzer::new(opts, &live_params(opts)?, clip.points(), parents)?;
    let mut times = Vec::with_capacity(repeat);
    for _ in 0..repeat {
        live.reset();
        let t = Instant::now();
        for frame in clip.positions.chunks_exact(clip.dim().max(1)) {
            std::hint::black_box(live.push(frame));
        }
        std::hint::black_box(live.finish());
        times.push(t.elapsed().as_secs_f64() * 1000.0);
    }
    Ok(median(times))
}
