//! Properties of the segmenter that must hold for any input: the step property, online =
//! offline on the interior, several levels = separate runs, and agreement with a naive
//! re-implementation of ALGORITHM.md written here without the incremental tricks.

mod common;

use bevy_mocap_seg::analysis::{AnalysisOptions, prepare};
use bevy_mocap_seg::motion::{LoadOptions, load};
use bevy_mocap_seg::segment::{
    self, Distance, Mode, OnlineSegmenter, SegmentParams, kernel, segment_levels, segment_offline, segment_online,
};
use proptest::prelude::*;

/// Feature frames of `dim` values: constant `a` before frame `k`, constant `b` from `k` on.
fn step_features(m: usize, k: usize, dim: usize, a: f64, b: f64) -> Vec<f64> {
    (0..m).flat_map(|t| std::iter::repeat_n(if t < k { a } else { b }, dim)).collect()
}

fn frames_of(r: &segment::LevelResult) -> Vec<usize> {
    r.boundaries.iter().map(|b| b.frame).collect()
}

#[test]
fn a_step_is_found_at_its_exact_frame() {
    for (n_nov, n_filt) in [(4, 0), (8, 0), (16, 5), (20, 3), (74, 19), (144, 35), (240, 59)] {
        let params = SegmentParams::new(n_nov, n_filt, 1e-6).unwrap();
        let m = 3 * n_nov + 17;
        for k in [n_nov / 2 + 1, m / 2, m - n_nov / 2 - 1] {
            let f = step_features(m, k, 3, 0.5, 2.0);
            let on = segment_online(&f, 3, params, false).unwrap();
            assert_eq!(frames_of(&on), vec![k], "online n_nov={n_nov} n_filt={n_filt} k={k}");
            let off = segment_offline(&f, 3, params, false).unwrap();
            assert_eq!(frames_of(&off), vec![k], "offline n_nov={n_nov} n_filt={n_filt} k={k}");
        }
    }
}

/// ALGORITHM.md sections 3 and 4 evaluated directly: the window rebuilt at every step,
/// the full kernel applied to the full window, the filter applied to a rebuilt buffer.
fn naive_online(features: &[f64], dim: usize, p: SegmentParams) -> (Vec<usize>, Vec<f64>) {
    let m = features.len() / dim;
    let n = p.n_nov;
    let k = kernel::novelty_kernel(n, p.alpha_nov);
    let filt = if p.n_filt >= 3 { kernel::filter_kernel(p.n_filt, p.alpha_filt) } else { vec![1.0] };
    let flush = n / 2 + if p.n_filt >= 3 { p.n_filt.div_ceil(2) } else { 0 } + 1;
    let frame = |t: isize| -> Vec<f64> {
        if t < 0 || t as usize >= m {
            vec![0.0; dim]
        } else {
            features[t as usize * dim..(t as usize + 1) * dim].to_vec()
        }
    };
    let mut novelty = Vec::new();
    let mut smoothed = Vec::new();
    let mut bounds = Vec::new();
    for t in 0..(m + flush) as isize {
        let win: Vec<Vec<f64>> = (0..n as isize).map(|i| frame(t - n as isize + 1 + i)).collect();
        let mut nov = 0.0;
        for i in 0..n {
            for j in i + 1..n {
                nov += k[i * n + j] * segment::distance(p.distance, &win[i], &win[j]);
            }
        }
        novelty.push(nov);
        let len = filt.len();
        let s: f64 = (0..len)
            .map(|q| {
                let idx = novelty.len() as isize - len as isize + q as isize;
                if idx < 0 { 0.0 } else { filt[q] * novelty[idx as usize] }
            })
            .sum();
        smoothed.push(s);
        let get = |i: isize| if i < 0 { 0.0 } else { smoothed[i as usize] };
        let (p0, p1, p2) = (get(t - 2), get(t - 1), get(t));
        if p0 < p1 && p1 >= p2 && p1 >= p.theta {
            let b = t - (n / 2) as isize - (p.n_filt.max(1) as isize - 1) / 2;
            if b > 0 && (b as usize) < m {
                bounds.push(b as usize);
            }
        }
    }
    (bounds, smoothed)
}

