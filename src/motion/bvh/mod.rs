//! Biovision BVH: parser, forward kinematics and writer.
//!
//! The project parses BVH itself rather than with `bvh_anim` 0.4, which cuts joint names at
//! `:` (every Mixamo joint becomes `mixamorig`), can panic on malformed input, and reports
//! no line numbers. This parser keeps names whole, accepts any channel order and position
//! channels on any joint, and returns a line-numbered error for every malformed input.

use super::skeleton::PosedSkeleton;
use super::text::read_text;
use super::{Clip, Format, LoadError, snap_fps};
use glam::{DQuat, DVec3};
use std::fmt::Write as _;
use std::path::Path;

/// One BVH channel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Channel {
    /// Translation along X.
    Xposition,
    /// Translation along Y.
    Yposition,
    /// Translation along Z.
    Zposition,
    /// Rotation about X, degrees.
    Xrotation,
    /// Rotation about Y, degrees.
    Yrotation,
    /// Rotation about Z, degrees.
    Zrotation,
}

impl Channel {
    fn parse(s: &str) -> Option<Channel> {
        Some(match s.to_ascii_lowercase().as_str() {
            "xposition" => Channel::Xposition,
            "yposition" => Channel::Yposition,
            "zposition" => Channel::Zposition,
            "xrotation" => Channel::Xrotation,
            "yrotation" => Channel::Yrotation,
            "zrotation" => Channel::Zrotation,
            _ => return None,
        })
    }

    /// The name as written in BVH files.
    pub fn name(self) -> &'static str {
        match self {
            Channel::Xposition => "Xposition",
            Channel::Yposition => "Yposition",
            Channel::Zposition => "Zposition",
            Channel::Xrotation => "Xrotation",
            Channel::Yrotation => "Yrotation",
            Channel::Zrotation => "Zrotation",
        }
    }

    /// Axis index (0 = X) and whether this is a position channel.
    pub fn axis(self) -> (usize, bool) {
        match self {
            Channel::Xposition => (0, true),
            Channel::Yposition => (1, true),
            Channel::Zposition => (2, true),
            Channel::Xrotation => (0, false),
            Channel::Yrotation => (1, false),
            Channel::Zrotation => (2, false),
        }
    }
}

/// A joint of the hierarchy.
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    /// Name, whole (`mixamorig:Hips` stays `mixamorig:Hips`).
    pub name: String,
    /// Parent joint, `None` for a root.
    pub parent: Option<usize>,
    /// Rest offset from the parent.
    pub offset: [f64; 3],
    /// Channels in the order they apply.
    pub channels: Vec<Channel>,
    /// Index of this joint's first channel in a frame row.
    pub first_channel: usize,
    /// Offsets of End Sites below this joint.
    pub end_sites: Vec<[f64; 3]>,
}

/// A parsed BVH file.
#[derive(Clone, Debug, PartialEq)]
pub struct Bvh {
    /// Joints, parents before children, in file order.
    pub joints: Vec<Joint>,
    /// Seconds per frame.
    pub frame_time: f64,
    /// The frame time exactly as written, so a written file keeps it exactly.
    pub frame_time_text: String,
    /// Number of frames.
    pub frames: usize,
    /// Channel values, `frames * channels()`, row-major.
    pub motion: Vec<f64>,
}

impl Bvh {
    /// Total channels per frame.
    pub fn channels(&self) -> usize {
        self.joints.iter().map(|j| j.channels.len()).sum()
    }

    /// Frames per second, `1 / frame_time` snapped to a whole number when within 0.01 %.
    pub fn fps(&self) -> f64 {
        snap_fps(1.0 / self.frame_time)
    }

    /// Channel values of frame `f`.
    pub fn frame(&self, f: usize) -> &[f64] {
        let c = self.channels();
        &self.motion[f * c..(f + 1) * c]
    }

