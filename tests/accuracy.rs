//! The default method: its accuracy on the labelled takes, its invariances, live = whole
//! clip, and `mocap-seg eval` on every label format with hand-computed scores.

mod common;

use bevy_mocap_seg::analysis::live::LiveAnalyzer;
use bevy_mocap_seg::analysis::{AnalysisOptions, analyze, prepare};
use bevy_mocap_seg::eval::{self, DEFAULT_TOLERANCES};
use bevy_mocap_seg::motion::{Clip, LoadOptions, load};
use bevy_mocap_seg::segment::{Mode, SegmentOptions};
use common::run;
use serde_json::Value;
use std::path::PathBuf;

fn bundled() -> Clip {
    load(&common::asset("86_01.amc"), &LoadOptions::default()).unwrap()
}

fn frames(a: &bevy_mocap_seg::analysis::Analysis) -> Vec<usize> {
    a.levels[0].boundaries.iter().map(|b| b.frame).collect()
}

fn window(s: f64) -> AnalysisOptions {
    AnalysisOptions { levels: vec![SegmentOptions::window_seconds(s)], ..Default::default() }
}

#[test]
fn the_defaults_agree_with_the_labels() {
    let Some(data) = common::shared_data("defaults_agree_with_labels") else { return };
    let load_opts = LoadOptions { skeleton: Some(data.join("cmu/86.asf")), ..Default::default() };
    let mut all = Vec::new();
    for (file, truth) in common::labelled_takes(&data) {
        let clip = load(&file, &load_opts).unwrap();
        let a = analyze(&clip, &AnalysisOptions::default()).unwrap();
        let predicted: Vec<f64> = a.levels[0].boundaries.iter().map(|b| b.time).collect();
        let s = eval::score(&predicted, &truth.boundaries, truth.duration.unwrap(), &DEFAULT_TOLERANCES);
        eprintln!("{}: F1@1 {:.3} covering {:.3}", truth.take, s.matches[1].f1, s.covering);
        all.push(s);
    }
    let m = eval::mean(&all).unwrap();
    assert!(m.matches[1].f1 >= 0.90, "mean F1@1s {:.3}", m.matches[1].f1);
    assert!(m.covering >= 0.85, "mean covering {:.3}", m.covering);
    // the paper's method on the same takes, for contrast: far more boundaries than labels
    let mut paper = Vec::new();
    for (file, truth) in common::labelled_takes(&data) {
        let a = analyze(&load(&file, &load_opts).unwrap(), &AnalysisOptions::paper()).unwrap();
        let p: Vec<f64> = a.levels[0].boundaries.iter().map(|b| b.time).collect();
        paper.push(eval::score(&p, &truth.boundaries, truth.duration.unwrap(), &DEFAULT_TOLERANCES));
    }
    let pm = eval::mean(&paper).unwrap();
    assert!(pm.predicted_per_take > 2.0 * m.predicted_per_take, "{pm:?}");
    assert!(pm.matches[1].f1 < m.matches[1].f1);
}

/// Mean (F1 at 1 s, covering) of `opts` over every 15-40 s crop (every 5 s) of the labelled
/// takes, and the number of crops.
fn on_crops(data: &std::path::Path, opts: &AnalysisOptions) -> (f64, f64, usize) {
    use bevy_mocap_seg::eval::crops::{crop_spans, crop_truth};
    let load_opts = LoadOptions { skeleton: Some(data.join("cmu/86.asf")), ..Default::default() };
    let mut all = Vec::new();
    for (file, truth) in common::labelled_takes(data) {
        let clip = load(&file, &load_opts).unwrap();
        let duration = truth.duration.unwrap().min(clip.data_seconds());
        for (start, end) in crop_spans(duration, "15:40:5".parse().unwrap()).unwrap() {
            let t = crop_truth(&truth, start, end);
            let crop = clip.frames_in((start * clip.fps).round() as usize..(end * clip.fps).round() as usize);
            let a = analyze(&crop, opts).unwrap();
            let p: Vec<f64> = a.levels[0].boundaries.iter().map(|b| b.time).collect();
            all.push(eval::score(&p, &t.boundaries, t.duration.unwrap(), &DEFAULT_TOLERANCES));
        }
    }
    let m = eval::mean(&all).unwrap();
    (m.matches[1].f1, m.covering, all.len())
}

