//! `cut`, `convert` and `plot`: the animator's commands.

use super::{InputArgs, SegArgs, write_output};
use anyhow::{Context, Result, bail};
use bevy_mocap_seg::analysis::{self, Analysis};
use bevy_mocap_seg::cut::{self, Source};
use bevy_mocap_seg::document::{CutParams, LevelParams};
use bevy_mocap_seg::method::body::FeatureKind;
use bevy_mocap_seg::plot::{PlotSize, plot_png};
use clap::Args;
use std::path::{Path, PathBuf};

/// `mocap-seg cut`.
#[derive(Args, Debug)]
pub struct CutCmd {
    #[command(flatten)]
    pub input: InputArgs,
    #[command(flatten)]
    pub seg: SegArgs,
    /// Folder for the clips and segments.json (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Merge segments shorter than this (seconds) into a neighbour.
    #[arg(long, value_name = "SECONDS", default_value_t = 0.0)]
    pub min_length: f64,
    /// Extra seconds before and after each cut (pieces overlap by twice this).
    #[arg(long, value_name = "SECONDS", default_value_t = 0.0)]
    pub handles: f64,
    /// Cut at these times instead of computed boundaries: JSON from `segment`/`cut`, or one
    /// time in seconds per line.
    #[arg(long, value_name = "FILE")]
    pub boundaries: Option<PathBuf>,
    /// Print the plan without writing anything.
    #[arg(long)]
    pub dry_run: bool,
    /// Overwrite existing files.
    #[arg(long)]
    pub force: bool,
}

/// `mocap-seg convert`.
#[derive(Args, Debug)]
pub struct ConvertCmd {
    #[command(flatten)]
    pub input: InputArgs,
    /// Output BVH file.
    #[arg(long, short = 'o', value_name = "OUT.bvh")]
    pub output: PathBuf,
    /// Write the take's mirror image: reflected through its sagittal plane, left and right
    /// swapped by name (LeftFoot/RightFoot, LHEE/RHEE, lfemur/rfemur).
    #[arg(long)]
    pub mirror: bool,
    /// Overwrite the output file if it exists.
    #[arg(long)]
    pub force: bool,
}

/// `mocap-seg plot`.
#[derive(Args, Debug)]
pub struct PlotCmd {
    #[command(flatten)]
    pub input: InputArgs,
    #[command(flatten)]
    pub seg: SegArgs,
    /// Output PNG file.
    #[arg(long, short = 'o', value_name = "FIG.png")]
    pub output: PathBuf,
    /// Image width in pixels.
    #[arg(long, default_value_t = 1400)]
    pub width: u32,
    /// Height of each level's panel in pixels.
    #[arg(long, default_value_t = 320)]
    pub panel_height: u32,
    /// What the segment bands' colours follow: each segment, or its kind (every occurrence of
    /// an action in one colour, each band labelled with its kind).
    #[arg(long, value_name = "segment|kind", default_value = "segment")]
    pub color_by: String,
    /// Overwrite the output file if it exists.
    #[arg(long)]
    pub force: bool,
}

fn secs_to_frames(s: f64, fps: f64, what: &str) -> Result<usize> {
    if !(s.is_finite() && s >= 0.0) {
        bail!("{what} must be zero or a positive number of seconds, got {s}");
    }
    Ok((s * fps).round() as usize)
}

/// Cuts a take into clips.
pub fn cut(cmd: &CutCmd) -> Result<()> {
    if cmd.seg.levels.is_some() {
        bail!("cut works on one level: give --window (or --n-nov), not --levels");
    }
    let file = &cmd.input.file;
    let motion = cmd.input.read()?;
    let clip = motion.clip();
    let source = Source::of(&motion)?;
    if source.frames() != clip.frames {
        bail!("{}: {} frames to cut but {} analysed", file.display(), source.frames(), clip.frames);
    }
    let n = clip.frames;
    let fps = clip.fps;
    let (bounds, params) = match &cmd.boundaries {
        Some(path) => {
            let times = cut::read_boundary_times(path)?;
            let frames: Vec<usize> =
                times.iter().map(|t| (t * fps).round() as usize).filter(|&f| f > 0 && f < n).collect();
            (frames, CutParams::File { boundaries_file: path.display().to_string() })
        }
        None => {
            let opts = cmd.seg.options(cmd.input.read.points.clone(), false)?;
            let a = analysis::analyze(&clip, &opts).with_context(|| file.display().to_string())?;
            let level = &a.levels[0];
            let frames = level.boundaries.iter().map(|b| b.source_frame).filter(|&f| f > 0 && f < n).collect();
            (frames, CutParams::Segmented(Box::new(LevelParams::of(&a, level))))
        }
    };
    let plan = cut::make_plan(
        file,
        clip.format,
        fps,
        n,
        &bounds,
        secs_to_frames(cmd.min_length, fps, "--min-length")?,
        secs_to_frames(cmd.handles, fps, "--handles")?,
        &source,
        params,
    );
    let text = plan.index.to_json_text();
    if !cmd.dry_run {
        cut::write_plan(&plan, &source, &cmd.out, cmd.force)?;
        if let Some(name) = &plan.index.glb {
            eprintln!(
                "{} is {}: no FBX writer exists, so the pieces are BVH, and {name} holds one animation per piece",
                file.display(),
                clip.format.name().to_uppercase()
            );
        }
    }
    write_output(None, false, &text)
}

/// Converts a skeleton take (every format but the marker captures) to BVH.
pub fn convert(cmd: &ConvertCmd) -> Result<()> {
    if cmd.output.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() != Some("bvh") {
        bail!("{}: the output must be a .bvh file", cmd.output.display());
    }
    let motion = cmd.input.read()?;
    let bvh = if cmd.mirror {
        // (marker captures have no skeleton to write: to_bvh says so)
        motion.to_bvh()?;
        bevy_mocap_seg::motion::bvh::Bvh::from_posed(&bevy_mocap_seg::library::mirror::mirror_posed(&motion.posed()))
    } else {
        motion.to_bvh()?
    };
    write_output(Some(&cmd.output), cmd.force, &bvh.write(0..bvh.frames))?;
    eprintln!("wrote {} ({} joints, {} frames)", cmd.output.display(), bvh.joints.len(), bvh.frames);
    Ok(())
}

/// Plots the novelty curves of every level.
pub fn plot(cmd: &PlotCmd) -> Result<()> {
    bevy_mocap_seg::plot::check_png_path(&cmd.output)?;
    if cmd.output.exists() && !cmd.force {
        bail!("{} already exists (use --force to overwrite)", cmd.output.display());
    }
    let color_by = super::args::color_by(&cmd.color_by)?;
    let opts = cmd.seg.options(cmd.input.read.points.clone(), true)?;
    let clip = cmd.input.load()?;
    let a: Analysis = analysis::analyze(&clip, &opts).with_context(|| cmd.input.file.display().to_string())?;
    let name = cmd.input.file.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
    let features = match a.features {
        FeatureKind::World => format!("world features (derivative {})", a.derivative),
        FeatureKind::Body => "body-centric features".to_string(),
    };
    let title = format!(
        "{name}: {} points, {:.1} s analysed at {} fps, {} mode, {features}, {} distance",
        a.points,
        a.source_frames as f64 / a.source_fps,
        a.fps,
        a.mode.name(),
        a.levels[0].params.distance
    );
    let size = PlotSize { width: cmd.width.clamp(300, 10_000), panel_height: cmd.panel_height.clamp(100, 4000) };
    plot_png(&a, &title, Path::new(&cmd.output), size, color_by)?;
    eprintln!("wrote {}", cmd.output.display());
    Ok(())
}
