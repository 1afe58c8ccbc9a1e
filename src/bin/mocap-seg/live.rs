//! `live`: segment frames as they arrive, from standard input, TCP connections (each a
//! performer, served at once) or VMC senders over UDP, and print one JSON line per boundary
//! as soon as it is confirmed (with `--provisional`, also as soon as the novelty peaks, then
//! confirmed or withdrawn); optionally the same as OSC messages.

use super::SegArgs;
use anyhow::{Context, Result};
use bevy_mocap_seg::analysis::stream::LiveStream;
use bevy_mocap_seg::serve::osc::OscOut;
use bevy_mocap_seg::serve::vmc::VmcServer;
use bevy_mocap_seg::serve::{End, Event, Limits, Server, Sink, serve_lines};
use clap::Args;
use serde_json::json;
use std::collections::HashMap;
use std::io::Write;
use std::sync::Arc;
use std::sync::Mutex;
use std::sync::atomic::AtomicBool;
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::time::Duration;

/// `mocap-seg live`.
#[derive(Args, Debug)]
pub struct LiveCmd {
    /// Listen on this address (e.g. 127.0.0.1:9000) for TCP connections instead of reading
    /// standard input: each connection is one performer, all served at once.
    #[arg(long, value_name = "ADDR:PORT", conflicts_with = "vmc")]
    pub listen: Option<String>,
    /// Take VMC (OSC over UDP, as VSeeFace, XR Animator or SlimeVR send it) on this address:
    /// each sender is one performer.
    #[arg(long, value_name = "ADDR:PORT")]
    pub vmc: Option<String>,
    /// With --listen or --vmc: serve one performer and stop when its stream ends.
    #[arg(long)]
    pub once: bool,
    /// Longest line a connection may send, bytes; a longer one closes it.
    #[arg(long, value_name = "BYTES", default_value_t = Limits::default().max_line)]
    pub max_line: usize,
    /// Seconds of silence after which a connection or VMC sender is ended.
    #[arg(long, value_name = "SECONDS", default_value_t = Limits::default().idle.as_secs_f64())]
    pub idle_timeout: f64,
    /// Performers served at once; more are turned away.
    #[arg(long, value_name = "N", default_value_t = Limits::default().max_connections)]
    pub max_connections: usize,
    /// Also send each boundary as OSC messages to this address (see the README for the
    /// address space).
    #[arg(long, value_name = "HOST:PORT")]
    pub osc_out: Option<String>,
    /// With --osc-out: also send each performer's novelty as it is computed, one
    /// `/mocap-seg/novelty` message per analysis frame.
    #[arg(long, requires = "osc_out")]
    pub osc_novelty: bool,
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
    // the settings are checked before anything is read; every performer gets a stream of its own
    let mut probe = LiveStream::new(&opts, cmd.source_fps)?;
    if cmd.provisional && opts.peaks.is_none() {
        anyhow::bail!("--provisional needs prominent peaks (the paper's rule decides at the peak already)");
    }
    probe.set_provisional(cmd.provisional);
    if !(cmd.idle_timeout.is_finite() && cmd.idle_timeout > 0.0 && cmd.idle_timeout <= 1e6) {
        anyhow::bail!("--idle-timeout must be between 0 and 1e6 seconds, not {}", cmd.idle_timeout);
    }
    if cmd.max_line == 0 || cmd.max_connections == 0 {
        anyhow::bail!("--max-line and --max-connections must be at least 1");
    }
    let limits = Limits {
        max_line: cmd.max_line,
        idle: Duration::from_secs_f64(cmd.idle_timeout),
        max_connections: cmd.max_connections,
    };
    let osc = match &cmd.osc_out {
        Some(a) => Some(OscOut::new(a).with_context(|| format!("cannot send OSC to {a}"))?),
        None => None,
    };
    let (provisional, source_fps) = (cmd.provisional, cmd.source_fps);
    let make = move || {
        let mut l = LiveStream::new(&opts, source_fps).expect("the settings were accepted above");
        l.set_provisional(provisional);
        l
    };
    let mut printer = Printer { fps: probe.fps(), osc, peers: HashMap::new() };
    // a bounded queue: a slow reader of the output slows the streams, memory stays bounded
    let (tx, rx) = sync_channel::<Out>(4096);
    let tx = ToPrinter { tx, novelty: cmd.osc_novelty, sent: Mutex::default() };
    let stop = Arc::new(AtomicBool::new(false));
    let strict = cmd.once || (cmd.listen.is_none() && cmd.vmc.is_none());
    let worker = if let Some(addr) = &cmd.listen {
        let server = Server::bind(addr, limits).with_context(|| format!("cannot listen on {addr}"))?;
        eprintln!("listening on {}", server.local_addr()?);
        let once = cmd.once;
        std::thread::spawn(move || server.run(make, Arc::new(tx), stop, once))
    } else if let Some(addr) = &cmd.vmc {
        let server = VmcServer::bind(addr, limits).with_context(|| format!("cannot take VMC on {addr}"))?;
        eprintln!("taking VMC on {}", server.local_addr()?);
        let once = cmd.once;
        std::thread::spawn(move || {
            server.run(make, &tx, &stop, once);
            drop(tx);
            Ok(())
        })
    } else {
        std::thread::spawn(move || {
            let tx: Arc<dyn Sink> = Arc::new(tx);
            if tx.event(Event::Opened { id: 1, peer: "stdin".into() }) {
                serve_lines(1, std::io::stdin().lock(), &mut make(), &limits, &*tx, &stop);
            }
            Ok(())
        })
    };
    let failed = printer.run(rx, strict);
    match worker.join() {
        Ok(r) => r.context("the server failed")?,
        Err(_) => anyhow::bail!("the server thread failed"),
    }
    failed.map_or(Ok(()), Err)
}

