//! `kinds`: the segments of one or more takes (files, folders of them, or library indexes
//! written by `batch`) grouped into kinds across all of them: which segments, in which files
//! and at which times, are the same kind of motion, and a representative of each kind.
//! `find`: the segments of such a library nearest a query (a segment or a time range).

use super::{ReadArgs, SegArgs};
use anyhow::{Context, Result, bail};
use bevy_mocap_seg::analysis::{self, prepare};
use bevy_mocap_seg::kinds::{KindOptions, descriptor};
use bevy_mocap_seg::library::{self, Library};
use bevy_mocap_seg::method::body::FeatureKind;
use bevy_mocap_seg::motion;
use clap::Args;
use serde_json::json;
use std::path::{Path, PathBuf};

/// `mocap-seg kinds`.
#[derive(Args, Debug)]
pub struct KindsCmd {
    /// Motion files, folders (every motion file below, recursively) or library folders
    /// written by `batch` (their segments are read, not recomputed).
    #[arg(required = true, help = format!("Motion files ({}), folders (every motion file below, recursively) or library folders written by `batch` (their segments are read, not recomputed)", motion::format::extension_list()))]
    pub paths: Vec<PathBuf>,
    /// Print JSON instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Groups are one kind while they differ at most this many times as much as the two
    /// halves of a typical segment do.
    #[arg(long, default_value_t = KindOptions::default().factor)]
    pub factor: f64,
    /// A walk or a run is of the kind of its locomotion (gait, direction, turn) whatever its
    /// style; the rest grouped by pose: for libraries of locomotion takes.
    #[arg(long)]
    pub by_locomotion: bool,
    #[command(flatten)]
    pub seg: SegArgs,
    #[command(flatten)]
    pub read: ReadArgs,
}

pub fn kinds(cmd: &KindsCmd) -> Result<()> {
    if !(cmd.factor.is_finite() && cmd.factor >= 0.0) {
        bail!("--factor must be a number >= 0, got {}", cmd.factor);
    }
    let mut lib = pool(&cmd.paths, &cmd.seg, &cmd.read)?;
    if !lib.group_as(cmd.factor, cmd.by_locomotion) {
        bail!(library::MIXED_SKELETONS);
    }
    let k = lib.kinds.as_ref().expect("grouped");
    if cmd.json {
        println!("{}", serde_json::to_string_pretty(&lib.kinds_json().expect("grouped"))?);
        return Ok(());
    }
    let items: Vec<(usize, usize)> = lib.items().collect();
    let kinds = k.representative.len();
    let members = |c: usize| items.iter().zip(&k.kind).filter(move |(_, x)| **x == c).map(|(i, _)| *i);
    println!("{} segments of {} files in {kinds} kinds", items.len(), lib.takes.len());
    for c in 0..kinds {
        println!("kind {c}: {} segments, e.g. {}", members(c).count(), describe(&lib, items[k.representative[c]]));
        for m in members(c) {
            println!("    {}", describe(&lib, m));
        }
    }
    Ok(())
}

/// Every take of `paths`: libraries read, motion files (folders walked) segmented and
/// described. File names are as the user would open them (a library's joined to its root).
fn pool(paths: &[PathBuf], seg: &SegArgs, read: &ReadArgs) -> Result<Library> {
    let opts = seg.options(read.points.clone(), false)?;
    if opts.features != FeatureKind::Body {
        bail!("kinds compare body-centric features: drop --method paper / --features world");
    }
    library::pool(paths, &read.load_options(), &opts).map_err(anyhow::Error::msg)
}

