//! `mocap-seg`: segment motion capture files from the command line.
//!
//! A thin layer over the library: argument parsing, file output and error reporting.
//! Every failure prints one `error:` line and exits with code 2.

mod args;
mod batch;
mod bench_take;
mod clips;
mod contacts;
mod eval;
mod gait;
mod kinds;
mod library;
mod live;
#[cfg(feature = "viewer")]
mod view;

use anyhow::{Context, Result, bail};
pub use args::{InputArgs, OutFormat, ReadArgs, SegArgs};
use bevy_mocap_seg::analysis;
use bevy_mocap_seg::bench::{PAPER_TABLE_1, run_setting};
use bevy_mocap_seg::document::SegmentsDocument;
use bevy_mocap_seg::export;
use bevy_mocap_seg::motion::{self, Clip, Format};
use clap::{Args, Parser, Subcommand};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Cut motion capture into segments with Mendoza's online novelty algorithm.
///
/// Without a command, opens the viewer on the bundled CMU clip (assets/86_01.amc); built
/// without the viewer, segments it and prints the result.
#[derive(Parser, Debug)]
#[command(name = "mocap-seg", version, about, long_about, args_override_self = true)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Segment a motion file and print boundaries and segments (JSON or CSV).
    Segment(SegmentCmd),
    /// Write the world positions of a motion file as CSV (time,POINT.x,POINT.y,POINT.z,...).
    Positions(PositionsCmd),
    /// Find when each foot is on the ground (contacts, Foot Strike and Foot Off), as JSON.
    Contacts(contacts::ContactsCmd),
    /// Score the foot events of gait trials (C3D) against the events their lab annotated.
    ContactsEval(gait::ContactsEvalCmd),
    /// Find the loop of each segment that repeats (in and out frames, seam errors), as JSON.
    Loops(contacts::LoopsCmd),
    /// Cut a take into one clip per segment, in its own format where it can be written (else BVH), plus segments.json.
    Cut(clips::CutCmd),
    /// Convert a skeleton take (any format but the marker captures) to BVH.
    Convert(clips::ConvertCmd),
    /// Plot the smoothed novelty, boundaries and segments of each level to a PNG.
    Plot(clips::PlotCmd),
    /// Segment every motion file under a folder, in parallel, with a summary.
    Batch(batch::BatchCmd),
    /// Score boundaries (a result file or a motion file segmented now) against human labels.
    Eval(eval::EvalCmd),
    /// Segment frames as they arrive (CSV rows or a BVH stream, from standard input or TCP).
    Live(live::LiveCmd),
    /// Group the segments of takes (files or folders) into kinds of motion across all of them.
    Kinds(kinds::KindsCmd),
    /// Find the segments of a library most like one segment of a take.
    Find(kinds::FindCmd),
    /// Export a `batch` library for a game: one GLB of clips, a database, matching features.
    Library(library::LibraryCmd),
    /// Tag a segment of a `batch` library, or every segment of a kind (kept by later batches).
    Tag(library::TagCmd),
    /// Time the 13 settings of the paper's Table 1 on synthetic motion (build with --release).
    Bench(BenchCmd),
    /// Open the viewer: the clip playing, its segments on a timeline [default: the bundled clip].
    #[cfg(feature = "viewer")]
    View(view::ViewCmd),
}

#[derive(Args, Debug)]
struct SegmentCmd {
    #[command(flatten)]
    input: InputArgs,
    #[command(flatten)]
    seg: SegArgs,
    /// Output format.
    #[arg(long, value_enum, default_value = "json")]
    format: OutFormat,
    /// Include the smoothed novelty curve per analysis frame (JSON only).
    #[arg(long)]
    curves: bool,
    /// Write to this file instead of standard output (never overwrites without --force).
    #[arg(long, short = 'o', value_name = "FILE")]
    output: Option<PathBuf>,
    /// Overwrite the output file if it exists.
    #[arg(long)]
    force: bool,
    /// C3D input: also write a copy of it with one event per boundary (context General,
    /// label "Segment N"; existing events kept), and the segments as `<OUT>.segments.json`.
    #[arg(long, value_name = "OUT.c3d")]
    write_events: Option<PathBuf>,
    /// With --write-events: also write each foot's "Foot Strike" and "Foot Off" (contexts
    /// Left and Right), as `mocap-seg contacts` finds them with its defaults.
    #[arg(long, requires = "write_events")]
    contacts: bool,
}

