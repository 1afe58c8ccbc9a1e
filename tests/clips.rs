//! `mocap-seg cut`, `convert`, `plot` and `batch`, run as a user would, on real files.

mod common;

use bevy_mocap_seg::motion::{LoadOptions, bvh, load};
use serde_json::Value;
use std::path::PathBuf;
use std::process::Output;

use common::{read_png, run};

fn ok(out: &Output) -> String {
    assert!(out.status.success(), "exit {:?}: {}", out.status.code(), String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout.clone()).unwrap()
}

/// A fresh temporary folder for one test.
fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mocap-seg-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn pieces(plan: &Value) -> Vec<(String, usize, usize, usize, usize)> {
    plan["pieces"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            let u = |k: &str| p[k].as_u64().unwrap() as usize;
            (
                p["file"].as_str().unwrap().to_string(),
                u("start_frame"),
                u("end_frame"),
                u("segment_start_frame"),
                u("segment_end_frame"),
            )
        })
        .collect()
}

#[test]
fn cut_bvh_pieces_concatenate_to_the_source_exactly() {
    let out = temp("cut-bvh");
    let src = common::asset("test_mocapbank.bvh");
    let plan: Value = serde_json::from_str(&ok(&run(&[
        "cut",
        src.to_str().unwrap(),
        "--window",
        "2",
        "--out",
        out.to_str().unwrap(),
    ])))
    .unwrap();
    let original = bvh::read(&src).unwrap();
    let list = pieces(&plan);
    assert!(list.len() >= 4, "{list:?}");
    let mut motion = Vec::new();
    let mut next = 0;
    for (file, start, end, _, _) in &list {
        assert_eq!(*start, next, "pieces tile the take");
        next = *end;
        assert!(file.starts_with("test_mocapbank_") && file.ends_with(&format!("_{start}-{}.bvh", end - 1)), "{file}");
        let piece = bvh::read(&out.join(file)).unwrap();
        assert_eq!(piece.joints, original.joints);
        assert_eq!(piece.frame_time_text, original.frame_time_text);
        assert_eq!(piece.frames, end - start);
        motion.extend_from_slice(&piece.motion);
    }
    assert_eq!(next, original.frames);
    assert_eq!(motion, original.motion, "same channel values as parsed");
    // the plan is also on disk, and is never overwritten without --force
    let on_disk: Value = serde_json::from_str(&std::fs::read_to_string(out.join("segments.json")).unwrap()).unwrap();
    assert_eq!(on_disk, plan);
    let again = run(&["cut", src.to_str().unwrap(), "--window", "2", "--out", out.to_str().unwrap()]);
    assert_eq!(again.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&again.stderr).contains("--force"));
    ok(&run(&["cut", src.to_str().unwrap(), "--window", "2", "--out", out.to_str().unwrap(), "--force"]));
}

#[test]
fn handles_overlap_min_length_merges_and_given_boundaries_are_used() {
    let out = temp("cut-handles");
    let src = common::asset("test_mocapbank.bvh");
    let s = src.to_str().unwrap();
    let o = out.to_str().unwrap();
    // boundaries from a file of times: 2.0 s and 2.5 s (a 0.5 s segment) and 9 s
    let times = out.join("times.txt");
    std::fs::write(&times, "# my cuts\n2.0\n2.5\n9\n").unwrap();
    let dry = ok(&run(&["cut", s, "--out", o, "--boundaries", times.to_str().unwrap(), "--dry-run"]));
    let plan: Value = serde_json::from_str(&dry).unwrap();
    let list = pieces(&plan);
    assert_eq!(list.iter().map(|p| (p.3, p.4)).collect::<Vec<_>>(), vec![(0, 60), (60, 75), (75, 270), (270, 455)]);
    assert!(!out.join("segments.json").exists(), "a dry run writes nothing");
    // --min-length 1 merges the 0.5 s piece into its shorter neighbour (0-60 is shorter than 75-270)
    let plan: Value = serde_json::from_str(&ok(&run(&[
        "cut",
        s,
        "--out",
        o,
        "--boundaries",
        times.to_str().unwrap(),
        "--min-length",
        "1",
        "--handles",
        "0.2",
    ])))
    .unwrap();
    let list = pieces(&plan);
    assert_eq!(list.iter().map(|p| (p.3, p.4)).collect::<Vec<_>>(), vec![(0, 75), (75, 270), (270, 455)]);
    // 0.2 s handles at 30 fps = 6 frames each side, clamped at the ends
    assert_eq!(list.iter().map(|p| (p.1, p.2)).collect::<Vec<_>>(), vec![(0, 81), (69, 276), (264, 455)]);
    // with the handles removed the pieces concatenate to the source
    let original = bvh::read(&src).unwrap();
    let mut motion = Vec::new();
    for (file, start, _, seg_start, seg_end) in &list {
        let piece = bvh::read(&out.join(file)).unwrap();
        let c = original.channels();
        motion.extend_from_slice(&piece.motion[(seg_start - start) * c..(seg_end - start) * c]);
    }
    assert_eq!(motion, original.motion);
    // the JSON of `segment` works as a boundaries file too
    let seg = out.join("seg.json");
    std::fs::write(&seg, ok(&run(&["segment", s, "--window", "2"]))).unwrap();
    let from_json: Value =
        serde_json::from_str(&ok(&run(&["cut", s, "--out", o, "--boundaries", seg.to_str().unwrap(), "--dry-run"])))
            .unwrap();
    let computed: Value =
        serde_json::from_str(&ok(&run(&["cut", s, "--out", o, "--window", "2", "--dry-run"]))).unwrap();
    assert_eq!(from_json["boundaries"], computed["boundaries"]);
}

