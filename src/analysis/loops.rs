//! Loops of a loaded clip (issue 25): each segment of the default analysis searched for a
//! loop ([`method::loops`](crate::method::loops)) at the clip's own rate.

use super::{Analysis, AnalysisOptions, analyze, body_rig};
use crate::method::body::{BodyFeatures, BodyOptions, body_features, body_size};
use crate::method::loops::{LoopOptions, best_loop};
use crate::motion::{Clip, gaps};
use crate::segment::ParamError;
use serde::Serialize;

/// A loop found in one segment.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Loop {
    /// The segment it lies in (0-based).
    pub segment: usize,
    /// First frame of the loop (the clip's frames, at its own rate).
    pub start_frame: usize,
    /// One past its last frame.
    pub end_frame: usize,
    /// `start_frame / fps`.
    pub start_time: f64,
    /// `end_frame / fps`.
    pub end_time: f64,
    /// Cycles of the motion in the loop.
    pub cycles: usize,
    /// Seam pose error, per point (RMS), body sizes.
    pub seam_pose: f64,
    /// The same in centimetres, where the format states its units (`None` for BVH and CSV).
    pub seam_pose_cm: Option<f64>,
    /// Seam velocity error, per point (RMS), body sizes per frame.
    pub seam_velocity: f64,
    /// The median step between consecutive frames of the segment, body sizes.
    pub step: f64,
    /// The seam (pose plus velocity error) in those steps: under about 1.5 it looks like any
    /// other step of the take.
    pub seam_steps: f64,
    /// How far the root travels over one loop, in the file's units (horizontal and vertical).
    pub root_travel: f64,
    /// The frames it was searched in (its segment's, or its run of segments'): a clip made
    /// of it stays inside them.
    #[serde(skip)]
    pub within: (usize, usize),
}

/// The loops of `clip`'s segments (segmented with `opts`), at most one per segment.
pub fn find_loops(clip: &Clip, opts: &AnalysisOptions, loop_opts: &LoopOptions) -> Result<Vec<Loop>, ParamError> {
    check(loop_opts)?;
    loops_of(clip, &analyze(clip, opts)?, loop_opts)
}

fn check(loop_opts: &LoopOptions) -> Result<(), ParamError> {
    if !(loop_opts.min_seconds.is_finite() && loop_opts.min_seconds > 0.0) {
        return Err(ParamError::range("the shortest loop", "positive", loop_opts.min_seconds));
    }
    if !(loop_opts.max_seconds.is_finite() && loop_opts.max_seconds >= loop_opts.min_seconds) {
        return Err(ParamError::range("the longest loop", "at least the shortest", loop_opts.max_seconds));
    }
    Ok(())
}

/// The loops of the segments of `a`, an analysis of `clip` already made.
pub fn loops_of(clip: &Clip, a: &Analysis, loop_opts: &LoopOptions) -> Result<Vec<Loop>, ParamError> {
    let to_source = |analysis_frame: usize| ((analysis_frame as f64 / a.fps) * clip.fps).round() as usize;
    let spans: Vec<(usize, usize, usize, Option<usize>)> = a.levels[0]
        .segments
        .iter()
        .map(|s| (s.index, to_source(s.start_frame), to_source(s.end_frame).min(clip.frames), s.kind))
        .collect();
    loops_in_segments(clip, &spans, loop_opts)
}

/// The loops of segments `(segment, start_frame, end_frame, kind)` of `clip` (its own frames,
/// end exclusive), at most one per segment.
///
/// A motion cut into segments each shorter than its cycle (a short run cut every half
/// second) has no loop in any one of them: where consecutive segments are of one kind and
/// none of them has a loop, their span together is searched (the loop is listed under the
/// first of them).
pub fn loops_in_segments(
    clip: &Clip,
    segments: &[(usize, usize, usize, Option<usize>)],
    loop_opts: &LoopOptions,
) -> Result<Vec<Loop>, ParamError> {
    let spans: Vec<(usize, usize, usize)> = segments.iter().map(|&(i, a, b, _)| (i, a, b)).collect();
    let mut found = loops_in(clip, &spans, loop_opts)?;
    let mut runs = Vec::new();
    let mut i = 0;
    while i < segments.len() {
        let mut j = i + 1;
        while j < segments.len()
            && segments[j].3.is_some()
            && segments[j].3 == segments[i].3
            && segments[j].1 == segments[j - 1].2
        {
            j += 1;
        }
        if j - i > 1 && !found.iter().any(|l| (spans[i].0..=spans[j - 1].0).contains(&l.segment)) {
            runs.push((spans[i].0, spans[i].1, spans[j - 1].2));
        }
        i = j;
    }
    found.extend(loops_in(clip, &runs, loop_opts)?);
    found.sort_by_key(|l| l.start_frame);
    Ok(found)
}

