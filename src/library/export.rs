//! `mocap-seg library export` (issue 26): a `batch` library as files a game loads.
//!
//! - `motions.glb`: each take's skeleton once (under a node named after the take), and one
//!   animation per clip: every segment (`<take>_<NN>_<kind>`) and every loop found in one
//!   (`<take>_<NN>_<kind>_loop`: in place, its seam eased, repeating from a pose to itself);
//! - `database.json` (schema: `docs/motion-library.schema.json`): per clip its source, frame range,
//!   kind, tags, loop flag, foot contacts and where its feature rows are;
//! - `features.f32`: the matching features ([`super::features`]) of every clip at a stated
//!   rate, little-endian `f32`, one row of [`WIDTH`] after another in clip order, normalised
//!   per feature (`(value - mean) / scale`, both in `database.json`).

use super::Library;
use super::features::{FEATURE_NAMES, FeatureTrack, WIDTH, normalisation};
use super::mirror::{find_mirrors, mirror_clip, mirror_posed};
use crate::analysis::body_rig;
use crate::analysis::locomotion::ClipLocomotion;
use crate::analysis::loops::loops_in_segments;
use crate::cut::loops::{LoopClipOptions, LoopSource};
use crate::cut::playable::{RootMotion, playable_loops};
use crate::cut::{CutError, prepare_folder};
use crate::library::query::auto_tags;
use crate::method::loops::LoopOptions;
use crate::motion::skeleton::PosedSkeleton;
use crate::motion::{LoadOptions, Motion, glb};
use serde_json::{Value, json};
use std::path::{Path, PathBuf};

/// The GLB's name in the export folder.
pub const GLB: &str = "motions.glb";
/// The database's name.
pub const DATABASE: &str = "database.json";
/// The feature matrix's name.
pub const FEATURES: &str = "features.f32";
/// The database's `format`.
pub const DATABASE_FORMAT: &str = "mocap-seg motion database";

/// How a library is exported.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExportOptions {
    /// Feature rows per second.
    pub rate: f64,
    /// How loops are found in the segments (`None`: no loop clips).
    pub loops: Option<LoopOptions>,
    /// Also write each segment's mirror image (`<name>_mirror`, left and right swapped).
    pub mirrors: bool,
}

impl Default for ExportOptions {
    fn default() -> Self {
        ExportOptions { rate: 30.0, loops: Some(LoopOptions::default()), mirrors: false }
    }
}

/// What an export wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct Exported {
    /// The files, GLB, database and features.
    pub files: Vec<PathBuf>,
    /// Clips (animations) written.
    pub clips: usize,
    /// Feature rows written.
    pub rows: usize,
}

/// One clip before it is written.
struct Planned {
    entry: Value,
    skeleton: usize,
    poses: PosedSkeleton,
    rows: Vec<[f64; WIDTH]>,
}

fn failed(path: &Path, e: impl std::fmt::Display) -> CutError {
    CutError::Loop(format!("{}: {e}", path.display()))
}

