//! Foot contacts against human annotation: the Foot Strike and Foot Off events gait labs
//! marked in every shared C3D trial that has them (the 11 trials of five labs in
//! `gait/` and the two C3D samples, 113 events), scored as `eval::feet` does (one to one per
//! side and kind within a tolerance in frames at the capture rate; extras counted inside the
//! annotated span); and the invariances a detector for any lab must have: the same events on
//! a treadmill belt, in other axes and units, at other rates, and walking the other way.

mod common;

use bevy_mocap_seg::analysis::feet::foot_contacts;
use bevy_mocap_seg::eval::feet::{FootScore, annotated, score};
use bevy_mocap_seg::method::contacts::{FootEvent, FootOptions, Side, find_pelvis};
use bevy_mocap_seg::motion::c3d::C3d;
use bevy_mocap_seg::motion::c3d::events::read_events;
use bevy_mocap_seg::motion::{Clip, LoadOptions, load};
use serde_json::Value;
use std::path::{Path, PathBuf};

/// Every shared trial with annotated foot events.
fn trials(data: &Path) -> Vec<PathBuf> {
    let mut out: Vec<PathBuf> = std::fs::read_dir(data.join("gait"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "c3d"))
        .collect();
    out.sort();
    assert_eq!(out.len(), 11, "the gait development set holds 11 trials");
    out.extend(["gait-pig.c3d", "sub_labels.c3d"].map(|n| data.join("c3d").join(n)));
    out
}

fn events(clip: &Clip) -> Vec<FootEvent> {
    foot_contacts(clip, None, &FootOptions::default()).unwrap().events
}

#[test]
fn contacts_match_the_gait_labs_events() {
    let Some(data) = common::shared_data("contacts_match_the_gait_labs_events") else { return };
    let (mut within2, mut within3) = (FootScore::default(), FootScore::default());
    for file in trials(&data) {
        let c3d = C3d::parse(&std::fs::read(&file).unwrap()).unwrap();
        let truth = annotated(&c3d);
        assert!(truth.len() >= 5, "{}: {} events", file.display(), truth.len());
        let clip = load(&file, &LoadOptions::default()).unwrap();
        let found = events(&clip);
        assert_eq!(clip.fps, c3d.rate, "scored at the capture rate");
        let (s2, s3) = (score(&truth, &found, 2.0, clip.fps), score(&truth, &found, 3.0, clip.fps));
        // the walking speed against the pelvis's own travel, first to last measured frame
        // (an independent figure: the cycles' is the pelvis over the feet on the ground)
        let pelvis = find_pelvis(&clip.names);
        let centre = |t: usize| -> Option<[f64; 2]> {
            let ps: Vec<[f64; 3]> =
                pelvis.iter().map(|&p| clip.point(t, p)).filter(|q| q.iter().all(|v| v.is_finite())).collect();
            (ps.len() == pelvis.len()).then(|| [0, 1].map(|k| ps.iter().map(|q| q[k]).sum::<f64>() / ps.len() as f64))
        };
        let seen: Vec<(usize, [f64; 2])> = (0..clip.frames).filter_map(|t| centre(t).map(|c| (t, c))).collect();
        let ((t0, a), (t1, b)) = (seen[0], seen[seen.len() - 1]);
        let travel = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt() / ((t1 - t0) as f64 / clip.fps);
        let speed = foot_contacts(&clip, None, &FootOptions::default()).unwrap().cycles.speed.unwrap();
        eprintln!("{}: walking speed {speed:.2} m/s, the pelvis travels at {travel:.2}", file.display());
        assert!((speed / travel - 1.0).abs() < 0.25, "{}: {speed} m/s against {travel}", file.display());
        eprintln!(
            "{}: {}/{} within 2 frames, {} extra; {} within 3",
            file.display(),
            s2.matched,
            s2.annotated,
            s2.extra,
            s3.matched
        );
        within2.add(&s2);
        within3.add(&s3);
    }
    assert_eq!(within2.annotated, 113, "the 13 trials carry 113 foot events");
    eprintln!("within 2 frames {} of 113, {} extra of {} found", within2.matched, within2.extra, within2.found);
    // what the README reports (86, 94 and 26 of 112 when this was written): a drop of a few
    // events fails
    assert!(within2.matched >= 84, "within 2 frames: {} of 113", within2.matched);
    assert!(within3.matched >= 92, "within 3 frames: {} of 113", within3.matched);
    assert!(within2.extra_rate() <= 0.25, "{} extra of {}", within2.extra, within2.found);
}

