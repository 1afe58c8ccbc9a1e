//! Loops played over and over: a known clip's ([`LoopSearch`], [`PlayLoop`]) and an exported
//! motion library's (`MotionLibrary`, `PlayLibraryClip`).

use super::*;

/// A loop of a known clip ([`LoopSearch`], [`PlayLoop`]) plays over and over: the pose
/// never jumps where the loop starts again (no step larger than the loop's own, where the
/// take's root would travel back a metre and more), the current segment stays the loop's,
/// its footsteps come once per cycle, and removing [`PlayLoop`] plays the whole take again.
#[test]
fn a_loop_plays_over_and_over_without_a_jump() {
    let mut app = headless_app();
    app.init_resource::<Steps>().add_observer(|f: On<Footstep>, mut steps: ResMut<Steps>| steps.0.push(*f.event()));
    let (e, _) = spawn_known(&mut app, "86_01.amc", Segmenter::default(), false);
    app.world_mut().entity_mut(e).insert((LoopSearch::default(), PlayLoop(1)));
    wait_spawned(&mut app, e);
    let loops = app.world().get::<SegmentLoops>(e).unwrap().0.clone();
    assert!(loops.len() >= 3, "{loops:?}");
    let l = &loops[1];
    let len = l.end_time - l.start_time;
    let joints = app.world().get::<SkeletonJoints>(e).unwrap().joints.clone();
    let pose = |app: &App| -> Vec<Vec3> {
        joints.iter().map(|&j| app.world().get::<GlobalTransform>(j).unwrap().translation()).collect()
    };
    app.update();
    let (mut poses, mut times) = (vec![pose(&app)], vec![]);
    for _ in 0..(2.5 * len as f64 * FPS) as usize {
        app.update();
        let clock = *app.world().get::<ClipClock>(e).unwrap();
        let player = app.world().get::<AnimationPlayer>(e).unwrap();
        let t = clock.clip_time(player).unwrap();
        assert_eq!(clock.offset, l.start_time);
        assert_eq!(app.world().get::<CurrentSegment>(e).unwrap().index, l.segment, "at loop time {t}");
        times.push(t);
        poses.push(pose(&app));
    }
    let wraps = assert_no_jump_where_it_wraps(&poses, &times);
    // the take's Foot Strikes inside the loop, once per cycle, at loop times
    let steps_seen = &app.world().resource::<Steps>().0;
    assert!(!steps_seen.is_empty() && steps_seen.iter().all(|s| (0.0..len).contains(&s.time)));
    let per_cycle: Vec<f32> = steps_seen.iter().map(|s| s.time).take_while(|&t| t >= 0.0).collect();
    let cycles = wraps.len();
    assert!(per_cycle.len() >= cycles, "{} footsteps in {cycles} cycles", per_cycle.len());
    // back to the whole take, where the loop was
    app.world_mut().entity_mut(e).remove::<PlayLoop>();
    app.update();
    let clock = *app.world().get::<ClipClock>(e).unwrap();
    assert_eq!(clock.offset, 0.0);
    let player = app.world().get::<AnimationPlayer>(e).unwrap();
    let t = clock.take_time(player).unwrap();
    assert!((l.start_time..l.end_time + 0.1).contains(&t), "the take goes on at {t}");
}

