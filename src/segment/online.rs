//! The online algorithm (ALGORITHM.md section 3, the paper's Algorithms 1 and 2): one
//! feature frame in, at most one boundary out, constant work and no allocation per frame.
//!
//! `Window` holds the last `n_nov` feature frames and the newest one's distances to the
//! others; `Level` holds one granularity's kernel, the running sums of its novelty's diagonal
//! form (`diagonal.rs`, as a file's: `O(n)` work a step), the partial sums of the next steps,
//! the filter and the peak test. No distance matrix is kept. [`OnlineSegmenter`] is one
//! window with one level; [`MultiSegmenter`](super::MultiSegmenter) shares one window among
//! several.

use super::diagonal::{DiagonalKernel, LiveDiagonals};
use super::kernel::filter_kernel;
use super::lanes::MAX_MANY;
use super::params::{ParamError, SegmentParams, Store, check_levels};
pub(crate) use super::window::{Window, with_flush_buffers, with_rows_buffer};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// A peak of the smoothed novelty that the paper's rule confirmed (a local maximum at or
/// above theta), at the analysis rate: what the algorithm finds. The analysis turns it into a
/// [`Boundary`](crate::analysis::Boundary) with times, strength and scale.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct NoveltyPeak {
    /// 0-based analysis frame of the **first frame of the new segment** (ALGORITHM.md section 4).
    pub frame: usize,
    /// Smoothed novelty at the peak.
    pub novelty: f64,
}

/// What one feed step produced.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    /// The analysis frame whose boundary test this smoothed value belongs to (negative
    /// while the window is still filling).
    pub frame: i64,
    /// Smoothed novelty at this step.
    pub smoothed: f64,
    /// A boundary confirmed at this step, if any (already cut to frames `> 0`).
    pub boundary: Option<NoveltyPeak>,
}

/// One granularity level: its kernel, its filter buffer and its peak test.
#[derive(Clone, Debug)]
pub(crate) struct Level {
    pub(crate) params: SegmentParams,
    kernel: Arc<DiagonalKernel>,
    /// The running sums along the distance matrix's anti-diagonals.
    sums: LiveDiagonals,
    /// The novelty partial sums of the next steps: `acc[u]` is what the pairs seen so far add
    /// to the novelty `u` steps ahead.
    acc: Vec<f64>,
    filter: Vec<f64>,
    /// Ring of the last `n_filt` novelty values, held twice (empty without a filter).
    nov: Vec<f64>,
    nov_head: usize,
    /// The last three smoothed values, oldest first.
    p: [f64; 3],
    /// Feed steps so far.
    steps: usize,
}

impl Level {
    /// A level fed frame by frame or in blocks, or used for its filter and peak test alone
    /// (a file's novelty computed elsewhere).
    pub(crate) fn new(params: SegmentParams) -> Self {
        let filter = if params.has_filter() { filter_kernel(params.n_filt, params.alpha_filt) } else { Vec::new() };
        Level {
            kernel: DiagonalKernel::shared(params.n_nov, params.alpha_nov),
            sums: LiveDiagonals::new(params.n_nov),
            acc: vec![0.0; params.n_nov - 1],
            // twice over, so the last `n_filt` values are always one contiguous run
            nov: vec![0.0; 2 * filter.len()],
            filter,
            nov_head: 0,
            p: [0.0; 3],
            steps: 0,
            params,
        }
    }

    pub(crate) fn reset(&mut self) {
        self.sums.reset();
        self.acc.iter_mut().for_each(|v| *v = 0.0);
        self.nov.iter_mut().for_each(|v| *v = 0.0);
        self.nov_head = 0;
        self.p = [0.0; 3];
        self.steps = 0;
    }

    /// The novelty of the step whose new frame has the distances `latest[k]` to the `k`-th
    /// frames before it: they enter the running sums and the next steps' partial sums, then
    /// the current one is complete.
    pub(crate) fn novelty(&mut self, latest: &[f64]) -> f64 {
        let mut out = [0.0];
        self.novelties(latest, latest.len(), &mut out);
        out[0]
    }

