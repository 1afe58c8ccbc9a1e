//! Foot Strike and Foot Off from marker or joint positions (issue 38), the same for any lab's
//! marker set, a skeleton's feet, overground or on a treadmill.
//!
//! Two published kinematic methods, one to find each event and one to place it:
//! - **Zeni et al. 2008** finds them: in the direction of progression, a foot strike is where
//!   the heel is farthest ahead of the pelvis, a foot off where the toe is farthest behind it.
//!   These are positions *relative to the pelvis*, so a treadmill belt (which moves every
//!   point by the same velocity) changes nothing, and they need no threshold.
//! - The event is then placed within a fraction of a stride of Zeni's frame by the foot's own
//!   motion: a strike at the weighted mean of **O'Connor et al. 2007**'s foot-velocity
//!   algorithm (the foot centre's fastest descent) and **Hreljac & Marshall 2000**'s heel
//!   acceleration (its largest upward one); an off at the weighted mean of the toe's largest
//!   forward and largest upward accelerations (Hreljac & Marshall's toe signal and its
//!   vertical twin). Accelerations and vertical velocities are the same on a belt too.
//!
//! Nothing is fitted to trials: the time scale is the take's own stride period (the
//! autocorrelation of the heels' heights, pooled over the feet), the filter cutoff [`FootOptions::harmonics`] of its
//! stride frequency, and the direction of progression, at each frame, the axis along which
//! the feet swing relative to the pelvis over a stride around it, signed so the foot moves
//! forward while it is up (walking forward, backward or turning alike). A local extremum
//! counts as a step only where the foot swings by more than [`FootOptions::min_step`] body
//! heights relative to the pelvis.

use super::body::valid;
use super::contacts::{FootOptions, Side, body_height};
use super::signal::{derivative, extremum, lowpass, period, refined};

/// One foot's signals: per frame the mean position of its heel points, of its toe points,
/// and whether the raw data had any of them there (not a filled gap).
pub struct FootTrack {
    /// Heel (or ankle) position per frame.
    pub heel: Vec<[f64; 3]>,
    /// Toe (or forefoot) position per frame.
    pub toe: Vec<[f64; 3]>,
    /// The heel was measured at this frame.
    pub heel_seen: Vec<bool>,
    /// The toe was measured at this frame.
    pub toe_seen: Vec<bool>,
}

/// A take's positions as the detector reads them.
#[derive(Clone, Copy, Debug)]
pub struct Take<'a> {
    /// Gap-filled positions, `frames * points * 3`.
    pub positions: &'a [f64],
    /// The positions as recorded (gaps as the format marks them): events are reported only
    /// where the points that place them were measured.
    pub measured: &'a [f64],
    /// Points per frame.
    pub points: usize,
    /// Frames per second.
    pub fps: f64,
    /// The vertical axis (0, 1 or 2).
    pub up: usize,
}

impl Take<'_> {
    /// Number of frames.
    pub fn frames(&self) -> usize {
        self.positions.len() / (3 * self.points).max(1)
    }

    /// The mean position of `set` at each frame, and whether any of it was measured there.
    /// Where some points are missing, the others stand in for them, each moved by its mean
    /// offset from the set's mean over the frames where all were measured (a marker that
    /// drops out neither makes the mean jump nor holds it back while the body moves); where
    /// none is measured, the gap-filled positions.
    pub fn mean(&self, set: &[usize]) -> (Vec<[f64; 3]>, Vec<bool>) {
        let dim = 3 * self.points;
        let at = |v: &[f64], t: usize, p: usize| -> [f64; 3] {
            let q = &v[t * dim + 3 * p..t * dim + 3 * p + 3];
            [q[0], q[1], q[2]]
        };
        let frames = self.frames();
        // each point's mean offset from the set's mean where all are measured
        let mut offset = vec![[0.0f64; 3]; set.len()];
        let mut full = 0usize;
        for t in 0..frames {
            let q: Vec<[f64; 3]> = set.iter().map(|&p| at(self.measured, t, p)).collect();
            if q.iter().all(|x| valid(x)) {
                let m = [0, 1, 2].map(|k| q.iter().map(|x| x[k]).sum::<f64>() / q.len() as f64);
                for (o, x) in offset.iter_mut().zip(&q) {
                    (0..3).for_each(|k| o[k] += x[k] - m[k]);
                }
                full += 1;
            }
        }
        offset.iter_mut().for_each(|o| *o = o.map(|v| v / full.max(1) as f64));
        let (mut mean, seen): (Vec<Option<[f64; 3]>>, Vec<bool>) = (0..frames)
            .map(|t| {
                let (mut sum, mut n) = ([0.0; 3], 0usize);
                for (&p, o) in set.iter().zip(&offset) {
                    let q = at(self.measured, t, p);
                    if valid(&q) {
                        (0..3).for_each(|k| sum[k] += q[k] - o[k]);
                        n += 1;
                    }
                }
                if n > 0 {
                    return (Some(sum.map(|v| v / n as f64)), true);
                }
                for &p in set {
                    let q = at(self.positions, t, p);
                    if valid(&q) {
                        (0..3).for_each(|k| sum[k] += q[k]);
                        n += 1;
                    }
                }
                ((n > 0).then(|| sum.map(|v| v / n as f64)), false)
            })
            .unzip();
        // before the first and after the last value (gaps at the ends, which the filler
        // leaves empty): the nearest value held
        let first = mean.iter().flatten().next().copied().unwrap_or([0.0; 3]);
        let mut last = first;
        for m in mean.iter_mut() {
            match m {
                Some(v) => last = *v,
                None => *m = Some(last),
            }
        }
        (mean.into_iter().map(|m| m.unwrap_or(first)).collect(), seen)
    }
}

