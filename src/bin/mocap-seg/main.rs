//! `mocap-seg`: segment motion capture files from the command line.
//!
//! A thin layer over the library: argument parsing, file output and error reporting.
//! Every failure prints one `error:` line and exits with code 2.

mod batch;
mod clips;

use anyhow::{Context, Result, bail};
use bevy_mocap_seg::analysis::{self, AnalysisOptions, DEFAULT_FPS};
use bevy_mocap_seg::bench::{PAPER_TABLE_1, run_setting};
use bevy_mocap_seg::export::{self, SourceInfo};
use bevy_mocap_seg::motion::{self, AnimationChoice, Clip, LoadOptions};
use bevy_mocap_seg::segment::{Distance, Mode, SegmentOptions, Width};
use clap::{Args, Parser, Subcommand, ValueEnum};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Cut motion capture into segments with Mendoza's online novelty algorithm.
///
/// Without a command, opens the viewer on the bundled CMU clip (assets/86_01.amc); built
/// without the viewer, segments it and prints the result.
#[derive(Parser, Debug)]
#[command(name = "mocap-seg", version, about, long_about)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Segment a motion file and print boundaries and segments (JSON or CSV).
    Segment(SegmentCmd),
    /// Write the world positions of a motion file as CSV (time,<point>.x,<point>.y,<point>.z,...).
    Positions(PositionsCmd),
    /// Cut a take into one clip per segment (BVH for BVH and AMC, rows for TSV/CSV) plus segments.json.
    Cut(clips::CutCmd),
    /// Convert an AMC (with its ASF) or a glTF animation to BVH.
    Convert(clips::ConvertCmd),
    /// Plot the smoothed novelty, boundaries and segments of each level to a PNG.
    Plot(clips::PlotCmd),
    /// Segment every motion file under a folder, in parallel, with a summary.
    Batch(batch::BatchCmd),
    /// Time the 13 settings of the paper's Table 1 on synthetic motion (build with --release).
    Bench(BenchCmd),
    /// Open the viewer: the clip playing, its segments on a timeline [default: the bundled clip].
    #[cfg(feature = "viewer")]
    View(ViewCmd),
}

/// `mocap-seg view`.
#[cfg(feature = "viewer")]
#[derive(Args, Debug)]
struct ViewCmd {
    /// Motion file [default: the bundled CMU clip].
    file: Option<PathBuf>,
    #[command(flatten)]
    seg: SegArgs,
    #[command(flatten)]
    read: ReadArgs,
    /// Render one frame to this PNG and exit (prints a JSON line with the segment shown).
    #[arg(long, value_name = "PNG")]
    screenshot: Option<PathBuf>,
    /// Clip time of the screenshot, in seconds.
    #[arg(long, value_name = "SECONDS", default_value_t = 0.0)]
    at: f64,
    /// Window size, WIDTHxHEIGHT.
    #[arg(long, default_value = "1280x720")]
    size: String,
    /// Overwrite the screenshot file if it exists.
    #[arg(long)]
    force: bool,
}

