//! `eval`: score boundaries against human labels (docs/EVALUATION.md), for one
//! take, a folder of takes, or a sweep of any segmentation option.

mod report;
mod sweep;

use super::{ReadArgs, SegArgs, write_output};
use anyhow::{Context, Result, bail};
use bevy_mocap_seg::analysis::{self, AnalysisOptions};
use bevy_mocap_seg::eval::crops::{CropSpec, crop_spans, crop_truth};
use bevy_mocap_seg::eval::labels::{DEFAULT_BLOCK_RATE, LabelFormat, Truth, ZHOU_RATE, read_labels, take_name};
use bevy_mocap_seg::eval::{self, Scores};
use bevy_mocap_seg::motion::walk::walk_files;
use bevy_mocap_seg::motion::{self, Format};
use clap::{Args, ValueEnum};
use rayon::prelude::*;
use report::{kinds_mean, mean_cells, mean_header, table, take_json};
use serde_json::json;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use sweep::{describe, strip_sweeps, sweep_grid};

/// `mocap-seg eval`.
#[derive(Args, Debug, Clone)]
pub struct EvalCmd {
    /// What to score: motion files (segmented now with the options below), result files
    /// (`segment`/`cut` JSON, or CSV/text lists of boundary times), or folders of either.
    #[arg(required = true, help = format!("What to score: motion files ({}; segmented now with the options below), result files (`segment`/`cut` JSON, or CSV/text lists of boundary times), or folders of either", bevy_mocap_seg::motion::format::extension_list()))]
    pub inputs: Vec<PathBuf>,
    /// Human labels: a Zhou/HACA file, per-frame or per-block label files, lists of times,
    /// or folders of `*labels*.txt` files (repeatable). `<take>_labels.txt` beside an input
    /// is found without it.
    #[arg(long, value_name = "FILE|DIR")]
    pub labels: Vec<PathBuf>,
    /// Layout of the label files [default: detected].
    #[arg(long, value_enum, default_value = "auto")]
    pub labels_format: LabelsFormatArg,
    /// Labels per second of per-frame/per-block files (10 for the mocap6 labels), or frames
    /// per second of a Zhou file's frame numbers (120).
    #[arg(long, value_name = "HZ")]
    pub label_rate: Option<f64>,
    /// Take name to look up in the labels, for a single input whose file name differs.
    #[arg(long)]
    pub take: Option<String>,
    /// Matching tolerances in seconds, comma-separated.
    #[arg(long, value_name = "LIST", default_value = "0.5,1")]
    pub tolerance: String,
    /// Duration of a take whose labels and results give none (a plain list of times), seconds.
    #[arg(long, value_name = "SECONDS")]
    pub duration: Option<f64>,
    /// Score every value of an option: `NAME=START:END:STEP` or `NAME=V1,V2,...`, where NAME
    /// is any segmentation option without dashes (window, theta, min-segment, ...).
    /// Repeat for a grid.
    #[arg(long, value_name = "NAME=VALUES")]
    pub sweep: Vec<String>,
    /// With --sweep: leave-one-take-out, each take scored with the values that do best on
    /// the other takes (mean of F1 at the widest tolerance and covering), for an honest figure.
    #[arg(long, requires = "sweep")]
    pub loto: bool,
    /// Score every crop of each motion file instead of the whole take: `MIN:MAX:STEP`
    /// seconds (lengths MIN, MIN+STEP, ... MAX, starting every STEP), labels cropped and
    /// true boundaries within 1 s of a crop's edge dropped. With --loto a take's crops are
    /// held out together.
    #[arg(long, value_name = "MIN:MAX:STEP")]
    pub crops: Option<CropSpec>,
    /// Print the summary as JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Also write the JSON summary to this file (never overwrites without --force).
    #[arg(long, short = 'o', value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Overwrite the output file.
    #[arg(long)]
    pub force: bool,
    #[command(flatten)]
    pub read: ReadArgs,
    #[command(flatten)]
    pub seg: SegArgs,
}

/// Label layouts for `--labels-format`.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum LabelsFormatArg {
    Auto,
    Zhou,
    Blocks,
    Times,
}

/// One input to score and its labels.
struct Job {
    input: PathBuf,
    truth: Truth,
}

/// One take's (or crop's) result.
#[derive(Clone)]
pub(super) struct TakeScore {
    take: String,
    /// The take a crop was cut from (the take itself otherwise): what --loto holds out.
    source: String,
    input: PathBuf,
    scores: Scores,
    window: Option<f64>,
    /// Kinds against the labelled actions (motion files whose labels name actions).
    kinds: Option<eval::kinds::KindScores>,
}

