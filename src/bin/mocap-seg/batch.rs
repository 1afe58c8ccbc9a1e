//! `batch`: segment every motion file under a folder, in parallel, with per-file results
//! and a summary; one bad file never stops the batch. The results folder also gets the
//! library index (`library.json`, `library.f32`: every segment's descriptor and kind),
//! which a later run extends: up-to-date files keep their stored descriptors.

use super::SegArgs;
use anyhow::{Context, Result, bail};
use bevy_mocap_seg::analysis;
use bevy_mocap_seg::document::{AnyDocument, SegmentsDocument};
use bevy_mocap_seg::kinds::KindOptions;
use bevy_mocap_seg::library::{self, Library, Take};
use bevy_mocap_seg::motion::{self, Format, LoadOptions};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde_json::json;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Instant, SystemTime};

/// `mocap-seg batch`.
#[derive(Args, Debug)]
pub struct BatchCmd {
    /// Folder to search (recursively) for motion files.
    #[arg(help = format!("Folder to search (recursively) for motion files: {}", motion::format::extension_list()))]
    pub dir: PathBuf,
    /// The library's kinds: a walk or a run of the kind of its locomotion (gait, direction,
    /// turn) whatever its style (`kinds --by-locomotion`), for libraries of locomotion takes.
    #[arg(long)]
    pub kinds_by_locomotion: bool,
    /// Folder for the per-file results (`<file>.json`) and `summary.csv` / `summary.json`.
    #[arg(long, value_name = "RESULTS")]
    pub out: PathBuf,
    #[command(flatten)]
    pub seg: SegArgs,
    /// Point selection applied to every file (names or glob patterns).
    #[arg(long, value_name = "LIST")]
    pub points: Option<String>,
    /// Source frame rate for CSV files without a time column (and AMC, default 120).
    #[arg(long, value_name = "F")]
    pub source_fps: Option<f64>,
    /// Process files whose results are up to date too.
    #[arg(long)]
    pub force: bool,
    /// Worker threads [default: all cores].
    #[arg(long)]
    pub jobs: Option<usize>,
}

/// What happened to one file.
struct Outcome {
    rel: String,
    status: &'static str,
    duration: Option<f64>,
    source_frames: Option<usize>,
    analysis_frames: Option<usize>,
    segments: Option<usize>,
    realtime_factor: Option<f64>,
    error: Option<String>,
    /// Its segments for the library (none for the paper's world features).
    take: Option<Take>,
}

fn mtime(p: &Path) -> Option<SystemTime> {
    std::fs::metadata(p).and_then(|m| m.modified()).ok()
}

