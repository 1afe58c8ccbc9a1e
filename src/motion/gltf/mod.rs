//! glTF 2.0 / GLB skins: the joints of every skin, one animation sampled at a fixed rate,
//! joint world positions from the node hierarchy.
//!
//! The file is read into plain data ([`GltfRig`]) once; [`GltfRig::clip`] samples an
//! animation (LINEAR with slerp for rotations, STEP, CUBICSPLINE) at any rate. Reading is
//! wrapped so that a panic inside the `gltf` crate on a malformed file becomes an error.

use super::skeleton::PosedSkeleton;
use super::text::read_bytes;
use super::{AnimationChoice, Clip, Format, LoadError, ParseError};
use glam::{DMat4, DQuat, DVec3};
use std::path::Path;

/// Rate at which an animation is sampled when none is given (the analysis rate, so no
/// further resampling happens).
pub const DEFAULT_SAMPLE_FPS: f64 = 30.0;

/// Frames of an animation of `duration` seconds sampled at `fps` from 0 to its last key. Key
/// times are `f32`: a last key a hair before a frame time (0.7 stored as 0.69999999) still
/// counts as that frame.
pub fn frames_at(duration: f64, fps: f64) -> usize {
    (duration * fps + 1e-4).floor() as usize + 1
}

/// How a track interpolates between keys.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interp {
    /// Linear (slerp for rotations).
    Linear,
    /// Hold the previous key.
    Step,
    /// Cubic Hermite with in/out tangents per key.
    CubicSpline,
}

/// Which node property a track drives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Property {
    /// Translation.
    Translation,
    /// Rotation (quaternion `x, y, z, w`).
    Rotation,
    /// Scale.
    Scale,
}

/// One animation channel as plain data.
#[derive(Clone, Debug, PartialEq)]
pub struct Track {
    /// Target node.
    pub node: usize,
    /// Driven property.
    pub property: Property,
    /// Interpolation.
    pub interp: Interp,
    /// Key times in seconds, non-decreasing.
    pub times: Vec<f64>,
    /// Values, 4 per entry (3-vectors pad with 0); CUBICSPLINE holds
    /// `[in_tangent, value, out_tangent]` per key.
    pub values: Vec<[f64; 4]>,
}

/// An animation: its name and tracks.
#[derive(Clone, Debug, PartialEq)]
pub struct Animation {
    /// Name, if the file gives one.
    pub name: Option<String>,
    /// Channels (morph-weight channels are left out).
    pub tracks: Vec<Track>,
    /// Last key time.
    pub duration: f64,
}

/// A node's default local transform.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Trs {
    /// Translation.
    pub t: DVec3,
    /// Rotation.
    pub r: DQuat,
    /// Scale.
    pub s: DVec3,
}

impl Trs {
    fn matrix(&self) -> DMat4 {
        DMat4::from_scale_rotation_translation(self.s, self.r, self.t)
    }
}

/// The skeleton and animations of a glTF file, as plain data.
#[derive(Clone, Debug, PartialEq)]
pub struct GltfRig {
    /// Parent of every node.
    pub node_parent: Vec<Option<usize>>,
    /// Default local transform of every node.
    pub node_rest: Vec<Trs>,
    /// Node index of each joint (the union of all skins' joints, first skin first).
    pub joints: Vec<usize>,
    /// Joint names (node names, made unique).
    pub names: Vec<String>,
    /// Nearest ancestor that is also a joint, per joint.
    pub parents: Vec<Option<usize>>,
    /// Inverse bind matrix per joint (identity where a skin gives none).
    pub inverse_bind: Vec<DMat4>,
    /// The animations in file order.
    pub animations: Vec<Animation>,
}

/// Reads a glTF or GLB file's skins and animations.
pub fn read(path: &Path) -> Result<GltfRig, LoadError> {
    let bytes = read_bytes(path)?;
    from_bytes(&bytes, path.parent()).map_err(|e| e.in_file(path))
}

/// Reads a glTF or GLB from memory; `base` is the folder external buffers are read from
/// (`None`: only embedded buffers).
pub fn from_bytes(bytes: &[u8], base: Option<&Path>) -> Result<GltfRig, ParseError> {
    guarded(|| {
        let (g, buffers) = parse(bytes, base)?;
        rig_from(&g.document, &buffers)
    })
}