#[test]
fn the_defaults_beat_every_fixed_window_on_crops() {
    let Some(data) = common::shared_data("defaults_on_crops") else { return };
    let (f1, covering, n) = on_crops(&data, &AnalysisOptions::default());
    eprintln!("defaults on {n} crops: F1@1 {f1:.3} covering {covering:.3}");
    // 15 crops each of 86_01, 86_09 and 14_14 (38.2, 39.95 and 38.8 s), 3 of 13_30 (20.6 s)
    assert_eq!(n, 48);
    assert!(f1 >= 0.82 && covering >= 0.85, "F1@1 {f1:.3} covering {covering:.3}");
    // every window that fits a 15 s crop, by the mean of the two figures
    for w in [4.0, 5.0, 6.3, 8.0, 10.0, 12.6] {
        let (wf, wc, _) = on_crops(&data, &window(w));
        eprintln!("window {w}: F1@1 {wf:.3} covering {wc:.3}");
        assert!(f1 + covering >= wf + wc, "window {w}: {wf:.3} {wc:.3} against {f1:.3} {covering:.3}");
    }
}

#[test]
fn recording_1_gets_the_authors_boundaries_at_their_granularity() {
    let Some(data) = common::shared_data("authors_boundaries_of_recording_1") else { return };
    let clip = load(&data.join("mendoza/man_heaven_six.tsv"), &LoadOptions::default()).unwrap();
    // the boundaries the author chose for this recording (setting 1a of the paper, a 4.8 s
    // kernel): moves of 1.2 to 2.8 s between rests
    let authors = [12.5, 13.7, 15.0, 17.8, 33.9, 36.4];
    let times = |a: &bevy_mocap_seg::analysis::Analysis| -> Vec<f64> {
        a.levels[0].boundaries.iter().map(|b| b.time).collect()
    };
    // at that granularity (a 4 s window) all six within 1 s, with at most three others
    let got = times(&analyze(&clip, &window(4.0)).unwrap());
    assert_eq!(eval::match_pairs(&got, &authors, 1.0).len(), 6, "found {got:?}");
    assert!(got.len() <= 6 + 3, "at most three others: {got:?}");
    // the defaults keep segments of at least 3 s, so of boundaries closer than that they can
    // give only one: each of the author's boundaries is found, or lies within 3 s of a found
    // one that is, and there are at most three others
    let a = analyze(&clip, &AnalysisOptions::default()).unwrap();
    let min_gap = a.levels[0].peaks.unwrap().gap as f64 / a.fps;
    assert!((min_gap - 3.0).abs() < 1e-9);
    let got = times(&a);
    let pairs = eval::match_pairs(&got, &authors, 1.0);
    let found: Vec<f64> = pairs.iter().map(|&(_, j)| authors[j]).collect();
    for t in authors {
        assert!(found.iter().any(|f| (f - t).abs() < min_gap), "{t} neither found nor masked: {got:?}");
    }
    assert!(found.len() >= 3 && got.len() <= pairs.len() + 3, "found {got:?}");
}

