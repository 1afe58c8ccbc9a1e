//! Loops made to be played (issue 39): each loop's clip made once ([`play`]), checked as a
//! player shows it (the clip's own frames through forward kinematics, in world axes), and
//! reported only if it plays without a seam ([`playable_loops`]); its root motion beside it.
//!
//! The checks, in the clip's median frame-to-frame step (RMS per point): the step from its
//! last frame back to its first, root-relative (the pose) and the root's own (the place), at
//! most [`MAX_SEAM_STEPS`]; and no step inside the clip larger than [`MAX_STEP_RATIO`] times
//! the largest step of the take's frames it came from (an ease that jumps).

use super::CutError;
use super::align::Alignment;
use super::loops::{LoopClipOptions, LoopSource, MIN_BLEND_SECONDS};
use crate::analysis::loops::Loop;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Largest seam of a played loop, in the clip's median steps: about any other step.
pub const MAX_SEAM_STEPS: f64 = 1.5;

/// Largest step inside a played loop, in the largest step of the take's frames it came from.
pub const MAX_STEP_RATIO: f64 = 3.0;

/// How a loop's clip plays, measured on its frames in world axes.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PlayCheck {
    /// The step from the last frame to the first, root-relative (the pose), in the clip's
    /// median root-relative steps.
    pub seam_steps: f64,
    /// The root's own step from the last frame to the first (the place), in the clip's
    /// median steps of the whole pose.
    pub root_seam_steps: f64,
    /// The largest step inside the clip, in the largest step of the take's frames it came from.
    pub largest_step_ratio: f64,
}

impl PlayCheck {
    /// Why the clip does not play seamlessly, or `None` if it does.
    pub fn why(&self) -> Option<String> {
        if !(self.seam_steps <= MAX_SEAM_STEPS) {
            Some(format!(
                "the pose jumps where the loop wraps: {:.1} steps (at most {MAX_SEAM_STEPS})",
                self.seam_steps
            ))
        } else if !(self.root_seam_steps <= MAX_SEAM_STEPS) {
            Some(format!(
                "the root jumps where the loop wraps: {:.1} steps (at most {MAX_SEAM_STEPS})",
                self.root_seam_steps
            ))
        } else if !(self.largest_step_ratio <= MAX_STEP_RATIO) {
            Some(format!(
                "a step inside the clip is {:.1} times the take's largest (at most {MAX_STEP_RATIO})",
                self.largest_step_ratio
            ))
        } else {
            None
        }
    }
}

/// The root motion of a loop clip made in place: what the engine moves the character by so
/// that the clip, repeated, travels and turns as the take did. The clip faces the way the
/// take faced at the loop's first frame; each frame the character moves by (`forward`,
/// `left`) in its own frame, then turns by `turn_deg` about the root (the same every frame:
/// the loop's motion taken out at a constant rate).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct RootMotion {
    /// Per frame, forward, the file's units.
    pub forward: f64,
    /// Per frame, to the character's left.
    pub left: f64,
    /// Per frame, degrees counter-clockwise seen from above (turning left).
    pub turn_deg: f64,
    /// Over one loop, forward (in the character's frame at the loop's first frame).
    pub loop_forward: f64,
    /// Over one loop, to the left.
    pub loop_left: f64,
    /// Over one loop, degrees.
    pub loop_turn_deg: f64,
    /// The root at the loop's first frame (the clip's axes): the turn is about it.
    pub pivot: [f64; 3],
}

/// A loop's clip, made.
#[derive(Clone, Debug)]
pub struct Playable {
    /// Its frames, one row of the take's values per frame.
    pub rows: Vec<Vec<f64>>,
    /// Frames of the seam ease.
    pub blend: usize,
    /// How it plays.
    pub check: PlayCheck,
    /// What was taken out (`None` for the take's own frames).
    pub alignment: Option<Alignment>,
    /// The same as root motion (`None` for the take's own frames).
    pub root_motion: Option<RootMotion>,
}

/// A loop that was found but cannot be played seamlessly.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Rejected {
    /// The segment it lies in.
    pub segment: usize,
    /// Its first frame.
    pub start_frame: usize,
    /// One past its last frame.
    pub end_frame: usize,
    /// Why.
    pub why: String,
}

/// RMS per point of the difference of frames `i` of `a` and `j` of `b` (`n` points each, of
/// which `body` count), less `ra`, `rb` (roots) when given; points with a gap are left out.
fn rms(
    a: &[[f64; 3]],
    i: usize,
    b: &[[f64; 3]],
    j: usize,
    (n, body): (usize, &[usize]),
    roots: Option<([f64; 3], [f64; 3])>,
) -> f64 {
    let (ra, rb) = roots.unwrap_or(([0.0; 3], [0.0; 3]));
    let (mut s, mut k) = (0.0, 0usize);
    for &p in body {
        let (x, y) = (a[i * n + p], b[j * n + p]);
        if x.iter().chain(&y).all(|v| v.is_finite()) {
            s += (0..3).map(|c| ((x[c] - ra[c]) - (y[c] - rb[c])).powi(2)).sum::<f64>();
            k += 1;
        }
    }
    if k > 0 { (s / k as f64).sqrt() } else { 0.0 }
}

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let mid = v.len() / 2;
    *v.select_nth_unstable_by(mid, f64::total_cmp).1
}

