//! The pipeline from a loaded [`Clip`] to segments: point selection, gap filling (markers),
//! resampling to the analysis rate, feature frames, and one or several segmentation levels.

pub mod feet;
pub mod granularity;
mod ladder;
pub mod live;
pub mod locomotion;
pub mod loops;
pub mod mix;
mod route;
mod rule;
pub mod scales;
pub mod settings;
pub mod stream;

use crate::kinds::KindOptions;
use crate::method::body::{BodyFeatures, BodyOptions, BodyRig, FeatureKind, body_features, tallest_axis};
use crate::method::peaks::{PeakOptions, pick_peaks};
use crate::motion::{Clip, gaps};
use crate::segment::{self, LevelResult, Mode, NoveltyPeak, ParamError, SegmentOptions, SegmentParams, Width};
use granularity::{WindowChoice, analyze_auto};
mod boundary;
pub use boundary::{Boundary, BoundaryState, Segment, boundary_info, segments_from};
pub use rule::PeakRule;
use rule::strengths;
pub(crate) use rule::{paper_horizon, paper_strength};
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Default analysis rate (frames per second), as in the paper.
pub const DEFAULT_FPS: f64 = 30.0;

/// Everything that decides a segmentation, apart from the motion itself.
#[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect))]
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
    /// Which feature frames are compared (default: body-centric).
    pub features: FeatureKind,
    /// Weights and window of the body-centric features.
    pub body: BodyOptions,
    /// Peak selection by prominence; `None` keeps every local maximum above theta (the paper).
    pub peaks: Option<PeakRule>,
    /// How segments are grouped into kinds (body-centric features only).
    pub kinds: KindOptions,
}

impl Default for AnalysisOptions {
    fn default() -> Self {
        AnalysisOptions {
            fps: DEFAULT_FPS,
            derivative: 1,
            mode: Mode::Offline,
            levels: vec![SegmentOptions { window: Width::Auto(1.0), ..Default::default() }],
            points: None,
            curves: false,
            features: FeatureKind::Body,
            body: BodyOptions::default(),
            peaks: Some(PeakRule::default()),
            kinds: KindOptions::default(),
        }
    }
}

impl AnalysisOptions {
    /// The paper's method exactly: world velocity features and every local maximum of the
    /// smoothed novelty at or above theta (reproduces the author's script).
    pub fn paper() -> Self {
        AnalysisOptions {
            features: FeatureKind::World,
            peaks: None,
            levels: vec![SegmentOptions::default()],
            ..Default::default()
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
        return Err(ParamError::range("analysis rate", "positive", fps));
    }
    if clip.frames == 0 || clip.points() == 0 {
        return Err(ParamError::unusable("the clip has no frames or no points"));
    }
    let selected = match points {
        Some(list) => std::borrow::Cow::Owned(
            clip.with_points(
                &crate::motion::select::select_indices(&clip.names, list)
                    .map_err(|e| ParamError::unusable(e.to_string()))?,
            ),
        ),
        None => std::borrow::Cow::Borrowed(clip),
    };
    // (the frames are copied to fill gaps only when there are some)
    let (filled, gaps_filled) = gaps::filled(&selected);
    let clip_at_fps = filled.try_resampled(fps).map_err(|e| ParamError::unusable(e.to_string()))?;
    Ok(Prepared { clip: clip_at_fps, source_fps: clip.fps, source_frames: clip.frames, gaps_filled })
}

/// One level's result with times.
#[derive(Clone, Debug, PartialEq)]
pub struct LevelAnalysis {
    /// Parameters in frames.
    pub params: SegmentParams,
    /// Boundaries in ascending order.
    pub boundaries: Vec<Boundary>,
    /// Segments covering the whole clip.
    pub segments: Vec<Segment>,
    /// Smoothed novelty aligned to boundary frames (empty unless requested).
    pub curve: Vec<Option<f64>>,
    /// The segments' descriptors, from which their kinds were formed (body-centric features
    /// only): what a library index keeps to group and search takes without reloading them.
    pub described: Option<crate::kinds::Described>,
    /// The peak selection the boundaries were picked with (`None`: every local maximum).
    pub peaks: Option<PeakOptions>,
    /// Every boundary of every scale, fine to coarse joined (an automatic window; a fixed
    /// window: its boundaries), each with its scale: `boundaries` are those at this level's
    /// scale or coarser, and [`LevelAnalysis::at_scale`] gives those of any other.
    pub nested: Vec<Boundary>,
}

impl LevelAnalysis {
    /// The boundaries that persist at a window of `seconds` or wider (of [`nested`](Self::nested);
    /// the level's own are `at_scale` of its window): a coarser choice only removes boundaries.
    pub fn at_scale(&self, seconds: f64) -> Vec<Boundary> {
        // (scales are central windows in whole frames: a little slack for their rounding)
        self.nested.iter().filter(|b| b.scale >= seconds - 1e-6).copied().collect()
    }
}

/// Timing of the segmentation, in the paper's terms.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Timing {
    /// Duration of the source data, `frames / fps` (T_data).
    pub data_seconds: f64,
    /// Wall time of feature extraction and segmentation (T_comp).
    pub compute_seconds: f64,
    /// `data_seconds / compute_seconds` (written as `null` when not finite, read back as NaN).
    #[serde(deserialize_with = "null_as_nan")]
    pub realtime_factor: f64,
}

