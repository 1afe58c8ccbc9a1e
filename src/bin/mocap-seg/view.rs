//! `mocap-seg view`: the viewer on a file or a live stream.

use super::{ReadArgs, SegArgs, args, bundled_clip};
use anyhow::{Context, Result, bail};
use clap::{Args, Parser};
use std::path::PathBuf;
use std::process::ExitCode;

/// `mocap-seg view`.
#[derive(Args, Debug)]
pub struct ViewCmd {
    /// Motion file [default: the bundled CMU clip].
    #[arg(conflicts_with_all = ["listen", "connect", "vmc"], help = format!("Motion file: {} [default: the bundled CMU clip]", bevy_mocap_seg::motion::format::extension_list()))]
    pub file: Option<PathBuf>,
    /// Live avatars instead of a file: take streams (CSV rows or a BVH stream, as for
    /// `mocap-seg live`) from connections to this address (port 0 picks one, printed), one
    /// avatar per connection.
    #[arg(long, value_name = "ADDR:PORT", conflicts_with_all = ["connect", "vmc"])]
    pub listen: Option<String>,
    /// Live avatars from VMC senders (OSC over UDP) on this address, one per sender.
    #[arg(long, value_name = "ADDR:PORT", conflicts_with = "connect")]
    pub vmc: Option<String>,
    /// A live avatar from a server sending frames at this address (reconnects when it closes).
    #[arg(long, value_name = "ADDR:PORT")]
    pub connect: Option<String>,
    #[command(flatten)]
    pub seg: SegArgs,
    #[command(flatten)]
    pub read: ReadArgs,
    /// Render one frame to this PNG and exit (prints a JSON line with the segment shown); live,
    /// the last frame of the first stream.
    #[arg(long, value_name = "PNG")]
    pub screenshot: Option<PathBuf>,
    /// Clip time of the screenshot, in seconds.
    #[arg(long, value_name = "SECONDS", default_value_t = 0.0)]
    pub at: f64,
    /// Window size, WIDTHxHEIGHT.
    #[arg(long, default_value = "1280x720")]
    pub size: String,
    /// Overwrite the screenshot file if it exists.
    #[arg(long)]
    pub force: bool,
    /// Play the clip for this many seconds, then print its frame times (mean, median, p95,
    /// p99, max in ms) as a JSON line and exit: how smooth the viewer is in this build.
    #[arg(long, value_name = "SECONDS", conflicts_with_all = ["screenshot", "listen", "connect", "vmc"])]
    pub frame_stats: Option<f64>,
    /// What the avatar's and the timeline's colours follow: each segment, or its kind (every
    /// occurrence of an action in one colour); the top bar switches it.
    #[arg(long, value_name = "segment|kind", default_value = "segment")]
    pub color_by: String,
    /// Start with the "loop" toggle on: the loop of the segment under the playhead plays over
    /// and over (the screenshot's JSON line names it).
    #[arg(long = "loop", conflicts_with_all = ["listen", "connect", "vmc"])]
    pub play_loop: bool,
    /// The `batch` library (RESULTS folder) that holds the take: the top bar gets a tag field
    /// that tags the segment under the playhead, or its kind, in it (as `mocap-seg tag`).
    #[arg(long, value_name = "RESULTS", conflicts_with_all = ["listen", "connect", "vmc"])]
    pub library: Option<PathBuf>,
    /// With --screenshot and --library: tag the library's segment at --at with TAG first (the
    /// JSON line says what was tagged).
    #[arg(long, value_name = "TAG", requires_all = ["library", "screenshot"])]
    pub tag: Option<String>,
    /// With --tag: tag every segment of that segment's kind instead.
    #[arg(long, requires = "tag")]
    pub tag_kind: bool,
}

pub fn view(cmd: &ViewCmd) -> Result<ExitCode> {
    use bevy_mocap_seg::viewer::{ScreenshotRequest, ViewerOptions};
    let color_by = args::color_by(&cmd.color_by)?;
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
    if let Some(s) = cmd.frame_stats
        && !(s.is_finite() && s > 0.0 && s <= 3600.0)
    {
        bail!("--frame-stats must be between 0 and 3600 seconds, got {s}");
    }
    // winit panics without a display: say so instead. Only where the check is exact (X11 and
    // Wayland desktops set one of these); macOS and Windows always have a window server.
    let unix_desktop = cfg!(all(unix, not(target_os = "macos"), not(target_os = "ios"), not(target_os = "android")));
    if unix_desktop && std::env::var_os("DISPLAY").is_none() && std::env::var_os("WAYLAND_DISPLAY").is_none() {
        bail!(
            "no display to open the viewer on (DISPLAY and WAYLAND_DISPLAY are unset); run it in a desktop \
             session or under xvfb-run, or use `mocap-seg segment FILE` for the results as JSON"
        );
    }
    let analysis = cmd.seg.options(cmd.read.points.clone(), true)?;
    // fixed windows are checked now; an automatic one is chosen per clip
    for l in analysis.levels.iter().filter(|l| !matches!(l.window, bevy_mocap_seg::segment::Width::Auto(_))) {
        l.resolve(analysis.fps)?;
    }
    use bevy_mocap_seg::plugin::StreamSource;
    if let Some(source) = match (&cmd.listen, &cmd.vmc, &cmd.connect) {
        (Some(a), _, _) => Some(StreamSource::Listen(a.clone())),
        (_, Some(a), _) => Some(StreamSource::Vmc(a.clone())),
        (_, _, Some(a)) => Some(StreamSource::Connect(a.clone())),
        _ => None,
    } {
        // the settings are checked before the window opens
        bevy_mocap_seg::analysis::stream::LiveStream::new(&analysis, cmd.read.source_fps)?;
        let opts = bevy_mocap_seg::viewer::live::LiveViewOptions {
            source,
            source_fps: cmd.read.source_fps,
            analysis,
            screenshot: cmd.screenshot.clone(),
            size: (w, h),
        };
        return Ok(exit_code(bevy_mocap_seg::viewer::live::run_live(opts)));
    }
    let opts = ViewerOptions {
        color_by,
        file: Some(cmd.file.clone().unwrap_or_else(bundled_clip)),
        load: cmd.read.load_options(),
        analysis,
        screenshot: cmd.screenshot.clone().map(|path| ScreenshotRequest { path, at: cmd.at }),
        size: (w, h),
        frame_stats: cmd.frame_stats,
        play_loop: cmd.play_loop,
        library: cmd.library.clone(),
        tag: cmd.tag.clone().map(|t| (t, cmd.tag_kind)),
    };
    Ok(exit_code(bevy_mocap_seg::viewer::run(opts)))
}

fn exit_code(exit: bevy::app::AppExit) -> ExitCode {
    match exit {
        bevy::app::AppExit::Success => ExitCode::SUCCESS,
        bevy::app::AppExit::Error(code) => ExitCode::from(code.get()),
    }
}

impl ViewCmd {
    /// `mocap-seg view` with every default.
    pub fn parse_defaults() -> ViewCmd {
        match super::Cli::parse_from(["mocap-seg", "view"]).command {
            Some(super::Command::View(cmd)) => cmd,
            _ => unreachable!("parsed a view command"),
        }
    }
}
