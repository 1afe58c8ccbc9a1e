//! `kinds`: the segments of one or more takes (files, or every motion file under a folder)
//! grouped into kinds across all of them: which segments, in which files and at which times,
//! are the same kind of motion, and a representative of each kind. `find`: the segments of
//! such a library nearest one query segment.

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
    let (files, items, pool) = pool(&cmd.paths, &cmd.seg, &cmd.read)?;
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

/// Every motion file of `paths` (folders walked), segmented, its segments described.
fn pool(paths: &[PathBuf], seg: &SegArgs, read: &ReadArgs) -> Result<(Vec<PathBuf>, Vec<Item>, Described)> {
    let opts = seg.options(read.points.clone(), false)?;
    if opts.features != FeatureKind::Body {
        bail!("kinds compare body-centric features: drop --method paper / --features world");
    }
    let mut files = Vec::new();
    for p in paths {
        if p.is_dir() {
            files.extend(super::walk::walk_files(p, None, &|f| Format::from_path(f).is_some()));
        } else {
            files.push(p.clone());
        }
    }
    let mut pool = Described::default();
    let mut items = Vec::new();
    for file in &files {
        let clip = motion::load(file, &read.load_options())?;
        // prepared once: the analysis and the descriptors read the same frames
        let p = prepare(&clip, opts.points.as_deref(), opts.fps).with_context(|| file.display().to_string())?;
        let a = analysis::analyze_prepared(&p, &opts).with_context(|| file.display().to_string())?;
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
    Ok((files, items, pool))
}

/// `mocap-seg find`.
#[derive(Args, Debug)]
pub struct FindCmd {
    /// The motion file holding the query.
    pub file: PathBuf,
    /// The query: the segment of FILE that contains this time (seconds).
    #[arg(long, value_name = "SECONDS", conflicts_with = "segment")]
    pub at: Option<f64>,
    /// The query: segment number N of FILE.
    #[arg(long, value_name = "N")]
    pub segment: Option<usize>,
    /// Where to look: motion files or folders.
    #[arg(long = "in", value_name = "PATH", required = true, num_args = 1..)]
    pub library: Vec<PathBuf>,
    /// How many results.
    #[arg(long, default_value_t = 10)]
    pub top: usize,
    /// Print JSON instead of the list.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub seg: SegArgs,
    #[command(flatten)]
    pub read: ReadArgs,
}

/// The segments of the library nearest the query segment (by descriptor distance).
pub fn find(cmd: &FindCmd) -> Result<()> {
    let (_, qitems, qpool) = pool(std::slice::from_ref(&cmd.file), &cmd.seg, &cmd.read)?;
    let q = match (cmd.at, cmd.segment) {
        (Some(t), None) if t.is_finite() => qitems.iter().position(|i| t >= i.start && t < i.end),
        (None, Some(n)) => (n < qitems.len()).then_some(n),
        _ => bail!("give the query as --at SECONDS or --segment N"),
    }
    .with_context(|| format!("{}: no such segment ({} segments)", cmd.file.display(), qitems.len()))?;
    let query = qpool.descriptors[q].clone().with_context(|| format!("segment {q} is too short to describe"))?;
    let (_, items, pool) = pool(&cmd.library, &cmd.seg, &cmd.read)?;
    let same = |i: &Item| i.index == q && same_file(&i.file, &cmd.file);
    let mut ranked: Vec<(f64, &Item)> = items
        .iter()
        .zip(&pool.descriptors)
        .filter(|(i, _)| !same(i))
        .filter_map(|(i, d)| {
            let d = d.as_ref().filter(|d| d.len() == query.len())?;
            Some((bevy_mocap_seg::kinds::distance(&query, d), i))
        })
        .collect();
    ranked.sort_by(|a, b| a.0.total_cmp(&b.0));
    ranked.truncate(cmd.top);
    if cmd.json {
        let doc = json!({
            "query": item_json(&qitems[q]),
            "results": ranked.iter().map(|(d, i)| { let mut v = item_json(i); v["distance"] = json!(d); v }).collect::<Vec<_>>(),
        });
        println!("{}", serde_json::to_string_pretty(&doc)?);
    } else {
        println!("nearest to {}:", describe(&qitems[q]));
        for (d, i) in &ranked {
            println!("  {d:8.4}  {}", describe(i));
        }
    }
    Ok(())
}

fn same_file(a: &std::path::Path, b: &std::path::Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    }
}

fn describe(i: &Item) -> String {
    format!("{} segment {} ({:.2}-{:.2} s)", i.file.display(), i.index, i.start, i.end)
}

fn item_json(i: &Item) -> serde_json::Value {
    json!({ "file": i.file.display().to_string(), "segment": i.index, "start_time": i.start, "end_time": i.end })
}
