//! Loops as a player plays them (issue 39): every clip `mocap-seg loops --out` writes, on every
//! shared take with loops, read back through a second forward kinematics (this file's own BVH
//! reader, not the crate's) and checked in world axes: the seam (last frame to first, the pose
//! about the body's root and the root's own step) at most 1.5 of the clip's median steps, no
//! step inside larger than 3 times the largest step of the take's frames it came from; a
//! turning loop turned back, its root motion the take's; a static reference joint above the
//! root changes nothing.

mod common;

use glam::DVec3;
use serde_json::Value;
use std::path::{Path, PathBuf};

// the second forward kinematics: a BVH reader of this test's own
#[path = "loops/fk.rs"]
mod fk;
use fk::{Fk, median, rms};

/// Runs `mocap-seg loops` on `take` (with `extra` options) into `out`; the JSON it prints.
fn loops(take: &Path, out: &Path, extra: &[&str]) -> Value {
    let mut args = vec!["loops", take.to_str().unwrap(), "--out", out.to_str().unwrap(), "--force"];
    args.extend_from_slice(extra);
    let o = common::run(&args);
    assert!(o.status.success(), "{}: {}", take.display(), String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

/// Every shared skeleton take (and the bundled ones), with the options it needs.
fn takes(data: &Path) -> Vec<(PathBuf, Vec<String>)> {
    let asf = data.join("cmu/86.asf").display().to_string();
    let mut all: Vec<(PathBuf, Vec<String>)> = vec![
        (common::asset("86_01.amc"), vec![]),
        (common::asset("test_mocapbank.bvh"), vec![]),
        (data.join("cmu/86_09.amc"), vec![]),
        (data.join("cmu/mocap6/13_30.amc"), vec!["--skeleton".into(), asf.clone()]),
        (data.join("cmu/mocap6/14_14.amc"), vec!["--skeleton".into(), asf]),
        (data.join("fbx/samba_dancing.fbx"), vec![]),
        (data.join("fbx/breakdance_1990.fbx"), vec![]),
        (data.join("gltf/CesiumMan.glb"), vec![]),
    ];
    let mut bandai: Vec<PathBuf> = std::fs::read_dir(data.join("bandai2"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "bvh"))
        .collect();
    bandai.sort();
    assert_eq!(bandai.len(), 18, "the 18 takes of bandai2/");
    all.extend(bandai.into_iter().map(|p| (p, vec![])));
    all
}

/// The shared takes' loop clips, read back by this file's forward kinematics: seams and steps
/// as a player shows them; every walk and run of the studio's takes has a loop.
#[test]
fn every_loop_clip_plays_without_a_seam_read_back_by_a_second_fk() {
    let Some(data) = common::shared_data("every_loop_clip_plays_without_a_seam") else { return };
    let dir = std::env::temp_dir().join(format!("mocap-seg-loops-fk-{}", std::process::id()));
    let mut table = Vec::new();
    for (take, extra) in takes(&data) {
        let name = take.file_stem().unwrap().to_string_lossy().to_string();
        let extra: Vec<&str> = extra.iter().map(|s| s.as_str()).collect();
        let v = loops(&take, &dir.join(&name), &extra);
        let found = v["loops"].as_array().unwrap();
        let locomotion = ["_walk", "_run"].iter().any(|m| name.contains(m));
        if name.starts_with("dataset-2") && locomotion {
            assert!(!found.is_empty(), "{name}: a walk or run of the studio has a loop: {v}");
        }
        if name == "86_01" {
            assert!(found.len() >= 5, "{v}");
        }
        // the take's own frames, through the crate's reader (the clips through this file's)
        let mut o = bevy_mocap_seg::motion::LoadOptions::default();
        if let Some(k) = extra.iter().position(|a| *a == "--skeleton") {
            o.skeleton = Some(PathBuf::from(extra[k + 1]));
        }
        let source = bevy_mocap_seg::motion::load(&take, &o).unwrap();
        for l in found {
            let fk = Fk::read(Path::new(l["file"].as_str().unwrap()));
            let (a, b) = (l["start_frame"].as_u64().unwrap() as usize, l["end_frame"].as_u64().unwrap() as usize);
            assert_eq!(fk.rows.len(), b - a, "{l}");
            let pos = fk.frames();
            let root = fk.body_root();
            // the body's joints: not the joints above its root
            let mut above = vec![];
            let mut j = fk.parents[root];
            while let Some(p) = j {
                above.push(p);
                j = fk.parents[p];
            }
            let body: Vec<usize> = (0..fk.names.len()).filter(|p| !above.contains(p)).collect();
            let n = pos.len();
            let rel = |i: usize, j: usize| rms(&pos[i], &pos[j], &body, Some((pos[i][root], pos[j][root])));
            let full = |i: usize, j: usize| rms(&pos[i], &pos[j], &body, None);
            let rel_unit = median((1..n).map(|t| rel(t - 1, t)).collect());
            let unit = median((1..n).map(|t| full(t - 1, t)).collect());
            let seam = rel(n - 1, 0) / rel_unit;
            let root_seam = (pos[n - 1][root] - pos[0][root]).length() / unit;
            let inside = (1..n).map(|t| full(t - 1, t)).fold(0.0, f64::max);
            let sp = |t: usize| -> Vec<DVec3> {
                (0..source.points()).map(|p| DVec3::from_array(source.point(t, p))).collect()
            };
            let all: Vec<usize> = (0..source.points()).collect();
            let take_largest =
                (a..b.min(source.frames - 1)).map(|t| rms(&sp(t), &sp(t + 1), &all, None)).fold(0.0, f64::max);
            table.push(format!(
                "{name} {a}-{b}: seam {seam:.2}, root {root_seam:.2}, inside {:.2}",
                inside / take_largest
            ));
            assert!(seam <= 1.5, "{name} {a}..{b}: the pose's seam is {seam:.2} steps");
            assert!(root_seam <= 1.5, "{name} {a}..{b}: the root's seam is {root_seam:.2} steps");
            assert!(
                inside <= 3.0 * take_largest,
                "{name} {a}..{b}: a step inside is {:.2} of the take's largest",
                inside / take_largest
            );
        }
    }
    println!("{}", table.join("\n"));
    assert!(table.len() >= 30, "{} loops", table.len());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The heading of a frame: the horizontal direction between two joints (the hips), radians.
fn heading(p: &[DVec3], left: usize, right: usize) -> f64 {
    let d = p[left] - p[right];
    d.x.atan2(d.z)
}

fn wrap(a: f64) -> f64 {
    (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
}

/// Turning loops (a studio's turning walk, the bundled take's turn): the clip ends facing the
/// way it began, and its root motion is the take's: the turn over the loop the hips' turn
/// between its first frame and the one after its last, the travel the root's, and the
/// per-frame motion composed over the loop the whole.
#[test]
fn a_turning_loop_is_turned_back_and_its_root_motion_is_the_takes() {
    let Some(data) = common::shared_data("a_turning_loop_is_turned_back") else { return };
    let dir = std::env::temp_dir().join(format!("mocap-seg-loops-turn-{}", std::process::id()));
    let mut turned = 0;
    for take in ["dataset-2_walk-turn-left_elderly_001.bvh", "dataset-2_walk-turn-right_elderly_001.bvh"] {
        let path = data.join("bandai2").join(take);
        let src = Fk::read(&path);
        let sp = src.frames();
        let (l, r) = (
            src.names.iter().position(|n| n == "UpperLeg_L").unwrap(),
            src.names.iter().position(|n| n == "UpperLeg_R").unwrap(),
        );
        let root = src.body_root();
        let v = loops(&path, &dir.join(take), &[]);
        for lp in v["loops"].as_array().unwrap() {
            let (a, b) = (lp["start_frame"].as_u64().unwrap() as usize, lp["end_frame"].as_u64().unwrap() as usize);
            let m = &lp["root_motion"];
            let take_turn = wrap(heading(&sp[b], l, r) - heading(&sp[a], l, r)).to_degrees();
            let turn = m["loop_turn_deg"].as_f64().unwrap();
            assert!((turn - take_turn).abs() < 0.01, "{take} {a}..{b}: {turn} against the take's {take_turn}");
            let travel = {
                let d = sp[b][root] - sp[a][root];
                (d.x * d.x + d.z * d.z).sqrt()
            };
            let (f, s) = (m["loop_forward"].as_f64().unwrap(), m["loop_left"].as_f64().unwrap());
            assert!(((f * f + s * s).sqrt() - travel).abs() < 1e-6 * travel.max(1.0), "{lp}");
            assert!(f > 0.5 * travel, "{take}: a walk goes forward: {lp}");
            // per frame: move in the character's frame, then turn; composed over the loop
            let (mut x, mut y, mut h) = (0.0f64, 0.0f64, 0.0f64);
            for _ in a..b {
                let (pf, pl) = (m["forward"].as_f64().unwrap(), m["left"].as_f64().unwrap());
                x += pf * h.cos() - pl * h.sin();
                y += pf * h.sin() + pl * h.cos();
                h += m["turn_deg"].as_f64().unwrap().to_radians();
            }
            assert!((h.to_degrees() - turn).abs() < 1e-6, "{lp}");
            assert!(((x - f).powi(2) + (y - s).powi(2)).sqrt() < 0.01 * travel, "{lp}: composed ({x}, {y})");
            // the clip, read back, ends facing the way it began
            let clip = Fk::read(Path::new(lp["file"].as_str().unwrap()));
            let cp = clip.frames();
            let drift = wrap(heading(&cp[cp.len() - 1], l, r) - heading(&cp[0], l, r)).to_degrees();
            let step = turn / (b - a) as f64;
            assert!(
                drift.abs() < 5.0 + 3.0 * step.abs(),
                "{take} {a}..{b}: the clip turns {drift} degrees (the take {turn})"
            );
            if turn.abs() > 30.0 {
                turned += 1;
            }
        }
    }
    assert!(turned >= 1, "a loop of the turning walks turns by more than 30 degrees");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `--raw`: the clips hold the take's own frames (a skeleton's through a second forward
/// kinematics, a marker table's values exactly); a seam blend longer than half a loop is
/// refused in one line and nothing is written.
#[test]
fn raw_clips_hold_the_takes_frames() {
    use bevy_mocap_seg::motion::{LoadOptions, load};
    let dir = std::env::temp_dir().join(format!("mocap-seg-loops-raw-{}", std::process::id()));
    let take = common::asset("86_01.amc");
    let clip = load(&take, &LoadOptions::default()).unwrap();
    let v = loops(&take, &dir.join("raw"), &["--raw"]);
    assert_eq!(v["in_place"], false);
    let own = v["loops"].as_array().unwrap();
    assert!(own.len() >= 3, "{v}");
    for l in own {
        let a = l["start_frame"].as_u64().unwrap() as usize;
        let fk = Fk::read(Path::new(l["file"].as_str().unwrap()));
        assert!(l["root_motion"].is_null());
        for t in 0..fk.rows.len() {
            let p = fk.frame(t);
            for (j, name) in fk.names.iter().enumerate() {
                let k = clip.names.iter().position(|n| n == name).unwrap();
                let q = DVec3::from_array(clip.point(a + t, k));
                assert!((p[j] - q).length() < 1e-6, "{l}: frame {t} joint {name}");
            }
        }
    }
    // a marker table: CSV clips whose values are the take's, exactly
    let csv = dir.join("take.csv");
    std::fs::create_dir_all(&dir).unwrap();
    assert!(
        common::run(&["positions", take.to_str().unwrap(), "--fps", "30", "-o", csv.to_str().unwrap()])
            .status
            .success()
    );
    let table = load(&csv, &LoadOptions::default()).unwrap();
    let v = loops(&csv, &dir.join("csv"), &["--raw"]);
    let found = v["loops"].as_array().unwrap();
    assert!(!found.is_empty());
    for l in found {
        let file = l["file"].as_str().unwrap();
        assert!(file.ends_with(".csv"), "{file}");
        let c = load(Path::new(file), &LoadOptions::default()).unwrap();
        let a = l["start_frame"].as_u64().unwrap() as usize;
        assert_eq!(c.positions[..], table.positions[a * table.dim()..(a + c.frames) * table.dim()]);
    }
    // and made seamless, the marker clips stay in place too
    let v = loops(&csv, &dir.join("csv-seamless"), &[]);
    for l in v["loops"].as_array().unwrap() {
        let c = load(Path::new(l["file"].as_str().unwrap()), &LoadOptions::default()).unwrap();
        let centre = |t: usize| -> DVec3 {
            (0..c.points()).map(|p| DVec3::from_array(c.point(t, p))).sum::<DVec3>() / c.points() as f64
        };
        let d = centre(c.frames - 1) - centre(0);
        let travel = l["root_travel"].as_f64().unwrap();
        assert!((d.x * d.x + d.z * d.z).sqrt() < 0.1 * travel.max(0.05), "{l}: the markers travel {d}");
    }
    let o =
        common::run(&["loops", csv.to_str().unwrap(), "--out", dir.join("none").to_str().unwrap(), "--blend", "10000"]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("longer than half the loop") && err.lines().count() == 1, "{err}");
    assert!(!dir.join("none").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The segments, loops and contacts of a take, as the command line prints them.
fn answers(take: &Path) -> (Value, Value, Value) {
    let run = |cmd: &str| -> Value {
        let o = common::run(&[cmd, take.to_str().unwrap()]);
        assert!(o.status.success(), "{cmd} {}: {}", take.display(), String::from_utf8_lossy(&o.stderr));
        serde_json::from_slice(&o.stdout).unwrap()
    };
    let (s, l) = (run("segment"), run("loops"));
    let o = common::run(&["contacts", take.to_str().unwrap()]);
    let c = if o.status.success() { serde_json::from_slice(&o.stdout).unwrap() } else { Value::Null };
    (s, l, c)
}

/// Two answers agree: every number within `tol` (relative), every other value equal, keys
/// that name the file or its digest left out.
fn assert_agree(what: &str, a: &Value, b: &Value, tol: f64) {
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            for (k, v) in x {
                if ["source", "path", "sha256", "timing", "points", "compute_seconds"].contains(&k.as_str()) {
                    continue;
                }
                assert_agree(&format!("{what}.{k}"), v, y.get(k).unwrap_or(&Value::Null), tol);
            }
        }
        (Value::Array(x), Value::Array(y)) => {
            assert_eq!(x.len(), y.len(), "{what}: {a} against {b}");
            for (i, (p, q)) in x.iter().zip(y).enumerate() {
                assert_agree(&format!("{what}[{i}]"), p, q, tol);
            }
        }
        (Value::Number(p), Value::Number(q)) => {
            let (p, q) = (p.as_f64().unwrap(), q.as_f64().unwrap());
            assert!((p - q).abs() <= tol * p.abs().max(q.abs()).max(1.0), "{what}: {p} against {q}");
        }
        _ => assert_eq!(a, b, "{what}"),
    }
}

/// A static reference joint above the body's root (as many exports have) changes nothing: the
/// bundled CMU take with one added above its root, and a studio's take with its own
/// (`joint_Root`) taken away, segment, loop and step as they do without.
#[test]
fn a_static_reference_joint_above_the_root_changes_nothing() {
    use bevy_mocap_seg::motion::bvh::{self, Channel, Joint};
    use bevy_mocap_seg::motion::{LoadOptions, Motion};
    let dir = std::env::temp_dir().join(format!("mocap-seg-loops-reference-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cmu = Motion::read(&common::asset("86_01.amc"), &LoadOptions::default()).unwrap().to_bvh().unwrap();
    let plain = dir.join("86_01.bvh");
    std::fs::write(&plain, cmu.write(0..cmu.frames)).unwrap();
    // a reference node at the origin, six channels of zeros, above the root
    let mut with = cmu.clone();
    let width = cmu.channels();
    for j in &mut with.joints {
        j.parent = Some(j.parent.map_or(0, |p| p + 1));
        j.first_channel += 6;
    }
    let channels = vec![
        Channel::Xposition,
        Channel::Yposition,
        Channel::Zposition,
        Channel::Zrotation,
        Channel::Xrotation,
        Channel::Yrotation,
    ];
    with.joints.insert(
        0,
        Joint {
            name: "reference".into(),
            parent: None,
            offset: [0.0; 3],
            channels,
            first_channel: 0,
            end_sites: vec![],
        },
    );
    with.motion =
        cmu.motion.chunks_exact(width).flat_map(|r| [0.0; 6].iter().chain(r).copied().collect::<Vec<_>>()).collect();
    let referenced = dir.join("86_01_reference.bvh");
    std::fs::write(&referenced, with.write(0..with.frames)).unwrap();
    let (a, b) = (answers(&plain), answers(&referenced));
    assert!(a.1["loops"].as_array().unwrap().len() >= 5, "{}", a.1);
    assert_agree("segments", &a.0, &b.0, 1e-9);
    assert_agree("loops", &a.1, &b.1, 1e-6);
    assert_agree("contacts", &a.2, &b.2, 1e-9);
    // a studio's walk without its reference node
    let Some(data) = common::shared_data("a_static_reference_joint_above_the_root_changes_nothing") else { return };
    let walk = data.join("bandai2/dataset-2_walk_normal_001.bvh");
    let studio = bvh::read(&walk).unwrap();
    assert_eq!(studio.joints[0].name, "joint_Root");
    assert!(studio.motion.chunks_exact(studio.channels()).all(|r| r[..6].iter().all(|&v| v == 0.0)));
    let mut without = studio.clone();
    without.joints.remove(0);
    for j in &mut without.joints {
        j.parent = j.parent.and_then(|p| p.checked_sub(1));
        j.first_channel -= 6;
    }
    let w = studio.channels();
    without.motion = studio.motion.chunks_exact(w).flat_map(|r| r[6..].to_vec()).collect();
    let stripped = dir.join("walk_without_reference.bvh");
    std::fs::write(&stripped, without.write(0..without.frames)).unwrap();
    let (a, b) = (answers(&walk), answers(&stripped));
    assert!(!a.1["loops"].as_array().unwrap().is_empty(), "{}", a.1);
    assert_agree("segments", &a.0, &b.0, 1e-9);
    assert_agree("loops", &a.1, &b.1, 1e-6);
    assert_agree("contacts", &a.2, &b.2, 1e-9);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `mocap-seg loops`: on the bundled take, loops inside their segments (the walks among
/// them); on a motion that goes one way, none.
#[test]
fn loops_lie_in_their_segments_and_a_one_way_motion_has_none() {
    let take = common::asset("86_01.amc");
    let out = common::run(&["loops", take.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let seg = common::run(&["segment", take.to_str().unwrap()]);
    let doc: Value = serde_json::from_slice(&seg.stdout).unwrap();
    let segments = doc["segments"].as_array().unwrap();
    let loops = v["loops"].as_array().unwrap();
    assert!(loops.len() >= 3, "{v}");
    for l in loops {
        let k = l["segment"].as_u64().unwrap() as usize;
        let s = &segments[k];
        // (a loop of a run of segments of one kind lies in the run)
        let last = (k..segments.len()).take_while(|&j| segments[j]["kind"] == s["kind"]).last().unwrap();
        let (a, b) = (l["start_time"].as_f64().unwrap(), l["end_time"].as_f64().unwrap());
        assert!(
            a >= s["start_time"].as_f64().unwrap() - 0.01 && b <= segments[last]["end_time"].as_f64().unwrap() + 0.01,
            "{l} in {s}"
        );
        assert!(b - a >= 0.4 && l["cycles"].as_u64().unwrap() >= 1, "{l}");
        assert!(l["seam_pose"].as_f64().unwrap() >= 0.0 && l["seam_steps"].as_f64().unwrap().is_finite());
    }
    // a reach: the hands rise steadily for 4 s while the body stands still
    let dir = std::env::temp_dir().join(format!("mocap-seg-loops-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("reach.csv");
    let mut text = String::from(
        "time,Root.x,Root.y,Root.z,Head.x,Head.y,Head.z,LHand.x,LHand.y,LHand.z,RHand.x,RHand.y,RHand.z\n",
    );
    for t in 0..120 {
        let (s, h) = (t as f64 / 30.0, 0.8 + 0.2 * t as f64 / 30.0);
        text.push_str(&format!("{s},0,1,0,0,1.7,0.05,-0.3,{h},0.1,0.3,{h},0.1\n"));
    }
    std::fs::write(&csv, text).unwrap();
    let out = common::run(&["loops", csv.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["loops"].as_array().unwrap().len(), 0, "{v}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The library export's `_loop` clips, read back from `motions.glb` by the glTF loader: the
/// seams and steps a player shows, and `database.json`'s root motion (a loop's the one taken
/// out of it; any other clip's the take's own, its path as long as the root's).
#[test]
fn the_library_loops_play_without_a_seam_read_back_from_the_glb() {
    use bevy_mocap_seg::analysis::{AnalysisOptions, analyze};
    use bevy_mocap_seg::library::export::{ExportOptions, export};
    use bevy_mocap_seg::library::{Library, Take};
    use bevy_mocap_seg::motion::{AnimationChoice, LoadOptions, load};
    let Some(data) = common::shared_data("the_library_loops_play_without_a_seam") else { return };
    let dir = std::env::temp_dir().join(format!("mocap-seg-loops-glb-{}", std::process::id()));
    let root = data.join("bandai2");
    let files =
        ["dataset-2_walk_normal_001.bvh", "dataset-2_walk-turn-left_elderly_001.bvh", "dataset-2_run_active_001.bvh"];
    let opts = AnalysisOptions::default();
    let mut lib = Library::new(root.clone(), format!("{opts:?}"));
    for f in files {
        let clip = load(&root.join(f), &LoadOptions::default()).unwrap();
        lib.takes.push(Take::from_analysis(f.into(), &analyze(&clip, &opts).unwrap()).unwrap());
    }
    lib.group(opts.kinds.factor);
    export(&lib, &dir, &ExportOptions::default(), true).unwrap();
    let db: Value = serde_json::from_str(&std::fs::read_to_string(dir.join("database.json")).unwrap()).unwrap();
    let clips = db["clips"].as_array().unwrap();
    let mut looped = 0;
    for c in clips {
        let take = load(&root.join(c["source"].as_str().unwrap()), &LoadOptions::default()).unwrap();
        let hips = take.names.iter().position(|n| n == "Hips").unwrap();
        let (a, b) = (c["start_frame"].as_u64().unwrap() as usize, c["end_frame"].as_u64().unwrap() as usize);
        let rm = &c["root_motion"];
        let forward = rm["forward"].as_array().unwrap();
        assert_eq!(forward.len(), b - a, "{}", c["name"]);
        if c["loop"] == false {
            // the path the root motion walks is the root's own
            assert_eq!(rm["in_place"], false);
            let path: f64 = (a..b.min(take.frames - 1))
                .map(|t| {
                    let (p, q) = (take.point(t, hips), take.point(t + 1, hips));
                    ((q[0] - p[0]).powi(2) + (q[2] - p[2]).powi(2)).sqrt()
                })
                .sum();
            let walked: f64 =
                (0..forward.len()).map(|k| forward[k].as_f64().unwrap().hypot(rm["left"][k].as_f64().unwrap())).sum();
            assert!((walked - path).abs() <= 1e-6 * path.max(1.0), "{}: {walked} against {path}", c["name"]);
            continue;
        }
        looped += 1;
        assert_eq!(rm["in_place"], true);
        let o = LoadOptions {
            animation: Some(AnimationChoice::Name(c["name"].as_str().unwrap().into())),
            source_fps: Some(c["fps"].as_f64().unwrap()),
            ..Default::default()
        };
        let g = load(&dir.join("motions.glb"), &o).unwrap();
        // the animation ends on its first pose again, one frame time after its last frame
        assert_eq!(g.frames, b - a + 1, "{}", c["name"]);
        let r = g.names.iter().position(|n| n == "Hips").unwrap();
        let body: Vec<usize> = (0..g.points())
            .filter(|&p| g.names[p] != "joint_Root" && g.names[p] != "dataset-2_walk_normal_001")
            .collect();
        let pos: Vec<Vec<DVec3>> =
            (0..g.frames - 1).map(|t| (0..g.points()).map(|p| DVec3::from_array(g.point(t, p))).collect()).collect();
        let n = pos.len();
        let rel = |i: usize, j: usize| rms(&pos[i], &pos[j], &body, Some((pos[i][r], pos[j][r])));
        let full = |i: usize, j: usize| rms(&pos[i], &pos[j], &body, None);
        let seam = rel(n - 1, 0) / median((1..n).map(|t| rel(t - 1, t)).collect());
        let root_seam = (pos[n - 1][r] - pos[0][r]).length() / median((1..n).map(|t| full(t - 1, t)).collect());
        let all: Vec<usize> = (0..take.points()).filter(|&p| take.names[p] != "joint_Root").collect();
        let tp = |t: usize| -> Vec<DVec3> { (0..take.points()).map(|p| DVec3::from_array(take.point(t, p))).collect() };
        let largest = (a..b).map(|t| rms(&tp(t), &tp(t + 1), &all, None)).fold(0.0, f64::max);
        let inside = (1..n).map(|t| full(t - 1, t)).fold(0.0, f64::max);
        assert!(seam <= 1.5 && root_seam <= 1.5, "{}: seams {seam:.2}, {root_seam:.2}", c["name"]);
        assert!(inside <= 3.0 * largest, "{}: a step {:.2} of the take's largest", c["name"], inside / largest);
    }
    assert!(looped >= 3, "every take has a loop: {looped}");
    std::fs::remove_dir_all(&dir).unwrap();
}