/// Runs the batch; exit code 0 when every file is done, 1 when some failed, 2 when none ran.
pub fn batch(cmd: &BatchCmd) -> Result<ExitCode> {
    if !cmd.dir.is_dir() {
        bail!("{}: not a folder", cmd.dir.display());
    }
    let opts = cmd.seg.options(cmd.points.clone(), false)?;
    // fixed windows are checked now; an automatic one is chosen per clip
    for l in opts.levels.iter().filter(|l| !matches!(l.window, bevy_mocap_seg::segment::Width::Auto(_))) {
        l.resolve(opts.fps)?;
    }
    std::fs::create_dir_all(&cmd.out).with_context(|| format!("cannot create {}", cmd.out.display()))?;
    let files = bevy_mocap_seg::motion::walk::walk_files(&cmd.dir, Some(&cmd.out), &motion::format::is_motion_file);
    if files.is_empty() {
        bail!("{}: no motion files found", cmd.dir.display());
    }
    // the settings that decide a result: a result made with others is out of date
    let settings_key = format!("{:?} source fps {:?}", opts, cmd.source_fps);
    let library_key = format!("{opts:?}");
    let old = match Library::read(&cmd.out) {
        Ok(Some(l)) if l.settings == library_key => Some(l),
        Ok(_) => None,
        Err(e) => {
            eprintln!("note: {e}; the library index is rebuilt");
            None
        }
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(cmd.jobs.unwrap_or(0))
        .build()
        .context("cannot start worker threads")?;
    let terminal = std::io::stderr().is_terminal();
    let bar = if terminal {
        let b = ProgressBar::new(files.len() as u64);
        b.set_style(
            ProgressStyle::with_template("{bar:40} {pos}/{len} files  {elapsed_precise}  {msg}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        b
    } else {
        ProgressBar::hidden()
    };
    let start = Instant::now();
    let outcomes: Vec<Outcome> = pool.install(|| {
        files
            .par_iter()
            .map(|file| {
                let rel = file.strip_prefix(&cmd.dir).unwrap_or(file).to_string_lossy().to_string();
                let result_path = cmd.out.join(format!("{rel}.json"));
                // a panic in one file must not end the batch
                let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    process(file, &rel, &result_path, &opts, &settings_key, old.as_ref(), cmd)
                }))
                .unwrap_or_else(|_| failed(&rel, "internal error while processing this file".into()));
                if terminal {
                    bar.inc(1);
                    bar.set_message(rel.clone());
                } else {
                    match &outcome.error {
                        Some(e) => eprintln!("failed {rel}: {e}"),
                        None => eprintln!("{} {rel}", outcome.status),
                    }
                }
                outcome
            })
            .collect()
    });
    bar.finish_and_clear();
    let wall = start.elapsed().as_secs_f64();
    write_summary(&cmd.out, &outcomes)?;
    write_library(cmd, library_key, &outcomes)?;
    let failed = outcomes.iter().filter(|o| o.error.is_some()).count();
    let done = outcomes.len() - failed;
    // (an empty f64 sum is -0.0: start from +0.0)
    let hours: f64 =
        outcomes.iter().filter(|o| o.status == "ok").filter_map(|o| o.duration).fold(0.0, |a, d| a + d) / 3600.0;
    let processed = outcomes.iter().filter(|o| o.status == "ok").count();
    eprintln!(
        "{} files: {} segmented, {} up to date, {failed} failed in {wall:.1} s ({:.1} files/min, {:.2} mocap hours/min); summary in {}",
        outcomes.len(),
        processed,
        done - processed,
        processed as f64 / wall.max(1e-9) * 60.0,
        hours / wall.max(1e-9) * 60.0,
        cmd.out.join("summary.csv").display()
    );
    Ok(if failed == 0 {
        ExitCode::SUCCESS
    } else if done > 0 {
        ExitCode::from(1)
    } else {
        ExitCode::from(2)
    })
}

fn failed(rel: &str, error: String) -> Outcome {
    Outcome {
        rel: rel.to_string(),
        status: "failed",
        duration: None,
        source_frames: None,
        analysis_frames: None,
        segments: None,
        realtime_factor: None,
        error: Some(error),
        take: None,
    }
}

/// The library index of every file done (in file order), its kinds formed over all of them.
fn write_library(cmd: &BatchCmd, settings: String, outcomes: &[Outcome]) -> Result<()> {
    let root = cmd.dir.canonicalize().unwrap_or_else(|_| cmd.dir.clone());
    let mut lib = Library::new(root, settings);
    lib.takes = outcomes.iter().filter_map(|o| o.take.clone()).collect();
    if lib.takes.is_empty() {
        return Ok(()); // world features (--method paper) or nothing done: no descriptors
    }
    let start = Instant::now();
    if !lib.group_as(KindOptions::default().factor, cmd.kinds_by_locomotion) {
        eprintln!("note: the files' skeletons differ in their number of points: the library has no kinds");
    }
    // the user's tags stay with their segments (those of a changed take with the new segments
    // that cover them)
    if let Ok(Some(old)) = Library::read(&cmd.out) {
        lib.keep_tags(&old);
    }
    lib.write(&cmd.out)?;
    let kinds = lib.kinds.as_ref().map_or(0, |k| k.representative.len());
    eprintln!(
        "library: {} segments of {} files in {kinds} kinds (grouped in {:.2} s), {}",
        lib.len(),
        lib.takes.len(),
        start.elapsed().as_secs_f64(),
        cmd.out.join(library::INDEX).display()
    );
    Ok(())
}

