//! Live input from performers over the network, many at once: text streams over TCP
//! ([`Server`], CSV rows or BVH as `mocap-seg live` reads them) and VMC over UDP
//! ([`vmc`]). Each connection (or VMC sender) is one performer with its own
//! [`LiveStream`], numbered in the order they came. Every limit is fixed in advance
//! ([`Limits`]): a line's length, silence, the number of performers; a peer that breaks one
//! is cut off with a reason ([`End`]), and never holds up the others.
//!
//! `mocap-seg live`, the viewer and the Bevy plugin all serve through this module; what
//! they do with a performer's boundaries is a [`Sink`].

pub mod lines;
pub mod osc;
pub mod vmc;

use crate::analysis::stream::{LineOutcome, LiveStream, StreamReport};
use lines::{BoundedLines, Next};
use std::io::{ErrorKind, Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// How often a waiting connection looks at its stop flag and its idle clock.
const POLL: Duration = Duration::from_millis(50);

/// The bounds every connection is held to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// Longest line, bytes (its ending not counted). A longer one closes the connection.
    pub max_line: usize,
    /// Silence after which a connection (or a VMC sender) is ended.
    pub idle: Duration,
    /// Performers served at once; more are refused.
    pub max_connections: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Limits { max_line: 64 * 1024, idle: Duration::from_secs(10), max_connections: 128 }
    }
}

/// Why a performer's stream ended.
#[derive(Clone, Debug, PartialEq)]
pub enum End {
    /// The peer closed the connection (or standard input ended).
    Closed,
    /// Nothing arrived for this long.
    Idle(Duration),
    /// A line reached this many bytes without a newline.
    LineTooLong(usize),
    /// The stream's header could not be used (line number, why).
    Header(usize, String),
    /// Reading failed.
    Failed(String),
    /// The server was stopped.
    Stopped,
}

impl std::fmt::Display for End {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            End::Closed => write!(f, "closed by the peer"),
            End::Idle(d) => write!(f, "nothing received for {} s (the idle limit)", d.as_secs_f64()),
            End::LineTooLong(n) => write!(f, "a line longer than {n} bytes (the line limit): connection closed"),
            End::Header(ln, why) => write!(f, "line {ln}: {why}"),
            End::Failed(e) => write!(f, "read failed: {e}"),
            End::Stopped => write!(f, "the server stopped"),
        }
    }
}

/// What happens to the performers, as it happens.
#[derive(Clone, Debug, PartialEq)]
pub enum Event {
    /// A performer's stream opened (`id` from 1, in the order they came).
    Opened {
        /// The performer.
        id: usize,
        /// Who: a socket address, or "stdin".
        peer: String,
    },
    /// A connection was turned away: `limit` performers were already served.
    Refused {
        /// Who.
        peer: String,
        /// The limit.
        limit: usize,
    },
    /// The performer's points are known (its header was read): the analysed points' names
    /// and parents.
    Header {
        /// The performer.
        id: usize,
        /// Point names.
        names: Vec<String>,
        /// Their parents (indices into `names`).
        parents: Vec<Option<usize>>,
    },
    /// A boundary on the performer's stream.
    Report {
        /// The performer.
        id: usize,
        /// The boundary.
        report: StreamReport,
    },
    /// A fault the stream survived (a line skipped, frames bridged, a clock break).
    Fault {
        /// The performer.
        id: usize,
        /// Its line (a VMC packet's number for VMC).
        line: usize,
        /// Why.
        message: String,
    },
    /// The performer's stream ended; its last boundaries came before this.
    Ended {
        /// The performer.
        id: usize,
        /// Why.
        why: End,
        /// Frames taken.
        frames: u64,
        /// Faults reported.
        faults: usize,
    },
}

/// Where a server's events go. Called from the connections' threads.
pub trait Sink: Send + Sync {
    /// Takes an event; `false` when nobody listens any more (the connection then stops).
    fn event(&self, event: Event) -> bool;
    /// A performer's stream has taken a frame: its analysed points are
    /// [`LiveStream::last_frame`] (for drawing it), its novelty [`LiveStream::novelty`]. By
    /// default unused.
    fn frame(&self, _id: usize, _live: &LiveStream) {}
}

/// A sink sending every event down a channel (a bounded one makes a slow consumer slow the
/// streams down rather than grow a queue).
impl Sink for std::sync::mpsc::SyncSender<Event> {
    fn event(&self, event: Event) -> bool {
        self.send(event).is_ok()
    }
}

/// One performer's stream of lines, to its end: each line through `live`, its boundaries
/// and faults to `sink`. Returns the end's reason; the [`Event::Ended`] is sent too.
pub fn serve_lines(
    id: usize,
    input: impl Read,
    live: &mut LiveStream,
    limits: &Limits,
    sink: &dyn Sink,
    stop: &AtomicBool,
) -> End {
    let mut reader = BoundedLines::new(input, limits.max_line);
    let faults_before = live.faults();
    let (mut ln, mut frames) = (0usize, 0u64);
    let mut last_data = Instant::now();
    let mut header_sent = false;
    let why = loop {
        if stop.load(Ordering::Relaxed) {
            break End::Stopped;
        }
        let line = match reader.next_line() {
            Next::Line(l) => l,
            Next::Pending => {
                if last_data.elapsed() >= limits.idle {
                    break End::Idle(limits.idle);
                }
                continue;
            }
            Next::End => break End::Closed,
            Next::TooLong => break End::LineTooLong(limits.max_line),
            Next::Failed(e) => break End::Failed(e.to_string()),
        };
        last_data = Instant::now();
        ln += 1;
        let outcome = match live.line(line) {
            Ok(o) => o,
            Err(e) => break End::Header(ln, e.to_string()),
        };
        if !header_sent && !live.names().is_empty() {
            header_sent = true;
            if !sink.event(Event::Header { id, names: live.names(), parents: live.parents() }) {
                break End::Stopped;
            }
        }
        if !forward(id, ln, outcome, live, sink, &mut frames) {
            break End::Stopped;
        }
    };
    let faults = live.faults() - faults_before;
    end_stream(id, live, why.clone(), frames, faults, sink);
    why
}

