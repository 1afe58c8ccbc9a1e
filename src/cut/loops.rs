//! Loop clips (issues 25 and 39): the frames of each loop that
//! [`find_loops`](crate::analysis::loops::find_loops) found, made to be played over and over,
//! written one file per loop: BVH for skeletons (any skeleton format, converted as `cut`
//! converts FBX) and CSV for marker captures (`mocap-seg positions`' columns).
//!
//! By default a clip is **seamless**: in place (the loop's travel and its turn taken out at a
//! constant rate, [`align`](super::align), the root motion reported apart), and its seam
//! eased: its last frames are eased into the aligned frames that lead into its first one, so
//! the step from the last frame to the first is one the take itself made. How many frames are
//! eased follows from the seam: at least 0.1 s, and enough that the ease adds no more than the
//! clip's median step per frame (at most half the loop). A clip is then checked as a player
//! shows it ([`super::playable`]). [`LoopClipOptions::raw`] keeps the take's own frames.
//!
//! One source of loop frames for every user: `mocap-seg loops --out`, the library export's
//! `_loop` clips, the plugin's `SegmentLoops` and (through `mocap-seg loops`) the Blender
//! add-on's cyclic actions.

use super::CutError;
use super::align::{Alignment, Planar, angle_between, euler_near, euler_order};
use crate::method::body::BodyRig;
use crate::method::gait::horizontal_axes;
use crate::motion::bvh::{Bvh, Channel, local_transform};
use crate::motion::skeleton::PosedSkeleton;
use crate::motion::{Clip, Document, LoadError, Motion, gaps};
use glam::{DQuat, DVec3};

/// The shortest seam ease, seconds: a tenth of a second, about the shortest blend a game
/// engine's animation transitions use.
pub const MIN_BLEND_SECONDS: f64 = 0.1;

/// How loop clips are made.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LoopClipOptions {
    /// Keep the take's own frames: no alignment, no ease, no check (`--raw`).
    pub raw: bool,
    /// Frames of the seam ease, instead of the automatic choice (`--blend`; 0: none).
    pub blend: Option<usize>,
}

/// What a take is, for writing its frames.
#[derive(Clone, Debug)]
enum Frames {
    /// A skeleton, as BVH channels.
    Skeleton(Bvh),
    /// A marker capture as read (gaps stay gaps).
    Markers(Clip),
}

/// A take ready to have its loops made: its frames, and the body's track (the root's place
/// and which way is left) that the alignment follows.
#[derive(Clone, Debug)]
pub struct LoopSource {
    frames: Frames,
    /// World positions of the points (joints, or gap-filled markers), `frames * points`.
    pub(crate) positions: Vec<[f64; 3]>,
    points: usize,
    /// The body's root joint (`None`: the markers' centroid).
    root_point: Option<usize>,
    /// Points that are not the body's (joints above its root), left out of the checks.
    pub(crate) outside: Vec<usize>,
    /// The joint that carries the travel and turn taken out: the body's root when every
    /// joint above it stays still (with their constant world transform), else the top joint.
    carrier: (usize, Option<(DVec3, DQuat)>),
    /// The body's left, horizontal ([`horizontal_axes`] axes), per frame (`None`: no hips to tell).
    left: Vec<Option<[f64; 2]>>,
    /// The vertical axis.
    pub(crate) up: usize,
    /// Frames per second.
    pub fps: f64,
}

impl LoopSource {
    /// The source of a file read (its frames are the clip's the loops were found on).
    pub fn of(m: &Motion) -> Result<LoopSource, LoadError> {
        Ok(match &m.document {
            Document::Markers(c) => LoopSource::markers(c.clone()),
            _ => LoopSource::skeleton(m.to_bvh()?),
        })
    }