/// The events of two versions of a take agree: the same count per side and kind, each pair
/// within `tolerance` seconds (`swap` when the second's sides are the first's swapped).
fn assert_same(what: &str, a: &[FootEvent], b: &[FootEvent], tolerance: f64, swap: bool) {
    let flip = |s: Side| if swap { if s == Side::Left { Side::Right } else { Side::Left } } else { s };
    for side in [Side::Left, Side::Right] {
        for strike in [true, false] {
            let pick = |v: &[FootEvent], s: Side| -> Vec<f64> {
                v.iter()
                    .filter(|e| e.side == s && (e.kind.label() == "Foot Strike") == strike)
                    .map(|e| e.time)
                    .collect()
            };
            let (x, y) = (pick(a, side), pick(b, flip(side)));
            assert_eq!(x.len(), y.len(), "{what}: {side:?} strike={strike}: {x:?} against {y:?}");
            for (p, q) in x.iter().zip(&y) {
                assert!((p - q).abs() <= tolerance + 1e-9, "{what}: {side:?} strike={strike}: {x:?} against {y:?}");
            }
        }
    }
    assert!(!a.is_empty(), "{what}: no events to compare");
}

/// How many of `a`'s events have one of `b` of the same side and kind within `tolerance`
/// seconds (one to one, nearest first), of how many events either has (the larger count), and
/// the largest distance of a matched or unmatched event to its nearest counterpart.
fn agreement(a: &[FootEvent], b: &[FootEvent], tolerance: f64) -> (usize, usize, f64) {
    let (mut same, mut worst) = (0, 0.0f64);
    for side in [Side::Left, Side::Right] {
        for kind in ["Foot Strike", "Foot Off"] {
            let pick = |v: &[FootEvent]| -> Vec<f64> {
                v.iter().filter(|e| e.side == side && e.kind.label() == kind).map(|e| e.time).collect()
            };
            let (x, y) = (pick(a), pick(b));
            for (p, q) in [(&x, &y), (&y, &x)] {
                for t in p.iter() {
                    worst = worst.max(q.iter().map(|u| (u - t).abs()).fold(f64::INFINITY, f64::min));
                }
            }
            let mut used = vec![false; y.len()];
            for t in &x {
                let best = (0..y.len())
                    .filter(|&j| !used[j] && (y[j] - t).abs() <= tolerance + 1e-9)
                    .min_by(|&i, &j| (y[i] - t).abs().total_cmp(&(y[j] - t).abs()));
                if let Some(j) = best {
                    used[j] = true;
                    same += 1;
                }
            }
        }
    }
    (same, a.len().max(b.len()), worst)
}

/// `clip` with every measured position moved by `f(frame, position)` (gaps stay gaps).
fn moved(clip: &Clip, f: impl Fn(usize, [f64; 3]) -> [f64; 3]) -> Clip {
    let mut c = clip.clone();
    let dim = c.dim();
    for (t, frame) in c.positions.chunks_exact_mut(dim).enumerate() {
        for p in frame.chunks_exact_mut(3) {
            // (a gap is NaN, or exact zeros where the filler leaves the take's ends empty)
            if p.iter().all(|v| v.is_finite()) && p.iter().any(|&v| v != 0.0) {
                p.copy_from_slice(&f(t, [p[0], p[1], p[2]]));
            }
        }
    }
    c
}

/// The names with left and right swapped (`LHEE` <-> `RHEE`, `Matt:LASI` <-> `Matt:RASI`).
fn swapped_sides(names: &[String]) -> Vec<String> {
    names
        .iter()
        .map(|n| {
            let (prefix, base) = n.rsplit_once(':').map_or(("", n.as_str()), |(p, b)| (p, b));
            let sep = if prefix.is_empty() { "" } else { ":" };
            let swapped = match base.chars().next() {
                Some('L') => format!("R{}", &base[1..]),
                Some('R') => format!("L{}", &base[1..]),
                _ => base.to_string(),
            };
            format!("{prefix}{sep}{swapped}")
        })
        .collect()
}