#[test]
fn live_equals_the_whole_clip_in_online_mode() {
    let short = load(&common::asset("test_mocapbank.bvh"), &LoadOptions::default()).unwrap();
    let mut averaged = window(4.0);
    averaged.body.window = 0.5;
    let paper = AnalysisOptions { levels: window(4.0).levels, ..AnalysisOptions::paper() };
    // both bundled clips with the defaults (the automatic window's octave; the short clip's
    // central window is cut to half of it, and the stream is given the file's)
    let runs = [
        (bundled(), window(4.0)),
        (bundled(), averaged),
        (bundled(), paper),
        (bundled(), AnalysisOptions::default()),
        (short, AnalysisOptions::default()),
    ];
    for (clip, opts) in runs {
        let online = AnalysisOptions { mode: Mode::Online, ..opts.clone() };
        let whole = analyze(&clip, &online).unwrap();
        let prep = prepare(&clip, None, opts.fps).unwrap();
        let params = vec![whole.levels[0].params];
        let want: Vec<(usize, f64)> = whole.levels[0].boundaries.iter().map(|b| (b.frame, b.novelty)).collect();
        // frame by frame, and in blocks of 4 (the first one short by 3): the same boundaries
        // with the very same novelty
        let mut by_block = Vec::new();
        for (block, phase) in [(1, 0), (4, 3)] {
            let mut live =
                LiveAnalyzer::new(&opts, &params, prep.clip.points(), Some(prep.clip.parents.clone())).unwrap();
            live.set_block(block, phase);
            let mut got = Vec::new();
            for f in 0..prep.clip.frames {
                got.extend(live.push(prep.clip.frame(f)).iter().map(|b| (b.frame, b.novelty)));
            }
            got.extend(live.finish().iter().map(|b| (b.frame, b.novelty)));
            by_block.push(got);
        }
        assert_eq!(by_block[0], by_block[1], "{:?}: blocks", opts.features);
        let frames = |v: &[(usize, f64)]| v.iter().map(|b| b.0).collect::<Vec<_>>();
        let got = by_block.remove(0);
        assert!(!want.is_empty());
        // the same boundaries; the novelty at them equal up to rounding (the whole clip's
        // novelty is summed as matrix products, the stream's frame by frame)
        assert_eq!(frames(&got), frames(&want), "{:?}", opts.features);
        for (g, w) in got.iter().zip(&want) {
            assert!((g.1 - w.1).abs() <= 1e-12 * w.1.abs(), "{:?} at {}: {} vs {}", opts.features, g.0, g.1, w.1);
        }
    }
}

#[test]
fn online_equals_offline_on_the_interior_with_the_defaults() {
    let clip = bundled();
    for w in [4.0, 8.0] {
        let off = analyze(&clip, &window(w)).unwrap();
        let on = analyze(&clip, &AnalysisOptions { mode: Mode::Online, ..window(w) }).unwrap();
        let p = off.levels[0].params;
        // where the padding of the two modes no longer reaches: a window from the start (the
        // running mean's warm-up) plus the decision's reach, half a window from the end
        let lo = 2 * p.n_nov;
        let hi = off.frames - p.n_nov;
        let inner = |a: &bevy_mocap_seg::analysis::Analysis| -> Vec<usize> {
            frames(a).into_iter().filter(|&f| f >= lo && f < hi).collect()
        };
        assert!(!inner(&off).is_empty());
        assert_eq!(inner(&on), inner(&off), "window {w}");
    }
}

#[test]
fn body_features_ignore_where_the_take_happens_and_which_way_it_faces() {
    let clip = bundled();
    let mut moved = clip.clone();
    let (c, s) = (0.9f64.cos(), 0.9f64.sin());
    for p in moved.positions.chunks_exact_mut(3) {
        // turn about the vertical (Y) axis and walk 3 m away
        let (x, z) = (p[0], p[2]);
        p[0] = c * x + s * z + 3.0;
        p[2] = -s * x + c * z - 1.0;
    }
    for w in [4.0, 8.0] {
        let a = analyze(&clip, &window(w)).unwrap();
        let b = analyze(&moved, &window(w)).unwrap();
        assert_eq!(frames(&a), frames(&b), "window {w}");
    }
    // units do not matter either: metres to millimetres
    let mut mm = clip.clone();
    mm.positions.iter_mut().for_each(|v| *v *= 1000.0);
    assert_eq!(frames(&analyze(&clip, &window(4.0)).unwrap()), frames(&analyze(&mm, &window(4.0)).unwrap()));
}

