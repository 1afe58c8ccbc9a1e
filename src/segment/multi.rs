//! Several granularities in one pass (ALGORITHM.md section 7): one window of the largest
//! `n_nov` holds every smaller window as its newest frames, so one distance matrix serves
//! every level; each level adds only its kernel dot product, filter and peak test.

use super::online::{Level, LevelResult, NoveltyPeak, Step, Window, with_flush_buffers, with_rows_buffer};
use super::params::{ParamError, SegmentParams, Store, check_levels};

/// Online segmenter for several levels sharing one window and one distance matrix.
/// Each level gives exactly what an [`OnlineSegmenter`](super::OnlineSegmenter) with the
/// same parameters would.
#[derive(Clone, Debug)]
pub struct MultiSegmenter {
    window: Window,
    levels: Vec<Level>,
    dim: usize,
    data_frames: usize,
    steps: Vec<Step>,
    block_steps: Vec<Step>,
}

impl MultiSegmenter {
    /// A segmenter for the given levels (any order; all must use the same distance).
    pub fn new(levels: &[SegmentParams], dim: usize) -> Result<Self, ParamError> {
        Self::with_store(levels, dim, Store::F64)
    }

    /// [`new`](Self::new) with the window's frames kept in `store` (`Store::F32`: half the
    /// memory, distances to frames rounded to `f32`).
    pub fn with_store(levels: &[SegmentParams], dim: usize, store: Store) -> Result<Self, ParamError> {
        let first = check_levels(levels, dim)?;
        let n = levels.iter().map(|p| p.n_nov).max().unwrap_or(first.n_nov);
        Ok(MultiSegmenter {
            window: Window::new(n, dim, first.distance, store),
            levels: levels.iter().copied().map(Level::new).collect(),
            dim,
            data_frames: 0,
            steps: vec![Step { frame: 0, smoothed: 0.0, boundary: None }; levels.len()],
            block_steps: Vec::new(),
        })
    }

    /// The levels' parameters, in the order given.
    pub fn params(&self) -> impl Iterator<Item = &SegmentParams> {
        self.levels.iter().map(|l| &l.params)
    }

    /// Data frames pushed since construction or the last finish.
    pub fn frames(&self) -> usize {
        self.data_frames
    }

    /// Feeds one feature frame; returns one [`Step`] per level, in the order given.
    ///
    /// # Panics
    /// If `frame.len() != dim`.
    pub fn push(&mut self, frame: &[f64]) -> &[Step] {
        assert_eq!(frame.len(), self.dim, "feature frame length");
        self.data_frames += 1;
        let (window, levels, steps) = (&mut self.window, &mut self.levels, &mut self.steps);
        with_rows_buffer(window.width(), |row| {
            window.push(frame, row);
            for (level, out) in levels.iter_mut().zip(steps.iter_mut()) {
                *out = level.step(row);
            }
        });
        &self.steps
    }

    /// Feeds several frames (`b * dim` values, `b` at most
    /// [`MAX_MANY`](super::MAX_MANY)); returns `b` rows of one [`Step`] per level, what
    /// `b` calls of [`push`](Self::push) would have returned one after the other. The stored
    /// frames are read once for the whole block: a live crowd fed in blocks moves a fraction
    /// of the memory.
    ///
    /// # Panics
    /// If the length is not a multiple of `dim` or the block is longer than `MAX_MANY`.
    pub fn push_block(&mut self, frames: &[f64]) -> &[Step] {
        assert!(frames.len().is_multiple_of(self.dim), "feature frame length");
        let b = frames.len() / self.dim;
        assert!(b <= super::lanes::MAX_MANY, "at most {} frames per block", super::lanes::MAX_MANY);
        self.data_frames += b;
        let levels = self.levels.len();
        self.block_steps.clear();
        self.block_steps.resize(b * levels, Step { frame: 0, smoothed: 0.0, boundary: None });
        // a block holds at most a window of frames, so each stays in its slot while the
        // others of its block are measured against it
        let (n, dim) = (self.window.width(), self.dim);
        let mut novelty = [0.0; super::lanes::MAX_MANY];
        let (window, all, steps) = (&mut self.window, &mut self.levels, &mut self.block_steps);
        for (part, chunk) in frames.chunks(n * dim).enumerate() {
            let c = chunk.len() / dim;
            with_rows_buffer(c * n, |rows| {
                window.push_block(chunk, rows);
                for (l, level) in all.iter_mut().enumerate() {
                    level.novelties(rows, n, &mut novelty[..c]);
                    for (i, &v) in novelty[..c].iter().enumerate() {
                        steps[(part * n + i) * levels + l] = level.smooth_and_test(v);
                    }
                }
            });
        }
        &self.block_steps
    }

