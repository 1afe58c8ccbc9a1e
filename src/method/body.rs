//! Body-centric feature frames: motion as the performer's body sees it, not the floor.
//!
//! The paper's features are world velocities of every point, so walking across the room
//! swamps what the arms do, and a steady periodic motion (its velocity changing sign every
//! half cycle) looks as unlike itself as it looks unlike the next activity. These features
//! describe each frame by what stays steady during one activity and changes between two:
//!
//! - **pose**: every point relative to the root (the skeleton's root joint, or the centroid of
//!   a marker set), turned by the root's heading (from the two hip joints) so that turning
//!   on the spot changes nothing, optionally averaged over a short window, in units of the
//!   body's size;
//! - **energy**: the RMS over the same window of each point's velocity in that body frame
//!   (which parts move, in which direction, how fast; without a window, the absolute
//!   velocity), in body sizes per second;
//! - **root**: the RMS of the root's horizontal speed, vertical velocity and turning rate,
//!   as one separately weighted group (travel, jumps, turns).
//!
//! Each group is divided by the square root of its number of points, so that the weights,
//! not the skeleton's joint count, decide the balance. Units cancel (mm or m, any rate), so
//! the novelty has the same scale for every file. [`BodyFeatures`] is streaming: one
//! position frame in, the feature frame of `lag()` frames earlier out (the window is
//! centred), so live and whole-clip results agree.

use crate::segment::ParamError;
use serde::{Deserialize, Serialize};

/// Which feature frames the segmenter compares.
#[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect))]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FeatureKind {
    /// The paper's: plain frame differences of world positions (ALGORITHM.md section 1),
    /// at the derivative order of the analysis.
    World,
    /// Body-centric pose, energy and root groups (this module).
    Body,
}

impl FeatureKind {
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            FeatureKind::World => "world",
            FeatureKind::Body => "body",
        }
    }
}

/// Weights and window of the body-centric features.
#[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect))]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BodyOptions {
    /// Weight of the pose group.
    pub pose: f64,
    /// Weight of the energy group.
    pub energy: f64,
    /// Weight of the root group.
    pub root: f64,
    /// Width of the centred averaging window, seconds (default 0: each frame on its own,
    /// energy is then the speed of each coordinate; the kernel's own width does the
    /// averaging, and short segments, such as a one-second pause, stay visible).
    pub window: f64,
}

impl Default for BodyOptions {
    fn default() -> Self {
        BodyOptions { pose: 1.0, energy: 1.0, root: 1.0, window: 0.0 }
    }
}

/// Where the body is in a frame: its root, its heading and which axis is up.
#[derive(Clone, Debug, PartialEq)]
pub struct BodyRig {
    /// Number of points per frame.
    pub points: usize,
    /// Root point, or `None` for the centroid of the valid points (marker sets).
    pub root: Option<usize>,
    /// Two points across the body (the hips) whose horizontal direction gives the heading.
    pub across: Option<(usize, usize)>,
    /// Index of the vertical axis (1 for Y-up skeletons).
    pub up: usize,
    /// Points that are not the body's: the joints above its root (a static reference node),
    /// left out of the pose and the body's size, so a take with one reads as one without.
    pub outside: Vec<usize>,
}

impl BodyRig {
    /// The rig of a skeleton with `parents`, from its first frame of positions: the body's
    /// root, and the two of its children (the hips) that lie farthest apart horizontally. Y is
    /// up.
    ///
    /// The body's root is the first joint down from the file's first root that branches (the
    /// pelvis): a chain of single joints above it (a static reference node such as a studio's
    /// `joint_Root`, or a floor-level bone carrying root motion) is the file's, not the body's.
    /// Structural, so a live stream that has seen one frame finds the same root as the file.
    pub fn skeleton(parents: &[Option<usize>], first_frame: &[f64]) -> BodyRig {
        let root = body_root(parents);
        let n = parents.len();
        let children = |j: usize| (0..n).filter(move |&c| parents[c] == Some(j));
        let hub = root;
        let up = 1;
        let across = hub.and_then(|j| {
            let kids: Vec<usize> = children(j).collect();
            let mut best: Option<((usize, usize), f64)> = None;
            for (x, &a) in kids.iter().enumerate() {
                for &b in &kids[x + 1..] {
                    let d = horizontal(up, &sub(point(first_frame, a), point(first_frame, b)));
                    let d = (d[0] * d[0] + d[1] * d[1]).sqrt();
                    if d > 0.0 && best.is_none_or(|(_, bd)| d > bd) {
                        best = Some(((a, b), d));
                    }
                }
            }
            best.map(|(p, _)| p)
        });
        // the joints from the file's root down to the body's, exclusive
        let mut outside = Vec::new();
        let mut above = root.and_then(|r| parents[r]);
        while let Some(j) = above {
            if outside.len() >= n {
                break;
            }
            outside.push(j);
            above = parents[j];
        }
        BodyRig { points: n, root, across, up, outside }
    }

