//! FBX input: joint positions against Blender's own FBX importer (Debian's `blender`, run
//! headless; `.ci/run` installs it) on the Mixamo takes of the shared data, against hand
//! computation on the project's own small file, and every command on FBX.

mod common;

use bevy_mocap_seg::motion::{AnimationChoice, Clip, LoadOptions, load};
use std::path::Path;
use std::process::Command;

/// Blender's positions of every joint at `frames` (see `tests/tools/blender_fbx_joints.py`),
/// or `None` where Blender is missing outside CI.
fn blender(fbx: &Path, frames: &[usize]) -> Option<serde_json::Value> {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/tools/blender_fbx_joints.py");
    let out = std::env::temp_dir().join(format!(
        "mocap-seg-blender-{}-{}.json",
        std::process::id(),
        fbx.file_stem().unwrap().to_string_lossy()
    ));
    let mut cmd = Command::new("blender");
    cmd.args(["-b", "--factory-startup", "--python"]).arg(&script).arg("--").arg(fbx).arg(&out);
    cmd.args(frames.iter().map(|f| f.to_string()));
    match cmd.output() {
        Ok(o) if o.status.success() && out.is_file() => {
            let v = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
            std::fs::remove_file(&out).unwrap();
            Some(v)
        }
        other => {
            let why = match other {
                Ok(o) => String::from_utf8_lossy(&o.stderr).lines().last().unwrap_or("").to_string(),
                Err(e) => e.to_string(),
            };
            if std::env::var_os("MOCAP_SEG_REQUIRE_SHARED").is_some() {
                panic!("Blender could not evaluate {}: {why}", fbx.display());
            }
            eprintln!("SKIPPED: Blender could not evaluate {}: {why}", fbx.display());
            None
        }
    }
}

fn height(c: &Clip, f: usize) -> f64 {
    let ys: Vec<f64> = (0..c.points()).map(|p| c.point(f, p)[1]).collect();
    ys.iter().cloned().fold(f64::MIN, f64::max) - ys.iter().cloned().fold(f64::MAX, f64::min)
}

/// Both Mixamo takes: every joint at five frames within 1e-4 of the skeleton's height of
/// where Blender puts it.
#[test]
fn joint_positions_agree_with_blender() {
    let Some(data) = common::shared_data("fbx_blender") else { return };
    for name in ["samba_dancing", "breakdance_1990"] {
        let file = data.join(format!("fbx/{name}.fbx"));
        let clip = load(&file, &LoadOptions::default()).unwrap();
        assert_eq!((clip.points(), clip.fps), (65, 30.0), "{name}");
        let last = clip.frames - 1;
        let frames = [0, 1, 50, last / 2, last];
        let Some(b) = blender(&file, &frames) else { return };
        assert_eq!(b["frame_end"].as_u64().unwrap() - b["frame_start"].as_u64().unwrap(), last as u64, "{name}");
        let tol = 1e-4 * height(&clip, 0);
        let mut worst: f64 = 0.0;
        for (p, joint) in clip.names.iter().enumerate() {
            let per = &b["joints"][joint];
            assert!(per.is_object(), "{name}: Blender has no bone {joint}");
            for f in frames {
                let want: Vec<f64> =
                    per[f.to_string()].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
                let got = clip.point(f, p);
                let d = (0..3).map(|k| (got[k] - want[k]).powi(2)).sum::<f64>().sqrt();
                worst = worst.max(d);
                assert!(d <= tol, "{name} {joint} frame {f}: ours {got:?}, Blender {want:?}");
            }
        }
        eprintln!(
            "{name}: {} joints x {} frames, largest difference {worst:.2e} m (tolerance {tol:.2e})",
            clip.points(),
            frames.len()
        );
    }
}

