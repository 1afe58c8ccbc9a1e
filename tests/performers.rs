//! `mocap-seg live` with many performers at once: every connection is served at once, with
//! its own stream and id; an idle connection, one stuck mid-line, a flood without a newline
//! and one connection too many each end (or are turned away) with a reason, and never hold
//! up the others.

mod common;

use serde_json::Value;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::process::Child;
use std::sync::mpsc::{Receiver, channel};
use std::time::{Duration, Instant};

/// A running `live` server: its address and its output and error lines as they come.
struct Live {
    child: Child,
    addr: String,
    out: Receiver<Value>,
    err: Receiver<String>,
}

fn start(args: &[&str]) -> Live {
    let (mut child, addr, stderr) = common::start_live(args);
    let (out_tx, out) = channel();
    let stdout = child.stdout.take().unwrap();
    std::thread::spawn(move || {
        for l in BufReader::new(stdout).lines() {
            let _ = out_tx.send(serde_json::from_str(&l.unwrap()).unwrap());
        }
    });
    let (err_tx, err) = channel();
    std::thread::spawn(move || {
        for l in stderr.lines() {
            let _ = err_tx.send(l.unwrap());
        }
    });
    Live { child, addr, out, err }
}

impl Live {
    /// Error lines until one contains `what` (at most `secs`); all of them.
    fn wait_err(&self, what: &str, secs: u64, seen: &mut Vec<String>) {
        self.wait_count(what, 1, secs, seen);
    }

    /// Error lines until `n` contain `what`.
    fn wait_count(&self, what: &str, n: usize, secs: u64, seen: &mut Vec<String>) {
        let until = Instant::now() + Duration::from_secs(secs);
        while seen.iter().filter(|l| l.contains(what)).count() < n {
            let left = until.saturating_duration_since(Instant::now());
            match self.err.recv_timeout(left) {
                Ok(l) => seen.push(l),
                Err(_) => panic!("no line with '{what}' in {secs} s: {seen:?}"),
            }
        }
    }

    fn rss_kib(&self, key: &str) -> u64 {
        let s = std::fs::read_to_string(format!("/proc/{}/status", self.child.id())).unwrap();
        s.lines().find(|l| l.starts_with(key)).unwrap().split_whitespace().nth(1).unwrap().parse().unwrap()
    }
}

