//! Loop points (issue 25): the in and out frames of a span of motion that repeats, so that
//! playing `in..out` over and over shows no seam.
//!
//! The frames are compared as poses in the body's own frame (root-relative, turned by the
//! heading, in body sizes: the body-centric pose of [`super::body`]), so walking across the
//! room or turning does not count; the root's travel per loop is reported apart. A loop that
//! plays frames `a..b` and then `a` again replaces the step from `b - 1` to `b` by the step
//! from `b - 1` to `a`, and goes on with the step from `a` to `a + 1` where the take went
//! from `b` to `b + 1`: its **seam** is the pose error `|q_b - q_a|` and the velocity error
//! `|(q_{a+1} - q_a) - (q_{b+1} - q_b)|`, both per point (RMS) in body sizes, the velocity per
//! frame. Every pair of frames at least [`LoopOptions::min_seconds`] apart is tried
//! ([`best_loop`]: an exhaustive search, not only the dominant period), and the pair with the
//! smallest pose plus velocity error wins. A span counts as repeating only if that seam is at
//! most [`LoopOptions::max_seam`] of how far the loop's poses go from its first one (a motion
//! that goes one way never comes back: its best seam is as large as its travel) and they go at
//! least [`LoopOptions::min_travel`] body sizes (a held pose repeats trivially). How visible
//! the seam is, is reported apart: in median frame-to-frame steps of the span
//! ([`LoopSeam::steps`]; under about 1.5 it looks like any other step).

use serde::{Deserialize, Serialize};

/// Settings of the loop search.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LoopOptions {
    /// Shortest loop, seconds (0.4: shorter than any gait cycle).
    pub min_seconds: f64,
    /// Longest loop, seconds (10: a few cycles of any gait; it keeps the search linear in
    /// the segment's length).
    pub max_seconds: f64,
    /// Largest seam (pose plus velocity error), as a fraction of how far the loop's poses go
    /// from its first one (0.25).
    pub max_seam: f64,
    /// How far the loop's poses must go from its first one, per point (RMS), body sizes (0.05).
    pub min_travel: f64,
}

impl Default for LoopOptions {
    fn default() -> Self {
        LoopOptions { min_seconds: 0.4, max_seconds: 10.0, max_seam: 0.25, min_travel: 0.05 }
    }
}

/// The best loop of a span of poses.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LoopSeam {
    /// First frame of the loop (in the span's frames).
    pub start: usize,
    /// One past its last frame: the frame the loop replaces by `start`.
    pub end: usize,
    /// `|q_end - q_start|`, per point (RMS), body sizes.
    pub pose: f64,
    /// The seam's velocity error per point (RMS), body sizes per frame: the step after
    /// `start` against the step after `end`.
    pub velocity: f64,
    /// The median distance between consecutive poses of the span (the unit of the tests).
    pub step: f64,
    /// The farthest the loop's poses go from its first one, body sizes.
    pub travel: f64,
}

impl LoopSeam {
    /// Whether the loop passes the tests of `opts`: its seam at most `max_seam` of its
    /// travel, which is at least `min_travel` body sizes.
    pub fn repeats(&self, opts: &LoopOptions) -> bool {
        self.travel >= opts.min_travel && self.pose + self.velocity <= opts.max_seam * self.travel
    }

    /// The seam (pose plus velocity error) in median frame-to-frame steps of the span.
    pub fn steps(&self) -> f64 {
        if self.step > 0.0 { (self.pose + self.velocity) / self.step } else { f64::INFINITY }
    }
}

/// RMS per point of the difference of two pose frames (`3 * points` values each).
fn rms(a: &[f64], b: &[f64]) -> f64 {
    let n = (a.len() / 3).max(1) as f64;
    (a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>() / n).sqrt()
}

/// RMS per point of `(a1 - a0) - (b1 - b0)`.
fn rms_step(a0: &[f64], a1: &[f64], b0: &[f64], b1: &[f64]) -> f64 {
    let n = (a0.len() / 3).max(1) as f64;
    let s: f64 = (0..a0.len()).map(|i| ((a1[i] - a0[i]) - (b1[i] - b0[i])).powi(2)).sum();
    (s / n).sqrt()
}

/// The seam of the loop `a..b` of `poses` (`frames * dim`, row-major; `b + 2 <= frames`).
pub fn seam(poses: &[f64], dim: usize, a: usize, b: usize) -> (f64, f64) {
    let f = |t: usize| &poses[t * dim..(t + 1) * dim];
    (rms(f(b), f(a)), rms_step(f(a), f(a + 1), f(b), f(b + 1)))
}

