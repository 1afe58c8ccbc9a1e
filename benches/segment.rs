//! `cargo bench --bench segment`: the core's speed (issue 9), Bevy-free.
//!
//! - `online/1a`, `online/4a`: an online run over 300 s of synthetic motion at the paper's
//!   settings 1a (27 markers, n_nov 144) and 4a (17 markers, n_nov 540), per analysis frame;
//! - `stream/4a`: the frame-by-frame segmenter (what a live stream runs), per frame;
//! - `recording1/*`: the paper's recording 1 (`../shared/data/mendoza`), the whole
//!   computation of `mocap-seg segment` (features, segmentation, strengths), online at 1a and
//!   1b and offline at 1a; skipped with a message when the file is not there.

use bevy_mocap_seg::analysis::{AnalysisOptions, analyze_prepared, prepare};
use bevy_mocap_seg::bench::{PAPER_TABLE_1, synthetic_motion};
use bevy_mocap_seg::motion::{LoadOptions, load};
use bevy_mocap_seg::segment::{self, Mode, MultiSegmenter, OnlineSegmenter, SegmentOptions, SegmentParams, Width};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use std::path::Path;

fn online(c: &mut Criterion) {
    let mut g = c.benchmark_group("online");
    g.sample_size(10);
    for label in ["1a", "4a"] {
        let s = PAPER_TABLE_1.iter().find(|s| s.label == label).expect("setting");
        let frames = 300 * 30;
        let dim = 3 * s.markers;
        let pos = synthetic_motion(frames, s.markers, 30.0, s.n_nov as u64);
        let p = SegmentParams::new(s.n_nov, s.n_filt, s.theta).expect("params");
        g.throughput(Throughput::Elements(frames as u64));
        g.bench_function(label, |b| {
            b.iter(|| {
                let f = segment::features(&pos, dim, 1).expect("features");
                black_box(segment::segment_levels(&f, dim, &[p], Mode::Online, false).expect("segment"))
            })
        });
    }
    g.finish();
    let mut g = c.benchmark_group("stream");
    g.sample_size(10);
    let s = PAPER_TABLE_1.iter().find(|s| s.label == "4a").expect("setting");
    let frames = 60 * 30;
    let dim = 3 * s.markers;
    let f = segment::features(&synthetic_motion(frames, s.markers, 30.0, 1), dim, 1).expect("features");
    let p = SegmentParams::new(s.n_nov, s.n_filt, s.theta).expect("params");
    g.throughput(Throughput::Elements(frames as u64));
    g.bench_function("4a", |b| {
        b.iter(|| {
            let mut seg = OnlineSegmenter::new(p, dim).expect("segmenter");
            for frame in f.chunks_exact(dim) {
                black_box(seg.push(frame));
            }
        })
    });
    // one live skeleton of the crowd figure: 31 joints' body features (189 values), an 8 s
    // window at 30 fps, frame by frame and in blocks of 4
    let (dim, n): (usize, usize) = (189, 240);
    let frames = 1200;
    let f: Vec<f64> = synthetic_motion(frames, dim.div_ceil(3), 30.0, 2).into_iter().take(frames * dim).collect();
    let p = SegmentParams::new(n, 61, 0.0).expect("params");
    g.throughput(Throughput::Elements(frames as u64));
    g.bench_function("skeleton", |b| {
        let mut seg = MultiSegmenter::new(&[p], dim).expect("segmenter");
        b.iter(|| {
            for frame in f.chunks_exact(dim) {
                black_box(seg.push(frame));
            }
        })
    });
    g.bench_function("skeleton_blocks_of_4", |b| {
        let mut seg = MultiSegmenter::new(&[p], dim).expect("segmenter");
        b.iter(|| {
            for block in f.chunks_exact(4 * dim) {
                black_box(seg.push_block(block));
            }
        })
    });
    g.finish();
}

fn recording1(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/mendoza/man_heaven_six.tsv");
    let Ok(clip) = load(&path, &LoadOptions::default()) else {
        eprintln!("recording1: {} not found, skipped", path.display());
        return;
    };
    let mut g = c.benchmark_group("recording1");
    for (name, mode, n_nov, n_filt, theta) in [
        ("online_1a", Mode::Online, 144, 35, 6.0),
        ("online_1b", Mode::Online, 74, 19, 0.0),
        ("offline_1a", Mode::Offline, 144, 35, 6.0),
    ] {
        let opts = AnalysisOptions {
            mode,
            levels: vec![SegmentOptions {
                window: Width::Frames(n_nov),
                filter: Some(Width::Frames(n_filt)),
                theta,
                ..Default::default()
            }],
            ..AnalysisOptions::paper()
        };
        let prepared = prepare(&clip, None, opts.fps).expect("prepare");
        g.bench_function(name, |b| b.iter(|| black_box(analyze_prepared(&prepared, &opts).expect("analyze"))));
    }
    g.finish();
}

criterion_group!(benches, online, recording1);
criterion_main!(benches);