/// What the servers' threads hand the printer.
enum Out {
    Event(Event),
    /// A performer's newest novelty: the frame of the first level's value, every level's.
    Novelty(usize, usize, Vec<f64>),
}

/// The servers' sink: events, and with `--osc-novelty` each new novelty value.
struct ToPrinter {
    tx: SyncSender<Out>,
    /// Whether novelty is sent.
    novelty: bool,
    /// Per performer, the frame of the last novelty sent.
    sent: Mutex<HashMap<usize, usize>>,
}

impl Sink for ToPrinter {
    fn event(&self, event: Event) -> bool {
        if let Event::Ended { id, .. } = &event {
            self.sent.lock().unwrap_or_else(|e| e.into_inner()).remove(id);
        }
        self.tx.send(Out::Event(event)).is_ok()
    }

    fn frame(&self, id: usize, live: &LiveStream) {
        if !self.novelty {
            return;
        }
        let Some((frame, _)) = live.novelty(0) else { return };
        let mut sent = self.sent.lock().unwrap_or_else(|e| e.into_inner());
        if sent.insert(id, frame) == Some(frame) {
            return;
        }
        let values = (0..live.params().len()).map(|l| live.novelty(l).map_or(f64::NAN, |v| v.1)).collect();
        let _ = self.tx.send(Out::Novelty(id, frame, values));
    }
}

/// Prints the events of every performer as they come.
struct Printer {
    fps: f64,
    osc: Option<OscOut>,
    peers: HashMap<usize, String>,
}

impl Printer {
    /// Until every sender is gone; with `strict`, a stream whose header cannot be used is the
    /// command's error.
    fn run(&mut self, rx: Receiver<Out>, strict: bool) -> Option<anyhow::Error> {
        let out = std::io::stdout();
        let mut out = out.lock();
        let mut failed = None;
        for ev in rx {
            let ev = match ev {
                Out::Event(e) => e,
                Out::Novelty(id, frame, values) => {
                    if let Some(osc) = &self.osc {
                        osc.novelty(id, frame as u64, &values);
                    }
                    continue;
                }
            };
            match ev {
                Event::Opened { id, peer } => {
                    if peer != "stdin" {
                        eprintln!("connection {id} from {peer}");
                    }
                    self.peers.insert(id, peer);
                }
                Event::Refused { peer, limit } => {
                    eprintln!("warning: {peer} turned away: {limit} performers are served already (--max-connections)")
                }
                Event::Header { .. } => {}
                Event::Report { id, report: b } => {
                    let mut line = serde_json::Map::new();
                    line.insert("connection".into(), json!(id));
                    line.extend(b.json_fields(self.fps));
                    let line = serde_json::Value::Object(line);
                    if let Some(osc) = &self.osc {
                        osc.report(id, &b, self.fps);
                    }
                    match writeln!(out, "{line}").and_then(|_| out.flush()) {
                        Ok(()) => {}
                        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => {}
                        Err(e) => failed = Some(anyhow::Error::new(e).context("cannot write to standard output")),
                    }
                }
                Event::Fault { id, line, message } => eprintln!("warning: {}:{line}: {message}", self.peer(id)),
                Event::Ended { id, why, frames, faults } => {
                    let peer = self.peers.remove(&id).unwrap_or_default();
                    match &why {
                        End::Header(ln, e) if strict => failed = Some(anyhow::anyhow!("{peer}:{ln}: {e}")),
                        End::Header(ln, e) => eprintln!("warning: {peer}:{ln}: {e}"),
                        _ => {}
                    }
                    let why = if matches!(why, End::Header(..)) {
                        "its header cannot be used".into()
                    } else {
                        why.to_string()
                    };
                    let plural = if frames == 1 { "" } else { "s" };
                    eprintln!("{peer}: stream ended, {why}: {frames} frame{plural} ({faults} faults reported)");
                }
            }
        }
        failed
    }

    fn peer(&self, id: usize) -> &str {
        self.peers.get(&id).map_or("?", String::as_str)
    }
}
