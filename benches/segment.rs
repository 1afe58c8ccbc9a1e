//! `cargo bench --bench segment`: the core's speed (issue 9), Bevy-free.
//!
//! - `online/1a`, `online/4a`: an online run over 300 s of synthetic motion at the paper's
//!   settings 1a (27 markers, n_nov 144) and 4a (17 markers, n_nov 540), per analysis frame;
//! - `stream/4a`: the frame-by-frame segmenter (what a live stream runs), per frame;
//! - `crowd/1000_f64`, `crowd/1000_f32`: the segmentation of 1000 live skeletons (31 joints'
//!   body features, 8 s window, blocks of 4 frames taken in turns, as the plugin runs them)
//!   for 4 analysis frames, one thread, with each window store;
//! - `nearest/100000`: the brute-force nearest-row query of a motion library's matching
//!   features (`library::features::nearest_row`, 21 features) over 100,000 rows;
//! - `recording1/*`: the paper's recording 1 (`../shared/data/mendoza`), the whole
//!   computation of `mocap-seg segment` (features, segmentation, strengths), online at 1a and
//!   1b and offline at 1a; skipped with a message when the file is not there.

use bevy_mocap_seg::analysis::{AnalysisOptions, analyze_prepared, prepare};
use bevy_mocap_seg::bench::{PAPER_TABLE_1, synthetic_motion};
use bevy_mocap_seg::motion::{LoadOptions, load};
use bevy_mocap_seg::segment::{
    self, Mode, MultiSegmenter, OnlineSegmenter, SegmentOptions, SegmentParams, Store, Width,
};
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

fn crowd(c: &mut Criterion) {
    let mut g = c.benchmark_group("crowd");
    g.sample_size(10);
    let (dim, n, skeletons) = (189usize, 240usize, 1000usize);
    let p = SegmentParams::new(n, 61, 0.0).expect("params");
    // one motion per skeleton would be 1000 x 1200 frames: they share 64 clips, offset
    let clips: Vec<Vec<f64>> = (0..64)
        .map(|i| synthetic_motion(400, dim.div_ceil(3), 30.0, i as u64).into_iter().take(400 * dim).collect())
        .collect();
    for (label, store) in [("1000_f64", Store::F64), ("1000_f32", Store::F32)] {
        let mut crowd: Vec<MultiSegmenter> = (0..skeletons)
            .map(|_| {
                let mut s = MultiSegmenter::with_store(&[p], dim, store).expect("segmenter");
                s.reserve_block(4);
                s
            })
            .collect();
        // fill the windows first: the measured frames are a running crowd's
        let mut t = 0usize;
        let mut frames = |crowd: &mut Vec<MultiSegmenter>, count: usize| {
            for _ in 0..count {
                for (i, seg) in crowd.iter_mut().enumerate() {
                    // skeleton i takes its block's turn when (t + i) % 4 == 0
                    if (t + i).is_multiple_of(4) {
                        let clip = &clips[i % clips.len()];
                        let at = ((t + 7 * i) % 390) * dim;
                        black_box(seg.push_block(&clip[at..at + 4 * dim]));
                    }
                }
                t += 1;
            }
        };
        frames(&mut crowd, n);
        let kb = crowd[0].heap_bytes() as f64 / 1024.0;
        eprintln!("crowd/{label}: {kb:.0} KB per skeleton's segmenter");
        g.throughput(Throughput::Elements(4));
        g.bench_function(label, |b| b.iter(|| frames(&mut crowd, 4)));
    }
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

fn nearest(c: &mut Criterion) {
    use bevy_mocap_seg::library::features::{WIDTH, nearest_row};
    let rows = 100_000;
    // a fixed pseudo-random matrix: the search's time does not depend on the values
    let mut x = 0x9e3779b97f4a7c15u64;
    let matrix: Vec<f32> = (0..rows * WIDTH)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 40) as f32 / (1u64 << 24) as f32 - 0.5
        })
        .collect();
    let query = &matrix[..WIDTH].to_vec();
    let mut g = c.benchmark_group("nearest");
    g.sample_size(20);
    g.throughput(Throughput::Elements(rows as u64));
    g.bench_function("100000", |b| b.iter(|| black_box(nearest_row(&matrix, query, 0..rows))));
    g.finish();
}

criterion_group!(benches, online, crowd, nearest, recording1);
criterion_main!(benches);