fn null_as_nan<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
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
    /// How the automatic window was chosen, when a level asked for one.
    pub window_choice: Option<WindowChoice>,
    /// Feature frames used.
    pub features: FeatureKind,
    /// Weights and window of the body-centric features (when used).
    pub body: BodyOptions,
    /// Peak selection used (`None`: every local maximum at or above theta).
    pub peaks: Option<PeakRule>,
    /// Timing.
    pub timing: Timing,
}

/// Segments a clip: [`prepare`], features, the automatic window if asked for, then every
/// level.
pub fn analyze(clip: &Clip, opts: &AnalysisOptions) -> Result<Analysis, ParamError> {
    // check what can be checked before any work
    for l in opts.levels.iter().filter(|l| !matches!(l.window, Width::Auto(_))) {
        l.resolve(opts.fps)?;
    }
    let prepared = prepare(clip, opts.points.as_deref(), opts.fps)?;
    let mut a = analyze_prepared(&prepared, opts)?;
    // what each segment is as locomotion, from the whole clip at its own rate
    let loco = locomotion::ClipLocomotion::of(clip);
    for l in &mut a.levels {
        for s in &mut l.segments {
            s.locomotion = Some(loco.between(s.start_time, s.end_time));
        }
    }
    Ok(a)
}

/// Segments an already prepared clip.
pub fn analyze_prepared(p: &Prepared, opts: &AnalysisOptions) -> Result<Analysis, ParamError> {
    let clip = &p.clip;
    if opts.levels.is_empty() {
        return Err(ParamError::unusable("at least one level is needed"));
    }
    let start = Instant::now();
    // the novelty's threads wake while the features are computed
    segment::wake();
    let (features, dim) = feature_frames(clip, opts)?;
    // the explicit levels in one pass (they share the distances), each automatic one as its
    // octave of widths (granularity.rs)
    let explicit: Vec<SegmentParams> = opts
        .levels
        .iter()
        .filter(|l| !matches!(l.window, Width::Auto(_)))
        .map(|l| l.resolve(opts.fps))
        .collect::<Result<_, _>>()?;
    if let Some(l) = explicit.iter().find(|l| l.n_nov > clip.frames) {
        l.check_clip_len(clip.frames, opts.fps)?;
    }
    let mut fixed = if explicit.is_empty() {
        Vec::new()
    } else {
        segment::segment_levels(&features, dim, &explicit, opts.mode, true)?
    }
    .into_iter();
    let mut window_choice = None;
    let mut picked = Vec::with_capacity(opts.levels.len());
    for l in &opts.levels {
        if let Width::Auto(f) = l.window {
            let auto = analyze_auto(&features, dim, opts.fps, f, l, opts.peaks.as_ref(), opts.mode)?;
            window_choice.get_or_insert(auto.choice);
            // each boundary's strength, scale and strength there
            let marks = auto.strengths.iter().zip(&auto.scales).map(|(&s, &(scale, at))| (s, scale, at)).collect();
            picked.push((auto.result, marks, opts.peaks.map(|_| auto.peaks), Some(auto.nested)));
            continue;
        }
        let mut r = fixed.next().expect("one result per explicit level");
        match &opts.peaks {
            Some(rule) => {
                let peaks = rule.resolve(r.params.n_nov, opts.fps)?;
                let (boundaries, st) = pick_boundaries(&r.curve, peaks, clip.frames);
                r.boundaries = boundaries;
                let marks = own_scale(&st, &r.params, opts.fps);
                picked.push((r, marks, Some(peaks), None));
            }
            None => {
                // the paper's rule keeps every maximum; a strength is still reported
                let marks = own_scale(&strengths(&r), &r.params, opts.fps);
                picked.push((r, marks, None, None));
            }
        }
    }
    // the kinds are part of the computation: timed after them
    let levels: Vec<LevelAnalysis> = picked
        .into_iter()
        .enumerate()
        .map(|(level, (mut r, marks, peaks, nested))| {
            if !opts.curves {
                r.curve = Vec::new();
            }
            let mut l = level_analysis(r, clip.frames, opts.fps, p.source_fps, p.source_frames);
            l.peaks = peaks;
            for (b, (strength, scale, scale_strength)) in l.boundaries.iter_mut().zip(marks) {
                (b.level, b.strength, b.scale, b.scale_strength) = (level, strength, scale, scale_strength);
            }
            l.nested = match nested {
                Some(nested) => nested
                    .into_iter()
                    .map(|(n, scale)| Boundary {
                        level,
                        strength: n.at.strength,
                        scale,
                        scale_strength: n.scale_strength,
                        ..boundary_info(n.at.frame, n.at.novelty, opts.fps, p.source_fps, p.source_frames)
                    })
                    .collect(),
                None => l.boundaries.clone(),
            };
            if opts.features == FeatureKind::Body {
                // kinds compare body-centric descriptors; world features depend on
                // where the body is, so they get none
                let spans: Vec<(usize, usize)> = l.segments.iter().map(|s| (s.start_frame, s.end_frame)).collect();
                let o = opts.kinds;
                let described = crate::kinds::Described::new(&features, dim, &spans, o.trim);
                if let Some(k) = described.group(o.factor) {
                    l.segments.iter_mut().zip(k.kind).for_each(|(s, k)| s.kind = Some(k));
                }
                l.described = Some(described);
            }
            l
        })
        .collect();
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
        window_choice,
        features: opts.features,
        body: opts.body,
        peaks: opts.peaks,
        levels,
        timing: Timing {
            data_seconds,
            compute_seconds,
            realtime_factor: if compute_seconds > 0.0 { data_seconds / compute_seconds } else { f64::INFINITY },
        },
    })
}