/// `mocap-seg find`.
#[derive(Args, Debug)]
pub struct FindCmd {
    /// The motion file holding the query (without one, `--where` lists every segment it
    /// lets through).
    #[arg(help = format!("The motion file holding the query: {}", motion::format::extension_list()), required_unless_present = "conditions")]
    pub file: Option<PathBuf>,
    /// Only segments whose locomotion meets this, e.g. "gait=walk,speed>1.0,turn<-20" (keys:
    /// gait, speed, speed_bh, travel, turn, steps, cadence, flight, double_support, duration,
    /// tag; operators = != < <= > >=; all must hold).
    #[arg(long = "where", value_name = "FILTER")]
    pub conditions: Option<bevy_mocap_seg::library::query::Where>,
    /// The query: the segment of FILE that contains this time (seconds).
    #[arg(long, value_name = "SECONDS", conflicts_with_all = ["segment", "from"])]
    pub at: Option<f64>,
    /// The query: segment number N of FILE.
    #[arg(long, value_name = "N", conflicts_with = "from")]
    pub segment: Option<usize>,
    /// The query: FILE from this time (seconds; with --to).
    #[arg(long, value_name = "SECONDS", requires = "to")]
    pub from: Option<f64>,
    /// The query: FILE up to this time (seconds; with --from).
    #[arg(long, value_name = "SECONDS", requires = "from")]
    pub to: Option<f64>,
    /// Where to look: library folders (from `batch`), motion files or folders of them.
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

/// The segments of the library nearest the query (by descriptor distance); segments of the
/// query's own file that overlap it are left out.
pub fn find(cmd: &FindCmd) -> Result<()> {
    let opts = cmd.seg.options(cmd.read.points.clone(), false)?;
    if opts.features != FeatureKind::Body {
        bail!("find compares body-centric features: drop --method paper / --features world");
    }
    let passes =
        |lib: &Library, t: usize, s: usize| cmd.conditions.as_ref().is_none_or(|w| lib.takes[t].segments[s].meets(w));
    let Some(file) = &cmd.file else {
        // no query: every segment the filter lets through, in take order
        let filter = cmd.conditions.as_ref().context("give a query FILE or --where FILTER")?;
        let lib = pool(&cmd.library, &cmd.seg, &cmd.read)?;
        let doc = lib.where_json(filter);
        if cmd.json {
            println!("{}", serde_json::to_string_pretty(&doc)?);
        } else {
            let items: Vec<(usize, usize)> = lib.items().filter(|&(t, s)| passes(&lib, t, s)).collect();
            println!("{} of {} segments:", items.len(), lib.len());
            for &i in &items {
                println!("  {}", describe(&lib, i));
            }
        }
        return Ok(());
    };
    let name = file.display().to_string();
    let clip = motion::load(file, &cmd.read.load_options())?;
    let p = prepare(&clip, opts.points.as_deref(), opts.fps).with_context(|| name.clone())?;
    let a = analysis::analyze_prepared(&p, &opts).with_context(|| name.clone())?;
    let segs = &a.levels[0].segments;
    let pick = |s: Option<usize>| s.with_context(|| format!("{name}: no such segment ({} segments)", segs.len()));
    // a segment's descriptor is the analysis' own; a range is described from the features
    let segment = match (cmd.at, cmd.segment, cmd.from.zip(cmd.to)) {
        (Some(t), None, None) if t.is_finite() => {
            Some(pick(segs.iter().position(|s| t >= s.start_time && t < s.end_time))?)
        }
        (None, Some(n), None) => Some(pick((n < segs.len()).then_some(n))?),
        (None, None, Some((a, b))) if a.is_finite() && b.is_finite() && a < b => None,
        _ => bail!("give the query as --at SECONDS, --segment N, or --from SECONDS --to SECONDS (from < to)"),
    };
    let (from, to, label, query) = match (segment, cmd.from.zip(cmd.to)) {
        (Some(k), _) => {
            let s = &segs[k];
            let d = a.levels[0].described.as_ref().and_then(|d| d.descriptors[k].clone());
            (s.start_time, s.end_time, format!("segment {}", s.index), d)
        }
        (None, Some((from, to))) => {
            let (features, dim) = analysis::feature_frames(&p.clip, &opts)?;
            let frame = |t: f64| ((t * opts.fps).round().max(0.0) as usize).min(p.clip.frames);
            let d = descriptor(&features, dim, frame(from), frame(to), KindOptions::default().trim);
            (from, to, "range".to_string(), d)
        }
        (None, None) => unreachable!("a range query has both ends"),
    };
    let query = query.with_context(|| format!("{name}: {from:.2}-{to:.2} s is too short to describe"))?;
    let started = std::time::Instant::now();
    let lib = pool(&cmd.library, &cmd.seg, &cmd.read)?;
    let loaded = started.elapsed().as_secs_f64();
    let own = |f: &str| same_file(Path::new(f), file);
    let overlaps = |t: usize, s: usize| {
        let e = &lib.takes[t].segments[s];
        (e.end_time.min(to) - e.start_time.max(from) > 1e-9 && own(&lib.takes[t].file)) || !passes(&lib, t, s)
    };
    let started = std::time::Instant::now();
    let hits = lib.nearest(&query, cmd.top, &overlaps);
    let searched = started.elapsed().as_secs_f64();
    let hit_json = |h: &library::Hit| {
        let mut v = lib.item_json((h.take, h.segment));
        v["distance"] = json!(h.distance);
        v
    };
    if cmd.json {
        let doc = json!({
            "query": { "file": name, "start_time": from, "end_time": to },
            "library_segments": lib.len(),
            "results": hits.iter().map(hit_json).collect::<Vec<_>>(),
        });
        println!("{}", serde_json::to_string_pretty(&doc)?);
    } else {
        println!("nearest to {name} {label} ({from:.2}-{to:.2} s) among {} segments:", lib.len());
        for h in &hits {
            println!("  {:8.4}  {}", h.distance, describe(&lib, (h.take, h.segment)));
        }
    }
    eprintln!("library read in {loaded:.2} s, searched in {:.1} ms", searched * 1e3);
    Ok(())
}

fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    }
}

