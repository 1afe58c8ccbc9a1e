//! Live avatars without a file: a [`MotionStream`] takes frames from the network (CSV rows or
//! BVH over TCP, as `mocap-seg live` reads them, or VMC over UDP) through the same
//! [`serve`](crate::serve) module and [`LiveStream`] pipeline, so the same boundaries. Each
//! connection (or VMC sender) is a performer: a child entity with [`Performer`], its own
//! [`Segments`] and [`CurrentSegment`], and a joint entity per point below it, moved to each
//! frame's positions.
//!
//! The sockets are read and analysed on threads of their own; the app takes the newest frame
//! of each performer, the boundaries and the faults each update. Every frame is analysed, at
//! its own timestamps, whatever the app's frame rate.

use super::components::{CurrentSegment, SegmentBoundary, Segmenter, Segments, SkeletonJoints};
use crate::analysis::stream::LiveStream;
use crate::segment::SegmentParams;
use crate::serve::vmc::VmcServer;
use crate::serve::{End, Event, Limits, Server, Sink, serve_lines};
use bevy::prelude::*;
use std::collections::HashMap;
use std::net::{SocketAddr, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// Where a [`MotionStream`] gets its frames.
#[derive(Reflect, Clone, Debug, PartialEq, Eq)]
pub enum StreamSource {
    /// Connect to a server that sends frames (as mocap servers do); reconnect when it
    /// closes or is not up yet. One performer at a time.
    Connect(String),
    /// Listen on a TCP address (port 0 picks one: see [`StreamStatus::local_addr`]); every
    /// connection is a performer, all served at once.
    Listen(String),
    /// Take VMC (OSC over UDP) on an address; every sender is a performer.
    Vmc(String),
}

/// Put on an entity (with a [`Segmenter`] for settings other than the default) to drive
/// skeletons from the network and segment them. Each performer is a child entity with
/// [`Performer`] (add components to it in an `On<Add, Performer>` observer); its joints are
/// its children, placed in this entity's frame: it has a [`Transform`] (the stream's origin
/// in the world). A performer whose stream ended stays, at its last pose, until the next
/// one arrives.
#[derive(Component, Reflect, Clone, Debug, PartialEq)]
#[reflect(Component, Debug)]
#[require(Transform)]
pub struct MotionStream {
    /// The socket.
    pub source: StreamSource,
    /// Frames per second of CSV rows without a time column (overrides a BVH frame time).
    pub source_fps: Option<f64>,
    /// Bounds on every connection (line length, silence, performers at once).
    #[reflect(ignore)]
    pub limits: Limits,
}

impl MotionStream {
    /// Frames from a server at `addr` (e.g. `"127.0.0.1:9000"`).
    pub fn connect(addr: impl Into<String>) -> Self {
        MotionStream { source: StreamSource::Connect(addr.into()), source_fps: None, limits: Limits::default() }
    }

    /// Frames from whoever connects to `addr`, one performer per connection.
    pub fn listen(addr: impl Into<String>) -> Self {
        MotionStream { source: StreamSource::Listen(addr.into()), source_fps: None, limits: Limits::default() }
    }

    /// VMC from whoever sends to `addr` (UDP), one performer per sender.
    pub fn vmc(addr: impl Into<String>) -> Self {
        MotionStream { source: StreamSource::Vmc(addr.into()), source_fps: None, limits: Limits::default() }
    }

    /// Times CSV rows without a time column at `fps`.
    pub fn with_source_fps(mut self, fps: f64) -> Self {
        self.source_fps = Some(fps);
        self
    }
}

/// One performer of a [`MotionStream`] (a connection or a VMC sender), on its own child
/// entity beside its [`Segments`], [`CurrentSegment`] and [`SkeletonJoints`].
#[derive(Component, Reflect, Clone, Debug, Default, PartialEq)]
#[reflect(Component, Default, Debug)]
pub struct Performer {
    /// Its number in the stream's output (from 1, in the order performers came).
    pub id: usize,
    /// Who: the peer's address.
    pub peer: String,
    /// Whether its stream is still open.
    pub connected: bool,
    /// Frames taken.
    pub frames: u64,
    /// Faults reported (lines skipped, frames dropped, breaks).
    pub faults: usize,
    /// The newest fault.
    pub last_fault: Option<String>,
    /// Why its stream ended, once it has.
    pub ended: Option<String>,
}

/// What a [`MotionStream`] is doing over all its performers (added by the plugin, updated
/// every frame).
#[derive(Component, Reflect, Clone, Debug, Default, PartialEq)]
#[reflect(Component, Default, Debug)]
pub struct StreamStatus {
    /// The listening address, once bound.
    pub local_addr: Option<SocketAddr>,
    /// Whether a performer's stream is open.
    pub connected: bool,
    /// Performers whose stream is open.
    pub performers: usize,
    /// Streams that have ended (their last boundaries were emitted).
    pub ended: usize,
    /// Frames taken so far (every performer).
    pub frames: u64,
    /// Faults reported, over all performers.
    pub faults: usize,
    /// The newest fault, connection error or refusal.
    pub last_fault: Option<String>,
}

/// A message from the stream thread.
enum Msg {
    Bound(SocketAddr),
    Event(Event),
    Fault(String),
}

/// Each performer's newest frame, overwritten in place (the app may update slower than
/// frames come).
type Latest = Arc<Mutex<HashMap<usize, (Vec<f64>, u64)>>>;

/// The threads' side of the channel.
struct ToApp {
    tx: SyncSender<Msg>,
    latest: Latest,
}

impl Sink for ToApp {
    fn event(&self, event: Event) -> bool {
        match event {
            // faults may be many (a flood of garbage): when the app is behind they are
            // dropped rather than holding up the frames; nothing else is dropped
            Event::Fault { .. } => !matches!(self.tx.try_send(Msg::Event(event)), Err(TrySendError::Disconnected(_))),
            e => self.tx.send(Msg::Event(e)).is_ok(),
        }
    }

    fn frame(&self, id: usize, live: &LiveStream) {
        let mut l = self.latest.lock().unwrap_or_else(|e| e.into_inner());
        let (p, n) = l.entry(id).or_default();
        p.clear();
        p.extend_from_slice(live.last_frame());
        *n += 1;
    }
}

/// A performer as the app side follows it.
struct Followed {
    entity: Entity,
    /// The stream number its live track holds (a break starts the next).
    stream: usize,
    /// Frames placed and counted so far.
    seen: u64,
}

/// The running threads of a [`MotionStream`] (added by the plugin; dropping it stops them).
#[derive(Component, Reflect)]
#[reflect(Component, from_reflect = false)]
pub struct StreamWorker {
    #[reflect(ignore)]
    rx: Mutex<Receiver<Msg>>,
    #[reflect(ignore)]
    latest: Latest,
    #[reflect(ignore)]
    stop: Arc<AtomicBool>,
    #[reflect(ignore)]
    performers: HashMap<usize, Followed>,
    fps: f64,
    #[reflect(ignore)]
    params: Vec<SegmentParams>,
}

impl Drop for StreamWorker {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}

/// Starts the threads of every new or changed [`MotionStream`] (and restarts them when its
/// [`Segmenter`] changes); settings that cannot work are a [`StreamStatus::last_fault`].
pub fn start_motion_streams(
    mut commands: Commands,
    q: Query<
        (Entity, &MotionStream, Option<&Segmenter>, Option<&Children>),
        Or<(Changed<MotionStream>, Changed<Segmenter>, Without<StreamWorker>)>,
    >,
    performers: Query<(), With<Performer>>,
) {
    for (entity, ms, seg, children) in &q {
        commands.entity(entity).remove::<StreamWorker>();
        for &c in children.map_or(&[][..], |c| &c[..]) {
            if performers.contains(c) {
                commands.entity(c).try_despawn();
            }
        }
        let seg = seg.cloned().unwrap_or_default();
        let opts = seg.analysis_options();
        let live = match LiveStream::new(&opts, ms.source_fps) {
            Ok(l) => l,
            Err(err) => {
                warn!("cannot segment the stream of {entity}: {err}");
                let status = StreamStatus { last_fault: Some(err.to_string()), ..default() };
                // no thread: tried again when the settings change
                let (_, rx) = sync_channel(1);
                commands
                    .entity(entity)
                    .insert((status, StreamWorker::new(rx, Arc::new(AtomicBool::new(true)), Vec::new(), 0.0)));
                continue;
            }
        };
        let (tx, rx) = sync_channel(1024);
        let stop = Arc::new(AtomicBool::new(false));
        let worker = StreamWorker::new(rx, stop.clone(), live.params().to_vec(), opts.fps);
        let sink = ToApp { tx, latest: worker.latest.clone() };
        let (source, limits, source_fps, provisional) = (ms.source.clone(), ms.limits, ms.source_fps, seg.provisional);
        let make = move || {
            let mut l = LiveStream::new(&opts, source_fps).expect("the settings were accepted above");
            l.set_provisional(provisional);
            l
        };
        std::thread::Builder::new()
            .name(format!("mocap-seg stream {entity}"))
            .spawn(move || run(source, limits, make, sink, stop))
            .expect("a thread can be started");
        commands.entity(entity).insert((worker, StreamStatus::default()));
    }
}

impl StreamWorker {
    /// A worker of streams segmented at `params` (none: settings refused, no thread).
    fn new(rx: Receiver<Msg>, stop: Arc<AtomicBool>, params: Vec<SegmentParams>, fps: f64) -> Self {
        StreamWorker { rx: Mutex::new(rx), latest: Arc::default(), stop, performers: HashMap::new(), fps, params }
    }
}

/// The stream threads: a server, or a client reconnecting, until stopped.
fn run(source: StreamSource, limits: Limits, make: impl Fn() -> LiveStream, sink: ToApp, stop: Arc<AtomicBool>) {
    let bound = |sink: &ToApp, a: std::io::Result<SocketAddr>| {
        if let Ok(a) = a {
            let _ = sink.tx.send(Msg::Bound(a));
        }
    };
    match source {
        StreamSource::Listen(addr) => match Server::bind(&addr, limits) {
            Ok(server) => {
                bound(&sink, server.local_addr());
                let _ = server.run(make, Arc::new(sink), stop, false);
            }
            Err(e) => {
                let _ = sink.tx.send(Msg::Fault(format!("cannot listen on {addr}: {e}")));
            }
        },
        StreamSource::Vmc(addr) => match VmcServer::bind(&addr, limits) {
            Ok(server) => {
                bound(&sink, server.local_addr());
                server.run(make, &sink, &stop, false);
            }
            Err(e) => {
                let _ = sink.tx.send(Msg::Fault(format!("cannot take VMC on {addr}: {e}")));
            }
        },
        StreamSource::Connect(addr) => {
            let (mut id, mut reported) = (0, false);
            while !stop.load(Ordering::Relaxed) {
                let conn = match TcpStream::connect(&addr) {
                    Ok(c) => c,
                    Err(e) => {
                        // not up yet: said once, tried again
                        if !reported && sink.tx.send(Msg::Fault(format!("cannot connect: {e}; retrying"))).is_err() {
                            return;
                        }
                        reported = true;
                        std::thread::sleep(Duration::from_millis(500));
                        continue;
                    }
                };
                reported = false;
                id += 1;
                if conn.set_read_timeout(Some(Duration::from_millis(50))).is_err()
                    || !sink.event(Event::Opened { id, peer: addr.clone() })
                {
                    return;
                }
                if serve_lines(id, &conn, &mut make(), &limits, &sink, &stop) == End::Stopped {
                    return;
                }
            }
        }
    }
}

/// Takes what the stream threads sent: spawns a performer per stream and its skeleton from
/// its header, emits boundaries ([`SegmentBoundary`] message and event, live [`Segments`]),
/// counts faults, and moves each performer's joints to its newest frame.
pub fn drive_motion_streams(world: &mut World) {
    let streams: Vec<Entity> =
        world.query_filtered::<Entity, (With<StreamWorker>, With<StreamStatus>)>().iter(world).collect();
    for stream in streams {
        let msgs: Vec<Msg> = {
            let mut w = world.get_mut::<StreamWorker>(stream).expect("queried above");
            let rx = w.rx.get_mut().unwrap_or_else(|e| e.into_inner());
            // (bounded: the channel holds at most 1024)
            std::iter::from_fn(|| rx.try_recv().ok()).collect()
        };
        for msg in msgs {
            take(world, stream, msg);
        }
        place_joints(world, stream);
    }
}

fn take(world: &mut World, stream: Entity, msg: Msg) {
    let ev = match msg {
        Msg::Bound(a) => return status(world, stream, |s| s.local_addr = Some(a)),
        Msg::Fault(why) => return status(world, stream, |s| s.last_fault = Some(why)),
        Msg::Event(ev) => ev,
    };
    match ev {
        Event::Opened { id, peer } => {
            // the performers whose streams ended make room for the new one
            let ended: Vec<(usize, Entity)> = {
                let w = world.get::<StreamWorker>(stream).expect("a worker");
                w.performers.iter().map(|(&k, f)| (k, f.entity)).collect()
            };
            for (k, e) in ended {
                if world.get::<Performer>(e).is_some_and(|p| !p.connected) {
                    world.entity_mut(e).despawn();
                    let mut w = world.get_mut::<StreamWorker>(stream).expect("a worker");
                    w.performers.remove(&k);
                    w.latest.lock().unwrap_or_else(|e| e.into_inner()).remove(&k);
                }
            }
            let (fps, params) = {
                let w = world.get::<StreamWorker>(stream).expect("a worker");
                (w.fps, w.params.clone())
            };
            let performer = Performer { id, peer, connected: true, ..default() };
            let entity = world
                .spawn((
                    Name::new(format!("performer {id}")),
                    performer,
                    Transform::default(),
                    Segments::live(fps, &params),
                    CurrentSegment::default(),
                    ChildOf(stream),
                ))
                .id();
            let followed = Followed { entity, stream: 0, seen: 0 };
            world.get_mut::<StreamWorker>(stream).expect("a worker").performers.insert(id, followed);
            status(world, stream, |s| {
                s.performers += 1;
                s.connected = true;
            });
        }
        Event::Refused { peer, limit } => {
            let why = format!("{peer} turned away: {limit} performers are served already");
            status(world, stream, |s| s.last_fault = Some(why));
        }
        Event::Header { id, names, parents } => {
            let Some(e) = performer(world, stream, id) else { return };
            let ids: Vec<Entity> = names
                .iter()
                .map(|n| world.spawn((Name::new(n.clone()), Transform::default(), ChildOf(e))).id())
                .collect();
            world.entity_mut(e).insert(SkeletonJoints { joints: ids, parents, names });
        }
        Event::Report { id, report: b } => {
            let Some(e) = performer(world, stream, id) else { return };
            let mut w = world.get_mut::<StreamWorker>(stream).expect("a worker");
            let f = w.performers.get_mut(&id).expect("followed");
            // a new stream after a break: its boundaries do not continue the old one's
            let restart = b.stream != f.stream;
            f.stream = b.stream;
            let Some(mut segments) = world.get_mut::<Segments>(e) else { return };
            if restart {
                segments.levels.iter_mut().for_each(|t| {
                    t.boundaries.clear();
                    t.segments.clear();
                });
            }
            let fps = segments.fps;
            let ev = SegmentBoundary::emit(e, b.index, b.boundary, fps, Some(&mut segments));
            world.write_message(ev);
            world.trigger(ev);
        }
        Event::Fault { id, message, .. } => {
            if let Some(e) = performer(world, stream, id)
                && let Some(mut p) = world.get_mut::<Performer>(e)
            {
                p.faults += 1;
                if p.faults <= 10 || p.faults.is_power_of_two() {
                    warn!("performer {id} ({}): {message} ({} faults so far)", p.peer, p.faults);
                }
                p.last_fault = Some(message.clone());
            }
            status(world, stream, |s| {
                s.faults += 1;
                s.last_fault = Some(message);
            });
        }
        Event::Ended { id, why, .. } => {
            if let Some(e) = performer(world, stream, id)
                && let Some(mut p) = world.get_mut::<Performer>(e)
            {
                p.connected = false;
                p.ended = Some(why.to_string());
            }
            // its last frames are counted (and drawn) as the others are
            place_joints(world, stream);
            status(world, stream, |s| {
                s.performers = s.performers.saturating_sub(1);
                s.connected = s.performers > 0;
                s.ended += 1;
            });
        }
    }
}

fn performer(world: &World, stream: Entity, id: usize) -> Option<Entity> {
    world.get::<StreamWorker>(stream)?.performers.get(&id).map(|f| f.entity)
}

fn status(world: &mut World, stream: Entity, f: impl FnOnce(&mut StreamStatus)) {
    if let Some(mut s) = world.get_mut::<StreamStatus>(stream) {
        f(&mut s);
    }
}

/// Moves every performer's joints to its newest frame, and counts the frames taken.
fn place_joints(world: &mut World, stream: Entity) {
    let Some(w) = world.get::<StreamWorker>(stream) else { return };
    let news: Vec<(usize, Entity, Vec<f64>, u64, u64)> = {
        let latest = w.latest.lock().unwrap_or_else(|e| e.into_inner());
        w.performers
            .iter()
            .filter_map(|(&id, f)| {
                latest.get(&id).filter(|l| l.1 != f.seen).map(|l| (id, f.entity, l.0.clone(), l.1, f.seen))
            })
            .collect()
    };
    for (id, e, positions, n, seen) in news {
        if let Some(mut w) = world.get_mut::<StreamWorker>(stream)
            && let Some(f) = w.performers.get_mut(&id)
        {
            f.seen = n;
        }
        status(world, stream, |s| s.frames += n - seen);
        if let Some(mut p) = world.get_mut::<Performer>(e) {
            p.frames = n;
        }
        let Some(joints) = world.get::<SkeletonJoints>(e).map(|j| j.joints.clone()) else { continue };
        if positions.len() != 3 * joints.len() {
            continue;
        }
        for (k, &j) in joints.iter().enumerate() {
            if let Some(mut t) = world.get_mut::<Transform>(j) {
                let p = &positions[3 * k..3 * k + 3];
                t.translation = Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32);
            }
        }
    }
}