pub fn eval(cmd: &EvalCmd) -> Result<ExitCode> {
    let tolerances = parse_list(&cmd.tolerance, "--tolerance")?;
    if tolerances.iter().any(|t| !(t.is_finite() && *t >= 0.0)) {
        bail!("--tolerance: every tolerance must be a number of seconds >= 0");
    }
    let jobs = find_jobs(cmd)?;
    if cmd.sweep.is_empty() {
        let opts = cmd.seg.options(cmd.read.points.clone(), false)?;
        let takes = score_all(&jobs, cmd, &opts, &tolerances)?;
        let mean = eval::mean(&takes.iter().map(|t| t.scores.clone()).collect::<Vec<_>>());
        let doc = json!({
            "tolerances": tolerances,
            "takes": takes.iter().map(take_json).collect::<Vec<_>>(),
            "mean": mean,
            "kinds_mean": kinds_mean(&takes),
        });
        if cmd.json {
            println!("{}", serde_json::to_string_pretty(&doc)?);
        } else {
            print!("{}", table(&takes, mean.as_ref(), &tolerances));
        }
        if let Some(p) = &cmd.output {
            write_output(Some(p), cmd.force, &(serde_json::to_string_pretty(&doc)? + "\n"))?;
        }
        return Ok(ExitCode::SUCCESS);
    }
    // a sweep: re-read the command line with each value appended (later options win)
    let grid = sweep_grid(&cmd.sweep)?;
    let argv: Vec<String> = std::env::args().collect();
    let base = strip_sweeps(&argv);
    let mut rows = Vec::new();
    let mut per_point: Vec<Vec<TakeScore>> = Vec::new();
    let mut text = String::new();
    for point in &grid {
        let mut args = base.clone();
        for (k, v) in point {
            args.push(format!("--{k}"));
            args.push(v.clone());
        }
        let sub = reparse(&args).with_context(|| format!("--sweep {}", describe(point)))?;
        let opts = sub.seg.options(sub.read.points.clone(), false)?;
        let takes = score_all(&jobs, &sub, &opts, &tolerances)?;
        let mean = eval::mean(&takes.iter().map(|t| t.scores.clone()).collect::<Vec<_>>());
        if let Some(m) = &mean {
            let _ = writeln!(text, "{:<28} {}", describe(point), mean_cells(m));
        }
        rows.push(json!({ "values": point.iter().cloned().collect::<BTreeMap<_, _>>(), "mean": mean,
            "takes": takes.iter().map(take_json).collect::<Vec<_>>() }));
        per_point.push(takes);
    }
    let mut doc = json!({ "tolerances": tolerances, "sweep": rows });
    if cmd.loto {
        let (held, lines) = leave_one_out(&grid, &per_point);
        let mean = eval::mean(&held.iter().map(|t| t.scores.clone()).collect::<Vec<_>>());
        let _ = writeln!(text, "\nleave-one-take-out (each take with the values best on the others):");
        text.push_str(&lines);
        if let Some(m) = &mean {
            let _ = writeln!(text, "{:<28} {}", "held-out mean", mean_cells(m));
        }
        doc["leave_one_take_out"] = json!({ "takes": held.iter().map(take_json).collect::<Vec<_>>(), "mean": mean });
    }
    if cmd.json {
        println!("{}", serde_json::to_string_pretty(&doc)?);
    } else {
        println!("{:<28} {}", "values", mean_header(&tolerances));
        print!("{text}");
    }
    if let Some(p) = &cmd.output {
        write_output(Some(p), cmd.force, &(serde_json::to_string_pretty(&doc)? + "\n"))?;
    }
    Ok(ExitCode::SUCCESS)
}

/// The selection score of a set of takes: mean of F1 at the widest tolerance and covering.
fn objective(takes: &[&TakeScore]) -> f64 {
    let n = takes.len().max(1) as f64;
    takes.iter().map(|t| (t.scores.matches.last().map_or(0.0, |m| m.f1) + t.scores.covering) / 2.0).sum::<f64>() / n
}

