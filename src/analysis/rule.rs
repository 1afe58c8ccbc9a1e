//! The boundary rules: the prominent-peak rule in the terms users think in ([`PeakRule`]),
//! resolved to the picker's frames, and the strength the paper's rule (every maximum at or
//! above theta) reports, for files and streams alike.

use crate::method::peaks::PeakOptions;
use crate::segment::{LevelResult, ParamError};

/// Peak selection in the terms users think in: seconds, and values relative to the curve.
/// See [`crate::method::peaks`].
#[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect))]
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PeakRule {
    /// Minimum segment length (and distance between boundaries), seconds; `None` is a
    /// quarter of the window (the filter's width), so it follows the granularity.
    pub min_length: Option<f64>,
    /// How far on each side a peak's prominence is measured, as a fraction of the window.
    pub horizon: f64,
    /// Minimum prominence as a multiple of the curve's running mean.
    pub min_prominence: f64,
    /// Minimum strength (prominence / height), 0..1.
    pub min_strength: f64,
}

impl Default for PeakRule {
    fn default() -> Self {
        PeakRule { min_length: None, horizon: 0.5, min_prominence: 0.5, min_strength: 0.2 }
    }
}

impl PeakRule {
    /// The frame-based settings for a level of kernel width `n_nov` at `fps`.
    pub fn resolve(&self, n_nov: usize, fps: f64) -> Result<PeakOptions, ParamError> {
        let bad = |name: &str, v: f64| ParamError::range(name, "a number >= 0", v);
        let min_length = self.min_length.unwrap_or(n_nov as f64 / fps / 4.0);
        for (name, v) in
            [("min length", min_length), ("peak horizon", self.horizon), ("min prominence", self.min_prominence)]
        {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(name, v));
            }
        }
        if !(0.0..=1.0).contains(&self.min_strength) {
            return Err(ParamError::range("min strength", "between 0 and 1", self.min_strength));
        }
        if min_length > 3600.0 || self.horizon > 10.0 {
            return Err(ParamError::unusable("min length is at most 3600 s and the peak horizon at most 10 windows"));
        }
        Ok(PeakOptions {
            gap: ((min_length * fps).round() as usize).max(1),
            horizon: ((self.horizon * n_nov as f64).round() as usize).max(1),
            min_prominence: self.min_prominence,
            min_strength: self.min_strength,
            warm: n_nov,
        })
    }
}

/// Each boundary's strength where every maximum is kept (the paper's rule, which decides at
/// the peak): how far the curve rose to it within half a window before it, over its height
/// ([`paper_strength`]), so that a live stream, which cannot wait for the other side, reports
/// the same value.
pub(super) fn strengths(r: &LevelResult) -> Vec<f64> {
    let at = |i: usize| r.curve.get(i).copied().flatten();
    r.boundaries.iter().map(|b| paper_strength(b.novelty, b.frame, r.params.n_nov, at)).collect()
}

/// The strength of a boundary of the paper's rule at frame `c` with smoothed novelty `v`, for
/// a window of `n_nov` frames: its [`rise`](crate::method::peaks::rise) within `n_nov / 2`
/// frames over `v`, in 0..1. Files and live streams both take it from here.
pub(crate) fn paper_strength(v: f64, c: usize, n_nov: usize, value_at: impl Fn(usize) -> Option<f64>) -> f64 {
    if !(v > 0.0) {
        return 0.0;
    }
    (crate::method::peaks::rise(v, c, paper_horizon(n_nov), value_at) / v).clamp(0.0, 1.0)
}

/// How far back (frames) the paper's rule measures a boundary's strength: half a window.
pub(crate) fn paper_horizon(n_nov: usize) -> usize {
    (n_nov / 2).max(1)
}
