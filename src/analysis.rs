//! The pipeline from a loaded [`Clip`] to segments: point selection, gap filling (markers),
//! resampling to the analysis rate, feature frames, and one or several segmentation levels.

use crate::motion::{Clip, gaps};
use crate::segment::{self, Boundary, LevelResult, Mode, ParamError, SegmentOptions, SegmentParams};
use serde::Serialize;
use std::time::Instant;

/// Default analysis rate (frames per second), as in the paper.
pub const DEFAULT_FPS: f64 = 30.0;

/// Everything that decides a segmentation, apart from the motion itself.
#[derive(Clone, Debug, PartialEq)]
pub struct AnalysisOptions {
    /// Analysis frame rate (default 30).
    pub fps: f64,
    /// Derivative order of the features: 0 position, 1 velocity (default), 2 acceleration.
    pub derivative: u8,
    /// Offline (default) or online processing of the whole clip.
    pub mode: Mode,
    /// One entry per granularity level, coarse or fine in any order (default: one level
    /// with the default window of 8 s).
    pub levels: Vec<SegmentOptions>,
    /// Comma-separated point names or glob patterns; `None` uses every point.
    pub points: Option<String>,
    /// Whether to keep the smoothed novelty curves.
    pub curves: bool,
}

impl Default for AnalysisOptions {
    fn default() -> Self {
        AnalysisOptions {
            fps: DEFAULT_FPS,
            derivative: 1,
            mode: Mode::Offline,
            levels: vec![SegmentOptions::default()],
            points: None,
            curves: false,
        }
    }
}

/// A clip ready for the segmenter: selected points, gaps filled, at the analysis rate.
#[derive(Clone, Debug)]
pub struct Prepared {
    /// The clip at the analysis rate.
    pub clip: Clip,
    /// Frame rate of the source.
    pub source_fps: f64,
    /// Number of source frames.
    pub source_frames: usize,
    /// Number of gap values filled (markers only).
    pub gaps_filled: usize,
}

/// Selects points, fills marker gaps and resamples to `fps`.
pub fn prepare(clip: &Clip, points: Option<&str>, fps: f64) -> Result<Prepared, ParamError> {
    if !(fps.is_finite() && fps > 0.0) {
        return Err(ParamError(format!("analysis rate must be positive, got {fps}")));
    }
    if clip.frames == 0 || clip.points() == 0 {
        return Err(ParamError("the clip has no frames or no points".into()));
    }
    let mut selected = match points {
        Some(list) => clip.with_points(&crate::motion::select::select_indices(&clip.names, list).map_err(ParamError)?),
        None => clip.clone(),
    };
    let gaps_filled = if clip.format.is_markers() {
        let dim = selected.dim();
        gaps::fill_gaps(&mut selected.positions, dim)
    } else {
        0
    };
    Ok(Prepared { clip: selected.resampled(fps), source_fps: clip.fps, source_frames: clip.frames, gaps_filled })
}

/// A boundary with its times.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct BoundaryInfo {
    /// Analysis frame of the first frame of the new segment.
    pub frame: usize,
    /// Seconds (`frame / fps`).
    pub time: f64,
    /// Source frame, `round(time * source_fps)`.
    pub source_frame: usize,
    /// Smoothed novelty at the peak.
    pub novelty: f64,
}

/// A segment: from one boundary (or the start) to the next (or the end), end exclusive.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Segment {
    /// 0-based segment number.
    pub index: usize,
    /// First analysis frame.
    pub start_frame: usize,
    /// One past the last analysis frame.
    pub end_frame: usize,
    /// Start in seconds.
    pub start_time: f64,
    /// End in seconds (`end_frame / fps`).
    pub end_time: f64,
}

/// One level's result with times.
#[derive(Clone, Debug, PartialEq)]
pub struct LevelAnalysis {
    /// Parameters in frames.
    pub params: SegmentParams,
    /// Boundaries in ascending order.
    pub boundaries: Vec<BoundaryInfo>,
    /// Segments covering the whole clip.
    pub segments: Vec<Segment>,
    /// Smoothed novelty aligned to boundary frames (empty unless requested).
    pub curve: Vec<Option<f64>>,
}

/// Timing of the segmentation, in the paper's terms.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Timing {
    /// Duration of the source data, `frames / fps` (T_data).
    pub data_seconds: f64,
    /// Wall time of feature extraction and segmentation (T_comp).
    pub compute_seconds: f64,
    /// `data_seconds / compute_seconds`.
    pub realtime_factor: f64,
}

