//! AMC motion against its ASF skeleton: parsing the frames and the forward kinematics
//! (the conventions are in the parent module's docs).

use super::{Amc, Asf, Dof};
use crate::motion::skeleton::PosedSkeleton;
use crate::motion::text::{finite, shorten};
use crate::motion::{Clip, Format, ParseError};
use glam::{DQuat, DVec3};

impl Asf {
    /// Bones ordered parents first.
    fn fk_order(&self) -> Vec<usize> {
        let mut order = Vec::with_capacity(self.bones.len());
        let mut frontier: Vec<Option<usize>> = vec![None];
        while let Some(p) = frontier.pop() {
            for (i, b) in self.bones.iter().enumerate() {
                if b.parent == p {
                    order.push(i);
                    frontier.push(Some(i));
                }
            }
        }
        order
    }

    /// Parses an AMC text against this skeleton.
    pub fn parse_amc(&self, text: &str) -> Result<Amc, ParseError> {
        let stride = self.stride();
        // where each bone's values start in a frame row
        let mut start = vec![0usize; self.bones.len()];
        let mut at = self.root_order.len();
        for (i, b) in self.bones.iter().enumerate() {
            start[i] = at;
            at += b.dof.len();
        }
        let mut radians = false;
        let mut values: Vec<f64> = Vec::new();
        let mut frames = 0usize;
        let mut filled: Vec<bool> = Vec::new();
        let mut frame_line = 0;
        let check_complete = |filled: &[bool], frame_line: usize| -> Result<(), ParseError> {
            if let Some(i) = filled.iter().position(|f| !f) {
                let name = if i == 0 { "root" } else { &self.bones[i - 1].name };
                return Err(ParseError::at(frame_line, format!("frame has no line for '{name}'")));
            }
            Ok(())
        };
        for (i, raw) in text.lines().enumerate() {
            let ln = i + 1;
            let line = raw.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            if let Some(kw) = line.strip_prefix(':') {
                if kw.eq_ignore_ascii_case("RADIANS") {
                    radians = true;
                }
                continue;
            }
            let toks: Vec<&str> = line.split_whitespace().collect();
            if toks.len() == 1 && toks[0].chars().all(|c| c.is_ascii_digit()) {
                if frames > 0 {
                    check_complete(&filled, frame_line)?;
                }
                let n: usize = toks[0].parse().map_err(|_| ParseError::at(ln, "bad frame number"))?;
                if n != frames + 1 {
                    return Err(ParseError::at(ln, format!("frame number {n} where {} was expected", frames + 1)));
                }
                frames += 1;
                frame_line = ln;
                values.resize(frames * stride, 0.0);
                filled = vec![false; self.bones.len() + 1];
                // bones without dofs never appear
                for (b, bone) in self.bones.iter().enumerate() {
                    if bone.dof.is_empty() {
                        filled[b + 1] = true;
                    }
                }
                continue;
            }
            if frames == 0 {
                return Err(ParseError::at(
                    ln,
                    format!("expected a frame number, found '{}': not an AMC file", shorten(toks[0])),
                ));
            }
            let (slot, first, count) = if toks[0] == "root" {
                (0, 0, self.root_order.len())
            } else {
                let b = self.bones.iter().position(|b| b.name == toks[0]).ok_or_else(|| {
                    ParseError::at(ln, format!("unknown bone '{}' (not in the skeleton)", shorten(toks[0])))
                })?;
                (b + 1, start[b], self.bones[b].dof.len())
            };
            if toks.len() - 1 != count {
                return Err(ParseError::at(
                    ln,
                    format!("'{}' has {} values, the skeleton gives it {count}", toks[0], toks.len() - 1),
                ));
            }
            if filled[slot] {
                return Err(ParseError::at(ln, format!("'{}' appears twice in frame {frames}", toks[0])));
            }
            filled[slot] = true;
            let base = (frames - 1) * stride + first;
            for (k, t) in toks[1..].iter().enumerate() {
                values[base + k] = finite(t, ln, "value")?;
            }
        }
        if frames == 0 {
            return Err(ParseError::whole("no frames"));
        }
        check_complete(&filled, frame_line)?;
        Ok(Amc { radians, values, frames, stride })
    }