impl Drop for Live {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The bundled take's positions at 30 fps as CSV lines, and their online boundaries as a file.
fn take_and_file_boundaries() -> (Vec<String>, Vec<u64>) {
    let dir = std::env::temp_dir().join(format!("mocap-seg-performers-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("p.csv");
    let out = common::run(&["positions", "assets/86_01.amc", "--fps", "30", "-o", csv.to_str().unwrap(), "--force"]);
    assert!(out.status.success());
    let seg = common::run(&["segment", csv.to_str().unwrap(), "--window", "4", "--mode", "online"]);
    let v: Value = serde_json::from_slice(&seg.stdout).unwrap();
    let want = v["boundaries"].as_array().unwrap().iter().map(|b| b["frame"].as_u64().unwrap()).collect();
    let text = std::fs::read_to_string(&csv).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    (text.lines().map(str::to_string).collect(), want)
}

#[test]
fn ten_streams_get_their_boundaries_while_an_idle_and_a_stuck_connection_wait() {
    let (lines, want) = take_and_file_boundaries();
    assert!(want.len() > 3);
    let live = start(&["--listen", "127.0.0.1:0", "--window", "4", "--idle-timeout", "120"]);
    let mut err = Vec::new();
    // connection 1 sends nothing; connection 2 sends its header and half a row
    let idle = TcpStream::connect(&live.addr).unwrap();
    live.wait_err("connection 1 from", 30, &mut err);
    let mut stuck = TcpStream::connect(&live.addr).unwrap();
    write!(stuck, "{}\n{}", lines[0], &lines[1][..lines[1].len() / 2]).unwrap();
    live.wait_err("connection 2 from", 30, &mut err);
    let mut socks: Vec<TcpStream> = (0..10).map(|_| TcpStream::connect(&live.addr).unwrap()).collect();
    // the first 60 % of the take on each: the boundaries before it come out while every
    // connection is still open
    let part = lines.len() * 6 / 10;
    for s in &mut socks {
        s.write_all((lines[..part].join("\n") + "\n").as_bytes()).unwrap();
    }
    let early: Vec<u64> = want.iter().copied().filter(|&f| f + 200 < part as u64).collect();
    assert!(!early.is_empty(), "{want:?} {part}");
    let mut got: std::collections::HashMap<u64, Vec<u64>> = Default::default();
    let until = Instant::now() + Duration::from_secs(120);
    while (3..=12).any(|c| got.get(&c).map_or(0, Vec::len) < early.len()) {
        let v = live.out.recv_timeout(until.saturating_duration_since(Instant::now())).expect("boundaries of all 10");
        got.entry(v["connection"].as_u64().unwrap()).or_default().push(v["frame"].as_u64().unwrap());
    }
    for c in 3..=12 {
        assert_eq!(got[&c][..early.len()], early[..], "connection {c}, before the others ended");
    }
    for s in &mut socks {
        s.write_all((lines[part..].join("\n") + "\n").as_bytes()).unwrap();
    }
    drop(socks);
    live.wait_count("closed by the peer", 10, 120, &mut err);
    while let Ok(v) = live.out.recv_timeout(Duration::from_millis(500)) {
        got.entry(v["connection"].as_u64().unwrap()).or_default().push(v["frame"].as_u64().unwrap());
    }
    for c in 3..=12 {
        assert_eq!(got[&c], want, "connection {c}: the file's online boundaries");
        assert!(!got.contains_key(&1) && !got.contains_key(&2));
    }
    // the idle and the stuck connection are still open and still served
    assert!(!err.iter().any(|l| l.starts_with("127.0.0.1") && l.contains("nothing received")), "{err:?}");
    drop((idle, stuck));
}

#[test]
fn a_flood_without_a_newline_is_cut_at_the_line_limit_in_bounded_memory() {
    let live = start(&["--listen", "127.0.0.1:0", "--window", "4"]);
    let before = live.rss_kib("VmRSS:");
    let mut s = TcpStream::connect(&live.addr).unwrap();
    let chunk = vec![b'7'; 1 << 20];
    let mut sent = 0usize;
    // 300 MB, or until the server has closed the connection
    while sent < 300 << 20 {
        match s.write(&chunk) {
            Ok(n) => sent += n,
            Err(_) => break,
        }
    }
    let mut err = Vec::new();
    live.wait_err("stream ended", 60, &mut err);
    let ended = err.iter().find(|l| l.contains("stream ended")).unwrap();
    assert!(ended.contains("a line longer than 65536 bytes (the line limit)"), "{ended}");
    let peak = live.rss_kib("VmHWM:");
    eprintln!("sent {} MB; resident {before} KiB before, peak {peak} KiB", sent >> 20);
    assert!(peak < 64 * 1024, "peak resident {peak} KiB (before: {before} KiB)");
    // the server goes on: the next connection is served
    let mut next = TcpStream::connect(&live.addr).unwrap();
    writeln!(next, "time,A.x,A.y,A.z\n0,1,2,3").unwrap();
    drop(next);
    live.wait_err("closed by the peer: 1 frame (", 30, &mut err);
    drop(s);
}

#[test]
fn idle_connections_end_and_one_too_many_is_turned_away_with_a_reason() {
    let live = start(&["--listen", "127.0.0.1:0", "--idle-timeout", "1", "--max-connections", "2"]);
    let mut err = Vec::new();
    let a = TcpStream::connect(&live.addr).unwrap();
    let mut b = TcpStream::connect(&live.addr).unwrap();
    write!(b, "time,A.x,A.y,A.z\n0,1,").unwrap();
    live.wait_err("connection 2 from", 30, &mut err);
    let mut c = TcpStream::connect(&live.addr).unwrap();
    let mut refusal = String::new();
    c.read_to_string(&mut refusal).unwrap();
    assert!(refusal.starts_with("error: ") && refusal.contains("2 connections already"), "{refusal}");
    live.wait_err("turned away", 30, &mut err);
    // both go silent: each ends after a second, with the reason
    live.wait_count("nothing received for 1 s (the idle limit)", 2, 30, &mut err);
    drop((a, b));
    // a place is free again
    let mut d = TcpStream::connect(&live.addr).unwrap();
    writeln!(d, "time,A.x,A.y,A.z\n0,1,2,3\n0.1,1,2,3").unwrap();
    drop(d);
    live.wait_err("closed by the peer: 2 frames", 30, &mut err);
}