/// The loop of `poses` (`frames * dim`: body-frame poses, `dim = 3 * points`) with the
/// smallest seam over every pair of frames `min_len` to `max_len` apart, or `None` when the
/// span is too short for one.
pub fn best_loop(poses: &[f64], dim: usize, min_len: usize, max_len: usize) -> Option<LoopSeam> {
    let frames = poses.len() / dim.max(1);
    let min_len = min_len.max(2);
    // the seam reads the steps after a and after b: b + 1 < frames
    if frames < min_len + 2 {
        return None;
    }
    let f = |t: usize| &poses[t * dim..(t + 1) * dim];
    let mut steps: Vec<f64> = (1..frames).map(|t| rms(f(t), f(t - 1))).collect();
    let mid = steps.len() / 2;
    let step = *steps.select_nth_unstable_by(mid, f64::total_cmp).1;
    let mut best: Option<(f64, usize, usize, f64, f64)> = None;
    for a in 0..frames - 1 {
        for b in a + min_len..(a + max_len + 1).min(frames - 1) {
            let (pose, velocity) = seam(poses, dim, a, b);
            let cost = pose + velocity;
            if best.is_none_or(|(c, ..)| cost < c) {
                best = Some((cost, a, b, pose, velocity));
            }
        }
    }
    let (_, start, end, pose, velocity) = best?;
    let travel = (start..end).map(|t| rms(f(t), f(start))).fold(0.0, f64::max);
    Some(LoopSeam { start, end, pose, velocity, step, travel })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two points circling the root with a period of 25 frames: the best loop is a whole
    /// number of periods, its seam (nearly) zero; a point moving one way never loops.
    #[test]
    fn a_cycle_loops_and_a_one_way_motion_does_not() {
        let frames = 120;
        let cyc: Vec<f64> = (0..frames)
            .flat_map(|t| {
                let p = t as f64 * std::f64::consts::TAU / 25.0;
                [p.cos(), p.sin(), 0.0, 0.5 * (2.0 * p).sin(), 0.0, 0.3]
            })
            .collect();
        let l = best_loop(&cyc, 6, 12, 1000).unwrap();
        assert_eq!((l.end - l.start) % 25, 0, "{l:?}");
        assert!(l.pose < 1e-9 && l.velocity < 1e-9, "{l:?}");
        assert!(l.repeats(&LoopOptions::default()), "{l:?}");
        let line: Vec<f64> = (0..frames).flat_map(|t| [t as f64 * 0.01, 0.0, 0.0, 0.0, 1.0, 0.0]).collect();
        let l = best_loop(&line, 6, 12, 1000).unwrap();
        assert!(!l.repeats(&LoopOptions::default()), "{l:?}");
        // a held pose repeats trivially: it goes nowhere
        let held = vec![0.5; 6 * frames];
        assert!(best_loop(&held, 6, 12, 1000).is_none_or(|l| !l.repeats(&LoopOptions::default())));
        assert!(best_loop(&cyc[..6 * 10], 6, 12, 1000).is_none());
    }

    /// The search is the brute-force optimum: the seam of every pair, written out.
    #[test]
    fn the_loop_is_the_best_of_every_pair() {
        let frames = 70;
        let poses: Vec<f64> = (0..frames * 6)
            .map(|i| {
                let (t, e) = ((i / 6) as f64, i % 6);
                (t * 0.29 + e as f64).sin() + 0.3 * (t * 0.61 * (e + 1) as f64).cos()
            })
            .collect();
        let l = best_loop(&poses, 6, 9, 40).unwrap();
        let f = |t: usize| &poses[t * 6..t * 6 + 6];
        let by_hand = |a: usize, b: usize| {
            let d = |x: &[f64], y: &[f64]| (x.iter().zip(y).map(|(p, q)| (p - q) * (p - q)).sum::<f64>() / 2.0).sqrt();
            let v: Vec<f64> = (0..6).map(|i| (f(a + 1)[i] - f(a)[i]) - (f(b + 1)[i] - f(b)[i])).collect();
            d(f(b), f(a)) + d(&v, &[0.0; 6])
        };
        let mut best = (f64::INFINITY, 0, 0);
        for a in 0..frames {
            for b in (a + 9..frames - 1).filter(|b| b - a <= 40) {
                if by_hand(a, b) < best.0 {
                    best = (by_hand(a, b), a, b);
                }
            }
        }
        assert_eq!((l.start, l.end), (best.1, best.2));
        assert!((l.pose + l.velocity - best.0).abs() < 1e-12);
    }
}