#[test]
fn cut_amc_gives_bvh_pieces_with_the_same_motion() {
    let out = temp("cut-amc");
    let src = common::asset("86_01.amc");
    let plan: Value = serde_json::from_str(&ok(&run(&[
        "cut",
        src.to_str().unwrap(),
        "--window",
        "8",
        "--out",
        out.to_str().unwrap(),
    ])))
    .unwrap();
    assert_eq!(plan["output_format"], "bvh");
    let amc = load(&src, &LoadOptions::default()).unwrap();
    let mut f = 0;
    for (file, start, end, _, _) in pieces(&plan) {
        let piece = load(&out.join(&file), &LoadOptions::default()).unwrap();
        assert_eq!(piece.fps, 120.0);
        assert_eq!(piece.names, amc.names);
        for k in 0..end - start {
            for p in 0..amc.points() {
                let (a, b) = (piece.point(k, p), amc.point(start + k, p));
                let d = (0..3).map(|i| (a[i] - b[i]).abs()).fold(0.0, f64::max);
                assert!(d < 1e-9, "{file} frame {k} point {}: {a:?} vs {b:?}", amc.names[p]);
            }
        }
        f += end - start;
    }
    assert_eq!(f, amc.frames);
}

#[test]
fn cut_marker_tables_keeps_their_rows_verbatim() {
    let Some(data) = common::shared_data("cut_tsv") else { return };
    let out = temp("cut-tsv");
    let src = data.join("mendoza/man_heaven_six.tsv");
    let plan: Value = serde_json::from_str(&ok(&run(&[
        "cut",
        src.to_str().unwrap(),
        "--window",
        "4.8",
        "--filter",
        "1.2",
        "--theta",
        "6",
        "--method",
        "paper",
        "--out",
        out.to_str().unwrap(),
    ])))
    .unwrap();
    let text = std::fs::read_to_string(&src).unwrap();
    let data_rows: Vec<&str> =
        text.lines().filter(|l| l.starts_with(|c: char| c.is_ascii_digit() || c == '-')).collect();
    let mut rows = Vec::new();
    let list = pieces(&plan);
    assert_eq!(list.len(), 7);
    for (file, start, end, _, _) in &list {
        let piece_text = std::fs::read_to_string(out.join(file)).unwrap();
        assert!(piece_text.contains(&format!("NO_OF_FRAMES\t{}\n", end - start)));
        let clip = load(&out.join(file), &LoadOptions::default()).unwrap();
        assert_eq!((clip.frames, clip.points(), clip.fps), (end - start, 27, 60.0));
        rows.extend(
            piece_text.lines().filter(|l| l.starts_with(|c: char| c.is_ascii_digit() || c == '-')).map(str::to_string),
        );
    }
    assert_eq!(rows, data_rows);
}

