//! The segmenter: ALGORITHM.md made code, free of Bevy and of file formats.
//!
//! - [`kernel`]: the checkerboard and filter kernels (section 2);
//! - [`features`](mod@features): derivative feature frames and distances (section 1);
//! - [`online`]: the incremental online algorithm (sections 3 and 4);
//! - [`offline`]: the whole-clip variant with corner-average padding (section 5);
//! - [`multi`]: several granularities sharing one window (section 7);
//! - [`params`]: parameters in seconds or frames (sections 2 and 6).

pub mod blocks;
mod cpu;
mod diagonal;
mod edges;
pub mod features;
pub mod gemm;
mod gram;
pub mod kernel;
pub(crate) mod lanes;
pub mod multi;
pub mod offline;
pub mod online;
pub mod params;
mod pool;
mod tiles;
mod window;

pub use features::{Derivative, distance, features};
pub use lanes::MAX_MANY;
pub use multi::{MultiSegmenter, segment_online_multi};
pub use offline::{DistanceBand, segment_offline, segment_offline_band};
pub use online::{LevelResult, NoveltyPeak, OnlineSegmenter, Step, segment_online};
pub use params::{Distance, ParamError, SegmentOptions, SegmentParams, Store, Width};
pub use pool::{AWAKE, threads, wake};

/// Lets the whole-clip novelty of one call use up to `n` threads (at least 1), made now and
/// kept. The library starts at 1: the plugin and `batch` already spread their work over
/// the cores; the `segment`, `cut` and `bench` commands set the number of cores. The result
/// does not depend on it (blocks of steps are summed in the same order whoever computes
/// them). If the threads cannot be made, the novelty runs on the calling thread.
pub fn set_threads(n: usize) {
    pool::start(n, blocks::warm);
}

use serde::{Deserialize, Serialize};

/// Whole-clip processing: the online algorithm with its final flush, or the offline variant.
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect))]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// Whole clip at once, no edge artefacts (the default for files).
    #[default]
    Offline,
    /// Frame by frame, as a live stream would be, then flushed.
    Online,
}

impl Mode {
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Offline => "offline",
            Mode::Online => "online",
        }
    }
}

/// Most distances a [`DistanceBand`] is meant to hold (frames x widest window; 800 MB of
/// `f64`). `segment_levels` keeps no band: its offline sums take the diagonal form.
pub const MAX_BAND_VALUES: usize = 100_000_000;

/// Segments feature frames (`frames * dim`) at one or several levels. Offline levels
/// share one distance band, online levels one window.
pub fn segment_levels(
    features: &[f64],
    dim: usize,
    levels: &[SegmentParams],
    mode: Mode,
    want_curve: bool,
) -> Result<Vec<LevelResult>, ParamError> {
    Ok(segment_levels_each(&[(features, dim, levels)], mode, want_curve)?.remove(0))
}

/// [`segment_levels`] of several feature sets (`(features, dim, levels)`: an analysis's
/// rates, say) at once: offline, their blocks share the threads in one pass.
pub fn segment_levels_each(
    clips: &[(&[f64], usize, &[SegmentParams])],
    mode: Mode,
    want_curve: bool,
) -> Result<Vec<Vec<LevelResult>>, ParamError> {
    for &(features, dim, levels) in clips {
        if levels.is_empty() {
            return Err(ParamError::unusable("at least one level is needed"));
        }
        for p in levels {
            p.validate()?;
        }
        let m = features.len() / dim.max(1);
        if mode == Mode::Offline
            && let Some(p) = levels.iter().find(|p| p.n_nov > m)
        {
            return Err(online::clip_too_short(p, m));
        }
    }
    if mode == Mode::Online {
        return clips
            .iter()
            .map(|&(features, dim, levels)| match levels {
                [one] => Ok(vec![segment_online(features, dim, *one, want_curve)?]),
                _ => segment_online_multi(features, dim, levels, want_curve),
            })
            .collect();
    }
    // the levels of one clip with one distance share their distances (they normally all
    // do): one group each, every group's blocks in one pass
    let mut groups: Vec<(usize, Vec<usize>, Vec<SegmentParams>)> = Vec::new();
    for (c, &(_, _, levels)) in clips.iter().enumerate() {
        for (i, p) in levels.iter().enumerate() {
            match groups.iter_mut().find(|(gc, _, g)| *gc == c && g[0].distance == p.distance) {
                Some((_, at, g)) => {
                    at.push(i);
                    g.push(*p);
                }
                None => groups.push((c, vec![i], vec![*p])),
            }
        }
    }
    let inputs: Vec<(&[f64], usize, &[SegmentParams])> =
        groups.iter().map(|(c, _, g)| (clips[*c].0, clips[*c].1, g.as_slice())).collect();
    let mut out: Vec<Vec<Option<LevelResult>>> = clips.iter().map(|c| vec![None; c.2.len()]).collect();
    for ((c, at, _), results) in groups.iter().zip(offline::segment_offline_each(&inputs, want_curve)) {
        for (&i, r) in at.iter().zip(results) {
            out[*c][i] = Some(r);
        }
    }
    Ok(out.into_iter().map(|l| l.into_iter().map(|r| r.expect("every level segmented")).collect()).collect())
}
