//! Kinds across a library (issue 40): a game studio's 18 takes (six motions in three styles)
//! and the four labelled CMU takes, each segmented with the defaults and grouped together as
//! `batch` + `kinds` do; scored against what the takes are (adjusted Rand index and purity),
//! by pose (the default) and by locomotion (`kinds --by-locomotion`).

mod common;

use bevy_mocap_seg::analysis::{AnalysisOptions, analyze};
use bevy_mocap_seg::kinds::adjusted_rand_index;
use bevy_mocap_seg::library::{Library, Take};
use bevy_mocap_seg::motion::{LoadOptions, load};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

fn library(root: &Path, files: &[(PathBuf, LoadOptions)]) -> Library {
    let opts = AnalysisOptions::default();
    let mut lib = Library::new(root.to_path_buf(), format!("{opts:?}"));
    for (f, o) in files {
        let clip = load(f, o).unwrap();
        lib.takes.push(Take::from_analysis(f.display().to_string(), &analyze(&clip, &opts).unwrap()).unwrap());
    }
    lib
}

/// The library's kinds, with the locomotion classes (`true`) or as before them.
fn kinds(lib: &Library, locomotion: bool) -> Vec<usize> {
    let mut l = lib.clone();
    assert!(l.group_as(AnalysisOptions::default().kinds.factor, locomotion));
    l.kinds.unwrap().kind
}

fn ids(names: &[String]) -> Vec<usize> {
    let mut seen: HashMap<&str, usize> = HashMap::new();
    names
        .iter()
        .map(|n| {
            let k = seen.len();
            *seen.entry(n).or_insert(k)
        })
        .collect()
}

/// The share of items whose kind's most common truth is theirs.
fn purity(kind: &[usize], truth: &[usize]) -> f64 {
    let mut count: HashMap<(usize, usize), usize> = HashMap::new();
    kind.iter().zip(truth).for_each(|(&k, &t)| *count.entry((k, t)).or_default() += 1);
    let mut best: HashMap<usize, usize> = HashMap::new();
    count.iter().for_each(|(&(k, _), &n)| {
        let b = best.entry(k).or_default();
        *b = (*b).max(n);
    });
    best.values().sum::<usize>() as f64 / kind.len() as f64
}

/// Each take's kind (the one covering most of its time) against its motion.
fn file_level(lib: &Library, kind: &[usize]) -> (Vec<usize>, Vec<usize>) {
    let mut at = 0;
    let (mut main, mut truth) = (Vec::new(), Vec::new());
    for t in &lib.takes {
        let mut time: HashMap<usize, f64> = HashMap::new();
        for e in &t.segments {
            *time.entry(kind[at]).or_default() += e.end_time - e.start_time;
            at += 1;
        }
        main.push(*time.iter().max_by(|a, b| a.1.total_cmp(b.1)).unwrap().0);
        let stem = Path::new(&t.file).file_stem().unwrap().to_string_lossy().to_string();
        truth.push(stem.trim_start_matches("dataset-2_").rsplitn(3, '_').last().unwrap().to_string());
    }
    (main, ids(&truth))
}

#[test]
fn a_studio_library_by_locomotion_has_a_kind_per_locomotion_whatever_the_style() {
    let Some(data) = common::shared_data("a_studio_library_has_a_kind_per_motion") else { return };
    let mut files: Vec<PathBuf> = std::fs::read_dir(data.join("bandai2")).unwrap().map(|e| e.unwrap().path()).collect();
    files.retain(|p| p.extension().is_some_and(|e| e == "bvh"));
    files.sort();
    let lib =
        library(&data.join("bandai2"), &files.iter().map(|f| (f.clone(), LoadOptions::default())).collect::<Vec<_>>());
    let mut report = Vec::new();
    for with in [false, true] {
        let k = kinds(&lib, with);
        let (main, truth) = file_level(&lib, &k);
        let n = k.iter().max().unwrap() + 1;
        let (ari, pur) = (adjusted_rand_index(&main, &truth), purity(&main, &truth));
        report.push(format!("locomotion {with}: {n} kinds, file-level ARI {ari:.3}, purity {pur:.3}"));
        if with {
            println!("{}", report.join("\n"));
            assert!(n <= 12, "{n} kinds");
            assert!(ari >= 0.8, "file-level ARI {ari:.3}");
            // the three styles of every motion share a kind; no two motions do
            for (a, b) in truth.iter().zip(&main) {
                let same: Vec<usize> = truth.iter().zip(&main).filter(|(t, _)| *t == a).map(|(_, m)| *m).collect();
                let name = &lib.takes[truth.iter().position(|t| t == a).unwrap()].file;
                assert!(same.iter().all(|m| m == b), "{name}: {same:?}");
                assert!(!truth.iter().zip(&main).any(|(t, m)| t != a && m == b), "{name} shares its kind");
            }
        }
    }
}

