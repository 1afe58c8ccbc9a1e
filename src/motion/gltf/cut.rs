//! Cutting a glTF animation into pieces: one GLB of the source's scene with one animation
//! per piece.

use super::{Property, guarded, parse, rig_from, sample};
use crate::motion::ParseError;
use std::path::Path;

/// One animation to cut out of a source animation: frames `start..end` at the sampling
/// rate, named `name`.
#[derive(Clone, Debug, PartialEq)]
pub struct CutAnimation {
    /// First frame.
    pub start: usize,
    /// One past the last frame.
    pub end: usize,
    /// Name of the new animation.
    pub name: String,
}

/// A GLB holding the source file's scene, skins, meshes and materials, and, instead of its
/// animations, one LINEAR animation per piece of `animation`: every channel sampled at the
/// piece's frames at `fps`, key times starting at 0. Sampling a piece at its keys gives the
/// source's pose at the same frames (to `f32` precision).
pub fn cut_glb(
    bytes: &[u8],
    base: Option<&Path>,
    animation: usize,
    fps: f64,
    pieces: &[CutAnimation],
) -> Result<Vec<u8>, ParseError> {
    guarded(|| cut_glb_unguarded(bytes, base, animation, fps, pieces))
}

fn cut_glb_unguarded(
    bytes: &[u8],
    base: Option<&Path>,
    animation: usize,
    fps: f64,
    pieces: &[CutAnimation],
) -> Result<Vec<u8>, ParseError> {
    use gltf::json::{self, Index, validation::Checked::Valid, validation::USize64};
    let (g, buffers) = parse(bytes, base)?;
    let rig = rig_from(&g.document, &buffers)?;
    let anim = rig.animations.get(animation).ok_or_else(|| ParseError::whole(format!("no animation {animation}")))?;
    let mut root = g.document.into_json();
    let pad = |v: &mut Vec<u8>| v.resize(v.len().div_ceil(4) * 4, 0);
    // every buffer goes into the one binary chunk of the GLB
    let mut bin: Vec<u8> = Vec::new();
    let mut offsets = Vec::with_capacity(buffers.len());
    for b in &buffers {
        pad(&mut bin);
        offsets.push(bin.len() as u64);
        bin.extend_from_slice(&b.0);
    }
    for view in root.buffer_views.iter_mut() {
        let off = offsets.get(view.buffer.value()).copied().unwrap_or(0);
        view.byte_offset = Some(USize64(view.byte_offset.map_or(0, |o| o.0) + off));
        view.buffer = Index::new(0);
    }
    let mut push_floats =
        |root: &mut json::Root, data: &[f32], ty: json::accessor::Type, minmax: Option<(f32, f32)>| {
            pad(&mut bin);
            let offset = bin.len() as u64;
            for v in data {
                bin.extend_from_slice(&v.to_le_bytes());
            }
            let per = match ty {
                json::accessor::Type::Vec3 => 3,
                json::accessor::Type::Vec4 => 4,
                _ => 1,
            };
            let view = root.push(json::buffer::View {
                buffer: Index::new(0),
                byte_length: USize64((data.len() * 4) as u64),
                byte_offset: Some(USize64(offset)),
                byte_stride: None,
                name: None,
                target: None,
                extensions: None,
                extras: Default::default(),
            });
            root.push(json::Accessor {
                buffer_view: Some(view),
                byte_offset: None,
                count: USize64((data.len() / per) as u64),
                component_type: Valid(json::accessor::GenericComponentType(json::accessor::ComponentType::F32)),
                extensions: None,
                extras: Default::default(),
                type_: Valid(ty),
                min: minmax.map(|m| serde_json::json!([m.0])),
                max: minmax.map(|m| serde_json::json!([m.1])),
                name: None,
                normalized: false,
                sparse: None,
            })
        };
    let mut animations = Vec::with_capacity(pieces.len());
    for piece in pieces {
        let n = piece.end.saturating_sub(piece.start).max(1);
        let times: Vec<f32> = (0..n).map(|k| (k as f64 / fps) as f32).collect();
        let last = *times.last().unwrap_or(&0.0);
        let input = push_floats(&mut root, &times, json::accessor::Type::Scalar, Some((0.0, last)));
        let mut samplers = Vec::new();
        let mut channels = Vec::new();
        for track in &anim.tracks {
            let (ty, width, path) = match track.property {
                Property::Translation => (json::accessor::Type::Vec3, 3, json::animation::Property::Translation),
                Property::Rotation => (json::accessor::Type::Vec4, 4, json::animation::Property::Rotation),
                Property::Scale => (json::accessor::Type::Vec3, 3, json::animation::Property::Scale),
            };
            let values: Vec<f32> = (piece.start..piece.start + n)
                .flat_map(|k| sample(track, k as f64 / fps)[..width].iter().map(|v| *v as f32).collect::<Vec<_>>())
                .collect();
            let output = push_floats(&mut root, &values, ty, None);
            samplers.push(json::animation::Sampler {
                input,
                interpolation: Valid(json::animation::Interpolation::Linear),
                output,
                extensions: None,
                extras: Default::default(),
            });
            channels.push(json::animation::Channel {
                sampler: Index::new((samplers.len() - 1) as u32),
                target: json::animation::Target {
                    node: Index::new(track.node as u32),
                    path: Valid(path),
                    extensions: None,
                    extras: Default::default(),
                },
                extensions: None,
                extras: Default::default(),
            });
        }
        animations.push(json::Animation {
            channels,
            samplers,
            name: Some(piece.name.clone()),
            extensions: None,
            extras: Default::default(),
        });
    }
    root.animations = animations;
    pad(&mut bin);
    root.buffers = vec![json::Buffer {
        byte_length: USize64(bin.len() as u64),
        name: None,
        uri: None,
        extensions: None,
        extras: Default::default(),
    }];
    let mut text =
        json::serialize::to_vec(&root).map_err(|e| ParseError::whole(format!("cannot write glTF JSON: {e}")))?;
    text.resize(text.len().div_ceil(4) * 4, b' ');
    let total = 12 + 8 + text.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(text.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&text);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    Ok(out)
}