/// The checks of a clip's frames (`clip`, positions) against the take's frames it came from.
pub fn measure(source: &LoopSource, clip: &[[f64; 3]], take: &[[f64; 3]]) -> PlayCheck {
    let n = source.points();
    let body: Vec<usize> = (0..n).filter(|p| !source.outside.contains(p)).collect();
    let n = (n, &body[..]);
    let frames = clip.len() / n.0.max(1);
    let root = |pos: &[[f64; 3]], t: usize| source.root_in(pos, t);
    let rel = |i: usize, j: usize| rms(clip, i, clip, j, n, Some((root(clip, i), root(clip, j))));
    let full = |pos: &[[f64; 3]], i: usize| rms(pos, i, pos, i + 1, n, None);
    let rel_unit = median((0..frames.saturating_sub(1)).map(|i| rel(i, i + 1)).collect());
    let unit = median((0..frames.saturating_sub(1)).map(|i| full(clip, i)).collect());
    let (last, first) = (root(clip, frames - 1), root(clip, 0));
    let root_step = (0..3).map(|c| (last[c] - first[c]).powi(2)).sum::<f64>().sqrt();
    let largest = (0..frames.saturating_sub(1)).map(|i| full(clip, i)).fold(0.0, f64::max);
    let take_frames = take.len() / n.0.max(1);
    let take_largest = (0..take_frames.saturating_sub(1)).map(|i| full(take, i)).fold(0.0, f64::max);
    let ratio = |x: f64, u: f64| {
        if u > 0.0 {
            x / u
        } else if x > 0.0 {
            f64::INFINITY
        } else {
            0.0
        }
    };
    PlayCheck {
        seam_steps: ratio(rel(frames - 1, 0), rel_unit),
        root_seam_steps: ratio(root_step, unit),
        largest_step_ratio: ratio(largest, take_largest),
    }
}

/// Makes the clip of loop `start..end` of `source` as `opts` say (see [`super::loops`]).
pub fn play(source: &LoopSource, start: usize, end: usize, opts: LoopClipOptions) -> Result<Playable, CutError> {
    let frames = source.frames();
    if !(start < end && end <= frames) {
        return Err(CutError::Loop(format!("the loop {start}..{end} is not inside the take's {frames} frames")));
    }
    let len = end - start;
    let n = source.points();
    let take = &source.positions[start * n..(end + 1).min(frames) * n];
    let body: Vec<usize> = (0..n).filter(|p| !source.outside.contains(p)).collect();
    let n = (n, &body[..]);
    if opts.raw {
        let rows = source.raw(start, end);
        let check = measure(source, &source.positions_of(&rows), take);
        return Ok(Playable { rows, blend: 0, check, alignment: None, root_motion: None });
    }
    let half = len / 2;
    let (lo, hi) = (start.saturating_sub(half), (end + half).min(frames));
    let all = source.aligned(lo, hi, start, end)?;
    let pos = source.positions_of(&all);
    let (s, e) = (start - lo, end - lo);
    let mut rows: Vec<Vec<f64>> = all[s..e].to_vec();
    let blend = match opts.blend {
        Some(b) if 2 * b > len => {
            return Err(CutError::Loop(format!(
                "a seam blend of {b} frames is longer than half the loop ({len} frames, {start}..{end})"
            )));
        }
        Some(b) => b,
        None => {
            // enough frames that the ease adds at most a median step per frame (the
            // smoothstep's steepest slope is 1.5)
            let unit = median((s..e - 1).map(|i| rms(&pos, i, &pos, i + 1, n, None)).collect());
            let seam = if e < all.len() { rms(&pos, e, &pos, s, n, None) } else { 0.0 };
            let need = if unit > 0.0 { (1.5 * seam / unit).ceil() as usize } else { 0 };
            need.max((MIN_BLEND_SECONDS * source.fps).ceil() as usize).min(half).min(s.max(all.len() - e))
        }
    };
    let smooth = |x: f64| x * x * (3.0 - 2.0 * x);
    if blend > 0 {
        if s >= blend {
            // the last frames become the ones before the first
            for i in 0..blend {
                source.ease(&mut rows[len - blend + i], &all[s - blend + i], smooth((i + 1) as f64 / blend as f64));
            }
        } else if all.len() - e >= blend {
            // the first frames come out of the ones after the last
            for i in 0..blend {
                source.ease(&mut rows[i], &all[e + i], smooth(1.0 - i as f64 / blend as f64));
            }
        } else {
            return Err(CutError::Loop(format!(
                "a seam blend of {blend} frames needs {blend} frames before the loop ({start} there) or after it ({} there)",
                frames - end
            )));
        }
    }
    let check = measure(source, &source.positions_of(&rows), take);
    let al = source.alignment(start, end);
    let (fwd, left) = source.axes(start);
    let per = al.motion.fraction(1.0 / len as f64);
    let dot = |v: [f64; 2], a: [f64; 2]| v[0] * a[0] + v[1] * a[1];
    let root_motion = RootMotion {
        forward: dot(per.shift, fwd),
        left: dot(per.shift, left),
        turn_deg: per.turn.to_degrees(),
        loop_forward: dot(al.motion.shift, fwd),
        loop_left: dot(al.motion.shift, left),
        loop_turn_deg: al.motion.turn.to_degrees(),
        pivot: source.root(start),
    };
    Ok(Playable { rows, blend, check, alignment: Some(al), root_motion: Some(root_motion) })
}