/// The loops of spans `(segment, start_frame, end_frame)` of `clip` (its own frames, end
/// exclusive): at most one per span.
pub fn loops_in(
    clip: &Clip,
    spans: &[(usize, usize, usize)],
    loop_opts: &LoopOptions,
) -> Result<Vec<Loop>, ParamError> {
    check(loop_opts)?;
    let mut filled = clip.clone();
    gaps::fill_clip_gaps(&mut filled);
    let n = filled.points();
    let rig = body_rig(&filled);
    // the body-frame pose alone, back in body sizes (the features divide by sqrt(points))
    let pose_only = BodyOptions { pose: 1.0, energy: 0.0, root: 0.0, window: 0.0 };
    let features = body_features(&filled.positions, &rig, pose_only, filled.fps)?;
    let width = BodyFeatures::dim_for(n);
    // the body's points only (not a reference node above its root), back in body sizes
    let body: Vec<usize> = (0..n).filter(|p| !rig.outside.contains(p)).collect();
    let scale = (body.len() as f64).sqrt();
    let poses: Vec<f64> = features
        .chunks_exact(width)
        .flat_map(|f| body.iter().flat_map(move |&p| f[3 * p..3 * p + 3].iter().map(move |v| v * scale)))
        .collect();
    let n = body.len();
    let min_len = (loop_opts.min_seconds * filled.fps).round() as usize;
    let max_len = (loop_opts.max_seconds * filled.fps).round() as usize;
    // the features' body size, in centimetres where the file's units are known
    let root0 = match rig.root {
        Some(r) => filled.point(0, r),
        None => centroid(&filled, 0),
    };
    let size_cm = filled
        .format
        .spec()
        .metres_per_unit
        .zip(body_size(filled.frame(0), filled.points(), root0, &rig.outside))
        .map(|(m, s)| 100.0 * m * s);
    let mut out = Vec::new();
    for &(segment, from, to) in spans {
        let to = to.min(filled.frames);
        if from >= to {
            continue;
        }
        let span = &poses[from * 3 * n..to * 3 * n];
        let Some(l) = best_loop(span, 3 * n, min_len, max_len).filter(|l| l.repeats(loop_opts)) else { continue };
        let (start, end) = (from + l.start, from + l.end);
        let root = |t: usize| match rig.root {
            Some(r) => filled.point(t, r),
            None => centroid(&filled, t),
        };
        let (r0, r1) = (root(start), root(end));
        let travel = ((r1[0] - r0[0]).powi(2) + (r1[1] - r0[1]).powi(2) + (r1[2] - r0[2]).powi(2)).sqrt();
        out.push(Loop {
            segment,
            start_frame: start,
            end_frame: end,
            start_time: start as f64 / filled.fps,
            end_time: end as f64 / filled.fps,
            cycles: cycles(span, 3 * n, l.start, l.end, l.travel),
            seam_pose: l.pose,
            seam_pose_cm: size_cm.map(|s| s * l.pose),
            seam_velocity: l.velocity,
            step: l.step,
            seam_steps: l.steps(),
            root_travel: travel,
            within: (from, to),
        });
    }
    Ok(out)
}

/// The mean of a frame's valid points (a marker set's root).
pub(crate) fn centroid(clip: &Clip, t: usize) -> [f64; 3] {
    let (mut c, mut k) = ([0.0; 3], 0.0);
    for p in 0..clip.points() {
        let v = clip.point(t, p);
        if v.iter().all(|x| x.is_finite()) {
            (0..3).for_each(|i| c[i] += v[i]);
            k += 1.0;
        }
    }
    if k > 0.0 { c.map(|x| x / k) } else { c }
}

/// Cycles in the loop `a..b` of `poses`: one, plus each return of the pose to within a
/// quarter of the loop's travel of its first pose (a local minimum of the distance to it).
fn cycles(poses: &[f64], dim: usize, a: usize, b: usize, travel: f64) -> usize {
    let f = |t: usize| &poses[t * dim..(t + 1) * dim];
    let n = (dim / 3).max(1) as f64;
    let d: Vec<f64> =
        (a..b).map(|t| (f(t).iter().zip(f(a)).map(|(x, y)| (x - y) * (x - y)).sum::<f64>() / n).sqrt()).collect();
    // a return must first leave: the distance has passed half the travel since the last one
    let (mut count, mut left) = (1, false);
    for i in 1..d.len().saturating_sub(1) {
        if d[i] > 0.5 * travel {
            left = true;
        }
        if left && d[i] < 0.25 * travel && d[i] <= d[i - 1] && d[i] <= d[i + 1] {
            count += 1;
            left = false;
        }
    }
    count
}
