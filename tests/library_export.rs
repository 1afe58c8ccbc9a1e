//! `mocap-seg library export` (issue 26) checked by independent readers: the Khronos glTF
//! validator (npm `gltf-validator`) on `motions.glb`, Blender's glTF importer (one action per
//! clip, each the clip's length), `jsonschema` on `database.json`, and numpy reading
//! `features.f32` from its documented layout (equal to the library's own feature rows).

mod common;

use bevy_mocap_seg::library::features::{FeatureTrack, WIDTH, nearest_row};
use bevy_mocap_seg::motion::{LoadOptions, load};
use serde_json::Value;
use std::path::Path;
use std::process::Command;

/// Runs a tool the test compares with; `None` (skipped with a message) when it is missing,
/// unless `require` names an environment variable that is set (CI), where that fails.
fn tool(cmd: &mut Command, what: &str, require: &str) -> Option<std::process::Output> {
    match cmd.output() {
        Ok(o) => Some(o),
        Err(e) if std::env::var_os(require).is_some() => panic!("{what} cannot run ({e}) and {require} is set"),
        Err(e) => {
            eprintln!("SKIPPED {what}: {e}");
            None
        }
    }
}

#[test]
fn the_export_loads_in_the_validator_blender_jsonschema_and_numpy() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = std::env::temp_dir().join(format!("mocap-seg-library-export-{}", std::process::id()));
    let takes = dir.join("takes");
    std::fs::create_dir_all(&takes).unwrap();
    // two takes of one skeleton (so the library has kinds): the bundled AMC and its BVH
    for f in ["86_01.amc", "86.asf"] {
        std::fs::copy(root.join("assets").join(f), takes.join(f)).unwrap();
    }
    let bvh = takes.join("walk_bvh.bvh");
    assert!(common::run(&["convert", "assets/86_01.amc", "-o", bvh.to_str().unwrap()]).status.success());
    let lib = dir.join("lib");
    let o = common::run(&["batch", takes.to_str().unwrap(), "--out", lib.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // tags on a segment and on a kind, kept by a later batch that segments a take again
    let l = lib.to_str().unwrap();
    let o = common::run(&["tag", l, "--take", "86_01.amc", "--segment", "1", "--add", "first jump"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = common::run(&["tag", l, "--kind", "1", "--add", "walk,locomotion"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = common::run(&["tag", l, "--take", "nothere.bvh", "--segment", "0", "--add", "x"]);
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("no take nothere.bvh"));
    let amc = std::fs::File::options().append(true).open(takes.join("86_01.amc")).unwrap();
    amc.set_modified(std::time::SystemTime::now() + std::time::Duration::from_secs(5)).unwrap();
    let o = common::run(&["batch", takes.to_str().unwrap(), "--out", l]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = dir.join("out");
    let o = common::run(&["library", "export", lib.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: Value = serde_json::from_slice(&o.stdout).unwrap();
    let db: Value = serde_json::from_str(&std::fs::read_to_string(out.join("database.json")).unwrap()).unwrap();
    let clips = db["clips"].as_array().unwrap();
    assert_eq!(summary["clips"].as_u64(), Some(clips.len() as u64));
    assert!(clips.iter().any(|c| c["loop"] == true), "the walks have loops");
    assert!(clips.iter().all(|c| c["kind"].is_u64()), "the library has kinds");
    for c in clips {
        let tags: Vec<&str> = c["tags"].as_array().unwrap().iter().map(|t| t.as_str().unwrap()).collect();
        assert_eq!(tags.contains(&"walk"), c["kind"] == 0, "{}: {tags:?}", c["name"]);
        let jump = c["source"] == "86_01.amc" && c["segment"] == 1;
        assert_eq!(tags.contains(&"first jump"), jump, "{}: {tags:?}", c["name"]);
    }
    // again without --force: refused in one line, the files kept
    let o = common::run(&["library", "export", lib.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("--force"));

    // the schema
    let o = Command::new("python3")
        .arg(root.join("tests/tools/validate_schema.py"))
        .arg(root.join("docs/motion-library.schema.json"))
        .arg(out.join("database.json"))
        .output()
        .unwrap();
    assert!(o.status.success(), "database.json: {}", String::from_utf8_lossy(&o.stdout));

    // the features, read by numpy from the documented layout, against the library's rows
    let f = &db["features"];
    let (rate, width) = (f["rate"].as_f64().unwrap(), f["width"].as_u64().unwrap() as usize);
    assert_eq!(width, WIDTH);
    let script = "import sys, json, numpy as np\n\
                  db = json.load(open(sys.argv[1] + '/database.json'))\n\
                  f = db['features']\n\
                  m = np.fromfile(sys.argv[1] + '/' + f['file'], dtype='<f4')\n\
                  assert m.size == f['rows'] * f['width'], (m.size, f['rows'])\n\
                  m = m.reshape(f['rows'], f['width']) * np.array(f['scale']) + np.array(f['mean'])\n\
                  print(json.dumps([m[c['feature_rows']['first']:][:c['feature_rows']['count']].tolist() for c in db['clips']]))";
    let o = Command::new("python3").args(["-c", script]).arg(&out).output().unwrap();
    assert!(o.status.success(), "numpy: {}", String::from_utf8_lossy(&o.stderr));
    let read: Vec<Vec<Vec<f64>>> = serde_json::from_slice(&o.stdout).unwrap();
    let scale: Vec<f64> = serde_json::from_value(f["scale"].clone()).unwrap();
    for (c, rows) in clips.iter().zip(&read) {
        let take = load(&takes.join(c["source"].as_str().unwrap()), &LoadOptions::default()).unwrap();
        let (a, b) = (c["start_frame"].as_u64().unwrap() as usize, c["end_frame"].as_u64().unwrap() as usize);
        let want = FeatureTrack::new(&take).rows(a, b, rate);
        assert_eq!(rows.len(), want.len(), "{}", c["name"]);
        for (r, w) in rows.iter().zip(&want) {
            for i in 0..WIDTH {
                // f32 of a value normalised to about unit size
                assert!(
                    (r[i] - w[i]).abs() <= 1e-5 * scale[i] * (1.0 + (w[i] / scale[i]).abs()),
                    "{} feature {i}",
                    c["name"]
                );
            }
        }
    }

    // the nearest-row query against numpy's brute force, on 100 queries near rows and between
    let bytes = std::fs::read(out.join("features.f32")).unwrap();
    let matrix: Vec<f32> = bytes.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
    let rows = matrix.len() / WIDTH;
    let queries: Vec<Vec<f32>> = (0..100)
        .map(|q| {
            let (a, b) = ((q * 7919) % rows, (q * 104729 + 13) % rows);
            let t = (q % 10) as f32 / 10.0;
            (0..WIDTH)
                .map(|i| (1.0 - t) * matrix[a * WIDTH + i] + t * matrix[b * WIDTH + i] + 0.01 * (i as f32 - 10.0))
                .collect()
        })
        .collect();
    let ours: Vec<usize> = queries.iter().map(|q| nearest_row(&matrix, q, 0..rows).unwrap().0).collect();
    let qfile = dir.join("queries.json");
    std::fs::write(&qfile, serde_json::to_string(&queries).unwrap()).unwrap();
    let script = "import sys, json, numpy as np\n\
                  db = json.load(open(sys.argv[1] + '/database.json'))\n\
                  f = db['features']\n\
                  m = np.fromfile(sys.argv[1] + '/' + f['file'], dtype='<f4').reshape(f['rows'], f['width']).astype(np.float64)\n\
                  q = np.array(json.load(open(sys.argv[2])), dtype=np.float32).astype(np.float64)\n\
                  d = ((m[None, :, :] - q[:, None, :]) ** 2).sum(axis=2)\n\
                  print(json.dumps([int(i) for i in d.argmin(axis=1)]))";
    let o = Command::new("python3").args(["-c", script]).arg(&out).arg(&qfile).output().unwrap();
    assert!(o.status.success(), "numpy: {}", String::from_utf8_lossy(&o.stderr));
    let theirs: Vec<usize> = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(ours, theirs, "the nearest rows");

    check_validator(root, &out);
    check_blender(&dir, &out, clips);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Mirrors: a take and its mirror image (`convert --mirror`) in one library. The segments
/// whose mirror is of another kind (the take's asymmetric actions) are found as each other's
/// `mirror_of`, the same segment of the other take, both ways; the symmetric ones (walks) are
/// not. `--mirrors` writes each segment's mirror image, and its animation (read back by our
/// glTF loader) is the mirrored take's motion (read by the BVH loader).
#[test]
fn mirrors_are_found_and_their_clips_are_the_mirrored_take() {
    use bevy_mocap_seg::motion::AnimationChoice;
    use bevy_mocap_seg::motion::gltf::read_slice;
    let dir = std::env::temp_dir().join(format!("mocap-seg-library-mirrors-{}", std::process::id()));
    let (both, one) = (dir.join("both"), dir.join("one"));
    std::fs::create_dir_all(&both).unwrap();
    std::fs::create_dir_all(&one).unwrap();
    let plain = both.join("plain.bvh");
    let mirrored = dir.join("mirrored.bvh");
    assert!(common::run(&["convert", "assets/86_01.amc", "-o", plain.to_str().unwrap()]).status.success());
    let o = common::run(&["convert", "assets/86_01.amc", "--mirror", "-o", mirrored.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::copy(&mirrored, both.join("mirrored.bvh")).unwrap();
    std::fs::copy(&plain, one.join("plain.bvh")).unwrap();
    let export = |takes: &Path, name: &str| -> (std::path::PathBuf, Value) {
        let (lib, out) = (dir.join(format!("{name}-lib")), dir.join(format!("{name}-out")));
        assert!(common::run(&["batch", takes.to_str().unwrap(), "--out", lib.to_str().unwrap()]).status.success());
        let o = common::run(&["library", "export", lib.to_str().unwrap(), "--out", out.to_str().unwrap(), "--mirrors"]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let db = serde_json::from_str(&std::fs::read_to_string(out.join("database.json")).unwrap()).unwrap();
        (out, db)
    };
    let (_, db) = export(&both, "both");
    assert_eq!(db["mirrors"]["searched"], true, "{}", db["mirrors"]);
    let clips = db["clips"].as_array().unwrap();
    let segments: Vec<&Value> =
        clips.iter().filter(|c| c["loop"] == false && !c["name"].as_str().unwrap().ends_with("_mirror")).collect();
    let by_name = |n: &str| segments.iter().find(|c| c["name"] == n).copied();
    let mut pairs = 0;
    for c in &segments {
        let Some(m) = c["mirror_of"].as_str() else { continue };
        let other = by_name(m).unwrap_or_else(|| panic!("{m} is no segment"));
        assert_ne!(other["source"], c["source"], "{} mirrors a segment of its own take", c["name"]);
        assert_eq!(other["segment"], c["segment"], "{} mirrors {m}", c["name"]);
        assert_eq!(other["mirror_of"], c["name"], "the mirror goes both ways");
        assert_ne!(other["kind"], c["kind"]);
        pairs += 1;
    }
    assert!(pairs >= 2, "the take's asymmetric actions are found: {pairs}");
    // the symmetric segments (the walks: the library's commonest kind) are nobody's mirror
    assert!(segments.iter().filter(|c| c["kind"] == 0).all(|c| c["mirror_of"].is_null()));

    // the mirror clips of a library of the take alone, against the mirrored take
    let (out, db) = export(&one, "one");
    let rig = read_slice(&std::fs::read(out.join("motions.glb")).unwrap()).unwrap();
    let want = load(&mirrored, &LoadOptions::default()).unwrap();
    let mut checked = 0;
    for c in db["clips"].as_array().unwrap().iter().filter(|c| c["name"].as_str().unwrap().ends_with("_mirror")) {
        assert_eq!(c["mirror_of"].as_str().map(|m| format!("{m}_mirror")).as_deref(), c["name"].as_str());
        let got = rig.clip(Some(&AnimationChoice::Name(c["name"].as_str().unwrap().into())), want.fps).unwrap();
        let a = c["start_frame"].as_u64().unwrap() as usize;
        assert_eq!(got.frames, c["end_frame"].as_u64().unwrap() as usize - a);
        for f in (0..got.frames).step_by(7) {
            for (p, name) in got.names.iter().enumerate() {
                let q = want.names.iter().position(|n| n == name).unwrap();
                let (x, y) = (got.point(f, p), want.point(a + f, q));
                let d = ((x[0] - y[0]).powi(2) + (x[1] - y[1]).powi(2) + (x[2] - y[2]).powi(2)).sqrt();
                assert!(d < 1e-4, "{} frame {f} {name}: {x:?} vs {y:?}", c["name"]);
            }
        }
        checked += 1;
    }
    assert_eq!(checked, 7, "one mirror clip per segment");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The Khronos validator reports no error on the export's GLB.
fn check_validator(root: &Path, out: &Path) {
    let node_path = std::env::var("MOCAP_SEG_NODE_PATH").unwrap_or_default();
    if let Some(o) = tool(
        Command::new("node")
            .arg(root.join("tests/tools/gltf_validate.js"))
            .arg(out.join("motions.glb"))
            .env("NODE_PATH", &node_path),
        "the glTF validator",
        "MOCAP_SEG_REQUIRE_GLTF_VALIDATOR",
    ) {
        let line = String::from_utf8_lossy(&o.stdout);
        let err = String::from_utf8_lossy(&o.stderr);
        if err.contains("Cannot find module") && std::env::var_os("MOCAP_SEG_REQUIRE_GLTF_VALIDATOR").is_none() {
            eprintln!("SKIPPED the glTF validator: npm gltf-validator is not installed");
        } else {
            let report: Value = serde_json::from_str(line.trim()).unwrap_or_else(|e| panic!("{e}: {line} {err}"));
            assert_eq!(report["errors"], 0, "{report}");
        }
    }
}

/// Blender's glTF importer makes one action per clip of the export, each as long as the clip.
fn check_blender(dir: &Path, out: &Path, clips: &[Value]) {
    let script = format!(
        "import bpy, json\nbpy.ops.import_scene.gltf(filepath={:?})\nfps = bpy.context.scene.render.fps / bpy.context.scene.render.fps_base\n\
         print('ACTIONS ' + json.dumps({{'fps': fps, 'actions': {{a.name: list(a.frame_range) for a in bpy.data.actions}}}}))",
        out.join("motions.glb").display().to_string()
    );
    let py = dir.join("import.py");
    std::fs::write(&py, script).unwrap();
    let Some(o) = tool(
        Command::new("blender").args(["-b", "--factory-startup", "--python-exit-code", "1", "--python"]).arg(&py),
        "Blender",
        "MOCAP_SEG_REQUIRE_BLENDER",
    ) else {
        return;
    };
    let log = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "Blender: {log} {}", String::from_utf8_lossy(&o.stderr));
    let line = log.lines().find_map(|l| l.strip_prefix("ACTIONS ")).unwrap_or_else(|| panic!("{log}"));
    let v: Value = serde_json::from_str(line).unwrap();
    let fps = v["fps"].as_f64().unwrap();
    let actions = v["actions"].as_object().unwrap();
    assert_eq!(actions.len(), clips.len(), "{:?}", actions.keys().collect::<Vec<_>>());
    for c in clips {
        let name = c["name"].as_str().unwrap();
        // Blender names an action after its animation and the object it moves (the take's node)
        let take = c["take"].as_str().unwrap();
        // (Blender's names hold at most 63 bytes)
        let full = format!("{name}_{take}");
        let key = &full[..full.len().min(63)];
        let range = &actions.get(key).unwrap_or_else(|| panic!("no action {key}"));
        let len = range[1].as_f64().unwrap() - range[0].as_f64().unwrap();
        let frames = (c["end_frame"].as_u64().unwrap() - c["start_frame"].as_u64().unwrap()) as f64;
        // a segment's animation lasts to its last frame, a loop's to its first one again
        let last = if c["loop"] == true { frames } else { frames - 1.0 };
        let want = last / c["fps"].as_f64().unwrap() * fps;
        assert!((len - want).abs() < 0.5, "{name}: {len} frames in Blender, {want} wanted");
    }
}

/// The export of every shared take (BVH, AMC, glTF, FBX, C3D, TSV), with their mirrors: the
/// validator and Blender read it whole.
#[test]
fn the_export_of_the_shared_takes_validates_and_imports_in_blender() {
    let Some(data) = common::shared_data("library export of the shared takes") else { return };
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = std::env::temp_dir().join(format!("mocap-seg-library-shared-{}", std::process::id()));
    let (lib, out) = (dir.join("lib"), dir.join("out"));
    std::fs::create_dir_all(&dir).unwrap();
    // (a file the loaders refuse fails in the batch without stopping it: exit 1)
    let o = common::run(&["batch", data.to_str().unwrap(), "--out", lib.to_str().unwrap()]);
    assert!(lib.join("library.json").is_file(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = common::run(&["library", "export", lib.to_str().unwrap(), "--out", out.to_str().unwrap(), "--mirrors"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let db: Value = serde_json::from_str(&std::fs::read_to_string(out.join("database.json")).unwrap()).unwrap();
    let clips = db["clips"].as_array().unwrap();
    let takes: std::collections::HashSet<&str> = clips.iter().map(|c| c["source"].as_str().unwrap()).collect();
    assert!(takes.len() >= 12 && clips.len() > 100, "{} clips of {} takes", clips.len(), takes.len());
    check_validator(root, &out);
    check_blender(&dir, &out, clips);
    std::fs::remove_dir_all(&dir).unwrap();
}