    /// The rig of a marker set: the centroid as root, no heading, `up` as given.
    pub fn markers(points: usize, up: usize) -> BodyRig {
        BodyRig { points, root: None, across: None, up, outside: Vec::new() }
    }
}

/// The body's root joint of a skeleton with `parents`: the first joint down from the first
/// root that has other than one child (see [`BodyRig::skeleton`]); `None` without a root.
pub fn body_root(parents: &[Option<usize>]) -> Option<usize> {
    let n = parents.len();
    let top = parents.iter().position(|p| p.is_none())?;
    let mut j = top;
    for _ in 0..n {
        let mut kids = (0..n).filter(|&c| parents[c] == Some(j));
        match (kids.next(), kids.next()) {
            (Some(only), None) => j = only,
            // a chain that never branches (a lone limb) keeps the file's root
            (None, _) => return Some(top),
            _ => break,
        }
    }
    Some(j)
}

/// The axis along which a set of frames (`frames * points * 3`) is tallest on average: the
/// vertical of a standing body (used for marker files, whose up axis varies by lab).
pub fn tallest_axis(positions: &[f64], points: usize) -> usize {
    let dim = 3 * points;
    let frames = positions.len() / dim.max(1);
    let step = (frames / 50).max(1);
    let mut spread = [0.0f64; 3];
    for f in (0..frames).step_by(step) {
        let fr = &positions[f * dim..(f + 1) * dim];
        for (axis, s) in spread.iter_mut().enumerate() {
            let (lo, hi) = (0..points)
                .map(|p| fr[3 * p + axis])
                .filter(|v| v.is_finite() && *v != 0.0)
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
            if hi > lo {
                *s += hi - lo;
            }
        }
    }
    (0..3).max_by(|&a, &b| spread[a].total_cmp(&spread[b])).unwrap_or(1)
}

