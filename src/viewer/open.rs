//! Opening a file in the viewer: loading and segmenting it, framing the avatar, spawning it
//! (a skeleton of our own, or a glTF scene whose animation starts once its player exists).

use super::scene::{SolidParts, SolidSkeleton};
use super::{Loaded, Viewer};
use crate::analysis;
use crate::motion::{Clip, Motion};
use crate::plugin::asset::build_clip;
use crate::plugin::{ClipClock, CurrentSegment, MotionAsset, MotionClipRoot, Segments};
use bevy::gltf::{Gltf, GltfAssetLabel};
use bevy::prelude::*;
use bevy::window::FileDragAndDrop;
use bevy::world_serialization::WorldAssetRoot;
use std::path::Path;

/// Where to put an avatar: scaled so its largest extent is 1.7 m, standing on the ground,
/// starting at the origin. BVH, AMC and glTF are Y-up by convention; for marker tables
/// (Qualisys exports are Z-up) the axis along which the body is tallest becomes up.
fn framing(clip: &Clip) -> Transform {
    let n = clip.points();
    let step = (clip.frames / 50).max(1);
    let mut spread = [0.0f64; 3];
    let mut samples = 0.0f64;
    for f in (0..clip.frames).step_by(step) {
        for (axis, s) in spread.iter_mut().enumerate() {
            let vals = (0..n).map(|p| clip.point(f, p)[axis]).filter(|v| v.is_finite() && *v != 0.0);
            let (lo, hi) = vals.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
            if hi > lo {
                *s += hi - lo;
            }
        }
        samples += 1.0;
    }
    let largest = (0..3).max_by(|&a, &b| spread[a].total_cmp(&spread[b])).unwrap_or(1);
    let up = if clip.format.is_markers() { largest } else { 1 };
    let height = (spread[largest] / samples.max(1.0)).max(1e-9);
    let rotation = match up {
        0 => Quat::from_rotation_z(std::f32::consts::FRAC_PI_2),
        2 => Quat::from_rotation_x(-std::f32::consts::FRAC_PI_2),
        _ => Quat::IDENTITY,
    };
    let scale = (1.7 / height) as f32;
    // ground: lowest point over the clip; start: first frame's centre
    let mut lowest = f32::INFINITY;
    let mut centre = Vec3::ZERO;
    let mut count = 0.0;
    for f in (0..clip.frames).step_by(step) {
        for p in 0..n {
            let v = clip.point(f, p);
            if v.iter().all(|x| x.is_finite()) && v.iter().any(|x| *x != 0.0) {
                let w = rotation * Vec3::new(v[0] as f32, v[1] as f32, v[2] as f32) * scale;
                lowest = lowest.min(w.y);
                if f == 0 {
                    centre += w;
                    count += 1.0;
                }
            }
        }
    }
    let centre = if count > 0.0 { centre / count } else { Vec3::ZERO };
    let lowest = if lowest.is_finite() { lowest } else { 0.0 };
    Transform { translation: Vec3::new(-centre.x, -lowest, -centre.z), rotation, scale: Vec3::splat(scale) }
}

/// A glTF avatar waiting for its scene: the animation to play once its player exists.
#[derive(Component, Clone, Debug)]
pub(super) struct PendingGltf {
    gltf: Handle<Gltf>,
    animation: usize,
}

pub(super) fn file_drops(mut drops: MessageReader<FileDragAndDrop>, mut viewer: ResMut<Viewer>) {
    for d in drops.read() {
        if let FileDragAndDrop::DroppedFile { path_buf, .. } = d {
            viewer.pending_open = Some(path_buf.clone());
        }
    }
}

pub(super) fn open_pending(
    mut commands: Commands,
    mut viewer: ResMut<Viewer>,
    assets: Res<AssetServer>,
    mut motions: ResMut<Assets<MotionAsset>>,
    mut clips: ResMut<Assets<AnimationClip>>,
    parts: Query<&SolidParts>,
) {
    let Some(path) = viewer.pending_open.take() else { return };
    match open(&path, &mut viewer, &mut commands, &assets, &mut motions, &mut clips) {
        Ok(loaded) => {
            if let Some(old) = viewer.loaded.take() {
                if let Ok(p) = parts.get(old.avatar) {
                    p.entities().for_each(|e| commands.entity(e).despawn());
                }
                commands.entity(old.avatar).despawn();
            }
            viewer.error = None;
            viewer.message = Some(format!("opened {}", path.display()));
            viewer.time = 0.0;
            viewer.loaded = Some(loaded);
            viewer.show_params();
        }
        // the viewer keeps running with what it had
        Err(e) => viewer.error = Some(e),
    }
}