/// Reads a GLB (or a self-contained glTF) from memory: what [`read`] does for a file whose
/// buffers are embedded.
pub fn read_slice(bytes: &[u8]) -> Result<GltfRig, ParseError> {
    from_bytes(bytes, None)
}

/// Runs `f`, turning a panic inside the `gltf` crate (it indexes buffers itself) into an
/// error: a malformed file must not take the process down.
fn guarded<T>(f: impl FnOnce() -> Result<T, ParseError>) -> Result<T, ParseError> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f))
        .unwrap_or_else(|_| Err(ParseError::whole("malformed glTF: its data could not be read")))
}

/// The validated document and its buffers.
fn parse(bytes: &[u8], base: Option<&Path>) -> Result<(gltf::Gltf, Vec<gltf::buffer::Data>), ParseError> {
    let g = gltf::Gltf::from_slice(bytes).map_err(|e| ParseError::whole(format!("not a valid glTF file: {e}")))?;
    let buffers = gltf::import_buffers(&g.document, base, g.blob.clone())
        .map_err(|e| ParseError::whole(format!("cannot read the glTF buffers: {e}")))?;
    Ok((g, buffers))
}

fn rig_from(doc: &gltf::Document, buffers: &[gltf::buffer::Data]) -> Result<GltfRig, ParseError> {
    let n = doc.nodes().len();
    let mut node_parent = vec![None; n];
    for node in doc.nodes() {
        for c in node.children() {
            node_parent[c.index()] = Some(node.index());
        }
    }
    let node_rest: Vec<Trs> = doc
        .nodes()
        .map(|node| {
            let (t, r, s) = node.transform().decomposed();
            Trs {
                t: DVec3::from_array(t.map(f64::from)),
                r: DQuat::from_array(r.map(f64::from)).normalize(),
                s: DVec3::from_array(s.map(f64::from)),
            }
        })
        .collect();
    let mut joints: Vec<usize> = Vec::new();
    let mut inverse_bind: Vec<DMat4> = Vec::new();
    if doc.skins().len() == 0 {
        return Err(ParseError::whole("the file has no skin (no skeleton to segment)"));
    }
    for skin in doc.skins() {
        let reader = skin.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
        let ibms: Vec<[[f32; 4]; 4]> = reader.read_inverse_bind_matrices().map(|i| i.collect()).unwrap_or_default();
        for (k, j) in skin.joints().enumerate() {
            if !joints.contains(&j.index()) {
                joints.push(j.index());
                inverse_bind.push(
                    ibms.get(k).map_or(DMat4::IDENTITY, |m| DMat4::from_cols_array_2d(&m.map(|c| c.map(f64::from)))),
                );
            }
        }
    }
    if joints.is_empty() {
        return Err(ParseError::whole("the skins have no joints"));
    }
    let mut names: Vec<String> = Vec::with_capacity(joints.len());
    for &j in &joints {
        let node = doc.nodes().nth(j).expect("joint index validated");
        let base = node.name().map(str::to_string).unwrap_or_else(|| format!("node{j}"));
        let name = if names.contains(&base) { format!("{base}#{j}") } else { base };
        names.push(name);
    }
    let parents = joints
        .iter()
        .map(|&j| {
            let mut p = node_parent[j];
            while let Some(q) = p {
                if let Some(k) = joints.iter().position(|&x| x == q) {
                    return Some(k);
                }
                p = node_parent[q];
            }
            None
        })
        .collect();
    let mut animations = Vec::new();
    for anim in doc.animations() {
        let mut tracks = Vec::new();
        for ch in anim.channels() {
            let property = match ch.target().property() {
                gltf::animation::Property::Translation => Property::Translation,
                gltf::animation::Property::Rotation => Property::Rotation,
                gltf::animation::Property::Scale => Property::Scale,
                gltf::animation::Property::MorphTargetWeights => continue,
            };
            let interp = match ch.sampler().interpolation() {
                gltf::animation::Interpolation::Linear => Interp::Linear,
                gltf::animation::Interpolation::Step => Interp::Step,
                gltf::animation::Interpolation::CubicSpline => Interp::CubicSpline,
            };
            let reader = ch.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
            let what = || format!("animation {} channel {}", anim.index(), ch.index());
            let times: Vec<f64> = reader
                .read_inputs()
                .ok_or_else(|| ParseError::whole(format!("{}: key times cannot be read", what())))?
                .map(f64::from)
                .collect();
            let values: Vec<[f64; 4]> = match reader
                .read_outputs()
                .ok_or_else(|| ParseError::whole(format!("{}: values cannot be read", what())))?
            {
                gltf::animation::util::ReadOutputs::Translations(it) => {
                    it.map(|v| [v[0], v[1], v[2], 0.0].map(f64::from)).collect()
                }
                gltf::animation::util::ReadOutputs::Scales(it) => {
                    it.map(|v| [v[0], v[1], v[2], 0.0].map(f64::from)).collect()
                }
                gltf::animation::util::ReadOutputs::Rotations(r) => r.into_f32().map(|v| v.map(f64::from)).collect(),
                gltf::animation::util::ReadOutputs::MorphTargetWeights(_) => continue,
            };
            if times.is_empty() {
                return Err(ParseError::whole(format!("{}: no keys", what())));
            }
            if times.iter().any(|t| !t.is_finite()) || times.windows(2).any(|w| w[1] < w[0]) {
                return Err(ParseError::whole(format!("{}: key times are not finite and increasing", what())));
            }
            if values.iter().flatten().any(|v| !v.is_finite()) {
                return Err(ParseError::whole(format!("{}: a value is not finite", what())));
            }
            let per_key = if interp == Interp::CubicSpline { 3 } else { 1 };
            if values.len() != times.len() * per_key {
                return Err(ParseError::whole(format!(
                    "{}: {} keys but {} values (expected {})",
                    what(),
                    times.len(),
                    values.len(),
                    times.len() * per_key
                )));
            }
            tracks.push(Track { node: ch.target().node().index(), property, interp, times, values });
        }
        let duration = tracks.iter().filter_map(|t| t.times.last().copied()).fold(0.0, f64::max);
        animations.push(Animation { name: anim.name().map(str::to_string), tracks, duration });
    }
    Ok(GltfRig { node_parent, node_rest, joints, names, parents, inverse_bind, animations })
}

