//! A live avatar without a file: [`MotionStream`] reads CSV rows or a BVH stream from a TCP
//! socket (as `mocap-seg live` does, with the same [`LiveStream`] pipeline, so the same
//! boundaries), spawns a joint entity per point below its entity, moves them to each
//! frame's positions and segments the stream as it arrives.
//!
//! The socket is read and analysed on a thread of its own; the app takes the newest frame,
//! the boundaries and the faults each update. Every frame of the stream is analysed, at its
//! own timestamps, whatever the app's frame rate.

use super::components::{CurrentSegment, SegmentBoundary, Segmenter, Segments, SkeletonJoints};
use crate::analysis::stream::{LineOutcome, LiveStream, StreamReport};
use bevy::prelude::*;
use std::io::{BufRead, BufReader, ErrorKind};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// Where a [`MotionStream`] gets its frames.
#[derive(Reflect, Clone, Debug, PartialEq, Eq)]
pub enum StreamSource {
    /// Connect to a server that sends frames (as mocap servers do); reconnect when it
    /// closes or is not up yet.
    Connect(String),
    /// Listen on an address (port 0 picks one: see [`StreamStatus::local_addr`]) and take
    /// one connection at a time.
    Listen(String),
}

/// Put on an entity (with a [`Segmenter`] for settings other than the default) to drive a
/// skeleton from a live stream and segment it. Each connection is a new stream: the
/// skeleton is spawned again from its header and the live [`Segments`] start empty.
/// The joints are its children, placed in its frame: it has a [`Transform`] (the
/// stream's origin in the world).
#[derive(Component, Reflect, Clone, Debug, PartialEq)]
#[reflect(Component, Debug)]
#[require(Transform)]
pub struct MotionStream {
    /// The socket.
    pub source: StreamSource,
    /// Frames per second of CSV rows without a time column (overrides a BVH frame time).
    pub source_fps: Option<f64>,
}

impl MotionStream {
    /// Frames from a server at `addr` (e.g. `"127.0.0.1:9000"`).
    pub fn connect(addr: impl Into<String>) -> Self {
        MotionStream { source: StreamSource::Connect(addr.into()), source_fps: None }
    }

    /// Frames from whoever connects to `addr`.
    pub fn listen(addr: impl Into<String>) -> Self {
        MotionStream { source: StreamSource::Listen(addr.into()), source_fps: None }
    }

    /// Times CSV rows without a time column at `fps`.
    pub fn with_source_fps(mut self, fps: f64) -> Self {
        self.source_fps = Some(fps);
        self
    }
}

/// What a stream is doing (added by the plugin, updated every frame).
#[derive(Component, Reflect, Clone, Debug, Default, PartialEq)]
#[reflect(Component, Default, Debug)]
pub struct StreamStatus {
    /// The listening address, once bound.
    pub local_addr: Option<SocketAddr>,
    /// Whether a connection is open.
    pub connected: bool,
    /// Connections that have ended (their last boundaries were emitted).
    pub ended: usize,
    /// Frames taken so far (every connection).
    pub frames: u64,
    /// Faults reported (lines skipped, frames dropped, breaks), over all connections.
    pub faults: usize,
    /// The newest fault or connection error.
    pub last_fault: Option<String>,
}

/// A message from the stream thread.
enum Msg {
    Bound(SocketAddr),
    Connected,
    Header { names: Vec<String>, parents: Vec<Option<usize>> },
    Boundary(StreamReport),
    Fault(String),
    Ended,
}

/// The newest frame, overwritten in place (the app may update slower than frames come).
#[derive(Default)]
struct Latest {
    positions: Vec<f64>,
    frames: u64,
    seen: u64,
}

/// The running thread of a [`MotionStream`] (added by the plugin; dropping it stops the thread).
#[derive(Component, Reflect)]
#[reflect(Component, from_reflect = false)]
pub struct StreamWorker {
    #[reflect(ignore)]
    rx: Mutex<Receiver<Msg>>,
    #[reflect(ignore)]
    latest: Arc<Mutex<Latest>>,
    #[reflect(ignore)]
    stop: Arc<AtomicBool>,
    /// The stream number of the boundaries recorded in the live tracks.
    stream: usize,
    found: Vec<usize>,
}

impl Drop for StreamWorker {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}