    /// The novelties of `out.len()` steps (at most [`MAX_MANY`]) whose new frames have the
    /// distances `rows[c * stride + k]` to the `k`-th frames before them (`k < n_nov`): the
    /// same values, bit for bit, as one step per frame (a block's frames enter the sums one
    /// after the other; the block saves reading the window, which its distances did).
    pub(crate) fn novelties(&mut self, rows: &[f64], stride: usize, out: &mut [f64]) {
        let (b, n) = (out.len(), self.params.n_nov);
        assert!(b <= MAX_MANY && (b == 0 || rows.len() >= (b - 1) * stride + n), "bad block");
        for (c, o) in out.iter_mut().enumerate() {
            self.kernel.step(&mut self.sums, &rows[c * stride..c * stride + n], &mut self.acc[..n - 1]);
            *o = self.acc[0];
            // this step leaves; the partial sums move up and the new last one starts at zero
            self.acc.copy_within(1..n - 1, 0);
            self.acc[n - 2] = 0.0;
        }
    }

    /// Heap bytes held (for the per-stream memory figure; the shared kernel not counted).
    pub(crate) fn heap_bytes(&self) -> usize {
        8 * (self.acc.capacity() + self.filter.capacity() + self.nov.capacity()) + self.sums.heap_bytes()
    }

    /// One feed step, from the new frame's distances to the frames before it.
    pub(crate) fn step(&mut self, latest: &[f64]) -> Step {
        let novelty = self.novelty(latest);
        self.smooth_and_test(novelty)
    }

    /// The rest of a feed step once its novelty is known: the filter and the peak test.
    pub(crate) fn smooth_and_test(&mut self, novelty: f64) -> Step {
        let smoothed = if self.filter.is_empty() {
            novelty
        } else {
            let len = self.filter.len();
            self.nov[self.nov_head] = novelty;
            self.nov[self.nov_head + len] = novelty;
            self.nov_head = (self.nov_head + 1) % len;
            // oldest value first; the kernel is symmetric, the order is kept for clarity
            let mut acc = 0.0;
            for (w, v) in self.filter.iter().zip(&self.nov[self.nov_head..self.nov_head + len]) {
                acc += w * v;
            }
            acc
        };
        self.p = [self.p[1], self.p[2], smoothed];
        let t = self.steps as i64;
        self.steps += 1;
        let lag = self.params.lag() as i64;
        let [p0, p1, p2] = self.p;
        // the middle value is the first maximum of P
        let boundary = if p0 < p1 && p1 >= p2 && p1 >= self.params.theta {
            let frame = t - lag - 1;
            (frame > 0).then_some(NoveltyPeak { frame: frame as usize, novelty: p1 })
        } else {
            None
        };
        Step { frame: t - lag, smoothed, boundary }
    }
}

/// The online segmenter for one granularity.
///
/// ```
/// use bevy_mocap_seg::segment::{OnlineSegmenter, SegmentParams};
/// // theta above 0: on exact synthetic data the curve comes back to exactly 0 from below
/// // after a step, and with theta = 0 that first 0 would count as a peak.
/// let params = SegmentParams::new(16, 5, 0.01).unwrap();
/// let mut seg = OnlineSegmenter::new(params, 1).unwrap();
/// let mut found = Vec::new();
/// for t in 0..60 {
///     // one feature value: 0 before frame 30, 1 from frame 30 on
///     let v = if t < 30 { 0.0 } else { 1.0 };
///     found.extend(seg.push(&[v]));
/// }
/// found.extend(seg.finish());
/// assert_eq!(found.iter().map(|b| b.frame).collect::<Vec<_>>(), vec![30]);
/// ```
#[derive(Clone, Debug)]
pub struct OnlineSegmenter {
    window: Window,
    level: Level,
    dim: usize,
    data_frames: usize,
}

