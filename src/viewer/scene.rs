//! The 3-D scene: camera with orbit controls, light, ground grid, and a solid avatar for
//! skeletons (a sphere per joint, a rod per bone) in the current segment's colour.

use crate::plugin::{CurrentSegment, SkeletonJoints};
use bevy::core_pipeline::tonemapping::Tonemapping;
use bevy::input::mouse::{AccumulatedMouseMotion, AccumulatedMouseScroll};
use bevy::prelude::*;
use bevy::render::{ExtractSchedule, MainWorld, RenderApp, render_resource::PipelineCache};
use bevy_egui::input::EguiWantsInput;

/// Whether the renderer has compiled every pipeline it was asked for: until then a frame may
/// be drawn without the avatar (or black), so screenshots wait for it. Bevy compiles pipelines
/// in the background, and a busy machine's software renderer takes many frames to do so.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq)]
pub struct PipelinesReady(pub bool);

/// Keeps [`PipelinesReady`] up to date from the render world's pipeline cache.
pub fn track_pipelines(app: &mut App) {
    app.init_resource::<PipelinesReady>();
    if let Some(render) = app.get_sub_app_mut(RenderApp) {
        render.add_systems(ExtractSchedule, copy_pipelines_ready);
    }
}

fn copy_pipelines_ready(mut main: ResMut<MainWorld>, cache: Res<PipelineCache>) {
    if let Some(mut ready) = main.get_resource_mut::<PipelinesReady>() {
        let now = PipelinesReady(cache.waiting_pipelines().next().is_none());
        if *ready != now {
            *ready = now;
        }
    }
}

/// Orbit camera state: looks at `target` from `distance` at `yaw` / `pitch` (radians).
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct OrbitCamera {
    /// Point looked at.
    pub target: Vec3,
    /// Distance from the target.
    pub distance: f32,
    /// Rotation about the vertical axis.
    pub yaw: f32,
    /// Elevation.
    pub pitch: f32,
}

impl Default for OrbitCamera {
    fn default() -> Self {
        OrbitCamera { target: Vec3::new(0.0, 0.9, 0.0), distance: 4.2, yaw: 0.5, pitch: 0.22 }
    }
}

impl OrbitCamera {
    /// The camera transform for this orbit.
    pub fn transform(&self) -> Transform {
        let dir = Vec3::new(self.yaw.sin() * self.pitch.cos(), self.pitch.sin(), self.yaw.cos() * self.pitch.cos());
        Transform::from_translation(self.target + dir * self.distance).looking_at(self.target, Vec3::Y)
    }
}

/// Spawns the camera, the light and the ground.
pub fn setup_scene(mut commands: Commands) {
    let orbit = OrbitCamera::default();
    commands.spawn((
        Camera3d::default(),
        // the avatar's colours must reach the screen unchanged: they are the segment colours
        Tonemapping::None,
        orbit.transform(),
        orbit,
    ));
    commands.spawn((
        DirectionalLight { illuminance: 9000.0, shadow_maps_enabled: true, ..default() },
        Transform::from_xyz(3.0, 6.0, 4.0).looking_at(Vec3::ZERO, Vec3::Y),
    ));
    commands.insert_resource(GlobalAmbientLight { brightness: 400.0, ..default() });
    commands.insert_resource(ClearColor(Color::srgb(0.12, 0.13, 0.15)));
}

/// Mouse drag orbits, the wheel zooms, `R` resets; ignored while the pointer is over the UI.
pub fn orbit_controls(
    mut cams: Query<(&mut OrbitCamera, &mut Transform)>,
    buttons: Res<ButtonInput<MouseButton>>,
    keys: Res<ButtonInput<KeyCode>>,
    motion: Res<AccumulatedMouseMotion>,
    scroll: Res<AccumulatedMouseScroll>,
    egui: Option<Res<EguiWantsInput>>,
) {
    let ui_has_pointer = egui.as_ref().is_some_and(|e| e.is_pointer_over_area() || e.is_using_pointer());
    let ui_has_keys = egui.as_ref().is_some_and(|e| e.wants_keyboard_input());
    for (mut orbit, mut transform) in &mut cams {
        if !ui_has_keys && keys.just_pressed(KeyCode::KeyR) {
            *orbit = OrbitCamera::default();
        }
        if !ui_has_pointer {
            if buttons.pressed(MouseButton::Left) || buttons.pressed(MouseButton::Right) {
                orbit.yaw -= motion.delta.x * 0.006;
                orbit.pitch = (orbit.pitch + motion.delta.y * 0.006).clamp(-0.2, 1.45);
            }
            if scroll.delta.y != 0.0 {
                orbit.distance = (orbit.distance * (1.0 - 0.1 * scroll.delta.y.clamp(-5.0, 5.0))).clamp(0.5, 60.0);
            }
        }
        // always: the target follows the avatar
        *transform = orbit.transform();
    }
}