#[derive(Args, Debug)]
struct PositionsCmd {
    #[command(flatten)]
    input: InputArgs,
    /// Resample to this rate [default: the source rate].
    #[arg(long)]
    fps: Option<f64>,
    /// Fill marker gaps (NaN or exact 0) as the segmenter does, instead of leaving them.
    #[arg(long)]
    fill_gaps: bool,
    /// Write to this file instead of standard output (never overwrites without --force).
    #[arg(long, short = 'o', value_name = "FILE")]
    output: Option<PathBuf>,
    /// Overwrite the output file if it exists.
    #[arg(long)]
    force: bool,
}

#[derive(Args, Debug)]
struct BenchCmd {
    /// Seconds of synthetic motion per setting.
    #[arg(long, default_value_t = 300.0)]
    seconds: f64,
    /// Instead: time the library of this many synthetic segments (grouping into kinds,
    /// writing, reading, `find`), e.g. 100000.
    #[arg(long, value_name = "SEGMENTS")]
    library: Option<usize>,
    /// Instead: time a real take with the defaults and the paper's method (the file on
    /// every core and on one, and streamed live), loading left out.
    #[arg(long, value_name = "FILE", conflicts_with = "library")]
    take: Option<PathBuf>,
    /// Runs per figure of --take (each figure is their median).
    #[arg(long, default_value_t = 30, requires = "take")]
    repeat: usize,
}

/// The bundled clip `mocap-seg` segments when run without a command.
fn bundled_clip() -> PathBuf {
    let here = PathBuf::from("assets/86_01.amc");
    if here.is_file() { here } else { PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/86_01.amc") }
}

/// Lets one clip's novelty use every core of the machine.
fn all_cores() {
    let n = std::thread::available_parallelism().map_or(1, |n| n.get());
    bevy_mocap_seg::segment::set_threads(n);
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let ok = |r: Result<()>| r.map(|()| ExitCode::SUCCESS);
    let result = match cli.command {
        Some(Command::Segment(cmd)) => {
            // one file: its novelty may use every core (batch spreads files over them instead)
            all_cores();
            ok(segment(&cmd))
        }
        Some(Command::Positions(cmd)) => ok(positions(&cmd)),
        Some(Command::Contacts(cmd)) => ok(contacts::contacts(&cmd)),
        Some(Command::ContactsEval(cmd)) => ok(gait::contacts_eval(&cmd)),
        Some(Command::Loops(cmd)) => ok(contacts::loops(&cmd)),
        Some(Command::Library(cmd)) => ok(library::library(&cmd)),
        Some(Command::Tag(cmd)) => ok(library::tag(&cmd)),
        Some(Command::Cut(cmd)) => {
            all_cores();
            ok(clips::cut(&cmd))
        }
        Some(Command::Convert(cmd)) => ok(clips::convert(&cmd)),
        Some(Command::Plot(cmd)) => ok(clips::plot(&cmd)),
        Some(Command::Batch(cmd)) => batch::batch(&cmd),
        Some(Command::Eval(cmd)) => eval::eval(&cmd),
        Some(Command::Live(cmd)) => ok(live::live(&cmd)),
        Some(Command::Kinds(cmd)) => ok(kinds::kinds(&cmd)),
        Some(Command::Find(cmd)) => ok(kinds::find(&cmd)),
        Some(Command::Bench(cmd)) => ok(bench(&cmd)),
        #[cfg(feature = "viewer")]
        Some(Command::View(cmd)) => view::view(&cmd),
        #[cfg(feature = "viewer")]
        None => view::view(&view::ViewCmd::parse_defaults()),
        #[cfg(not(feature = "viewer"))]
        None => {
            let cmd = SegmentCmd::parse_defaults(bundled_clip());
            ok(segment(&cmd))
        }
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            let chain: Vec<String> = e.chain().map(|c| c.to_string()).collect();
            eprintln!("error: {}", chain.join(": "));
            ExitCode::from(2)
        }
    }
}

