//! Locomotion (issue 40) on real takes and under the changes that must not change it: a
//! studio's walks, runs, turns and gestures; gait labs' trials; the same walk reversed in
//! time (a walk backwards), turned a quarter about its root (a sidestep), mirrored (left is
//! right), scaled, turned about the vertical, and at another rate.

mod common;

use bevy_mocap_seg::analysis::locomotion::ClipLocomotion;
use bevy_mocap_seg::method::locomotion::{Gait, Locomotion};
use bevy_mocap_seg::motion::{Clip, LoadOptions, load};
use serde_json::Value;
use std::path::Path;

fn whole(clip: &Clip) -> Locomotion {
    ClipLocomotion::of(clip).span(0, clip.frames)
}

/// `clip` with every position moved by `f(frame, position)`.
fn moved(clip: &Clip, f: impl Fn(usize, [f64; 3]) -> [f64; 3]) -> Clip {
    let mut c = clip.clone();
    let n = c.points();
    for t in 0..c.frames {
        for p in 0..n {
            let v = f(t, c.point(t, p));
            c.positions[3 * (t * n + p)..][..3].copy_from_slice(&v);
        }
    }
    c
}

/// Left and right names swapped (`UpperLeg_L` <-> `UpperLeg_R`, `LeftFoot` <-> `RightFoot`).
fn swapped(names: &[String]) -> Vec<String> {
    names
        .iter()
        .map(|n| {
            let s = n.replace("_L", "_T").replace("_R", "_L").replace("_T", "_R");
            s.replace("Left", "Tmp").replace("Right", "Left").replace("Tmp", "Right")
        })
        .collect()
}