#[test]
fn the_events_do_not_depend_on_belt_axes_units_rate_or_direction() {
    let Some(data) = common::shared_data("the_events_do_not_depend_on_belt_axes_units_rate_or_direction") else {
        return;
    };
    let (mut rate_same, mut rate_all) = (0, 0);
    for file in trials(&data) {
        let name = file.file_name().unwrap().to_string_lossy().to_string();
        let clip = load(&file, &LoadOptions::default()).unwrap();
        // events in the take's first or last quarter second (a quarter stride) are left out of
        // the comparisons: there an extreme's quarter-stride neighbourhood runs out of take,
        // and a rounding or a frame more or less of it decides whether the extreme is one
        let duration = clip.frames as f64 / clip.fps;
        let inner = |v: Vec<FootEvent>| -> Vec<FootEvent> {
            v.into_iter().filter(|e| e.time >= 0.25 && e.time < duration - 0.25).collect()
        };
        let events = |c: &Clip| inner(events(c));
        let base = events(&clip);
        let frame = 1.0 / clip.fps;
        // a treadmill: every point moved back by the pelvis's mean horizontal velocity
        let pelvis = find_pelvis(&clip.names);
        let mean = |t: usize| -> Option<[f64; 3]> {
            let ps: Vec<[f64; 3]> =
                pelvis.iter().map(|&p| clip.point(t, p)).filter(|q| q.iter().all(|v| v.is_finite())).collect();
            (!ps.is_empty()).then(|| [0, 1, 2].map(|k| ps.iter().map(|q| q[k]).sum::<f64>() / ps.len() as f64))
        };
        let seen: Vec<(usize, [f64; 3])> = (0..clip.frames).filter_map(|t| mean(t).map(|m| (t, m))).collect();
        let ((t0, p0), (t1, p1)) = (seen[0], seen[seen.len() - 1]);
        let v = [0, 1].map(|k| (p1[k] - p0[k]) / (t1 - t0) as f64);
        // (both with their gaps filled first: the filler holds a marker's last position through
        // a gap at the take's end, where a belt would have carried it away)
        let filled = bevy_mocap_seg::motion::gaps::filled(&clip).0.into_owned();
        let belt = moved(&filled, |t, p| [p[0] - v[0] * t as f64, p[1] - v[1] * t as f64, p[2]]);
        assert_same(&format!("{name} on a belt"), &events(&filled), &events(&belt), frame, false);
        // the lab's axes: progression along y, -x, -y; y up instead of z; metres
        for (what, f) in [
            ("turned 90 degrees", (|p: [f64; 3]| [-p[1], p[0], p[2]]) as fn([f64; 3]) -> [f64; 3]),
            ("turned 180 degrees", |p| [-p[0], -p[1], p[2]]),
            ("turned 270 degrees", |p| [p[1], -p[0], p[2]]),
            ("y up", |p| [p[0], p[2], -p[1]]),
            ("in metres", |p| [p[0] / 1000.0, p[1] / 1000.0, p[2] / 1000.0]),
        ] {
            assert_same(&format!("{name} {what}"), &base, &events(&moved(&clip, |_, p| f(p))), frame, false);
        }
        // mirrored through the x and through the y axis (one is the progression: walking the
        // other way), the sides swapped
        for (what, f) in [
            ("mirrored in x", (|p: [f64; 3]| [-p[0], p[1], p[2]]) as fn([f64; 3]) -> [f64; 3]),
            ("mirrored in y", |p| [p[0], -p[1], p[2]]),
        ] {
            let mut m = moved(&clip, |_, p| f(p));
            m.names = swapped_sides(&clip.names);
            assert_same(&format!("{name} {what}"), &base, &events(&m), frame, true);
        }
        // the left foot's markers missing over the first half: no left event there, the
        // others as they were
        let (half_way, dim) = (clip.frames / 2, clip.dim());
        let left: Vec<usize> = (0..clip.points())
            .filter(|&p| bevy_mocap_seg::method::contacts::foot_part(&clip.names[p]) == Some(Side::Left))
            .collect();
        let mut gap = clip.clone();
        for t in 0..half_way {
            for &p in &left {
                gap.positions[t * dim + 3 * p..t * dim + 3 * p + 3].fill(f64::NAN);
            }
        }
        let partial = events(&gap);
        let late = |v: &[FootEvent]| -> Vec<FootEvent> {
            // from a second past the gap (the filter's reach and a Zeni half-stride)
            v.iter().copied().filter(|e| e.side == Side::Right || e.frame >= half_way + clip.fps as usize).collect()
        };
        let all_partial = foot_contacts(&gap, None, &FootOptions::default()).unwrap().events;
        assert!(
            all_partial.iter().all(|e| e.side == Side::Right || e.frame >= half_way),
            "{name}: a left event in the gap"
        );
        assert_same(
            &format!("{name} with the left foot missing at first"),
            &late(&base),
            &late(&partial),
            frame,
            false,
        );
        // half and double the rate: the same times within one frame of the lower rate
        for (what, rate, tolerance) in [("half", clip.fps / 2.0, 2.0 * frame), ("double", clip.fps * 2.0, frame)] {
            let (a, b) = (base.clone(), events(&clip.resampled(rate)));
            let (same, all, worst) = agreement(&a, &b, tolerance);
            rate_same += same;
            rate_all += all;
            eprintln!(
                "{name} at {what} its rate: {same} of {all} events within a frame of the lower rate, worst {worst:.3} s"
            );
            assert!(worst <= 0.1, "{name} at {what} its rate: an event moved {worst} s: {a:?} against {b:?}");
        }
    }
    // resampling moves a few events by more than a frame of the lower rate (the stopping
    // step at the end of exampleOverground by 0.07 s at half its rate): at least 95 % stay
    // within it, none by more than a tenth of a stride (0.1 s)
    eprintln!("at half and double the rate: {rate_same} of {rate_all} events within a frame of the lower rate");
    assert!(rate_same as f64 >= 0.95 * rate_all as f64, "{rate_same} of {rate_all}");
}