#[cfg(not(feature = "viewer"))]
impl SegmentCmd {
    /// `mocap-seg segment FILE` with every default.
    fn parse_defaults(file: PathBuf) -> SegmentCmd {
        let cli = Cli::parse_from(["mocap-seg", "segment", &file.to_string_lossy()]);
        match cli.command {
            Some(Command::Segment(cmd)) => cmd,
            _ => unreachable!("parsed a segment command"),
        }
    }
}

fn segment(cmd: &SegmentCmd) -> Result<()> {
    let opts = cmd.seg.options(cmd.input.read.points.clone(), cmd.curves)?;
    let clip = cmd.input.load()?;
    let a = analysis::analyze(&clip, &opts).with_context(|| cmd.input.file.display().to_string())?;
    let doc = SegmentsDocument::of(&cmd.input.file, clip.format, &a);
    let text = match cmd.format {
        OutFormat::Json => doc.to_json_text(),
        OutFormat::Csv => export::to_csv(&a),
        OutFormat::SegmentsCsv => export::segments_csv(&a),
    };
    if let Some(out) = &cmd.write_events {
        write_events(cmd, &clip, &a, out, &doc)?;
    }
    write_output(cmd.output.as_deref(), cmd.force, &text)
}

/// `segment --write-events`: the C3D copy with the boundaries as events, and the segments
/// beside it. The source is never written.
fn write_events(
    cmd: &SegmentCmd,
    clip: &Clip,
    a: &bevy_mocap_seg::analysis::Analysis,
    out: &Path,
    doc: &SegmentsDocument,
) -> Result<()> {
    use bevy_mocap_seg::motion::c3d::{C3d, events};
    let file = &cmd.input.file;
    if Format::from_path(file) != Some(Format::C3d) {
        bail!("--write-events needs a C3D input, not {}", file.display());
    }
    if out.canonicalize().ok().is_some_and(|o| file.canonicalize().ok() == Some(o)) {
        bail!("--write-events {}: that is the source file, which is never modified", out.display());
    }
    let bytes = std::fs::read(file).with_context(|| format!("cannot read {}", file.display()))?;
    let c = C3d::parse(&bytes).map_err(|m| anyhow::anyhow!("{}: {m}", file.display()))?;
    let mut list: Vec<events::Event> = a.levels[0]
        .boundaries
        .iter()
        .enumerate()
        .map(|(k, b)| events::Event {
            context: "General".into(),
            label: format!("Segment {}", k + 1),
            description: format!("mocap-seg boundary, strength {:.2}", b.strength),
            time: events::event_time(&c, b.source_frame),
        })
        .collect();
    if cmd.contacts {
        // the clip as loaded is at the capture's rate: its frames are the file's
        let feet = bevy_mocap_seg::analysis::feet::foot_contacts(clip, None, &Default::default())
            .map_err(anyhow::Error::msg)
            .with_context(|| file.display().to_string())?;
        list.extend(feet.events.iter().map(|e| events::Event {
            context: e.side.context().into(),
            label: e.kind.label().into(),
            description: "mocap-seg foot contact".into(),
            time: events::event_time(&c, e.frame),
        }));
    }
    let copy = events::with_events(&bytes, &list).map_err(|m| anyhow::anyhow!("{}: {m}", file.display()))?;
    let json_path = out.with_extension("segments.json");
    for p in [out, json_path.as_path()] {
        if p.exists() && !cmd.force {
            bail!("{} already exists (use --force to overwrite)", p.display());
        }
    }
    export::write_file(out, &copy, true).with_context(|| format!("cannot write {}", out.display()))?;
    export::write_file(&json_path, doc.to_json_text().as_bytes(), true)
        .with_context(|| format!("cannot write {}", json_path.display()))?;
    eprintln!("wrote {} ({} events added) and {}", out.display(), list.len(), json_path.display());
    Ok(())
}

fn positions(cmd: &PositionsCmd) -> Result<()> {
    let clip = cmd.input.load()?;
    let mut clip = match &cmd.input.read.points {
        Some(list) => {
            let idx = motion::select::select_indices(&clip.names, list)
                .map_err(anyhow::Error::msg)
                .with_context(|| cmd.input.file.display().to_string())?;
            clip.with_points(&idx)
        }
        None => clip,
    };
    if cmd.fill_gaps {
        motion::gaps::fill_clip_gaps(&mut clip);
    }
    if let Some(fps) = cmd.fps {
        if !(fps.is_finite() && fps > 0.0) {
            bail!("--fps must be positive, got {fps}");
        }
        clip = clip
            .try_resampled(fps)
            .map_err(anyhow::Error::msg)
            .with_context(|| cmd.input.file.display().to_string())?;
    }
    write_output(cmd.output.as_deref(), cmd.force, &bevy_mocap_seg::export::positions_csv(&clip))
}