/// Starts the thread of every new or changed [`MotionStream`] (and restarts it when its
/// [`Segmenter`] changes); settings that cannot work are a [`StreamStatus::last_fault`].
pub fn start_motion_streams(
    mut commands: Commands,
    q: Query<
        (Entity, &MotionStream, Option<&Segmenter>, Option<&SkeletonJoints>, Has<StreamWorker>),
        Or<(Changed<MotionStream>, Changed<Segmenter>, Without<StreamWorker>)>,
    >,
) {
    for (entity, ms, seg, joints, running) in &q {
        let mut e = commands.entity(entity);
        if running {
            e.remove::<StreamWorker>();
        }
        if let Some(j) = joints {
            for &joint in &j.joints {
                commands.entity(joint).try_despawn();
            }
            commands.entity(entity).remove::<SkeletonJoints>();
        }
        let seg = seg.cloned().unwrap_or_default();
        let opts = seg.analysis_options();
        let live = match LiveStream::new(&opts, ms.source_fps) {
            Ok(mut l) => {
                l.set_provisional(seg.provisional);
                l
            }
            Err(err) => {
                warn!("cannot segment the stream of {entity}: {err}");
                let status = StreamStatus { last_fault: Some(err.to_string()), ..default() };
                // no worker: tried again when the settings change
                commands.entity(entity).insert((status, StreamWorker::idle()));
                continue;
            }
        };
        let segments = Segments::live(opts.fps, live.params());
        let (tx, rx) = sync_channel(1024);
        let latest = Arc::new(Mutex::new(Latest::default()));
        let stop = Arc::new(AtomicBool::new(false));
        let worker = StreamWorker {
            rx: Mutex::new(rx),
            latest: latest.clone(),
            stop: stop.clone(),
            stream: 0,
            found: vec![0; live.params().len()],
        };
        let source = ms.source.clone();
        std::thread::Builder::new()
            .name(format!("mocap-seg stream {entity}"))
            .spawn(move || run(source, live, tx, latest, stop))
            .expect("a thread can be started");
        commands.entity(entity).insert((worker, StreamStatus::default(), segments, CurrentSegment::default()));
    }
}

impl StreamWorker {
    /// A worker with no thread (its settings were refused).
    fn idle() -> Self {
        let (_, rx) = sync_channel(1);
        StreamWorker {
            rx: Mutex::new(rx),
            latest: Arc::default(),
            stop: Arc::new(AtomicBool::new(true)),
            stream: 0,
            found: Vec::new(),
        }
    }
}

/// Takes what the stream threads sent: spawns skeletons from headers, emits boundaries
/// ([`SegmentBoundary`] message and event, live [`Segments`]), counts faults, and moves the
/// joints to the newest frame.
pub fn drive_motion_streams(
    mut commands: Commands,
    mut q: Query<(Entity, &mut StreamWorker, &mut StreamStatus, &mut Segments, Option<&SkeletonJoints>)>,
    mut transforms: Query<&mut Transform>,
    mut writer: MessageWriter<SegmentBoundary>,
) {
    for (entity, mut worker, mut status, mut segments, joints) in &mut q {
        let worker = &mut *worker;
        let mut spawned: Option<Vec<Entity>> = None;
        let rx = worker.rx.get_mut().unwrap_or_else(|e| e.into_inner());
        while let Ok(msg) = rx.try_recv() {
            match msg {
                Msg::Bound(a) => status.local_addr = Some(a),
                Msg::Connected => status.connected = true,
                Msg::Header { names, parents } => {
                    // a new connection: its skeleton replaces the old one, its segments start
                    segments.levels.iter_mut().for_each(|t| {
                        t.boundaries.clear();
                        t.segments.clear();
                    });
                    for &j in spawned.as_deref().or(joints.map(|j| &j.joints[..])).unwrap_or(&[]) {
                        commands.entity(j).try_despawn();
                    }
                    let ids: Vec<Entity> = names
                        .iter()
                        .map(|n| commands.spawn((Name::new(n.clone()), Transform::default(), ChildOf(entity))).id())
                        .collect();
                    commands.entity(entity).insert(SkeletonJoints { joints: ids.clone(), parents, names });
                    spawned = Some(ids);
                }
                Msg::Boundary(b) => {
                    if b.stream != worker.stream {
                        // a new stream: its boundaries do not continue the old one's
                        worker.stream = b.stream;
                        worker.found.iter_mut().for_each(|c| *c = 0);
                        segments.levels.iter_mut().for_each(|t| {
                            t.boundaries.clear();
                            t.segments.clear();
                        });
                    }
                    if b.boundary.state == crate::analysis::BoundaryState::Confirmed {
                        worker.found[b.boundary.level] = b.index;
                    }
                    let fps = segments.fps;
                    let ev = SegmentBoundary::emit(entity, b.index, b.boundary, fps, Some(&mut segments));
                    writer.write(ev);
                    commands.trigger(ev);
                }
                Msg::Fault(why) => {
                    status.faults += 1;
                    if status.faults <= 10 || status.faults.is_power_of_two() {
                        warn!("stream of {entity}: {why} ({} faults so far)", status.faults);
                    }
                    status.last_fault = Some(why);
                }
                Msg::Ended => {
                    status.connected = false;
                    status.ended += 1;
                }
            }
        }
        // the joints just spawned get their place when they exist (next update)
        if spawned.is_some() {
            continue;
        }
        let Some(joints) = joints else { continue };
        let mut latest = worker.latest.lock().unwrap_or_else(|e| e.into_inner());
        status.frames = latest.frames;
        if latest.seen == latest.frames || latest.positions.len() != 3 * joints.joints.len() {
            continue;
        }
        for (k, &j) in joints.joints.iter().enumerate() {
            if let Ok(mut t) = transforms.get_mut(j) {
                let p = &latest.positions[3 * k..3 * k + 3];
                t.translation = Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32);
            }
        }
        latest.seen = latest.frames;
    }
}

