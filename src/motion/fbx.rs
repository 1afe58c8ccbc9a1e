//! FBX takes (Vicon Shogun, Rokoko, Xsens, Mixamo, MotionBuilder exports) through `ufbx`,
//! the maintained loader behind Blender's and Godot's new FBX importers. Binary and ASCII.
//!
//! - The skeleton is every node with a bone attribute (FBX `LimbNode`), depth first (parents
//!   first, limb by limb), names kept whole (`mixamorig:Hips`).
//! - A take is an animation stack, chosen like glTF animations (`--animation NAME|INDEX`);
//!   by default the first stack that animates anything (Mixamo files start with a still
//!   "Take 001").
//! - Sampled at the file's frame rate (or `--source-fps`) from the stack's start to its end,
//!   in metres, Y-up and right-handed: `ufbx` converts the file's units and axes.
//! - Root motion is the root bone's own (Hips, when the rig has no separate root).

use super::skeleton::PosedSkeleton;
use super::text::read_bytes;
use super::{AnimationChoice, Format, LoadError, ParseError, check_size, snap_fps};
use glam::{DMat4, DQuat, DVec3, DVec4};
use std::path::Path;

/// Most memory `ufbx` may use for one file (it also bounds what a file can make it allocate).
const MEMORY_LIMIT: usize = 2 << 30;

/// A parsed FBX scene with its skeleton found.
pub struct FbxScene {
    scene: ufbx::SceneRoot,
    /// Node index (`typed_id`) of each joint.
    joints: Vec<usize>,
    /// Joint names.
    pub names: Vec<String>,
    /// Parent joint of each joint.
    pub parents: Vec<Option<usize>>,
    /// The file's frame rate (0 when it gives none).
    pub fps: f64,
}

/// One animation stack: name, start and end in seconds, and whether anything moves in it.
#[derive(Clone, Debug, PartialEq)]
pub struct Stack {
    /// Its name.
    pub name: String,
    /// Start, seconds.
    pub begin: f64,
    /// End, seconds.
    pub end: f64,
    /// Number of animated values (0: a still pose).
    pub curves: usize,
}

impl FbxScene {
    /// Parses an FBX file's bytes (binary or ASCII).
    pub fn parse(bytes: &[u8]) -> Result<FbxScene, ParseError> {
        let opts = ufbx::LoadOpts {
            target_axes: ufbx::CoordinateAxes::right_handed_y_up(),
            target_unit_meters: 1.0,
            space_conversion: ufbx::SpaceConversion::TransformRoot,
            ignore_geometry: true,
            ignore_embedded: true,
            temp_allocator: ufbx::AllocatorOpts { memory_limit: MEMORY_LIMIT, ..Default::default() },
            result_allocator: ufbx::AllocatorOpts { memory_limit: MEMORY_LIMIT, ..Default::default() },
            ..Default::default()
        };
        let scene =
            ufbx::load_memory(bytes, opts).map_err(|e| format!("not a readable FBX file: {}", e.description))?;
        let bones: Vec<usize> =
            scene.nodes.iter().filter(|n| n.bone.is_some()).map(|n| n.element.typed_id as usize).collect();
        if bones.is_empty() {
            return Err("the FBX file has no skeleton (no bone nodes)".into());
        }
        // depth first, limb by limb, as BVH and the DCC tools list a hierarchy (ufbx lists
        // nodes breadth first)
        let parent_bone = |i: usize| {
            let p = scene.nodes[i].parent.as_ref()?.element.typed_id as usize;
            bones.contains(&p).then_some(p)
        };
        let mut joints = Vec::with_capacity(bones.len());
        let mut stack: Vec<usize> = bones.iter().rev().copied().filter(|&b| parent_bone(b).is_none()).collect();
        while let Some(b) = stack.pop() {
            joints.push(b);
            stack.extend(bones.iter().rev().copied().filter(|&c| parent_bone(c) == Some(b)));
        }
        let names = super::unique_names(joints.iter().map(|&i| scene.nodes[i].element.name.to_string()));
        let parents = joints
            .iter()
            .map(|&i| {
                let p = scene.nodes[i].parent.as_ref()?;
                joints.iter().position(|&j| j == p.element.typed_id as usize)
            })
            .collect();
        let fps = scene.settings.frames_per_second;
        Ok(FbxScene { joints, names, parents, fps: if fps.is_finite() && fps > 0.0 { fps } else { 0.0 }, scene })
    }

