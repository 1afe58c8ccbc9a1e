//! VMC over UDP: one [`LiveStream`] per sender address, fed by [`VmcDecoder`]. A sender that
//! falls silent for the idle limit ends its stream; more senders than the limit are turned
//! away (said once each). One thread receives and analyses every sender: a datagram is a
//! frame's work, so a sender cannot hold up the others by sending slowly.

use super::{End, Event, Limits, POLL, Sink, end_stream, forward};
use crate::analysis::stream::LiveStream;
use crate::motion::vmc::VmcDecoder;
use std::collections::HashMap;
use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// One sender.
struct Sender {
    id: usize,
    decoder: VmcDecoder,
    live: LiveStream,
    /// When its first packet came (its clock, for frames without `/VMC/Ext/T`).
    start: Instant,
    last: Instant,
    packets: usize,
    frames: u64,
    faults: usize,
    header_sent: bool,
}

/// A UDP socket taking VMC from any number of senders (up to the limit).
pub struct VmcServer {
    socket: UdpSocket,
    limits: Limits,
}

impl VmcServer {
    /// Listens on `addr` (port 0 picks a free one).
    pub fn bind(addr: &str, limits: Limits) -> std::io::Result<Self> {
        let socket = UdpSocket::bind(addr)?;
        socket.set_read_timeout(Some(POLL))?;
        Ok(VmcServer { socket, limits })
    }

    /// The address it listens on.
    pub fn local_addr(&self) -> std::io::Result<SocketAddr> {
        self.socket.local_addr()
    }

    /// Receives until `stop` is set (or, with `once`, until the first sender's stream ends).
    pub fn run(self, make: impl Fn() -> LiveStream, sink: &dyn Sink, stop: &AtomicBool, once: bool) {
        let mut senders: HashMap<SocketAddr, Sender> = HashMap::new();
        let mut refused: Vec<SocketAddr> = Vec::new();
        let mut next_id = 0;
        // the largest datagram UDP carries
        let mut buf = vec![0u8; 65536];
        while !stop.load(Ordering::Relaxed) {
            let got = self.socket.recv_from(&mut buf);
            // silent senders end (checked at every datagram and every poll)
            let now = Instant::now();
            let idle: Vec<SocketAddr> =
                senders.iter().filter(|(_, s)| now - s.last >= self.limits.idle).map(|(a, _)| *a).collect();
            for a in idle {
                let s = senders.remove(&a).expect("listed above");
                end(s, End::Idle(self.limits.idle), sink);
                refused.clear();
                if once {
                    return;
                }
            }
            let Ok((n, peer)) = got else { continue };
            if !senders.contains_key(&peer) {
                if (once && next_id > 0) || senders.len() >= self.limits.max_connections {
                    if refused.len() < 1024 && !refused.contains(&peer) {
                        refused.push(peer);
                        sink.event(Event::Refused { peer: peer.to_string(), limit: self.limits.max_connections });
                    }
                    continue;
                }
                next_id += 1;
                let s = Sender {
                    id: next_id,
                    decoder: VmcDecoder::new(),
                    live: make(),
                    start: now,
                    last: now,
                    packets: 0,
                    frames: 0,
                    faults: 0,
                    header_sent: false,
                };
                if !sink.event(Event::Opened { id: s.id, peer: peer.to_string() }) {
                    return;
                }
                senders.insert(peer, s);
            }
            let s = senders.get_mut(&peer).expect("inserted above");
            s.last = now;
            s.packets += 1;
            if !take(s, &buf[..n], sink) {
                return;
            }
        }
        for (_, s) in senders.drain() {
            end(s, End::Stopped, sink);
        }
    }
}

/// One datagram of a sender; `false` when nobody listens any more.
fn take(s: &mut Sender, bytes: &[u8], sink: &dyn Sink) -> bool {
    let (id, line) = (s.id, s.packets);
    let fault = |s: &mut Sender, message: String| {
        s.faults += 1;
        sink.event(Event::Fault { id, line, message })
    };
    let out = match s.decoder.packet(bytes) {
        Ok(o) => o,
        Err(why) => return fault(s, why),
    };
    for why in out.faults {
        if !fault(s, why) {
            return false;
        }
    }
    for f in out.frames {
        if !s.header_sent {
            if let Err(e) = s.live.skeleton(s.decoder.names(), s.decoder.parents().to_vec()) {
                return fault(s, e.to_string());
            }
            s.header_sent = true;
            if !sink.event(Event::Header { id, names: s.live.names(), parents: s.live.parents() }) {
                return false;
            }
        }
        let time = f.time.unwrap_or_else(|| s.start.elapsed().as_secs_f64());
        let outcome = match s.live.frame(time, &f.positions) {
            Ok(o) => o,
            Err(e) => return fault(s, e.to_string()),
        };
        if !forward(id, line, outcome, &mut s.live, sink, &mut s.frames) {
            return false;
        }
    }
    true
}

/// A sender's stream ends: its last boundaries, then why.
fn end(mut s: Sender, why: End, sink: &dyn Sink) {
    let faults = s.faults + s.live.faults();
    end_stream(s.id, &mut s.live, why, s.frames, faults, sink);
}
