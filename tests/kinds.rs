//! Segment kinds on the labelled takes: kinds against the labelled actions, frame by frame
//! (adjusted Rand index), with the true boundaries and with the project's own. With the
//! default factor 1.0 the true boundaries give a mean ARI of 0.972 and the project's own
//! 0.876; factors from 0.8 to 1.2 give at least 0.97 with the true boundaries (0.6 splits
//! 86_01's walks, 1.5 merges three actions of 86_09).

mod common;

use bevy_mocap_seg::analysis::{AnalysisOptions, analyze, feature_frames, prepare};
use bevy_mocap_seg::eval::kinds::{action_ids, label_spans, per_frame, spans};
use bevy_mocap_seg::eval::labels::read_labels;
use bevy_mocap_seg::kinds::{KindOptions, adjusted_rand_index, kinds};
use bevy_mocap_seg::motion::{LoadOptions, load};
use std::path::Path;

#[test]
fn kinds_agree_with_the_labelled_actions() {
    let Some(data) = common::shared_data("kinds_agree_with_labels") else { return };
    let load_opts = LoadOptions { skeleton: Some(data.join("cmu/86.asf")), ..Default::default() };
    let opts = AnalysisOptions::default();
    let (mut true_ari, mut own_ari) = (Vec::new(), Vec::new());
    for (file, truth) in common::labelled_takes(&data) {
        let clip = load(&file, &load_opts).unwrap();
        let p = prepare(&clip, None, opts.fps).unwrap();
        let (features, dim) = feature_frames(&p.clip, &opts).unwrap();
        let frames = features.len() / dim;
        // the labelled actions, numbered by name
        let (_, actions) = action_ids(&truth);
        let true_spans = label_spans(&truth, opts.fps, frames);
        assert_eq!(true_spans.len(), actions.len(), "{}", truth.take);
        let truth_frames = per_frame(&true_spans, &actions);
        // kinds of the true segments
        let ko_opts = KindOptions::default();
        let k = kinds(&features, dim, &true_spans, ko_opts).unwrap();
        let ari = adjusted_rand_index(&per_frame(&true_spans, &k.kind), &truth_frames);
        // kinds of the project's own segments
        let a = analyze(&clip, &opts).unwrap();
        let own: Vec<usize> = a.levels[0].boundaries.iter().map(|b| b.frame).collect();
        let own_spans = spans(&own, frames);
        let ko = kinds(&features, dim, &own_spans, ko_opts).unwrap();
        let own = adjusted_rand_index(&per_frame(&own_spans, &ko.kind), &truth_frames);
        eprintln!(
            "{}: actions {:?}, kinds (true boundaries) {:?} ARI {ari:.3}; own boundaries kinds {:?} ARI {own:.3}",
            truth.take, actions, k.kind, ko.kind
        );
        if truth.take == "86_01" {
            // walk occurs three times, punch twice: each one kind
            assert_eq!(k.kind[0], k.kind[2]);
            assert_eq!(k.kind[0], k.kind[4]);
            assert_eq!(k.kind[3], k.kind[6]);
        }
        true_ari.push(ari);
        own_ari.push(own);
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    eprintln!("mean ARI: true boundaries {:.3}, own boundaries {:.3}", mean(&true_ari), mean(&own_ari));
    assert!(mean(&true_ari) >= 0.7, "mean ARI with the true boundaries {:.3}", mean(&true_ari));
}

/// `mocap-seg segment` gives each segment its kind: on the bundled 86_01 the segments in the
/// three labelled walks share one kind that no other action has.
#[test]
fn the_json_gives_each_segment_its_kind() {
    let Some(data) = common::shared_data("json_kinds") else { return };
    let zhou = read_labels(&data.join("cmu/labels_86_zhou.txt"), None, 10.0).unwrap();
    let truth = zhou.iter().find(|t| t.take == "86_01").unwrap();
    let out = common::run(&["segment", "assets/86_01.amc"]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let mut walk_kinds = Vec::new();
    let mut other_kinds = Vec::new();
    for s in v["segments"].as_array().unwrap() {
        let mid = (s["start_time"].as_f64().unwrap() + s["end_time"].as_f64().unwrap()) / 2.0;
        let action = &truth.actions[truth.boundaries.iter().filter(|&&b| b <= mid).count()];
        let kind = s["kind"].as_u64().expect("a kind per segment");
        if action == "walk" { walk_kinds.push(kind) } else { other_kinds.push(kind) }
    }
    assert!(walk_kinds.len() >= 3, "{walk_kinds:?}");
    assert!(walk_kinds.iter().all(|&k| k == walk_kinds[0]), "walks: {walk_kinds:?}");
    assert!(!other_kinds.contains(&walk_kinds[0]), "walk kind {} among {other_kinds:?}", walk_kinds[0]);
}

/// `mocap-seg eval` reports the kind agreement when the labels name actions, the same
/// figures as computed here.
#[test]
fn eval_reports_the_kind_agreement() {
    let Some(data) = common::shared_data("eval_kinds") else { return };
    let cmu = data.join("cmu");
    let out = common::run(&[
        "eval",
        cmu.to_str().unwrap(),
        "--labels",
        cmu.join("labels_86_zhou.txt").to_str().unwrap(),
        "--skeleton",
        cmu.join("86.asf").to_str().unwrap(),
        "--json",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let m = &v["kinds_mean"];
    assert_eq!(m["takes"], 4);
    assert!(m["ari_true_boundaries"].as_f64().unwrap() >= 0.7, "{m}");
    let t = v["takes"].as_array().unwrap().iter().find(|t| t["take"] == "86_01").unwrap();
    assert_eq!(t["kinds"]["ari_true_boundaries"], 1.0, "{t}");
    // the kinds of 86_01's true segments are its actions exactly: NMI 1 too
    assert!((t["kinds"]["nmi_true_boundaries"].as_f64().unwrap() - 1.0).abs() < 1e-9, "{t}");
    let nmi = m["nmi_own_boundaries"].as_f64().unwrap();
    assert!(nmi > 0.0 && nmi <= 1.0, "{m}");
    // every labelled action of 86_01 has most of its frames in one kind
    for pair in t["kinds"]["majority_share"].as_array().unwrap() {
        assert!(pair[1].as_f64().unwrap() > 0.8, "{pair}");
    }
}

/// The palette entries of the segment bands along one row of a plot, left to right (band
/// tints: 28 % of the colour over white; other pixels - curve, grid, boundaries - skipped).
fn band_sequence(png: &Path, row_fraction: f64) -> Vec<usize> {
    let (w, h, px) = common::read_png(png);
    let y = (h as f64 * row_fraction) as usize;
    let tint = |c: [u8; 3]| c.map(|v| (0.28 * v as f64 + 0.72 * 255.0).round() as i32);
    let pal = bevy_mocap_seg::palette::PALETTE;
    let mut seq: Vec<usize> = Vec::new();
    for x in 0..w {
        let p = px[y * w + x];
        let hit = (0..pal.len()).find(|&k| {
            let t = tint(pal[k]);
            (0..3).all(|i| (t[i] - p[i] as i32).abs() <= 3)
        });
        if let Some(k) = hit
            && seq.last() != Some(&k)
        {
            seq.push(k);
        }
    }
    seq
}

/// `plot --color-by kind`: the bands follow the kinds (the walks share a colour), where by
/// default each segment has its own.
#[test]
fn the_plot_colours_bands_by_kind() {
    let dir = std::env::temp_dir().join(format!("mocap-seg-plot-kinds-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (a, b) = (dir.join("kind.png"), dir.join("segment.png"));
    for (png, by) in [(&a, "kind"), (&b, "segment")] {
        let out = common::run(&["plot", "assets/86_01.amc", "-o", png.to_str().unwrap(), "--color-by", by]);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    }
    let seg = common::run(&["segment", "assets/86_01.amc"]);
    let v: serde_json::Value = serde_json::from_slice(&seg.stdout).unwrap();
    let kinds: Vec<usize> =
        v["segments"].as_array().unwrap().iter().map(|s| s["kind"].as_u64().unwrap() as usize).collect();
    // a row low in the panel, under most of the curve
    assert_eq!(band_sequence(&a, 0.8), kinds);
    assert_eq!(band_sequence(&b, 0.8), (0..kinds.len()).collect::<Vec<_>>());
    assert!(kinds.len() > kinds.iter().max().unwrap() + 1, "a kind repeats: {kinds:?}");
    // the legend under the title: a swatch of each kind's full colour, and of no other
    let legend = |png: &Path| -> Vec<usize> {
        let (w, _, px) = common::read_png(png);
        let pal = bevy_mocap_seg::palette::PALETTE;
        (0..pal.len()).filter(|&k| px[40 * w..90 * w].contains(&pal[k])).collect()
    };
    let n_kinds = kinds.iter().max().unwrap() + 1;
    assert_eq!(legend(&a), (0..n_kinds).collect::<Vec<_>>());
    assert!(legend(&b).is_empty(), "no legend when colouring by segment");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `mocap-seg kinds` across two takes: the walks of both (three in 86_01, two in 86_09) are
/// one kind, which no other labelled action has.
#[test]
fn kinds_across_takes_gather_every_walk() {
    let Some(data) = common::shared_data("kinds_across_takes") else { return };
    let cmu = data.join("cmu");
    let zhou = read_labels(&cmu.join("labels_86_zhou.txt"), None, 10.0).unwrap();
    let out = common::run(&[
        "kinds",
        cmu.join("86_01.amc").to_str().unwrap(),
        cmu.join("86_09.amc").to_str().unwrap(),
        "--skeleton",
        cmu.join("86.asf").to_str().unwrap(),
        "--json",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let mut walk_kinds = Vec::new();
    let mut other_kinds = Vec::new();
    for k in v["kinds"].as_array().unwrap() {
        for s in k["segments"].as_array().unwrap() {
            let file = s["file"].as_str().unwrap();
            let take = if file.ends_with("86_01.amc") { "86_01" } else { "86_09" };
            let truth = zhou.iter().find(|t| t.take == take).unwrap();
            let mid = (s["start_time"].as_f64().unwrap() + s["end_time"].as_f64().unwrap()) / 2.0;
            let action = &truth.actions[truth.boundaries.iter().filter(|&&b| b <= mid).count()];
            if action == "walk" { &mut walk_kinds } else { &mut other_kinds }.push(k["kind"].as_u64().unwrap());
        }
    }
    assert_eq!(walk_kinds.len(), 5, "{walk_kinds:?}");
    assert!(walk_kinds.iter().all(|&k| k == walk_kinds[0]), "walks: {walk_kinds:?}");
    assert!(!other_kinds.contains(&walk_kinds[0]), "walk kind among {other_kinds:?}");
    // each kind names a representative among its segments
    for k in v["kinds"].as_array().unwrap() {
        assert!(k["segments"].as_array().unwrap().contains(&k["representative"]), "{k}");
    }
}

/// `mocap-seg find`: for every segment of 86_01 and 86_09 that lies in a labelled action
/// occurring more than once across the two takes (walk, punch), the other occurrences of that
/// action come first.
#[test]
fn find_returns_the_other_occurrences_of_an_action_first() {
    let Some(data) = common::shared_data("find_occurrences") else { return };
    let cmu = data.join("cmu");
    let zhou = read_labels(&cmu.join("labels_86_zhou.txt"), None, 10.0).unwrap();
    let action_of = |file: &str, start: f64, end: f64| -> String {
        let take = if file.ends_with("86_01.amc") { "86_01" } else { "86_09" };
        let truth = zhou.iter().find(|t| t.take == take).unwrap();
        let mid = (start + end) / 2.0;
        truth.actions[truth.boundaries.iter().filter(|&&b| b <= mid).count()].clone()
    };
    let files = [cmu.join("86_01.amc"), cmu.join("86_09.amc")];
    let asf = cmu.join("86.asf");
    let find = |file: &Path, segment: usize| -> serde_json::Value {
        let mut args = vec!["find".to_string(), file.display().to_string(), "--segment".into(), segment.to_string()];
        args.push("--in".into());
        args.extend(files.iter().map(|f| f.display().to_string()));
        args.extend(["--skeleton".into(), asf.display().to_string(), "--json".into(), "--top".into(), "50".into()]);
        let out = common::run(&args.iter().map(String::as_str).collect::<Vec<_>>());
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        serde_json::from_slice(&out.stdout).unwrap()
    };
    let mut checked = 0;
    for file in &files {
        // the file's own segments: the query and the others of its file among the results
        let first = find(file, 0);
        let same_file = first["results"].as_array().unwrap().iter().filter(|r| r["file"].as_str() == file.to_str());
        let n_here = 1 + same_file.count();
        for seg in 0..n_here {
            let v = find(file, seg);
            let q = &v["query"];
            let want = action_of(
                q["file"].as_str().unwrap(),
                q["start_time"].as_f64().unwrap(),
                q["end_time"].as_f64().unwrap(),
            );
            let got: Vec<String> = v["results"]
                .as_array()
                .unwrap()
                .iter()
                .map(|r| {
                    action_of(
                        r["file"].as_str().unwrap(),
                        r["start_time"].as_f64().unwrap(),
                        r["end_time"].as_f64().unwrap(),
                    )
                })
                .collect();
            let others = got.iter().filter(|a| **a == want).count();
            if others == 0 || !["walk", "punch"].contains(&want.as_str()) {
                continue;
            }
            assert!(got[..others].iter().all(|a| *a == want), "{want} at {q}: {got:?}");
            checked += 1;
        }
    }
    assert!(checked >= 7, "only {checked} queries checked");
}

/// `batch` writes the library index; `kinds` and `find` read it (the same kinds as from the
/// files themselves); a later run keeps the up-to-date takes' descriptors and adds a new take;
/// a damaged index is refused with a message naming it.
#[test]
fn batch_builds_a_library_that_later_runs_extend() {
    let Some(data) = common::shared_data("batch_library") else { return };
    let cmu = data.join("cmu");
    let dir = std::env::temp_dir().join(format!("mocap-seg-library-{}", std::process::id()));
    let (input, out) = (dir.join("takes"), dir.join("results"));
    std::fs::create_dir_all(&input).unwrap();
    for f in ["86_01.amc", "86_09.amc", "86.asf"] {
        std::fs::copy(cmu.join(f), input.join(f)).unwrap();
    }
    let batch = || {
        let o = common::run(&["batch", input.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stderr).to_string()
    };
    let kinds_json = |paths: &[&Path]| -> serde_json::Value {
        let mut args = vec!["kinds".to_string()];
        args.extend(paths.iter().map(|p| p.display().to_string()));
        args.push("--json".into());
        let o = common::run(&args.iter().map(String::as_str).collect::<Vec<_>>());
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        serde_json::from_slice(&o.stdout).unwrap()
    };
    // (file name, segment) -> kind
    let by_segment = |v: &serde_json::Value| -> Vec<(String, u64, u64)> {
        let mut out = Vec::new();
        for k in v["kinds"].as_array().unwrap() {
            for s in k["segments"].as_array().unwrap() {
                let name = Path::new(s["file"].as_str().unwrap()).file_name().unwrap().to_string_lossy().to_string();
                out.push((name, s["segment"].as_u64().unwrap(), k["kind"].as_u64().unwrap()));
            }
        }
        out.sort();
        out
    };
    let log = batch();
    assert!(log.contains("library: ") && log.contains("2 files in"), "{log}");
    let from_library = kinds_json(&[&out]);
    let from_files = kinds_json(&[&input.join("86_01.amc"), &input.join("86_09.amc")]);
    assert_eq!(by_segment(&from_library), by_segment(&from_files));
    let descriptors = std::fs::read(out.join("library.f32")).unwrap();
    // a new take: the up-to-date ones are not segmented again, their descriptors kept
    std::fs::copy(cmu.join("86_01.amc"), input.join("86_01b.amc")).unwrap();
    let log = batch();
    assert!(log.contains("1 segmented, 2 up to date"), "{log}");
    let index: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("library.json")).unwrap()).unwrap();
    let takes: Vec<&str> = index["takes"].as_array().unwrap().iter().map(|t| t["file"].as_str().unwrap()).collect();
    assert_eq!(takes, ["86_01.amc", "86_01b.amc", "86_09.amc"]);
    let now = std::fs::read(out.join("library.f32")).unwrap();
    // the copy's descriptors are 86_01's, so the new file holds 86_01's bytes twice
    let per_take: Vec<usize> =
        index["takes"].as_array().unwrap().iter().map(|t| t["segments"].as_array().unwrap().len()).collect();
    assert_eq!(per_take[0], per_take[1]);
    let first = &descriptors[8..];
    assert!(now[8..].starts_with(&first[..first.len() * per_take[0] / (per_take[0] + per_take[2])]));
    let k = by_segment(&kinds_json(&[&out]));
    let kind_of = |name: &str| k.iter().filter(|x| x.0 == name).map(|x| x.2).collect::<Vec<_>>();
    assert_eq!(kind_of("86_01.amc"), kind_of("86_01b.amc"));
    // find in the library: a segment of the copy finds its twin in 86_01 at distance 0
    let o = common::run(&[
        "find",
        input.join("86_01b.amc").to_str().unwrap(),
        "--segment",
        "2",
        "--in",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let top = &v["results"][0];
    assert!(top["file"].as_str().unwrap().ends_with("86_01.amc") && top["segment"] == 2, "{top}");
    assert!(top["distance"].as_f64().unwrap() < 1e-9, "{top}");
    // a damaged index: a one-line error naming it; batch rebuilds it
    std::fs::write(out.join("library.json"), "{\"format\": \"mocap-seg library\"").unwrap();
    let o = common::run(&["kinds", out.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("library.json") && err.trim().lines().count() == 1, "{err}");
    let log = batch();
    assert!(log.contains("rebuilt") && log.contains("3 segmented"), "{log}");
    assert!(!kinds_json(&[&out])["kinds"].as_array().unwrap().is_empty());
    std::fs::remove_dir_all(&dir).unwrap();
}