#[cfg(feature = "viewer")]
fn view(cmd: &ViewCmd) -> Result<ExitCode> {
    use bevy_mocap_seg::viewer::{ScreenshotRequest, ViewerOptions};
    let (w, h) = cmd
        .size
        .split_once('x')
        .and_then(|(w, h)| Some((w.trim().parse::<u32>().ok()?, h.trim().parse::<u32>().ok()?)))
        .filter(|&(w, h)| (200..=8192).contains(&w) && (200..=8192).contains(&h))
        .with_context(|| format!("--size must be WIDTHxHEIGHT between 200 and 8192, got '{}'", cmd.size))?;
    if let Some(p) = &cmd.screenshot {
        if p.exists() && !cmd.force {
            bail!("{} already exists (use --force to overwrite)", p.display());
        }
        if !(cmd.at.is_finite() && cmd.at >= 0.0) {
            bail!("--at must be a time in seconds, got {}", cmd.at);
        }
    }
    // winit panics without a display: say so instead
    if std::env::var_os("DISPLAY").is_none() && std::env::var_os("WAYLAND_DISPLAY").is_none() {
        bail!(
            "no display to open the viewer on (DISPLAY and WAYLAND_DISPLAY are unset); run it in a desktop \
             session or under xvfb-run, or use `mocap-seg segment FILE` for the results as JSON"
        );
    }
    let analysis = cmd.seg.options(cmd.read.points.clone(), true)?;
    for l in &analysis.levels {
        l.resolve(analysis.fps)?;
    }
    let opts = ViewerOptions {
        file: Some(cmd.file.clone().unwrap_or_else(bundled_clip)),
        load: cmd.read.load_options(),
        analysis,
        screenshot: cmd.screenshot.clone().map(|path| ScreenshotRequest { path, at: cmd.at }),
        size: (w, h),
    };
    let exit = bevy_mocap_seg::viewer::run(opts);
    Ok(match exit {
        bevy::app::AppExit::Success => ExitCode::SUCCESS,
        bevy::app::AppExit::Error(code) => ExitCode::from(code.get()),
    })
}

/// How to read a motion file (everything but its path).
#[derive(Args, Debug, Clone)]
struct ReadArgs {
    /// ASF skeleton of an AMC file [default: the .asf beside it, e.g. 86_01.amc -> 86.asf].
    #[arg(long, value_name = "ASF")]
    skeleton: Option<PathBuf>,
    /// glTF animation by name or 0-based index [default: the first].
    #[arg(long, value_name = "NAME|INDEX")]
    animation: Option<String>,
    /// Source frame rate: needed for CSV without a time column; overrides AMC's 120 fps and
    /// TSV's FREQUENCY; for glTF the rate the animation is sampled at [default glTF: 30].
    #[arg(long, value_name = "F")]
    source_fps: Option<f64>,
    /// Add BVH End Sites as extra points.
    #[arg(long)]
    end_sites: bool,
    /// Points to use: comma-separated names or glob patterns, e.g. 'Left*,Right*,Hips'
    /// [default: all].
    #[arg(long, value_name = "LIST")]
    points: Option<String>,
}

impl ReadArgs {
    fn load_options(&self) -> LoadOptions {
        LoadOptions {
            skeleton: self.skeleton.clone(),
            animation: self.animation.as_deref().map(|a| a.parse::<AnimationChoice>().expect("infallible")),
            source_fps: self.source_fps,
            end_sites: self.end_sites,
        }
    }
}

/// The input file and how to read it.
#[derive(Args, Debug, Clone)]
struct InputArgs {
    /// Motion file: .bvh, .amc (with its .asf), .gltf/.glb, .tsv (Qualisys) or .csv.
    file: PathBuf,
    #[command(flatten)]
    read: ReadArgs,
}

