//! Posed skeletons written as a GLB: one node per joint (the hierarchy, rest pose from the
//! first frame), a skin listing them, and LINEAR animations of every joint's local
//! translation and rotation at every frame. `cut` turns a take's into one animation per
//! segment (through [`super::gltf::cut_glb`]) for sources the project cannot write back
//! (FBX); `library export` writes many takes' skeletons and clips into one ([`write()`]).

use super::skeleton::PosedSkeleton;
use serde_json::json;

/// The GLB of a posed skeleton, its animation named `name`.
pub fn from_posed(s: &PosedSkeleton, name: &str) -> Vec<u8> {
    write(&[Skeleton { name: None, rest: s }], &[Animation { name: name.to_string(), skeleton: 0, poses: s }])
}

/// A skeleton of a GLB: its nodes, posed as its first frame; with a name, under one node of
/// that name (several skeletons in one file keep their joint names apart).
pub struct Skeleton<'a> {
    /// The node the skeleton hangs under, if any.
    pub name: Option<&'a str>,
    /// The skeleton, its first frame the rest pose.
    pub rest: &'a PosedSkeleton,
}

/// An animation of a GLB: every frame of `poses` (from time 0, at its rate) on the joints
/// of skeleton `skeleton` of the same names (joints of other names are left out).
pub struct Animation<'a> {
    /// Its name.
    pub name: String,
    /// Index of the skeleton it moves.
    pub skeleton: usize,
    /// Its frames.
    pub poses: &'a PosedSkeleton,
}

/// A GLB of skeletons (one skin each) and animations of them (LINEAR samplers).
pub fn write(skeletons: &[Skeleton], animations: &[Animation]) -> Vec<u8> {
    let mut bin: Vec<u8> = Vec::new();
    let mut views = Vec::new();
    let mut accessors = Vec::new();
    let mut push = |data: &[f32], ty: &str, minmax: Option<(f32, f32)>| -> usize {
        let offset = bin.len();
        data.iter().for_each(|v| bin.extend(v.to_le_bytes()));
        views.push(json!({ "buffer": 0, "byteOffset": offset, "byteLength": data.len() * 4 }));
        let per = match ty {
            "VEC3" => 3,
            "VEC4" => 4,
            _ => 1,
        };
        let mut a =
            json!({ "bufferView": views.len() - 1, "componentType": 5126, "count": data.len() / per, "type": ty });
        if let Some((lo, hi)) = minmax {
            a["min"] = json!([lo]);
            a["max"] = json!([hi]);
        }
        accessors.push(a);
        accessors.len() - 1
    };
    // nodes: each skeleton's joints, then (for a named skeleton) the node it hangs under
    let mut nodes: Vec<serde_json::Value> = Vec::new();
    let mut skins = Vec::new();
    let mut scene = Vec::new();
    let mut bases = Vec::with_capacity(skeletons.len());
    for sk in skeletons {
        let s = sk.rest;
        let (n, base) = (s.points(), nodes.len());
        bases.push(base);
        for p in 0..n {
            let (t, r) = s.local(0, p);
            let children: Vec<usize> = (0..n).filter(|&c| s.parents[c] == Some(p)).map(|c| base + c).collect();
            let mut node = json!({ "name": s.names[p], "translation": t.as_vec3().to_array(), "rotation": r.as_quat().to_array() });
            if !children.is_empty() {
                node["children"] = json!(children);
            }
            nodes.push(node);
        }
        let roots: Vec<usize> = (0..n).filter(|&p| s.parents[p].is_none()).map(|p| base + p).collect();
        skins.push(json!({ "joints": (base..base + n).collect::<Vec<_>>() }));
        match sk.name {
            Some(name) => {
                nodes.push(json!({ "name": name, "children": roots }));
                scene.push(nodes.len() - 1);
            }
            None => scene.extend(roots),
        }
    }
    let mut anims = Vec::with_capacity(animations.len());
    for a in animations {
        let (s, base) = (a.poses, bases[a.skeleton]);
        let rest = skeletons[a.skeleton].rest;
        let frames = s.frames.max(1);
        let times: Vec<f32> = (0..frames).map(|f| (f as f64 / s.fps) as f32).collect();
        let input = push(&times, "SCALAR", Some((0.0, *times.last().unwrap_or(&0.0))));
        let mut samplers = Vec::new();
        let mut channels = Vec::new();
        for p in 0..s.points() {
            let Some(node) = rest.names.iter().position(|n| *n == s.names[p]) else { continue };
            let (t, r): (Vec<f32>, Vec<f32>) = (0..frames)
                .map(|f| {
                    let (t, r) = s.local(f, p);
                    (t.as_vec3().to_array(), r.as_quat().to_array())
                })
                .fold((Vec::new(), Vec::new()), |(mut ts, mut rs), (t, r)| {
                    ts.extend(t);
                    rs.extend(r);
                    (ts, rs)
                });
            for (values, ty, path) in [(t, "VEC3", "translation"), (r, "VEC4", "rotation")] {
                let output = push(&values, ty, None);
                samplers.push(json!({ "input": input, "output": output, "interpolation": "LINEAR" }));
                channels
                    .push(json!({ "sampler": samplers.len() - 1, "target": { "node": base + node, "path": path } }));
            }
        }
        anims.push(json!({ "name": a.name, "samplers": samplers, "channels": channels }));
    }
    let doc = json!({
        "asset": { "version": "2.0", "generator": "bevy_mocap_seg" },
        "scene": 0,
        "scenes": [{ "nodes": scene }],
        "nodes": nodes,
        "skins": skins,
        "animations": anims,
        "buffers": [{ "byteLength": bin.len() }],
        "bufferViews": views,
        "accessors": accessors,
    });
    let mut text = serde_json::to_vec(&doc).expect("a JSON value serializes");
    text.resize(text.len().div_ceil(4) * 4, b' ');
    bin.resize(bin.len().div_ceil(4) * 4, 0);
    let total = 12 + 8 + text.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend(b"glTF");
    out.extend(2u32.to_le_bytes());
    out.extend((total as u32).to_le_bytes());
    out.extend((text.len() as u32).to_le_bytes());
    out.extend(b"JSON");
    out.extend(&text);
    out.extend((bin.len() as u32).to_le_bytes());
    out.extend(b"BIN\0");
    out.extend(&bin);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::{Format, gltf};
    use glam::{DQuat, DVec3};

    /// Two joints, the child a metre above the root, the root turning and sliding: the GLB
    /// read back by the project's glTF loader gives the same positions.
    #[test]
    fn a_posed_skeleton_reads_back_from_its_glb() {
        let frames = 10;
        let mut rotations = Vec::new();
        let mut positions = Vec::new();
        for f in 0..frames {
            let r = DQuat::from_rotation_z(0.1 * f as f64);
            let root = DVec3::new(0.2 * f as f64, 0.0, 0.0);
            rotations.extend([r, r]);
            positions.extend([root, root + r * DVec3::Y]);
        }
        let s = PosedSkeleton {
            names: vec!["a".into(), "b".into()],
            parents: vec![None, Some(0)],
            fps: 30.0,
            frames,
            rotations,
            positions,
            format: Format::Fbx,
        };
        let rig = gltf::read_slice(&from_posed(&s, "take")).unwrap();
        let clip = rig.clip(None, 30.0).unwrap();
        assert_eq!(clip.names, ["a", "b"]);
        assert_eq!(clip.frames, frames);
        let want = s.to_clip();
        for (x, y) in clip.positions.iter().zip(&want.positions) {
            assert!((x - y).abs() < 1e-5, "{x} vs {y}");
        }
    }
}
