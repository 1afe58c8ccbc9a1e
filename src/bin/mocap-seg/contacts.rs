//! `mocap-seg contacts`: when each foot is on the ground, and its Foot Strike and Foot Off;
//! `mocap-seg loops`: the loop of each segment that repeats.

use crate::args::InputArgs;
use anyhow::{Context, Result};
use bevy_mocap_seg::analysis::feet::{FootContacts, foot_contacts};
use bevy_mocap_seg::analysis::loops::find_loops;
use bevy_mocap_seg::cut::loops::{LoopClipOptions, LoopSource};
use bevy_mocap_seg::cut::playable::{loop_name, playable_loops, write_loops};
use bevy_mocap_seg::method::contacts::{FootEventKind, FootOptions, Side};
use bevy_mocap_seg::method::loops::LoopOptions;
use clap::Args;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct ContactsCmd {
    #[command(flatten)]
    input: InputArgs,
    /// The feet's points, comma-separated names or glob patterns, each on the side its name
    /// gives (`LHEE,LTOE,RHEE,RTOE`) [default: every point named like a foot's: heel, toe,
    /// ankle, foot, with L/R or Left/Right]
    #[arg(long, value_name = "LIST")]
    feet: Option<String>,
    /// The markers' low-pass cutoff, in multiples of the take's stride frequency.
    #[arg(long, value_name = "N", default_value_t = FootOptions::default().harmonics)]
    harmonics: f64,
    /// Smallest swing of a foot relative to the pelvis that makes a step, body heights.
    #[arg(long, value_name = "BH", default_value_t = FootOptions::default().min_step)]
    min_step: f64,
    /// Print the gait cycles as a table (per side: strides, stride time, stance, swing;
    /// cadence and walking speed) instead of the JSON.
    #[arg(long)]
    report: bool,
    /// Write to this file instead of standard output (never overwrites without --force).
    #[arg(long, short = 'o', value_name = "FILE")]
    output: Option<PathBuf>,
    /// Overwrite the output file if it exists.
    #[arg(long)]
    force: bool,
}

/// The `--report` table of a take's cycles.
fn report(file: &std::path::Path, found: &FootContacts) -> String {
    use std::fmt::Write as _;
    let c = &found.cycles;
    let opt = |v: Option<f64>, unit: &str, digits: usize| {
        v.map_or_else(|| "-".to_string(), |v| format!("{v:.digits$} {unit}"))
    };
    let mut t = format!("{}: {} frames at {} Hz\n", file.display(), found.frames, found.fps);
    t.push_str("side\tstrides\tstride time\tstance\tswing\tstance %\n");
    for s in &c.sides {
        let side = if s.side == Side::Left { "left" } else { "right" };
        let _ = writeln!(
            t,
            "{side}\t{}\t{:.3} s\t{:.3} s\t{:.3} s\t{:.1}",
            s.strides, s.stride_time, s.stance, s.swing, s.stance_percent
        );
    }
    if c.sides.is_empty() {
        t.push_str("(no complete stride: a strike, an off and the next strike of one foot)\n");
    }
    let _ = writeln!(t, "cadence\t{}", opt(c.cadence, "steps/min", 1));
    let _ = writeln!(t, "walking speed\t{}\t{}", opt(c.speed, "m/s", 2), opt(c.speed_bh, "body heights/s", 2));
    let pct = |v: Option<f64>| v.map_or_else(|| "-".to_string(), |v| format!("{:.1} %", 100.0 * v));
    let _ = writeln!(t, "double support\t{}\tflight\t{}", pct(c.double_support), pct(c.flight));
    let _ = writeln!(
        t,
        "events\t{} (Foot Strike {}, Foot Off {})",
        found.events.len(),
        found.events.iter().filter(|e| e.kind == FootEventKind::Strike).count(),
        found.events.iter().filter(|e| e.kind == FootEventKind::Off).count()
    );
    t
}

