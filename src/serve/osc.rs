//! Boundaries as OSC messages over UDP (`--osc-out HOST:PORT`), for tools that listen to
//! OSC: Max, Pure Data, TouchDesigner, SuperCollider. The address space:
//!
//! | address | arguments |
//! |---|---|
//! | `/mocap-seg/boundary` | stream `i`, index `i`, time `f` (s), strength `f`, state `s` (`confirmed`, `provisional`, `withdrawn`), level `i`, frame `i` |
//! | `/mocap-seg/segment` | stream `i`, level `i`, segment `i` (0 before the first boundary), start time `f` (s), kind `i` (-1: not known live) |
//! | `/mocap-seg/novelty` | stream `i`, frame `i`, value per level `f`... (with `--osc-novelty`) |
//!
//! `stream` is the performer (the connection or VMC sender, from 1); `time` counts from that
//! stream's first frame. A segment message follows each confirmed boundary.

use crate::analysis::BoundaryState;
use crate::analysis::stream::StreamReport;
use rosc::{OscMessage, OscPacket, OscType, encoder};
use std::net::{SocketAddr, ToSocketAddrs, UdpSocket};

/// A sender of OSC messages to one address.
pub struct OscOut {
    socket: UdpSocket,
    target: SocketAddr,
}

impl OscOut {
    /// Sends to `target` (`HOST:PORT`) from a free local port.
    pub fn new(target: &str) -> std::io::Result<Self> {
        let target = target
            .to_socket_addrs()?
            .next()
            .ok_or_else(|| std::io::Error::new(std::io::ErrorKind::InvalidInput, "no address"))?;
        let local = if target.is_ipv4() { "0.0.0.0:0" } else { "[::]:0" };
        Ok(OscOut { socket: UdpSocket::bind(local)?, target })
    }

    /// The messages of one boundary of `stream`: the boundary, then (when confirmed) the
    /// segment it starts.
    pub fn report(&self, stream: usize, r: &StreamReport, fps: f64) {
        let b = &r.boundary;
        let time = b.frame as f64 / fps;
        self.send(
            "/mocap-seg/boundary",
            vec![
                int(stream),
                int(r.index),
                OscType::Float(time as f32),
                OscType::Float(b.strength as f32),
                OscType::String(b.state.name().into()),
                int(b.level),
                int(b.frame),
            ],
        );
        if b.state == BoundaryState::Confirmed {
            self.send(
                "/mocap-seg/segment",
                vec![int(stream), int(b.level), int(r.index), OscType::Float(time as f32), OscType::Int(-1)],
            );
        }
    }

    /// One frame's novelty on each level.
    pub fn novelty(&self, stream: usize, frame: u64, values: &[f64]) {
        let mut args = vec![int(stream), OscType::Int(frame.min(i32::MAX as u64) as i32)];
        args.extend(values.iter().map(|&v| OscType::Float(v as f32)));
        self.send("/mocap-seg/novelty", args);
    }

    fn send(&self, addr: &str, args: Vec<OscType>) {
        let packet = OscPacket::Message(OscMessage { addr: addr.into(), args });
        if let Ok(bytes) = encoder::encode(&packet) {
            // a receiver that is not up loses the message, as UDP does; the analysis goes on
            let _ = self.socket.send_to(&bytes, self.target);
        }
    }
}

fn int(v: usize) -> OscType {
    OscType::Int(v.min(i32::MAX as usize) as i32)
}