/// The project's own file (`tests/tools/make_fbx.py`): the root slides 1 m along X over 20
/// frames while the upper bone (0.5 m long, 1 m up) swings a quarter turn about X.
#[test]
fn a_hand_made_take_is_where_it_was_made() {
    let file = common::asset("../tests/fuzz_corpus/seed.fbx");
    let clip = load(&file, &LoadOptions::default()).unwrap();
    assert_eq!(clip.names, ["Root", "Upper", "Lower"]);
    assert_eq!(clip.parents, [None, Some(0), Some(1)]);
    assert_eq!((clip.frames, clip.fps), (20, 30.0));
    for f in 0..20 {
        let s = f as f64 / 19.0;
        let theta = s * std::f64::consts::FRAC_PI_2;
        let close = |a: [f64; 3], b: [f64; 3]| (0..3).all(|k| (a[k] - b[k]).abs() < 1e-5);
        assert!(close(clip.point(f, 0), [s, 0.0, 0.0]), "frame {f}: root {:?}", clip.point(f, 0));
        assert!(close(clip.point(f, 1), [s, 1.0, 0.0]), "frame {f}: upper {:?}", clip.point(f, 1));
        let lower = clip.point(f, 2);
        // Y-up: the swing takes the bone from +Y towards +Z or -Z (Blender's -Y)
        assert!(
            close([lower[0], lower[1], lower[2].abs()], [s, 1.0 + 0.5 * theta.cos(), 0.5 * theta.sin()]),
            "frame {f}: lower {lower:?}"
        );
    }
}

/// Mixamo files start with a still "Take 001": the default is the stack that moves; asking
/// for index 0 gives the still pose.
#[test]
fn the_default_take_is_the_one_that_moves() {
    let Some(data) = common::shared_data("fbx_stacks") else { return };
    let file = data.join("fbx/samba_dancing.fbx");
    let moving = load(&file, &LoadOptions::default()).unwrap();
    let named =
        load(&file, &LoadOptions { animation: Some(AnimationChoice::Name("mixamo.com".into())), ..Default::default() })
            .unwrap();
    assert_eq!(moving, named);
    assert_eq!(moving.frames, 595);
    let still = load(&file, &LoadOptions { animation: Some(AnimationChoice::Index(0)), ..Default::default() }).unwrap();
    assert!((1..still.frames).all(|f| still.frame(f) == still.frame(0)), "Take 001 is a still pose");
    // names kept whole and matched by globs
    let o = common::run(&["positions", file.to_str().unwrap(), "--points", "mixamorig:Left*Hand"]);
    let header = String::from_utf8_lossy(&o.stdout).lines().next().unwrap().to_string();
    assert_eq!(header, "time,mixamorig:LeftHand.x,mixamorig:LeftHand.y,mixamorig:LeftHand.z");
}

