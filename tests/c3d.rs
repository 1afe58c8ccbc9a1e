//! C3D input and events, checked against independent readers (the Python packages `c3d` and
//! `ezc3d`, which `.ci/run` installs) on the C3D.org samples of the shared data.

mod common;

use bevy_mocap_seg::motion::c3d::{self, C3d, events};
use bevy_mocap_seg::motion::{LoadOptions, load};
use std::path::{Path, PathBuf};
use std::process::Command;

/// The independent reading of `path` (see `tests/tools/c3d_read.py`), or `None` (with a
/// message) where Python's `c3d` package is missing outside CI.
fn independent(path: &Path) -> Option<serde_json::Value> {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/tools/c3d_read.py");
    let out = Command::new("python3").arg(script).arg(path).output();
    match out {
        Ok(o) if o.status.success() => Some(serde_json::from_slice(&o.stdout).unwrap()),
        other => {
            let why = match other {
                Ok(o) => String::from_utf8_lossy(&o.stderr).to_string(),
                Err(e) => e.to_string(),
            };
            if std::env::var_os("MOCAP_SEG_REQUIRE_SHARED").is_some() {
                panic!("the independent C3D reader failed on {}: {why}", path.display());
            }
            eprintln!("SKIPPED: the independent C3D reader failed on {}: {why}", path.display());
            None
        }
    }
}

fn samples(data: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(data.join("c3d"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "c3d"))
        .collect();
    v.sort();
    assert!(v.len() >= 9, "the C3D samples: {v:?}");
    v
}

/// Every sample: the same labels, rate, frame count and points (in metres: the reader gives
/// the file's millimetres) as py-c3d reads; its invalid samples (negative residual) are our
/// gaps.
#[test]
fn points_agree_with_an_independent_reader() {
    let Some(data) = common::shared_data("c3d_points") else { return };
    for file in samples(&data) {
        let Some(r) = independent(&file) else { return };
        let clip = load(&file, &LoadOptions::default()).unwrap();
        let name = file.display();
        let frames = r["frames"].as_array().unwrap();
        // POINT:LABELS may list more labels than POINT:USED points: the first ones are theirs;
        // a gait model's outputs (angles, forces, ...) are not markers, and ours leaves them out
        let points = frames[0].as_array().unwrap().len();
        let model: Vec<&str> = r["model_outputs"].as_array().unwrap().iter().map(|l| l.as_str().unwrap()).collect();
        let all: Vec<String> =
            r["labels"].as_array().unwrap().iter().take(points).map(|l| l.as_str().unwrap().to_string()).collect();
        let markers: Vec<usize> = (0..points).filter(|&i| !model.contains(&all[i].as_str())).collect();
        let labels: Vec<&String> = markers.iter().map(|&i| &all[i]).collect();
        // ours are unique: a repeated or empty label is numbered / named
        for (a, b) in clip.names.iter().zip(&labels) {
            assert!(a == *b || a.starts_with(&format!("{b}#")) || b.is_empty(), "{name}: {a} vs {b}");
        }
        assert_eq!(clip.names.len(), labels.len(), "{name}");
        assert_eq!(clip.fps, r["rate"].as_f64().unwrap(), "{name}");
        assert_eq!(clip.frames, frames.len(), "{name}");
        let unit = match r["units"].as_str().unwrap_or("mm").to_ascii_lowercase().as_str() {
            "m" => 1.0,
            "cm" => 0.01,
            _ => 0.001,
        };
        let (mut compared, mut gaps) = (0, 0);
        for (f, frame) in frames.iter().enumerate() {
            for (p, &i) in markers.iter().enumerate() {
                let v = &frame.as_array().unwrap()[i];
                let v: Vec<f64> = v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
                let ours = clip.point(f, p);
                if v[3] < 0.0 || v[..3].iter().all(|x| *x == 0.0) {
                    assert!(ours.iter().all(|x| x.is_nan()), "{name} frame {f} point {p}: a gap, ours {ours:?}");
                    gaps += 1;
                    continue;
                }
                for k in 0..3 {
                    // float32 data: a few units in the last place of millimetres
                    let tol = 1e-6 * v[k].abs().max(1.0) * unit;
                    assert!((ours[k] - v[k] * unit).abs() <= tol, "{name} frame {f} point {p}: {ours:?} vs {v:?}");
                }
                compared += 1;
            }
        }
        eprintln!("{name}: {compared} samples equal, {gaps} gaps");
        assert!(compared > 0);
    }
}