fn point(frame: &[f64], p: usize) -> [f64; 3] {
    [frame[3 * p], frame[3 * p + 1], frame[3 * p + 2]]
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// The two horizontal components of `v` (right-handed order around `up`).
pub(crate) fn horizontal(up: usize, v: &[f64; 3]) -> [f64; 2] {
    match up {
        0 => [v[1], v[2]],
        1 => [v[2], v[0]],
        _ => [v[0], v[1]],
    }
}

/// The body's size in a frame, the unit of the body-centric features: the RMS distance of
/// its valid points (but those `outside` it) from `root` (`None` when no point is away from it).
pub fn body_size(frame: &[f64], points: usize, root: [f64; 3], outside: &[usize]) -> Option<f64> {
    let (mut s, mut k) = (0.0, 0.0);
    for p in (0..points).filter(|p| !outside.contains(p)) {
        let v = point(frame, p);
        if valid(&v) {
            let d = sub(v, root);
            s += d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            k += 1.0;
        }
    }
    (k > 0.0 && s > 0.0).then(|| (s / k).sqrt())
}

/// A point's coordinates are a position: finite, and not the exact zeros of a marker gap.
pub(crate) fn valid(p: &[f64]) -> bool {
    p.iter().all(|v| v.is_finite()) && p.iter().any(|v| *v != 0.0)
}

/// Streaming body-centric features: push position frames, get feature frames `lag()`
/// frames later; [`BodyFeatures::finish`] gives the last ones at the end of a clip.
#[derive(Clone, Debug)]
pub struct BodyFeatures {
    rig: BodyRig,
    opts: BodyOptions,
    fps: f64,
    half: usize,
    /// Body size (RMS distance of the points from the root in the first valid frame).
    scale: Option<f64>,
    seen: usize,
    prev_q: Vec<f64>,
    prev_root: [f64; 3],
    prev_yaw: f64,
    /// Ring of the last `2 * half + 1` frames of raw channels: `q` (3n), `dq` (3n), root (3).
    ring: Vec<f64>,
    q: Vec<f64>,
    out: Vec<f64>,
}

impl BodyFeatures {
    /// Features for frames of `rig.points` points at `fps` frames per second.
    pub fn new(rig: BodyRig, opts: BodyOptions, fps: f64) -> Result<Self, ParamError> {
        if rig.points == 0 {
            return Err(ParamError::unusable("no points selected: feature frames would be empty"));
        }
        for (name, w) in [("pose", opts.pose), ("energy", opts.energy), ("root", opts.root)] {
            if !(w.is_finite() && w >= 0.0) {
                return Err(ParamError::range(format!("the {name} weight"), "zero or positive", w));
            }
        }
        if !(opts.window.is_finite() && opts.window >= 0.0 && opts.window <= 60.0) {
            return Err(ParamError::range("the feature window", "0 to 60 seconds", opts.window));
        }
        let half = (opts.window * fps / 2.0).round() as usize;
        let n3 = 3 * rig.points;
        let width = Self::channels(rig.points);
        Ok(BodyFeatures {
            opts,
            fps,
            half,
            scale: None,
            seen: 0,
            prev_q: vec![0.0; n3],
            prev_root: [0.0; 3],
            prev_yaw: 0.0,
            ring: vec![0.0; (2 * half + 1) * width],
            q: vec![0.0; n3],
            out: vec![0.0; Self::dim_for(rig.points)],
            rig,
        })
    }

    fn channels(points: usize) -> usize {
        6 * points + 3
    }

    /// Values per feature frame for `points` points.
    pub fn dim_for(points: usize) -> usize {
        6 * points + 3
    }

    /// Heap bytes held.
    pub fn heap_bytes(&self) -> usize {
        8 * (self.prev_q.capacity() + self.ring.capacity() + self.q.capacity() + self.out.capacity())
    }

    /// Values per feature frame.
    pub fn dim(&self) -> usize {
        self.out.len()
    }

    /// Frames between a position frame going in and its feature frame coming out.
    pub fn lag(&self) -> usize {
        self.half
    }

    /// Takes the next position frame (`3 * points` values); returns the feature frame of
    /// `lag()` frames earlier once there is one.
    pub fn push(&mut self, frame: &[f64]) -> Option<&[f64]> {
        let width = Self::channels(self.rig.points);
        let slots = 2 * self.half + 1;
        let slot = self.seen % slots;
        self.raw_channels(frame, slot * width);
        self.seen += 1;
        if self.seen > self.half {
            let centre = self.seen - 1 - self.half;
            let lo = centre.saturating_sub(self.half);
            let hi = self.seen; // exclusive
            self.emit(lo, hi);
            Some(&self.out)
        } else {
            None
        }
    }

    /// The feature frames still owed at the end of a clip (`lag()` of them, fewer for a clip
    /// shorter than that), each from the window truncated at the clip's end.
    pub fn finish(&mut self) -> Vec<f64> {
        let mut rest = Vec::new();
        let first = self.seen.saturating_sub(self.half);
        for centre in first..self.seen {
            let lo = centre.saturating_sub(self.half);
            self.emit(lo, self.seen);
            rest.extend_from_slice(&self.out);
        }
        rest
    }

    /// Pose in the body frame (`q`), its velocity and the root channels into ring slot `at`.
    fn raw_channels(&mut self, frame: &[f64], at: usize) {
        let n = self.rig.points;
        let up = self.rig.up;
        let root = match self.rig.root {
            Some(r) => point(frame, r),
            None => {
                let (mut c, mut k) = ([0.0; 3], 0.0);
                for p in 0..n {
                    let v = point(frame, p);
                    if valid(&v) {
                        (0..3).for_each(|i| c[i] += v[i]);
                        k += 1.0;
                    }
                }
                if k > 0.0 { c.map(|x| x / k) } else { self.prev_root }
            }
        };
        let yaw = match self.rig.across {
            Some((a, b)) => {
                let h = horizontal(up, &sub(point(frame, a), point(frame, b)));
                if h[0] == 0.0 && h[1] == 0.0 { self.prev_yaw } else { h[1].atan2(h[0]) }
            }
            None => 0.0,
        };
        if self.scale.is_none() {
            self.scale = body_size(frame, n, root, &self.rig.outside);
        }
        let scale = self.scale.unwrap_or(1.0);
        let (c, s) = (yaw.cos(), yaw.sin());
        for p in 0..n {
            if self.rig.outside.contains(&p) {
                // not the body's: it stays at the root (it adds nothing to any distance)
                self.q[3 * p..3 * p + 3].fill(0.0);
                continue;
            }
            let d = sub(point(frame, p), root);
            let h = horizontal(up, &d);
            // turn by -yaw: the across vector lies along the first horizontal axis
            let (h0, h1) = (c * h[0] + s * h[1], -s * h[0] + c * h[1]);
            self.q[3 * p] = h0 / scale;
            self.q[3 * p + 1] = h1 / scale;
            self.q[3 * p + 2] = d[up] / scale;
        }
        let first = self.seen == 0;
        let fps = self.fps;
        let w = &mut self.ring[at..at + Self::channels(n)];
        let n3 = 3 * n;
        w[..n3].copy_from_slice(&self.q);
        for i in 0..n3 {
            w[n3 + i] = if first { 0.0 } else { (self.q[i] - self.prev_q[i]) * fps };
        }
        let dr = sub(root, self.prev_root);
        let hr = horizontal(up, &dr);
        let mut dyaw = yaw - self.prev_yaw;
        if dyaw > std::f64::consts::PI {
            dyaw -= 2.0 * std::f64::consts::PI;
        } else if dyaw < -std::f64::consts::PI {
            dyaw += 2.0 * std::f64::consts::PI;
        }
        let root_ch = if first {
            [0.0; 3]
        } else {
            [(hr[0] * hr[0] + hr[1] * hr[1]).sqrt() * fps / scale, dr[up] * fps / scale, dyaw * fps]
        };
        w[2 * n3..2 * n3 + 3].copy_from_slice(&root_ch);
        self.prev_q.copy_from_slice(&self.q);
        self.prev_root = root;
        self.prev_yaw = yaw;
    }

    /// The feature frame from the raw channels of input frames `lo..hi` (all in the ring).
    fn emit(&mut self, lo: usize, hi: usize) {
        let n = self.rig.points;
        let n3 = 3 * n;
        let width = Self::channels(n);
        let slots = 2 * self.half + 1;
        let count = (hi - lo) as f64;
        let norm = 1.0 / ((n - self.rig.outside.len()).max(1) as f64).sqrt();
        self.out.iter_mut().for_each(|v| *v = 0.0);
        for f in lo..hi {
            let w = &self.ring[(f % slots) * width..(f % slots + 1) * width];
            for i in 0..n3 {
                self.out[i] += w[i];
                self.out[n3 + i] += w[n3 + i] * w[n3 + i];
            }
            for i in 0..3 {
                self.out[2 * n3 + i] += w[2 * n3 + i] * w[2 * n3 + i];
            }
        }
        let (wp, we, wr) = (self.opts.pose * norm / count, self.opts.energy * norm, self.opts.root);
        for i in 0..n3 {
            self.out[i] *= wp;
            self.out[n3 + i] = we * (self.out[n3 + i] / count).sqrt();
        }
        for i in 0..3 {
            self.out[2 * n3 + i] = wr * (self.out[2 * n3 + i] / count).sqrt();
        }
    }
}

/// Body-centric feature frames of a whole clip (`frames * 3 * points` positions): as many
/// frames out as in, `frames * BodyFeatures::dim_for(points)` values.
pub fn body_features(positions: &[f64], rig: &BodyRig, opts: BodyOptions, fps: f64) -> Result<Vec<f64>, ParamError> {
    let mut f = BodyFeatures::new(rig.clone(), opts, fps)?;
    let dim = 3 * rig.points;
    let mut out = Vec::with_capacity(positions.len() / dim.max(1) * f.dim());
    for frame in positions.chunks_exact(dim) {
        if let Some(v) = f.push(frame) {
            out.extend_from_slice(v);
        }
    }
    out.extend(f.finish());
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A root, two hips 0.2 apart along x and a point above; translated and turned.
    fn frame(dx: f64, yaw: f64, arm: f64) -> Vec<f64> {
        let (c, s) = (yaw.cos(), yaw.sin());
        // Y-up, horizontal plane (z, x): turning rotates (z, x)
        let rot = |x: f64, y: f64, z: f64| [x * c + z * s + dx, y, -x * s + z * c];
        let mut v = Vec::new();
        for p in [rot(0.0, 1.0, 0.0), rot(0.1, 1.0, 0.0), rot(-0.1, 1.0, 0.0), rot(0.0, 1.5 + arm, 0.05)] {
            v.extend_from_slice(&p);
        }
        v
    }

    fn rig() -> BodyRig {
        BodyRig::skeleton(&[None, Some(0), Some(0), Some(0)], &frame(0.0, 0.0, 0.0))
    }

    #[test]
    fn the_hips_give_the_heading() {
        let r = rig();
        assert_eq!(r.root, Some(0));
        assert_eq!(r.across, Some((1, 2)));
    }

    #[test]
    fn pose_ignores_where_the_body_stands_and_which_way_it_faces() {
        let opts = BodyOptions { window: 0.0, ..Default::default() };
        let mut a = BodyFeatures::new(rig(), opts, 30.0).unwrap();
        let mut b = BodyFeatures::new(rig(), opts, 30.0).unwrap();
        let fa = a.push(&frame(0.0, 0.0, 0.0)).unwrap().to_vec();
        let fb = b.push(&frame(5.0, 1.2, 0.0)).unwrap().to_vec();
        for i in 0..12 {
            assert!((fa[i] - fb[i]).abs() < 1e-12, "pose value {i}: {} vs {}", fa[i], fb[i]);
        }
    }

    #[test]
    fn energy_is_the_rms_velocity_in_body_sizes_per_second() {
        // the fourth point moves up 0.01 per frame at 10 fps: 0.1 per second
        let opts = BodyOptions { window: 0.0, pose: 0.0, root: 0.0, energy: 1.0 };
        let r = rig();
        let first = frame(0.0, 0.0, 0.0);
        let mut f = BodyFeatures::new(r, opts, 10.0).unwrap();
        f.push(&first);
        let out = f.push(&frame(0.0, 0.0, 0.01)).unwrap().to_vec();
        // body size: RMS distance from the root over the four points
        let d2 = 0.0 + 0.01 + 0.01 + (0.25 + 0.0025);
        let scale = (d2 / 4.0f64).sqrt();
        let expect = 0.1 / scale / 2.0; // / sqrt(4 points)
        assert!((out[12 + 3 * 3 + 2] - expect).abs() < 1e-9, "{} vs {expect}", out[12 + 11]);
        assert!(out[12..24].iter().enumerate().all(|(i, v)| i == 11 || *v == 0.0));
    }

    #[test]
    fn as_many_frames_out_as_in_and_streaming_equals_whole_clip() {
        let frames: Vec<Vec<f64>> =
            (0..40).map(|t| frame(t as f64 * 0.05, t as f64 * 0.02, (t as f64 * 0.3).sin() * 0.1)).collect();
        let flat: Vec<f64> = frames.concat();
        let opts = BodyOptions { window: 0.3, ..Default::default() };
        let whole = body_features(&flat, &rig(), opts, 30.0).unwrap();
        let dim = BodyFeatures::dim_for(4);
        assert_eq!(whole.len(), 40 * dim);
        let mut f = BodyFeatures::new(rig(), opts, 30.0).unwrap();
        assert_eq!(f.lag(), 5);
        let mut got = Vec::new();
        for fr in &frames {
            if let Some(v) = f.push(fr) {
                got.extend_from_slice(v);
            }
        }
        assert_eq!(got.len(), 35 * dim);
        assert_eq!(&whole[..got.len()], &got[..]);
        // the root group sees the walk: horizontal speed 0.05 per frame * 30 / scale
        let scale = ((0.01 + 0.01 + 0.25 + 0.0025) / 4.0f64).sqrt();
        let speed = whole[20 * dim + 24];
        assert!((speed - 1.5 / scale).abs() < 1e-9, "{speed}");
    }

    #[test]
    fn tallest_axis_finds_z_up() {
        // two points one above the other along z
        let v = [0.0, 0.0, 0.1, 0.05, 0.0, 1.7];
        assert_eq!(tallest_axis(&v, 2), 2);
    }
}