/// Samples one track at time `t`; rotations come back normalised.
fn sample(track: &Track, t: f64) -> [f64; 4] {
    let times = &track.times;
    let cubic = track.interp == Interp::CubicSpline;
    let value = |k: usize| if cubic { track.values[3 * k + 1] } else { track.values[k] };
    let last = times.len() - 1;
    let out = if t <= times[0] {
        value(0)
    } else if t >= times[last] {
        value(last)
    } else {
        // k with times[k] <= t < times[k + 1]
        let k = times.partition_point(|&x| x <= t) - 1;
        let dt = times[k + 1] - times[k];
        let s = if dt > 0.0 { (t - times[k]) / dt } else { 0.0 };
        match track.interp {
            Interp::Step => value(k),
            Interp::Linear if track.property == Property::Rotation => {
                let a = DQuat::from_array(value(k));
                let b = DQuat::from_array(value(k + 1));
                a.slerp(b, s).to_array()
            }
            Interp::Linear => {
                let (a, b) = (value(k), value(k + 1));
                [0, 1, 2, 3].map(|i| a[i] + s * (b[i] - a[i]))
            }
            Interp::CubicSpline => {
                let (v0, b0) = (track.values[3 * k + 1], track.values[3 * k + 2]);
                let (a1, v1) = (track.values[3 * (k + 1)], track.values[3 * (k + 1) + 1]);
                let (s2, s3) = (s * s, s * s * s);
                let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
                let h10 = s3 - 2.0 * s2 + s;
                let h01 = -2.0 * s3 + 3.0 * s2;
                let h11 = s3 - s2;
                // tangents scale with the key interval
                [0, 1, 2, 3].map(|i| h00 * v0[i] + h10 * dt * b0[i] + h01 * v1[i] + h11 * dt * a1[i])
            }
        }
    };
    if track.property == Property::Rotation {
        let q = DQuat::from_array(out);
        let len = q.length();
        if len > 0.0 { (q / len).to_array() } else { DQuat::IDENTITY.to_array() }
    } else {
        out
    }
}

