//! `live`: segment frames as they arrive, from standard input or a TCP connection, and print
//! one JSON line per boundary as soon as it is confirmed.

use super::SegArgs;
use anyhow::{Context, Result, bail};
use bevy_mocap_seg::analysis::live::{LiveAnalyzer, Resampler, live_params};
use bevy_mocap_seg::motion::stream::StreamDecoder;
use clap::Args;
use serde_json::json;
use std::io::{BufRead, Write};

/// A clock that jumps forward by more than this is a break in the stream: a new stream
/// starts after it instead of interpolating across.
const GAP_SECONDS: f64 = 1.0;

/// `mocap-seg live`.
#[derive(Args, Debug)]
pub struct LiveCmd {
    /// Listen on this address (e.g. 127.0.0.1:9000) instead of reading standard input; each
    /// connection is one stream.
    #[arg(long, value_name = "ADDR:PORT")]
    pub listen: Option<String>,
    /// With --listen: stop after the first connection closes.
    #[arg(long)]
    pub once: bool,
    /// Frames per second of CSV rows without a time column (overrides a BVH Frame Time).
    #[arg(long, value_name = "F")]
    pub source_fps: Option<f64>,
    #[command(flatten)]
    pub seg: SegArgs,
}

pub fn live(cmd: &LiveCmd) -> Result<()> {
    if let Some(f) = cmd.source_fps
        && !(f.is_finite() && f > 0.0)
    {
        bail!("--source-fps must be positive, got {f}");
    }
    let opts = cmd.seg.options(None, false)?;
    let params = live_params(&opts)?;
    match &cmd.listen {
        None => {
            let stdin = std::io::stdin();
            run_stream(cmd, &opts, &params, stdin.lock(), "stdin", 1)
        }
        Some(addr) => {
            let listener = std::net::TcpListener::bind(addr).with_context(|| format!("cannot listen on {addr}"))?;
            eprintln!("listening on {}", listener.local_addr()?);
            for (k, conn) in listener.incoming().enumerate() {
                let conn = conn.context("accepting a connection")?;
                let peer = conn.peer_addr().map_or("a peer".to_string(), |a| a.to_string());
                eprintln!("stream {} from {peer}", k + 1);
                run_stream(cmd, &opts, &params, std::io::BufReader::new(conn), &peer, k + 1)?;
                if cmd.once {
                    break;
                }
            }
            Ok(())
        }
    }
}

/// One stream (one connection, or standard input) to its end.
fn run_stream(
    cmd: &LiveCmd,
    opts: &bevy_mocap_seg::analysis::AnalysisOptions,
    params: &[bevy_mocap_seg::segment::SegmentParams],
    input: impl BufRead,
    source: &str,
    stream: usize,
) -> Result<()> {
    let mut decoder = StreamDecoder::new(cmd.source_fps);
    let mut state: Option<(LiveAnalyzer, Resampler)> = None;
    let mut found = vec![0usize; params.len()];
    let mut last_time = f64::NEG_INFINITY;
    let mut faults = 0usize;
    let out = std::io::stdout();
    let mut out = out.lock();
    let fps = opts.fps;
    let mut print =
        |b: &bevy_mocap_seg::analysis::live::LiveBoundary, fed: u64, found: &mut Vec<usize>| -> Result<()> {
            found[b.level] += 1;
            let latency = fed.saturating_sub(b.frame as u64);
            let line = json!({
                "stream": stream, "level": b.level, "index": found[b.level], "frame": b.frame,
                "time": b.frame as f64 / fps, "novelty": b.novelty, "strength": b.strength,
                "latency_frames": latency, "latency_seconds": latency as f64 / fps,
            });
            match writeln!(out, "{line}").and_then(|_| out.flush()) {
                Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
                r => r.context("cannot write to standard output"),
            }
        };
    for (i, line) in input.lines().enumerate() {
        let ln = i + 1;
        let line = match line {
            Ok(l) => l,
            Err(e) => {
                eprintln!("warning: {source}:{ln}: unreadable line ({e}), skipped");
                faults += 1;
                continue;
            }
        };
        let frame = match decoder.line(&line) {
            Ok(Some(f)) => f,
            Ok(None) => continue,
            Err(e) if state.is_none() && decoder.names().is_empty() => {
                bail!("{source}:{ln}: {e}");
            }
            Err(e) => {
                eprintln!("warning: {source}:{ln}: {e}, skipped");
                faults += 1;
                continue;
            }
        };
        if frame.positions.iter().any(|v| !v.is_finite()) {
            eprintln!("warning: {source}:{ln}: missing or non-finite values, frame skipped (bridged)");
            faults += 1;
            continue;
        }
        if frame.time <= last_time {
            eprintln!("warning: {source}:{ln}: time {} is not after {}, frame skipped", frame.time, last_time);
            faults += 1;
            continue;
        }
        if state.is_none() {
            let parents = Some(decoder.parents().to_vec());
            let live =
                LiveAnalyzer::new(opts, params, decoder.names().len(), parents).with_context(|| source.to_string())?;
            state = Some((live, Resampler::new(fps, frame.positions.len())));
        }
        let (live, resampler) = state.as_mut().expect("just created");
        if frame.time - last_time > GAP_SECONDS && last_time.is_finite() {
            eprintln!(
                "warning: {source}:{ln}: {:.3} s without frames: the stream restarts here",
                frame.time - last_time
            );
            faults += 1;
            for b in live.finish() {
                print(&b, resampler.ticks(), &mut found)?;
            }
            resampler.reset();
            found.iter_mut().for_each(|c| *c = 0);
        }
        last_time = frame.time;
        let mut confirmed = Vec::new();
        resampler.push(frame.time, &frame.positions, |tick| confirmed.extend_from_slice(live.push(tick)));
        for b in &confirmed {
            print(b, resampler.ticks(), &mut found)?;
        }
    }
    if let Some((mut live, resampler)) = state {
        for b in live.finish() {
            print(&b, resampler.ticks(), &mut found)?;
        }
    }
    eprintln!("{source}: stream ended ({faults} faults reported)");
    Ok(())
}