fn bench(cmd: &BenchCmd) -> Result<()> {
    if let Some(n) = cmd.library {
        return kinds::bench_library(n);
    }
    if let Some(take) = &cmd.take {
        return bench_take::bench_take(take, cmd.repeat);
    }
    if !(cmd.seconds.is_finite() && cmd.seconds >= 60.0) {
        bail!("--seconds must be at least 60 (the widest kernel is 18 s)");
    }
    if cfg!(debug_assertions) {
        eprintln!("note: this is a debug build; run `cargo run --release -- bench` for real figures");
    }
    // the rate the arithmetic is compared with, measured now, on this core, by the same
    // matrix-multiply library the segmenter uses
    let matmul = bevy_mocap_seg::segment::gemm::matmul_gflops(512, 5);
    println!(
        "Table 1 settings, {:.0} s of synthetic motion each at 30 fps (velocity, euclidean), one thread",
        cmd.seconds
    );
    println!("f64 matrix multiply on this core (512 x 512, best of 5): {matmul:.1} GFLOP/s");
    println!(
        "{:<4} {:>7} {:>5} {:>6} {:>5} {:>11} {:>11} {:>7} {:>11} {:>10} {:>8}",
        "seq",
        "markers",
        "n_nov",
        "n_filt",
        "theta",
        "online T/T",
        "GFLOP/s",
        "of mm",
        "offline T/T",
        "paper T/T",
        "x paper"
    );
    for s in &PAPER_TABLE_1 {
        let r = run_setting(s, cmd.seconds)?;
        let on = r.data_seconds / r.online_seconds;
        let off = r.data_seconds / r.offline_seconds;
        let gflops = r.online_flops / r.online_seconds / 1e9;
        println!(
            "{:<4} {:>7} {:>5} {:>6} {:>5} {:>11.0} {:>11.1} {:>6.0}% {:>11.0} {:>10.1} {:>7.0}x",
            s.label,
            s.markers,
            s.n_nov,
            s.n_filt,
            s.theta,
            on,
            gflops,
            100.0 * gflops / matmul,
            off,
            s.paper_ratio,
            on / s.paper_ratio
        );
    }
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    if cores > 1 {
        // the heaviest setting again, its novelty spread over every core
        bevy_mocap_seg::segment::set_threads(cores);
        let s = &PAPER_TABLE_1[6];
        let r = run_setting(s, cmd.seconds)?;
        bevy_mocap_seg::segment::set_threads(1);
        println!(
            "{} on {cores} threads: online T/T {:.0}, offline T/T {:.0}",
            s.label,
            r.data_seconds / r.online_seconds,
            r.data_seconds / r.offline_seconds
        );
    }
    println!("T/T = seconds of motion per second of computation (the paper's T_data/T_comp).");
    println!(
        "GFLOP/s = the arithmetic the online run spends (a multiply-add per coordinate of each distance, 8 per lag of each"
    );
    println!(
        "step's running sums: the diagonal form) per second; `of mm` = that as a share of the matrix-multiply rate above."
    );
    Ok(())
}

/// Writes `text` to `path` (refusing to replace an existing file unless `force`), or to
/// standard output.
pub(crate) fn write_output(path: Option<&Path>, force: bool, text: &str) -> Result<()> {
    match path {
        Some(p) => match export::write_file(p, text.as_bytes(), force) {
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                bail!("{} already exists (use --force to overwrite)", p.display())
            }
            r => r.with_context(|| format!("cannot write {}", p.display())),
        },
        None => {
            let mut out = std::io::stdout().lock();
            match out.write_all(text.as_bytes()).and_then(|_| out.flush()) {
                // a closed pipe (| head) is not an error worth reporting
                Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
                r => r.context("cannot write to standard output"),
            }
        }
    }
}