/// On the labelled CMU takes grouped together, each segment's kind against the action the
/// labels give at its middle: the default grouping as good as it was (the locomotion classes
/// are worse there: people punch and kick while they walk).
#[test]
fn the_cmu_takes_kinds_by_pose_and_by_locomotion() {
    let Some(data) = common::shared_data("the_cmu_takes_kinds_are_no_worse") else { return };
    let asf = LoadOptions { skeleton: Some(data.join("cmu/86.asf")), ..Default::default() };
    let takes = common::labelled_takes(&data);
    let lib = library(&data, &takes.iter().map(|(f, _)| (f.clone(), asf.clone())).collect::<Vec<_>>());
    let mut actions = Vec::new();
    for ((_, truth), t) in takes.iter().zip(&lib.takes) {
        for e in &t.segments {
            let mid = (e.start_time + e.end_time) / 2.0;
            let k = truth.boundaries.iter().filter(|&&b| b <= mid).count();
            actions.push(truth.actions.get(k).cloned().unwrap_or_default());
        }
    }
    let truth = ids(&actions);
    let (before, after) = (kinds(&lib, false), kinds(&lib, true));
    let score = |k: &[usize]| (adjusted_rand_index(k, &truth), purity(k, &truth), k.iter().max().unwrap() + 1);
    let (b, a) = (score(&before), score(&after));
    println!(
        "CMU segments: before ARI {:.3} purity {:.3} ({} kinds); with locomotion ARI {:.3} purity {:.3} ({} kinds)",
        b.0, b.1, b.2, a.0, a.1, a.2
    );
    // the default (by pose): the figures the library had before locomotion existed
    assert!(b.0 >= 0.45 && b.1 >= 0.9, "{b:?}");
    assert!(a.0 < b.0, "by locomotion the punches while walking are walks: {a:?}");
}

/// `batch` then `find --where` and `library coverage` on the studio's takes: the filters give
/// the takes their names say, the coverage counts the walks and runs and lists what is
/// missing (no backward walk here), and its picture has a dot of each gait's colour.
#[test]
fn find_where_and_coverage_read_the_locomotion() {
    let Some(data) = common::shared_data("find_where_and_coverage_read_the_locomotion") else { return };
    let dir = std::env::temp_dir().join(format!("mocap-seg-coverage-{}", std::process::id()));
    let lib = dir.join("lib");
    let o = common::run(&["batch", data.join("bandai2").to_str().unwrap(), "--out", lib.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let find = |filter: &str| -> Vec<serde_json::Value> {
        let o = common::run(&["find", "--in", lib.to_str().unwrap(), "--where", filter, "--json"]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        v["results"].as_array().unwrap().clone()
    };
    let runs = find("gait=run");
    assert!(runs.len() >= 3 && runs.iter().all(|r| r["file"].as_str().unwrap().contains("_run_")), "{runs:?}");
    let right = find("gait=walk,tag=turn-right");
    assert!(
        !right.is_empty() && right.iter().all(|r| r["file"].as_str().unwrap().contains("walk-turn-right")),
        "{right:?}"
    );
    let left = find("gait=walk,turn>20,duration>1");
    assert!(
        !left.is_empty() && left.iter().all(|r| r["file"].as_str().unwrap().contains("walk-turn-left")),
        "{left:?}"
    );
    assert!(find("gait=walk,travel>135").is_empty(), "no backward walk");
    let still = find("gait=still,duration>1");
    assert!(
        still.iter().all(|r| ["wave", "raise"].iter().any(|g| r["file"].as_str().unwrap().contains(g))),
        "{still:?}"
    );
    // a bad filter: one line naming the key
    let o = common::run(&["find", "--in", lib.to_str().unwrap(), "--where", "pace>1"]);
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("no key `pace`"));
    // the coverage, and its picture
    let png = dir.join("coverage.png");
    let o = common::run(&["library", "coverage", lib.to_str().unwrap(), "--json", "--plot", png.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let c: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let cell = |g: &str, w: &str, t: &str| {
        c["cells"].as_array().unwrap().iter().find(|x| x["gait"] == g && x["way"] == w && x["turn"] == t).unwrap()["segments"]
            .as_u64()
            .unwrap()
    };
    assert!(cell("walk", "forward", "straight") >= 3 && cell("run", "forward", "straight") >= 3, "{c}");
    let missing: Vec<&str> = c["missing"].as_array().unwrap().iter().map(|m| m.as_str().unwrap()).collect();
    assert!(missing.contains(&"walk backward straight") && !missing.contains(&"walk forward straight"), "{missing:?}");
    let (_, _, pixels) = common::read_png(&png);
    for colour in [[31u8, 119, 180], [214, 39, 40], [130, 130, 130]] {
        assert!(pixels.iter().filter(|p| **p == colour).count() > 50, "no dot of {colour:?}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