pub fn contacts(cmd: &ContactsCmd) -> Result<()> {
    let clip = cmd.input.load()?;
    let opts = FootOptions { harmonics: cmd.harmonics, min_step: cmd.min_step };
    let found = foot_contacts(&clip, cmd.feet.as_deref(), &opts)
        .map_err(anyhow::Error::msg)
        .with_context(|| cmd.input.file.display().to_string())?;
    let text = if cmd.report {
        report(&cmd.input.file, &found)
    } else {
        let mut text = serde_json::to_string_pretty(&found)?;
        text.push('\n');
        text
    };
    crate::write_output(cmd.output.as_deref(), cmd.force, &text)
}

#[derive(Args, Debug)]
pub struct LoopsCmd {
    #[command(flatten)]
    input: InputArgs,
    #[command(flatten)]
    seg: crate::args::SegArgs,
    /// Shortest loop, seconds.
    #[arg(long, default_value_t = LoopOptions::default().min_seconds)]
    min_loop: f64,
    /// Longest loop, seconds.
    #[arg(long, default_value_t = LoopOptions::default().max_seconds)]
    max_loop: f64,
    /// Largest seam (pose plus velocity error), as a fraction of how far the loop's poses go
    /// from its first one.
    #[arg(long, default_value_t = LoopOptions::default().max_seam)]
    max_seam: f64,
    /// Write one clip per loop into this folder: BVH for skeletons, CSV for marker captures
    /// (each loop's `file` in the output names it).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Keep the take's own frames in the clips (by default they are made seamless: in place,
    /// the loop's turn taken out, the seam eased, and only loops that then play without a
    /// seam are listed).
    #[arg(long)]
    raw: bool,
    /// Ease the clips' seam over this many frames instead of the automatic choice (at least
    /// 0.1 s, more for a larger seam).
    #[arg(long, value_name = "FRAMES", conflicts_with = "raw")]
    blend: Option<usize>,
    /// Write to this file instead of standard output (never overwrites without --force).
    #[arg(long, short = 'o', value_name = "FILE")]
    output: Option<PathBuf>,
    /// Overwrite the output file and the clips if they exist.
    #[arg(long)]
    force: bool,
}

/// `mocap-seg loops`: the loop of each segment that repeats.
pub fn loops(cmd: &LoopsCmd) -> Result<()> {
    let motion = cmd.input.read()?;
    let clip = motion.clip();
    let opts = cmd.seg.options(cmd.input.read.points.clone(), false)?;
    let loop_opts = LoopOptions {
        min_seconds: cmd.min_loop,
        max_seconds: cmd.max_loop,
        max_seam: cmd.max_seam,
        ..Default::default()
    };
    let found = find_loops(&clip, &opts, &loop_opts)
        .map_err(anyhow::Error::msg)
        .with_context(|| cmd.input.file.display().to_string())?;
    let source = LoopSource::of(&motion)?;
    let opts = LoopClipOptions { raw: cmd.raw, blend: cmd.blend };
    let (played, rejected) =
        playable_loops(&source, &found, opts).with_context(|| cmd.input.file.display().to_string())?;
    let mut listed = Vec::with_capacity(played.len());
    for (l, p) in &played {
        let mut v = serde_json::to_value(l)?;
        v["blend_frames"] = serde_json::json!(p.blend);
        v["played"] = serde_json::to_value(p.check)?;
        v["root_motion"] = serde_json::to_value(p.root_motion)?;
        listed.push(v);
    }
    if let Some(dir) = &cmd.out {
        let stem = cmd.input.file.file_stem().and_then(|s| s.to_str()).unwrap_or("clip");
        let segments = found.iter().map(|l| l.segment + 1).max().unwrap_or(0);
        let names: Vec<String> = played.iter().map(|(l, _)| loop_name(stem, l, segments, source.extension())).collect();
        write_loops(&source, &played, &names, dir, cmd.force).with_context(|| cmd.input.file.display().to_string())?;
        for (l, name) in listed.iter_mut().zip(&names) {
            l["file"] = serde_json::Value::String(dir.join(name).display().to_string());
        }
    }
    let mut text = serde_json::to_string_pretty(&serde_json::json!({
        "source": cmd.input.file.display().to_string(),
        "fps": clip.fps,
        "in_place": !cmd.raw,
        "loops": listed,
        "rejected": rejected,
    }))?;
    text.push('\n');
    crate::write_output(cmd.output.as_deref(), cmd.force, &text)
}