    /// The source of a skeleton's BVH channels (Y up, as the loaders give skeletons).
    pub fn skeleton(bvh: Bvh) -> LoopSource {
        let posed = bvh.posed(false);
        let points = posed.points();
        let positions: Vec<[f64; 3]> = posed.positions.iter().map(|p| p.to_array()).collect();
        let first: Vec<f64> = positions.iter().take(points).flatten().copied().collect();
        let rig = BodyRig::skeleton(&posed.parents, &first);
        // the body's left as locomotion reads it (the hips, by their names' sides)
        let left = crate::analysis::locomotion::body_track(&posed.to_clip()).left;
        let carrier = match rig.root {
            Some(r) if r > 0 && still_above(&bvh, r) => {
                let parent = bvh.joints[r].parent.map(|p| (posed.positions[p], posed.rotations[p]));
                (r, parent)
            }
            _ => (0, None),
        };
        LoopSource {
            fps: posed.fps,
            outside: rig.outside.clone(),
            carrier,
            frames: Frames::Skeleton(bvh),
            positions,
            points,
            root_point: rig.root,
            left,
            up: 1,
        }
    }

    /// The source of a marker capture: its root the centroid, its vertical the tallest axis,
    /// no heading (the loop search compares markers in world axes, so a loop does not turn).
    pub fn markers(clip: Clip) -> LoopSource {
        let (filled, _) = gaps::filled(&clip);
        let up = crate::analysis::body_rig(&filled).up;
        let positions = (0..filled.frames * filled.points())
            .map(|i| {
                let v = &filled.positions[3 * i..3 * i + 3];
                [v[0], v[1], v[2]]
            })
            .collect();
        LoopSource {
            fps: clip.fps,
            points: clip.points(),
            left: vec![None; clip.frames],
            frames: Frames::Markers(clip),
            positions,
            root_point: None,
            outside: Vec::new(),
            carrier: (0, None),
            up,
        }
    }