/// The feature frames of a prepared clip and their width.
pub fn feature_frames(clip: &Clip, opts: &AnalysisOptions) -> Result<(Vec<f64>, usize), ParamError> {
    let dim = match opts.features {
        FeatureKind::World => clip.dim(),
        FeatureKind::Body => BodyFeatures::dim_for(clip.points()),
    };
    crate::motion::check_size(clip.frames as f64, dim, "the feature frames")
        .map_err(|e| ParamError::unusable(e.to_string()))?;
    match opts.features {
        FeatureKind::World => Ok((segment::features(&clip.positions, clip.dim(), opts.derivative)?, clip.dim())),
        FeatureKind::Body => {
            // the order is unused here, but a bad one is still a mistake worth reporting
            segment::Derivative::new(opts.derivative, clip.dim())?;
            let rig = body_rig(clip);
            Ok((body_features(&clip.positions, &rig, opts.body, opts.fps)?, BodyFeatures::dim_for(clip.points())))
        }
    }
}

/// Where the body is: a skeleton's root and hips (Y up), or a marker set's centroid with
/// the axis along which the body is tallest as up.
pub fn body_rig(clip: &Clip) -> BodyRig {
    if clip.format.is_markers() || clip.parents.iter().all(|p| p.is_none()) {
        BodyRig::markers(clip.points(), tallest_axis(&clip.positions, clip.points()))
    } else {
        BodyRig::skeleton(&clip.parents, clip.frame(0))
    }
}

/// The boundaries `peaks` picks on a level's curve, inside a clip of `frames` frames, and
/// their strengths.
fn pick_boundaries(curve: &[Option<f64>], peaks: PeakOptions, frames: usize) -> (Vec<NoveltyPeak>, Vec<f64>) {
    pick_peaks(curve, peaks)
        .into_iter()
        .filter(|p| p.index > 0 && p.index < frames)
        .map(|p| (NoveltyPeak { frame: p.index, novelty: p.value }, p.strength))
        .unzip()
}

/// A fixed window's boundaries with their `strengths`: each persists at the window itself.
fn own_scale(strengths: &[f64], params: &SegmentParams, fps: f64) -> Vec<(f64, f64, f64)> {
    let window = params.n_nov as f64 / fps;
    strengths.iter().map(|&s| (s, window, s)).collect()
}

/// Adds times, source frames and segments to a level's raw result.
pub fn level_analysis(r: LevelResult, frames: usize, fps: f64, source_fps: f64, source_frames: usize) -> LevelAnalysis {
    let boundaries: Vec<Boundary> = r
        .boundaries
        .iter()
        .map(|b: &NoveltyPeak| boundary_info(b.frame, b.novelty, fps, source_fps, source_frames))
        .collect();
    LevelAnalysis {
        segments: segments_from(&boundaries.iter().map(|b| b.frame).collect::<Vec<_>>(), frames, fps),
        params: r.params,
        boundaries,
        curve: r.curve,
        described: None,
        peaks: None,
        nested: Vec::new(),
    }
}