#[test]
fn convert_writes_bvh_from_amc_and_gltf() {
    let Some(data) = common::shared_data("convert") else { return };
    let out = temp("convert");
    for (src, extra) in
        [(common::asset("86_01.amc"), vec![]), (data.join("gltf/CesiumMan.glb"), vec!["--source-fps", "60"])]
    {
        let bvh_path = out.join("out.bvh");
        let _ = std::fs::remove_file(&bvh_path);
        let mut args = vec!["convert", src.to_str().unwrap(), "-o", bvh_path.to_str().unwrap()];
        args.extend(extra.iter().copied());
        ok(&run(&args));
        let fps = if extra.is_empty() { None } else { Some(60.0) };
        let original = load(&src, &LoadOptions { source_fps: fps, ..Default::default() }).unwrap();
        let converted = load(&bvh_path, &LoadOptions::default()).unwrap();
        assert_eq!(
            (converted.frames, converted.points(), converted.fps),
            (original.frames, original.points(), original.fps)
        );
        // BVH writes joints depth-first: compare point by name
        let mut worst = 0.0f64;
        for (p, name) in original.names.iter().enumerate() {
            let q = converted.names.iter().position(|n| n == name).unwrap_or_else(|| panic!("{name} missing"));
            for f in 0..original.frames {
                let (a, b) = (original.point(f, p), converted.point(f, q));
                worst = (0..3).map(|i| (a[i] - b[i]).abs()).fold(worst, f64::max);
            }
        }
        assert!(worst < 1e-6, "{}: positions differ by {worst}", src.display());
        assert_eq!(run(&args).status.code(), Some(2), "never overwrites");
    }
}