#[test]
fn the_contacts_command_prints_them_and_refuses_a_take_without_feet() {
    let Some(data) = common::shared_data("the_contacts_command_prints_them") else { return };
    let file = data.join("c3d/sub_labels.c3d");
    let out = common::run(&["contacts", file.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let contacts = v["contacts"].as_array().unwrap();
    assert!(contacts.len() >= 4, "{v}");
    for c in contacts {
        assert!(["left", "right"].contains(&c["side"].as_str().unwrap()));
        assert!(c["start_time"].as_f64().unwrap() < c["end_time"].as_f64().unwrap());
    }
    // each foot's phase per frame: 0 at its strikes, rising between them
    for ph in v["phase"].as_array().unwrap() {
        let values = ph["values"].as_array().unwrap();
        assert_eq!(values.len(), v["frames"].as_u64().unwrap() as usize);
        let side = ph["side"].as_str().unwrap();
        for e in v["events"].as_array().unwrap().iter().filter(|e| e["side"] == side && e["kind"] == "Foot Strike") {
            let at = &values[e["frame"].as_u64().unwrap() as usize];
            assert!(at.is_null() || at.as_f64() == Some(0.0), "{side}: {at} at a strike");
        }
        assert!(values.iter().any(|x| x.as_f64().is_some_and(|p| p > 0.4 && p < 0.6)), "{side}: no phase");
    }
    // gait cycles beside the events: each stride a strike, an off and the next strike of one
    // foot, its stance and swing adding up to it
    let cycles = &v["cycles"];
    let strides = cycles["strides"].as_array().unwrap();
    assert!(strides.len() >= 2, "{cycles}");
    for s in strides {
        let (a, o, b) =
            (s["start_frame"].as_u64().unwrap(), s["off_frame"].as_u64().unwrap(), s["end_frame"].as_u64().unwrap());
        assert!(a < o && o < b, "{s}");
        let sum = s["stance"].as_f64().unwrap() + s["swing"].as_f64().unwrap();
        assert!(
            (sum - s["duration"].as_f64().unwrap()).abs() < 1e-9
                && (s["duration"].as_f64().unwrap() - (b - a) as f64 / 60.0).abs() < 1e-9
        );
    }
    // a walk: cadence of a person (80-140 steps a minute), about 1 m/s in metres (C3D states mm)
    let cadence = cycles["cadence"].as_f64().unwrap();
    let speed = cycles["speed"].as_f64().unwrap();
    assert!((80.0..140.0).contains(&cadence) && (0.5..2.0).contains(&speed), "{cycles}");
    assert!(cycles["flight"].as_f64().unwrap() < 0.02 && cycles["double_support"].as_f64().unwrap() > 0.05, "{cycles}");
    // the report says the same
    let rep = common::run(&["contacts", file.to_str().unwrap(), "--report"]);
    let text = String::from_utf8(rep.stdout).unwrap();
    assert!(
        text.contains(&format!("cadence\t{cadence:.1} steps/min")) && text.contains(&format!("{speed:.2} m/s")),
        "{text}"
    );
    // every trial's document validates against docs/contacts.schema.json (Python's jsonschema)
    let dir = std::env::temp_dir().join(format!("mocap-seg-contacts-schema-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let docs: Vec<PathBuf> = trials(&data)
        .iter()
        .enumerate()
        .map(|(i, t)| {
            let doc = dir.join(format!("{i}.json"));
            let o = common::run(&["contacts", t.to_str().unwrap(), "-o", doc.to_str().unwrap()]);
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            doc
        })
        .collect();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let check = std::process::Command::new("python3")
        .arg(root.join("tests/tools/validate_schema.py"))
        .arg(root.join("docs/contacts.schema.json"))
        .args(&docs)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&check.stderr);
    if err.contains("No module named 'jsonschema'") && std::env::var_os("MOCAP_SEG_REQUIRE_SHARED").is_none() {
        eprintln!("SKIPPED the schema check: Python's jsonschema is missing (pip install jsonschema)");
    } else {
        assert!(check.status.success(), "{}{err}", String::from_utf8_lossy(&check.stdout));
    }
    std::fs::remove_dir_all(&dir).unwrap();
    // the same as the library gives
    let clip = load(&file, &LoadOptions::default()).unwrap();
    let lib = foot_contacts(&clip, None, &FootOptions::default()).unwrap();
    assert_eq!(contacts.len(), lib.contacts.len());
    // points with no foot names are refused, naming the file and the way out
    let dir = std::env::temp_dir().join(format!("mocap-seg-contacts-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("upper.csv");
    let out = common::run(&[
        "positions",
        file.to_str().unwrap(),
        "--points",
        "Matt:C7,Matt:RCLA,Matt:LCLA",
        "--output",
        csv.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let out = common::run(&["contacts", csv.to_str().unwrap()]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("upper.csv") && err.contains("--feet"), "{err}");
    // chosen by hand, they are used
    let out = common::run(&["contacts", csv.to_str().unwrap(), "--feet", "Matt:LCLA,Matt:RCLA"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `segment --write-events OUT --contacts`: the copy holds the file's own events, the
/// boundaries and the `contacts` command's Foot Strike and Foot Off, read back by ezc3d.
#[test]
fn foot_events_are_written_into_a_c3d_copy() {
    let Some(data) = common::shared_data("foot_events_are_written") else { return };
    let src = data.join("c3d/sub_labels.c3d");
    let dir = std::env::temp_dir().join(format!("mocap-seg-foot-events-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("with_feet.c3d");
    let run = common::run(&["segment", src.to_str().unwrap(), "--write-events", out.to_str().unwrap(), "--contacts"]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let doc: Value = serde_json::from_slice(&run.stdout).unwrap();
    let contacts = common::run(&["contacts", src.to_str().unwrap()]);
    let feet: Value = serde_json::from_slice(&contacts.stdout).unwrap();
    let want: Vec<(String, String, f64)> = feet["events"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| {
            let side = if e["side"] == "left" { "Left" } else { "Right" };
            (side.to_string(), e["kind"].as_str().unwrap().to_string(), e["time"].as_f64().unwrap())
        })
        .collect();
    assert!(want.len() >= 6, "{feet}");
    // read back independently (ezc3d, through the C3D tests' reader)
    let py = std::process::Command::new("python3")
        .arg(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/tools/c3d_read.py"))
        .arg(&out)
        .output()
        .expect("python3");
    assert!(py.status.success(), "{}", String::from_utf8_lossy(&py.stderr));
    let read: Value = serde_json::from_slice(&py.stdout).unwrap();
    let events = read["events"].as_array().expect("ezc3d reads the copy's events");
    let original = read_events(&C3d::parse(&std::fs::read(&src).unwrap()).unwrap());
    let boundaries = doc["boundaries"].as_array().unwrap().len();
    assert_eq!(events.len(), original.len() + boundaries + want.len());
    let mocap_seg: Vec<&Value> =
        events.iter().filter(|e| e["label"] == "Foot Strike" || e["label"] == "Foot Off").collect();
    // the file's own gait events are kept beside ours
    assert_eq!(mocap_seg.len(), original.iter().filter(|e| e.label.starts_with("Foot")).count() + want.len());
    for (side, label, time) in &want {
        // times are stored as f32 seconds
        let found = mocap_seg.iter().any(|e| {
            e["context"] == side.as_str()
                && e["label"] == label.as_str()
                && (e["time"].as_f64().unwrap() - time).abs() < 1e-5
        });
        assert!(found, "{side} {label} at {time} s not in the copy: {events:?}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