impl GltfRig {
    /// World matrices of every node for the given local transforms.
    fn world(&self, local: &[Trs]) -> Vec<DMat4> {
        let n = local.len();
        let mut world: Vec<Option<DMat4>> = vec![None; n];
        fn get(i: usize, rig: &GltfRig, local: &[Trs], world: &mut Vec<Option<DMat4>>, depth: usize) -> DMat4 {
            if let Some(m) = world[i] {
                return m;
            }
            let m = match rig.node_parent[i] {
                // a cycle is impossible in a valid file; cut it rather than recurse forever
                Some(p) if depth < 4096 => get(p, rig, local, world, depth + 1) * local[i].matrix(),
                _ => local[i].matrix(),
            };
            world[i] = Some(m);
            m
        }
        (0..n).map(|i| get(i, self, local, &mut world, 0)).collect()
    }

    /// World matrices of the joints in the rest pose (the nodes' default transforms).
    pub fn rest_joint_matrices(&self) -> Vec<DMat4> {
        let w = self.world(&self.node_rest);
        self.joints.iter().map(|&j| w[j]).collect()
    }

    /// Index of the chosen animation (default the first).
    pub fn animation_index(&self, choice: Option<&AnimationChoice>) -> Result<usize, ParseError> {
        if self.animations.is_empty() {
            return Err(ParseError::whole("the file has no animation"));
        }
        let list = || {
            self.animations
                .iter()
                .enumerate()
                .map(|(i, a)| format!("{i}: {}", a.name.as_deref().unwrap_or("(unnamed)")))
                .collect::<Vec<_>>()
                .join(", ")
        };
        match choice {
            None => Ok(0),
            Some(AnimationChoice::Index(i)) if *i < self.animations.len() => Ok(*i),
            Some(AnimationChoice::Index(i)) => {
                Err(ParseError::whole(format!("no animation {i} (animations are {})", list())))
            }
            Some(AnimationChoice::Name(n)) => self
                .animations
                .iter()
                .position(|a| a.name.as_deref() == Some(n.as_str()))
                .ok_or_else(|| ParseError::whole(format!("no animation named '{n}' (animations are {})", list()))),
        }
    }

    /// Joint world positions of an animation sampled at `fps` from 0 to its last key.
    pub fn clip(&self, choice: Option<&AnimationChoice>, fps: f64) -> Result<Clip, ParseError> {
        Ok(self.posed(choice, fps)?.to_clip())
    }

    /// Joint world rotations and positions of an animation sampled at `fps` from 0 to its
    /// last key (scale is not kept: a skeleton's joints carry rotations and positions).
    pub fn posed(&self, choice: Option<&AnimationChoice>, fps: f64) -> Result<PosedSkeleton, ParseError> {
        let anim = &self.animations[self.animation_index(choice)?];
        if anim.tracks.is_empty() {
            return Err(ParseError::whole("the animation has no transform channels"));
        }
        let wanted = anim.duration * fps + 1.0;
        super::check_size(wanted, 3 * self.joints.len(), &format!("the animation ({} s at {fps} fps)", anim.duration))
            .map_err(ParseError::whole)?;
        let frames = frames_at(anim.duration, fps);
        let mut positions = Vec::with_capacity(frames * self.joints.len());
        let mut rotations = Vec::with_capacity(frames * self.joints.len());
        let mut local = self.node_rest.clone();
        for f in 0..frames {
            let t = f as f64 / fps;
            for tr in &anim.tracks {
                let v = sample(tr, t);
                let node = &mut local[tr.node];
                match tr.property {
                    Property::Translation => node.t = DVec3::new(v[0], v[1], v[2]),
                    Property::Scale => node.s = DVec3::new(v[0], v[1], v[2]),
                    Property::Rotation => node.r = DQuat::from_array(v),
                }
            }
            let world = self.world(&local);
            for &j in &self.joints {
                let (_, r, t) = world[j].to_scale_rotation_translation();
                positions.push(t);
                rotations.push(r);
            }
        }
        Ok(PosedSkeleton {
            names: self.names.clone(),
            parents: self.parents.clone(),
            fps,
            frames,
            rotations,
            positions,
            format: Format::Gltf,
        })
    }
}

mod cut;
#[cfg(test)]
mod tests;

pub use cut::{CutAnimation, cut_glb};