/// Draws the ground grid (1 m cells).
pub fn draw_ground(mut gizmos: Gizmos) {
    gizmos.grid(
        Isometry3d::from_rotation(Quat::from_rotation_x(std::f32::consts::FRAC_PI_2)),
        UVec2::splat(16),
        Vec2::splat(0.5),
        Color::srgba(0.55, 0.58, 0.62, 0.45),
    );
}

/// Gives a skeleton a solid body: a sphere per joint, a rod per bone.
#[derive(Component, Clone, Copy, Debug, Default)]
pub struct SolidSkeleton {
    /// Joint sphere radius in metres (world space).
    pub radius: f32,
}

/// The spawned body parts of a [`SolidSkeleton`], and their shared material.
#[derive(Component, Clone, Debug)]
pub struct SolidParts {
    joints: Vec<Entity>,
    bones: Vec<(Entity, usize, usize)>,
    pub(super) material: Handle<StandardMaterial>,
}

impl SolidParts {
    /// Every body part entity (they are not children of the avatar, so despawn them with it).
    pub fn entities(&self) -> impl Iterator<Item = Entity> + '_ {
        self.joints.iter().copied().chain(self.bones.iter().map(|b| b.0))
    }
}

/// Spawns the body parts of new solid skeletons.
pub fn spawn_solid_parts(
    mut commands: Commands,
    q: Query<(Entity, &SolidSkeleton, &SkeletonJoints, Option<&CurrentSegment>), Without<SolidParts>>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
) {
    for (e, solid, sk, current) in &q {
        // unlit: every pixel of the body is exactly the segment colour
        let material = materials.add(StandardMaterial {
            base_color: current.copied().unwrap_or_default().color(),
            unlit: true,
            ..default()
        });
        let sphere = meshes.add(Sphere::new(1.0).mesh().ico(2).unwrap_or_else(|_| Sphere::new(1.0).mesh().uv(12, 8)));
        let rod = meshes.add(Cylinder::new(1.0, 1.0));
        let joints = sk
            .joints
            .iter()
            .map(|_| {
                commands
                    .spawn((
                        Mesh3d(sphere.clone()),
                        MeshMaterial3d(material.clone()),
                        Transform::from_scale(Vec3::splat(solid.radius)),
                    ))
                    .id()
            })
            .collect();
        let bones = sk
            .parents
            .iter()
            .enumerate()
            .filter_map(|(k, p)| p.map(|p| (k, p)))
            .map(|(k, p)| {
                (
                    commands.spawn((Mesh3d(rod.clone()), MeshMaterial3d(material.clone()), Transform::default())).id(),
                    k,
                    p,
                )
            })
            .collect();
        commands.entity(e).insert(SolidParts { joints, bones, material });
    }
}

/// Moves the body parts onto the joints and colours them.
pub fn update_solid_parts(
    q: Query<(&SolidSkeleton, &SkeletonJoints, &SolidParts, Ref<CurrentSegment>)>,
    globals: Query<&GlobalTransform>,
    mut transforms: Query<&mut Transform>,
    mut materials: ResMut<Assets<StandardMaterial>>,
) {
    for (solid, sk, parts, current) in &q {
        if current.is_changed()
            && let Some(mut m) = materials.get_mut(&parts.material)
        {
            m.base_color = current.color();
        }
        let pos: Vec<Option<Vec3>> = sk.joints.iter().map(|&j| globals.get(j).ok().map(|g| g.translation())).collect();
        for (k, &part) in parts.joints.iter().enumerate() {
            if let (Some(p), Ok(mut t)) = (pos[k], transforms.get_mut(part)) {
                *t = Transform::from_translation(p).with_scale(Vec3::splat(solid.radius));
            }
        }
        for &(part, a, b) in &parts.bones {
            let (Some(pa), Some(pb)) = (pos[a], pos[b]) else { continue };
            let Ok(mut t) = transforms.get_mut(part) else { continue };
            let d = pa - pb;
            let len = d.length();
            let rotation = if len > 1e-6 { Quat::from_rotation_arc(Vec3::Y, d / len) } else { Quat::IDENTITY };
            *t = Transform {
                translation: (pa + pb) / 2.0,
                rotation,
                scale: Vec3::new(solid.radius * 0.6, len.max(1e-6), solid.radius * 0.6),
            };
        }
    }
}
