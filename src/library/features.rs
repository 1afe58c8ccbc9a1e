//! Per-frame matching features (issue 26), what a motion-matching search compares: where
//! the character will be, and how its feet and hips move, all in the character's own frame.
//!
//! The character's frame at a frame: its origin the root (a skeleton's root joint, a marker
//! set's centroid) on the ground, its `x` axis along the hips (the body rig's across vector,
//! as [`crate::method::body`] turns poses), `y` up and `z` the third axis (right-handed).
//! Lengths are in body heights (so takes in metres and in centimetres mix), velocities in
//! body heights per second. The 21 features, in [`FEATURE_NAMES`] order:
//! - the root's position 1/3, 2/3 and 1 s ahead (`x`, `z`; the last frame's past the take's
//!   end);
//! - each foot's position relative to the root (`x`, `y`, `z`), then each foot's velocity;
//! - the hips' (root's) velocity.

use crate::analysis::body_rig;
use crate::method::body::{BodyRig, horizontal};
use crate::method::contacts::{Side, body_height, find_feet};
use crate::motion::{Clip, gaps};

/// How far ahead the trajectory features look, seconds.
pub const TRAJECTORY_SECONDS: [f64; 3] = [1.0 / 3.0, 2.0 / 3.0, 1.0];

/// The features' names, in the order of a feature row.
pub const FEATURE_NAMES: [&str; 21] = [
    "trajectory_0.33s_x",
    "trajectory_0.33s_z",
    "trajectory_0.67s_x",
    "trajectory_0.67s_z",
    "trajectory_1.00s_x",
    "trajectory_1.00s_z",
    "left_foot_x",
    "left_foot_y",
    "left_foot_z",
    "right_foot_x",
    "right_foot_y",
    "right_foot_z",
    "left_foot_velocity_x",
    "left_foot_velocity_y",
    "left_foot_velocity_z",
    "right_foot_velocity_x",
    "right_foot_velocity_y",
    "right_foot_velocity_z",
    "hip_velocity_x",
    "hip_velocity_y",
    "hip_velocity_z",
];

/// Features per row.
pub const WIDTH: usize = FEATURE_NAMES.len();

/// A take ready for feature rows: its gap-filled points, rig, feet and size.
pub struct FeatureTrack {
    clip: Clip,
    rig: BodyRig,
    /// One point per foot (the first of each side's), if the take has feet.
    feet: [Option<usize>; 2],
    height: f64,
}

impl FeatureTrack {
    /// The track of a clip (its feet found by name, as `mocap-seg contacts` finds them).
    pub fn new(clip: &Clip) -> FeatureTrack {
        let filled = gaps::filled(clip).0.into_owned();
        let rig = body_rig(&filled);
        let found = find_feet(&filled.names);
        let first = |side: Side| found.iter().find(|f| f.side == side).and_then(|f| f.points.first().copied());
        let height = body_height(&filled.positions, filled.points(), rig.up);
        let height = if height.is_finite() && height > 0.0 { height } else { 1.0 };
        FeatureTrack { feet: [first(Side::Left), first(Side::Right)], rig, height, clip: filled }
    }

    fn root(&self, t: usize) -> [f64; 3] {
        match self.rig.root {
            Some(r) => self.clip.point(t, r),
            None => crate::analysis::loops::centroid(&self.clip, t),
        }
    }

    /// The character's heading at `t`: the angle of the across vector (0 without one).
    fn yaw(&self, t: usize) -> f64 {
        let Some((a, b)) = self.rig.across else { return 0.0 };
        let (p, q) = (self.clip.point(t, a), self.clip.point(t, b));
        let h = horizontal(self.rig.up, &[p[0] - q[0], p[1] - q[1], p[2] - q[2]]);
        if h == [0.0, 0.0] { 0.0 } else { h[1].atan2(h[0]) }
    }

    /// `v` (a world vector) in the character's frame at `t`, in body heights.
    fn local(&self, t: usize, v: [f64; 3]) -> [f64; 3] {
        let yaw = self.yaw(t);
        let (c, s) = (yaw.cos(), yaw.sin());
        let h = horizontal(self.rig.up, &v);
        [(c * h[0] + s * h[1]) / self.height, v[self.rig.up] / self.height, (-s * h[0] + c * h[1]) / self.height]
    }

    fn velocity(&self, t: usize, p: impl Fn(usize) -> [f64; 3]) -> [f64; 3] {
        let last = self.clip.frames - 1;
        let (a, b) = (t.saturating_sub(1), (t + 1).min(last));
        if a == b {
            return [0.0; 3];
        }
        let (pa, pb) = (p(a), p(b));
        let dt = (b - a) as f64 / self.clip.fps;
        self.local(t, std::array::from_fn(|i| (pb[i] - pa[i]) / dt))
    }

    /// The feature row of source frame `t` ([`FEATURE_NAMES`]).
    pub fn row(&self, t: usize) -> [f64; WIDTH] {
        let mut out = [0.0; WIDTH];
        let last = self.clip.frames.saturating_sub(1);
        let t = t.min(last);
        let root = self.root(t);
        for (k, ahead) in TRAJECTORY_SECONDS.iter().enumerate() {
            let f = (t + (ahead * self.clip.fps).round() as usize).min(last);
            let r = self.root(f);
            let d = self.local(t, [r[0] - root[0], r[1] - root[1], r[2] - root[2]]);
            out[2 * k] = d[0];
            out[2 * k + 1] = d[2];
        }
        for (side, foot) in self.feet.iter().enumerate() {
            let Some(p) = *foot else { continue };
            let v = self.clip.point(t, p);
            let rel = self.local(t, [v[0] - root[0], v[1] - root[1], v[2] - root[2]]);
            out[6 + 3 * side..9 + 3 * side].copy_from_slice(&rel);
            let vel = self.velocity(t, |f| self.clip.point(f, p));
            out[12 + 3 * side..15 + 3 * side].copy_from_slice(&vel);
        }
        let hip = self.velocity(t, |f| self.root(f));
        out[18..21].copy_from_slice(&hip);
        out
    }