    /// World rotations and positions of the joints (then, if asked, of the End Sites, which
    /// take their joint's rotation) of frame `f`, appended to `rot` and `pos`.
    pub fn world_poses(&self, f: usize, end_sites: bool, rot_out: &mut Vec<DQuat>, pos_out: &mut Vec<DVec3>) {
        let row = self.frame(f);
        let first = rot_out.len();
        for j in &self.joints {
            let (t, q) = local_transform(j, row);
            let (pr, pp) = match j.parent {
                Some(p) => (rot_out[first + p], pos_out[first + p]),
                None => (DQuat::IDENTITY, DVec3::ZERO),
            };
            rot_out.push(pr * q);
            pos_out.push(pp + pr * t);
        }
        if end_sites {
            for i in 0..self.joints.len() {
                let (r, p) = (rot_out[first + i], pos_out[first + i]);
                for e in &self.joints[i].end_sites {
                    rot_out.push(r);
                    pos_out.push(p + r * DVec3::from_array(*e));
                }
            }
        }
    }

    /// The skeleton posed at every frame (forward kinematics).
    pub fn posed(&self, end_sites: bool) -> PosedSkeleton {
        let (names, parents) = self.point_names(end_sites);
        let mut rotations = Vec::with_capacity(self.frames * names.len());
        let mut positions = Vec::with_capacity(self.frames * names.len());
        for f in 0..self.frames {
            self.world_poses(f, end_sites, &mut rotations, &mut positions);
        }
        PosedSkeleton {
            names,
            parents,
            fps: self.fps(),
            frames: self.frames,
            rotations,
            positions,
            format: Format::Bvh,
        }
    }

    /// Point names: the joints, then (if asked) one `<joint>_End` per End Site.
    pub fn point_names(&self, end_sites: bool) -> (Vec<String>, Vec<Option<usize>>) {
        let mut names: Vec<String> = self.joints.iter().map(|j| j.name.clone()).collect();
        let mut parents: Vec<Option<usize>> = self.joints.iter().map(|j| j.parent).collect();
        if end_sites {
            for (i, j) in self.joints.iter().enumerate() {
                for k in 0..j.end_sites.len() {
                    names.push(if k == 0 { format!("{}_End", j.name) } else { format!("{}_End{}", j.name, k + 1) });
                    parents.push(Some(i));
                }
            }
        }
        (names, parents)
    }

    /// The clip of world positions (forward kinematics of every frame).
    pub fn to_clip(&self, end_sites: bool) -> Clip {
        self.posed(end_sites).to_clip()
    }

    /// Writes the file: the hierarchy, then frames `range` of the motion. Values are
    /// printed in Rust's shortest round-trip form, so parsing the output gives back exactly
    /// the same numbers; the frame time is written as it was read.
    pub fn write(&self, range: std::ops::Range<usize>) -> String {
        let mut s = String::from("HIERARCHY\n");
        let children =
            |p: Option<usize>| self.joints.iter().enumerate().filter(move |(_, j)| j.parent == p).map(|(i, _)| i);
        fn joint(b: &Bvh, s: &mut String, i: usize, depth: usize, children: &dyn Fn(Option<usize>) -> Vec<usize>) {
            let j = &b.joints[i];
            let pad = "  ".repeat(depth);
            let kw = if j.parent.is_none() { "ROOT" } else { "JOINT" };
            let _ = writeln!(s, "{pad}{kw} {}", j.name);
            let _ = writeln!(s, "{pad}{{");
            let _ = writeln!(s, "{pad}  OFFSET {} {} {}", j.offset[0], j.offset[1], j.offset[2]);
            if !j.channels.is_empty() || j.parent.is_none() {
                let names: Vec<&str> = j.channels.iter().map(|c| c.name()).collect();
                let _ = writeln!(s, "{pad}  CHANNELS {} {}", j.channels.len(), names.join(" "));
            }
            for c in children(Some(i)) {
                joint(b, s, c, depth + 1, children);
            }
            for e in &j.end_sites {
                let _ =
                    writeln!(s, "{pad}  End Site\n{pad}  {{\n{pad}    OFFSET {} {} {}\n{pad}  }}", e[0], e[1], e[2]);
            }
            let _ = writeln!(s, "{pad}}}");
        }
        let kids = |p: Option<usize>| children(p).collect::<Vec<_>>();
        for r in kids(None) {
            joint(self, &mut s, r, 0, &kids);
        }
        let _ = writeln!(s, "MOTION\nFrames: {}\nFrame Time: {}", range.len(), self.frame_time_text);
        for f in range {
            let row: Vec<String> = self.frame(f).iter().map(|v| v.to_string()).collect();
            s.push_str(&row.join(" "));
            s.push('\n');
        }
        s
    }
}