impl InputArgs {
    fn load(&self) -> Result<Clip> {
        Ok(motion::load(&self.file, &self.read.load_options())?)
    }
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum OutFormat {
    Json,
    Csv,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum ModeArg {
    Offline,
    Online,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum DistanceArg {
    Euclidean,
    Cityblock,
    Cosine,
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
}

/// Segmentation settings, shared by the commands that segment.
#[derive(Args, Debug, Clone)]
struct SegArgs {
    /// Analysis frame rate.
    #[arg(long, default_value_t = DEFAULT_FPS)]
    fps: f64,
    /// Novelty kernel width in seconds [default: 8]. Odd frame counts round up to even.
    #[arg(long, value_name = "SECONDS", conflicts_with_all = ["n_nov", "levels"], allow_negative_numbers = true)]
    window: Option<f64>,
    /// Novelty kernel width in analysis frames (even).
    #[arg(long, value_name = "FRAMES", conflicts_with = "levels")]
    n_nov: Option<usize>,
    /// Smoothing filter width in seconds [default: window / 4]; 0 for none.
    #[arg(long, value_name = "SECONDS", conflicts_with = "n_filt", allow_negative_numbers = true)]
    filter: Option<f64>,
    /// Smoothing filter width in analysis frames (odd; 0 or 1 for none).
    #[arg(long, value_name = "FRAMES")]
    n_filt: Option<usize>,
    /// Peak threshold theta, in feature units per frame (e.g. mm/frame for TSV).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    theta: f64,
    /// Offline (whole clip, no edge artefacts) or online (frame by frame, then flushed).
    #[arg(long, value_enum, default_value = "offline")]
    mode: ModeArg,
    /// Feature derivative order: 0 position, 1 velocity, 2 acceleration.
    #[arg(long, default_value_t = 1)]
    derivative: u8,
    /// Distance between feature frames.
    #[arg(long, value_enum, default_value = "euclidean")]
    distance: DistanceArg,
    /// Gaussian taper of the novelty kernel.
    #[arg(long, default_value_t = 2.5)]
    alpha_nov: f64,
    /// Gaussian shape of the smoothing filter.
    #[arg(long, default_value_t = 2.5)]
    alpha_filt: f64,
    /// Several granularities in one pass: window lengths in seconds, e.g. "10,4,1.5"
    /// (each with filter = window / 4 unless --filter/--n-filt is given).
    #[arg(long, value_name = "LIST")]
    levels: Option<String>,
}

impl SegArgs {
    fn options(&self, points: Option<String>, curves: bool) -> Result<AnalysisOptions> {
        let filter = match (self.filter, self.n_filt) {
            (Some(s), _) => Some(Width::Seconds(s)),
            (None, Some(n)) => Some(Width::Frames(n)),
            (None, None) => None,
        };
        let distance = match self.distance {
            DistanceArg::Euclidean => Distance::Euclidean,
            DistanceArg::Cityblock => Distance::Cityblock,
            DistanceArg::Cosine => Distance::Cosine,
        };
        let level = |window: Width| SegmentOptions {
            window,
            filter,
            theta: self.theta,
            alpha_nov: self.alpha_nov,
            alpha_filt: self.alpha_filt,
            distance,
        };
        let levels = match (&self.levels, self.window, self.n_nov) {
            (Some(list), _, _) => {
                let mut v = Vec::new();
                for item in list.split(',').map(str::trim).filter(|s| !s.is_empty()) {
                    let s: f64 =
                        item.parse().with_context(|| format!("--levels: '{item}' is not a number of seconds"))?;
                    v.push(level(Width::Seconds(s)));
                }
                if v.is_empty() {
                    bail!("--levels: no window lengths given");
                }
                v
            }
            (None, Some(s), _) => vec![level(Width::Seconds(s))],
            (None, None, Some(n)) => vec![level(Width::Frames(n))],
            (None, None, None) => vec![level(SegmentOptions::default().window)],
        };
        Ok(AnalysisOptions {
            fps: self.fps,
            derivative: self.derivative,
            mode: match self.mode {
                ModeArg::Offline => Mode::Offline,
                ModeArg::Online => Mode::Online,
            },
            levels,
            points,
            curves,
        })
    }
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
}

/// The bundled clip `mocap-seg` segments when run without a command.
fn bundled_clip() -> PathBuf {
    let here = PathBuf::from("assets/86_01.amc");
    if here.is_file() { here } else { PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/86_01.amc") }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let ok = |r: Result<()>| r.map(|()| ExitCode::SUCCESS);
    let result = match cli.command {
        Some(Command::Segment(cmd)) => ok(segment(&cmd)),
        Some(Command::Positions(cmd)) => ok(positions(&cmd)),
        Some(Command::Cut(cmd)) => ok(clips::cut(&cmd)),
        Some(Command::Convert(cmd)) => ok(clips::convert(&cmd)),
        Some(Command::Plot(cmd)) => ok(clips::plot(&cmd)),
        Some(Command::Batch(cmd)) => batch::batch(&cmd),
        Some(Command::Bench(cmd)) => ok(bench(&cmd)),
        #[cfg(feature = "viewer")]
        Some(Command::View(cmd)) => view(&cmd),
        #[cfg(feature = "viewer")]
        None => view(&ViewCmd::parse_defaults()),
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

#[cfg(feature = "viewer")]
impl ViewCmd {
    /// `mocap-seg view` with every default.
    fn parse_defaults() -> ViewCmd {
        match Cli::parse_from(["mocap-seg", "view"]).command {
            Some(Command::View(cmd)) => cmd,
            _ => unreachable!("parsed a view command"),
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
    let source = SourceInfo { path: cmd.input.file.display().to_string(), format: clip.format };
    let text = match cmd.format {
        OutFormat::Json => {
            let mut s = serde_json::to_string_pretty(&export::to_json(&source, &a))?;
            s.push('\n');
            s
        }
        OutFormat::Csv => export::to_csv(&a),
    };
    write_output(cmd.output.as_deref(), cmd.force, &text)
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
    if cmd.fill_gaps && clip.format.is_markers() {
        let dim = clip.dim();
        motion::gaps::fill_gaps(&mut clip.positions, dim);
    }
    if let Some(fps) = cmd.fps {
        if !(fps.is_finite() && fps > 0.0) {
            bail!("--fps must be positive, got {fps}");
        }
        clip = clip.resampled(fps);
    }
    write_output(cmd.output.as_deref(), cmd.force, &positions_csv(&clip))
}

/// `time,<point>.x,<point>.y,<point>.z,...`; a missing marker sample (NaN) is an empty cell.
fn positions_csv(clip: &Clip) -> String {
    use std::fmt::Write as _;
    let mut s = String::from("time");
    for n in &clip.names {
        let _ = write!(s, ",{n}.x,{n}.y,{n}.z");
    }
    s.push('\n');
    for f in 0..clip.frames {
        let _ = write!(s, "{}", f as f64 / clip.fps);
        for v in clip.frame(f) {
            if v.is_nan() {
                s.push(',');
            } else {
                let _ = write!(s, ",{v}");
            }
        }
        s.push('\n');
    }
    s
}

fn bench(cmd: &BenchCmd) -> Result<()> {
    if !(cmd.seconds.is_finite() && cmd.seconds >= 60.0) {
        bail!("--seconds must be at least 60 (the widest kernel is 18 s)");
    }
    if cfg!(debug_assertions) {
        eprintln!("note: this is a debug build; run `cargo run --release -- bench` for real figures");
    }
    println!("Table 1 settings, {:.0} s of synthetic motion each at 30 fps (velocity, euclidean)", cmd.seconds);
    println!(
        "{:<4} {:>7} {:>5} {:>6} {:>5} {:>14} {:>14} {:>12} {:>10}",
        "seq", "markers", "n_nov", "n_filt", "theta", "online T/T", "offline T/T", "paper T/T", "online/paper"
    );
    for s in &PAPER_TABLE_1 {
        let r = run_setting(s, cmd.seconds)?;
        let on = r.data_seconds / r.online_seconds;
        let off = r.data_seconds / r.offline_seconds;
        println!(
            "{:<4} {:>7} {:>5} {:>6} {:>5} {:>14.0} {:>14.0} {:>12.1} {:>10.0}x",
            s.label,
            s.markers,
            s.n_nov,
            s.n_filt,
            s.theta,
            on,
            off,
            s.paper_ratio,
            on / s.paper_ratio
        );
    }
    println!("T/T = seconds of motion per second of computation (the paper's T_data/T_comp).");
    Ok(())
}

/// The `params` object of level `l` of an analysis.
fn params_json(a: &bevy_mocap_seg::analysis::Analysis, l: usize) -> serde_json::Value {
    export::params_json(a, &a.levels[l])
}

/// Writes `text` to `path` (refusing to replace an existing file unless `force`), or to
/// standard output.
fn write_output(path: Option<&Path>, force: bool, text: &str) -> Result<()> {
    match path {
        Some(p) => {
            if p.exists() && !force {
                bail!("{} already exists (use --force to overwrite)", p.display());
            }
            std::fs::write(p, text).with_context(|| format!("cannot write {}", p.display()))
        }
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