fn random_walk(m: usize, dim: usize, seed: u64) -> Vec<f64> {
    // smooth pseudo-random motion with a few regime changes
    let mut state = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    let mut next = || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    };
    let mut out = Vec::with_capacity(m * dim);
    let mut v = vec![0.0; dim];
    let mut amp = 1.0;
    for t in 0..m {
        if t % 97 == 0 {
            amp = 0.2 + 2.0 * (next() + 0.5);
        }
        for x in v.iter_mut() {
            *x = 0.8 * *x + amp * next();
        }
        out.extend_from_slice(&v);
    }
    out
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn online_equals_a_naive_reference(
        half in 2usize..20, filt in prop_oneof![Just(0usize), (1usize..8).prop_map(|h| 2 * h + 1)],
        extra in 0usize..80, dim in 1usize..7, seed in any::<u64>(),
        dist in prop_oneof![Just(Distance::Euclidean), Just(Distance::Cityblock), Just(Distance::Cosine)],
        theta in prop_oneof![Just(0.0), 0.0f64..0.5],
    ) {
        // in one dimension the cosine distance is only 0, 1 or 2 (same sign or not): the
        // novelty then has exact ties, which summation order breaks either way
        prop_assume!(!(dist == Distance::Cosine && dim == 1));
        let n_nov = 2 * half;
        let m = n_nov + extra;
        let p = SegmentParams::new(n_nov, filt, theta).unwrap().with_distance(dist).unwrap();
        let f = random_walk(m, dim, seed);
        let got = segment_online(&f, dim, p, true).unwrap();
        let (want, smoothed) = naive_online(&f, dim, p);
        prop_assert_eq!(frames_of(&got), want);
        // curve[c] is the smoothed value of feed step c + lag
        for (c, v) in got.curve.iter().enumerate() {
            let w = smoothed[c + p.lag()];
            prop_assert!((v.unwrap() - w).abs() <= 1e-9 * w.abs().max(1.0), "frame {}: {:?} vs {}", c, v, w);
        }
    }

    #[test]
    fn step_property_holds_for_random_widths(half in 2usize..60, filt_half in 0usize..20, dim in 1usize..5, pos in 0.0f64..1.0) {
        let n_nov = 2 * half;
        let n_filt = if filt_half == 0 { 0 } else { 2 * filt_half + 1 };
        let p = SegmentParams::new(n_nov, n_filt, 1e-6).unwrap();
        // the clip's own edges are steps too (from the zero-filled window, and into the
        // zero flush): keep the step out of their reach, n_nov + n_filt frames
        let reach = n_nov + n_filt;
        let m = 2 * reach + 20;
        let k = reach + ((m - 2 * reach) as f64 * pos) as usize;
        let f = step_features(m, k, dim, 1.0, -1.5);
        prop_assert_eq!(frames_of(&segment_online(&f, dim, p, false).unwrap()), vec![k]);
        prop_assert_eq!(frames_of(&segment_offline(&f, dim, p, false).unwrap()), vec![k]);
    }
}

#[test]
fn several_levels_equal_separate_runs() {
    let f = random_walk(900, 6, 7);
    let levels = [
        SegmentParams::new(120, 29, 0.0).unwrap(),
        SegmentParams::new(16, 3, 0.0).unwrap(),
        SegmentParams::new(48, 0, 0.05).unwrap(),
    ];
    for mode in [Mode::Online, Mode::Offline] {
        let together = segment_levels(&f, 6, &levels, mode, true).unwrap();
        for (i, p) in levels.iter().enumerate() {
            let alone = match mode {
                Mode::Online => segment_online(&f, 6, *p, true).unwrap(),
                Mode::Offline => segment_offline(&f, 6, *p, true).unwrap(),
            };
            let t = &together[i];
            assert_eq!(t.params, alone.params);
            assert_eq!(frames_of(t), frames_of(&alone), "{mode:?} level {i}");
            assert!(!alone.boundaries.is_empty());
            // the shared window sums the same products in another order
            let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * a.abs().max(1e-12);
            for (a, b) in t.boundaries.iter().zip(&alone.boundaries) {
                assert!(close(a.novelty, b.novelty));
            }
            for (c, (a, b)) in t.curve.iter().zip(&alone.curve).enumerate() {
                assert!(close(a.unwrap(), b.unwrap()), "{mode:?} level {i} frame {c}");
            }
        }
    }
}