    /// Rows of the take's frames `start..end` sampled at `rate` per second (the source
    /// frame nearest each sample time).
    pub fn rows(&self, start: usize, end: usize, rate: f64) -> Vec<[f64; WIDTH]> {
        let len = (end.saturating_sub(start)) as f64 / self.clip.fps;
        let count = ((len * rate).ceil() as usize).max(1);
        (0..count).map(|k| self.row(start + ((k as f64 / rate) * self.clip.fps).round() as usize)).collect()
    }
}

/// Each feature's mean and scale (standard deviation, 1 where a feature does not vary) over
/// `rows`.
pub fn normalisation(rows: &[[f64; WIDTH]]) -> ([f64; WIDTH], [f64; WIDTH]) {
    let n = rows.len().max(1) as f64;
    let mean: [f64; WIDTH] = std::array::from_fn(|i| rows.iter().map(|r| r[i]).sum::<f64>() / n);
    let scale: [f64; WIDTH] = std::array::from_fn(|i| {
        let sd = (rows.iter().map(|r| (r[i] - mean[i]).powi(2)).sum::<f64>() / n).sqrt();
        if sd > 1e-12 { sd } else { 1.0 }
    });
    (mean, scale)
}

/// The squared Euclidean distance, in lanes of 8 the compiler vectorises.
pub fn squared_distance(a: &[f32], b: &[f32]) -> f32 {
    let mut acc = [0.0f32; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for i in 0..8 {
            let d = x[i] - y[i];
            acc[i] += d * d;
        }
    }
    acc.iter().sum::<f32>() + ra.iter().zip(rb).map(|(x, y)| (x - y) * (x - y)).sum::<f32>()
}

/// The row of `matrix` (rows of `query.len()` values, one after another) nearest `query`
/// among `rows`, and its squared distance: a brute-force search over every row.
pub fn nearest_row(matrix: &[f32], query: &[f32], rows: std::ops::Range<usize>) -> Option<(usize, f32)> {
    let w = query.len();
    let mut best: Option<(usize, f32)> = None;
    for r in rows {
        let Some(row) = matrix.get(r * w..(r + 1) * w) else { break };
        let d = squared_distance(row, query);
        if best.is_none_or(|(_, b)| d < b) {
            best = Some((r, d));
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::Format;

    /// A body walking +x at 1 m/s, 2 m tall (head at 2, feet at 0), hips across z: the
    /// trajectory is along the character's third axis, the hips' velocity too.
    #[test]
    fn a_straight_walk_has_its_trajectory_ahead() {
        let fps = 30.0;
        let names = ["Hips", "LeftUpLeg", "RightUpLeg", "Head", "LeftFoot", "RightFoot"];
        let parents = vec![None, Some(0), Some(0), Some(0), Some(1), Some(2)];
        let mut positions = Vec::new();
        for t in 0..90 {
            let x = t as f64 / fps;
            for p in [[x, 1.0, 0.0], [x, 1.0, 0.1], [x, 1.0, -0.1], [x, 2.0, 0.0], [x, 0.0, 0.1], [x, 0.0, -0.1]] {
                positions.extend(p);
            }
        }
        let clip = Clip {
            names: names.iter().map(|s| s.to_string()).collect(),
            parents,
            fps,
            frames: 90,
            positions,
            format: Format::Bvh,
        };
        let track = FeatureTrack::new(&clip);
        let r = track.row(10);
        let h = track.height;
        assert!(h > 1.0, "{h}");
        // 1/3 s ahead at 1 m/s is 1/3 m: all of it on one horizontal axis, none across
        assert!(r[0].abs() < 1e-9 && (r[1].abs() - 1.0 / 3.0 / h).abs() < 1e-9, "{r:?}");
        assert!((r[5].abs() - 1.0 / h).abs() < 1e-9);
        // the left foot is 0.1 m along the hips from the root, 1 m below it
        assert!((r[6].abs() - 0.1 / h).abs() < 1e-9 && (r[7] + 1.0 / h).abs() < 1e-9, "{r:?}");
        // feet and hips move at 1 m/s forward, the same way as the trajectory
        assert!((r[20] - r[1] * 3.0).abs() < 1e-9 && (r[14] - r[20]).abs() < 1e-9, "{r:?}");
        // near the end the trajectory stops at the last frame
        assert!((track.row(89)[5]).abs() < 1e-12);
        // rows at 10 fps of 30 source frames: 10 rows, every third frame
        assert_eq!(track.rows(0, 30, 10.0).len(), 10);
        assert_eq!(track.rows(0, 30, 10.0)[2], track.row(6));
    }

    #[test]
    fn normalisation_gives_zero_mean_and_unit_scale() {
        let rows: Vec<[f64; WIDTH]> = (0..4).map(|k| [k as f64; WIDTH]).collect();
        let (m, s) = normalisation(&rows);
        assert_eq!(m[0], 1.5);
        assert!((s[3] - 1.25f64.sqrt()).abs() < 1e-12);
        let (_, s) = normalisation(&[[2.0; WIDTH], [2.0; WIDTH]]);
        assert_eq!(s[0], 1.0, "a constant feature keeps scale 1");
    }
}