/// A take's signals as the detector and the gait cycles read them, each taken once.
pub struct Tracks {
    /// Each foot's side, in the order of `feet`.
    pub sides: Vec<Side>,
    /// Each foot's heel and toe per frame ([`Take::mean`] of its points).
    pub feet: Vec<FootTrack>,
    /// The pelvis (or root) per frame.
    pub pelvis: Vec<[f64; 3]>,
    /// Where the pelvis was measured.
    pub pelvis_seen: Vec<bool>,
    /// The body's height ([`body_height`]), in the take's units.
    pub height: f64,
}

impl Take<'_> {
    /// The tracks of `feet` (each a side with its heel and toe points, from
    /// [`Foot::heel_and_toe`](super::contacts::Foot::heel_and_toe)) and of the `pelvis` (or root) points.
    pub fn tracks(&self, feet: &[(Side, Vec<usize>, Vec<usize>)], pelvis: &[usize]) -> Tracks {
        let (pelvis, pelvis_seen) = self.mean(pelvis);
        Tracks {
            sides: feet.iter().map(|(side, ..)| *side).collect(),
            feet: feet
                .iter()
                .map(|(_, heel, toe)| {
                    let (heel, heel_seen) = self.mean(heel);
                    let (toe, toe_seen) = self.mean(toe);
                    FootTrack { heel, toe, heel_seen, toe_seen }
                })
                .collect(),
            pelvis,
            pelvis_seen,
            height: body_height(self.positions, self.points, self.up),
        }
    }
}

/// A detected event of one foot: `strike` (else off) at `frame`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepEvent {
    /// Foot Strike (else Foot Off).
    pub strike: bool,
    /// Its frame.
    pub frame: usize,
}

/// The take's stride period in seconds: the period of the heels' heights (pooled over the
/// feet, over the frames each was measured), or `None` if they do not repeat.
pub fn stride_seconds(feet: &[FootTrack], up: usize, fps: f64) -> Option<f64> {
    let heights: Vec<Vec<f64>> = feet.iter().map(|f| f.heel.iter().map(|p| p[up]).collect()).collect();
    let signals: Vec<(&[f64], &[bool])> =
        heights.iter().zip(feet).map(|(h, f)| (h.as_slice(), f.heel_seen.as_slice())).collect();
    period(&signals, fps).filter(|&(_, r)| r > 0.0).map(|(p, _)| p)
}

/// Low-passes each coordinate of a series of points.
fn smooth(x: &[[f64; 3]], cutoff: f64, fps: f64) -> Vec<[f64; 3]> {
    let axes: Vec<Vec<f64>> =
        (0..3).map(|k| lowpass(&x.iter().map(|p| p[k]).collect::<Vec<_>>(), cutoff, fps)).collect();
    (0..x.len()).map(|t| [axes[0][t], axes[1][t], axes[2][t]]).collect()
}

/// The two horizontal axes `(a, b)` for vertical axis `up`, in the order that makes
/// `(a, b, up)` right-handed: a turn about `+up` (counter-clockwise seen from above) is
/// counter-clockwise in `(a, b)` (the loops' alignment and the locomotion's turns rely on it).
pub fn horizontal_axes(up: usize) -> (usize, usize) {
    match up {
        0 => (1, 2),
        1 => (2, 0),
        _ => (0, 1),
    }
}

