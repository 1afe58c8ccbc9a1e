//! The blocks' novelty against the frame-by-frame segmenter, across threads and jobs.

use super::super::online::{Level, Window};
use super::*;

/// The batched novelty equals the frame-by-frame one at every step (to rounding), for
/// every distance, several levels, clips shorter and longer than a chunk.
#[test]
fn batched_novelty_equals_the_streaming_segmenter() {
    let dim = 3;
    // the third clip holds each frame three times, far from the origin (positions in
    // millimetres): dot products cancel there, and the direct distances take over
    for (frames, widths, far) in
        // (the last: a window wider than the usual block, so its blocks are wider too)
        [
            (40usize, vec![16usize], false),
            (300, vec![24, 10, 6], false),
            (150, vec![140], true),
            (700, vec![300, 4], false),
        ]
    {
        let f: Vec<f64> = (0..frames * dim)
            .map(|i| {
                if far {
                    let (t, e) = (i / dim / 3, i % dim);
                    1000.0 * (e + 1) as f64 + (t as f64 * 0.1).sin() * 1e-3
                } else {
                    ((i as f64 * 0.37).sin() * 3.0 + (i / 50) as f64).round() * 0.5 + (i % 7) as f64 * 0.01
                }
            })
            .collect();
        for kind in [Distance::Euclidean, Distance::Cityblock, Distance::Cosine] {
            let levels: Vec<SegmentParams> = widths
                .iter()
                .map(|&n| SegmentParams { distance: kind, ..SegmentParams::new(n, 0, 0.0).unwrap() })
                .collect();
            let batched = online_novelty(&f, dim, &levels);
            let width = widths.iter().copied().max().unwrap();
            let mut window = Window::new(width, dim, kind, crate::segment::Store::F64);
            let mut row = vec![f64::NAN; width];
            let mut streaming: Vec<Level> = levels.iter().copied().map(Level::new).collect();
            let zeros = vec![0.0; dim];
            let total = batched.iter().map(Vec::len).max().unwrap();
            for t in 0..total {
                window.push(if t < frames { &f[t * dim..(t + 1) * dim] } else { &zeros }, &mut row);
                for (l, (level, nov)) in streaming.iter_mut().zip(&batched).enumerate() {
                    let direct = level.novelty(&row);
                    if t < nov.len() {
                        let scale = 1.0 + direct.abs();
                        assert!(
                            (nov[t] - direct).abs() < 1e-12 * scale,
                            "{kind:?} level {l} step {t}: {} vs {direct}",
                            nov[t]
                        );
                    }
                }
            }
        }
    }
}

/// The result does not depend on the number of threads, bit for bit.
#[test]
fn threads_do_not_change_the_novelty() {
    let dim = 3;
    let f: Vec<f64> = (0..2000 * dim).map(|i| (i as f64 * 0.37).sin() * 3.0 + (i / 600) as f64).collect();
    let levels = [SegmentParams::new(40, 9, 0.0).unwrap(), SegmentParams::new(16, 5, 0.0).unwrap()];
    let one = online_novelty(&f, dim, &levels);
    crate::segment::set_threads(3);
    let three = online_novelty(&f, dim, &levels);
    crate::segment::set_threads(1);
    assert_eq!(one, three);
}

/// Clips segmented in one pass (their blocks mixed on the threads) get what each gets
/// alone, bit for bit, edges included.
#[test]
fn jobs_in_one_pass_equal_each_alone() {
    let wave = |n: usize, dim: usize, k: f64| -> Vec<f64> {
        (0..n * dim).map(|i| (i as f64 * k).sin() + (i / 500) as f64).collect()
    };
    let (a, b) = (wave(1500, 4, 0.37), wave(400, 2, 0.11));
    let la = [SegmentParams::new(120, 9, 0.0).unwrap(), SegmentParams::new(40, 5, 0.0).unwrap()];
    let lb = [SegmentParams::new(30, 5, 0.0).unwrap()];
    fn job<'a>(features: &'a [f64], dim: usize, levels: &'a [SegmentParams], edge: usize) -> Job<'a> {
        Job { features, dim, levels, edge }
    }
    let (a, b) = (a.as_slice(), b.as_slice());
    crate::segment::set_threads(2);
    let both = clip_pairs_novelty(&[job(a, 4, &la, 61), job(b, 2, &lb, 16)]);
    crate::segment::set_threads(1);
    let alone =
        [clip_pairs_novelty(&[job(a, 4, &la, 61)]).remove(0), clip_pairs_novelty(&[job(b, 2, &lb, 16)]).remove(0)];
    assert_eq!(both, alone);
    // the edges are the row sums of the distances at each end
    let d = |f: &[f64], dim: usize, x: usize, y: usize| {
        crate::segment::distance(Distance::Euclidean, &f[x * dim..(x + 1) * dim], &f[y * dim..(y + 1) * dim])
    };
    let (_, edges) = &both[1];
    for t in 0..16 {
        let head: f64 = (0..t).map(|x| d(b, 2, t, x)).sum();
        let x = 400 - 16 + t;
        let tail: f64 = (x + 1..400).map(|z| d(b, 2, x, z)).sum();
        assert!((edges.head[t] - head).abs() <= 1e-12 * head.max(1.0), "head {t}");
        assert!((edges.tail[t] - tail).abs() <= 1e-12 * tail.max(1.0), "tail {t}");
    }
}

#[test]
fn flop_count_by_hand() {
    // n = 4, 10 frames, no filter: flush 4/2 + 0 + 1 = 3, so 13 steps in one block;
    // Euclidean distances 13 * 3 * 2 * 2 = 156 (cityblock 13 * 3 * 3 * 2 = 234); sums
    // (13 + 2) steps * (8 * 3 + 5 * 0) = 360
    let p = SegmentParams::new(4, 0, 0.0).unwrap();
    assert_eq!(online_flops(10, 2, &[p]), 156.0 + 360.0);
    let city = SegmentParams { distance: Distance::Cityblock, ..p };
    assert_eq!(online_flops(10, 2, &[city]), 234.0 + 360.0);
}
