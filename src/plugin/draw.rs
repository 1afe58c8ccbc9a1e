//! Showing the current segment: the skeleton drawn with gizmos (bones as lines, joints as
//! spheres) and skinned avatars' materials tinted, both in the segment's colour.

use super::components::{CurrentSegment, MocapSegSettings, SkeletonJoints};
use bevy::prelude::*;

/// Gizmo group of the skeleton drawing, so apps can configure it (line width, depth bias).
#[derive(Default, Reflect, GizmoConfigGroup)]
pub struct SkeletonGizmos;

/// Draws every segmented skeleton in its current segment's colour.
pub fn draw_skeletons(
    settings: Res<MocapSegSettings>,
    mut gizmos: Gizmos<SkeletonGizmos>,
    q: Query<(&SkeletonJoints, &CurrentSegment)>,
    transforms: Query<&GlobalTransform>,
) {
    if !settings.draw_skeletons {
        return;
    }
    for (sk, current) in &q {
        let color = current.color();
        let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
        for &j in &sk.joints {
            if let Ok(g) = transforms.get(j) {
                lo = lo.min(g.translation().y);
                hi = hi.max(g.translation().y);
            }
        }
        let radius = ((hi - lo) * settings.joint_radius).max(1e-4);
        for (k, &j) in sk.joints.iter().enumerate() {
            let Ok(g) = transforms.get(j) else { continue };
            let p = g.translation();
            gizmos.sphere(Isometry3d::from_translation(p), radius, color).resolution(8);
            if let Some(parent) = sk.parents[k].and_then(|q| transforms.get(sk.joints[q]).ok()) {
                gizmos.line(parent.translation(), p, color);
            }
        }
    }
}

/// Marks a mesh whose material was cloned for its avatar, with the colour it had.
#[derive(Component, Reflect, Clone, Copy, Debug)]
#[reflect(Component, Debug)]
pub struct TintedMaterial {
    /// The material's own base colour before tinting.
    pub original: Color,
}

/// Tints the materials of every segmented avatar's meshes with its segment colour. glTF
/// materials are shared by every instance of a file, so each mesh gets its own copy first.
pub fn tint_avatars(
    mut commands: Commands,
    settings: Res<MocapSegSettings>,
    materials: Option<ResMut<Assets<StandardMaterial>>>,
    avatars: Query<(Entity, Ref<CurrentSegment>)>,
    children: Query<&Children>,
    mut meshes: Query<(&mut MeshMaterial3d<StandardMaterial>, Option<&TintedMaterial>)>,
) {
    let Some(mut materials) = materials else { return };
    for (avatar, current) in &avatars {
        if !current.is_changed() && !settings.is_changed() {
            continue;
        }
        for e in children.iter_descendants(avatar) {
            let Ok((mut handle, tinted)) = meshes.get_mut(e) else { continue };
            let original = match tinted {
                Some(t) => t.original,
                None => {
                    let Some(m) = materials.get(&handle.0).cloned() else { continue };
                    let original = m.base_color;
                    handle.0 = materials.add(m);
                    commands.entity(e).insert(TintedMaterial { original });
                    original
                }
            };
            if let Some(mut m) = materials.get_mut(&handle.0) {
                m.base_color = if settings.tint_avatars { current.color() } else { original };
            }
        }
    }
}
