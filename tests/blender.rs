//! The Blender add-on (`integrations/blender/`) in real Blender, headless (`.ci/run` installs
//! Debian's `blender`): the bundled BVH take imported, our segments imported through the
//! add-on's File > Import operator (markers, one action per segment, NLA strips), checked
//! against the JSON, exported as FBX with all actions and re-imported (by Blender in the
//! script, and here by the project's own FBX loader): one take per segment, of its length.

mod common;

use bevy_mocap_seg::motion::{AnimationChoice, LoadOptions, load};
use std::path::Path;
use std::process::Command;

#[test]
fn the_blender_add_on_imports_segments_and_exports_one_take_per_segment() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    if Command::new("blender").arg("--version").output().is_err() {
        if std::env::var_os("MOCAP_SEG_REQUIRE_BLENDER").is_some() {
            panic!("blender is not installed and MOCAP_SEG_REQUIRE_BLENDER is set");
        }
        eprintln!("SKIPPED: blender is not installed");
        return;
    }
    let dir = std::env::temp_dir().join(format!("mocap-seg-blender-addon-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let take = root.join("assets/test_mocapbank.bvh");
    let seg = dir.join("segments.json");
    let o = common::run(&["segment", take.to_str().unwrap(), "-o", seg.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&seg).unwrap()).unwrap();
    // and the index `cut` writes, from the same boundaries
    let cut = dir.join("cut");
    let o = common::run(&[
        "cut",
        take.to_str().unwrap(),
        "--out",
        cut.to_str().unwrap(),
        "--boundaries",
        seg.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // the contacts the add-on's markers must show
    let contacts = dir.join("contacts.json");
    let o = common::run(&["contacts", take.to_str().unwrap(), "-o", contacts.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let feet: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&contacts).unwrap()).unwrap();
    // a walking take for the loops (the bundled one has none): the bundled AMC as BVH
    let walk = dir.join("86_01.bvh");
    let o = common::run(&["convert", "assets/86_01.amc", "-o", walk.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let loops = dir.join("86_01_loops.json");
    let clips = dir.join("loop_clips");
    let o = common::run(&[
        "loops",
        walk.to_str().unwrap(),
        "-o",
        loops.to_str().unwrap(),
        "--out",
        clips.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let found: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&loops).unwrap()).unwrap();
    // the add-on runs mocap-seg itself too: the binary under test comes first on PATH
    let bin_dir = Path::new(env!("CARGO_BIN_EXE_mocap-seg")).parent().unwrap();
    let path = format!("{}:{}", bin_dir.display(), std::env::var("PATH").unwrap_or_default());
    let out = Command::new("blender")
        .args(["-b", "--factory-startup", "--python-exit-code", "1", "--python"])
        .arg(root.join("integrations/blender/tests/test_addon.py"))
        .arg("--")
        .args([&take, &seg, &dir, &contacts, &cut.join("segments.json"), &walk, &loops])
        .env("PATH", path)
        .output()
        .unwrap();
    let log = String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success() && log.contains("all checks passed"), "Blender: {log}");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap();
    let segs = doc["segments"].as_array().unwrap();
    assert_eq!(report["markers"].as_array().unwrap().len(), doc["boundaries"].as_array().unwrap().len());
    assert_eq!(report["actions"].as_array().unwrap().len(), segs.len());
    assert_eq!(report["cut_index_actions"], report["actions"], "the cut index gives other actions");
    let events = feet["events"].as_array().unwrap();
    assert!(!events.is_empty(), "the take has foot events: {feet}");
    assert_eq!(report["contact_markers"].as_array().unwrap().len(), events.len());
    let loops = found["loops"].as_array().unwrap();
    assert!(!loops.is_empty(), "the walking take has loops: {found}");
    assert_eq!(report["loop_actions"].as_array().unwrap().len(), loops.len());
    assert_eq!(report["loop_seams"].as_array().unwrap().len(), loops.len());
    println!("the loops' seams as Blender poses them, in median steps: {}", report["loop_seams"]);
    // the FBX Blender wrote, read by the project's own loader: the whole take and one take
    // per segment, each as long as its segment
    let fbx = dir.join("segments.fbx");
    let scene = bevy_mocap_seg::motion::fbx::read(&fbx).unwrap();
    let stacks = scene.stacks();
    assert_eq!(stacks.len(), segs.len() + 1, "{stacks:?}");
    for s in segs {
        let name = format!(
            "_{:02}_{}-{}",
            s["index"].as_u64().unwrap(),
            (s["start_time"].as_f64().unwrap() * 30.0).round(),
            (s["end_time"].as_f64().unwrap() * 30.0).round() as u64 - 1
        );
        let k = stacks
            .iter()
            .position(|st| st.name.ends_with(&name))
            .unwrap_or_else(|| panic!("no take {name}: {stacks:?}"));
        let clip =
            load(&fbx, &LoadOptions { animation: Some(AnimationChoice::Index(k)), ..Default::default() }).unwrap();
        let want = ((s["end_time"].as_f64().unwrap() - s["start_time"].as_f64().unwrap()) * 30.0).round() as usize;
        assert!(clip.frames.abs_diff(want) <= 1, "take {name}: {} frames, the segment has {want}", clip.frames);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