/// Exports `lib` into `out` (created if missing; existing files are an error unless
/// `force`, checked before anything is written). Takes are read again from the library's
/// root with the default read options.
pub fn export(lib: &Library, out: &Path, opts: &ExportOptions, force: bool) -> Result<Exported, CutError> {
    if !(opts.rate.is_finite() && opts.rate > 0.0 && opts.rate <= 1000.0) {
        return Err(CutError::Loop(format!(
            "the feature rate must be between 0 and 1000 per second, got {}",
            opts.rate
        )));
    }
    let targets = [GLB, DATABASE, FEATURES].map(|n| out.join(n));
    if !force && let Some(p) = targets.iter().find(|p| p.exists()) {
        return Err(CutError::Exists { existing: vec![p.clone()], all: false });
    }
    let kinds = lib.kinds.as_ref().map(|k| &k.kind);
    let kind_name = |item: usize| {
        kinds.and_then(|kk| kk.get(item)).map_or_else(|| "unkinded".to_string(), |k| format!("kind{}", k + 1))
    };
    let stems = take_names(lib);
    // every segment's clip name, for the mirrors found among them
    let names: Vec<String> = lib
        .items()
        .enumerate()
        .map(|(i, (t, s))| {
            let take = &lib.takes[t];
            let stem = &stems[t];
            let width = take.segments.len().saturating_sub(1).to_string().len().max(2);
            format!("{stem}_{:0width$}_{}", take.segments[s].segment, kind_name(i))
        })
        .collect();
    let (mirror_of, mirrors_note) = match find_mirrors(lib) {
        Ok(m) => (m, json!({ "searched": true })),
        Err(why) => (Vec::new(), json!({ "searched": false, "why": why })),
    };
    let mut item = 0;
    let mut skeletons: Vec<(String, PosedSkeleton)> = Vec::new();
    let mut planned: Vec<Planned> = Vec::new();
    for (take, stem) in lib.takes.iter().zip(&stems) {
        let path = lib.root.join(&take.file);
        let motion = Motion::read(&path, &LoadOptions::default()).map_err(|e| CutError::Loop(e.to_string()))?;
        let (clip, posed) = (motion.clip(), motion.posed());
        let track = FeatureTrack::new(&clip);
        let mirror_track = opts.mirrors.then(|| FeatureTrack::new(&mirror_clip(&clip, body_rig(&clip).up)));
        let fps = clip.fps;
        // the take's foot contacts and body track, found once for its clips' contacts and locomotion
        let loco = ClipLocomotion::of(&clip);
        let contacts = &loco.contacts;
        // a clip's locomotion and automatic tags (beside the user's, never mixed with them)
        let moves = |entry: &mut Value, a: usize, b: usize, mirrored: bool| {
            let mut l = loco.span(a, b);
            if mirrored {
                l.travel_angle_deg = l.travel_angle_deg.map(|x| -x);
                l.turn_deg_s = l.turn_deg_s.map(|x| -x);
            }
            entry["auto_tags"] = json!(auto_tags(&l, (b - a) as f64 / fps));
            entry["locomotion"] = json!(l);
        };
        let frame = |t: f64| ((t * fps).round() as usize).min(clip.frames);
        let spans: Vec<(usize, usize, usize)> =
            take.segments.iter().map(|s| (s.segment, frame(s.start_time), frame(s.end_time))).collect();
        let kinded: Vec<(usize, usize, usize, Option<usize>)> = spans
            .iter()
            .enumerate()
            .map(|(k, &(s, a, b))| (s, a, b, kinds.and_then(|kk| kk.get(item + k)).copied()))
            .collect();
        let loops = match &opts.loops {
            Some(o) => loops_in_segments(&clip, &kinded, o).map_err(|e| failed(&path, e))?,
            None => Vec::new(),
        };
        let source = LoopSource::of(&motion).map_err(|e| CutError::Loop(e.to_string()))?;
        // the loops as `mocap-seg loops` makes them; those that cannot play seamlessly are left out
        let (loops, _) = playable_loops(&source, &loops, LoopClipOptions::default())?;
        let skeleton = skeletons.len();
        for (k, &(segment, start, end)) in spans.iter().enumerate() {
            let kind = kinds.and_then(|kk| kk.get(item + k)).copied();
            let name = names[item + k].clone();
            if start >= end {
                continue;
            }
            let base = json!({
                "source": take.file,
                "take": stem,
                "segment": segment,
                "fps": fps,
                "kind": kind,
                "tags": take.segments[k].tags,
                "mirror_of": mirror_of.get(item + k).copied().flatten().map(|j| names[j].clone()),
            });
            let clip_contacts = |a: usize, b: usize| -> Vec<Value> {
                contacts
                    .iter()
                    .filter(|c| c.start_frame < b && c.end_frame > a)
                    .map(|c| {
                        let (s, e) = (c.start_frame.max(a) - a, c.end_frame.min(b) - a);
                        json!({ "side": c.side, "start_time": s as f64 / fps, "end_time": e as f64 / fps })
                    })
                    .collect()
            };
            let mut entry = base.clone();
            entry["name"] = json!(name);
            entry["loop"] = json!(false);
            set_range(&mut entry, start, end, fps);
            entry["contacts"] = json!(clip_contacts(start, end));
            entry["root_motion"] = root_motion_json(&source, start, end, None);
            moves(&mut entry, start, end, false);
            planned.push(Planned {
                entry,
                skeleton,
                poses: posed.frames_range(start, end),
                rows: track.rows(start, end, opts.rate),
            });
            if let Some(mt) = &mirror_track {
                let mut entry = base.clone();
                entry["name"] = json!(format!("{name}_mirror"));
                entry["loop"] = json!(false);
                entry["mirror_of"] = json!(name);
                set_range(&mut entry, start, end, fps);
                let mut swapped = clip_contacts(start, end);
                for c in &mut swapped {
                    c["side"] = json!(if c["side"] == "left" { "right" } else { "left" });
                }
                entry["contacts"] = json!(swapped);
                entry["root_motion"] = mirrored(root_motion_json(&source, start, end, None));
                moves(&mut entry, start, end, true);
                let poses = mirror_posed(&posed.frames_range(start, end));
                planned.push(Planned { entry, skeleton, poses, rows: mt.rows(start, end, opts.rate) });
            }
            for (l, played) in loops.iter().filter(|(l, _)| l.segment == segment) {
                let poses = source.periodic_poses(&played.rows);
                let mut entry = base.clone();
                entry["name"] = json!(format!("{name}_loop"));
                entry["loop"] = json!(true);
                set_range(&mut entry, l.start_frame, l.end_frame, fps);
                entry["cycles"] = json!(l.cycles);
                entry["seam_steps"] = json!(l.seam_steps);
                entry["played"] = json!(played.check);
                entry["root_motion"] = root_motion_json(&source, l.start_frame, l.end_frame, played.root_motion);
                moves(&mut entry, l.start_frame, l.end_frame, false);
                entry["contacts"] = json!(clip_contacts(l.start_frame, l.end_frame));
                let rows = track.rows(l.start_frame, l.end_frame, opts.rate);
                planned.push(Planned { entry, skeleton, poses, rows });
            }
        }
        item += take.segments.len();
        skeletons.push((stem.clone(), posed));
    }
    let all: Vec<[f64; WIDTH]> = planned.iter().flat_map(|p| p.rows.iter().copied()).collect();
    let (mean, scale) = normalisation(&all);
    let mut bin = Vec::with_capacity(all.len() * WIDTH * 4);
    for r in &all {
        for i in 0..WIDTH {
            bin.extend((((r[i] - mean[i]) / scale[i]) as f32).to_le_bytes());
        }
    }
    let mut row = 0;
    let mut clips = Vec::with_capacity(planned.len());
    for (animation, p) in planned.iter().enumerate() {
        let mut e = p.entry.clone();
        e["animation"] = json!(animation);
        e["feature_rows"] = json!({ "first": row, "count": p.rows.len() });
        row += p.rows.len();
        clips.push(e);
    }
    let db = json!({
        "format": DATABASE_FORMAT,
        "version": 1,
        "glb": GLB,
        "library": { "root": lib.root, "settings": lib.settings },
        "mirrors": mirrors_note,
        "features": {
            "file": FEATURES,
            "rate": opts.rate,
            "rows": all.len(),
            "width": WIDTH,
            "layout": "little-endian f32, rows of `width` one after another (row-major), clips in order, normalised: (value - mean) / scale",
            "names": FEATURE_NAMES,
            "mean": mean,
            "scale": scale,
        },
        "clips": clips,
    });
    let sk: Vec<glb::Skeleton> = skeletons.iter().map(|(n, s)| glb::Skeleton { name: Some(n), rest: s }).collect();
    let anims: Vec<glb::Animation> = planned
        .iter()
        .map(|p| glb::Animation {
            name: p.entry["name"].as_str().unwrap_or("clip").to_string(),
            skeleton: p.skeleton,
            poses: &p.poses,
        })
        .collect();
    let glb_bytes = glb::write(&sk, &anims);
    let mut text = serde_json::to_string_pretty(&db).expect("a JSON value serializes");
    text.push('\n');
    prepare_folder(out, &targets, force)?;
    for (path, bytes) in targets.iter().zip([&glb_bytes, text.as_bytes(), &bin[..]]) {
        crate::export::write_file(path, bytes, force).map_err(|e| CutError::Write { path: path.clone(), error: e })?;
    }
    Ok(Exported { files: targets.to_vec(), clips: planned.len(), rows: all.len() })
}

