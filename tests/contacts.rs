//! Foot contacts against human annotation: the Foot Strike and Foot Off events a gait lab
//! marked in two shared C3D trials (17 of them), scored as issue 25 asks: matched one to one
//! and per side within 3 frames at the capture rate; extra detections counted only inside the
//! annotated span (first event - 0.2 s to last event + 0.2 s, per side).

mod common;

use bevy_mocap_seg::analysis::feet::foot_contacts;
use bevy_mocap_seg::method::contacts::{FootOptions, Side};
use bevy_mocap_seg::motion::c3d::C3d;
use bevy_mocap_seg::motion::c3d::events::{event_frame, read_events};
use bevy_mocap_seg::motion::{LoadOptions, load};
use serde_json::Value;

/// (annotated, matched, extra) of one trial.
fn score(file: &std::path::Path) -> (usize, usize, usize) {
    let c3d = C3d::parse(&std::fs::read(file).unwrap()).unwrap();
    let truth = read_events(&c3d);
    assert!(truth.len() >= 8, "{}: {} events", file.display(), truth.len());
    let clip = load(file, &LoadOptions::default()).unwrap();
    let found = foot_contacts(&clip, None, &FootOptions::default()).unwrap();
    assert_eq!(found.fps, c3d.rate, "scored at the capture rate");
    let (mut annotated, mut matched, mut extra) = (0, 0, 0);
    for side in [Side::Left, Side::Right] {
        let mine: Vec<_> = truth.iter().filter(|e| e.context == side.context()).collect();
        let lo = mine.iter().map(|e| e.time).fold(f64::INFINITY, f64::min) - 0.2;
        let hi = mine.iter().map(|e| e.time).fold(f64::NEG_INFINITY, f64::max) + 0.2;
        let (lo, hi) = (event_frame(&c3d, lo), event_frame(&c3d, hi));
        for label in ["Foot Strike", "Foot Off"] {
            let want: Vec<f64> = mine.iter().filter(|e| e.label == label).map(|e| event_frame(&c3d, e.time)).collect();
            let got: Vec<f64> = found
                .events
                .iter()
                .filter(|e| e.side == side && e.kind.label() == label)
                .map(|e| e.frame as f64)
                .collect();
            // one to one: each annotated event takes the nearest free detection within 3 frames
            let mut used = vec![false; got.len()];
            for w in &want {
                let best = (0..got.len())
                    .filter(|&j| !used[j] && (got[j] - w).abs() <= 3.0)
                    .min_by(|&a, &b| (got[a] - w).abs().total_cmp(&(got[b] - w).abs()));
                if let Some(j) = best {
                    used[j] = true;
                    matched += 1;
                }
            }
            extra += (0..got.len()).filter(|&j| !used[j] && got[j] >= lo && got[j] <= hi).count();
            annotated += want.len();
            eprintln!("{} {side:?} {label}: annotated {want:?}, found {got:?}", file.display());
        }
    }
    (annotated, matched, extra)
}

#[test]
fn contacts_match_the_gait_labs_events() {
    let Some(data) = common::shared_data("contacts_match_the_gait_labs_events") else { return };
    let (mut annotated, mut matched, mut extra) = (0, 0, 0);
    for name in ["gait-pig.c3d", "sub_labels.c3d"] {
        let (a, m, e) = score(&data.join("c3d").join(name));
        (annotated, matched, extra) = (annotated + a, matched + m, extra + e);
    }
    assert_eq!(annotated, 17, "the two trials carry 17 foot events");
    let found = matched + extra;
    eprintln!("matched {matched} of {annotated}, {extra} extra of {found} found in the annotated spans");
    assert!(matched as f64 >= 0.85 * annotated as f64, "matched {matched} of {annotated}");
    assert!(extra as f64 <= 0.15 * found as f64, "{extra} extra of {found}");
}