#[test]
fn a_short_clip_gets_a_window_that_fits() {
    let clip = bundled();
    let mut short = clip.clone();
    let keep = 120 * 3; // 3 s at 120 fps
    short.frames = keep;
    short.positions.truncate(keep * clip.dim());
    let a = analyze(&short, &AnalysisOptions::default()).unwrap();
    let c = a.window_choice.as_ref().unwrap();
    assert!(c.note.as_deref().unwrap().contains("shorter"), "{c:?}");
    assert!(a.levels[0].params.n_nov <= a.frames);
    // the paper's fixed 8 s window refuses it, with the reason
    let e = analyze(&short, &AnalysisOptions::paper()).unwrap_err();
    assert!(e.to_string().contains("longer than the clip"), "{e}");
}

#[test]
fn boundaries_carry_their_scale_and_the_granularities_nest() {
    let mut clips = vec![("86_01 (bundled)".to_string(), bundled())];
    if let Some(data) = common::shared_data("granularities_nest") {
        let o = LoadOptions { skeleton: Some(data.join("cmu/86.asf")), ..Default::default() };
        for take in ["cmu/86_09.amc", "cmu/mocap6/13_30.amc", "cmu/mocap6/14_14.amc", "mendoza/man_heaven_six.tsv"] {
            clips.push((take.to_string(), load(&data.join(take), &o).unwrap()));
        }
    }
    clips.push((
        "test_mocapbank (short)".to_string(),
        load(&common::asset("test_mocapbank.bvh"), &LoadOptions::default()).unwrap(),
    ));
    let at = |f: f64| AnalysisOptions {
        levels: vec![SegmentOptions { window: bevy_mocap_seg::segment::Width::Auto(f), ..Default::default() }],
        ..Default::default()
    };
    let frames_of = |b: &[bevy_mocap_seg::analysis::Boundary]| b.iter().map(|b| b.frame).collect::<Vec<_>>();
    let mut coarse_total = 0;
    for (name, clip) in &clips {
        let a = analyze(clip, &AnalysisOptions::default()).unwrap();
        let level = &a.levels[0];
        let scales = a.window_choice.as_ref().unwrap().scales.clone();
        assert!(scales.windows(2).all(|w| w[0] < w[1]), "{name}: {scales:?}");
        let window = level.params.n_nov as f64 / a.fps;
        // every boundary has a scale, one of the scales, at least the level's own
        for b in &level.nested {
            assert!(scales.iter().any(|s| (s - b.scale).abs() < 1e-9), "{name}: {b:?} {scales:?}");
            assert!((0.0..=1.0).contains(&b.scale_strength), "{name}: {b:?}");
        }
        assert!(level.boundaries.iter().all(|b| b.scale >= window - 1e-9), "{name}");
        assert_eq!(frames_of(&level.boundaries), frames_of(&level.at_scale(window)), "{name}");
        // each coarser set is a subset of each finer one: the frames themselves, not only
        // within a tolerance (a boundary is placed once, at every scale)
        let sets: Vec<Vec<usize>> = scales.iter().map(|&s| frames_of(&level.at_scale(s))).collect();
        for w in sets.windows(2) {
            assert!(w[1].iter().all(|f| w[0].contains(f)), "{name}: {:?} not within {:?}", w[1], w[0]);
        }
        coarse_total += sets.last().unwrap().len();
        // the presets give exactly the selection by scale: coarse and fine are the default
        // analysis's boundaries at their scales, not another analysis
        for (f, s) in [(0.5, scales[0]), (2.0, *scales.last().unwrap())] {
            let other = analyze(clip, &at(f)).unwrap();
            assert_eq!(frames_of(&other.levels[0].boundaries), frames_of(&level.at_scale(s)), "{name} at x{f}");
            assert_eq!(frames_of(&other.levels[0].nested), frames_of(&level.nested), "{name} at x{f}");
        }
    }
    // the coarse scale is not empty on the takes
    assert!(coarse_total >= clips.len(), "{coarse_total} coarse boundaries");
}

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mocap-seg-acc-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn eval_json(args: &[&str]) -> Value {
    let mut a = vec!["eval", "--json"];
    a.extend_from_slice(args);
    let out = run(&a);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap()
}