impl OnlineSegmenter {
    /// A segmenter for feature frames of `dim` values. All memory is allocated here.
    pub fn new(params: SegmentParams, dim: usize) -> Result<Self, ParamError> {
        check_levels(std::slice::from_ref(&params), dim)?;
        Ok(OnlineSegmenter {
            window: Window::new(params.n_nov, dim, params.distance, Store::F64),
            level: Level::new(params),
            dim,
            data_frames: 0,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &SegmentParams {
        &self.level.params
    }

    /// Number of values per feature frame.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Data frames pushed since construction or the last [`finish`](Self::finish).
    pub fn frames(&self) -> usize {
        self.data_frames
    }

    /// Feeds one feature frame (`dim` values); returns the boundary confirmed by it, if any.
    pub fn push(&mut self, frame: &[f64]) -> Option<NoveltyPeak> {
        self.push_step(frame).boundary
    }

    /// Like [`push`](Self::push), also returning the smoothed novelty of this step.
    ///
    /// # Panics
    /// If `frame.len() != dim` (a programming error, not a data error).
    pub fn push_step(&mut self, frame: &[f64]) -> Step {
        assert_eq!(frame.len(), self.dim, "feature frame length");
        self.data_frames += 1;
        let (window, level) = (&mut self.window, &mut self.level);
        with_rows_buffer(window.width(), |row| {
            window.push(frame, row);
            level.step(row)
        })
    }

    /// Ends a finite clip: feeds the zero flush so that peaks near the end are confirmed,
    /// returns the boundaries it confirms (frames `< frames()`), and resets the segmenter.
    pub fn finish(&mut self) -> Vec<NoveltyPeak> {
        let mut out = Vec::new();
        self.finish_steps(|s| out.extend(s.boundary));
        out
    }

    /// Like [`finish`](Self::finish), handing every flush step to `on_step` (boundaries at
    /// or past the clip's end already removed).
    pub fn finish_steps(&mut self, mut on_step: impl FnMut(Step)) {
        let m = self.data_frames;
        let (n, dim) = (self.window.width(), self.dim);
        let (window, level) = (&mut self.window, &mut self.level);
        with_flush_buffers(n, dim, |row, zeros| {
            for _ in 0..level.params.flush_len() {
                window.push(zeros, row);
                let mut s = level.step(row);
                s.boundary = s.boundary.filter(|b| b.frame < m);
                on_step(s);
            }
        });
        self.reset();
    }

    /// Forgets all frames, as if newly constructed.
    pub fn reset(&mut self) {
        self.window.reset();
        self.level.reset();
        self.data_frames = 0;
    }

    /// Heap bytes this segmenter holds (not counted: its kernel, shared by every segmenter of
    /// the same width, and the new frame's distances, one buffer per thread).
    pub fn heap_bytes(&self) -> usize {
        self.window.heap_bytes() + self.level.heap_bytes()
    }
}

/// Result of segmenting a whole clip at one level.
#[derive(Clone, Debug, PartialEq)]
pub struct LevelResult {
    /// The parameters used.
    pub params: SegmentParams,
    /// Boundaries, ascending, all in `1..frames`.
    pub boundaries: Vec<NoveltyPeak>,
    /// Smoothed novelty aligned to boundary frames: `curve[c]` is the value whose local
    /// maximum marks boundary `c` (`None` where undefined). Empty unless requested.
    pub curve: Vec<Option<f64>>,
}

/// Runs the online segmenter over the feature frames of a finite clip (`features` is
/// `frames * dim`), including the final flush.
pub fn segment_online(
    features: &[f64],
    dim: usize,
    params: SegmentParams,
    want_curve: bool,
) -> Result<LevelResult, ParamError> {
    let mut out = segment_online_batched(features, dim, &[params], want_curve)?;
    Ok(out.remove(0))
}

/// The online run over a finite clip at several levels, its novelty computed in blocks of
/// steps as matrix products ([`super::blocks`]); the filter and the peak test then run step
/// by step exactly as in the streaming segmenter (flush boundaries at or past the end cut).
pub(crate) fn segment_online_batched(
    features: &[f64],
    dim: usize,
    levels: &[SegmentParams],
    want_curve: bool,
) -> Result<Vec<LevelResult>, ParamError> {
    let m = features.len() / dim.max(1);
    // a clip shorter than a window is named first, as the frame-by-frame runs named it
    if let Some(p) = levels.iter().find(|p| p.n_nov > m) {
        return Err(clip_too_short(p, m));
    }
    check_levels(levels, dim)?;
    let novelty = super::blocks::online_novelty(features, dim, levels);
    Ok(levels
        .iter()
        .zip(novelty)
        .map(|(&params, nov)| {
            let mut level = Level::new(params);
            let mut curve = if want_curve { vec![None; m] } else { Vec::new() };
            let mut boundaries = Vec::new();
            for (t, v) in nov.into_iter().enumerate() {
                let s = level.smooth_and_test(v);
                if want_curve && s.frame >= 0 && (s.frame as usize) < m {
                    curve[s.frame as usize] = Some(s.smoothed);
                }
                boundaries.extend(s.boundary.filter(|b| t < m || b.frame < m));
            }
            LevelResult { params, boundaries, curve }
        })
        .collect())
}

pub(crate) fn clip_too_short(params: &SegmentParams, m: usize) -> ParamError {
    ParamError::unusable(format!(
        "the window ({} frames) is longer than the clip ({m} analysis frames); choose a shorter window",
        params.n_nov
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    use super::super::features::distance;
    use super::super::params::Distance;

    /// Direct evaluation of the novelty on a window of logical frames, for comparison.
    fn brute_novelty(frames: &[Vec<f64>], kernel: &[f64], kind: Distance) -> f64 {
        let n = frames.len();
        let mut s = 0.0;
        for i in 0..n {
            for j in i + 1..n {
                s += kernel[i * n + j] * distance(kind, &frames[i], &frames[j]);
            }
        }
        s
    }

    /// A live level (the diagonal form, a step at a time) gives the novelty of the whole
    /// window evaluated directly, step by step from the zero-filled start, for the window's
    /// width and for a narrower level.
    #[test]
    fn live_novelty_equals_direct_evaluation() {
        let n = 8;
        let kernel = super::super::kernel::novelty_kernel(n, 2.5);
        let small = super::super::kernel::novelty_kernel(4, 2.5);
        let p = |n_nov| SegmentParams::new(n_nov, 0, 0.0).unwrap();
        let (mut wide, mut narrow) = (Level::new(p(n)), Level::new(p(4)));
        let mut w = Window::new(n, 2, Distance::Euclidean, Store::F64);
        let mut logical: Vec<Vec<f64>> = vec![vec![0.0, 0.0]; n];
        let mut row = vec![f64::NAN; n];
        for t in 0..23 {
            let f = vec![(t as f64 * 0.7).sin(), (t as f64 * 0.3).cos() * t as f64];
            w.push(&f, &mut row);
            logical.remove(0);
            logical.push(f);
            let direct = brute_novelty(&logical, &kernel, Distance::Euclidean);
            assert!((wide.novelty(&row) - direct).abs() < 1e-12, "step {t}");
            let sub = brute_novelty(&logical[n - 4..], &small, Distance::Euclidean);
            assert!((narrow.novelty(&row) - sub).abs() < 1e-12, "step {t}");
        }
    }

    /// With the `f32` store a new frame's distances are the scalar distances from its exact
    /// values to the earlier frames rounded to `f32`, bit for bit, in every distance.
    #[test]
    fn f32_store_distances_are_to_the_rounded_frames() {
        let (n, dim) = (6, 5);
        let frames: Vec<Vec<f64>> =
            (0..15).map(|t| (0..dim).map(|e| ((t * 7 + e * 3) as f64 * 0.413).sin() * 1e3 + 0.1).collect()).collect();
        let rounded = |f: &[f64]| f.iter().map(|&x| x as f32 as f64).collect::<Vec<f64>>();
        for kind in [Distance::Euclidean, Distance::Cityblock, Distance::Cosine] {
            let mut w = Window::new(n, dim, kind, Store::F32);
            let mut exact_differs = false;
            let mut row = vec![f64::NAN; n];
            for (t, f) in frames.iter().enumerate() {
                w.push(f, &mut row);
                assert_eq!(row[0], 0.0);
                for k in 1..n.min(t + 1) {
                    let want = distance(kind, f, &rounded(&frames[t - k]));
                    assert_eq!(row[k].to_bits(), want.to_bits(), "{kind:?} frame {t} k {k}");
                    exact_differs |= distance(kind, f, &frames[t - k]) != want;
                }
            }
            assert!(exact_differs, "{kind:?}: the rounding must show in these frames");
        }
    }

    #[test]
    fn finish_resets_for_a_new_stream() {
        let params = SegmentParams::new(8, 3, 0.01).unwrap();
        let mut seg = OnlineSegmenter::new(params, 1).unwrap();
        let run = |seg: &mut OnlineSegmenter| {
            let mut b = Vec::new();
            for t in 0..40 {
                b.extend(seg.push(&[if t < 20 { 0.0 } else { 2.0 }]));
            }
            b.extend(seg.finish());
            b
        };
        let first = run(&mut seg);
        assert_eq!(seg.frames(), 0);
        assert_eq!(first, run(&mut seg));
        assert_eq!(first.iter().map(|b| b.frame).collect::<Vec<_>>(), vec![20]);
    }
}