/// One capture stored for three processors (Intel integers, SGI/MIPS floats, DEC floats):
/// the same positions.
#[test]
fn the_three_processor_formats_give_the_same_positions() {
    let Some(data) = common::shared_data("c3d_processors") else { return };
    let read = |n: &str| {
        let bytes = std::fs::read(data.join("c3d").join(n)).unwrap();
        (c3d::processor(&bytes), c3d::parse(&bytes, None).unwrap())
    };
    let (pi, a) = read("Eb015pi.c3d");
    let (sr, b) = read("Eb015sr.c3d");
    let (vr, c) = read("Eb015vr.c3d");
    use bevy_mocap_seg::motion::c3d::params::Processor;
    assert_eq!((pi, sr, vr), (Some(Processor::Intel), Some(Processor::Mips), Some(Processor::Dec)));
    assert_eq!((a.names.clone(), a.frames), (b.names.clone(), b.frames));
    assert_eq!((a.names.clone(), a.frames), (c.names.clone(), c.frames));
    let max_diff = |x: &[f64], y: &[f64]| {
        x.iter().zip(y).filter(|(p, q)| !p.is_nan() || !q.is_nan()).map(|(p, q)| (p - q).abs()).fold(0.0, f64::max)
    };
    // the real-valued copies hold the integers times the scale, rounded to float: equal to
    // a micrometre (the integer data's step is 0.083 mm)
    assert!(max_diff(&a.positions, &b.positions) < 1e-6, "{}", max_diff(&a.positions, &b.positions));
    assert!(max_diff(&b.positions, &c.positions) < 1e-9, "{}", max_diff(&b.positions, &c.positions));
    let nan = |p: &[f64]| p.iter().map(|v| v.is_nan()).collect::<Vec<_>>();
    assert_eq!(nan(&a.positions), nan(&b.positions));
    assert_eq!(nan(&a.positions), nan(&c.positions));
}