/// For each take (with all its crops), the grid point best on the other takes, and the
/// take's scores with it.
fn leave_one_out(grid: &[Vec<(String, String)>], per_point: &[Vec<TakeScore>]) -> (Vec<TakeScore>, String) {
    let mut held = Vec::new();
    let mut text = String::new();
    let Some(first) = per_point.first() else { return (held, text) };
    let mut sources: Vec<&str> = Vec::new();
    for t in first {
        if !sources.contains(&t.source.as_str()) {
            sources.push(&t.source);
        }
    }
    for source in sources {
        let mut best: Option<(usize, f64)> = None;
        for (g, point) in per_point.iter().enumerate() {
            let others: Vec<&TakeScore> = point.iter().filter(|t| t.source != source).collect();
            let o = objective(&others);
            // the first of equal scores: the grid's order decides ties
            if best.is_none_or(|(_, b)| o > b + 1e-12) {
                best = Some((g, o));
            }
        }
        let (g, _) = best.expect("a grid point");
        let mine: Vec<&TakeScore> = per_point[g].iter().filter(|t| t.source == source).collect();
        let m = eval::mean(&mine.iter().map(|t| t.scores.clone()).collect::<Vec<_>>()).expect("a take has a score");
        let (f1, covering) = (m.matches.last().map_or(0.0, |x| x.f1), m.covering);
        let crops = if mine.len() > 1 { format!(" ({} crops)", mine.len()) } else { String::new() };
        let _ =
            writeln!(text, "  {source:<10} with {:<28} F1 {f1:.3} covering {covering:.3}{crops}", describe(&grid[g]));
        held.extend(mine.into_iter().cloned());
    }
    (held, text)
}

fn reparse(args: &[String]) -> Result<EvalCmd> {
    use clap::Parser;
    match super::Cli::try_parse_from(args)?.command {
        Some(super::Command::Eval(c)) => Ok(c),
        _ => bail!("not an eval command"),
    }
}

fn parse_list(s: &str, what: &str) -> Result<Vec<f64>> {
    s.split(',')
        .map(str::trim)
        .filter(|x| !x.is_empty())
        .map(|x| x.parse::<f64>().with_context(|| format!("{what}: '{x}' is not a number")))
        .collect()
}

/// The inputs with their labels.
fn find_jobs(cmd: &EvalCmd) -> Result<Vec<Job>> {
    let format = match cmd.labels_format {
        LabelsFormatArg::Auto => None,
        LabelsFormatArg::Zhou => Some(LabelFormat::Zhou { rate: cmd.label_rate.unwrap_or(ZHOU_RATE) }),
        LabelsFormatArg::Blocks => Some(LabelFormat::Blocks { rate: cmd.label_rate.unwrap_or(DEFAULT_BLOCK_RATE) }),
        LabelsFormatArg::Times => Some(LabelFormat::Times),
    };
    if let Some(r) = cmd.label_rate
        && !(r.is_finite() && r > 0.0)
    {
        bail!("--label-rate must be positive, got {r}");
    }
    let block_rate = cmd.label_rate.unwrap_or(DEFAULT_BLOCK_RATE);
    let mut known: BTreeMap<String, Truth> = BTreeMap::new();
    for l in &cmd.labels {
        let files = if l.is_dir() { label_files(l) } else { vec![l.clone()] };
        if files.is_empty() {
            bail!("{}: no label files (*labels*.txt) in this folder", l.display());
        }
        for f in files {
            for t in read_labels(&f, format, block_rate)? {
                known.insert(t.take.clone(), t);
            }
        }
    }
    let mut inputs = Vec::new();
    for i in &cmd.inputs {
        if i.is_dir() {
            let mut found = input_files(i);
            if found.is_empty() {
                bail!("{}: no motion or result files in this folder", i.display());
            }
            inputs.append(&mut found);
        } else {
            inputs.push(i.clone());
        }
    }
    if cmd.take.is_some() && inputs.len() != 1 {
        bail!("--take names the take of a single input");
    }
    let single = inputs.len() == 1;
    let mut jobs = Vec::new();
    for input in inputs {
        let take = cmd.take.clone().unwrap_or_else(|| take_name(&input));
        let truth = match known.get(&take) {
            Some(t) => Some(t.clone()),
            None => {
                let beside = input.with_file_name(format!("{take}_labels.txt"));
                if beside.is_file() && beside != input {
                    read_labels(&beside, format, block_rate)?.into_iter().next()
                } else {
                    None
                }
            }
        };
        match truth {
            Some(truth) => jobs.push(Job { input, truth }),
            None if single => bail!("{}: no labels for take '{take}' (give --labels, or --take)", input.display()),
            None => eprintln!("note: {}: no labels for take '{take}', skipped", input.display()),
        }
    }
    if jobs.is_empty() {
        bail!("no input has labels");
    }
    Ok(jobs)
}

/// `*labels*.txt` under a folder, sorted.
fn label_files(dir: &Path) -> Vec<PathBuf> {
    walk_files(dir, None, &|p| {
        let name = p.file_name().map(|n| n.to_string_lossy().to_lowercase()).unwrap_or_default();
        name.contains("labels") && name.ends_with(".txt")
    })
}