/// Every studio take as its name says: walks walk, runs run, turning walks turn their way,
/// the gestures are still; over the whole take and in its longest segment (as `segment`
/// prints it, in the schema's shape).
#[test]
fn the_studio_takes_are_what_their_names_say() {
    let Some(data) = common::shared_data("the_studio_takes_are_what_their_names_say") else { return };
    let mut files: Vec<_> = std::fs::read_dir(data.join("bandai2")).unwrap().map(|e| e.unwrap().path()).collect();
    files.retain(|p| p.extension().is_some_and(|e| e == "bvh"));
    files.sort();
    assert_eq!(files.len(), 18);
    let mut table = Vec::new();
    for f in &files {
        let name = f.file_stem().unwrap().to_string_lossy().replace("dataset-2_", "");
        let clip = load(f, &LoadOptions::default()).unwrap();
        let w = whole(&clip);
        let o = common::run(&["segment", f.to_str().unwrap()]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let doc: Value = serde_json::from_slice(&o.stdout).unwrap();
        let segs = doc["segments"].as_array().unwrap();
        let longest = segs
            .iter()
            .max_by(|a, b| {
                let d = |s: &Value| s["end_time"].as_f64().unwrap() - s["start_time"].as_f64().unwrap();
                d(a).total_cmp(&d(b))
            })
            .unwrap();
        let seg: Locomotion = serde_json::from_value(longest["locomotion"].clone()).unwrap();
        table.push(format!("{name}: whole {w:?}\n  longest {seg:?}"));
        let want = if name.starts_with("run") {
            Gait::Run
        } else if name.starts_with("walk") {
            Gait::Walk
        } else {
            Gait::Still
        };
        assert_eq!(w.gait, want, "{name}: {w:?}");
        assert_eq!(seg.gait, want, "{name}, longest segment: {seg:?}");
        if want != Gait::Still {
            let a = w.travel_angle_deg.unwrap();
            assert!(a.abs() < 30.0, "{name} goes forward: {a}");
            assert!(w.steps >= 3 && w.cadence_hz.is_some_and(|c| (1.0..5.0).contains(&c)), "{name}: {w:?}");
        } else {
            assert!(w.speed_bh < 0.1 && w.travel_angle_deg.is_none(), "{name}: {w:?}");
        }
        let turn = w.turn_deg_s.unwrap();
        if name.starts_with("walk-turn-left") {
            assert!(turn > 10.0, "{name} turns left: {turn}");
        } else if name.starts_with("walk-turn-right") {
            assert!(turn < -10.0, "{name} turns right: {turn}");
        } else {
            assert!(turn.abs() < 10.0, "{name} does not turn: {turn}");
        }
    }
    println!("{}", table.join("\n"));
}

/// A studio walk turned every way that must not change what it is, and the ways that must.
#[test]
fn a_walk_is_a_walk_every_way_round_and_backwards_is_backwards() {
    let Some(data) = common::shared_data("a_walk_is_a_walk_every_way_round") else { return };
    let clip = load(&data.join("bandai2/dataset-2_walk-turn-left_normal_001.bvh"), &LoadOptions::default()).unwrap();
    let base = whole(&clip);
    assert_eq!(base.gait, Gait::Walk, "{base:?}");
    let (angle, turn) = (base.travel_angle_deg.unwrap(), base.turn_deg_s.unwrap());
    let same = |what: &str, l: &Locomotion| {
        assert_eq!(l.gait, base.gait, "{what}: {l:?}");
        assert!((l.speed_bh - base.speed_bh).abs() < 0.05 * base.speed_bh, "{what}: {l:?} against {base:?}");
        assert!((l.travel_angle_deg.unwrap() - angle).abs() < 5.0, "{what}: {l:?}");
        assert!((l.turn_deg_s.unwrap() - turn).abs() < 0.05 * turn.abs() + 1.0, "{what}: {l:?}");
        assert!(l.steps.abs_diff(base.steps) <= 1, "{what}: {l:?}");
    };
    // turned about the vertical, scaled to another unit, moved
    for deg in [90.0f64, 200.0] {
        let (s, c) = deg.to_radians().sin_cos();
        same(&format!("turned {deg}"), &whole(&moved(&clip, |_, p| [c * p[0] + s * p[2], p[1], -s * p[0] + c * p[2]])));
    }
    same("in metres", &whole(&moved(&clip, |_, p| [p[0] / 100.0, p[1] / 100.0, p[2] / 100.0])));
    same("moved", &whole(&moved(&clip, |_, p| [p[0] + 1000.0, p[1], p[2] - 300.0])));
    // at 120 frames a second
    let fast = clip.try_resampled(120.0).unwrap();
    same("at 120 fps", &whole(&fast));
    // mirrored (left is right): the turn and the angle change sign
    let mut mirror = moved(&clip, |_, p| [-p[0], p[1], p[2]]);
    mirror.names = swapped(&clip.names);
    let m = whole(&mirror);
    assert_eq!(m.gait, Gait::Walk);
    assert!((m.turn_deg_s.unwrap() + turn).abs() < 0.05 * turn.abs() + 1.0, "mirrored: {m:?} against {base:?}");
    assert!((m.travel_angle_deg.unwrap() + angle).abs() < 5.0, "mirrored: {m:?}");
    // reversed in time: a walk backwards, turning the other way
    let mut back = clip.clone();
    let dim = clip.dim();
    back.positions = (0..clip.frames).rev().flat_map(|t| clip.positions[t * dim..(t + 1) * dim].to_vec()).collect();
    let b = whole(&back);
    assert_eq!(b.gait, Gait::Walk, "backwards: {b:?}");
    assert!(b.travel_angle_deg.unwrap().abs() > 150.0, "backwards: {b:?}");
    assert!((b.turn_deg_s.unwrap() + turn).abs() < 0.05 * turn.abs() + 1.0, "backwards: {b:?}");
    // the body turned a quarter to its left about its root, the path kept: a sidestep right
    let root = clip.names.iter().position(|n| n == "Hips").unwrap();
    let side = moved(&clip, |t, p| {
        let r = clip.point(t, root);
        let (dx, dz) = (p[0] - r[0], p[2] - r[2]);
        // a quarter turn counter-clockwise seen from above (about +Y): z goes to x
        [r[0] + dz, p[1], r[2] - dx]
    });
    let sd = whole(&side);
    let a = sd.travel_angle_deg.unwrap();
    assert!((a - (angle - 90.0)).abs() < 10.0, "sidestep: {sd:?}");
}

/// Gait labs' trials (markers, pelvis from the iliac spines): the walks walk forward, the
/// sprint runs; speed in m/s where the lab's units are stated.
#[test]
fn the_gait_labs_trials_walk_and_the_sprint_runs() {
    let Some(data) = common::shared_data("the_gait_labs_trials_walk") else { return };
    let mut files: Vec<_> = std::fs::read_dir(data.join("gait")).unwrap().map(|e| e.unwrap().path()).collect();
    files.retain(|p| p.extension().is_some_and(|e| e == "c3d"));
    files.sort();
    let mut walks = 0;
    for f in &files {
        let name = f.file_name().unwrap().to_string_lossy().to_string();
        let clip = load(Path::new(f), &LoadOptions::default()).unwrap();
        let l = whole(&clip);
        println!("{name}: {l:?}");
        let want = if name.starts_with("JA1") { Gait::Run } else { Gait::Walk };
        assert_eq!(l.gait, want, "{name}: {l:?}");
        assert!(l.speed.is_some(), "{name}: a C3D states its units");
        if let Some(a) = l.travel_angle_deg {
            assert!(a.abs() < 30.0, "{name} walks forward: {l:?}");
            walks += 1;
        }
    }
    assert!(walks >= 5, "{walks} overground trials");
}

/// `segment --format segments-csv`: one row per segment, its locomotion in the columns, the
/// same as the JSON's (empty cells where the JSON has null).
#[test]
fn the_segments_csv_has_the_locomotion_columns() {
    let Some(data) = common::shared_data("the_segments_csv_has_the_locomotion_columns") else { return };
    let take = data.join("bandai2/dataset-2_walk-turn-left_normal_001.bvh");
    let json: Value = serde_json::from_slice(&common::run(&["segment", take.to_str().unwrap()]).stdout).unwrap();
    let o = common::run(&["segment", take.to_str().unwrap(), "--format", "segments-csv"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8(o.stdout).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let segs = json["segments"].as_array().unwrap();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), segs.len());
    for (row, seg) in rows.iter().zip(segs) {
        assert_eq!(row.len(), header.len());
        let col = |k: &str| row[header.iter().position(|h| *h == k).unwrap()];
        let l = &seg["locomotion"];
        assert_eq!(col("gait"), l["gait"].as_str().unwrap());
        for k in ["speed_bh", "travel_angle_deg", "turn_deg_s", "cadence_hz", "flight", "double_support", "bounce"] {
            match l[k].as_f64() {
                Some(v) => assert!((col(k).parse::<f64>().unwrap() - v).abs() < 1e-9, "{k}: {} against {v}", col(k)),
                None => assert_eq!(col(k), "", "{k}"),
            }
        }
        assert_eq!(col("steps").parse::<u64>().unwrap(), l["steps"].as_u64().unwrap());
    }
}