/// `segment --write-events`: a copy with one event per boundary, read back by the independent
/// readers at the boundaries' times, every existing event and every point kept, the source
/// unchanged; in all three processor formats and in files with and without events.
#[test]
fn boundaries_written_as_events_read_back_independently() {
    let Some(data) = common::shared_data("c3d_events") else { return };
    let dir = std::env::temp_dir().join(format!("mocap-seg-c3d-events-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for name in ["gait-pig", "sub_labels", "Eb015pi", "Eb015sr", "Eb015vr", "vicon_trial"] {
        let src = data.join("c3d").join(format!("{name}.c3d"));
        let before = std::fs::read(&src).unwrap();
        let out = dir.join(format!("{name}_events.c3d"));
        let o = common::run(&["segment", src.to_str().unwrap(), "--write-events", out.to_str().unwrap()]);
        assert!(o.status.success(), "{name}: {}", String::from_utf8_lossy(&o.stderr));
        assert_eq!(std::fs::read(&src).unwrap(), before, "{name}: the source changed");
        let seg: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let c = C3d::parse(&before).unwrap();
        let want: Vec<f64> = seg["boundaries"]
            .as_array()
            .unwrap()
            .iter()
            .map(|b| events::event_time(&c, b["source_frame"].as_u64().unwrap() as usize))
            .collect();
        assert!(!want.is_empty(), "{name}: no boundaries to write");
        let (Some(old), Some(new)) = (independent(&src), independent(&out)) else { return };
        // the points: identical, frame by frame
        assert_eq!(old["frames"], new["frames"], "{name}: points differ");
        assert_eq!(old["labels"], new["labels"], "{name}");
        // every parameter outside EVENT byte for byte (DATA_START moves with a grown section)
        let (po, pn) = (old["params"].as_object().unwrap(), new["params"].as_object().unwrap());
        for (k, v) in po.iter().filter(|(k, _)| !k.starts_with("EVENT:") && *k != "POINT:DATA_START") {
            assert_eq!(pn.get(k), Some(v), "{name}: parameter {k} changed");
        }
        // the EVENT group (ezc3d; it reads no MIPS files): the old events, then ours
        if let (Some(o), Some(n)) = (old["events"].as_array(), new["events"].as_array()) {
            assert_eq!(&n[..o.len()], &o[..], "{name}: existing events changed");
            let ours = &n[o.len()..];
            assert_eq!(ours.len(), want.len(), "{name}");
            for (k, (e, t)) in ours.iter().zip(&want).enumerate() {
                assert_eq!(e["context"], "General");
                assert_eq!(e["label"], format!("Segment {}", k + 1));
                assert!((e["time"].as_f64().unwrap() - t).abs() < 1e-4, "{name}: {e} vs {t}");
            }
        } else {
            assert_eq!(name, "Eb015sr", "only the MIPS file is beyond ezc3d");
        }
        // the header's 18 slots (py-c3d): the old ones, then ours while there is room
        let (ho, hn) = (old["header_events"].as_array().unwrap(), new["header_events"].as_array().unwrap());
        assert_eq!(&hn[..ho.len()], &ho[..], "{name}");
        assert_eq!(hn.len(), (ho.len() + want.len()).min(18), "{name}");
        for (h, t) in hn[ho.len()..].iter().zip(&want) {
            assert!((h[1].as_f64().unwrap() - t).abs() < 1e-4, "{name}: {h} vs {t}");
        }
        // and our own reader: the same clip
        let a = load(&src, &LoadOptions::default()).unwrap();
        let b = load(&out, &LoadOptions::default()).unwrap();
        assert_eq!(format!("{:?}", a.positions), format!("{:?}", b.positions), "{name}");
        assert!(out.with_extension("segments.json").is_file());
        // never over an existing file without --force, and never over the source
        let again = common::run(&["segment", src.to_str().unwrap(), "--write-events", out.to_str().unwrap()]);
        assert_eq!(again.status.code(), Some(2), "{name}");
        let onto = common::run(&["segment", src.to_str().unwrap(), "--write-events", src.to_str().unwrap(), "--force"]);
        assert_eq!(onto.status.code(), Some(2), "{name}");
        assert_eq!(std::fs::read(&src).unwrap(), before, "{name}: the source changed");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `cut` of a C3D take: C3D pieces whose frames, read back by both readers, concatenate to
/// the source's.
#[test]
fn cut_pieces_of_a_c3d_take_concatenate_to_it() {
    let Some(data) = common::shared_data("c3d_cut") else { return };
    let src = data.join("c3d/vicon_trial.c3d");
    let dir = std::env::temp_dir().join(format!("mocap-seg-c3d-cut-{}", std::process::id()));
    let o = common::run(&["cut", src.to_str().unwrap(), "--out", dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let index: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("segments.json")).unwrap()).unwrap();
    let pieces = index["pieces"].as_array().unwrap();
    assert!(pieces.len() >= 2, "{index}");
    let whole = load(&src, &LoadOptions::default()).unwrap();
    let mut joined = Vec::new();
    let mut py_frames = Vec::new();
    for p in pieces {
        let path = dir.join(p["file"].as_str().unwrap());
        let clip = load(&path, &LoadOptions::default()).unwrap();
        assert_eq!(clip.frames as u64, p["end_frame"].as_u64().unwrap() - p["start_frame"].as_u64().unwrap());
        joined.extend(clip.positions);
        if let Some(r) = independent(&path) {
            py_frames.extend(r["frames"].as_array().unwrap().clone());
        }
    }
    assert_eq!(format!("{joined:?}"), format!("{:?}", whole.positions));
    if let Some(r) = independent(&src) {
        assert_eq!(&py_frames, r["frames"].as_array().unwrap());
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Subject prefixes are kept whole and match globs.
#[test]
fn subject_prefixed_labels_match_globs() {
    let Some(data) = common::shared_data("c3d_globs") else { return };
    let src = data.join("c3d/sub_labels.c3d");
    let o = common::run(&["positions", src.to_str().unwrap(), "--points", "Matt:L*"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let header = String::from_utf8_lossy(&o.stdout).lines().next().unwrap().to_string();
    let names: Vec<&str> = header.split(',').skip(1).step_by(3).map(|c| c.trim_end_matches(".x")).collect();
    assert!(names.len() >= 5 && names.iter().all(|n| n.starts_with("Matt:L")), "{names:?}");
}

/// The project's own small file (`tests/fuzz_corpus/seed.c3d`, from `tests/tools/make_c3d.py`):
/// values known by construction.
#[test]
fn a_hand_made_file_reads_as_made() {
    let clip = load(&common::asset("../tests/fuzz_corpus/seed.c3d"), &LoadOptions::default()).unwrap();
    assert_eq!(clip.names, ["LA", "LB", "LC"]);
    assert_eq!((clip.frames, clip.fps), (2, 100.0));
    // point p at (100 p, 10 f, 1000) mm
    assert_eq!(clip.point(1, 2), [0.2, 0.01, 1.0]);
    let bytes = std::fs::read(common::asset("../tests/fuzz_corpus/seed.c3d")).unwrap();
    let e =
        events::Event { context: "General".into(), label: "Segment 1".into(), description: String::new(), time: 0.01 };
    let copy = events::with_events(&bytes, &[e]).unwrap();
    let p = C3d::parse(&copy).unwrap().params;
    assert_eq!(p.strings("EVENT", "LABELS").unwrap(), ["Segment 1"]);
    assert_eq!(p.numbers("EVENT", "TIMES").unwrap(), [0.0, 0.01f32 as f64]);
    assert_eq!(c3d::parse(&copy, None).unwrap(), clip);
}

/// A take past 65,535 frames (the header's limit): the count comes from `TRIAL:ACTUAL_*_FIELD`
/// (two 16-bit words each), as Vicon writes it. The file is built here byte by byte.
#[test]
fn a_take_past_65535_frames_is_read_whole() {
    let frames: u32 = 70_000;
    let param = |name: &[u8], gid: u8, kind: i8, dims: &[u8], data: &[u8]| -> Vec<u8> {
        let mut body = vec![kind as u8, dims.len() as u8];
        body.extend(dims);
        body.extend(data);
        body.push(0);
        let mut e = vec![name.len() as u8, gid];
        e.extend(name);
        e.extend(((2 + body.len()) as i16).to_le_bytes());
        e.extend(body);
        e
    };
    let group = |name: &[u8], gid: u8| -> Vec<u8> {
        let mut e = vec![name.len() as u8, (-(gid as i8)) as u8];
        e.extend(name);
        e.extend(3i16.to_le_bytes());
        e.push(0);
        e
    };
    let words =
        |v: u32| [(v & 0xffff) as u16, (v >> 16) as u16].iter().flat_map(|w| w.to_le_bytes()).collect::<Vec<u8>>();
    let mut section = vec![1, 0x50, 1, 84];
    section.extend(group(b"POINT", 1));
    section.extend(param(b"USED", 1, 2, &[], &1i16.to_le_bytes()));
    section.extend(param(b"SCALE", 1, 4, &[], &(-1f32).to_le_bytes()));
    section.extend(param(b"RATE", 1, 4, &[], &100f32.to_le_bytes()));
    section.extend(param(b"LABELS", 1, -1, &[4, 1], b"MK  "));
    section.extend(group(b"TRIAL", 2));
    section.extend(param(b"ACTUAL_START_FIELD", 2, 2, &[2], &words(1)));
    section.extend(param(b"ACTUAL_END_FIELD", 2, 2, &[2], &words(frames)));
    section.extend([0, 0]);
    section.resize(512, 0);
    let mut header = vec![0u8; 512];
    header[0] = 2;
    header[1] = 0x50;
    header[2..4].copy_from_slice(&1u16.to_le_bytes());
    header[6..8].copy_from_slice(&1u16.to_le_bytes());
    header[8..10].copy_from_slice(&65535u16.to_le_bytes());
    header[12..16].copy_from_slice(&(-1f32).to_le_bytes());
    header[16..18].copy_from_slice(&3u16.to_le_bytes());
    header[20..24].copy_from_slice(&100f32.to_le_bytes());
    let mut bytes = header;
    bytes.extend(section);
    for f in 0..frames {
        for v in [f as f32, 1.0, 2.0, 0.0] {
            bytes.extend(v.to_le_bytes());
        }
    }
    let clip = c3d::parse(&bytes, None).unwrap();
    assert_eq!(clip.frames, frames as usize);
    assert_eq!(clip.point(69_999, 0), [69.999, 0.001, 0.002]);
    // and one frame short of that is a truncated file, not a shorter take
    let e = c3d::parse(&bytes[..bytes.len() - 16], None).unwrap_err().to_string();
    assert!(e.contains("declares 70000 frames") && e.contains("data for 69999"), "{e}");
}
