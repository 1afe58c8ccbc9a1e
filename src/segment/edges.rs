//! The row sums of the frames at a clip's two ends among themselves, gathered while a clip's
//! blocks compute their distances: the offline variant's padded corners need the sums of the
//! square blocks at the clip's start and end ([`super::offline`]), and every pair in them lies
//! in the band of lags the blocks already cover.

/// The distances of the frames at a clip's two ends among themselves, as row sums: what the
/// offline variant's corner blocks need ([`clip_pairs_novelty`](super::blocks::clip_pairs_novelty)).
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct Edges {
    /// `head[b]`: the sum of `d(b, x)` over the frames `x < b` (`b < edge`).
    pub(crate) head: Vec<f64>,
    /// `tail[i]`: the sum of `d(x, z)` over the frames `z > x`, for frame `x = frames - edge + i`.
    pub(crate) tail: Vec<f64>,
}

impl Edges {
    /// No pairs yet, for `edge` frames at each end.
    pub(crate) fn new(edge: usize) -> Self {
        Edges { head: vec![0.0; edge], tail: vec![0.0; edge] }
    }

    /// Gathers the pairs of step `t`'s new frame (clip frame `t`, of `frames`) with the
    /// `kmax` frames before it: `dist(k)` is its distance to the `k`-th before it.
    pub(crate) fn gather(&mut self, t: usize, frames: usize, kmax: usize, dist: impl Fn(usize) -> f64) {
        let edge = self.head.len();
        if t < edge {
            self.head[t] += (1..=t.min(kmax)).map(&dist).sum::<f64>();
        }
        // the earlier frame x = t - k in the last `edge` frames
        let first = frames - edge;
        if edge > 0 && t > first {
            for k in 1..=(t - first).min(kmax) {
                self.tail[t - k - first] += dist(k);
            }
        }
    }

    /// Adds another block's share.
    pub(crate) fn add(&mut self, other: &Edges) {
        self.head.iter_mut().zip(&other.head).for_each(|(a, b)| *a += b);
        self.tail.iter_mut().zip(&other.tail).for_each(|(a, b)| *a += b);
    }
}
