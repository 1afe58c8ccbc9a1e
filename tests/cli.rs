//! The `mocap-seg` command line, run as a user would.

mod common;

use serde_json::Value;
use std::path::Path;
use std::process::{Command, Output};

use common::run;

fn json(out: &Output) -> Value {
    assert!(out.status.success(), "stderr: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn no_arguments_open_the_viewer_or_say_why_not() {
    let out = Command::new(env!("CARGO_BIN_EXE_mocap-seg"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    if cfg!(feature = "viewer") {
        // no window can open here: one clear line, not a panic
        assert_eq!(out.status.code(), Some(2), "{stderr}");
        assert!(stderr.starts_with("error: no display to open the viewer on"), "{stderr}");
        assert!(!stderr.contains("panicked"));
    } else {
        // built without the viewer, the bundled clip is segmented and printed
        assert!(json(&out)["boundaries"].is_array());
    }
}

#[test]
fn the_bundled_clip_segments_with_the_defaults() {
    let v = json(&run(&["segment", "assets/86_01.amc"]));
    assert_eq!(v["source"]["format"], "amc");
    assert_eq!(v["source"]["frames"], 4579);
    assert_eq!(v["source"]["fps"], 120.0);
    assert_eq!(v["source"]["points"], 31);
    assert_eq!(v["analysis"]["frames"], 1145);
    let p = &v["params"];
    assert_eq!((p["mode"].as_str(), p["n_nov"].as_u64(), p["n_filt"].as_u64()), (Some("offline"), Some(270), Some(67)));
    let b = v["boundaries"].as_array().unwrap();
    let s = v["segments"].as_array().unwrap();
    assert!(!b.is_empty());
    assert_eq!(s.len(), b.len() + 1);
    // segments tile the clip, each boundary starting a segment, times and source frames agree
    assert_eq!(s[0]["start_frame"], 0);
    assert_eq!(s.last().unwrap()["end_frame"], 1145);
    for (i, bd) in b.iter().enumerate() {
        let f = bd["frame"].as_u64().unwrap();
        assert_eq!(s[i]["end_frame"].as_u64(), Some(f));
        assert_eq!(s[i + 1]["start_frame"].as_u64(), Some(f));
        assert!((bd["time"].as_f64().unwrap() - f as f64 / 30.0).abs() < 1e-12);
        assert_eq!(bd["source_frame"].as_u64(), Some(((f as f64 / 30.0) * 120.0).round() as u64));
    }
    assert!(v["timing"]["realtime_factor"].as_f64().unwrap() > 1.0);
    assert!(v.get("curves").is_none());
    // the automatic level: the octave around the central window, the widths' curves averaged,
    // and the central window as the level's window
    let auto = &p["window_auto"];
    let chosen = auto["chosen_seconds"].as_f64().unwrap();
    assert_eq!(p["window_seconds"].as_f64(), Some(chosen));
    assert_eq!(chosen, 9.0);
    let cands = auto["candidates"].as_array().unwrap();
    let widths: Vec<f64> = cands.iter().map(|c| c["window"].as_f64().unwrap()).collect();
    // 9 s times 2^(k/3), k = -1.5 .. 1.5, in whole even frames at 30 fps
    assert_eq!(widths, vec![192.0 / 30.0, 242.0 / 30.0, 304.0 / 30.0, 382.0 / 30.0]);
    assert!(cands.iter().all(|c| c["mean_novelty"].as_f64().unwrap() > 0.0));
    // the boundaries are at least the minimum segment (a third of the window) apart
    assert_eq!(p["peaks"]["min_segment_seconds"].as_f64(), Some(3.0));
    let times: Vec<f64> = b.iter().map(|x| x["time"].as_f64().unwrap()).collect();
    assert!(times.windows(2).all(|w| w[1] - w[0] > 3.0), "{times:?}");
    assert_eq!((p["features"].as_str(), p["peaks"]["rule"].as_str()), (Some("body"), Some("prominent")));
    for bd in b {
        let s = bd["strength"].as_f64().unwrap();
        assert!(s >= p["peaks"]["min_strength"].as_f64().unwrap() && s <= 1.0, "{s}");
    }
}

#[test]
fn online_mode_curves_and_csv() {
    let v = json(&run(&["segment", "assets/test_mocapbank.bvh", "--window", "2", "--mode", "online", "--curves"]));
    assert_eq!(v["params"]["n_nov"], 60);
    assert_eq!(v["params"]["n_filt"], 15);
    let curve = v["curves"]["novelty_filtered"].as_array().unwrap();
    assert_eq!(curve.len() as u64, v["analysis"]["frames"].as_u64().unwrap());
    // each boundary's novelty is the curve's value at its frame, a local maximum
    for b in v["boundaries"].as_array().unwrap() {
        let f = b["frame"].as_u64().unwrap() as usize;
        let at = curve[f].as_f64().unwrap();
        assert_eq!(at, b["novelty"].as_f64().unwrap());
        assert!(curve[f - 1].as_f64().unwrap() < at);
    }
    let out = run(&["segment", "assets/test_mocapbank.bvh", "--window", "2", "--mode", "online", "--format", "csv"]);
    let text = String::from_utf8(out.stdout).unwrap();
    let rows: Vec<&str> = text.lines().collect();
    assert_eq!(rows[0], "level,index,frame,time,source_frame,novelty,strength,scale,scale_strength");
    assert_eq!(rows.len() - 1, v["boundaries"].as_array().unwrap().len());
}

#[test]
fn levels_give_one_result_each_coarse_to_fine() {
    let v = json(&run(&["segment", "assets/86_01.amc", "--levels", "10,4,1.5"]));
    let levels = v["levels"].as_array().unwrap();
    let n: Vec<u64> = levels.iter().map(|l| l["params"]["n_nov"].as_u64().unwrap()).collect();
    assert_eq!(n, vec![300, 120, 46]);
    let counts: Vec<usize> = levels.iter().map(|l| l["boundaries"].as_array().unwrap().len()).collect();
    assert!(counts[0] <= counts[1] && counts[1] <= counts[2], "finer levels find more: {counts:?}");
    // one level of the set equals the same level alone
    let alone = json(&run(&["segment", "assets/86_01.amc", "--window", "4"]));
    assert_eq!(
        levels[1]["boundaries"].as_array().unwrap().iter().map(|b| &b["frame"]).collect::<Vec<_>>(),
        alone["boundaries"].as_array().unwrap().iter().map(|b| &b["frame"]).collect::<Vec<_>>()
    );
}

#[test]
fn positions_round_trip_through_the_csv_loader() {
    let dir = std::env::temp_dir().join(format!("mocap-seg-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("positions.csv");
    let csv_s = csv.to_str().unwrap();
    let out = run(&["positions", "assets/test_mocapbank.bvh", "-o", csv_s]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    // never overwrite without --force
    let again = run(&["positions", "assets/test_mocapbank.bvh", "-o", csv_s]);
    assert_eq!(again.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&again.stderr).contains("already exists"));
    assert!(run(&["positions", "assets/test_mocapbank.bvh", "-o", csv_s, "--force"]).status.success());
    // the CSV segments exactly as the BVH it came from (fps from its time column), with the
    // paper's world features (the body features know a skeleton's hips, not a CSV's)
    let a = json(&run(&["segment", "assets/test_mocapbank.bvh", "--window", "2", "--method", "paper"]));
    let b = json(&run(&["segment", csv_s, "--window", "2", "--method", "paper"]));
    assert_eq!(b["source"]["format"], "csv");
    assert_eq!(a["boundaries"], b["boundaries"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn every_format_in_the_shared_data_segments() {
    let Some(data) = common::shared_data("cli_all_formats") else { return };
    let cases: &[(&str, &[&str])] = &[
        ("bvh/test_mocapbank.bvh", &["--window", "4"]),
        ("cmu/86_09.amc", &[]),
        ("mendoza/man_heaven_six.tsv", &["--window", "4.8", "--filter", "1.2", "--theta", "6"]),
        ("gltf/RobotExpressive.glb", &["--animation", "Dance", "--window", "1"]),
        ("gltf/Fox.glb", &["--animation", "Survey", "--window", "1"]),
        ("gltf/CesiumMan.glb", &["--window", "0.5"]),
    ];
    for (file, extra) in cases {
        let path = data.join(file);
        let mut args = vec!["segment", path.to_str().unwrap()];
        args.extend_from_slice(extra);
        let v = json(&run(&args));
        assert!(v["analysis"]["frames"].as_u64().unwrap() > 0, "{file}");
        assert!(Path::new(v["source"]["path"].as_str().unwrap()).ends_with(file));
    }
}

/// The README's plugin example is `examples/quickstart.rs`, which CI compiles: the two stay
/// equal.
#[test]
fn the_readme_plugin_example_is_the_quickstart_example() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    let example = std::fs::read_to_string(root.join("examples/quickstart.rs")).unwrap();
    let body = &example[example.find("use bevy::prelude::*;").unwrap()..];
    assert!(
        readme.contains(&format!("```rust\n{body}```")),
        "README's plugin example differs from examples/quickstart.rs"
    );
}

/// `cargo run` builds the crates `cargo test` built, so the README's two commands share one
/// build: every dependency the two have in common is built with the same features (a
/// dev-dependency that turns on a feature of a crate under Bevy would rebuild all of Bevy).
#[test]
fn cargo_run_and_cargo_test_build_the_same_dependencies() {
    let tree = |edges: &str| -> Vec<String> {
        let out = std::process::Command::new(env!("CARGO"))
            .args(["tree", "--all-features", "--prefix", "none", "--format", "{p}|{f}", "-e", edges])
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .unwrap();
        assert!(out.status.success(), "cargo tree: {}", String::from_utf8_lossy(&out.stderr));
        let mut v: Vec<String> =
            String::from_utf8(out.stdout).unwrap().lines().map(|l| l.replace(" (*)", "")).collect();
        v.sort();
        v.dedup();
        v
    };
    let run = tree("normal,build");
    let test = tree("normal,build,dev");
    assert!(run.len() > 100, "{} packages", run.len());
    let package = |line: &str| line.split('|').next().unwrap().to_string();
    let in_run: std::collections::HashSet<String> = run.iter().map(|l| package(l)).collect();
    // a package of both builds appears in the test build only with feature sets it has in
    // the run build (host and target builds may each have their own)
    let differ: Vec<&String> = test.iter().filter(|l| in_run.contains(&package(l)) && !run.contains(l)).collect();
    assert!(differ.is_empty(), "features only the tests turn on: {differ:?}");
}

/// Every command that reads motion files names every format of the registry in its help,
/// and so does every README list of formats (paragraphs marked `<!-- every format -->` and
/// the Formats table): a format added to the registry and forgotten in a list fails here.
#[test]
fn help_and_readme_name_every_registered_format() {
    use bevy_mocap_seg::motion::{FORMATS, format::extensions};
    let top = String::from_utf8(run(&["--help"]).stdout).unwrap();
    let mut commands = vec!["segment", "positions", "cut", "convert", "plot", "batch", "eval", "kinds", "find"];
    if top.contains("\n  view ") {
        commands.push("view");
    }
    for cmd in commands {
        let help = String::from_utf8(run(&[cmd, "--help"]).stdout).unwrap();
        for ext in extensions() {
            assert!(help.contains(&format!(".{ext}")), "`mocap-seg {cmd} --help` does not name .{ext}:\n{help}");
        }
    }
    let readme = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md")).unwrap();
    let marked: Vec<&str> = readme.split("<!-- every format -->").skip(1).collect();
    assert!(marked.len() >= 3, "the README's format lists are marked");
    for list in marked {
        // the paragraph or list item the marker opens
        let end = [list.find("\n\n"), list.find("\n- ")].into_iter().flatten().min().unwrap_or(list.len());
        for spec in FORMATS {
            assert!(list[..end].contains(spec.label), "a README list misses {}: {}", spec.label, &list[..end]);
        }
    }
    let table = &readme[readme.find("## Formats").unwrap()..];
    let rows: Vec<&str> =
        table.lines().skip_while(|l| !l.starts_with("|---")).skip(1).take_while(|l| l.starts_with('|')).collect();
    assert_eq!(rows.len(), FORMATS.len(), "one row per format in the README's Formats table");
    for spec in FORMATS {
        let row = rows
            .iter()
            .find(|r| r.starts_with(&format!("| {} (", spec.label)))
            .unwrap_or_else(|| panic!("no row for {}", spec.label));
        for ext in spec.extensions {
            assert!(row.contains(&format!("`.{ext}`")), "the {} row does not name .{ext}", spec.label);
        }
    }
}

/// `bench --take` times the bundled BVH take with both methods, every figure a time and the
/// real-time factor it implies (the take's 15.13 s over that time); a missing file is one
/// line naming it.
#[test]
fn bench_take_times_both_methods_on_a_real_take() {
    let out = run(&["bench", "--take", "assets/test_mocapbank.bvh", "--repeat", "2"]);
    assert!(out.status.success(), "stderr: {}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.starts_with("assets/test_mocapbank.bvh: 455 frames at 30 fps (15.1 s), 19 points"), "{text}");
    for method in ["default", "paper"] {
        let line = text.lines().find(|l| l.starts_with(method)).unwrap_or_else(|| panic!("no {method} row: {text}"));
        // three cells "ms (Nx)", the live one followed by microseconds a frame
        let cells: Vec<(f64, f64)> = line
            .split(')')
            .filter_map(|c| {
                let (ms, x) = c.rsplit_once(" (")?;
                Some((ms.split_whitespace().last()?.parse().ok()?, x.trim_end_matches('x').parse().ok()?))
            })
            .collect();
        assert_eq!(cells.len(), 3, "{line}");
        for (ms, factor) in &cells {
            assert!(*ms > 0.0, "{line}");
            let want = 455.0 / 30.0 / (ms / 1000.0);
            // both printed rounded: the factor to a whole number, the time to 0.01 ms
            assert!((factor - want).abs() <= 0.5 + want * 0.01 / ms, "{line}: {factor} vs {want}");
        }
        let per_frame: f64 = line.split_whitespace().last().unwrap().parse().unwrap();
        assert!((per_frame - cells[2].0 * 1000.0 / 455.0).abs() <= 0.05 + per_frame * 0.01, "{line}");
    }
    let out = run(&["bench", "--take", "no_such_take.bvh"]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(stderr.contains("no_such_take.bvh"), "{stderr}");
}
