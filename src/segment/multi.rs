//! Several granularities in one pass (ALGORITHM.md section 7): one window of the largest
//! `n_nov` holds every smaller window as its newest frames, so one distance matrix serves
//! every level; each level adds only its kernel dot product, filter and peak test.

use super::online::{Boundary, Level, LevelResult, Step, Window, clip_too_short};
use super::params::{ParamError, SegmentParams};

/// Online segmenter for several levels sharing one window and one distance matrix.
/// Each level gives exactly what an [`OnlineSegmenter`](super::OnlineSegmenter) with the
/// same parameters would.
#[derive(Clone, Debug)]
pub struct MultiSegmenter {
    window: Window,
    levels: Vec<Level>,
    dim: usize,
    data_frames: usize,
    zeros: Vec<f64>,
    steps: Vec<Step>,
}

impl MultiSegmenter {
    /// A segmenter for the given levels (any order; all must use the same distance).
    pub fn new(levels: &[SegmentParams], dim: usize) -> Result<Self, ParamError> {
        let first = levels.first().ok_or_else(|| ParamError("at least one level is needed".into()))?;
        for p in levels {
            p.validate()?;
        }
        if levels.iter().any(|p| p.distance != first.distance) {
            return Err(ParamError("all levels must use the same distance".into()));
        }
        if dim == 0 {
            return Err(ParamError("feature frames must have at least one value".into()));
        }
        let n = levels.iter().map(|p| p.n_nov).max().unwrap_or(first.n_nov);
        Ok(MultiSegmenter {
            window: Window::new(n, dim, first.distance),
            levels: levels.iter().copied().map(Level::new).collect(),
            dim,
            data_frames: 0,
            zeros: vec![0.0; dim],
            steps: vec![Step { frame: 0, smoothed: 0.0, boundary: None }; levels.len()],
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
        self.window.push(frame);
        for (level, out) in self.levels.iter_mut().zip(&mut self.steps) {
            *out = level.step(&self.window);
        }
        &self.steps
    }

    /// Ends a finite clip: each level gets its own flush; `on_step(level, step)` sees every
    /// flush step (boundaries at or past the clip's end removed). Then resets.
    pub fn finish_steps(&mut self, mut on_step: impl FnMut(usize, Step)) {
        let m = self.data_frames;
        let longest = self.levels.iter().map(|l| l.params.flush_len()).max().unwrap_or(0);
        for k in 0..longest {
            self.window.push(&self.zeros);
            for (i, level) in self.levels.iter_mut().enumerate() {
                // a level stops where its own run would, so results are identical
                if k < level.params.flush_len() {
                    let mut s = level.step(&self.window);
                    s.boundary = s.boundary.filter(|b| b.frame < m);
                    on_step(i, s);
                }
            }
        }
        self.reset();
    }

    /// Ends a finite clip and returns the flush's boundaries as `(level, boundary)`.
    pub fn finish(&mut self) -> Vec<(usize, Boundary)> {
        let mut out = Vec::new();
        self.finish_steps(|i, s| out.extend(s.boundary.map(|b| (i, b))));
        out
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
    let m = features.len() / dim.max(1);
    if let Some(p) = levels.iter().find(|p| p.n_nov > m) {
        return Err(clip_too_short(p, m));
    }
    super::online::segment_online_batched(features, dim, levels, want_curve)
}