/// Per frame the unit horizontal direction of progression (`[a, b]` along
/// [`horizontal_axes`]): the principal axis of the feet's horizontal positions relative to the
/// pelvis over `half` frames each side, pointing where the feet move while they are high.
/// Each foot's moments are taken about its own mean (the feet's sideways separation is no
/// swing) over the frames where it and the pelvis were measured.
fn progression(
    feet: &[FootTrack],
    pelvis: &[[f64; 3]],
    seen: &[bool],
    up: usize,
    fps: f64,
    half: usize,
) -> Vec<[f64; 2]> {
    let n = pelvis.len();
    let (h0, h1) = horizontal_axes(up);
    // per foot, prefix sums of the moments the window needs: d, d d^T, v h, v, h (d the
    // foot's offset from the pelvis, v its velocity relative to the pelvis, h its height)
    let sums: Vec<Vec<[f64; 11]>> = feet
        .iter()
        .map(|f| {
            let mid = |u: usize, k: usize| 0.5 * (f.heel[u][k] + f.toe[u][k]) - pelvis[u][k];
            let mut out = vec![[0.0f64; 11]; n + 1];
            for t in 0..n {
                let mut row = out[t];
                if seen[t] && (f.heel_seen[t] || f.toe_seen[t]) {
                    let (a, b) = (t.saturating_sub(1), (t + 1).min(n - 1));
                    let dt = (b - a).max(1) as f64 / fps;
                    let (dx, dy) = (mid(t, h0), mid(t, h1));
                    let (vx, vy) = ((mid(b, h0) - mid(a, h0)) / dt, (mid(b, h1) - mid(a, h1)) / dt);
                    let h = 0.5 * (f.heel[t][up] + f.toe[t][up]);
                    let add = [1.0, dx, dy, dx * dx, dx * dy, dy * dy, vx * h, vy * h, vx, vy, h];
                    row.iter_mut().zip(add).for_each(|(r, v)| *r += v);
                }
                out[t + 1] = row;
            }
            out
        })
        .collect();
    (0..n)
        .map(|t| {
            let (a, b) = (t.saturating_sub(half), (t + half + 1).min(n));
            // the feet's within-foot covariances, summed
            let (mut sxx, mut sxy, mut syy, mut cvx, mut cvy) = (0.0, 0.0, 0.0, 0.0, 0.0);
            for foot in &sums {
                let m: Vec<f64> = (0..11).map(|k| foot[b][k] - foot[a][k]).collect();
                if m[0] < 2.0 {
                    continue;
                }
                let c = m[0];
                let (mx, my, mh) = (m[1] / c, m[2] / c, m[10] / c);
                sxx += m[3] - c * mx * mx;
                sxy += m[4] - c * mx * my;
                syy += m[5] - c * my * my;
                cvx += m[6] - c * (m[8] / c) * mh;
                cvy += m[7] - c * (m[9] / c) * mh;
            }
            // the larger eigenvector of [[sxx, sxy], [sxy, syy]]
            let angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
            let (ux, uy) = (angle.cos(), angle.sin());
            // covariance of the velocity along the axis with the height: forward while up
            let sign = if ux * cvx + uy * cvy >= 0.0 { 1.0 } else { -1.0 };
            [sign * ux, sign * uy]
        })
        .collect()
}