/// The result of [`analyze`].
#[derive(Clone, Debug)]
pub struct Analysis {
    /// Analysis frame rate.
    pub fps: f64,
    /// Number of analysis frames.
    pub frames: usize,
    /// Source frame rate.
    pub source_fps: f64,
    /// Number of source frames.
    pub source_frames: usize,
    /// Number of points used.
    pub points: usize,
    /// Processing mode.
    pub mode: Mode,
    /// Derivative order.
    pub derivative: u8,
    /// One result per level, in the order requested.
    pub levels: Vec<LevelAnalysis>,
    /// Timing.
    pub timing: Timing,
}

/// Segments a clip: [`prepare`], features, then every level.
pub fn analyze(clip: &Clip, opts: &AnalysisOptions) -> Result<Analysis, ParamError> {
    let levels: Vec<SegmentParams> = opts.levels.iter().map(|l| l.resolve(opts.fps)).collect::<Result<_, _>>()?;
    let prepared = prepare(clip, opts.points.as_deref(), opts.fps)?;
    analyze_prepared(&prepared, &levels, opts)
}

/// Segments an already prepared clip with resolved levels.
pub fn analyze_prepared(
    p: &Prepared,
    levels: &[SegmentParams],
    opts: &AnalysisOptions,
) -> Result<Analysis, ParamError> {
    let clip = &p.clip;
    if let Some(l) = levels.iter().find(|l| l.n_nov > clip.frames) {
        l.check_clip_len(clip.frames, opts.fps)?;
    }
    let start = Instant::now();
    let features = segment::features(&clip.positions, clip.dim(), opts.derivative)?;
    let results = segment::segment_levels(&features, clip.dim(), levels, opts.mode, opts.curves)?;
    let compute_seconds = start.elapsed().as_secs_f64();
    let data_seconds = p.source_frames as f64 / p.source_fps;
    Ok(Analysis {
        fps: opts.fps,
        frames: clip.frames,
        source_fps: p.source_fps,
        source_frames: p.source_frames,
        points: clip.points(),
        mode: opts.mode,
        derivative: opts.derivative,
        levels: results
            .into_iter()
            .map(|r| level_analysis(r, clip.frames, opts.fps, p.source_fps, p.source_frames))
            .collect(),
        timing: Timing {
            data_seconds,
            compute_seconds,
            realtime_factor: if compute_seconds > 0.0 { data_seconds / compute_seconds } else { f64::INFINITY },
        },
    })
}

/// Adds times, source frames and segments to a level's raw result.
pub fn level_analysis(r: LevelResult, frames: usize, fps: f64, source_fps: f64, source_frames: usize) -> LevelAnalysis {
    let boundaries: Vec<BoundaryInfo> = r
        .boundaries
        .iter()
        .map(|b: &Boundary| boundary_info(b.frame, b.novelty, fps, source_fps, source_frames))
        .collect();
    LevelAnalysis {
        segments: segments_from(&boundaries.iter().map(|b| b.frame).collect::<Vec<_>>(), frames, fps),
        params: r.params,
        boundaries,
        curve: r.curve,
    }
}

/// A boundary's times: `time = frame / fps`, `source_frame = round(time * source_fps)`
/// (kept inside the source clip).
pub fn boundary_info(frame: usize, novelty: f64, fps: f64, source_fps: f64, source_frames: usize) -> BoundaryInfo {
    let time = frame as f64 / fps;
    let source_frame = ((time * source_fps).round() as usize).min(source_frames.saturating_sub(1));
    BoundaryInfo { frame, time, source_frame, novelty }
}

/// Segments between ascending boundary frames over `frames` frames.
pub fn segments_from(boundaries: &[usize], frames: usize, fps: f64) -> Vec<Segment> {
    let mut edges = Vec::with_capacity(boundaries.len() + 2);
    edges.push(0);
    edges.extend(boundaries.iter().copied().filter(|&b| b > 0 && b < frames));
    edges.push(frames);
    edges
        .windows(2)
        .enumerate()
        .map(|(index, w)| Segment {
            index,
            start_frame: w[0],
            end_frame: w[1],
            start_time: w[0] as f64 / fps,
            end_time: w[1] as f64 / fps,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segments_cover_the_clip() {
        let s = segments_from(&[10, 25], 40, 10.0);
        assert_eq!(s.len(), 3);
        assert_eq!((s[0].start_frame, s[0].end_frame), (0, 10));
        assert_eq!((s[2].start_frame, s[2].end_frame, s[2].end_time), (25, 40, 4.0));
        assert_eq!(segments_from(&[], 5, 1.0).len(), 1);
    }

    #[test]
    fn source_frames_round_and_clamp() {
        let b = boundary_info(137, 1.0, 30.0, 120.0, 4579);
        assert_eq!(b.source_frame, 548);
        assert!((b.time - 4.566666666666666).abs() < 1e-12);
        assert_eq!(boundary_info(10, 1.0, 30.0, 60.0, 15).source_frame, 14);
    }
}
