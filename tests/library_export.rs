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
    let out = dir.join("out");
    let o = common::run(&["library", "export", lib.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: Value = serde_json::from_slice(&o.stdout).unwrap();
    let db: Value = serde_json::from_str(&std::fs::read_to_string(out.join("database.json")).unwrap()).unwrap();
    let clips = db["clips"].as_array().unwrap();
    assert_eq!(summary["clips"].as_u64(), Some(clips.len() as u64));
    assert!(clips.iter().any(|c| c["loop"] == true), "the walks have loops");
    assert!(clips.iter().all(|c| c["kind"].is_u64()), "the library has kinds");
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

    // the Khronos validator: no errors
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

    // Blender's importer: one action per clip, each as long as the clip
    let script = format!(
        "import bpy, json\nbpy.ops.import_scene.gltf(filepath={:?})\nfps = bpy.context.scene.render.fps / bpy.context.scene.render.fps_base\n\
         print('ACTIONS ' + json.dumps({{'fps': fps, 'actions': {{a.name: list(a.frame_range) for a in bpy.data.actions}}}}))",
        out.join("motions.glb").display().to_string()
    );
    let py = dir.join("import.py");
    std::fs::write(&py, script).unwrap();
    if let Some(o) = tool(
        Command::new("blender").args(["-b", "--factory-startup", "--python-exit-code", "1", "--python"]).arg(&py),
        "Blender",
        "MOCAP_SEG_REQUIRE_BLENDER",
    ) {
        let log = String::from_utf8_lossy(&o.stdout);
        assert!(o.status.success(), "Blender: {log} {}", String::from_utf8_lossy(&o.stderr));
        let line = log.lines().find_map(|l| l.strip_prefix("ACTIONS ")).unwrap_or_else(|| panic!("{log}"));
        let v: Value = serde_json::from_str(line).unwrap();
        let fps = v["fps"].as_f64().unwrap();
        let actions = v["actions"].as_object().unwrap();
        assert_eq!(actions.len(), clips.len(), "{:?}", actions.keys().collect::<Vec<_>>());
        for c in clips {
            let name = c["name"].as_str().unwrap();
            // Blender names an action after its animation and the object it moves (the take's
            // node)
            let take = Path::new(c["source"].as_str().unwrap()).file_stem().unwrap().to_string_lossy().to_string();
            let range = &actions.get(&format!("{name}_{take}")).unwrap_or_else(|| panic!("no action {name}_{take}"));
            let len = range[1].as_f64().unwrap() - range[0].as_f64().unwrap();
            let frames = (c["end_frame"].as_u64().unwrap() - c["start_frame"].as_u64().unwrap()) as f64;
            // a segment's animation lasts to its last frame, a loop's to its first one again
            let last = if c["loop"] == true { frames } else { frames - 1.0 };
            let want = last / c["fps"].as_f64().unwrap() * fps;
            assert!((len - want).abs() < 0.5, "{name}: {len} frames in Blender, {want} wanted");
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