/// The Foot Strikes and Foot Offs of each foot in `feet` (in order of frame, strikes and
/// offs alternating), with `pelvis` the pelvis (or root) position per frame (`pelvis_seen`
/// where it was measured), `up` the
/// vertical axis, `height` the body's height, at `fps`.
pub fn step_events(
    feet: &[FootTrack],
    pelvis: &[[f64; 3]],
    pelvis_seen: &[bool],
    up: usize,
    fps: f64,
    height: f64,
    opts: &FootOptions,
) -> Vec<Vec<StepEvent>> {
    let n = pelvis.len();
    let empty = || feet.iter().map(|_| Vec::new()).collect();
    let Some(stride) = stride_seconds(feet, up, fps) else { return empty() };
    if n < 5 || !(height > 0.0) {
        return empty();
    }
    let cutoff = (opts.harmonics / stride).min(0.4 * fps);
    let stride_frames = stride * fps;
    let pelvis_s = smooth(pelvis, cutoff, fps);
    let tracks: Vec<FootTrack> = feet
        .iter()
        .map(|f| FootTrack {
            heel: smooth(&f.heel, cutoff, fps),
            toe: smooth(&f.toe, cutoff, fps),
            heel_seen: f.heel_seen.clone(),
            toe_seen: f.toe_seen.clone(),
        })
        .collect();
    let axis = progression(&tracks, &pelvis_s, pelvis_seen, up, fps, stride_frames.round() as usize);
    let (h0, h1) = horizontal_axes(up);
    let along = |p: &[f64; 3], t: usize| p[h0] * axis[t][0] + p[h1] * axis[t][1];
    let quarter = (0.25 * stride_frames).round() as isize;
    let window = (0.15 * stride_frames).max(1.0);
    tracks
        .iter()
        .map(|f| {
            let rel =
                |x: &[[f64; 3]]| -> Vec<f64> { (0..n).map(|t| along(&x[t], t) - along(&pelvis_s[t], t)).collect() };
            let (heel_ahead, toe_ahead) = (rel(&f.heel), rel(&f.toe));
            let centre_vz = derivative(&(0..n).map(|t| 0.5 * (f.heel[t][up] + f.toe[t][up])).collect::<Vec<_>>(), fps);
            let heel_az = derivative(&derivative(&f.heel.iter().map(|p| p[up]).collect::<Vec<_>>(), fps), fps);
            let toe_az = derivative(&derivative(&f.toe.iter().map(|p| p[up]).collect::<Vec<_>>(), fps), fps);
            let toe_ax = {
                let acc = |k: usize| derivative(&derivative(&f.toe.iter().map(|p| p[k]).collect::<Vec<_>>(), fps), fps);
                let (a0, a1) = (acc(h0), acc(h1));
                (0..n).map(|t| a0[t] * axis[t][0] + a1[t] * axis[t][1]).collect::<Vec<_>>()
            };
            let mut out: Vec<(StepEvent, f64)> = Vec::new();
            for (strike, zeni, sign) in [(true, &heel_ahead, 1.0), (false, &toe_ahead, -1.0)] {
                for i in 2..n.saturating_sub(2) {
                    let (lo, hi) = ((i as isize - quarter).max(0) as usize, (i + quarter as usize + 1).min(n));
                    // the extreme of its quarter-stride neighbourhood, after a real swing
                    if (lo..hi).any(|j| sign * zeni[j] > sign * zeni[i])
                        || (i > lo && sign * zeni[i - 1] == sign * zeni[i])
                    {
                        continue;
                    }
                    let (wlo, whi) =
                        ((i as isize - 2 * quarter).max(0) as usize, (i + 2 * quarter as usize + 1).min(n));
                    let swing = (wlo..whi).map(|j| sign * (zeni[i] - zeni[j])).fold(0.0, f64::max);
                    if swing < opts.min_step * height {
                        continue;
                    }
                    // strikes follow Zeni's frame, offs fall about it; each of the two signals'
                    // extremes counts by how near it is to the middle of the window, so a peak at
                    // the window's edge fades out rather than switching off at one frame rate
                    let (centre, half) =
                        if strike { (i as f64 + window / 3.0, 2.0 * window / 3.0) } else { (i as f64, window) };
                    let (first, second) =
                        if strike { ((&centre_vz, -1.0), (&heel_az, 1.0)) } else { ((&toe_ax, 1.0), (&toe_az, 1.0)) };
                    let (mut sum, mut weight) = (0.0, 0.0);
                    for (signal, sign) in [first, second] {
                        if let Some(x) = extremum(signal, centre, half, sign).map(|x| refined(signal, x)) {
                            let w = (1.0 - ((x - centre) / half).powi(2)).max(1e-6);
                            sum += w * x;
                            weight += w;
                        }
                    }
                    let frame = if weight > 0.0 { ((sum / weight).round() as usize).min(n - 1) } else { i };
                    // where the foot or the pelvis was not measured there is no event
                    let seen = if strike { &f.heel_seen } else { &f.toe_seen };
                    if seen[frame] && seen[i] && pelvis_seen[i] && pelvis_seen[frame] {
                        out.push((StepEvent { strike, frame }, sign * zeni[i]));
                    }
                }
            }
            alternate(out)
        })
        .collect()
}

/// Events in order of frame with strikes and offs alternating: of two strikes (or offs) in a
/// row, the one of the more extreme Zeni position is kept.
fn alternate(mut events: Vec<(StepEvent, f64)>) -> Vec<StepEvent> {
    events.sort_by_key(|(e, _)| (e.frame, !e.strike));
    let mut out: Vec<(StepEvent, f64)> = Vec::new();
    for (e, score) in events {
        match out.last_mut() {
            Some(last) if last.0.strike == e.strike => {
                if score > last.1 {
                    *last = (e, score);
                }
            }
            Some(last) if last.0.frame == e.frame => {}
            _ => out.push((e, score)),
        }
    }
    out.into_iter().map(|(e, _)| e).collect()
}
