//! Skeletons posed over time: the world rotation and position of every point per frame,
//! from which both the point clip (for the segmenter) and local joint transforms (for an
//! engine's animation clip) derive.

use super::{Clip, Format};
use glam::{DQuat, DVec3};

/// World rotation and position of every point of a skeleton, frame by frame.
#[derive(Clone, Debug, PartialEq)]
pub struct PosedSkeleton {
    /// Point names.
    pub names: Vec<String>,
    /// Parent of each point.
    pub parents: Vec<Option<usize>>,
    /// Frames per second.
    pub fps: f64,
    /// Number of frames.
    pub frames: usize,
    /// `frames * points` world rotations.
    pub rotations: Vec<DQuat>,
    /// `frames * points` world positions.
    pub positions: Vec<DVec3>,
    /// Source format.
    pub format: Format,
}

impl PosedSkeleton {
    /// Number of points.
    pub fn points(&self) -> usize {
        self.names.len()
    }

    /// Markers (or any point clip) as a skeleton of parentless points that do not turn: an
    /// engine can then play them like joints. Gaps are filled first, as the pipeline does.
    pub fn from_markers(clip: &Clip) -> PosedSkeleton {
        let (clip, _) = super::gaps::filled(clip);
        let positions: Vec<DVec3> = clip
            .positions
            .chunks_exact(3)
            .map(|c| DVec3::new(c[0], c[1], c[2]))
            .map(|p| if p.is_finite() { p } else { DVec3::ZERO })
            .collect();
        PosedSkeleton {
            names: clip.names.clone(),
            parents: vec![None; clip.points()],
            fps: clip.fps,
            frames: clip.frames,
            rotations: vec![DQuat::IDENTITY; positions.len()],
            positions,
            format: clip.format,
        }
    }

    /// Frames `start..end` (clamped to the take) as a skeleton of their own.
    pub fn frames_range(&self, start: usize, end: usize) -> PosedSkeleton {
        let n = self.points();
        let end = end.min(self.frames);
        let start = start.min(end);
        PosedSkeleton {
            names: self.names.clone(),
            parents: self.parents.clone(),
            fps: self.fps,
            frames: end - start,
            rotations: self.rotations[start * n..end * n].to_vec(),
            positions: self.positions[start * n..end * n].to_vec(),
            format: self.format,
        }
    }

    /// The point clip: world positions only.
    pub fn to_clip(&self) -> Clip {
        Clip {
            names: self.names.clone(),
            parents: self.parents.clone(),
            fps: self.fps,
            frames: self.frames,
            positions: self.positions.iter().flat_map(|p| p.to_array()).collect(),
            format: self.format,
        }
    }

    /// Local translation and rotation of point `p` at frame `f`, relative to its parent
    /// (world for a root): `parent * local = world`.
    pub fn local(&self, f: usize, p: usize) -> (DVec3, DQuat) {
        let n = self.points();
        let (r, t) = (self.rotations[f * n + p], self.positions[f * n + p]);
        match self.parents[p] {
            Some(q) => {
                let (pr, pt) = (self.rotations[f * n + q], self.positions[f * n + q]);
                let inv = pr.inverse();
                (inv * (t - pt), (inv * r).normalize())
            }
            None => (t, r),
        }
    }
}