    /// World positions (metres) of `root` and every bone end for each frame.
    pub fn to_clip(&self, amc: &Amc, fps: f64) -> Clip {
        self.posed(amc, fps).to_clip()
    }

    /// The skeleton posed at every frame: `root`, then each bone's end point with the
    /// bone's world rotation.
    pub fn posed(&self, amc: &Amc, fps: f64) -> PosedSkeleton {
        let (names, parents) = self.point_names();
        let to_rad = if amc.radians || !self.degrees { 1.0 } else { std::f64::consts::PI / 180.0 };
        let axis_rad = if self.degrees { std::f64::consts::PI / 180.0 } else { 1.0 };
        let scale = self.metres_per_unit();
        let order = self.fk_order();
        let c: Vec<DQuat> = self.bones.iter().map(|b| ordered_rotation(b.axis, b.axis_order, axis_rad)).collect();
        let c_root = ordered_rotation(self.root_orientation, self.root_axis_order, axis_rad);
        let n = self.bones.len();
        // where each bone's values start in a frame row
        let mut firsts = vec![0usize; n];
        let mut at = self.root_order.len();
        for (i, b) in self.bones.iter().enumerate() {
            firsts[i] = at;
            at += b.dof.len();
        }
        let mut positions = Vec::with_capacity(amc.frames * (n + 1));
        let mut rotations = Vec::with_capacity(amc.frames * (n + 1));
        let mut rot = vec![DQuat::IDENTITY; n];
        let mut end = vec![DVec3::ZERO; n];
        for f in 0..amc.frames {
            let row = &amc.values[f * amc.stride..(f + 1) * amc.stride];
            let mut root_pos = DVec3::ZERO;
            let mut m_root = DQuat::IDENTITY;
            for (k, d) in self.root_order.iter().enumerate() {
                match d {
                    Dof::Tx => root_pos.x = row[k] * scale,
                    Dof::Ty => root_pos.y = row[k] * scale,
                    Dof::Tz => root_pos.z = row[k] * scale,
                    // listed first, applied first
                    rotation => m_root = dof_rotation(*rotation, row[k] * to_rad) * m_root,
                }
            }
            let root_rot = c_root * m_root * c_root.inverse();
            for &i in &order {
                let b = &self.bones[i];
                let m = b
                    .dof
                    .iter()
                    .zip(&row[firsts[i]..])
                    .fold(DQuat::IDENTITY, |m, (d, v)| dof_rotation(*d, v * to_rad) * m);
                let (pr, pp) = match b.parent {
                    Some(p) => (rot[p], end[p]),
                    None => (root_rot, root_pos),
                };
                rot[i] = pr * c[i] * m * c[i].inverse();
                end[i] = pp + rot[i] * DVec3::from_array(b.direction) * (b.length * scale);
            }
            positions.push(root_pos);
            positions.extend_from_slice(&end);
            rotations.push(root_rot);
            rotations.extend_from_slice(&rot);
        }
        PosedSkeleton { names, parents, fps, frames: amc.frames, rotations, positions, format: Format::Amc }
    }
}

fn dof_rotation(d: Dof, radians: f64) -> DQuat {
    match d {
        Dof::Rx => DQuat::from_rotation_x(radians),
        Dof::Ry => DQuat::from_rotation_y(radians),
        Dof::Rz => DQuat::from_rotation_z(radians),
        // translations are separated out before rotations are composed
        Dof::Tx | Dof::Ty | Dof::Tz => DQuat::IDENTITY,
    }
}

fn axis_rotation(axis: usize, radians: f64) -> DQuat {
    match axis {
        0 => DQuat::from_rotation_x(radians),
        1 => DQuat::from_rotation_y(radians),
        _ => DQuat::from_rotation_z(radians),
    }
}

/// Rotation applying the axes in `order`, the first one first.
fn ordered_rotation(angles: [f64; 3], order: [usize; 3], to_rad: f64) -> DQuat {
    order.iter().fold(DQuat::IDENTITY, |q, &a| axis_rotation(a, angles[a] * to_rad) * q)
}
