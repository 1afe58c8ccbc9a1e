//! A posed skeleton written as a GLB: one node per joint (the hierarchy, rest pose from the
//! first frame), a skin listing them, and one LINEAR animation of every joint's local
//! translation and rotation at every frame. `cut` turns it into one animation per segment
//! (through [`super::gltf::cut_glb`]) for sources the project cannot write back (FBX).

use super::skeleton::PosedSkeleton;
use serde_json::json;

/// The GLB of a posed skeleton, its animation named `name`.
pub fn from_posed(s: &PosedSkeleton, name: &str) -> Vec<u8> {
    let n = s.points();
    let frames = s.frames.max(1);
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
    let times: Vec<f32> = (0..frames).map(|f| (f as f64 / s.fps) as f32).collect();
    let input = push(&times, "SCALAR", Some((0.0, *times.last().unwrap_or(&0.0))));
    let mut samplers = Vec::new();
    let mut channels = Vec::new();
    for p in 0..n {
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
            channels.push(json!({ "sampler": samplers.len() - 1, "target": { "node": p, "path": path } }));
        }
    }
    let nodes: Vec<serde_json::Value> = (0..n)
        .map(|p| {
            let (t, r) = s.local(0, p);
            let children: Vec<usize> = (0..n).filter(|&c| s.parents[c] == Some(p)).collect();
            let mut node = json!({ "name": s.names[p], "translation": t.as_vec3().to_array(), "rotation": r.as_quat().to_array() });
            if !children.is_empty() {
                node["children"] = json!(children);
            }
            node
        })
        .collect();
    let roots: Vec<usize> = (0..n).filter(|&p| s.parents[p].is_none()).collect();
    let doc = json!({
        "asset": { "version": "2.0", "generator": "bevy_mocap_seg" },
        "scene": 0,
        "scenes": [{ "nodes": roots }],
        "nodes": nodes,
        "skins": [{ "joints": (0..n).collect::<Vec<_>>() }],
        "animations": [{ "name": name, "samplers": samplers, "channels": channels }],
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
