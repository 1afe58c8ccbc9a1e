//! A character plays loops from a motion library and switches kind on a key: the bundled take
//! is exported as `mocap-seg batch` + `mocap-seg library export` would (into the target
//! folder), loaded as a [`MotionLibrary`], the GLB's scene spawned, and [`PlayLibraryClip`]
//! plays the loop of one kind after another (Space: the next kind).
//!
//! ```text
//! cargo run --release --example library
//! ```

#[path = "shared/screenshot.rs"]
mod screenshot;

use bevy::animation::AnimationTargetId;
use bevy::asset::UnapprovedPathMode;
use bevy::gltf::GltfAssetLabel;
use bevy::prelude::*;
use bevy::world_serialization::WorldAssetRoot;
use bevy_egui::{EguiContexts, EguiPlugin, EguiPrimaryContextPass, egui};
use bevy_mocap_seg::analysis::{AnalysisOptions, analyze};
use bevy_mocap_seg::library::export::{ExportOptions, export};
use bevy_mocap_seg::library::{Library, Take};
use bevy_mocap_seg::motion::{LoadOptions, load};
use bevy_mocap_seg::plugin::{MocapSegPlugin, MotionLibrary, PlayLibraryClip, PlayingLibraryClip};
use std::path::{Path, PathBuf};

/// The library, the character playing from it, and the kind it plays.
#[derive(Resource)]
struct Demo {
    library: Handle<MotionLibrary>,
    character: Entity,
    kind: Option<usize>,
}

/// The bundled take as an exported library in `out`.
fn export_bundled(out: &Path) -> Result<(), String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets");
    let opts = AnalysisOptions::default();
    let clip = load(&root.join("86_01.amc"), &LoadOptions::default()).map_err(|e| e.to_string())?;
    let a = analyze(&clip, &opts).map_err(|e| e.to_string())?;
    let mut lib = Library::new(root, format!("{opts:?}"));
    lib.takes.push(Take::from_analysis("86_01.amc".into(), &a).ok_or("the take has no descriptors")?);
    lib.group(opts.kinds.factor);
    export(&lib, out, &ExportOptions::default(), true).map_err(|e| e.to_string())?;
    Ok(())
}

fn main() -> AppExit {
    let target = std::env::var_os("CARGO_TARGET_DIR").map_or_else(|| PathBuf::from("target"), PathBuf::from);
    let out = std::path::absolute(target.join("example-library")).expect("a working directory");
    if let Err(e) = export_bundled(&out) {
        eprintln!("error: exporting the bundled take: {e}");
        return AppExit::from_code(2);
    }
    let mut app = App::new();
    app.add_plugins((
        DefaultPlugins.set(AssetPlugin { unapproved_path_mode: UnapprovedPathMode::Allow, ..default() }),
        EguiPlugin::default(),
        MocapSegPlugin,
        screenshot::ScreenshotPlugin,
    ));
    let assets = app.world().resource::<AssetServer>().clone();
    let library = assets.load::<MotionLibrary>(out.join("database.json"));
    let scene = assets.load(GltfAssetLabel::Scene(0).from_asset(out.join("motions.glb")));
    let character = app.world_mut().spawn(WorldAssetRoot(scene)).id();
    app.insert_resource(Demo { library, character, kind: None })
        .add_systems(Startup, setup)
        .add_systems(Update, (switch_kind, draw_bones, follow))
        .add_systems(EguiPrimaryContextPass, caption)
        .run()
}

fn setup(mut commands: Commands) {
    commands
        .spawn((Camera3d::default(), Transform::from_xyz(0.0, 1.6, 4.5).looking_at(Vec3::new(0.0, 0.9, 0.0), Vec3::Y)));
    commands.spawn((
        Text::new("loading the library"),
        Node { position_type: PositionType::Absolute, top: px(12), left: px(12), ..default() },
    ));
}

/// Space (or the start): the loop of the next kind that has one.
fn switch_kind(
    keys: Res<ButtonInput<KeyCode>>,
    mut demo: ResMut<Demo>,
    libraries: Res<Assets<MotionLibrary>>,
    mut commands: Commands,
) {
    let Some(lib) = libraries.get(&demo.library) else { return };
    if demo.kind.is_some() && !keys.just_pressed(KeyCode::Space) {
        return;
    }
    let looping: Vec<usize> =
        lib.kinds().into_iter().filter(|&k| lib.clips_of_kind(k).any(|(_, c)| c.looping)).collect();
    let Some(&next) = looping.iter().find(|&&k| demo.kind.is_none_or(|d| k > d)).or(looping.first()) else { return };
    let Some((clip, c)) = lib.clips_of_kind(next).find(|(_, c)| c.looping) else { return };
    println!("playing {} (kind {})", c.name, next + 1);
    demo.kind = Some(next);
    commands.entity(demo.character).insert(PlayLibraryClip { library: demo.library.clone(), clip });
}

/// Each animated joint is drawn as a line from its parent.
fn draw_bones(
    mut gizmos: Gizmos,
    joints: Query<(&GlobalTransform, &ChildOf), With<AnimationTargetId>>,
    // (the take's node, which carries the player, is no joint)
    globals: Query<&GlobalTransform, (With<AnimationTargetId>, Without<AnimationPlayer>)>,
) {
    for (g, parent) in &joints {
        if let Ok(p) = globals.get(parent.parent()) {
            gizmos.line(p.translation(), g.translation(), Color::srgb(0.95, 0.55, 0.2));
        }
    }
    gizmos.grid(
        Isometry3d::from_rotation(Quat::from_rotation_x(std::f32::consts::FRAC_PI_2)),
        UVec2::splat(20),
        Vec2::splat(0.5),
        Color::srgb(0.3, 0.3, 0.3),
    );
}

/// The camera keeps looking at the character.
fn follow(
    joints: Query<&GlobalTransform, (With<AnimationTargetId>, Without<AnimationPlayer>)>,
    mut cams: Query<&mut Transform, With<Camera3d>>,
) {
    let points: Vec<Vec3> = joints.iter().map(|g| g.translation()).collect();
    if points.is_empty() {
        return;
    }
    let c = points.iter().sum::<Vec3>() / points.len() as f32;
    for mut t in &mut cams {
        *t = Transform::from_translation(Vec3::new(c.x, 1.6, c.z + 4.5)).looking_at(Vec3::new(c.x, 0.9, c.z), Vec3::Y);
    }
}

/// What plays.
fn caption(
    mut contexts: EguiContexts,
    demo: Res<Demo>,
    libraries: Res<Assets<MotionLibrary>>,
    playing: Query<&PlayingLibraryClip>,
) -> Result {
    let ctx = contexts.ctx_mut()?;
    let text = match (libraries.get(&demo.library), playing.get(demo.character)) {
        (Some(lib), Ok(p)) => {
            let c = &lib.clips[p.clip];
            let kinds = lib.kinds().len();
            format!(
                "{} clips in {kinds} kinds; playing {} ({:.2} s loop)\nSpace: the next kind",
                lib.clips.len(),
                c.name,
                c.duration
            )
        }
        _ => "loading the library".into(),
    };
    egui::Window::new("motion library").default_pos([12.0, 12.0]).resizable(false).show(ctx, |ui| ui.label(text));
    Ok(())
}