    /// The animation stacks.
    pub fn stacks(&self) -> Vec<Stack> {
        self.scene
            .anim_stacks
            .iter()
            .map(|s| Stack {
                name: s.element.name.to_string(),
                begin: s.time_begin,
                end: s.time_end,
                curves: s.layers.iter().map(|l| l.anim_values.len()).sum(),
            })
            .collect()
    }

    /// The stack `choice` names (by default the first that animates anything, else the first).
    pub fn stack_index(&self, choice: Option<&AnimationChoice>) -> Result<usize, ParseError> {
        let stacks = self.stacks();
        let names = || stacks.iter().map(|s| format!("'{}'", s.name)).collect::<Vec<_>>().join(", ");
        if stacks.is_empty() {
            return Err("the FBX file has no animation (no animation stack)".into());
        }
        match choice {
            None => Ok(stacks.iter().position(|s| s.curves > 0).unwrap_or(0)),
            Some(AnimationChoice::Index(i)) if *i < stacks.len() => Ok(*i),
            Some(AnimationChoice::Index(i)) => {
                Err(ParseError::whole(format!("no animation {i}: the file has {} ({})", stacks.len(), names())))
            }
            Some(AnimationChoice::Name(n)) => stacks
                .iter()
                .position(|s| s.name == *n)
                .ok_or_else(|| ParseError::whole(format!("no animation named '{n}' (the file has {})", names()))),
        }
    }

    /// The skeleton posed at every frame of a stack, sampled at `fps` (default: the file's).
    pub fn posed(&self, choice: Option<&AnimationChoice>, fps: Option<f64>) -> Result<PosedSkeleton, ParseError> {
        let k = self.stack_index(choice)?;
        let stack = &self.scene.anim_stacks[k];
        let fps = match fps.or(Some(self.fps).filter(|f| *f > 0.0)) {
            Some(f) => snap_fps(f),
            None => return Err("the FBX file gives no frame rate (use --source-fps)".into()),
        };
        let span = stack.time_end - stack.time_begin;
        if !(span.is_finite() && span >= 0.0) {
            return Err(ParseError::whole(format!(
                "animation '{}' runs from {} to {} s",
                stack.element.name, stack.time_begin, stack.time_end
            )));
        }
        let frames = (span * fps).round() + 1.0;
        check_size(frames, 3 * self.joints.len(), "the animation").map_err(|e| e.to_string())?;
        let frames = frames as usize;
        // grown as frames are evaluated, not sized by the span the file declares
        let (mut rotations, mut positions) = (Vec::new(), Vec::new());
        for f in 0..frames {
            let t = stack.time_begin + f as f64 / fps;
            let ev = ufbx::evaluate_scene(&self.scene, &stack.anim, t, ufbx::EvaluateOpts::default()).map_err(|e| {
                format!("cannot evaluate animation '{}' at {t:.3} s: {}", stack.element.name, e.description)
            })?;
            for &i in &self.joints {
                let m = &ev.nodes[i].node_to_world;
                let world = DMat4::from_cols(
                    DVec4::new(m.m00, m.m10, m.m20, 0.0),
                    DVec4::new(m.m01, m.m11, m.m21, 0.0),
                    DVec4::new(m.m02, m.m12, m.m22, 0.0),
                    DVec4::new(m.m03, m.m13, m.m23, 1.0),
                );
                // the unit conversion scales the root: rotations are taken without scale
                let (_, r, p) = world.to_scale_rotation_translation();
                rotations.push(if r.is_finite() { r.normalize() } else { DQuat::IDENTITY });
                positions.push(if p.is_finite() { p } else { DVec3::ZERO });
            }
        }
        Ok(PosedSkeleton {
            names: self.names.clone(),
            parents: self.parents.clone(),
            fps,
            frames,
            rotations,
            positions,
            format: Format::Fbx,
        })
    }
}

/// Reads and parses an FBX file.
pub fn read(path: &Path) -> Result<FbxScene, LoadError> {
    let bytes = read_bytes(path)?;
    FbxScene::parse(&bytes).map_err(|e| e.in_file(path))
}