/// What follows a stream's line or frame: a frame counted and handed to the sink, a fault
/// reported, the boundaries it confirmed sent. `false` when nobody listens any more.
fn forward(
    id: usize,
    line: usize,
    outcome: LineOutcome,
    live: &mut LiveStream,
    sink: &dyn Sink,
    frames: &mut u64,
) -> bool {
    if matches!(outcome, LineOutcome::Frame | LineOutcome::Bridged(_) | LineOutcome::Restarted(_)) {
        *frames += 1;
        sink.frame(id, live);
    }
    if let LineOutcome::Skipped(why) | LineOutcome::Bridged(why) | LineOutcome::Restarted(why) = outcome
        && !sink.event(Event::Fault { id, line, message: why })
    {
        return false;
    }
    send_reports(id, live, sink)
}

/// A stream's end: its last boundaries, then why (with its frames and faults).
fn end_stream(id: usize, live: &mut LiveStream, why: End, frames: u64, faults: usize, sink: &dyn Sink) {
    live.finish();
    send_reports(id, live, sink);
    sink.event(Event::Ended { id, why, frames, faults });
}

fn send_reports(id: usize, live: &mut LiveStream, sink: &dyn Sink) -> bool {
    live.drain().all(|report| sink.event(Event::Report { id, report }))
}

/// A TCP server of text streams: one thread and one [`LiveStream`] per connection.
pub struct Server {
    listener: TcpListener,
    limits: Limits,
}

impl Server {
    /// Listens on `addr` (port 0 picks a free one).
    pub fn bind(addr: &str, limits: Limits) -> std::io::Result<Self> {
        let listener = TcpListener::bind(addr)?;
        // accepting polls, so a stop is seen
        listener.set_nonblocking(true)?;
        Ok(Server { listener, limits })
    }

    /// The address it listens on.
    pub fn local_addr(&self) -> std::io::Result<SocketAddr> {
        self.listener.local_addr()
    }

    /// Serves connections until `stop` is set (or, with `once`, until the first one ends),
    /// each on its own thread with a stream made by `make`. Returns when every connection
    /// thread has ended.
    pub fn run(
        self,
        make: impl Fn() -> LiveStream,
        sink: Arc<dyn Sink>,
        stop: Arc<AtomicBool>,
        once: bool,
    ) -> std::io::Result<()> {
        let open = Arc::new(AtomicUsize::new(0));
        let mut threads: Vec<std::thread::JoinHandle<()>> = Vec::new();
        let mut next_id = 0;
        while !stop.load(Ordering::Relaxed) {
            threads.retain(|t| !t.is_finished());
            if once && next_id > 0 && threads.is_empty() {
                break;
            }
            let (conn, peer) = match self.listener.accept() {
                Ok(c) => c,
                Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::Interrupted) => {
                    std::thread::sleep(POLL / 5);
                    continue;
                }
                // a connection that failed as it was accepted: not the server's end
                Err(e) if matches!(e.kind(), ErrorKind::ConnectionAborted | ErrorKind::ConnectionReset) => continue,
                Err(e) => return Err(e),
            };
            if (once && next_id > 0) || open.load(Ordering::SeqCst) >= self.limits.max_connections {
                refuse(conn, &peer, self.limits.max_connections);
                sink.event(Event::Refused { peer: peer.to_string(), limit: self.limits.max_connections });
                continue;
            }
            next_id += 1;
            let id = next_id;
            let mut live = make();
            let (sink, stop, open, limits) = (sink.clone(), stop.clone(), open.clone(), self.limits);
            open.fetch_add(1, Ordering::SeqCst);
            let thread = std::thread::Builder::new().name(format!("mocap-seg connection {id}")).spawn(move || {
                if sink.event(Event::Opened { id, peer: peer.to_string() }) {
                    match conn.set_nonblocking(false).and_then(|_| conn.set_read_timeout(Some(POLL))) {
                        Ok(()) => {
                            serve_lines(id, &conn, &mut live, &limits, &*sink, &stop);
                        }
                        Err(e) => {
                            sink.event(Event::Ended { id, why: End::Failed(e.to_string()), frames: 0, faults: 0 });
                        }
                    }
                }
                let _ = conn.shutdown(std::net::Shutdown::Both);
                open.fetch_sub(1, Ordering::SeqCst);
            })?;
            threads.push(thread);
        }
        for t in threads {
            let _ = t.join();
        }
        Ok(())
    }
}

/// Tells a peer it is turned away, in one line, without waiting on it.
fn refuse(mut conn: TcpStream, peer: &SocketAddr, limit: usize) {
    let _ = conn.set_nonblocking(true);
    let _ = writeln!(conn, "error: {peer}: the server has {limit} connections already (its limit)");
    let _ = conn.shutdown(std::net::Shutdown::Both);
}