    /// Extension of the clips.
    pub fn extension(&self) -> &'static str {
        match self.frames {
            Frames::Skeleton(_) => "bvh",
            Frames::Markers(_) => "csv",
        }
    }

    /// Frames of the take.
    pub fn frames(&self) -> usize {
        match &self.frames {
            Frames::Skeleton(b) => b.frames,
            Frames::Markers(c) => c.frames,
        }
    }

    /// Points per frame of [`LoopSource::positions_of`].
    pub fn points(&self) -> usize {
        self.points
    }

    fn row(&self, t: usize) -> &[f64] {
        match &self.frames {
            Frames::Skeleton(b) => b.frame(t),
            Frames::Markers(c) => c.frame(t),
        }
    }

    /// The body's root at frame `t` of positions `pos` (`points` per frame).
    pub(crate) fn root_in(&self, pos: &[[f64; 3]], t: usize) -> [f64; 3] {
        let frame = &pos[t * self.points..(t + 1) * self.points];
        match self.root_point {
            Some(r) => frame[r],
            None => {
                let (mut c, mut k) = ([0.0; 3], 0.0);
                for v in frame.iter().filter(|v| v.iter().all(|x| x.is_finite())) {
                    (0..3).for_each(|i| c[i] += v[i]);
                    k += 1.0;
                }
                if k > 0.0 { c.map(|x| x / k) } else { c }
            }
        }
    }

    /// The body's root at frame `t` of the take.
    pub fn root(&self, t: usize) -> [f64; 3] {
        self.root_in(&self.positions, t)
    }

    /// The body's left at frame `t` ([`horizontal_axes`] axes), if the skeleton has hips.
    pub fn left(&self, t: usize) -> Option<[f64; 2]> {
        self.left.get(t).copied().flatten()
    }

    /// The alignment of loop `start..end`: the body's motion from frame `start` to `end`
    /// (where and how it faces), taken out at a constant rate about the root at `start`.
    pub fn alignment(&self, start: usize, end: usize) -> Alignment {
        let (a, b) = horizontal_axes(self.up);
        let (r0, r1) = (self.root(start), self.root(end.min(self.frames() - 1)));
        let turn = match (self.left(start), self.left(end.min(self.frames() - 1))) {
            (Some(l0), Some(l1)) => angle_between(l0, l1),
            _ => 0.0,
        };
        Alignment { up: self.up, pivot: [r0[a], r0[b]], motion: Planar { turn, shift: [r1[a] - r0[a], r1[b] - r0[b]] } }
    }

    /// Frame `t` of the take with `al` taken out at `f` of the way through its loop; `near`
    /// is the row before it (Euler angles stay near it).
    fn aligned_row(&self, t: usize, al: &Alignment, f: f64, near: Option<&[f64]>) -> Result<Vec<f64>, CutError> {
        let mut row = self.row(t).to_vec();
        match &self.frames {
            Frames::Markers(_) => {
                for p in row.chunks_exact_mut(3) {
                    let q = al.point(f, [p[0], p[1], p[2]]);
                    p.copy_from_slice(&q);
                }
            }
            Frames::Skeleton(b) => {
                let top = &b.joints[self.carrier.0];
                let at = |c: Channel| top.channels.iter().position(|&x| x == c).map(|k| top.first_channel + k);
                let pos = [Channel::Xposition, Channel::Yposition, Channel::Zposition].map(at);
                let rot: Vec<(usize, usize)> = top
                    .channels
                    .iter()
                    .enumerate()
                    .filter_map(|(k, c)| (!c.axis().1).then_some((top.first_channel + k, c.axis().0)))
                    .collect();
                let order = (rot.len() == 3).then(|| euler_order([rot[0].1, rot[1].1, rot[2].1])).flatten();
                let (Some(order), [Some(px), Some(py), Some(pz)]) = (order, pos) else {
                    return Err(CutError::Loop(format!(
                        "the top joint {} has no three position and three rotation channels to take the loop's travel and turn out of",
                        top.name
                    )));
                };
                // the carrier's world transform moved, back in its parent's frame
                let (t3, q) = local_transform(top, &row);
                let (pt, pq) = self.carrier.1.unwrap_or((DVec3::ZERO, DQuat::IDENTITY));
                let moved = DVec3::from_array(al.point(f, (pt + pq * t3).to_array()));
                let moved = (pq.inverse() * (moved - pt)).to_array();
                let q = pq.inverse() * al.rotation(f) * pq * q;
                let reference = near.unwrap_or(&row);
                let e = euler_near(q, order, [reference[rot[0].0], reference[rot[1].0], reference[rot[2].0]]);
                (row[px], row[py], row[pz]) = (moved[0], moved[1], moved[2]);
                for (k, &(i, _)) in rot.iter().enumerate() {
                    row[i] = e[k];
                }
            }
        }
        Ok(row)
    }

    /// Take frames `from..to` aligned for loop `start..end` (each at its own fraction of the
    /// loop, outside it too).
    pub(crate) fn aligned(&self, from: usize, to: usize, start: usize, end: usize) -> Result<Vec<Vec<f64>>, CutError> {
        let al = self.alignment(start, end);
        let len = (end - start) as f64;
        let mut rows: Vec<Vec<f64>> = Vec::with_capacity(to - from);
        for t in from..to {
            let f = (t as f64 - start as f64) / len;
            let row = self.aligned_row(t, &al, f, rows.last().map(|r| &r[..]))?;
            rows.push(row);
        }
        Ok(rows)
    }

    /// The take's own frames `start..end`.
    pub(crate) fn raw(&self, start: usize, end: usize) -> Vec<Vec<f64>> {
        (start..end).map(|t| self.row(t).to_vec()).collect()
    }

    /// Whether value `i` of a row is an angle (eased the short way round).
    fn is_angle(&self) -> Vec<bool> {
        match &self.frames {
            Frames::Skeleton(b) => b.joints.iter().flat_map(|j| j.channels.iter().map(|c| !c.axis().1)).collect(),
            Frames::Markers(c) => vec![false; c.dim()],
        }
    }

    /// Eases `row` towards `toward` by `w` (angles the shorter way round; gaps stay gaps).
    pub(crate) fn ease(&self, row: &mut [f64], toward: &[f64], w: f64) {
        for ((v, &b), angle) in row.iter_mut().zip(toward).zip(self.is_angle()) {
            if !(v.is_finite() && b.is_finite()) {
                continue;
            }
            let d = if angle { (b - *v + 180.0).rem_euclid(360.0) - 180.0 } else { b - *v };
            *v += w * d;
        }
    }

    /// World positions (`points` per frame) of rows of this take's values.
    pub fn positions_of(&self, rows: &[Vec<f64>]) -> Vec<[f64; 3]> {
        match &self.frames {
            Frames::Skeleton(b) => {
                let clip = Bvh { frames: rows.len(), motion: rows.concat(), ..b.clone() };
                clip.posed(false).positions.iter().map(|p| p.to_array()).collect()
            }
            Frames::Markers(_) => rows.iter().flat_map(|r| r.chunks_exact(3).map(|p| [p[0], p[1], p[2]])).collect(),
        }
    }

    /// The poses of rows for a player that repeats them: the rows, then the first again one
    /// frame time after the last, so the repeat wraps from a pose to the same pose.
    pub fn periodic_poses(&self, rows: &[Vec<f64>]) -> PosedSkeleton {
        let mut rows = rows.to_vec();
        rows.push(rows[0].clone());
        match &self.frames {
            Frames::Skeleton(b) => Bvh { frames: rows.len(), motion: rows.concat(), ..b.clone() }.posed(false),
            Frames::Markers(clip) => {
                let mut c = Clip { frames: rows.len(), positions: rows.concat(), ..clip.clone() };
                gaps::fill_clip_gaps(&mut c);
                PosedSkeleton::from_markers(&c)
            }
        }
    }

    /// The file of rows of this take's values.
    pub fn file(&self, rows: &[Vec<f64>]) -> Vec<u8> {
        match &self.frames {
            Frames::Skeleton(b) => {
                let clip = Bvh { frames: rows.len(), motion: rows.concat(), ..b.clone() };
                clip.write(0..clip.frames).into_bytes()
            }
            Frames::Markers(clip) => {
                let c = Clip { frames: rows.len(), positions: rows.concat(), ..clip.clone() };
                crate::export::positions_csv(&c).into_bytes()
            }
        }
    }

    /// Where the body goes in the character's frame from frame `t` to `t + 1` of the take:
    /// (forward, left, turn in degrees counter-clockwise seen from above), the forward and
    /// left axes those of frame `t` (the root motion an engine takes from a clip in world axes).
    pub fn step_motion(&self, t: usize) -> [f64; 3] {
        let al = self.alignment(t, t + 1);
        let (fwd, left) = self.axes(t);
        let s = al.motion.shift;
        [s[0] * fwd[0] + s[1] * fwd[1], s[0] * left[0] + s[1] * left[1], al.motion.turn.to_degrees()]
    }

    /// The character's forward and left at frame `t` (unit, [`horizontal_axes`] axes): left from the
    /// hips, forward a quarter turn clockwise from it; without hips, the plane's axes.
    pub fn axes(&self, t: usize) -> ([f64; 2], [f64; 2]) {
        match self.left(t) {
            Some(l) => {
                let n = (l[0] * l[0] + l[1] * l[1]).sqrt();
                let l = [l[0] / n, l[1] / n];
                ([l[1], -l[0]], l)
            }
            None => ([1.0, 0.0], [0.0, 1.0]),
        }
    }
}

/// Whether every joint above joint `j` keeps its channels' values through the take.
fn still_above(b: &Bvh, j: usize) -> bool {
    let mut above = b.joints[j].parent;
    while let Some(a) = above {
        let joint = &b.joints[a];
        let range = joint.first_channel..joint.first_channel + joint.channels.len();
        let first = &b.frame(0)[range.clone()];
        if (1..b.frames).any(|t| b.frame(t)[range.clone()].iter().zip(first).any(|(x, y)| (x - y).abs() > 1e-9)) {
            return false;
        }
        above = joint.parent;
    }
    true
}

#[cfg(test)]
#[path = "loops_tests.rs"]
mod tests;
