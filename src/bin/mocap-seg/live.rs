//! `live`: segment frames as they arrive, from standard input or a TCP connection, and print
//! one JSON line per boundary as soon as it is confirmed (with `--provisional`, also as soon as
//! the novelty peaks, then confirmed or withdrawn).

use super::SegArgs;
use anyhow::{Context, Result};
use bevy_mocap_seg::analysis::stream::{LineOutcome, LiveStream, StreamReport};
use clap::Args;
use serde_json::json;
use std::io::{BufRead, Write};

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
    /// Also print each boundary as soon as the novelty peaks ("state": "provisional"), then
    /// "confirmed" or "withdrawn" when the peak rule decides (prominent peaks only).
    #[arg(long)]
    pub provisional: bool,
    #[command(flatten)]
    pub seg: SegArgs,
}

pub fn live(cmd: &LiveCmd) -> Result<()> {
    let opts = cmd.seg.options(None, false)?;
    // the settings are checked before anything is read; one analysis serves every
    // connection in turn (each a new stream, numbered on)
    let mut live = LiveStream::new(&opts, cmd.source_fps)?;
    if cmd.provisional && opts.peaks.is_none() {
        anyhow::bail!("--provisional needs prominent peaks (the paper's rule decides at the peak already)");
    }
    live.set_provisional(cmd.provisional);
    match &cmd.listen {
        None => {
            let stdin = std::io::stdin();
            run_stream(&mut live, stdin.lock(), "stdin")
        }
        Some(addr) => {
            let listener = std::net::TcpListener::bind(addr).with_context(|| format!("cannot listen on {addr}"))?;
            eprintln!("listening on {}", listener.local_addr()?);
            for conn in listener.incoming() {
                let conn = conn.context("accepting a connection")?;
                let peer = conn.peer_addr().map_or("a peer".to_string(), |a| a.to_string());
                eprintln!("stream {} from {peer}", live.stream());
                match run_stream(&mut live, std::io::BufReader::new(conn), &peer) {
                    // a connection whose header cannot be used ends, the server goes on
                    Err(e) if !cmd.once => eprintln!("warning: {e:#}"),
                    r => r?,
                }
                if cmd.once {
                    break;
                }
            }
            Ok(())
        }
    }
}

/// One connection (or standard input) to its end, as the next stream of `live`.
fn run_stream(live: &mut LiveStream, input: impl BufRead, source: &str) -> Result<()> {
    let out = std::io::stdout();
    let mut out = out.lock();
    let fps = live.fps();
    let faults_before = live.faults();
    let mut print = |b: StreamReport| -> Result<()> {
        let line = json!({
            "stream": b.stream, "level": b.boundary.level, "index": b.index,
            "frame": b.boundary.frame, "time": b.boundary.time, "novelty": b.boundary.novelty,
            "strength": b.boundary.strength, "scale": b.boundary.scale, "state": b.boundary.state.name(), "latency_frames": b.latency_frames,
            "latency_seconds": b.latency_frames as f64 / fps,
        });
        match writeln!(out, "{line}").and_then(|_| out.flush()) {
            Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
            r => r.context("cannot write to standard output"),
        }
    };
    let mut io_faults = 0;
    // a header that cannot be used ends this connection; the next one starts afresh
    let fail = |live: &mut LiveStream, e: anyhow::Error| {
        live.finish();
        live.drain().for_each(drop);
        Err(e)
    };
    for (i, line) in input.lines().enumerate() {
        let ln = i + 1;
        let line = match line {
            Ok(l) => l,
            Err(e) => {
                eprintln!("warning: {source}:{ln}: unreadable line ({e}), skipped");
                io_faults += 1;
                continue;
            }
        };
        let outcome = match live.line(&line) {
            Ok(o) => o,
            Err(e) => return fail(live, anyhow::anyhow!("{source}:{ln}: {e}")),
        };
        match outcome {
            LineOutcome::Skipped(why) => eprintln!("warning: {source}:{ln}: {why}"),
            LineOutcome::Restarted(why) | LineOutcome::Bridged(why) => eprintln!("warning: {source}:{ln}: {why}"),
            LineOutcome::Header | LineOutcome::Frame => {}
        }
        for b in live.drain() {
            print(b)?;
        }
    }
    // the same stream's last boundaries, then the next connection is a new stream
    live.finish();
    for b in live.drain() {
        print(b)?;
    }
    eprintln!("{source}: stream ended ({} faults reported)", live.faults() - faults_before + io_faults);
    Ok(())
}