#[test]
fn plot_draws_curve_boundaries_and_shaded_segments_per_level() {
    let out = temp("plot");
    let fig = out.join("fig.png");
    ok(&run(&["plot", "assets/86_01.amc", "--levels", "10,4", "-o", fig.to_str().unwrap()]));
    let (w, h, px) = read_png(&fig);
    assert_eq!((w, h), (1400, 60 + 2 * 320));
    // segment shading: the palette mixed 28 % over white, at least 5 colours in use
    let shade = |c: [u8; 3]| c.map(|v| (0.28 * v as f64 + 0.72 * 255.0).round() as i32);
    let used = bevy_mocap_seg::palette::PALETTE
        .iter()
        .filter(|&&c| {
            let s = shade(c);
            px.iter().filter(|p| (0..3).all(|i| (p[i] as i32 - s[i]).abs() <= 2)).count() > 2000
        })
        .count();
    assert!(used >= 5, "only {used} segment colours");
    // the curve is black, the boundaries grey
    assert!(px.iter().filter(|p| **p == [0, 0, 0]).count() > 3000);
    assert!(px.iter().filter(|p| **p == [90, 90, 90]).count() > 1000);
    assert_eq!(
        run(&["plot", "assets/86_01.amc", "-o", fig.to_str().unwrap()]).status.code(),
        Some(2),
        "never overwrites"
    );
    // a name that is not .png: refused at once, naming the file, nothing written
    let bvh = out.join("fig.bvh");
    let o = run(&["plot", "assets/86_01.amc", "-o", bvh.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("fig.bvh") && err.contains("PNG") && err.trim().lines().count() == 1, "{err}");
    assert!(!bvh.exists());
}

#[test]
fn batch_processes_a_library_reports_failures_and_skips_up_to_date_results() {
    let lib = temp("batch-lib");
    let results = temp("batch-results");
    std::fs::create_dir_all(lib.join("cmu")).unwrap();
    for f in ["86_01.amc", "86.asf"] {
        std::fs::copy(common::asset(f), lib.join("cmu").join(f)).unwrap();
    }
    std::fs::copy(common::asset("test_mocapbank.bvh"), lib.join("take.bvh")).unwrap();
    std::fs::write(lib.join("broken.bvh"), "HIERARCHY\nROOT x\n").unwrap();
    let (l, r) = (lib.to_str().unwrap(), results.to_str().unwrap());
    let first = run(&["batch", l, "--out", r, "--window", "4"]);
    assert_eq!(first.status.code(), Some(1), "one file failed: {}", String::from_utf8_lossy(&first.stderr));
    let summary = std::fs::read_to_string(results.join("summary.csv")).unwrap();
    let rows: Vec<&str> = summary.lines().collect();
    assert_eq!(rows.len(), 4, "{summary}");
    assert!(
        rows.iter().any(|r| r.starts_with("\"broken.bvh\",failed,") && r.contains("no MOTION section")),
        "{summary}"
    );
    assert!(rows.iter().any(|r| r.starts_with("\"cmu/86_01.amc\",ok,38.158,4579,1145,")), "{summary}");
    let result: Value = serde_json::from_str(&std::fs::read_to_string(results.join("take.bvh.json")).unwrap()).unwrap();
    let direct: Value =
        serde_json::from_str(&ok(&run(&["segment", lib.join("take.bvh").to_str().unwrap(), "--window", "4"]))).unwrap();
    assert_eq!(result["boundaries"], direct["boundaries"]);
    // a second run skips what is up to date, and --force or other settings redo it
    let second = run(&["batch", l, "--out", r, "--window", "4"]);
    assert_eq!(second.status.code(), Some(1));
    assert!(std::fs::read_to_string(results.join("summary.csv")).unwrap().contains("\"take.bvh\",up to date,"));
    run(&["batch", l, "--out", r, "--window", "3"]);
    assert!(std::fs::read_to_string(results.join("summary.csv")).unwrap().contains("\"take.bvh\",ok,"));
    // a load option is a setting too: another --source-fps redoes the AMC
    run(&["batch", l, "--out", r, "--window", "3", "--source-fps", "60"]);
    let s = std::fs::read_to_string(results.join("summary.csv")).unwrap();
    assert!(s.contains("\"cmu/86_01.amc\",ok,76.317,4579,2290,"), "{s}");
    // a folder that links to itself is walked once
    #[cfg(unix)]
    {
        std::os::unix::fs::symlink(&lib, lib.join("cmu").join("loop")).unwrap();
        let looped = run(&["batch", l, "--out", r, "--window", "3", "--source-fps", "60"]);
        assert_eq!(looped.status.code(), Some(1));
        let rows = std::fs::read_to_string(results.join("summary.csv")).unwrap();
        assert_eq!(rows.matches("86_01.amc").count(), 1, "{rows}");
    }
    // nothing that can run: exit code 2
    let bad = temp("batch-bad");
    std::fs::write(bad.join("a.bvh"), "nope").unwrap();
    assert_eq!(
        run(&["batch", bad.to_str().unwrap(), "--out", results.join("bad").to_str().unwrap()]).status.code(),
        Some(2)
    );
}

#[test]
fn cut_gltf_gives_one_glb_with_an_animation_per_segment() {
    let Some(data) = common::shared_data("cut_gltf") else { return };
    let out = temp("cut-gltf");
    let src = data.join("gltf/Fox.glb");
    let plan: Value = serde_json::from_str(&ok(&run(&[
        "cut",
        src.to_str().unwrap(),
        "--animation",
        "Survey",
        "--window",
        "1",
        "--method",
        "paper",
        "--out",
        out.to_str().unwrap(),
    ])))
    .unwrap();
    assert_eq!(plan["output_format"], "glb");
    let glb = out.join("Fox_segments.glb");
    let rig = bevy_mocap_seg::motion::gltf::read(&glb).unwrap();
    let list = plan["pieces"].as_array().unwrap();
    assert!(list.len() >= 3);
    assert_eq!(rig.animations.len(), list.len());
    assert_eq!(rig.joints.len(), 24, "the skin is kept");
    let source = load(&src, &LoadOptions { animation: Some("Survey".parse().unwrap()), ..Default::default() }).unwrap();
    let scale = source.positions.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let mut next = 0;
    for p in list {
        let name = p["animation"].as_str().unwrap();
        let (start, end) = (p["start_frame"].as_u64().unwrap() as usize, p["end_frame"].as_u64().unwrap() as usize);
        assert_eq!(start, next);
        next = end;
        let piece = load(&glb, &LoadOptions { animation: Some(name.parse().unwrap()), ..Default::default() }).unwrap();
        assert_eq!(piece.frames, end - start, "{name}");
        for k in 0..piece.frames {
            for j in 0..piece.points() {
                let (a, b) = (piece.point(k, j), source.point(start + k, j));
                let d = (0..3).map(|i| (a[i] - b[i]).abs()).fold(0.0, f64::max);
                assert!(d <= 1e-5 * scale, "{name} frame {k} joint {j}: {a:?} vs {b:?}");
            }
        }
    }
    assert_eq!(next, source.frames, "the pieces cover the animation");
}