fn open(
    path: &Path,
    viewer: &mut Viewer,
    commands: &mut Commands,
    assets: &AssetServer,
    motions: &mut Assets<MotionAsset>,
    clips: &mut Assets<AnimationClip>,
) -> Result<Loaded, String> {
    // one read of the file gives both the points to segment and the skeleton to play
    let motion = Motion::read(path, &viewer.load).map_err(|e| e.to_string())?;
    let clip = motion.clip();
    let analysis = analysis::analyze(&clip, &viewer.opts).map_err(|e| format!("{}: {e}", path.display()))?;
    let frame = framing(&clip);
    let segments = Segments::from_analysis(&analysis);
    let duration = clip.duration();
    let abs = path.canonicalize().map_err(|e| format!("{}: {e}", path.display()))?;
    let avatar = if let Some(animation) = motion.gltf_animation() {
        let asset_path = abs.to_string_lossy().to_string();
        let scene = assets.load(GltfAssetLabel::Scene(0).from_asset(asset_path.clone()));
        commands
            .spawn((
                WorldAssetRoot(scene),
                frame,
                PendingGltf { gltf: assets.load(asset_path), animation },
                segments,
                CurrentSegment::default(),
            ))
            .id()
    } else {
        let posed = motion.posed();
        let (anim, targets, dur) = build_clip(&posed);
        let motion = MotionAsset { skeleton: posed, clip: clips.add(anim), targets, duration: dur };
        commands
            .spawn((
                MotionClipRoot(motions.add(motion)),
                frame,
                segments,
                CurrentSegment::default(),
                // body parts live in world space, where the avatar is 1.7 m tall
                SolidSkeleton { radius: 0.03 },
            ))
            .id()
    };
    Ok(Loaded { path: path.to_path_buf(), clip, analysis, avatar, duration, gltf_animation: motion.gltf_animation() })
}

/// Plays the chosen animation of a glTF avatar once its scene is in, and follows its clock.
pub(super) fn finish_gltf_avatar(
    mut commands: Commands,
    mut viewer: ResMut<Viewer>,
    pending: Query<(Entity, &PendingGltf)>,
    clocks: Query<(Entity, &ClipClock), With<WorldAssetRoot>>,
    children: Query<&Children>,
    mut players: Query<&mut AnimationPlayer>,
    gltfs: Res<Assets<Gltf>>,
    mut graphs: ResMut<Assets<AnimationGraph>>,
    assets: Res<AssetServer>,
) {
    // a scene respawns its instance while its file finishes loading: follow the new player
    for (e, clock) in &clocks {
        if players.get(clock.player).is_err()
            && let Some(l) = viewer.loaded.as_ref().filter(|l| l.avatar == e)
        {
            let animation = l.gltf_animation.unwrap_or(0);
            let gltf =
                assets.load(l.path.canonicalize().unwrap_or_else(|_| l.path.clone()).to_string_lossy().to_string());
            commands.entity(e).remove::<ClipClock>().insert(PendingGltf { gltf, animation });
        }
    }
    for (e, p) in &pending {
        if let Some(bevy::asset::LoadState::Failed(err)) = assets.get_load_state(&p.gltf) {
            viewer.error = Some(format!("{err}"));
            commands.entity(e).remove::<PendingGltf>();
            continue;
        }
        let Some(gltf) = gltfs.get(&p.gltf) else { continue };
        let Some(player) = children.iter_descendants(e).find(|c| players.get(*c).is_ok()) else { continue };
        let Some(clip) = gltf.animations.get(p.animation).cloned() else { continue };
        let (graph, node) = AnimationGraph::from_clip(clip);
        let Ok(mut pl) = players.get_mut(player) else { continue };
        pl.play(node).repeat();
        let duration = viewer.loaded.as_ref().map_or(0.0, |l| l.duration) as f32;
        commands.entity(player).insert(AnimationGraphHandle(graphs.add(graph)));
        commands.entity(e).remove::<PendingGltf>().insert(ClipClock { player, node, duration, offset: 0.0 });
    }
}