/// Motion files and result JSON under a folder, sorted.
fn input_files(dir: &Path) -> Vec<PathBuf> {
    walk_files(dir, None, &|p| {
        let Some(f) = Format::from_path(p) else {
            return p.extension().is_some_and(|e| e == "json");
        };
        // a marker CSV is a motion file; label files are not inputs
        !(f == Format::Csv && p.to_string_lossy().contains("labels"))
    })
}

fn score_all(jobs: &[Job], cmd: &EvalCmd, opts: &AnalysisOptions, tolerances: &[f64]) -> Result<Vec<TakeScore>> {
    let per_job: Vec<Vec<TakeScore>> =
        jobs.par_iter().map(|j| score_job(j, cmd, opts, tolerances)).collect::<Result<_>>()?;
    Ok(per_job.into_iter().flatten().collect())
}

/// A job's scores: the whole take, or with --crops each of its crops (motion files only).
fn score_job(job: &Job, cmd: &EvalCmd, opts: &AnalysisOptions, tolerances: &[f64]) -> Result<Vec<TakeScore>> {
    if Format::from_path(&job.input).is_none() {
        if cmd.crops.is_some() {
            bail!("{}: --crops needs motion files (a result file cannot be cropped)", job.input.display());
        }
        return Ok(vec![score_result_file(job, cmd, tolerances)?]);
    }
    let clip = motion::load(&job.input, &cmd.read.load_options())?;
    let Some(spec) = cmd.crops else {
        return Ok(vec![score_clip(&clip, job, &job.truth, opts, tolerances, &job.input.display().to_string())?]);
    };
    // crops within both the motion and its labels
    let duration = job.truth.duration.map_or(clip.data_seconds(), |d| d.min(clip.data_seconds()));
    let spans = crop_spans(duration, spec).map_err(|e| anyhow::anyhow!("{}: --crops: {e}", job.input.display()))?;
    spans
        .into_iter()
        .map(|(start, end)| {
            let range = (start * clip.fps).round() as usize..(end * clip.fps).round() as usize;
            let truth = crop_truth(&job.truth, start, end);
            let what = format!("{} (the crop {start}-{end} s)", job.input.display());
            score_clip(&clip.frames_in(range), job, &truth, opts, tolerances, &what)
        })
        .collect()
}

/// Segments a clip now and scores it against `truth`; errors name the clip as `what`.
fn score_clip(
    clip: &motion::Clip,
    job: &Job,
    truth: &Truth,
    opts: &AnalysisOptions,
    tolerances: &[f64],
    what: &str,
) -> Result<TakeScore> {
    // prepared once: the analysis and the kinds' descriptors read the same frames
    let p = analysis::prepare(clip, opts.points.as_deref(), opts.fps).with_context(|| what.to_string())?;
    let a = analysis::analyze_prepared(&p, opts).with_context(|| what.to_string())?;
    let l = &a.levels[0];
    let own_kinds: Option<Vec<usize>> = l.segments.iter().map(|s| s.kind).collect();
    let kinds = match own_kinds {
        Some(own) if !truth.actions.is_empty() => {
            let (features, dim) = analysis::feature_frames(&p.clip, opts)?;
            let spans: Vec<(usize, usize)> = l.segments.iter().map(|s| (s.start_frame, s.end_frame)).collect();
            eval::kinds::kind_scores(&features, dim, opts.fps, truth, Some((&spans, &own)))
        }
        _ => None,
    };
    let predicted: Vec<f64> = l.boundaries.iter().map(|b| b.time).collect();
    let duration = truth.duration.unwrap_or(a.frames as f64 / a.fps);
    Ok(TakeScore {
        take: truth.take.clone(),
        source: job.truth.take.clone(),
        input: job.input.clone(),
        scores: eval::score(&predicted, &truth.boundaries, duration, tolerances),
        window: Some(l.params.n_nov as f64 / a.fps),
        kinds,
    })
}

/// Scores a result file (segment/cut JSON, or a list of times).
fn score_result_file(job: &Job, cmd: &EvalCmd, tolerances: &[f64]) -> Result<TakeScore> {
    let t = read_labels(&job.input, Some(LabelFormat::Times), DEFAULT_BLOCK_RATE)?
        .into_iter()
        .next()
        .context("no boundaries")?;
    let duration = job.truth.duration.or(t.duration).or(cmd.duration).with_context(|| {
        format!("{}: the take's duration is unknown (give --duration SECONDS)", job.input.display())
    })?;
    Ok(TakeScore {
        take: job.truth.take.clone(),
        source: job.truth.take.clone(),
        input: job.input.clone(),
        scores: eval::score(&t.boundaries, &job.truth.boundaries, duration, tolerances),
        window: None,
        kinds: None,
    })
}