impl Bvh {
    /// A BVH of a posed skeleton (for AMC or glTF sources): every point becomes a joint in
    /// depth-first order with six channels, `Xposition Yposition Zposition Zrotation
    /// Yrotation Xrotation` (local translation, then `R = Rz * Ry * Rx`, degrees), so any
    /// motion is represented, bone vectors that change length included. OFFSETs are the first
    /// frame's local translations; leaves get a zero End Site, which other tools expect.
    pub fn from_posed(s: &PosedSkeleton) -> Bvh {
        let n = s.points();
        // depth-first preorder: the order a BVH writes joints and channels in
        let mut order = Vec::with_capacity(n);
        let mut stack: Vec<usize> = (0..n).filter(|&p| s.parents[p].is_none()).rev().collect();
        while let Some(p) = stack.pop() {
            order.push(p);
            stack.extend((0..n).filter(|&c| s.parents[c] == Some(p)).rev());
        }
        let mut new_index = vec![0; n];
        for (k, &p) in order.iter().enumerate() {
            new_index[p] = k;
        }
        let has_child = |p: usize| (0..n).any(|c| s.parents[c] == Some(p));
        let channels = [
            Channel::Xposition,
            Channel::Yposition,
            Channel::Zposition,
            Channel::Zrotation,
            Channel::Yrotation,
            Channel::Xrotation,
        ];
        let joints: Vec<Joint> = order
            .iter()
            .enumerate()
            .map(|(k, &p)| Joint {
                name: s.names[p].replace(char::is_whitespace, "_"),
                parent: s.parents[p].map(|q| new_index[q]),
                offset: s.local(0, p).0.to_array(),
                channels: channels.to_vec(),
                first_channel: 6 * k,
                end_sites: if has_child(p) { Vec::new() } else { vec![[0.0; 3]] },
            })
            .collect();
        let mut motion = Vec::with_capacity(s.frames * 6 * n);
        for f in 0..s.frames {
            for &p in &order {
                let (t, r) = s.local(f, p);
                let (z, y, x) = r.to_euler(glam::EulerRot::ZYX);
                motion.extend([t.x, t.y, t.z, z.to_degrees(), y.to_degrees(), x.to_degrees()]);
            }
        }
        let frame_time = 1.0 / s.fps;
        Bvh { joints, frame_time, frame_time_text: frame_time.to_string(), frames: s.frames, motion }
    }
}

/// Local translation and rotation of a joint for one frame row.
pub(crate) fn local_transform(j: &Joint, row: &[f64]) -> (DVec3, DQuat) {
    let mut t = DVec3::from_array(j.offset);
    let mut q = DQuat::IDENTITY;
    for (k, c) in j.channels.iter().enumerate() {
        let v = row[j.first_channel + k];
        match c.axis() {
            (axis, true) => t[axis] = v, // position channels replace the offset
            (0, false) => q *= DQuat::from_rotation_x(v.to_radians()),
            (1, false) => q *= DQuat::from_rotation_y(v.to_radians()),
            (_, false) => q *= DQuat::from_rotation_z(v.to_radians()),
        }
    }
    (t, q)
}

/// Reads and parses a BVH file.
pub fn read(path: &Path) -> Result<Bvh, LoadError> {
    let text = read_text(path)?;
    parse(&text).map_err(|e| e.in_file(path))
}

mod parse;
#[cfg(test)]
mod tests;

pub use parse::parse;