/// The stream thread: connections one after another until stopped.
fn run(
    source: StreamSource,
    mut live: LiveStream,
    tx: SyncSender<Msg>,
    latest: Arc<Mutex<Latest>>,
    stop: Arc<AtomicBool>,
) {
    let poll = Duration::from_millis(50);
    let listener = match &source {
        StreamSource::Listen(addr) => match TcpListener::bind(addr).and_then(|l| l.set_nonblocking(true).map(|_| l)) {
            Ok(l) => {
                if let Ok(a) = l.local_addr() {
                    let _ = tx.send(Msg::Bound(a));
                }
                Some(l)
            }
            Err(e) => {
                let _ = tx.send(Msg::Fault(format!("cannot listen on {addr}: {e}")));
                return;
            }
        },
        StreamSource::Connect(_) => None,
    };
    let mut reported = false;
    while !stop.load(Ordering::Relaxed) {
        let conn = match (&source, &listener) {
            (StreamSource::Listen(_), Some(l)) => match l.accept() {
                Ok((c, _)) => c.set_nonblocking(false).map(|_| c),
                Err(e) => Err(e),
            },
            (StreamSource::Connect(addr), _) => TcpStream::connect(addr),
            _ => return,
        };
        let conn = match conn {
            Ok(c) => c,
            Err(e) => {
                // not up yet (or nobody connecting): said once, tried again
                if e.kind() != ErrorKind::WouldBlock && !reported {
                    let _ = tx.send(Msg::Fault(format!("cannot connect: {e}; retrying")));
                    reported = true;
                }
                std::thread::sleep(if listener.is_some() { poll } else { 10 * poll });
                continue;
            }
        };
        reported = false;
        if conn.set_read_timeout(Some(poll)).is_err() || tx.send(Msg::Connected).is_err() {
            return;
        }
        if read_connection(conn, &mut live, &tx, &latest, &stop).is_err() {
            return; // the app is gone
        }
        live.finish();
        for b in live.drain() {
            if tx.send(Msg::Boundary(b)).is_err() {
                return;
            }
        }
        if tx.send(Msg::Ended).is_err() {
            return;
        }
    }
}

/// One connection's lines; `Err` when the app has gone (the channel is closed).
fn read_connection(
    conn: TcpStream,
    live: &mut LiveStream,
    tx: &SyncSender<Msg>,
    latest: &Mutex<Latest>,
    stop: &AtomicBool,
) -> Result<(), ()> {
    let mut reader = BufReader::new(conn);
    let mut buf = Vec::new();
    let mut header_sent = false;
    let mut ln = 0usize;
    // lines longer than this are not frames (and must not grow the buffer without end)
    const MAX_LINE: usize = 1 << 20;
    while !stop.load(Ordering::Relaxed) {
        match reader.read_until(b'\n', &mut buf) {
            Ok(0) => return Ok(()),
            Ok(_) if buf.last() != Some(&b'\n') && buf.len() < MAX_LINE => continue,
            Ok(_) => {}
            Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut | ErrorKind::Interrupted) => {
                if buf.len() >= MAX_LINE {
                    buf.clear();
                }
                continue;
            }
            Err(_) => return Ok(()),
        }
        ln += 1;
        let line = String::from_utf8_lossy(&buf).into_owned();
        buf.clear();
        if line.len() >= MAX_LINE {
            send_fault(tx, format!("line {ln}: longer than {MAX_LINE} bytes, skipped"))?;
            continue;
        }
        let outcome = match live.line(&line) {
            Ok(o) => o,
            Err(e) => {
                // this connection's header cannot be used: it ends, the next one may do
                send_fault(tx, format!("line {ln}: {e}"))?;
                return Ok(());
            }
        };
        if !header_sent && !live.names().is_empty() {
            header_sent = true;
            tx.send(Msg::Header { names: live.names(), parents: live.parents() }).map_err(|_| ())?;
        }
        match outcome {
            LineOutcome::Frame | LineOutcome::Bridged(_) | LineOutcome::Restarted(_) => {
                let mut l = latest.lock().unwrap_or_else(|e| e.into_inner());
                l.positions.clear();
                l.positions.extend_from_slice(live.last_frame());
                l.frames += 1;
            }
            LineOutcome::Header | LineOutcome::Skipped(_) => {}
        }
        if let LineOutcome::Skipped(why) | LineOutcome::Bridged(why) | LineOutcome::Restarted(why) = outcome {
            send_fault(tx, format!("line {ln}: {why}"))?;
        }
        for b in live.drain() {
            tx.send(Msg::Boundary(b)).map_err(|_| ())?;
        }
    }
    Ok(())
}

/// Faults may be many (a flood of garbage): when the app is behind, they are dropped
/// rather than holding up the frames. Boundaries are never dropped.
fn send_fault(tx: &SyncSender<Msg>, why: String) -> Result<(), ()> {
    match tx.try_send(Msg::Fault(why)) {
        Ok(()) | Err(TrySendError::Full(_)) => Ok(()),
        Err(TrySendError::Disconnected(_)) => Err(()),
    }
}
