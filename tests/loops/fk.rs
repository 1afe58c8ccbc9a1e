//! A BVH reader and forward kinematics of the loop tests' own (not the crate's): the second
//! reader the written loop clips are checked through.

use glam::{DMat3, DVec3};
use std::path::Path;

/// A BVH read by this test alone: names, parents, offsets, channels, frames.
pub struct Fk {
    pub names: Vec<String>,
    pub parents: Vec<Option<usize>>,
    offsets: Vec<DVec3>,
    channels: Vec<Vec<String>>,
    pub rows: Vec<Vec<f64>>,
}

impl Fk {
    pub fn read(path: &Path) -> Fk {
        let text = std::fs::read_to_string(path).unwrap();
        let mut words = text.split_whitespace().peekable();
        let mut fk = Fk { names: vec![], parents: vec![], offsets: vec![], channels: vec![], rows: vec![] };
        let (mut stack, mut in_end): (Vec<usize>, Vec<bool>) = (vec![], vec![]);
        let mut pending_end = false;
        while let Some(w) = words.next() {
            match w {
                "ROOT" | "JOINT" => {
                    fk.names.push(words.next().unwrap().to_string());
                    fk.parents.push(stack.last().copied());
                    fk.offsets.push(DVec3::ZERO);
                    fk.channels.push(vec![]);
                }
                "End" => {
                    words.next();
                    pending_end = true;
                }
                "{" => {
                    in_end.push(pending_end);
                    if !pending_end {
                        stack.push(fk.names.len() - 1);
                    }
                    pending_end = false;
                }
                // the block closed was a joint's, not an End Site's
                "}" if in_end.pop() == Some(false) => {
                    stack.pop();
                }
                "OFFSET" => {
                    let v: Vec<f64> = (0..3).map(|_| words.next().unwrap().parse().unwrap()).collect();
                    if !in_end.last().unwrap() {
                        *fk.offsets.last_mut().unwrap() = DVec3::new(v[0], v[1], v[2]);
                    }
                }
                "CHANNELS" => {
                    let k: usize = words.next().unwrap().parse().unwrap();
                    *fk.channels.last_mut().unwrap() = (0..k).map(|_| words.next().unwrap().to_lowercase()).collect();
                }
                "MOTION" => break,
                _ => {}
            }
        }
        let (_, frames) = (words.next(), words.next().unwrap().parse::<usize>().unwrap());
        let _ = (words.next(), words.next(), words.next());
        let width: usize = fk.channels.iter().map(|c| c.len()).sum();
        for _ in 0..frames {
            fk.rows.push((0..width).map(|_| words.next().unwrap().parse().unwrap()).collect());
        }
        fk
    }

    /// World positions of the joints of frame `t`.
    pub fn frame(&self, t: usize) -> Vec<DVec3> {
        let (mut rot, mut pos): (Vec<DMat3>, Vec<DVec3>) = (vec![], vec![]);
        let mut k = 0;
        for j in 0..self.names.len() {
            let (mut off, mut r) = (self.offsets[j], DMat3::IDENTITY);
            for c in &self.channels[j] {
                let v = self.rows[t][k];
                k += 1;
                let a = v.to_radians();
                match c.as_str() {
                    "xposition" => off.x = v,
                    "yposition" => off.y = v,
                    "zposition" => off.z = v,
                    "xrotation" => r *= DMat3::from_rotation_x(a),
                    "yrotation" => r *= DMat3::from_rotation_y(a),
                    _ => r *= DMat3::from_rotation_z(a),
                }
            }
            match self.parents[j] {
                Some(p) => {
                    pos.push(pos[p] + rot[p] * off);
                    rot.push(rot[p] * r);
                }
                None => {
                    pos.push(off);
                    rot.push(r);
                }
            }
        }
        pos
    }

    pub fn frames(&self) -> Vec<Vec<DVec3>> {
        (0..self.rows.len()).map(|t| self.frame(t)).collect()
    }

    /// The body's root: the first joint down from the top with other than one child.
    pub fn body_root(&self) -> usize {
        let mut j = 0;
        loop {
            let kids: Vec<usize> = (0..self.names.len()).filter(|&c| self.parents[c] == Some(j)).collect();
            if kids.len() != 1 {
                return j;
            }
            j = kids[0];
        }
    }
}

/// RMS per point over `points` of `a - b`, each less its root when `roots` are given.
pub fn rms(a: &[DVec3], b: &[DVec3], points: &[usize], roots: Option<(DVec3, DVec3)>) -> f64 {
    let (ra, rb) = roots.unwrap_or((DVec3::ZERO, DVec3::ZERO));
    let s: f64 = points.iter().map(|&p| ((a[p] - ra) - (b[p] - rb)).length_squared()).sum();
    (s / points.len() as f64).sqrt()
}

pub fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}