#[test]
fn online_equals_offline_on_the_interior_of_real_clips() {
    let Some(data) = common::shared_data("online_vs_offline") else { return };
    let files = ["cmu/86_01.amc", "cmu/86_09.amc", "bvh/test_mocapbank.bvh", "mendoza/man_heaven_six.tsv"];
    for file in files {
        let clip = load(&data.join(file), &LoadOptions::default()).unwrap();
        let prep = prepare(&clip, None, 30.0).unwrap();
        let dim = prep.clip.dim();
        let feats = segment::features(&prep.clip.positions, dim, 1).unwrap();
        let m = prep.clip.frames;
        for (n_nov, n_filt) in [(60, 15), (120, 29), (40, 0)] {
            if 3 * n_nov > m {
                continue;
            }
            let p = SegmentParams::new(n_nov, n_filt, 0.0).unwrap();
            let on = segment_online(&feats, dim, p, true).unwrap();
            let off = segment_offline(&feats, dim, p, true).unwrap();
            // interior: the kernel and the filter never reach the clip's edges; offline
            // clips negative novelty to 0, so frames whose filter span saw a negative
            // online value are left out
            let reach = n_nov / 2 + n_filt;
            let interior = |c: usize| c >= reach && c + reach < m;
            let clean = |c: usize| {
                (c.saturating_sub(n_filt)..(c + n_filt + 1).min(m)).all(|d| on.curve[d].is_some_and(|v| v > 0.0))
            };
            let mut compared = 0;
            for c in (0..m).filter(|&c| interior(c) && clean(c)) {
                let (a, b) = (on.curve[c].unwrap(), off.curve[c].unwrap());
                assert!((a - b).abs() <= 1e-9 * a.abs().max(1e-9), "{file} {n_nov}/{n_filt} frame {c}: {a} vs {b}");
                compared += 1;
            }
            assert!(compared > m / 3, "{file}: only {compared} of {m} frames compared");
            let ib = |r: &segment::LevelResult| {
                frames_of(r).into_iter().filter(|&c| interior(c) && clean(c)).collect::<Vec<_>>()
            };
            assert_eq!(ib(&on), ib(&off), "{file} {n_nov}/{n_filt}");
        }
    }
}

#[test]
fn live_pushes_match_the_batch_run() {
    let f = random_walk(400, 4, 3);
    let p = SegmentParams::new(40, 9, 0.0).unwrap();
    let batch = segment_online(&f, 4, p, false).unwrap();
    let mut seg = OnlineSegmenter::new(p, 4).unwrap();
    let mut live: Vec<usize> = f.chunks_exact(4).filter_map(|fr| seg.push(fr)).map(|b| b.frame).collect();
    live.extend(seg.finish().iter().map(|b| b.frame));
    assert_eq!(live, frames_of(&batch));
}

#[test]
fn analysis_rejects_a_window_longer_than_the_clip() {
    let Some(data) = common::shared_data("window_too_long") else { return };
    let clip = load(&data.join("bvh/test_mocapbank.bvh"), &LoadOptions::default()).unwrap();
    let opts = AnalysisOptions { levels: vec![segment::SegmentOptions::window_seconds(60.0)], ..Default::default() };
    let e = bevy_mocap_seg::analysis::analyze(&clip, &opts).unwrap_err();
    assert!(e.to_string().contains("longer than the clip"), "{e}");
}