/// [`RootMotion`] puts a loop's travel back: the bundled walk's straightest loop played three
/// times over moves the skeleton three times the take's travel over that loop (its root from
/// frame `start` to frame `end` in the file, read by the loader) within 1 %, with no jump in any
/// joint's world position where it wraps.
#[test]
fn root_motion_walks_a_loop_on_as_the_take_did() {
    use bevy_mocap_seg::plugin::RootMotion;
    let mut app = headless_app();
    let (e, _) = spawn_known(&mut app, "86_01.amc", Segmenter::default(), false);
    app.world_mut().entity_mut(e).insert(LoopSearch::default());
    wait_spawned(&mut app, e);
    update_until(&mut app, |app| app.world().get::<SegmentLoops>(e).is_some());
    let loops = app.world().get::<SegmentLoops>(e).unwrap().0.clone();
    let (k, l) = loops
        .iter()
        .enumerate()
        .filter(|(_, l)| l.motion.shift.length() > 0.5)
        .min_by(|a, b| a.1.motion.turn.abs().total_cmp(&b.1.motion.turn.abs()))
        .expect("a loop that travels");
    let clip = load(&common::asset("86_01.amc"), &LoadOptions::default()).unwrap();
    let root = clip.names.iter().position(|n| n == "root").unwrap();
    let fps = clip.fps as f32;
    let (a, b) = ((l.start_time * fps).round() as usize, (l.end_time * fps).round() as usize);
    let (p, q) = (clip.point(a, root), clip.point(b, root));
    let travel = ((q[0] - p[0]).powi(2) + (q[2] - p[2]).powi(2)).sqrt() as f32;
    app.world_mut().entity_mut(e).insert((PlayLoop(k), RootMotion::default()));
    let joints = app.world().get::<SkeletonJoints>(e).unwrap().joints.clone();
    let pose = |app: &App| -> Vec<Vec3> {
        joints.iter().map(|&j| app.world().get::<GlobalTransform>(j).unwrap().translation()).collect()
    };
    let len = l.end_time - l.start_time;
    app.update();
    let (mut poses, mut times, mut cycles, mut places) = (vec![pose(&app)], vec![], vec![], vec![]);
    for _ in 0..(3.6 * len as f64 * FPS) as usize {
        app.update();
        let clock = *app.world().get::<ClipClock>(e).unwrap();
        let player = app.world().get::<AnimationPlayer>(e).unwrap();
        let active = player.animation(clock.node).unwrap();
        times.push(clock.clip_time(player).unwrap());
        cycles.push(active.completions() as f32 + active.seek_time() / len);
        places.push(app.world().get::<Transform>(e).unwrap().translation);
        poses.push(pose(&app));
    }
    let wraps = assert_no_jump_where_it_wraps(&poses, &times);
    assert!(wraps.len() >= 3, "{wraps:?}");
    // from the first sample to the one after the third wrap, as many loops as the clock ran
    let (i, j) = (0, wraps[2]);
    let moved = (places[j] - places[i]).xz().length();
    let want = (cycles[j] - cycles[i]) * travel;
    println!(
        "root motion: moved {moved} in {} loops of {travel} (turn {} rad a loop)",
        cycles[j] - cycles[i],
        l.motion.turn
    );
    assert!((moved - want).abs() <= 0.01 * want, "moved {moved} in {} loops of {travel}", cycles[j] - cycles[i]);
    // the skeleton's root goes with it
    let r = joints.iter().position(|&j| app.world().get::<Name>(j).is_some_and(|n| n.as_str() == "root")).unwrap();
    let walked = (poses[j + 1][r] - poses[i + 1][r]).xz().length();
    assert!((walked - want).abs() <= 0.01 * want + 0.02 * travel, "the root walked {walked}, {want} wanted");
    // no loop playing: the entity stays where it is
    app.world_mut().entity_mut(e).remove::<PlayLoop>();
    app.update();
    let here = app.world().get::<Transform>(e).unwrap().translation;
    app.update();
    assert_eq!(app.world().get::<Transform>(e).unwrap().translation, here);
    assert!(app.world().get::<RootMotion>(e).unwrap().base.is_none());
}

