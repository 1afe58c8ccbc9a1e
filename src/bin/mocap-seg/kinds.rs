//! `kinds`: the segments of one or more takes (files, or every motion file under a folder)
//! grouped into kinds across all of them: which segments, in which files and at which times,
//! are the same kind of motion, and a representative of each kind.

use super::{ReadArgs, SegArgs};
use anyhow::{Context, Result, bail};
use bevy_mocap_seg::analysis::{self, prepare};
use bevy_mocap_seg::kinds::{Described, KindOptions, MAX_SEGMENTS};
use bevy_mocap_seg::motion::{self, Format};
use bevy_mocap_seg::segment::body::FeatureKind;
use clap::Args;
use serde_json::json;
use std::path::PathBuf;

/// `mocap-seg kinds`.
#[derive(Args, Debug)]
pub struct KindsCmd {
    /// Motion files or folders (every motion file below, recursively).
    #[arg(required = true)]
    pub paths: Vec<PathBuf>,
    /// Print JSON instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Groups are one kind while they differ at most this many times as much as the two
    /// halves of a typical segment do.
    #[arg(long, default_value_t = KindOptions::default().factor)]
    pub factor: f64,
    #[command(flatten)]
    pub seg: SegArgs,
    #[command(flatten)]
    pub read: ReadArgs,
}

/// One segment of the pool.
struct Item {
    file: PathBuf,
    index: usize,
    start: f64,
    end: f64,
}

pub fn kinds(cmd: &KindsCmd) -> Result<()> {
    if !(cmd.factor.is_finite() && cmd.factor >= 0.0) {
        bail!("--factor must be a number >= 0, got {}", cmd.factor);
    }
    let opts = cmd.seg.options(cmd.read.points.clone(), false)?;
    if opts.features != FeatureKind::Body {
        bail!("kinds compare body-centric features: drop --method paper / --features world");
    }
    let mut files = Vec::new();
    for p in &cmd.paths {
        if p.is_dir() {
            files.extend(super::walk::walk_files(p, None, &|f| Format::from_path(f).is_some()));
        } else {
            files.push(p.clone());
        }
    }
    let mut pool = Described::default();
    let mut items = Vec::new();
    for file in &files {
        let clip = motion::load(file, &cmd.read.load_options())?;
        let a = analysis::analyze(&clip, &opts).with_context(|| file.display().to_string())?;
        let p = prepare(&clip, opts.points.as_deref(), opts.fps)?;
        let (features, dim) = analysis::feature_frames(&p.clip, &opts)?;
        let spans: Vec<(usize, usize)> = a.levels[0].segments.iter().map(|s| (s.start_frame, s.end_frame)).collect();
        if pool.descriptors.len() + spans.len() > MAX_SEGMENTS {
            bail!("more than {MAX_SEGMENTS} segments in all: group fewer files at once");
        }
        pool.extend(Described::new(&features, dim, &spans, KindOptions::default().trim));
        items.extend(a.levels[0].segments.iter().map(|s| Item {
            file: file.clone(),
            index: s.index,
            start: s.start_time,
            end: s.end_time,
        }));
    }
    let Some(k) = pool.group(cmd.factor) else {
        bail!("the files' skeletons differ in their number of points: their segments cannot be compared");
    };
    let kinds = k.representative.len();
    if cmd.json {
        let doc = json!({
            "threshold": k.threshold,
            "kinds": (0..kinds).map(|c| json!({
                "kind": c,
                "representative": item_json(&items[k.representative[c]]),
                "segments": items.iter().zip(&k.kind).filter(|(_, x)| **x == c).map(|(i, _)| item_json(i)).collect::<Vec<_>>(),
            })).collect::<Vec<_>>(),
        });
        println!("{}", serde_json::to_string_pretty(&doc)?);
    } else {
        println!("{} segments of {} files in {kinds} kinds", items.len(), files.len());
        for c in 0..kinds {
            let members: Vec<&Item> = items.iter().zip(&k.kind).filter(|(_, x)| **x == c).map(|(i, _)| i).collect();
            println!("kind {c}: {} segments, e.g. {}", members.len(), describe(&items[k.representative[c]]));
            for m in members {
                println!("    {}", describe(m));
            }
        }
    }
    Ok(())
}

fn describe(i: &Item) -> String {
    format!("{} segment {} ({:.2}-{:.2} s)", i.file.display(), i.index, i.start, i.end)
}

fn item_json(i: &Item) -> serde_json::Value {
    json!({ "file": i.file.display().to_string(), "segment": i.index, "start_time": i.start, "end_time": i.end })
}