/// Each take's name in the GLB (the node its skeleton hangs under, the start of its clips'
/// names): its file's stem, with the extension too where two takes share a stem
/// (`walk.bvh`, `walk.fbx`: `walk_bvh`, `walk_fbx`), and a number where even that repeats.
fn take_names(lib: &Library) -> Vec<String> {
    let stem = |f: &str| Path::new(f).file_stem().and_then(|s| s.to_str()).unwrap_or("take").to_string();
    let mut names: Vec<String> = Vec::with_capacity(lib.takes.len());
    for t in &lib.takes {
        let mut name = stem(&t.file);
        if lib.takes.iter().filter(|o| stem(&o.file) == name).count() > 1 {
            let ext = Path::new(&t.file).extension().and_then(|e| e.to_str()).unwrap_or("");
            name = format!("{name}_{ext}");
        }
        let base = name.clone();
        let mut k = 2;
        while names.contains(&name) {
            name = format!("{base}_{k}");
            k += 1;
        }
        names.push(name);
    }
    names
}

/// A clip's frame range and times in the take.
/// A clip's root motion in `database.json`: per frame, the root's move in the character's
/// frame (forward, left) and its turn (degrees, counter-clockwise seen from above), from each
/// frame to the next. A loop is in place and carries the motion taken out of it (the same
/// every frame, the last one wrapping to the first); any other clip is in world axes and
/// carries the take's own motion (zero after the take's last frame).
fn root_motion_json(source: &LoopSource, start: usize, end: usize, in_place: Option<RootMotion>) -> Value {
    let steps: Vec<[f64; 3]> = match in_place {
        Some(m) => vec![[m.forward, m.left, m.turn_deg]; end - start],
        None => (start..end).map(|t| if t + 1 < source.frames() { source.step_motion(t) } else { [0.0; 3] }).collect(),
    };
    json!({
        "in_place": in_place.is_some(),
        "forward": steps.iter().map(|s| s[0]).collect::<Vec<_>>(),
        "left": steps.iter().map(|s| s[1]).collect::<Vec<_>>(),
        "turn_deg": steps.iter().map(|s| s[2]).collect::<Vec<_>>(),
    })
}

/// The root motion of a clip's mirror image: left is right, and turns go the other way.
fn mirrored(mut m: Value) -> Value {
    for key in ["left", "turn_deg"] {
        if let Some(a) = m[key].as_array_mut() {
            a.iter_mut().for_each(|v| *v = json!(-v.as_f64().unwrap_or(0.0)));
        }
    }
    m
}

fn set_range(entry: &mut Value, start: usize, end: usize, fps: f64) {
    entry["start_frame"] = json!(start);
    entry["end_frame"] = json!(end);
    entry["start_time"] = json!(start as f64 / fps);
    entry["end_time"] = json!(end as f64 / fps);
}
