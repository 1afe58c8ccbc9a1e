//! The `f32` window store (issue 9) against `f64` on real clips: the live pipeline's
//! boundaries and the smoothed novelty curve, with the default method and the paper's, at the
//! crowd figure's 8 s window. The figures printed here are the README's.

mod common;

use bevy_mocap_seg::analysis::live::LiveAnalyzer;
use bevy_mocap_seg::analysis::{AnalysisOptions, feature_frames, prepare};
use bevy_mocap_seg::motion::{LoadOptions, load};
use bevy_mocap_seg::segment::{MultiSegmenter, SegmentOptions, Store, Width};
use std::path::Path;

/// What the `f32` store changes on one clip.
struct Effect {
    /// Largest difference of the smoothed curves over the `f64` curve's largest value.
    curve_error: f64,
    /// The paper's rule (every peak above theta) on each curve.
    peaks: [Vec<usize>; 2],
    /// The live pipeline's boundaries (the method's own peak rule).
    live: [Vec<usize>; 2],
}

fn effect(path: &Path, opts: &AnalysisOptions) -> Effect {
    let clip = load(path, &LoadOptions::default()).expect("load");
    let prepared = prepare(&clip, None, opts.fps).expect("prepare");
    let p = SegmentOptions { window: Width::Seconds(8.0), ..Default::default() }.resolve(opts.fps).expect("params");
    let (features, dim) = feature_frames(&prepared.clip, opts).expect("features");
    let curve = |store: Store| {
        let mut seg = MultiSegmenter::with_store(&[p], dim, store).expect("segmenter");
        let mut curve = Vec::new();
        let mut peaks = Vec::new();
        for f in features.chunks_exact(dim) {
            let s = seg.push(f)[0];
            curve.push(s.smoothed);
            peaks.extend(s.boundary.map(|b| b.frame));
        }
        (curve, peaks)
    };
    let points = prepared.clip.points();
    let parents = prepared.clip.parents.iter().any(Option::is_some).then(|| prepared.clip.parents.clone());
    let live = |store: Store| {
        let mut a = LiveAnalyzer::new(opts, &[p], points, parents.clone()).expect("analyzer");
        a.set_store(store);
        let mut found = Vec::new();
        for frame in prepared.clip.positions.chunks_exact(3 * points) {
            found.extend(a.push(frame).iter().map(|b| b.frame));
        }
        found
    };
    let ((c64, p64), (c32, p32)) = (curve(Store::F64), curve(Store::F32));
    let top = c64.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let diff = c64.iter().zip(&c32).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(top > 0.0, "{}: a flat curve tests nothing", path.display());
    Effect { curve_error: diff / top, peaks: [p64, p32], live: [live(Store::F64), live(Store::F32)] }
}

fn check(name: &str, path: &Path) {
    for (method, opts) in [("default", AnalysisOptions::default()), ("paper", AnalysisOptions::paper())] {
        let e = effect(path, &opts);
        eprintln!(
            "{name} ({method}): curve error {:.1e} of its maximum; {} peaks, {} live boundaries (f64)",
            e.curve_error,
            e.peaks[0].len(),
            e.live[0].len()
        );
        assert!(!e.peaks[0].is_empty() && !e.live[0].is_empty(), "{name} ({method}): nothing to compare");
        assert_eq!(e.peaks[0], e.peaks[1], "{name} ({method}): f32 moved the paper-rule peaks");
        assert_eq!(e.live[0], e.live[1], "{name} ({method}): f32 moved the live boundaries");
        // features rounded to f32 (relative 6e-8) move each distance by about that much
        assert!(e.curve_error < 1e-7, "{name} ({method}): curve error {:.2e}", e.curve_error);
        assert!(e.curve_error > 0.0, "{name} ({method}): the f32 store changed nothing: is it used?");
    }
}

#[test]
fn f32_store_keeps_the_boundaries_of_the_bundled_clip() {
    check("86_01 (bundled)", &common::asset("86_01.amc"));
}

#[test]
fn f32_store_keeps_the_boundaries_of_the_shared_takes() {
    let Some(data) = common::shared_data("f32_store_keeps_the_boundaries_of_the_shared_takes") else { return };
    check("86_09", &data.join("cmu/86_09.amc"));
    check("recording 1", &data.join("mendoza/man_heaven_six.tsv"));
}