fn process(
    file: &Path,
    rel: &str,
    result_path: &Path,
    opts: &analysis::AnalysisOptions,
    settings_key: &str,
    old: Option<&Library>,
    cmd: &BatchCmd,
) -> Outcome {
    // up to date needs the stored descriptors too, else the file is segmented again
    let stored = old.and_then(|l| l.take(rel));
    if !cmd.force
        && (stored.is_some() || opts.features != bevy_mocap_seg::method::body::FeatureKind::Body)
        && let Some(mut o) = up_to_date(file, rel, result_path, settings_key)
    {
        o.take = stored.cloned();
        return o;
    }
    let load = LoadOptions { source_fps: cmd.source_fps, ..Default::default() };
    let clip = match motion::load(file, &load) {
        Ok(c) => c,
        Err(e) => return failed(rel, e.to_string()),
    };
    let a = match analysis::analyze(&clip, opts) {
        Ok(a) => a,
        Err(e) => return failed(rel, format!("{}: {e}", file.display())),
    };
    let doc = SegmentsDocument {
        batch_settings: Some(settings_key.to_string()),
        ..SegmentsDocument::of(file, clip.format, &a)
    };
    let write = result_path
        .parent()
        .map_or(Ok(()), std::fs::create_dir_all)
        .and_then(|_| std::fs::write(result_path, serde_json::to_string_pretty(&doc).unwrap_or_default()));
    if let Err(e) = write {
        return failed(rel, format!("cannot write {}: {e}", result_path.display()));
    }
    Outcome {
        rel: rel.to_string(),
        status: "ok",
        duration: Some(a.timing.data_seconds),
        source_frames: Some(a.source_frames),
        analysis_frames: Some(a.frames),
        segments: Some(a.levels[0].segments.len()),
        realtime_factor: Some(a.timing.realtime_factor).filter(|r| r.is_finite()),
        error: None,
        take: Take::from_analysis(rel.to_string(), &a),
    }
}

/// The stored result, when it is newer than the file (and its skeleton) and was made with
/// the same settings.
fn up_to_date(file: &Path, rel: &str, result_path: &Path, settings_key: &str) -> Option<Outcome> {
    let result_time = mtime(result_path)?;
    let mut inputs = vec![mtime(file)?];
    let companion = match Format::from_path(file) {
        Some(format) => motion::read::companion_path(format, file, None).ok()?,
        None => None,
    };
    if let Some(companion) = companion {
        inputs.push(mtime(&companion)?);
    }
    if inputs.iter().any(|t| *t > result_time) {
        return None;
    }
    let AnyDocument::Segments(doc) = AnyDocument::from_json(&std::fs::read_to_string(result_path).ok()?).ok()? else {
        return None;
    };
    if doc.batch_settings.as_deref() != Some(settings_key) {
        return None;
    }
    Some(Outcome {
        rel: rel.to_string(),
        status: "up to date",
        duration: doc.timing.map(|t| t.data_seconds),
        source_frames: doc.source.as_ref().map(|s| s.frames),
        analysis_frames: doc.analysis.map(|a| a.frames),
        segments: Some(doc.levels[0].segments.len()),
        realtime_factor: doc.timing.map(|t| t.realtime_factor).filter(|r| r.is_finite()),
        error: None,
        take: None,
    })
}

fn write_summary(out: &Path, outcomes: &[Outcome]) -> Result<()> {
    use std::fmt::Write as _;
    let opt = |v: Option<String>| v.unwrap_or_default();
    let mut csv = String::from("file,status,duration_s,source_frames,analysis_frames,segments,realtime_factor,error\n");
    for o in outcomes {
        let quoted = |s: &str| format!("\"{}\"", s.replace('"', "\"\""));
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{}",
            quoted(&o.rel),
            o.status,
            opt(o.duration.map(|v| format!("{v:.3}"))),
            opt(o.source_frames.map(|v| v.to_string())),
            opt(o.analysis_frames.map(|v| v.to_string())),
            opt(o.segments.map(|v| v.to_string())),
            opt(o.realtime_factor.map(|v| format!("{v:.1}"))),
            o.error.as_deref().map(quoted).unwrap_or_default()
        );
    }
    let json: Vec<serde_json::Value> = outcomes
        .iter()
        .map(|o| {
            json!({
                "file": o.rel, "status": o.status, "duration_s": o.duration, "source_frames": o.source_frames,
                "analysis_frames": o.analysis_frames, "segments": o.segments,
                "realtime_factor": o.realtime_factor, "error": o.error,
            })
        })
        .collect();
    std::fs::write(out.join("summary.csv"), csv).context("cannot write summary.csv")?;
    std::fs::write(out.join("summary.json"), serde_json::to_string_pretty(&json)?)
        .context("cannot write summary.json")?;
    Ok(())
}