/// A loop of an exported motion library ([`MotionLibrary`], [`PlayLibraryClip`]) plays twice
/// over on its take's skeleton in the GLB's scene with no pose jump where it starts again
/// (no step larger than the loop's own).
#[cfg(feature = "viewer")]
#[test]
fn a_library_loop_plays_twice_without_a_jump() {
    use bevy::animation::AnimationTargetId;
    use bevy::gltf::GltfAssetLabel;
    use bevy::world_serialization::WorldAssetRoot;
    use bevy_mocap_seg::library::export::{ExportOptions, export};
    use bevy_mocap_seg::library::{Library, Take};
    use bevy_mocap_seg::plugin::{MotionLibrary, PlayLibraryClip, PlayingLibraryClip};
    let dir = std::env::temp_dir().join(format!("mocap-seg-plugin-library-{}", std::process::id()));
    // the bundled take as `batch` + `library export` make it
    let opts = AnalysisOptions::default();
    let clip = load(&common::asset("86_01.amc"), &LoadOptions::default()).unwrap();
    let mut lib = Library::new(common::asset(""), format!("{opts:?}"));
    lib.takes.push(Take::from_analysis("86_01.amc".into(), &analyze(&clip, &opts).unwrap()).unwrap());
    lib.group(opts.kinds.factor);
    export(&lib, &dir, &ExportOptions::default(), true).unwrap();
    let mut app = gltf_app(&dir);
    let library: Handle<MotionLibrary> = app.world().resource::<AssetServer>().load("database.json");
    let scene = app.world().resource::<AssetServer>().load(GltfAssetLabel::Scene(0).from_asset("motions.glb"));
    let e = app.world_mut().spawn(WorldAssetRoot(scene.clone())).id();
    // the library, and the scene with everything it holds (a scene still loading spawns its
    // instance again when it is done)
    update_until(&mut app, |app| {
        let assets = app.world().resource::<AssetServer>();
        app.world().resource::<Assets<MotionLibrary>>().get(&library).is_some()
            && assets.is_loaded_with_dependencies(&scene)
    });
    let (k, duration) = {
        let lib = app.world().resource::<Assets<MotionLibrary>>().get(&library).unwrap();
        let (k, c) = lib.clips.iter().enumerate().find(|(_, c)| c.looping).expect("the walks have loops");
        // the clips a game asks for by their locomotion
        use bevy_mocap_seg::method::locomotion::Gait;
        let walks: Vec<usize> = lib.clips_where(|l| l.gait == Gait::Walk).map(|(i, _)| i).collect();
        assert!(!walks.is_empty() && walks.len() < lib.clips.len(), "{walks:?} of {}", lib.clips.len());
        assert!(walks.iter().all(|&i| lib.clips[i].auto_tags.iter().any(|t| t == "walk")));
        (k, c.duration)
    };
    app.world_mut().entity_mut(e).insert(PlayLibraryClip { library, clip: k });
    update_until(&mut app, |app| app.world().get::<PlayingLibraryClip>(e).is_some());
    // the scene's instance may be spawned again as its last parts arrive (the clip then starts
    // again on the new player, `play_library_clips`): a measurement that sees it happen is
    // made again
    for attempt in 1.. {
        assert!(attempt <= 5, "the scene was spawned again and again");
        // the same player plays the clip for 15 frames
        let (mut steady, mut playing) = (0, *app.world().get::<PlayingLibraryClip>(e).unwrap());
        for _ in 0..600 {
            if steady >= 15 {
                break;
            }
            app.update();
            let now = *app.world().get::<PlayingLibraryClip>(e).unwrap();
            let plays = app.world().get::<AnimationPlayer>(now.player).is_some_and(|p| p.animation(now.node).is_some());
            steady = if now == playing && plays { steady + 1 } else { 0 };
            playing = now;
        }
        assert!(steady >= 15, "the clip never played steadily on one player");
        let mut q = app.world_mut().query_filtered::<Entity, (With<AnimationTargetId>, Without<AnimationPlayer>)>();
        let joints: Vec<Entity> = q.iter(app.world()).collect();
        assert!(joints.len() >= 20, "{} joints", joints.len());
        let pose = |app: &App| -> Option<Vec<Vec3>> {
            joints.iter().map(|&j| app.world().get::<GlobalTransform>(j).map(|g| g.translation())).collect()
        };
        let time =
            |app: &App| Some(app.world().get::<AnimationPlayer>(playing.player)?.animation(playing.node)?.seek_time());
        app.update();
        let (mut poses, mut times) = (vec![], vec![]);
        let mut whole = pose(&app).map(|p| poses.push(p)).is_some();
        for _ in 0..(2.5 * duration as f64 * FPS) as usize {
            app.update();
            match (time(&app), pose(&app)) {
                (Some(t), Some(p)) if whole => {
                    times.push(t);
                    poses.push(p);
                }
                _ => whole = false,
            }
        }
        if whole {
            assert_no_jump_where_it_wraps(&poses, &times);
            break;
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A loop played over and over: `poses[0]` before it started, `poses[i + 1]` at loop time
/// `times[i]`. It wraps (its clock goes back) at least twice, moves, and never steps further
/// where it wraps than its own largest step; the wraps' indices.
fn assert_no_jump_where_it_wraps(poses: &[Vec<Vec3>], times: &[f32]) -> Vec<usize> {
    let rms = |a: &[Vec3], b: &[Vec3]| {
        (a.iter().zip(b).map(|(x, y)| x.distance_squared(*y)).sum::<f32>() / a.len() as f32).sqrt()
    };
    let wraps: Vec<usize> = (1..times.len()).filter(|&i| times[i] < times[i - 1]).collect();
    assert!(wraps.len() >= 2, "played twice over: {wraps:?}");
    // steps[i] goes from poses[i] to poses[i + 1], the pose at times[i] (steps[0] is the
    // switch to the loop)
    let steps: Vec<f32> = (1..poses.len()).map(|i| rms(&poses[i - 1], &poses[i])).collect();
    let own = (1..steps.len()).filter(|i| !wraps.contains(i)).map(|i| steps[i]).fold(0.0, f32::max);
    assert!(own > 0.0, "the loop does not move");
    for &w in &wraps {
        assert!(steps[w] <= own, "the pose jumps {} where the loop starts again (its own steps: {own})", steps[w]);
    }
    wraps
}