    /// Sets aside the buffers for blocks of up to `frames` frames (so that
    /// [`push_block`](Self::push_block) allocates nothing).
    pub fn reserve_block(&mut self, frames: usize) {
        self.window.reserve_block(frames);
        let want = frames.min(super::lanes::MAX_MANY) * self.levels.len();
        self.block_steps.reserve(want.saturating_sub(self.block_steps.len()));
    }

    /// Ends a finite clip: each level gets its own flush; `on_step(level, step)` sees every
    /// flush step (boundaries at or past the clip's end removed). Then resets.
    pub fn finish_steps(&mut self, mut on_step: impl FnMut(usize, Step)) {
        let m = self.data_frames;
        let longest = self.levels.iter().map(|l| l.params.flush_len()).max().unwrap_or(0);
        let (n, dim) = (self.window.width(), self.dim);
        let (window, levels) = (&mut self.window, &mut self.levels);
        with_flush_buffers(n, dim, |row, zeros| {
            for k in 0..longest {
                window.push(zeros, row);
                for (i, level) in levels.iter_mut().enumerate() {
                    // a level stops where its own run would, so results are identical
                    if k < level.params.flush_len() {
                        let mut s = level.step(row);
                        s.boundary = s.boundary.filter(|b| b.frame < m);
                        on_step(i, s);
                    }
                }
            }
        });
        self.reset();
    }

    /// Ends a finite clip and returns the flush's boundaries as `(level, boundary)`.
    pub fn finish(&mut self) -> Vec<(usize, NoveltyPeak)> {
        let mut out = Vec::new();
        self.finish_steps(|i, s| out.extend(s.boundary.map(|b| (i, b))));
        out
    }

    /// Heap bytes this segmenter holds (not counted: the kernels, shared by every segmenter
    /// of the same widths, and the new frames' distances, one buffer per thread).
    pub fn heap_bytes(&self) -> usize {
        self.window.heap_bytes()
            + self.levels.iter().map(Level::heap_bytes).sum::<usize>()
            + self.levels.capacity() * size_of::<Level>()
            + (self.steps.capacity() + self.block_steps.capacity()) * size_of::<Step>()
    }

    /// Forgets all frames.
    pub fn reset(&mut self) {
        self.window.reset();
        self.levels.iter_mut().for_each(Level::reset);
        self.data_frames = 0;
    }
}

/// Runs several levels online over a finite clip in one pass.
pub fn segment_online_multi(
    features: &[f64],
    dim: usize,
    levels: &[SegmentParams],
    want_curve: bool,
) -> Result<Vec<LevelResult>, ParamError> {
    super::online::segment_online_batched(features, dim, levels, want_curve)
}

#[cfg(test)]
mod tests {
    use super::super::params::Distance;
    use super::*;

    /// Blocks of any length give, step for step and bit for bit, what single frames give:
    /// blocks that wrap the ring, a block longer than a narrow level's window or than the
    /// whole window, every distance, both stores (values that `f32` cannot hold exactly).
    #[test]
    fn blocks_equal_single_frames_exactly() {
        let dim = 4;
        let f: Vec<f64> = (0..200 * dim)
            .map(|i| ((i as f64 * 0.37).sin() * 3.0 + (i / 160) as f64).round() * 0.5 + (i as f64 * 0.71).cos() * 1e-3)
            .collect();
        for (kind, store) in [Distance::Euclidean, Distance::Cityblock, Distance::Cosine]
            .into_iter()
            .flat_map(|k| [(k, Store::F64), (k, Store::F32)])
        {
            // a narrow window alone: blocks longer than the window are split
            for widths in [&[12usize, 4][..], &[4][..]] {
                let levels: Vec<SegmentParams> = widths
                    .iter()
                    .map(|&n| SegmentParams { distance: kind, ..SegmentParams::new(n, 3, 0.0).unwrap() })
                    .collect();
                let mut one = MultiSegmenter::with_store(&levels, dim, store).unwrap();
                let mut blocks = MultiSegmenter::with_store(&levels, dim, store).unwrap();
                let mut want = Vec::new();
                for frame in f.chunks_exact(dim) {
                    want.extend_from_slice(one.push(frame));
                }
                let mut got = Vec::new();
                let (mut at, mut size) = (0, 1);
                while at < 200 {
                    let b = size.min(200 - at);
                    got.extend_from_slice(blocks.push_block(&f[at * dim..(at + b) * dim]));
                    at += b;
                    size = size % 7 + 1;
                }
                assert_eq!(got.len(), want.len());
                assert!(want.iter().any(|s| s.smoothed != 0.0), "a curve to compare");
                for (i, (g, w)) in got.iter().zip(&want).enumerate() {
                    assert_eq!(g.frame, w.frame);
                    assert_eq!(g.smoothed.to_bits(), w.smoothed.to_bits(), "{kind:?} {store:?} step {i}");
                    assert_eq!(g.boundary, w.boundary);
                }
            }
        }
    }
}