/// `cut` writes BVH pieces (and says so) whose joints are the take's; `convert` writes the
/// whole take as BVH; `segment`, `plot` and `batch` take FBX.
#[test]
fn every_command_takes_fbx() {
    let Some(data) = common::shared_data("fbx_commands") else { return };
    let file = data.join("fbx/samba_dancing.fbx");
    let dir = std::env::temp_dir().join(format!("mocap-seg-fbx-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let take = load(&file, &LoadOptions::default()).unwrap();
    let close = |a: &[f64], b: &[f64]| a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-5);
    // convert: the same joints at every frame (BVH keeps six decimals)
    let bvh = dir.join("samba.bvh");
    let o = common::run(&["convert", file.to_str().unwrap(), "-o", bvh.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let back = load(&bvh, &LoadOptions::default()).unwrap();
    assert_eq!((back.names.clone(), back.frames), (take.names.clone(), take.frames));
    assert!(close(&back.positions, &take.positions), "the converted BVH moves differently");
    // cut: BVH pieces that concatenate to the take
    let cut = dir.join("cut");
    let o = common::run(&["cut", file.to_str().unwrap(), "--out", cut.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("BVH"), "cut says what it wrote");
    let index: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(cut.join("segments.json")).unwrap()).unwrap();
    let mut joined = Vec::new();
    for p in index["pieces"].as_array().unwrap() {
        let piece = load(&cut.join(p["file"].as_str().unwrap()), &LoadOptions::default()).unwrap();
        joined.extend(piece.positions);
    }
    assert!(index["pieces"].as_array().unwrap().len() >= 2);
    assert!(close(&joined, &take.positions), "the pieces do not concatenate to the take");
    // and the GLB beside them: one animation per piece, the same joints at the same frames
    let glb = cut.join(index["glb"].as_str().unwrap());
    let rig = bevy_mocap_seg::motion::gltf::read(&glb).unwrap();
    assert_eq!(rig.animations.len(), index["pieces"].as_array().unwrap().len());
    let mut from_glb = Vec::new();
    for k in 0..rig.animations.len() {
        from_glb.extend(rig.clip(Some(&AnimationChoice::Index(k)), 30.0).unwrap().positions);
    }
    assert!(close(&from_glb, &take.positions), "the GLB's animations do not concatenate to the take");
    // plot and batch
    let png = dir.join("samba.png");
    assert!(common::run(&["plot", file.to_str().unwrap(), "-o", png.to_str().unwrap()]).status.success());
    assert!(png.metadata().unwrap().len() > 10_000);
    let lib = dir.join("fbx-in");
    std::fs::create_dir_all(&lib).unwrap();
    for n in ["samba_dancing.fbx", "breakdance_1990.fbx"] {
        std::fs::copy(data.join("fbx").join(n), lib.join(n)).unwrap();
    }
    let res = dir.join("results");
    let o = common::run(&["batch", lib.to_str().unwrap(), "--out", res.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(res.join("samba_dancing.fbx.json").is_file() && res.join("breakdance_1990.fbx.json").is_file());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// ASCII FBX (`tests/fuzz_corpus/seed_ascii.fbx`, written by hand: metres, Y-up, 30 fps): the
/// hip slides linearly from x = 0 to 1 over 1 s, the knee half a metre below it.
#[test]
fn an_ascii_take_reads_as_written() {
    let clip = load(&common::asset("../tests/fuzz_corpus/seed_ascii.fbx"), &LoadOptions::default()).unwrap();
    assert_eq!(clip.names, ["Hip", "Knee"]);
    assert_eq!((clip.frames, clip.fps), (31, 30.0));
    for f in 0..31 {
        let x = f as f64 / 30.0;
        let close = |a: [f64; 3], b: [f64; 3]| (0..3).all(|k| (a[k] - b[k]).abs() < 1e-5);
        assert!(close(clip.point(f, 0), [x, 1.0, 0.0]), "frame {f}: hip {:?}", clip.point(f, 0));
        assert!(close(clip.point(f, 1), [x, 0.5, 0.0]), "frame {f}: knee {:?}", clip.point(f, 1));
    }
}

/// `segment` on every FBX and C3D sample of the shared data: a result with segments covering
/// the take.
#[test]
fn segment_runs_on_every_sample() {
    let Some(data) = common::shared_data("fbx_c3d_segment") else { return };
    let mut files: Vec<std::path::PathBuf> = Vec::new();
    for dir in ["fbx", "c3d"] {
        files.extend(std::fs::read_dir(data.join(dir)).unwrap().map(|e| e.unwrap().path()));
    }
    files.sort();
    assert!(files.len() >= 11, "{files:?}");
    for f in files {
        let o = common::run(&["segment", f.to_str().unwrap()]);
        assert!(o.status.success(), "{}: {}", f.display(), String::from_utf8_lossy(&o.stderr));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let segs = v["segments"].as_array().unwrap();
        assert!(!segs.is_empty(), "{}", f.display());
        assert_eq!(segs.last().unwrap()["end_frame"], v["analysis"]["frames"], "{}", f.display());
    }
}
