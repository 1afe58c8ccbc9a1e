//! Conformance with the author's own script: `golden_online.json` and `golden_offline.json`
//! are its output on `man_heaven_six.tsv` for the paper's two settings of recording 1.

mod common;

use bevy_mocap_seg::analysis::{AnalysisOptions, analyze};
use bevy_mocap_seg::motion::{LoadOptions, load};
use bevy_mocap_seg::segment::{Mode, SegmentOptions, Width};
use serde_json::Value;

fn check(golden_file: &str, mode: Mode) {
    let Some(data) = common::shared_data(golden_file) else { return };
    let clip = load(&data.join("mendoza/man_heaven_six.tsv"), &LoadOptions::default()).expect("load tsv");
    assert_eq!((clip.frames, clip.points(), clip.fps), (3150, 27, 60.0));
    let golden: Value =
        serde_json::from_str(&std::fs::read_to_string(data.join("mendoza").join(golden_file)).unwrap()).unwrap();
    for key in ["144_35_6", "74_19_0"] {
        let g = &golden[key];
        let n_nov = g["n_nov"].as_u64().unwrap() as usize;
        let n_filt = g["n_filt"].as_u64().unwrap() as usize;
        let theta = g["theta"].as_f64().unwrap();
        let opts = AnalysisOptions {
            mode,
            curves: true,
            levels: vec![SegmentOptions {
                window: Width::Frames(n_nov),
                filter: Some(Width::Frames(n_filt)),
                theta,
                ..Default::default()
            }],
            ..AnalysisOptions::paper()
        };
        let a = analyze(&clip, &opts).expect("analyze");
        assert_eq!(a.frames, g["frames"].as_u64().unwrap() as usize);
        let level = &a.levels[0];
        let got: Vec<u64> = level.boundaries.iter().map(|b| b.frame as u64).collect();
        let want: Vec<u64> = g["boundaries"].as_array().unwrap().iter().map(|v| v.as_u64().unwrap()).collect();
        let curve = g["novelty_filtered_by_frame"].as_array().unwrap();
        let mut compared = 0;
        for (c, v) in curve.iter().enumerate() {
            let Some(want) = v.as_f64() else { continue };
            let got = level.curve[c].unwrap_or_else(|| panic!("{golden_file} {key}: no curve value at frame {c}"));
            // the files hold 10 decimals: small values are known to 5e-11 absolute only
            let err = (got - want).abs();
            let rel = err / want.abs().max(1e-12);
            assert!(
                rel < 1e-9 || err <= 5.01e-11,
                "{golden_file} {key}: curve at frame {c}: got {got}, script {want} (rel {rel:e})"
            );
            compared += 1;
        }
        assert!(compared > 1500);
        assert_eq!(got, want, "{golden_file} {key}: boundaries");
        eprintln!(
            "{golden_file} {key}: {} boundaries equal, {compared} curve values within 1e-9 relative or the file's 10 decimals",
            got.len()
        );
    }
}

#[test]
fn online_matches_the_authors_script() {
    check("golden_online.json", Mode::Online);
}

#[test]
fn offline_matches_the_authors_script() {
    check("golden_offline.json", Mode::Offline);
}

/// `--method paper` on the command line is the same method: the script's boundary frames.
#[test]
fn the_cli_method_paper_gives_the_scripts_boundaries() {
    let Some(data) = common::shared_data("cli_method_paper") else { return };
    let tsv = data.join("mendoza/man_heaven_six.tsv");
    for (file, mode) in [("golden_online.json", "online"), ("golden_offline.json", "offline")] {
        let golden: Value =
            serde_json::from_str(&std::fs::read_to_string(data.join("mendoza").join(file)).unwrap()).unwrap();
        for key in ["144_35_6", "74_19_0"] {
            let g = &golden[key];
            let (n, f, t) = (g["n_nov"].to_string(), g["n_filt"].to_string(), g["theta"].to_string());
            let out = common::run(&[
                "segment",
                tsv.to_str().unwrap(),
                "--method",
                "paper",
                "--mode",
                mode,
                "--n-nov",
                &n,
                "--n-filt",
                &f,
                "--theta",
                &t,
            ]);
            assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
            let v: Value = serde_json::from_slice(&out.stdout).unwrap();
            let got: Vec<u64> =
                v["boundaries"].as_array().unwrap().iter().map(|b| b["frame"].as_u64().unwrap()).collect();
            let want: Vec<u64> = g["boundaries"].as_array().unwrap().iter().map(|b| b.as_u64().unwrap()).collect();
            assert_eq!(got, want, "{file} {key}");
            assert_eq!(v["params"]["features"], "world");
        }
    }
}