/// The loops that play, each with its clip, and those that do not, with why.
pub type Playables = (Vec<(Loop, Playable)>, Vec<Rejected>);

/// The loops of `found` made as `opts` say, each with its clip, and those that cannot be
/// played seamlessly (or made) with why. The take's own frames (`raw`) are not judged.
///
/// Where a loop begins within its cycle is free (a quarter of its length either way, inside
/// the frames it was found in): the
/// step from its last frame to its first is the take's own step into its first frame, which
/// is fast in some phases of a cycle and slow in others, so the phase nearest the one found
/// whose clip passes the checks is kept (its frames and times are the loop's).
pub fn playable_loops(source: &LoopSource, found: &[Loop], opts: LoopClipOptions) -> Result<Playables, CutError> {
    let (mut kept, mut rejected) = (Vec::new(), Vec::new());
    let frames = source.frames();
    for l in found {
        let reject =
            |why: String| Rejected { segment: l.segment, start_frame: l.start_frame, end_frame: l.end_frame, why };
        let len = l.end_frame - l.start_frame;
        let shifts = (0..=len / 4).flat_map(|k| [k as isize, -(k as isize)]).skip(1);
        let mut first_why = None;
        let mut made = None;
        for k in std::iter::once(0).chain(shifts).take(if opts.raw { 1 } else { usize::MAX }) {
            let (Some(a), Some(b)) = (l.start_frame.checked_add_signed(k), l.end_frame.checked_add_signed(k)) else {
                continue;
            };
            // inside the frames it was found in (the seam measure reads the frame after it)
            if a < l.within.0 || b > l.within.1 || b >= frames {
                continue;
            }
            match play(source, a, b, opts) {
                Ok(p) => match p.check.why().filter(|_| !opts.raw) {
                    Some(why) => {
                        first_why.get_or_insert(why);
                    }
                    None => {
                        made = Some((a, b, p));
                        break;
                    }
                },
                // an option the user chose that cannot be met is theirs to change
                Err(e) if opts.blend.is_some() => return Err(e),
                Err(e) => {
                    first_why.get_or_insert(e.to_string());
                }
            }
        }
        match made {
            Some((a, b, p)) => {
                let fps = source.fps;
                let shifted =
                    Loop { start_frame: a, end_frame: b, start_time: a as f64 / fps, end_time: b as f64 / fps, ..*l };
                kept.push((shifted, p));
            }
            None => rejected.push(reject(first_why.unwrap_or_else(|| "no room in the take for its clip".into()))),
        }
    }
    Ok((kept, rejected))
}

/// File name of a loop clip: `<stem>_<NN>_loop_<first>-<last>.<ext>`, `NN` the segment
/// number (as `cut` numbers its pieces) and the take's first and last frames (inclusive).
pub fn loop_name(stem: &str, l: &Loop, segments: usize, ext: &str) -> String {
    let width = segments.saturating_sub(1).to_string().len().max(2);
    format!("{stem}_{:0width$}_loop_{}-{}.{ext}", l.segment, l.start_frame, l.end_frame.saturating_sub(1))
}

/// Writes one clip per loop into `out` (created if missing), named `names`. Existing files
/// are an error unless `force`, checked before anything is written.
pub fn write_loops(
    source: &LoopSource,
    loops: &[(Loop, Playable)],
    names: &[String],
    out: &Path,
    force: bool,
) -> Result<Vec<PathBuf>, CutError> {
    let targets: Vec<PathBuf> = names.iter().map(|n| out.join(n)).collect();
    let files: Vec<Vec<u8>> = loops.iter().map(|(_, p)| source.file(&p.rows)).collect();
    super::prepare_folder(out, &targets, force)?;
    for (path, bytes) in targets.iter().zip(&files) {
        crate::export::write_file(path, bytes, force).map_err(|e| CutError::Write { path: path.clone(), error: e })?;
    }
    Ok(targets)
}