#[test]
fn eval_scores_every_label_format_by_hand() {
    let d = temp("formats");
    let p = |n: &str| d.join(n).to_string_lossy().to_string();
    // predictions: a segment JSON (30 s analysed) with boundaries 10.4 and 25
    std::fs::write(
        d.join("take_1.json"),
        r#"{"analysis":{"fps":30.0,"frames":900},"boundaries":[{"frame":312,"time":10.4},{"frame":750,"time":25.0}]}"#,
    )
    .unwrap();
    // truth 10 and 20 in a duration of 30 s, in three formats
    std::fs::write(d.join("zhou.txt"), "7 01\nwalk 1100 1200 1300\nrun 2300 2400 2500\njump 3600 3600 3600\n").unwrap();
    let blocks: Vec<String> = (0..300)
        .map(|i| {
            if i < 100 {
                "1"
            } else if i < 200 {
                "2"
            } else {
                "3"
            }
            .into()
        })
        .collect();
    std::fs::write(d.join("take_1_labels.txt"), blocks.join(" ")).unwrap();
    std::fs::write(d.join("times.csv"), "time\n10\n20\n").unwrap();
    // EVALUATION.md's hand-checked case: P = R = F1 = 0.5 at both tolerances, covering 0.700
    let check = |v: &Value| {
        let t = &v["takes"][0]["scores"];
        for m in t["matches"].as_array().unwrap() {
            assert_eq!((f(&m["precision"]), f(&m["recall"]), f(&m["f1"])), (0.5, 0.5, 0.5));
            assert!((f(&m["median_offset"]) - 0.4).abs() < 1e-9);
        }
        let cov = (10.0 * (10.0 / 10.4) + 10.0 * (9.6 / 15.0) + 10.0 * 0.5) / 30.0;
        assert!((f(&t["covering"]) - cov).abs() < 1e-9, "{t}");
    };
    check(&eval_json(&[&p("take_1.json"), "--labels", &p("zhou.txt"), "--take", "7_01"]));
    // the block file beside the input is found by its name (10 labels per second)
    check(&eval_json(&[&p("take_1.json")]));
    check(&eval_json(&[&p("take_1.json"), "--labels", &p("times.csv"), "--take", "times"]));
    // a plain list of predicted times needs the duration from the labels
    std::fs::write(d.join("pred.txt"), "25\n10.4\n").unwrap();
    check(&eval_json(&[&p("pred.txt"), "--labels", &p("take_1_labels.txt"), "--take", "take_1"]));
    // one miss and one extra at the tolerance edge: 20.5 is matched at 0.5 s, 11.1 is not at 1 s
    std::fs::write(d.join("edge.txt"), "11.0625\n20.5\n27\n").unwrap();
    let v = eval_json(&[&p("edge.txt"), "--labels", &p("take_1_labels.txt"), "--take", "take_1"]);
    let m = &v["takes"][0]["scores"]["matches"];
    assert_eq!((m[0]["tp"].as_u64(), m[1]["tp"].as_u64()), (Some(1), Some(1)));
    assert!((f(&m[1]["precision"]) - 1.0 / 3.0).abs() < 1e-12 && (f(&m[1]["recall"]) - 0.5).abs() < 1e-12);
    // no labels for a take: one clear line, exit 2
    let out = run(&["eval", &p("edge.txt"), "--labels", &p("zhou.txt")]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no labels for take 'edge'"));
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn eval_folders_and_sweeps_on_the_labelled_takes() {
    let Some(data) = common::shared_data("eval_folders_and_sweeps") else { return };
    let cmu = data.join("cmu");
    let (c, asf, zhou) = (
        cmu.to_string_lossy().to_string(),
        cmu.join("86.asf").to_string_lossy().to_string(),
        cmu.join("labels_86_zhou.txt").to_string_lossy().to_string(),
    );
    // the folder: four takes with labels (the Zhou file, and the block files beside the takes)
    let v = eval_json(&[&c, "--labels", &zhou, "--skeleton", &asf]);
    let takes: Vec<&str> = v["takes"].as_array().unwrap().iter().map(|t| t["take"].as_str().unwrap()).collect();
    assert_eq!(takes, vec!["86_01", "86_09", "13_30", "14_14"]);
    assert!(f(&v["mean"]["matches"][1]["f1"]) >= 0.85);
    // a sweep re-segments per value; a 2 s window cuts far more than the labels
    let s = eval_json(&[&c, "--labels", &zhou, "--skeleton", &asf, "--sweep", "window=2,8", "--loto"]);
    let rows = s["sweep"].as_array().unwrap();
    assert_eq!(rows.len(), 2);
    assert!(f(&rows[0]["mean"]["predicted_per_take"]) > 2.0 * f(&rows[1]["mean"]["predicted_per_take"]));
    assert_eq!(rows[1]["takes"][0]["window_seconds"], 8.0);
    assert_eq!(s["leave_one_take_out"]["takes"].as_array().unwrap().len(), 4);
}

#[test]
fn eval_scores_each_crop_against_its_cropped_labels() {
    use bevy_mocap_seg::eval::crops::{crop_spans, crop_truth};
    use bevy_mocap_seg::eval::labels::read_labels;
    let Some(data) = common::shared_data("eval_crops") else { return };
    let labels = data.join("cmu/labels_86_zhou.txt");
    let v = eval_json(&["assets/86_01.amc", "--labels", labels.to_str().unwrap(), "--crops", "20:30:5"]);
    let takes = v["takes"].as_array().unwrap();
    // 38.16 s: 20 s crops at 0, 5, 10, 15; 25 s at 0, 5, 10; 30 s at 0, 5
    let truth = read_labels(&labels, None, 10.0).unwrap().into_iter().find(|t| t.take == "86_01").unwrap();
    let spans = crop_spans(truth.duration.unwrap(), "20:30:5".parse().unwrap()).unwrap();
    assert_eq!(spans.len(), 9);
    assert_eq!(takes.len(), spans.len());
    for (t, &(start, end)) in takes.iter().zip(&spans) {
        let want = crop_truth(&truth, start, end);
        assert_eq!(t["take"].as_str(), Some(want.take.as_str()));
        let got: Vec<f64> = t["scores"]["truth"].as_array().unwrap().iter().map(f).collect();
        assert_eq!(got, want.boundaries);
        assert_eq!(f(&t["scores"]["duration"]), end - start);
        // every predicted boundary lies inside its crop
        assert!(t["scores"]["predicted"].as_array().unwrap().iter().all(|p| f(p) > 0.0 && f(p) < end - start));
    }
    // the mean is over the crops
    let mean_cov = takes.iter().map(|t| f(&t["scores"]["covering"])).sum::<f64>() / takes.len() as f64;
    assert!((f(&v["mean"]["covering"]) - mean_cov).abs() < 1e-12);
    // a result file cannot be cropped: one error line, exit 2
    let d = temp("crops");
    let result = d.join("86_01.json");
    std::fs::write(&result, r#"{"analysis":{"fps":30.0,"frames":1145},"boundaries":[{"frame":300,"time":10.0}]}"#)
        .unwrap();
    let out = run(&["eval", result.to_str().unwrap(), "--labels", labels.to_str().unwrap(), "--crops", "20:30:5"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("--crops needs motion files"), "{err}");
    // a window longer than a crop: the error names the crop
    let out = run(&[
        "eval",
        "assets/86_01.amc",
        "--labels",
        labels.to_str().unwrap(),
        "--crops",
        "20:30:5",
        "--window",
        "25",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("86_01.amc (the crop 0-20 s): the window"), "{err}");
    // a bad specification is refused by name
    let out = run(&["eval", "assets/86_01.amc", "--labels", labels.to_str().unwrap(), "--crops", "30:20:5"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("MIN <= MAX"));
}