#[test]
fn the_contacts_command_prints_them_and_refuses_a_take_without_feet() {
    let Some(data) = common::shared_data("the_contacts_command_prints_them") else { return };
    let file = data.join("c3d/sub_labels.c3d");
    let out = common::run(&["contacts", file.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let contacts = v["contacts"].as_array().unwrap();
    assert!(contacts.len() >= 4, "{v}");
    for c in contacts {
        assert!(["left", "right"].contains(&c["side"].as_str().unwrap()));
        assert!(c["start_time"].as_f64().unwrap() < c["end_time"].as_f64().unwrap());
    }
    // each foot's phase per frame: 0 at its strikes, rising between them
    for ph in v["phase"].as_array().unwrap() {
        let values = ph["values"].as_array().unwrap();
        assert_eq!(values.len(), v["frames"].as_u64().unwrap() as usize);
        let side = ph["side"].as_str().unwrap();
        for e in v["events"].as_array().unwrap().iter().filter(|e| e["side"] == side && e["kind"] == "Foot Strike") {
            let at = &values[e["frame"].as_u64().unwrap() as usize];
            assert!(at.is_null() || at.as_f64() == Some(0.0), "{side}: {at} at a strike");
        }
        assert!(values.iter().any(|x| x.as_f64().is_some_and(|p| p > 0.4 && p < 0.6)), "{side}: no phase");
    }
    // the same as the library gives
    let clip = load(&file, &LoadOptions::default()).unwrap();
    let lib = foot_contacts(&clip, None, &FootOptions::default()).unwrap();
    assert_eq!(contacts.len(), lib.contacts.len());
    // points with no foot names are refused, naming the file and the way out
    let dir = std::env::temp_dir().join(format!("mocap-seg-contacts-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("upper.csv");
    let out = common::run(&[
        "positions",
        file.to_str().unwrap(),
        "--points",
        "Matt:C7,Matt:RCLA,Matt:LCLA",
        "--output",
        csv.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let out = common::run(&["contacts", csv.to_str().unwrap()]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("upper.csv") && err.contains("--feet"), "{err}");
    // chosen by hand, they are used
    let out = common::run(&["contacts", csv.to_str().unwrap(), "--feet", "Matt:LCLA,Matt:RCLA"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `segment --write-events OUT --contacts`: the copy holds the file's own events, the
/// boundaries and the `contacts` command's Foot Strike and Foot Off, read back by ezc3d.
#[test]
fn foot_events_are_written_into_a_c3d_copy() {
    let Some(data) = common::shared_data("foot_events_are_written") else { return };
    let src = data.join("c3d/sub_labels.c3d");
    let dir = std::env::temp_dir().join(format!("mocap-seg-foot-events-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("with_feet.c3d");
    let run = common::run(&["segment", src.to_str().unwrap(), "--write-events", out.to_str().unwrap(), "--contacts"]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let doc: Value = serde_json::from_slice(&run.stdout).unwrap();
    let contacts = common::run(&["contacts", src.to_str().unwrap()]);
    let feet: Value = serde_json::from_slice(&contacts.stdout).unwrap();
    let want: Vec<(String, String, f64)> = feet["events"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| {
            let side = if e["side"] == "left" { "Left" } else { "Right" };
            (side.to_string(), e["kind"].as_str().unwrap().to_string(), e["time"].as_f64().unwrap())
        })
        .collect();
    assert!(want.len() >= 6, "{feet}");
    // read back independently (ezc3d, through the C3D tests' reader)
    let py = std::process::Command::new("python3")
        .arg(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/tools/c3d_read.py"))
        .arg(&out)
        .output()
        .expect("python3");
    assert!(py.status.success(), "{}", String::from_utf8_lossy(&py.stderr));
    let read: Value = serde_json::from_slice(&py.stdout).unwrap();
    let events = read["events"].as_array().expect("ezc3d reads the copy's events");
    let original = read_events(&C3d::parse(&std::fs::read(&src).unwrap()).unwrap());
    let boundaries = doc["boundaries"].as_array().unwrap().len();
    assert_eq!(events.len(), original.len() + boundaries + want.len());
    let mocap_seg: Vec<&Value> =
        events.iter().filter(|e| e["label"] == "Foot Strike" || e["label"] == "Foot Off").collect();
    // the file's own gait events are kept beside ours
    assert_eq!(mocap_seg.len(), original.iter().filter(|e| e.label.starts_with("Foot")).count() + want.len());
    for (side, label, time) in &want {
        // times are stored as f32 seconds
        let found = mocap_seg.iter().any(|e| {
            e["context"] == side.as_str()
                && e["label"] == label.as_str()
                && (e["time"].as_f64().unwrap() - time).abs() < 1e-5
        });
        assert!(found, "{side} {label} at {time} s not in the copy: {events:?}");
    }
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
        let s = &segments[l["segment"].as_u64().unwrap() as usize];
        let (a, b) = (l["start_time"].as_f64().unwrap(), l["end_time"].as_f64().unwrap());
        assert!(
            a >= s["start_time"].as_f64().unwrap() - 0.01 && b <= s["end_time"].as_f64().unwrap() + 0.01,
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

/// `mocap-seg loops --out`: one clip per loop. Without options its frames are the take's own
/// (a skeleton's world positions through a second forward kinematics, a marker table's
/// values exactly); in place with a seam blend, the step from its last frame back to its first
/// is no larger than the clip's own steps and the root ends where it began.
#[test]
fn loop_clips_hold_the_takes_frames_and_close_their_seam() {
    let dir = std::env::temp_dir().join(format!("mocap-seg-loop-clips-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let take = common::asset("86_01.amc");
    let clip = load(&take, &LoadOptions::default()).unwrap();
    let rms = |a: &[f64], b: &[f64]| {
        (a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>() / (a.len() / 3) as f64).sqrt()
    };
    let loops_of = |out: &std::path::Path, extra: &[&str]| -> Vec<Value> {
        let mut args = vec!["loops", take.to_str().unwrap(), "--out", out.to_str().unwrap()];
        args.extend_from_slice(extra);
        let o = common::run(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v: Value = serde_json::from_slice(&o.stdout).unwrap();
        v["loops"].as_array().unwrap().clone()
    };
    let own = loops_of(&dir.join("own"), &[]);
    assert!(own.len() >= 3);
    for l in &own {
        let (a, b) = (l["start_frame"].as_u64().unwrap() as usize, l["end_frame"].as_u64().unwrap() as usize);
        let c = load(std::path::Path::new(l["file"].as_str().unwrap()), &LoadOptions::default()).unwrap();
        assert_eq!((c.frames, c.names.len(), c.fps), (b - a, clip.names.len(), clip.fps));
        for t in 0..c.frames {
            assert!(rms(c.frame(t), clip.frame(a + t)) < 1e-9, "{l}: frame {t}");
        }
    }
    let blended = loops_of(&dir.join("blended"), &["--in-place", "--blend", "12"]);
    assert_eq!(blended.len(), own.len());
    let root = clip.names.iter().position(|n| n == "root").unwrap();
    for l in &blended {
        let c = load(std::path::Path::new(l["file"].as_str().unwrap()), &LoadOptions::default()).unwrap();
        let steps: Vec<f64> = (1..c.frames).map(|t| rms(c.frame(t - 1), c.frame(t))).collect();
        let wrap = rms(c.frame(c.frames - 1), c.frame(0));
        let largest = steps.iter().cloned().fold(0.0, f64::max);
        assert!(wrap <= largest, "{l}: the seam {wrap} is a larger step than any of the clip's ({largest})");
        let (p, q) = (c.point(0, root), c.point(c.frames - 1, root));
        let drift = ((p[0] - q[0]).powi(2) + (p[2] - q[2]).powi(2)).sqrt();
        assert!(drift < 0.05 * l["root_travel"].as_f64().unwrap().max(0.1), "{l}: the root drifts {drift}");
    }
    // a marker table: CSV clips whose values are the take's, exactly
    let csv = dir.join("take.csv");
    assert!(
        common::run(&["positions", take.to_str().unwrap(), "--fps", "30", "-o", csv.to_str().unwrap()])
            .status
            .success()
    );
    let table = load(&csv, &LoadOptions::default()).unwrap();
    let o = common::run(&["loops", csv.to_str().unwrap(), "--out", dir.join("csv").to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    let loops = v["loops"].as_array().unwrap();
    assert!(!loops.is_empty());
    for l in loops {
        let file = l["file"].as_str().unwrap();
        assert!(file.ends_with(".csv"), "{file}");
        let c = load(std::path::Path::new(file), &LoadOptions::default()).unwrap();
        let a = l["start_frame"].as_u64().unwrap() as usize;
        assert_eq!(c.positions[..], table.positions[a * table.dim()..(a + c.frames) * table.dim()]);
    }
    // a blend longer than half a loop is refused in one line, and nothing is written
    let o =
        common::run(&["loops", csv.to_str().unwrap(), "--out", dir.join("none").to_str().unwrap(), "--blend", "10000"]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("longer than half the loop") && err.lines().count() == 1, "{err}");
    assert!(!dir.join("none").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}