fn describe(lib: &Library, (t, s): (usize, usize)) -> String {
    let e = &lib.takes[t].segments[s];
    let tags = e.auto_tags();
    let moves = if tags.is_empty() { String::new() } else { format!(" [{}]", tags.join(" ")) };
    format!("{} segment {} ({:.2}-{:.2} s){moves}", lib.takes[t].file, e.segment, e.start_time, e.end_time)
}

/// `mocap-seg bench --library N`: a synthetic library of `n` segments (CMU skeleton width,
/// 300 kinds) grouped, written, read back and searched, with the time of each step.
pub fn bench_library(n: usize) -> Result<()> {
    use bevy_mocap_seg::kinds::adjusted_rand_index;
    use std::time::Instant;
    if !(100..=1_000_000).contains(&n) {
        bail!("--library takes 100 to 1000000 segments, got {n}");
    }
    let width = 2 * bevy_mocap_seg::method::body::BodyFeatures::dim_for(31);
    let (mut lib, truth) = bevy_mocap_seg::bench::synthetic_library(n, 300, width, 1);
    let t = Instant::now();
    lib.group(KindOptions::default().factor);
    let group = t.elapsed().as_secs_f64();
    let k = lib.kinds.as_ref().expect("one width");
    let ari = adjusted_rand_index(&k.kind, &truth);
    let dir = std::env::temp_dir().join(format!("mocap-seg-bench-library-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let t = Instant::now();
    lib.write(&dir)?;
    let write = t.elapsed().as_secs_f64();
    let bytes: u64 = [library::INDEX, library::DESCRIPTORS]
        .iter()
        .filter_map(|f| dir.join(f).metadata().ok())
        .map(|m| m.len())
        .sum();
    let t = Instant::now();
    let back = Library::read(&dir)?.context("the library just written")?;
    let read = t.elapsed().as_secs_f64();
    std::fs::remove_dir_all(&dir)?;
    let queries: Vec<(usize, usize)> = back.items().step_by((n / 100).max(1)).take(100).collect();
    let t = Instant::now();
    let mut same_kind = 0;
    for &(qt, qs) in &queries {
        let q = back.takes[qt].described.descriptors[qs].clone().context("synthetic segments are described")?;
        let hits = back.nearest(&q, 10, &|t, s| (t, s) == (qt, qs));
        let index = |t: usize, s: usize| back.takes[..t].iter().map(|t| t.segments.len()).sum::<usize>() + s;
        same_kind += hits.iter().filter(|h| truth[index(h.take, h.segment)] == truth[index(qt, qs)]).count();
    }
    let find = t.elapsed().as_secs_f64() / queries.len() as f64;
    println!("library of {n} segments ({width} values each, 300 true kinds), one thread:");
    println!("  group into kinds  {group:8.2} s   {} kinds, ARI vs the true kinds {ari:.3}", k.representative.len());
    println!("  write             {write:8.2} s   {:.1} MB", bytes as f64 / 1e6);
    println!("  read              {read:8.2} s");
    println!(
        "  find (top 10)     {:8.1} ms per query, {:.0}% of results of the query's true kind",
        find * 1e3,
        100.0 * same_kind as f64 / (10 * queries.len()) as f64
    );
    Ok(())
}
